//! The stepper's state and its one state machine, [`update`]: a plain function of the state and a
//! message (key, mouse, resize, a finished render), testable without a terminal. Work that is not
//! a pure state change (rendering, writing files, mouse capture) is asked for as an [`Effect`]
//! that the event loop carries out; a ray tree is asked for as a [`TraceRequest`] (only the
//! newest one matters) and traced on a worker thread, so that no tree, however large, holds up
//! the keys.

use std::path::PathBuf;
use std::sync::Arc;

use ratatui::crossterm::event::{
    Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};
use ratatui::layout::Position;
use raystep::lesson::{Lesson, Step};
use raystep::render::RenderSettings;
use raystep::sketch::{self, Projection, SeenHit};
use raystep::trace::{EpsilonPolicy, TraceOptions};
use raystep::tree::{MAX_TREE_NODES, PixelTree, Unrecorded};
use raystep::world::World;

use super::keys::{self, Action};
use super::preview::{self, PreviewImage};
use super::scene_view::Framing;
use super::strings;
use super::theme::{ColorMode, Theme};
use super::view::View;

/// The largest max depth the toggles go to (as the command line allows).
pub use raystep::trace::MAX_RECURSION;

/// At most this many of a tree's hit points are marked in the preview.
const MAX_SEEN: usize = 64;

/// Which screen is up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Preview, tree and panes.
    Normal,
    /// The key overlay over them.
    Help,
}

/// What a prompt asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PromptKind {
    /// A pixel, `x,y`.
    Pixel,
    /// The directory an export writes into.
    ExportDir,
}

/// A line being typed in the status bar.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Prompt {
    pub kind: PromptKind,
    pub text: String,
    /// Why the last Enter was refused.
    pub error: Option<String>,
}

/// The diagram pane's choice of view, and how the scene views are framed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneState {
    /// `None`: the local diagram about the normal.
    pub projection: Option<Projection>,
    pub framing: Framing,
    pub braille: bool,
}

/// The views `v` goes through, after the local diagram.
pub const VIEWS: [Projection; 4] = [
    Projection::Top,
    Projection::Side,
    Projection::Front,
    Projection::Camera,
];

/// Which pane the small layout shows next to the tree (the large one shows all).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Detail,
    Diagram,
    /// The lesson text (lesson mode only).
    Lesson,
}

/// A lesson being followed: which step, whether its answer is shown, how far its text scrolled.
#[derive(Debug, Clone)]
pub struct LessonState {
    pub lesson: Lesson,
    /// Index into `lesson.steps`.
    pub step: usize,
    pub revealed: bool,
    pub scroll: u16,
}

impl LessonState {
    pub fn current(&self) -> &Step {
        &self.lesson.steps[self.step]
    }
}

/// Everything that can happen to the stepper.
#[derive(Debug)]
pub enum Msg {
    Key(KeyEvent),
    Mouse(MouseEvent),
    Resize(u16, u16),
    /// Rows of the current preview render finished so far.
    Progress(u64),
    RenderFinished {
        generation: u64,
        image: PreviewImage,
    },
    /// The tree of a [`TraceRequest`], or why there is none.
    TraceFinished {
        generation: u64,
        result: Result<PixelTree, Unrecorded>,
    },
    /// The files written by an export, or why it failed.
    ExportFinished(Result<Vec<String>, String>),
}

impl Msg {
    /// The message of a terminal event (key releases and focus changes are none).
    pub fn from_event(ev: Event) -> Option<Msg> {
        match ev {
            Event::Key(k) if k.kind != KeyEventKind::Release => Some(Msg::Key(k)),
            Event::Mouse(m) => Some(Msg::Mouse(m)),
            Event::Resize(w, h) => Some(Msg::Resize(w, h)),
            _ => None,
        }
    }
}

/// Work the event loop does on behalf of [`update`].
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Render the preview, and with `objects` find which object each pixel shows; a result
    /// whose generation is not the latest is ignored.
    Render {
        generation: u64,
        settings: RenderSettings,
        objects: bool,
    },
    /// Write the tree's text dump (if any; written out on the worker, as a large tree takes a
    /// while), a full-resolution PNG, and a copy of it with `pixel` marked.
    Export {
        txt: Option<(PathBuf, Arc<PixelTree>)>,
        png: PathBuf,
        marked: PathBuf,
        pixel: (u32, u32),
        settings: RenderSettings,
    },
    MouseCapture(bool),
}

/// A ray tree to record: the pixel, under the settings of the moment, and the generation its
/// result must carry to be taken.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceRequest {
    pub generation: u64,
    pub x: u32,
    pub y: u32,
    pub settings: RenderSettings,
}

