//! The report: the table, the JSON and the notes explaining slow rows.

use super::*;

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
pub(super) fn compact(n: f64) -> String {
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
pub(super) fn wrap(text: &str, indent: &str, width: usize) -> String {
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
pub(super) const BAR: usize = 11;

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
