//! Whole-image rendering: one primary ray per pixel through the pixel's corner, bands of rows in
//! parallel.
//!
//! The course samples pixel `(i, j)` at the image-plane point `(i / W, j / H)`, its lower-left
//! **corner**, not its centre, with `j = 0` the **bottom** row; the PNG is written top row first.
//! Colours are clamped to `[0, 1]` and truncated to bytes, no gamma ([`crate::imageio::to_byte`]).
//! Bands of rows are rendered in parallel with rayon, in 8x8 tiles within a band; each pixel
//! depends only on its coordinates, so the bytes are the same for any number of threads and any
//! order.
//!
//! **Antialiasing** (beyond the course, off by default): [`render_sampled`] with a [`Sampling`]
//! other than [`Sampling::Corner`] averages several primary rays per pixel over the pixel's
//! footprint, the unit square **centred on the course's sample point** (so one regular sample is
//! exactly the course's corner sample and a supersampled image is not shifted by half a pixel).
//! Samples are clamped to `[0, 1]` before they are averaged (a display-referred box filter).

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use glam::DVec3;
use rayon::prelude::*;

use crate::imageio::Rgb8Image;
use crate::trace::{NoRecord, RayCounts, Recorder, Tracer};
use crate::world::{WorkCells, WorkCounter, WorkCounts, World};

// The settings and limits are `settings`' own and the byte conversion `imageio`'s; they are named
// here too, beside the renders that take them.
pub use crate::imageio::to_rgb8;
pub use crate::settings::{
    MAX_PIXELS, MAX_SIDE, RenderSettings, SettingsError, check_pixels, trace_pixel,
};

/// The largest grid of samples a pixel takes a side (64 x 64 = 4096 rays).
const MAX_GRID_SIDE: u32 = 64;

/// How many primary rays a pixel gets, and where (see the module docs for the footprint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling {
    /// The course: one ray through the pixel's lower-left corner.
    Corner,
    /// An `n x n` regular grid: the centres of `n x n` cells of the footprint.
    Grid(u32),
    /// `n x n` strata with one jittered sample each, from a hash of the pixel and sample index
    /// (the same picture on every run and any thread count).
    Jittered(u32),
    /// Adaptive supersampling: sample the footprint's four corners; where they differ by more
    /// than `threshold` (largest channel difference, clamped colours), split the square into four
    /// and recurse, up to `levels` times (`levels = 2`: at most a 5 x 5 lattice, 25 rays).
    Adaptive {
        /// The largest corner difference left unsplit.
        threshold: f64,
        /// How many times a square may split.
        levels: u32,
    },
}

impl std::str::FromStr for Sampling {
    type Err = String;

    /// `1` (the course), `N` (a perfect square: regular grid), `jitter:N`, `adaptive` or
    /// `adaptive:THRESHOLD`.
    fn from_str(s: &str) -> Result<Sampling, String> {
        let square = |v: &str| -> Result<u32, String> {
            let n: u32 = v
                .parse()
                .map_err(|_| format!("'{v}' is not a number of samples"))?;
            let r = (n as f64).sqrt().round() as u32;
            if n == 0 || r * r != n || r > MAX_GRID_SIDE {
                return Err(format!(
                    "{n} samples is not a perfect square from 1 to 4096 (1, 4, 9, 16, ...)"
                ));
            }
            Ok(r)
        };
        if let Some(v) = s.strip_prefix("jitter:") {
            return Ok(Sampling::Jittered(square(v)?));
        }
        if s == "adaptive" {
            return Ok(Sampling::Adaptive {
                threshold: DEFAULT_ADAPTIVE_THRESHOLD,
                levels: 2,
            });
        }
        if let Some(v) = s.strip_prefix("adaptive:") {
            return match v.parse::<f64>() {
                Ok(t) if t.is_finite() && t >= 0.0 => Ok(Sampling::Adaptive {
                    threshold: t,
                    levels: 2,
                }),
                _ => Err(format!("'{v}' is not a non-negative adaptive threshold")),
            };
        }
        match square(s)? {
            1 => Ok(Sampling::Corner),
            n => Ok(Sampling::Grid(n)),
        }
    }
}

