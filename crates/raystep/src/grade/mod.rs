//! Grading a student's tracer: run it on every scene of a folder and compare each image with the
//! course's reference render (or raystep's own, where the course has none), for `raystep grade`.
//!
//! Each scene gets one [`Verdict`]. The numbers are those of [`crate::compare`]: a scene passes
//! when the RMS difference on 8-bit values is at most the limit (10 by default, as UT Austin's
//! raycheck). The student's program runs once per scene through [`runner`]: in a fresh temporary
//! directory, writing to a randomly named file, killed with its process group at the timeout, and
//! (where Landlock is available, [`sandbox`]) able to write only in that directory. Every file the
//! grading reads (scenes, the files they read, course references) is fingerprinted before the
//! runs and after each: a changed file makes the verdicts that use it errors, which catches
//! tampering where the program could not be confined.
//!
//! References: for `DIR/x.ray` graded at depth `D`, the course's image is `x.ray_sample_D.png`
//! (the course names its 300-pixel, depth-3 renders `x.ray_sample_3.png`), looked up in
//! `--reference` under the scene's path relative to `--scenes`, then directly in `--reference`,
//! then beside the scene. It is used when its size is the size being graded; otherwise raystep
//! renders the reference (the report says which).

pub mod report;
pub mod runner;
pub mod sandbox;

use std::collections::HashMap;
use std::ffi::OsString;
use std::hash::{BuildHasher, Hasher};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use crate::compare::{self, Comparison};
use crate::imageio::{self, Rgb8Image};
use crate::render::{self, MAX_PIXELS, MAX_SIDE, RenderSettings};
use crate::text::printable_path;
use crate::trace::TraceOptions;
use crate::world::World;
use runner::{Outcome, Template};

/// The most scenes one grading takes.
pub const MAX_SCENES: usize = 10_000;

/// The most parallel runs.
pub const MAX_JOBS: usize = 64;

/// The verdict of one scene.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Within the RMS limit.
    Pass,
    /// Over the RMS limit (the numbers are in the scene's [`Comparison`]).
    Fail,
    /// The program exited with an error status or was killed by a signal.
    Crash {
        /// How it ended (the exit status or the signal).
        status: String,
        /// The last line it wrote to standard error, if any.
        last_line: Option<String>,
    },
    /// Still running at the timeout; killed with its process group.
    Timeout {
        /// The timeout it ran into.
        seconds: f64,
    },
    /// The program exited successfully but left no readable image.
    NoOutput {
        /// Why no image could be read.
        reason: String,
    },
    /// The image is not the size asked for.
    WrongSize {
        /// The image's width and height.
        got: (u32, u32),
        /// The size asked for.
        want: (u32, u32),
    },
    /// The scene could not be graded (no reference, a reference changed, ...): not the
    /// student's image's fault, or not only.
    Error {
        /// What went wrong.
        reason: String,
    },
}

impl Verdict {
    /// The word shown for the verdict: `PASS`, `FAIL`, `CRASH`, `TIMEOUT`, `NO OUTPUT`,
    /// `WRONG SIZE`, `ERROR`.
    pub fn word(&self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::Crash { .. } => "CRASH",
            Verdict::Timeout { .. } => "TIMEOUT",
            Verdict::NoOutput { .. } => "NO OUTPUT",
            Verdict::WrongSize { .. } => "WRONG SIZE",
            Verdict::Error { .. } => "ERROR",
        }
    }

    /// Whether the scene passed.
    pub fn passed(&self) -> bool {
        *self == Verdict::Pass
    }
}

/// Where a scene's reference image came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ReferenceSource {
    /// The course's render, this file.
    Course(PathBuf),
    /// raystep's own render; `note` says why not the course's, if there was one.
    Raystep {
        /// Why not the course's render, if there was one.
        note: Option<String>,
    },
}

/// How to start the student's program.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Launch {
    /// Directly (no confinement; tampering is still detected).
    Direct,
    /// Through raystep's launcher (`EXE __grade-sandbox`), confining it when `confine` is set
    /// (the launcher then refuses to run the program unconfined).
    Launcher {
        /// raystep's own executable.
        exe: PathBuf,
        /// Whether the launcher confines the program.
        confine: bool,
    },
}

