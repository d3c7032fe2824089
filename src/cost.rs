//! What accuracy costs in time (`raystep cost SCENE`): sweeps of the accuracy knobs, each
//! rendered and compared with a converged reference for that knob.
//!
//! Every knob family is measured against its own reference, so that a row shows the error of that
//! knob alone (everything else stays at the course's settings: depth 3, corner sampling, course
//! epsilon):
//!
//! | family      | settings                                   | reference                          |
//! |-------------|--------------------------------------------|------------------------------------|
//! | `depth`     | max depth 0 ..= 10                         | depth 16 (contributions past 10 bounces are below one level in every scene we ship) |
//! | `threshold` | weight threshold 0, .001, .01, .05, .1, .3 at depth 16 | depth 16, threshold 0  |
//! | `sampling`  | 1 (course corner), 4 / 16 grid, 4 / 16 jitter, adaptive | 64 jittered samples (8 x 8 strata) |
//! | `epsilon`   | course, zero, auto, 1e-3                   | course (the sample solution's picture) |
//! | `model`     | Fresnel (Schlick, exact), Beer's law, both | course (how much the picture changes) |
//!
//! Errors are measured on the 8-bit images as written: RMSE in levels (0-255) over all channels,
//! PSNR `20 log10(255 / RMSE)` in dB (infinite when identical), and the share of pixels whose
//! bytes differ in any channel. Times are wall-clock for the whole render on all threads.

use std::time::Duration;

use crate::imageio::Rgb8Image;
use crate::render::{Render, RenderSettings, Sampling, render_sampled};
use crate::trace::{EpsilonPolicy, Fresnel, RayCounts, TraceOptions};
use crate::world::World;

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
}

/// What one render is configured with.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    pub family: Family,
    pub label: String,
    pub opts: TraceOptions,
    pub sampling: Sampling,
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

/// One measured setting.
#[derive(Debug, Clone, PartialEq)]
pub struct CostRow {
    pub family: Family,
    pub label: String,
    /// True for the reference render of its family (its error is zero by definition).
    pub is_reference: bool,
    pub elapsed: Duration,
    pub counts: RayCounts,
    pub error: ImageError,
}

/// The whole sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct CostReport {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub rows: Vec<CostRow>,
}

/// The depth whose picture the `depth` and `threshold` families are compared with.
pub const REFERENCE_DEPTH: u32 = 16;
/// Strata per side of the `sampling` family's reference (8 x 8 = 64 jittered samples).
pub const REFERENCE_STRATA: u32 = 8;

fn course() -> TraceOptions {
    TraceOptions::default()
}

/// The reference of a family.
pub fn reference(family: Family) -> Setting {
    let (label, opts, sampling) = match family {
        Family::Depth | Family::Threshold => (
            format!("depth {REFERENCE_DEPTH}"),
            TraceOptions {
                max_depth: REFERENCE_DEPTH,
                ..course()
            },
            Sampling::Corner,
        ),
        Family::Sampling => (
            format!("{} jitter", REFERENCE_STRATA * REFERENCE_STRATA),
            course(),
            Sampling::Jittered(REFERENCE_STRATA),
        ),
        Family::Epsilon | Family::Model => ("course".to_string(), course(), Sampling::Corner),
    };
    Setting {
        family,
        label,
        opts,
        sampling,
    }
}

/// The settings of a family, in sweep order (the reference is rendered separately).
pub fn settings(family: Family) -> Vec<Setting> {
    let s = |label: String, opts: TraceOptions, sampling: Sampling| Setting {
        family,
        label,
        opts,
        sampling,
    };
    match family {
        Family::Depth => (0..=10)
            .map(|d| {
                s(
                    format!("depth {d}"),
                    TraceOptions {
                        max_depth: d,
                        ..course()
                    },
                    Sampling::Corner,
                )
            })
            .collect(),
        Family::Threshold => [0.0, 0.001, 0.01, 0.05, 0.1, 0.3]
            .into_iter()
            .map(|t| {
                s(
                    format!("threshold {t}"),
                    TraceOptions {
                        max_depth: REFERENCE_DEPTH,
                        threshold: t,
                        ..course()
                    },
                    Sampling::Corner,
                )
            })
            .collect(),
        Family::Sampling => [
            Sampling::Corner,
            Sampling::Grid(2),
            Sampling::Grid(4),
            Sampling::Jittered(2),
            Sampling::Jittered(4),
            Sampling::Adaptive {
                threshold: 0.1,
                levels: 2,
            },
            Sampling::Adaptive {
                threshold: 0.02,
                levels: 2,
            },
        ]
        .into_iter()
        .map(|m| s(m.name(), course(), m))
        .collect(),
        Family::Epsilon => [
            EpsilonPolicy::Course,
            EpsilonPolicy::Zero,
            EpsilonPolicy::Auto,
            EpsilonPolicy::Fixed(1e-3),
        ]
        .into_iter()
        .map(|e| {
            s(
                format!("epsilon {}", e.name()),
                TraceOptions {
                    epsilon: e,
                    ..course()
                },
                Sampling::Corner,
            )
        })
        .collect(),
        Family::Model => vec![
            s(
                "fresnel schlick".into(),
                TraceOptions {
                    fresnel: Fresnel::Schlick,
                    ..course()
                },
                Sampling::Corner,
            ),
            s(
                "fresnel exact".into(),
                TraceOptions {
                    fresnel: Fresnel::Exact,
                    ..course()
                },
                Sampling::Corner,
            ),
            s(
                "beer".into(),
                TraceOptions {
                    beer: true,
                    ..course()
                },
                Sampling::Corner,
            ),
            s(
                "fresnel exact + beer".into(),
                TraceOptions {
                    fresnel: Fresnel::Exact,
                    beer: true,
                    ..course()
                },
                Sampling::Corner,
            ),
        ],
    }
}