/// The ray tree's state besides the tree shown: what was asked for last and how that went.
#[derive(Debug, Default)]
pub struct TraceState {
    /// The generation of the latest request.
    pub generation: u64,
    /// The pixel of the latest request: the one the tree pane is about.
    pub pixel: Option<(u32, u32)>,
    /// The latest request, until the event loop hands it over.
    request: Option<TraceRequest>,
    /// The latest request's tree has not arrived yet.
    pub pending: bool,
    /// The depth of the latest request.
    depth: u32,
    /// The latest tree that arrived had more than [`MAX_TREE_NODES`] rays, at this depth: none
    /// is shown.
    pub too_large: Option<u32>,
    /// On arrival, keep the selected node (the same pixel traced again under other options).
    keep: bool,
    /// On arrival, select this node (a lesson step's highlight).
    highlight: Option<String>,
}

/// A traced pixel and the step the user is at.
#[derive(Debug, Clone)]
pub struct Traced {
    /// Shared with an export that writes it out.
    pub tree: Arc<PixelTree>,
    /// Index into `tree.nodes` (evaluation order).
    pub step: usize,
    /// The tree's hit points the camera sees, where they are in the image.
    pub seen: Vec<SeenHit>,
}

/// The preview's render state.
#[derive(Debug, Default)]
pub struct PreviewState {
    /// The generation of the latest requested render.
    pub generation: u64,
    /// The resolution last requested.
    pub requested: Option<(u32, u32)>,
    /// The latest finished render (possibly of an older size or older options).
    pub image: Option<PreviewImage>,
    pub rendering: bool,
    pub rows_done: u64,
    /// Counts the images that arrived: the quantized colours' cache key.
    pub image_id: u64,
    /// The palette colours of the image at the size last drawn (filled by the draw).
    pub quantized: std::cell::RefCell<Option<preview::Quantized>>,
}

/// The stepper's whole state.
pub struct App {
    pub world: Arc<World>,
    pub scene_label: String,
    /// The image the cursor's coordinates refer to (as `raystep render -w width`).
    pub width: u32,
    pub height: u32,
    pub opts: TraceOptions,
    pub theme: Theme,
    pub mode: Mode,
    pub side: Side,
    pub cursor: (u32, u32),
    /// The tree shown (while a newer one is traced, the previous one).
    pub traced: Option<Traced>,
    pub trace: TraceState,
    /// Lesson mode: the lesson and its step.
    pub lesson: Option<LessonState>,
    /// The terminal size.
    pub screen: (u16, u16),
    /// The geometry of the last frame drawn.
    pub view: View,
    pub preview: PreviewState,
    pub detail_scroll: u16,
    /// The lesson step points at a term of the node pane ("diffuse"): scroll to it once drawn.
    look_pending: bool,
    /// How far the help overlay scrolled (it scrolls when the screen is too small for it).
    pub help_scroll: u16,
    pub mouse_capture: bool,
    /// The diagram pane's view.
    pub scene: SceneState,
    /// Presentation: the preview on the whole screen.
    pub present: bool,
    pub prompt: Option<Prompt>,
    /// Where an export writes by default (the prompt shows it, editable).
    pub export_dir: PathBuf,
    /// Why export is refused here, if it is (a served session writes nothing on the server).
    pub export_refused: Option<&'static str>,
    /// A tag at the right end of the hint bar (a served session's role); the hint bar shortens
    /// to leave it room.
    pub tag: Option<&'static str>,
    /// `f` is "follow" here (a served student): the help overlay says so, and lists refraction
    /// under Shift+F, where the session puts it.
    pub follow_key: bool,
    /// A one-off message for the status bar (cleared by the next key).
    pub message: Option<String>,
    pub quit: bool,
    effects: Vec<Effect>,
}

impl App {
    /// A stepper on `world` at `width`; with `pixel`, that pixel is traced at once.
    pub fn new(
        world: Arc<World>,
        scene_label: String,
        width: u32,
        opts: TraceOptions,
        theme: Theme,
        pixel: Option<(u32, u32)>,
    ) -> App {
        let height = world.scene.camera.height_for_width(width);
        let cursor = pixel.map_or((width / 2, height / 2), |(x, y)| {
            (x.min(width - 1), y.min(height - 1))
        });
        let mut app = App {
            world,
            scene_label,
            width,
            height,
            opts,
            theme,
            mode: Mode::Normal,
            side: Side::Detail,
            cursor,
            traced: None,
            trace: TraceState::default(),
            lesson: None,
            screen: (0, 0),
            view: View::default(),
            preview: PreviewState::default(),
            detail_scroll: 0,
            look_pending: false,
            help_scroll: 0,
            mouse_capture: true,
            scene: SceneState {
                projection: None,
                framing: Framing::default(),
                braille: false,
            },
            present: false,
            prompt: None,
            export_dir: PathBuf::from("."),
            export_refused: None,
            tag: None,
            follow_key: false,
            message: None,
            quit: false,
            effects: Vec::new(),
        };
        if pixel.is_some() {
            app.trace_cursor();
        }
        app
    }

