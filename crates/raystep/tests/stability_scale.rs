//! Stability suite, part 1: the same picture at any scale.
//!
//! The built-in Whitted scene is scaled by 1e-6 and 1e8 and translated by 1e9 (objects, camera
//! and lights together; point-light attenuation coefficients rescaled so that the lighting is the
//! same). With `--epsilon auto` every version must give the unscaled picture up to a handful of
//! silhouette pixels; the course's fixed `t > 1e-5` is reported for comparison (it is in local
//! units, so it survives uniform scales of whole objects but not every case).
//!
//! Also here: non-uniform scales with correct normals, near-singular transforms, and no NaN or
//! infinity ever reaching a pixel or a tree dump.

use glam::{DMat4, DVec3};
use raystep::parse::parse_scene;
use raystep::render::{RenderSettings, render};
use raystep::scene::{Light, Scene, Transform};
use raystep::trace::{EpsilonPolicy, TraceOptions};
use raystep::tree::{record_pixel, to_json, to_text};
use raystep::world::World;

const WIDTH: u32 = 120;

/// `p -> s p + t` applied to the whole scene.
fn rescale(mut sc: Scene, s: f64, t: DVec3) -> Scene {
    let m = DMat4::from_translation(t) * DMat4::from_scale(DVec3::splat(s));
    for o in &mut sc.objects {
        let t = Transform::new(m * o.transform.world_from_object).expect("invertible");
        o.transform = t.into();
    }
    sc.camera.eye = s * sc.camera.eye + t;
    for l in &mut sc.lights {
        if let Light::Point {
            position,
            linear,
            quadratic,
            ..
        } = l
        {
            *position = s * *position + t;
            *linear /= s;
            *quadratic /= s * s;
        }
    }
    sc
}

fn picture(sc: &Scene, eps: EpsilonPolicy) -> (Vec<u8>, u64) {
    let w = World::new(sc.clone());
    let s = RenderSettings::for_width(
        &w,
        WIDTH,
        TraceOptions {
            epsilon: eps,
            ..TraceOptions::default()
        },
    );
    let r = render(&w, &s, None);
    (r.image.data, r.counts.non_finite)
}

fn differing(a: &[u8], b: &[u8]) -> usize {
    a.chunks(3).zip(b.chunks(3)).filter(|(x, y)| x != y).count()
}

/// Pixels of the scaled scene that differ from the unscaled picture, per policy.
fn scale_case(s: f64, t: DVec3) -> (usize, usize, usize) {
    let base = raystep::builtin::whitted().unwrap();
    let scaled = rescale(base.clone(), s, t);
    let (course0, _) = picture(&base, EpsilonPolicy::Course);
    let (auto0, _) = picture(&base, EpsilonPolicy::Auto);
    let (course1, nf1) = picture(&scaled, EpsilonPolicy::Course);
    let (auto1, nf2) = picture(&scaled, EpsilonPolicy::Auto);
    assert_eq!(
        (nf1, nf2),
        (0, 0),
        "non-finite samples at scale {s}, translation {t}"
    );
    let pixels = course0.len() / 3;
    let (dc, da) = (differing(&course0, &course1), differing(&auto0, &auto1));
    eprintln!("scale {s:e} translate {t}: differing pixels of {pixels}: course {dc}, auto {da}");
    (dc, da, pixels)
}

/// Pixels on an edge (a silhouette, a checker square's border) flip when a hit point moves by one
/// rounding step: at 1e9 every coordinate carries an error of ~1e-7, so even the course policy
/// changes ~0.3 % of the picture there. Anything above 0.5 % is a real change (acne, lost shadows).
const TOLERANCE: usize = 10800 / 200;

#[test]
fn auto_epsilon_scale_1e_minus_6() {
    let (_, auto, _) = scale_case(1e-6, DVec3::ZERO);
    assert!(auto <= TOLERANCE, "{auto} pixels differ");
}

#[test]
fn auto_epsilon_scale_1e8() {
    let (_, auto, _) = scale_case(1e8, DVec3::ZERO);
    assert!(auto <= TOLERANCE, "{auto} pixels differ");
}

#[test]
fn auto_epsilon_translate_1e9() {
    let (_, auto, _) = scale_case(1.0, DVec3::new(1e9, -1e9, 1e9));
    assert!(auto <= TOLERANCE, "{auto} pixels differ");
}

#[test]
fn auto_and_course_agree_at_unit_scale() {
    // At the scale the scene was made for, auto changes no pixel of the course's picture.
    let base = raystep::builtin::whitted().unwrap();
    let (a, _) = picture(&base, EpsilonPolicy::Course);
    let (b, _) = picture(&base, EpsilonPolicy::Auto);
    assert_eq!(differing(&a, &b), 0);
}