fn render_setting(world: &World, width: u32, st: &Setting) -> Render {
    let s = RenderSettings::for_width(world, width, st.opts);
    render_sampled(world, &s, &st.sampling, None)
}

/// Runs the sweep over `families` at `width`, calling `on_row` after each render (for progress).
pub fn sweep(
    world: &World,
    width: u32,
    families: &[Family],
    mut on_row: impl FnMut(&CostRow),
) -> CostReport {
    let height = world.scene.camera.height_for_width(width);
    let mut rows = Vec::new();
    for &family in families {
        let rs = reference(family);
        let r = render_setting(world, width, &rs);
        let row = CostRow {
            family,
            label: format!("{} (reference)", rs.label),
            is_reference: true,
            elapsed: r.elapsed,
            counts: r.counts,
            error: image_error(&r.image, &r.image),
        };
        on_row(&row);
        rows.push(row);
        for st in settings(family) {
            let x = render_setting(world, width, &st);
            let row = CostRow {
                family,
                label: st.label.clone(),
                is_reference: false,
                elapsed: x.elapsed,
                counts: x.counts,
                error: image_error(&x.image, &r.image),
            };
            on_row(&row);
            rows.push(row);
        }
    }
    CostReport {
        scene: world.scene.name.clone(),
        width,
        height,
        rows,
    }
}

/// The table header of [`format_row`].
pub fn format_header() -> String {
    format!(
        "{:<10} {:<28} {:>8} {:>9} {:>9} {:>9} {:>9} {:>10} {:>7} {:>7} {:>8}",
        "family",
        "setting",
        "time ms",
        "primary",
        "shadow",
        "reflected",
        "refracted",
        "total",
        "rmse",
        "psnr",
        "changed%"
    )
}

/// One table line.
pub fn format_row(r: &CostRow) -> String {
    let c = &r.counts;
    let psnr = if r.error.psnr.is_infinite() {
        "inf".to_string()
    } else {
        format!("{:.1}", r.error.psnr)
    };
    format!(
        "{:<10} {:<28} {:>8.1} {:>9} {:>9} {:>9} {:>9} {:>10} {:>7.3} {:>7} {:>8.2}",
        r.family.name(),
        r.label,
        r.elapsed.as_secs_f64() * 1e3,
        c.primary,
        c.shadow,
        c.reflected,
        c.refracted,
        c.total(),
        r.error.rmse,
        psnr,
        r.error.changed_pct
    )
}

/// The whole table, with a title line.
pub fn format_table(rep: &CostReport) -> String {
    let mut s = format!(
        "cost of accuracy: {} at {}x{}\n{}\n",
        rep.scene,
        rep.width,
        rep.height,
        format_header()
    );
    for r in &rep.rows {
        s.push_str(&format_row(r));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_metrics_by_hand() {
        let mut a = Rgb8Image::new(2, 1);
        let b = a.clone();
        let e = image_error(&a, &b);
        assert_eq!((e.rmse, e.psnr, e.changed_pct), (0.0, f64::INFINITY, 0.0));
        // One channel of one pixel off by 6: mse = 36 / 6 = 6.
        a.data[0] = 6;
        let e = image_error(&a, &b);
        assert!((e.rmse - 6f64.sqrt()).abs() < 1e-12);
        assert!((e.psnr - 20.0 * (255.0 / 6f64.sqrt()).log10()).abs() < 1e-12);
        assert_eq!(e.changed_pct, 50.0);
    }

    #[test]
    fn every_family_has_settings_and_a_reference() {
        for f in Family::ALL {
            assert!(!settings(f).is_empty());
            assert_eq!(reference(f).family, f);
        }
        assert_eq!(settings(Family::Depth).len(), 11);
    }
}
