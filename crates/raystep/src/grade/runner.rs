//! Running a student's program once: an argument template expanded without a shell, a process
//! group of its own killed as a whole when the program ends or its time is up, the last line of
//! what it wrote to standard error.
//!
//! The template is split into words like a shell would split plain words and quotes, but nothing
//! else a shell does happens: no variables, globs, pipes or redirections (`$HOME`, `*`, `|`, `>`
//! are ordinary characters), so a scene's name can never become a command. Placeholders may
//! appear anywhere in a word, quoted or not.

use std::ffi::OsString;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// One piece of a template word.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Piece {
    Text(String),
    Scene,
    Out,
    Width,
    Depth,
}

/// The student's command line with its placeholders: `{scene}` (the scene file, an absolute
/// path), `{out}` (the PNG to write, an absolute path with a random name), `{w}` (the width) and
/// `{d}` (the recursion depth). `{{` and `}}` are literal braces.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Template {
    words: Vec<Vec<Piece>>,
}

/// The values of a template's placeholders.
#[derive(Clone, Copy, Debug)]
pub struct Values<'a> {
    /// `{scene}`: the scene file.
    pub scene: &'a Path,
    /// `{out}`: the image the program must write.
    pub out: &'a Path,
    /// `{width}`.
    pub width: u32,
    /// `{depth}`.
    pub depth: u32,
}

impl Template {
    /// Splits `text` into words: blanks separate words; `'...'` keeps everything literally;
    /// `"..."` keeps everything but `\"` and `\\`, which stand for `"` and `\`; outside quotes
    /// `\` makes the next character literal. The command must name `{scene}` and `{out}`, and
    /// its first word (the program) must be literal.
    pub fn parse(text: &str) -> Result<Template, String> {
        let mut words: Vec<Vec<Piece>> = Vec::new();
        let mut word: Option<Vec<Piece>> = None;
        let mut chars = text.chars().peekable();
        let push_char = |word: &mut Option<Vec<Piece>>, c: char| {
            let w = word.get_or_insert_with(Vec::new);
            match w.last_mut() {
                Some(Piece::Text(t)) => t.push(c),
                _ => w.push(Piece::Text(c.to_string())),
            }
        };
        while let Some(c) = chars.next() {
            match c {
                c if c.is_whitespace() => {
                    if let Some(w) = word.take() {
                        words.push(w);
                    }
                }
                '\'' => {
                    word.get_or_insert_with(Vec::new);
                    loop {
                        match chars.next() {
                            Some('\'') => break,
                            Some('{') => placeholder(&mut chars, &mut word)?,
                            Some('}') => closing_brace(&mut chars, &mut word)?,
                            Some(c) => push_char(&mut word, c),
                            None => return Err("a ' quote is not closed".into()),
                        }
                    }
                }
                '"' => {
                    word.get_or_insert_with(Vec::new);
                    loop {
                        match chars.next() {
                            Some('"') => break,
                            Some('\\') if matches!(chars.peek(), Some('"' | '\\')) => {
                                let c = chars.next().expect("peeked");
                                push_char(&mut word, c);
                            }
                            Some('{') => placeholder(&mut chars, &mut word)?,
                            Some('}') => closing_brace(&mut chars, &mut word)?,
                            Some(c) => push_char(&mut word, c),
                            None => return Err("a \" quote is not closed".into()),
                        }
                    }
                }
                '\\' => match chars.next() {
                    Some(c) => push_char(&mut word, c),
                    None => return Err("the command ends with a lone \\".into()),
                },
                '{' => placeholder(&mut chars, &mut word)?,
                '}' => closing_brace(&mut chars, &mut word)?,
                c => push_char(&mut word, c),
            }
        }
        if let Some(w) = word.take() {
            words.push(w);
        }
        let t = Template { words };
        let Some(first) = t.words.first() else {
            return Err("the command is empty".into());
        };
        if first.iter().any(|p| !matches!(p, Piece::Text(_))) || first.is_empty() {
            return Err(
                "the first word (the program) must be a plain name, not a placeholder".into(),
            );
        }
        for (p, name) in [(Piece::Scene, "{scene}"), (Piece::Out, "{out}")] {
            if !t.words.iter().flatten().any(|q| *q == p) {
                return Err(format!(
                    "the command has no {name} (e.g. \"ray -w {{w}} -r {{d}} {{scene}} {{out}}\")"
                ));
            }
        }
        Ok(t)
    }

    /// The program: the first word.
    pub fn program(&self) -> String {
        self.words[0]
            .iter()
            .map(|p| match p {
                Piece::Text(t) => t.as_str(),
                _ => "",
            })
            .collect()
    }

