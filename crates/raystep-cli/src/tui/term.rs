//! The terminal the stepper runs on: opening it, putting it back however the stepper ends, and
//! waiting for input in a way that also wakes on signals and on the worker threads, and notices a
//! terminal that has gone away.
//!
//! Why not crossterm's `event::poll` alone: once the terminal is gone (the SSH connection
//! dropped, tmux was killed) the tty reads end-of-file, and crossterm's reader retries that read
//! forever inside `poll`, never returning. So the wait happens here, on our own poller, and
//! crossterm is only asked to read when the tty has input and has not hung up. A hang-up ends the
//! stepper as SIGHUP would. Stop signals wake the same poller, so they act at once even while
//! the stepper waits for a key.
//!
//! A watchdog thread receives the stop signals too: if the stepper has not ended half a second
//! after one (its main thread stuck, which nothing should make it), the watchdog restores the
//! terminal and ends the process by that signal itself.

use std::io::{Write, stdout};
use std::time::Duration;

use ratatui::crossterm::cursor::Show;
use ratatui::crossterm::event::{DisableMouseCapture, Event};
use ratatui::crossterm::execute;
use ratatui::crossterm::terminal::{LeaveAlternateScreen, disable_raw_mode};

/// Puts the terminal back as the stepper found it: raw mode off, the main screen, no mouse
/// reporting, the cursor shown. Each step is tried whatever became of the others (on a terminal
/// that is gone they all fail, quietly).
pub fn restore() {
    let _ = disable_raw_mode();
    restore_screen(&mut stdout());
}

/// The escape-sequence part of [`restore`], written to `out`. The cursor is shown last, on the
/// main screen, so that no terminal's per-screen state can hide it again.
pub fn restore_screen(out: &mut impl Write) {
    let _ = execute!(out, LeaveAlternateScreen);
    let _ = execute!(out, DisableMouseCapture);
    let _ = execute!(out, Show);
    let _ = out.flush();
}

/// Restores the terminal before a panic's message is printed (it would otherwise be printed on
/// the alternate screen and vanish with it).
pub fn install_panic_hook() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore();
        previous(info);
    }));
}

/// How long the watchdog gives the stepper to end by itself after a stop signal.
/// What the wait for input brought.
#[derive(Debug)]
pub enum Input {
    Event(Event),
    /// The stepper must end now: the terminal went away, or a stop signal arrived.
    Stop,
}

#[cfg(unix)]
const GRACE: Duration = Duration::from_millis(500);

#[cfg(unix)]
pub use unix::{Waiter, start_watchdog};

#[cfg(unix)]
mod unix {
    use std::fs::File;
    use std::io::{self, IsTerminal};
    use std::os::fd::{AsRawFd, RawFd};
    use std::sync::Arc;
    use std::time::Duration;

