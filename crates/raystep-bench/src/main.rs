//! The benchmark harness: `cargo run --release -p raystep-bench -- [OPTIONS]` measures the built
//! `raystep` against POV-Ray 3.7 and Embree 3 and prints the table of docs/PERFORMANCE.md. Kept
//! out of the user's binary: it compiles C, runs processes and may install packages.

/// `println!` for the report: a closed pipe ends the program quietly with status 0.
macro_rules! outln {
    ($($arg:tt)*) => { $crate::emit(&format!("{}\n", format_args!($($arg)*))) };
}

/// `print!` counterpart of [`outln!`].
macro_rules! out {
    ($($arg:tt)*) => { $crate::emit(&format!($($arg)*)) };
}

mod bench;

use std::process::ExitCode;

use clap::Parser;

/// Measure raystep against POV-Ray 3.7 and the targets of docs/PERFORMANCE.md.
#[derive(Parser, Debug)]
#[command(name = "raystep-bench")]
struct Cli {
    #[command(flatten)]
    args: bench::BenchArgs,
}

/// Writes report text to stdout; exits quietly if the reader has gone away.
fn emit(text: &str) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write output: {e}");
        std::process::exit(2);
    }
}

fn main() -> ExitCode {
    match bench::run(Cli::parse().args) {
        Ok(code) => code,
        Err(e) => {
            use std::io::Write;
            let line = raystep::text::printable(&format!("{e:#}")).into_owned();
            let _ = writeln!(std::io::stderr(), "error: {line}");
            ExitCode::from(2)
        }
    }
}
