//! The `raystep` binary end to end: every bad input gives one clear line and exit status 2, never
//! a panic and never a written (or half-written) output file; good input gives the documented output.
//!
//! Contents: bad scenes and arguments; output files; render determinism across thread counts;
//! `check` summaries; `diff` exit codes; `tree` formats.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_raystep"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("raystep-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

/// Asserts a failure with exactly one line on stderr containing `needle`, exit status 2.
fn assert_one_line_error(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "status for stderr {err:?}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err:?}");
    assert!(err.contains(needle), "{err:?} should contain {needle:?}");
    assert!(!err.contains("panicked"), "{err:?}");
}

const SPHERE: &str = "SBT-raytracer 1.0\ncamera { position = (0,0,4); viewdir = (0,0,-1); updir = (0,1,0); }\n\
point_light { position = (2,2,4); color = (1,1,1); }\n\
sphere { material = { diffuse = (0.8, 0.2, 0.2); specular = (0.5,0.5,0.5); reflective = (0,0,0); shininess = 20; } }\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn malformed_scene_reports_file_line_column_and_writes_nothing() {
    let d = tmp("malformed");
    let scene = write(
        &d,
        "bad.ray",
        "SBT-raytracer 1.0\nsphere {\n  material = { diffuse = (1, 2 }\n}\n",
    );
    let out = d.join("out.png");
    let o = run(&["render", scene.to_str().unwrap(), out.to_str().unwrap()]);
    assert_one_line_error(&o, "bad.ray:3:");
    assert!(!out.exists());
}

