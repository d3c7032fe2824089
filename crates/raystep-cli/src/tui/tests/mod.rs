//! Tests of the stepper without a terminal: the state machine (`update`) driven by key, mouse and
//! resize messages; widgets against a `Buffer`; whole screens on `TestBackend` as insta snapshots.
//!
//! This file holds the helpers (a small scene of our own, so other scenes' edits do not move the
//! snapshots); the tests are in its modules:
//! - [`state`]: cursor, stepping, toggles, help, quit, mouse, export, stale renders;
//! - [`lesson`]: lesson mode;
//! - [`large`]: trees too large to step through (traced off the UI thread), exports too large;
//! - [`widgets`]: colour modes and the preview/diagram widgets;
//! - [`screens`]: screen snapshots at 80x24 and 120x40;
//! - [`event_loop`]: the event loop on `TestBackend` with a scripted event source; the workers;
//! - [`restore`]: restoring the terminal.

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

use super::app::{App, Effect, MAX_RECURSION, Mode, Msg, Side, TraceRequest, update};
use super::keys::{self, Action, BINDINGS};
use super::preview::{self, PreviewImage};
use super::theme::{self, ColorMode, Theme};
use super::ui;
use super::view::{Panes, inner};
use super::{ColorChoice, diagram, worker};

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
    redraw(&mut app);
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
    redraw(app);
    finish_trace(app);
    let effects = app.take_effects();
    for e in &effects {
        if let Effect::Render {
            generation,
            settings,
            objects,
        } = e
        {
            let r = render(&app.world, settings, None);
            let image = PreviewImage {
                elapsed: Duration::ZERO,
                ..PreviewImage::new(&app.world, *settings, r, *objects, None).unwrap()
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
    redraw(app);
    effects
}

/// Draws the screen and hands its geometry to the app, as the event loop does after each batch
/// of events.
fn redraw(app: &mut App) {
    let (w, h) = app.screen;
    if w == 0 || h == 0 {
        return;
    }
    for _ in 0..3 {
        let mut buf = Buffer::empty(Rect::new(0, 0, w, h));
        let v = ui::draw(app, buf.area, &mut buf);
        if !app.drawn(v) {
            break;
        }
    }
}

/// The panes of the last draw.
fn panes(app: &App) -> Panes {
    app.view
        .panes
        .expect("the screen was drawn at a supported size")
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
        redraw(app);
    }
}

fn press(app: &mut App, code: KeyCode) {
    update(app, key_event(code, KeyModifiers::NONE));
    finish_trace(app);
    redraw(app);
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

mod event_loop;
mod large;
mod lesson;
mod restore;
mod screens;
mod state;
mod widgets;

use large::exploding_world;
use lesson::lesson_app;
use screens::words;