    /// The arguments after the program, with the placeholders filled in.
    pub fn args(&self, v: &Values) -> Vec<OsString> {
        self.words[1..]
            .iter()
            .map(|w| {
                let mut s = OsString::new();
                for p in w {
                    match p {
                        Piece::Text(t) => s.push(t),
                        Piece::Scene => s.push(v.scene),
                        Piece::Out => s.push(v.out),
                        Piece::Width => s.push(v.width.to_string()),
                        Piece::Depth => s.push(v.depth.to_string()),
                    }
                }
                s
            })
            .collect()
    }
}

/// Reads a placeholder after its `{` (or a literal `{` for `{{`).
fn placeholder(
    chars: &mut std::iter::Peekable<std::str::Chars>,
    word: &mut Option<Vec<Piece>>,
) -> Result<(), String> {
    let w = word.get_or_insert_with(Vec::new);
    if chars.peek() == Some(&'{') {
        chars.next();
        match w.last_mut() {
            Some(Piece::Text(t)) => t.push('{'),
            _ => w.push(Piece::Text("{".into())),
        }
        return Ok(());
    }
    let mut name = String::new();
    loop {
        match chars.next() {
            Some('}') => break,
            Some(c) if name.len() < 40 => name.push(c),
            _ => {
                return Err(format!(
                    "'{{{}' is not closed (placeholders: {{scene}} {{out}} {{w}} {{d}}; write {{{{ for a brace)",
                    crate::text::printable(&name)
                ));
            }
        }
    }
    w.push(match name.as_str() {
        "scene" => Piece::Scene,
        "out" => Piece::Out,
        "w" => Piece::Width,
        "d" => Piece::Depth,
        other => {
            return Err(format!(
                "unknown placeholder {{{}}} (placeholders: {{scene}} {{out}} {{w}} {{d}}; write {{{{ for a brace)",
                crate::text::printable(other)
            ));
        }
    });
    Ok(())
}

/// A `}` outside a placeholder: only `}}` (a literal brace) is allowed.
fn closing_brace(
    chars: &mut std::iter::Peekable<std::str::Chars>,
    word: &mut Option<Vec<Piece>>,
) -> Result<(), String> {
    if chars.next() != Some('}') {
        return Err("a lone '}' (write }} for a brace)".into());
    }
    let w = word.get_or_insert_with(Vec::new);
    match w.last_mut() {
        Some(Piece::Text(t)) => t.push('}'),
        _ => w.push(Piece::Text("}".into())),
    }
    Ok(())
}

/// The program to run, as an absolute path: a name with a `/` is taken relative to `cwd` (the
/// student's program runs elsewhere), a bare name is looked up in `PATH`. It must be an
/// executable regular file.
pub fn resolve_program(name: &str, cwd: &Path) -> Result<PathBuf, String> {
    let shown = crate::text::printable(name);
    let candidates: Vec<PathBuf> = if name.contains('/') {
        vec![cwd.join(name)]
    } else {
        std::env::var_os("PATH")
            .map(|p| std::env::split_paths(&p).map(|d| d.join(name)).collect())
            .unwrap_or_default()
    };
    for c in &candidates {
        if is_executable(c) {
            return Ok(if c.is_absolute() {
                c.clone()
            } else {
                cwd.join(c)
            });
        }
    }
    if name.contains('/') {
        let c = &candidates[0];
        return Err(match std::fs::metadata(c) {
            Err(e) => format!(
                "cannot run '{shown}': {}",
                crate::text::tidy(&e.to_string())
            ),
            Ok(m) if !m.is_file() => format!("cannot run '{shown}': not a regular file"),
            Ok(_) => format!("cannot run '{shown}': not executable (chmod +x)"),
        });
    }
    Err(format!(
        "cannot run '{shown}': no such program in PATH (give its path, e.g. ./{shown})"
    ))
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The program exited with this status.
    Exited(i32),
    /// A signal ended the program.
    Signalled(i32),
    /// It was still running at the timeout and was killed with its process group.
    TimedOut,
    /// It could not be started.
    CannotStart(String),
}

impl Outcome {
    /// `exit status 3`, `killed by signal 11 (SIGSEGV)`, ...
    pub fn describe(&self) -> String {
        match self {
            Outcome::Exited(c) => format!("exit status {c}"),
            Outcome::Signalled(s) => match signal_name(*s) {
                Some(n) => format!("killed by signal {s} ({n})"),
                None => format!("killed by signal {s}"),
            },
            Outcome::TimedOut => "killed at the timeout".into(),
            Outcome::CannotStart(e) => format!("cannot start: {e}"),
        }
    }
}

