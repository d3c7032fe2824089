//! What accuracy costs in time (`raystep cost SCENE`): sweeps of the accuracy knobs, each setting
//! rendered once with its work counted, timed by repeated runs, and compared with a reference
//! chosen for its knob.
//!
//! **Families and references.** Each family varies one knob and keeps everything else at one
//! setting, so a row's error is that knob's alone:
//!
//! | family      | varies                                   | compared with (the reference)             |
//! |-------------|------------------------------------------|-------------------------------------------|
//! | `depth`     | max depth 0 ..= 10                       | depth 16                                  |
//! | `threshold` | weight threshold .3 .. .001, at depth 16 | depth 16, no threshold                    |
//! | `sampling`  | 1 (course), grids, jitter, adaptive      | 64 jittered samples per pixel (8 x 8)     |
//! | `epsilon`   | zero, 1e-9, course (1e-5), 1e-3 .. 0.1   | `auto` (a normal offset of 1e-13 \|Q\|)   |
//! | `model`     | course, Schlick, exact, Beer, at depth 16 | exact Fresnel + Beer's law, depth 16     |
//!
//! The epsilon family is not compared with the course's own setting (its error would be zero by
//! construction) but with `auto`, which neither re-finds the surface a ray starts on (those hits
//! fall at 1e-21 .. 1e-12 \|Q\| in every scene we measured) nor skips a genuine hit (the nearest
//! fall at 1e-5 \|Q\| and beyond), and whose picture does not change when a scene is scaled
//! (`tests/stability_scale.rs`). The model family is compared with physics (exact Fresnel and
//! Beer's law, converged in depth), so the course model's own row shows how far it is from it.
//! See [`reference()`] for each choice's reasons.
//!
//! **Errors** are measured on the 8-bit images as written: RMSE in levels (0-255) over all
//! channels, PSNR `20 log10(255 / RMSE)` in dB (infinite when identical), and the share of pixels
//! whose bytes differ in any channel.
//!
//! **Times** are CPU time spent tracing, summed over the render's threads: each band of rows is
//! timed on its thread's CPU clock, so the idle time of the thread pool and the time other
//! processes of a shared machine hold the cores are not counted. Each distinct setting is first
//! rendered once with its work counted (which also warms the caches); after an untimed warm-up,
//! all settings are timed in interleaved rounds ([`time_interleaved`]) until each has run for the
//! budget's CPU time, at least its minimum number of times (see [`Budget`]). The table shows the
//! median run and the spread, half the interquartile range over the median.
//!
//! **Deterministic cost** beside the time, from the counted render ([`WorkCounts`]): rays by kind,
//! world queries (a shadow ray past a transparent surface is queried again), exact intersection
//! tests (objects past their bounding test, and triangles) and self-hits (hits closer than
//! [`crate::world::SELF_HIT_T`] times the origin's magnitude: a ray finding again the surface it
//! starts on). They explain rows that are slow for another reason than their ray count
//! ([`explain`]).

use std::time::Duration;

use serde_json::{Value, json};

use crate::imageio::Rgb8Image;
use crate::render::{RenderSettings, Sampling, ThreadClock, render_measured};
use crate::trace::{AUTO_OFFSET, EpsilonPolicy, Fresnel, RayCounts, TraceOptions};
use crate::world::{SELF_HIT_T, WorkCounts, World};

/// A group of settings that vary one knob, with one reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    Depth,
    Threshold,
    Sampling,
    Epsilon,
    Model,
}

impl Family {
    pub const ALL: [Family; 5] = [
        Family::Depth,
        Family::Threshold,
        Family::Sampling,
        Family::Epsilon,
        Family::Model,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Family::Depth => "depth",
            Family::Threshold => "threshold",
            Family::Sampling => "sampling",
            Family::Epsilon => "epsilon",
            Family::Model => "model",
        }
    }

    /// What the family's rows vary, in a few words.
    pub fn knob(self) -> &'static str {
        match self {
            Family::Depth => "maximum recursion depth",
            Family::Threshold => "adaptive termination threshold, at depth 16",
            Family::Sampling => "primary rays per pixel",
            Family::Epsilon => "epsilon policy of spawned rays",
            Family::Model => "reflectance and absorption model, at depth 16",
        }
    }
}

/// How long a sweep may take: the image width, the timing budget and how many settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effort {
    /// A few seconds: a small image, a short budget, the main settings only.
    Quick,
    /// About ten seconds on two cores.
    Default,
    /// Larger image, longer budget, every setting and a 256-sample sampling reference.
    Thorough,
}

