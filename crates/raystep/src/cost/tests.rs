use std::cell::Cell;

use super::*;
use crate::parse::parse_scene;
use crate::render::render_sampled;

fn whitted() -> World {
    World::new(crate::builtin::whitted().unwrap())
}

fn world(src: &str) -> World {
    World::new(parse_scene(src, "t.ray", None).unwrap())
}

/// The eye and a point light at the centre of a sphere of radius 10 that surrounds them: every
/// primary ray hits the inside, and every hit sends one shadow ray back to the light, which
/// reaches it (the far wall lies beyond the light). Nothing reflects or transmits.
const INSIDE: &str = "SBT-raytracer 1.0\n\
    camera { position = (0,0,0); viewdir = (0,0,-1); updir = (0,1,0); }\n\
    point_light { position = (0,0,0); color = (1,1,1); }\n\
    scale(10, sphere { material = { diffuse = (0.5,0.5,0.5); } })\n";

/// A clock that advances 1 ms at each reading, on each thread: a band read twice takes 1 ms.
fn fake_clock() -> Duration {
    thread_local! { static NOW: Cell<u64> = const { Cell::new(0) }; }
    NOW.with(|n| {
        n.set(n.get() + 1);
        Duration::from_millis(n.get())
    })
}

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
fn plans_vary_one_knob_in_order_and_never_contain_their_reference() {
    for effort in [Effort::Quick, Effort::Default, Effort::Thorough] {
        for f in Family::ALL {
            let p = plan(f, effort);
            assert_eq!(p.family, f);
            assert!(p.settings.len() >= 2, "{f:?} {effort:?}");
            assert!(
                p.settings
                    .iter()
                    .all(|s| s.family == f && !s.series.is_empty())
            );
            // The reference is not one of the rows (its error would be 0 by construction).
            assert!(
                !p.settings
                    .iter()
                    .any(|s| s.opts == p.reference.opts && s.sampling == p.reference.sampling),
                "{f:?} {effort:?}"
            );
            // At most one row is the course's choice (the threshold family has none: the
            // course has no threshold, which is the reference).
            let course = p.settings.iter().filter(|s| s.course).count();
            assert_eq!(course, usize::from(f != Family::Threshold), "{f:?}");
            for s in p.settings.iter().filter(|s| s.course) {
                match f {
                    Family::Depth => assert_eq!(s.opts, course_opts()),
                    Family::Sampling | Family::Epsilon => {
                        assert_eq!((s.opts, s.sampling), (course_opts(), Sampling::Corner))
                    }
                    Family::Model => assert_eq!(
                        s.opts,
                        TraceOptions {
                            max_depth: REFERENCE_DEPTH,
                            ..course_opts()
                        }
                    ),
                    Family::Threshold => unreachable!(),
                }
            }
        }
        // Knob order: depth up, threshold down (more accurate), epsilon's t_min up.
        let d: Vec<u32> = plan(Family::Depth, effort)
            .settings
            .iter()
            .map(|s| s.opts.max_depth)
            .collect();
        assert!(d.windows(2).all(|w| w[0] + 1 == w[1]) && d[0] == 0, "{d:?}");
        let t: Vec<f64> = plan(Family::Threshold, effort)
            .settings
            .iter()
            .map(|s| s.opts.threshold)
            .collect();
        assert!(t.windows(2).all(|w| w[0] > w[1]) && t.iter().all(|&x| x > 0.0));
        let e: Vec<f64> = plan(Family::Epsilon, effort)
            .settings
            .iter()
            .map(|s| s.opts.epsilon.t_min())
            .collect();
        assert!(e.windows(2).all(|w| w[0] < w[1]) && e[0] == 0.0, "{e:?}");
    }
    assert_eq!(plan(Family::Depth, Effort::Default).settings.len(), 11);
}

fn course_opts() -> TraceOptions {
    TraceOptions::default()
}

