//! One client's stepper: the local stepper's `App`, `update` and view, fed by the bytes of the
//! SSH channel and drawn into it at the client's pty size.
//!
//! The loop is event-driven: it sleeps until input, a window change, a worker's result, the
//! instructor's move, the shutdown, or one of its deadlines (the idle timeout, an Esc waiting for
//! the rest of its sequence, the short wait for a tree before drawing). An idle session costs a
//! parked task. It draws only after something changed, once for all the events that were
//! waiting, and ratatui sends only the cells that differ.

use std::collections::HashMap;
use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::cursor::{Hide, Show};
use ratatui::crossterm::event::{
    DisableMouseCapture, EnableMouseCapture, Event, KeyCode, KeyEvent, KeyModifiers,
};
use ratatui::crossterm::queue;
use ratatui::crossterm::terminal::{EnterAlternateScreen, LeaveAlternateScreen};
use ratatui::layout::Rect;
use ratatui::{Terminal, TerminalOptions, Viewport};
use raystep::lesson::Lesson;
use raystep::trace::TraceOptions;
use raystep::world::World;
use russh::ChannelId;
use russh::server::Handle;
use tokio::sync::{mpsc, watch};
use tokio::time::{Instant, sleep_until};

use super::input::{self, Decoder};
use super::limits::{INPUT_BURST, INPUT_PER_SECOND, TokenBucket};
use super::pool::{Client, Pool};
use crate::tui::ColorChoice;
use crate::tui::app::{App, Effect, Lead, Msg, update};
use crate::tui::keys::{self, Action};
use crate::tui::sgr16::Sgr16;
use crate::tui::theme::{ColorMode, Theme};

/// What every session starts from (the served scene or lesson).
pub struct Served {
    pub world: Arc<World>,
    pub scene_label: String,
    pub width: u32,
    pub opts: TraceOptions,
    pub pixel: Option<(u32, u32)>,
    pub lesson: Option<Lesson>,
}

/// Who a session is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Leads: the students follow where the instructor goes.
    Instructor,
    Student,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Instructor => "instructor",
            Role::Student => "student",
        }
    }
}

/// What the SSH side hands a session.
pub enum Input {
    Data(Vec<u8>),
}

/// The server-wide things a session uses.
#[derive(Clone)]
pub struct Common {
    pub served: Arc<Served>,
    pub pool: Pool,
    /// Where the instructor is (`None` until an instructor has been on).
    pub lead: Arc<watch::Sender<Option<Lead>>>,
    pub shutdown: watch::Receiver<bool>,
    pub idle_timeout: Duration,
}

/// One session's own inputs.
pub struct Setup {
    pub role: Role,
    /// The client's environment (TERM from the pty request, COLORTERM and NO_COLOR if sent).
    pub env: HashMap<String, String>,
    pub input: mpsc::Receiver<Input>,
    pub size: watch::Receiver<(u16, u16)>,
    pub handle: Handle,
    pub channel: ChannelId,
}

/// Why a session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Quit,
    Disconnected,
    Idle,
    Shutdown,
    /// The client stopped reading what was sent.
    Stalled,
}

impl End {
    pub fn name(self) -> &'static str {
        match self {
            End::Quit => "quit",
            End::Disconnected => "disconnected",
            End::Idle => "idle timeout",
            End::Shutdown => "server shutdown",
            End::Stalled => "client stopped reading",
        }
    }
}

/// The longest a frame may wait for the client to take it before the session is ended.
const SEND_TIMEOUT: Duration = Duration::from_secs(20);

/// How long the loop waits for a tree before drawing (as the local stepper: the tree pane shows
/// the new tree at once instead of flashing "tracing…").
const QUICK_TRACE: Duration = Duration::from_millis(40);

/// The bytes ratatui writes, collected for the channel.
#[derive(Clone, Default)]
struct Sink(Arc<Mutex<Vec<u8>>>);

