//! The one pool of workers that renders the previews and traces the trees of every session, so a
//! class of sixty costs two lanes of threads, not three threads a student.
//!
//! Each session has at most one job waiting per lane (a newer request replaces the older one and
//! cancels it if it is running, as the local stepper's worker does). The lanes serve the sessions
//! with waiting jobs in turn, one job each: a session that asks again and again gets one turn a
//! round, so it cannot starve the class. Previews (a whole small image, rendered with the shared
//! rayon threads) and trees (one pixel) have a lane each, so that a student's cursor move never
//! waits behind someone's preview. Previews are kept for a while by their settings: students with
//! the same terminal size following the instructor see one render, made once.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

use raystep::render::{RenderSettings, render_cancellable};
use raystep::world::World;
use tokio::sync::mpsc::UnboundedSender;

use crate::tui::app::{Msg, TraceRequest};
use crate::tui::preview::PreviewImage;
use crate::tui::worker;

/// Finished previews kept for other sessions (each at most the pty's pixels, about 200 KB).
const CACHE: usize = 16;

/// Finished trees kept for other sessions (each at most the stepper's tree limit): a class
/// following the instructor asks for the same tree at once.
const TREE_CACHE: usize = 4;

/// A finished tree: the pixel and settings it is of, and the result.
type TreeResult = Result<raystep::tree::PixelTree, raystep::tree::Unrecorded>;

/// The shared pool; cheap to clone.
#[derive(Clone)]
pub struct Pool {
    inner: Arc<Inner>,
}

struct Inner {
    world: Arc<World>,
    state: Mutex<State>,
    previews_ready: Condvar,
    traces_ready: Condvar,
}

#[derive(Default)]
struct State {
    next_id: u64,
    sessions: HashMap<u64, Slot>,
    /// Sessions with a preview waiting, in turn order (each at most once).
    preview_turns: VecDeque<u64>,
    trace_turns: VecDeque<u64>,
    cache: VecDeque<PreviewImage>,
    trees: VecDeque<(TraceRequest, TreeResult)>,
    closed: bool,
    /// Jobs carried out (for tests and the benchmark).
    previews_rendered: u64,
    traces_done: u64,
}

struct Slot {
    out: UnboundedSender<Msg>,
    preview: Option<(u64, RenderSettings, bool)>,
    trace: Option<TraceRequest>,
    preview_cancel: Arc<AtomicBool>,
    trace_cancel: Arc<AtomicBool>,
}

/// One session's place in the pool; leaving the pool (drop) cancels its jobs.
pub struct Client {
    pool: Pool,
    id: u64,
}

