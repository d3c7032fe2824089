//! `raystep grade`, `raystep tree-diff` and the launcher that confines a student's program
//! (`raystep __grade-sandbox`, not for people): argument checks and output, over
//! `raystep::grade` and `raystep::treediff`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;

use raystep::grade::{self, Launch, Settings, report, runner, sandbox};
use raystep::text::printable_path;
use raystep::treediff;

#[derive(Args, Debug)]
pub struct GradeArgs {
    /// The student's command, run without a shell once per scene, with placeholders {scene},
    /// {out}, {w} and {d}; e.g. "./ray -w {w} -r {d} {scene} {out}".
    #[arg(long, value_name = "CMD")]
    student: String,
    /// The scenes: every .ray file under this folder (recursively), or one .ray file.
    #[arg(long, value_name = "DIR", default_value = ".")]
    scenes: PathBuf,
    /// Where the course's reference images (NAME.ray_sample_D.png) are, if not beside the scenes.
    #[arg(long, value_name = "DIR")]
    reference: Option<PathBuf>,
    /// Image width in pixels ({w}).
    #[arg(short = 'w', long = "width", default_value_t = 300)]
    width: u32,
    /// Maximum recursion depth ({d}).
    #[arg(short = 'r', long = "depth", default_value_t = 3)]
    depth: u32,
    /// A scene passes when the RMS difference on 8-bit values is at most this.
    #[arg(long, default_value_t = 10.0)]
    max_rms: f64,
    /// Seconds a run may take before it is killed with its process group.
    #[arg(long, default_value_t = 60.0)]
    timeout: f64,
    /// Runs at a time.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Write an HTML report (index.html and the images) into this folder.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
    /// Forgive aliasing: compare each pixel with the best match in the reference's 3x3
    /// neighbourhood.
    #[arg(long)]
    neighbourhood: bool,
    /// Do not confine the student's program with Landlock (changed references are still
    /// detected).
    #[arg(long)]
    no_sandbox: bool,
}

