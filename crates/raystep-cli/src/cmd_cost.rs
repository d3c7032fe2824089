//! `raystep cost SCENE`: the accuracy sweep of [`raystep::cost`] as a table on stdout (or JSON
//! with `--json`), a progress bar on stderr when it is a terminal, and with `--chart PATH` a PNG
//! of error against time, one panel per knob family.
//!
//! The timing clock lives here, not in the library: the CPU time of the calling thread needs a
//! system call (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`), and the library forbids `unsafe`.
//!
//! The chart is drawn with plotters' bitmap backend into an RGB buffer and written with raystep's
//! own PNG writer. Text needs a TrueType font: the first of a few common system fonts that exists
//! is used; without one the chart is drawn without text and the table says so.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Args;
use plotters::coord::Shift;
use plotters::prelude::*;

use raystep::cost::{self, CostReport, Effort, Family, FamilyReport};
use raystep::imageio::{Rgb8Image, check_output, write_png_atomic};
use raystep::render::ThreadClock;

#[derive(Args, Debug)]
pub struct CostArgs {
    /// The `.ray` file (or `@whitted` for the built-in scene).
    scene: String,
    /// Image width of every render (default: 100; 64 with --quick, 160 with --thorough).
    #[arg(short = 'w', long = "width")]
    width: Option<u32>,
    /// A few seconds: smaller image, shorter timing, fewer settings.
    #[arg(long, conflicts_with = "thorough")]
    quick: bool,
    /// Larger image, longer timing, every setting, a 256-sample sampling reference.
    #[arg(long)]
    thorough: bool,
    /// Also draw the chart (PNG) to this path.
    #[arg(long)]
    chart: Option<PathBuf>,
    /// Print the report as JSON on stdout instead of the table (fields: docs/cost.md).
    #[arg(long)]
    json: bool,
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

/// The CPU time of the calling thread. std has no per-thread CPU clock, and wall time is what a
/// shared machine makes noisy: a render thread preempted by another process's compiler still
/// runs its clock.
#[cfg(target_os = "linux")]
fn thread_cpu() -> Duration {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; clock_gettime writes only it. The thread CPU
    // clock exists on every Linux since 2.6.12; on an error `ts` stays zero.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    Duration::new(
        ts.tv_sec.max(0) as u64,
        ts.tv_nsec.clamp(0, 999_999_999) as u32,
    )
}

/// Elsewhere, the wall clock (the report says so).
#[cfg(not(target_os = "linux"))]
fn wall() -> Duration {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed()
}

fn clock() -> (ThreadClock, &'static str) {
    #[cfg(target_os = "linux")]
    return (thread_cpu, "CPU");
    #[cfg(not(target_os = "linux"))]
    return (wall, "wall-clock");
}

