//! The `raystep` command: parses the command line and hands over to `cli`. Errors become one line on
//! stderr and exit status 2 here, in one place.

/// `println!` for command output: a closed pipe (`raystep tree ... | head`) ends the program quietly
/// with status 0 instead of panicking, as Unix tools do.
macro_rules! outln {
    ($($arg:tt)*) => { $crate::emit(&format!("{}\n", format_args!($($arg)*))) };
}

/// `print!` counterpart of [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => { $crate::emit(&format!($($arg)*)) };
}

mod cli;
mod cmd_cost;
mod cmd_grade;
mod huge_pages;
mod serve;
mod tui;

#[global_allocator]
static ALLOCATOR: huge_pages::HugePages = huge_pages::HugePages;

use std::process::ExitCode;

/// Writes command output to stdout; exits quietly if the reader has gone away.
fn emit(text: &str) {
    emit_bytes(text.as_bytes());
}

/// [`emit`] for bytes (a PNG streamed to standard output).
fn emit_bytes(bytes: &[u8]) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_all(bytes).and_then(|()| stdout.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write output: {e}");
        std::process::exit(2);
    }
}

/// See [`raystep::files::remove_temp_files_on_signals`].
/// (Shared by the commands that write files: `cli` and `cmd_grade`.)
fn remove_temp_files_on_signals() -> anyhow::Result<()> {
    #[cfg(unix)]
    anyhow::Context::context(
        raystep::files::remove_temp_files_on_signals(),
        "cannot install the signal handlers",
    )?;
    Ok(())
}

fn main() -> ExitCode {
    match cli::run() {
        Ok(code) => code,
        Err(e) => {
            // Control characters (from a scene's strings or a file name) are escaped: an error
            // line must not drive the terminal. Not `eprintln!`, which panics when stderr is gone
            // (a terminal that hung up).
            use std::io::Write;
            let line = raystep::text::printable(&format!("{e:#}")).into_owned();
            let _ = writeln!(std::io::stderr(), "error: {line}");
            ExitCode::from(2)
        }
    }
}
