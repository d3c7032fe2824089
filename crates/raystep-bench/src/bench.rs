//! `cargo run --release -p raystep-bench`: raystep's performance figures, measured side by side with POV-Ray 3.7 in
//! one run (docs/PERFORMANCE.md explains every row).
//!
//! 1. **Whitted spheres** (`scenes/bench/spheres5.ray` and its twin `spheres5.pov`, embedded here):
//!    wall-clock of whole processes, raystep against POV-Ray, on 1 thread and on all threads.
//! 2. **A 1M-triangle terrain** generated here (a deterministic heightfield written as a `.ray`
//!    trimesh, as an `.obj` loaded by `objfile`, and as a POV-Ray `mesh2`): parse speed, BVH build
//!    time, bytes per triangle, M rays per second per core on 1 and on all threads; and the
//!    terrain's own rays traced by raystep and by Embree 3's single-ray kernel (the fastest
//!    kernel the targets were set by; `benches/embree/rays.c`, compiled here against Debian's
//!    libembree-dev) in one run, traversal only, one thread each: the same queries side by side.
//! 3. **Course scenes**: every `.ray` of the reference directory at 300 pixels wide, depth 3,
//!    in-process (load + build + render) and as processes.
//! 4. **Nothing for effects a scene does not call for**: the terrain (no kr, no kt) casts the same
//!    rays at depth 0 and depth 10.
//!
//! Timings are the best of `--runs`; machines are noisy, so compare ratios taken in one run.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use raystep::geometry::Ray;
use raystep::render::{self, Render, RenderSettings};
use raystep::scene::{Light, Scene, Shape};
use raystep::trace::TraceOptions;
use raystep::world::World;

const SPHERES_RAY: &str = include_str!("../../../scenes/bench/spheres5.ray");
const SPHERES_POV: &str = include_str!("../../../scenes/bench/spheres5.pov");
const CHECKER_PNG: &[u8] = include_bytes!("../../../scenes/bench/checker.png");
/// The harness that traces the terrain's rays with Embree 3 (compiled at run time).
const EMBREE_RAYS_C: &str = include_str!("../benches/embree/rays.c");

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Image width of the sphere and terrain renders (the height follows from the 16:9 cameras).
    #[arg(long, default_value_t = 1920)]
    width: u32,
    /// Terrain vertices per side: 2 (n - 1)^2 triangles (708: 999,698).
    #[arg(long, default_value_t = 708)]
    grid: u32,
    /// Repetitions of each timing; the best is reported.
    #[arg(long, default_value_t = 3)]
    runs: u32,
    /// Skip POV-Ray (otherwise it is run, and installed with apt-get when missing and root).
    #[arg(long)]
    no_povray: bool,
    /// Skip Embree 3 (otherwise the terrain's rays are also traced by Embree's single-ray kernel,
    /// and libembree-dev is installed with apt-get when missing and root).
    #[arg(long)]
    no_embree: bool,
    /// The `raystep` program to time (default: the one beside this harness).
    #[arg(long)]
    raystep: Option<PathBuf>,
    /// Directory of the course's reference scenes (default: ../shared/reference if it exists).
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Write the generated scenes and images here (default: a temporary directory, removed after).
    #[arg(long)]
    keep: Option<PathBuf>,
}

/// One row of the report.
struct Row {
    what: String,
    value: String,
    target: String,
}

#[derive(Default)]
struct Report {
    rows: Vec<Row>,
}

impl Report {
    fn add(
        &mut self,
        what: impl Into<String>,
        value: impl Into<String>,
        target: impl Into<String>,
    ) {
        let r = Row {
            what: what.into(),
            value: value.into(),
            target: target.into(),
        };
        eprintln!("  {:<58} {:>22}   {}", r.what, r.value, r.target);
        self.rows.push(r);
    }

    fn markdown(&self) -> String {
        let mut s = String::from("| measurement | raystep | target |\n|---|---|---|\n");
        for r in &self.rows {
            let _ = writeln!(s, "| {} | {} | {} |", r.what, r.value, r.target);
        }
        s
    }
}

fn best_of<T>(runs: u32, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut best: Option<(f64, T)> = None;
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let v = f()?;
        let secs = start.elapsed().as_secs_f64();
        if best.as_ref().is_none_or(|(b, _)| secs < *b) {
            best = Some((secs, v));
        }
    }
    Ok(best.expect("at least one run"))
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")
}

fn render_in(pool: &rayon::ThreadPool, world: &World, width: u32, depth: u32) -> Render {
    let opts = TraceOptions {
        max_depth: depth,
        ..TraceOptions::default()
    };
    let s = RenderSettings::for_width(world, width, opts);
    pool.install(|| render::render(world, &s, None))
}

/// Runs a command to completion, silently; an error if it fails.
fn run_quiet(cmd: &mut Command) -> Result<()> {
    run_stderr(cmd).map(drop)
}

