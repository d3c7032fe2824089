//! Tests of the stepper without a terminal: the state machine (`update`) driven by key, mouse and
//! resize messages; widgets against a `Buffer`; whole screens on `TestBackend` as insta snapshots.
//!
//! Contents:
//! 1. helpers (a small scene of our own, so other scenes' edits do not move the snapshots)
//! 2. cursor, stepping, toggles, help, quit, mouse, export, stale renders; lesson mode; trees too
//!    large to step through (traced off the UI thread) and exports too large to render
//! 3. colour modes and the preview/diagram widgets
//! 4. screen snapshots at 80x24 and 120x40 (start, refracted node, diagram, help, mono, too small)
//! 5. the event loop on `TestBackend` with a scripted event source; the worker threads
//! 6. restoring the terminal

use std::sync::Arc;
use std::time::Duration;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::{
    Event, KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};
use ratatui::layout::Rect;
use ratatui::widgets::Widget;
use raystep::render::RenderSettings;
use raystep::render::render;
use raystep::trace::{AIR_INDEX, EpsilonPolicy, RayKind, TraceOptions};
use raystep::tree::Unrecorded;
use raystep::world::World;

use super::app::{App, Effect, MAX_DEPTH, Mode, Msg, Side, TraceRequest, update};
use super::keys::{self, Action, BINDINGS};
use super::preview::{self, PreviewImage};
use super::theme::{self, ColorMode, Theme};
use super::ui;
use super::{ColorChoice, diagram, worker};

// 1. Helpers ------------------------------------------------------------------------------------

/// A glass sphere, a mirror sphere and a floor, two lights: every ray kind at pixel 50,30.
const SCENE: &str = r#"SBT-raytracer 1.0

camera { position = (0, 1.2, 5); look_at = (0, 0.6, 0); fov = 45; aspectratio = 1.333333; }
point_light { position = (-3, 5, 4); color = (1, 1, 1); constant_attenuation_coeff = 0.5; linear_attenuation_coeff = 0.0; quadratic_attenuation_coeff = 0.01; }
directional_light { direction = (0.3, -1, -0.4); color = (0.3, 0.3, 0.3); }
ambient_light { color = (0.2, 0.2, 0.2); }
translate(0.7, 0.7, 0.6, scale(0.7, sphere { material = { diffuse = (0.02, 0.02, 0.02); specular = (0.8, 0.8, 0.8); shininess = 100; reflective = (0.1, 0.1, 0.1); transmissive = (0.85, 0.85, 0.85); index = 1.5; } }))
translate(-0.9, 0.8, -0.8, scale(0.8, sphere { material = { diffuse = (0.1, 0.1, 0.1); specular = (0.9, 0.9, 0.9); shininess = 80; reflective = (0.8, 0.8, 0.8); } }))
rotate(1, 0, 0, -1.5707963267948966, scale(12, square { material = { diffuse = (0.8, 0.3, 0.2); ambient = (0.8, 0.3, 0.2); specular = (0.2, 0.2, 0.2); shininess = 20; } }))
"#;

/// The image width of the tests (80x60).
const W: u32 = 80;
/// A pixel on the glass sphere.
const GLASS: (u32, u32) = (50, 30);

fn world() -> Arc<World> {
    let scene = raystep::parse::parse_scene(SCENE, "t.ray", None).expect("test scene parses");
    Arc::new(World::new(scene))
}

fn app_with(mode: ColorMode, pixel: Option<(u32, u32)>, size: (u16, u16)) -> App {
    let mut app = App::new(
        world(),
        "t.ray".into(),
        W,
        TraceOptions::default(),
        Theme::new(mode),
        pixel,
    );
    update(&mut app, Msg::Resize(size.0, size.1));
    settle(&mut app);
    app
}

fn app() -> App {
    app_with(ColorMode::Truecolor, None, (80, 24))
}

/// Traces the requested tree inline, as the worker does.
fn finish_trace(app: &mut App) {
    if let Some(r) = app.take_trace_request() {
        let result = worker::trace(&app.world, &r, None);
        update(
            app,
            Msg::TraceFinished {
                generation: r.generation,
                result,
            },
        );
    }
}

/// Runs the requested tree and renders inline (deterministic: elapsed time zeroed) and drops the
/// rest.
fn settle(app: &mut App) -> Vec<Effect> {
    finish_trace(app);
    let effects = app.take_effects();
    for e in &effects {
        if let Effect::Render {
            generation,
            settings,
        } = e
        {
            let r = render(&app.world, settings, None);
            let image = PreviewImage {
                settings: *settings,
                image: r.image,
                counts: r.counts,
                elapsed: Duration::ZERO,
            };
            update(
                app,
                Msg::RenderFinished {
                    generation: *generation,
                    image,
                },
            );
        }
    }
    effects
}