#[test]
fn references_are_converged_or_physical_and_never_the_course_itself() {
    let e = Effort::Default;
    let depth = plan(Family::Depth, e).reference;
    assert_eq!(
        (depth.opts.max_depth, depth.sampling),
        (16, Sampling::Corner)
    );
    assert_eq!(plan(Family::Threshold, e).reference.opts, depth.opts);
    // Epsilon: auto, at the course's depth and sampling, so that only the epsilon differs.
    let eps = plan(Family::Epsilon, e).reference;
    assert_eq!(eps.opts.epsilon, EpsilonPolicy::Auto);
    assert_ne!(eps.opts.epsilon, EpsilonPolicy::Course);
    assert_eq!(
        TraceOptions {
            epsilon: EpsilonPolicy::Course,
            ..eps.opts
        },
        course_opts()
    );
    // Model: physics converged in depth; every row at the same depth.
    let m = plan(Family::Model, e);
    assert_eq!(
        (m.reference.opts.fresnel, m.reference.opts.beer),
        (Fresnel::Exact, true)
    );
    assert_eq!(m.reference.opts.max_depth, REFERENCE_DEPTH);
    assert!(
        m.settings
            .iter()
            .all(|s| s.opts.max_depth == REFERENCE_DEPTH)
    );
    // Sampling: more jittered samples than any row.
    let s = plan(Family::Sampling, e);
    assert_eq!(s.reference.sampling, Sampling::Jittered(8));
    assert_eq!(
        plan(Family::Sampling, Effort::Thorough).reference.sampling,
        Sampling::Jittered(16)
    );
    for st in &s.settings {
        let n = match st.sampling {
            Sampling::Corner => 1,
            Sampling::Grid(n) | Sampling::Jittered(n) => n * n,
            Sampling::Adaptive { levels, .. } => ((1 << levels) + 1) * ((1 << levels) + 1),
        };
        assert!(n < 64, "{}", st.label);
    }
    // Every family says what it is compared with.
    for f in Family::ALL {
        let p = plan(f, e);
        assert!(!p.against.is_empty() && p.why.len() > 20, "{f:?}");
    }
}

#[test]
fn time_runs_meets_the_budget() {
    let b = Budget {
        min_cpu: Duration::from_millis(200),
        min_runs: 3,
        max_runs: 100,
        rounds: 1,
    };
    let runs = |ms: u64| time_runs(&b, || Duration::from_millis(ms)).runs.len();
    // Short runs: until they add up to 200 ms (7 x 30 = 210).
    assert_eq!(runs(30), 7);
    assert_eq!(runs(100), 3);
    // 150 ms: 300 ms after two, but three runs are wanted below 2 x 200 ms.
    assert_eq!(runs(150), 3);
    // Long enough alone: one run of 400 ms or more, two of 350 (700 ms).
    assert_eq!(runs(400), 1);
    assert_eq!(runs(350), 2);
    // Tiny runs stop at max_runs.
    assert_eq!(runs(0), 100);
}

#[test]
fn interleaved_rounds_spread_each_row_over_the_sweep() {
    let b = Budget {
        min_cpu: Duration::from_millis(100),
        min_runs: 3,
        max_runs: 100,
        rounds: 5,
    };
    // Two rows of 10 ms: two runs each per round (20 ms is the round's share).
    let mut order = Vec::new();
    let mut rounds = Vec::new();
    let t = time_interleaved(
        &b,
        2,
        |i| {
            order.push(i);
            Duration::from_millis(10)
        },
        |k| rounds.push(k),
    );
    assert_eq!(rounds, [1, 2, 3, 4, 5]);
    assert_eq!(t[0].runs.len(), 10);
    assert_eq!(t[1].runs.len(), 10);
    assert_eq!(&order[..8], &[0, 0, 1, 1, 0, 0, 1, 1]);
    // The load doubles half-way through: timed one after the other, two identical rows would
    // differ by 2x; interleaved, both see both halves.
    let calls = Cell::new(0u32);
    let slow_later = |_: usize| {
        calls.set(calls.get() + 1);
        Duration::from_millis(if calls.get() <= 10 { 10 } else { 20 })
    };
    let t = time_interleaved(&b, 2, slow_later, |_| {});
    let (a, c) = (
        t[0].runs.iter().sum::<Duration>(),
        t[1].runs.iter().sum::<Duration>(),
    );
    let ratio = a.as_secs_f64() / c.as_secs_f64();
    assert!((0.8..1.25).contains(&ratio), "{ratio} {t:?}");
    // A row of long runs runs only in the rounds its share has caught up with (20 ms a round
    // here): 120 ms in round 1, again in round 7 (140 ms due), and its third in the last.
    let ten = Budget {
        min_cpu: Duration::from_millis(200),
        rounds: 10,
        ..b
    };
    let round = Cell::new(0);
    let mut seen = Vec::new();
    time_interleaved(
        &ten,
        2,
        |i| {
            if i == 0 {
                seen.push(round.get());
            }
            Duration::from_millis(if i == 0 { 120 } else { 10 })
        },
        |k| round.set(k),
    );
    assert_eq!(seen, [1, 7, 10]);
    calls.set(0);
    let one = Budget { rounds: 1, ..b };
    let t = time_interleaved(&one, 2, slow_later, |_| {});
    assert_eq!(
        (t[0].median(), t[1].median()),
        (Duration::from_millis(10), Duration::from_millis(20))
    );
}

