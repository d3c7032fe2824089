//! Stability suite, part 2: hard cases of the intersection routines and the recursion, each
//! asserted against an analytic value or an invariant.

use glam::DVec3;
use raystep::epsilon::COURSE_EPSILON;
use raystep::geometry::{Ray, intersect_sphere, intersect_triangle};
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

// ---- Rays through shared mesh edges and vertices ----------------------------------------------
//
// With the course's corner sampling, a camera on a symmetric model's axis sends rays with a
// direction component exactly zero through the image's centre row and column: they run in the
// plane of mesh edges, and of the faces of BVH boxes (where the slab test meets 0 * inf = NaN).
// Each such ray must hit a triangle on either side of the edge.

fn load_test_scene(name: &str) -> World {
    let dir =
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes/tests");
    let src = std::fs::read_to_string(dir.join(name)).unwrap();
    World::new(parse_scene(&src, name, Some(&dir)).unwrap_or_else(|e| panic!("{e}")))
}

fn depth0(w: &World, width: u32) -> RenderSettings {
    RenderSettings::for_width(
        w,
        width,
        TraceOptions {
            max_depth: 0,
            ..TraceOptions::default()
        },
    )
}

fn pixel(img: &raystep::imageio::Rgb8Image, x: u32, y: u32) -> [u8; 3] {
    let i = 3 * (y * img.width + x) as usize;
    [img.data[i], img.data[i + 1], img.data[i + 2]]
}

