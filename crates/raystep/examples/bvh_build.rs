//! Build-time probe for the mesh BVH (`cargo run --release --example bvh_build -- SCENE.ray [REPS]`):
//! CPU seconds of the calling thread (from `/proc/thread-self/schedstat`, so other processes on a
//! shared machine do not count) for `World::new` (what `raystep bench` times) and for `Bvh::build`
//! alone on the first mesh's triangle bounds, best of REPS; plus the tree's SAH cost and size.
//! This example runs on the system allocator, without the binary's huge-page advice
//! (`src/huge_pages.rs`), so its first build takes more page faults than `raystep bench`'s.

use std::path::Path;

use raystep::bvh::Bvh;
use raystep::geometry::Aabb;
use raystep::scene::Shape;
use raystep::world::World;

fn cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").expect("schedstat");
    s.split_whitespace().next().unwrap().parse::<f64>().unwrap() / 1e9
}

fn best(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = cpu();
            f();
            cpu() - t
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scene = raystep::parse::load_scene(Path::new(&args[1])).expect("scene");
    let reps = args.get(2).map_or(5, |r| r.parse().unwrap());
    let mesh = scene
        .objects
        .iter()
        .find_map(|o| match &o.shape {
            Shape::Mesh(m) => Some(m.clone()),
            _ => None,
        })
        .expect("a mesh");
    let mtri = mesh.triangles.len() as f64 / 1e6;
    let bounds: Vec<Aabb> = mesh
        .triangles
        .iter()
        .map(|t| {
            t.iter()
                .fold(Aabb::EMPTY, |b, &i| b.grow(mesh.positions[i as usize]))
        })
        .collect();
    if reps == 0 {
        // One build of each only, for instruction counting (`valgrind --tool=callgrind`, whose
        // inclusive counts of `Bvh::build` and `World::new` are the two figures).
        let bvh = Bvh::build(&bounds);
        println!("SAH {:.6}, nodes {}", bvh.sah_cost(), bvh.node_count());
        drop(std::hint::black_box(World::new(scene)));
        return;
    }
    let tw = best(reps, || {
        drop(std::hint::black_box(World::new(scene.clone())))
    });
    let tb = best(reps, || drop(std::hint::black_box(Bvh::build(&bounds))));
    let bvh = Bvh::build(&bounds);
    println!(
        "{:.3} M tris: World::new {:.4} s/Mtri, Bvh::build {:.4} s/Mtri, SAH {:.6}, nodes {}, depth {}",
        mtri,
        tw / mtri,
        tb / mtri,
        bvh.sah_cost(),
        bvh.node_count(),
        bvh.depth()
    );
}