impl Sampling {
    /// A short label: `1 (course)`, `4 grid`, `16 jitter`, `adaptive 0.1`.
    pub fn name(&self) -> String {
        match *self {
            Sampling::Corner => "1 (course)".into(),
            Sampling::Grid(n) => format!("{} grid", n * n),
            Sampling::Jittered(n) => format!("{} jitter", n * n),
            Sampling::Adaptive { threshold, levels } => format!(
                "adaptive {threshold} (<= {})",
                ((1u32 << levels) + 1).pow(2)
            ),
        }
    }
}

/// The default threshold of `--samples adaptive`: about 25 of 255 levels.
pub const DEFAULT_ADAPTIVE_THRESHOLD: f64 = 0.1;

/// SplitMix64: a small, well-mixed hash for deterministic jitter.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A deterministic number in `[0, 1)` for (pixel, sample, axis).
fn jitter(pixel: u64, sample: u64, axis: u64) -> f64 {
    let h = splitmix64(splitmix64(splitmix64(pixel) ^ sample) ^ axis);
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// The colour of PNG pixel `(x, y)` under `sampling`, traced with `tracer` (whose counts grow by
/// every ray cast). `Corner` returns the unclamped course colour; the others average clamped samples.
pub fn sample_pixel<R: Recorder, C: WorkCounter>(
    tracer: &mut Tracer<'_, R, C>,
    s: &RenderSettings,
    sampling: &Sampling,
    x: u32,
    y: u32,
) -> DVec3 {
    let world = tracer.world;
    let (i, j) = crate::camera::course_coords(s.height, x, y);
    let (fw, fh) = (s.width as f64, s.height as f64);
    // Offsets (a, b) in [-0.5, 0.5]^2 around the course's sample point (i / W, j / H).
    let mut at = |a: f64, b: f64| -> DVec3 {
        let c = tracer.trace_primary(
            world
                .scene
                .camera
                .direction((i as f64 + a) / fw, (j as f64 + b) / fh),
        );
        c.clamp(DVec3::ZERO, DVec3::ONE)
    };
    match *sampling {
        Sampling::Corner => tracer.trace_primary(
            world
                .scene
                .camera
                .primary_direction(s.width, s.height, x, y),
        ),
        Sampling::Grid(n) | Sampling::Jittered(n) => {
            let n = n.max(1);
            let pixel = y as u64 * s.width as u64 + x as u64;
            let jittered = matches!(sampling, Sampling::Jittered(_));
            let mut sum = DVec3::ZERO;
            for k in 0..n * n {
                let (cx, cy) = ((k % n) as f64, (k / n) as f64);
                let (rx, ry) = if jittered {
                    (jitter(pixel, k as u64, 0), jitter(pixel, k as u64, 1))
                } else {
                    (0.5, 0.5)
                };
                sum += at((cx + rx) / n as f64 - 0.5, (cy + ry) / n as f64 - 0.5);
            }
            sum / (n * n) as f64
        }
        Sampling::Adaptive { threshold, levels } => {
            let levels = levels.min(6);
            let side = 1usize << levels;
            let mut cache: Vec<Option<DVec3>> = vec![None; (side + 1) * (side + 1)];
            let mut get = |u: usize, v: usize| -> DVec3 {
                let slot = &mut cache[v * (side + 1) + u];
                *slot.get_or_insert_with(|| {
                    at(u as f64 / side as f64 - 0.5, v as f64 / side as f64 - 0.5)
                })
            };
            adaptive_square(&mut get, 0, 0, side, threshold)
        }
    }
}

/// The average colour of the lattice square at `(u, v)` of `size` cells: its corners' mean, or
/// its quadrants' mean where the corners differ by more than `threshold`.
fn adaptive_square(
    get: &mut impl FnMut(usize, usize) -> DVec3,
    u: usize,
    v: usize,
    size: usize,
    threshold: f64,
) -> DVec3 {
    let c = [
        get(u, v),
        get(u + size, v),
        get(u, v + size),
        get(u + size, v + size),
    ];
    let lo = c[0].min(c[1]).min(c[2]).min(c[3]);
    let hi = c[0].max(c[1]).max(c[2]).max(c[3]);
    if size == 1 || (hi - lo).max_element() <= threshold {
        return (c[0] + c[1] + c[2] + c[3]) * 0.25;
    }
    let h = size / 2;
    (adaptive_square(get, u, v, h, threshold)
        + adaptive_square(get, u + h, v, h, threshold)
        + adaptive_square(get, u, v + h, h, threshold)
        + adaptive_square(get, u + h, v + h, h, threshold))
        * 0.25
}

/// The result of a render.
#[derive(Debug, Clone)]
pub struct Render {
    /// The image as written to the PNG.
    pub image: Rgb8Image,
    /// Linear (unclamped) colour of every pixel, top row first.
    pub linear: Vec<DVec3>,
    /// Rays cast, by kind.
    pub counts: RayCounts,
    /// Wall-clock time of the render.
    pub elapsed: Duration,
}

/// Renders the whole image. `progress` counts finished rows (a band of 8 rows at a time).
pub fn render(world: &World, s: &RenderSettings, progress: Option<&AtomicU64>) -> Render {
    render_cancellable(world, s, progress, None).expect("a render without a cancel flag finishes")
}

/// [`render`] that gives up, returning `None`, once `cancel` is set: the stepper abandons a
/// preview that a resize or a toggle has made stale. The flag is read before each ray, so even a
/// pixel whose tree grows exponentially with the depth (millions of rays) gives up at once.
pub fn render_cancellable(
    world: &World,
    s: &RenderSettings,
    progress: Option<&AtomicU64>,
    cancel: Option<&AtomicBool>,
) -> Option<Render> {
    render_rows(
        world,
        s,
        progress,
        cancel,
        None,
        false,
        &CornerPixel { world, s },
    )
    .map(|m| m.render)
}

/// The recorder of a render that may be abandoned: records nothing, and reports itself full once
/// its flag is raised, so that the tracer starts no further ray.
struct Abandon<'a>(&'a AtomicBool);