/// Black pixels inside a convex silhouette: between the first and the last non-black pixel of
/// their row, or of their column.
fn holes(img: &raystep::imageio::Rgb8Image) -> Vec<(u32, u32)> {
    let (w, h) = (img.width, img.height);
    let lit = |x: u32, y: u32| pixel(img, x, y) != [0, 0, 0];
    let mut out = Vec::new();
    for y in 0..h {
        let xs: Vec<u32> = (0..w).filter(|&x| lit(x, y)).collect();
        if let (Some(&a), Some(&b)) = (xs.first(), xs.last()) {
            out.extend((a..=b).filter(|&x| !lit(x, y)).map(|x| (x, y)));
        }
    }
    for x in 0..w {
        let ys: Vec<u32> = (0..h).filter(|&y| lit(x, y)).collect();
        if let (Some(&a), Some(&b)) = (ys.first(), ys.last()) {
            out.extend((a..=b).filter(|&y| !lit(x, y)).map(|y| (x, y)));
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Appends small spheres far away from everything, so that the world holds more objects than it
/// scans one by one and reaches its objects through the top-level BVH instead.
fn with_far_spheres(scene: &str) -> String {
    let mut s = scene.to_string();
    for i in 0..13 {
        s.push_str(&format!(
            "\ntranslate({}, 500, 500, scale(0.1, sphere {{ }}))",
            i * 3
        ));
    }
    s
}

#[test]
fn rays_along_the_edge_two_quads_share_hit_one_of_them() {
    let w = load_test_scene("shared_edge.ray");
    for width in [256, 300, 20] {
        let s = depth0(&w, width);
        let r = render(&w, &s, None);
        let c = width / 2;
        // The 2 x 2 square is white throughout, its centre column (x = 0 exactly) included.
        assert_eq!(holes(&r.image), Vec::new(), "width {width}");
        let column = (0..s.height).filter(|&y| pixel(&r.image, c, y) == [255; 3]);
        assert!(column.count() as u32 > s.height / 3, "width {width}");
        // The ray tree of a pixel on the edge hits the mesh and has the rendered colour.
        let y = s.height * 100 / 256;
        let t = record_pixel(&w, &s, c, y);
        assert!(t.nodes[0].start.dir.x == 0.0);
        assert!(t.nodes[0].hit.is_some(), "width {width}: ({c}, {y}) missed");
        assert_eq!(t.rgb8(), pixel(&r.image, c, y));
    }
}

#[test]
fn shadow_rays_along_a_shared_edge_are_blocked() {
    // Every pixel of the centre column (x = 0 exactly) looks like its two neighbours wherever
    // those two agree: no lit seam in the shadow, no dark seam across the quads.
    let path =
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes/tests");
    let src = std::fs::read_to_string(path.join("shared_edge_shadow.ray")).unwrap();
    for scene in [src.clone(), with_far_spheres(&src)] {
        let w = world(&scene);
        let s = depth0(&w, 256);
        let r = render(&w, &s, None);
        let mut agreeing = 0;
        for y in 0..s.height {
            let [l, c, rr] = [127, 128, 129].map(|x| pixel(&r.image, x, y));
            if l == rr {
                agreeing += 1;
                assert_eq!(c, l, "row {y}");
            }
        }
        assert!(agreeing > 200);
        let t = record_pixel(&w, &s, 128, 118);
        assert_eq!(t.rgb8(), [0, 0, 0]);
        assert_eq!(t.rgb8(), pixel(&r.image, 128, 118));
        // The shadow rays themselves, by the any-hit and the closest-hit queries.
        for k in -9..=9 {
            let ray = Ray::new(DVec3::new(0.0, k as f64 / 10.0, -1.0), DVec3::Z);
            assert!(
                w.occluded(&ray, COURSE_EPSILON, f64::INFINITY).is_some(),
                "{k}"
            );
            let h = w
                .intersect(&ray, COURSE_EPSILON, f64::INFINITY)
                .expect("blocked");
            assert!((h.t - 2.0).abs() < 1e-12);
        }
    }
}

/// A closed cube `[-1, 1]^3` whose faces are 16 x 16 grids of quads (two triangles each), every
/// vertex shared by the faces that meet there; coordinates are multiples of 1/8, exact.
fn grid_cube() -> (Vec<DVec3>, Vec<[usize; 3]>) {
    let n = 16i32;
    let mut index = std::collections::HashMap::new();
    let mut p = Vec::new();
    let mut f = Vec::new();
    for axis in 0..3 {
        for side in [-1, 1] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut id = |i: i32, j: i32| {
                let mut c = [0i32; 3];
                c[axis] = side * n;
                c[u] = 2 * i - n;
                c[v] = 2 * j - n;
                *index.entry(c).or_insert_with(|| {
                    p.push(DVec3::from_array(c.map(|x| x as f64 / n as f64)));
                    p.len() - 1
                })
            };
            for i in 0..n {
                for j in 0..n {
                    let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                    // Counter-clockwise seen from outside.
                    if side > 0 {
                        f.extend([[a, b, c], [a, c, d]]);
                    } else {
                        f.extend([[a, c, b], [a, d, c]]);
                    }
                }
            }
        }
    }
    (p, f)
}

/// The grid cube as an emissive trimesh inside `transform` (a prefix such as `"scale(2, "`), seen
/// from `eye` along -z.
fn grid_cube_scene(transform: &str, eye: DVec3) -> String {
    let (p, f) = grid_cube();
    let pts: Vec<String> = p
        .iter()
        .map(|v| format!("({},{},{})", v.x, v.y, v.z))
        .collect();
    let fs: Vec<String> = f
        .iter()
        .map(|t| format!("({},{},{})", t[0], t[1], t[2]))
        .collect();
    let mesh = format!(
        "trimesh {{ material = {{ emissive = (1,1,1); }}; points = ({}); faces = ({}); }}",
        pts.join(","),
        fs.join(",")
    );
    let open = transform.matches('(').count() - transform.matches(')').count();
    format!(
        "SBT-raytracer 1.0\ncamera {{ position = ({},{},{}); viewdir = (0,0,-1); updir = (0,1,0); \
         fov = 45; }}\n{transform}{mesh}{}",
        eye.x,
        eye.y,
        eye.z,
        ")".repeat(open)
    )
}

const QUARTER_PI: &str = "0.7853981633974483";

#[test]
fn closed_grid_cube_has_no_hole_seen_head_on_turned_or_transformed() {
    // Head on, the centre row and column run along grid lines of the front face; turned 45
    // degrees about y, the centre row runs along the grid lines y = 0 of two faces and the centre
    // column along the cube's vertical edge. Translations and scalings keep the local rays'
    // zero components and put the camera on the axis again.
    let z = DVec3::new(0.0, 0.0, 6.0);
    let cases = [
        (String::new(), z),
        (format!("rotate(0,1,0,{QUARTER_PI}, "), z),
        (
            "translate(0.5,0.25,0, ".to_string(),
            DVec3::new(0.5, 0.25, 6.0),
        ),
        ("scale(1.5, ".to_string(), DVec3::new(0.0, 0.0, 9.0)),
        ("scale(0.5,2,1, ".to_string(), DVec3::new(0.0, 0.0, 9.0)),
        (
            format!("translate(0.25,-0.5,0, scale(0.75, rotate(0,1,0,{QUARTER_PI}, "),
            DVec3::new(0.25, -0.5, 6.0),
        ),
    ];
    let mut bad = Vec::new();
    for (transform, eye) in cases {
        let w = world(&grid_cube_scene(&transform, eye));
        for width in [256, 64] {
            let r = render(&w, &depth0(&w, width), None);
            let lit = r.image.data.iter().filter(|&&b| b == 255).count() / 3;
            assert!(lit > (width * width / 16) as usize, "{transform:?} {width}");
            let h = holes(&r.image);
            if !h.is_empty() {
                bad.push(format!(
                    "{transform:?} width {width}: {} holes, e.g. {:?}",
                    h.len(),
                    h[0]
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn rays_with_zero_direction_components_through_grid_vertices_and_edges_hit() {
    // Onto the +z face of the grid cube: through every vertex and every edge midpoint, along
    // -z (two zero components) and tilted in the plane x = const or y = const (one), from 4
    // away outside the cube; the first hit is the face, at t = 4 (the world ray is mapped through
    // each transform, so t = 4 holds in the world, up to rounding). By the closest-hit and the
    // any-hit queries, with the object scanned directly and through the top-level BVH.
    let (p, _) = grid_cube();
    let transforms = [
        String::new(),
        "translate(0.5,-0.25,0.125, ".to_string(),
        "scale(2, ".to_string(),
        format!("rotate(0,1,0,{QUARTER_PI}, "),
    ];
    let dirs = [
        DVec3::NEG_Z,
        DVec3::new(-0.0, 0.0, -1.0),
        DVec3::new(0.0, 0.6, -0.8),
        DVec3::new(0.0, -0.28, -0.96),
        DVec3::new(0.6, 0.0, -0.8),
        DVec3::new(-0.28, -0.0, -0.96),
    ];
    let mut bad = Vec::new();
    for transform in &transforms {
        let scene = grid_cube_scene(transform, DVec3::new(0.0, 0.0, 6.0));
        for (w, top) in [
            (world(&scene), false),
            (world(&with_far_spheres(&scene)), true),
        ] {
            let m = w.scene.objects[0].transform.world_from_object;
            let mut shot = 0;
            let mut misses = Vec::new();
            for i in 0..=32 {
                for j in 0..=32 {
                    // Vertices at even (i, j); edge midpoints where one is odd; quad centres
                    // (both odd) are skipped.
                    if i % 2 == 1 && j % 2 == 1 {
                        continue;
                    }
                    let target = DVec3::new(i as f64 / 16.0 - 1.0, j as f64 / 16.0 - 1.0, 1.0);
                    let rim = i == 0 || i == 32 || j == 0 || j == 32;
                    for d in dirs {
                        // On the face's rim, a ray only touches the cube (or runs along a side
                        // face): it hits only if it passes exactly through the target, which
                        // it does when nothing rounds (no transform, an axis as direction).
                        let exact = transform.is_empty() && d.x == 0.0 && d.y == 0.0;
                        if rim && !exact {
                            continue;
                        }
                        let tw = m.transform_point3(target);
                        let dw = m.transform_vector3(d).normalize();
                        let ray = Ray::new(tw - 4.0 * dw, dw);
                        shot += 1;
                        let hit = w.intersect(&ray, COURSE_EPSILON, f64::INFINITY);
                        let blocked = w.occluded(&ray, COURSE_EPSILON, 4.0 + 1e-9);
                        if !hit.is_some_and(|h| (h.t - 4.0).abs() < 1e-9) || blocked.is_none() {
                            misses.push((target, d, hit.map(|h| h.t)));
                        }
                    }
                }
            }
            assert!(shot > 3000 && p.len() == 1538, "{shot}");
            if let Some(m) = misses.first() {
                bad.push(format!(
                    "{transform:?} (top-level BVH: {top}): {} of {shot} rays miss, e.g. {m:?}",
                    misses.len()
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}
