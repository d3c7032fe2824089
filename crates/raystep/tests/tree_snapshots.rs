//! Ray-tree snapshots of the analytic scenes in `scenes/tests/`: for each case the tree of one pixel
//! is recorded through the renderer's own recursion (`raystep::tree::record_pixel`), its key facts
//! are asserted against values computed here by hand, and its `raytree v1` text dump is
//! snapshotted with insta (`tests/snapshots/main__tree_snapshots__*.snap`).
//!
//! # How the snapshots were checked
//!
//! Every snapshot was read line by line and checked against an independent calculation:
//! `tests/snapshots/verify_trees.py`, a from-scratch Whitted tracer in plain Python written from
//! the conventions of `spec/trace-format.md` §1.5-1.12 (not from raystep's code: it intersects
//! triangles by plane + barycentric areas instead of Möller-Trumbore, solves the sphere with the
//! textbook quadratic formula, inverts the transforms by cofactors), with the scenes transcribed by
//! hand from the `.ray` files. It recomputes, for every node of every snapshot, the ray origin and
//! direction, the hit t, point, geometric and shading normal and side, the material, the ambient
//! term, per light L, N.L, H, N.H, the distance and its attenuation, the shadow ray's crossings
//! (object, t, point, kt) and its attenuation, the diffuse, specular and added terms, kr and R,
//! n_i, n_t, cos_i, sin²θt, T or TIR, the node's colour, why it ended, and the pixel's linear and
//! 8-bit colour, prints them in the `raytree v1` line format and compares the whole dump with the
//! `.snap` file: `python3 crates/raystep/tests/snapshots/verify_trees.py` reports all nine snapshots identical.
//! On top of that, the analytic values in each test's assertions were derived by hand (in the
//! comments of each test and in the scene's header comment).
//!
//! Key values, checked by both (snapshot: hit t; N.L; shadow; final linear colour; bytes):
//!
//! | snapshot | checked |
//! |---|---|
//! | `miss` | no hit; (0, 0, 0); (0 0 0) |
//! | `opaque_shadow` | t = 5; N.L = 0.8, fdist = 1/25; blocked at t = 2, (1.2, 0, 1.6); ka I_a = (0.1, 0.2, 0.3); (25 51 76) |
//! | `transparent_shadow` | t = 5; N.L = 0.8, N.H = 3/sqrt 10; crossings t = 2, 3, 5.5, 6.5, shadow = 0.5^2 (0.9, 0.8, 0.7)^2 = (0.2025, 0.16, 0.1225); 0.1 + shadow (0.64 + 0.2 * 0.9^5) = (0.253515, 0.221296, 0.192867); (64 56 49) |
//! | `mirror_chain_depth3` / `_depth5` | t = sqrt 2 then 2 sqrt 2; points (±1, 0, -(2k+1)); N.L = 1/sqrt 26, 1/sqrt 18, ...; end depth limit at 0.R.R.R / 0.R.R.R.R.R; (0.224610, 0.087434, 0.202115) (57 22 51) / (0.252159, 0.097406, 0.224423) (64 24 57) |
//! | `refract_sphere` | air of index a = 1.0003: t = 5 - sqrt 0.75, sin²θt = (a/1.5)²/4 (1/9 for a = 1); chord 2 cos θt, sin²θt = 1/4 leaving; inner ambient 0.018, inner shadow 0.9 (one crossing); wall t = 2.156002; (0.424033, 0.814230, 0.492352); (108 207 125) |
//! | `tir_box` | t = 2 sqrt 2, sin²θt = a²/4.5, T = (sin θt, 0, -cos θt) with sin θt = a sqrt 2 / 3; side t = 0.75 / sin θt, sin²θt = 2.25/a² - 0.5 > 1: TIR; 0.T.R TIR again, light behind; 0.T.R.R back face, depth limit; (0.166191, 0.166191, 0.260074); (42 42 66) |
//! | `trimesh_normals` | t = 5, bary (0.25, 0.25, 0.5), ns = normalize(0.15, 0.15, 0.9); N.L = 0.927173; (1.190744, 1.190744, 0.677158); (255 255 172) |
//! | `nonuniform_scale` | p = (0, 3, 5)/13, t = sqrt(3609)/13, n = normalize(0, 48, 5); N.L = 0.776562; (0.175343, 0.262999, 0.701280); (44 67 178) |
//!
//! To regenerate after an intended format change:
//! `INSTA_UPDATE=always cargo test --release -p raystep --test main tree_snapshots`, then read every changed
//! `.snap` and re-run the Python check.