/// [`run_quiet`], returning what the command wrote to stderr.
fn run_stderr(cmd: &mut Command) -> Result<String> {
    let out = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .with_context(|| format!("cannot run {cmd:?}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(3).collect();
        bail!(
            "{cmd:?} failed: {}",
            tail.into_iter().rev().collect::<Vec<_>>().join(" / ")
        );
    }
    Ok(String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The seconds of POV-Ray's own `Trace Time:` statistic (its render without start-up and
/// parsing), from its stderr: `  Trace Time:       0 hours  0 minutes  0 seconds (0.805 seconds)`.
fn povray_trace_seconds(stderr: &str) -> Option<f64> {
    let line = stderr
        .lines()
        .find(|l| l.trim_start().starts_with("Trace Time:"))?;
    let inner = line.rsplit_once('(')?.1.strip_suffix("seconds)")?;
    inner.trim().parse().ok()
}

/// The first `name` on `PATH`.
fn which(name: &str) -> Option<PathBuf> {
    std::env::var_os("PATH")?
        .to_str()?
        .split(':')
        .map(|d| Path::new(d).join(name))
        .find(|p| p.is_file())
}

/// Installs a Debian package with apt-get when we are root (after an `apt-get update` if the
/// first attempt fails); whether it worked.
fn apt_install(package: &str) -> bool {
    let root = Command::new("id")
        .arg("-u")
        .output()
        .ok()
        .is_some_and(|o| o.stdout.starts_with(b"0"));
    if !root || which("apt-get").is_none() {
        return false;
    }
    eprintln!("installing the Debian package {package} (apt-get install -y {package}) ...");
    let env = [("DEBIAN_FRONTEND", "noninteractive")];
    let install = || {
        run_quiet(
            Command::new("apt-get")
                .args(["install", "-y", "-qq", package])
                .envs(env),
        )
        .is_ok()
    };
    install()
        || (run_quiet(Command::new("apt-get").args(["update", "-qq"]).envs(env)).is_ok()
            && install())
}

/// POV-Ray's executable, installing the Debian package when it is missing and we are root.
fn find_povray() -> Option<PathBuf> {
    which("povray").or_else(|| apt_install("povray").then(|| which("povray")).flatten())
}

fn povray_cmd(pov: &Path, file: &Path, out: &Path, w: u32, h: u32, threads: usize) -> Command {
    let mut c = Command::new(pov);
    c.arg(format!("+I{}", file.display()))
        .arg(format!("+O{}", out.display()))
        .args([
            format!("+W{w}"),
            format!("+H{h}"),
            "-D".into(),
            "-A".into(),
            format!("+WT{threads}"),
        ])
        // Quiet (no debug, render-progress or warning streams) but for the statistics, whose
        // `Trace Time` the table reports.
        .args(["+MV3.7", "-GD", "-GR", "-GW", "+GS", "+FN"]);
    c
}

// ----- Embree on the terrain's rays ---------------------------------------------------------

/// The terrain's ray queries, as its render makes them (it reflects and transmits nothing, so
/// these are all its rays): a primary ray per pixel, and from every primary hit a shadow ray
/// toward each point light the surface faces (`N.L > 0`, `N` facing the ray), all with the
/// tracer's `t_min`.
struct RaySet {
    t_min: f64,
    primary: Vec<Ray>,
    /// Each shadow ray with the distance to its light.
    shadow: Vec<(Ray, f64)>,
}

fn terrain_rays(world: &World, width: u32) -> RaySet {
    let t_min = TraceOptions::default().epsilon.t_min();
    let height = world.scene.camera.height_for_width(width);
    let eye = world.scene.camera.eye;
    let mut primary = Vec::with_capacity(width as usize * height as usize);
    let mut shadow = Vec::new();
    for y in 0..height {
        for x in 0..width {
            let ray = Ray::new(
                eye,
                world.scene.camera.primary_direction(width, height, x, y),
            );
            if let Some(h) = world.intersect_detail(&ray, t_min, f64::INFINITY, false) {
                let n = if ray.dir.dot(h.normal) > 0.0 {
                    -h.normal
                } else {
                    h.normal
                };
                for light in &world.scene.lights {
                    if let Light::Point { position, .. } = *light {
                        let to = position - h.point;
                        let dist = to.length();
                        if dist > 0.0 && n.dot(to / dist) > 0.0 {
                            shadow.push((Ray::new(h.point, to / dist), dist));
                        }
                    }
                }
            }
            primary.push(ray);
        }
    }
    RaySet {
        t_min,
        primary,
        shadow,
    }
}

/// A C compiler and Embree 3's headers, installing libembree-dev when missing and root.
fn find_embree() -> Option<PathBuf> {
    let header = Path::new("/usr/include/embree3/rtcore.h");
    if !header.is_file() && !apt_install("libembree-dev") {
        return None;
    }
    header
        .is_file()
        .then(|| which("cc").or_else(|| which("gcc")))?
}

/// Writes the terrain mesh (rounded to `f32`) and its rays in the harness's formats (see
/// `benches/embree/rays.c`).
fn write_embree_inputs(dir: &Path, world: &World, set: &RaySet) -> Result<()> {
    let [obj] = &world.scene.objects[..] else {
        bail!("the terrain scene has more than one object");
    };
    let Shape::Mesh(mesh) = &obj.shape else {
        bail!("the terrain is not a mesh");
    };
    if !obj.transform.is_identity {
        bail!("the terrain mesh is transformed");
    }
    let mesh_bin = |m: &mut dyn std::io::Write| -> std::io::Result<()> {
        m.write_all(&(mesh.positions.len() as u64).to_le_bytes())?;
        m.write_all(&(mesh.triangles.len() as u64).to_le_bytes())?;
        for p in &mesh.positions {
            for c in p.to_array() {
                m.write_all(&(c as f32).to_le_bytes())?;
            }
        }
        for t in &mesh.triangles {
            for i in t {
                m.write_all(&i.to_le_bytes())?;
            }
        }
        Ok(())
    };
    let rays_bin = |r: &mut dyn std::io::Write| -> std::io::Result<()> {
        r.write_all(&(set.primary.len() as u64).to_le_bytes())?;
        r.write_all(&(set.shadow.len() as u64).to_le_bytes())?;
        let rays = set.primary.iter().map(|ray| (ray, f64::INFINITY));
        for (ray, t_max) in rays.chain(set.shadow.iter().map(|(ray, d)| (ray, *d))) {
            let o = ray.origin.to_array();
            let d = ray.dir.to_array();
            for v in [o[0], o[1], o[2], set.t_min, d[0], d[1], d[2], t_max] {
                r.write_all(&(v as f32).to_le_bytes())?;
            }
        }
        Ok(())
    };
    raystep::files::write_atomic(&dir.join("mesh.bin"), |w| {
        mesh_bin(w).map_err(|e| e.to_string())
    })?;
    raystep::files::write_atomic(&dir.join("rays.bin"), |w| {
        rays_bin(w).map_err(|e| e.to_string())
    })?;
    Ok(())
}

/// What the harness printed: `build S primary S shadow S hits N blocked N`.
#[derive(Debug, PartialEq)]
struct EmbreeRun {
    build: f64,
    primary: f64,
    shadow: f64,
    hits: u64,
    blocked: u64,
}

fn parse_embree(line: &str) -> Option<EmbreeRun> {
    let w: Vec<&str> = line.split_whitespace().collect();
    match w[..] {
        [
            "build",
            b,
            "primary",
            p,
            "shadow",
            s,
            "hits",
            h,
            "blocked",
            k,
        ] => Some(EmbreeRun {
            build: b.parse().ok()?,
            primary: p.parse().ok()?,
            shadow: s.parse().ok()?,
            hits: h.parse().ok()?,
            blocked: k.parse().ok()?,
        }),
        _ => None,
    }
}

/// The CPU time of this thread in seconds, where the system tells it (Linux:
/// `/proc/thread-self/schedstat`, nanoseconds on the CPU).
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    Some(s.split_whitespace().next()?.parse::<f64>().ok()? * 1e-9)
}

/// Runs `f` and returns the seconds it took with its result: this thread's CPU time, as the Embree
/// harness measures its own (so that time lost to other processes counts for neither), or the
/// wall-clock time where the CPU time cannot be read.
fn cpu_timed<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let (c0, w0) = (thread_cpu_seconds(), Instant::now());
    let v = f();
    let secs = match (c0, thread_cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => w0.elapsed().as_secs_f64(),
    };
    (secs, v)
}

/// raystep's and Embree 3's single-ray kernels on the same terrain rays, one thread each, in
/// loops without shading: the traversal speeds alone, side by side, both in CPU time of the
/// tracing thread. The two alternate, run by run, so that a change in the machine's load falls on
/// both; each reports its best run.
fn embree_rows(r: &mut Report, dir: &Path, world: &World, width: u32, runs: u32) -> Result<()> {
    let Some(cc) = find_embree() else {
        r.add("terrain: Embree 3", "skipped", "(not installed)");
        return Ok(());
    };
    let set = terrain_rays(world, width);
    write_embree_inputs(dir, world, &set)?;
    let src = dir.join("embree_rays.c");
    write_file(&src, EMBREE_RAYS_C)?;
    let exe = dir.join("embree_rays");
    run_quiet(
        Command::new(&cc)
            .args(["-O2", "-o"])
            .arg(&exe)
            .arg(&src)
            .arg("-lembree3"),
    )?;
    let embree = || -> Result<EmbreeRun> {
        let out = Command::new(&exe)
            .arg(dir.join("mesh.bin"))
            .arg(dir.join("rays.bin"))
            .arg("1")
            .output()
            .context("cannot run the Embree harness")?;
        let line = String::from_utf8_lossy(&out.stdout);
        match out.status.success().then(|| parse_embree(&line)).flatten() {
            Some(e) => Ok(e),
            None => bail!(
                "the Embree harness failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        }
    };
    let t_min = set.t_min;
    let (mut tp, mut ts) = (f64::INFINITY, f64::INFINITY);
    let (mut hits, mut blocked) = (0, 0);
    let mut best: Option<EmbreeRun> = None;
    for _ in 0..runs.max(1) {
        let (t, n) = cpu_timed(|| {
            set.primary
                .iter()
                .filter(|ray| {
                    world
                        .intersect_detail(ray, t_min, f64::INFINITY, false)
                        .is_some()
                })
                .count()
        });
        (tp, hits) = (tp.min(t), n);
        let (t, n) = cpu_timed(|| {
            set.shadow
                .iter()
                .filter(|(ray, d)| world.occluded(ray, t_min, *d).is_some())
                .count()
        });
        (ts, blocked) = (ts.min(t), n);
        let run = embree()?;
        best = Some(match best {
            Some(b) => EmbreeRun {
                build: b.build.min(run.build),
                primary: b.primary.min(run.primary),
                shadow: b.shadow.min(run.shadow),
                ..run
            },
            None => run,
        });
    }
    let e = best.expect("at least one run");
    let (np, ns) = (set.primary.len() as f64, set.shadow.len() as f64);
    let ntri = world.triangle_count() as f64;
    r.add(
        "terrain: the same rays, traversal only, 1 thread: primary M rays/s, raystep / Embree 3",
        format!(
            "{:.2} / {:.2} = {:.2}x",
            np / tp / 1e6,
            np / e.primary / 1e6,
            e.primary / tp
        ),
        "",
    );
    r.add(
        "terrain: the same rays: shadow M rays/s, raystep / Embree 3",
        format!(
            "{:.2} / {:.2} = {:.2}x",
            ns / ts / 1e6,
            ns / e.shadow / 1e6,
            e.shadow / ts
        ),
        "",
    );
    r.add(
        "terrain: the same rays: all M rays/s, raystep / Embree 3",
        format!(
            "{:.2} / {:.2} = {:.2}x",
            (np + ns) / (tp + ts) / 1e6,
            (np + ns) / (e.primary + e.shadow) / 1e6,
            (e.primary + e.shadow) / (tp + ts)
        ),
        "",
    );
    r.add(
        "terrain: the same rays: primary hits, blocked shadow rays, raystep / Embree 3",
        format!("{hits} / {}, {blocked} / {}", e.hits, e.blocked),
        "",
    );
    r.add(
        "terrain: Embree 3 BVH build, 1 thread, per M triangles",
        format!("{:.3} s", e.build / (ntri / 1e6)),
        "",
    );
    Ok(())
}

// ----- the terrain ----------------------------------------------------------------------------

/// Height of the deterministic terrain at (x, z): a few octaves of sines.
fn height(x: f64, z: f64) -> f64 {
    3.0 * (0.11 * x + 0.3).sin() * (0.07 * z).cos()
        + 1.5 * (0.23 * x + 0.31 * z).sin()
        + 0.6 * (0.71 * x - 0.53 * z).sin()
        + 0.25 * (1.9 * x + 1.3 * z).sin() * (2.3 * z - 0.7 * x).cos()
        + 0.08 * (5.3 * x).sin() * (4.7 * z).sin()
}

/// The terrain's vertices (an n x n grid over [-50, 50]^2, y up) and triangles.
fn terrain(n: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let n = n.max(2);
    let mut pts = Vec::with_capacity((n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let x = -50.0 + 100.0 * i as f64 / (n - 1) as f64;
            let z = -50.0 + 100.0 * j as f64 / (n - 1) as f64;
            // Four decimals, as written to the files, so that every format describes the same mesh.
            let r = |v: f64| (v * 1e4).round() / 1e4;
            pts.push([r(x), r(height(x, z)), r(z)]);
        }
    }
    let mut tris = Vec::with_capacity(2 * ((n - 1) * (n - 1)) as usize);
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = j * n + i;
            let (b, c, d) = (a + 1, a + n, a + n + 1);
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    (pts, tris)
}

const TERRAIN_HEAD: &str = "SBT-raytracer 1.0\n\n// Generated by `raystep bench`: a 1M-triangle heightfield, two shadow-casting lights.\n\
camera { position = (0, 28, 62); look_at = (0, 0, 4); fov = 45; aspectratio = 1.7777777777777777; }\n\
point_light { position = (-40, 60, 40); color = (0.8, 0.8, 0.75); constant_attenuation_coeff = 1; linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n\
point_light { position = (50, 30, -20); color = (0.4, 0.4, 0.5); constant_attenuation_coeff = 1; linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n\
ambient_light { color = (0.15, 0.15, 0.15); }\n";

const TERRAIN_MATERIAL: &str = "material = { diffuse = (0.45, 0.55, 0.3); ambient = (0.45, 0.55, 0.3); specular = (0.1, 0.1, 0.1); shininess = 20; reflective = (0, 0, 0); }";

fn terrain_ray(pts: &[[f64; 3]], tris: &[[u32; 3]]) -> String {
    let mut s = String::with_capacity(pts.len() * 28 + tris.len() * 24 + 1024);
    s.push_str(TERRAIN_HEAD);
    s.push_str("trimesh {\n");
    let _ = writeln!(s, "\t{TERRAIN_MATERIAL}");
    s.push_str("\tpoints = (");
    for (k, p) in pts.iter().enumerate() {
        let _ = write!(
            s,
            "{}({:.4},{:.4},{:.4})",
            if k > 0 { "," } else { "" },
            p[0],
            p[1],
            p[2]
        );
    }
    s.push_str(");\n\tfaces = (");
    for (k, t) in tris.iter().enumerate() {
        let _ = write!(
            s,
            "{}({},{},{})",
            if k > 0 { "," } else { "" },
            t[0],
            t[1],
            t[2]
        );
    }
    s.push_str(");\n}\n");
    s
}

fn terrain_obj(pts: &[[f64; 3]], tris: &[[u32; 3]]) -> String {
    let mut s = String::with_capacity(pts.len() * 30 + tris.len() * 24);
    s.push_str("# raystep bench terrain\n");
    for p in pts {
        let _ = writeln!(s, "v {:.4} {:.4} {:.4}", p[0], p[1], p[2]);
    }
    for t in tris {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

fn terrain_pov(pts: &[[f64; 3]], tris: &[[u32; 3]]) -> String {
    let mut s = String::with_capacity(pts.len() * 30 + tris.len() * 24 + 1024);
    s.push_str(
        "#version 3.7;\nglobal_settings { assumed_gamma 1.0 max_trace_level 5 ambient_light rgb 1 }\n\
camera { perspective location <0, 28, 62> look_at <0, 0, 4> right x * 16 / 9 angle 72.7343 }\n\
light_source { <-40, 60, 40> color rgb <0.8, 0.8, 0.75> }\n\
light_source { <50, 30, -20> color rgb <0.4, 0.4, 0.5> }\n\
mesh2 {\n vertex_vectors { ",
    );
    let _ = write!(s, "{}", pts.len());
    for p in pts {
        let _ = write!(s, ",<{:.4},{:.4},{:.4}>", p[0], p[1], p[2]);
    }
    let _ = write!(s, " }}\n face_indices {{ {}", tris.len());
    for t in tris {
        let _ = write!(s, ",<{},{},{}>", t[0], t[1], t[2]);
    }
    s.push_str(" }\n pigment { rgb <0.45, 0.55, 0.3> } finish { ambient 0.15 diffuse 1 phong 0.1 phong_size 20 }\n}\n");
    s
}

/// Mesh vertex and index data of a scene, in bytes (positions, normals, uvs, triangles; materials
/// per vertex counted at their size).
fn mesh_bytes(scene: &Scene) -> usize {
    scene
        .objects
        .iter()
        .map(|o| match &o.shape {
            Shape::Mesh(m) => {
                m.positions.len() * 24
                    + m.normals.as_ref().map_or(0, |v| v.len() * 24)
                    + m.uvs.as_ref().map_or(0, |v| v.len() * 16)
                    + m.triangles.len() * 12
            }
            _ => 0,
        })
        .sum()
}

fn fmt_s(s: f64) -> String {
    format!("{s:.3} s")
}

// ----- the benchmark ---------------------------------------------------------------------------

/// The `raystep` program the process timings run: `--raystep`, or the one built beside this
/// harness (`cargo build --release` puts both in `target/release/`).
fn raystep_exe(given: Option<&Path>) -> Result<PathBuf> {
    let exe = match given {
        Some(p) => p.to_path_buf(),
        None => std::env::current_exe()
            .context("cannot find this program's directory")?
            .with_file_name(format!("raystep{}", std::env::consts::EXE_SUFFIX)),
    };
    if !exe.is_file() {
        bail!(
            "'{}' not found: build it first (cargo build --release), or name it with --raystep",
            exe.display()
        );
    }
    Ok(exe)
}

pub fn run(a: BenchArgs) -> Result<ExitCode> {
    // Fail before minutes of timings, not after them.
    if let Some(r) = &a.reference {
        if !r.is_dir() {
            bail!("--reference '{}' is not a directory", r.display());
        }
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let exe = raystep_exe(a.raystep.as_deref())?;
    let (dir, temporary) = match &a.keep {
        Some(d) => {
            std::fs::create_dir_all(d)
                .with_context(|| format!("cannot create '{}'", d.display()))?;
            (d.clone(), false)
        }
        None => (private_temp_dir()?, true),
    };
    let result = bench(&a, &dir, &exe, threads);
    if temporary {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let report = result?;
    outln!(
        "\nraystep bench: {threads} hardware thread(s), best of {} run(s) per timing\n",
        a.runs.max(1)
    );
    out!("{}", report.markdown());
    Ok(ExitCode::SUCCESS)
}

/// A new directory of our own under the system's temporary directory: created, not reused (a
/// directory someone else made at a guessable name could hold links to overwrite, and is not
/// ours to remove), and private (mode 0700).
fn private_temp_dir() -> Result<PathBuf> {
    let base = std::env::temp_dir();
    for n in 0..100u32 {
        let dir = base.join(format!("raystep-bench-{}-{n}", std::process::id()));
        let mut builder = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
        match builder.create(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e).with_context(|| format!("cannot create '{}'", dir.display())),
        }
    }
    bail!(
        "cannot create a temporary directory in '{}'",
        base.display()
    )
}

/// Writes a benchmark input with the common writer (atomic, never through a link).
fn write_file(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<()> {
    raystep::files::write_bytes_atomic(path.as_ref(), bytes.as_ref())?;
    Ok(())
}

fn bench(a: &BenchArgs, dir: &Path, exe: &Path, threads: usize) -> Result<Report> {
    let mut r = Report::default();
    let pov = if a.no_povray { None } else { find_povray() };
    let pool1 = pool(1)?;
    let pooln = pool(threads)?;
    let nt = threads;

    // 1. Whitted spheres.
    eprintln!("== Whitted spheres, {} wide, depth 5", a.width);
    write_file(dir.join("spheres5.ray"), SPHERES_RAY)?;
    write_file(dir.join("spheres5.pov"), SPHERES_POV)?;
    write_file(dir.join("checker.png"), CHECKER_PNG)?;
    let sph = dir.join("spheres5.ray");
    let world = World::new(raystep::parse::load_scene(&sph)?);
    let height = world.scene.camera.height_for_width(a.width);
    let (t1, r1) = best_of(a.runs, || Ok(render_in(&pool1, &world, a.width, 5)))?;
    let (tn, _) = best_of(a.runs, || Ok(render_in(&pooln, &world, a.width, 5)))?;
    let rays = r1.counts.total();
    r.add(
        format!("spheres: render in-process, 1 / {nt} threads"),
        format!("{} / {}", fmt_s(t1), fmt_s(tn)),
        "",
    );
    r.add(
        "spheres: rays (primary + shadow + reflected + refracted)",
        format!("{:.2} M", rays as f64 / 1e6),
        "",
    );
    r.add(
        "spheres: M rays/s per core, 1 thread",
        format!("{:.1}", rays as f64 / t1 / 1e6),
        "",
    );
    r.add(
        format!("spheres: scaling 1 -> {nt} threads"),
        format!("{:.2}x", t1 / tn),
        ">= 1.8x",
    );
    let out = dir.join("spheres5-raystep.png");
    let proc_time = |t: usize| -> Result<f64> {
        let mut c = Command::new(exe);
        c.arg("render").arg(&sph).arg(&out).args([
            "-w",
            &a.width.to_string(),
            "-r",
            "5",
            "--threads",
            &t.to_string(),
        ]);
        Ok(best_of(a.runs, || run_quiet(&mut c))?.0)
    };
    let (p1, pn) = (proc_time(1)?, proc_time(nt)?);
    r.add(
        format!("spheres: raystep process wall, 1 / {nt} threads"),
        format!("{} / {}", fmt_s(p1), fmt_s(pn)),
        "",
    );
    if let Some(pov) = &pov {
        let pfile = dir.join("spheres5.pov");
        let pout = dir.join("spheres5-pov.png");
        // Wall-clock of the process, and the least of POV-Ray's own trace times.
        let pov_time = |t: usize| -> Result<(f64, Option<f64>)> {
            let mut c = povray_cmd(pov, &pfile, &pout, a.width, height, t);
            let mut trace: Option<f64> = None;
            let (wall, _) = best_of(a.runs, || {
                if let Some(tt) = povray_trace_seconds(&run_stderr(&mut c)?) {
                    trace = Some(trace.map_or(tt, |t| t.min(tt)));
                }
                Ok(())
            })?;
            Ok((wall, trace))
        };
        let ((v1, tr1), (vn, trn)) = (pov_time(1)?, pov_time(nt)?);
        r.add(
            format!("spheres: POV-Ray 3.7 process wall, 1 / {nt} threads"),
            format!("{} / {}", fmt_s(v1), fmt_s(vn)),
            "",
        );
        if let (Some(tr1), Some(trn)) = (tr1, trn) {
            r.add(
                format!(
                    "spheres: trace only (POV-Ray's Trace Time / raystep in-process), 1 / {nt} threads"
                ),
                format!(
                    "{} / {} = {:.1}x, {} / {} = {:.1}x",
                    fmt_s(tr1),
                    fmt_s(t1),
                    tr1 / t1,
                    fmt_s(trn),
                    fmt_s(tn),
                    trn / tn
                ),
                "",
            );
        }
        r.add(
            format!("spheres: POV-Ray / raystep, {nt} threads"),
            format!("{:.1}x", vn / pn),
            ">= 10x",
        );
        r.add(
            "spheres: POV-Ray / raystep, 1 thread",
            format!("{:.1}x", v1 / p1),
            "",
        );
    } else {
        r.add("spheres: POV-Ray", "skipped", "(not installed)");
    }

    // 2. The terrain.
    eprintln!("== terrain, {0} x {0} vertices", a.grid);
    let (pts, tris) = terrain(a.grid);
    let ray_file = dir.join("terrain.ray");
    write_file(&ray_file, terrain_ray(&pts, &tris))?;
    write_file(dir.join("terrain.obj"), terrain_obj(&pts, &tris))?;
    let obj_scene =
        format!("{TERRAIN_HEAD}polymesh {{ objfile = \"terrain.obj\"; {TERRAIN_MATERIAL} }}\n");
    let obj_file = dir.join("terrain_obj.ray");
    write_file(&obj_file, obj_scene)?;
    let bytes = std::fs::metadata(&ray_file)?.len() as f64;
    let (tp, scene) = best_of(a.runs, || Ok(raystep::parse::load_scene(&ray_file)?))?;
    let ntri = tris.len() as f64;
    r.add(
        format!(
            "terrain: parse .ray ({:.1} MB, {:.2} M triangles)",
            bytes / 1e6,
            ntri / 1e6
        ),
        format!("{} = {:.0} MB/s", fmt_s(tp), bytes / 1e6 / tp),
        ">= 50 MB/s",
    );
    match best_of(a.runs, || Ok(raystep::parse::load_scene(&obj_file)?)) {
        Ok((to, _)) => r.add(
            "terrain: load the same mesh by objfile (tobj)",
            fmt_s(to),
            "",
        ),
        Err(e) => r.add("terrain: load by objfile", format!("failed: {e}"), ""),
    }
    let (tb, world) = best_of(a.runs, || Ok(pool1.install(|| World::new(scene.clone()))))?;
    r.add(
        "terrain: BVH build, 1 thread, per M triangles",
        format!("{:.3} s", tb / (ntri / 1e6)),
        "<= 0.3 s",
    );
    let total = world.accel_bytes() + mesh_bytes(&world.scene);
    r.add(
        "terrain: bytes per triangle (BVH + mesh vertices and indices)",
        format!(
            "{:.1} ({:.1} BVH)",
            total as f64 / ntri,
            world.accel_bytes() as f64 / ntri
        ),
        "<= 100",
    );
    let (t1, r1) = best_of(a.runs, || Ok(render_in(&pool1, &world, a.width, 5)))?;
    let (tn, rn) = best_of(a.runs, || Ok(render_in(&pooln, &world, a.width, 5)))?;
    let c = r1.counts;
    r.add(
        "terrain: rays (primary + shadow)",
        format!(
            "{:.2} M + {:.2} M",
            c.primary as f64 / 1e6,
            c.shadow as f64 / 1e6
        ),
        "",
    );
    r.add(
        format!("terrain: render, 1 / {nt} threads"),
        format!("{} / {}", fmt_s(t1), fmt_s(tn)),
        "",
    );
    r.add(
        "terrain: M rays/s per core, 1 thread",
        format!("{:.2}", c.total() as f64 / t1 / 1e6),
        ">= 7",
    );
    r.add(
        format!("terrain: M rays/s per core, {nt} threads"),
        format!("{:.2}", rn.counts.total() as f64 / tn / 1e6 / nt as f64),
        "",
    );
    r.add(
        format!("terrain: scaling 1 -> {nt} threads"),
        format!("{:.2}x", t1 / tn),
        ">= 1.8x",
    );
    if let Some(pov) = &pov {
        let pfile = dir.join("terrain.pov");
        write_file(&pfile, terrain_pov(&pts, &tris))?;
        let th = world.scene.camera.height_for_width(a.width);
        let mut cmd = povray_cmd(pov, &pfile, &dir.join("terrain-pov.png"), a.width, th, nt);
        let (v, _) = best_of(1, || run_quiet(&mut cmd))?;
        let mut c = Command::new(exe);
        c.arg("render")
            .arg(&ray_file)
            .arg(dir.join("terrain-raystep.png"))
            .args(["-w", &a.width.to_string(), "-r", "5"]);
        let (p, _) = best_of(1, || run_quiet(&mut c))?;
        r.add(
            format!(
                "terrain: process wall (parse + build + render), {nt} threads, POV-Ray / raystep"
            ),
            format!("{} / {} = {:.1}x", fmt_s(v), fmt_s(p), v / p),
            "",
        );
    }

    if !a.no_embree {
        eprintln!("== terrain: raystep and Embree 3 on the same rays");
        if let Err(e) = embree_rows(&mut r, dir, &world, a.width, a.runs) {
            r.add("terrain: Embree 3", format!("failed: {e:#}"), "");
        }
    }

    // 4. Effects not called for cost nothing.
    let small = (a.width / 6).max(16);
    let c0 = render_in(&pooln, &world, small, 0).counts;
    let c10 = render_in(&pooln, &world, small, 10).counts;
    r.add(
        format!("terrain at {small} wide: ray counts at -r 0 and -r 10"),
        format!(
            "{} / {} ({})",
            c0.total(),
            c10.total(),
            if c0 == c10 { "same" } else { "DIFFERENT" }
        ),
        "same",
    );
    drop(world);

    // 3. Course scenes.
    let reference = a
        .reference
        .clone()
        .or_else(|| Some(PathBuf::from("../shared/reference")).filter(|p| p.is_dir()));
    match reference {
        Some(refdir) => {
            let mut scenes = Vec::new();
            collect_rays(&refdir, &mut scenes)?;
            scenes.sort();
            let (tin, _) = best_of(a.runs, || {
                for s in &scenes {
                    let w = World::new(raystep::parse::load_scene(s)?);
                    render_in(&pooln, &w, 300, 3);
                }
                Ok(())
            })?;
            r.add(
                format!(
                    "course: {} reference scenes, 300 wide, depth 3, in-process",
                    scenes.len()
                ),
                fmt_s(tin),
                "< 1 s",
            );
            let out = dir.join("course.png");
            let (tp, _) = best_of(1, || {
                for s in &scenes {
                    run_quiet(
                        Command::new(exe)
                            .arg("render")
                            .arg(s)
                            .arg(&out)
                            .args(["-w", "300", "-r", "3"]),
                    )?;
                }
                Ok(())
            })?;
            r.add("course: the same as one process per scene", fmt_s(tp), "");
        }
        None => r.add("course scenes", "skipped", "(no --reference directory)"),
    }
    Ok(r)
}

fn collect_rays(dir: &Path, out: &mut Vec<PathBuf>) -> Result<()> {
    for e in std::fs::read_dir(dir).with_context(|| format!("cannot read '{}'", dir.display()))? {
        let p = e?.path();
        if p.is_dir() {
            collect_rays(&p, out)?;
        } else if p.extension().is_some_and(|x| x == "ray") {
            // Only scenes with a sample render, as ref-compare counts them.
            let mut sample = p.clone().into_os_string();
            sample.push("_sample_3.png");
            if Path::new(&sample).is_file() {
                out.push(p);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: BenchArgs,
    }

    #[test]
    fn a_missing_reference_directory_fails_at_once() {
        use clap::Parser as _;
        let keep = std::env::temp_dir().join(format!("raystep-bench-ref-{}", std::process::id()));
        let keep_arg = keep.to_str().unwrap();
        let args = [
            "raystep-bench",
            "--no-povray",
            "--reference",
            "/nonexistent-raystep-reference",
        ];
        let cli = Cli::try_parse_from(args.into_iter().chain(["--keep", keep_arg])).unwrap();
        let e = run(cli.args).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--reference '/nonexistent-raystep-reference' is not a directory"
        );
        // Nothing was generated: the check comes before the benchmark's scenes are written.
        assert!(!keep.exists());
    }

    /// The bench's terrain at `grid` vertices a side, loaded as `raystep bench` loads it.
    fn terrain_world(grid: u32) -> World {
        let (pts, tris) = terrain(grid);
        let scene = raystep::parse::parse_scene(&terrain_ray(&pts, &tris), "t.ray", None).unwrap();
        World::new(scene)
    }

    #[test]
    fn the_embree_ray_set_is_the_renders_rays() {
        // A small terrain: the set has the render's primary and shadow rays, one for one in
        // number (the render at depth 0 casts nothing else here), and hits what the render hits.
        let world = terrain_world(24);
        let set = terrain_rays(&world, 48);
        let counts = render_in(&pool(1).unwrap(), &world, 48, 0).counts;
        assert_eq!(set.primary.len() as u64, counts.primary);
        assert_eq!(set.shadow.len() as u64, counts.shadow);
        assert!(
            set.shadow.len() > set.primary.len() / 2,
            "the lights face the terrain"
        );
        // Each shadow ray is a unit direction toward a light, ending at the light.
        for (ray, d) in &set.shadow {
            assert!((ray.dir.length() - 1.0).abs() < 1e-12);
            let end = ray.at(*d);
            assert!(world.scene.lights.iter().any(|l| match *l {
                Light::Point { position, .. } => (end - position).length() < 1e-9,
                _ => false,
            }));
        }
    }

    #[test]
    fn the_embree_inputs_have_the_harness_sizes() {
        // The sizes `benches/embree/rays.c` checks before it reads: 16 + 12 per vertex + 12 per
        // triangle, and 16 + 32 per ray.
        let (pts, tris) = terrain(10);
        let world = terrain_world(10);
        let set = terrain_rays(&world, 16);
        let dir = std::env::temp_dir().join(format!("raystep-embree-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        write_embree_inputs(&dir, &world, &set).unwrap();
        let mesh = std::fs::read(dir.join("mesh.bin")).unwrap();
        let rays = std::fs::read(dir.join("rays.bin")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(mesh.len(), 16 + pts.len() * 12 + tris.len() * 12);
        assert_eq!(
            u64::from_le_bytes(mesh[..8].try_into().unwrap()),
            pts.len() as u64
        );
        let n = set.primary.len() + set.shadow.len();
        assert_eq!(rays.len(), 16 + n * 32);
        // The first primary ray: the eye, t_min, its direction, no far limit.
        let f = |i: usize| f32::from_le_bytes(rays[16 + 4 * i..20 + 4 * i].try_into().unwrap());
        assert_eq!([f(0), f(1), f(2)], [0.0, 28.0, 62.0]);
        assert_eq!(f(3), set.t_min as f32);
        assert_eq!(f(4), set.primary[0].dir.x as f32);
        assert_eq!(f(7), f32::INFINITY);
    }

    #[test]
    fn reads_the_embree_harness_line() {
        assert_eq!(
            parse_embree(
                "build 0.325483 primary 0.286867 shadow 0.420301 hits 1479743 blocked 200050\n"
            ),
            Some(EmbreeRun {
                build: 0.325483,
                primary: 0.286867,
                shadow: 0.420301,
                hits: 1479743,
                blocked: 200050
            })
        );
        assert_eq!(parse_embree("build 0.3 primary 0.2 shadow"), None);
        assert_eq!(parse_embree(""), None);
    }

    #[test]
    fn reads_povrays_trace_time() {
        // The statistics block as POV-Ray 3.7.0.10 prints it on stderr (copied from a real run).
        let stderr = "Render Statistics\nImage Resolution 1920 x 1080\n\
            Render Time:\n  Photon Time:      No photons\n  Radiosity Time:   No radiosity\n\
            \x20 Trace Time:       0 hours  0 minutes  0 seconds (0.805 seconds)\n\
            \x20             using 2 thread(s) with 1.577 CPU-seconds total\n";
        assert_eq!(povray_trace_seconds(stderr), Some(0.805));
        let long = "  Trace Time:       0 hours  1 minutes  2 seconds (62.125 seconds)";
        assert_eq!(povray_trace_seconds(long), Some(62.125));
        // The parse time is not the trace time, and no statistics give nothing.
        assert_eq!(
            povray_trace_seconds(
                "  Parse Time:       0 hours  0 minutes  0 seconds (0.001 seconds)"
            ),
            None
        );
        assert_eq!(
            povray_trace_seconds("Rendered 1024 of 2073600 pixels"),
            None
        );
    }
}
