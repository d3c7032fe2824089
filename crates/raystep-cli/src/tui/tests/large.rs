//! Trees too large to step through (traced off the UI thread) and exports too large to render.

use super::*;

/// `scenes/tests/exploding_tree.ray`: its tree grows about 1.5 times a level of depth.
pub(super) fn exploding_world() -> Arc<World> {
    let path = concat!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../.."),
        "/scenes/tests/exploding_tree.ray"
    );
    Arc::new(World::new(
        raystep::parse::load_scene(std::path::Path::new(path)).unwrap(),
    ))
}

/// The stepper on the exploding scene at `depth`, width 40, cursor on pixel 20,15. The previews
/// it asks for are dropped: at depth 40 one would take days.
fn exploding_app(depth: u32, size: (u16, u16), mode: ColorMode) -> App {
    let opts = TraceOptions {
        max_depth: depth,
        ..TraceOptions::default()
    };
    let mut a = App::new(
        exploding_world(),
        "exploding_tree.ray".into(),
        40,
        opts,
        Theme::new(mode),
        None,
    );
    update(&mut a, Msg::Resize(size.0, size.1));
    redraw(&mut a);
    a.take_effects();
    a.cursor = (20, 15);
    a
}

fn enter() -> Msg {
    key_event(KeyCode::Enter, KeyModifiers::NONE)
}

fn status_row(screen: &str) -> &str {
    let rows: Vec<&str> = screen.lines().collect();
    rows[rows.len() - 2]
}

#[test]
fn enter_only_asks_for_the_tree_and_q_quits_while_it_is_traced() {
    let mut a = exploding_app(40, (80, 24), ColorMode::Mono);
    // The key returns at once: the tree is traced by the worker, not in `update`.
    update(&mut a, enter());
    assert!(a.traced.is_none() && a.trace.pending);
    let r = a.take_trace_request().expect("a tree is asked for");
    assert_eq!((r.x, r.y, r.settings.opts.max_depth), (20, 15, 40));
    assert_eq!(a.take_trace_request(), None, "handed over once");
    assert!(screen(&a).contains("Tracing pixel 20,15…"));
    type_keys(&mut a, "q");
    assert!(a.quit);
}

#[test]
fn an_exploding_tree_is_refused_with_what_to_lower_and_lowering_the_depth_brings_it() {
    let mut a = exploding_app(40, (80, 24), ColorMode::Mono);
    update(&mut a, enter());
    let r = a.take_trace_request().unwrap();
    // The same limit as `raystep tree`.
    let result = worker::trace(&a.world, &r, None);
    assert_eq!(result.as_ref().err(), Some(&Unrecorded::TooLarge));
    update(
        &mut a,
        Msg::TraceFinished {
            generation: r.generation,
            result,
        },
    );
    assert!(a.traced.is_none() && !a.trace.pending);
    assert_eq!(a.trace.too_large, Some(40));
    let s = screen(&a);
    let status = status_row(&s);
    assert!(
        status.contains("tree of 20,15 too large (over 20000 rays at depth 40)")
            && status.contains("lower the depth with -"),
        "{s}"
    );
    assert!(s.contains("Over 20000 rays at depth 40"), "{s}");
    assert!(
        s.contains("Lower the depth (-)") && s.contains("--threshold"),
        "{s}"
    );
    update(&mut a, Msg::Resize(120, 40));
    redraw(&mut a);
    a.take_effects();
    assert!(screen(&a).contains(crate::tui::strings::NO_DIAGRAM_TOO_LARGE));
    update(&mut a, Msg::Resize(80, 24));
    redraw(&mut a);
    a.take_effects();
    // While another pixel is traced, the refusal is not shown for it.
    type_keys(&mut a, "l");
    update(&mut a, enter());
    let s = screen(&a);
    assert!(
        s.contains("Tracing pixel 21,15…") && !s.contains("Over 20000"),
        "{s}"
    );
    update(&mut a, key_event(KeyCode::Char('h'), KeyModifiers::NONE));
    type_keys(&mut a, "\n");
    assert_eq!(a.trace.too_large, Some(40));
    // Each `-` traces the pixel again one level lower: still too large down to depth 21.
    type_keys(&mut a, &"-".repeat(19));
    assert_eq!(a.opts.max_depth, 21);
    assert!(a.trace.too_large == Some(21) && a.traced.is_none());
    assert!(status_row(&screen(&a)).contains("at depth 21"));
    type_keys(&mut a, "-");
    let t = a.traced.as_ref().expect("the tree at depth 20 fits");
    // Counted by `raystep tree exploding_tree.ray --pixel 20,15 -w 40 -r 20 --format json`.
    assert_eq!(t.tree.nodes.len(), 17323);
    assert_eq!(a.trace.too_large, None);
    let s = screen(&a);
    assert!(
        s.contains("Ray tree of 20,15") && !s.contains("too large"),
        "{s}"
    );
    // It steps like any tree.
    type_keys(&mut a, "G");
    assert_eq!(a.traced.as_ref().unwrap().step, 17322);
}

