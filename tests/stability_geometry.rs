//! Stability suite, part 2: hard cases of the intersection routines and the recursion, each
//! asserted against an analytic value or an invariant.

use glam::DVec3;
use raystep::geometry::{COURSE_EPSILON, Ray, intersect_sphere, intersect_triangle};
use raystep::parse::parse_scene;
use raystep::render::{RenderSettings, render};
use raystep::trace::{AUTO_OFFSET, EpsilonPolicy, TraceOptions, refract};
use raystep::tree::record_pixel;
use raystep::world::World;

fn world(src: &str) -> World {
    World::new(parse_scene(src, "t.ray", None).unwrap_or_else(|e| panic!("{e}")))
}

#[test]
fn tangent_ray_touches_the_sphere_at_the_analytic_point() {
    // y = 1 along -z is tangent at (0, 1, 0): a double root t = 5, or a miss; never elsewhere.
    if let Some(h) = intersect_sphere(DVec3::new(0.0, 1.0, 5.0), DVec3::NEG_Z, 0.0) {
        assert!((h.t - 5.0).abs() < 1e-6, "{}", h.t);
        assert!((h.normal - DVec3::Y).length() < 1e-6);
    }
    // A hair outside misses; a hair inside hits at t = 5 -+ sqrt(1 - y^2).
    assert!(intersect_sphere(DVec3::new(0.0, 1.0 + 1e-12, 5.0), DVec3::NEG_Z, 0.0).is_none());
    let y: f64 = 1.0 - 1e-9;
    let h = intersect_sphere(DVec3::new(0.0, y, 5.0), DVec3::NEG_Z, 0.0).unwrap();
    assert!((h.t - (5.0 - (1.0 - y * y).sqrt())).abs() < 1e-9);
}

#[test]
fn grazing_hits_lie_on_the_sphere() {
    // Heights approaching the silhouette: |p| = 1 within 1e-12 and the normal is the hit point.
    for k in 1..=40 {
        let y = 1.0 - 2f64.powi(-k);
        let o = DVec3::new(0.0, y, 5.0);
        let h = intersect_sphere(o, DVec3::NEG_Z, 0.0).unwrap();
        let p = o + h.t * DVec3::NEG_Z;
        assert!(
            (p.length() - 1.0).abs() < 1e-12,
            "k {k}: |p| = {}",
            p.length()
        );
        assert_eq!(p, h.normal);
    }
}

#[test]
fn rays_leaving_a_surface_do_not_find_it_again() {
    // From points on the unit sphere, rays in every outward direction: with the course's t > 1e-5
    // and with the auto offset (origin moved out by AUTO_OFFSET |Q| along N, t > 0), no self-hit.
    let mut seed = 1u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..2000 {
        let n = DVec3::new(rnd(), rnd(), rnd()).normalize();
        let mut d = DVec3::new(rnd(), rnd(), rnd()).normalize();
        if d.dot(n) < 0.0 {
            d = -d;
        }
        for scale in [1e-6, 1.0, 1e8] {
            // The sphere of radius `scale` in its local frame is the unit sphere: same test.
            let q = n * scale;
            let local = q / scale;
            assert!(intersect_sphere(local, d, COURSE_EPSILON).is_none());
            let off = q + AUTO_OFFSET * q.abs().max_element() * n;
            assert!(
                intersect_sphere(off / scale, d, 0.0).is_none(),
                "auto self-hit at scale {scale}"
            );
        }
        // Going inward instead, the far side is found at t = -2 (N . d).
        let h = intersect_sphere(n, -d, COURSE_EPSILON);
        if d.dot(n) > 1e-3 {
            let h = h.unwrap();
            assert!((h.t - 2.0 * d.dot(n)).abs() < 1e-9);
        }
    }
}

#[test]
fn tir_at_the_critical_angle_and_a_hair_either_side() {
    let theta_c = (1.0f64 / 1.5).asin();
    // Exactly at the critical angle (as near as f64 gets): sin^2 t = 1 within rounding, the
    // transmitted ray (if any) runs along the surface.
    let d = DVec3::new(theta_c.sin(), -theta_c.cos(), 0.0);
    let (_, sin2_t, t) = refract(d, DVec3::Y, 1.5);
    assert!((sin2_t - 1.0).abs() < 1e-15);
    if let Some(t) = t {
        assert!(t.dot(DVec3::Y).abs() < 1e-7, "{t}");
    }
    for (delta, tir) in [(-1e-7, false), (1e-7, true), (-1e-12, false), (1e-12, true)] {
        let th = theta_c + delta;
        let d = DVec3::new(th.sin(), -th.cos(), 0.0);
        let (_, _, t) = refract(d, DVec3::Y, 1.5);
        assert_eq!(t.is_none(), tir, "delta {delta}");
        if let Some(t) = t {
            // Snell: 1.5 sin(theta_i) = sin(theta_t).
            assert!((1.5 * th.sin() - t.x).abs() < 1e-12);
        }
    }
}