impl Effort {
    pub fn name(self) -> &'static str {
        match self {
            Effort::Quick => "quick",
            Effort::Default => "default",
            Effort::Thorough => "thorough",
        }
    }

    /// The image width of the sweep's renders.
    pub fn width(self) -> u32 {
        match self {
            Effort::Quick => 64,
            Effort::Default => 100,
            Effort::Thorough => 160,
        }
    }

    /// How long each row is timed.
    pub fn budget(self) -> Budget {
        match self {
            Effort::Quick => Budget {
                min_cpu: Duration::from_millis(60),
                min_runs: 3,
                max_runs: 100,
                rounds: 30,
            },
            Effort::Default => Budget {
                min_cpu: Duration::from_millis(200),
                min_runs: 3,
                max_runs: 100,
                rounds: 100,
            },
            Effort::Thorough => Budget {
                min_cpu: Duration::from_millis(500),
                min_runs: 5,
                max_runs: 200,
                rounds: 200,
            },
        }
    }
}

/// When [`time_runs`] stops: once the runs add up to `min_cpu` and there are `min_runs` of them,
/// or once they add up to twice `min_cpu` (a row that long is read well enough from fewer runs,
/// and a sweep's slowest rows would otherwise take most of its time), or after `max_runs`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    pub min_cpu: Duration,
    pub min_runs: u32,
    pub max_runs: u32,
    /// The rows' runs are taken in this many interleaved rounds (see [`time_interleaved`]).
    pub rounds: u32,
}

impl Budget {
    /// Whether a row with these runs, adding up to `total`, has been timed enough.
    fn met(&self, runs: usize, total: Duration) -> bool {
        let n = runs as u32;
        n >= self.max_runs.max(1)
            || (total >= self.min_cpu && (n >= self.min_runs || total >= self.min_cpu * 2))
    }
}

/// One render configuration of a family.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    pub family: Family,
    /// The table's name of the setting (`3`, `16 jitter`, `1e-5 (course)`).
    pub label: String,
    /// The chart's label of the point (`3`, `16j`, `1e-5`).
    pub short: String,
    /// The series the point belongs to: the chart joins each series' points in knob order.
    pub series: &'static [&'static str],
    /// The course's own choice of this knob.
    pub course: bool,
    pub opts: TraceOptions,
    pub sampling: Sampling,
}

/// A family's settings in knob order, and its reference with the reason for it.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyPlan {
    pub family: Family,
    pub settings: Vec<Setting>,
    pub reference: Setting,
    /// What the reference is, in a few words (`depth 16`, `auto epsilon`).
    pub against: String,
    /// Why the reference is a fair one, in a sentence (the table and the JSON print it).
    pub why: String,
}

/// The depth of the `depth`, `threshold` and `model` references.
pub const REFERENCE_DEPTH: u32 = 16;

fn course() -> TraceOptions {
    TraceOptions::default()
}

fn deep() -> TraceOptions {
    TraceOptions {
        max_depth: REFERENCE_DEPTH,
        ..course()
    }
}

/// Strata per side of the sampling family's reference: 8 x 8 = 64 jittered samples per pixel, or
/// 16 x 16 = 256 in a thorough sweep.
pub fn reference_strata(effort: Effort) -> u32 {
    if effort == Effort::Thorough { 16 } else { 8 }
}

/// The reference of a family, what it is in a few words, and why it is the one.
pub fn reference(family: Family, effort: Effort) -> (Setting, String, String) {
    let s = |label: String, short: &str, opts, sampling| Setting {
        family,
        label,
        short: short.to_string(),
        series: &[],
        course: false,
        opts,
        sampling,
    };
    match family {
        Family::Depth | Family::Threshold => (
            s(
                if family == Family::Depth {
                    format!("{REFERENCE_DEPTH} (ref)")
                } else {
                    "0 (ref)".into()
                },
                "ref",
                deep(),
                Sampling::Corner,
            ),
            if family == Family::Depth {
                format!("depth {REFERENCE_DEPTH}")
            } else {
                format!("no threshold, depth {REFERENCE_DEPTH}")
            },
            "each bounce passes on kr or kt (below 1) of the light; of 40 scenes (ours and the \
             course's), 38 give the same bytes at depth 16 and 32, two differ by an RMSE below \
             0.08 level"
                .to_string(),
        ),
        Family::Sampling => {
            let n = reference_strata(effort);
            (
                s(
                    format!("{} jitter (ref)", n * n),
                    "ref",
                    course(),
                    Sampling::Jittered(n),
                ),
                format!("{} jittered samples", n * n),
                format!(
                    "{n} x {n} strata, one sample each: the average over the pixel's square, to \
                     within its own sampling noise"
                ),
            )
        }
        Family::Epsilon => (
            s(
                "auto (ref)".into(),
                "ref",
                TraceOptions {
                    epsilon: EpsilonPolicy::Auto,
                    ..course()
                },
                Sampling::Corner,
            ),
            "auto epsilon".to_string(),
            format!(
                "origin moved {AUTO_OFFSET:e} |Q| along the normal, t > 0: no self-hits (they \
                 fall below 1e-12 |Q|) and no genuine hit skipped (from 1e-5 |Q| up); not the \
                 course's own setting, whose error would be 0 by construction"
            ),
        ),
        Family::Model => (
            s(
                "exact+beer (ref)".into(),
                "ref",
                TraceOptions {
                    fresnel: Fresnel::Exact,
                    beer: true,
                    ..deep()
                },
                Sampling::Corner,
            ),
            format!("exact Fresnel + Beer, depth {REFERENCE_DEPTH}"),
            "physics: exact Fresnel reflectance and Beer's law absorption (kt per unit length), \
             converged in depth; the course row shows the course model's own error"
                .to_string(),
        ),
    }
}