/// What to grade and how.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The command line that runs the student's program, with its placeholders.
    pub student: Template,
    /// The program of `student`, resolved ([`runner::resolve_program`]).
    pub program: PathBuf,
    /// A folder (searched recursively for `.ray` files) or one `.ray` file.
    pub scenes: PathBuf,
    /// A folder of reference images to grade against, instead of the course's renders.
    pub reference: Option<PathBuf>,
    /// Image width in pixels.
    pub width: u32,
    /// Recursion depth asked of the program.
    pub depth: u32,
    /// The largest RMS difference on 8-bit values that passes.
    pub max_rms: f64,
    /// How long one scene may run.
    pub timeout: Duration,
    /// Scenes run at once.
    pub jobs: usize,
    /// Compare each pixel with the best match in the reference's 3x3 neighbourhood.
    pub neighbourhood: bool,
    /// How the student's program is started.
    pub launch: Launch,
    /// Where the runs' temporary directories are made.
    pub temp_root: PathBuf,
}

/// One graded scene.
#[derive(Clone, Debug)]
pub struct SceneResult {
    /// The scene's path relative to `--scenes` (its file name when one file was given).
    pub name: String,
    /// The scene's path as the grader reached it (for the `raystep step` command).
    pub path: PathBuf,
    /// Pass, fail or why neither.
    pub verdict: Verdict,
    /// Where the reference image came from, if there was one.
    pub source: Option<ReferenceSource>,
    /// The reference image, if one was read or rendered.
    pub reference: Option<Rgb8Image>,
    /// The student's image, if one was read.
    pub student: Option<Rgb8Image>,
    /// The comparison of the two, when both were there and of one size.
    pub comparison: Option<Comparison>,
    /// The run's time, when it ran.
    pub elapsed: Option<Duration>,
    /// The last line the program wrote to standard error, when it wrote one.
    pub last_line: Option<String>,
}

/// A whole grading.
#[derive(Clone, Debug)]
pub struct Grading {
    /// In scene order (sorted by name).
    pub results: Vec<SceneResult>,
    /// Wall-clock time of the whole grading.
    pub elapsed: Duration,
    /// Files that changed while the student's program ran.
    pub changed: Vec<PathBuf>,
    /// Every file the grading read (scenes, the files they read, course references): what the
    /// report must not be written over.
    pub inputs: Vec<PathBuf>,
}

impl Grading {
    /// Whether every scene passed.
    pub fn all_passed(&self) -> bool {
        self.results.iter().all(|r| r.verdict.passed())
    }
}

/// Everything [`grade`] can refuse before running anything; one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct GradeError(pub String);

/// The `.ray` files under `dir` (recursively, sorted, symbolic links to folders not followed),
/// or `dir` itself when it is a file; with their names relative to `dir`.
pub fn find_scenes(dir: &Path) -> Result<Vec<(String, PathBuf)>, GradeError> {
    let shown = printable_path(dir);
    let m =
        std::fs::metadata(dir).map_err(|e| GradeError(format!("cannot read '{shown}': {e}")))?;
    if m.is_file() {
        let name = dir
            .file_name()
            .map_or_else(|| shown.clone(), |n| printable_path(Path::new(n)));
        return Ok(vec![(name, dir.to_path_buf())]);
    }
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries = std::fs::read_dir(&d)
            .map_err(|e| GradeError(format!("cannot read '{}': {e}", printable_path(&d))))?;
        for e in entries.flatten() {
            let p = e.path();
            let Ok(t) = e.file_type() else { continue };
            if t.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "ray") && !t.is_dir() {
                let rel = p.strip_prefix(dir).unwrap_or(&p);
                found.push((printable_path(rel), p));
                if found.len() > MAX_SCENES {
                    return Err(GradeError(format!(
                        "more than {MAX_SCENES} .ray files under '{shown}'"
                    )));
                }
            }
        }
    }
    if found.is_empty() {
        return Err(GradeError(format!("no .ray files under '{shown}'")));
    }
    found.sort();
    Ok(found)
}

