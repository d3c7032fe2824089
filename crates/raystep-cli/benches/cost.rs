//! Do `raystep cost`'s times hold? Runs the default sweep twice on the built-in Whitted scene and
//! on a reflective course scene (when `../shared/reference` is there), as a user would
//! (`raystep cost SCENE --json`), and checks on each run:
//!
//! - rows that do the same work (the same rays and intersection tests) agree within 15 %;
//! - within a family, a row with 25 % more rays never shows less time (rows the table explains as
//!   slow for another reason than their rays, such as epsilon zero, are left out: they are slow);
//!
//! and between the two runs, how far each row's median moved. The checks are made on the fastest
//! run of each row (what the table's bars, its Pareto front and the chart use) and, for the
//! record, on the median. Prints the figures and the machine's load, and exits non-zero when a
//! check on the fastest runs fails. A benchmark, not a test: it measures time.
//!
//! `cargo bench --bench cost [-- SCENE...] [-- --quick]`

use std::process::{Command, ExitCode};

use serde_json::Value;

struct Row {
    family: String,
    setting: String,
    rays: u64,
    tests: u64,
    median: f64,
    min: f64,
    spread: f64,
    /// The table explains it (`why`): slow for another reason than its rays.
    explained: bool,
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn sweep(scene: &str, extra: &[String]) -> (Vec<Row>, f64) {
    let start = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_raystep"))
        .args(["cost", scene, "--json"])
        .args(extra)
        .output()
        .expect("raystep runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let wall = start.elapsed().as_secs_f64();
    let j: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let mut rows: Vec<Row> = Vec::new();
    for f in j["families"].as_array().unwrap() {
        for r in f["rows"].as_array().unwrap() {
            let row = Row {
                family: f["family"].as_str().unwrap().into(),
                setting: r["setting"].as_str().unwrap().into(),
                rays: r["rays"]["total"].as_u64().unwrap(),
                tests: r["work"]["tests"].as_u64().unwrap(),
                median: r["time_ms"]["median"].as_f64().unwrap(),
                min: r["time_ms"]["min"].as_f64().unwrap(),
                spread: r["time_ms"]["spread_pct"].as_f64().unwrap(),
                explained: !r["why"].is_null(),
            };
            // A setting shared by families (the depth reference is the threshold reference)
            // is measured once: keep one row of it.
            if !rows
                .iter()
                .any(|o| o.rays == row.rays && o.tests == row.tests && o.median == row.median)
            {
                rows.push(row);
            }
        }
    }
    (rows, wall)
}

fn name(r: &Row) -> String {
    format!("{} {}", r.family, r.setting)
}

/// Checks one run by one statistic of the rows' runs; returns the failures.
fn check(rows: &[Row], stat: fn(&Row) -> f64) -> Vec<String> {
    let mut fails = Vec::new();
    // Same work: the same rays and tests.
    for a in rows {
        let same: Vec<&Row> = rows
            .iter()
            .filter(|b| b.rays == a.rays && b.tests == a.tests)
            .collect();
        let lo = same.iter().map(|r| stat(r)).fold(f64::INFINITY, f64::min);
        let hi = same.iter().map(|r| stat(r)).fold(0.0, f64::max);
        if same.len() > 1 && hi > 1.15 * lo && stat(a) == hi {
            let names: Vec<String> = same.iter().map(|r| name(r)).collect();
            fails.push(format!(
                "same work, {:.2} to {:.2} ms (+{:.0} %): {}",
                lo,
                hi,
                100.0 * (hi / lo - 1.0),
                names.join(", ")
            ));
        }
    }
    for a in rows.iter().filter(|r| !r.explained) {
        for b in rows.iter().filter(|r| !r.explained && r.family == a.family) {
            if b.rays as f64 >= 1.25 * a.rays as f64 && stat(b) < stat(a) {
                fails.push(format!(
                    "{} has {:.0} % more rays than {} but took {:.2} ms against {:.2}",
                    name(b),
                    100.0 * (b.rays as f64 / a.rays as f64 - 1.0),
                    name(a),
                    stat(b),
                    stat(a)
                ));
            }
        }
    }
    fails
}

/// The largest ratio between rows of the same work, by a statistic.
fn same_work_ratio(rows: &[Row], stat: fn(&Row) -> f64) -> f64 {
    let mut worst: f64 = 1.0;
    for a in rows {
        for b in rows
            .iter()
            .filter(|b| b.rays == a.rays && b.tests == a.tests)
        {
            worst = worst.max(stat(b) / stat(a));
        }
    }
    worst
}

fn main() -> ExitCode {
    // `cargo bench` passes `--bench`; anything else is a scene or an option for `raystep cost`.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let (opts, mut scenes): (Vec<String>, Vec<String>) =
        args.into_iter().partition(|a| a.starts_with("--"));
    if scenes.is_empty() {
        scenes.push("@whitted".into());
        let reflect = concat!(
            concat!(env!("CARGO_MANIFEST_DIR"), "/../.."),
            "/../shared/reference/simple/box_cyl_reflect.ray"
        );
        if std::path::Path::new(reflect).exists() {
            scenes.push(reflect.into());
        }
    }
    let mut failed = false;
    for scene in &scenes {
        println!("== {scene} (load average before: {})", load());
        let (a, wall_a) = sweep(scene, &opts);
        let (b, wall_b) = sweep(scene, &opts);
        println!(
            "two sweeps: {wall_a:.1} s and {wall_b:.1} s wall; load average after: {}",
            load()
        );
        println!(
            "{:<32} {:>9} {:>9} {:>9} {:>6} {:>6} {:>7}",
            "row", "rays", "ms run 1", "ms run 2", "±% 1", "±% 2", "1 vs 2"
        );
        let mut moved = Vec::new();
        let mut moved_fastest = Vec::new();
        for (x, y) in a.iter().zip(&b) {
            let d = 100.0 * (y.median / x.median - 1.0);
            moved.push(d.abs());
            moved_fastest.push((100.0 * (y.min / x.min - 1.0)).abs());
            println!(
                "{:<32} {:>9} {:>9.2} {:>9.2} {:>6.1} {:>6.1} {:>+6.1}%",
                name(x),
                x.rays,
                x.median,
                y.median,
                x.spread,
                y.spread,
                d
            );
        }
        moved.sort_by(f64::total_cmp);
        moved_fastest.sort_by(f64::total_cmp);
        println!(
            "run 1 vs run 2, fastest runs: median |change| {:.1} %, largest {:.1} %",
            moved_fastest[moved_fastest.len() / 2],
            moved_fastest.last().copied().unwrap_or(0.0)
        );
        let spreads: Vec<f64> = a.iter().chain(&b).map(|r| r.spread).collect();
        println!(
            "run 1 vs run 2: median |change| {:.1} %, largest {:.1} %; within-row spread (half \
             IQR) median {:.1} %, largest {:.1} %",
            moved[moved.len() / 2],
            moved.last().copied().unwrap_or(0.0),
            {
                let mut s = spreads.clone();
                s.sort_by(f64::total_cmp);
                s[s.len() / 2]
            },
            spreads.iter().copied().fold(0.0, f64::max)
        );
        for (stat, f) in [
            ("median", (|r: &Row| r.median) as fn(&Row) -> f64),
            ("fastest run", |r: &Row| r.min),
        ] {
            for (run, rows) in [(1, &a), (2, &b)] {
                let fails = check(rows, f);
                println!(
                    "run {run}, by the {stat}: same work within {:.1} %; {}",
                    100.0 * (same_work_ratio(rows, f) - 1.0),
                    if fails.is_empty() {
                        "ok (same work within 15 %, 25 % more rays never less time)".to_string()
                    } else {
                        format!("{} FAILURES", fails.len())
                    }
                );
                // The bars, the Pareto front and the chart use the fastest run: that one must
                // hold; the median (also in the table) is reported.
                for fail in fails {
                    println!("    {fail}");
                    failed |= stat == "fastest run";
                }
            }
        }
        println!();
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