/// The plan of one family at an effort: its settings in knob order and its reference.
pub fn plan(family: Family, effort: Effort) -> FamilyPlan {
    let quick = effort == Effort::Quick;
    let thorough = effort == Effort::Thorough;
    let s = |label: String, short: String, series, course, opts, sampling| Setting {
        family,
        label,
        short,
        series,
        course,
        opts,
        sampling,
    };
    let settings = match family {
        Family::Depth => (0..=if quick { 6 } else { 10 })
            .map(|d| {
                s(
                    if d == 3 {
                        "3 (course)".into()
                    } else {
                        d.to_string()
                    },
                    d.to_string(),
                    &["depth"],
                    d == 3,
                    TraceOptions {
                        max_depth: d,
                        ..course()
                    },
                    Sampling::Corner,
                )
            })
            .collect(),
        Family::Threshold => {
            let ts: &[f64] = if quick {
                &[0.1, 0.01]
            } else {
                &[0.3, 0.1, 0.05, 0.01, 0.001]
            };
            ts.iter()
                .map(|&t| {
                    s(
                        t.to_string(),
                        t.to_string(),
                        &["threshold"],
                        false,
                        TraceOptions {
                            threshold: t,
                            ..deep()
                        },
                        Sampling::Corner,
                    )
                })
                .collect()
        }
        Family::Sampling => {
            // The course's one sample starts every series: each refines it.
            const ALL: &[&str] = &["grid", "jitter", "adaptive"];
            let mut v: Vec<(Sampling, &str, &'static [&'static str])> = vec![
                (Sampling::Corner, "1", ALL),
                (Sampling::Grid(2), "4g", &["grid"]),
            ];
            if thorough {
                v.push((Sampling::Grid(4), "16g", &["grid"]));
            }
            v.push((Sampling::Jittered(2), "4j", &["jitter"]));
            if !quick {
                v.push((Sampling::Jittered(4), "16j", &["jitter"]));
                v.push((
                    Sampling::Adaptive {
                        threshold: 0.1,
                        levels: 2,
                    },
                    "a.1",
                    &["adaptive"],
                ));
            }
            if thorough {
                v.push((
                    Sampling::Adaptive {
                        threshold: 0.02,
                        levels: 2,
                    },
                    "a.02",
                    &["adaptive"],
                ));
            }
            v.into_iter()
                .map(|(m, short, series)| {
                    let label = match m {
                        Sampling::Corner => "1 (course)".to_string(),
                        Sampling::Adaptive { threshold, .. } => format!("adaptive {threshold}"),
                        m => m.name(),
                    };
                    s(
                        label,
                        short.into(),
                        series,
                        m == Sampling::Corner,
                        course(),
                        m,
                    )
                })
                .collect()
        }
        Family::Epsilon => {
            let mut es = vec![EpsilonPolicy::Zero];
            if !quick {
                es.push(EpsilonPolicy::Fixed(1e-9));
            }
            es.push(EpsilonPolicy::Course);
            if !quick {
                es.push(EpsilonPolicy::Fixed(1e-3));
            }
            es.push(EpsilonPolicy::Fixed(1e-2));
            if !quick {
                es.push(EpsilonPolicy::Fixed(0.1));
            }
            es.into_iter()
                .map(|e| {
                    let (label, short) = match e {
                        EpsilonPolicy::Zero => ("zero".to_string(), "0".to_string()),
                        EpsilonPolicy::Course => ("1e-5 (course)".into(), "1e-5".into()),
                        EpsilonPolicy::Fixed(v) => (format!("{v:e}"), format!("{v:e}")),
                        EpsilonPolicy::Auto => ("auto".into(), "auto".into()),
                    };
                    s(
                        label,
                        short,
                        &["epsilon"],
                        e == EpsilonPolicy::Course,
                        TraceOptions {
                            epsilon: e,
                            ..course()
                        },
                        Sampling::Corner,
                    )
                })
                .collect()
        }
        Family::Model => {
            const CROSSING: &[&str] = &["kt per crossing"];
            const BEER: &[&str] = &["Beer's law"];
            let mut v = vec![
                ("course", "course", CROSSING, Fresnel::Off, false),
                ("schlick", "schlick", CROSSING, Fresnel::Schlick, false),
                ("exact", "exact", CROSSING, Fresnel::Exact, false),
                ("beer", "beer", BEER, Fresnel::Off, true),
            ];
            if !quick {
                v.push(("schlick+beer", "s+beer", BEER, Fresnel::Schlick, true));
            }
            v.into_iter()
                .map(|(label, short, series, fresnel, beer)| {
                    s(
                        label.into(),
                        short.into(),
                        series,
                        fresnel == Fresnel::Off && !beer,
                        TraceOptions {
                            fresnel,
                            beer,
                            ..deep()
                        },
                        Sampling::Corner,
                    )
                })
                .collect()
        }
    };
    let (reference, against, why) = reference(family, effort);
    FamilyPlan {
        family,
        settings,
        reference,
        against,
        why,
    }
}

