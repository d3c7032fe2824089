//! Times the terrain's two ray queries separately, in CPU time of this thread: closest hits of the
//! primary rays (`World::intersect_detail`) and any-hit shadow rays (`World::occluded`) toward each
//! point light from every primary hit the light faces. Prints checksums so two builds can be
//! compared for the same answers.
//!
//! `cargo run --release --example trav -- terrain.ray [width] [repeats]`
use glam::DVec3;
use raystep::geometry::Ray;
use raystep::scene::Light;
use raystep::world::World;

/// CPU time of this thread in seconds (`/proc/thread-self/schedstat`, nanoseconds on CPU).
fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse::<f64>().unwrap() * 1e-9
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::Path::new(&args[1]);
    let width: u32 = args.get(2).map_or(1920, |s| s.parse().unwrap());
    let reps: usize = args.get(3).map_or(1, |s| s.parse().unwrap());
    let scene = raystep::parse::load_scene(path).unwrap();
    let c0 = cpu();
    let world = World::new(scene);
    let c1 = cpu();
    let height = world.scene.camera.height_for_width(width);
    let mut rays = Vec::new();
    for y in 0..height {
        for x in 0..width {
            rays.push(Ray::new(
                world.scene.camera.eye,
                world.scene.camera.primary_direction(width, height, x, y),
            ));
        }
    }
    let t_min = 1e-5;
    let mut best_p = f64::INFINITY;
    let mut best_s = f64::INFINITY;
    let mut hits = Vec::new();
    let (mut sum_t, mut nshadow, mut nblocked) = (0.0, 0usize, 0usize);
    for _ in 0..reps {
        hits.clear();
        sum_t = 0.0;
        let a = cpu();
        for r in &rays {
            if let Some(h) = world.intersect_detail(r, t_min, f64::INFINITY, false) {
                sum_t += h.t;
                hits.push((h.point, h.normal, r.dir));
            }
        }
        let b = cpu();
        best_p = best_p.min(b - a);
        let mut shadow = Vec::new();
        for &(q, n, d) in &hits {
            let n = if d.dot(n) > 0.0 { -n } else { n };
            for l in &world.scene.lights {
                if let Light::Point { position, .. } = *l {
                    let to = position - q;
                    let dist = to.length();
                    let l = to / dist;
                    if n.dot(l) > 0.0 {
                        shadow.push((Ray::new(q, l), dist));
                    }
                }
            }
        }
        nshadow = shadow.len();
        let a = cpu();
        nblocked = 0;
        for (r, dist) in &shadow {
            nblocked += world.occluded(r, t_min, *dist).is_some() as usize;
        }
        let b = cpu();
        best_s = best_s.min(b - a);
    }
    let _ = DVec3::ZERO;
    println!(
        "build {:.3} s | primary {} rays {:.3} s = {:.3} M/s | shadow {} rays {:.3} s = {:.3} M/s | all {:.3} M/s | hits {} sum_t {:.9e} blocked {}",
        c1 - c0,
        rays.len(),
        best_p,
        rays.len() as f64 / best_p * 1e-6,
        nshadow,
        best_s,
        nshadow as f64 / best_s * 1e-6,
        (rays.len() + nshadow) as f64 / (best_p + best_s) * 1e-6,
        hits.len(),
        sum_t,
        nblocked
    );
}
