//! The event loop on `TestBackend` with a scripted event source; the worker threads.

use super::*;

#[test]
fn event_loop_runs_on_test_backend_until_q() {
    let mut a = App::new(
        world(),
        "t.ray".into(),
        W,
        TraceOptions::default(),
        Theme::new(ColorMode::Mono),
        None,
    );
    let w = worker::Worker::spawn(a.world.clone(), || {});
    let mut terminal = Terminal::new(TestBackend::new(80, 24)).unwrap();
    let key = |c| Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE));
    // `None` ends a batch of events: the loop draws in between.
    let enter = Event::Key(KeyEvent::new(KeyCode::Enter, KeyModifiers::NONE));
    let mut script = vec![
        Some(key('l')),
        None,
        Some(enter),
        None,
        Some(key('n')),
        None,
        Some(key('q')),
    ]
    .into_iter();
    let mut calls = 0;
    crate::tui::event_loop(&mut terminal, &mut a, &w, |_| {
        calls += 1;
        // Let the first preview render arrive before the script runs on; pause at each batch's
        // end, as a user would, so that the tree asked for has arrived.
        if calls < 3 {
            std::thread::sleep(Duration::from_millis(100));
            return Ok(None);
        }
        let next = script.next().flatten();
        if next.is_none() {
            std::thread::sleep(Duration::from_millis(100));
        }
        Ok(next.map(crate::tui::Input::Event))
    })
    .unwrap();
    assert!(a.quit);
    assert_eq!(current_id(&a), "0.L1");
    let text = buffer_text(terminal.backend().buffer());
    assert!(text.contains("pixel 41,30"), "{text}");
}

