//! The terminal stepper: preview a scene, pick a pixel, step through its ray tree.
//!
//! Pieces, each in its own module:
//! - [`app`]: the `App` state, `Mode`, and `update(&mut App, Msg)`, the one state machine (lesson
//!   mode included: the lesson's steps set the pixel, the options and the selected node);
//! - [`ui`]: the layout and `impl Widget for &App` (drawing only);
//! - [`preview`], [`diagram`], [`detail`]: the half-block preview, the ray diagram, a node's numbers;
//! - [`keys`], [`theme`], [`strings`]: the key map, colours, every sentence shown;
//! - [`sgr16`]: the 16-colour mode's writer (ANSI codes instead of palette selections);
//! - [`worker`]: the render thread.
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
pub mod sgr16;
pub mod strings;
pub mod theme;
pub mod ui;
pub mod worker;

#[cfg(test)]
mod tests;

use std::io::{IsTerminal, Write, stdout};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::TryRecvError;
use std::time::Duration;

use anyhow::{Context, bail};
use ratatui::Terminal;
use ratatui::backend::{Backend, CrosstermBackend};
use ratatui::crossterm::event::{
    self, DisableMouseCapture, EnableMouseCapture, Event, KeyCode, KeyEvent, KeyModifiers,
};
use ratatui::crossterm::execute;
use raystep::world::World;

use app::{App, Effect, Msg, update};
use theme::{ColorMode, Theme};
use worker::Worker;

/// How the preview uses colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorChoice {
    Auto,
    Truecolor,
    #[value(name = "256")]
    Ansi256,
    #[value(name = "16")]
    Ansi16,
    Mono,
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
    pub color: ColorChoice,
    /// Lesson mode: the lesson pane, its steps entered with N/P (`raystep lesson`).
    pub lesson: Option<raystep::lesson::Lesson>,
}

/// Builds the app of a configuration (the colour mode decided from the environment).
pub fn app_for(config: StepConfig, env: impl Fn(&str) -> Option<String>) -> App {
    let mode = ColorMode::detect(config.color, env);
    let mut app = App::new(
        Arc::new(config.world),
        config.scene_label,
        config.width,
        config.opts,
        Theme::new(mode),
        config.pixel,
    );
    if let Some(lesson) = config.lesson {
        app.start_lesson(lesson);
    }
    app
}

/// Signals that end the stepper as the user's quit would, so that the terminal is restored before
/// the process ends by the signal: `kill` (SIGTERM), a closed terminal or SSH session (SIGHUP),
/// SIGQUIT. SIGINT does not arrive in raw mode (Ctrl-C is a key).
#[cfg(unix)]
const STOP_SIGNALS: [i32; 3] = [
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
    signal_hook::consts::SIGQUIT,
];

/// Opens the stepper on the terminal and runs it until the user quits. The terminal is restored
/// on return, on error, on panic (ratatui's hook, plus ours that turns mouse capture off) and on
/// the [`STOP_SIGNALS`], after which the process ends by that signal.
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
    // The last stop signal received (0: none); the event loop polls it between events.
    let signalled = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    #[cfg(unix)]
    for sig in STOP_SIGNALS {
        signal_hook::flag::register_usize(sig, signalled.clone(), sig as usize)
            .context("cannot install the signal handlers")?;
    }
    let worker = Worker::spawn(app.world.clone());
    // ratatui's set-up (raw mode, alternate screen, its restoring panic hook), then our own
    // terminal over it: its writer turns the 16-colour mode's palette selections into ANSI codes.
    let opened = ratatui::try_init().and_then(|_| {
        let sixteen = app.theme.mode == ColorMode::Ansi16;
        Terminal::new(CrosstermBackend::new(sgr16::Sgr16::new(stdout(), sixteen)))
    });
    let mut terminal = match opened {
        Ok(t) => t,
        Err(e) => {
            ratatui::restore();
            return Err(e).context("cannot open the terminal");
        }
    };
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let _ = execute!(stdout(), DisableMouseCapture);
        previous(info);
    }));
    let result = execute!(stdout(), EnableMouseCapture)
        .context("cannot enable mouse capture")
        .and_then(|_| {
            event_loop(&mut terminal, &mut app, &worker, |t| {
                if signalled.load(Ordering::Relaxed) != 0 {
                    // A stop signal: quit as Ctrl-C does.
                    return Ok(Some(Event::Key(KeyEvent::new(
                        KeyCode::Char('c'),
                        KeyModifiers::CONTROL,
                    ))));
                }
                match event::poll(t) {
                    Ok(true) => event::read().map(Some),
                    Ok(false) => Ok(None),
                    // The signal woke the wait: the next call quits.
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(None),
                    Err(e) => Err(e),
                }
            })
        });
    let _ = execute!(stdout(), DisableMouseCapture);
    ratatui::restore();
    let _ = stdout().flush();
    #[cfg(unix)]
    if let sig @ 1.. = signalled.load(Ordering::Relaxed) {
        // End as the signal's default action would have, now that the terminal is restored.
        let _ = signal_hook::low_level::emulate_default_handler(sig as i32);
    }
    result
}

/// Carries out the effects `update` asked for.
fn perform(app: &mut App, worker: &Worker) -> anyhow::Result<()> {
    for e in app.take_effects() {
        match e {
            Effect::MouseCapture(true) => execute!(stdout(), EnableMouseCapture)?,
            Effect::MouseCapture(false) => execute!(stdout(), DisableMouseCapture)?,
            other => worker.submit(other),
        }
    }
    Ok(())
}

/// The loop: draw if something changed, wait for an event or a finished render, update.
pub fn event_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    app: &mut App,
    worker: &Worker,
    mut next_event: impl FnMut(Duration) -> std::io::Result<Option<Event>>,
) -> anyhow::Result<()> {
    let err = |e: B::Error| anyhow::anyhow!("terminal: {e}");
    let size = terminal.size().map_err(err)?;
    update(app, Msg::Resize(size.width, size.height));
    perform(app, worker)?;
    let mut dirty = true;
    while !app.quit {
        if dirty {
            terminal
                .draw(|f| f.render_widget(&*app, f.area()))
                .map_err(err)?;
            dirty = false;
        }
        let wait = if app.preview.rendering {
            Duration::from_millis(50)
        } else {
            Duration::from_millis(200)
        };
        let mut timeout = wait;
        // Every pending event before the next frame: repeated keys coalesce into one draw.
        while let Some(ev) = next_event(timeout)? {
            if let Some(msg) = Msg::from_event(ev) {
                dirty |= update(app, msg);
            }
            if app.quit {
                break;
            }
            timeout = Duration::ZERO;
        }
        loop {
            match worker.done.try_recv() {
                Ok(msg) => dirty |= update(app, msg),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    bail!("internal error: the render thread stopped")
                }
            }
        }
        if app.preview.rendering {
            dirty |= update(app, Msg::Progress(worker.rows_done()));
        }
        perform(app, worker)?;
    }
    Ok(())
}
