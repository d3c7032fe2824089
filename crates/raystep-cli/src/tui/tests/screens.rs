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
        s.contains("Lesson · step 2/4") && s.contains("N/P lesson"),
        "{s}"
    );
    // The node pane the text names is not on screen: the border says where it is, and Tab
    // shows it.
    assert!(
        s.contains(crate::tui::strings::LESSON_TAB) && !s.contains("┌ Node"),
        "{s}"
    );
    insta::assert_snapshot!(s);
    press(&mut a, KeyCode::Tab);
    let tabbed = screen(&a);
    assert!(tabbed.contains("┌ Node"), "{tabbed}");
}

#[test]
fn snapshot_lesson_120x40() {
    // The wrong-on-purpose step of the shadows lesson: the pane as tall as its text, the
    // mistake marked in the lesson pane, the tree, the node pane and the status bar.
    let mut a = lesson_app("shadows", (120, 40));
    type_keys(&mut a, "NNN");
    settle(&mut a);
    let s = screen(&a);
    assert!(
        s.contains("Lesson · step 4/4") && s.contains("(W: the right"),
        "{s}"
    );
    assert!(
        !s.contains(crate::tui::strings::LESSON_TAB),
        "the node pane is shown: {s}"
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

/// The refracted node with the diagram pane on view `v` pressed `n` times.
fn scene_view(size: (u16, u16), n: usize, mode: ColorMode) -> App {
    let mut a = traced_refracted(mode, size);
    for _ in 0..n {
        type_keys(&mut a, "v");
    }
    a
}

#[test]
fn snapshot_scene_views_80x24_and_120x40() {
    for size in [(80, 24), (120, 40)] {
        for (n, name) in [(1, "top"), (2, "side"), (3, "front"), (4, "camera")] {
            let a = scene_view(size, n, ColorMode::Truecolor);
            let s = screen(&a);
            assert!(s.contains(&format!("Scene: {name}")), "{s}");
            insta::assert_snapshot!(format!("scene_{name}_{}x{}", size.0, size.1), s);
        }
    }
}

#[test]
fn snapshot_scene_view_mono_half_blocks_80x24() {
    let a = scene_view((80, 24), 1, ColorMode::Mono);
    assert!(!a.scene.braille, "half blocks by default");
    insta::assert_snapshot!(screen(&a));
}

#[test]
fn v_cycles_the_views_and_back_to_the_diagram() {
    let mut a = traced_refracted(ColorMode::Truecolor, (80, 24));
    assert_eq!(a.side, Side::Detail);
    type_keys(&mut a, "v");
    assert_eq!(a.side, Side::Diagram, "v brings the diagram pane on screen");
    let seen: Vec<_> = (0..4)
        .map(|_| {
            let p = a.scene.projection;
            type_keys(&mut a, "v");
            p
        })
        .collect();
    use raystep::sketch::Projection as P;
    assert_eq!(
        seen,
        vec![Some(P::Top), Some(P::Side), Some(P::Front), Some(P::Camera)]
    );
    assert_eq!(a.scene.projection, None);
    assert!(screen(&a).contains("Diagram 0.T"));
}

#[test]
fn the_scene_view_draws_the_selected_ray_and_marks_a_blocked_shadow_ray() {
    // The top view of the refracted node: its id at the ray, braille dots, the lights.
    let mut a = scene_view((120, 40), 1, ColorMode::Truecolor);
    type_keys(&mut a, "b");
    let s = screen(&a);
    assert!(s.contains("▶0.T"), "{s}");
    assert!(s.contains("L1"), "{s}");
    assert!(
        s.chars().any(|c| ('\u{2801}'..='\u{28ff}').contains(&c)),
        "braille: {s}"
    );
    // Zoom and pan change the framing; 0 fits again.
    type_keys(&mut a, "}}");
    assert!((a.scene.framing.zoom - 2.25).abs() < 1e-12);
    assert!(screen(&a).contains("zoom 2.25"));
    update(&mut a, key_event(KeyCode::Right, KeyModifiers::CONTROL));
    assert!(a.scene.framing.pan.x > 0.0);
    type_keys(&mut a, "0");
    assert_eq!(a.scene.framing, crate::tui::scene_view::Framing::default());
}

#[test]
fn snapshot_present_80x24_and_120x40() {
    for size in [(80, 24), (120, 40)] {
        let mut a = app_with(ColorMode::Truecolor, Some(GLASS), size);
        type_keys(&mut a, "z");
        settle(&mut a);
        let s = screen(&a);
        assert!(s.contains("z/Esc back"), "{s}");
        insta::assert_snapshot!(format!("present_{}x{}", size.0, size.1), s);
    }
}

#[test]
fn present_covers_70_percent_of_80x24_for_a_4_3_scene() {
    // @whitted is 4:3; at 80x24 the preview must cover at least 70 % of the screen.
    let world = Arc::new(World::new(raystep::builtin::whitted().unwrap()));
    assert!((world.scene.camera.aspect - 4.0 / 3.0).abs() < 1e-6);
    let mut a = App::new(
        world,
        "whitted".into(),
        300,
        TraceOptions::default(),
        Theme::new(ColorMode::Truecolor),
        None,
    );
    update(&mut a, Msg::Resize(80, 24));
    settle(&mut a);
    type_keys(&mut a, "z");
    settle(&mut a);
    let (rect, pw, ph) = a.view.preview_image.unwrap();
    let covered = (rect.width as f64 * rect.height as f64) / (80.0 * 24.0);
    println!(
        "present at 80x24: preview {}x{} cells ({pw}x{ph} pixels), {:.1} % of the screen",
        rect.width,
        rect.height,
        100.0 * covered
    );
    assert!(covered >= 0.70, "{covered}");
    // Aspect-correct: pixels are square (two a cell vertically).
    let aspect = pw as f64 / ph as f64;
    assert!((aspect - 4.0 / 3.0).abs() < 0.05, "{aspect}");
    // The preview rendered is the size shown.
    assert_eq!(a.preview.requested, Some((pw, ph)));
    // Esc leaves, and does not quit.
    press(&mut a, KeyCode::Esc);
    assert!(!a.present && !a.quit);
}

#[test]
fn the_preview_fills_a_big_terminals_pane_in_both_directions() {
    let mut a = app_with(ColorMode::Truecolor, None, (200, 60));
    let p = panes(&a);
    let (rect, pw, ph) = a.view.preview_image.unwrap();
    let inner = inner(p.preview);
    // The image touches the pane's sides in one direction and leaves at most a cell in the
    // other (it is aspect-correct), even though its render is at most 80 pixels wide.
    let gap_w = inner.width - rect.width;
    let gap_h = inner.height - rect.height;
    assert!(
        gap_w.min(gap_h) == 0 && gap_w.max(gap_h) <= 8,
        "{rect:?} in {inner:?}"
    );
    assert!(pw > W, "shown larger than rendered: {pw}x{ph}");
    assert_eq!(a.preview.requested.unwrap().0, W);
    type_keys(&mut a, "z");
    assert!(a.present);
}

#[test]
fn snapshot_prompts_80x24_and_120x40() {
    for (w, h) in [(80, 24), (120, 40)] {
        let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (w, h));
        type_keys(&mut a, "g12,x\n");
        let s = screen(&a);
        assert!(
            s.contains("go to pixel x,y: 12,x█  type the pixel as x,y"),
            "bad input says why: {s}"
        );
        insta::assert_snapshot!(format!("prompt_pixel_bad_{w}x{h}"), s);
        press(&mut a, KeyCode::Esc);
        assert!(a.prompt.is_none() && !a.quit, "Esc cancels");
        type_keys(&mut a, "e");
        let s = screen(&a);
        assert!(s.contains("export into directory: ."), "{s}");
        insta::assert_snapshot!(format!("prompt_export_{w}x{h}"), s);
        press(&mut a, KeyCode::Esc);
        // In the presentation the prompt takes the summary line.
        type_keys(&mut a, "zg3");
        let s = screen(&a);
        let last = s.lines().last().unwrap();
        assert!(
            a.present && last.starts_with(" go to pixel x,y: 3█"),
            "{last:?}"
        );
    }
}

#[test]
fn esc_and_a_key_in_one_burst_close_the_overlay_then_act_on_the_key() {
    // crossterm reads Esc then `v` in one read as Alt+v.
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (120, 40));
    type_keys(&mut a, "?");
    assert_eq!(a.mode, Mode::Help);
    let before = a.scene.projection;
    update(&mut a, key_event(KeyCode::Char('v'), KeyModifiers::ALT));
    redraw(&mut a);
    assert_eq!(a.mode, Mode::Normal, "Esc closed the help");
    assert_ne!(a.scene.projection, before, "then v cycled the view");
    // In a prompt: Esc cancels it, the key then acts (z: the presentation).
    type_keys(&mut a, "g12");
    assert!(a.prompt.is_some());
    update(&mut a, key_event(KeyCode::Char('z'), KeyModifiers::ALT));
    assert!(a.prompt.is_none() && a.present);
    // Esc then q is the two keys too: it quits, as q does; Esc then anything else never does.
    let mut b = app();
    update(&mut b, key_event(KeyCode::Char('n'), KeyModifiers::ALT));
    assert!(!b.quit);
    update(&mut b, key_event(KeyCode::Char('q'), KeyModifiers::ALT));
    assert!(b.quit);
}