#[test]
fn a_newer_preview_cancels_the_stale_one_and_nothing_is_lost() {
    let world = world();
    let w = worker::Worker::spawn(world.clone(), || {});
    let settings =
        |width| raystep::render::RenderSettings::for_width(&world, width, TraceOptions::default());
    let dir = std::env::temp_dir().join(format!("raystep-cancel-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("export.png");
    // A large preview, then at once a small one and an export: the large one is stale.
    w.submit(Effect::Render {
        generation: 1,
        settings: settings(1200),
        objects: false,
    });
    w.submit(Effect::Render {
        generation: 2,
        settings: settings(30),
        objects: false,
    });
    w.submit(Effect::Export {
        txt: None,
        png: png.clone(),
        marked: png.with_extension("marked.png"),
        pixel: (1, 1),
        settings: settings(20),
    });
    let mut seen = Vec::new();
    let mut exported = false;
    while !(seen.contains(&2) && exported) {
        match w.done.recv_timeout(Duration::from_secs(120)).unwrap() {
            Msg::RenderFinished { generation, image } => {
                if generation == 2 {
                    assert_eq!(image.image, render(&world, &settings(30), None).image);
                }
                seen.push(generation);
            }
            Msg::ExportFinished(r) => {
                r.unwrap();
                exported = true;
            }
            _ => {}
        }
    }
    // The stale preview never arrives after the newer one.
    assert_eq!(seen.last(), Some(&2), "{seen:?}");
    assert!(png.exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn tree_lines_give_way_indentation_then_id_but_keep_kind_and_summary() {
    // Fits: as before (two columns a level).
    assert_eq!(
        ui::tree_line("▶ ", 4, "0.R.L1", "shadow", "reached light", 40),
        "▶     0.R.L1 shadow reached light"
    );
    // A long summary alone changes nothing: the pane cuts it.
    let long = "reached light, attenuation (1.000000 1.000000 1.000000)";
    assert_eq!(
        ui::tree_line("  ", 4, "0.T.L1", "shadow", long, 40),
        format!("      0.T.L1 shadow {long}")
    );
    // Too deep: the indentation shrinks to a quarter of the width, then the id keeps its last
    // segments behind an ellipsis, until the kind and 12 columns of the summary fit.
    let id = "0.R.R.R.R.R.R.R.R.R.R.L1";
    let l = ui::tree_line("  ", 22, id, "shadow", "blocked by box#1", 36);
    assert!(
        l.starts_with(&" ".repeat(2 + 9)),
        "indent capped at 36 / 4: {l:?}"
    );
    assert!(
        l.contains("…R.") && l.contains("R.L1 shadow blocked") && !l.contains(id),
        "{l:?}"
    );
    let kind_end = l.find(" blocked").unwrap();
    assert!(l[..kind_end].chars().count() + 13 <= 36, "{l:?}");
    // Two segments are the least kept (the line is then cut by the pane, not here).
    let l = ui::tree_line("  ", 0, id, "shadow", "blocked", 10);
    assert_eq!(l, "  …R.L1 shadow blocked");
    // One column a level once two would take more than a quarter of the pane.
    assert_eq!(ui::indent_unit(4, 36), 2);
    assert_eq!(ui::indent_unit(5, 36), 1);
}

#[test]
fn a_deep_tree_shows_each_rays_kind_on_a_narrow_pane() {
    // Two facing mirrors at depth 12: the chain leaves the slabs after ten reflections, its ids
    // grow to 0.R.R.R.R.R.R.R.R.R.R.L1 and, indented two columns a level, pushed the kind off a
    // 60-column screen's tree pane.
    let path = concat!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../.."),
        "/scenes/tests/mirror_chain.ray"
    );
    let world = Arc::new(World::new(
        raystep::parse::load_scene(std::path::Path::new(path)).unwrap(),
    ));
    let opts = TraceOptions {
        max_depth: 12,
        ..TraceOptions::default()
    };
    let mut app = App::new(
        world,
        "mirror_chain.ray".into(),
        20,
        opts,
        Theme::new(ColorMode::Mono),
        Some((10, 9)),
    );
    update(&mut app, Msg::Resize(60, 16));
    redraw(&mut app);
    settle(&mut app);
    type_keys(&mut app, "\n");
    settle(&mut app);
    let t = app.traced.as_ref().expect("traced");
    let deepest = t.tree.nodes.iter().map(|n| n.id.matches('.').count()).max();
    assert!(deepest >= Some(9), "{deepest:?}");
    // Step to the deepest reflected ray, so that the pane shows the end of the chain.
    type_keys(&mut app, "G");
    let s = screen(&app);
    // The tree pane's rows: between its title and its bottom border (the ray counts), right of
    // the preview.
    let rows: Vec<&str> = s
        .lines()
        .skip_while(|l| !l.contains("Ray tree of"))
        .skip(1)
        .take_while(|l| !l.contains(" prim "))
        .filter_map(|l| l.split_once("││").map(|(_, tree)| tree))
        .collect();
    assert!(!rows.is_empty(), "no tree rows on screen:\n{s}");
    for r in &rows {
        assert!(
            ["reflected", "shadow", "primary"]
                .iter()
                .any(|k| r.contains(k)),
            "a tree row without its kind: {r:?}\n{s}"
        );
    }
}

#[test]
fn the_worker_refuses_an_exploding_tree_and_a_newer_preview_cancels_an_endless_one() {
    let world = exploding_world();
    let w = worker::Worker::spawn(world.clone(), || {});
    let at = |width, depth| {
        RenderSettings::for_width(
            &world,
            width,
            TraceOptions {
                max_depth: depth,
                ..TraceOptions::default()
            },
        )
    };
    // About 1.5^40 rays a pixel: this preview would take days. A newer request cancels it within
    // a ray, not only at its next band of rows.
    w.submit(Effect::Render {
        generation: 1,
        settings: at(40, 40),
        objects: false,
    });
    w.trace(TraceRequest {
        generation: 1,
        x: 20,
        y: 15,
        settings: at(40, 64),
    });
    // Let the endless render start before it is made stale.
    std::thread::sleep(Duration::from_millis(200));
    w.submit(Effect::Render {
        generation: 2,
        settings: at(20, 3),
        objects: false,
    });
    let (mut rendered, mut refused) = (false, false);
    while !(rendered && refused) {
        match w.done.recv_timeout(Duration::from_secs(120)) {
            Ok(Msg::RenderFinished { generation, image }) => {
                assert_eq!(generation, 2, "the stale preview never finishes");
                assert_eq!(image.image, render(&world, &at(20, 3), None).image);
                rendered = true;
            }
            Ok(Msg::TraceFinished { generation, result }) => {
                assert_eq!(generation, 1);
                assert_eq!(result.err(), Some(Unrecorded::TooLarge));
                refused = true;
            }
            Ok(other) => panic!("{other:?}"),
            Err(e) => panic!("rendered {rendered}, refused {refused}: {e}"),
        }
    }
}

#[test]
fn a_newer_tree_request_replaces_the_one_being_traced() {
    let world = exploding_world();
    let w = worker::Worker::spawn(world.clone(), || {});
    let request = |generation, depth| TraceRequest {
        generation,
        x: 20,
        y: 15,
        settings: RenderSettings::for_width(
            &world,
            40,
            TraceOptions {
                max_depth: depth,
                ..TraceOptions::default()
            },
        ),
    };
    for g in 1..=5 {
        w.trace(request(g, 20 + g as u32));
    }
    w.trace(request(6, 2));
    // Every answer is of a request that was the newest when its trace began, and the last one
    // is the newest request's tree.
    loop {
        let Msg::TraceFinished { generation, result } =
            w.done.recv_timeout(Duration::from_secs(120)).unwrap()
        else {
            panic!("only trees were asked for")
        };
        if generation == 6 {
            let t = result.unwrap();
            assert_eq!(t.settings.opts.max_depth, 2);
            break;
        }
        assert_eq!(result.err(), Some(Unrecorded::TooLarge), "{generation}");
    }
    assert!(
        w.done.recv_timeout(Duration::from_millis(300)).is_err(),
        "nothing after the newest"
    );
}

/// Keypress-to-frame latency at 200x60, in process: `update` for the key, then the draw into a
/// `TestBackend` (what the event loop does before the terminal write), for a cursor move and for
/// `z`, in truecolor and 256 colours, on the Whitted scene at its default width. Prints medians
/// and ranges; asserts nothing about time (run with `--ignored --nocapture`).
#[test]
#[ignore]
fn measure_keypress_to_frame_at_200x60() {
    use std::time::Instant;
    let world = Arc::new(World::new(raystep::builtin::whitted().unwrap()));
    for mode in [ColorMode::Truecolor, ColorMode::Ansi256, ColorMode::Mono] {
        let mut a = App::new(
            world.clone(),
            "whitted".into(),
            300,
            TraceOptions::default(),
            Theme::new(mode),
            Some((150, 112)),
        );
        update(&mut a, Msg::Resize(200, 60));
        settle(&mut a);
        let mut terminal = Terminal::new(TestBackend::new(200, 60)).unwrap();
        let mut frame = |a: &mut App, code: KeyCode| {
            let t = Instant::now();
            update(a, key_event(code, KeyModifiers::NONE));
            let mut view = None;
            terminal
                .draw(|f| view = Some(ui::draw(a, f.area(), f.buffer_mut())))
                .unwrap();
            a.drawn(view.unwrap());
            t.elapsed()
        };
        // Warm up (the first draw quantizes the preview in 256 colours).
        frame(&mut a, KeyCode::Right);
        let mut moves: Vec<f64> = (0..40)
            .map(|k| {
                let code = if k % 2 == 0 {
                    KeyCode::Left
                } else {
                    KeyCode::Right
                };
                frame(&mut a, code).as_secs_f64() * 1e3
            })
            .collect();
        let mut zs = Vec::new();
        let mut renders = Vec::new();
        for _ in 0..10 {
            // z: the frame shows the present layout at once (the old image scaled) ...
            zs.push(frame(&mut a, KeyCode::Char('z')).as_secs_f64() * 1e3);
            // ... and the preview of the new size follows from the worker: its render time.
            let t = Instant::now();
            settle(&mut a);
            renders.push(t.elapsed().as_secs_f64() * 1e3);
            frame(&mut a, KeyCode::Char('z'));
            settle(&mut a);
        }
        let stat = |v: &mut Vec<f64>| {
            v.sort_by(|x, y| x.total_cmp(y));
            (v[v.len() / 2], v[0], v[v.len() - 1])
        };
        let (m, lo, hi) = stat(&mut moves);
        let (zm, zlo, zhi) = stat(&mut zs);
        let (rm, rlo, rhi) = stat(&mut renders);
        println!(
            "{}: cursor move {m:.2} ms (range {lo:.2}-{hi:.2}); z frame {zm:.2} ms ({zlo:.2}-{zhi:.2}); z's full-screen preview render + redraw {rm:.1} ms ({rlo:.1}-{rhi:.1})",
            mode.name()
        );
    }
}
