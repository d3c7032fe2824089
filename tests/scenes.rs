//! Every scene the project ships in `scenes/` loads, and renders without a non-finite sample.

use std::path::Path;

use raystep::render::{RenderSettings, render};
use raystep::trace::TraceOptions;
use raystep::world::World;

fn ray_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            ray_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "ray") {
            out.push(p);
        }
    }
}

#[test]
fn every_project_scene_loads_and_renders() {
    let mut files = Vec::new();
    ray_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes"),
        &mut files,
    );
    assert!(!files.is_empty());
    for f in &files {
        let scene = raystep::parse::load_scene(f).unwrap_or_else(|e| panic!("{e}"));
        assert!(!scene.objects.is_empty(), "{} has no objects", f.display());
        let world = World::new(scene);
        let s = RenderSettings::for_width(&world, 24, TraceOptions::default());
        let r = render(&world, &s, None);
        assert_eq!(r.counts.non_finite, 0, "{}", f.display());
    }
}

#[test]
fn builtin_scene_is_the_shipped_whitted_file() {
    let file =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/whitted.ray"))
            .unwrap();
    assert_eq!(file, raystep::builtin::WHITTED);
    let scene = raystep::builtin::whitted().unwrap();
    // The sky, two spheres and a 16 x 20 checkerboard of squares.
    assert_eq!(scene.objects.len(), 1 + 2 + 16 * 20);
}