#[test]
fn median_quantiles_and_spread_by_hand() {
    let t = |ms: &[u64]| Timing {
        runs: ms.iter().map(|&m| Duration::from_millis(m)).collect(),
    };
    let a = t(&[30, 10, 20]);
    assert_eq!(a.median(), Duration::from_millis(20));
    assert_eq!(
        (a.min(), a.max()),
        (Duration::from_millis(10), Duration::from_millis(30))
    );
    // Quartiles of 10, 20, 30: 15 and 25; half the IQR over the median: 5 / 20 = 25 %.
    assert!((a.spread_pct() - 25.0).abs() < 1e-9, "{}", a.spread_pct());
    let b = t(&[40, 10, 20, 30]);
    assert_eq!(b.median(), Duration::from_millis(25));
    // 0.25 * 3 = 0.75: 10 + 0.75 * 10 = 17.5; 0.75 * 3 = 2.25: 30 + 0.25 * 10 = 32.5.
    assert!((b.quantile(0.25).as_secs_f64() - 0.0175).abs() < 1e-12);
    assert!((b.quantile(0.75).as_secs_f64() - 0.0325).abs() < 1e-12);
    assert_eq!(t(&[7]).spread_pct(), 0.0);
    // An outlier moves the range, not the interquartile spread much.
    let c = t(&[10, 10, 10, 10, 10, 10, 10, 100]);
    assert_eq!(c.median(), Duration::from_millis(10));
    assert_eq!(c.spread_pct(), 0.0);
}

#[test]
fn pareto_front_by_hand() {
    // (time, error): a is cheapest; b dearer and better; c dearer and worse than b (out);
    // d as cheap as a within 10 % and better (a is out); e costs as b and errs as b (ties
    // stay).
    let pts = [
        (10.0, 5.0), // a
        (20.0, 1.0), // b
        (30.0, 2.0), // c
        (10.5, 4.0), // d
        (20.5, 1.0), // e
    ];
    assert_eq!(pareto(&pts), vec![false, true, false, true, true]);
    assert_eq!(pareto(&[(1.0, 0.0)]), vec![true]);
}

#[test]
fn counted_render_is_the_render() {
    // Counting is a parameter of the one path: the same image and rays, counted or not.
    let w = whitted();
    for p in Family::ALL.map(|f| plan(f, Effort::Quick)) {
        for st in &p.settings {
            let s = RenderSettings::for_width(&w, 24, st.opts);
            let plain = render_sampled(&w, &s, &st.sampling, None);
            let counted = render_measured(&w, &s, &st.sampling, true, None);
            assert_eq!(plain.image, counted.render.image, "{}", st.label);
            assert_eq!(plain.counts, counted.render.counts, "{}", st.label);
            assert_eq!(counted.cpu, Duration::ZERO);
        }
    }
}

#[test]
fn work_counts_by_hand() {
    let w = world(INSIDE);
    let s = RenderSettings::for_width(&w, 12, course_opts());
    let px = u64::from(s.width * s.height);
    let m = render_measured(&w, &s, &Sampling::Corner, true, None);
    // One primary and one shadow ray per pixel, each one query of the one object: one
    // bounding test and one exact test each (the cull passes: every ray starts inside).
    assert_eq!(m.render.counts.primary, px);
    assert_eq!(m.render.counts.shadow, px);
    assert_eq!(
        m.work,
        WorkCounts {
            queries: 2 * px,
            bounds: 2 * px,
            tests: 2 * px,
            self_hits: 0,
        }
    );
    // Without an epsilon, shadow rays start exactly on the sphere and some find it again at
    // t ~ 1e-16: blocked, they are self-hits (shadow acne).
    let zero = TraceOptions {
        epsilon: EpsilonPolicy::Zero,
        ..course_opts()
    };
    let s = RenderSettings::for_width(&w, 12, zero);
    let z = render_measured(&w, &s, &Sampling::Corner, true, None);
    assert!(
        z.work.self_hits > 0 && z.work.self_hits <= px,
        "{:?}",
        z.work
    );
    assert_eq!(z.work.queries, 2 * px);
}

