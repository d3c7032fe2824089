//! The background thread that renders, so the interface never waits for the tracer.
//!
//! Jobs queue up while a render runs; when it finishes, only the newest preview request is
//! rendered (older ones are stale: the pane was resized again or an option toggled again), and
//! every export is carried out. A finished preview carries its generation; `update` drops any
//! that is not the latest.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

use raystep::imageio::write_png_atomic;
use raystep::render::{RenderSettings, render};
use raystep::world::World;

use super::app::{Effect, Msg};
use super::preview::PreviewImage;

enum Job {
    Preview {
        generation: u64,
        settings: RenderSettings,
    },
    Export {
        txt: Option<(PathBuf, String)>,
        png: PathBuf,
        settings: RenderSettings,
    },
}

/// The render thread and its channels.
pub struct Worker {
    jobs: Sender<Job>,
    pub done: Receiver<Msg>,
    /// Rows finished of the preview being rendered.
    pub progress: Arc<AtomicU64>,
}

impl Worker {
    pub fn spawn(world: Arc<World>) -> Worker {
        let (jobs, job_rx) = channel::<Job>();
        let (done_tx, done) = channel();
        let progress = Arc::new(AtomicU64::new(0));
        let p = progress.clone();
        std::thread::Builder::new()
            .name("raystep-render".into())
            .spawn(move || work(&world, &job_rx, &done_tx, &p))
            .expect("cannot start the render thread");
        Worker {
            jobs,
            done,
            progress,
        }
    }

    /// Hands a render or export effect to the thread (other effects are not its business).
    pub fn submit(&self, e: Effect) {
        let job = match e {
            Effect::Render {
                generation,
                settings,
            } => Job::Preview {
                generation,
                settings,
            },
            Effect::Export { txt, png, settings } => Job::Export { txt, png, settings },
            Effect::MouseCapture(_) => return,
        };
        // The thread only stops when this sender is dropped.
        let _ = self.jobs.send(job);
    }

    pub fn rows_done(&self) -> u64 {
        self.progress.load(Ordering::Relaxed)
    }
}

fn work(world: &World, jobs: &Receiver<Job>, done: &Sender<Msg>, progress: &AtomicU64) {
    while let Ok(first) = jobs.recv() {
        let mut batch = vec![first];
        batch.extend(jobs.try_iter());
        let newest_preview = batch.iter().rposition(|j| matches!(j, Job::Preview { .. }));
        for (k, job) in batch.into_iter().enumerate() {
            let msg = match job {
                Job::Preview {
                    generation,
                    settings,
                } => {
                    if Some(k) != newest_preview {
                        continue;
                    }
                    progress.store(0, Ordering::Relaxed);
                    let r = render(world, &settings, Some(progress));
                    let image = PreviewImage {
                        settings,
                        image: r.image,
                        counts: r.counts,
                        elapsed: r.elapsed,
                    };
                    Msg::RenderFinished { generation, image }
                }
                Job::Export { txt, png, settings } => {
                    Msg::ExportFinished(export(world, txt.as_ref(), &png, &settings))
                }
            };
            if done.send(msg).is_err() {
                return;
            }
        }
    }
}

/// Writes the tree text (if any) and renders and writes the full-resolution PNG. Returns the
/// paths written, in that order.
pub fn export(
    world: &World,
    txt: Option<&(PathBuf, String)>,
    png: &Path,
    settings: &RenderSettings,
) -> Result<Vec<String>, String> {
    let mut written = Vec::new();
    if let Some((path, text)) = txt {
        std::fs::write(path, text)
            .map_err(|e| format!("cannot write '{}': {e}", path.display()))?;
        written.push(path.display().to_string());
    }
    let r = render(world, settings, None);
    write_png_atomic(png, &r.image).map_err(|e| e.to_string())?;
    written.push(png.display().to_string());
    Ok(written)
}