/// Image error of one render against a reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageError {
    /// Root-mean-square difference in 8-bit levels over all channels.
    pub rmse: f64,
    /// `20 log10(255 / rmse)`, infinite for identical images.
    pub psnr: f64,
    /// Percentage of pixels with any channel different.
    pub changed_pct: f64,
}

/// Compares two images of the same size.
///
/// # Panics
/// When the sizes differ.
pub fn image_error(a: &Rgb8Image, b: &Rgb8Image) -> ImageError {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "images of different sizes"
    );
    let mut sq = 0.0;
    let mut changed = 0usize;
    for (pa, pb) in a.data.chunks_exact(3).zip(b.data.chunks_exact(3)) {
        let mut differs = false;
        for c in 0..3 {
            let d = pa[c] as f64 - pb[c] as f64;
            sq += d * d;
            differs |= pa[c] != pb[c];
        }
        changed += differs as usize;
    }
    let pixels = (a.width as usize * a.height as usize).max(1);
    let rmse = (sq / (3 * pixels) as f64).sqrt();
    let psnr = if rmse == 0.0 {
        f64::INFINITY
    } else {
        20.0 * (255.0 / rmse).log10()
    };
    ImageError {
        rmse,
        psnr,
        changed_pct: 100.0 * changed as f64 / pixels as f64,
    }
}

/// The CPU times of a row's timed runs, in run order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Timing {
    pub runs: Vec<Duration>,
}

impl Timing {
    fn sorted(&self) -> Vec<Duration> {
        let mut v = self.runs.clone();
        v.sort();
        v
    }

    /// The median run (the mean of the middle two for an even count); zero without runs.
    pub fn median(&self) -> Duration {
        let v = self.sorted();
        match v.len() {
            0 => Duration::ZERO,
            n if n % 2 == 1 => v[n / 2],
            n => (v[n / 2 - 1] + v[n / 2]) / 2,
        }
    }

    pub fn min(&self) -> Duration {
        self.runs.iter().copied().min().unwrap_or_default()
    }

    pub fn max(&self) -> Duration {
        self.runs.iter().copied().max().unwrap_or_default()
    }

    /// The `q` quantile (0..=1) of the runs, interpolated between the nearest two.
    pub fn quantile(&self, q: f64) -> Duration {
        let v = self.sorted();
        if v.is_empty() {
            return Duration::ZERO;
        }
        let at = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
        let (i, frac) = (at.floor() as usize, at.fract());
        let lo = v[i].as_secs_f64();
        let hi = v[(i + 1).min(v.len() - 1)].as_secs_f64();
        Duration::from_secs_f64(lo + frac * (hi - lo))
    }

    /// Half the interquartile range over the median, in percent: how far a typical run is from
    /// the median (0 for a single run; see [`Timing::runs`] for how many there were). Unlike the
    /// range, it does not grow with the number of runs.
    pub fn spread_pct(&self) -> f64 {
        let m = self.median().as_secs_f64();
        if m == 0.0 {
            return 0.0;
        }
        50.0 * (self.quantile(0.75) - self.quantile(0.25)).as_secs_f64() / m
    }

    pub fn median_ms(&self) -> f64 {
        self.median().as_secs_f64() * 1e3
    }

    /// The fastest run in ms: what the table's bars, the order of its Pareto front and the chart
    /// use. On a shared machine, other work only ever slows a run down, and for seconds at a
    /// time: on this project's 2-core machine whole stretches of a sweep ran 30-45 % slower
    /// (load average 1-3, no steal time), which moved rows' medians apart by up to 46 % in 3 of
    /// 12 sweeps, while the fastest runs of rows doing the same work stayed within 12 % in all
    /// of them (`cargo bench --bench cost`, docs/cost.md).
    pub fn fastest_ms(&self) -> f64 {
        self.min().as_secs_f64() * 1e3
    }
}

/// Calls `run` (one timed render, returning its CPU time) until the budget is met (see
/// [`Budget`]). The measuring protocol on its own, so that it can be tested without a clock.
pub fn time_runs(budget: &Budget, mut run: impl FnMut() -> Duration) -> Timing {
    let one = Budget {
        rounds: 1,
        ..*budget
    };
    time_interleaved(&one, 1, |_| run(), |_| {}).remove(0)
}

