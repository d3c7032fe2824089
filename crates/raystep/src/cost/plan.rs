//! The sweep's plan: the families of settings, each with its reference, and the effort.

use super::*;

/// A group of settings that vary one knob, with one reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// Maximum recursion depth.
    Depth,
    /// Adaptive termination by weight.
    Threshold,
    /// Primary rays per pixel.
    Sampling,
    /// How spawned rays avoid their own surface.
    Epsilon,
    /// The shading model: Fresnel and Beer's law.
    Model,
}

impl Family {
    /// Every family, in the order a full sweep runs them.
    pub const ALL: [Family; 5] = [
        Family::Depth,
        Family::Threshold,
        Family::Sampling,
        Family::Epsilon,
        Family::Model,
    ];

    /// The family's name on the command line and in the report.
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
    /// The effort's name on the command line and in the report.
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
    /// CPU time a row's runs must add up to.
    pub min_cpu: Duration,
    /// Runs a row takes at least (unless its runs add up to twice `min_cpu`).
    pub min_runs: u32,
    /// Runs a row takes at most.
    pub max_runs: u32,
    /// The rows' runs are taken in this many interleaved rounds (see [`time_interleaved`]).
    pub rounds: u32,
}

impl Budget {
    /// Whether a row with these runs, adding up to `total`, has been timed enough.
    pub(super) fn met(&self, runs: usize, total: Duration) -> bool {
        let n = runs as u32;
        n >= self.max_runs.max(1)
            || (total >= self.min_cpu && (n >= self.min_runs || total >= self.min_cpu * 2))
    }
}

/// One render configuration of a family.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The family it belongs to.
    pub family: Family,
    /// The table's name of the setting (`3`, `16 jitter`, `1e-5 (course)`).
    pub label: String,
    /// The chart's label of the point (`3`, `16j`, `1e-5`).
    pub short: String,
    /// The series the point belongs to: the chart joins each series' points in knob order.
    pub series: &'static [&'static str],
    /// The course's own choice of this knob.
    pub course: bool,
    /// The trace options it renders with.
    pub opts: TraceOptions,
    /// The primary rays per pixel it renders with.
    pub sampling: Sampling,
}

/// A family's settings in knob order, and its reference with the reason for it.
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyPlan {
    /// Which family.
    pub family: Family,
    /// The settings, in knob order.
    pub settings: Vec<Setting>,
    /// What the settings are compared with.
    pub reference: Setting,
    /// What the reference is, in a few words (`depth 16`, `auto epsilon`).
    pub against: String,
    /// Why the reference is a fair one, in a sentence (the table and the JSON print it).
    pub why: String,
}

/// The depth of the `depth`, `threshold` and `model` references.
pub const REFERENCE_DEPTH: u32 = 16;

pub(super) fn course() -> TraceOptions {
    TraceOptions::default()
}

pub(super) fn deep() -> TraceOptions {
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
