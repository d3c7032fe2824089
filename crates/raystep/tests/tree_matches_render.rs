//! The ray tree of a pixel is the renderer's own computation: for every pixel of several scenes the
//! tree's colour (linear and 8-bit, and the JSON's `rgb8`) equals the rendered image's pixel,
//! exactly. Scenes: the built-in Whitted scene, every scene of `scenes/tests/`, and, when
//! `../shared/reference` exists beside the repository, every reference scene at width 60 (skipped
//! with a note otherwise, so the test also runs in a user's clone).
//!
//! The dumps' invariants are checked along the way: the text dump is deterministic, starts with
//! `raytree v1`, ends with the `color linear ... rgb8 (r g b)` line, never prints `-0.000000`; the
//! JSON has `schema`, `pixel`, `rgb8` and a `root` whose nodes all have `id`, `kind` and
//! `children`, with one JSON node per tree node.

use crate::helpers::ray_files;
use std::path::{Path, PathBuf};

use raystep::parse::{load_scene, parse_scene};
use raystep::render::{RenderSettings, render};
use raystep::trace::{EpsilonPolicy, Mistake, Mistakes, TraceOptions};
use raystep::tree::{PixelTree, record_pixel, to_dot, to_json, to_text};
use raystep::world::World;
use serde_json::Value;

/// How thoroughly the dumps of each pixel are checked.
#[derive(Clone, Copy)]
enum Dumps {
    /// Text (twice, for determinism), JSON and DOT of every pixel.
    All,
    /// The JSON `rgb8` of every pixel; the full text/JSON/DOT checks on every `n`-th pixel.
    Every(usize),
}

fn manifest() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// Walks a JSON node: every node has `id`, `kind`, `children`; a child's id extends its parent's.
/// Returns the number of nodes.
fn check_json_node(n: &Value, what: &str) -> usize {
    let id = n["id"]
        .as_str()
        .unwrap_or_else(|| panic!("{what}: node without id: {n}"));
    let kind = n["kind"]
        .as_str()
        .unwrap_or_else(|| panic!("{what}: node {id} without kind"));
    assert!(
        ["primary", "shadow", "reflected", "refracted"].contains(&kind),
        "{what}: node {id} kind {kind}"
    );
    let children = n["children"]
        .as_array()
        .unwrap_or_else(|| panic!("{what}: node {id} without children"));
    let mut count = 1;
    for c in children {
        let cid = c["id"].as_str().unwrap_or_default();
        let rest = cid.strip_prefix(id).and_then(|r| r.strip_prefix('.'));
        assert!(
            rest.is_some_and(|r| !r.contains('.')),
            "{what}: child id {cid} does not extend {id} by one step"
        );
        let expect_kind = match rest.unwrap().chars().next() {
            Some('L') => "shadow",
            Some('R') => "reflected",
            Some('T') => "refracted",
            _ => panic!("{what}: child id {cid}"),
        };
        assert_eq!(c["kind"], expect_kind, "{what}: node {cid}");
        count += check_json_node(c, what);
    }
    count
}

fn check_text(world: &World, t: &PixelTree, what: &str) {
    let text = to_text(world, t);
    assert_eq!(
        text,
        to_text(world, &record_pixel(world, &t.settings, t.x, t.y)),
        "{what}: text dump not deterministic"
    );
    assert!(text.starts_with("raytree v1\n"), "{what}: {text}");
    assert!(
        !text.contains("-0.000000"),
        "{what}: negative zero printed:\n{text}"
    );
    assert!(
        !text.contains("NaN") && !text.contains("nan"),
        "{what}: NaN printed:\n{text}"
    );
    let lines: Vec<&str> = text.lines().collect();
    // Header (and the teaching switches' line when one is on), one line per node, the colour line.
    let head = if t.settings.opts.mistakes.is_empty() {
        2
    } else {
        3
    };
    assert_eq!(lines.len(), t.nodes.len() + head + 1, "{what}:\n{text}");
    if head == 3 {
        assert!(
            lines[2].starts_with("WRONG ON PURPOSE: mistakes "),
            "{what}"
        );
    }
    for (line, n) in lines[head..lines.len() - 1].iter().zip(&t.nodes) {
        assert!(
            line.starts_with(&format!("{} {} ", n.id, n.start.kind.name())),
            "{what}: {line}"
        );
    }
    let last = *lines.last().unwrap();
    let [r, g, b] = t.rgb8();
    assert!(
        last.starts_with("color linear ("),
        "{what}: last line {last}"
    );
    assert!(
        last.ends_with(&format!(") rgb8 ({r} {g} {b})")),
        "{what}: last line {last}"
    );
    assert!(text.ends_with('\n'));
}

