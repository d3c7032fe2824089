//! The terminal stepper: preview a scene, pick a pixel, step through its ray tree.
//!
//! Pieces, each in its own module:
//! - [`app`]: the `App` state, `Mode`, and `update(&mut App, Msg)`, the one state machine (lesson
//!   mode included: the lesson's steps set the pixel, the options and the selected node);
//! - [`ui`]: the layout and drawing, which returns the frame's geometry as a [`view::View`]
//!   that `update` reads (scroll limits, where the panes are): `app` never lays anything out,
//!   and imports neither `ui` nor the widgets' modules;
//! - [`preview`], [`diagram`], [`detail`]: the half-block preview, the ray diagram, a node's numbers;
//! - [`keys`], [`theme`], [`strings`]: the key map, colours, every sentence shown;
//! - [`sgr16`]: the 16-colour mode's writer (ANSI codes instead of palette selections);
//! - [`worker`]: the threads that render, trace and export;
//! - [`term`]: opening and restoring the terminal, the wait for input, signals and hang-ups.
//!
//! The event loop below is generic over the ratatui `Backend`, so the whole screen is tested with
//! `TestBackend`. It draws only after a message changed something (ratatui then sends only the
//! cells that differ), never clears the screen per frame, and handles every pending event before
//! drawing once, so held-down keys coalesce.

pub mod app;
pub mod detail;
pub mod diagram;
pub mod keys;
pub mod preview;
pub mod scene_view;
pub mod sgr16;
pub mod strings;
pub mod term;
pub mod theme;
pub mod ui;
pub mod view;
pub mod worker;
pub mod wrap;

#[cfg(test)]
mod tests;

use std::io::{IsTerminal, stdout};
use std::sync::Arc;
use std::sync::mpsc::{RecvTimeoutError, TryRecvError};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use ratatui::Terminal;
use ratatui::backend::{Backend, CrosstermBackend};
use ratatui::crossterm::event::{DisableMouseCapture, EnableMouseCapture};
use ratatui::crossterm::execute;
use ratatui::crossterm::terminal::{EnterAlternateScreen, enable_raw_mode};
use raystep::world::World;

use app::{App, Effect, Msg, update};
pub use term::Input;
pub use theme::ColorChoice;
use theme::{ColorMode, Theme};
use worker::Worker;

/// How the stepper shows things: the colour mode asked for, dithering, the export directory
/// offered.
#[derive(Clone, Debug)]
pub struct Display {
    pub color: ColorChoice,
    pub dither: bool,
    pub export_dir: std::path::PathBuf,
}

impl Default for Display {
    fn default() -> Self {
        Display {
            color: ColorChoice::Auto,
            dither: true,
            export_dir: ".".into(),
        }
    }
}

/// Everything the stepper starts from.
pub struct StepConfig {
    pub world: World,
    /// What to call the scene in the status bar.
    pub scene_label: String,
    /// The pixel to select at start (PNG coordinates at `width`).
    pub pixel: Option<(u32, u32)>,
    /// The render width whose pixel coordinates the stepper shows (as `raystep render -w`).
    pub width: u32,
    pub opts: raystep::trace::TraceOptions,
    pub display: Display,
    /// Lesson mode: the lesson pane, its steps entered with N/P (`raystep lesson`).
    pub lesson: Option<raystep::lesson::Lesson>,
}

/// Builds the app of a configuration (the colour mode decided from the environment).
pub fn app_for(config: StepConfig, env: impl Fn(&str) -> Option<String>) -> App {
    let d = config.display;
    let mode = ColorMode::detect(d.color, &env);
    let mut theme = Theme::new(mode);
    theme.dither = d.dither;
    // The Linux console has eight background colours (no 100-107).
    theme.linux = env("TERM").is_some_and(|t| t == "linux" || t.starts_with("linux-"));
    let mut app = App::new(
        Arc::new(config.world),
        config.scene_label,
        config.width,
        config.opts,
        theme,
        config.pixel,
    );
    app.export_dir = d.export_dir;
    if let Some(lesson) = config.lesson {
        app.start_lesson(lesson);
    }
    app
}

