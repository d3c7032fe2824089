//! The background thread that renders, so the interface never waits for the tracer.
//!
//! Jobs queue up while a render runs. Submitting a preview also raises a cancel flag, so the
//! preview being rendered gives up at its next row (it is stale: the pane was resized or an
//! option toggled); then only the newest preview request is rendered, and every export is carried
//! out (exports are never cancelled). A finished preview carries its generation; `update` drops
//! any that is not the latest.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

use raystep::imageio::write_png_atomic;
use raystep::render::{RenderSettings, render, render_cancellable};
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
    /// Raised when a newer preview is queued: the current one gives up.
    cancel: Arc<AtomicBool>,
}

impl Worker {
    pub fn spawn(world: Arc<World>) -> Worker {
        let (jobs, job_rx) = channel::<Job>();
        let (done_tx, done) = channel();
        let progress = Arc::new(AtomicU64::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (p, c) = (progress.clone(), cancel.clone());
        std::thread::Builder::new()
            .name("raystep-render".into())
            .spawn(move || work(&world, &job_rx, &done_tx, &p, &c))
            .expect("cannot start the render thread");
        Worker {
            jobs,
            done,
            progress,
            cancel,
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
        let preview = matches!(job, Job::Preview { .. });
        // The thread only stops when this sender is dropped.
        let _ = self.jobs.send(job);
        // Raised after the send, so that a render giving up finds the newer job queued.
        if preview {
            self.cancel.store(true, Ordering::Relaxed);
        }
    }

    pub fn rows_done(&self) -> u64 {
        self.progress.load(Ordering::Relaxed)
    }
}

fn work(
    world: &World,
    jobs: &Receiver<Job>,
    done: &Sender<Msg>,
    progress: &AtomicU64,
    cancel: &AtomicBool,
) {
    // The preview to render next: the newest one requested, kept across a cancelled attempt.
    let mut pending: Option<(u64, RenderSettings)> = None;
    loop {
        let mut batch = Vec::new();
        if pending.is_none() {
            match jobs.recv() {
                Ok(job) => batch.push(job),
                Err(_) => return,
            }
        }
        // Lowered before the queue is read: a preview queued from here on cancels this round.
        cancel.store(false, Ordering::Relaxed);
        batch.extend(jobs.try_iter());
        for job in batch {
            match job {
                Job::Preview {
                    generation,
                    settings,
                } => pending = Some((generation, settings)),
                Job::Export { txt, png, settings } => {
                    let msg = Msg::ExportFinished(export(world, txt.as_ref(), &png, &settings));
                    if done.send(msg).is_err() {
                        return;
                    }
                }
            }
        }
        let Some((generation, settings)) = pending.take() else {
            continue;
        };
        progress.store(0, Ordering::Relaxed);
        match render_cancellable(world, &settings, Some(progress), Some(cancel)) {
            Some(r) => {
                let image = PreviewImage {
                    settings,
                    image: r.image,
                    counts: r.counts,
                    elapsed: r.elapsed,
                };
                if done
                    .send(Msg::RenderFinished { generation, image })
                    .is_err()
                {
                    return;
                }
            }
            // A newer preview is queued (or was, and this one is the newest: rendered again).
            None => pending = Some((generation, settings)),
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
        raystep::files::write_bytes_atomic(path, text.as_bytes()).map_err(|e| e.to_string())?;
        written.push(path.display().to_string());
    }
    let r = render(world, settings, None);
    write_png_atomic(png, &r.image).map_err(|e| e.to_string())?;
    written.push(png.display().to_string());
    Ok(written)
}