impl Sink {
    fn take(&self) -> Vec<u8> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

type SshTerminal = Terminal<CrosstermBackend<Sgr16<Sink>>>;

/// The session's state besides the app.
struct Session {
    app: App,
    role: Role,
    following: bool,
    terminal: SshTerminal,
    sink: Sink,
    client: Client,
    handle: Handle,
    channel: ChannelId,
    bucket: TokenBucket,
    /// The moment a tree was asked for, while the frame waits for it.
    hold: Option<Instant>,
}

/// Runs a session until it ends, and says why.
pub async fn run(common: Common, setup: Setup) -> End {
    let Setup {
        role,
        env,
        mut input,
        mut size,
        handle,
        channel,
    } = setup;
    let served = &common.served;
    let mode = ColorMode::detect(ColorChoice::Auto, |k| env.get(k).cloned());
    let mut app = App::new(
        served.world.clone(),
        served.scene_label.clone(),
        served.width,
        served.opts,
        Theme::new(mode),
        served.pixel,
    );
    app.export_refused = Some(EXPORT_OFF);
    if let Some(l) = &served.lesson {
        app.start_lesson(l.clone());
    }
    let (results_tx, mut results) = mpsc::unbounded_channel();
    let client = common.pool.join(results_tx);
    let sink = Sink::default();
    let (w, h) = *size.borrow_and_update();
    let backend = CrosstermBackend::new(Sgr16::new(sink.clone(), mode == ColorMode::Ansi16));
    let terminal = match Terminal::with_options(
        backend,
        TerminalOptions {
            viewport: Viewport::Fixed(Rect::new(0, 0, w, h)),
        },
    ) {
        Ok(t) => t,
        Err(_) => return End::Disconnected,
    };
    let mut s = Session {
        app,
        role,
        following: false,
        terminal,
        sink,
        client,
        handle,
        channel,
        bucket: TokenBucket::new(INPUT_BURST, INPUT_PER_SECOND, Instant::now().into_std()),
        hold: None,
    };
    {
        let mut out = s.sink.clone();
        let _ = queue!(out, EnterAlternateScreen, EnableMouseCapture, Hide);
    }
    update(&mut s.app, Msg::Resize(w, h));
    let mut lead = common.lead.subscribe();
    if role == Role::Student {
        s.following = true;
        if let Some(l) = lead.borrow_and_update().clone() {
            s.app.follow(&l);
        }
    }
    s.perform();
    let mut shutdown = common.shutdown.clone();
    let mut decoder = Decoder::new();
    let mut esc_at = Instant::now();
    let mut idle_at = Instant::now() + common.idle_timeout;
    let mut dirty = true;
    let mut events = Vec::new();
    let end = loop {
        if dirty && s.hold.is_none() {
            match s.draw().await {
                Err(end) => break end,
                // What the frame laid out asks for (a preview of the pane's new size) is
                // asked for at once, and drawn when it changed anything, as the local loop does.
                Ok(again) => {
                    s.perform();
                    dirty = again;
                }
            }
        }
        let esc_pending = decoder.waiting();
        let hold_until = s.hold.map(|t| t + QUICK_TRACE);
        tokio::select! {
            biased;
            _ = shutdown.changed() => break End::Shutdown,
            msg = input.recv() => {
                let Some(Input::Data(bytes)) = msg else { break End::Disconnected };
                let now = Instant::now();
                idle_at = now + common.idle_timeout;
                esc_at = now + input::ESC_WAIT;
                decoder.feed(&bytes, &mut events);
            }
            changed = size.changed() => {
                if changed.is_err() {
                    break End::Disconnected;
                }
                let (w, h) = *size.borrow_and_update();
                if s.terminal.resize(Rect::new(0, 0, w, h)).is_err() {
                    break End::Disconnected;
                }
                dirty |= update(&mut s.app, Msg::Resize(w, h));
            }
            Some(msg) = results.recv() => {
                dirty |= update(&mut s.app, msg);
                // Every result that came with it, before one frame.
                while let Ok(msg) = results.try_recv() {
                    dirty |= update(&mut s.app, msg);
                }
                if !s.app.trace.pending {
                    s.hold = None;
                }
            }
            changed = lead.changed(), if s.following => {
                if changed.is_ok() {
                    let l = lead.borrow_and_update().clone();
                    if let Some(l) = l {
                        dirty |= s.app.follow(&l);
                    }
                }
            }
            _ = sleep_until(esc_at), if esc_pending => decoder.flush(&mut events),
            _ = sleep_until(hold_until.unwrap_or(idle_at)), if hold_until.is_some() => {
                s.hold = None;
            }
            _ = sleep_until(idle_at) => break End::Idle,
        }
        if !events.is_empty() {
            dirty |= s.handle_events(&mut events, &lead);
        }
        if s.app.quit {
            break End::Quit;
        }
        s.perform();
        if role == Role::Instructor {
            let here = s.app.lead();
            common.lead.send_if_modified(|l| {
                let changed = l.as_ref() != Some(&here);
                if changed {
                    *l = Some(here);
                }
                changed
            });
        }
    };
    s.close(end).await;
    end
}

impl Session {
    /// Applies the decoded events; returns whether the screen may have changed.
    fn handle_events(
        &mut self,
        events: &mut Vec<Event>,
        lead: &watch::Receiver<Option<Lead>>,
    ) -> bool {
        let mut dirty = false;
        let now = Instant::now().into_std();
        for ev in events.drain(..) {
            if !self.bucket.take(now) {
                continue;
            }
            let Event::Key(k) = ev else {
                if let Some(msg) = Msg::from_event(ev) {
                    dirty |= self.student_moves(&msg) | update(&mut self.app, msg);
                }
                continue;
            };
            if self.role == Role::Student {
                if k.code == KeyCode::Char('f') && no_modifiers(&k) {
                    dirty |= self.toggle_follow(lead);
                    continue;
                }
                if k.code == KeyCode::Char('F') {
                    // `f` follows here: refraction is on Shift+F.
                    let k = KeyEvent::new(KeyCode::Char('f'), KeyModifiers::NONE);
                    dirty |= self.student_moves(&Msg::Key(k)) | update(&mut self.app, Msg::Key(k));
                    continue;
                }
            }
            let msg = Msg::Key(k);
            dirty |= self.student_moves(&msg) | update(&mut self.app, msg);
        }
        dirty
    }

