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
    assert!(text.starts_with("raytree v1\n"));
    let o = run(&["tree", "@whitted", "--pixel", "150,100", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("valid JSON");
    assert_eq!(v["pixel"], serde_json::json!([150, 100]));
    assert_eq!(v["root"]["id"], "0");
    let o = run(&["tree", "@whitted", "--pixel", "150,100", "--format", "dot"]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("digraph raytree {"));
    assert_one_line_error(&run(&["tree", "@whitted", "--pixel", "300,0"]), "outside");
}

#[test]
fn bench_with_a_missing_reference_directory_fails_at_once() {
    let d = tmp("bench-ref");
    let keep = d.join("keep");
    let o = run(&[
        "bench",
        "--no-povray",
        "--reference",
        "/nonexistent-raystep-reference",
        "--keep",
        keep.to_str().unwrap(),
    ]);
    assert_one_line_error(
        &o,
        "--reference '/nonexistent-raystep-reference' is not a directory",
    );
    // Nothing was generated: the check comes before the benchmark's scenes are written.
    assert!(!keep.exists());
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
    // 9000x9000 texels would take about 2 GB as colours; the header alone is enough to refuse.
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
        (&["rendr"][..], "a similar subcommand exists: 'render'"),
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
