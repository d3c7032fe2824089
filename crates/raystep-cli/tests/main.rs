//! The `raystep` command's integration tests, one binary (`cargo test -p raystep-cli`): they run
//! the built program.
//!
//! - `cli`: every subcommand's output, errors and exit statuses, files written atomically
//! - `grade`: grading a student's tracer over a folder of scenes
//! - `tui_tmux`: the stepper end to end in a real terminal (tmux; skipped without it)

mod cli;
mod grade;
mod tui_tmux;