fn check_json(j: &Value, t: &PixelTree, what: &str) {
    assert_eq!(j["schema"], "raystep-raytree/1", "{what}");
    assert_eq!(j["pixel"], serde_json::json!([t.x, t.y]), "{what}");
    let root = &j["root"];
    assert_eq!(root["id"], "0", "{what}");
    assert_eq!(root["kind"], "primary", "{what}");
    assert_eq!(
        check_json_node(root, what),
        t.nodes.len(),
        "{what}: JSON node count"
    );
    // The JSON is valid JSON text that reads back with the same structure. (Not compared whole:
    // serde_json without its `float_roundtrip` feature may read a float back 1 ulp off.)
    let s = serde_json::to_string(j).unwrap();
    let back: Value = serde_json::from_str(&s).unwrap();
    for key in [
        "schema",
        "scene",
        "pixel",
        "course_ij",
        "image",
        "depth",
        "epsilon",
        "rgb8",
    ] {
        assert_eq!(back[key], j[key], "{what}: {key}");
    }
    assert_eq!(
        check_json_node(&back["root"], what),
        t.nodes.len(),
        "{what}"
    );
}

fn check_dot(world: &World, t: &PixelTree, what: &str) {
    let dot = to_dot(world, t);
    assert!(
        dot.starts_with("digraph raytree {\n") && dot.ends_with("}\n"),
        "{what}"
    );
    assert_eq!(
        dot.matches(" -> ").count(),
        t.nodes.len() - 1,
        "{what}: one edge per non-root node"
    );
}

/// Renders the scene and checks the tree of every pixel against it. Returns the number of pixels.
fn check_scene(world: &World, what: &str, s: &RenderSettings, dumps: Dumps) -> usize {
    let r = render(world, s, None);
    assert_eq!((r.image.width, r.image.height), (s.width, s.height));
    let mut k = 0usize;
    for y in 0..s.height {
        for x in 0..s.width {
            let t = record_pixel(world, s, x, y);
            let at = format!(
                "{what} w={} depth={} pixel {x},{y}",
                s.width, s.opts.max_depth
            );
            let png = r.image.get(x, y);
            assert_eq!(t.rgb8(), png, "{at}: tree rgb8 vs rendered pixel");
            // The linear colour too, bit for bit: the same recursion, not a re-implementation.
            let lin = r.linear[(y * s.width + x) as usize];
            assert_eq!(
                t.color.to_array().map(f64::to_bits),
                lin.to_array().map(f64::to_bits),
                "{at}"
            );
            if t.color.is_finite() {
                assert_eq!(
                    t.nodes[0].color, t.color,
                    "{at}: root colour vs pixel colour"
                );
            }
            assert_eq!(t.nodes[0].id, "0");
            let j = to_json(world, &t);
            assert_eq!(j["rgb8"], serde_json::json!(png), "{at}: JSON rgb8");
            let full = match dumps {
                Dumps::All => true,
                Dumps::Every(n) => k % n == 0,
            };
            if full {
                check_text(world, &t, &at);
                check_json(&j, &t, &at);
                check_dot(world, &t, &at);
            }
            k += 1;
        }
    }
    k
}

fn opts(depth: u32) -> TraceOptions {
    TraceOptions {
        max_depth: depth,
        ..TraceOptions::default()
    }
}

fn test_scenes() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(manifest().join("scenes/tests"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ray"))
        .collect();
    v.sort();
    v
}

#[test]
fn builtin_whitted_every_pixel() {
    let scene = raystep::builtin::whitted().unwrap();
    let world = World::new(scene);
    let s = RenderSettings::for_width(&world, 80, opts(3));
    let n = check_scene(&world, "whitted (built-in)", &s, Dumps::Every(7));
    assert_eq!(n, (s.width * s.height) as usize);
    // Other settings go through the same recursion too.
    for o in [
        opts(0),
        opts(5),
        TraceOptions {
            epsilon: EpsilonPolicy::Auto,
            ..opts(3)
        },
        TraceOptions {
            epsilon: EpsilonPolicy::Zero,
            ..opts(3)
        },
        TraceOptions {
            transparent_shadows: false,
            threshold: 0.05,
            ..opts(3)
        },
    ] {
        let s = RenderSettings::for_width(&world, 32, o);
        check_scene(&world, "whitted (built-in)", &s, Dumps::Every(5));
    }
}

#[test]
fn every_teaching_switch_keeps_tree_equal_to_pixel() {
    // Each mistake alone and all of them together, on scenes where each one shows: the built-in
    // scene (glass, mirror, shadows) and the lessons' ellipsoid (a non-uniform scale) and glass.
    let mut sets: Vec<Mistakes> = Mistake::ALL
        .iter()
        .map(|m| Mistakes::NONE.with(*m))
        .collect();
    sets.push(Mistake::ALL.into_iter().collect());
    let scenes = [
        ("whitted.ray", raystep::builtin::WHITTED),
        (
            "ellipsoid.ray",
            include_str!("../../../scenes/lessons/ellipsoid.ray"),
        ),
        (
            "glass.ray",
            include_str!("../../../scenes/lessons/glass.ray"),
        ),
    ];
    for (name, text) in scenes {
        let world = World::new(parse_scene(text, name, None).unwrap());
        for m in &sets {
            let o = TraceOptions {
                mistakes: *m,
                ..opts(3)
            };
            let s = RenderSettings::for_width(&world, 24, o);
            let what = format!("{name} with {}", m.names());
            check_scene(&world, &what, &s, Dumps::Every(5));
        }
    }
}

#[test]
fn test_scenes_every_pixel() {
    let files = test_scenes();
    assert!(files.len() >= 8, "{files:?}");
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let src = std::fs::read_to_string(f).unwrap();
        let scene = parse_scene(&src, &format!("scenes/tests/{name}"), f.parent())
            .unwrap_or_else(|e| panic!("{e}"));
        let world = World::new(scene);
        for (width, depth) in [(20, 3), (33, 0), (33, 5)] {
            let s = RenderSettings::for_width(&world, width, opts(depth));
            check_scene(&world, &name, &s, Dumps::All);
        }
    }
}