use std::path::Path;

use glam::DVec3;
use raystep::parse::parse_scene;
use raystep::render::RenderSettings;
use raystep::trace::{AIR_INDEX, EndReason, RayKind, TraceOptions};
use raystep::tree::{Node, PixelTree, record_pixel, to_text};
use raystep::world::World;

const TOL: f64 = 1e-9;

/// Loads `scenes/tests/<name>.ray` under the stable relative name `scenes/tests/<name>.ray` (the
/// dump's header shows the scene name, so it must not contain the checkout's absolute path).
fn load(name: &str) -> World {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes/tests");
    let file = dir.join(format!("{name}.ray"));
    let src = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let scene = parse_scene(&src, &format!("scenes/tests/{name}.ray"), Some(&dir))
        .unwrap_or_else(|e| panic!("{e}"));
    World::new(scene)
}

fn record(world: &World, width: u32, depth: u32, x: u32, y: u32) -> PixelTree {
    let opts = TraceOptions {
        max_depth: depth,
        ..TraceOptions::default()
    };
    let s = RenderSettings::for_width(world, width, opts);
    record_pixel(world, &s, x, y)
}

fn ids(t: &PixelTree) -> Vec<&str> {
    t.nodes.iter().map(|n| n.id.as_str()).collect()
}

fn node<'a>(t: &'a PixelTree, id: &str) -> &'a Node {
    t.node(id)
        .unwrap_or_else(|| panic!("no node {id} in {:?}", ids(t)))
}

#[track_caller]
fn close(a: f64, b: f64) {
    assert!((a - b).abs() < TOL, "{a} != {b}");
}

#[track_caller]
fn close3(a: DVec3, b: DVec3) {
    assert!((a - b).abs().max_element() < TOL, "{a} != {b}");
}

/// The hit t, point and (flipped) shading normal of a node.
#[track_caller]
fn hit_of(n: &Node) -> (f64, DVec3, DVec3) {
    let h = n
        .hit
        .as_ref()
        .unwrap_or_else(|| panic!("node {} has no hit", n.id));
    (h.hit.t, h.hit.point, h.normal)
}

/// Snell's law written out independently: `T = eta d + (eta cos_i - cos_t) N`.
fn snell(d: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let cos_i = -d.dot(n);
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    (k >= 0.0).then(|| (eta * d + (eta * cos_i - k.sqrt()) * n).normalize())
}

/// The centre pixel of a 20-wide square image: PNG (10, 9) = course (10, 10), whose corner is the
/// image-plane centre, so its primary ray is exactly the camera's view direction.
const CX: u32 = 10;
const CY: u32 = 9;

#[test]
fn miss() {
    let w = load("miss");
    let t = record(&w, 20, 3, CX, CY);
    assert_eq!(ids(&t), ["0"]);
    let root = node(&t, "0");
    assert_eq!(root.start.kind, RayKind::Primary);
    close3(root.start.dir, DVec3::NEG_Z);
    assert!(root.hit.is_none());
    assert_eq!(root.end, Some(EndReason::Miss));
    assert_eq!(t.color, DVec3::ZERO);
    assert_eq!(t.rgb8(), [0, 0, 0]);
    // The scene is not empty: a pixel on the right (course i = 17, direction (0.35, 0, -1) before
    // normalizing, through the sphere at (2, 0, -5)) does hit.
    let hit = record(&w, 20, 3, 17, CY);
    assert!(hit.nodes[0].hit.is_some());
    insta::assert_snapshot!("miss", to_text(&w, &t));
}

