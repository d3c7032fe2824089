//! The `raystep` command: parses the command line and hands over to `cli`. Errors become one line on
//! stderr and exit status 2 here, in one place.

mod bench;
mod cli;
mod cmd_cost;
mod tui;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