#[test]
fn triangle_tests_are_counted() {
    // A two-triangle square far wider than the view, no light: each primary ray is one query
    // and one bounding test (the mesh's box), and meets both triangles, whose boxes are the
    // square's: two triangle tests.
    let w = world(
        "SBT-raytracer 1.0\n\
         camera { position = (0,0,4); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         trimesh { points = ((-100,-100,0), (100,-100,0), (100,100,0), (-100,100,0)); \
         faces = ((0,1,2), (0,2,3)); material = { diffuse = (1,1,1); } }\n",
    );
    let s = RenderSettings::for_width(&w, 10, course_opts());
    let px = u64::from(s.width * s.height);
    let m = render_measured(&w, &s, &Sampling::Corner, true, None);
    assert_eq!(m.render.counts.total(), px);
    assert_eq!(
        m.work,
        WorkCounts {
            queries: px,
            bounds: px,
            tests: 2 * px,
            self_hits: 0,
        }
    );
}

#[test]
fn queries_are_rays_without_transparency_and_more_with_it() {
    // Without transmissive surfaces every ray is one query; a shadow ray through glass is
    // queried again past each surface it crosses.
    let opaque = world(
        "SBT-raytracer 1.0\n\
         camera { position = (0,0,4); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         point_light { position = (2,2,4); color = (1,1,1); }\n\
         sphere { material = { diffuse = (0.8,0.2,0.2); reflective = (0.5,0.5,0.5); } }\n\
         translate(0,-1.5,0, scale(8, rotate(1,0,0,-1.5708, square { material = { diffuse = (1,1,1); } })))\n",
    );
    let s = RenderSettings::for_width(&opaque, 20, course_opts());
    let m = render_measured(&opaque, &s, &Sampling::Corner, true, None);
    assert!(m.render.counts.reflected > 0);
    assert_eq!(m.work.queries, m.render.counts.total());
    let w = whitted();
    let s = RenderSettings::for_width(&w, 20, course_opts());
    let m = render_measured(&w, &s, &Sampling::Corner, true, None);
    assert!(m.work.queries > m.render.counts.total());
    assert_eq!(m.work.self_hits, 0);
}

fn quick_report(families: &[Family]) -> CostReport {
    let w = whitted();
    let plans: Vec<FamilyPlan> = families.iter().map(|&f| plan(f, Effort::Quick)).collect();
    let budget = Budget {
        min_cpu: Duration::from_millis(5),
        min_runs: 3,
        max_runs: 10,
        rounds: 3,
    };
    sweep(
        &w,
        24,
        Effort::Quick,
        &plans,
        &budget,
        (fake_clock, "fake"),
        |_| {},
    )
}

#[test]
fn sweep_rows_are_the_plan_compared_with_their_own_reference() {
    let rep = quick_report(&Family::ALL);
    let w = whitted();
    assert_eq!(
        (rep.width, rep.height),
        (24, w.scene.camera.height_for_width(24))
    );
    let bands = rep.height.div_ceil(8);
    for (f, fam) in Family::ALL.iter().zip(&rep.families) {
        let p = plan(*f, Effort::Quick);
        assert_eq!(fam.family, *f);
        assert_eq!(fam.rows.len(), p.settings.len() + 1);
        let last = fam.rows.last().unwrap();
        assert!(last.is_reference && last.error.rmse == 0.0);
        assert_eq!(fam.rows.iter().filter(|r| r.is_reference).count(), 1);
        // The reference image, rendered independently of the sweep.
        let rs = RenderSettings::for_width(&w, 24, p.reference.opts);
        let reference = render_sampled(&w, &rs, &p.reference.sampling, None).image;
        for (row, st) in fam.rows.iter().zip(&p.settings) {
            assert_eq!(row.setting, *st);
            let s = RenderSettings::for_width(&w, 24, st.opts);
            let img = render_sampled(&w, &s, &st.sampling, None).image;
            assert_eq!(row.error, image_error(&img, &reference), "{}", st.label);
            assert_eq!(row.work.pixels, u64::from(rep.width * rep.height));
        }
        // The fake clock gives each band 1 ms: every run takes `bands` ms, 5 ms or more
        // after ceil(5 / bands) runs and at least 3.
        for row in &fam.rows {
            assert!(
                row.timing
                    .runs
                    .iter()
                    .all(|d| *d == Duration::from_millis(bands.into())),
                "{:?}",
                row.timing
            );
            assert_eq!(
                row.timing.runs.len() as u32,
                3.max(5u32.div_ceil(bands)),
                "{}",
                row.setting.label
            );
        }
    }
    // The epsilon family's course row is compared with auto, not with itself. In the
    // built-in scene the two agree: its error is 0 because auto finds the same hits, not
    // because it is its own reference.
    let eps = &rep.families[3];
    let course = eps.rows.iter().find(|r| r.setting.course).unwrap();
    assert!(!course.is_reference);
    let zero = &eps.rows[0];
    assert!(zero.error.rmse > 10.0, "{:?}", zero.error);
    assert!(zero.work.work.self_hits > 0);
    // The model family's course row shows the course model's distance from physics.
    let model = &rep.families[4];
    let course = model.rows.iter().find(|r| r.setting.course).unwrap();
    assert!(course.error.rmse > 1.0, "{:?}", course.error);
}