impl Pool {
    /// Starts the two lanes.
    pub fn new(world: Arc<World>) -> Pool {
        let pool = Pool {
            inner: Arc::new(Inner {
                world,
                state: Mutex::default(),
                previews_ready: Condvar::new(),
                traces_ready: Condvar::new(),
            }),
        };
        for (name, lane) in [
            ("raystep-serve-preview", Lane::Preview),
            ("raystep-serve-trace", Lane::Trace),
        ] {
            let p = pool.clone();
            std::thread::Builder::new()
                .name(name.into())
                .spawn(move || p.run(lane))
                .expect("cannot start a worker thread");
        }
        pool
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        self.inner.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A new session's place; its results are sent to `out`.
    pub fn join(&self, out: UnboundedSender<Msg>) -> Client {
        let mut s = self.lock();
        s.next_id += 1;
        let id = s.next_id;
        s.sessions.insert(
            id,
            Slot {
                out,
                preview: None,
                trace: None,
                preview_cancel: Arc::default(),
                trace_cancel: Arc::default(),
            },
        );
        Client {
            pool: self.clone(),
            id,
        }
    }

    /// Ends the lanes once their jobs in progress return.
    pub fn close(&self) {
        self.lock().closed = true;
        self.inner.previews_ready.notify_all();
        self.inner.traces_ready.notify_all();
    }

    /// Sessions in the pool.
    #[cfg(test)]
    pub fn sessions(&self) -> usize {
        self.lock().sessions.len()
    }

    /// (previews rendered, trees traced) so far.
    #[cfg(test)]
    pub fn done(&self) -> (u64, u64) {
        let s = self.lock();
        (s.previews_rendered, s.traces_done)
    }

    fn run(&self, lane: Lane) {
        let world = self.inner.world.clone();
        loop {
            let mut s = self.lock();
            let job = loop {
                if s.closed {
                    return;
                }
                if let Some(job) = s.next_job(lane) {
                    break job;
                }
                let cv = match lane {
                    Lane::Preview => &self.inner.previews_ready,
                    Lane::Trace => &self.inner.traces_ready,
                };
                s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
            };
            drop(s);
            match job {
                Job::Preview {
                    id,
                    generation,
                    settings,
                    objects,
                    cancel,
                } => {
                    let image = render_cancellable(&world, &settings, None, Some(&cancel))
                        .and_then(|r| {
                            PreviewImage::new(&world, settings, r, objects, Some(&cancel))
                        });
                    let Some(image) = image else {
                        // Given up for a newer request, already waiting its turn.
                        continue;
                    };
                    let mut s = self.lock();
                    s.previews_rendered += 1;
                    // One image a setting: one without objects is no use once one with them is
                    // rendered (it is rendered only when none cached would do).
                    s.cache.retain(|c| c.settings != image.settings);
                    s.cache.push_front(image.clone());
                    s.cache.truncate(CACHE);
                    if let Some(slot) = s.sessions.get(&id) {
                        let _ = slot.out.send(Msg::RenderFinished { generation, image });
                    }
                }
                Job::Trace {
                    id,
                    request,
                    cancel,
                } => {
                    let result = worker::trace(&world, &request, Some(cancel));
                    if matches!(result, Err(raystep::tree::Unrecorded::Cancelled)) {
                        continue;
                    }
                    let mut s = self.lock();
                    s.traces_done += 1;
                    s.trees.push_front((request.clone(), result.clone()));
                    s.trees.truncate(TREE_CACHE);
                    if let Some(slot) = s.sessions.get(&id) {
                        let _ = slot.out.send(Msg::TraceFinished {
                            generation: request.generation,
                            result,
                        });
                    }
                }
            }
        }
    }
}

#[derive(Clone, Copy)]
enum Lane {
    Preview,
    Trace,
}

enum Job {
    Preview {
        id: u64,
        generation: u64,
        settings: RenderSettings,
        objects: bool,
        cancel: Arc<AtomicBool>,
    },
    Trace {
        id: u64,
        request: TraceRequest,
        cancel: Arc<AtomicBool>,
    },
}

impl State {
    /// The next session's job on `lane`, in turn. A preview already rendered with the same
    /// settings is handed over at once instead.
    fn next_job(&mut self, lane: Lane) -> Option<Job> {
        loop {
            match lane {
                Lane::Preview => {
                    let id = self.preview_turns.pop_front()?;
                    let Some(slot) = self.sessions.get_mut(&id) else {
                        continue;
                    };
                    let Some((generation, settings, objects)) = slot.preview.take() else {
                        continue;
                    };
                    let fits = |c: &&PreviewImage| {
                        c.settings == settings && (c.objects.is_some() || !objects)
                    };
                    if let Some(hit) = self.cache.iter().find(fits) {
                        let _ = slot.out.send(Msg::RenderFinished {
                            generation,
                            image: hit.clone(),
                        });
                        continue;
                    }
                    slot.preview_cancel.store(false, Ordering::Relaxed);
                    return Some(Job::Preview {
                        id,
                        generation,
                        settings,
                        objects,
                        cancel: slot.preview_cancel.clone(),
                    });
                }
                Lane::Trace => {
                    let id = self.trace_turns.pop_front()?;
                    let Some(slot) = self.sessions.get_mut(&id) else {
                        continue;
                    };
                    let Some(request) = slot.trace.take() else {
                        continue;
                    };
                    let same = |r: &TraceRequest| {
                        (r.x, r.y, r.settings) == (request.x, request.y, request.settings)
                    };
                    if let Some((_, hit)) = self.trees.iter().find(|(r, _)| same(r)) {
                        let _ = slot.out.send(Msg::TraceFinished {
                            generation: request.generation,
                            result: hit.clone(),
                        });
                        continue;
                    }
                    slot.trace_cancel.store(false, Ordering::Relaxed);
                    return Some(Job::Trace {
                        id,
                        request,
                        cancel: slot.trace_cancel.clone(),
                    });
                }
            }
        }
    }
}

impl Client {
    /// Asks for a preview (with `objects`, which object each pixel shows); the session's
    /// preview in progress, if any, gives up.
    pub fn render(&self, generation: u64, settings: RenderSettings, objects: bool) {
        let mut s = self.pool.lock();
        let Some(slot) = s.sessions.get_mut(&self.id) else {
            return;
        };
        let queued = slot.preview.is_some();
        slot.preview = Some((generation, settings, objects));
        slot.preview_cancel.store(true, Ordering::Relaxed);
        if !queued {
            s.preview_turns.push_back(self.id);
        }
        drop(s);
        self.pool.inner.previews_ready.notify_one();
    }