fn signal_name(s: i32) -> Option<&'static str> {
    Some(match s {
        1 => "SIGHUP",
        2 => "SIGINT",
        3 => "SIGQUIT",
        4 => "SIGILL",
        5 => "SIGTRAP",
        6 => "SIGABRT",
        7 => "SIGBUS",
        8 => "SIGFPE",
        9 => "SIGKILL",
        11 => "SIGSEGV",
        13 => "SIGPIPE",
        14 => "SIGALRM",
        15 => "SIGTERM",
        24 => "SIGXCPU",
        25 => "SIGXFSZ",
        _ => return None,
    })
}

/// What [`run`] runs.
#[derive(Clone, Debug)]
pub struct Run {
    /// The program (absolute) and its arguments.
    pub program: PathBuf,
    /// The arguments.
    pub args: Vec<OsString>,
    /// The working directory (the run's own temporary directory).
    pub cwd: PathBuf,
    /// Extra environment variables.
    pub env: Vec<(OsString, OsString)>,
    /// How long it may run before it is killed with its process group.
    pub timeout: Duration,
}

/// How a run went.
#[derive(Clone, Debug)]
pub struct Finished {
    /// How it ended.
    pub outcome: Outcome,
    /// How long it ran (wall clock).
    pub elapsed: Duration,
    /// The last line with text the program wrote to standard error (control characters escaped,
    /// at most [`MAX_LINE_CHARS`] characters).
    pub last_line: Option<String>,
}

/// How much of standard error is kept: the end of it.
pub const STDERR_TAIL_BYTES: usize = 8 * 1024;

/// The longest last line reported.
pub const MAX_LINE_CHARS: usize = 200;

/// The process groups of the runs in progress, so that a signal ending `raystep grade` can end
/// them too (they are in groups of their own, so a Ctrl-C at the terminal does not reach them).
static RUNNING: Mutex<Vec<i32>> = Mutex::new(Vec::new());

/// Kills every process group [`run`] has started and not yet ended.
pub fn kill_running() {
    let groups = RUNNING.lock().unwrap_or_else(PoisonError::into_inner);
    for &g in groups.iter() {
        if let Some(pid) = rustix::process::Pid::from_raw(g) {
            let _ = rustix::process::kill_process_group(pid, rustix::process::Signal::KILL);
        }
    }
}

/// Runs the program in a new process group, with standard input and output on `/dev/null` and
/// standard error captured (its last [`STDERR_TAIL_BYTES`] kept). When the program ends, or at
/// the timeout, the whole group is killed, so a background child it left is ended too; a process
/// that left the group (`setsid`) is out of reach.
pub fn run(r: &Run) -> Finished {
    use std::os::unix::process::CommandExt;
    use std::os::unix::process::ExitStatusExt;
    let start = Instant::now();
    let mut cmd = Command::new(&r.program);
    cmd.args(&r.args)
        .current_dir(&r.cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0);
    for (k, v) in &r.env {
        cmd.env(k, v);
    }
    // Registered before the spawn, under the lock: a signal cannot come between the spawn and the
    // registration and leave the new group running.
    let mut running = RUNNING.lock().unwrap_or_else(PoisonError::into_inner);
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            return Finished {
                outcome: Outcome::CannotStart(crate::text::tidy(&e.to_string())),
                elapsed: start.elapsed(),
                last_line: None,
            };
        }
    };
    let pid = rustix::process::Pid::from_child(&child);
    running.push(pid.as_raw_nonzero().get());
    drop(running);

    let tail = Arc::new(Mutex::new(Vec::<u8>::new()));
    let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
    if let Some(mut err) = child.stderr.take() {
        let tail = Arc::clone(&tail);
        let _ = std::thread::Builder::new()
            .name("raystep-grade-stderr".into())
            .spawn(move || {
                let mut buf = [0u8; 4096];
                while let Ok(n) = err.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    let mut t = tail.lock().unwrap_or_else(PoisonError::into_inner);
                    t.extend_from_slice(&buf[..n]);
                    if t.len() > 2 * STDERR_TAIL_BYTES {
                        let cut = t.len() - STDERR_TAIL_BYTES;
                        t.drain(..cut);
                    }
                }
                let _ = done_tx.send(());
            });
    }

    // Wait without reaping (WNOWAIT): until the leader is reaped its pid, which is the group's
    // id, cannot be given to another process, so killing the group below cannot hit a stranger.
    let mut timed_out = false;
    let mut nap = Duration::from_millis(1);
    loop {
        use rustix::process::{WaitId, WaitIdOptions, waitid};
        match waitid(
            WaitId::Pid(pid),
            WaitIdOptions::EXITED | WaitIdOptions::NOHANG | WaitIdOptions::NOWAIT,
        ) {
            Ok(Some(_)) => break,
            Ok(None) => {}
            Err(rustix::io::Errno::INTR) => continue,
            Err(_) => break,
        }
        let elapsed = start.elapsed();
        if elapsed >= r.timeout {
            timed_out = true;
            break;
        }
        std::thread::sleep(nap.min(r.timeout - elapsed));
        nap = (nap * 2).min(Duration::from_millis(20));
    }
    let elapsed = start.elapsed();
    {
        let mut running = RUNNING.lock().unwrap_or_else(PoisonError::into_inner);
        let _ = rustix::process::kill_process_group(pid, rustix::process::Signal::KILL);
        running.retain(|&g| g != pid.as_raw_nonzero().get());
    }
    let status = child.wait();
    // Standard error closes when the last process holding it ends; one that escaped the group
    // may hold it open, so the reader is given a moment, not waited for.
    let _ = done_rx.recv_timeout(Duration::from_secs(1));
    let last_line = last_line(&tail.lock().unwrap_or_else(PoisonError::into_inner));
    let outcome = if timed_out {
        Outcome::TimedOut
    } else {
        match status {
            Ok(s) => match (s.code(), s.signal()) {
                (Some(c), _) => Outcome::Exited(c),
                (None, Some(sig)) => Outcome::Signalled(sig),
                (None, None) => Outcome::CannotStart("unknown exit status".into()),
            },
            Err(e) => Outcome::CannotStart(crate::text::tidy(&e.to_string())),
        }
    };
    Finished {
        outcome,
        elapsed,
        last_line,
    }
}