#[test]
fn a_click_on_the_presentations_preview_picks_that_pixel() {
    let mut a = app_with(ColorMode::Truecolor, None, (80, 24));
    type_keys(&mut a, "z");
    settle(&mut a);
    let (img, pw, ph) = a.view.preview_image.unwrap();
    let (col, row) = (img.width - 1, img.height - 1);
    let changed = update(
        &mut a,
        Msg::Mouse(MouseEvent {
            kind: MouseEventKind::Down(MouseButton::Left),
            column: img.x + col,
            row: img.y + row,
            modifiers: KeyModifiers::NONE,
        }),
    );
    assert!(changed && a.present);
    let want = preview::cell_to_image(col, row, W, a.height, pw, ph);
    assert_eq!(a.cursor, want);
    assert!(
        want.0 > W * 9 / 10 && want.1 > a.height * 9 / 10,
        "{want:?}"
    );
}

/// A served student's stepper: the role tag at the hint bar's end, `f` for follow.
fn served_student(size: (u16, u16)) -> App {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), size);
    a.tag = Some(" free · f: follow ");
    a.follow_key = true;
    redraw(&mut a);
    a
}

#[test]
fn the_role_tag_gets_room_at_the_end_of_the_hint_bar() {
    for size in [(80, 24), (120, 40)] {
        let a = served_student(size);
        let s = screen(&a);
        let last = s.lines().last().unwrap().to_string();
        assert!(last.ends_with(" free · f: follow "), "{last:?}");
        // The hints before it are whole entries, as the hint bar writes them for that room.
        let room = size.0 as usize - " free · f: follow ".chars().count() - 1;
        let hints = keys::hint_line(room, false);
        assert!(last.starts_with(&hints), "{last:?} / {hints:?}");
        assert_eq!(
            last.chars().count(),
            size.0 as usize,
            "one line, nothing overwritten"
        );
        insta::assert_snapshot!(format!("served_student_{}x{}", size.0, size.1), s);
    }
    // In the presentation the tag ends the summary line, after "z/Esc back".
    let mut a = served_student((80, 24));
    type_keys(&mut a, "z");
    let s = screen(&a);
    let last = s.lines().last().unwrap();
    assert!(
        last.ends_with(" free · f: follow ") && last.contains("z/Esc back"),
        "{last:?}"
    );
}

