//! The background threads, so that the interface never waits for the tracer: one renders the
//! previews, one traces the ray trees, one carries out the exports. Each has its own queue, so a
//! slow job of one kind (a preview at depth 40, an export of a large image) never holds up the
//! others.
//!
//! Previews and trees are requests for the current state: submitting one also raises its lane's
//! cancel flag, so the job in progress gives up at its next ray (it is stale: the pane was
//! resized, an option toggled, another pixel picked), and only the newest request queued is
//! carried out. Exports are carried out in order and never cancelled. Every result carries its
//! generation; `update` drops any that is not the latest. Dropping the worker cancels what is in
//! progress and ends the threads once their job returns.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};

use raystep::imageio::{Rgb8Image, write_png_atomic};
use raystep::render::{RenderSettings, render, render_cancellable};
use raystep::text::printable_path;
use raystep::tree::{self, MAX_TREE_NODES, PixelTree, Unrecorded};
use raystep::world::World;

use super::app::{Effect, Msg, TraceRequest};
use super::preview::PreviewImage;

struct Export {
    txt: Option<(PathBuf, Arc<PixelTree>)>,
    png: PathBuf,
    marked: PathBuf,
    pixel: (u32, u32),
    settings: RenderSettings,
}

/// Where the threads send their results: the channel the event loop reads, and a call that wakes
/// the loop when it is waiting for input.
#[derive(Clone)]
struct Outbox {
    tx: Sender<Msg>,
    wake: Arc<dyn Fn() + Send + Sync>,
}

impl Outbox {
    /// False once the receiving end is gone (the thread then ends).
    fn send(&self, msg: Msg) -> bool {
        let sent = self.tx.send(msg).is_ok();
        (self.wake)();
        sent
    }
}

/// The threads and their channels.
pub struct Worker {
    previews: Option<Sender<(u64, RenderSettings, bool)>>,
    traces: Option<Sender<TraceRequest>>,
    exports: Option<Sender<Export>>,
    pub done: Receiver<Msg>,
    /// Rows finished of the preview being rendered.
    pub progress: Arc<AtomicU64>,
    /// Raised when a newer preview is queued: the current one gives up.
    preview_cancel: Arc<AtomicBool>,
    /// Raised when a newer tree is asked for: the current one gives up.
    trace_cancel: Arc<AtomicBool>,
}

impl Worker {
    /// Starts the threads; `wake` is called after each result is sent.
    pub fn spawn(world: Arc<World>, wake: impl Fn() + Send + Sync + 'static) -> Worker {
        let (done_tx, done) = channel();
        let out = Outbox {
            tx: done_tx,
            wake: Arc::new(wake),
        };
        let progress = Arc::new(AtomicU64::new(0));
        let preview_cancel = Arc::new(AtomicBool::new(false));
        let trace_cancel = Arc::new(AtomicBool::new(false));
        let (previews, rx) = channel();
        {
            let (world, out, p, c) = (
                world.clone(),
                out.clone(),
                progress.clone(),
                preview_cancel.clone(),
            );
            thread("raystep-preview", move || {
                previews_lane(&world, &rx, &out, &p, &c)
            });
        }
        let (traces, rx) = channel();
        {
            let (world, out, c) = (world.clone(), out.clone(), trace_cancel.clone());
            thread("raystep-trace", move || traces_lane(&world, &rx, &out, &c));
        }
        let (exports, rx) = channel::<Export>();
        thread("raystep-export", move || {
            for job in rx {
                let txt = job.txt.map(|(p, t)| (p, tree::to_text(&world, &t)));
                let r = export(
                    &world,
                    txt.as_ref(),
                    (&job.png, &job.marked, job.pixel),
                    &job.settings,
                );
                if !out.send(Msg::ExportFinished(r)) {
                    return;
                }
            }
        });
        Worker {
            previews: Some(previews),
            traces: Some(traces),
            exports: Some(exports),
            done,
            progress,
            preview_cancel,
            trace_cancel,
        }
    }

    /// Hands a render or export effect to its thread (other effects are not its business).
    pub fn submit(&self, e: Effect) {
        // A send fails only once the thread has stopped, after a panic that the panic hook has
        // reported; the event loop then finds the results channel closed.
        match e {
            Effect::Render {
                generation,
                settings,
                objects,
            } => {
                if let Some(tx) = &self.previews {
                    let _ = tx.send((generation, settings, objects));
                }
                // Raised after the send, so that a render giving up finds the newer job queued.
                self.preview_cancel.store(true, Ordering::Relaxed);
            }
            Effect::Export {
                txt,
                png,
                marked,
                pixel,
                settings,
            } => {
                if let Some(tx) = &self.exports {
                    let _ = tx.send(Export {
                        txt,
                        png,
                        marked,
                        pixel,
                        settings,
                    });
                }
            }
            Effect::MouseCapture(_) => {}
        }
    }

    /// Asks for a tree; the one being traced, if any, gives up.
    pub fn trace(&self, request: TraceRequest) {
        if let Some(tx) = &self.traces {
            let _ = tx.send(request);
        }
        self.trace_cancel.store(true, Ordering::Relaxed);
    }

    pub fn rows_done(&self) -> u64 {
        self.progress.load(Ordering::Relaxed)
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closed first: a job that gives up then finds no newer one and its thread ends.
        self.previews = None;
        self.traces = None;
        self.exports = None;
        self.preview_cancel.store(true, Ordering::Relaxed);
        self.trace_cancel.store(true, Ordering::Relaxed);
    }
}