/// The last line of `bytes` with something other than blanks in it, escaped and shortened.
pub fn last_line(bytes: &[u8]) -> Option<String> {
    let text = String::from_utf8_lossy(bytes);
    let line = text
        .split(['\n', '\r'])
        .map(str::trim)
        .rfind(|l| !l.is_empty())?;
    let line = crate::text::printable(line);
    Some(if line.chars().count() > MAX_LINE_CHARS {
        let cut: String = line.chars().take(MAX_LINE_CHARS - 3).collect();
        format!("{cut}...")
    } else {
        line.into_owned()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn words(t: &Template, v: &Values) -> Vec<String> {
        std::iter::once(t.program())
            .chain(t.args(v).into_iter().map(|a| a.into_string().unwrap()))
            .collect()
    }

    fn values() -> Values<'static> {
        Values {
            scene: Path::new("/s/a b.ray"),
            out: Path::new("/t/out-1.png"),
            width: 300,
            depth: 3,
        }
    }

    #[test]
    fn the_course_command_line_expands_without_a_shell() {
        let t = Template::parse("ray -w {w} -r {d} {scene} {out}").unwrap();
        assert_eq!(
            words(&t, &values()),
            ["ray", "-w", "300", "-r", "3", "/s/a b.ray", "/t/out-1.png"]
        );
        // Shell syntax stays literal; quotes group; placeholders work inside words and quotes.
        let t = Template::parse(
            r#"./my\ ray '$HOME|*' "say \"hi\"" --out={out} '{scene}' {{x}} > log"#,
        )
        .unwrap();
        assert_eq!(
            words(&t, &values()),
            [
                "./my ray",
                "$HOME|*",
                "say \"hi\"",
                "--out=/t/out-1.png",
                "/s/a b.ray",
                "{x}",
                ">",
                "log"
            ]
        );
        // An empty quoted word is a word.
        let t = Template::parse("ray '' {scene} {out}").unwrap();
        assert_eq!(words(&t, &values())[1], "");
    }

    #[test]
    fn bad_templates_are_refused_with_a_reason() {
        for (t, want) in [
            ("", "empty"),
            ("ray {scene}", "no {out}"),
            ("ray {out}", "no {scene}"),
            ("{scene} {out}", "must be a plain name"),
            ("ray {scene} {out} {width}", "unknown placeholder {width}"),
            ("ray {scene} {out} {w", "is not closed"),
            ("ray {scene} {out} }", "a lone '}'"),
            ("ray '{scene} {out}", "' quote is not closed"),
            ("ray \"{scene} {out}", "\" quote is not closed"),
            ("ray {scene} {out} \\", "lone \\"),
        ] {
            let e = Template::parse(t).unwrap_err();
            assert!(e.contains(want), "{t:?}: {e:?} should contain {want:?}");
        }
    }

    #[test]
    fn programs_are_found_by_path_or_in_path() {
        let sh = resolve_program("sh", Path::new("/")).unwrap();
        assert!(sh.is_absolute() && sh.ends_with("sh"), "{sh:?}");
        assert_eq!(
            resolve_program("bin/sh", Path::new("/")).unwrap(),
            Path::new("/bin/sh")
        );
        let e = resolve_program("no-such-program-here", Path::new("/")).unwrap_err();
        assert!(e.contains("no such program in PATH"), "{e}");
        let e = resolve_program("./nope", Path::new("/")).unwrap_err();
        assert!(e.contains("cannot run './nope'"), "{e}");
        let e = resolve_program("etc/passwd", Path::new("/")).unwrap_err();
        assert!(e.contains("not executable"), "{e}");
    }

    fn sh(script: &str, timeout: f64) -> Finished {
        run(&Run {
            program: "/bin/sh".into(),
            args: vec!["-c".into(), script.into()],
            cwd: std::env::temp_dir(),
            env: vec![],
            timeout: Duration::from_secs_f64(timeout),
        })
    }

    #[test]
    fn exit_status_signal_and_last_line_of_stderr() {
        let f = sh(
            "echo first >&2; echo 'the last words' >&2; echo >&2; exit 3",
            10.0,
        );
        assert_eq!(f.outcome, Outcome::Exited(3));
        assert_eq!(f.last_line.as_deref(), Some("the last words"));
        let f = sh("kill -SEGV $$", 10.0);
        assert_eq!(f.outcome, Outcome::Signalled(11));
        assert_eq!(f.outcome.describe(), "killed by signal 11 (SIGSEGV)");
        let f = sh("true", 10.0);
        assert_eq!((f.outcome, f.last_line), (Outcome::Exited(0), None));
    }

    #[test]
    fn a_flood_on_stderr_keeps_only_its_end() {
        let f = sh(
            "i=0; while [ $i -lt 3000 ]; do echo line $i >&2; i=$((i+1)); done; printf 'x%.0s' $(seq 400) >&2",
            20.0,
        );
        assert_eq!(f.outcome, Outcome::Exited(0));
        let l = f.last_line.unwrap();
        assert_eq!(l.chars().count(), MAX_LINE_CHARS);
        assert!(l.ends_with("xxx..."), "{l}");
    }

    /// Processes whose command line has `marker` as an argument.
    pub(crate) fn processes_with(marker: &str) -> Vec<String> {
        let mut found = Vec::new();
        for e in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(cmdline) = std::fs::read(e.path().join("cmdline")) else {
                continue;
            };
            if cmdline.split(|&b| b == 0).any(|a| a == marker.as_bytes()) {
                found.push(String::from_utf8_lossy(&cmdline).replace('\0', " "));
            }
        }
        found
    }

    #[test]
    fn the_timeout_kills_the_program_and_its_children() {
        // A number no other test uses, as the argument of the sleeps to look for.
        let marker = format!("{}.{}", 5000 + std::process::id() % 1000, 17);
        let start = Instant::now();
        let f = sh(
            &format!("sleep {marker} & (sleep {marker}; true) & sleep {marker}"),
            0.5,
        );
        assert_eq!(f.outcome, Outcome::TimedOut);
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{:?}",
            start.elapsed()
        );
        assert!(f.elapsed >= Duration::from_millis(500), "{:?}", f.elapsed);
        // SIGKILL is delivered at once, but the kernel may take a moment to tear them down.
        let deadline = Instant::now() + Duration::from_secs(5);
        while !processes_with(&marker).is_empty() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert_eq!(processes_with(&marker), Vec::<String>::new());
        // A background child left behind by a program that exits is ended too.
        let marker = format!("{}.{}", 5000 + std::process::id() % 1000, 29);
        let f = sh(&format!("sleep {marker} & exit 0"), 10.0);
        assert_eq!(f.outcome, Outcome::Exited(0));
        let deadline = Instant::now() + Duration::from_secs(5);
        while !processes_with(&marker).is_empty() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert_eq!(processes_with(&marker), Vec::<String>::new());
    }

    #[test]
    fn last_lines_are_escaped() {
        assert_eq!(
            last_line(b"a\n\x1b[2Jb\r\n  \n").as_deref(),
            Some("\\u{1b}[2Jb")
        );
        assert_eq!(last_line(b"\n \n"), None);
    }
}