#[test]
fn failed_render_keeps_an_existing_output_untouched() {
    let d = tmp("stale");
    let out = d.join("out.png");
    std::fs::write(&out, b"old").unwrap();
    let scene = write(&d, "bad.ray", "SBT-raytracer 1.0\nsphere { foo = 1; }\n");
    let o = run(&["render", scene.to_str().unwrap(), out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(&out).unwrap(), b"old");
}

#[test]
fn unknown_keyword_and_extension_are_named() {
    let d = tmp("keywords");
    let s = write(&d, "a.ray", "SBT-raytracer 1.0\nsphear { }\n");
    assert_one_line_error(&run(&["check", s.to_str().unwrap()]), "a.ray:2:1:");
    let s = write(
        &d,
        "b.ray",
        "SBT-raytracer 1.0\nspot_light { position = (0,0,0); color = (1,1,1); }\n",
    );
    assert_one_line_error(
        &run(&["check", s.to_str().unwrap()]),
        "unsupported extension 'spot_light'",
    );
}

#[test]
fn missing_scene_and_missing_texture_are_one_line_errors() {
    let d = tmp("missing");
    assert_one_line_error(
        &run(&["check", d.join("nope.ray").to_str().unwrap()]),
        "nope.ray",
    );
    let s = write(
        &d,
        "t.ray",
        "SBT-raytracer 1.0\nsquare { material = { diffuse = map(\"gone.png\"); } }\n",
    );
    assert_one_line_error(&run(&["check", s.to_str().unwrap()]), "gone.png");
}

#[test]
fn broken_texture_png_is_a_clear_error() {
    let d = tmp("brokentex");
    std::fs::write(d.join("broken.png"), b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    let s = write(
        &d,
        "t.ray",
        "SBT-raytracer 1.0\nsquare { material = { diffuse = map(\"broken.png\"); } }\n",
    );
    assert_one_line_error(&run(&["check", s.to_str().unwrap()]), "broken.png");
}

#[test]
fn absurd_sizes_are_refused() {
    let d = tmp("sizes");
    let s = write(&d, "s.ray", SPHERE);
    let out = d.join("o.png");
    for w in ["0", "100000"] {
        let o = run(&[
            "render",
            s.to_str().unwrap(),
            out.to_str().unwrap(),
            "-w",
            w,
        ]);
        assert_one_line_error(&o, "width");
    }
    let o = run(&[
        "render",
        s.to_str().unwrap(),
        out.to_str().unwrap(),
        "-r",
        "1000",
    ]);
    assert_one_line_error(&o, "depth");
    let o = run(&[
        "render",
        s.to_str().unwrap(),
        d.join("no/such/dir/o.png").to_str().unwrap(),
    ]);
    assert_one_line_error(&o, "does not exist");
    assert!(!out.exists());
}

#[test]
fn render_is_identical_for_one_and_two_threads() {
    let d = tmp("threads");
    let (a, b) = (d.join("a.png"), d.join("b.png"));
    for (out, n) in [(&a, "1"), (&b, "2")] {
        let o = run(&[
            "render",
            "@whitted",
            out.to_str().unwrap(),
            "-w",
            "96",
            "--threads",
            n,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(ba.len() > 100);
    assert_eq!(ba, bb);
    // And `diff` agrees: identical images, exit 0.
    let o = run(&["diff", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("identical: 100.00 %"));
}

#[test]
fn render_stats_count_rays_by_kind() {
    let d = tmp("stats");
    let s = write(&d, "s.ray", SPHERE);
    let o = run(&[
        "render",
        s.to_str().unwrap(),
        d.join("o.png").to_str().unwrap(),
        "-w",
        "40",
        "--stats",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    // 40x40 primary rays; nothing reflects or transmits in this scene.
    assert!(out.contains("primary      1600"), "{out}");
    assert!(out.contains("reflected    0"), "{out}");
    assert!(out.contains("refracted    0"), "{out}");
}

#[test]
fn diff_reports_difference_and_exits_one() {
    let d = tmp("diff");
    let (a, b) = (d.join("a.png"), d.join("b.png"));
    assert!(
        run(&[
            "render",
            "@whitted",
            a.to_str().unwrap(),
            "-w",
            "40",
            "-r",
            "0"
        ])
        .status
        .success()
    );
    assert!(
        run(&[
            "render",
            "@whitted",
            b.to_str().unwrap(),
            "-w",
            "40",
            "-r",
            "3"
        ])
        .status
        .success()
    );
    let dd = d.join("d.png");
    let o = run(&[
        "diff",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        dd.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(dd.exists());
    // A broken PNG is an error, not a panic.
    std::fs::write(d.join("x.png"), b"nope").unwrap();
    assert_one_line_error(
        &run(&[
            "diff",
            a.to_str().unwrap(),
            d.join("x.png").to_str().unwrap(),
        ]),
        "x.png",
    );
}

#[test]
fn check_lists_the_effects_of_the_builtin_scene() {
    let o = run(&["check", "@whitted"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    for effect in ["shadows", "transparent shadows", "reflection", "refraction"] {
        assert!(out.contains(effect), "{effect} missing in {out}");
    }
    assert!(!out.contains("textures"));
    // A diffuse-only scene calls for shadows only.
    let d = tmp("check");
    let s = write(&d, "s.ray", SPHERE);
    let out = String::from_utf8_lossy(&run(&["check", s.to_str().unwrap()]).stdout).to_string();
    assert!(out.contains("effects     shadows\n"), "{out}");
    // The course quirk: `specular` alone also sets `reflective`.
    let s = write(&d, "r.ray", &SPHERE.replace("reflective = (0,0,0);", ""));
    let out = String::from_utf8_lossy(&run(&["check", s.to_str().unwrap()]).stdout).to_string();
    assert!(out.contains("effects     shadows, reflection\n"), "{out}");
}

#[test]
fn tree_formats_and_pixel_bounds() {
    let o = run(&["tree", "@whitted", "--pixel", "150,100"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(
        text.starts_with("raytree-text v2\nscene whitted.ray (built-in)\n"),
        "{text}"
    );
    assert!(
        text.contains("\n    node 0.T.R reflected depth=2\n"),
        "{text}"
    );
    let o = run(&["tree", "@whitted", "--pixel", "150,100", "--format", "line"]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("raytree v1\n"));
    let o = run(&["tree", "@whitted", "--pixel", "150,100", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    assert_eq!(v["pixel"], serde_json::json!([150, 100]));
    assert_eq!(v["root"]["id"], "0");
    let o = run(&["tree", "@whitted", "--pixel", "150,100", "--format", "dot"]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("digraph raytree {"));
    assert_one_line_error(&run(&["tree", "@whitted", "--pixel", "300,0"]), "outside");
}

#[test]
fn bench_is_not_a_command_of_the_user_binary() {
    // The harness is `cargo run --release -p raystep-bench`: it compiles C and runs processes.
    let o = run(&["bench", "--no-povray"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("'bench' is neither a command"));
}

#[test]
fn render_and_cost_refuse_absurd_image_sizes_up_front() {
    let d = tmp("pixels");
    let s = write(&d, "s.ray", SPHERE);
    let out = d.join("o.png");
    // 16384 is a valid side, but 16384x16384 pixels would need gigabytes: refused before rendering.
    let o = run(&[
        "render",
        s.to_str().unwrap(),
        out.to_str().unwrap(),
        "-w",
        "16384",
    ]);
    assert_one_line_error(&o, "pixels");
    assert!(!out.exists());
    // `cost` checks the height its aspect ratio gives, like `render`.
    let thin = write(
        &d,
        "thin.ray",
        &SPHERE.replace("updir = (0,1,0);", "updir = (0,1,0); aspectratio = 1e-300;"),
    );
    let chart = d.join("chart.png");
    let o = run(&[
        "cost",
        thin.to_str().unwrap(),
        "--chart",
        chart.to_str().unwrap(),
    ]);
    assert_one_line_error(&o, "height");
    assert!(!chart.exists());
}

#[test]
fn output_that_is_an_input_or_not_a_regular_file_is_refused() {
    let d = tmp("outputs");
    let s = write(&d, "s.ray", SPHERE);
    // `render s.ray s.ray` would replace the scene with a PNG.
    let o = run(&["render", s.to_str().unwrap(), s.to_str().unwrap()]);
    assert_one_line_error(&o, "is the scene file");
    assert_eq!(std::fs::read_to_string(&s).unwrap(), SPHERE);
    // The same file under another name.
    let alias = d.join(".").join("s.ray");
    let o = run(&["render", s.to_str().unwrap(), alias.to_str().unwrap()]);
    assert_one_line_error(&o, "is the scene file");
    assert_eq!(std::fs::read_to_string(&s).unwrap(), SPHERE);
    // `diff -o` onto one of the compared images.
    let a = d.join("a.png");
    assert!(
        run(&[
            "render",
            s.to_str().unwrap(),
            a.to_str().unwrap(),
            "-w",
            "8"
        ])
        .status
        .success()
    );
    let before = std::fs::read(&a).unwrap();
    let o = run(&[
        "diff",
        a.to_str().unwrap(),
        a.to_str().unwrap(),
        "-o",
        a.to_str().unwrap(),
    ]);
    assert_one_line_error(&o, "is one of the compared images");
    assert_eq!(std::fs::read(&a).unwrap(), before);
    // `cost --chart`: checked before the sweep, which prints its table as it goes.
    let o = run(&[
        "cost",
        s.to_str().unwrap(),
        "-w",
        "8",
        "--chart",
        s.to_str().unwrap(),
    ]);
    assert_one_line_error(&o, "is the scene file");
    assert!(o.stdout.is_empty());
    assert_eq!(std::fs::read_to_string(&s).unwrap(), SPHERE);
    let o = run(&[
        "cost",
        s.to_str().unwrap(),
        "-w",
        "8",
        "--chart",
        d.join("no/such/dir/c.png").to_str().unwrap(),
    ]);
    assert_one_line_error(&o, "does not exist");
    assert!(o.stdout.is_empty());
    // A directory or a FIFO is not replaced by a PNG (renaming over it would), and the render is
    // not started.
    let o = run(&["render", s.to_str().unwrap(), d.to_str().unwrap()]);
    assert_one_line_error(&o, "not a regular file");
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let fifo = d.join("pipe.png");
        assert!(
            Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        let o = run(&["render", s.to_str().unwrap(), fifo.to_str().unwrap()]);
        assert_one_line_error(&o, "not a regular file");
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    }
}

/// CRC-32 (IEEE) of PNG chunks, for hand-made headers.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 == 1 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// The start of a PNG claiming `width` x `height` RGB pixels: the signature, the IHDR chunk and
/// an IDAT chunk that holds only the zlib header (the file ends there).
fn png_header(width: u32, height: u32) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(width.to_be_bytes());
    ihdr.extend(height.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    let idat = b"IDAT\x78\x9c".to_vec();
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    for chunk in [ihdr, idat] {
        png.extend((chunk.len() as u32 - 4).to_be_bytes());
        png.extend(&chunk);
        png.extend(crc32(&chunk).to_be_bytes());
    }
    png
}

#[test]
fn huge_texture_is_refused_before_decoding() {
    let d = tmp("hugetex");
    // 9000x9000 is past the 8192x8192 a texture may have; the header alone is enough to refuse.
    std::fs::write(d.join("huge.png"), png_header(9000, 9000)).unwrap();
    let s = write(
        &d,
        "t.ray",
        "SBT-raytracer 1.0\nsquare { material = { diffuse = map(\"huge.png\"); } }\n",
    );
    assert_one_line_error(
        &run(&["check", s.to_str().unwrap()]),
        "t.ray:2:33: cannot load texture 'huge.png': 9000x9000 is too large",
    );
}

#[cfg(target_os = "linux")]
#[test]
fn objfile_reads_only_the_obj_file_and_names_what_is_wrong() {
    let d = tmp("objfile");
    let head = "SBT-raytracer 1.0\npolymesh { objfile = ";
    // OBJ materials are ignored, so an `mtllib` is not even opened (this one would never end).
    std::fs::write(
        d.join("m.obj"),
        "mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let s = write(&d, "m.ray", &format!("{head}\"m.obj\"; }}\n"));
    let o = run(&["check", s.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A missing file says why.
    let s = write(&d, "n.ray", &format!("{head}\"nope.obj\"; }}\n"));
    assert_one_line_error(
        &run(&["check", s.to_str().unwrap()]),
        "n.ray:2:12: cannot load OBJ file 'nope.obj': No such file or directory",
    );
    // A FIFO (or a device) is refused without being opened: opening it could block forever.
    let fifo = d.join("pipe.obj");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let s = write(&d, "p.ray", &format!("{head}\"pipe.obj\"; }}\n"));
    assert_one_line_error(
        &run(&["check", s.to_str().unwrap()]),
        "cannot load OBJ file 'pipe.obj': not a regular file",
    );
}

#[test]
fn tree_that_branches_past_the_limit_is_refused_quickly() {
    // Eight parallel glass sheets that reflect and refract: the tree doubles at every level, so
    // at depth 40 it would have about 2^40 rays (memory ran out before this was refused).
    let d = tmp("branching");
    let mut text =
        "SBT-raytracer 1.0\ncamera { position = (0,0,3); viewdir = (0,0,-1); updir = (0,1,0); }\n\
point_light { position = (0,0,4); color = (1,1,1); }\n"
            .to_string();
    for k in 0..8 {
        text += &format!(
            "translate(0,0,{}, scale(100, square {{ material = {{ reflective = (0.5,0.5,0.5); \
             transmissive = (0.5,0.5,0.5); index = 1.5; }} }}))\n",
            -0.5 * k as f64
        );
    }
    let s = write(&d, "sheets.ray", &text);
    let start = std::time::Instant::now();
    let o = run(&[
        "tree",
        s.to_str().unwrap(),
        "--pixel",
        "150,150",
        "-r",
        "40",
        "--format",
        "json",
    ]);
    assert_one_line_error(&o, "has more than 20000 rays at depth 40");
    assert!(o.stdout.is_empty());
    assert!(start.elapsed() < std::time::Duration::from_secs(20));
    // A small depth of the same scene is dumped as before.
    let o = run(&["tree", s.to_str().unwrap(), "--pixel", "150,150", "-r", "4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[cfg(target_os = "linux")]
#[test]
fn unwritable_output_directory_is_reported_before_rendering() {
    // Nothing can be created in /proc, even by root. A render this large takes many seconds;
    // the error must come first.
    let start = std::time::Instant::now();
    let o = run(&["render", "@whitted", "/proc/raystep-test.png", "-w", "8192"]);
    assert_one_line_error(
        &o,
        "cannot write '/proc/raystep-test.png': cannot create a file in '/proc'",
    );
    assert!(
        start.elapsed() < std::time::Duration::from_secs(3),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn bad_command_lines_get_one_line_errors() {
    // clap's own messages are several lines (error, tip, usage, "For more information"); each
    // becomes one line that keeps what is wrong and the tip.
    for (args, needle) in [
        (
            &["render", "-w", "abc", "x.ray", "o.png"][..],
            "invalid value 'abc'",
        ),
        (
            &["render", "--nope", "x.ray", "o.png"][..],
            "use '-- --nope'",
        ),
        (&["rendr"][..], "a similar command exists: 'render'"),
        (
            &["render"][..],
            "required arguments were not provided: <SCENE> <OUT>",
        ),
        (&["tree", "x.ray", "--pixel", "1"][..], "'1' is not X,Y"),
        (
            &["cost", "@whitted", "--quick", "--thorough"][..],
            "cannot be used with",
        ),
        (
            &["cost", "@whitted", "--family", "speed"][..],
            "'speed' is not one of",
        ),
    ] {
        let o = run(args);
        assert_one_line_error(&o, needle);
        assert!(!String::from_utf8_lossy(&o.stderr).contains("For more information"));
    }
    // Help and version still print in full, on stdout, with status 0.
    let h = run(&["render", "--help"]);
    assert!(h.status.success());
    assert!(String::from_utf8_lossy(&h.stdout).lines().count() > 10);
    let v = run(&["--version"]);
    assert!(v.status.success());
    assert!(String::from_utf8_lossy(&v.stdout).starts_with("raystep "));
}

// ----- output files: never through a link, never over an input, standard output ---------------

/// Runs with a deadline: a command that would block (on a FIFO, say) fails the test instead of
/// hanging it.
fn run_within(args: &[&str], secs: u64) -> Output {
    let mut child = bin()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("binary runs");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(secs);
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("`raystep {}` took more than {secs} s", args.join(" "));
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

#[cfg(unix)]
fn mkfifo(p: &Path) {
    assert!(Command::new("mkfifo").arg(p).status().unwrap().success());
}

/// The names in `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[cfg(unix)]
#[test]
fn output_that_is_a_symbolic_link_is_refused_whatever_it_points_to() {
    use std::os::unix::fs::symlink;
    let d = tmp("links");
    let s = write(&d, "s.ray", SPHERE);
    let a = d.join("a.png");
    assert!(
        run(&[
            "render",
            s.to_str().unwrap(),
            a.to_str().unwrap(),
            "-w",
            "8"
        ])
        .status
        .success()
    );
    let victim = write(&d, "victim.png", "precious");
    let fifo = d.join("pipe");
    mkfifo(&fifo);
    let targets = [
        ("to-file.png", victim.clone()),
        ("to-fifo.png", fifo.clone()),
        ("to-null.png", PathBuf::from("/dev/null")),
        ("dangling.png", d.join("nowhere.png")),
    ];
    for (name, target) in &targets {
        let link = d.join(name);
        symlink(target, &link).unwrap();
        let link = link.to_str().unwrap();
        let needle = format!("it is a symbolic link (to '{}')", target.display());
        assert_one_line_error(
            &run_within(&["render", s.to_str().unwrap(), link, "-w", "8"], 20),
            &needle,
        );
        let (a, o) = (a.to_str().unwrap(), "-o");
        assert_one_line_error(&run_within(&["diff", a, a, o, link], 20), &needle);
        assert_one_line_error(
            &run_within(
                &["cost", s.to_str().unwrap(), "-w", "8", "--chart", link],
                20,
            ),
            &needle,
        );
        let m = std::fs::symlink_metadata(link).unwrap();
        assert!(m.file_type().is_symlink(), "{link} is still a link");
    }
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    assert!(!d.join("nowhere.png").exists());
    // Nothing else was created, not even a temporary file.
    let mut expected = vec!["a.png", "pipe", "s.ray", "victim.png"];
    expected.extend(targets.iter().map(|(n, _)| *n));
    expected.sort();
    assert_eq!(entries(&d), expected);
}

#[cfg(unix)]
#[test]
fn dash_and_dev_stdout_stream_the_png_to_standard_output() {
    let d = tmp("stdout");
    let s = write(&d, "s.ray", SPHERE);
    let file = d.join("o.png");
    assert!(
        run(&[
            "render",
            s.to_str().unwrap(),
            file.to_str().unwrap(),
            "-w",
            "8"
        ])
        .status
        .success()
    );
    let png = std::fs::read(&file).unwrap();
    let was_link = std::fs::symlink_metadata("/dev/stdout")
        .map(|m| m.file_type().is_symlink())
        .ok();
    for out in ["-", "/dev/stdout"] {
        let o = run(&["render", s.to_str().unwrap(), out, "-w", "8"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(o.stdout, png, "render to {out}");
        // The statistics move to standard error, so that standard output stays a PNG.
        let o = run(&["render", s.to_str().unwrap(), out, "-w", "8", "--stats"]);
        assert_eq!(o.stdout, png);
        assert!(String::from_utf8_lossy(&o.stderr).contains("primary      64"));
        // `diff -o -`: the image on standard output, the report on standard error.
        let f = file.to_str().unwrap();
        let o = run(&["diff", f, f, "-o", out]);
        assert_eq!(o.status.code(), Some(0));
        assert!(o.stdout.starts_with(b"\x89PNG\r\n\x1a\n"));
        assert!(String::from_utf8_lossy(&o.stderr).starts_with("identical: 100.00 % (64 of 64)"));
    }
    // The link /dev/stdout is still what it was (as root, a rename would have replaced it).
    assert_eq!(
        std::fs::symlink_metadata("/dev/stdout")
            .map(|m| m.file_type().is_symlink())
            .ok(),
        was_link
    );
    // A file named `-` is written as `./-`.
    let o = bin()
        .current_dir(&d)
        .args(["render", "s.ray", "./-", "-w", "8"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(o.stdout.is_empty());
    assert_eq!(std::fs::read(d.join("-")).unwrap(), png);
}

#[test]
fn output_that_is_a_texture_or_obj_file_of_the_scene_is_refused() {
    let d = tmp("inputs");
    let tex = d.join("texture-checkerboard.png");
    assert!(
        run(&["render", "@whitted", tex.to_str().unwrap(), "-w", "4"])
            .status
            .success()
    );
    std::fs::write(d.join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    let scene = SPHERE.to_string()
        + "square { material = { diffuse = map(\"texture-checkerboard.png\"); } }\n\
           polymesh { objfile = \"m.obj\"; }\n";
    write(&d, "t.ray", &scene);
    let (tex_bytes, obj_bytes) = (
        std::fs::read(&tex).unwrap(),
        std::fs::read(d.join("m.obj")).unwrap(),
    );
    let in_dir = |args: &[&str]| bin().current_dir(&d).args(args).output().unwrap();
    for out in [
        "texture-checkerboard.png",
        "./sub/../texture-checkerboard.png",
        "m.obj",
    ] {
        let o = in_dir(&["render", "t.ray", out, "-w", "8"]);
        assert_one_line_error(
            &o,
            &format!("cannot write '{out}': it is a file the scene reads ('"),
        );
        let o = in_dir(&["cost", "t.ray", "-w", "8", "--chart", out]);
        assert_one_line_error(&o, "it is a file the scene reads");
        assert!(o.stdout.is_empty());
    }
    // A hard link is the same file too, and the absolute spelling of the scene file.
    #[cfg(unix)]
    {
        std::fs::hard_link(&tex, d.join("alias.png")).unwrap();
        assert_one_line_error(
            &in_dir(&["render", "t.ray", "alias.png", "-w", "8"]),
            "a file the scene reads",
        );
        let abs = d.join("t.ray");
        assert_one_line_error(
            &in_dir(&["render", "t.ray", abs.to_str().unwrap()]),
            "it is the scene file",
        );
    }
    assert_eq!(std::fs::read(&tex).unwrap(), tex_bytes);
    assert_eq!(std::fs::read(d.join("m.obj")).unwrap(), obj_bytes);
    // Another name renders.
    assert!(
        in_dir(&["render", "t.ray", "out.png", "-w", "8"])
            .status
            .success()
    );
}

#[cfg(target_os = "linux")]
#[test]
fn a_signal_while_the_png_is_written_leaves_no_temporary_file() {
    use std::os::unix::process::ExitStatusExt;
    let d = tmp("signal");
    // Two different noisy 4096x4096 images: comparing them and encoding the (noisy) difference
    // takes long enough to be interrupted while the encoder writes.
    let noise = |seed: u64| {
        let mut x = seed;
        let mut img = raystep::imageio::Rgb8Image::new(4096, 4096);
        for b in img.data.iter_mut() {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            *b = (x >> 24) as u8;
        }
        img
    };
    let (a, b) = (d.join("a.png"), d.join("b.png"));
    raystep::imageio::write_png_atomic(&a, &noise(1)).unwrap();
    raystep::imageio::write_png_atomic(&b, &noise(2)).unwrap();
    let out = d.join("d.png");
    let args = [
        "diff",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    // The temporary file of `d.png`, once the encoder has written into it.
    let written_temp = || {
        std::fs::read_dir(&d).unwrap().map(|e| e.unwrap()).any(|e| {
            e.file_name().to_string_lossy().starts_with(".d.png.tmp-")
                && e.metadata().is_ok_and(|m| m.len() > 0)
        })
    };
    let interrupt = |cmd: &mut Command, sig: &str| {
        let mut child = cmd.stdout(std::process::Stdio::null()).spawn().unwrap();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
        while !written_temp() {
            assert!(
                child.try_wait().unwrap().is_none(),
                "ended before it could be interrupted"
            );
            assert!(
                std::time::Instant::now() < deadline,
                "no temporary file appeared"
            );
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let pid = child.id().to_string();
        assert!(
            Command::new("kill")
                .args(["-s", sig, &pid])
                .status()
                .unwrap()
                .success()
        );
        child.wait().unwrap()
    };
    for (sig, number) in [("TERM", 15), ("INT", 2), ("HUP", 1)] {
        let status = interrupt(bin().args(args), sig);
        assert_eq!(status.signal(), Some(number), "SIG{sig}: {status:?}");
        assert_eq!(entries(&d), vec!["a.png", "b.png"], "after SIG{sig}");
    }
    // Under `nohup` (SIGHUP ignored from the start), SIGHUP changes nothing: the image is written.
    let status = interrupt(
        Command::new("sh")
            .arg("-c")
            .arg("trap '' HUP; exec \"$0\" \"$@\"")
            .arg(env!("CARGO_BIN_EXE_raystep"))
            .args(args),
        "HUP",
    );
    assert_eq!(status.code(), Some(1), "{status:?}");
    assert_eq!(entries(&d), vec!["a.png", "b.png", "d.png"]);
    // About 150 MB of noise.
    std::fs::remove_dir_all(&d).unwrap();
}

// ----- inputs: regular files, bounded --------------------------------------------------------

/// A PNG header claiming `width` x `height` pixels of colour type `color` (0: grey, 2: RGB),
/// followed by the start of an IDAT chunk (the file ends there).
fn png_header_of(width: u32, height: u32, color: u8) -> Vec<u8> {
    let mut png = png_header(width, height);
    // Byte 25 is the colour type (8 signature + 8 length and type + 8 size + 1 depth); the CRC
    // of IHDR follows its 13 data bytes.
    png[25] = color;
    let crc = crc32(&png[12..29]);
    png[29..33].copy_from_slice(&crc.to_be_bytes());
    png
}

#[cfg(target_os = "linux")]
#[test]
fn scene_and_diff_inputs_must_be_regular_files_of_bounded_size() {
    let d = tmp("inputkinds");
    let start = std::time::Instant::now();
    // `check /dev/zero` read 2 GB before failing.
    assert_one_line_error(
        &run_within(&["check", "/dev/zero"], 20),
        "/dev/zero: cannot read: not a regular file (a character device)",
    );
    let fifo = d.join("fifo.ray");
    mkfifo(&fifo);
    let f = fifo.to_str().unwrap();
    assert_one_line_error(
        &run_within(&["check", f], 20),
        "cannot read: not a regular file (a FIFO)",
    );
    assert_one_line_error(
        &run_within(&["check", d.to_str().unwrap()], 20),
        "cannot read: is a directory",
    );
    // A sparse file past the limit is refused from its size, without reading it.
    let big = d.join("big.ray");
    std::fs::File::create(&big)
        .unwrap()
        .set_len((1 << 30) + 1)
        .unwrap();
    assert_one_line_error(
        &run_within(&["check", big.to_str().unwrap()], 20),
        "cannot read: the file is too large (1073741825 bytes; at most 1073741824)",
    );
    // `diff ok.png fifo.png` waited forever for a writer.
    let ok = d.join("ok.png");
    assert!(
        run(&["render", "@whitted", ok.to_str().unwrap(), "-w", "8"])
            .status
            .success()
    );
    let ok = ok.to_str().unwrap();
    assert_one_line_error(
        &run_within(&["diff", ok, f], 20),
        &format!("cannot read '{f}': not a regular file (a FIFO)"),
    );
    assert_one_line_error(
        &run_within(&["diff", "/dev/zero", ok], 20),
        "cannot read '/dev/zero': not a regular file",
    );
    assert!(start.elapsed() < std::time::Duration::from_secs(20));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn diff_refuses_images_larger_than_a_render_from_their_header() {
    let d = tmp("hugediff");
    // Two 20000x20000 grey PNGs took a minute and 3.5 GB; the header says enough.
    let huge = d.join("huge.png");
    std::fs::write(&huge, png_header_of(20000, 20000, 0)).unwrap();
    let h = huge.to_str().unwrap();
    assert_one_line_error(
        &run_within(&["diff", h, h], 20),
        &format!(
            "cannot read '{h}': a 20000x20000 image is too large to compare: 400000000 pixels, at most 67108864"
        ),
    );
    // One row more than 8192x8192 is refused, 8192x8192 itself is read (and found truncated).
    std::fs::write(&huge, png_header_of(8192, 8193, 0)).unwrap();
    assert_one_line_error(&run_within(&["diff", h, h], 20), "too large to compare");
    std::fs::write(&huge, png_header_of(8192, 8192, 0)).unwrap();
    let o = run_within(&["diff", h, h], 20);
    assert_one_line_error(&o, &format!("cannot read '{h}'"));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("too large"));
}

#[cfg(unix)]
#[test]
fn a_latin1_texture_name_names_its_file() {
    use std::os::unix::ffi::OsStrExt;
    let d = tmp("latin1");
    // `té.png` written by a Latin-1 editor: the name is the byte 0xE9, not UTF-8.
    let tex = d.join(std::ffi::OsStr::from_bytes(b"t\xe9.png"));
    raystep::imageio::write_png_atomic(&tex, &raystep::imageio::Rgb8Image::new(2, 2)).unwrap();
    let mut scene = SPHERE.as_bytes().to_vec();
    scene.extend_from_slice(
        b"// d\xe9mo\nsquare { material = { diffuse = map(\"t\xe9.png\"); } }\n",
    );
    std::fs::write(d.join("l.ray"), &scene).unwrap();
    let s = d.join("l.ray");
    let o = run(&["check", s.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("textures"));
    let out = d.join("l.png");
    assert!(
        run(&[
            "render",
            s.to_str().unwrap(),
            out.to_str().unwrap(),
            "-w",
            "8"
        ])
        .status
        .success()
    );
    // And a missing one is named with its byte shown.
    std::fs::remove_file(&tex).unwrap();
    assert_one_line_error(
        &run(&["check", s.to_str().unwrap()]),
        "cannot load texture 't\\xE9.png': ",
    );
}

// ----- what reaches the terminal ---------------------------------------------------------------

#[test]
fn control_characters_never_reach_the_terminal_in_errors() {
    let d = tmp("controls");
    let evil = "\u{1b}]0;PWNED\u{7}\u{1b}[31m";
    let s = write(
        &d,
        "m.ray",
        &format!("{SPHERE}box {{ material = \"{evil}\"; }}\n"),
    );
    let o = run(&["check", s.to_str().unwrap()]);
    assert_one_line_error(&o, "unknown material '\\u{1b}]0;PWNED\\u{7}\\u{1b}[31m'");
    assert!(
        !o.stderr.iter().any(|&b| b < 0x20 && b != b'\n'),
        "{:?}",
        o.stderr
    );
    // A file name carries them too.
    #[cfg(unix)]
    {
        let name = d.join("a\u{1b}[2Jb.ray");
        let o = run(&["check", name.to_str().unwrap()]);
        assert_one_line_error(&o, "a\\u{1b}[2Jb.ray: cannot read: ");
        assert!(!o.stderr.contains(&0x1b));
        let o = run(&[
            "render",
            "@whitted",
            d.join("x\u{7}/o.png").to_str().unwrap(),
        ]);
        assert_one_line_error(&o, "x\\u{7}");
        assert!(!o.stderr.contains(&0x07));
    }
}

#[cfg(unix)]
#[test]
fn a_newline_in_the_scene_file_name_stays_inside_the_tree_header() {
    let d = tmp("newline");
    let s = write(&d, "two\nlines.ray", SPHERE);
    let o = run(&["tree", s.to_str().unwrap(), "--pixel", "150,150", "-r", "0"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[..2], ["raytree-text v2", "scene two\\nlines.ray"]);
    assert!(lines[2].starts_with("pixel 150,150 "), "{text}");
    assert_eq!(lines[3], "node 0 primary depth=0", "{text}");
    let args = [s.to_str().unwrap(), "--pixel", "150,150", "-r", "0"];
    let o = run(&[&["tree", "--format", "line"][..], &args].concat());
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "raytree v1");
    assert!(
        lines[1].starts_with("scene two\\nlines.ray | pixel 150,150 "),
        "{text}"
    );
    assert!(lines[2].starts_with("0 primary "), "{text}");
}

#[test]
fn a_huge_face_index_is_printed_in_scientific_notation() {
    let d = tmp("faceindex");
    let s = write(
        &d,
        "f.ray",
        "SBT-raytracer 1.0\ntrimesh { points = ((0,0,0),(1,0,0),(0,1,0)); faces = ((0,1,1e300)); }\n",
    );
    let o = run(&["check", s.to_str().unwrap()]);
    assert_one_line_error(
        &o,
        "bad face in trimesh: (0, 1, 1e300): index 1e300 is out of range for 3 points",
    );
    assert!(
        o.stderr.len() < 200,
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[cfg(target_os = "linux")]
#[test]
fn a_png_is_not_written_to_a_terminal() {
    // `script` (util-linux) runs the command on a pseudo-terminal.
    let Ok(o) = Command::new("script")
        .args([
            "-qec",
            &format!("{} render @whitted - -w 8", env!("CARGO_BIN_EXE_raystep")),
            "/dev/null",
        ])
        .output()
    else {
        eprintln!("skipped: no `script` to make a terminal");
        return;
    };
    let shown = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(2), "{shown}");
    assert!(
        shown.contains("error: cannot write '-': standard output is a terminal; redirect it to a file or a pipe"),
        "{shown}"
    );
    assert!(!shown.contains("PNG"), "{shown}");
}

#[test]
fn cost_prints_json_and_writes_a_chart_only_when_asked() {
    let d = tmp("cost");
    write(&d, "s.ray", SPHERE);
    let cost = |extra: &[&str]| {
        let o = bin()
            .current_dir(&d)
            .args(["cost", "s.ray", "--quick", "-w", "8"])
            .args(extra)
            .output()
            .expect("binary runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // Not a terminal: no progress bar on stderr.
        assert!(
            o.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        o
    };
    let o = cost(&["--json", "--family", "epsilon", "--family", "depth"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    let fams = v["families"].as_array().unwrap();
    // In the order of the table (depth first), whatever the order asked.
    assert_eq!(fams.len(), 2);
    assert_eq!(
        (fams[0]["family"].as_str(), fams[1]["family"].as_str()),
        (Some("depth"), Some("epsilon"))
    );
    assert_eq!(fams[1]["reference"], "auto epsilon");
    for f in fams {
        for r in f["rows"].as_array().unwrap() {
            assert!(!r["time_ms"]["runs"].as_array().unwrap().is_empty());
            assert!(r["rays"]["total"].as_u64().unwrap() >= 64);
        }
    }
    // The table, and nothing written: the directory holds only the scene.
    let o = cost(&["--family", "depth"]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("vs depth 16"), "{table}");
    assert!(table.lines().all(|l| l.chars().count() <= 80), "{table}");
    let files = || {
        let mut f: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        f.sort();
        f
    };
    assert_eq!(files(), ["s.ray"]);
    // With --chart, a PNG there and a line naming it.
    let o = cost(&["--family", "depth", "--chart", "c.png"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("chart: c.png"));
    assert_eq!(files(), ["c.png", "s.ray"]);
    let png = std::fs::read(d.join("c.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

/// The `objfile` size limit end to end (its message is checked in the library's tests): one line,
/// exit status 2, no abort.
#[test]
fn a_huge_objfile_is_one_error_line_and_status_2() {
    let d = std::env::temp_dir().join(format!("raystep-cli-objfile-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let start = std::time::Instant::now();
    // A sparse file of 3 GiB of zeros (it takes no space on disk).
    std::fs::File::create(d.join("sparse.obj"))
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    std::fs::write(
        d.join("s.ray"),
        "SBT-raytracer 1.0\ntrimesh { objfile = \"sparse.obj\"; }\n",
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_raystep"))
        .args(["check", d.join("s.ray").to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("the file is too large (3221225472 bytes"),
        "{err}"
    );
    assert!(start.elapsed() < std::time::Duration::from_secs(10));
    let _ = std::fs::remove_dir_all(&d);
}
