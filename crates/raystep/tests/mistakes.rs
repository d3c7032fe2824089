//! The teaching switches: each makes the mistake the lecture warns about, and only that one.
//! Every test compares with a value worked out independently of the tracer (an analytic normal,
//! the shadow's kt product, the sign of d.N), so a switch that did nothing, or did something
//! else, fails.

use glam::{DMat3, DVec3};
use raystep::parse::parse_scene;
use raystep::render::{RenderSettings, render};
use raystep::trace::{EpsilonPolicy, Mistake, Mistakes, RayKind, TraceOptions};
use raystep::tree::record_pixel;
use raystep::world::World;

fn world(name: &str, text: &str) -> World {
    World::new(parse_scene(text, name, None).unwrap())
}

fn with(m: Mistake) -> TraceOptions {
    TraceOptions {
        mistakes: Mistakes::NONE.with(m),
        ..TraceOptions::default()
    }
}

const ELLIPSOID: &str = include_str!("../../../scenes/lessons/ellipsoid.ray");
const GLASS: &str = include_str!("../../../scenes/lessons/glass.ray");

#[test]
fn defaults_make_no_mistake() {
    assert!(TraceOptions::default().mistakes.is_empty());
    assert_eq!(Mistakes::NONE.names(), "none");
    for m in Mistake::ALL {
        assert_eq!(Mistake::parse(m.name()), Ok(m));
        assert_eq!(Mistake::parse(&m.name().to_uppercase()), Ok(m));
    }
    assert!(Mistake::parse("normals-by-N").is_err());
    let all: Mistakes = Mistake::ALL.into_iter().collect();
    assert_eq!(
        all.names(),
        "normals-by-M+no-epsilon+no-normal-flip+no-glass-attenuation"
    );
    assert!(!all.without(Mistake::NoEpsilon).contains(Mistake::NoEpsilon));
}

/// The ellipsoid's matrix M, from the scene file: rotate(z, 0.5) * scale(2, 0.5, 1).
fn ellipsoid_m() -> DMat3 {
    DMat3::from_rotation_z(0.5) * DMat3::from_diagonal(DVec3::new(2.0, 0.5, 1.0))
}

#[test]
fn normals_by_m_tilts_the_normal_of_a_scaled_sphere_by_m() {
    let w = world("ellipsoid.ray", ELLIPSOID);
    let m = ellipsoid_m();
    for (x, y) in [(92, 63), (80, 80), (60, 95)] {
        let right = record_pixel(
            &w,
            &RenderSettings::for_width(&w, 160, TraceOptions::default()),
            x,
            y,
        );
        let wrong = record_pixel(
            &w,
            &RenderSettings::for_width(&w, 160, with(Mistake::NormalsByM)),
            x,
            y,
        );
        let (hr, hw) = (right.nodes[0].hit.unwrap(), wrong.nodes[0].hit.unwrap());
        // Same point: the switch changes the normal, not the intersection.
        assert_eq!(hr.hit.point, hw.hit.point);
        // The object-space point p on the unit sphere is the object normal. The right world
        // normal is the gradient of the ellipsoid, M^-T p; the wrong one is M p.
        let p = m.inverse() * hr.hit.point;
        assert!((p.length() - 1.0).abs() < 1e-9, "{p}");
        let gradient = (m.inverse().transpose() * p).normalize();
        let by_m = (m * p).normalize();
        assert!((hr.normal - gradient).length() < 1e-9, "{x},{y}");
        assert!((hw.normal - by_m).length() < 1e-9, "{x},{y}: {}", hw.normal);
        assert!((gradient - by_m).length() > 1e-3, "{x},{y}: the two differ");
    }
}

#[test]
fn normals_by_m_changes_nothing_under_rotations_and_uniform_scales() {
    // M^-T = M / s^2 for a rotation times a uniform scale s: the direction survives.
    let scene = "SBT-raytracer 1.0\ncamera { position = (0, 0, 6); viewdir = (0, 0, -1); updir = (0, 1, 0); }\n\
        point_light { position = (3, 4, 5); color = (1, 1, 1); }\n\
        rotate(0, 0, 1, 0.5, scale(1.5, sphere { material = { diffuse = (0.8, 0.2, 0.3); specular = (0.8, 0.8, 0.8); shininess = 60; } }))\n";
    let w = world("round.ray", scene);
    let a = render(
        &w,
        &RenderSettings::for_width(&w, 40, TraceOptions::default()),
        None,
    );
    let b = render(
        &w,
        &RenderSettings::for_width(&w, 40, with(Mistake::NormalsByM)),
        None,
    );
    // Normalizing M p and M^-T p may round differently in the last bit; the 8-bit image agrees.
    assert_eq!(a.image.data, b.image.data);
    // And the ellipsoid's does not.
    let w = world("ellipsoid.ray", ELLIPSOID);
    let a = render(
        &w,
        &RenderSettings::for_width(&w, 40, TraceOptions::default()),
        None,
    );
    let b = render(
        &w,
        &RenderSettings::for_width(&w, 40, with(Mistake::NormalsByM)),
        None,
    );
    assert_ne!(a.image.data, b.image.data);
}