/// Times `rows` rows (`run(i)` renders row `i` once and returns its CPU time) until each meets
/// the budget, in `budget.rounds` interleaved rounds: in round `k` of `R` each unfinished row runs
/// until its runs add up to `k / R` of the budget (not at all if they already do: a row of long
/// runs runs in some rounds only, spread over the sweep), and in the last round until it meets
/// the budget. So every row is sampled across the whole sweep, and a change of load on a
/// shared machine (another process starting to compile) shifts all rows alike instead of making
/// the rows timed during it look slow. `round(k)` is called before each round.
pub fn time_interleaved(
    budget: &Budget,
    rows: usize,
    mut run: impl FnMut(usize) -> Duration,
    mut round: impl FnMut(u32),
) -> Vec<Timing> {
    let mut t = vec![Timing::default(); rows];
    let mut total = vec![Duration::ZERO; rows];
    let rounds = budget.rounds.max(1);
    for k in 1..=rounds {
        round(k);
        let share = budget.min_cpu * k / rounds;
        for i in 0..rows {
            // A row ahead of its share (one long run) waits for a later round.
            while !budget.met(t[i].runs.len(), total[i]) && (k == rounds || total[i] < share) {
                let d = run(i);
                t[i].runs.push(d);
                total[i] += d;
            }
        }
    }
    t
}

/// The deterministic cost of one render: what it traced and what its queries did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Work {
    pub pixels: u64,
    pub rays: RayCounts,
    pub work: WorkCounts,
}

impl Work {
    fn per(&self, n: u64, d: u64) -> f64 {
        if d == 0 { 0.0 } else { n as f64 / d as f64 }
    }
    pub fn rays_per_pixel(&self) -> f64 {
        self.per(self.rays.total(), self.pixels)
    }
    pub fn tests_per_pixel(&self) -> f64 {
        self.per(self.work.tests, self.pixels)
    }
    pub fn self_hits_per_pixel(&self) -> f64 {
        self.per(self.work.self_hits, self.pixels)
    }
    pub fn queries_per_ray(&self) -> f64 {
        self.per(self.work.queries, self.rays.total())
    }
    pub fn tests_per_ray(&self) -> f64 {
        self.per(self.work.tests, self.rays.total())
    }
}

/// One measured setting.
#[derive(Debug, Clone, PartialEq)]
pub struct CostRow {
    pub setting: Setting,
    /// True for the family's reference (its error is zero by definition).
    pub is_reference: bool,
    pub work: Work,
    pub timing: Timing,
    /// Against the family's reference.
    pub error: ImageError,
    /// On the family's Pareto front: no other row is both cheaper and at least as accurate.
    pub pareto: bool,
}

/// One family's rows: its settings in knob order, then its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyReport {
    pub family: Family,
    /// [`FamilyPlan::against`] and [`FamilyPlan::why`].
    pub against: String,
    pub why: String,
    pub rows: Vec<CostRow>,
}

/// The whole sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct CostReport {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub effort: Effort,
    pub budget: Budget,
    /// Which clock timed the runs (`CPU`, or `wall-clock` where there is none).
    pub clock: String,
    /// The threads the timed runs rendered on (1; the counted renders use them all).
    pub threads: usize,
    pub families: Vec<FamilyReport>,
}

/// Rows whose times differ by less than this factor are equally cheap for [`pareto`]: closer
/// than that is within the noise of a loaded machine.
pub const PARETO_TIME_TOLERANCE: f64 = 1.10;

/// Which of the `(time, error)` points are on the Pareto front: not dominated by a point that
/// is at least as accurate and cheaper (by more than [`PARETO_TIME_TOLERANCE`]), or more accurate
/// and not dearer (within it).
pub fn pareto(points: &[(f64, f64)]) -> Vec<bool> {
    let dominates = |a: (f64, f64), b: (f64, f64)| {
        let not_dearer = a.0 <= b.0 * PARETO_TIME_TOLERANCE;
        let cheaper = a.0 * PARETO_TIME_TOLERANCE < b.0;
        (a.1 <= b.1 && cheaper) || (a.1 < b.1 && not_dearer)
    };
    points
        .iter()
        .map(|&p| !points.iter().any(|&q| dominates(q, p)))
        .collect()
}

/// What a sweep reports as it goes: steps done of all (one per distinct setting counted, then
/// one per setting and timing round), and what it does next.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    pub done: usize,
    pub total: usize,
    /// `counting`, `timing k/R`, or `done`.
    pub phase: &'a str,
    pub family: &'a str,
    pub label: &'a str,
}

