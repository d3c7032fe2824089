//! Criterion benchmarks of the hot paths (`cargo bench`): ray-primitive intersection, BVH build,
//! closest-hit and any-hit traversal of a mesh, and whole renders of small scenes. The ratios
//! against POV-Ray and the targets are `raystep bench` (docs/PERFORMANCE.md).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;

use raystep::bvh::Bvh;
use raystep::epsilon::COURSE_EPSILON;
use raystep::geometry::{self, Aabb, Ray};
use raystep::render::{self, RenderSettings};
use raystep::trace::TraceOptions;
use raystep::world::World;

/// A terrain heightfield of `n x n` vertices as `.ray` text (2 (n - 1)^2 triangles).
fn terrain_scene(n: usize) -> String {
    let mut s = String::from(
        "SBT-raytracer 1.0\ncamera { position = (0, 28, 62); look_at = (0, 0, 4); fov = 45; aspectratio = 1.7777777777777777; }\n\
point_light { position = (-40, 60, 40); color = (0.8, 0.8, 0.75); constant_attenuation_coeff = 1; linear_attenuation_coeff = 0; quadratic_attenuation_coeff = 0; }\n\
trimesh { material = { diffuse = (0.45, 0.55, 0.3); reflective = (0, 0, 0); }\npoints = (",
    );
    for j in 0..n {
        for i in 0..n {
            let x = -50.0 + 100.0 * i as f64 / (n - 1) as f64;
            let z = -50.0 + 100.0 * j as f64 / (n - 1) as f64;
            let y =
                3.0 * (0.11 * x + 0.3).sin() * (0.07 * z).cos() + 0.6 * (0.71 * x - 0.53 * z).sin();
            s.push_str(&format!(
                "{}({x:.4},{y:.4},{z:.4})",
                if i + j > 0 { "," } else { "" }
            ));
        }
    }
    s.push_str(");\nfaces = (");
    let mut first = true;
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = j * n + i;
            for t in [[a, a + n, a + 1], [a + 1, a + n, a + n + 1]] {
                s.push_str(&format!(
                    "{}({},{},{})",
                    if first { "" } else { "," },
                    t[0],
                    t[1],
                    t[2]
                ));
                first = false;
            }
        }
    }
    s.push_str(");\n}\n");
    s
}

fn primary_rays(world: &World, w: u32, h: u32) -> Vec<Ray> {
    let eye = world.scene.camera.eye;
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| Ray::new(eye, world.scene.camera.primary_direction(w, h, x, y)))
        .collect()
}

fn intersection(c: &mut Criterion) {
    let o = DVec3::new(0.1, 0.2, 5.0);
    let d = DVec3::new(0.01, -0.02, -1.0).normalize();
    c.bench_function("intersect/sphere", |b| {
        b.iter(|| geometry::intersect_sphere(black_box(o), black_box(d), COURSE_EPSILON))
    });
    let (va, vb, vc) = (
        DVec3::new(-1.0, -1.0, 0.0),
        DVec3::new(1.0, -1.0, 0.0),
        DVec3::new(-1.0, 1.0, 0.0),
    );
    c.bench_function("intersect/triangle", |b| {
        b.iter(|| {
            geometry::intersect_triangle(
                black_box(o),
                black_box(d),
                va,
                vb,
                vc,
                COURSE_EPSILON,
                f64::INFINITY,
            )
        })
    });
    let bx = Aabb::new(DVec3::splat(-1.0), DVec3::splat(1.0));
    let inv = d.recip();
    c.bench_function("intersect/aabb", |b| {
        b.iter(|| black_box(bx).hit(black_box(o), inv, f64::INFINITY))
    });
}

fn build(c: &mut Criterion) {
    let scene = raystep::parse::parse_scene(&terrain_scene(224), "terrain.ray", None)
        .expect("terrain parses");
    let mut g = c.benchmark_group("build");
    g.sample_size(10);
    g.bench_function("world/terrain-100k-triangles", |b| {
        b.iter(|| World::new(black_box(scene.clone())))
    });
    let mut s = 0x2545F4914F6CDD1Du64;
    let mut r = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let boxes: Vec<Aabb> = (0..100_000)
        .map(|_| {
            let p = DVec3::new(r(), r(), r()) * 100.0;
            Aabb::new(p, p + DVec3::splat(0.3))
        })
        .collect();
    g.bench_function("bvh/100k-boxes", |b| {
        b.iter(|| Bvh::build(black_box(&boxes)))
    });
    let src = terrain_scene(224);
    g.bench_function("parse/terrain-100k-triangles", |b| {
        b.iter(|| {
            raystep::parse::parse_scene(black_box(&src), "terrain.ray", None).expect("parses")
        })
    });
    g.finish();
}

fn traversal(c: &mut Criterion) {
    let scene = raystep::parse::parse_scene(&terrain_scene(224), "terrain.ray", None)
        .expect("terrain parses");
    let world = World::new(scene);
    let rays = primary_rays(&world, 160, 90);
    let mut g = c.benchmark_group("traverse");
    g.throughput(criterion::Throughput::Elements(rays.len() as u64));
    g.bench_function("closest/terrain-100k", |b| {
        b.iter(|| {
            rays.iter()
                .filter(|r| world.intersect(r, COURSE_EPSILON, f64::INFINITY).is_some())
                .count()
        })
    });
    let light = DVec3::new(-40.0, 60.0, 40.0);
    let shadow: Vec<(Ray, f64)> = rays
        .iter()
        .filter_map(|r| world.intersect(r, COURSE_EPSILON, f64::INFINITY))
        .map(|h| {
            let to = light - h.point;
            (Ray::new(h.point, to.normalize()), to.length())
        })
        .collect();
    g.throughput(criterion::Throughput::Elements(shadow.len() as u64));
    g.bench_function("any/terrain-100k-shadow", |b| {
        b.iter(|| {
            shadow
                .iter()
                .filter(|(r, d)| world.occluded(r, COURSE_EPSILON, *d).is_some())
                .count()
        })
    });
    g.finish();
}

fn renders(c: &mut Criterion) {
    let mut g = c.benchmark_group("render");
    g.sample_size(10);
    let spheres = World::new(
        raystep::parse::load_scene(Path::new("scenes/bench/spheres5.ray"))
            .expect("bench scene loads"),
    );
    let s = RenderSettings::for_width(
        &spheres,
        320,
        TraceOptions {
            max_depth: 5,
            ..TraceOptions::default()
        },
    );
    g.bench_function("spheres5-320x180-depth5", |b| {
        b.iter(|| render::render(&spheres, &s, None))
    });
    let whitted = World::new(raystep::builtin::whitted().expect("built-in scene"));
    let s = RenderSettings::for_width(&whitted, 300, TraceOptions::default());
    g.bench_function("whitted-300-depth3", |b| {
        b.iter(|| render::render(&whitted, &s, None))
    });
    g.finish();
}

criterion_group!(benches, intersection, build, traversal, renders);
criterion_main!(benches);