#[test]
fn no_epsilon_is_the_zero_policy_whatever_the_policy() {
    let w = world("whitted.ray", raystep::builtin::WHITTED);
    let zero = TraceOptions {
        epsilon: EpsilonPolicy::Zero,
        ..TraceOptions::default()
    };
    let img = |o: TraceOptions| {
        render(&w, &RenderSettings::for_width(&w, 48, o), None)
            .image
            .data
    };
    let course = img(TraceOptions::default());
    let mistake = img(with(Mistake::NoEpsilon));
    assert_eq!(mistake, img(zero));
    for e in [EpsilonPolicy::Auto, EpsilonPolicy::Fixed(0.01)] {
        let o = TraceOptions {
            epsilon: e,
            ..with(Mistake::NoEpsilon)
        };
        assert_eq!(img(o), mistake, "{e:?}");
    }
    assert_ne!(mistake, course, "acne must show");
    // A reflected ray of the mirror sphere finds the mirror itself, at t near 0.
    let t = record_pixel(
        &w,
        &RenderSettings::for_width(&w, 160, with(Mistake::NoEpsilon)),
        54,
        36,
    );
    let r = t.node("0.R").unwrap();
    assert_eq!(r.start.t_min, 0.0);
    let h = r.hit.unwrap();
    assert_eq!(h.hit.object, t.nodes[0].hit.unwrap().hit.object);
    assert!(h.hit.t < 1e-9, "{}", h.hit.t);
}

#[test]
fn no_normal_flip_leaves_the_outward_normal_on_a_leaving_ray() {
    let w = world("glass.ray", GLASS);
    let right = record_pixel(
        &w,
        &RenderSettings::for_width(&w, 160, TraceOptions::default()),
        80,
        75,
    );
    let wrong = record_pixel(
        &w,
        &RenderSettings::for_width(&w, 160, with(Mistake::NoNormalFlip)),
        80,
        75,
    );
    for (t, flipped) in [(&right, true), (&wrong, false)] {
        let n = t.node("0.T").unwrap();
        let h = n.hit.unwrap();
        assert!(h.leaving);
        // The outward normal of the unit sphere at (0, 1, 0) is the point minus the centre.
        let outward = (h.hit.point - DVec3::new(0.0, 1.0, 0.0)).normalize();
        let expect = if flipped { -outward } else { outward };
        assert!((h.normal - expect).length() < 1e-9, "flipped {flipped}");
        assert_eq!(n.start.dir.dot(h.normal) < 0.0, flipped);
    }
    // Entering hits are untouched.
    assert_eq!(
        right.nodes[0].hit.unwrap().normal,
        wrong.nodes[0].hit.unwrap().normal
    );
    assert_ne!(right.rgb8(), wrong.rgb8());
}

#[test]
fn no_glass_attenuation_lets_shadow_rays_through_glass_at_full_strength() {
    let w = world("whitted.ray", raystep::builtin::WHITTED);
    // 123,75 lies in the glass sphere's shadow (kt = 0.85): kt^2 per channel, or 1 by mistake.
    let s = |o| RenderSettings::for_width(&w, 160, o);
    let right = record_pixel(&w, &s(TraceOptions::default()), 123, 75);
    let wrong = record_pixel(&w, &s(with(Mistake::NoGlassAttenuation)), 123, 75);
    let shadow = |t: &raystep::tree::PixelTree| {
        let n = t.node("0.L1").unwrap();
        assert_eq!(n.start.kind, RayKind::Shadow);
        (n.color, n.crossings.len())
    };
    let (a, crossings) = shadow(&right);
    assert!(
        (a - DVec3::splat(0.85 * 0.85)).abs().max_element() < 1e-12,
        "{a}"
    );
    assert_eq!(crossings, 2);
    let (b, crossings) = shadow(&wrong);
    assert_eq!(b, DVec3::ONE);
    assert_eq!(crossings, 2, "it still crosses the glass twice");
    // An opaque blocker still blocks: 75,66 lies in the mirror sphere's shadow.
    let t = record_pixel(&w, &s(with(Mistake::NoGlassAttenuation)), 75, 66);
    assert_eq!(t.node("0.L1").unwrap().color, DVec3::ZERO);
}

#[test]
fn dumps_say_wrong_on_purpose_only_when_a_switch_is_on() {
    let w = world("whitted.ray", raystep::builtin::WHITTED);
    let s = |o| RenderSettings::for_width(&w, 40, o);
    let right = record_pixel(&w, &s(TraceOptions::default()), 20, 20);
    let wrong = record_pixel(&w, &s(with(Mistake::NoNormalFlip)), 20, 20);
    let (tr, tw) = (
        raystep::tree::to_text(&w, &right),
        raystep::tree::to_text(&w, &wrong),
    );
    assert!(!tr.contains("WRONG"));
    assert!(
        tw.lines()
            .nth(2)
            .unwrap()
            .starts_with("WRONG ON PURPOSE: mistakes no-normal-flip"),
        "{tw}"
    );
    let (jr, jw) = (
        raystep::tree::to_json(&w, &right),
        raystep::tree::to_json(&w, &wrong),
    );
    assert!(jr.get("mistakes").is_none());
    assert_eq!(jw["mistakes"], serde_json::json!(["no-normal-flip"]));
}