#[test]
fn depth_up_to_64_never_traces_on_the_ui_thread_and_only_the_newest_request_counts() {
    let mut a = exploding_app(3, (80, 24), ColorMode::Mono);
    type_keys(&mut a, "\n");
    let small = a.traced.as_ref().expect("depth 3 traces").tree.nodes.len();
    assert!(small < 100, "{small}");
    for _ in 0..70 {
        update(&mut a, key_event(KeyCode::Char('+'), KeyModifiers::NONE));
    }
    assert_eq!(a.opts.max_depth, MAX_RECURSION);
    // Nothing was traced meanwhile: the old tree is shown until the new one arrives.
    assert_eq!(a.traced.as_ref().unwrap().tree.nodes.len(), small);
    assert!(a.trace.pending);
    assert!(screen(&a).contains("tracing…"));
    let r = a.take_trace_request().unwrap();
    assert_eq!(r.settings.opts.max_depth, 64);
    // A result of an older request is dropped.
    let stale = TraceRequest {
        generation: r.generation - 1,
        ..r.clone()
    };
    let old = worker::trace(&a.world, &stale, None);
    assert!(!update(
        &mut a,
        Msg::TraceFinished {
            generation: stale.generation,
            result: old
        }
    ));
    assert!(a.trace.pending);
    let result = worker::trace(&a.world, &r, None);
    update(
        &mut a,
        Msg::TraceFinished {
            generation: r.generation,
            result,
        },
    );
    assert!(a.trace.too_large == Some(64) && !a.trace.pending);
    assert!(status_row(&screen(&a)).contains("at depth 64"));
}

#[test]
fn an_export_larger_than_render_allows_is_refused_in_the_status_bar() {
    // 16384 wide is a valid stepper width (one pixel is traced at a time), but its image is
    // 16384x12288: more pixels than `raystep render` takes.
    let mut a = App::new(
        world(),
        "t.ray".into(),
        16384,
        TraceOptions::default(),
        Theme::new(ColorMode::Mono),
        None,
    );
    update(&mut a, Msg::Resize(120, 40));
    redraw(&mut a);
    a.take_effects();
    assert_eq!(a.height, 12288);
    type_keys(&mut a, "e\n");
    assert_eq!(a.take_effects(), vec![], "nothing is rendered");
    let m = a.message.clone().unwrap();
    assert!(
        m.starts_with("export failed: a 16384x12288 image is too large to render"),
        "{m}"
    );
    assert!(ui::status_text(&a, 120).contains("export failed"));
    // The stepper carries on.
    type_keys(&mut a, "l\n");
    assert!(a.message.is_none() && a.traced.is_some());
    // At the limit (8192x6144 is under 2^26 pixels) the export goes ahead.
    let mut b = App::new(
        world(),
        "t.ray".into(),
        8192,
        TraceOptions::default(),
        Theme::new(ColorMode::Mono),
        None,
    );
    type_keys(&mut b, "e\n");
    let effects = b.take_effects();
    assert!(
        matches!(effects.as_slice(), [Effect::Export { settings, .. }] if settings.width == 8192),
        "{effects:?}"
    );
    // A failed export's error is shown the same way.
    update(
        &mut b,
        Msg::ExportFinished(Err("cannot write 'x.png': denied".into())),
    );
    assert!(ui::status_text(&b, 120).contains("export failed: cannot write 'x.png': denied"));
}