/// The course's reference image for a scene, if there is one: `NAME_sample_D.png`.
pub fn course_reference(
    scenes: &Path,
    scene: &Path,
    reference: Option<&Path>,
    depth: u32,
) -> Option<PathBuf> {
    let file = scene.file_name()?;
    let mut name = OsString::from(file);
    name.push(format!("_sample_{depth}.png"));
    let rel_dir = scene
        .parent()
        .and_then(|p| p.strip_prefix(scenes).ok())
        .map(Path::to_path_buf);
    let mut candidates = Vec::new();
    if let Some(r) = reference {
        if let Some(rel) = &rel_dir {
            candidates.push(r.join(rel).join(&name));
        }
        candidates.push(r.join(&name));
    }
    candidates.push(scene.with_file_name(&name));
    candidates.into_iter().find(|c| c.is_file())
}

/// A fingerprint of a file's content: a keyed SipHash (the key random for each run of raystep,
/// so a program cannot aim at a collision) and the length; `None` when it cannot be read.
fn fingerprint(path: &Path, key: &std::collections::hash_map::RandomState) -> Option<(u64, u64)> {
    let bytes = crate::files::read_input(path, crate::files::MAX_INPUT_BYTES).ok()?;
    let mut h = key.build_hasher();
    h.write(&bytes);
    Some((h.finish(), bytes.len() as u64))
}

/// A scene prepared before any run: its reference, or why it has none.
struct Prepared {
    name: String,
    path: PathBuf,
    size: Option<(u32, u32)>,
    reference: Result<(Rgb8Image, ReferenceSource), String>,
    /// Files whose change would make this grading wrong.
    inputs: Vec<PathBuf>,
}

fn prepare(s: &Settings, name: String, path: PathBuf) -> Prepared {
    let mut inputs = vec![path.clone()];
    let course = course_reference(&s.scenes, &path, s.reference.as_deref(), s.depth);
    let loaded = crate::parse::load_scene(&path).map_err(|e| e.to_string());
    let mut size = None;
    let world = match loaded {
        Ok(scene) => {
            inputs.extend(scene.input_files.iter().cloned());
            let world = World::new(scene);
            let h = world.scene.camera.height_for_width(s.width);
            size = Some((s.width, h));
            Ok(world)
        }
        Err(e) => Err(e),
    };
    let mut note = None;
    if let Some(c) = &course {
        match imageio::read_png(c) {
            Ok(img) => {
                let fits = match size {
                    Some(wh) => (img.width, img.height) == wh,
                    None => img.width == s.width,
                };
                if fits {
                    inputs.push(c.clone());
                    size = Some((img.width, img.height));
                    return Prepared {
                        name,
                        path,
                        size,
                        reference: Ok((img, ReferenceSource::Course(c.clone()))),
                        inputs,
                    };
                }
                note = Some(format!(
                    "the course's {} is {}x{}, not {}x{}",
                    file_name(c),
                    img.width,
                    img.height,
                    s.width,
                    size.map_or(0, |z| z.1)
                ));
            }
            Err(e) => note = Some(format!("the course's reference is unreadable: {e}")),
        }
    }
    let reference = match world {
        Err(e) => Err(match &note {
            Some(n) => format!("no reference: {n}, and raystep cannot load the scene: {e}"),
            None => format!("no reference: raystep cannot load the scene: {e}"),
        }),
        Ok(world) => {
            render_reference(&world, s).map(|img| (img, ReferenceSource::Raystep { note }))
        }
    };
    Prepared {
        name,
        path,
        size,
        reference,
        inputs,
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map_or_else(|| printable_path(p), |n| printable_path(Path::new(n)))
}

/// raystep's render of the scene at the grading's size, within render's limits.
fn render_reference(world: &World, s: &Settings) -> Result<Rgb8Image, String> {
    let h = world.scene.camera.height_for_width(s.width);
    if h == 0 || h > MAX_SIDE {
        return Err(format!(
            "no reference: a {}-pixel-wide image of this scene is {h} pixels high (1 to {MAX_SIDE})",
            s.width
        ));
    }
    if u64::from(s.width) * u64::from(h) > MAX_PIXELS {
        return Err(format!(
            "no reference: a {}x{h} image is larger than render allows ({MAX_PIXELS} pixels)",
            s.width
        ));
    }
    let opts = TraceOptions {
        max_depth: s.depth,
        ..TraceOptions::default()
    };
    let rs = RenderSettings::for_width(world, s.width, opts);
    Ok(render::render(world, &rs, None).image)
}

/// A fresh directory for one grading under `root`, readable by its owner only.
fn make_private_dir(root: &Path, prefix: &str) -> Result<PathBuf, String> {
    use std::os::unix::fs::DirBuilderExt;
    for _ in 0..16 {
        let mut b = [0u8; 8];
        let _ = rustix::rand::getrandom(&mut b, rustix::rand::GetRandomFlags::empty());
        let dir = root.join(format!("{prefix}{:016x}", u64::from_le_bytes(b)));
        match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(format!(
                    "cannot create a directory in '{}': {e}",
                    printable_path(root)
                ));
            }
        }
    }
    Err(format!(
        "cannot create a fresh directory in '{}'",
        printable_path(root)
    ))
}