fn world(src: &str) -> World {
    World::new(parse_scene(src, "t.ray", None).unwrap_or_else(|e| panic!("{e}")))
}

#[test]
fn flattened_sphere_has_analytic_normals() {
    // scale(1, 1e-3, 1) of the unit sphere: the ellipsoid x^2 + (y/1e-3)^2 + z^2 = 1. At the point
    // where a ray along -z hits at (x, y) the outward normal is proportional to (x, y / 1e-6, z).
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\nscale(1, 1e-3, 1, sphere { })",
    );
    for (x, y) in [(0.0, 0.0), (0.3, 0.0005), (0.6, -0.0002), (-0.2, 0.0009)] {
        let ray = raystep::geometry::Ray::new(DVec3::new(x, y, 5.0), DVec3::NEG_Z);
        let h = w.intersect(&ray, 1e-5, f64::INFINITY).expect("hit");
        let p = h.point;
        let on = p.x * p.x + (p.y / 1e-3).powi(2) + p.z * p.z;
        assert!((on - 1.0).abs() < 1e-9, "point off the ellipsoid: {on}");
        let expect = DVec3::new(p.x, p.y / 1e-6, p.z).normalize();
        assert!(
            (h.normal - expect).length() < 1e-9,
            "{} vs {expect}",
            h.normal
        );
        assert!((h.normal.length() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn very_flat_scale_still_renders_finite() {
    for s in ["1e-3", "1e-6", "1e-9"] {
        let w = world(&flat_disc(s));
        let st = RenderSettings::for_width(&w, 40, TraceOptions::default());
        let r = render(&w, &st, None);
        assert_eq!(r.counts.non_finite, 0, "scale y {s}");
        assert!(r.linear.iter().all(|c| c.is_finite()));
    }
}

fn flat_disc(s: &str) -> String {
    format!(
        "SBT-raytracer 1.0\ncamera {{ position = (0,3,5); look_at = (0,0,0); }}\n\
         point_light {{ position = (2,4,3); color = (1,1,1); }}\n\
         scale(1, {s}, 1, sphere {{ material = {{ diffuse = (0.7,0.7,0.7); specular = (0.5,0.5,0.5); shininess = 20; reflective = (0.3,0.3,0.3); }} }})"
    )
}

#[test]
fn very_flat_sphere_has_no_acne() {
    // scale(1, 1e-6, 1): the camera is 3e6 *local* units above the unit sphere, so b^2 and 4ac
    // (~3.6e13 each) cancel in the discriminant and the hit point lands ~1e-3 local units inside
    // the surface: every shadow and reflected ray re-hits it (the centre pixel is black).
    for s in ["1e-3", "1e-6"] {
        let w = world(&flat_disc(s));
        let st = RenderSettings::for_width(&w, 40, TraceOptions::default());
        let r = render(&w, &st, None);
        assert!(
            r.image.get(20, 20) != [0, 0, 0],
            "scale y {s}: the lit top of the disc is black"
        );
    }
}

#[test]
fn near_singular_transform_is_a_clear_error_or_a_correct_picture() {
    // A collapsed axis (scale 0, or 1e-20 relative) cannot be inverted: the reader must say so.
    for s in ["0", "1e-20"] {
        let src = format!(
            "SBT-raytracer 1.0\ncamera {{ position = (0,0,5); }}\nscale(1, {s}, 1, sphere {{ }})"
        );
        match parse_scene(&src, "t.ray", None) {
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains("t.ray"), "the error names the file: {msg}");
            }
            Ok(sc) => {
                // Accepted: then the picture must be finite.
                let w = World::new(sc);
                let r = render(
                    &w,
                    &RenderSettings::for_width(&w, 20, TraceOptions::default()),
                    None,
                );
                assert_eq!(r.counts.non_finite, 0, "scale {s}");
            }
        }
    }
}

#[test]
fn no_nan_reaches_a_pixel_or_a_tree_dump() {
    // Degenerate inputs all at once: a zero-radius-looking flat sphere, a degenerate mesh, a light
    // inside an object, a light at the hit point, zero attenuation coefficients.
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,4); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         point_light { position = (0,0,0); color = (1,1,1); constant_attenuation_coeff = 0; linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n\
         directional_light { direction = (0,0,-1); color = (0.5,0.5,0.5); }\n\
         ambient_light { color = (0.1,0.1,0.1); }\n\
         sphere { material = { diffuse = (0.5,0.5,0.5); transmissive = (0.5,0.5,0.5); reflective = (0.3,0.3,0.3); index = 1.5; } }\n\
         polymesh { points = ((0,0,1), (0,0,1), (1,1,1), (2,2,1)); faces = ((0,1,2), (0,2,3)); material = { diffuse = (1,1,1); } }\n\
         translate(0, -1, 0, scale(1e-7, 1, 1, sphere { material = { diffuse = (1,0,0); } }))",
    );
    for eps in [
        EpsilonPolicy::Course,
        EpsilonPolicy::Zero,
        EpsilonPolicy::Auto,
    ] {
        let s = RenderSettings::for_width(
            &w,
            24,
            TraceOptions {
                epsilon: eps,
                max_depth: 6,
                ..TraceOptions::default()
            },
        );
        let r = render(&w, &s, None);
        assert_eq!(r.counts.non_finite, 0, "{eps:?}");
        assert!(r.linear.iter().all(|c| c.is_finite()), "{eps:?}");
        for (x, y) in [(12, 12), (0, 0), (12, 9), (3, 20)] {
            let t = record_pixel(&w, &s, x, y);
            let text = to_text(&w, &t);
            let json = serde_json::to_string(&to_json(&w, &t)).unwrap();
            for bad in ["NaN", "nan", "inf"] {
                assert!(!text.contains(bad), "{bad} in the tree of {x},{y}:\n{text}");
                assert!(!json.contains(bad), "{bad} in the JSON of {x},{y}");
            }
        }
    }
}