pub fn run(a: CostArgs) -> Result<std::process::ExitCode> {
    let effort = if a.quick {
        Effort::Quick
    } else if a.thorough {
        Effort::Thorough
    } else {
        Effort::Default
    };
    let width = a.width.unwrap_or(effort.width());
    let world = raystep::world::World::new(crate::cli::load(&a.scene)?);
    let height = crate::cli::image_height(&world, width)?;
    crate::cli::check_pixels(width, height)?;
    // Before the sweep, which takes a while: the chart must have somewhere to go.
    if let Some(chart) = &a.chart {
        check_output(chart)?;
        if let Some(input) = raystep::files::find_input(chart, &world.scene.input_files) {
            bail!(
                "cannot write the chart '{}': it is {}; choose another --chart",
                chart.display(),
                crate::cli::input_role(&world.scene, input)
            );
        }
    }
    let families = if a.families.is_empty() {
        Family::ALL.to_vec()
    } else {
        let mut f = a.families.clone();
        f.sort();
        f.dedup();
        f
    };
    let plans: Vec<cost::FamilyPlan> = families.iter().map(|&f| cost::plan(f, effort)).collect();
    let report = with_progress(|progress| {
        cost::sweep(
            &world,
            width,
            effort,
            &plans,
            &effort.budget(),
            clock(),
            progress,
        )
    });
    let with_text = match &a.chart {
        Some(path) => Some(draw_chart(&report, path)?),
        None => None,
    };
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&cost::to_json(&report)).context("cannot format JSON")?
        );
    } else {
        out!("{}", cost::format_table(&report));
        if let (Some(path), Some(text)) = (&a.chart, with_text) {
            outln!(
                "\nchart: {}{}",
                path.display(),
                if text {
                    ""
                } else {
                    " (no font found: drawn without text)"
                }
            );
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// Runs `sweep` with a progress bar on stderr when it is a terminal (shown after half a second,
/// so quick sweeps print nothing but their table).
fn with_progress(
    sweep: impl FnOnce(&mut (dyn FnMut(cost::Progress<'_>) + Send)) -> CostReport + Send,
) -> CostReport {
    if !std::io::stderr().is_terminal() {
        return sweep(&mut |_| {});
    }
    let (tx, rx) = mpsc::channel::<(u64, u64, String)>();
    std::thread::scope(|scope| {
        let job = scope.spawn(move || {
            sweep(&mut |p| {
                let _ = tx.send((
                    p.done as u64,
                    p.total as u64,
                    format!("{} {} {}", p.phase, p.family, p.label),
                ));
            })
        });
        let bar = indicatif::ProgressBar::hidden();
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} cost [{bar:24}] {percent:>3}% {elapsed:>3} {wide_msg}",
            )
            .expect("valid template")
            // ASCII: braille spinners are missing from many terminal fonts.
            .tick_chars("-\\|/ ")
            .progress_chars("=> "),
        );
        let start = std::time::Instant::now();
        let mut shown = false;
        while !job.is_finished() {
            while let Ok((done, total, msg)) = rx.try_recv() {
                bar.set_length(total);
                bar.set_position(done);
                bar.set_message(msg);
            }
            if !shown && start.elapsed() > Duration::from_millis(500) {
                bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                shown = true;
            }
            bar.tick();
            std::thread::sleep(Duration::from_millis(50));
        }
        bar.finish_and_clear();
        match job.join() {
            Ok(r) => r,
            Err(p) => std::panic::resume_unwind(p),
        }
    })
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

/// Line colours of the series within a panel.
const SERIES_COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
];

/// The Pareto front's staircase.
const FRONT: RGBColor = RGBColor(200, 200, 200);

/// Errors below this are drawn on the panel's bottom line, labelled `0`: the smallest error two
/// images can differ by at the sizes drawn (one level in one channel of a 300x300 image) is
/// 0.0019.
const ERROR_FLOOR: f64 = 0.001;

fn plot_err(e: f64) -> f64 {
    e.max(ERROR_FLOOR)
}

/// Tick values for a log axis from `lo` to `hi`: 1-2-5 steps, or powers of ten alone when those
/// would be too many, or 1-1.5-2-3-5-7 when too few.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let pick = |mantissas: &[f64]| -> Vec<f64> {
        let mut v = Vec::new();
        let mut k = lo.log10().floor() as i32 - 1;
        while 10f64.powi(k) <= hi * 10.0 && k < 400 {
            for m in mantissas {
                let x = m * 10f64.powi(k);
                if x >= lo && x <= hi {
                    v.push(x);
                }
            }
            k += 1;
        }
        v
    };
    let v = pick(&[1.0, 2.0, 5.0]);
    if v.len() > 9 {
        pick(&[1.0])
    } else if v.len() < 3 {
        pick(&[1.0, 1.5, 2.0, 3.0, 5.0, 7.0])
    } else {
        v
    }
}