const BACKDROP: &str = "scale(10, sphere { material = { emissive = (1,1,1); } })";

#[test]
fn camera_inside_a_glass_sphere_sees_through_it() {
    // From the centre of a glass sphere every primary ray leaves at normal incidence: it refracts
    // straight on and meets the emissive backdrop: kt * 1 = 0.5 -> byte 127, every pixel.
    let w = world(&format!(
        "SBT-raytracer 1.0\ncamera {{ position = (0,0,0); viewdir = (0,0,-1); updir = (0,1,0); }}\n\
         scale(2, sphere {{ material = {{ transmissive = (0.5,0.5,0.5); index = 1.5; }} }})\n{BACKDROP}"
    ));
    for eps in [EpsilonPolicy::Course, EpsilonPolicy::Auto] {
        let s = RenderSettings::for_width(
            &w,
            30,
            TraceOptions {
                epsilon: eps,
                ..TraceOptions::default()
            },
        );
        let r = render(&w, &s, None);
        assert!(r.image.data.iter().all(|&b| b == 127), "{eps:?}");
        let t = record_pixel(&w, &s, 15, 15);
        let root = &t.nodes[0];
        assert!(root.hit.unwrap().leaving, "the first hit is from inside");
        let tn = t.node("0.T").expect("refracted ray");
        assert!(
            (tn.start.dir - root.start.dir).length() < 1e-12,
            "no bend at normal incidence"
        );
    }
}

#[test]
fn nested_glass_spheres_multiply_kt_on_axis() {
    // Concentric glass spheres of radius 2 and 1: the axial ray crosses 4 interfaces at normal
    // incidence, so the centre pixel is kt^4 = 0.8^4 = 0.4096 of the backdrop -> byte 104.
    let w = world(&format!(
        "SBT-raytracer 1.0\ncamera {{ position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }}\n\
         scale(2, sphere {{ material = {{ transmissive = (0.8,0.8,0.8); index = 1.5; }} }})\n\
         sphere {{ material = {{ transmissive = (0.8,0.8,0.8); index = 1.3; }} }}\n{BACKDROP}"
    ));
    for eps in [EpsilonPolicy::Course, EpsilonPolicy::Auto] {
        let s = RenderSettings::for_width(
            &w,
            40,
            TraceOptions {
                max_depth: 4,
                epsilon: eps,
                ..TraceOptions::default()
            },
        );
        let t = record_pixel(&w, &s, 20, 19);
        assert!(
            (t.color - DVec3::splat(0.4096)).abs().max_element() < 1e-12,
            "{eps:?}: {}",
            t.color
        );
        assert!(t.node("0.T.T.T.T").is_some());
    }
}

#[test]
fn touching_spheres_meet_at_the_tangent_point() {
    // Unit spheres centred at x = -1 and x = 1 touch at the origin. The line x = z = 0 along y is
    // tangent to both there: any hit must be (within rounding of the double root) at the origin.
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         translate(-1,0,0, sphere { }) translate(1,0,0, sphere { })",
    );
    let ray = Ray::new(DVec3::new(0.0, -5.0, 0.0), DVec3::Y);
    if let Some(h) = w.intersect(&ray, COURSE_EPSILON, f64::INFINITY) {
        assert!(h.point.length() < 1e-6, "{}", h.point);
        assert!((h.normal.length() - 1.0).abs() < 1e-12);
    }
    // A ray along x through both centres: enters at -2, and from inside the first sphere the next
    // surface is the touching point, then the second sphere's far side at x = 2.
    let ray = Ray::new(DVec3::new(-5.0, 0.0, 0.0), DVec3::X);
    let h = w.intersect(&ray, COURSE_EPSILON, f64::INFINITY).unwrap();
    assert!((h.t - 3.0).abs() < 1e-12);
    let r2 = Ray::new(DVec3::new(-1.0, 0.0, 0.0), DVec3::X);
    let h2 = w.intersect(&r2, COURSE_EPSILON, f64::INFINITY).unwrap();
    assert!(h2.point.length() < 1e-12, "{}", h2.point);
    // Rendering them with a light between is finite under every policy.
    for eps in [
        EpsilonPolicy::Course,
        EpsilonPolicy::Zero,
        EpsilonPolicy::Auto,
    ] {
        let s = RenderSettings::for_width(
            &w,
            30,
            TraceOptions {
                epsilon: eps,
                ..TraceOptions::default()
            },
        );
        assert_eq!(render(&w, &s, None).counts.non_finite, 0);
    }
}

