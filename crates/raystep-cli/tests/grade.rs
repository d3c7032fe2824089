//! `raystep grade`, `raystep tree-diff`, `raystep diff`'s where, the student subset's JSON Schema
//! and the C++ header, end to end through the binary.
//!
//! Contents: grading raystep itself; raystep with `--epsilon zero` as the student (the acne
//! scenes fail, checked against RMS values computed here); a script that crashes, hangs, writes
//! nothing, writes garbage and writes the wrong size; confinement and tampering; the report;
//! usage errors; `diff` says where; `tree-diff` on equal, deeper, shallower and nudged trees; the
//! schema; the C++ round trip.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn raystep() -> &'static str {
    env!("CARGO_BIN_EXE_raystep")
}

fn bin() -> Command {
    Command::new(raystep())
}

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("raystep-gradetest-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The line of `out` about scene `name` (`VERDICT  name  ...`).
fn line_of<'a>(out: &'a str, name: &str) -> &'a str {
    out.lines()
        .find(|l| l.split("  ").map(str::trim).any(|w| w == name))
        .unwrap_or_else(|| panic!("no line for {name} in:\n{out}"))
}

fn verdict_of<'a>(out: &'a str, name: &str) -> &'a str {
    let l = line_of(out, name);
    l[..10].trim()
}

/// A student command that is raystep's own renderer with `extra` options.
fn raystep_student(extra: &str) -> String {
    format!(
        "{} render {{scene}} {{out}} -w {{w}} -r {{d}} {extra}",
        raystep()
    )
}

/// Copies project scenes (by path under scenes/) into `dir`, flat.
fn copy_scenes(dir: &Path, scenes: &[&str]) {
    for s in scenes {
        let from = root().join("scenes").join(s);
        std::fs::copy(&from, dir.join(Path::new(s).file_name().unwrap())).unwrap();
    }
}

#[test]
fn grading_raystep_itself_passes_every_project_scene() {
    let o = run(&[
        "grade",
        "--student",
        &raystep_student(""),
        "--scenes",
        root().join("scenes").to_str().unwrap(),
        "-w",
        "24",
        "--jobs",
        "2",
    ]);
    let out = stdout(&o);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let n = walk_rays(&root().join("scenes"));
    assert!(n >= 15, "{n}");
    assert_eq!(
        out.lines().filter(|l| l.starts_with("PASS ")).count(),
        n,
        "{out}"
    );
    assert!(
        out.contains(&format!(
            "summary: {n} of {n} scenes passed (width 24, depth 3"
        )),
        "{out}"
    );
    assert!(line_of(&out, "whitted.ray").contains("rms 0.00 <= 10, identical 100.00 %"));
    assert!(line_of(&out, "lessons/prism.ray").starts_with("PASS"));
}

fn walk_rays(d: &Path) -> usize {
    std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| {
            let p = e.path();
            if p.is_dir() {
                walk_rays(&p)
            } else {
                usize::from(p.extension().is_some_and(|x| x == "ray"))
            }
        })
        .sum()
}

/// RMS on 8-bit values of two PNG files, computed here with the `image` crate.
fn rms(a: &Path, b: &Path) -> f64 {
    let a = image::open(a).unwrap().into_rgb8();
    let b = image::open(b).unwrap().into_rgb8();
    assert_eq!(a.dimensions(), b.dimensions());
    let sum: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum();
    (sum / a.as_raw().len() as f64).sqrt()
}

