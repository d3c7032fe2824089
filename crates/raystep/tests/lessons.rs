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