/// One distinct setting's measurements (families share settings: the depth reference is the
/// threshold reference and the model family's course row).
struct Measurement {
    opts: TraceOptions,
    sampling: Sampling,
    image: Rgb8Image,
    work: Work,
    timing: Timing,
}

/// Runs the plans at `width`: each distinct setting rendered once with its work counted, then
/// all of them timed with `clock` in interleaved rounds ([`time_interleaved`], after a warm-up).
/// `progress` is called before each step and once at the end.
pub fn sweep(
    world: &World,
    width: u32,
    effort: Effort,
    plans: &[FamilyPlan],
    budget: &Budget,
    clock: (ThreadClock, &str),
    mut progress: impl FnMut(Progress<'_>) + Send,
) -> CostReport {
    let height = world.scene.camera.height_for_width(width);
    let pixels = u64::from(width) * u64::from(height);
    // Every distinct (options, sampling) once, in plan order.
    let mut todo: Vec<&Setting> = Vec::new();
    for p in plans {
        for st in p.settings.iter().chain(std::iter::once(&p.reference)) {
            if !todo
                .iter()
                .any(|t| t.opts == st.opts && t.sampling == st.sampling)
            {
                todo.push(st);
            }
        }
    }
    let settings: Vec<RenderSettings> = todo
        .iter()
        .map(|st| RenderSettings::for_width(world, width, st.opts))
        .collect();
    let n = todo.len();
    let rounds = budget.rounds.max(1) as usize;
    let total = n * (1 + rounds);
    // The counted renders: images and deterministic work.
    let mut done: Vec<Measurement> = Vec::with_capacity(n);
    for (i, (st, s)) in todo.iter().zip(&settings).enumerate() {
        progress(Progress {
            done: i,
            total,
            phase: "counting",
            family: st.family.name(),
            label: &st.label,
        });
        let counted = render_measured(world, s, &st.sampling, true, None);
        done.push(Measurement {
            opts: st.opts,
            sampling: st.sampling,
            image: counted.render.image,
            work: Work {
                pixels,
                rays: counted.render.counts,
                work: counted.work,
            },
            timing: Timing::default(),
        });
    }
    // Timed on one thread of its own: two threads of a render slow each other down (on this
    // project's 2-core machine one band took 45 % more CPU time with both threads tracing than
    // alone, and that share moved with the machine's load), and a lone thread that never parks
    // between runs does not wait for a core to wake up.
    let mut timing = || {
        // Warm-up: the first setting, untimed, for half a budget.
        if let (Some(first), Some(s)) = (todo.first(), settings.first()) {
            let warm = Budget {
                min_cpu: budget.min_cpu / 2,
                min_runs: 1,
                max_runs: 20,
                rounds: 1,
            };
            time_runs(&warm, || {
                render_measured(world, s, &first.sampling, false, Some(clock.0)).cpu
            });
        }
        let round = std::cell::Cell::new(1u32);
        time_interleaved(
            budget,
            n,
            |i| {
                let k = round.get();
                progress(Progress {
                    done: n * k as usize + i,
                    total,
                    phase: &format!("timing {k}/{rounds}"),
                    family: todo[i].family.name(),
                    label: &todo[i].label,
                });
                render_measured(world, &settings[i], &todo[i].sampling, false, Some(clock.0)).cpu
            },
            |k| round.set(k),
        )
    };
    let (timings, threads) = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
        Ok(pool) => (pool.install(timing), 1),
        Err(_) => (timing(), rayon::current_num_threads()),
    };
    for (m, t) in done.iter_mut().zip(timings) {
        m.timing = t;
    }
    progress(Progress {
        done: total,
        total,
        phase: "done",
        family: "",
        label: "",
    });
    let find = |st: &Setting| {
        done.iter()
            .find(|m| m.opts == st.opts && m.sampling == st.sampling)
            .expect("every setting was measured")
    };
    let families = plans
        .iter()
        .map(|p| {
            let r = find(&p.reference);
            let mut rows: Vec<CostRow> = p
                .settings
                .iter()
                .map(|st| (st, false))
                .chain(std::iter::once((&p.reference, true)))
                .map(|(st, is_reference)| {
                    let m = find(st);
                    CostRow {
                        setting: st.clone(),
                        is_reference,
                        work: m.work,
                        timing: m.timing.clone(),
                        error: image_error(&m.image, &r.image),
                        pareto: false,
                    }
                })
                .collect();
            let points: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (r.timing.fastest_ms(), r.error.rmse))
                .collect();
            for (row, on) in rows.iter_mut().zip(pareto(&points)) {
                row.pareto = on;
            }
            FamilyReport {
                family: p.family,
                against: p.against.clone(),
                why: p.why.clone(),
                rows,
            }
        })
        .collect();
    CostReport {
        scene: world.scene.name.clone(),
        width,
        height,
        effort,
        budget: *budget,
        clock: clock.1.to_string(),
        threads,
        families,
    }
}