pub fn run_grade(a: GradeArgs) -> Result<ExitCode> {
    use raystep::render::MAX_SIDE;
    if a.width == 0 || a.width > MAX_SIDE {
        bail!("width {} is out of range (1 to {MAX_SIDE})", a.width);
    }
    if a.depth > 64 {
        bail!("depth {} is out of range (0 to 64)", a.depth);
    }
    if !(a.max_rms.is_finite() && a.max_rms >= 0.0) {
        bail!("--max-rms {} is not a non-negative number", a.max_rms);
    }
    if !(a.timeout.is_finite() && a.timeout > 0.0 && a.timeout <= 86_400.0) {
        bail!(
            "--timeout {} is out of range (more than 0, at most 86400 seconds)",
            a.timeout
        );
    }
    if a.jobs == 0 || a.jobs > grade::MAX_JOBS {
        bail!(
            "--jobs {} is out of range (1 to {})",
            a.jobs,
            grade::MAX_JOBS
        );
    }
    let student =
        runner::Template::parse(&a.student).map_err(|e| anyhow::anyhow!("--student: {e}"))?;
    let cwd = std::env::current_dir()?;
    let program = runner::resolve_program(&student.program(), &cwd)
        .map_err(|e| anyhow::anyhow!("--student: {e}"))?;
    if let Some(r) = &a.reference {
        if !r.is_dir() {
            bail!("--reference '{}' is not a folder", printable_path(r));
        }
    }
    crate::remove_temp_files_on_signals()?;
    raystep::files::run_on_signals(grade::clean_up_on_signal);
    let temp_root = std::env::temp_dir();
    let exe = std::env::current_exe()?;
    let (launch, confinement) = if a.no_sandbox {
        (
            Launch::Launcher { exe, confine: false },
            "off (--no-sandbox): the student's program can write anywhere this user can; changed scenes and references are detected".to_string(),
        )
    } else {
        match probe(&exe, &temp_root) {
            Ok(Probe::Held(how)) => (
                Launch::Launcher { exe, confine: true },
                format!(
                    "Landlock ({how}): the student's program can write only in its own temporary directory"
                ),
            ),
            Ok(Probe::Unavailable(why)) => {
                let line = format!(
                    "warning: the student's program is not confined ({why}); changed scenes and references are detected instead"
                );
                eprintln!("{}", raystep::text::printable(&line));
                (
                    Launch::Launcher {
                        exe,
                        confine: false,
                    },
                    format!("none ({why}); changed scenes and references are detected"),
                )
            }
            Err(e) => bail!(
                "cannot confine the student's program: {e} (--no-sandbox grades without confinement)"
            ),
        }
    };
    let s = Settings {
        student,
        program,
        scenes: a.scenes.clone(),
        reference: a.reference.clone(),
        width: a.width,
        depth: a.depth,
        max_rms: a.max_rms,
        timeout: Duration::from_secs_f64(a.timeout),
        jobs: a.jobs,
        neighbourhood: a.neighbourhood,
        launch,
        temp_root,
    };
    outln!("confinement: {}", raystep::text::printable(&confinement));
    let g = grade::grade(&s, &mut |r| outln!("{}", grade::format_line(r, &s)))?;
    for f in &g.changed {
        outln!(
            "error: '{}' changed while the student's program ran",
            printable_path(f)
        );
    }
    outln!("{}", grade::format_summary(&g, &s));
    if let Some(dir) = &a.report {
        let ctx = report::Context {
            command: a.student.clone(),
            confinement,
        };
        let index =
            report::write_report(dir, &g, &s, &ctx, &g.inputs).map_err(anyhow::Error::msg)?;
        outln!("report: {}", printable_path(&index));
    }
    Ok(if g.all_passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// What the launcher's probe found.
enum Probe {
    /// The rules held; how far.
    Held(String),
    /// This kernel has no Landlock: why.
    Unavailable(String),
}

/// Runs the launcher's probe. An error is a confinement that did not do what it said (or a
/// probe that could not run): grading then stops rather than run unconfined unawares.
fn probe(exe: &Path, temp_root: &Path) -> Result<Probe, String> {
    let scratch = temp_root.join(format!(
        "raystep-grade-probe-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos())
    ));
    std::fs::create_dir(&scratch)
        .map_err(|e| format!("cannot create '{}': {e}", printable_path(&scratch)))?;
    let out = std::process::Command::new(exe)
        .arg("__grade-sandbox")
        .arg("--probe")
        .arg(&scratch)
        .stdin(std::process::Stdio::null())
        .output();
    let _ = std::fs::remove_dir_all(&scratch);
    let out = out.map_err(|e| format!("cannot run the launcher: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
    match (out.status.code(), text.split_once(": ")) {
        (Some(0), _) if text == "full" => Ok(Probe::Held("all rules enforced".into())),
        (Some(0), _) if text == "partial" => Ok(Probe::Held(
            "file rules enforced; this kernel's Landlock lacks some newer rights".into(),
        )),
        (Some(0), Some(("none", why))) => Ok(Probe::Unavailable(why.to_string())),
        _ => Err(format!(
            "the Landlock probe failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )),
    }
}

#[derive(Args, Debug)]
pub struct SandboxArgs {
    /// The only folder the program may write in.
    #[arg(long, value_name = "DIR")]
    write: Option<PathBuf>,
    /// Refuse to run the program unconfined.
    #[arg(long)]
    confine: bool,
    /// Check the confinement in this empty folder and say how far it held.
    #[arg(long, value_name = "DIR")]
    probe: Option<PathBuf>,
    /// The program and its arguments.
    #[arg(last = true)]
    command: Vec<std::ffi::OsString>,
}

/// The launcher: confines itself, then becomes the student's program. Its messages go to the
/// program's standard error, where `raystep grade` reads the last line.
pub fn run_sandbox(a: SandboxArgs) -> Result<ExitCode> {
    use std::os::unix::process::CommandExt;
    if let Some(dir) = &a.probe {
        match sandbox::probe(dir) {
            Ok(sandbox::Confinement::Full) => outln!("full"),
            Ok(sandbox::Confinement::Partial) => outln!("partial"),
            Ok(sandbox::Confinement::None(why)) => outln!("none: {why}"),
            Err(e) => bail!("{e}"),
        }
        return Ok(ExitCode::SUCCESS);
    }
    // The program dies with the grader, even one killed outright.
    let _ = rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::KILL));
    let (Some(dir), Some((program, args))) = (&a.write, a.command.split_first()) else {
        bail!("usage: raystep __grade-sandbox --write DIR [--confine] -- PROGRAM [ARGS...]");
    };
    if a.confine {
        match sandbox::confine_writes(dir) {
            Ok(sandbox::Confinement::Full | sandbox::Confinement::Partial) => {}
            Ok(sandbox::Confinement::None(why)) => {
                eprintln!("raystep: cannot confine the student's program: {why}");
                return Ok(ExitCode::from(125));
            }
            Err(e) => {
                eprintln!("raystep: cannot confine the student's program: {e}");
                return Ok(ExitCode::from(125));
            }
        }
    }
    let e = std::process::Command::new(program).args(args).exec();
    eprintln!(
        "raystep: cannot run '{}': {e}",
        printable_path(Path::new(program))
    );
    Ok(ExitCode::from(127))
}

#[derive(Args, Debug)]
pub struct TreeDiffArgs {
    /// The reference tree (`raystep tree SCENE --pixel X,Y --format json`).
    a: PathBuf,
    /// The tree to compare with it (e.g. a student's).
    b: PathBuf,
    /// Numbers agree when |a - b| <= T, or <= T * max(|a|, |b|).
    #[arg(long = "tol", value_name = "T", default_value_t = treediff::DEFAULT_TOLERANCE)]
    tol: f64,
}

pub fn run_tree_diff(a: TreeDiffArgs) -> Result<ExitCode> {
    if !(a.tol.is_finite() && a.tol >= 0.0) {
        bail!("--tol {} is not a non-negative number", a.tol);
    }
    let ta = treediff::read_tree(&a.a)?;
    let tb = treediff::read_tree(&a.b)?;
    let d = treediff::diff_trees(&ta, &tb, a.tol).map_err(anyhow::Error::msg)?;
    out!(
        "{}",
        treediff::format_report(&d, &printable_path(&a.a), &printable_path(&a.b))
    );
    Ok(if d.agree() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
