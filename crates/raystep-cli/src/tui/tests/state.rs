//! The state machine: cursor, stepping, toggles, help, quit, mouse, export, stale renders.

use super::*;

#[test]
fn starts_at_the_image_centre_without_a_tree() {
    let a = app();
    assert_eq!((a.width, a.height), (80, 60));
    assert_eq!(a.cursor, (40, 30));
    assert!(a.traced.is_none());
    assert_eq!(a.mode, Mode::Normal);
    assert!(
        a.preview.image.is_some(),
        "the test helper rendered the preview"
    );
}

#[test]
fn arrows_and_hjkl_move_one_pixel() {
    let mut a = app();
    press(&mut a, KeyCode::Left);
    assert_eq!(a.cursor, (39, 30));
    type_keys(&mut a, "l");
    type_keys(&mut a, "l");
    assert_eq!(a.cursor, (41, 30));
    press(&mut a, KeyCode::Up);
    type_keys(&mut a, "k");
    assert_eq!(a.cursor, (41, 28));
    type_keys(&mut a, "j");
    press(&mut a, KeyCode::Down);
    press(&mut a, KeyCode::Down);
    assert_eq!(a.cursor, (41, 31));
}

#[test]
fn shift_moves_ten() {
    let mut a = app();
    type_keys(&mut a, "L");
    assert_eq!(a.cursor, (50, 30));
    type_keys(&mut a, "J");
    assert_eq!(a.cursor, (50, 40));
    update(&mut a, key_event(KeyCode::Left, KeyModifiers::SHIFT));
    assert_eq!(a.cursor, (40, 40));
    update(&mut a, key_event(KeyCode::Up, KeyModifiers::SHIFT));
    assert_eq!(a.cursor, (40, 30));
    type_keys(&mut a, "HK");
    assert_eq!(a.cursor, (30, 20));
}

#[test]
fn cursor_clamps_at_the_edges() {
    let mut a = app();
    type_keys(&mut a, &"H".repeat(10));
    assert_eq!(a.cursor.0, 0);
    type_keys(&mut a, "h");
    assert_eq!(a.cursor.0, 0);
    type_keys(&mut a, &"K".repeat(10));
    assert_eq!(a.cursor, (0, 0));
    type_keys(&mut a, &"L".repeat(20));
    type_keys(&mut a, "l");
    assert_eq!(a.cursor.0, W - 1);
    type_keys(&mut a, &"J".repeat(20));
    type_keys(&mut a, "j");
    assert_eq!(a.cursor, (79, 59));
}

#[test]
fn enter_traces_the_cursor_pixel_like_raystep_tree() {
    let mut a = app();
    type_keys(&mut a, "LJ\n");
    let t = a.traced.as_ref().expect("Enter traces");
    assert_eq!((t.tree.x, t.tree.y), (50, 40));
    assert_eq!(t.step, 0);
    // The same tree as the headless dump at the same width.
    let s = raystep::render::RenderSettings::for_width(&a.world, W, TraceOptions::default());
    let direct = raystep::tree::record_pixel(&a.world, &s, 50, 40);
    assert_eq!(
        raystep::tree::to_text(&a.world, &t.tree),
        raystep::tree::to_text(&a.world, &direct)
    );
    // `t` traces too.
    type_keys(&mut a, "ht");
    assert_eq!(a.traced.as_ref().unwrap().tree.x, 49);
}

#[test]
fn stepping_follows_evaluation_order_and_clamps() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    let n = a
        .traced
        .as_ref()
        .expect("--pixel traces at start")
        .tree
        .nodes
        .len();
    assert!(n > 5);
    assert_eq!(current_id(&a), "0");
    type_keys(&mut a, "p");
    assert_eq!(current_id(&a), "0", "no step before the first");
    type_keys(&mut a, "n");
    assert_eq!(current_id(&a), "0.L1");
    type_keys(&mut a, " ");
    assert_eq!(current_id(&a), "0.L2");
    type_keys(&mut a, "n");
    assert_eq!(current_id(&a), "0.R");
    type_keys(&mut a, "n");
    assert_eq!(current_id(&a), "0.T");
    type_keys(&mut a, "p");
    assert_eq!(current_id(&a), "0.R");
    press(&mut a, KeyCode::Backspace);
    assert_eq!(current_id(&a), "0.L2");
    type_keys(&mut a, "G");
    assert_eq!(a.traced.as_ref().unwrap().step, n - 1);
    type_keys(&mut a, "n");
    assert_eq!(
        a.traced.as_ref().unwrap().step,
        n - 1,
        "no step after the last"
    );
    press(&mut a, KeyCode::Home);
    assert_eq!(a.traced.as_ref().unwrap().step, 0);
}

