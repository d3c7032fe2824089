//! `raystep cost SCENE`: the accuracy sweep of [`raystep::cost`] as a table on stdout and a PNG
//! chart of time against error, one line per knob family.
//!
//! The chart is drawn with plotters' bitmap backend into an RGB buffer and written with raystep's
//! own PNG writer. Text (title, axis labels, legend) needs a TrueType font: the first of a few
//! common system fonts that exists is used; without one the chart is drawn without text and the
//! colour key is printed with the table.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use plotters::prelude::*;

use raystep::cost::{self, CostReport, Family};
use raystep::imageio::{Rgb8Image, check_output, write_png_atomic};
use raystep::render::MAX_SIDE;
use raystep::world::World;

#[derive(Args, Debug)]
pub struct CostArgs {
    /// The `.ray` file (or `@whitted` for the built-in scene).
    scene: String,
    /// Image width in pixels for every render of the sweep.
    #[arg(short = 'w', long = "width", default_value_t = 150)]
    width: u32,
    /// Where to write the chart (default: `<scene name>.cost.png` in the current directory).
    #[arg(long)]
    chart: Option<PathBuf>,
    /// Only these families (repeatable): depth, threshold, sampling, epsilon, model.
    #[arg(long = "family", value_parser = parse_family)]
    families: Vec<Family>,
}

fn parse_family(s: &str) -> Result<Family, String> {
    Family::ALL
        .into_iter()
        .find(|f| f.name() == s)
        .ok_or_else(|| format!("'{s}' is not one of depth, threshold, sampling, epsilon, model"))
}

/// Line colours of the families, in [`Family::ALL`] order.
const COLOURS: [RGBColor; 5] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

fn colour(f: Family) -> RGBColor {
    COLOURS[Family::ALL.iter().position(|&g| g == f).unwrap_or(0)]
}

fn colour_name(f: Family) -> &'static str {
    match f {
        Family::Depth => "red",
        Family::Threshold => "orange",
        Family::Sampling => "blue",
        Family::Epsilon => "green",
        Family::Model => "purple",
    }
}

pub fn run(a: CostArgs) -> Result<std::process::ExitCode> {
    if a.width == 0 || a.width > MAX_SIDE {
        bail!("width {} is out of range (1 to {MAX_SIDE})", a.width);
    }
    let world = World::new(crate::cli::load(&a.scene)?);
    let height = crate::cli::image_height(&world, a.width)?;
    crate::cli::check_pixels(a.width, height)?;
    let chart = a
        .chart
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.cost.png", stem(&a.scene))));
    // Before the sweep, which takes a while: the chart must have somewhere to go.
    check_output(&chart)?;
    if let Some(input) = raystep::files::find_input(&chart, &world.scene.input_files) {
        bail!(
            "cannot write the chart '{}': it is {}; choose another --chart",
            chart.display(),
            crate::cli::input_role(&world.scene, input)
        );
    }
    let families = if a.families.is_empty() {
        Family::ALL.to_vec()
    } else {
        a.families.clone()
    };
    outln!(
        "cost of accuracy: {} at width {}",
        world.scene.name,
        a.width
    );
    outln!("{}", cost::format_header());
    let report = cost::sweep(&world, a.width, &families, |row| {
        outln!("{}", cost::format_row(row))
    });
    let with_text = draw_chart(&report, &chart)?;
    outln!(
        "chart        {}{}",
        chart.display(),
        if with_text {
            ""
        } else {
            " (no font found: drawn without text)"
        }
    );
    let key: Vec<String> = families
        .iter()
        .map(|f| format!("{} = {}", f.name(), colour_name(*f)))
        .collect();
    outln!(
        "chart key    x: time (ms, log scale), y: RMSE (8-bit levels); {}",
        key.join(", ")
    );
    Ok(std::process::ExitCode::SUCCESS)
}

fn stem(scene: &str) -> String {
    if scene == "@whitted" {
        return "whitted".into();
    }
    Path::new(scene)
        .file_stem()
        .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned())
}

/// Registers a system TrueType font as plotters' `sans-serif`, once. Returns whether one is there.
fn font_available() -> bool {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FONT.get_or_init(|| {
        const CANDIDATES: [&str; 5] = [
            "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/TTF/DejaVuSans.ttf",
            "/usr/share/fonts/dejavu/DejaVuSans.ttf",
            "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
            "/Library/Fonts/Arial.ttf",
        ];
        for path in CANDIDATES {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// Draws time (log x) against RMSE (y), one polyline per family sorted by time. Returns whether
/// text was drawn.
fn draw_chart(rep: &CostReport, path: &Path) -> Result<bool> {
    let (w, h) = (900u32, 600u32);
    let text = font_available();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let t_ms = |r: &cost::CostRow| (r.elapsed.as_secs_f64() * 1e3).max(1e-3);
    let (mut t_lo, mut t_hi, mut e_hi) = (f64::INFINITY, 0.0f64, 0.0f64);
    for r in &rep.rows {
        t_lo = t_lo.min(t_ms(r));
        t_hi = t_hi.max(t_ms(r));
        e_hi = e_hi.max(r.error.rmse);
    }
    if !t_lo.is_finite() {
        bail!("nothing to chart");
    }
    let (t_lo, t_hi, e_hi) = (t_lo / 1.5, t_hi * 1.5, (e_hi * 1.1).max(1.0));
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut b = ChartBuilder::on(&root);
        b.margin(20);
        if text {
            b.caption(
                format!(
                    "{}: time vs error ({}x{})",
                    rep.scene, rep.width, rep.height
                ),
                ("sans-serif", 22),
            )
            .x_label_area_size(40)
            .y_label_area_size(60);
        }
        let mut chart = b
            .build_cartesian_2d((t_lo..t_hi).log_scale(), 0.0..e_hi)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("time per render (ms, log)")
                .y_desc("RMSE vs reference (8-bit levels)");
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(|e| anyhow::anyhow!("{e}"))?;
        for f in Family::ALL {
            let mut pts: Vec<(f64, f64)> = rep
                .rows
                .iter()
                .filter(|r| r.family == f)
                .map(|r| (t_ms(r), r.error.rmse))
                .collect();
            if pts.is_empty() {
                continue;
            }
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let c = colour(f);
            let series = chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            if text {
                series.label(f.name()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled())))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        if text {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let img = Rgb8Image {
        width: w,
        height: h,
        data: buf,
    };
    write_png_atomic(path, &img)
        .with_context(|| format!("cannot write the chart '{}'", path.display()))?;
    Ok(text)
}