#[test]
fn opaque_shadow() {
    let w = load("opaque_shadow");
    let t = record(&w, 20, 3, CX, CY);
    assert_eq!(ids(&t), ["0", "0.L1"]);
    let root = node(&t, "0");
    let (th, p, n) = hit_of(root);
    close(th, 5.0);
    close3(p, DVec3::ZERO);
    close3(n, DVec3::Z);
    let (term, shadow_node) = root.lights[0];
    assert_eq!(shadow_node, Some(1));
    close3(term.l, DVec3::new(0.6, 0.0, 0.8)); // (3, 0, 4) / 5
    close(term.n_dot_l, 0.8);
    close(term.distance.unwrap(), 5.0);
    close(term.distance_attenuation, 1.0 / 25.0); // default (a, b, c) = (0, 0, 1)
    assert_eq!(term.shadow_attenuation, DVec3::ZERO);
    assert_eq!(term.contribution, DVec3::ZERO);
    let sh = node(&t, "0.L1");
    assert_eq!(sh.start.kind, RayKind::Shadow);
    assert_eq!(sh.end, Some(EndReason::Blocked));
    // The sphere (object 1, radius 0.5 about (1.5, 0, 2) = 2.5 L) is met 0.5 before its centre.
    assert_eq!(sh.crossings.len(), 1);
    assert_eq!(sh.crossings[0].object, 1);
    close(sh.crossings[0].t, 2.0);
    close3(sh.crossings[0].point, DVec3::new(1.2, 0.0, 1.6));
    // Only ka * I_a = (0.2, 0.4, 0.6) * 0.5 remains; bytes (int)(255 c) = 25, 51, 76.
    close3(t.color, DVec3::new(0.1, 0.2, 0.3));
    assert_eq!(t.rgb8(), [25, 51, 76]);
    insta::assert_snapshot!("opaque_shadow", to_text(&w, &t));
}

#[test]
fn transparent_shadow_is_the_product_of_four_kt() {
    let w = load("transparent_shadow");
    let t = record(&w, 20, 3, CX, CY);
    assert_eq!(ids(&t), ["0", "0.L1"]);
    let root = node(&t, "0");
    let (th, p, _) = hit_of(root);
    close(th, 5.0);
    close3(p, DVec3::ZERO);
    let sh = node(&t, "0.L1");
    assert_eq!(sh.end, Some(EndReason::ReachedLight));
    // Along L = (0.6, 0, 0.8) the spheres (radius 0.5) are centred at t = 2.5 and t = 6.
    let ka = DVec3::splat(0.5);
    let kb = DVec3::new(0.9, 0.8, 0.7);
    let expect = [(1u32, 2.0, ka), (1, 3.0, ka), (2, 5.5, kb), (2, 6.5, kb)];
    assert_eq!(sh.crossings.len(), 4);
    for (c, (obj, tc, kt)) in sh.crossings.iter().zip(expect) {
        assert_eq!(c.object, obj);
        close(c.t, tc);
        close3(c.point, tc * DVec3::new(0.6, 0.0, 0.8));
        assert_eq!(c.kt, kt);
    }
    let product = ka * ka * kb * kb;
    close3(product, DVec3::new(0.2025, 0.16, 0.1225));
    close3(sh.color, product);
    let (term, _) = root.lights[0];
    close3(term.shadow_attenuation, product);
    close(term.distance_attenuation, 1.0);
    // Floor: N = z, V = z, L = (0.6, 0, 0.8): H = normalize(0.6, 0, 1.8), N.H = 3 / sqrt 10.
    let n_dot_h = 3.0 / 10f64.sqrt();
    close(term.n_dot_h, n_dot_h);
    let diffuse = 0.8 * 0.8;
    let specular = 0.2 * n_dot_h.powi(10);
    close3(term.contribution, product * (diffuse + specular));
    close3(
        t.color,
        DVec3::splat(0.5 * 0.2) + product * (diffuse + specular),
    );
    insta::assert_snapshot!("transparent_shadow", to_text(&w, &t));
}

