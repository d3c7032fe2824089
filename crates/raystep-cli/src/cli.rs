//! Command-line interface: one function per subcommand, each a thin layer over the library.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};

use raystep::files::{Output, find_input};
use raystep::imageio::{self, write_png_atomic};
use raystep::render::{self, RenderSettings};
use raystep::scene::Scene;
use raystep::summary::summarize;
use raystep::trace::{EpsilonPolicy, Fresnel, Mistake, TraceOptions};
use raystep::tree;
use raystep::world::World;

/// raystep: render, inspect and step through Whitted ray tracing of SBT-raytracer `.ray` scenes.
///
/// Without a subcommand, opens the terminal stepper (on the built-in Whitted scene unless given
/// one): `raystep [SCENE] [OPTIONS]` is `raystep step [SCENE] [OPTIONS]`.
#[derive(Parser, Debug)]
#[command(name = "raystep", version, about, long_about = None)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    step: StepArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene to a PNG, like the course's `ray [-r depth] [-w width] in.ray out.png`.
    Render(RenderArgs),
    /// Validate a scene and summarise it: objects, triangles, lights, materials, effects.
    Check {
        /// The `.ray` file (or `@whitted` for the built-in scene).
        scene: String,
    },
    /// Compare two images like the course's compare tool; exit status 1 when they differ.
    Diff {
        a: PathBuf,
        b: PathBuf,
        /// Write a heat map of the differences here (`-`: standard output, and the report goes
        /// to standard error). Written like render's OUT: never through a symbolic link, never
        /// over A or B.
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
        /// The scene the images are renders of: print the `raystep step` command that opens
        /// the worst pixel.
        #[arg(long)]
        scene: Option<String>,
    },
    /// Grade a student's tracer: run it on every scene and compare its images with the
    /// course's references (or raystep's renders); exit status 1 unless every scene passes.
    Grade(crate::cmd_grade::GradeArgs),
    /// Compare two ray trees (`tree --format json`) node by node; exit status 1 when they differ.
    TreeDiff(crate::cmd_grade::TreeDiffArgs),
    /// The launcher `grade` confines the student's program with (not for people).
    #[command(name = "__grade-sandbox", hide = true)]
    GradeSandbox(crate::cmd_grade::SandboxArgs),
    /// Dump the ray tree of one pixel (text, JSON or Graphviz DOT).
    Tree(TreeArgs),
    /// Open the terminal stepper: preview the scene, pick a pixel, step through its ray tree.
    Step(StepArgs),
    /// List the lessons, or run one (by number or name) in the stepper or as plain text.
    Lesson {
        /// Lesson number or name (e.g. `5` or `refraction-tir`); without it, list them.
        name: Option<String>,
        /// Print the lesson as plain text with its ray-tree dumps (handouts, screen readers).
        #[arg(long)]
        plain: bool,
        /// Check every claim the lesson makes about its ray trees (exit 1 if one fails).
        #[arg(long)]
        check: bool,
        #[command(flatten)]
        display: DisplayArgs,
    },
    /// Sweep the accuracy knobs (depth, threshold, sampling, epsilon, Fresnel/Beer): time, rays by
    /// kind and error against a converged reference, as a table and a PNG chart.
    Cost(crate::cmd_cost::CostArgs),
    /// Serve the stepper over SSH to a class: a stepper for each student, following the
    /// instructor's pixel and lesson step (see docs/serve.md).
    Serve(ServeCmd),
}

#[derive(Args, Debug)]
struct ServeCmd {
    /// The `.ray` file (default: the built-in Whitted scene).
    scene: Option<String>,
    /// Serve this lesson (number or name) instead of a scene.
    #[arg(long, conflicts_with = "scene")]
    lesson: Option<String>,
    #[command(flatten)]
    trace: TraceArgs,
    #[command(flatten)]
    serve: crate::serve::ServeArgs,
}

#[derive(Args, Debug)]
struct StepArgs {
    /// The `.ray` file (default: the built-in Whitted scene).
    scene: Option<String>,
    /// Select this pixel at start, as PNG coordinates X,Y at the chosen width.
    #[arg(long, value_parser = parse_pixel)]
    pixel: Option<(u32, u32)>,
    #[command(flatten)]
    trace: TraceArgs,
    #[command(flatten)]
    display: DisplayArgs,
}

