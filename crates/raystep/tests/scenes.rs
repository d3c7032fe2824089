//! Every scene the project ships in `scenes/` loads, and renders without a non-finite sample.

use crate::helpers::ray_files;
use std::path::Path;

use raystep::render::{RenderSettings, render};
use raystep::trace::TraceOptions;
use raystep::world::World;

#[test]
fn every_project_scene_loads_and_renders() {
    let mut files = Vec::new();
    ray_files(
        &Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes"),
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
    let file = std::fs::read_to_string(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("scenes/whitted.ray"),
    )
    .unwrap();
    assert_eq!(file, raystep::builtin::WHITTED);
    let scene = raystep::builtin::whitted().unwrap();
    // The sky, two spheres and a 16 x 20 checkerboard of squares.
    assert_eq!(scene.objects.len(), 1 + 2 + 16 * 20);
}

#[test]
fn object_names_are_kept_and_dumped() {
    let src = "SBT-raytracer 1.0\ncamera { position = (0,0,5); viewdir = (0,0,-1); updir = (0,1,0); }\n\
               directional_light { direction = (0,0,-1); color = (1,1,1); }\n\
               sphere { name = \"glass ball\"; material = { diffuse = (1,1,1); } }\n\
               translate(3, 0, 0, box { name = \"\"; })\n\
               translate(-3, 0, 0, box { })";
    let scene = raystep::parse::parse_scene(src, "t.ray", None).unwrap();
    let names: Vec<Option<&str>> = scene.objects.iter().map(|o| o.name.as_deref()).collect();
    // An empty name is no name.
    assert_eq!(names, [Some("glass ball"), None, None]);
    let w = World::new(scene);
    let s = RenderSettings::for_width(&w, 21, TraceOptions::default());
    let t = raystep::tree::record_pixel(&w, &s, 10, 10);
    let j = raystep::tree::to_json(&w, &t);
    assert_eq!(j["root"]["hit"]["object_name"], "glass ball");
}