    /// Lesson mode on `lesson`: the lesson pane is shown and its first step entered.
    pub fn start_lesson(&mut self, lesson: Lesson) {
        self.lesson = Some(LessonState {
            lesson,
            step: 0,
            revealed: false,
            scroll: 0,
        });
        self.side = Side::Lesson;
        self.enter_lesson_step(0);
    }

    /// Enters lesson step `k`: its pixel and settings (re-rendering the preview and re-tracing as
    /// the toggles do), and the node it highlights selected when the tree has that node.
    fn enter_lesson_step(&mut self, k: usize) {
        let Some(ls) = &mut self.lesson else { return };
        ls.step = k.min(ls.lesson.steps.len() - 1);
        ls.revealed = false;
        ls.scroll = 0;
        let step = ls.current();
        let opts = ls.lesson.options(step);
        let (x, y) = ls.lesson.pixel(step);
        let highlight = step.highlight.clone();
        let pixel = (x.min(self.width - 1), y.min(self.height - 1));
        let same_pixel = self.trace.pixel == Some(pixel);
        let opts_changed = opts != self.opts;
        self.opts = opts;
        self.cursor = pixel;
        if same_pixel {
            if opts_changed {
                self.options_changed();
            }
        } else {
            if opts_changed {
                self.request_render();
            }
            self.trace_cursor();
        }
        // The step's node is selected: the one it highlights, else (a term of the shading
        // equation, or nothing) the primary ray, whatever the step before had selected.
        self.look_pending = highlight.is_some();
        let target = highlight.unwrap_or_else(|| "0".into());
        if self.trace.pending {
            self.trace.highlight = Some(target);
        } else {
            let i = self
                .traced
                .as_ref()
                .and_then(|t| t.tree.nodes.iter().position(|n| n.id == target))
                .unwrap_or(0);
            self.set_step(i);
        }
    }

    fn lesson_by(&mut self, delta: i64) {
        let Some(ls) = &self.lesson else { return };
        let k = ls.step as i64 + delta;
        if k < 0 {
            self.message = Some(strings::LESSON_FIRST.into());
        } else if k as usize >= ls.lesson.steps.len() {
            self.message = Some(strings::LESSON_LAST.into());
        } else {
            self.enter_lesson_step(k as usize);
        }
    }

    fn scroll_lesson(&mut self, down: bool) {
        let max = self.view.lesson_max_scroll();
        if let Some(ls) = &mut self.lesson {
            ls.scroll = if down {
                (ls.scroll + 5).min(max)
            } else {
                ls.scroll.saturating_sub(5)
            };
        }
    }

    /// The settings of the image the cursor refers to.
    pub fn settings(&self) -> RenderSettings {
        RenderSettings {
            width: self.width,
            height: self.height,
            opts: self.opts,
        }
    }