/// The chain of mirror hits: node ids, points, t, and the colour recursion `c = local + kr c(R)`.
fn check_mirror_chain(t: &PixelTree, depth: u32) {
    let s2 = 2f64.sqrt();
    let mut id = "0".to_string();
    for k in 0..=depth {
        let n = node(t, &id);
        assert_eq!(n.start.depth, k);
        assert_eq!(
            n.start.kind,
            if k == 0 {
                RayKind::Primary
            } else {
                RayKind::Reflected
            }
        );
        let (th, p, nrm) = hit_of(n);
        // Even k: mirror A (object 0) at x = 1; odd k: mirror B at x = -1; z = -(2k + 1).
        let side = if k % 2 == 0 { 1.0 } else { -1.0 };
        assert_eq!(n.hit.unwrap().hit.object, k % 2);
        close(th, if k == 0 { s2 } else { 2.0 * s2 });
        close3(p, DVec3::new(side, 0.0, -(2.0 * k as f64 + 1.0)));
        close3(nrm, DVec3::new(-side, 0.0, 0.0));
        assert!(t.node(&format!("{id}.L1")).is_some());
        if k < depth {
            let r = n.reflect.unwrap();
            close3(r.r, DVec3::new(-side, 0.0, -1.0) / s2);
            assert_eq!(n.end, Some(EndReason::Traced));
            let child = node(t, &format!("{id}.R"));
            let local = n.local.unwrap().1 + n.lights[0].0.contribution;
            close3(n.color, local + r.kr * child.color);
        } else {
            assert_eq!(n.end, Some(EndReason::DepthLimit));
            assert!(n.reflect.is_none());
        }
        id.push_str(".R");
    }
    assert!(t.node(&id).is_none(), "{id} exists beyond the depth limit");
    assert_eq!(t.nodes.len(), 2 * (depth as usize + 1));
}

#[test]
fn mirror_chain_stops_at_the_depth_limit() {
    let w = load("mirror_chain");
    let t = record(&w, 20, 3, CX, CY);
    assert_eq!(
        ids(&t),
        [
            "0",
            "0.L1",
            "0.R",
            "0.R.L1",
            "0.R.R",
            "0.R.R.L1",
            "0.R.R.R",
            "0.R.R.R.L1"
        ]
    );
    check_mirror_chain(&t, 3);
    insta::assert_snapshot!("mirror_chain_depth3", to_text(&w, &t));

    let t5 = record(&w, 20, 5, CX, CY);
    check_mirror_chain(&t5, 5);
    insta::assert_snapshot!("mirror_chain_depth5", to_text(&w, &t5));

    // Depth 0: local shading only, the mirror's kr is left untraced.
    let t0 = record(&w, 20, 0, CX, CY);
    assert_eq!(ids(&t0), ["0", "0.L1"]);
    assert_eq!(t0.nodes[0].end, Some(EndReason::DepthLimit));
}

#[test]
fn refraction_into_and_out_of_a_glass_sphere() {
    let w = load("refract_sphere");
    let t = record(&w, 20, 3, CX, CY);
    assert_eq!(ids(&t), ["0", "0.L1", "0.T", "0.T.L1", "0.T.T", "0.T.T.L1"]);
    let z0 = 0.75f64.sqrt();
    let d0 = DVec3::NEG_Z;

    // Entering at (0, 0, sqrt 0.75) of the unit sphere about (0.5, 0, 0).
    let root = node(&t, "0");
    let (th, p, n) = hit_of(root);
    close(th, 5.0 - z0);
    close3(p, DVec3::new(0.0, 0.0, z0));
    close3(n, DVec3::new(-0.5, 0.0, z0));
    assert!(!root.hit.unwrap().leaving);
    // From the course's air (index AIR_INDEX = 1.0003) into glass of index 1.5.
    let eta = AIR_INDEX / 1.5;
    let r = root.refract.unwrap();
    assert_eq!((r.n_i, r.n_t), (AIR_INDEX, 1.5));
    close(r.cos_i, z0);
    close(r.sin2_t, eta * eta * 0.25); // 1/9 with air of index 1
    let t1 = snell(d0, n, eta).unwrap();
    close3(r.t.unwrap(), t1);
    assert!(root.reflect.is_none(), "the glass has kr = 0");

    // Leaving on the far side: the chord of a unit sphere at internal angle theta_t is 2 cos theta_t.
    let inner = node(&t, "0.T");
    let (th, p1, n1) = hit_of(inner);
    let cos_t = (1.0 - eta * eta * 0.25).sqrt(); // sqrt(8/9) with air of index 1
    close(th, 2.0 * cos_t);
    close3(p1, p + 2.0 * cos_t * t1);
    close((p1 - DVec3::new(0.5, 0.0, 0.0)).length(), 1.0);
    let h1 = inner.hit.unwrap();
    assert!(h1.leaving);
    close3(n1, -(p1 - DVec3::new(0.5, 0.0, 0.0))); // outward normal, flipped to face the ray
    close3(h1.hit.normal, p1 - DVec3::new(0.5, 0.0, 0.0));
    let r1 = inner.refract.unwrap();
    assert_eq!((r1.n_i, r1.n_t), (1.5, AIR_INDEX));
    close(r1.cos_i, cos_t); // symmetric chord
    close(r1.sin2_t, 0.25); // (1 / eta)^2 (1 - cos_t^2) = (1 / eta)^2 eta^2 / 4
    let t2 = snell(t1, n1, 1.0 / eta).unwrap();
    close3(r1.t.unwrap(), t2);
    // Seen from inside, ka I_a is multiplied by kt (0.1 * 0.2 * 0.9).
    close3(inner.local.unwrap().1, DVec3::splat(0.018));
    // The shadow ray from the inside crosses the sphere once (leaving it): kt = 0.9.
    let sh = node(&t, "0.T.L1");
    assert_eq!(sh.crossings.len(), 1);
    close3(sh.color, DVec3::splat(0.9));

    // Out of the sphere onto the wall z = -3.
    let wall = node(&t, "0.T.T");
    let (th, p2, _) = hit_of(wall);
    close(th, (-3.0 - p1.z) / t2.z);
    close(p2.z, -3.0);
    assert_eq!(wall.end, Some(EndReason::NothingToTrace));
    close3(
        inner.color,
        inner.local.unwrap().1 + inner.lights[0].0.contribution + r1.kt * wall.color,
    );
    close3(
        t.color,
        root.local.unwrap().1 + root.lights[0].0.contribution + r.kt * inner.color,
    );
    assert!(!t.has_tir());
    insta::assert_snapshot!("refract_sphere", to_text(&w, &t));
}

