//! Whole renders of tiny scenes whose pixels can be computed by hand.

use glam::DVec3;
use raystep::parse::parse_scene;
use raystep::render::{RenderSettings, render};
use raystep::trace::{NoRecord, RayKind, TraceOptions, Tracer};
use raystep::world::World;

fn world(src: &str) -> World {
    World::new(parse_scene(src, "t.ray", None).unwrap_or_else(|e| panic!("{e}")))
}

const CAMERA: &str =
    "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n";

#[test]
fn centre_pixel_is_the_view_direction() {
    // Corner sampling: course pixel (50, 50) of 100 x 100 samples x = y = 0.5 exactly; it is PNG
    // row 100 - 1 - 50 = 49.
    let w = world(&format!("{CAMERA}sphere {{ }}"));
    let d = w.scene.camera.primary_direction(100, 100, 50, 49);
    assert_eq!(d, DVec3::NEG_Z);
}

#[test]
fn diffuse_plus_ambient_at_the_sphere_centre() {
    let w = world(&format!(
        "{CAMERA}directional_light {{ direction = (0,0,-1); color = (1,1,1); }}\n\
         ambient_light {{ color = (0.1, 0.1, 0.1); }}\n\
         sphere {{ material = {{ diffuse = (0.6, 0.4, 0.2); ambient = (0.5, 0.5, 0.5); }} }}"
    ));
    let s = RenderSettings::for_width(&w, 100, TraceOptions::default());
    let r = render(&w, &s, None);
    // N = L = (0,0,1): I = ka Ia + kd = (0.65, 0.45, 0.25); bytes truncate 255 I.
    assert_eq!(r.image.get(50, 49), [165, 114, 63]);
    // A corner pixel misses: background black.
    assert_eq!(r.image.get(0, 0), [0, 0, 0]);
}

#[test]
fn point_light_distance_attenuation() {
    // Light 2 units from the front of the sphere: f = min(1, 1/d^2) = 0.25.
    let w = world(&format!(
        "{CAMERA}point_light {{ position = (0,0,3); color = (1,1,1); }}\n\
         sphere {{ material = {{ diffuse = (0.8, 0.8, 0.8); }} }}"
    ));
    let s = RenderSettings::for_width(&w, 100, TraceOptions::default());
    let r = render(&w, &s, None);
    // 0.8 * 0.25 = 0.2 -> 51.
    assert_eq!(r.image.get(50, 49), [51, 51, 51]);
}

#[test]
fn opaque_shadow_blocks_and_transparent_shadow_filters() {
    // A white floor square at z = -2 facing +z, a sphere of radius 0.5 at the origin, and a light
    // along -z: the shadow ray from the floor point (0.2, 0, -2) runs along +z through the sphere,
    // entering and leaving it. Opaque: black. Transmissive: kt^2 per channel (kd = 1, N.L = 1).
    let floor = "translate(0,0,-2, scale(10, square { material = { diffuse = (1,1,1); } }))";
    let light = "directional_light { direction = (0,0,-1); color = (1,1,1); }";
    for (kt, expect) in [
        ("(0,0,0)", [0.0, 0.0, 0.0]),
        ("(0.5, 0.8, 1)", [0.25, 0.64, 1.0]),
    ] {
        let w = world(&format!(
            "{CAMERA}{light}\n{floor}\nscale(0.5, sphere {{ material = {{ transmissive = {kt}; }} }})"
        ));
        let mut tr = Tracer::new(&w, TraceOptions::default(), NoRecord);
        // A ray arriving at the floor point straight down the normal (it starts between the
        // sphere and the floor, so only the floor is seen).
        let p = DVec3::new(0.2, 0.0, -2.0);
        let c = tr.trace_ray(
            RayKind::Reflected,
            p + DVec3::Z * 1e-3,
            DVec3::NEG_Z,
            1,
            DVec3::ONE,
        );
        assert!(
            (c - DVec3::from_array(expect)).abs().max_element() < 1e-12,
            "kt {kt}: {c}"
        );
        // One shadow ray was cast; with transparency it is followed through both crossings.
        assert_eq!(tr.counts.shadow, 1);
    }
}

#[test]
fn no_secondary_rays_where_nothing_reflects_or_transmits() {
    let w = world(&format!(
        "{CAMERA}point_light {{ position = (2,2,4); color = (1,1,1); }}\n\
         sphere {{ material = {{ diffuse = (0.8,0.2,0.2); specular = (0.5,0.5,0.5); reflective = (0,0,0); shininess = 20; }} }}"
    ));
    let r0 = render(
        &w,
        &RenderSettings::for_width(
            &w,
            50,
            TraceOptions {
                max_depth: 0,
                ..Default::default()
            },
        ),
        None,
    );
    let r10 = render(
        &w,
        &RenderSettings::for_width(
            &w,
            50,
            TraceOptions {
                max_depth: 10,
                ..Default::default()
            },
        ),
        None,
    );
    assert_eq!(r0.counts, r10.counts);
    assert_eq!(r0.counts.reflected + r0.counts.refracted, 0);
    assert_eq!(r0.image.data, r10.image.data);
}

#[test]
fn depth_limits_mirror_bounces() {
    // A mirror sphere: at depth 0 no reflected rays, at depth 1 at most one per primary hit.
    let w = world(&format!(
        "{CAMERA}directional_light {{ direction = (0,0,-1); color = (1,1,1); }}\n\
         sphere {{ material = {{ diffuse = (0.2,0.2,0.2); reflective = (0.9,0.9,0.9); }} }}\n\
         translate(0,0,7, scale(20, sphere {{ material = {{ emissive = (0.5,0.5,0.5); }} }}))"
    ));
    let count = |d| {
        render(
            &w,
            &RenderSettings::for_width(
                &w,
                40,
                TraceOptions {
                    max_depth: d,
                    ..Default::default()
                },
            ),
            None,
        )
        .counts
    };
    assert_eq!(count(0).reflected, 0);
    let c1 = count(1);
    assert!(c1.reflected > 0 && c1.reflected <= c1.primary);
}

#[test]
fn partial_tiles_and_bands_are_rendered() {
    // 13 x 13 is not a multiple of the 8-pixel tiles and bands: the last tile column and the last
    // band are partial. Inside a uniformly emissive sphere every pixel is (0.5, 0.25, 1), i.e.
    // bytes (127, 63, 255) (255 * 0.5 = 127.5 and 255 * 0.25 = 63.75 truncate).
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,0); }\nscale(5, sphere { material = { emissive = (0.5,0.25,1); } })",
    );
    let s = RenderSettings::for_width(&w, 13, TraceOptions::default());
    assert_eq!((s.width, s.height), (13, 13));
    let r = render(&w, &s, None);
    assert_eq!(r.counts.primary, 13 * 13);
    for y in 0..13 {
        for x in 0..13 {
            assert_eq!(r.image.get(x, y), [127, 63, 255], "pixel ({x}, {y})");
        }
    }
}