/// The grading's temporary directories still to remove, for a signal that ends the grading.
static WORK_DIRS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Ends the student's programs still running and removes the grading's temporary directories:
/// what a signal that ends `raystep grade` must do first (see
/// [`crate::files::run_on_signals`]).
pub fn clean_up_on_signal() {
    runner::kill_running();
    for d in WORK_DIRS
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .iter()
    {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Grades every scene. `progress` is called with each scene's result as it is known (in the
/// order runs finish). Errors are for what prevents any grading (no scenes, no temporary
/// directory); everything about one scene is its verdict.
pub fn grade(
    s: &Settings,
    progress: &mut (dyn FnMut(&SceneResult) + Send),
) -> Result<Grading, GradeError> {
    let start = Instant::now();
    let scenes = find_scenes(&s.scenes)?;
    let key = std::collections::hash_map::RandomState::new();
    let prepared: Vec<Prepared> = scenes
        .into_iter()
        .map(|(name, path)| prepare(s, name, path))
        .collect();
    let mut before: HashMap<PathBuf, Option<(u64, u64)>> = HashMap::new();
    for p in &prepared {
        for f in &p.inputs {
            before
                .entry(f.clone())
                .or_insert_with(|| fingerprint(f, &key));
        }
    }
    let work = make_private_dir(&s.temp_root, "raystep-grade-").map_err(GradeError)?;
    WORK_DIRS
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .push(work.clone());

    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<SceneResult>>> =
        Mutex::new((0..prepared.len()).map(|_| None).collect());
    let progress = Mutex::new(progress);
    let jobs = s.jobs.clamp(1, MAX_JOBS).min(prepared.len());
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(p) = prepared.get(i) else { break };
                    let mut r = grade_one(s, p, &work, i);
                    // This run may have changed a file of this scene's.
                    if let Some(f) = p.inputs.iter().find(|f| fingerprint(f, &key) != before[*f]) {
                        tampered(&mut r, f);
                    }
                    (progress.lock().unwrap_or_else(PoisonError::into_inner))(&r);
                    results.lock().unwrap_or_else(PoisonError::into_inner)[i] = Some(r);
                }
            });
        }
    });
    let _ = std::fs::remove_dir_all(&work);
    WORK_DIRS
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .retain(|d| d != &work);

    // Any run may have changed any scene's files: check them all once more.
    let mut changed: Vec<PathBuf> = before
        .iter()
        .filter(|(f, fp)| fingerprint(f, &key) != **fp)
        .map(|(f, _)| f.clone())
        .collect();
    changed.sort();
    let mut results: Vec<SceneResult> = results
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .into_iter()
        .map(|r| r.expect("every scene graded"))
        .collect();
    for (r, p) in results.iter_mut().zip(&prepared) {
        if let Some(f) = p.inputs.iter().find(|f| changed.contains(f)) {
            tampered(r, f);
        }
    }
    let mut inputs: Vec<PathBuf> = before.into_keys().collect();
    inputs.sort();
    Ok(Grading {
        results,
        elapsed: start.elapsed(),
        changed,
        inputs,
    })
}

fn tampered(r: &mut SceneResult, f: &Path) {
    if !matches!(&r.verdict, Verdict::Error { reason } if reason.contains("changed while")) {
        r.verdict = Verdict::Error {
            reason: format!(
                "'{}' changed while the student's program ran: this verdict cannot be trusted",
                printable_path(f)
            ),
        };
    }
}