fn key_event(code: KeyCode, modifiers: KeyModifiers) -> Msg {
    Msg::Key(KeyEvent::new(code, modifiers))
}

/// Sends one key per character (`\n` is Enter), each tree asked for traced before the next key.
fn type_keys(app: &mut App, s: &str) {
    for c in s.chars() {
        let code = if c == '\n' {
            KeyCode::Enter
        } else {
            KeyCode::Char(c)
        };
        let mods = if c.is_ascii_uppercase() {
            KeyModifiers::SHIFT
        } else {
            KeyModifiers::NONE
        };
        update(app, key_event(code, mods));
        finish_trace(app);
    }
}

fn press(app: &mut App, code: KeyCode) {
    update(app, key_event(code, KeyModifiers::NONE));
    finish_trace(app);
}

fn buffer_text(buf: &Buffer) -> String {
    let area = buf.area;
    let mut out = String::new();
    for y in 0..area.height {
        for x in 0..area.width {
            out.push_str(buf[(x, y)].symbol());
        }
        out.push('\n');
    }
    out
}

fn screen(app: &App) -> String {
    let mut t = Terminal::new(TestBackend::new(app.screen.0, app.screen.1)).unwrap();
    t.draw(|f| f.render_widget(app, f.area())).unwrap();
    buffer_text(t.backend().buffer())
}

fn step_to_kind(app: &mut App, kind: RayKind) {
    for _ in 0..100 {
        let t = app.traced.as_ref().expect("traced");
        if t.tree.nodes[t.step].start.kind == kind {
            return;
        }
        type_keys(app, "n");
    }
    panic!("no {kind:?} node in the tree");
}

fn current_id(app: &App) -> String {
    let t = app.traced.as_ref().expect("traced");
    t.tree.nodes[t.step].id.clone()
}

// 2. The state machine ----------------------------------------------------------------------------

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
    type_keys(&mut a, "g");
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
    assert!(a.quit, "then Esc quits");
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
        key_event(KeyCode::Char('z'), KeyModifiers::NONE)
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
    assert_eq!(a.preview.generation, g);
    update(&mut a, Msg::Resize(120, 40));
    assert_eq!(a.preview.generation, g + 1);
    let (w, h) = a.preview.requested.unwrap();
    assert!(w > 38 && h > 29, "{w}x{h}");
    update(&mut a, Msg::Resize(50, 12));
    assert_eq!(
        a.preview.generation,
        g + 1,
        "nothing to render into when too small"
    );
    assert!(a.wanted_preview().is_none());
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
    let p = ui::panes(a.area(), &a).unwrap();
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
    let p = ui::panes(a.area(), &a).unwrap();
    let inner = ui::inner(p.tree);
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
    let effects = a.take_effects();
    let [
        Effect::Export {
            txt: Some((txt_path, tree)),
            png,
            settings,
        },
    ] = effects.as_slice()
    else {
        panic!("one export with the tree: {effects:?}")
    };
    assert_eq!(txt_path.to_str(), Some("raystep-t-50-30.txt"));
    assert_eq!(png.to_str(), Some("raystep-t-50-30.png"));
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
        settings: *settings,
    });
    let Ok(Msg::ExportFinished(Ok(written))) = w.done.recv_timeout(Duration::from_secs(120)) else {
        panic!("the export finishes")
    };
    assert_eq!(written.len(), 2);
    let text = std::fs::read_to_string(dir.join(txt_path)).unwrap();
    assert!(text.starts_with("raytree v1\n"));
    assert_eq!(text, raystep::tree::to_text(&a.world, tree));
    let img = raystep::imageio::read_png(&dir.join(png)).unwrap();
    assert_eq!((img.width, img.height), (80, 60));
    std::fs::remove_dir_all(&dir).unwrap();
    update(&mut a, Msg::ExportFinished(Ok(written.clone())));
    assert!(
        ui::status_text(&a, 300).contains(&written[1]),
        "the status bar shows the paths"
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
        &png,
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
    type_keys(&mut a, "e");
    let effects = a.take_effects();
    assert!(
        matches!(effects.as_slice(), [Effect::Export { txt: None, .. }]),
        "{effects:?}"
    );
}