#[test]
fn toggles_change_the_options_and_request_a_render() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    let g0 = a.preview.generation;
    type Check = fn(&TraceOptions) -> bool;
    let cases: &[(&str, Check)] = &[
        ("s", |o| !o.shadows),
        ("r", |o| !o.reflections),
        ("f", |o| !o.refractions),
        ("a", |o| !o.transparent_shadows),
        ("+", |o| o.max_depth == 4),
        ("-", |o| o.max_depth == 3),
    ];
    let mut g = g0;
    for (k, check) in cases {
        let before = a.opts;
        type_keys(&mut a, k);
        assert!(check(&a.opts), "key {k}: {:?}", a.opts);
        if *k != "-" {
            assert_ne!(before, a.opts, "key {k} changed nothing");
        }
        let effects = a.take_effects();
        g += 1;
        assert_eq!(
            a.preview.generation, g,
            "key {k} requests a new render generation"
        );
        assert!(a.preview.rendering);
        let want = Effect::Render {
            generation: g,
            settings: raystep::render::RenderSettings {
                opts: a.opts,
                ..preview_settings(&a)
            },
            objects: false,
        };
        assert_eq!(effects, vec![want], "key {k}");
        // The traced pixel follows the options.
        assert_eq!(a.traced.as_ref().unwrap().tree.settings.opts, a.opts);
    }
}

fn preview_settings(a: &App) -> raystep::render::RenderSettings {
    let (w, h) = a.preview.requested.unwrap();
    raystep::render::RenderSettings {
        width: w,
        height: h,
        opts: a.opts,
    }
}

#[test]
fn refraction_off_removes_refracted_rays_from_the_tree() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    let has = |a: &App, k| {
        a.traced
            .as_ref()
            .unwrap()
            .tree
            .nodes
            .iter()
            .any(|n| n.start.kind == k)
    };
    assert!(has(&a, RayKind::Refracted));
    type_keys(&mut a, "f");
    assert!(!has(&a, RayKind::Refracted));
    type_keys(&mut a, "s");
    assert!(!has(&a, RayKind::Shadow));
    type_keys(&mut a, "r");
    assert_eq!(
        a.traced.as_ref().unwrap().tree.nodes.len(),
        1,
        "only the primary ray is left"
    );
}

#[test]
fn retrace_keeps_the_selected_node() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    step_to_kind(&mut a, RayKind::Refracted);
    assert_eq!(current_id(&a), "0.T");
    type_keys(&mut a, "s");
    assert_eq!(
        current_id(&a),
        "0.T",
        "the same node after shadows went off"
    );
}

#[test]
fn depth_stays_in_range() {
    let mut a = app();
    type_keys(&mut a, "----");
    assert_eq!(a.opts.max_depth, 0);
    let g = a.preview.generation;
    type_keys(&mut a, "-");
    assert_eq!(a.opts.max_depth, 0);
    assert_eq!(a.preview.generation, g, "no re-render when nothing changed");
    type_keys(&mut a, "==");
    assert_eq!(a.opts.max_depth, 2, "= is + without Shift");
}

#[test]
fn epsilon_cycles_course_zero_auto() {
    let mut a = app();
    assert_eq!(a.opts.epsilon, EpsilonPolicy::Course);
    type_keys(&mut a, "E");
    assert_eq!(a.opts.epsilon, EpsilonPolicy::Zero);
    type_keys(&mut a, "E");
    assert_eq!(a.opts.epsilon, EpsilonPolicy::Auto);
    type_keys(&mut a, "E");
    assert_eq!(a.opts.epsilon, EpsilonPolicy::Course);
    assert_eq!(a.take_effects().len(), 3);
}