/// Runs the student's program on one scene and judges its image.
fn grade_one(s: &Settings, p: &Prepared, work: &Path, index: usize) -> SceneResult {
    let mut r = SceneResult {
        name: p.name.clone(),
        path: p.path.clone(),
        verdict: Verdict::Pass,
        source: None,
        reference: None,
        student: None,
        comparison: None,
        elapsed: None,
        last_line: None,
    };
    let (reference, source) = match &p.reference {
        Ok((img, src)) => (img, src),
        Err(e) => {
            r.verdict = Verdict::Error { reason: e.clone() };
            return r;
        }
    };
    r.source = Some(source.clone());
    r.reference = Some(reference.clone());
    let dir = match make_private_dir(work, &format!("{index:04}-")) {
        Ok(d) => d,
        Err(e) => {
            r.verdict = Verdict::Error { reason: e };
            return r;
        }
    };
    let mut b = [0u8; 8];
    let _ = rustix::rand::getrandom(&mut b, rustix::rand::GetRandomFlags::empty());
    let out = dir.join(format!("out-{:016x}.png", u64::from_le_bytes(b)));
    let scene = std::path::absolute(&p.path).unwrap_or_else(|_| p.path.clone());
    let args = s.student.args(&runner::Values {
        scene: &scene,
        out: &out,
        width: s.width,
        depth: s.depth,
    });
    let (program, args) = match &s.launch {
        Launch::Direct => (s.program.clone(), args),
        Launch::Launcher { exe, confine } => {
            let mut a: Vec<OsString> = vec!["__grade-sandbox".into(), "--write".into()];
            a.push(dir.clone().into_os_string());
            if *confine {
                a.push("--confine".into());
            }
            a.push("--".into());
            a.push(s.program.clone().into_os_string());
            a.extend(args);
            (exe.clone(), a)
        }
    };
    let f = runner::run(&runner::Run {
        program,
        args,
        cwd: dir.clone(),
        env: vec![("TMPDIR".into(), dir.clone().into_os_string())],
        timeout: s.timeout,
    });
    r.elapsed = Some(f.elapsed);
    r.last_line = f.last_line.clone();
    r.verdict = match f.outcome {
        Outcome::TimedOut => Verdict::Timeout {
            seconds: s.timeout.as_secs_f64(),
        },
        Outcome::Exited(0) => judge_output(s, &out, reference, p.size, &mut r),
        other => Verdict::Crash {
            status: other.describe(),
            last_line: f.last_line,
        },
    };
    let _ = std::fs::remove_dir_all(&dir);
    r
}

/// The verdict of a program that exited successfully: its image against the reference.
fn judge_output(
    s: &Settings,
    out: &Path,
    reference: &Rgb8Image,
    size: Option<(u32, u32)>,
    r: &mut SceneResult,
) -> Verdict {
    let no_output = |reason: &str| Verdict::NoOutput {
        reason: reason.to_string(),
    };
    match std::fs::symlink_metadata(out) {
        Err(_) => return no_output("exited with status 0 but wrote no image to {out}"),
        Ok(m) if m.file_type().is_symlink() => {
            return no_output("{out} is a symbolic link, not an image it wrote");
        }
        Ok(m) if !m.is_file() => return no_output("{out} is not a regular file"),
        Ok(m) if m.len() == 0 => return no_output("{out} is empty"),
        Ok(_) => {}
    }
    let img = match imageio::read_png(out) {
        Ok(i) => i,
        Err(e) => {
            let e = e.to_string();
            let reason = e.split_once("': ").map_or(e.as_str(), |(_, r)| r);
            return Verdict::NoOutput {
                reason: format!("{{out}} is not an image: {reason}"),
            };
        }
    };
    let want = size.unwrap_or((reference.width, reference.height));
    if (img.width, img.height) != want {
        let got = (img.width, img.height);
        r.student = Some(img);
        return Verdict::WrongSize { got, want };
    }
    let opts = compare::Options {
        neighbourhood: s.neighbourhood,
        ..compare::Options::default()
    };
    match compare::compare(reference, &img, opts) {
        Ok(c) => {
            let pass = c.rms() <= s.max_rms;
            r.comparison = Some(c);
            r.student = Some(img);
            if pass { Verdict::Pass } else { Verdict::Fail }
        }
        Err(e) => Verdict::Error {
            reason: e.to_string(),
        },
    }
}