#[test]
fn zero_area_triangles_and_repeated_vertices_never_hit() {
    let (a, b) = (DVec3::ZERO, DVec3::X);
    let o = DVec3::new(0.25, 0.0, 1.0);
    // Collinear vertices, a repeated vertex, all three equal.
    for (e1, e2) in [
        (b - a, 2.0 * (b - a)),
        (DVec3::ZERO, DVec3::Y),
        (DVec3::ZERO, DVec3::ZERO),
    ] {
        assert!(
            intersect_triangle(o, DVec3::NEG_Z, a, a + e1, a + e2, 0.0, f64::INFINITY).is_none()
        );
        // Even a ray in the triangle's "plane" gives no NaN hit.
        assert!(
            intersect_triangle(
                DVec3::new(-1.0, 0.0, 0.0),
                DVec3::X,
                a,
                a + e1,
                a + e2,
                0.0,
                f64::INFINITY
            )
            .is_none()
        );
    }
    // A mesh mixing degenerate faces with a real one renders the real one, finitely.
    let w = world(
        "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
         directional_light { direction = (0,0,-1); color = (1,1,1); }\n\
         polymesh { points = ((-1,-1,0), (1,-1,0), (1,1,0), (1,1,0), (3,3,0)); faces = ((0,1,2), (2,3,1), (0,2,4), (3,3,3)); gennormals; material = { diffuse = (1,1,1); } }",
    );
    let s = RenderSettings::for_width(&w, 20, TraceOptions::default());
    let r = render(&w, &s, None);
    assert_eq!(r.counts.non_finite, 0);
    assert!(r.linear.iter().all(|c| c.is_finite()));
}

/// Closed meshes: an octahedron and a cube (two triangles a face, diagonals shared).
fn octahedron() -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let p = vec![
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ];
    let f = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    (p, f)
}

fn cube() -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let p = (0..8)
        .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64) - 0.5)
        .collect();
    let f = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    (p, f)
}

fn mesh_world(p: &[DVec3], f: &[[usize; 3]], transform: &str) -> World {
    let pts: Vec<String> = p
        .iter()
        .map(|v| format!("({},{},{})", v.x, v.y, v.z))
        .collect();
    let fs: Vec<String> = f
        .iter()
        .map(|t| format!("({},{},{})", t[0], t[1], t[2]))
        .collect();
    let mesh = format!(
        "polymesh {{ points = ({}); faces = ({}); }}",
        pts.join(","),
        fs.join(",")
    );
    let obj = if transform.is_empty() {
        mesh
    } else {
        // Close every transform the prefix opens.
        let open = transform.matches('(').count() - transform.matches(')').count();
        format!("{transform}{mesh}{}", ")".repeat(open))
    };
    world(&format!(
        "SBT-raytracer 1.0\ncamera {{ position = (0,0,5); }}\n{obj}"
    ))
}

/// Every ray aimed from outside through a point of an edge or a vertex, toward the inside of the
/// solid, must hit (the mesh is watertight): the point is on the boundary, so the hit is at or
/// before it.
fn assert_watertight(p: &[DVec3], f: &[[usize; 3]], transform: &str) {
    let w = mesh_world(p, f, transform);
    let m = if transform.is_empty() {
        glam::DMat4::IDENTITY
    } else {
        w.scene.objects[0].transform.world_from_object
    };
    let centre = m.transform_point3(p.iter().copied().sum::<DVec3>() / p.len() as f64);
    let mut edges = Vec::new();
    for t in f {
        for k in 0..3 {
            edges.push((t[k], t[(k + 1) % 3]));
        }
    }
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut shot = 0;
    let mut leaks: Vec<String> = Vec::new();
    for &(i, j) in &edges {
        for s in [0.0, 0.5, 1.0 / 3.0, 0.1, 0.9, 1.0] {
            let target = m.transform_point3(p[i].lerp(p[j], s));
            for _ in 0..8 {
                // Along a line from an inner point through the target, from outside: the ray
                // crosses the boundary exactly at the target and then runs inside the solid.
                let inner = centre + 0.2 * DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5);
                let origin = target + 4.0 * (target - inner).normalize();
                let d = (target - origin).normalize();
                let ray = Ray::new(origin, d);
                let h = w.intersect(&ray, 0.0, f64::INFINITY);
                shot += 1;
                // A hit past the target means the ray slipped through the boundary at the edge.
                if !h.is_some_and(|h| h.t <= (target - origin).length() * (1.0 + 1e-9)) {
                    leaks.push(format!("edge {i}-{j} s {s}: origin {origin:?} dir {d:?}"));
                }
            }
        }
    }
    assert!(shot > 100);
    assert!(
        leaks.is_empty(),
        "{} of {shot} rays leak through {transform:?}, e.g. {}",
        leaks.len(),
        leaks[0]
    );
}

#[test]

fn octahedron_is_watertight_at_edges_and_vertices() {
    let (p, f) = octahedron();
    assert_watertight(&p, &f, "");
    assert_watertight(&p, &f, "rotate(1,2,3,0.7,");
}

#[test]

fn cube_mesh_is_watertight_at_edges_and_diagonals() {
    let (p, f) = cube();
    assert_watertight(&p, &f, "");
    assert_watertight(&p, &f, "translate(0.1,0.2,-0.3, rotate(1,1,0,0.5,");
}