#[test]
fn help_opens_and_closes_and_swallows_other_keys() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    type_keys(&mut a, "?");
    assert_eq!(a.mode, Mode::Help);
    type_keys(&mut a, "nlLs");
    assert_eq!(current_id(&a), "0");
    assert_eq!(a.cursor, GLASS);
    assert!(a.opts.shadows);
    type_keys(&mut a, "?");
    assert_eq!(a.mode, Mode::Normal);
    type_keys(&mut a, "?");
    press(&mut a, KeyCode::Esc);
    assert_eq!(a.mode, Mode::Normal, "Esc closes the overlay first");
    assert!(!a.quit);
    press(&mut a, KeyCode::Esc);
    assert!(!a.quit, "Esc never quits");
    assert_eq!(
        a.message.as_deref(),
        Some(crate::tui::strings::ESC_DOES_NOT_QUIT)
    );
}

#[test]
fn q_and_ctrl_c_quit_but_c_does_not() {
    let mut a = app();
    type_keys(&mut a, "c");
    assert!(!a.quit);
    update(&mut a, key_event(KeyCode::Char('c'), KeyModifiers::CONTROL));
    assert!(a.quit);
    let mut b = app();
    type_keys(&mut b, "q");
    assert!(b.quit);
    let mut c = app();
    type_keys(&mut c, "?q");
    assert!(c.quit, "q quits from the help overlay too");
}

#[test]
fn unknown_keys_do_not_redraw() {
    let mut a = app();
    assert!(!update(
        &mut a,
        key_event(KeyCode::Char('x'), KeyModifiers::NONE)
    ));
    assert!(!update(
        &mut a,
        key_event(KeyCode::F(5), KeyModifiers::NONE)
    ));
    assert!(update(
        &mut a,
        key_event(KeyCode::Char('l'), KeyModifiers::NONE)
    ));
}

#[test]
fn stale_renders_are_ignored() {
    let mut a = app();
    type_keys(&mut a, "s");
    let first = a.take_effects();
    type_keys(&mut a, "s");
    let second = a.take_effects();
    let (
        Effect::Render {
            generation: g1,
            settings: s1,
            ..
        },
        Effect::Render { generation: g2, .. },
    ) = (&first[0], &second[0])
    else {
        panic!("renders requested")
    };
    assert!(g2 > g1);
    let old = a.preview.image.clone().unwrap();
    let r = render(&a.world, s1, None);
    let stale = PreviewImage {
        settings: *s1,
        image: r.image,
        counts: r.counts,
        elapsed: Duration::from_secs(9),
        objects: None,
    };
    assert!(!update(
        &mut a,
        Msg::RenderFinished {
            generation: *g1,
            image: stale
        }
    ));
    assert!(a.preview.rendering, "still waiting for the latest");
    assert_eq!(a.preview.image.as_ref().unwrap().elapsed, old.elapsed);
}

#[test]
fn resize_renders_again_only_when_the_preview_size_changes() {
    let mut a = app();
    let g = a.preview.generation;
    update(&mut a, Msg::Resize(80, 24));
    redraw(&mut a);
    assert_eq!(a.preview.generation, g);
    update(&mut a, Msg::Resize(120, 40));
    redraw(&mut a);
    assert_eq!(a.preview.generation, g + 1);
    let (w, h) = a.preview.requested.unwrap();
    assert!(w > 38 && h > 29, "{w}x{h}");
    update(&mut a, Msg::Resize(50, 12));
    redraw(&mut a);
    assert_eq!(
        a.preview.generation,
        g + 1,
        "nothing to render into when too small"
    );
    assert!(a.view.wanted_preview.is_none());
}

#[test]
fn preview_never_exceeds_the_chosen_width() {
    let a = app_with(ColorMode::Truecolor, None, (200, 60));
    let (w, h) = a.preview.requested.unwrap();
    assert_eq!(
        (w, h),
        (80, 60),
        "at most the image itself: the preview is the PNG"
    );
}