#[test]
fn tab_switches_the_side_pane_in_the_small_layout() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    let p = ui::panes(a.area(), &a).unwrap();
    assert!(p.compact && p.detail.is_some() && p.diagram.is_none());
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Diagram);
    let p = ui::panes(a.area(), &a).unwrap();
    assert!(p.detail.is_none() && p.diagram.is_some());
    update(&mut a, Msg::Resize(120, 40));
    let p = ui::panes(a.area(), &a).unwrap();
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
    assert_eq!(a.message.as_deref(), Some(super::strings::ALL_PANES_SHOWN));
    let mut l = lesson_app("tir", (120, 40));
    let side = l.side;
    press(&mut l, KeyCode::Tab);
    assert_eq!(l.side, side);
    assert_eq!(l.message.as_deref(), Some(super::strings::ALL_PANES_SHOWN));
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
        s.chars().count() <= 80 && s.contains(&paths[0]) && s.contains(&paths[1]),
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
    assert!(s.contains(super::strings::MOUSE_OFF), "{s}");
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

// 2b. Lesson mode ---------------------------------------------------------------------------------

/// The stepper as `raystep lesson NAME` opens it, at a terminal size, renders settled.
fn lesson_app(name: &str, size: (u16, u16)) -> App {
    let l = raystep::lesson::find(name).expect("lesson exists");
    let world = raystep::lesson::load_world(&l).expect("lesson scene loads");
    let first = &l.steps[0];
    let config = super::StepConfig {
        scene_label: format!("{} (lesson)", world.scene.name),
        world,
        pixel: Some(l.pixel(first)),
        width: l.width,
        opts: l.options(first),
        color: ColorChoice::Truecolor,
        lesson: Some(l),
    };
    let mut a = super::app_for(config, |_| None);
    update(&mut a, Msg::Resize(size.0, size.1));
    settle(&mut a);
    a
}

fn lesson_step(a: &App) -> usize {
    a.lesson.as_ref().expect("lesson mode").step
}

fn traced_pixel(a: &App) -> (u32, u32) {
    let t = a.traced.as_ref().expect("traced");
    (t.tree.x, t.tree.y)
}