/// How the stepper shows things (`step` and `lesson`).
#[derive(Args, Debug, Clone)]
struct DisplayArgs {
    /// Colour mode of the preview; `auto` looks at NO_COLOR, COLORTERM and TERM (over SSH,
    /// COLORTERM is not forwarded unless the client sends it: see the README).
    #[arg(long, value_enum, default_value_t = crate::tui::ColorChoice::Auto)]
    color: crate::tui::ColorChoice,
    /// Ordered dithering of the preview in 256 and 16 colours.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    dither: OnOff,
    /// The directory `e` (export) offers by default.
    #[arg(long, default_value = ".")]
    export_dir: std::path::PathBuf,
}

impl DisplayArgs {
    fn options(&self) -> crate::tui::Display {
        crate::tui::Display {
            color: self.color,
            dither: self.dither == OnOff::On,
            export_dir: self.export_dir.clone(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum OnOff {
    On,
    Off,
}

/// Options shared by everything that traces.
#[derive(Args, Debug, Clone)]
pub struct TraceArgs {
    /// Image width in pixels (the height follows from the camera's aspect ratio).
    #[arg(short = 'w', long = "width", default_value_t = 300)]
    width: u32,
    /// Maximum recursion depth (0: local shading only; 3: the course's reference renders).
    #[arg(short = 'r', long = "depth", default_value_t = 3)]
    depth: u32,
    /// Epsilon policy for spawned rays: `course` (t > 1e-5, the default), `zero`, `auto`, or a number.
    #[arg(long, default_value = "course", value_parser = EpsilonPolicy::from_str)]
    epsilon: EpsilonPolicy,
    /// Adaptive termination: skip secondary rays whose accumulated weight (product of kr/kt along
    /// the path, largest channel) is below this (0, the default: off).
    #[arg(long, default_value_t = 0.0)]
    threshold: f64,
    /// Fresnel reflectance on transmissive surfaces instead of constant kr/kt (beyond the course):
    /// `off` (default), `schlick` or `exact`.
    #[arg(long, default_value = "off", value_parser = Fresnel::from_str)]
    fresnel: Fresnel,
    /// Beer's law: kt is absorption per unit length inside transmissive objects (beyond the course).
    #[arg(long)]
    beer: bool,
    /// A mistake the lecture warns about, made on purpose (a teaching switch; repeat for more):
    /// `normals-by-M`, `no-epsilon`, `no-normal-flip`, `no-glass-attenuation`.
    #[arg(long = "mistake", value_name = "MISTAKE", value_parser = parse_mistake)]
    mistakes: Vec<Mistake>,
}

fn parse_mistake(s: &str) -> Result<Mistake, String> {
    Mistake::parse(s)
}

#[derive(Args, Debug)]
struct RenderArgs {
    /// The `.ray` file (or `@whitted` for the built-in scene).
    scene: String,
    /// The PNG to write, or `-` (or `/dev/stdout`) for standard output. A file is written to a
    /// temporary file beside it, then renamed; a symbolic link is refused (name the file itself),
    /// and so is any file the scene reads.
    out: PathBuf,
    #[command(flatten)]
    trace: TraceArgs,
    /// Worker threads (default: all cores). The image is the same for any number.
    #[arg(long)]
    threads: Option<usize>,
    /// Print rays cast by kind, time and rays per second.
    #[arg(long)]
    stats: bool,
    /// Primary rays per pixel (antialiasing, beyond the course): `1` (the course's corner sample,
    /// default), `N` (a square: regular grid), `jitter:N`, `adaptive` or `adaptive:THRESHOLD`.
    #[arg(long, default_value = "1", value_parser = render::Sampling::from_str)]
    samples: render::Sampling,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum TreeFormat {
    /// `raytree-text v2`: a line per part of a node, significant digits (for snapshot diffs).
    Text,
    /// `raytree v1`: a line per node, six fixed decimals.
    Line,
    Json,
    Dot,
}

#[derive(Args, Debug)]
struct TreeArgs {
    /// The `.ray` file (or `@whitted` for the built-in scene).
    scene: String,
    /// The pixel, as PNG coordinates X,Y (x right, y down from the top-left pixel).
    #[arg(long, value_parser = parse_pixel)]
    pixel: (u32, u32),
    #[command(flatten)]
    trace: TraceArgs,
    #[arg(long, value_enum, default_value_t = TreeFormat::Text)]
    format: TreeFormat,
}

fn parse_pixel(s: &str) -> Result<(u32, u32), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' is not X,Y"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("'{s}' is not X,Y with non-negative integers"))
    };
    Ok((p(x)?, p(y)?))
}

/// Loads a scene file, or the built-in scene for `@whitted`.
pub fn load(scene: &str) -> Result<Scene> {
    Ok(raystep::builtin::load(scene)?)
}

/// Refuses, before any work, an output that cannot take a PNG or that is one of the command's
/// `inputs`; `what` says what the matching input is. From here on a signal that ends the
/// process removes the output's temporary file.
fn check_output_path(
    out: &Output,
    inputs: &[PathBuf],
    what: impl Fn(&Path) -> String,
) -> Result<()> {
    out.check()?;
    if let Output::File(path) = out {
        if let Some(input) = find_input(path, inputs) {
            bail!(
                "cannot write '{}': it is {}; choose another output file",
                raystep::text::printable_path(path),
                what(input)
            );
        }
    }
    crate::remove_temp_files_on_signals()
}

/// Writes a PNG to a file (atomically) or to standard output.
fn write_png(out: &Output, img: &imageio::Rgb8Image) -> Result<()> {
    match out {
        Output::File(path) => write_png_atomic(path, img)?,
        Output::Stdout => crate::emit_bytes(&imageio::png_bytes(img)?),
    }
    Ok(())
}

fn settings(world: &World, t: &TraceArgs) -> Result<RenderSettings> {
    let opts = TraceOptions {
        max_depth: t.depth,
        epsilon: t.epsilon,
        threshold: t.threshold,
        fresnel: t.fresnel,
        beer: t.beer,
        mistakes: t.mistakes.iter().copied().collect(),
        ..TraceOptions::default()
    };
    Ok(RenderSettings::new(world, t.width, opts)?)
}

/// A first word that looks like neither an option, a file nor a scene name (`raystep rendr`)
/// but is no command either: without this the stepper would take it for its scene and report a
/// missing file. The message names the command it is probably a misspelling of, if one is close.
fn misspelt_command(first: &str) -> Option<String> {
    use clap::CommandFactory;
    let looks_like_a_path = first.contains(['.', '/', '\\']) || first.starts_with('@');
    if first.is_empty() || first.starts_with('-') || looks_like_a_path || Path::new(first).exists()
    {
        return None;
    }
    let cmd = Cli::command();
    let names: Vec<&str> = cmd
        .get_subcommands()
        .filter(|c| !c.is_hide_set())
        .map(|c| c.get_name())
        .chain(["help"])
        .collect();
    if cmd.get_subcommands().any(|c| c.get_name() == first) || names.contains(&first) {
        return None;
    }
    Some(match raystep::parse::keywords::suggest(first, &names) {
        Some(n) => format!(
            "error: '{first}' is neither a command nor a scene file (a similar command exists: '{n}'; see raystep --help)"
        ),
        None => format!(
            "error: '{first}' is neither a command ({}) nor a scene file (see raystep --help)",
            names.join(", ")
        ),
    })
}

/// clap's message for a bad command line on one line, as every other error here: the error and
/// the arguments it lists, then its tip and usage in parentheses (`--help` still prints help).
fn one_line(rendered: &str) -> String {
    let lines: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect();
    let Some((first, rest)) = lines.split_first() else {
        return "error: invalid command line (see raystep --help)".into();
    };
    let mut head = first.to_string();
    let mut notes = Vec::new();
    for l in rest {
        // The arguments listed under "the following required arguments were not provided:".
        if l.starts_with('<') || l.starts_with('-') {
            head.push(' ');
            head.push_str(l);
        } else {
            notes.push(l.replacen("Usage:", "usage:", 1));
        }
    }
    notes.push("see --help".into());
    format!("{head} ({})", notes.join("; "))
}

pub fn run() -> Result<ExitCode> {
    // args_os: a first argument that is not Unicode is left to clap's own error.
    let first = std::env::args_os().nth(1);
    if let Some(msg) = misspelt_command(first.as_ref().and_then(|a| a.to_str()).unwrap_or("")) {
        eprintln!("{msg}");
        return Ok(ExitCode::from(2));
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            eprintln!("{}", one_line(&e.render().to_string()));
            return Ok(ExitCode::from(2));
        }
        // --help and --version.
        Err(e) => e.exit(),
    };
    match cli.command {
        None => cmd_step(cli.step),
        Some(Command::Step(a)) => cmd_step(a),
        Some(Command::Lesson {
            name,
            plain,
            check,
            display,
        }) => cmd_lesson(name.as_deref(), plain, check, display),
        Some(Command::Render(a)) => cmd_render(a),
        Some(Command::Check { scene }) => cmd_check(&scene),
        Some(Command::Diff {
            a,
            b,
            output,
            scene,
        }) => cmd_diff(&a, &b, output.as_deref(), scene.as_deref()),
        Some(Command::Grade(a)) => crate::cmd_grade::run_grade(a),
        Some(Command::TreeDiff(a)) => crate::cmd_grade::run_tree_diff(a),
        Some(Command::GradeSandbox(a)) => crate::cmd_grade::run_sandbox(a),
        Some(Command::Tree(a)) => cmd_tree(a),
        Some(Command::Cost(a)) => {
            crate::remove_temp_files_on_signals()?;
            crate::cmd_cost::run(a)
        }
        Some(Command::Serve(a)) => cmd_serve(a),
    }
}

fn cmd_render(a: RenderArgs) -> Result<ExitCode> {
    let world = World::new(load(&a.scene)?);
    let s = settings(&world, &a.trace)?;
    s.check_whole_image()?;
    let out = Output::from_arg(&a.out);
    check_output_path(&out, &world.scene.input_files, |i| {
        world.scene.input_role(i)
    })?;
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = a.threads {
        if n == 0 || n > 1024 {
            bail!("--threads {n} is out of range (1 to 1024)");
        }
        pool = pool.num_threads(n);
    }
    let pool = pool.build().context("cannot start worker threads")?;
    let threads = pool.current_num_threads();
    let progress = AtomicU64::new(0);
    let show_bar = std::io::stderr().is_terminal();
    let result = std::thread::scope(|scope| {
        let job = scope.spawn(|| {
            pool.install(|| render::render_sampled(&world, &s, &a.samples, Some(&progress)))
        });
        let start = Instant::now();
        let mut bar: Option<indicatif::ProgressBar> = None;
        while !job.is_finished() {
            std::thread::sleep(Duration::from_millis(50));
            if bar.is_none() && show_bar && start.elapsed() > Duration::from_millis(400) {
                let b = indicatif::ProgressBar::new(s.height as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{spinner} rendering [{bar:40}] {pos}/{len} rows, {eta} left",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                bar = Some(b);
            }
            if let Some(b) = &bar {
                b.set_position(progress.load(Ordering::Relaxed));
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        job.join()
    });
    let r = match result {
        Ok(r) => r,
        Err(_) => bail!("internal error: the render thread panicked"),
    };
    write_png(&out, &r.image)?;
    if a.stats {
        use std::fmt::Write;
        let c = &r.counts;
        let secs = r.elapsed.as_secs_f64();
        let mut report = String::new();
        let _ = writeln!(
            report,
            "image        {}x{}, depth {}, epsilon {}, {} thread(s)",
            s.width,
            s.height,
            s.opts.max_depth,
            s.opts.epsilon.name(),
            threads
        );
        let o = &s.opts;
        if a.samples != render::Sampling::Corner
            || o.threshold > 0.0
            || o.fresnel != Fresnel::Off
            || o.beer
        {
            let _ = writeln!(
                report,
                "accuracy     samples {}, threshold {}, fresnel {}, beer {}",
                a.samples.name(),
                o.threshold,
                o.fresnel.name(),
                if o.beer { "on" } else { "off" }
            );
        }
        let _ = writeln!(report, "primary      {}", c.primary);
        let _ = writeln!(report, "shadow       {}", c.shadow);
        let _ = writeln!(report, "reflected    {}", c.reflected);
        let _ = writeln!(report, "refracted    {}", c.refracted);
        let _ = writeln!(report, "total rays   {}", c.total());
        let _ = writeln!(report, "non-finite   {}", c.non_finite);
        let _ = writeln!(report, "time         {:.3} s", secs);
        let _ = writeln!(
            report,
            "rays/s       {:.0}",
            c.total() as f64 / secs.max(1e-9)
        );
        // With the image on standard output, the statistics go to standard error.
        if out == Output::Stdout {
            eprint!("{report}");
        } else {
            out!("{report}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_check(scene: &str) -> Result<ExitCode> {
    let sc = load(scene)?;
    let s = summarize(&sc);
    let objs: Vec<String> = s.objects.iter().map(|(k, n)| format!("{n} {k}")).collect();
    outln!("scene       {}", sc.name);
    outln!(
        "objects     {}{}",
        s.object_count,
        if objs.is_empty() {
            String::new()
        } else {
            format!(" ({})", objs.join(", "))
        }
    );
    outln!("triangles   {}", s.triangles);
    outln!(
        "lights      {} ({} point, {} directional){}",
        s.point_lights + s.directional_lights,
        s.point_lights,
        s.directional_lights,
        if s.has_ambient { ", plus ambient" } else { "" }
    );
    outln!("materials   {}", s.materials);
    let e = s.effects.names();
    outln!(
        "effects     {}",
        if e.is_empty() {
            "none (local shading only)".to_string()
        } else {
            e.join(", ")
        }
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_diff(a: &Path, b: &Path, out: Option<&Path>, scene: Option<&str>) -> Result<ExitCode> {
    let out = out.map(Output::from_arg);
    if let Some(o) = &out {
        check_output_path(o, &[a.to_path_buf(), b.to_path_buf()], |_| {
            "one of the compared images".to_string()
        })?;
    }
    let ia = imageio::read_png(a)?;
    let ib = imageio::read_png(b)?;
    let (stats, _) = imageio::diff(&ia, &ib)?;
    let c = raystep::compare::compare(&ia, &ib, raystep::compare::Options::default())?;
    let mut report = imageio::format_diff_report(&stats) + &raystep::compare::format_where(&c);
    if let (Some(scene), Some(p)) = (scene, c.worst.first()) {
        report += &format!(
            "open the worst pixel (for renders at depth 3; add -r DEPTH for others): {}\n",
            raystep::compare::step_command(scene, p.x, p.y, c.width, 3)
        );
    }
    if let Some(o) = &out {
        write_png(o, &raystep::compare::heat_map(&ia, &c))?;
    }
    // With the image on standard output, the report goes to standard error.
    if out == Some(Output::Stdout) {
        eprint!("{report}");
    } else {
        out!("{report}");
    }
    Ok(if stats.identical == stats.pixels {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn cmd_tree(a: TreeArgs) -> Result<ExitCode> {
    let world = World::new(load(&a.scene)?);
    let s = settings(&world, &a.trace)?;
    let (x, y) = a.pixel;
    if x >= s.width || y >= s.height {
        bail!(
            "pixel {x},{y} is outside the {}x{} image",
            s.width,
            s.height
        );
    }
    let Some(t) = tree::record_pixel_limited(&world, &s, x, y, tree::MAX_TREE_NODES) else {
        bail!(
            "the ray tree of pixel {x},{y} has more than {} rays at depth {}; lower the depth (-r) or skip weak rays (--threshold)",
            tree::MAX_TREE_NODES,
            s.opts.max_depth
        );
    };
    match a.format {
        TreeFormat::Text => out!("{}", raystep::tree_text::to_text_lines(&world, &t)),
        TreeFormat::Line => out!("{}", tree::to_text(&world, &t)),
        TreeFormat::Json => outln!(
            "{}",
            serde_json::to_string_pretty(&tree::to_json(&world, &t))?
        ),
        TreeFormat::Dot => out!("{}", tree::to_dot(&world, &t)),
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_step(a: StepArgs) -> Result<ExitCode> {
    let scene_name = a.scene.clone().unwrap_or_else(|| "@whitted".to_string());
    let world = World::new(load(&scene_name)?);
    let s = settings(&world, &a.trace)?;
    if let Some((x, y)) = a.pixel {
        if x >= s.width || y >= s.height {
            bail!(
                "pixel {x},{y} is outside the {}x{} image",
                s.width,
                s.height
            );
        }
    }
    let scene_label = world.scene.name.clone();
    crate::tui::run(crate::tui::StepConfig {
        world,
        scene_label,
        pixel: a.pixel,
        width: s.width,
        opts: s.opts,
        display: a.display.options(),
        lesson: None,
    })?;
    Ok(ExitCode::SUCCESS)
}

fn cmd_lesson(
    name: Option<&str>,
    plain: bool,
    check: bool,
    display: DisplayArgs,
) -> Result<ExitCode> {
    use raystep::lesson;
    let Some(name) = name else {
        for (i, l) in lesson::all()?.iter().enumerate() {
            outln!("{}", lesson::list_line(i + 1, l));
        }
        outln!(
            "\nRun one with `raystep lesson NUMBER` (in the stepper) or `raystep lesson NUMBER --plain`."
        );
        return Ok(ExitCode::SUCCESS);
    };
    let l = lesson::find(name)?;
    let world = lesson::load_world(&l)?;
    if check {
        let failures = lesson::check_claims(&l, &world);
        for f in &failures {
            outln!("FAIL {f}");
        }
        let n: usize = l.steps.iter().map(|s| s.claims.len()).sum();
        outln!("{}: {} of {n} claims hold", l.file, n - failures.len());
        return Ok(if failures.is_empty() {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        });
    }
    if plain {
        out!("{}", lesson::to_plain(&l, &world));
        return Ok(ExitCode::SUCCESS);
    }
    let first = &l.steps[0];
    let scene_label = format!("{} (lesson {})", world.scene.name, l.title);
    crate::tui::run(crate::tui::StepConfig {
        world,
        scene_label,
        pixel: Some(l.pixel(first)),
        width: l.width,
        opts: l.options(first),
        display: display.options(),
        lesson: Some(l),
    })?;
    Ok(ExitCode::SUCCESS)
}

fn cmd_serve(a: ServeCmd) -> Result<ExitCode> {
    use std::sync::Arc;
    let served = if let Some(name) = &a.lesson {
        let l = raystep::lesson::find(name)?;
        let world = raystep::lesson::load_world(&l)?;
        let first = &l.steps[0];
        crate::serve::session::Served {
            scene_label: format!("{} (lesson {})", world.scene.name, l.title),
            pixel: Some(l.pixel(first)),
            width: l.width,
            opts: l.options(first),
            world: Arc::new(world),
            lesson: Some(l),
        }
    } else {
        let world = World::new(load(a.scene.as_deref().unwrap_or("@whitted"))?);
        let s = settings(&world, &a.trace)?;
        crate::serve::session::Served {
            scene_label: world.scene.name.clone(),
            pixel: None,
            width: s.width,
            opts: s.opts,
            world: Arc::new(world),
            lesson: None,
        }
    };
    crate::serve::run(served, a.serve)?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("raystep").chain(args.iter().copied()))
    }

    /// `raystep` alone opens what `raystep step` opens with no option: the course's setting
    /// (300 pixels wide, depth 3, the course epsilon, no teaching switch), in colour if it can.
    #[test]
    fn raystep_alone_is_step_with_clap_defaults() {
        let cli = parse(&[]).unwrap();
        assert!(cli.command.is_none());
        let a = cli.step;
        assert!(a.scene.is_none() && a.pixel.is_none());
        let t = &a.trace;
        assert_eq!((t.width, t.depth, t.threshold), (300, 3, 0.0));
        assert_eq!(t.epsilon, EpsilonPolicy::Course);
        assert_eq!(t.fresnel, Fresnel::Off);
        assert!(!t.beer && t.mistakes.is_empty());
        let d = &a.display;
        assert_eq!(d.color, crate::tui::ColorChoice::Auto);
        assert_eq!(d.dither, OnOff::On);
        assert_eq!(d.export_dir, Path::new("."));
    }

    /// The stepper's options work without `step`, as a class types them (`raystep --color 256`),
    /// and do not leak into the other commands.
    #[test]
    fn step_options_without_the_subcommand() {
        let cli = parse(&["scene.ray", "--color", "256", "--pixel", "3,4", "-r", "5"]).unwrap();
        assert!(cli.command.is_none());
        assert_eq!(cli.step.scene.as_deref(), Some("scene.ray"));
        assert_eq!(cli.step.pixel, Some((3, 4)));
        assert_eq!(cli.step.trace.depth, 5);
        assert_eq!(cli.step.display.color, crate::tui::ColorChoice::Ansi256);
        assert!(matches!(
            parse(&["render", "a.ray", "b.png"]).unwrap().command,
            Some(Command::Render(_))
        ));
        assert!(parse(&["--color", "256", "render", "a.ray", "b.png"]).is_err());
    }

    #[test]
    fn a_misspelt_command_is_named_as_such() {
        let msg = misspelt_command("rendr").unwrap();
        assert!(msg.contains("similar command exists: 'render'"), "{msg}");
        let msg = misspelt_command("bench").unwrap();
        assert!(msg.contains("neither a command (render, check,"), "{msg}");
        assert!(!msg.contains('\n') && !msg.contains("__"), "{msg}");
        // Commands, options, scene names and existing files are left to the parser (`src`: a
        // file without a dot; the test runs in the crate's directory).
        for ok in [
            "render", "help", "--color", "@whitted", "x.ray", "dir/x", "src", "",
        ] {
            assert_eq!(misspelt_command(ok), None, "{ok}");
        }
    }
}
