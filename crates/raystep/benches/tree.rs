//! Ray-tree recording: the cost of tracing and recording one pixel's tree (issue 3: under 1 ms on
//! the reference scenes), and the no-op recorder against the tree recorder on a whole image.
//!
//! Run with `cargo bench --bench tree`. With `../shared/reference` present, every reference scene's
//! centre pixel is recorded; otherwise the project's own scenes are used.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use raystep::render::{RenderSettings, render};
use raystep::trace::{NoRecord, TraceOptions, Tracer};
use raystep::tree::{TreeRecorder, record_pixel};
use raystep::world::World;

fn scenes() -> Vec<PathBuf> {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let shared = root.join("../shared/reference");
    let mut v = Vec::new();
    let dir = if shared.is_dir() {
        shared
    } else {
        root.join("scenes")
    };
    for sub in std::fs::read_dir(&dir).unwrap().flatten() {
        let p = sub.path();
        let files: Vec<PathBuf> = if p.is_dir() {
            std::fs::read_dir(&p)
                .unwrap()
                .flatten()
                .map(|e| e.path())
                .collect()
        } else {
            vec![p]
        };
        v.extend(
            files
                .into_iter()
                .filter(|f| f.extension().is_some_and(|x| x == "ray")),
        );
    }
    v.sort();
    v
}

fn record_one_pixel(c: &mut Criterion) {
    let worlds: Vec<(String, World)> = scenes()
        .iter()
        .filter_map(|p| {
            Some((
                p.file_name()?.to_string_lossy().into_owned(),
                World::new(raystep::parse::load_scene(p).ok()?),
            ))
        })
        .collect();
    // One benchmark over all scenes: the mean time of one pixel's tree, centre pixel of 300 wide.
    c.bench_function("record centre pixel tree, all scenes (per scene)", |b| {
        b.iter(|| {
            for (_, w) in &worlds {
                let s = RenderSettings::for_width(w, 300, TraceOptions::default());
                black_box(record_pixel(w, &s, 150, s.height / 2));
            }
        })
    });
    // The slowest single scene.
    for (name, w) in &worlds {
        if name == "dragon.ray" || name == "whitted.ray" {
            let s = RenderSettings::for_width(w, 300, TraceOptions::default());
            c.bench_function(&format!("record centre pixel tree, {name}"), |b| {
                b.iter(|| black_box(record_pixel(w, &s, 150, s.height / 2)))
            });
        }
    }
}

fn recorder_off_is_free(c: &mut Criterion) {
    let w = World::new(raystep::builtin::whitted().unwrap());
    let s = RenderSettings::for_width(&w, 120, TraceOptions::default());
    c.bench_function("render whitted 120x90, NoRecord (the renderer)", |b| {
        b.iter(|| black_box(render(&w, &s, None)))
    });
    // The same pixels, one thread, no-op recorder vs tree recorder.
    c.bench_function("trace whitted 120x90 one thread, NoRecord", |b| {
        b.iter(|| {
            let mut t = Tracer::new(&w, s.opts, NoRecord);
            for y in 0..s.height {
                for x in 0..s.width {
                    black_box(
                        t.trace_primary(w.scene.camera.primary_direction(s.width, s.height, x, y)),
                    );
                }
            }
        })
    });
    c.bench_function("trace whitted 120x90 one thread, TreeRecorder", |b| {
        b.iter(|| {
            for y in 0..s.height {
                for x in 0..s.width {
                    let mut t = Tracer::new(&w, s.opts, TreeRecorder::default());
                    black_box(
                        t.trace_primary(w.scene.camera.primary_direction(s.width, s.height, x, y)),
                    );
                }
            }
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = record_one_pixel, recorder_off_is_free
}
criterion_main!(benches);
