//! Only the effects a scene calls for: ray counts by kind show that the tracer spawns no
//! reflection ray where kr = 0, no refraction ray where kt = 0, no shadow ray to a light behind
//! the surface, and that the depth limit costs nothing in a scene without kr and kt. Also: the
//! accuracy options beyond the course (Fresnel, Beer, supersampling) against analytic values.

use glam::DVec3;
use raystep::parse::parse_scene;
use raystep::render::{RenderSettings, Sampling, render, render_sampled};
use raystep::trace::{AIR_INDEX, Fresnel, RayCounts, TraceOptions};
use raystep::tree::record_pixel;
use raystep::world::World;

fn world(src: &str) -> World {
    World::new(parse_scene(src, "t.ray", None).unwrap_or_else(|e| panic!("{e}")))
}

// Note: a material's `reflective` defaults to its `specular` (the format's rule), so scenes that
// mean kr = 0 with a specular highlight say `reflective = (0,0,0)`.
const CAM: &str = "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
    point_light { position = (3,3,5); color = (1,1,1); }\n";

fn counts(w: &World, depth: u32, opts: TraceOptions) -> RayCounts {
    render(
        w,
        &RenderSettings::for_width(
            w,
            40,
            TraceOptions {
                max_depth: depth,
                ..opts
            },
        ),
        None,
    )
    .counts
}

#[test]
fn no_reflection_rays_where_kr_is_zero() {
    let w = world(&format!(
        "{CAM}sphere {{ material = {{ diffuse = (1,1,1); transmissive = (0.5,0.5,0.5); index = 1.5; }} }}"
    ));
    let c = counts(&w, 5, TraceOptions::default());
    assert_eq!(c.reflected, 0);
    assert!(c.refracted > 0);
}

#[test]
fn no_refraction_rays_where_kt_is_zero() {
    let w = world(&format!(
        "{CAM}sphere {{ material = {{ diffuse = (1,1,1); reflective = (0.5,0.5,0.5); }} }}"
    ));
    let c = counts(&w, 5, TraceOptions::default());
    assert_eq!(c.refracted, 0);
    assert!(c.reflected > 0);
}

#[test]
fn no_shadow_rays_to_lights_behind_the_surface() {
    // A square facing the camera, lit only from behind: no shadow ray at all.
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         directional_light { direction = (0,0,-1); color = (1,1,1); }\n\
         scale(10, square { material = { diffuse = (1,1,1); } })",
    );
    // The square is two-sided: its normal faces the camera (+z); a light shining along -z lights
    // it from the front, one shining along +z from behind.
    let c = counts(&w, 3, TraceOptions::default());
    assert!(c.shadow > 0, "lit from the front: shadow rays");
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         directional_light { direction = (0,0,1); color = (1,1,1); }\n\
         scale(10, square { material = { diffuse = (1,1,1); } })",
    );
    let c = counts(&w, 3, TraceOptions::default());
    assert_eq!(c.shadow, 0, "lit from behind: no shadow ray");
    assert_eq!(c.primary, 40 * 40);
}

#[test]
fn depth_costs_nothing_without_kr_and_kt() {
    let w = world(&format!(
        "{CAM}sphere {{ material = {{ diffuse = (1,0,0); specular = (1,1,1); reflective = (0,0,0); shininess = 10; }} }}"
    ));
    assert_eq!(
        counts(&w, 0, TraceOptions::default()),
        counts(&w, 10, TraceOptions::default())
    );
}

#[test]
fn fresnel_at_normal_incidence_reflects_r0() {
    // A glass slab (box) seen head-on with an emissive backdrop behind the camera: with exact
    // Fresnel and kr = 0, the reflected weight is F * kt = R0 * 1 at normal incidence, with
    // R0 = ((1.5 - a) / (1.5 + a))^2 from the course's air of index a (0.04 if a were 1).
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         scale(4, 4, 0.5, box { material = { transmissive = (1,1,1); index = 1.5; } })\n\
         translate(0,0,8, scale(2, sphere { material = { emissive = (1,1,1); } }))",
    );
    let s = RenderSettings::for_width(
        &w,
        40,
        TraceOptions {
            max_depth: 1,
            fresnel: Fresnel::Exact,
            ..TraceOptions::default()
        },
    );
    let t = record_pixel(&w, &s, 20, 19);
    let r = t
        .node("0")
        .unwrap()
        .reflect
        .expect("Fresnel reflects off glass");
    let r0 = ((1.5 - AIR_INDEX) / (1.5 + AIR_INDEX)).powi(2);
    assert!(
        (r.kr - DVec3::splat(r0)).abs().max_element() < 1e-12,
        "{}",
        r.kr
    );
    let tr = t.node("0").unwrap().refract.unwrap();
    assert!((tr.kt - DVec3::splat(1.0 - r0)).abs().max_element() < 1e-12);
    // The tree records F itself, on both steps: R0 at normal incidence.
    for f in [r.fresnel, tr.fresnel] {
        let f = f.expect("F is recorded with Fresnel on");
        assert!((f - r0).abs() < 1e-12, "{f}");
    }
    // The course reflects nothing there.
    let s = RenderSettings::for_width(
        &w,
        40,
        TraceOptions {
            max_depth: 1,
            ..TraceOptions::default()
        },
    );
    let t = record_pixel(&w, &s, 20, 19);
    assert!(t.node("0.R").is_none());
    assert_eq!(t.node("0").unwrap().refract.unwrap().fresnel, None);
}