#[test]
fn total_internal_reflection_in_a_glass_block() {
    let w = load("tir_box");
    let t = record(&w, 20, 3, CX, CY);
    assert_eq!(
        ids(&t),
        [
            "0",
            "0.L1",
            "0.R",
            "0.T",
            "0.T.L1",
            "0.T.R",
            "0.T.R.R",
            "0.T.R.R.L1"
        ]
    );
    assert!(t.has_tir());
    let s2 = 2f64.sqrt();
    let root = node(&t, "0");
    let (th, p, n) = hit_of(root);
    close(th, 2.0 * s2);
    close3(p, DVec3::new(2.0, 0.0, 0.0));
    close3(n, DVec3::Z);
    // From the course's air (index AIR_INDEX = 1.0003) into glass of index 1.5, at 45 degrees:
    // sin theta_t = a sqrt(2) / 3 with a = AIR_INDEX (T = (sqrt 2, 0, -sqrt 7) / 3 when a = 1).
    let a = AIR_INDEX;
    let sin_t = a * s2 / 3.0;
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let r = root.refract.unwrap();
    close(r.cos_i, 1.0 / s2);
    close(r.sin2_t, a * a * 0.5 / 2.25);
    let t1 = r.t.unwrap();
    close3(t1, DVec3::new(sin_t, 0.0, -cos_t));
    assert_eq!(node(&t, "0.R").end, Some(EndReason::Miss));

    // The side face x = 2.75, from inside: cos_i = sin_t, sin^2 = (1.5 / a)^2 (1 - sin_t^2)
    // = 2.25 / a^2 - 0.5 (1.75 when a = 1) > 1.
    let inner = node(&t, "0.T");
    let (th, p1, n1) = hit_of(inner);
    close(th, 0.75 / sin_t);
    close3(p1, p + th * t1);
    close(p1.x, 2.75);
    close3(n1, DVec3::NEG_X);
    assert!(inner.hit.unwrap().leaving);
    let r1 = inner.refract.unwrap();
    assert_eq!((r1.n_i, r1.n_t), (1.5, a));
    close(r1.cos_i, sin_t);
    close(r1.sin2_t, 2.25 / (a * a) - 0.5);
    assert!(r1.t.is_none(), "TIR: no transmitted direction");
    assert!(snell(t1, n1, 1.5 / a).is_none());
    assert!(t.node("0.T.T").is_none(), "no refracted ray after TIR");
    // The internally reflected ray (kr 0.1) is traced; TIR adds no transmitted term.
    let refl = node(&t, "0.T.R");
    close3(inner.reflect.unwrap().r, DVec3::new(-sin_t, 0.0, -cos_t));
    close3(
        inner.color,
        inner.local.unwrap().1 + inner.lights[0].0.contribution + 0.1 * refl.color,
    );
    // 0.T.R meets x = 1.75 (TIR again, the light is behind that face), 0.T.R.R the back face.
    let r2 = refl.refract.unwrap();
    assert!(r2.t.is_none());
    assert!(refl.lights[0].0.behind);
    let (_, p3, _) = hit_of(node(&t, "0.T.R.R"));
    close(p3.z, -4.0);
    assert_eq!(node(&t, "0.T.R.R").end, Some(EndReason::DepthLimit));
    insta::assert_snapshot!("tir_box", to_text(&w, &t));
}