#[test]
fn a_served_students_help_shows_f_as_follow_and_refraction_on_shift_f() {
    for size in [(80, 24), (120, 40)] {
        let mut a = served_student(size);
        type_keys(&mut a, "?");
        let s = screen(&a);
        assert!(s.contains(crate::tui::strings::FOLLOW_HELP), "{s}");
        assert_eq!(help_key(&s, "refraction on/off"), "F", "{s}");
        assert_eq!(help_key(&s, crate::tui::strings::FOLLOW_HELP), "f", "{s}");
        insta::assert_snapshot!(format!("served_student_help_{}x{}", size.0, size.1), s);
    }
    // A local stepper keeps `f` for refraction and has no follow line.
    let mut a = app_with(ColorMode::Truecolor, None, (80, 24));
    type_keys(&mut a, "?");
    let s = screen(&a);
    assert!(!s.contains(crate::tui::strings::FOLLOW_HELP));
    assert_eq!(help_key(&s, "refraction on/off"), "f", "{s}");
}

/// The key the help overlay on screen `s` lists before `help`.
fn help_key(s: &str, help: &str) -> String {
    let line = s.lines().find(|l| l.contains(help)).expect("listed");
    let before = line.split(help).next().unwrap().trim_end();
    before
        .rsplit(|c: char| c.is_whitespace() || c == '│')
        .next()
        .unwrap()
        .to_string()
}

