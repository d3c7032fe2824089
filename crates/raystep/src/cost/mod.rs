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

mod measure;
mod plan;
mod report;

pub use measure::*;
pub use plan::*;
pub use report::*;

/// One measured setting.
#[derive(Debug, Clone, PartialEq)]
pub struct CostRow {
    /// The setting measured.
    pub setting: Setting,
    /// True for the family's reference (its error is zero by definition).
    pub is_reference: bool,
    /// What its render counted.
    pub work: Work,
    /// Its timed runs.
    pub timing: Timing,
    /// Against the family's reference.
    pub error: ImageError,
    /// On the family's Pareto front: no other row is both cheaper and at least as accurate.
    pub pareto: bool,
}

/// One family's rows: its settings in knob order, then its reference.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyReport {
    /// Which family.
    pub family: Family,
    /// [`FamilyPlan::against`] and [`FamilyPlan::why`].
    pub against: String,
    /// Why the reference is a fair one.
    pub why: String,
    /// The rows, in knob order.
    pub rows: Vec<CostRow>,
}

/// The whole sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct CostReport {
    /// The scene's name.
    pub scene: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The effort asked for.
    pub effort: Effort,
    /// The timing budget it sets.
    pub budget: Budget,
    /// Which clock timed the runs (`CPU`, or `wall-clock` where there is none).
    pub clock: String,
    /// The threads the timed runs rendered on (1; the counted renders use them all).
    pub threads: usize,
    /// The families measured, in sweep order.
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
    /// Settings measured so far.
    pub done: usize,
    /// Settings in the whole sweep.
    pub total: usize,
    /// `counting`, `timing k/R`, or `done`.
    pub phase: &'a str,
    /// The family being measured.
    pub family: &'a str,
    /// The setting being measured.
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

#[cfg(test)]
mod tests;