/// The issue asks that a node say why it ended, TIR included: a TIR hit on a glass without
/// reflection traces nothing and ends with `total internal reflection`.
#[test]
fn tir_without_reflection_ends_with_tir() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes/tests");
    let src = std::fs::read_to_string(dir.join("tir_box.ray"))
        .unwrap()
        .replace("reflective = (0.1, 0.1, 0.1);", "reflective = (0, 0, 0);");
    let w = World::new(parse_scene(&src, "tir_box_no_kr.ray", Some(&dir)).unwrap());
    let t = record(&w, 20, 3, CX, CY);
    let inner = node(&t, "0.T");
    assert!(inner.refract.unwrap().t.is_none());
    assert!(
        inner
            .children
            .iter()
            .all(|&c| t.nodes[c].start.kind == RayKind::Shadow)
    );
    assert_eq!(
        inner.end,
        Some(EndReason::Tir),
        "nothing was traced from 0.T"
    );
}

#[test]
fn trimesh_hit_interpolates_vertex_normals() {
    let w = load("trimesh_normals");
    let t = record(&w, 20, 3, CX, CY);
    assert_eq!(ids(&t), ["0", "0.L1"]);
    let root = node(&t, "0");
    let h = root.hit.unwrap();
    close(h.hit.t, 5.0);
    close3(h.hit.point, DVec3::ZERO);
    // (0, 0) = a + beta (b - a) + gamma (c - a) with a = (-1, -1), b - a = (2, 0), c - a = (1, 2).
    let tri = h.hit.triangle.expect("a mesh hit names its triangle");
    assert_eq!(tri.triangle, 0);
    let (alpha, beta, gamma) = (0.25, 0.25, 0.5);
    close(tri.bary[0], alpha);
    close(tri.bary[1], beta);
    close(tri.bary[2], gamma);
    let (na, nb, nc) = (
        DVec3::new(0.6, 0.0, 0.8),
        DVec3::new(0.0, 0.6, 0.8),
        DVec3::Z,
    );
    let ns = (alpha * na + beta * nb + gamma * nc).normalize(); // normalize(0.15, 0.15, 0.9)
    close3(h.normal, ns);
    close3(h.hit.normal, ns);
    close3(h.hit.geometric_normal, DVec3::Z);
    assert!(!h.leaving);
    // The shading uses the interpolated normal: L = (2, 2, 4) / sqrt 24.
    let l = DVec3::new(2.0, 2.0, 4.0).normalize();
    let (term, _) = root.lights[0];
    close3(term.l, l);
    close(term.n_dot_l, ns.dot(l));
    let hv = (l + DVec3::Z).normalize();
    close(term.n_dot_h, ns.dot(hv));
    let kd = DVec3::new(0.7, 0.7, 0.2);
    close3(term.diffuse, kd * ns.dot(l));
    close3(term.specular, DVec3::splat(0.5 * ns.dot(hv).powi(20)));
    close3(t.color, 0.1 * kd + term.diffuse + term.specular);
    assert_eq!(t.rgb8(), [255, 255, (255.0 * t.color.z) as u8]);
    insta::assert_snapshot!("trimesh_normals", to_text(&w, &t));
}