#[test]
fn mouse_click_picks_the_pixel_under_the_cell() {
    let mut a = app();
    let p = panes(&a);
    let (img, pw, ph) = ui::preview_image_rect(&a, &p).unwrap();
    let click = |col, row| {
        Msg::Mouse(MouseEvent {
            kind: MouseEventKind::Down(MouseButton::Left),
            column: col,
            row,
            modifiers: KeyModifiers::NONE,
        })
    };
    assert!(update(&mut a, click(img.x, img.y)));
    let first = a.cursor;
    assert_eq!(first, preview::cell_to_image(0, 0, W, 60, pw, ph));
    assert!(first.0 <= 2 && first.1 <= 2, "{first:?}");
    update(&mut a, click(img.right() - 1, img.bottom() - 1));
    assert!(a.cursor.0 >= W - 3 && a.cursor.1 >= 57, "{:?}", a.cursor);
    // The cursor's cell is the clicked one.
    let (px, py) = preview::to_preview(a.cursor.0, a.cursor.1, W, 60, pw, ph);
    assert_eq!(
        (px as u16, (py / 2) as u16),
        (img.width - 1, img.height - 1)
    );
    // A click outside the preview changes nothing.
    let before = a.cursor;
    assert!(!update(&mut a, click(p.status.x + 5, p.status.y)));
    assert_eq!(a.cursor, before);
}

#[test]
fn mouse_click_and_wheel_in_the_tree_select_steps() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    let p = panes(&a);
    let inner = inner(p.tree);
    let m = |kind, col, row| {
        Msg::Mouse(MouseEvent {
            kind,
            column: col,
            row,
            modifiers: KeyModifiers::NONE,
        })
    };
    update(
        &mut a,
        m(
            MouseEventKind::Down(MouseButton::Left),
            inner.x + 2,
            inner.y + 3,
        ),
    );
    assert_eq!(a.traced.as_ref().unwrap().step, 3);
    update(&mut a, m(MouseEventKind::ScrollDown, inner.x, inner.y));
    assert_eq!(a.traced.as_ref().unwrap().step, 4);
    update(&mut a, m(MouseEventKind::ScrollUp, inner.x, inner.y));
    update(&mut a, m(MouseEventKind::ScrollUp, inner.x, inner.y));
    assert_eq!(a.traced.as_ref().unwrap().step, 2);
}

#[test]
fn m_toggles_mouse_capture() {
    let mut a = app();
    assert!(a.mouse_capture);
    type_keys(&mut a, "m");
    assert!(!a.mouse_capture);
    assert_eq!(a.take_effects(), vec![Effect::MouseCapture(false)]);
    assert!(ui::status_text(&a, 200).contains("mouse capture off"));
    type_keys(&mut a, "m");
    assert_eq!(a.take_effects(), vec![Effect::MouseCapture(true)]);
}