fn lesson_text(a: &App) -> String {
    ui::lesson_lines(a, 200)
        .iter()
        .map(|l| l.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn lesson_steps_set_the_pixel_the_toggles_and_the_selected_node() {
    let mut a = lesson_app("shadows", (80, 24));
    let l = a.lesson.as_ref().unwrap().lesson.clone();
    assert_eq!(lesson_step(&a), 0);
    assert_eq!(a.side, Side::Lesson);
    assert_eq!(traced_pixel(&a), l.pixel(&l.steps[0]));
    assert_eq!(a.cursor, l.pixel(&l.steps[0]));
    assert_eq!(current_id(&a), "0.L1", "step 1 highlights its shadow ray");
    assert!(a.opts.transparent_shadows);

    // Step 2: another pixel, same options (no new render), the highlighted node selected.
    type_keys(&mut a, "N");
    assert_eq!(lesson_step(&a), 1);
    assert_eq!(traced_pixel(&a), (123, 75));
    assert_eq!(a.cursor, (123, 75));
    assert_eq!(current_id(&a), "0.L1");
    assert!(settle(&mut a).is_empty(), "same options: no re-render");

    // Step 3: transparent shadows off, as the `a` toggle would: a render and a re-trace.
    type_keys(&mut a, ">");
    assert_eq!(lesson_step(&a), 2);
    assert!(!a.opts.transparent_shadows);
    assert_eq!(a.opts, l.options(&l.steps[2]));
    let effects = settle(&mut a);
    assert!(
        effects.iter().any(
            |e| matches!(e, Effect::Render { settings, .. } if !settings.opts.transparent_shadows)
        ),
        "{effects:?}"
    );
    assert_eq!(current_id(&a), "0.L1");

    // Back: the settings of step 2 again.
    type_keys(&mut a, "P");
    assert_eq!(lesson_step(&a), 1);
    assert!(a.opts.transparent_shadows);
    type_keys(&mut a, "<");
    assert_eq!(lesson_step(&a), 0);
    assert_eq!(traced_pixel(&a), l.pixel(&l.steps[0]));
}

#[test]
fn lesson_depth_settings_retrace_and_select_the_deep_node() {
    let mut a = lesson_app("terminating", (120, 40));
    let l = a.lesson.as_ref().unwrap().lesson.clone();
    assert_eq!(a.opts.max_depth, 1);
    assert_eq!(current_id(&a), "0.R");
    type_keys(&mut a, "N");
    assert_eq!(a.opts.max_depth, 2);
    assert_eq!(current_id(&a), "0.R.R");
    let t = a.traced.as_ref().unwrap();
    assert_eq!(
        raystep::tree::to_text(&a.world, &t.tree),
        raystep::tree::to_text(&a.world, &l.trace_step(&a.world, &l.steps[1])),
        "the stepper's tree is the one the lesson's claims are checked on"
    );
    type_keys(&mut a, "N");
    assert_eq!(a.opts.max_depth, l.depth);
    assert_eq!(current_id(&a), "0.R.R.R");
    type_keys(&mut a, "N");
    assert_eq!(a.opts.max_depth, 5);
    assert_eq!(current_id(&a), "0.R.R.R.R");
    type_keys(&mut a, "N");
    assert_eq!((a.opts.max_depth, a.opts.threshold), (10, 0.8));
    assert_eq!(current_id(&a), "0.R.R");
    type_keys(&mut a, "P");
    assert_eq!(a.opts.max_depth, 5);
    assert_eq!(a.opts.threshold, l.options(&l.steps[0]).threshold);
}

#[test]
fn lesson_answer_is_hidden_until_revealed() {
    let mut a = lesson_app("tir", (80, 24));
    let l = a.lesson.as_ref().unwrap().lesson.clone();
    let (q, ans) = (
        l.steps[1].question.clone().unwrap(),
        l.steps[1].answer.clone().unwrap(),
    );
    assert!(l.steps[0].question.is_none());
    type_keys(&mut a, "A");
    assert_eq!(a.message.as_deref(), Some(super::strings::NO_QUESTION));
    type_keys(&mut a, "N");
    assert_eq!(current_id(&a), "0.T");
    let text = lesson_text(&a);
    assert!(text.contains(q.trim()), "{text}");
    assert!(!text.contains(ans.trim()), "{text}");
    assert!(text.contains("press A for the answer"), "{text}");
    type_keys(&mut a, "A");
    let text = lesson_text(&a);
    assert!(text.contains(ans.trim()), "{text}");
    let pane = screen(&a);
    let first_words: String = ans.split_whitespace().take(3).collect::<Vec<_>>().join(" ");
    assert!(
        pane.contains(&first_words),
        "revealing scrolls the answer into view:\n{pane}"
    );
    type_keys(&mut a, "A");
    assert!(!lesson_text(&a).contains(ans.trim()), "A hides it again");
    type_keys(&mut a, "A");
    // A new step starts hidden, and so does coming back.
    type_keys(&mut a, "NP");
    assert_eq!(lesson_step(&a), 1);
    assert!(!lesson_text(&a).contains(ans.trim()));
}

#[test]
fn lesson_stepping_stops_at_the_first_and_last_step() {
    let mut a = lesson_app("tir", (80, 24));
    let n = a.lesson.as_ref().unwrap().lesson.steps.len();
    type_keys(&mut a, "P");
    assert_eq!(lesson_step(&a), 0);
    assert_eq!(a.message.as_deref(), Some(super::strings::LESSON_FIRST));
    for _ in 0..n + 3 {
        type_keys(&mut a, "N");
    }
    assert_eq!(lesson_step(&a), n - 1);
    assert_eq!(a.message.as_deref(), Some(super::strings::LESSON_LAST));
    assert_eq!(current_id(&a), "0.T", "the last step's node stays selected");
    // The ordinary stepper keys still work inside a lesson.
    type_keys(&mut a, "g");
    assert_eq!(current_id(&a), "0");
}

#[test]
fn lesson_keys_exist_only_in_lesson_mode() {
    let mut plain = app();
    let before = plain.cursor;
    assert!(!update(
        &mut plain,
        key_event(KeyCode::Char('N'), KeyModifiers::SHIFT)
    ));
    assert!(!update(
        &mut plain,
        key_event(KeyCode::Char('A'), KeyModifiers::SHIFT)
    ));
    assert_eq!(plain.cursor, before);
    assert!(!keys::hint_line(200, false).contains("lesson"));
    let hint = keys::hint_line(200, true);
    assert!(
        hint.contains("N/P lesson") && hint.contains("A answer"),
        "{hint}"
    );

    let mut a = lesson_app("tir", (80, 24));
    assert!(screen(&a).contains("N/P lesson"));
    type_keys(&mut a, "?");
    let s = screen(&a);
    for b in BINDINGS.iter().filter(|b| b.lesson) {
        assert!(s.contains(b.help), "lesson help lists '{}'", b.help);
    }
}

#[test]
fn tab_cycles_lesson_detail_diagram_in_the_small_layout() {
    let mut a = lesson_app("tir", (80, 24));
    let p = ui::panes(a.area(), &a).unwrap();
    assert!(p.lesson.is_some() && p.detail.is_none() && p.diagram.is_none());
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Detail);
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Diagram);
    press(&mut a, KeyCode::Tab);
    assert_eq!(a.side, Side::Lesson);
    update(&mut a, Msg::Resize(120, 40));
    let p = ui::panes(a.area(), &a).unwrap();
    assert!(p.lesson.is_some() && p.detail.is_some() && p.diagram.is_some());
}