/// The worst pixel of a result, if its image differs.
pub fn worst_pixel(r: &SceneResult) -> Option<(u32, u32)> {
    r.comparison
        .as_ref()
        .and_then(|c| c.worst.first())
        .map(|p| (p.x, p.y))
}

/// One scene's line: the verdict word, the scene and what explains the verdict.
///
/// ```text
/// FAIL        lessons/mirrors.ray  rms 58.49 > 10, identical 46.96 %, within one level 55.45 %, max difference 255; worst pixels 120,33 (255) ...; raystep step scenes/lessons/mirrors.ray --pixel 120,33
/// ```
pub fn format_line(r: &SceneResult, s: &Settings) -> String {
    format!(
        "{:<10}  {}  {}",
        r.verdict.word(),
        r.name,
        explain(r, s, true)
    )
}

/// What explains a verdict: the numbers, the status and last line of a crash, the reason; with
/// `with_where`, a failure's worst pixels and the command that opens the worst one too.
pub fn explain(r: &SceneResult, s: &Settings, with_where: bool) -> String {
    match &r.verdict {
        Verdict::Pass | Verdict::Fail => {
            let c = r.comparison.as_ref().expect("compared");
            let mut d = format!(
                "rms {:.2} {} {}, identical {} %, within one level {} %, max difference {}",
                c.rms(),
                if r.verdict.passed() { "<=" } else { ">" },
                crate::text::number(s.max_rms),
                c.identical_pct(),
                c.within_one_pct(),
                c.max_diff
            );
            if !r.verdict.passed() && with_where {
                let worst: Vec<String> = c
                    .worst
                    .iter()
                    .map(|p| format!("{},{} ({})", p.x, p.y, p.diff))
                    .collect();
                d.push_str(&format!("; worst pixels {}", worst.join(" ")));
                if let Some((x, y)) = worst_pixel(r) {
                    d.push_str(&format!("; {}", step_command(r, s, x, y)));
                }
            }
            d
        }
        Verdict::Crash { status, last_line } => match last_line {
            Some(l) => format!("{status}; last line of stderr: {l}"),
            None => format!("{status}; nothing on stderr"),
        },
        Verdict::Timeout { seconds } => format!(
            "still running after {} s; killed with its process group",
            crate::text::number(*seconds)
        ),
        Verdict::NoOutput { reason } => reason.clone(),
        Verdict::WrongSize { got, want } => format!(
            "the image is {}x{}, not {}x{}",
            got.0, got.1, want.0, want.1
        ),
        Verdict::Error { reason } => reason.clone(),
    }
}

/// `raystep step SCENE --pixel X,Y ...` for a result's pixel.
pub fn step_command(r: &SceneResult, s: &Settings, x: u32, y: u32) -> String {
    compare::step_command(&printable_path(&r.path), x, y, s.width, s.depth)
}

/// The summary line: `17 scenes: 14 passed; 2 FAIL, 1 CRASH` and the settings.
pub fn format_summary(g: &Grading, s: &Settings) -> String {
    let total = g.results.len();
    let passed = g.results.iter().filter(|r| r.verdict.passed()).count();
    let others: Vec<String> = [
        "FAIL",
        "CRASH",
        "TIMEOUT",
        "NO OUTPUT",
        "WRONG SIZE",
        "ERROR",
    ]
    .into_iter()
    .filter_map(|w| {
        let n = g.results.iter().filter(|r| r.verdict.word() == w).count();
        (n > 0).then(|| format!("{n} {w}"))
    })
    .collect();
    format!(
        "summary: {passed} of {total} scenes passed{}{} (width {}, depth {}, max rms {}, timeout {} s) in {:.1} s",
        if others.is_empty() { "" } else { "; " },
        others.join(", "),
        s.width,
        s.depth,
        crate::text::number(s.max_rms),
        crate::text::number(s.timeout.as_secs_f64()),
        g.elapsed.as_secs_f64()
    )
}