impl Recorder for Abandon<'_> {
    const ENABLED: bool = false;

    fn full(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Rows per parallel work item, and columns per tile within it: pixels are traced in 8x8 tiles,
/// so that neighbouring rays (which visit mostly the same BVH nodes and triangles) follow each
/// other in both directions, not only along a row. Measured on the 1M-triangle terrain against
/// row order: 3-4 % less render time (3-8 % on its shadow rays; 16x16 and 32x32 tiles did no
/// better). The order cannot change a pixel: each is traced on its own.
const TILE: usize = 8;

/// A clock of the calling thread's CPU time (any fixed origin): what [`render_measured`] reads at
/// the start and the end of each band. The library has no such clock of its own (it needs a
/// system call); `raystep cost` passes one on `CLOCK_THREAD_CPUTIME_ID`.
pub type ThreadClock = fn() -> Duration;

/// A render with what [`render_measured`] measured besides the image.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The render.
    pub render: Render,
    /// The intersection work, summed over the bands (zero unless counted).
    pub work: WorkCounts,
    /// The sum over bands of the band's thread CPU time by the clock (zero without one): the CPU
    /// time spent tracing, on whichever threads, without the idle time of the pool's threads.
    pub cpu: Duration,
}

/// [`render_sampled`] that, when `count`, counts the intersection work (otherwise it traces
/// exactly as the renderer does) and, with a `clock`, sums each band's CPU time.
pub fn render_measured(
    world: &World,
    s: &RenderSettings,
    sampling: &Sampling,
    count: bool,
    clock: Option<ThreadClock>,
) -> Measured {
    let m = if *sampling == Sampling::Corner {
        render_rows(
            world,
            s,
            None,
            None,
            clock,
            count,
            &CornerPixel { world, s },
        )
    } else {
        render_rows(
            world,
            s,
            None,
            None,
            clock,
            count,
            &SampledPixel { s, sampling },
        )
    };
    m.expect("a render without a cancel flag finishes")
}

/// How a pixel's colour is traced: a trait rather than a closure, because the bands trace with a
/// tracer of either recorder and counter and a closure cannot be generic.
trait Pixel: Sync {
    fn color<R: Recorder, C: WorkCounter>(
        &self,
        tracer: &mut Tracer<'_, R, C>,
        x: u32,
        y: u32,
    ) -> DVec3;
}

/// The course's one ray through the pixel's corner ([`render`]).
struct CornerPixel<'a> {
    world: &'a World,
    s: &'a RenderSettings,
}