#[test]
fn lesson_mode_draws_at_every_size() {
    let mut a = lesson_app("acne", (60, 16));
    for (w, h) in [
        (60, 16),
        (79, 23),
        (80, 24),
        (110, 32),
        (120, 40),
        (300, 100),
    ] {
        update(&mut a, Msg::Resize(w, h));
        settle(&mut a);
        let s = screen(&a);
        assert!(s.contains("Lesson · step"), "{w}x{h}:\n{s}");
        type_keys(&mut a, "?");
        let _ = screen(&a);
        type_keys(&mut a, "?NA\t");
        let _ = screen(&a);
        press(&mut a, KeyCode::PageDown);
        let _ = screen(&a);
        type_keys(&mut a, "\t\tP");
    }
}

#[test]
fn pgdn_scrolls_the_lesson_pane_in_the_small_layout() {
    let mut a = lesson_app("tir", (80, 24));
    press(&mut a, KeyCode::PageDown);
    let s = a.lesson.as_ref().unwrap().scroll;
    assert!(s > 0, "the first step's text is longer than the pane");
    for _ in 0..50 {
        press(&mut a, KeyCode::PageDown);
    }
    let max = a.lesson.as_ref().unwrap().scroll;
    let inner = ui::inner(ui::panes(a.area(), &a).unwrap().lesson.unwrap());
    let n = ui::lesson_lines(&a, inner.width as usize).len();
    assert_eq!(
        max as usize,
        n - inner.height as usize,
        "clamped at the end"
    );
    assert_eq!(a.detail_scroll, 0);
    type_keys(&mut a, "N");
    assert_eq!(
        a.lesson.as_ref().unwrap().scroll,
        0,
        "a new step starts at the top"
    );
}

// 2c. Trees too large to step through; exports too large to render --------------------------------

/// `scenes/tests/exploding_tree.ray`: its tree grows about 1.5 times a level of depth.
fn exploding_world() -> Arc<World> {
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
    a.take_effects();
    assert!(screen(&a).contains(super::strings::NO_DIAGRAM_TOO_LARGE));
    update(&mut a, Msg::Resize(80, 24));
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
    assert_eq!(a.opts.max_depth, MAX_DEPTH);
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
    a.take_effects();
    assert_eq!(a.height, 12288);
    type_keys(&mut a, "e");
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
    type_keys(&mut b, "e");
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

// 3. Colour modes and widgets ---------------------------------------------------------------------

#[test]
fn auto_colour_follows_no_color_colorterm_term() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let auto = ColorChoice::Auto;
    assert_eq!(
        ColorMode::detect(auto, env(&[("COLORTERM", "truecolor"), ("TERM", "xterm")])),
        ColorMode::Truecolor
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("COLORTERM", "24bit")])),
        ColorMode::Truecolor
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("TERM", "xterm-256color")])),
        ColorMode::Ansi256
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("TERM", "xterm")])),
        ColorMode::Ansi16
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("TERM", "dumb")])),
        ColorMode::Mono
    );
    assert_eq!(ColorMode::detect(auto, env(&[])), ColorMode::Mono);
    assert_eq!(
        ColorMode::detect(
            auto,
            env(&[
                ("NO_COLOR", "1"),
                ("COLORTERM", "truecolor"),
                ("TERM", "xterm-256color")
            ])
        ),
        ColorMode::Mono
    );
    assert_eq!(
        ColorMode::detect(auto, env(&[("NO_COLOR", ""), ("TERM", "xterm-256color")])),
        ColorMode::Ansi256,
        "empty NO_COLOR is unset"
    );
    // An explicit choice wins over the environment.
    assert_eq!(
        ColorMode::detect(ColorChoice::Ansi256, env(&[("NO_COLOR", "1")])),
        ColorMode::Ansi256
    );
    assert_eq!(
        ColorMode::detect(ColorChoice::Mono, env(&[("COLORTERM", "truecolor")])),
        ColorMode::Mono
    );
}