#[test]
fn scene_view_labels_never_overlap() {
    use crate::tui::scene_view::place;
    use glam::DVec2;
    let area = Rect::new(10, 5, 40, 12);
    let bounds = (DVec2::ZERO, DVec2::new(10.0, 10.0));
    let mut taken: Vec<Rect> = Vec::new();
    // Five labels at one point, then one at the right edge.
    for t in ["▶0", "L2", "L1", "C", "x"] {
        let r = place(DVec2::new(5.0, 5.0), t, bounds, area, &taken).expect("a place");
        assert!(
            taken.iter().all(|o| !o.intersects(Rect::new(
                r.x.saturating_sub(1),
                r.y,
                r.width + 2,
                1
            ))),
            "{t} at {r:?} touches {taken:?}"
        );
        assert!(area.contains(r.as_position()) && r.right() <= area.right());
        taken.push(r);
    }
    let r = place(DVec2::new(10.0, 0.0), "L3", bounds, area, &taken).unwrap();
    assert_eq!((r.right(), r.y), (area.right(), area.bottom() - 1));
}

#[test]
fn the_top_view_of_whitted_frames_the_camera_and_the_spheres_not_the_sky() {
    let world = Arc::new(World::new(raystep::builtin::whitted().unwrap()));
    let mut a = App::new(
        world.clone(),
        "whitted".into(),
        300,
        TraceOptions::default(),
        Theme::new(ColorMode::Truecolor),
        Some((170, 100)),
    );
    update(&mut a, Msg::Resize(80, 24));
    settle(&mut a);
    type_keys(&mut a, "\n");
    settle(&mut a);
    type_keys(&mut a, "v");
    settle(&mut a);
    let s = screen(&a);
    // The camera's label is in the pane (it was out of the frame), so are both lights.
    let right: String = s
        .lines()
        .map(|l| l.chars().skip(38).collect::<String>() + "\n")
        .collect();
    assert!(right.contains("Scene: top"), "{s}");
    let pane: String = right
        .lines()
        .skip_while(|l| !l.contains("Scene: top"))
        .skip(1)
        // Not the legend on the bottom border ("L light C camera ...").
        .filter(|l| !l.contains("camera"))
        .collect::<Vec<_>>()
        .join("\n");
    assert!(pane.contains('C'), "{pane}");
    assert!(pane.contains("L1") && pane.contains("L2"), "{pane}");
    assert!(pane.contains("▶0"), "{pane}");
    insta::assert_snapshot!("whitted_top_80x24", s);
}