    /// A following student who moves (a key or click that changes the pixel, node, options or
    /// lesson step) is free from then on. Returns whether that happened.
    fn student_moves(&mut self, msg: &Msg) -> bool {
        if self.role != Role::Student || !self.following {
            return false;
        }
        let moves = match msg {
            Msg::Key(k) => keys::action_in(k, self.app.lesson.is_some()).is_some_and(|a| {
                !matches!(
                    a,
                    Action::Help
                        | Action::Back
                        | Action::Quit
                        | Action::SwitchPane
                        | Action::ScrollDown
                        | Action::ScrollUp
                        | Action::ToggleMouse
                        | Action::Export
                        | Action::RevealAnswer
                )
            }),
            Msg::Mouse(m) => matches!(m.kind, ratatui::crossterm::event::MouseEventKind::Down(_)),
            _ => false,
        };
        if moves {
            self.following = false;
        }
        moves
    }

    fn toggle_follow(&mut self, lead: &watch::Receiver<Option<Lead>>) -> bool {
        self.following = !self.following;
        let l = lead.borrow().clone();
        if self.following {
            if let Some(l) = l {
                self.app.follow(&l);
            }
        }
        true
    }

    /// Carries out the effects `update` asked for: previews and trees to the shared pool, mouse
    /// capture to the client; exports are refused (nothing is written on the server).
    fn perform(&mut self) {
        for e in self.app.take_effects() {
            match e {
                Effect::Render {
                    generation,
                    settings,
                    objects,
                } => self.client.render(generation, settings, objects),
                Effect::Export { .. } => {
                    self.app.message = Some(EXPORT_OFF.into());
                }
                Effect::MouseCapture(on) => {
                    let mut out = self.sink.clone();
                    let _ = if on {
                        queue!(out, EnableMouseCapture)
                    } else {
                        queue!(out, DisableMouseCapture)
                    };
                }
            }
        }
        if let Some(r) = self.app.take_trace_request() {
            let waiting = self.app.trace.pending;
            self.client.trace(r);
            if waiting && self.hold.is_none() {
                self.hold = Some(Instant::now());
            }
        }
    }

