//! Whole screens on `TestBackend` as insta snapshots at 80x24 and 120x40.

use super::*;

fn traced_refracted(mode: ColorMode, size: (u16, u16)) -> App {
    let mut a = app_with(mode, Some(GLASS), size);
    step_to_kind(&mut a, RayKind::Refracted);
    a
}

#[test]
fn snapshot_start_80x24() {
    insta::assert_snapshot!(screen(&app_with(ColorMode::Truecolor, None, (80, 24))));
}

#[test]
fn snapshot_start_120x40() {
    insta::assert_snapshot!(screen(&app_with(ColorMode::Truecolor, None, (120, 40))));
}

#[test]
fn snapshot_refracted_80x24() {
    insta::assert_snapshot!(screen(&traced_refracted(ColorMode::Truecolor, (80, 24))));
}

#[test]
fn snapshot_refracted_diagram_80x24() {
    let mut a = traced_refracted(ColorMode::Truecolor, (80, 24));
    press(&mut a, KeyCode::Tab);
    insta::assert_snapshot!(screen(&a));
}

#[test]
fn snapshot_refracted_120x40() {
    insta::assert_snapshot!(screen(&traced_refracted(ColorMode::Truecolor, (120, 40))));
}

#[test]
fn snapshot_help_80x24() {
    let mut a = app_with(ColorMode::Truecolor, None, (80, 24));
    type_keys(&mut a, "?");
    let s = screen(&a);
    for b in BINDINGS.iter().filter(|b| b.lesson) {
        assert!(!s.contains(b.help), "'{}' only in lesson mode", b.help);
    }
    for b in keys::bindings(false) {
        assert!(s.contains(b.help), "help lists '{}'", b.help);
        assert!(
            s.contains(&keys::keys_label(b)),
            "help lists '{}'",
            keys::keys_label(b)
        );
    }
    insta::assert_snapshot!(s);
}

#[test]
fn snapshot_help_120x40() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (120, 40));
    type_keys(&mut a, "?");
    insta::assert_snapshot!(screen(&a));
}

#[test]
fn snapshot_mono_80x24() {
    insta::assert_snapshot!(screen(&app_with(ColorMode::Mono, None, (80, 24))));
}

#[test]
fn snapshot_mono_refracted_120x40() {
    insta::assert_snapshot!(screen(&traced_refracted(ColorMode::Mono, (120, 40))));
}

#[test]
fn snapshot_lesson_80x24() {
    let mut a = lesson_app("tir", (80, 24));
    type_keys(&mut a, "N");
    settle(&mut a);
    let s = screen(&a);
    assert!(
        s.contains("Lesson · step 2/3") && s.contains("N/P lesson"),
        "{s}"
    );
    insta::assert_snapshot!(s);
}

#[test]
fn snapshot_too_small() {
    let mut a = app();
    update(&mut a, Msg::Resize(50, 12));
    redraw(&mut a);
    let s = screen(&a);
    assert!(
        s.contains("terminal too small (50x12): need at least 60x16"),
        "{s}"
    );
    insta::assert_snapshot!(s);
}

#[test]
fn smallest_supported_size_draws_every_pane() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (60, 16));
    settle(&mut a);
    let s = screen(&a);
    assert!(
        s.contains("Preview") && s.contains("Ray tree") && s.contains("pixel 50,30"),
        "{s}"
    );
    for (w, h) in [
        (60, 16),
        (61, 17),
        (79, 23),
        (109, 31),
        (110, 32),
        (300, 100),
    ] {
        update(&mut a, Msg::Resize(w, h));
        redraw(&mut a);
        settle(&mut a);
        let _ = screen(&a);
        type_keys(&mut a, "?");
        let _ = screen(&a);
        type_keys(&mut a, "?\t");
        let _ = screen(&a);
    }
}

/// The screen's words, whatever the line breaks.
pub(super) fn words(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn too_small_message_is_shown_whole_with_its_hint() {
    let mut a = app();
    for (w, h) in [(40, 10), (30, 12), (59, 15)] {
        update(&mut a, Msg::Resize(w, h));
        redraw(&mut a);
        let s = words(&screen(&a));
        assert!(
            s.contains(&format!(
                "terminal too small ({w}x{h}): need at least 60x16"
            )),
            "{w}x{h}: {s}"
        );
        assert!(
            s.contains("enlarge the window, or press q to quit"),
            "{w}x{h}: {s}"
        );
    }
}

#[test]
fn detail_pane_scrolls_to_its_last_wrapped_line() {
    // At 60x16 the node pane is narrow: its vectors wrap, so it has more rows than lines.
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (60, 16));
    assert!(!screen(&a).contains("rgb8"));
    for _ in 0..100 {
        press(&mut a, KeyCode::PageDown);
    }
    let s = screen(&a);
    assert!(s.contains("rgb8") && s.contains("traced"), "{s}");
    // And back to the top.
    for _ in 0..100 {
        press(&mut a, KeyCode::PageUp);
    }
    assert_eq!(a.detail_scroll, 0);
}

#[test]
fn detail_pane_does_not_scroll_what_fits() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (120, 40));
    step_to_kind(&mut a, RayKind::Shadow);
    press(&mut a, KeyCode::PageDown);
    assert_eq!(a.detail_scroll, 0, "a shadow ray's few lines fit");
}

#[test]
fn help_scrolls_to_every_key_on_small_terminals() {
    for (w, h) in [(60, 16), (78, 30)] {
        let mut a = app_with(ColorMode::Truecolor, None, (w, h));
        type_keys(&mut a, "?");
        let mut seen = screen(&a);
        for _ in 0..40 {
            press(&mut a, KeyCode::Down);
            seen.push_str(&screen(&a));
        }
        for b in keys::bindings(false) {
            assert!(seen.contains(b.help), "{w}x{h}: help lists '{}'", b.help);
        }
        assert!(seen.contains("Esc or ? closes this help"), "{w}x{h}");
        assert_eq!(a.mode, Mode::Help, "scrolling keeps the help open");
        assert_eq!(
            a.cursor,
            (W / 2, a.height / 2),
            "and does not move the cursor"
        );
        press(&mut a, KeyCode::Esc);
        assert_eq!(a.mode, Mode::Normal);
    }
}

#[test]
fn detail_names_shininess_and_refractive_index_apart() {
    let a = app_with(ColorMode::Truecolor, Some(GLASS), (120, 40));
    let t = a.traced.as_ref().unwrap();
    let text: Vec<String> = crate::tui::detail::lines(&a.world, &t.tree, 0, &a.theme)
        .iter()
        .map(|l| l.to_string())
        .collect();
    assert!(
        text.iter()
            .any(|l| l.starts_with("index") && l.ends_with(" 1.5")),
        "{text:#?}"
    );
    assert!(
        text.iter()
            .any(|l| l.starts_with("shine n") && l.ends_with(" 100")),
        "{text:#?}"
    );
    assert!(!text.iter().any(|l| l.contains("n index")), "{text:#?}");
}