/// Why a row costs more than its rays say, from its deterministic counts against its family's
/// reference: self-hits, more queries per ray (shadow rays re-cast past each surface they
/// cross), more intersection tests per ray. `None` when nothing stands out.
pub fn explain(row: &CostRow, reference: &CostRow) -> Option<String> {
    let (w, r) = (&row.work, &reference.work);
    let mut why = Vec::new();
    if w.work.self_hits > 0 {
        why.push(format!(
            "{:.1} self-hits per pixel (rays finding again the surface they start on)",
            w.self_hits_per_pixel()
        ));
    }
    let notable = |a: f64, b: f64| b > 0.0 && a >= 1.5 * b;
    if notable(w.queries_per_ray(), r.queries_per_ray()) {
        why.push(format!(
            "{:.1} queries per ray, reference {:.1} (a shadow ray is cast again past each \
             surface it crosses, up to 1000 times)",
            w.queries_per_ray(),
            r.queries_per_ray()
        ));
    } else if notable(w.tests_per_ray(), r.tests_per_ray()) {
        why.push(format!(
            "{:.1} intersection tests per ray, reference {:.1}",
            w.tests_per_ray(),
            r.tests_per_ray()
        ));
    }
    (!why.is_empty()).then(|| why.join("; "))
}

/// `n` with about three significant digits in at most `w` characters (`0`, `12.3`, `1234`, `12k`).
fn compact(n: f64) -> String {
    if n == 0.0 {
        "0".into()
    } else if n < 0.01 {
        "<.01".into()
    } else if n < 10.0 {
        format!("{n:.2}")
    } else if n < 100.0 {
        format!("{n:.1}")
    } else if n < 10_000.0 {
        format!("{n:.0}")
    } else {
        format!("{:.0}k", n / 1e3)
    }
}

/// A horizontal bar of `frac` (0..=1) of `width` cells in eighths of a cell; at least a sliver
/// for any positive fraction.
pub fn bar(frac: f64, width: usize) -> String {
    const EIGHTHS: [char; 8] = [' ', '▏', '▎', '▍', '▌', '▋', '▊', '▉'];
    let eighths = ((frac.clamp(0.0, 1.0) * (width * 8) as f64).round() as usize).max(1);
    let mut s = "█".repeat(eighths / 8);
    if eighths % 8 > 0 {
        s.push(EIGHTHS[eighths % 8]);
    }
    s
}

/// Wraps `text` at spaces into lines of at most `width` characters, each starting with `indent`.
fn wrap(text: &str, indent: &str, width: usize) -> String {
    let mut out = String::new();
    let mut line = String::from(indent);
    for word in text.split(' ') {
        if line.len() > indent.len() && line.chars().count() + 1 + word.chars().count() > width {
            out.push_str(line.trim_end());
            out.push('\n');
            line = String::from(indent);
        }
        if line.len() > indent.len() {
            line.push(' ');
        }
        line.push_str(word);
    }
    out.push_str(line.trim_end());
    out.push('\n');
    out
}

/// The width of the bar column of [`format_table`].
const BAR: usize = 11;

/// The table for a terminal, 80 columns wide: per family, its reference and why, then its rows
/// sorted by their tests with a bar of their fastest time (scaled to the family's slowest row),
/// Pareto rows starred, and under any row slow for another reason than its rays, the reason
/// ([`explain`]).
pub fn format_table(rep: &CostReport) -> String {
    let mut s = wrap(
        &format!(
            "cost of accuracy: {}, {}x{}, {} sweep",
            rep.scene,
            rep.width,
            rep.height,
            rep.effort.name(),
        ),
        "",
        80,
    );
    s.push_str(&wrap(
        &format!(
            "fastest, median: {} ms of one render on {} thread{}, of runs interleaved with the \
             other rows' until they add up to {} ms (at least {}); ±: half their interquartile \
             range; bars and * (no other row cheaper and at least as accurate) by the fastest. \
             rays, tests (exact intersection tests) and self-hits per pixel; rows sorted by \
             tests; rmse in 8-bit levels against the family's reference.",
            rep.clock,
            if rep.threads == 1 {
                "one".to_string()
            } else {
                rep.threads.to_string()
            },
            if rep.threads == 1 { "" } else { "s" },
            rep.budget.min_cpu.as_millis(),
            rep.budget.min_runs
        ),
        "",
        80,
    ));
    for f in &rep.families {
        s.push('\n');
        s.push_str(&format!("{} ({})\n", f.family.name(), f.family.knob()));
        s.push_str(&wrap(&format!("vs {}: {}", f.against, f.why), "  ", 80));
        s.push_str(&format!(
            "  {:<17}{:>7}{:>8}{:>6}{:>8}{:>8}{:>4}{:>7}  {}\n",
            "setting", "rays", "tests", "self", "fastest", "median", "±%", "rmse", "time"
        ));
        // Sorted by the deterministic cost, so that the order does not change from run to run
        // (a stable sort: equal work stays in knob order); the bars show whether time follows.
        let mut order: Vec<&CostRow> = f.rows.iter().collect();
        order.sort_by_key(|r| r.work.work.tests);
        let slowest = f
            .rows
            .iter()
            .map(|r| r.timing.fastest_ms())
            .fold(0.0, f64::max);
        let reference = f.rows.iter().find(|r| r.is_reference);
        for r in order {
            let t = r.timing.fastest_ms();
            let ms = |v: f64| {
                if v < 10.0 {
                    format!("{v:.2}")
                } else {
                    format!("{v:.1}")
                }
            };
            let spread = if r.timing.runs.len() < 2 {
                "-".to_string()
            } else {
                format!("{:.0}", r.timing.spread_pct())
            };
            let rmse = if r.is_reference {
                "ref".to_string()
            } else if r.error.rmse == 0.0 {
                "0".to_string()
            } else {
                compact(r.error.rmse)
            };
            s.push_str(&format!(
                "{} {:<17.17}{:>7}{:>8}{:>6}{:>8}{:>8}{:>4}{:>7}  {}\n",
                if r.pareto { '*' } else { ' ' },
                r.setting.label,
                compact(r.work.rays_per_pixel()),
                compact(r.work.tests_per_pixel()),
                compact(r.work.self_hits_per_pixel()),
                ms(t),
                ms(r.timing.median_ms()),
                spread,
                rmse,
                bar(if slowest > 0.0 { t / slowest } else { 0.0 }, BAR)
            ));
            if let (Some(why), false) = (reference.and_then(|rf| explain(r, rf)), r.is_reference) {
                s.push_str(&wrap(&format!("why: {why}"), "      ", 80));
            }
        }
    }
    s
}