#[test]
fn export_names_files_after_scene_and_pixel_and_writes_them() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    type_keys(&mut a, "e");
    // The prompt offers the current directory; Enter takes it.
    assert!(a.take_effects().is_empty(), "nothing before Enter");
    assert!(
        ui::prompt_text(&a, 80)
            .unwrap()
            .contains("export into directory: .█"),
        "{:?}",
        ui::prompt_text(&a, 80)
    );
    type_keys(&mut a, "\n");
    let effects = a.take_effects();
    let [
        Effect::Export {
            txt: Some((txt_path, tree)),
            png,
            marked,
            pixel,
            settings,
        },
    ] = effects.as_slice()
    else {
        panic!("one export with the tree: {effects:?}")
    };
    let here = std::path::Path::new(".");
    assert_eq!(txt_path, &here.join("raystep-t-50-30.txt"));
    assert_eq!(png, &here.join("raystep-t-50-30.png"));
    assert_eq!(marked, &here.join("raystep-t-50-30-marked.png"));
    assert_eq!(*pixel, GLASS);
    assert!(
        Arc::ptr_eq(tree, &a.traced.as_ref().unwrap().tree),
        "the tree shown"
    );
    assert_eq!(
        (settings.width, settings.height),
        (80, 60),
        "the PNG is at the chosen width, not the preview's"
    );
    // Carry it out in a scratch directory, as the export thread does.
    let dir = std::env::temp_dir().join(format!("raystep-tui-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let w = worker::Worker::spawn(a.world.clone(), || {});
    w.submit(Effect::Export {
        txt: Some((dir.join(txt_path), tree.clone())),
        png: dir.join(png),
        marked: dir.join(marked),
        pixel: *pixel,
        settings: *settings,
    });
    let Ok(Msg::ExportFinished(Ok(written))) = w.done.recv_timeout(Duration::from_secs(120)) else {
        panic!("the export finishes")
    };
    assert_eq!(written.len(), 3);
    // The marked copy differs from the image only on a ring around the pixel (radius 3 to 5).
    let plain = raystep::imageio::read_png(&dir.join(png)).unwrap();
    let ring = raystep::imageio::read_png(&dir.join(marked)).unwrap();
    for y in 0..plain.height {
        for x in 0..plain.width {
            let (dx, dy) = (x as i64 - GLASS.0 as i64, y as i64 - GLASS.1 as i64);
            let r2 = dx * dx + dy * dy;
            if !(9..=25).contains(&r2) {
                assert_eq!(plain.get(x, y), ring.get(x, y), "{x},{y}");
            }
        }
    }
    assert_eq!(ring.get(GLASS.0 + 4, GLASS.1), [255, 0, 0], "the red ring");
    let text = std::fs::read_to_string(dir.join(txt_path)).unwrap();
    assert!(text.starts_with("raytree v1\n"));
    assert_eq!(text, raystep::tree::to_text(&a.world, tree));
    let img = raystep::imageio::read_png(&dir.join(png)).unwrap();
    assert_eq!((img.width, img.height), (80, 60));
    std::fs::remove_dir_all(&dir).unwrap();
    update(&mut a, Msg::ExportFinished(Ok(written.clone())));
    let status = ui::status_text(&a, 300);
    assert!(
        status.contains(&format!("wrote {}, .png, -marked.png", written[0])),
        "the status bar shows the paths: {status}"
    );
    // The next key clears the message.
    type_keys(&mut a, "l");
    assert!(a.message.is_none());
}

#[cfg(unix)]
#[test]
fn export_never_writes_through_a_link_named_like_it() {
    let a = app();
    let dir = std::env::temp_dir().join(format!("raystep-tui-export-link-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Someone who guessed the export's name left a link to a file of the user's.
    let victim = dir.join("notes.txt");
    std::fs::write(&victim, "precious").unwrap();
    let txt = dir.join("raystep-t-50-30.txt");
    std::os::unix::fs::symlink(&victim, &txt).unwrap();
    let settings = raystep::render::RenderSettings::for_width(&a.world, 8, TraceOptions::default());
    let png = dir.join("raystep-t-50-30.png");
    let err = worker::export(
        &a.world,
        Some(&(txt.clone(), "raytree v1\n".into())),
        (&png, &dir.join("m.png"), (0, 0)),
        &settings,
    )
    .unwrap_err();
    assert!(err.contains("is a symbolic link"), "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert!(
        std::fs::symlink_metadata(&txt)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(!png.exists(), "the export stops at the first refusal");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_without_a_tree_writes_only_the_png() {
    let mut a = app();
    type_keys(&mut a, "e\n");
    let effects = a.take_effects();
    assert!(
        matches!(effects.as_slice(), [Effect::Export { txt: None, .. }]),
        "{effects:?}"
    );
}

#[test]
fn tab_switches_the_side_pane_in_the_small_layout() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    let p = panes(&a);
    assert!(p.compact && p.detail.is_some() && p.diagram.is_none());
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Diagram);
    let p = panes(&a);
    assert!(p.detail.is_none() && p.diagram.is_some());
    update(&mut a, Msg::Resize(120, 40));
    redraw(&mut a);
    let p = panes(&a);
    assert!(
        !p.compact && p.detail.is_some() && p.diagram.is_some(),
        "the large layout shows both"
    );
}

#[test]
fn tab_in_the_large_layout_says_every_pane_is_shown() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (120, 40));
    press(&mut a, KeyCode::Tab);
    assert_eq!(
        a.side,
        Side::Detail,
        "nothing to switch: both panes are on screen"
    );
    assert_eq!(
        a.message.as_deref(),
        Some(crate::tui::strings::ALL_PANES_SHOWN)
    );
    let mut l = lesson_app("tir", (120, 40));
    let side = l.side;
    press(&mut l, KeyCode::Tab);
    assert_eq!(l.side, side);
    assert_eq!(
        l.message.as_deref(),
        Some(crate::tui::strings::ALL_PANES_SHOWN)
    );
}

#[test]
fn status_bar_shows_pixel_in_both_conventions_and_the_options() {
    let mut a = app();
    type_keys(&mut a, "LJ");
    let s = ui::status_text(&a, 200);
    assert!(s.contains("pixel 50,40 (course 50,19)"), "{s}");
    assert!(s.contains("depth 3"), "{s}");
    assert!(s.contains("shadows on refl on refr on tshadows on"), "{s}");
    assert!(s.contains("eps course"), "{s}");
    type_keys(&mut a, "sE");
    let s = ui::status_text(&a, 200);
    assert!(s.contains("shadows off") && s.contains("eps zero"), "{s}");
    let narrow = ui::status_text(&a, 60);
    assert!(
        narrow.chars().count() <= 60 && narrow.contains("s- r+ f+ a+"),
        "{narrow}"
    );
}

#[test]
fn status_bar_messages_and_mouse_state_are_not_dropped_at_80_columns() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    let paths = vec![
        "raystep-whitted-150-112.txt".to_string(),
        "raystep-whitted-150-112.png".to_string(),
    ];
    update(&mut a, Msg::ExportFinished(Ok(paths.clone())));
    let s = ui::status_text(&a, 80);
    assert!(
        s.chars().count() <= 80 && s.contains(&format!("wrote {}, .png", paths[0])),
        "{s}"
    );
    // Narrower than the message: cut, never dropped.
    let narrow = ui::status_text(&a, 40);
    assert!(
        narrow.chars().count() <= 40 && narrow.contains("wrote raystep-whitted"),
        "{narrow}"
    );
    type_keys(&mut a, "m");
    let s = ui::status_text(&a, 80);
    assert!(s.contains(crate::tui::strings::MOUSE_OFF), "{s}");
    // Once the message is gone, the state stays on the bar.
    type_keys(&mut a, "l");
    let s = ui::status_text(&a, 80);
    assert!(s.contains("mouse off") && s.chars().count() <= 80, "{s}");
}