fn thread(name: &str, f: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .expect("cannot start a worker thread");
}

/// The newest job of a cancellable lane: waits for one if `pending` is empty, then takes every
/// job queued (the last one wins). `None` once the queue is closed. The lane's cancel flag is
/// lowered before the queue is read: a job queued from there on cancels the one about to start.
fn newest<T>(jobs: &Receiver<T>, pending: Option<T>, cancel: &AtomicBool) -> Option<T> {
    let mut job = match pending {
        Some(j) => j,
        None => jobs.recv().ok()?,
    };
    cancel.store(false, Ordering::Relaxed);
    loop {
        match jobs.try_recv() {
            Ok(j) => job = j,
            Err(TryRecvError::Empty) => return Some(job),
            Err(TryRecvError::Disconnected) => return None,
        }
    }
}

fn previews_lane(
    world: &World,
    jobs: &Receiver<(u64, RenderSettings, bool)>,
    out: &Outbox,
    progress: &AtomicU64,
    cancel: &AtomicBool,
) {
    // Kept across a cancelled attempt: if no newer request was queued after all, it is rendered
    // again.
    let mut pending = None;
    while let Some((generation, settings, objects)) = newest(jobs, pending.take(), cancel) {
        progress.store(0, Ordering::Relaxed);
        let image = render_cancellable(world, &settings, Some(progress), Some(cancel))
            .and_then(|r| PreviewImage::new(world, settings, r, objects, Some(cancel)));
        match image {
            Some(image) => {
                if !out.send(Msg::RenderFinished { generation, image }) {
                    return;
                }
            }
            None => pending = Some((generation, settings, objects)),
        }
    }
}

fn traces_lane(
    world: &World,
    jobs: &Receiver<TraceRequest>,
    out: &Outbox,
    cancel: &Arc<AtomicBool>,
) {
    let mut pending = None;
    while let Some(request) = newest(jobs, pending.take(), cancel) {
        match trace(world, &request, Some(cancel.clone())) {
            Err(Unrecorded::Cancelled) => pending = Some(request),
            result => {
                let msg = Msg::TraceFinished {
                    generation: request.generation,
                    result,
                };
                if !out.send(msg) {
                    return;
                }
            }
        }
    }
}

/// Records the tree a request asks for, refusing one of more than [`MAX_TREE_NODES`] rays as
/// `raystep tree` does.
pub fn trace(
    world: &World,
    r: &TraceRequest,
    cancel: Option<Arc<AtomicBool>>,
) -> Result<PixelTree, Unrecorded> {
    tree::record_pixel_within(world, &r.settings, r.x, r.y, MAX_TREE_NODES, cancel)
}

/// Writes the tree text (if any), renders and writes the full-resolution PNG, then a copy of it
/// with the pixel marked. Returns the paths written, in that order. Nothing is written over one
/// of the scene's input files (the scene, its textures and meshes), and every file goes through
/// the library's atomic writer (never through a link, never half-written).
pub fn export(
    world: &World,
    txt: Option<&(PathBuf, String)>,
    (png, marked, pixel): (&Path, &Path, (u32, u32)),
    settings: &RenderSettings,
) -> Result<Vec<String>, String> {
    let inputs = &world.scene.input_files;
    let targets = txt
        .map(|(p, _)| p.as_path())
        .into_iter()
        .chain([png, marked]);
    for path in targets {
        if let Some(input) = raystep::files::find_input(path, inputs) {
            return Err(format!(
                "{} is an input of the scene ({}): not overwritten",
                printable_path(path),
                printable_path(input)
            ));
        }
    }
    let mut written = Vec::new();
    if let Some((path, text)) = txt {
        raystep::files::write_bytes_atomic(path, text.as_bytes()).map_err(|e| e.to_string())?;
        written.push(printable_path(path));
    }
    let r = render(world, settings, None);
    write_png_atomic(png, &r.image).map_err(|e| e.to_string())?;
    written.push(printable_path(png));
    let mut copy = r.image;
    mark_pixel(&mut copy, pixel);
    write_png_atomic(marked, &copy).map_err(|e| e.to_string())?;
    written.push(printable_path(marked));
    Ok(written)
}

/// Draws a ring around pixel `(x, y)` (radius 3 to 5, the pixel itself and its neighbours left
/// as they are): black where the image is bright, white where it is dark, with a red core ring,
/// so that it shows on any picture.
pub fn mark_pixel(img: &mut Rgb8Image, (x, y): (u32, u32)) {
    let (cx, cy) = (x as i64, y as i64);
    for dy in -5i64..=5 {
        for dx in -5i64..=5 {
            let r2 = dx * dx + dy * dy;
            if !(9..=25).contains(&r2) {
                continue;
            }
            let (px, py) = (cx + dx, cy + dy);
            if px < 0 || py < 0 || px >= img.width as i64 || py >= img.height as i64 {
                continue;
            }
            let (px, py) = (px as u32, py as u32);
            let c = if (12..=18).contains(&r2) {
                [255, 0, 0]
            } else if raystep_luma(img.get(px, py)) > 128 {
                [0, 0, 0]
            } else {
                [255, 255, 255]
            };
            img.set(px, py, c);
        }
    }
}

fn raystep_luma(c: [u8; 3]) -> u32 {
    (299 * c[0] as u32 + 587 * c[1] as u32 + 114 * c[2] as u32) / 1000
}