#[test]
fn nonuniform_scale_normal_is_inverse_transpose() {
    let w = load("nonuniform_scale");
    // PNG (10, 8) = course (10, 11): direction normalize(0, 0.05, -1).
    let t = record(&w, 20, 3, CX, 8);
    assert_eq!(ids(&t), ["0", "0.L1"]);
    let root = node(&t, "0");
    close3(root.start.dir, DVec3::new(0.0, 0.05, -1.0).normalize());
    let h = root.hit.unwrap();
    // (0, 0.05 s, 5 - s) on x^2 + 16 y^2 + z^2 = 1: 1.04 s^2 - 10 s + 24 = 0, s = 60/13.
    let p = DVec3::new(0.0, 3.0, 5.0) / 13.0;
    close3(h.hit.point, p);
    close(h.hit.t, (p - DVec3::new(0.0, 0.0, 5.0)).length()); // sqrt(3609) / 13
    // M = diag(1, 0.25, 1); local point = local normal = M^-1 p = (0, 12, 5) / 13;
    // world normal = normalize(M^-T n) = normalize(diag(1, 4, 1) (0, 12, 5)) = normalize(0, 48, 5).
    let m_inv_t = glam::DMat3::from_diagonal(DVec3::new(1.0, 4.0, 1.0));
    let n_local = DVec3::new(0.0, 12.0, 5.0) / 13.0;
    close(n_local.length(), 1.0);
    let n = (m_inv_t * n_local).normalize();
    close3(n, DVec3::new(0.0, 48.0, 5.0).normalize());
    close3(h.normal, n);
    close3(h.hit.geometric_normal, n);
    // Not M n (the classic mistake), which would be normalize(0, 3, 5).
    assert!((h.normal - DVec3::new(0.0, 3.0, 5.0).normalize()).length() > 0.5);
    let (term, _) = root.lights[0];
    let l = DVec3::new(0.0, 1.0, 1.0).normalize();
    close3(term.l, l);
    assert!(term.distance.is_none());
    close(term.n_dot_l, n.dot(l));
    insta::assert_snapshot!("nonuniform_scale", to_text(&w, &t));
}

/// The JSON dump is the node description's serde form: today's field names (`docs/raytree.md`),
/// and the hand-checked values of the transparent shadow case, read back from the JSON.
#[test]
fn json_dump_keeps_the_schema_field_names() {
    let w = load("transparent_shadow");
    let t = record(&w, 20, 3, CX, CY);
    let j = raystep::tree::to_json(&w, &t);
    let keys =
        |v: &serde_json::Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    let root = &j["root"];
    assert_eq!(
        keys(root),
        [
            "ambient",
            "children",
            "color",
            "depth",
            "direction",
            "emissive",
            "end",
            "epsilon",
            "hit",
            "id",
            "image_plane",
            "kind",
            "lights",
            "offset_origin",
            "origin"
        ]
    );
    assert_eq!(
        keys(&root["hit"]),
        [
            "geometric_normal",
            "leaving",
            "material",
            "object",
            "object_kind",
            "object_name",
            "object_space",
            "point",
            "shading_normal",
            "t",
            "triangle",
            "uv"
        ]
    );
    assert_eq!(
        keys(&root["lights"][0]),
        [
            "H",
            "L",
            "N_dot_H",
            "N_dot_L",
            "behind",
            "contribution",
            "diffuse",
            "distance",
            "distance_attenuation",
            "light",
            "shadow_attenuation",
            "shadow_ray",
            "specular"
        ]
    );
    assert!((root["hit"]["t"].as_f64().unwrap() - 5.0).abs() < TOL);
    assert_eq!(root["lights"][0]["shadow_ray"], "0.L1");
    let shadow = &root["children"][0];
    assert_eq!(
        (&shadow["kind"], &shadow["light"]),
        (&"shadow".into(), &1.into())
    );
    assert_eq!(shadow["end"], "reached light");
    let crossings = shadow["crossings"].as_array().unwrap();
    assert_eq!(
        keys(&crossings[0]),
        ["kt", "object", "object_kind", "point", "t"]
    );
    let ts: Vec<f64> = crossings.iter().map(|c| c["t"].as_f64().unwrap()).collect();
    for (t, expect) in ts.iter().zip([2.0, 3.0, 5.5, 6.5]) {
        assert!((t - expect).abs() < TOL, "{ts:?}");
    }
    assert_eq!(crossings[2]["object_kind"], "sphere");
}