/// Opens the stepper on the terminal and runs it until the user quits. The terminal is restored
/// ([`term::restore`]) on return, on error, on panic, when it goes away and on a stop signal
/// (SIGTERM, SIGHUP, SIGQUIT, SIGINT); after a signal or a hang-up the process then ends by that
/// signal.
pub fn run(config: StepConfig) -> anyhow::Result<()> {
    if !stdout().is_terminal() {
        bail!(
            "the stepper needs a terminal; for a text dump of one pixel use `raystep tree SCENE --pixel X,Y`"
        );
    }
    let mut app = app_for(config, |k| std::env::var(k).ok());
    // crossterm drops every colour when NO_COLOR is set; the mode decided above already honours
    // it, so an explicit `--color` over NO_COLOR must still reach the terminal.
    if app.theme.mode != ColorMode::Mono {
        ratatui::crossterm::style::force_color_output(true);
    }
    #[cfg(unix)]
    let mut waiter = term::Waiter::new().context("cannot watch the terminal")?;
    #[cfg(unix)]
    term::start_watchdog().context("cannot install the signal handlers")?;
    #[cfg(unix)]
    let worker = {
        let waker = waiter.waker();
        Worker::spawn(app.world.clone(), move || {
            let _ = waker.wake();
        })
    };
    #[cfg(not(unix))]
    let worker = Worker::spawn(app.world.clone(), || {});
    term::install_panic_hook();
    // Raw mode, the alternate screen, then our terminal over it: its writer turns the 16-colour
    // mode's palette selections into ANSI codes.
    let opened = enable_raw_mode()
        .and_then(|_| execute!(stdout(), EnterAlternateScreen, EnableMouseCapture))
        .and_then(|_| {
            let sixteen = app.theme.mode == ColorMode::Ansi16;
            let mut w = sgr16::Sgr16::new(stdout(), sixteen);
            w.linux = app.theme.linux;
            Terminal::new(CrosstermBackend::new(w))
        });
    let mut terminal = match opened {
        Ok(t) => t,
        Err(e) => {
            term::restore();
            return Err(e).context("cannot open the terminal");
        }
    };
    #[cfg(unix)]
    let result = event_loop(&mut terminal, &mut app, &worker, |t| waiter.next(t));
    #[cfg(not(unix))]
    let result = event_loop(&mut terminal, &mut app, &worker, |t| {
        use ratatui::crossterm::event;
        Ok(if event::poll(t)? {
            Some(Input::Event(event::read()?))
        } else {
            None
        })
    });
    // Quitting cancels the tree and preview in progress.
    drop(worker);
    // A ratatui terminal shows the cursor when dropped, and when that fails (the terminal is
    // gone) says so with `eprintln!`, which panics on a closed stderr: shown here instead, and
    // on failure the terminal is not dropped (the process is ending).
    if terminal.show_cursor().is_ok() {
        drop(terminal);
    } else {
        std::mem::forget(terminal);
    }
    term::restore();
    #[cfg(unix)]
    {
        // A terminal that went away makes drawing fail: that is a hang-up, not an error.
        let gone = result.is_err() && waiter.terminal_gone();
        if let Some(sig) = waiter.stop {
            // End as the signal's default action would have, now that the terminal is restored.
            let _ = signal_hook::low_level::emulate_default_handler(sig);
        }
        if gone {
            return Ok(());
        }
    }
    result
}

/// Carries out the effects `update` asked for, and hands the latest tree request to the worker.
/// Returns whether it handed one.
fn perform(app: &mut App, worker: &Worker) -> anyhow::Result<bool> {
    for e in app.take_effects() {
        match e {
            Effect::MouseCapture(true) => execute!(stdout(), EnableMouseCapture)?,
            Effect::MouseCapture(false) => execute!(stdout(), DisableMouseCapture)?,
            other => worker.submit(other),
        }
    }
    let request = app.take_trace_request();
    let asked = request.is_some();
    if let Some(r) = request {
        worker.trace(r);
    }
    Ok(asked)
}

/// How long the loop waits for a tree before drawing: most trees take a few milliseconds, and
/// the tree pane then shows the new tree at once instead of flashing "tracing…" for a frame.
const QUICK_TRACE: Duration = Duration::from_millis(40);

/// Takes the worker's results until none is waiting, or, while a tree is on its way, until it
/// arrives or `wait` has passed. Returns whether anything changed.
fn take_results(app: &mut App, worker: &Worker, wait: Duration) -> anyhow::Result<bool> {
    let deadline = Instant::now() + wait;
    let mut changed = false;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let msg = if app.trace.pending && !left.is_zero() {
            match worker.done.recv_timeout(left) {
                Ok(msg) => msg,
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => {
                    bail!("internal error: a worker thread stopped")
                }
            }
        } else {
            match worker.done.try_recv() {
                Ok(msg) => msg,
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    bail!("internal error: a worker thread stopped")
                }
            }
        };
        changed |= update(app, msg);
    }
    Ok(changed)
}

/// The loop: draw if something changed, wait for input or a worker's result, update. Ends when
/// the app quits or `next_event` says [`Input::Stop`].
pub fn event_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    app: &mut App,
    worker: &Worker,
    mut next_event: impl FnMut(Duration) -> std::io::Result<Option<Input>>,
) -> anyhow::Result<()> {
    let err = |e: B::Error| anyhow::anyhow!("terminal: {e}");
    let size = terminal.size().map_err(err)?;
    update(app, Msg::Resize(size.width, size.height));
    if perform(app, worker)? {
        take_results(app, worker, QUICK_TRACE)?;
    }
    let mut dirty = true;
    while !app.quit {
        if dirty {
            let mut view = None;
            terminal
                .draw(|f| view = Some(ui::draw(app, f.area(), f.buffer_mut())))
                .map_err(err)?;
            dirty = view.is_some_and(|v| app.drawn(v));
            // A preview of the size just laid out is asked for at once.
            perform(app, worker)?;
        }
        // The workers wake the wait when they finish; the timeout paces the progress shown.
        let wait = if app.preview.rendering || app.trace.pending {
            Duration::from_millis(50)
        } else {
            Duration::from_millis(200)
        };
        let mut timeout = wait;
        // Every pending event before the next frame: repeated keys coalesce into one draw.
        while let Some(input) = next_event(timeout)? {
            let Input::Event(ev) = input else {
                app.quit = true;
                break;
            };
            let tracing = app.trace.pending;
            if let Some(msg) = Msg::from_event(ev) {
                dirty |= update(app, msg);
            }
            if app.quit {
                break;
            }
            // A tree asked for is handed over at once, and the next key waits a moment for it:
            // typed ahead after Enter, `n` steps the new tree, not the old one. Not when the
            // tree before was still on its way: keys held down on slow trees (`+` at a great
            // depth) would each wait.
            if perform(app, worker)? && !tracing {
                dirty |= take_results(app, worker, QUICK_TRACE)?;
            }
            timeout = Duration::ZERO;
        }
        if app.quit {
            break;
        }
        perform(app, worker)?;
        dirty |= take_results(app, worker, Duration::ZERO)?;
        if app.preview.rendering {
            dirty |= update(app, Msg::Progress(worker.rows_done()));
        }
    }
    Ok(())
}