#[test]
fn explain_names_self_hits_and_repeated_queries() {
    let rep = quick_report(&[Family::Epsilon]);
    let f = &rep.families[0];
    let reference = f.rows.last().unwrap();
    let zero = f.rows.iter().find(|r| r.setting.label == "zero").unwrap();
    let why = explain(zero, reference).expect("epsilon zero is explained");
    assert!(
        why.contains("self-hits") && why.contains("queries per ray"),
        "{why}"
    );
    for r in f.rows.iter().filter(|r| r.setting.label != "zero") {
        assert_eq!(explain(r, reference), None, "{}", r.setting.label);
    }
}

#[test]
fn table_fits_80_columns_and_is_sorted_by_tests() {
    let mut rep = quick_report(&Family::ALL);
    rep.scene =
        "/a/long/path/to/the/course/material/reference/scenes/simple/box_cyl_reflect.ray".into();
    let t = format_table(&rep);
    for line in t.lines() {
        assert!(
            line.chars().count() <= 80,
            "{} chars: {line}",
            line.chars().count()
        );
    }
    for f in &rep.families {
        assert!(
            t.contains(&format!("vs {}", f.against)),
            "{}",
            f.family.name()
        );
    }
    // Within the depth family, rows in the order of their tests (here: of depth).
    let depth = t.split("\nthreshold").next().unwrap();
    let at = |label: &str| depth.find(&format!(" {label:<17}")).unwrap();
    assert!(at("0") < at("1") && at("1") < at("3 (course)") && at("6") < at("16 (ref)"));
    // Epsilon zero comes first in knob order and last by its tests (here every run takes the
    // same fake time, so a sort by time would leave it first).
    let eps = t.split("\nepsilon").nth(1).unwrap();
    assert!(eps.find(" zero ").unwrap() > eps.find(" 1e-5 (course) ").unwrap());
    assert!(t.contains("why: "), "{t}");
}

#[test]
fn json_has_every_row_and_null_psnr_for_identical_images() {
    let rep = quick_report(&[Family::Depth, Family::Epsilon]);
    let j = to_json(&rep);
    let fams = j["families"].as_array().unwrap();
    assert_eq!(fams.len(), 2);
    assert_eq!(fams[1]["reference"], "auto epsilon");
    for (fam, f) in fams.iter().zip(&rep.families) {
        let rows = fam["rows"].as_array().unwrap();
        assert_eq!(rows.len(), f.rows.len());
        let last = rows.last().unwrap();
        assert_eq!(last["reference"], true);
        assert!(last["error"]["psnr"].is_null());
        for (row, r) in rows.iter().zip(&f.rows) {
            assert_eq!(row["rays"]["total"], r.work.rays.total());
            assert_eq!(row["work"]["tests"], r.work.work.tests);
            assert_eq!(
                row["time_ms"]["runs"].as_array().unwrap().len(),
                r.timing.runs.len()
            );
        }
    }
}

#[test]
fn bars_in_eighths() {
    assert_eq!(bar(1.0, 4), "████");
    assert_eq!(bar(0.5, 4), "██");
    assert_eq!(bar(0.0, 4), "▏");
    assert_eq!(bar(1.0 / 32.0, 4), "▏");
    assert_eq!(bar(0.3, 5), "█▌");
}
