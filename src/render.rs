//! Whole-image rendering: one primary ray per pixel through the pixel's corner, rows in parallel.
//!
//! The course samples pixel `(i, j)` at the image-plane point `(i / W, j / H)`, its lower-left
//! **corner**, not its centre, with `j = 0` the **bottom** row; the PNG is written top row first.
//! Colours are clamped to `[0, 1]` and truncated to bytes, no gamma ([`crate::imageio::to_byte`]).
//! Rows are rendered in parallel with rayon; each pixel depends only on its coordinates, so the
//! bytes are the same for any number of threads.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use glam::DVec3;
use rayon::prelude::*;

use crate::imageio::{Rgb8Image, to_byte};
use crate::trace::{NoRecord, RayCounts, Recorder, TraceOptions, Tracer};
use crate::world::World;

/// Image size and what to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub opts: TraceOptions,
}

impl RenderSettings {
    /// The course's sizing: the height follows from the width and the camera's aspect ratio.
    pub fn for_width(world: &World, width: u32, opts: TraceOptions) -> RenderSettings {
        RenderSettings { width, height: world.scene.camera.height_for_width(width), opts }
    }
}

/// The largest image side raystep renders (a guard against absurd sizes).
pub const MAX_SIDE: u32 = 16384;

/// The result of a render.
#[derive(Debug, Clone)]
pub struct Render {
    pub image: Rgb8Image,
    /// Linear (unclamped) colour of every pixel, top row first.
    pub linear: Vec<DVec3>,
    pub counts: RayCounts,
    pub elapsed: Duration,
}

/// Direction of the primary ray of PNG pixel `(x, y)` (x right, y down from the top-left).
pub fn primary_direction(world: &World, width: u32, height: u32, x: u32, y: u32) -> DVec3 {
    let j = height - 1 - y;
    world.scene.camera.direction(x as f64 / width as f64, j as f64 / height as f64)
}

/// The course's `(i, j)` of a PNG pixel: `j` counted from the bottom row.
pub fn course_coords(height: u32, x: u32, y: u32) -> (u32, u32) {
    (x, height - 1 - y)
}

/// Traces the primary ray of one PNG pixel with any recorder.
pub fn trace_pixel<'w, R: Recorder>(world: &'w World, s: &RenderSettings, x: u32, y: u32, rec: R) -> (DVec3, Tracer<'w, R>) {
    let mut tracer = Tracer::new(world, s.opts, rec);
    let c = tracer.trace_primary(primary_direction(world, s.width, s.height, x, y));
    (c, tracer)
}

/// The 8-bit colour of a linear colour, as written to the PNG.
pub fn to_rgb8(c: DVec3) -> [u8; 3] {
    [to_byte(c.x), to_byte(c.y), to_byte(c.z)]
}

/// Renders the whole image. `progress` is incremented by one per finished row.
pub fn render(world: &World, s: &RenderSettings, progress: Option<&AtomicU64>) -> Render {
    let start = Instant::now();
    let (w, h) = (s.width as usize, s.height as usize);
    let rows: Vec<(Vec<DVec3>, RayCounts)> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut tracer = Tracer::new(world, s.opts, NoRecord);
            let row: Vec<DVec3> = (0..w)
                .map(|x| tracer.trace_primary(primary_direction(world, s.width, s.height, x as u32, y as u32)))
                .collect();
            if let Some(p) = progress {
                p.fetch_add(1, Ordering::Relaxed);
            }
            (row, tracer.counts)
        })
        .collect();
    let mut counts = RayCounts::default();
    let mut linear = Vec::with_capacity(w * h);
    for (row, c) in rows {
        counts.add(&c);
        linear.extend(row);
    }
    let mut image = Rgb8Image::new(s.width, s.height);
    for (i, c) in linear.iter().enumerate() {
        let b = to_rgb8(*c);
        image.data[3 * i..3 * i + 3].copy_from_slice(&b);
    }
    Render { image, linear, counts, elapsed: start.elapsed() }
}