#[test]
fn the_256_colour_cube_and_grey_ramp() {
    assert_eq!(theme::ansi256([0, 0, 0]), 16);
    assert_eq!(theme::ansi256([255, 255, 255]), 231);
    assert_eq!(theme::ansi256([255, 0, 0]), 196);
    assert_eq!(theme::ansi256([95, 135, 175]), 16 + 36 + 12 + 3);
    assert_eq!(
        theme::ansi256([100, 130, 180]),
        16 + 36 + 12 + 3,
        "nearest level per channel"
    );
    // Greys between cube levels go to the ramp (8 + 10 k).
    assert_eq!(theme::ansi256([128, 128, 128]), 232 + 12);
    assert_eq!(theme::ansi256([238, 238, 238]), 255);
    assert_eq!(theme::ansi16([200, 10, 10]), ratatui::style::Color::Red);
    assert_eq!(theme::ansi16([250, 250, 250]), ratatui::style::Color::White);
    assert_eq!(ColorMode::Mono.color([1, 2, 3]), None);
}

#[test]
fn mono_ramp_goes_dark_to_bright() {
    assert_eq!(theme::ramp_char(0), ' ');
    assert_eq!(theme::ramp_char(255), '@');
    let mut last = 0;
    for l in 0..=255u8 {
        let i = theme::RAMP
            .iter()
            .position(|&c| c as char == theme::ramp_char(l))
            .unwrap();
        assert!(i >= last);
        last = i;
    }
}

#[test]
fn fit_keeps_the_camera_aspect() {
    let w = world();
    let cam = &w.scene.camera;
    assert_eq!(preview::fit(cam, 38, 15, 300), (38, 29));
    // Height-limited: 10 rows = 20 pixels -> 26 wide at 4:3.
    let (pw, ph) = preview::fit(cam, 100, 10, 300);
    assert!(ph <= 20 && (25..=27).contains(&pw), "{pw}x{ph}");
    assert_eq!(
        preview::fit(cam, 100, 100, 40),
        (40, 30),
        "never wider than the image"
    );
}

#[test]
fn preview_widget_draws_half_blocks_with_upper_fg_lower_bg() {
    let mut img = raystep::imageio::Rgb8Image::new(2, 3);
    img.set(0, 0, [255, 0, 0]);
    img.set(0, 1, [0, 0, 255]);
    img.set(1, 2, [255, 255, 255]);
    let area = Rect::new(0, 0, 2, 2);
    let mut buf = Buffer::empty(area);
    preview::PreviewView {
        image: &img,
        pw: 2,
        ph: 3,
        mode: ColorMode::Truecolor,
        marks: &[],
    }
    .render(area, &mut buf);
    use ratatui::style::Color::Rgb;
    assert_eq!(buf[(0, 0)].symbol(), "▀");
    assert_eq!(
        (buf[(0, 0)].fg, buf[(0, 0)].bg),
        (Rgb(255, 0, 0), Rgb(0, 0, 255))
    );
    assert_eq!(
        buf[(1, 1)].fg,
        Rgb(255, 255, 255),
        "the odd last row is an upper half"
    );
    let mut mono = Buffer::empty(area);
    let marks = [preview::Mark {
        px: 0,
        py: 1,
        glyph: 'X',
    }];
    preview::PreviewView {
        image: &img,
        pw: 2,
        ph: 3,
        mode: ColorMode::Mono,
        marks: &marks,
    }
    .render(area, &mut mono);
    assert_eq!(buffer_text(&mono), "X \n @\n");
}

#[test]
fn preview_and_image_coordinates_round_trip() {
    for (w, h, pw, ph) in [(80, 60, 38, 29), (300, 225, 58, 44), (80, 60, 80, 60)] {
        for (x, y) in [(0, 0), (w - 1, h - 1), (w / 2, h / 3)] {
            let (px, py) = preview::to_preview(x, y, w, h, pw, ph);
            let (x2, y2) = preview::cell_to_image(px as u16, (py / 2) as u16, w, h, pw, ph);
            let (px2, py2) = preview::to_preview(x2, y2, w, h, pw, ph);
            assert_eq!(
                (px2, py2 / 2),
                (px, py / 2),
                "{w}x{h} at {pw}x{ph}: {x},{y}"
            );
        }
    }
}

#[test]
fn raster_uses_upper_lower_and_full_blocks() {
    let mut r = diagram::Raster::new(3, 2);
    r.set(0, 0, None);
    r.set(1, 1, None);
    r.set(2, 0, None);
    r.set(2, 1, None);
    let area = Rect::new(0, 0, 3, 1);
    let mut buf = Buffer::empty(area);
    r.render(area, &mut buf);
    assert_eq!(buffer_text(&buf), "▀▄█\n");
    let mut l = diagram::Raster::new(5, 5);
    l.line((0.0, 0.0), (4.0, 4.0), None);
    for i in 0..5 {
        assert!(l.get(i, i).is_some());
    }
    assert!(l.get(1, 0).is_none());
}