/// The report as JSON (fields documented in docs/cost.md).
pub fn to_json(rep: &CostReport) -> Value {
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let families: Vec<Value> = rep
        .families
        .iter()
        .map(|f| {
            let reference = f.rows.iter().find(|r| r.is_reference);
            let rows: Vec<Value> = f
                .rows
                .iter()
                .map(|r| {
                    let (c, w) = (&r.work.rays, &r.work.work);
                    json!({
                        "setting": r.setting.label,
                        "short": r.setting.short,
                        "series": r.setting.series,
                        "reference": r.is_reference,
                        "course": r.setting.course,
                        "pareto": r.pareto,
                        "options": {
                            "depth": r.setting.opts.max_depth,
                            "threshold": r.setting.opts.threshold,
                            "epsilon": r.setting.opts.epsilon.name(),
                            "fresnel": r.setting.opts.fresnel.name(),
                            "beer": r.setting.opts.beer,
                            "sampling": r.setting.sampling.name(),
                        },
                        "rays": {
                            "primary": c.primary,
                            "shadow": c.shadow,
                            "reflected": c.reflected,
                            "refracted": c.refracted,
                            "total": c.total(),
                        },
                        "work": {
                            "queries": w.queries,
                            "bounds": w.bounds,
                            "tests": w.tests,
                            "self_hits": w.self_hits,
                        },
                        "per_pixel": {
                            "rays": r.work.rays_per_pixel(),
                            "tests": r.work.tests_per_pixel(),
                            "self_hits": r.work.self_hits_per_pixel(),
                        },
                        "time_ms": {
                            "median": ms(r.timing.median()),
                            "min": ms(r.timing.min()),
                            "max": ms(r.timing.max()),
                            "p25": ms(r.timing.quantile(0.25)),
                            "p75": ms(r.timing.quantile(0.75)),
                            "spread_pct": r.timing.spread_pct(),
                            "runs": r.timing.runs.iter().map(|d| ms(*d)).collect::<Vec<_>>(),
                        },
                        "error": {
                            "rmse": r.error.rmse,
                            "psnr": if r.error.psnr.is_finite() { json!(r.error.psnr) } else { Value::Null },
                            "changed_pct": r.error.changed_pct,
                        },
                        "why": reference.filter(|_| !r.is_reference).and_then(|rf| explain(r, rf)),
                    })
                })
                .collect();
            json!({
                "family": f.family.name(),
                "varies": f.family.knob(),
                "reference": f.against,
                "reference_why": f.why,
                "rows": rows,
            })
        })
        .collect();
    json!({
        "scene": rep.scene,
        "width": rep.width,
        "height": rep.height,
        "effort": rep.effort.name(),
        "clock": rep.clock,
        "threads": rep.threads,
        "budget": {
            "min_cpu_ms": ms(rep.budget.min_cpu),
            "min_runs": rep.budget.min_runs,
            "max_runs": rep.budget.max_runs,
            "rounds": rep.budget.rounds,
        },
        "self_hit_t": SELF_HIT_T,
        "families": families,
    })
}

#[cfg(test)]
mod tests;