    /// Asks for a tree; the session's tree in progress, if any, gives up.
    pub fn trace(&self, request: TraceRequest) {
        let mut s = self.pool.lock();
        let Some(slot) = s.sessions.get_mut(&self.id) else {
            return;
        };
        let queued = slot.trace.is_some();
        slot.trace = Some(request);
        slot.trace_cancel.store(true, Ordering::Relaxed);
        if !queued {
            s.trace_turns.push_back(self.id);
        }
        drop(s);
        self.pool.inner.traces_ready.notify_one();
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        let mut s = self.pool.lock();
        if let Some(slot) = s.sessions.remove(&self.id) {
            slot.preview_cancel.store(true, Ordering::Relaxed);
            slot.trace_cancel.store(true, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> Arc<World> {
        Arc::new(World::new(crate::cli::load("@whitted").unwrap()))
    }

    fn settings(world: &World, width: u32, depth: u32) -> RenderSettings {
        let opts = raystep::trace::TraceOptions {
            max_depth: depth,
            ..Default::default()
        };
        RenderSettings::for_width(world, width, opts)
    }

    #[test]
    fn turns_go_round_the_sessions_one_job_each() {
        let mut s = State::default();
        let (tx, _rx) = tokio::sync::mpsc::unbounded_channel();
        let w = world();
        for id in 1..=3 {
            s.sessions.insert(
                id,
                Slot {
                    out: tx.clone(),
                    preview: None,
                    trace: None,
                    preview_cancel: Arc::default(),
                    trace_cancel: Arc::default(),
                },
            );
        }
        let req = |id: u64, g: u64| TraceRequest {
            generation: g,
            x: id as u32,
            y: 0,
            settings: settings(&w, 10, 1),
        };
        // Session 1 asks three times before 2 and 3 ask once: its last request replaces the
        // others and it has one turn, then 2, then 3.
        for (id, g) in [(1, 1), (2, 1), (1, 2), (3, 1), (1, 3)] {
            let slot = s.sessions.get_mut(&id).unwrap();
            let queued = slot.trace.is_some();
            slot.trace = Some(req(id, g));
            if !queued {
                s.trace_turns.push_back(id);
            }
        }
        let mut order = Vec::new();
        while let Some(Job::Trace { id, request, .. }) = s.next_job(Lane::Trace) {
            order.push((id, request.generation));
        }
        assert_eq!(order, vec![(1, 3), (2, 1), (3, 1)]);
    }

    #[test]
    fn a_preview_is_rendered_once_for_sessions_that_want_the_same_one() {
        let w = world();
        let pool = Pool::new(w.clone());
        let (tx1, mut rx1) = tokio::sync::mpsc::unbounded_channel();
        let (tx2, mut rx2) = tokio::sync::mpsc::unbounded_channel();
        let a = pool.join(tx1);
        let b = pool.join(tx2);
        let s = settings(&w, 40, 2);
        a.render(1, s, false);
        let got = rx1.blocking_recv().unwrap();
        assert!(matches!(got, Msg::RenderFinished { generation: 1, .. }));
        b.render(7, s, false);
        let got = rx2.blocking_recv().unwrap();
        let Msg::RenderFinished { generation, image } = got else {
            panic!("not a preview")
        };
        assert_eq!(generation, 7);
        assert_eq!(image.settings, s);
        assert!(image.objects.is_none());
        assert_eq!(pool.done().0, 1);
        // A mono session needs the objects too: the cached image without them does not do.
        b.render(8, s, true);
        let Msg::RenderFinished { image, .. } = rx2.blocking_recv().unwrap() else {
            panic!("not a preview")
        };
        let ids = image.objects.expect("objects");
        assert_eq!((ids.pw, ids.ph), (s.width, s.height));
        assert_eq!(pool.done().0, 2);
        // And the image with them does for a colour session.
        a.render(2, s, false);
        assert!(matches!(
            rx1.blocking_recv().unwrap(),
            Msg::RenderFinished { generation: 2, .. }
        ));
        assert_eq!(pool.done().0, 2);
        drop((a, b));
        pool.close();
    }
}