#[test]
fn diagram_notes_wrap_rather_than_lose_their_end() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    step_to_kind(&mut a, RayKind::Shadow);
    let t = a.traced.as_ref().unwrap();
    let end = t.tree.nodes[t.step].end.unwrap().name();
    let d = diagram::for_node(&t.tree, t.step).unwrap();
    let long = d.notes.iter().map(|n| n.chars().count()).max().unwrap();
    // The diagram pane's inside at 80x24 is 38 columns; at 60x16, 29.
    for w in [38, 29] {
        assert!(
            long > w as usize,
            "a note longer than the pane: {:?}",
            d.notes
        );
        let area = Rect::new(0, 0, w, 14);
        let mut buf = Buffer::empty(area);
        diagram::DiagramView {
            diagram: &d,
            theme: a.theme,
        }
        .render(area, &mut buf);
        let text = words(&buffer_text(&buf));
        assert!(text.contains(end), "{w} columns: '{end}' in {text}");
        assert!(text.contains(&words(d.notes.last().unwrap())), "{text}");
    }
}

#[test]
fn diagram_labels_keep_a_space_between_them() {
    // Glass to air, every incidence angle, at the diagram sizes of 60x16 to 120x40: no two
    // labels may run together (at the built-in scene's pixel 150,112, node 0.T, "θc" and "d"
    // read "θcd").
    let c = (AIR_INDEX / 1.5).asin();
    let ray = |label: &str, dir: (f64, f64), incoming| diagram::DRay {
        label: label.into(),
        dir,
        incoming,
        color: ratatui::style::Color::White,
    };
    let labels = ["N", "d", "R", "θc", "T"];
    for deg in 1..90 {
        let i = (deg as f64).to_radians();
        let mut rays = vec![
            ray("N", (0.0, 1.0), false),
            ray("d", (i.sin(), -i.cos()), true),
            ray("R", (i.sin(), i.cos()), false),
            ray("θc", (-c.sin(), c.cos()), false),
        ];
        let s = 1.5 / AIR_INDEX * i.sin();
        if s < 1.0 {
            rays.push(ray("T", (s, -(1.0 - s * s).sqrt()), false));
        }
        let d = diagram::Diagram {
            rays,
            notes: vec![],
        };
        for (w, h) in [(58, 9), (58, 13), (38, 8), (38, 12), (29, 6), (29, 10)] {
            let area = Rect::new(0, 0, w, h);
            let mut buf = Buffer::empty(area);
            diagram::DiagramView {
                diagram: &d,
                theme: Theme::new(ColorMode::Mono),
            }
            .render(area, &mut buf);
            let text = buffer_text(&buf);
            for a in labels {
                for b in labels {
                    let pair = format!("{a}{b}");
                    assert!(
                        !text.contains(&pair),
                        "{deg}° at {w}x{h}: '{pair}' in\n{text}"
                    );
                }
            }
        }
    }
}

#[test]
fn diagram_of_a_refracted_ray_inside_glass() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    step_to_kind(&mut a, RayKind::Refracted);
    let t = a.traced.as_ref().unwrap();
    let node = &t.tree.nodes[t.step];
    assert!(
        node.hit.unwrap().leaving,
        "0.T hits the far side of the sphere from inside"
    );
    let d = diagram::for_node(&t.tree, t.step).unwrap();
    let ray = |l: &str| {
        d.rays
            .iter()
            .find(|r| r.label == l)
            .unwrap_or_else(|| panic!("no {l} in {d:?}"))
    };
    assert_eq!(ray("N").dir, (0.0, 1.0));
    let inc = ray("d");
    assert!(
        inc.incoming && inc.dir.1 < 0.0 && inc.dir.0 >= 0.0,
        "d arrives from the upper left: {inc:?}"
    );
    let r = ray("R");
    assert!(
        (r.dir.0 - inc.dir.0).abs() < 1e-9 && (r.dir.1 + inc.dir.1).abs() < 1e-9,
        "mirror of d about N"
    );
    // Glass to air: the critical angle matters.
    let c = ray("θc");
    let theta_c = (AIR_INDEX / 1.5).asin();
    assert!((c.dir.0 + theta_c.sin()).abs() < 1e-9 && (c.dir.1 - theta_c.cos()).abs() < 1e-9);
    assert!(
        d.notes.iter().any(|n| n.contains("n_i 1.5000 → n_t 1")),
        "{:?}",
        d.notes
    );
    if let Ok(tr) = std::panic::catch_unwind(|| ray("T").clone()) {
        assert!(
            tr.dir.1 < 0.0 && tr.dir.0 > inc.dir.0,
            "T bends away from N leaving glass: {tr:?}"
        );
    } else {
        assert!(d.notes.iter().any(|n| n.starts_with("TIR")));
    }
}