#[test]
fn reference_scenes_every_pixel() {
    let dir = manifest().join("../shared/reference");
    if !dir.is_dir() {
        println!(
            "note: {} not found; skipping the reference scenes",
            dir.display()
        );
        return;
    }
    let mut files = Vec::new();
    ray_files(&dir, &mut files);
    files.sort();
    assert!(!files.is_empty());
    let mut pixels = 0;
    for f in &files {
        let what = f.strip_prefix(&dir).unwrap_or(f).display().to_string();
        let scene = load_scene(f).unwrap_or_else(|e| panic!("{e}"));
        let world = World::new(scene);
        let s = RenderSettings::for_width(&world, 60, opts(3));
        pixels += check_scene(&world, &what, &s, Dumps::Every(11));
    }
    println!(
        "{} reference scenes, {pixels} pixels: tree colour == rendered pixel",
        files.len()
    );
}

#[test]
fn a_limited_tree_is_the_tree_or_nothing() {
    let world = World::new(raystep::builtin::whitted().unwrap());
    let s = RenderSettings::for_width(&world, 60, TraceOptions::default());
    for (x, y) in [(30, 20), (20, 30), (45, 40), (0, 0)] {
        let full = record_pixel(&world, &s, x, y);
        let n = full.nodes.len();
        // Within the limit (even exactly at it): the same tree, node for node.
        for limit in [n, n + 1, raystep::tree::MAX_TREE_NODES] {
            let t = raystep::tree::record_pixel_limited(&world, &s, x, y, limit)
                .unwrap_or_else(|| panic!("{x},{y}: {n} nodes refused with limit {limit}"));
            assert_eq!(t.nodes, full.nodes, "{x},{y}");
            assert_eq!(t.color, full.color, "{x},{y}");
        }
        if n > 1 {
            assert!(raystep::tree::record_pixel_limited(&world, &s, x, y, n - 1).is_none());
        }
    }
}

#[test]
fn an_exploding_tree_is_refused_and_a_cancelled_one_is_dropped() {
    use raystep::tree::{MAX_TREE_NODES, Unrecorded, record_pixel_within};
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    let scene = load_scene(&manifest().join("scenes/tests/exploding_tree.ray")).unwrap();
    let world = World::new(scene);
    let at = |depth| RenderSettings::for_width(&world, 40, opts(depth));
    // Over the limit from depth 21 (17323 rays at depth 20): refused, however deep.
    let t = record_pixel_within(&world, &at(20), 20, 15, MAX_TREE_NODES, None).unwrap();
    assert_eq!(t.nodes.len(), 17323);
    for depth in [21, 40, 64] {
        let r = record_pixel_within(&world, &at(depth), 20, 15, MAX_TREE_NODES, None);
        assert_eq!(r.err(), Some(Unrecorded::TooLarge), "depth {depth}");
    }
    // A raised flag gives no tree, even a small one; a lowered one changes nothing.
    let raised = Arc::new(AtomicBool::new(true));
    let r = record_pixel_within(&world, &at(3), 20, 15, MAX_TREE_NODES, Some(raised));
    assert_eq!(r.err(), Some(Unrecorded::Cancelled));
    let lowered = Arc::new(AtomicBool::new(false));
    let t = record_pixel_within(&world, &at(5), 20, 15, MAX_TREE_NODES, Some(lowered)).unwrap();
    assert_eq!(t.nodes, record_pixel(&world, &at(5), 20, 15).nodes);
}