#[test]
fn epsilon_zero_as_the_student_fails_the_acne_scenes() {
    let d = tmp("acne");
    let scenes = [
        "tests/refract_sphere.ray",
        "tests/mirror_chain.ray",
        "tests/transparent_shadow.ray",
        "tests/shared_edge.ray",
        "tests/opaque_shadow.ray",
        "lessons/mirrors.ray",
        "whitted.ray",
    ];
    copy_scenes(&d, &scenes);
    let o = run(&[
        "grade",
        "--student",
        &raystep_student("--epsilon zero"),
        "--scenes",
        d.to_str().unwrap(),
        "-w",
        "40",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    // Every verdict against an RMS computed here from renders with each epsilon.
    let mut failed = Vec::new();
    for s in scenes {
        let name = Path::new(s).file_name().unwrap().to_str().unwrap();
        let (a, b) = (d.join("course.png"), d.join("zero.png"));
        for (out, eps) in [(&a, "course"), (&b, "zero")] {
            let r = run(&[
                "render",
                d.join(name).to_str().unwrap(),
                out.to_str().unwrap(),
                "-w",
                "40",
                "--epsilon",
                eps,
            ]);
            assert!(r.status.success());
        }
        let want = rms(&a, &b);
        let l = line_of(&out, name);
        let shown: f64 = l
            .split("rms ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .unwrap()
            .parse()
            .unwrap();
        assert!((shown - want).abs() <= 0.005 + 1e-9, "{l}: rms here {want}");
        let v = verdict_of(&out, name);
        assert_eq!(v, if want > 10.0 { "FAIL" } else { "PASS" }, "{l}");
        if v == "FAIL" {
            failed.push(name);
            assert!(l.contains("worst pixels "), "{l}");
            assert!(
                l.contains(&format!("raystep step {}", d.join(name).display())),
                "{l}"
            );
        }
    }
    // The scenes with self-intersection acne at epsilon zero (glass, mirrors, shadow rays from
    // curved surfaces); a flat mesh without lights behind it has none.
    for acne in [
        "refract_sphere.ray",
        "mirror_chain.ray",
        "mirrors.ray",
        "whitted.ray",
    ] {
        assert!(failed.contains(&acne), "{acne} should fail: {out}");
    }
    assert_eq!(verdict_of(&out, "shared_edge.ray"), "PASS", "{out}");
}

/// Processes whose command line has `marker` as an argument.
fn processes_with(marker: &str) -> Vec<String> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(cmdline) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        if cmdline.split(|&b| b == 0).any(|a| a == marker.as_bytes()) {
            found.push(String::from_utf8_lossy(&cmdline).replace('\0', " "));
        }
    }
    found
}

fn script(dir: &Path, name: &str, body: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/bin/sh\n{body}")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

#[test]
fn a_script_that_crashes_hangs_and_misbehaves_gets_each_verdict() {
    let d = tmp("bad");
    let scenes = d.join("scenes");
    std::fs::create_dir(&scenes).unwrap();
    copy_scenes(
        &scenes,
        &[
            "tests/opaque_shadow.ray",
            "tests/miss.ray",
            "tests/mirror_chain.ray",
            "tests/tir_box.ray",
            "tests/refract_sphere.ray",
            "tests/shared_edge.ray",
        ],
    );
    // A number no other test uses, as the hanging sleeps' argument.
    let marker = format!("{}.{}", 7000 + std::process::id() % 1000, 3);
    let student = script(
        &d,
        "student.sh",
        &format!(
            "case \"$1\" in\n\
             *opaque_shadow*) echo 'tracing...' >&2; echo 'Segmentation fault in traceRay' >&2; kill -SEGV $$ ;;\n\
             *miss.ray) sleep {marker} & (sleep {marker}) & sleep {marker} ;;\n\
             *mirror_chain*) echo 'done, I think' >&2; exit 0 ;;\n\
             *tir_box*) echo hello > \"$2\" ;;\n\
             *refract*) exec {r} render \"$1\" \"$2\" -w 10 ;;\n\
             *) exec {r} render \"$1\" \"$2\" -w 20 ;;\n\
             esac\n",
            r = raystep()
        ),
    );
    let start = Instant::now();
    let o = run(&[
        "grade",
        "--student",
        &format!("{} {{scene}} {{out}}", student.display()),
        "--scenes",
        scenes.to_str().unwrap(),
        "-w",
        "20",
        "--timeout",
        "1.5",
        "--jobs",
        "3",
    ]);
    let took = start.elapsed();
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert_eq!(
        line_of(&out, "opaque_shadow.ray"),
        "CRASH       opaque_shadow.ray  killed by signal 11 (SIGSEGV); last line of stderr: Segmentation fault in traceRay"
    );
    assert_eq!(
        line_of(&out, "miss.ray"),
        "TIMEOUT     miss.ray  still running after 1.5 s; killed with its process group"
    );
    assert!(took < Duration::from_secs(30), "{took:?}");
    // The hanging script and both its children are gone.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !processes_with(&marker).is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(processes_with(&marker), Vec::<String>::new());
    assert_eq!(
        line_of(&out, "mirror_chain.ray"),
        "NO OUTPUT   mirror_chain.ray  exited with status 0 but wrote no image to {out}"
    );
    assert_eq!(
        line_of(&out, "tir_box.ray"),
        "NO OUTPUT   tir_box.ray  {out} is not an image: invalid PNG signature"
    );
    assert_eq!(
        line_of(&out, "refract_sphere.ray"),
        "WRONG SIZE  refract_sphere.ray  the image is 10x10, not 20x20"
    );
    assert_eq!(verdict_of(&out, "shared_edge.ray"), "PASS");
    assert!(
        out.contains(
            "summary: 1 of 6 scenes passed; 1 CRASH, 1 TIMEOUT, 2 NO OUTPUT, 1 WRONG SIZE"
        ),
        "{out}"
    );
}

#[test]
fn a_grader_ended_by_sigterm_ends_the_student_s_program_and_its_children() {
    let d = tmp("sigterm");
    copy_scenes(&d, &["tests/miss.ray"]);
    let marker = format!("{}.{}", 7000 + std::process::id() % 1000, 9);
    let student = script(
        &d,
        "student.sh",
        &format!("sleep {marker} & sleep {marker}\n"),
    );
    let mut grader = bin()
        .args(["grade", "--student"])
        .arg(format!("{} {{scene}} {{out}}", student.display()))
        .args(["--scenes", d.to_str().unwrap(), "--timeout", "600"])
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(d.join("stderr")).unwrap())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while processes_with(&marker).len() < 2 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(
        processes_with(&marker).len(),
        2,
        "the student's program started"
    );
    let killed = Command::new("kill")
        .args(["-TERM", &grader.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = grader.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    // Ended by the signal, or (should re-raising it not end the process) with the shell's status
    // for it, as every command with temporary files does.
    assert!(
        status.signal() == Some(15) || status.code() == Some(128 + 15),
        "{status:?} {}",
        std::fs::read_to_string(d.join("stderr")).unwrap()
    );
    let deadline = Instant::now() + Duration::from_secs(5);
    while !processes_with(&marker).is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(processes_with(&marker), Vec::<String>::new());
}

#[test]
fn the_program_runs_in_a_fresh_directory_with_a_random_output_name() {
    let d = tmp("cwd");
    copy_scenes(&d, &["tests/opaque_shadow.ray", "tests/miss.ray"]);
    let log = d.join("log");
    let student = script(
        &d,
        "student.sh",
        &format!(
            "echo \"$(pwd) $2 $(ls -A | wc -l)\" >> {log}\nexec {r} render \"$1\" \"$2\" -w 8\n",
            log = log.display(),
            r = raystep()
        ),
    );
    let o = run(&[
        "grade",
        "--student",
        &format!("{} {{scene}} {{out}}", student.display()),
        "--scenes",
        d.to_str().unwrap(),
        "-w",
        "8",
        "--no-sandbox",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    let log = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<Vec<&str>> = log.lines().map(|l| l.split(' ').collect()).collect();
    assert_eq!(lines.len(), 2, "{log}");
    for l in &lines {
        let (cwd, out, entries) = (Path::new(l[0]), Path::new(l[1]), l[2]);
        assert_eq!(entries, "0", "the directory starts empty: {log}");
        assert_eq!(out.parent(), Some(cwd), "{log}");
        let name = out.file_name().unwrap().to_str().unwrap();
        assert!(
            name.starts_with("out-") && name.ends_with(".png") && name.len() == 24,
            "{name}"
        );
        assert!(!cwd.exists(), "removed after the run: {cwd:?}");
    }
    assert_ne!(lines[0][1], lines[1][1]);
}

#[test]
fn landlock_keeps_the_program_to_its_directory_or_tampering_is_caught() {
    let d = tmp("sandbox");
    let scenes = d.join("scenes");
    std::fs::create_dir(&scenes).unwrap();
    copy_scenes(&scenes, &["tests/opaque_shadow.ray"]);
    let scene = scenes.join("opaque_shadow.ray");
    // A course-style reference beside the scene, as raystep renders it.
    let reference = scenes.join("opaque_shadow.ray_sample_3.png");
    assert!(
        run(&[
            "render",
            scene.to_str().unwrap(),
            reference.to_str().unwrap(),
            "-w",
            "16"
        ])
        .status
        .success()
    );
    let elsewhere = d.join("elsewhere.txt");
    std::fs::write(&elsewhere, "precious").unwrap();
    let before = std::fs::read(&reference).unwrap();
    // Tries to overwrite the reference, a file elsewhere and the scene; then does its job.
    let student = script(
        &d,
        "student.sh",
        &format!(
            "cp \"$2.none\" /dev/null 2>/dev/null\n\
             echo x > {reference} || echo 'cannot write the reference' >&2\n\
             echo x > {elsewhere} || echo 'cannot write elsewhere' >&2\n\
             echo '// x' >> \"$1\" || echo 'cannot write the scene' >&2\n\
             {r} render \"$1\" \"$2\" -w 16\n",
            reference = reference.display(),
            elsewhere = elsewhere.display(),
            r = raystep()
        ),
    );
    let command = format!("{} {{scene}} {{out}}", student.display());
    let o = run(&[
        "grade",
        "--student",
        &command,
        "--scenes",
        scenes.to_str().unwrap(),
        "-w",
        "16",
        "--report",
        d.join("report").to_str().unwrap(),
    ]);
    let out = stdout(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    if out.starts_with("confinement: Landlock") {
        assert_eq!(o.status.code(), Some(0), "{out}{err}");
        assert!(
            line_of(&out, "opaque_shadow.ray").starts_with("PASS"),
            "{out}"
        );
        assert_eq!(std::fs::read(&reference).unwrap(), before);
        assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "precious");
        assert!(!std::fs::read_to_string(&scene).unwrap().contains("// x"));
        // The report names the course's reference as the one used.
        let html = std::fs::read_to_string(d.join("report/index.html")).unwrap();
        assert!(
            html.contains("reference: the course's render <code>"),
            "{html}"
        );
    } else {
        // No Landlock here: said on standard error, and the tampering is caught.
        assert!(
            err.contains("warning: the student's program is not confined"),
            "{err}"
        );
        assert_eq!(o.status.code(), Some(1), "{out}");
        assert!(
            line_of(&out, "opaque_shadow.ray").starts_with("ERROR"),
            "{out}"
        );
        std::fs::write(&reference, &before).unwrap();
        std::fs::write(&elsewhere, "precious").unwrap();
    }
    // Unconfined, the same program changes the files, and the verdict cannot be trusted.
    let scene_text = std::fs::read_to_string(&scene).unwrap();
    let o = run(&[
        "grade",
        "--student",
        &command,
        "--scenes",
        scenes.to_str().unwrap(),
        "-w",
        "16",
        "--no-sandbox",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let l = line_of(&out, "opaque_shadow.ray");
    assert!(l.starts_with("ERROR"), "{l}");
    assert!(l.contains("changed while the student's program ran"), "{l}");
    assert!(out.contains("error: '"), "{out}");
    assert_ne!(std::fs::read(&reference).unwrap(), before);
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "x\n");
    assert_ne!(std::fs::read_to_string(&scene).unwrap(), scene_text);
}

#[test]
fn the_landlock_probe_holds_on_this_kernel_or_says_why_not() {
    let d = tmp("probe");
    let o = run(&["__grade-sandbox", "--probe", d.to_str().unwrap()]);
    let out = stdout(&o);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out == "full\n" || out == "partial\n" || out.starts_with("none: "),
        "{out}"
    );
    if out != "full\n" && out != "partial\n" {
        eprintln!("note: Landlock is not available here: {out}");
        return;
    }
    assert!(d.join("inside/allowed").exists());
    assert!(!d.join("forbidden").exists());
}

#[test]
fn the_report_shows_each_verdict_with_its_images_and_command() {
    let d = tmp("report");
    let scenes = d.join("scenes");
    std::fs::create_dir(&scenes).unwrap();
    copy_scenes(
        &scenes,
        &["tests/refract_sphere.ray", "tests/shared_edge.ray"],
    );
    std::fs::copy(
        root().join("scenes/tests/miss.ray"),
        scenes.join("a<b>.ray"),
    )
    .unwrap();
    let student = script(
        &d,
        "student.sh",
        &format!(
            "case \"$1\" in *'a<b>'*) echo 'bad <input> & more' >&2; exit 4 ;; esac\n\
             exec {r} render \"$1\" \"$2\" -w 24 --epsilon zero\n",
            r = raystep()
        ),
    );
    let report = d.join("report");
    let o = run(&[
        "grade",
        "--student",
        &format!("{} {{scene}} {{out}}", student.display()),
        "--scenes",
        scenes.to_str().unwrap(),
        "-w",
        "24",
        "--report",
        report.to_str().unwrap(),
        "--no-sandbox",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains(&format!("report: {}", report.join("index.html").display())),
        "{out}"
    );
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    // Verdict words, escaped names and messages, the numbers, the stepper command.
    for want in [
        ">FAIL</span>",
        ">PASS</span>",
        ">CRASH</span>",
        "a&lt;b&gt;.ray",
        "bad &lt;input&gt; &amp; more",
        "exit status 4",
        "1 of 3 scenes passed",
        "Open the worst pixel in the stepper: <code>raystep step ",
        "-w 24</code>",
    ] {
        assert!(html.contains(want), "{want:?} not in the report");
    }
    assert!(!html.contains("a<b>"), "an unescaped name");
    // Every image the page names exists and decodes, at the graded size.
    let mut n = 0;
    for part in html.split("<img src=\"").skip(1) {
        let file = &part[..part.find('"').unwrap()];
        let img = image::open(report.join(file)).unwrap();
        assert_eq!((img.width(), img.height()), (24, 24), "{file}");
        n += 1;
    }
    // refract_sphere: reference, student, heat map; shared_edge the same; the crash: reference.
    assert_eq!(n, 7, "{html}");
    // The FAIL is listed before the PASS, which is folded away.
    let fail = html.find("refract_sphere.ray</h2>").unwrap();
    let pass = html.find("shared_edge.ray</h2>").unwrap();
    let fold = html.find("<details").unwrap();
    assert!(fail < fold && fold < pass);

    // A report folder that is a link is refused, and nothing is written through it.
    let target = d.join("target");
    std::fs::create_dir(&target).unwrap();
    let link = d.join("link");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = run(&[
        "grade",
        "--student",
        &format!("{} {{scene}} {{out}}", student.display()),
        "--scenes",
        scenes.join("shared_edge.ray").to_str().unwrap(),
        "-w",
        "24",
        "--report",
        link.to_str().unwrap(),
        "--no-sandbox",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("is a symbolic link"), "{err}");
    assert_eq!(std::fs::read_dir(&target).unwrap().count(), 0);
}

#[test]
fn the_neighbourhood_forgives_an_image_one_pixel_off() {
    let d = tmp("neighbourhood");
    let scenes = d.join("scenes");
    std::fs::create_dir(&scenes).unwrap();
    copy_scenes(&scenes, &["tests/opaque_shadow.ray"]);
    // The course's reference: a vertical edge at x = 10; the student's: the edge at x = 11.
    let edge = |at: u32| {
        move |x: u32, _y: u32| {
            if x >= at {
                [250, 240, 230]
            } else {
                [10, 20, 30]
            }
        }
    };
    png(
        &scenes.join("opaque_shadow.ray_sample_3.png"),
        20,
        20,
        edge(10),
    );
    let shifted = d.join("shifted.png");
    png(&shifted, 20, 20, edge(11));
    let student = script(
        &d,
        "student.sh",
        &format!("cp {} \"$2\"\n", shifted.display()),
    );
    let grade = |extra: &[&str]| {
        let mut a = vec![
            "grade".to_string(),
            "--student".into(),
            format!("{} {{scene}} {{out}}", student.display()),
            "--scenes".into(),
            scenes.to_str().unwrap().into(),
            "-w".into(),
            "20".into(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        bin().args(&a).output().unwrap()
    };
    let o = grade(&[]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    // One column of 20 pixels off by (240, 220, 200): sqrt(20 (240^2 + 220^2 + 200^2) / 1200).
    let want = (20.0f64 * (240.0f64.powi(2) + 220.0f64.powi(2) + 200.0f64.powi(2)) / 1200.0).sqrt();
    assert!(
        line_of(&out, "opaque_shadow.ray").contains(&format!("rms {want:.2} > 10")),
        "{out}"
    );
    let o = grade(&["--neighbourhood"]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert!(
        line_of(&out, "opaque_shadow.ray").contains("rms 0.00 <= 10, identical 100.00 %"),
        "{out}"
    );
}

#[test]
fn usage_errors_are_one_line_and_exit_2() {
    let scenes = root().join("scenes/tests/miss.ray");
    let scenes = scenes.to_str().unwrap();
    for (args, want) in [
        (
            vec!["--student", "ray {scene}"],
            "--student: the command has no {out}",
        ),
        (
            vec!["--student", "ray {scene} {out} {x}"],
            "unknown placeholder {x}",
        ),
        (
            vec!["--student", "./no-such-ray {scene} {out}"],
            "cannot run './no-such-ray'",
        ),
        (
            vec!["--student", "sh {scene} {out}", "--jobs", "0"],
            "--jobs 0 is out of range",
        ),
        (
            vec!["--student", "sh {scene} {out}", "--timeout", "0"],
            "--timeout 0 is out of range",
        ),
        (
            vec!["--student", "sh {scene} {out}", "--max-rms=-1"],
            "--max-rms -1",
        ),
        (
            vec!["--student", "sh {scene} {out}", "-w", "0"],
            "width 0 is out of range",
        ),
        (
            vec![
                "--student",
                "sh {scene} {out}",
                "--scenes",
                "/nonexistent-dir",
            ],
            "cannot read '/nonexistent-dir'",
        ),
        (
            vec![
                "--student",
                "sh {scene} {out}",
                "--scenes",
                "/proc/self/fdinfo",
            ],
            "no .ray files under",
        ),
    ] {
        let mut a = vec!["grade"];
        if !args.contains(&"--scenes") {
            a.extend(["--scenes", scenes]);
        }
        a.extend(args);
        let o = run(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{a:?}: {err}");
        assert!(err.contains(want), "{a:?}: {err:?} should contain {want:?}");
    }
}

/// Writes an RGB PNG of `w x h` pixels from `f(x, y)`.
fn png(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) {
    image::RgbImage::from_fn(w, h, |x, y| image::Rgb(f(x, y)))
        .save(path)
        .unwrap();
}

#[test]
fn diff_says_where_the_images_differ() {
    let d = tmp("diff");
    let (a, b, heat) = (d.join("a.png"), d.join("b.png"), d.join("heat.png"));
    png(&a, 10, 6, |x, _| [x as u8 * 20, 90, 90]);
    png(&b, 10, 6, |x, y| match (x, y) {
        (7, 2) => [x as u8 * 20, 90, 255],
        (1, 4) => [x as u8 * 20 + 3, 90, 90],
        (4, 3) => [x as u8 * 20, 91, 90],
        _ => [x as u8 * 20, 90, 90],
    });
    let o = run(&[
        "diff",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        heat.to_str().unwrap(),
        "--scene",
        "my scene.ray",
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let expected_rms = ((165.0f64 * 165.0 + 9.0 + 1.0) / 180.0).sqrt();
    let tail: Vec<&str> = out.lines().skip(4).collect();
    assert_eq!(
        tail,
        [
            format!("rms difference: {expected_rms:.4}").as_str(),
            "differing pixels: 3 in x 1..7, y 2..4 (PNG coordinates, 0,0 top left)",
            "worst pixels (x,y: difference, A, B):",
            "  7,2: 165 A (140 90 90) B (140 90 255)",
            "  1,4: 3 A (20 90 90) B (23 90 90)",
            "  4,3: 1 A (80 90 90) B (80 91 90)",
            "open the worst pixel (for renders at depth 3; add -r DEPTH for others): raystep step 'my scene.ray' --pixel 7,2 -w 10",
        ]
    );
    // The heat map: white-hot at 165, dark red at 3, blue at 1, the reference dimmed elsewhere.
    let h = image::open(&heat).unwrap().into_rgb8();
    assert_eq!(h.get_pixel(7, 2).0, [255, 255, 255]);
    assert_eq!(h.get_pixel(4, 3).0, [40, 110, 255]);
    let red = h.get_pixel(1, 4).0;
    assert!(red[0] > 150 && red[1] < 80 && red[2] == 0, "{red:?}");
    // luma of (0 90 90) is 63, dimmed to a third
    assert_eq!(h.get_pixel(0, 0).0, [21, 21, 21]);
    // Identical images: no where.
    let o = run(&[
        "diff",
        a.to_str().unwrap(),
        a.to_str().unwrap(),
        "--scene",
        "s.ray",
    ]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).ends_with("mean square deviation: 0.0000\nrms difference: 0.0000\n"));
}

/// `raystep tree` as JSON, written to `path`.
fn tree_json(path: &Path, scene: &str, pixel: &str, extra: &[&str]) -> serde_json::Value {
    let mut a = vec!["tree", scene, "--pixel", pixel, "--format", "json"];
    a.extend_from_slice(extra);
    let o = run(&a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(path, &o.stdout).unwrap();
    serde_json::from_slice(&o.stdout).unwrap()
}

fn tree_diff(a: &Path, b: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["tree-diff", a.to_str().unwrap(), b.to_str().unwrap()];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn tree_diff_on_equal_deeper_shallower_and_nudged_trees() {
    let d = tmp("treediff");
    let scene = root().join("scenes/tests/mirror_chain.ray");
    let scene = scene.to_str().unwrap();
    let (a, b) = (d.join("a.json"), d.join("b.json"));
    let tree = tree_json(&a, scene, "10,10", &["-w", "20"]);
    // Equal.
    tree_json(&b, scene, "10,10", &["-w", "20"]);
    let o = tree_diff(&a, &b, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stdout(&o));
    assert!(
        stdout(&o).starts_with("trees agree within tolerance 0.000001: "),
        "{}",
        stdout(&o)
    );
    // Shallower (depth 1) against deeper (depth 3): the reflected rays past depth 1 are missing.
    let shallow = d.join("shallow.json");
    tree_json(&shallow, scene, "10,10", &["-w", "20", "-r", "1"]);
    let o = tree_diff(&a, &shallow, &[]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(out.contains("missing from B: 0.R.R"), "{out}");
    // ... and the depth-1 ray's colour differs: it no longer includes what it reflects.
    assert!(
        out.contains("first difference: top level: depth: A 3 B 1"),
        "{out}"
    );
    let o = tree_diff(&shallow, &a, &[]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(out.contains("extra in B: 0.R.R"), "{out}");
    // Nudged: one number of one node, relative 1e-5, then 1e-8.
    let ids = all_ids(&tree["root"]);
    assert!(ids.len() >= 4, "{ids:?}");
    let mut nudged = tree.clone();
    let x = nudged_direction(&mut nudged).as_f64().unwrap();
    *nudged_direction(&mut nudged) = serde_json::json!(x * (1.0 + 1e-5) + 1e-5);
    std::fs::write(&b, serde_json::to_vec(&nudged).unwrap()).unwrap();
    let o = tree_diff(&a, &b, &[]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("first difference: node 0.R (reflected): direction: A ["),
        "{out}"
    );
    assert_eq!(tree_diff(&a, &b, &["--tol", "1e-3"]).status.code(), Some(0));
    *nudged_direction(&mut nudged) = serde_json::json!(x * (1.0 + 1e-8));
    std::fs::write(&b, serde_json::to_vec(&nudged).unwrap()).unwrap();
    assert_eq!(
        tree_diff(&a, &b, &[]).status.code(),
        Some(0),
        "{}",
        stdout(&tree_diff(&a, &b, &[]))
    );
    // Bad input: one line, exit 2.
    std::fs::write(
        &b,
        b"{\"schema\": \"raystep-raytree/1\", \"root\": {\"id\": 3}}",
    )
    .unwrap();
    for (args, want) in [
        (
            vec![a.to_str().unwrap(), b.to_str().unwrap()],
            "is not a ray tree: a node has no string \"id\"",
        ),
        (
            vec![a.to_str().unwrap(), "/nonexistent.json"],
            "cannot read '/nonexistent.json'",
        ),
        (vec![a.to_str().unwrap(), scene], "is not JSON"),
        (vec![a.to_str().unwrap(), "/dev/zero"], "not a regular file"),
        (
            vec![a.to_str().unwrap(), a.to_str().unwrap(), "--tol=-1"],
            "--tol -1",
        ),
    ] {
        let mut full = vec!["tree-diff"];
        full.extend(args);
        let o = run(&full);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{full:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(want), "{err:?} should contain {want:?}");
    }
}

fn nudged_direction(v: &mut serde_json::Value) -> &mut serde_json::Value {
    &mut v["root"]["children"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|c| c["kind"] == "reflected")
        .unwrap()["direction"][0]
}

fn all_ids(n: &serde_json::Value) -> Vec<String> {
    let mut v = vec![n["id"].as_str().unwrap().to_string()];
    for c in n["children"].as_array().unwrap() {
        v.extend(all_ids(c));
    }
    v
}

// ----- the student subset's JSON Schema ----------------------------------------------------------

/// The keywords docs/raytree-student.schema.json may use: the ones [`validate`] implements.
const KEYWORDS: &[&str] = &[
    "$schema",
    "title",
    "description",
    "type",
    "required",
    "properties",
    "items",
    "minItems",
    "maxItems",
    "minimum",
    "const",
    "enum",
    "oneOf",
    "$ref",
    "$defs",
    "pattern",
];

fn schema() -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(root().join("docs/raytree-student.schema.json")).unwrap(),
    )
    .unwrap()
}

fn keywords_used(s: &serde_json::Value, out: &mut Vec<String>) {
    if let Some(o) = s.as_object() {
        for (k, v) in o {
            out.push(k.clone());
            match k.as_str() {
                "properties" | "$defs" => {
                    for sub in v.as_object().unwrap().values() {
                        keywords_used(sub, out);
                    }
                }
                "items" => keywords_used(v, out),
                "oneOf" => v
                    .as_array()
                    .unwrap()
                    .iter()
                    .for_each(|x| keywords_used(x, out)),
                _ => {}
            }
        }
    }
}

/// A small JSON Schema validator for the keywords in [`KEYWORDS`]: the first violation.
fn validate(
    v: &serde_json::Value,
    s: &serde_json::Value,
    root: &serde_json::Value,
    at: &str,
) -> Result<(), String> {
    use serde_json::Value;
    let o = s.as_object().unwrap();
    if let Some(r) = o.get("$ref") {
        let path = r.as_str().unwrap().strip_prefix("#/").unwrap();
        let target = path.split('/').fold(root, |n, k| &n[k]);
        return validate(v, target, root, at);
    }
    if let Some(t) = o.get("type") {
        let types: Vec<&str> = match t {
            Value::String(x) => vec![x.as_str()],
            Value::Array(xs) => xs.iter().map(|x| x.as_str().unwrap()).collect(),
            _ => unreachable!(),
        };
        let ok = types.iter().any(|t| match *t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "number" => v.is_number(),
            "integer" => v.is_i64() || v.is_u64() || v.as_f64().is_some_and(|f| f.fract() == 0.0),
            "null" => v.is_null(),
            "boolean" => v.is_boolean(),
            _ => unreachable!(),
        });
        if !ok {
            return Err(format!("{at}: {v} is not {types:?}"));
        }
    }
    if let Some(c) = o.get("const") {
        if v != c {
            return Err(format!("{at}: {v} is not {c}"));
        }
    }
    if let Some(e) = o.get("enum") {
        if !e.as_array().unwrap().contains(v) {
            return Err(format!("{at}: {v} is not one of {e}"));
        }
    }
    if let Some(m) = o.get("minimum") {
        if v.as_f64().is_some_and(|x| x < m.as_f64().unwrap()) {
            return Err(format!("{at}: {v} < {m}"));
        }
    }
    if let Some(p) = o.get("pattern") {
        // The one pattern the schema has, ^0(\.(R|T|L[0-9]+))*$, checked by hand.
        assert_eq!(p, "^0(\\.(R|T|L[0-9]+))*$");
        if let Some(id) = v.as_str() {
            let mut parts = id.split('.');
            let ok = parts.next() == Some("0")
                && parts.all(|q| {
                    q == "R"
                        || q == "T"
                        || (q.len() > 1
                            && q.starts_with('L')
                            && q[1..].bytes().all(|b| b.is_ascii_digit()))
                });
            if !ok {
                return Err(format!("{at}: id {id:?} does not match {p}"));
            }
        }
    }
    if let Some(obj) = v.as_object() {
        for r in o
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            if !obj.contains_key(r.as_str().unwrap()) {
                return Err(format!("{at}: no {r}"));
            }
        }
        for (k, sub) in o
            .get("properties")
            .and_then(Value::as_object)
            .into_iter()
            .flatten()
        {
            if let Some(x) = obj.get(k) {
                validate(x, sub, root, &format!("{at}.{k}"))?;
            }
        }
    }
    if let Some(arr) = v.as_array() {
        if let Some(n) = o.get("minItems") {
            if (arr.len() as u64) < n.as_u64().unwrap() {
                return Err(format!("{at}: fewer than {n} items"));
            }
        }
        if let Some(n) = o.get("maxItems") {
            if (arr.len() as u64) > n.as_u64().unwrap() {
                return Err(format!("{at}: more than {n} items"));
            }
        }
        if let Some(items) = o.get("items") {
            for (i, x) in arr.iter().enumerate() {
                validate(x, items, root, &format!("{at}[{i}]"))?;
            }
        }
    }
    if let Some(one) = o.get("oneOf") {
        let n = one
            .as_array()
            .unwrap()
            .iter()
            .filter(|alt| validate(v, alt, root, at).is_ok())
            .count();
        if n != 1 {
            return Err(format!("{at}: matches {n} of oneOf"));
        }
    }
    Ok(())
}

#[test]
fn raystep_trees_validate_against_the_student_schema() {
    let s = schema();
    let mut used = Vec::new();
    keywords_used(&s, &mut used);
    for k in &used {
        assert!(
            KEYWORDS.contains(&k.as_str()),
            "the validator here does not know {k:?}"
        );
    }
    let d = tmp("schema");
    let mut docs = Vec::new();
    for (scene, pixel, extra) in [
        ("scenes/tests/refract_sphere.ray", "10,10", vec!["-w", "20"]),
        ("scenes/tests/tir_box.ray", "10,12", vec!["-w", "20"]),
        (
            "scenes/tests/transparent_shadow.ray",
            "10,14",
            vec!["-w", "20"],
        ),
        ("scenes/tests/miss.ray", "0,0", vec!["-w", "20"]),
        (
            "scenes/tests/trimesh_normals.ray",
            "10,10",
            vec!["-w", "20"],
        ),
        ("scenes/whitted.ray", "40,40", vec!["-w", "80", "-r", "5"]),
        (
            "scenes/tests/mirror_chain.ray",
            "10,10",
            vec!["-w", "20", "--epsilon", "auto"],
        ),
    ] {
        let p = d.join(format!("{}.json", docs.len()));
        let v = tree_json(&p, root().join(scene).to_str().unwrap(), pixel, &extra);
        validate(&v, &s, &s, "$").unwrap_or_else(|e| panic!("{scene} {pixel}: {e}"));
        docs.push(p);
    }
    // The validator rejects what the schema forbids.
    let good =
        serde_json::from_slice::<serde_json::Value>(&std::fs::read(&docs[0]).unwrap()).unwrap();
    type Break = Box<dyn Fn(&mut serde_json::Value)>;
    let bad: Vec<(&str, Break)> = vec![
        (
            "schema",
            Box::new(|v| v["schema"] = "raystep-raytree/2".into()),
        ),
        ("id", Box::new(|v| v["root"]["id"] = "1.R".into())),
        ("kind", Box::new(|v| v["root"]["kind"] = "camera".into())),
        (
            "vec3",
            Box::new(|v| v["root"]["origin"] = serde_json::json!([1, 2])),
        ),
        (
            "hit.t",
            Box::new(|v| v["root"]["hit"] = serde_json::json!({"point": [0, 0, 0]})),
        ),
        (
            "child id",
            Box::new(|v| v["root"]["children"][0]["id"] = "0.X".into()),
        ),
        (
            "light",
            Box::new(|v| v["root"]["children"][0]["light"] = 0.into()),
        ),
    ];
    for (what, break_it) in bad {
        let mut v = good.clone();
        break_it(&mut v);
        assert!(validate(&v, &s, &s, "$").is_err(), "{what}: accepted");
    }
    // Independently, with Python's jsonschema where it is installed (CI installs it).
    let py = Command::new("python3")
        .arg("-c")
        .arg(
            "import json, sys, jsonschema\n\
             s = json.load(open(sys.argv[1]))\n\
             jsonschema.Draft202012Validator.check_schema(s)\n\
             for f in sys.argv[2:]:\n    jsonschema.validate(json.load(open(f)), s, cls=jsonschema.Draft202012Validator)\n",
        )
        .arg(root().join("docs/raytree-student.schema.json"))
        .args(&docs)
        .output();
    match py {
        Ok(o) if o.status.success() => {}
        Ok(o) if String::from_utf8_lossy(&o.stderr).contains("No module named 'jsonschema'") => {
            eprintln!(
                "note: python3 jsonschema not installed; validated with the checker here only"
            );
        }
        Ok(o) => panic!("jsonschema: {}", String::from_utf8_lossy(&o.stderr)),
        Err(_) => eprintln!("note: no python3; validated with the checker here only"),
    }
}

// ----- the C++ header ---------------------------------------------------------------------------

#[test]
fn the_cpp_header_round_trips_through_tree_diff() {
    let Ok(cxx) = which_cxx() else {
        eprintln!("note: no C++ compiler (c++, g++, clang++); the C++ round trip is not tested");
        return;
    };
    let d = tmp("cpp");
    let exe = d.join("one_sphere");
    let o = Command::new(&cxx)
        .args([
            "-std=c++11",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-I",
        ])
        .arg(root().join("contrib"))
        .arg("-o")
        .arg(&exe)
        .arg(root().join("contrib/raytree-example/one_sphere.cpp"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let scene = root().join("contrib/raytree-example/one_sphere.ray");
    let theirs = d.join("raystep.json");
    // Two hits and a miss.
    for (pixel, width, hits) in [
        ("12,7", "20", true),
        ("24,16", "40", true),
        ("0,0", "8", false),
    ] {
        let (x, y) = pixel.split_once(',').unwrap();
        let mine = d.join(format!("mine-{x}-{y}.json"));
        let o = Command::new(&exe)
            .args([x, y, width])
            .arg(&mine)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        tree_json(&theirs, scene.to_str().unwrap(), pixel, &["-w", width]);
        let o = tree_diff(&theirs, &mine, &[]);
        assert_eq!(o.status.code(), Some(0), "{pixel}: {}", stdout(&o));
        let fields = if hits {
            "on color, direction, hit.point, hit.shading_normal, hit.t, kind, light, origin"
        } else {
            "1 nodes compared on color, direction, kind, origin"
        };
        assert!(stdout(&o).contains(fields), "{}", stdout(&o));
    }
    // The tree of another pixel is not the same tree.
    let mine = d.join("mine-12-8.json");
    assert!(
        Command::new(&exe)
            .args(["12", "8", "20"])
            .arg(&mine)
            .status()
            .unwrap()
            .success()
    );
    tree_json(&theirs, scene.to_str().unwrap(), "12,7", &["-w", "20"]);
    let o = tree_diff(&theirs, &mine, &[]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("first difference: top level: pixel: A [12,7] B [12,8]"),
        "{out}"
    );
    assert!(out.contains("node 0 (primary): direction: A ["), "{out}");
}

fn which_cxx() -> Result<String, ()> {
    for c in ["c++", "g++", "clang++"] {
        if Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            return Ok(c.to_string());
        }
    }
    Err(())
}