#[test]
fn diagram_of_a_shadow_ray_shows_its_light() {
    let mut a = app_with(ColorMode::Truecolor, Some(GLASS), (80, 24));
    type_keys(&mut a, "n");
    assert_eq!(current_id(&a), "0.L1");
    let t = a.traced.as_ref().unwrap();
    let d = diagram::for_node(&t.tree, t.step).unwrap();
    let l = d
        .rays
        .iter()
        .find(|r| r.label == "L1")
        .expect("the light direction");
    assert!(l.dir.1 > 0.0, "a shadow ray leaves on the normal's side");
}

// 4. Screen snapshots -----------------------------------------------------------------------------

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
    insta::assert_snapshot!(s);
}

#[test]
fn snapshot_too_small() {
    let mut a = app();
    update(&mut a, Msg::Resize(50, 12));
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
        settle(&mut a);
        let _ = screen(&a);
        type_keys(&mut a, "?");
        let _ = screen(&a);
        type_keys(&mut a, "?\t");
        let _ = screen(&a);
    }
}

/// The screen's words, whatever the line breaks.
fn words(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn too_small_message_is_shown_whole_with_its_hint() {
    let mut a = app();
    for (w, h) in [(40, 10), (30, 12), (59, 15)] {
        update(&mut a, Msg::Resize(w, h));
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
    let text: Vec<String> = super::detail::lines(&a.world, &t.tree, 0, &a.theme)
        .iter()
        .map(|l| l.to_string())
        .collect();
    assert!(
        text.iter()
            .any(|l| l.starts_with("index") && l.ends_with("1.500000")),
        "{text:#?}"
    );
    assert!(
        text.iter()
            .any(|l| l.starts_with("shine n") && l.ends_with("100.000000")),
        "{text:#?}"
    );
    assert!(!text.iter().any(|l| l.contains("n index")), "{text:#?}");
}

// 5. The event loop ---------------------------------------------------------------------------------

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
    super::event_loop(&mut terminal, &mut a, &w, |_| {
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
        Ok(next.map(super::Input::Event))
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
    });
    w.submit(Effect::Render {
        generation: 2,
        settings: settings(30),
    });
    w.submit(Effect::Export {
        txt: None,
        png: png.clone(),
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

// 6. Restoring the terminal ---------------------------------------------------------------------

#[test]
fn restoring_leaves_the_alternate_screen_turns_mouse_reporting_off_and_shows_the_cursor() {
    let mut out = Vec::new();
    super::term::restore_screen(&mut out);
    let s = String::from_utf8(out).unwrap();
    // xterm's sequences, written out by hand: 1049 the alternate screen, 1000/1002/1003 mouse
    // reporting (1006, 1015 its encodings), 25 the cursor; `l` resets, `h` sets.
    let at = |seq: &str| s.find(seq).unwrap_or_else(|| panic!("no {seq:?} in {s:?}"));
    let leave = at("\x1b[?1049l");
    for m in ["\x1b[?1000l", "\x1b[?1002l", "\x1b[?1003l", "\x1b[?1006l"] {
        at(m);
    }
    let show = s.rfind("\x1b[?25h").expect("the cursor is shown");
    assert!(
        leave < show,
        "the cursor is shown on the main screen: {s:?}"
    );
}

#[test]
fn a_panic_restores_the_terminal_before_its_message() {
    const CHILD: &str = "RAYSTEP_TEST_PANIC_CHILD";
    if std::env::var_os(CHILD).is_some() {
        super::term::install_panic_hook();
        panic!("the stepper panicked");
    }
    // Run this test again in a child process that panics, its stdout and stderr into one file so
    // that their order is kept.
    let dir = std::env::temp_dir().join(format!("raystep-panic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("out");
    let f = std::fs::File::create(&log).unwrap();
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "tui::tests::a_panic_restores_the_terminal_before_its_message",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD, "1")
        .stdout(f.try_clone().unwrap())
        .stderr(f)
        .status()
        .unwrap();
    assert!(!status.success());
    let s = String::from_utf8_lossy(&std::fs::read(&log).unwrap()).into_owned();
    std::fs::remove_dir_all(&dir).ok();
    let message = s.find("the stepper panicked").expect("the panic message");
    for seq in ["\x1b[?1049l", "\x1b[?1000l", "\x1b[?25h"] {
        let at = s.find(seq).unwrap_or_else(|| panic!("no {seq:?} in {s:?}"));
        assert!(at < message, "{seq:?} after the message: {s:?}");
    }
}
