//! Fuzz the scene reader: any bytes either parse into a scene or give an error; never a panic.
//! A parsed scene is also prepared for tracing and one pixel is traced, so that whatever the
//! reader accepts is safe to render.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The reader takes the file's bytes as they are (UTF-8 or not).
    if let Ok(scene) = raystep::parse::parse_scene(data, "fuzz.ray", None) {
        let world = raystep::world::World::new(scene);
        let s = raystep::render::RenderSettings::for_width(
            &world,
            4,
            raystep::trace::TraceOptions::default(),
        );
        if s.height <= 64 {
            let _ = raystep::tree::record_pixel(&world, &s, 0, 0);
        }
    }
});