#[test]
fn beer_law_through_a_slab() {
    // A slab of thickness 0.5 with kt = 0.25 per unit: the axial ray keeps 0.25^0.5 = 0.5 of the
    // backdrop (index 1: no bending, no Fresnel).
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         scale(4, 4, 0.5, box { material = { transmissive = (0.25,0.25,0.25); index = 1; } })\n\
         scale(20, sphere { material = { emissive = (1,1,1); } })",
    );
    let s = RenderSettings::for_width(
        &w,
        40,
        TraceOptions {
            beer: true,
            ..TraceOptions::default()
        },
    );
    let t = record_pixel(&w, &s, 20, 19);
    assert!(
        (t.color - DVec3::splat(0.5)).abs().max_element() < 1e-9,
        "{}",
        t.color
    );
    // The tree says where: the ray refracted into the slab travelled its thickness, 0.5, and was
    // multiplied by 0.25^0.5; nothing else absorbed.
    let inside = t
        .node("0.T")
        .unwrap()
        .absorption
        .expect("Beer absorbs inside");
    assert!((inside.distance - 0.5).abs() < 1e-9, "{}", inside.distance);
    assert!((inside.factor - DVec3::splat(0.5)).abs().max_element() < 1e-9);
    assert!(t.node("0").unwrap().absorption.is_none());
    assert!(t.node("0.T.T").unwrap().absorption.is_none());
    let text = raystep::tree::to_text(&w, &t);
    assert!(text.contains("absorbed d=0.5"), "{text}");
    // The course: kt at each crossing, 0.25^2.
    let s = RenderSettings::for_width(&w, 40, TraceOptions::default());
    let t = record_pixel(&w, &s, 20, 19);
    assert!((t.color - DVec3::splat(0.0625)).abs().max_element() < 1e-12);
    assert!(t.nodes.iter().all(|n| n.absorption.is_none()));
}

#[test]
fn supersampling_one_grid_sample_is_the_course() {
    let w = World::new(raystep::builtin::whitted().unwrap());
    let s = RenderSettings::for_width(&w, 40, TraceOptions::default());
    let a = render(&w, &s, None);
    let b = render_sampled(&w, &s, &Sampling::Grid(1), None);
    assert_eq!(a.image.data, b.image.data);
    let c = render_sampled(&w, &s, &Sampling::Corner, None);
    assert_eq!(a.image.data, c.image.data);
    assert_eq!(a.counts, c.counts);
    // 16 samples cast 16 primary rays a pixel; jitter is deterministic.
    let g = render_sampled(&w, &s, &Sampling::Grid(4), None);
    assert_eq!(g.counts.primary, 16 * a.counts.primary);
    let j1 = render_sampled(&w, &s, &Sampling::Jittered(2), None);
    let j2 = render_sampled(&w, &s, &Sampling::Jittered(2), None);
    assert_eq!(j1.image.data, j2.image.data);
    // Adaptive never casts more than a 5 x 5 lattice, and at least the four corners.
    let ad = render_sampled(
        &w,
        &s,
        &Sampling::Adaptive {
            threshold: 0.1,
            levels: 2,
        },
        None,
    );
    assert!(
        ad.counts.primary >= 4 * a.counts.primary && ad.counts.primary <= 25 * a.counts.primary
    );
}

#[test]
fn supersampling_a_uniform_image_changes_nothing() {
    // Inside a uniformly emissive sphere every sample is the same colour: any sampling gives it.
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,0); }\nscale(5, sphere { material = { emissive = (0.5,0.25,1); } })",
    );
    let s = RenderSettings::for_width(&w, 16, TraceOptions::default());
    let base = render(&w, &s, None).image.data;
    for m in [
        Sampling::Grid(3),
        Sampling::Jittered(4),
        Sampling::Adaptive {
            threshold: 0.0,
            levels: 2,
        },
    ] {
        assert_eq!(render_sampled(&w, &s, &m, None).image.data, base, "{m:?}");
    }
}

#[test]
fn threshold_traces_a_ray_whose_weight_equals_it() {
    // A mirror sphere of kr = 0.5 seen by primary rays (weight 1): each reflected ray has weight
    // exactly 0.5 (1 * 0.5, exact in binary). The threshold stops rays *below* it, so a threshold
    // of 0.5 still traces them and one a hair above 0.5 traces none.
    let w = world(&format!(
        "{CAM}sphere {{ material = {{ diffuse = (0.2,0.2,0.2); reflective = (0.5,0.5,0.5); }} }}"
    ));
    let at = |threshold: f64| {
        counts(
            &w,
            3,
            TraceOptions {
                threshold,
                ..Default::default()
            },
        )
    };
    assert!(at(0.5).reflected > 0);
    assert_eq!(at(0.5f64.next_up()).reflected, 0);
}