    use mio::unix::SourceFd;
    use mio::{Events, Interest, Poll, Token, Waker};
    use ratatui::crossterm::event;
    use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM, SIGWINCH};
    use signal_hook_mio::v1_0::Signals;

    use super::Input;
    use super::{GRACE, restore};

    /// Signals that end the stepper as the user's quit would, so that the terminal is restored
    /// before the process ends by the signal: `kill` (SIGTERM), a closed terminal or SSH session
    /// (SIGHUP), SIGQUIT, and SIGINT sent by another process (in raw mode Ctrl-C is a key).
    pub const STOP_SIGNALS: [i32; 4] = [SIGTERM, SIGHUP, SIGQUIT, SIGINT];

    const TTY: Token = Token(0);
    const SIGNALS: Token = Token(1);
    const WAKE: Token = Token(2);

    /// The wait for the next input: key, mouse, resize, stop signal or a worker's result.
    pub struct Waiter {
        poll: Poll,
        events: Events,
        signals: Signals,
        waker: Arc<Waker>,
        /// The tty crossterm reads, opened here when it is not standard input.
        _tty: Option<File>,
        /// Events crossterm may hold already parsed: asked for before waiting again.
        buffered: bool,
        /// Why the stepper must end, as the signal to end by (a hang-up as SIGHUP).
        pub stop: Option<i32>,
    }

    impl Waiter {
        pub fn new() -> io::Result<Waiter> {
            let poll = Poll::new()?;
            // The tty crossterm reads: standard input if it is a terminal, else /dev/tty.
            let (fd, tty): (RawFd, Option<File>) = if io::stdin().is_terminal() {
                (io::stdin().as_raw_fd(), None)
            } else {
                let f = File::open("/dev/tty")?;
                (f.as_raw_fd(), Some(f))
            };
            poll.registry()
                .register(&mut SourceFd(&fd), TTY, Interest::READABLE)?;
            let mut wanted = STOP_SIGNALS.to_vec();
            // crossterm sees the resize through its own handler; this only wakes the wait.
            wanted.push(SIGWINCH);
            let mut signals = Signals::new(wanted)?;
            poll.registry()
                .register(&mut signals, SIGNALS, Interest::READABLE)?;
            let waker = Arc::new(Waker::new(poll.registry(), WAKE)?);
            // crossterm sets up its reader, and its own resize handler, on its first poll: done
            // now, or a resize before the first key would be lost.
            let buffered = event::poll(Duration::ZERO)?;
            Ok(Waiter {
                poll,
                events: Events::with_capacity(8),
                signals,
                waker,
                _tty: tty,
                buffered,
                stop: None,
            })
        }

        /// What wakes the wait from another thread (the workers, with a result).
        pub fn waker(&self) -> Arc<Waker> {
            self.waker.clone()
        }

        /// Waits up to `timeout` for the next input; `None` when the time is up or only a
        /// worker's result arrived.
        pub fn next(&mut self, timeout: Duration) -> io::Result<Option<Input>> {
            if self.stop.is_some() {
                return Ok(Some(Input::Stop));
            }
            if self.buffered {
                if let Some(ev) = read_ready()? {
                    return Ok(Some(Input::Event(ev)));
                }
                self.buffered = false;
            }
            match self.poll.poll(&mut self.events, Some(timeout)) {
                Ok(()) => {}
                // A signal not ours interrupted the wait.
                Err(e) if e.kind() == io::ErrorKind::Interrupted => return Ok(None),
                Err(e) => return Err(e),
            }
            let mut readable = false;
            for ev in self.events.iter() {
                match ev.token() {
                    TTY if ev.is_read_closed() || ev.is_error() => {
                        self.stop.get_or_insert(SIGHUP);
                    }
                    TTY => readable = true,
                    SIGNALS => {
                        for sig in self.signals.pending() {
                            if sig == SIGWINCH {
                                readable = true;
                            } else {
                                self.stop.get_or_insert(sig);
                            }
                        }
                    }
                    _ => {}
                }
            }
            if self.stop.is_some() {
                return Ok(Some(Input::Stop));
            }
            if readable {
                if let Some(ev) = read_ready()? {
                    // A read takes all the bytes there are and may parse several events; the
                    // poller will not report those bytes again.
                    self.buffered = true;
                    return Ok(Some(Input::Event(ev)));
                }
            }
            Ok(None)
        }

        /// Whether the tty has hung up, asked without waiting (after an error, to tell a
        /// terminal that went away from a real failure).
        pub fn terminal_gone(&mut self) -> bool {
            if self.stop == Some(SIGHUP) {
                return true;
            }
            if self
                .poll
                .poll(&mut self.events, Some(Duration::ZERO))
                .is_ok()
                && self
                    .events
                    .iter()
                    .any(|e| e.token() == TTY && (e.is_read_closed() || e.is_error()))
            {
                self.stop.get_or_insert(SIGHUP);
                return true;
            }
            false
        }
    }

    /// An event crossterm has or can read at once.
    fn read_ready() -> io::Result<Option<event::Event>> {
        if event::poll(Duration::ZERO)? {
            event::read().map(Some)
        } else {
            Ok(None)
        }
    }

    /// Starts the watchdog thread (see the module documentation).
    pub fn start_watchdog() -> io::Result<()> {
        let mut signals = signal_hook::iterator::Signals::new(STOP_SIGNALS)?;
        std::thread::Builder::new()
            .name("raystep-watchdog".into())
            .spawn(move || {
                if let Some(sig) = signals.forever().next() {
                    std::thread::sleep(GRACE);
                    // Still running: the main thread is stuck.
                    restore();
                    let _ = signal_hook::low_level::emulate_default_handler(sig);
                    std::process::exit(128 + sig);
                }
            })?;
        Ok(())
    }
}