    /// The effects asked for since the last call.
    pub fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }

    /// Takes the geometry of the frame just drawn: clamps what scrolled to what the panes now
    /// hold, and asks for a preview of the resolution the layout wants when that changed.
    /// Returns whether the screen must be drawn again.
    pub fn drawn(&mut self, view: View) -> bool {
        self.view = view;
        self.detail_scroll = self.detail_scroll.min(self.view.detail_max_scroll);
        self.help_scroll = self.help_scroll.min(self.view.help_max_scroll);
        if let Some(ls) = &mut self.lesson {
            ls.scroll = ls.scroll.min(self.view.lesson_max_scroll());
        }
        if self
            .view
            .wanted_preview
            .is_some_and(|want| self.preview.requested != Some(want))
        {
            self.request_render();
        }
        // The "Look at" term's line, a little below the pane's top (the heading above it shows).
        if self.look_pending {
            if let Some(row) = self.view.detail_look_row {
                self.look_pending = false;
                let scroll = row.saturating_sub(2).min(self.view.detail_max_scroll);
                if scroll != self.detail_scroll {
                    self.detail_scroll = scroll;
                    return true;
                }
            }
        }
        false
    }

    fn request_render(&mut self) {
        let Some((w, h)) = self.view.wanted_preview else {
            return;
        };
        self.preview.generation += 1;
        self.preview.requested = Some((w, h));
        self.preview.rendering = true;
        self.preview.rows_done = 0;
        let settings = RenderSettings {
            width: w,
            height: h,
            opts: self.opts,
        };
        self.effects.push(Effect::Render {
            generation: self.preview.generation,
            settings,
            objects: self.theme.mode == ColorMode::Mono,
        });
    }

    /// Asks for the tree of `(x, y)` under the current options; `keep`: select the same node
    /// when it arrives.
    fn request_trace(&mut self, (x, y): (u32, u32), keep: bool) {
        let settings = self.settings();
        let t = &mut self.trace;
        t.generation += 1;
        if t.pixel != Some((x, y)) {
            // A refusal says nothing about another pixel.
            t.too_large = None;
        }
        t.pixel = Some((x, y));
        t.pending = true;
        t.depth = settings.opts.max_depth;
        t.keep = keep;
        t.highlight = None;
        t.request = Some(TraceRequest {
            generation: t.generation,
            x,
            y,
            settings,
        });
    }

    fn trace_cursor(&mut self) {
        self.request_trace(self.cursor, false);
    }

    /// Re-traces the traced pixel under the current options, staying on the same node id when it
    /// still exists.
    fn retrace(&mut self) {
        if let Some(pixel) = self.trace.pixel {
            self.request_trace(pixel, true);
        }
    }

    /// The latest tree request, once: the event loop hands it to the worker.
    pub fn take_trace_request(&mut self) -> Option<TraceRequest> {
        self.trace.request.take()
    }

    /// Takes the tree of the latest request (older ones are dropped).
    fn trace_finished(&mut self, generation: u64, result: Result<PixelTree, Unrecorded>) -> bool {
        if generation != self.trace.generation {
            return false;
        }
        self.trace.pending = false;
        let highlight = self.trace.highlight.take();
        match result {
            Ok(tree) => {
                let old = self.traced.take();
                let kept = old
                    .filter(|o| self.trace.keep && (o.tree.x, o.tree.y) == (tree.x, tree.y))
                    .map(|o| {
                        let id = o.tree.nodes.get(o.step).map(|n| n.id.clone());
                        (id, o.step)
                    });
                let find = |id: &str| tree.nodes.iter().position(|n| n.id == id);
                let last = tree.nodes.len().saturating_sub(1);
                let step = highlight
                    .as_deref()
                    .map(|h| find(h).unwrap_or(0))
                    .or_else(|| {
                        kept.as_ref().map(|(id, old_step)| {
                            id.as_deref()
                                .and_then(find)
                                .unwrap_or((*old_step).min(last))
                        })
                    })
                    .unwrap_or(0);
                if kept.is_none() {
                    self.detail_scroll = 0;
                }
                // Bounded: each is one query of the scene, on this thread.
                let mut seen = sketch::seen_hits(&self.world, &tree, self.width, self.height);
                seen.truncate(MAX_SEEN);
                self.traced = Some(Traced {
                    tree: Arc::new(tree),
                    step,
                    seen,
                });
                self.trace.too_large = None;
            }
            Err(Unrecorded::TooLarge) => {
                self.traced = None;
                self.trace.too_large = Some(self.trace.depth);
                let (x, y) = self.trace.pixel.unwrap_or(self.cursor);
                self.message = Some(strings::tree_too_large(
                    x,
                    y,
                    MAX_TREE_NODES,
                    self.trace.depth,
                ));
            }
            // Not sent for the latest request (only a newer one or quitting cancels).
            Err(Unrecorded::Cancelled) => {}
        }
        true
    }

    fn options_changed(&mut self) {
        self.request_render();
        self.retrace();
    }

    fn move_cursor(&mut self, dx: i64, dy: i64) {
        let x = (self.cursor.0 as i64 + dx).clamp(0, self.width as i64 - 1) as u32;
        let y = (self.cursor.1 as i64 + dy).clamp(0, self.height as i64 - 1) as u32;
        self.cursor = (x, y);
    }

    fn set_step(&mut self, step: usize) {
        if let Some(t) = &mut self.traced {
            let s = step.min(t.tree.nodes.len().saturating_sub(1));
            if s != t.step {
                t.step = s;
                self.detail_scroll = 0;
            }
        }
    }

    fn step_by(&mut self, delta: i64) {
        if let Some(t) = &self.traced {
            let s = (t.step as i64 + delta).max(0) as usize;
            self.set_step(s);
        }
    }

    /// Whether PgDn/PgUp scroll the lesson pane: it is on screen, and either the detail pane is
    /// not or the lesson text does not fit.
    fn scrolls_lesson(&self) -> bool {
        let Some(p) = &self.view.panes else {
            return false;
        };
        p.lesson.is_some()
            && (p.detail.is_none() || self.view.lesson_extent.is_some_and(|(n, h)| n > h))
    }

    fn scroll_help(&mut self, delta: i32) {
        let s = (self.help_scroll as i32 + delta).clamp(0, self.view.help_max_scroll as i32);
        self.help_scroll = s as u16;
    }

    /// A file-name stem for the scene: `whitted` for `whitted.ray (built-in)`.
    pub fn scene_stem(&self) -> String {
        let first = self
            .scene_label
            .split_whitespace()
            .next()
            .unwrap_or("scene");
        let stem = std::path::Path::new(first)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("scene");
        let s: String = stem
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
        if s.is_empty() { "scene".into() } else { s }
    }

    /// `e`: asks where to export, the last place (or `--export-dir`) filled in.
    fn ask_export(&mut self) {
        if let Some(why) = self.export_refused {
            self.message = Some(why.into());
            return;
        }
        self.prompt = Some(Prompt {
            kind: PromptKind::ExportDir,
            text: self.export_dir.display().to_string(),
            error: None,
        });
    }

    /// Exports into `dir`: the tree dump, the image, and the image with the pixel marked.
    fn export(&mut self, dir: PathBuf) {
        // The limits of `raystep render`: the stepper opens on images of any size up to the
        // largest side (it traces one pixel at a time), but an export renders the whole image.
        if let Err(e) = raystep::render::check_pixels(self.width, self.height) {
            self.message = Some(strings::export_failed(&format!("{e:#}")));
            return;
        }
        let (x, y) = self
            .traced
            .as_ref()
            .map_or(self.cursor, |t| (t.tree.x, t.tree.y));
        let base = format!("raystep-{}-{x}-{y}", self.scene_stem());
        let txt = self
            .traced
            .as_ref()
            .map(|t| (dir.join(format!("{base}.txt")), t.tree.clone()));
        self.effects.push(Effect::Export {
            txt,
            png: dir.join(format!("{base}.png")),
            marked: dir.join(format!("{base}-marked.png")),
            pixel: (x, y),
            settings: self.settings(),
        });
        self.message = Some(format!("exporting {}...", dir.join(&base).display()));
    }

    /// A key while a prompt is open: typing, Backspace, Enter (submit), Esc (cancel). Ctrl+C
    /// still quits.
    fn prompt_key(&mut self, k: &KeyEvent) -> bool {
        use ratatui::crossterm::event::{KeyCode, KeyModifiers};
        let Some(p) = &mut self.prompt else {
            return false;
        };
        let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
        match k.code {
            KeyCode::Char('c') if ctrl => self.quit = true,
            KeyCode::Esc => self.prompt = None,
            KeyCode::Backspace => {
                p.text.pop();
                p.error = None;
            }
            KeyCode::Char(c) if !ctrl && !k.modifiers.contains(KeyModifiers::ALT) => {
                if p.text.chars().count() < 4096 {
                    p.text.push(c);
                }
                p.error = None;
            }
            KeyCode::Enter => {
                let (kind, text) = (p.kind, p.text.clone());
                match kind {
                    PromptKind::Pixel => match parse_pixel(&text, self.width, self.height) {
                        Ok(px) => {
                            self.prompt = None;
                            self.cursor = px;
                            self.trace_cursor();
                        }
                        Err(e) => p.error = Some(e),
                    },
                    PromptKind::ExportDir => {
                        let dir = PathBuf::from(if text.trim().is_empty() {
                            "."
                        } else {
                            text.as_str()
                        });
                        if dir.is_dir() {
                            self.prompt = None;
                            self.export_dir = dir.clone();
                            self.export(dir);
                        } else {
                            p.error = Some(strings::not_a_directory(&dir));
                        }
                    }
                }
            }
            _ => return false,
        }
        true
    }

    fn act(&mut self, action: Action) {
        if self.present && !matches!(action, Action::Help | Action::Quit) {
            match action {
                // Esc and z leave the presentation; moving and tracing work in it.
                Action::Back | Action::Present => {
                    self.present = false;
                    return;
                }
                Action::Left
                | Action::Right
                | Action::Up
                | Action::Down
                | Action::Left10
                | Action::Right10
                | Action::Up10
                | Action::Down10
                | Action::Trace
                | Action::Next
                | Action::Prev
                | Action::First
                | Action::Last
                | Action::GotoPixel
                | Action::LessonNext
                | Action::LessonPrev => {}
                _ => {
                    self.message = Some(strings::PRESENT_KEYS.into());
                    return;
                }
            }
        }
        if self.mode == Mode::Help {
            match action {
                Action::Help | Action::Back => self.mode = Mode::Normal,
                Action::Quit => self.quit = true,
                Action::Down => self.scroll_help(1),
                Action::Up => self.scroll_help(-1),
                Action::ScrollDown | Action::Down10 => self.scroll_help(5),
                Action::ScrollUp | Action::Up10 => self.scroll_help(-5),
                _ => {}
            }
            return;
        }
        match action {
            Action::Left => self.move_cursor(-1, 0),
            Action::Right => self.move_cursor(1, 0),
            Action::Up => self.move_cursor(0, -1),
            Action::Down => self.move_cursor(0, 1),
            Action::Left10 => self.move_cursor(-10, 0),
            Action::Right10 => self.move_cursor(10, 0),
            Action::Up10 => self.move_cursor(0, -10),
            Action::Down10 => self.move_cursor(0, 10),
            Action::Trace => self.trace_cursor(),
            Action::Next => self.step_by(1),
            Action::Prev => self.step_by(-1),
            Action::First => self.set_step(0),
            Action::Last => self.set_step(usize::MAX),
            Action::DepthUp => {
                if self.opts.max_depth < MAX_RECURSION {
                    self.opts.max_depth += 1;
                    self.options_changed();
                }
            }
            Action::DepthDown => {
                if self.opts.max_depth > 0 {
                    self.opts.max_depth -= 1;
                    self.options_changed();
                }
            }
            Action::ToggleShadows => {
                self.opts.shadows = !self.opts.shadows;
                self.options_changed();
            }
            Action::ToggleReflections => {
                self.opts.reflections = !self.opts.reflections;
                self.options_changed();
            }
            Action::ToggleRefractions => {
                self.opts.refractions = !self.opts.refractions;
                self.options_changed();
            }
            Action::ToggleTransparentShadows => {
                self.opts.transparent_shadows = !self.opts.transparent_shadows;
                self.options_changed();
            }
            Action::CycleEpsilon => {
                self.opts.epsilon = match self.opts.epsilon {
                    EpsilonPolicy::Course => EpsilonPolicy::Zero,
                    EpsilonPolicy::Zero => EpsilonPolicy::Auto,
                    EpsilonPolicy::Auto | EpsilonPolicy::Fixed(_) => EpsilonPolicy::Course,
                };
                self.options_changed();
            }
            Action::CycleThreshold => {
                self.opts.threshold = next_threshold(self.opts.threshold);
                self.options_changed();
            }
            Action::SwitchPane
                if self
                    .view
                    .panes
                    .is_some_and(|p| p.detail.is_some() && p.diagram.is_some()) =>
            {
                self.message = Some(strings::ALL_PANES_SHOWN.into());
            }
            Action::SwitchPane => {
                let lesson = self.lesson.is_some();
                self.side = match self.side {
                    Side::Lesson => Side::Detail,
                    Side::Detail => Side::Diagram,
                    Side::Diagram if lesson => Side::Lesson,
                    Side::Diagram => Side::Detail,
                }
            }
            Action::CycleView => {
                let next = match self.scene.projection {
                    None => Some(VIEWS[0]),
                    Some(p) => VIEWS
                        .iter()
                        .position(|&v| v == p)
                        .and_then(|i| VIEWS.get(i + 1).copied()),
                };
                self.scene.projection = next;
                // The pane must be on screen to see it.
                if self.view.panes.is_some_and(|p| p.diagram.is_none()) {
                    self.side = Side::Diagram;
                }
            }
            Action::ZoomIn => self.scene.framing.zoom = (self.scene.framing.zoom * 1.5).min(1e4),
            Action::ZoomOut => self.scene.framing.zoom = (self.scene.framing.zoom / 1.5).max(0.05),
            Action::PanLeft | Action::PanRight | Action::PanUp | Action::PanDown => {
                let step = 0.2 / self.scene.framing.zoom;
                let d = match action {
                    Action::PanLeft => (-step, 0.0),
                    Action::PanRight => (step, 0.0),
                    Action::PanUp => (0.0, step),
                    _ => (0.0, -step),
                };
                self.scene.framing.pan += glam::DVec2::new(d.0, d.1);
            }
            Action::ResetView => self.scene.framing = Framing::default(),
            Action::ToggleBraille => self.scene.braille = !self.scene.braille,
            Action::Present => self.present = true,
            Action::GotoPixel => {
                self.prompt = Some(Prompt {
                    kind: PromptKind::Pixel,
                    text: String::new(),
                    error: None,
                })
            }
            Action::LessonNext => self.lesson_by(1),
            Action::LessonPrev => self.lesson_by(-1),
            Action::RevealAnswer => {
                if let Some(ls) = &mut self.lesson {
                    if ls.current().question.is_some() {
                        ls.revealed = !ls.revealed;
                        if ls.revealed {
                            // The answer is the pane's last line: scroll it into view.
                            // (Its row is known at the next draw, which clamps.)
                            ls.scroll = u16::MAX;
                        }
                    } else {
                        self.message = Some(strings::NO_QUESTION.into());
                    }
                }
            }
            Action::ToggleMistakes => {
                // The step's own mistakes, off and on again: the right picture beside the wrong.
                let wrong =
                    (self.lesson.as_ref()).map(|ls| ls.lesson.options(ls.current()).mistakes);
                match wrong {
                    Some(m) if !m.is_empty() => {
                        self.opts.mistakes = if self.opts.mistakes.is_empty() {
                            m
                        } else {
                            raystep::trace::Mistakes::NONE
                        };
                        self.options_changed();
                    }
                    _ => self.message = Some(strings::NO_MISTAKE.into()),
                }
            }
            Action::ScrollDown | Action::ScrollUp if self.scrolls_lesson() => {
                self.scroll_lesson(action == Action::ScrollDown)
            }
            Action::ScrollDown => {
                self.detail_scroll = (self.detail_scroll + 5).min(self.view.detail_max_scroll);
            }
            Action::ScrollUp => self.detail_scroll = self.detail_scroll.saturating_sub(5),
            Action::Export => self.ask_export(),
            Action::ToggleMouse => {
                self.mouse_capture = !self.mouse_capture;
                self.effects.push(Effect::MouseCapture(self.mouse_capture));
                self.message = Some(
                    if self.mouse_capture {
                        strings::MOUSE_ON
                    } else {
                        strings::MOUSE_OFF
                    }
                    .into(),
                );
            }
            Action::Help => {
                self.mode = Mode::Help;
                self.help_scroll = 0;
            }
            Action::Back => self.message = Some(strings::ESC_DOES_NOT_QUIT.into()),
            Action::Quit => self.quit = true,
        }
    }

    fn mouse(&mut self, m: MouseEvent) -> bool {
        if self.mode == Mode::Help {
            let delta = match m.kind {
                MouseEventKind::ScrollDown => 1,
                MouseEventKind::ScrollUp => -1,
                _ => return false,
            };
            let before = self.help_scroll;
            self.scroll_help(delta);
            return self.help_scroll != before;
        }
        let at = Position::new(m.column, m.row);
        // The preview picks in every layout, the presentation's included (it has no panes).
        if m.kind == MouseEventKind::Down(MouseButton::Left) {
            if let Some((img, pw, ph)) = self.view.preview_image {
                if img.contains(at) {
                    self.cursor = preview::cell_to_image(
                        m.column - img.x,
                        m.row - img.y,
                        self.width,
                        self.height,
                        pw,
                        ph,
                    );
                    return true;
                }
            }
        }
        let Some(p) = self.view.panes else {
            return false;
        };
        match m.kind {
            MouseEventKind::Down(MouseButton::Left) => {
                let Some((tree_inner, offset)) = self.view.tree_rows else {
                    return false;
                };
                let Some(t) = &self.traced else { return false };
                if !tree_inner.contains(at) {
                    return false;
                }
                let i = offset + (m.row - tree_inner.y) as usize;
                if i < t.tree.nodes.len() {
                    self.set_step(i);
                    return true;
                }
                false
            }
            MouseEventKind::ScrollDown | MouseEventKind::ScrollUp => {
                let down = m.kind == MouseEventKind::ScrollDown;
                if p.tree.contains(at) {
                    self.step_by(if down { 1 } else { -1 });
                    true
                } else if p.lesson.is_some_and(|r| r.contains(at)) {
                    self.scroll_lesson(down);
                    true
                } else if p.detail.is_some_and(|d| d.contains(at)) {
                    self.act(if down {
                        Action::ScrollDown
                    } else {
                        Action::ScrollUp
                    });
                    true
                } else {
                    false
                }
            }
            _ => false,
        }
    }
}

