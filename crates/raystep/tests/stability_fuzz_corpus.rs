//! The fuzz corpus (`fuzz/corpus/parse/*`), replayed deterministically in every `cargo test`:
//! each input either parses or fails with an error, never a panic; what parses is prepared for
//! tracing and one pixel's ray tree is recorded, with no NaN or infinity in the colour. The
//! cargo-fuzz target `fuzz/fuzz_targets/parse.rs` runs the same body on generated inputs.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use raystep::render::RenderSettings;
use raystep::trace::TraceOptions;
use raystep::world::World;

fn run_one(data: &[u8]) {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scene) = raystep::parse::parse_scene(src, "fuzz.ray", None) {
        let world = World::new(scene);
        let s = RenderSettings::for_width(&world, 4, TraceOptions::default());
        if s.height <= 64 {
            let t = raystep::tree::record_pixel(&world, &s, 0, 0);
            assert!(t.color.is_finite(), "non-finite colour");
        }
    }
}

#[test]
fn corpus_never_panics() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("fuzz/corpus/parse");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 10, "corpus at {} is missing", dir.display());
    let mut failures = Vec::new();
    for f in &files {
        let data = std::fs::read(f).unwrap();
        // Each input and every prefix at a few cut points (truncated files are the common case).
        let cuts = [
            data.len(),
            data.len() / 2,
            data.len() / 3,
            data.len().saturating_sub(1),
        ];
        for &n in &cuts {
            if catch_unwind(AssertUnwindSafe(|| run_one(&data[..n]))).is_err() {
                failures.push(format!("{} (first {n} bytes)", f.display()));
            }
        }
    }
    assert!(failures.is_empty(), "panics on: {failures:#?}");
}