#[test]
fn mono_outlines_the_mirror_and_glass_spheres_at_80x24_and_120x40() {
    for (w, h) in [(80, 24), (120, 40)] {
        let s = mono_outlined_screen(w, h);
        insta::assert_snapshot!(format!("whitted_mono_{w}x{h}"), s);
    }
}

/// The whitted scene in mono at `w x h`, after checking its spheres' outlines.
fn mono_outlined_screen(w: u16, h: u16) -> String {
    // In mono the mirror sphere shows the sky and the floor it reflects at about their own
    // brightness, and vanishes into them; its outline must show it: a full line just inside
    // its silhouette and a black one just outside, whatever lies there (sky, floor, the other
    // sphere), all the way round.
    let world = Arc::new(World::new(raystep::builtin::whitted().unwrap()));
    let mut a = App::new(
        world.clone(),
        "whitted".into(),
        300,
        TraceOptions::default(),
        Theme::new(ColorMode::Mono),
        None,
    );
    update(&mut a, Msg::Resize(w, h));
    settle(&mut a);
    let s = screen(&a);
    let grid: Vec<Vec<char>> = s.lines().map(|l| l.chars().collect()).collect();
    let (rect, pw, ph) = a.view.preview_image.unwrap();
    // The objects the render found, on the cells' quadrants: cast for the mono picture, which
    // is rendered twice as fine each way.
    let img = a.preview.image.as_ref().unwrap();
    assert_eq!(img.image.width, 2 * pw);
    let objects = img
        .objects
        .as_deref()
        .expect("a mono render finds its objects");
    // The sky sphere around the camera is a backdrop, not outlined; the floor's squares neither.
    assert_eq!(&objects.outlined[..4], &[false, true, true, false]);
    let (qw, qh) = (2 * rect.width as u32, 2 * rect.height as u32);
    let ids = objects.quadrants(pw, ph, qw, qh);
    // The ink of quadrant (qx, qy) as drawn, or None under a mark (X, R, ...).
    let ink = |qx: u32, qy: u32| {
        let c = grid[(rect.y as u32 + qy / 2) as usize][(rect.x as u32 + qx / 2) as usize];
        raystep::palette::mono_ink(c).map(|q| q[(2 * (qy % 2) + qx % 2) as usize])
    };
    for (object, name) in [(1u32, "mirror"), (2, "glass")] {
        // Each quadrant of the sphere with a neighbour of another object, by the side it faces.
        let (mut edge, mut right) = ([0; 4], [0; 4]);
        for qy in 0..qh {
            for qx in 0..qw {
                if ids.id(qx, qy) != Some(object) {
                    continue;
                }
                let sides = [
                    (qx.wrapping_sub(1), qy),
                    (qx + 1, qy),
                    (qx, qy.wrapping_sub(1)),
                    (qx, qy + 1),
                ];
                for (side, (x, y)) in sides.into_iter().enumerate() {
                    if x >= qw || y >= qh || ids.id(x, y) == Some(object) {
                        continue;
                    }
                    let (Some(inside), Some(outside)) = (ink(qx, qy), ink(x, y)) else {
                        continue;
                    };
                    edge[side] += 1;
                    // Where the two spheres touch, the quadrant across is the other one's own
                    // outline, full: the black line gives way to it, the edge still shows.
                    let other_ring = ids.on_outline(x, y);
                    right[side] += usize::from(inside == 1.0 && (outside == 0.0 || other_ring));
                }
            }
        }
        println!("{w}x{h} {name}: {right:?} of {edge:?} edge quadrants (left, right, top, bottom)");
        for side in 0..4 {
            assert!(edge[side] >= 3, "{name}: {edge:?}");
            assert!(
                right[side] * 10 >= edge[side] * 9,
                "{name} side {side}: {right:?} of {edge:?}\n{s}"
            );
        }
    }
    s
}