/// Where a stepper is, as another stepper on the same scene follows it (`raystep serve`: the
/// students follow the instructor): its options, cursor, traced pixel, selected node and lesson
/// step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Lead {
    pub opts: TraceOptions,
    pub cursor: (u32, u32),
    pub traced: Option<(u32, u32)>,
    /// The selected node's id (`0.R.T`).
    pub node: Option<String>,
    pub lesson_step: Option<usize>,
}

impl App {
    /// Where this stepper is, for others to follow.
    pub fn lead(&self) -> Lead {
        Lead {
            opts: self.opts,
            cursor: self.cursor,
            traced: self.trace.pixel,
            node: self
                .traced
                .as_ref()
                .and_then(|t| t.tree.nodes.get(t.step))
                .map(|n| n.id.clone()),
            lesson_step: self.lesson.as_ref().map(|l| l.step),
        }
    }

    /// Goes where `lead` is, tracing and rendering as the keys that lead there would. Returns
    /// whether anything changed.
    pub fn follow(&mut self, lead: &Lead) -> bool {
        let before = self.lead();
        if let Some(k) = lead.lesson_step {
            if self.lesson.as_ref().is_some_and(|l| l.step != k) {
                self.enter_lesson_step(k);
            }
        }
        self.cursor = (
            lead.cursor.0.min(self.width - 1),
            lead.cursor.1.min(self.height - 1),
        );
        let opts_changed = lead.opts != self.opts;
        if opts_changed {
            self.opts = lead.opts;
            self.request_render();
        }
        match lead.traced {
            Some(p) if self.trace.pixel != Some(p) => self.request_trace(p, false),
            Some(_) if opts_changed => self.retrace(),
            _ => {}
        }
        if let Some(id) = &lead.node {
            if self.trace.pending {
                self.trace.highlight = Some(id.clone());
            } else if let Some(i) = self
                .traced
                .as_ref()
                .and_then(|t| t.tree.nodes.iter().position(|n| &n.id == id))
            {
                self.set_step(i);
            }
        }
        self.lead() != before || self.trace.request.is_some()
    }
}