#[test]
fn every_action_has_a_binding_and_no_key_is_bound_twice() {
    use std::collections::HashSet;
    let mut seen = HashSet::new();
    for b in BINDINGS {
        for k in b.keys {
            assert!(seen.insert(format!("{k:?}")), "{k:?} bound twice");
        }
    }
    let actions: HashSet<String> = BINDINGS.iter().map(|b| format!("{:?}", b.action)).collect();
    for a in [
        Action::Trace,
        Action::Next,
        Action::Prev,
        Action::Help,
        Action::Quit,
        Action::Export,
        Action::ToggleMouse,
    ] {
        assert!(actions.contains(&format!("{a:?}")));
    }
    assert_eq!(
        keys::action_in(
            &KeyEvent::new(KeyCode::Char('H'), KeyModifiers::SHIFT),
            false
        ),
        Some(Action::Left10)
    );
    assert_eq!(
        keys::action_in(&KeyEvent::new(KeyCode::Left, KeyModifiers::SHIFT), false),
        Some(Action::Left10)
    );
    assert_eq!(
        keys::action_in(&KeyEvent::new(KeyCode::Left, KeyModifiers::NONE), false),
        Some(Action::Left)
    );
    assert_eq!(
        keys::action_in(
            &KeyEvent::new(KeyCode::Char('?'), KeyModifiers::SHIFT),
            false
        ),
        Some(Action::Help)
    );
}

#[test]
fn the_last_nodes_detail_opens_at_its_header() {
    // `raystep step -r 5 --pixel 170,100`, then G: the detail pane starts at the node's
    // heading, not scrolled past it.
    let world = Arc::new(World::new(raystep::builtin::whitted().unwrap()));
    let opts = TraceOptions {
        max_depth: 5,
        ..TraceOptions::default()
    };
    let mut a = App::new(
        world,
        "whitted".into(),
        300,
        opts,
        Theme::new(ColorMode::Truecolor),
        Some((170, 100)),
    );
    update(&mut a, Msg::Resize(80, 24));
    settle(&mut a);
    type_keys(&mut a, "]]]");
    assert!(a.detail_scroll > 0);
    type_keys(&mut a, "G");
    let t = a.traced.as_ref().unwrap();
    assert_eq!(t.step, t.tree.nodes.len() - 1);
    assert_eq!(a.detail_scroll, 0);
    let s = screen(&a);
    let id = &t.tree.nodes[t.step].id;
    let detail_top = s.lines().nth(p_detail_row(&a)).unwrap().to_string();
    assert!(detail_top.contains(&format!("{id} ")), "{s}");
}

/// The first row inside the node pane.
fn p_detail_row(a: &App) -> usize {
    inner(panes(a).detail.unwrap()).y as usize
}

