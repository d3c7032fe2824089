//! Lessons load, use shipped scenes, and every claim they make about their pixels holds in the
//! tree the renderer's recursion records.

use std::path::Path;

use raystep::lesson::{self, LESSON_FILES, SCENE_FILES};

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn every_lesson_file_is_embedded_verbatim() {
    let mut on_disk: Vec<String> = std::fs::read_dir(root().join("lessons"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    on_disk.sort();
    let embedded: Vec<String> = LESSON_FILES.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(on_disk, embedded);
    for (name, text) in LESSON_FILES {
        assert_eq!(
            std::fs::read_to_string(root().join("lessons").join(name)).unwrap(),
            *text,
            "{name}"
        );
    }
    for (name, text) in SCENE_FILES {
        assert_eq!(
            std::fs::read_to_string(root().join("scenes").join(name)).unwrap(),
            *text,
            "{name}"
        );
    }
}

#[test]
fn at_least_eighteen_lessons_load_with_valid_scenes_and_pixels() {
    let lessons = lesson::all().unwrap();
    assert!(lessons.len() >= 18);
    for l in &lessons {
        let world = lesson::load_world(l).unwrap_or_else(|e| panic!("{e}"));
        let h = world.scene.camera.height_for_width(l.width);
        for s in &l.steps {
            let (x, y) = l.pixel(s);
            assert!(
                x < l.width && y < h,
                "{}: pixel {x},{y} outside {}x{h}",
                l.file,
                l.width
            );
        }
    }
}

#[test]
fn every_claim_holds() {
    let mut failures = Vec::new();
    let mut claims = 0;
    for l in lesson::all().unwrap() {
        let world = lesson::load_world(&l).unwrap();
        claims += l.steps.iter().map(|s| s.claims.len()).sum::<usize>();
        for f in lesson::check_claims(&l, &world) {
            failures.push(format!("{}: {f}", l.file));
        }
    }
    assert!(claims >= 150, "only {claims} claims");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn key_lessons_make_the_claims_the_issue_asks_for() {
    // The TIR lesson has a TIR event; the acne lesson self-intersects with epsilon zero and not
    // with the course epsilon.
    let tir = lesson::find("tir").unwrap();
    assert!(
        tir.steps
            .iter()
            .any(|s| s.claims.iter().any(|c| c.starts_with("tir")))
    );
    let acne = lesson::find("acne").unwrap();
    let zero = acne
        .steps
        .iter()
        .find(|s| s.settings.epsilon.as_deref() == Some("zero"))
        .unwrap();
    assert!(zero.claims.iter().any(|c| c.starts_with("self-hit")));
    let course = acne
        .steps
        .iter()
        .find(|s| s.settings.epsilon.is_none())
        .unwrap();
    assert!(course.claims.iter().any(|c| c.starts_with("no-self-hit")));
}

#[test]
fn a_wrong_claim_is_caught() {
    let l = lesson::find("tir").unwrap();
    let world = lesson::load_world(&l).unwrap();
    let mut bad = l.clone();
    bad.steps[0].claims = vec!["tir 0".into(), "blocked 0".into(), "misses 0".into()];
    let f = lesson::check_claims(&bad, &world);
    assert_eq!(f.len(), 3, "{f:?}");
}

#[test]
fn a_wrong_visual_claim_is_caught() {
    // The corridor: depth 1 shows one ball, depth 2 two. Claims that say otherwise must fail,
    // each for its own reason; the true ones beside them must pass.
    let l = lesson::find("terminating").unwrap();
    let world = lesson::load_world(&l).unwrap();
    let mut bad = l.clone();
    bad.steps[0].claims = vec![
        "pixel-equals depth=1 depth=2".into(),
        "pixel-differs depth=2 depth=2".into(),
        "pixel-differs depth=1 depth=2 by 250".into(),
        "image-differs depth=1 depth=2 <= 1 %".into(),
        "image-differs depth=2 depth=2 >= 0.01 %".into(),
        "pixel-max step >= 200".into(),
        "value 0.R t > 1000".into(),
        // True: these must not be reported.
        "pixel-differs depth=1 depth=2 by 20".into(),
        "pixel-equals depth=2 depth=2".into(),
        "image-differs depth=1 depth=2 >= 5 %".into(),
        "pixel-max step <= 200".into(),
    ];
    let f = lesson::check_claims(&bad, &world);
    assert_eq!(f.len(), 7, "{f:#?}");
    for (i, why) in f.iter().enumerate() {
        assert!(
            why.contains(&bad.steps[0].claims[i]),
            "failure {i} names its claim: {why}"
        );
    }
}

#[test]
fn malformed_visual_claims_are_errors() {
    for c in [
        "pixel-differs depth=x step",
        "pixel-differs depth=1",
        "pixel-differs depth=1 step by 0",
        "pixel-equals step",
        "image-differs step depth=1 >= 5",
        "image-differs step depth=1 => 5 %",
        "image-differs step depth=1 >= 150 %",
        "image-differs step colour=red >= 5 %",
        "pixel-max step 40",
        "value 0 bogus > 1",
        "value 0 t > x",
        "value 0 t ~ 1",
    ] {
        assert!(lesson::Claim::parse(c).is_err(), "{c}");
    }
    assert!(lesson::Claim::parse("image-differs depth=1,shadows=off step >= 5 %").is_ok());
}

#[test]
fn the_recursion_lesson_grows_visibly_with_depth() {
    // Its picture changes from depth 1 to 2 and from 2 to 4 (checked by every_claim_holds).
    let l = lesson::find("terminating").unwrap();
    let claims: Vec<&String> = l.steps.iter().flat_map(|s| &s.claims).collect();
    assert!(
        claims
            .iter()
            .any(|c| c.starts_with("image-differs depth=1 step >="))
    );
    assert!(
        claims
            .iter()
            .any(|c| c.starts_with("image-differs depth=2 depth=4 >="))
    );
}

#[test]
fn find_by_number_name_and_word() {
    assert_eq!(lesson::find("1").unwrap().file, "01-eye-rays.toml");
    assert_eq!(
        lesson::find("17-epsilons-acne").unwrap().file,
        "17-epsilons-acne.toml"
    );
    // The stems from before the lessons were renumbered still find them by name.
    assert_eq!(
        lesson::find("07-epsilons-acne").unwrap().file,
        "17-epsilons-acne.toml"
    );
    assert_eq!(
        lesson::find("11-terminating-recursion").unwrap().file,
        "08-terminating-recursion.toml"
    );
    assert_eq!(lesson::find("acne").unwrap().file, "17-epsilons-acne.toml");
    assert_eq!(lesson::find("tir").unwrap().file, "09-refraction-tir.toml");
    assert!(lesson::find("07-nonsense").is_err());
    assert!(lesson::find("99").is_err());
    assert!(lesson::find("nonsense").is_err());
    // An empty name says so (it printed `: no such lesson`).
    let e = lesson::find(" ").unwrap_err().to_string();
    assert!(e.contains("name is empty") && !e.starts_with(':'), "{e}");
}

#[test]
fn malformed_lessons_are_errors_not_panics() {
    assert!(lesson::parse_lesson("x.toml", "title = 1").is_err());
    let no_steps =
        "title = \"t\"\nsummary = \"s\"\nscene = \"whitted.ray\"\npixel = [1, 1]\nstep = []\n";
    assert!(
        lesson::parse_lesson("x.toml", no_steps)
            .unwrap_err()
            .message
            .contains("at least one")
    );
    let bad_claim = format!(
        "{}[[step]]\ntext = \"x\"\nclaims = [\"bogus 0\"]\n",
        no_steps.replace("step = []\n", "")
    );
    assert!(
        lesson::parse_lesson("x.toml", &bad_claim)
            .unwrap_err()
            .message
            .contains("unknown claim")
    );
}

#[test]
fn plain_text_has_every_step_and_a_tree_dump() {
    for l in lesson::all().unwrap() {
        let world = lesson::load_world(&l).unwrap();
        let text = lesson::to_plain(&l, &world);
        assert!(text.starts_with(&l.title));
        for (i, s) in l.steps.iter().enumerate() {
            assert!(text.contains(&format!("Step {} of {}", i + 1, l.steps.len())));
            assert!(text.contains(s.text.trim()), "{}", l.file);
            if let Some(a) = &s.answer {
                assert!(text.contains(a.trim()));
            }
        }
        assert!(text.contains("raytree v1"));
    }
}

#[test]
fn a_miss_shows_the_spheres_negative_discriminant() {
    // Lesson 14's last pixel passes just above the glass ball (sphere#0, a unit sphere moved to
    // (0, 1, 0)) and hits the wall: its node has no quadratic of its own. By hand, from the eye
    // (0, 1.6, 5) and the recorded direction (0, 0.103406, -0.994639): in the ball's space
    // P = (0, 0.6, 5), a = 1, b = 2 P.d = -9.8223028, c = 24.36, b^2 - 4ac = -0.96232.
    let l = lesson::find("ray-sphere").unwrap();
    let world = lesson::load_world(&l).unwrap();
    let step = l.steps.last().unwrap();
    let tree = l.trace_step(&world, step);
    let n = tree.node("0").unwrap();
    let (q, hit) = raystep::quantities::quadratic_against(&world, n, 0).unwrap();
    assert!(!hit, "the renderer's sphere code finds no hit");
    assert!((q.a - 1.0).abs() < 1e-6, "{q:?}");
    assert!((q.b + 9.8223028).abs() < 1e-5, "{q:?}");
    assert!((q.c - 24.36).abs() < 1e-9, "{q:?}");
    assert!((q.discriminant + 0.96232).abs() < 1e-4, "{q:?}");
    assert!(q.roots.is_none());
    // The wall is not a sphere; the plain text lists the numbers the dump cannot.
    assert!(raystep::quantities::quadratic_against(&world, n, 3).is_none());
    let plain = lesson::to_plain(&l, &world);
    assert!(
        plain.contains("Quadratic: ray 0 against sphere#0: a = 1, b = -9.82"),
        "{plain}"
    );
    // Six pixels lower the same ball is hit: positive discriminant, and the claims say so.
    let mut hit_step = step.clone();
    hit_step.pixel = Some([80, 26]);
    let tree = l.trace_step(&world, &hit_step);
    let (q, hit) =
        raystep::quantities::quadratic_against(&world, tree.node("0").unwrap(), 0).unwrap();
    assert!(hit && q.discriminant > 0.0, "{q:?}");
    // Wrong quadratic claims are caught: each names its claim.
    let mut bad = l.clone();
    let last = bad.steps.len() - 1;
    bad.steps[last].claims = vec![
        "quadratic 0 sphere#0 disc > 0".into(),
        "quadratic 0 sphere#0 root0 > 0".into(),
        "quadratic 0 sphere#3 disc < 0".into(),
        "quadratic 0 sphere#0 c < 24".into(),
        // True: must not be reported.
        "quadratic 0 sphere#0 disc < 0".into(),
        "quadratic 0 sphere#0 a > 0.999".into(),
    ];
    let f = lesson::check_claims(&bad, &world);
    assert_eq!(f.len(), 4, "{f:#?}");
    for c in ["sphere#0 disc > 0", "root0", "sphere#3", "c < 24"] {
        assert!(f.iter().any(|w| w.contains(c)), "{c}: {f:#?}");
    }
    for c in [
        "quadratic 0 sphere0 disc < 0",
        "quadratic 0 sphere#0 bogus < 0",
        "quadratic 0 sphere#0 disc < x",
        "quadratic 0 sphere#0 disc <",
    ] {
        assert!(lesson::Claim::parse(c).is_err(), "{c}");
    }
}

#[test]
fn image_differs_by_levels_counts_only_larger_changes() {
    // glass.ray at width 160: from depth 4 to depth 8, 2584 of 25600 pixels change (10.09 %), only
    // 15 of them (0.06 %) by more than 3 levels of 255 (counted with PIL on the two renders).
    let l = lesson::find("branching").unwrap();
    let world = lesson::load_world(&l).unwrap();
    let mut bad = l.clone();
    bad.steps[0].claims = vec![
        "image-differs depth=4 depth=8 by 4 >= 1 %".into(),
        "image-differs depth=4 depth=8 < 10 %".into(),
        // True.
        "image-differs depth=4 depth=8 >= 10 %".into(),
        "image-differs depth=4 depth=8 <= 10.1 %".into(),
        "image-differs depth=4 depth=8 by 4 > 0.05 %".into(),
        "image-differs depth=4 depth=8 by 4 < 0.07 %".into(),
    ];
    let f = lesson::check_claims(&bad, &world);
    assert_eq!(f.len(), 2, "{f:#?}");
    assert!(
        f[0].contains("by 4 >= 1 %") && f[1].contains("< 10 %"),
        "{f:#?}"
    );
    for c in [
        "image-differs step depth=1 by 0 >= 5 %",
        "image-differs step depth=1 by >= 5 %",
        "image-differs step depth=1 by 4 >= 5",
    ] {
        assert!(lesson::Claim::parse(c).is_err(), "{c}");
    }
}

#[test]
fn triangle_lessons_read_barycentrics_and_the_flat_faces_n_dot_l() {
    // mesh.ray, pixel 50,81 (recorded): ng = (0.740319 -0.57735 0.344375),
    // L = (-0.341119 0.648654 0.680357), so ng.L = -0.25254 - 0.37450 + 0.23430 = -0.39274 by
    // hand, while the interpolated normal's N.L is 0.451712; bary = (0.00255295 0.105401 0.892046).
    let l = lesson::find("interpolating").unwrap();
    let world = lesson::load_world(&l).unwrap();
    let tree = l.trace_step(&world, &l.steps[1]);
    let q = |name: &str| lesson::quantity(&world, &tree, "0", name).unwrap();
    assert!(
        (q("ngdotl.L1") + 0.39274).abs() < 1e-4,
        "{}",
        q("ngdotl.L1")
    );
    assert!((q("ndotl.L1") - 0.451712).abs() < 1e-6);
    assert!((q("alpha") - 0.00255295).abs() < 1e-7);
    assert!((q("beta") - 0.105401).abs() < 1e-6);
    assert!((q("gamma") - 0.892046).abs() < 1e-6);
    // A sphere hit has no barycentric coordinates.
    let glass = lesson::find("ray-sphere").unwrap();
    let gw = lesson::load_world(&glass).unwrap();
    let gt = glass.trace_step(&gw, &glass.steps[0]);
    assert!(lesson::quantity(&gw, &gt, "0", "alpha").is_err());
}