impl Pixel for CornerPixel<'_> {
    #[inline(always)]
    fn color<R: Recorder, C: WorkCounter>(
        &self,
        tracer: &mut Tracer<'_, R, C>,
        x: u32,
        y: u32,
    ) -> DVec3 {
        let s = self.s;
        tracer.trace_primary(
            self.world
                .scene
                .camera
                .primary_direction(s.width, s.height, x, y),
        )
    }
}

/// [`sample_pixel`] ([`render_sampled`]).
struct SampledPixel<'a> {
    s: &'a RenderSettings,
    sampling: &'a Sampling,
}

impl Pixel for SampledPixel<'_> {
    #[inline(always)]
    fn color<R: Recorder, C: WorkCounter>(
        &self,
        tracer: &mut Tracer<'_, R, C>,
        x: u32,
        y: u32,
    ) -> DVec3 {
        sample_pixel(tracer, self.s, self.sampling, x, y)
    }
}

/// One band: its rows in [`TILE`]-wide tiles, in place.
#[inline(always)]
fn trace_band<R: Recorder, C: WorkCounter>(
    tracer: &mut Tracer<'_, R, C>,
    pixel: &impl Pixel,
    rows: &mut [DVec3],
    w: usize,
    y0: usize,
) {
    let n_rows = rows.len() / w.max(1);
    for x0 in (0..w).step_by(TILE) {
        for dy in 0..n_rows {
            for x in x0..(x0 + TILE).min(w) {
                rows[dy * w + x] = pixel.color(tracer, x as u32, (y0 + dy) as u32);
            }
        }
    }
}

/// The shared body of [`render`], [`render_sampled`] and [`render_measured`]: bands of [`TILE`]
/// rows in parallel, one tracer per band, tiles in order within it; then counts summed and bytes
/// converted. `count` selects the counting tracer; `clock`, when given, times each band; a set
/// `cancel` flag stops every band before its next ray.
fn render_rows(
    world: &World,
    s: &RenderSettings,
    progress: Option<&AtomicU64>,
    cancel: Option<&AtomicBool>,
    clock: Option<ThreadClock>,
    count: bool,
    pixel: &impl Pixel,
) -> Option<Measured> {
    let cancelled = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let start = Instant::now();
    let (w, h) = (s.width as usize, s.height as usize);
    let mut linear = vec![DVec3::ZERO; w * h];
    // Each band is written in place; the counts are integers, so their sum does not depend on
    // which thread traced which band.
    let (counts, work, cpu) = linear
        .par_chunks_mut((w * TILE).max(1))
        .enumerate()
        .map(|(band, rows)| {
            if cancelled() {
                return (RayCounts::default(), WorkCounts::default(), Duration::ZERO);
            }
            let t0 = clock.map(|c| c());
            let y0 = band * TILE;
            let (counts, work) = if count {
                let cells = WorkCells::default();
                let mut tracer = Tracer::with_counter(world, s.opts, NoRecord, &cells);
                trace_band(&mut tracer, pixel, rows, w, y0);
                (tracer.counts, cells.counts())
            } else if let Some(c) = cancel {
                let mut tracer = Tracer::new(world, s.opts, Abandon(c));
                trace_band(&mut tracer, pixel, rows, w, y0);
                (tracer.counts, WorkCounts::default())
            } else {
                let mut tracer = Tracer::new(world, s.opts, NoRecord);
                trace_band(&mut tracer, pixel, rows, w, y0);
                (tracer.counts, WorkCounts::default())
            };
            if let Some(p) = progress {
                p.fetch_add((rows.len() / w.max(1)) as u64, Ordering::Relaxed);
            }
            let cpu = match (clock, t0) {
                (Some(c), Some(t0)) => c().saturating_sub(t0),
                _ => Duration::ZERO,
            };
            (counts, work, cpu)
        })
        .reduce(
            || (RayCounts::default(), WorkCounts::default(), Duration::ZERO),
            |mut a, b| {
                a.0.add(&b.0);
                a.1.add(&b.1);
                (a.0, a.1, a.2 + b.2)
            },
        );
    if cancelled() {
        return None;
    }
    let mut image = Rgb8Image::new(s.width, s.height);
    for (i, c) in linear.iter().enumerate() {
        image.data[3 * i..3 * i + 3].copy_from_slice(&to_rgb8(*c));
    }
    Some(Measured {
        render: Render {
            image,
            linear,
            counts,
            elapsed: start.elapsed(),
        },
        work,
        cpu,
    })
}