    /// Draws the frame, hands its geometry to the app ([`App::drawn`]) and sends what changed.
    /// Returns whether the app wants another frame.
    async fn draw(&mut self) -> Result<bool, End> {
        self.app.tag = Some(match (self.role, self.following) {
            (Role::Instructor, _) => " instructor ",
            (Role::Student, true) => " following · f: free ",
            (Role::Student, false) => " free · f: follow ",
        });
        self.app.follow_key = self.role == Role::Student;
        // `app` must not live across the await below: the App holds a RefCell (not Sync).
        let mut view = None;
        let drawn = {
            let app = &self.app;
            self.terminal.draw(|f| {
                let area = f.area();
                view = Some(crate::tui::ui::draw(app, area, f.buffer_mut()));
            })
        };
        if drawn.is_err() {
            return Err(End::Disconnected);
        }
        let again = view.is_some_and(|v| self.app.drawn(v));
        self.send().await?;
        Ok(again)
    }

    async fn send(&mut self) -> Result<(), End> {
        let bytes = self.sink.take();
        if bytes.is_empty() {
            return Ok(());
        }
        match tokio::time::timeout(SEND_TIMEOUT, self.handle.data(self.channel, bytes)).await {
            Ok(Ok(())) => Ok(()),
            Ok(Err(_)) => Err(End::Disconnected),
            Err(_) => Err(End::Stalled),
        }
    }

    /// Restores the client's terminal, says why the session ended, and closes the channel.
    async fn close(mut self, end: End) {
        if matches!(end, End::Disconnected | End::Stalled) {
            return;
        }
        {
            let mut out = self.sink.clone();
            let _ = queue!(out, DisableMouseCapture, Show, LeaveAlternateScreen);
            let why = match end {
                End::Idle => Some("raystep: the session was idle too long and is closed.\r\n"),
                End::Shutdown => Some("raystep: the server is shutting down. Goodbye.\r\n"),
                _ => None,
            };
            if let Some(why) = why {
                let _ = out.write_all(why.as_bytes());
            }
        }
        let _ = self.send().await;
        let _ = self.handle.exit_status_request(self.channel, 0).await;
        let _ = self.handle.eof(self.channel).await;
        let _ = self.handle.close(self.channel).await;
    }
}

fn no_modifiers(k: &KeyEvent) -> bool {
    !k.modifiers
        .intersects(KeyModifiers::CONTROL | KeyModifiers::ALT)
}

/// What a served session says when `e` is pressed.
pub const EXPORT_OFF: &str = "export is off over SSH: nothing is written on the server";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tui::worker;

    /// Traces what the app asked for, as the pool would, until nothing is asked.
    fn settle(app: &mut App) {
        while let Some(r) = app.take_trace_request() {
            let result = worker::trace(&app.world.clone(), &r, None);
            update(
                app,
                Msg::TraceFinished {
                    generation: r.generation,
                    result,
                },
            );
        }
        app.take_effects();
    }

    #[test]
    fn a_follower_goes_to_the_leaders_lesson_step_pixel_options_and_node() {
        let l = raystep::lesson::find("1").unwrap();
        assert!(l.steps.len() >= 2);
        let world = Arc::new(raystep::lesson::load_world(&l).unwrap());
        let make = || {
            let first = &l.steps[0];
            let mut a = App::new(
                world.clone(),
                "lesson".into(),
                l.width,
                l.options(first),
                Theme::new(ColorMode::Mono),
                Some(l.pixel(first)),
            );
            a.start_lesson(l.clone());
            update(&mut a, Msg::Resize(80, 24));
            settle(&mut a);
            a
        };
        let key = |c| Msg::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE));
        let mut leader = make();
        let mut follower = make();
        // The leader: the next lesson step, the depth down one, a pixel to the right traced,
        // the second node.
        for c in ['N', '-', 'l', 't', 'n'] {
            update(&mut leader, key(c));
            settle(&mut leader);
        }
        let there = leader.lead();
        assert_eq!(there.lesson_step, Some(1));
        assert!(there.node.is_some());
        assert_ne!(follower.lead(), there);
        assert!(follower.follow(&there));
        settle(&mut follower);
        assert_eq!(follower.lead(), there);
        // Already there: nothing changes.
        assert!(!follower.follow(&there));
    }
}