/// A floor and a cube given as meshes in world coordinates (identity transforms), lit from above:
/// scaling bakes into the vertices, so the course's epsilon (1e-5 in those units) no longer scales
/// with the scene. Returns the pixels differing from the unscaled picture, per policy.
fn baked_case(s: f64, t: DVec3) -> (usize, usize) {
    let src = "SBT-raytracer 1.0\ncamera { position = (3,4,6); look_at = (0,0.5,0); }\n\
        point_light { position = (-2,6,3); color = (1,1,1); constant_attenuation_coeff = 1; linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n\
        ambient_light { color = (0.1,0.1,0.1); }\n\
        polymesh { points = ((-4,0,-4), (4,0,-4), (4,0,4), (-4,0,4)); faces = ((0,2,1), (0,3,2)); material = { diffuse = (0.8,0.8,0.8); ambient = (1,1,1); } }\n\
        polymesh { points = ((-0.5,0,-0.5), (0.5,0,-0.5), (0.5,1,-0.5), (-0.5,1,-0.5), (-0.5,0,0.5), (0.5,0,0.5), (0.5,1,0.5), (-0.5,1,0.5));\n\
          faces = ((0,2,1), (0,3,2), (4,5,6), (4,6,7), (0,1,5), (0,5,4), (3,6,2), (3,7,6), (1,2,6), (1,6,5), (0,4,7), (0,7,3));\n\
          material = { diffuse = (0.2,0.4,0.9); specular = (0.5,0.5,0.5); shininess = 30; reflective = (0.2,0.2,0.2); } }";
    let base = parse_scene(src, "baked.ray", None).unwrap();
    let mut scaled = base.clone();
    for o in &mut scaled.objects {
        if let raystep::scene::Shape::Mesh(m) = &mut o.shape {
            let mut mm = (**m).clone();
            for p in &mut mm.positions {
                *p = s * *p + t;
            }
            *m = std::sync::Arc::new(mm);
        }
    }
    scaled.camera.eye = s * scaled.camera.eye + t;
    for l in &mut scaled.lights {
        if let Light::Point { position, .. } = l {
            *position = s * *position + t;
        }
    }
    let mut out = [0usize; 2];
    for (k, eps) in [EpsilonPolicy::Course, EpsilonPolicy::Auto]
        .into_iter()
        .enumerate()
    {
        let (a, _) = picture(&base, eps);
        let (b, nf) = picture(&scaled, eps);
        assert_eq!(nf, 0);
        out[k] = differing(&a, &b);
    }
    eprintln!(
        "baked meshes, scale {s:e} translate {t}: pixels differing from the unscaled picture: course {}, auto {}",
        out[0], out[1]
    );
    (out[0], out[1])
}

#[test]
fn baked_meshes_at_extreme_scales_auto_keeps_the_picture() {
    for (s, t) in [
        (1e-6, DVec3::ZERO),
        (1e8, DVec3::ZERO),
        (1.0, DVec3::splat(1e9)),
    ] {
        let (_, auto) = baked_case(s, t);
        assert!(
            auto <= TOLERANCE,
            "auto: {auto} pixels differ at scale {s}, translation {t}"
        );
    }
}

#[test]
fn baked_meshes_course_epsilon_breaks_at_small_scale() {
    // At 1e-6 the course's t > 1e-5 is larger than the whole scene: every shadow ray skips its
    // blocker (the cube's shadow disappears). Auto is the fix; this pins the course's behaviour.
    let (course, _) = baked_case(1e-6, DVec3::ZERO);
    assert!(
        course > TOLERANCE,
        "course changed only {course} pixels at 1e-6"
    );
}