/// Draws one panel per family (3 x 2, the sixth holds the key) and writes the PNG. Returns
/// whether text was drawn.
fn draw_chart(rep: &CostReport, path: &Path) -> Result<bool> {
    let (w, h) = (1500u32, 900u32);
    let text = font_available();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let root = if text {
            root.margin(8, 0, 0, 0)
                .titled(
                    &format!(
                        "{}: what accuracy costs ({}x{}, {} time per render, log axes)",
                        Path::new(&rep.scene)
                            .file_name()
                            .map_or(rep.scene.clone(), |n| n.to_string_lossy().into_owned()),
                        rep.width,
                        rep.height,
                        rep.clock
                    ),
                    ("sans-serif", 24),
                )
                .map_err(|e| anyhow::anyhow!("{e}"))?
        } else {
            root
        };
        let cells = root.split_evenly((2, 3));
        for (f, cell) in rep.families.iter().zip(&cells) {
            draw_panel(f, cell, text)?;
        }
        if text && rep.families.len() < cells.len() {
            draw_key(&cells[cells.len() - 1])?;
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

/// The key: what the markers mean.
fn draw_key(area: &DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()> {
    let e = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("{e}");
    let style = ("sans-serif", 16).into_font().color(&BLACK);
    let (x, mut y) = (30, 40);
    area.draw(&Circle::new((x, y), 6, BLACK.filled()))
        .map_err(e)?;
    area.draw(&Circle::new((x, y), 9, BLACK.stroke_width(2)))
        .map_err(e)?;
    area.draw(&Text::new(
        "Pareto front: no other point is cheaper and at least as accurate",
        (x + 20, y - 8),
        style.clone(),
    ))
    .map_err(e)?;
    y += 34;
    area.draw(&Circle::new((x, y), 6, BLACK.stroke_width(2)))
        .map_err(e)?;
    area.draw(&Text::new(
        "a setting dominated by a cheaper or more accurate one",
        (x + 20, y - 8),
        style.clone(),
    ))
    .map_err(e)?;
    y += 34;
    area.draw(&Rectangle::new(
        [(x - 8, y - 8), (x + 8, y + 8)],
        BLACK.stroke_width(2),
    ))
    .map_err(e)?;
    area.draw(&Text::new(
        "the course's setting (its sample solution's)",
        (x + 20, y - 8),
        style.clone(),
    ))
    .map_err(e)?;
    y += 34;
    area.draw(&Cross::new((x, y), 6, BLACK.stroke_width(3)))
        .map_err(e)?;
    area.draw(&Text::new(
        "the panel's reference (error 0 by definition)",
        (x + 20, y - 8),
        style.clone(),
    ))
    .map_err(e)?;
    y += 34;
    area.draw(&PathElement::new(
        vec![(x - 12, y + 6), (x, y + 6), (x, y - 6), (x + 12, y - 6)],
        FRONT.stroke_width(6),
    ))
    .map_err(e)?;
    area.draw(&Text::new(
        "the Pareto front: the least error each time buys",
        (x + 20, y - 8),
        style.clone(),
    ))
    .map_err(e)?;
    y += 40;
    for line in [
        "Each panel varies one knob; lines join its settings in",
        "knob order. Error: RMSE in 8-bit levels against the",
        "panel's reference (named under its title); 0 is drawn",
        "on the bottom line. Time: CPU time of one render on",
        "one thread, the fastest of its runs.",
        "Cheaper is left, more accurate is down.",
    ] {
        area.draw(&Text::new(line, (x - 10, y), style.clone()))
            .map_err(e)?;
        y += 22;
    }
    Ok(())
}

fn draw_panel(
    f: &FamilyReport,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    text: bool,
) -> Result<()> {
    let e = |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("{e}");
    let all: Vec<&cost::CostRow> = f.rows.iter().collect();
    let rows: Vec<&cost::CostRow> = f.rows.iter().filter(|r| !r.is_reference).collect();
    if rows.is_empty() {
        return Ok(());
    }
    let t = |r: &cost::CostRow| r.timing.fastest_ms().max(1e-3);
    let (mut t_lo, mut t_hi, mut e_hi) = (f64::INFINITY, 0.0f64, 0.0f64);
    for r in &all {
        t_lo = t_lo.min(t(r));
        t_hi = t_hi.max(t(r));
        e_hi = e_hi.max(r.error.rmse);
    }
    // A little room around the points for their labels (log axes: factors).
    let (t_lo, t_hi) = (t_lo / 1.35, t_hi * 1.6);
    let e_hi = (e_hi * 3.0).max(1.0);
    let mut b = ChartBuilder::on(area);
    b.margin(12).margin_right(20);
    if text {
        // Title and reference above the plot, drawn here rather than as a caption: two lines.
        let (aw, _) = area.dim_in_pixel();
        let title = format!("{}: {}", f.family.name(), f.family.knob());
        let sub = format!("error against {}", f.against);
        for (line, size, y, colour) in [(title, 18, 6, BLACK), (sub, 14, 28, RGBColor(80, 80, 80))]
        {
            let style = ("sans-serif", size).into_font().color(&colour);
            let (tw, _) = area.estimate_text_size(&line, &style).map_err(e)?;
            area.draw(&Text::new(line, ((aw as i32 - tw as i32) / 2, y), style))
                .map_err(e)?;
        }
        b.margin_top(50).x_label_area_size(38).y_label_area_size(52);
    }
    let x_keys = ticks(t_lo, t_hi);
    let mut y_keys = ticks(ERROR_FLOOR * 5.0, e_hi);
    y_keys.insert(0, ERROR_FLOOR);
    let mut chart = b
        .build_cartesian_2d(
            (t_lo..t_hi).log_scale().with_key_points(x_keys),
            (ERROR_FLOOR..e_hi).log_scale().with_key_points(y_keys),
        )
        .map_err(e)?;
    // Ticks are round numbers; printing them with a few significant digits drops the rounding
    // noise of 10^k products.
    let num = |v: f64| {
        if v >= 10.0 {
            format!("{v:.0}")
        } else {
            let s = format!("{v:.4}");
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        }
    };
    let y_fmt = |v: &f64| {
        if *v <= ERROR_FLOOR * 1.0001 {
            "0".to_string()
        } else {
            num(*v)
        }
    };
    let x_fmt = |v: &f64| num(*v);
    {
        let mut mesh = chart.configure_mesh();
        mesh.light_line_style(RGBColor(235, 235, 235));
        if text {
            mesh.x_desc("CPU ms per render (fastest run)")
                .y_desc("RMSE (levels)")
                .y_label_formatter(&y_fmt)
                .x_label_formatter(&x_fmt)
                .label_style(("sans-serif", 13));
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(e)?;
    }
    // The Pareto front, a grey staircase under the points.
    let mut front: Vec<(f64, f64)> = all
        .iter()
        .filter(|r| r.pareto)
        .map(|r| (t(r), plot_err(r.error.rmse)))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut stairs = Vec::new();
    for (i, p) in front.iter().enumerate() {
        if i > 0 {
            stairs.push((p.0, front[i - 1].1));
        }
        stairs.push(*p);
    }
    chart
        .draw_series(LineSeries::new(stairs, FRONT.stroke_width(6)))
        .map_err(e)?;
    // Series in knob order.
    let mut series: Vec<&str> = Vec::new();
    for r in &rows {
        for s in r.setting.series {
            let points = rows.iter().filter(|q| q.setting.series.contains(s)).count();
            if points > 1 && !series.contains(s) {
                series.push(s);
            }
        }
    }
    for (k, name) in series.iter().enumerate() {
        let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.setting.series.contains(name))
            .map(|r| (t(r), plot_err(r.error.rmse)))
            .collect();
        let s = chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(e)?;
        if text && series.len() > 1 {
            s.label(*name).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
            });
        }
    }
    let (ox, oy) = area.get_base_pixel();
    let pos: Vec<(i32, i32)> = all
        .iter()
        .map(|r| {
            let (px, py) = chart.backend_coord(&(t(r), plot_err(r.error.rmse)));
            (px - ox, py - oy)
        })
        .collect();
    // The plot's pixel box, in the panel's coordinates: labels stay inside it.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (x0, x1, y0, y1) = (xr.start - ox, xr.end - ox, yr.start - oy, yr.end - oy);
    let mut taken: Vec<(i32, i32, i32, i32)> = pos
        .iter()
        .map(|&(px, py)| (px - 10, py - 10, px + 10, py + 10))
        .collect();
    // The key of the lines goes to the corner with the fewest points.
    if text && series.len() > 1 {
        let font = ("sans-serif", 13).into_font().color(&BLACK);
        let mut kw = 0;
        for s in &series {
            kw = kw.max(area.estimate_text_size(s, &font).map_err(e)?.0 as i32);
        }
        let (kw, kh) = (kw + 45, 20 * series.len() as i32 + 10);
        let corners = [
            (SeriesLabelPosition::LowerLeft, (x0, y1 - kh, x0 + kw, y1)),
            (SeriesLabelPosition::UpperRight, (x1 - kw, y0, x1, y0 + kh)),
            (SeriesLabelPosition::LowerRight, (x1 - kw, y1 - kh, x1, y1)),
            (SeriesLabelPosition::UpperLeft, (x0, y0, x0 + kw, y0 + kh)),
        ];
        let inside = |b: &(i32, i32, i32, i32)| {
            taken
                .iter()
                .filter(|o| b.0 < o.2 && o.0 < b.2 && b.1 < o.3 && o.1 < b.3)
                .count()
        };
        let (pos, rect) = corners
            .into_iter()
            .min_by_key(|(_, b)| inside(b))
            .expect("four corners");
        chart
            .configure_series_labels()
            .position(pos)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .draw()
            .map_err(e)?;
        taken.push(rect);
    }
    // Points (the reference too, a cross on the bottom line).
    for (r, &(px, py)) in all.iter().zip(&pos) {
        let c = r
            .setting
            .series
            .first()
            .and_then(|s| series.iter().position(|x| x == s))
            .map_or(BLACK, |k| SERIES_COLOURS[k % SERIES_COLOURS.len()]);
        let p = (t(r), plot_err(r.error.rmse));
        if r.pareto {
            chart
                .draw_series([Circle::new(p, 9, BLACK.stroke_width(2))])
                .map_err(e)?;
        }
        if r.is_reference {
            chart
                .draw_series([Cross::new(p, 6, BLACK.stroke_width(3))])
                .map_err(e)?;
        } else if r.pareto {
            chart
                .draw_series([Circle::new(p, 5, c.filled())])
                .map_err(e)?;
        } else {
            chart
                .draw_series([Circle::new(p, 5, WHITE.filled())])
                .map_err(e)?;
            chart
                .draw_series([Circle::new(p, 5, c.stroke_width(2))])
                .map_err(e)?;
        }
        if r.setting.course {
            area.draw(&Rectangle::new(
                [(px - 12, py - 12), (px + 12, py + 12)],
                BLACK.stroke_width(2),
            ))
            .map_err(e)?;
        }
    }
    if !text {
        return Ok(());
    }
    // Labels: points closer than a label's height share one (runs of three or more settings in
    // knob order shortened to `first–last`), placed where it overlaps nothing drawn so far.
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    for (i, &(px, py)) in pos.iter().enumerate() {
        let near = |j: &usize| {
            let (qx, qy) = pos[*j];
            (qx - px).abs() <= 12 && (qy - py).abs() <= 12
        };
        let hits: Vec<usize> = (0..clusters.len())
            .filter(|&c| clusters[c].iter().any(near))
            .collect();
        match hits.split_first() {
            None => clusters.push(vec![i]),
            Some((&first, rest)) => {
                // Joins every cluster the point touches (transitively close points).
                for &c in rest.iter().rev() {
                    let moved = clusters.remove(c);
                    clusters[first].extend(moved);
                }
                clusters[first].push(i);
            }
        }
    }
    let style = ("sans-serif", 14).into_font().color(&BLACK);
    for mut members in clusters {
        members.sort();
        let label = cluster_label(&all, &members);
        let (px, py) = {
            let ps: Vec<(i32, i32)> = members.iter().map(|&m| pos[m]).collect();
            let n = ps.len() as i32;
            (
                ps.iter().map(|p| p.0).sum::<i32>() / n,
                ps.iter().map(|p| p.1).sum::<i32>() / n,
            )
        };
        let (tw, th) = area.estimate_text_size(&label, &style).map_err(e)?;
        let (tw, th) = (tw as i32, th as i32);
        let candidates = [
            (px + 12, py - th - 2),
            (px + 12, py + 2),
            (px - tw - 12, py - th - 2),
            (px - tw - 12, py + 2),
            (px - tw / 2, py - th - 12),
            (px - tw / 2, py + 12),
            (px + 14, py - th / 2),
            (px - tw - 14, py - th / 2),
            (px - tw / 2, py - th - 28),
            (px + 12, py - th - 20),
            (px - tw - 12, py - th - 20),
        ];
        let overlap = |x: i32, y: i32| {
            let me = (x - 1, y - 1, x + tw + 1, y + th + 1);
            let off = me.0 < x0 || me.1 < y0 || me.2 > x1 || me.3 > y1;
            let hits = taken
                .iter()
                .filter(|o| me.0 < o.2 && o.0 < me.2 && me.1 < o.3 && o.1 < me.3)
                .count();
            hits + if off { 100 } else { 0 }
        };
        let (x, y) = candidates
            .iter()
            .copied()
            .min_by_key(|&(x, y)| overlap(x, y))
            .unwrap_or((px + 12, py));
        taken.push((x, y, x + tw, y + th));
        area.draw(&Text::new(label, (x, y), style.clone()))
            .map_err(e)?;
    }
    Ok(())
}

/// The label of points drawn on one spot: their settings in knob order, runs of three or more
/// consecutive settings as `first–last` (`2–10, ref`), the course's marked where it stands alone.
fn cluster_label(rows: &[&cost::CostRow], members: &[usize]) -> String {
    let name = |i: usize| {
        let s = &rows[i].setting;
        if s.course && s.short != "course" && members.len() == 1 {
            format!("{} (course)", s.short)
        } else {
            s.short.clone()
        }
    };
    let mut parts = Vec::new();
    let mut k = 0;
    while k < members.len() {
        let mut end = k;
        while end + 1 < members.len()
            && members[end + 1] == members[end] + 1
            && !rows[members[end + 1]].is_reference
        {
            end += 1;
        }
        if end >= k + 2 {
            // An en dash: a hyphen would read as the sign of an exponent (1e-9-1e-3).
            parts.push(format!(
                "{}\u{2013}{}",
                name(members[k]),
                name(members[end])
            ));
        } else {
            parts.extend((k..=end).map(|m| name(members[m])));
        }
        k = end + 1;
    }
    parts.join(", ")
}