/// A typed pixel: `x,y` (or `x y`), inside a `width x height` image; otherwise why not.
pub fn parse_pixel(text: &str, width: u32, height: u32) -> Result<(u32, u32), String> {
    let parts: Vec<&str> = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .collect();
    let [xs, ys] = parts[..] else {
        return Err(strings::PIXEL_SYNTAX.into());
    };
    let (Ok(x), Ok(y)) = (xs.parse::<u32>(), ys.parse::<u32>()) else {
        return Err(strings::PIXEL_SYNTAX.into());
    };
    if x >= width || y >= height {
        return Err(strings::pixel_outside(x, y, width, height));
    }
    Ok((x, y))
}

/// The thresholds `T` cycles through: off, then a branch is cut below 0.1 %, 1 %, 10 % of the
/// pixel (a threshold set on the command line goes back to off).
const THRESHOLDS: [f64; 4] = [0.0, 0.001, 0.01, 0.1];

fn next_threshold(t: f64) -> f64 {
    THRESHOLDS
        .iter()
        .copied()
        .find(|&x| x > t)
        .filter(|_| t < THRESHOLDS[THRESHOLDS.len() - 1])
        .unwrap_or(0.0)
}

/// Applies one message. Returns whether anything on screen may have changed (the loop redraws
/// only then).
pub fn update(app: &mut App, msg: Msg) -> bool {
    match msg {
        Msg::Key(k) if keys::is_esc_then_key(&k) => {
            // Esc and a key in one burst: crossterm reads them as Alt+key. Nothing is bound to
            // Alt, so they are the two keys the user pressed, in order.
            let esc = update(
                app,
                Msg::Key(KeyEvent::new(KeyCode::Esc, KeyModifiers::NONE)),
            );
            let key = KeyEvent {
                modifiers: k.modifiers - KeyModifiers::ALT,
                ..k
            };
            update(app, Msg::Key(key)) | esc
        }
        Msg::Key(k) if app.prompt.is_some() => {
            app.message = None;
            app.prompt_key(&k)
        }
        Msg::Key(k) => {
            let Some(action) = keys::action_in(&k, app.lesson.is_some()) else {
                return false;
            };
            app.message = None;
            app.act(action);
            true
        }
        Msg::Mouse(m) => app.mouse(m),
        Msg::Resize(w, h) => {
            // The next draw lays the screen out again; `drawn` then clamps what scrolled and
            // asks for a preview of the new size.
            app.screen = (w, h);
            true
        }
        Msg::Progress(rows) => {
            let changed = app.preview.rendering && rows != app.preview.rows_done;
            app.preview.rows_done = rows;
            changed
        }
        Msg::RenderFinished { generation, image } => {
            if generation != app.preview.generation {
                return false;
            }
            app.preview.image = Some(image);
            app.preview.image_id += 1;
            app.preview.rendering = false;
            true
        }
        Msg::TraceFinished { generation, result } => app.trace_finished(generation, result),
        Msg::ExportFinished(r) => {
            app.message = Some(match r {
                Ok(paths) => strings::exported(&paths),
                Err(e) => strings::export_failed(&e),
            });
            true
        }
    }
}