#[test]
fn g_goes_to_a_typed_pixel_and_refuses_bad_input_with_a_reason() {
    let mut a = app_with(ColorMode::Truecolor, None, (80, 24));
    type_keys(&mut a, "g");
    assert!(a.prompt.is_some());
    // Keys go to the prompt, not the key map ('q' does not quit, 'l' does not move).
    type_keys(&mut a, "ql");
    assert!(!a.quit);
    assert_eq!(a.prompt.as_ref().unwrap().text, "ql");
    press(&mut a, KeyCode::Backspace);
    press(&mut a, KeyCode::Backspace);
    type_keys(&mut a, "80,3\n");
    let err = a.prompt.as_ref().unwrap().error.clone().unwrap();
    assert_eq!(err, "80,3 is outside the 80x60 image (x < 80, y < 60)");
    for _ in 0..4 {
        press(&mut a, KeyCode::Backspace);
    }
    type_keys(&mut a, "12, 45\n");
    assert!(a.prompt.is_none());
    assert_eq!(a.cursor, (12, 45));
    assert_eq!(
        a.traced.as_ref().map(|t| (t.tree.x, t.tree.y)),
        Some((12, 45))
    );
    // Ctrl+C quits from a prompt too.
    type_keys(&mut a, "g");
    update(&mut a, key_event(KeyCode::Char('c'), KeyModifiers::CONTROL));
    assert!(a.quit);
    assert_eq!(
        crate::tui::app::parse_pixel("1;2", 80, 60),
        Err(crate::tui::strings::PIXEL_SYNTAX.to_string())
    );
    assert_eq!(
        crate::tui::app::parse_pixel(" 79 59 ", 80, 60),
        Ok((79, 59))
    );
}

#[test]
fn export_asks_where_and_refuses_a_missing_directory() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    a.export_dir = "/no/such/dir".into();
    type_keys(&mut a, "e");
    assert_eq!(a.prompt.as_ref().unwrap().text, "/no/such/dir");
    type_keys(&mut a, "\n");
    assert!(a.take_effects().is_empty());
    assert_eq!(
        a.prompt.as_ref().unwrap().error.as_deref(),
        Some("no such directory: /no/such/dir")
    );
    // Edited to an existing one: the export goes there.
    let dir = std::env::temp_dir();
    a.prompt.as_mut().unwrap().text = dir.display().to_string();
    type_keys(&mut a, "\n");
    let effects = a.take_effects();
    let [Effect::Export { png, .. }] = effects.as_slice() else {
        panic!("{effects:?}")
    };
    assert_eq!(png, &dir.join("raystep-t-50-30.png"));
    assert_eq!(a.export_dir, dir, "the next export offers it again");
}

#[test]
fn export_refuses_to_write_over_the_scenes_input_files() {
    let dir = std::env::temp_dir().join(format!("raystep-tui-export-input-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene_file = dir.join("raystep-t-50-30.png");
    std::fs::write(&scene_file, "not really a scene").unwrap();
    let mut scene = raystep::parse::parse_scene(SCENE, "t.ray", None).unwrap();
    scene.input_files = vec![scene_file.clone()];
    let world = World::new(scene);
    let settings = RenderSettings::for_width(&world, 8, TraceOptions::default());
    let err = worker::export(
        &world,
        None,
        (&scene_file, &dir.join("m.png"), (1, 1)),
        &settings,
    )
    .unwrap_err();
    assert!(err.contains("is an input of the scene"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&scene_file).unwrap(),
        "not really a scene"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn t_cycles_the_threshold_and_the_status_bar_shows_it() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (120, 40));
    assert!(!ui::status_text(&a, 200).contains("thresh"));
    type_keys(&mut a, "T");
    assert_eq!(a.opts.threshold, 0.001);
    assert!(ui::status_text(&a, 200).contains("thresh 0.001"));
    type_keys(&mut a, "TT");
    assert_eq!(a.opts.threshold, 0.1);
    type_keys(&mut a, "T");
    assert_eq!(a.opts.threshold, 0.0);
    assert!(!ui::status_text(&a, 200).contains("thresh"));
    assert!(ui::status_text(&a, 200).contains("truecolor"));
    assert!(!ui::status_text(&a, 200).contains("truecolor colour"));
}