/// Renders the whole image with `sampling` primary rays per pixel. `Sampling::Corner` is exactly
/// [`render`] (the course); the others antialias (see the module docs).
pub fn render_sampled(
    world: &World,
    s: &RenderSettings,
    sampling: &Sampling,
    progress: Option<&AtomicU64>,
) -> Render {
    if *sampling == Sampling::Corner {
        return render(world, s, progress);
    }
    render_rows(
        world,
        s,
        progress,
        None,
        None,
        false,
        &SampledPixel { s, sampling },
    )
    .expect("a render without a cancel flag finishes")
    .render
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::TraceOptions;
    use std::str::FromStr;

    #[test]
    fn sampling_specs() {
        assert_eq!(Sampling::from_str("1"), Ok(Sampling::Corner));
        assert_eq!(Sampling::from_str("4"), Ok(Sampling::Grid(2)));
        assert_eq!(Sampling::from_str("16"), Ok(Sampling::Grid(4)));
        assert_eq!(Sampling::from_str("jitter:16"), Ok(Sampling::Jittered(4)));
        assert_eq!(
            Sampling::from_str("adaptive"),
            Ok(Sampling::Adaptive {
                threshold: 0.1,
                levels: 2
            })
        );
        assert_eq!(
            Sampling::from_str("adaptive:0.25"),
            Ok(Sampling::Adaptive {
                threshold: 0.25,
                levels: 2
            })
        );
        for bad in ["0", "3", "x", "jitter:5", "adaptive:-1", "adaptive:nan"] {
            assert!(Sampling::from_str(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn jitter_is_deterministic_and_in_range() {
        let a: Vec<f64> = (0..1000).map(|k| jitter(7, k, 0)).collect();
        let b: Vec<f64> = (0..1000).map(|k| jitter(7, k, 0)).collect();
        assert_eq!(a, b);
        assert!(a.iter().all(|v| (0.0..1.0).contains(v)));
        // Roughly uniform: the mean of 1000 samples is near 1/2.
        let mean = a.iter().sum::<f64>() / 1000.0;
        assert!((mean - 0.5).abs() < 0.05, "{mean}");
    }

    #[test]
    fn a_cancelled_render_gives_up_and_an_uncancelled_one_is_the_render() {
        let world = World::new(crate::builtin::whitted().unwrap());
        let s = RenderSettings::for_width(&world, 40, TraceOptions::default());
        let set = AtomicBool::new(true);
        let rows = AtomicU64::new(0);
        assert!(render_cancellable(&world, &s, Some(&rows), Some(&set)).is_none());
        // No row was traced.
        assert_eq!(rows.load(Ordering::Relaxed), 0);
        let clear = AtomicBool::new(false);
        let r = render_cancellable(&world, &s, None, Some(&clear)).unwrap();
        assert_eq!(r.image, render(&world, &s, None).image);
    }

    #[test]
    fn an_abandoned_render_starts_no_further_ray_within_a_pixel() {
        // Checked per ray, not only per band: a pixel of an exponential tree would otherwise run
        // to its end (2^depth rays) before the next band looked at the flag.
        let world = World::new(crate::builtin::whitted().unwrap());
        let s = RenderSettings::for_width(&world, 40, TraceOptions::default());
        let dir = world
            .scene
            .camera
            .primary_direction(s.width, s.height, 20, 15);
        let flag = AtomicBool::new(false);
        let mut tracer = Tracer::new(&world, s.opts, Abandon(&flag));
        let c = tracer.trace_primary(dir);
        assert!(tracer.counts.total() > 0);
        assert_eq!(c, Tracer::new(&world, s.opts, NoRecord).trace_primary(dir));
        flag.store(true, Ordering::Relaxed);
        let mut tracer = Tracer::new(&world, s.opts, Abandon(&flag));
        tracer.trace_primary(dir);
        assert_eq!(tracer.counts.total(), 0);
    }
}
