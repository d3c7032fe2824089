//! The stepper's state and its one state machine, [`update`]: a plain function of the state and a
//! message (key, mouse, resize, a finished render), testable without a terminal. Work that is not
//! a pure state change (rendering, writing files, mouse capture) is asked for as an [`Effect`]
//! that the event loop carries out; a ray tree is asked for as a [`TraceRequest`] (only the
//! newest one matters) and traced on a worker thread, so that no tree, however large, holds up
//! the keys.

use std::path::PathBuf;
use std::sync::Arc;

use ratatui::crossterm::event::{
    Event, KeyEvent, KeyEventKind, MouseButton, MouseEvent, MouseEventKind,
};
use ratatui::layout::{Position, Rect};
use raystep::lesson::{Lesson, Step};
use raystep::render::RenderSettings;
use raystep::trace::{EpsilonPolicy, TraceOptions};
use raystep::tree::{MAX_TREE_NODES, PixelTree, Unrecorded};
use raystep::world::World;

use super::keys::{self, Action};
use super::preview::{self, PreviewImage};
use super::strings;
use super::theme::Theme;
use super::ui;

/// The largest max depth the toggles go to (as the command line allows).
pub const MAX_DEPTH: u32 = 64;

/// Which screen is up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Preview, tree and panes.
    Normal,
    /// The key overlay over them.
    Help,
}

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
    /// Render the preview; a result whose generation is not the latest is ignored.
    Render {
        generation: u64,
        settings: RenderSettings,
    },
    /// Write the tree's text dump (if any; written out on the worker, as a large tree takes a
    /// while) and a full-resolution PNG.
    Export {
        txt: Option<(PathBuf, Arc<PixelTree>)>,
        png: PathBuf,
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
    pub preview: PreviewState,
    pub detail_scroll: u16,
    /// How far the help overlay scrolled (it scrolls when the screen is too small for it).
    pub help_scroll: u16,
    pub mouse_capture: bool,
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
            preview: PreviewState::default(),
            detail_scroll: 0,
            help_scroll: 0,
            mouse_capture: true,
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
        if let Some(h) = highlight {
            if self.trace.pending {
                self.trace.highlight = Some(h);
            } else if let Some(i) = self
                .traced
                .as_ref()
                .and_then(|t| t.tree.nodes.iter().position(|n| n.id == h))
            {
                self.set_step(i);
            }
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

    /// How many lines the lesson pane has and how many it shows, when it is on screen.
    fn lesson_extent(&self) -> Option<(usize, usize)> {
        let r = ui::panes(self.area(), self)?.lesson?;
        let inner = ui::inner(r);
        Some((
            ui::lesson_lines(self, inner.width as usize).len(),
            inner.height as usize,
        ))
    }

    fn scroll_lesson(&mut self, down: bool) {
        let max = self.lesson_extent().map_or(0, |(n, h)| n.saturating_sub(h)) as u16;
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

    /// The screen area.
    pub fn area(&self) -> Rect {
        Rect::new(0, 0, self.screen.0, self.screen.1)
    }

    /// The preview resolution the current layout wants, if the terminal is large enough.
    pub fn wanted_preview(&self) -> Option<(u32, u32)> {
        let p = ui::panes(self.area(), self)?;
        let inner = ui::inner(p.preview);
        (inner.width > 0 && inner.height > 0).then(|| {
            preview::fit(
                &self.world.scene.camera,
                inner.width,
                inner.height,
                self.width,
            )
        })
    }

    fn request_render(&mut self) {
        let Some((w, h)) = self.wanted_preview() else {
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
                    .and_then(find)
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
                self.traced = Some(Traced {
                    tree: Arc::new(tree),
                    step,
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
        let Some(p) = ui::panes(self.area(), self) else {
            return false;
        };
        p.lesson.is_some()
            && (p.detail.is_none() || self.lesson_extent().is_some_and(|(n, h)| n > h))
    }

    /// The furthest the node pane scrolls: until its last wrapped row is at the bottom (0 when
    /// the pane is not on screen).
    fn detail_max_scroll(&self) -> u16 {
        let Some(r) = ui::panes(self.area(), self).and_then(|p| p.detail) else {
            return 0;
        };
        let inner = ui::inner(r);
        ui::detail_rows(self, inner.width).saturating_sub(inner.height as usize) as u16
    }

    /// The furthest the help overlay scrolls.
    fn help_max_scroll(&self) -> u16 {
        let (r, lines) = ui::help_layout(self, self.area());
        lines.len().saturating_sub(ui::inner(r).height as usize) as u16
    }

    fn scroll_help(&mut self, delta: i32) {
        let s = (self.help_scroll as i32 + delta).clamp(0, self.help_max_scroll() as i32);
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

    fn export(&mut self) {
        // The limits of `raystep render`: the stepper opens on images of any size up to the
        // largest side (it traces one pixel at a time), but an export renders the whole image.
        if let Err(e) = crate::cli::check_pixels(self.width, self.height) {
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
            .map(|t| (PathBuf::from(format!("{base}.txt")), t.tree.clone()));
        self.effects.push(Effect::Export {
            txt,
            png: PathBuf::from(format!("{base}.png")),
            settings: self.settings(),
        });
        self.message = Some(format!("exporting {base}..."));
    }

    fn act(&mut self, action: Action) {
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
                if self.opts.max_depth < MAX_DEPTH {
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
            Action::SwitchPane
                if ui::panes(self.area(), self)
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
            Action::LessonNext => self.lesson_by(1),
            Action::LessonPrev => self.lesson_by(-1),
            Action::RevealAnswer => {
                if let Some(ls) = &mut self.lesson {
                    if ls.current().question.is_some() {
                        ls.revealed = !ls.revealed;
                        if ls.revealed {
                            // The answer is the pane's last line: scroll it into view.
                            let end = self.lesson_extent().map_or(0, |(n, h)| n.saturating_sub(h));
                            if let Some(ls) = &mut self.lesson {
                                ls.scroll = ls.scroll.max(end as u16);
                            }
                        }
                    } else {
                        self.message = Some(strings::NO_QUESTION.into());
                    }
                }
            }
            Action::ScrollDown | Action::ScrollUp if self.scrolls_lesson() => {
                self.scroll_lesson(action == Action::ScrollDown)
            }
            Action::ScrollDown => {
                self.detail_scroll = (self.detail_scroll + 5).min(self.detail_max_scroll());
            }
            Action::ScrollUp => self.detail_scroll = self.detail_scroll.saturating_sub(5),
            Action::Export => self.export(),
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
            Action::Back | Action::Quit => self.quit = true,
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
        let Some(p) = ui::panes(self.area(), self) else {
            return false;
        };
        let at = Position::new(m.column, m.row);
        match m.kind {
            MouseEventKind::Down(MouseButton::Left) => {
                if let Some((img, pw, ph)) = ui::preview_image_rect(self, &p) {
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
                let tree_inner = ui::inner(p.tree);
                let Some(t) = &self.traced else { return false };
                if !tree_inner.contains(at) {
                    return false;
                }
                let offset =
                    ui::tree_offset(t.step, t.tree.nodes.len(), tree_inner.height as usize);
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

/// Applies one message. Returns whether anything on screen may have changed (the loop redraws
/// only then).
pub fn update(app: &mut App, msg: Msg) -> bool {
    match msg {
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
            app.screen = (w, h);
            // What scrolled may fit now.
            app.detail_scroll = app.detail_scroll.min(app.detail_max_scroll());
            app.help_scroll = app.help_scroll.min(app.help_max_scroll());
            if app
                .wanted_preview()
                .is_some_and(|want| app.preview.requested != Some(want))
            {
                app.request_render();
            }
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
