//! The background solver: the UI submits versioned jobs and never waits; the worker thread owns its
//! state, runs only the newest job, cancels a running job as soon as a newer one arrives (the pipeline
//! checks the flag between stages and solver iterations), drops stale results, and publishes each result as an immutable value
//! before asking for a repaint.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use keratoplan_core::cornea::Eye;
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::Plan;
use keratoplan_core::study::{Outcome, SimulationError, SimulationOptions, SolveProgress, simulate_reporting};
use keratoplan_render::{Scene, View};

/// One simulation request; `revision` grows with every edit of the plan or the eye.
#[derive(Debug, Clone)]
pub struct Job {
    pub revision: u64,
    pub eye: Arc<Eye>,
    pub plan: Plan,
    pub options: SimulationOptions,
    /// The caller's own label for what the job was made from (the planner: its model revision), echoed in
    /// the publication so a result can be matched to the state it belongs to.
    pub tag: u64,
    /// Whether a newer job cancels this one while it runs. A non-preemptible job (a preview while the user
    /// drags) runs to the end, so a stream of mouse moves cannot starve the map; `Worker::cancel_stale`
    /// or `rest` stops it once the pointer rests on a newer position.
    pub preemptible: bool,
    /// Cancel this job, while it runs, once a newer job has been submitted and then nothing newer for this
    /// long: the pointer has come to rest on a newer position, the only one still worth solving. The
    /// worker's own watch thread does it, so no UI frame has to be drawn for it (on a software rasterizer
    /// every frame takes the cores the solve needs).
    pub rest: Option<Duration>,
    /// Build the picture's scene for this view and displacement scale on the worker too, so the UI thread
    /// does not spend a frame on it (tens of milliseconds on the standard mesh).
    pub scene: Option<SceneSpec>,
}

/// What a scene is built for: the view and the displacement scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneSpec {
    pub view: View,
    pub displacement_scale: f64,
}

/// A scene the worker built, with what it was built for.
#[derive(Debug)]
pub struct BuiltScene {
    pub spec: SceneSpec,
    pub scene: Arc<Scene>,
}

impl Job {
    /// A preemptible job with tag 0 and no scene.
    pub fn new(revision: u64, eye: Arc<Eye>, plan: Plan, options: SimulationOptions) -> Self {
        Self { revision, eye, plan, options, tag: 0, preemptible: true, rest: None, scene: None }
    }
}

/// A finished job as the UI sees it.
#[derive(Debug)]
pub struct Published {
    pub revision: u64,
    /// The eye and plan the result was computed from.
    pub eye: Arc<Eye>,
    pub tag: u64,
    pub plan: Plan,
    pub options: SimulationOptions,
    pub result: Result<Outcome, SimulationError>,
    /// The scene asked for in the job.
    pub scene: Option<BuiltScene>,
}

/// Held by the worker running a solve on the standard or fine mesh.
static LARGE_SOLVE: Mutex<()> = Mutex::new(());

/// Where the pointer is now, straight from the window system (`pointer::x11_probe`), or None when that
/// cannot be told: see `Worker::watch_pointer`.
pub type PointerProbe = Box<dyn FnMut() -> Option<[i32; 2]> + Send>;

/// How often the watch thread looks again at a pointer that has moved since the newest submission.
const POINTER_RECHECK: Duration = Duration::from_millis(4);

struct Shared {
    latest: Mutex<Option<Arc<Published>>>,
    /// Revision now running (0: idle).
    running: AtomicU64,
    /// When the running job began to simulate (None while it waits for the other plan's large solve).
    solving_since: Mutex<Option<Instant>>,
    /// Where the running job's Newton iterations are (finite-strain models only).
    newton: Mutex<Option<SolveProgress>>,
    /// Whether the running job may be cancelled by a newer one.
    running_preemptible: AtomicBool,
    /// Cancel flag of the running job.
    cancel: Mutex<Arc<AtomicBool>>,
    /// Newest revision submitted.
    newest: AtomicU64,
    /// Jobs submitted and not yet taken up (run or dropped as stale).
    pending: AtomicU64,
    /// The running job's `rest` in microseconds (0: none).
    running_rest_us: AtomicU64,
    /// When the newest job was submitted, for the watch thread (None once it has been looked at).
    submitted_at: Mutex<Option<Instant>>,
    /// Wakes the watch thread: a submission, or the worker going away.
    wake: Condvar,
    stop: AtomicBool,
    /// For the watch thread: where the pointer is (`Worker::watch_pointer`).
    pointer: Mutex<Option<PointerProbe>>,
}

/// Handle owned by the UI; dropping it stops the thread after its current stage.
pub struct Worker {
    tx: Option<Sender<Job>>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    watch: Option<JoinHandle<()>>,
}

impl Worker {
    /// Start the worker; `notify` is called (from the worker thread) after each publication, e.g. to
    /// request a repaint.
    pub fn spawn(notify: impl Fn() + Send + 'static) -> std::io::Result<Self> {
        let (tx, rx) = channel::<Job>();
        let shared = Arc::new(Shared {
            latest: Mutex::new(None),
            running: AtomicU64::new(0),
            solving_since: Mutex::new(None),
            newton: Mutex::new(None),
            running_preemptible: AtomicBool::new(true),
            cancel: Mutex::new(Arc::new(AtomicBool::new(false))),
            newest: AtomicU64::new(0),
            pending: AtomicU64::new(0),
            running_rest_us: AtomicU64::new(0),
            submitted_at: Mutex::new(None),
            wake: Condvar::new(),
            stop: AtomicBool::new(false),
            pointer: Mutex::new(None),
        });
        let s = Arc::clone(&shared);
        // The solver's own thread pool, at a lower scheduling priority than the UI: a solve takes every core
        // it can get, and the window (including a software rasterizer's threads) must still draw frames.
        let pool = rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("keratoplan-solve-{i}"))
            .start_handler(|_| lower_priority())
            .build()
            .map_err(std::io::Error::other)?;
        let thread = std::thread::Builder::new().name("keratoplan-solver".into()).spawn(move || {
            lower_priority();
            pool.install(|| run(rx, s, notify))
        })?;
        let s = Arc::clone(&shared);
        let watch = std::thread::Builder::new().name("keratoplan-rest".into()).spawn(move || watch(&s))?;
        Ok(Worker { tx: Some(tx), shared, thread: Some(thread), watch: Some(watch) })
    }

    /// Queue a job; a running older job is cancelled if it is preemptible. Never blocks.
    pub fn submit(&self, job: Job) {
        self.shared.newest.fetch_max(job.revision, Ordering::SeqCst);
        if let Ok(c) = self.shared.cancel.lock() {
            let running = self.shared.running.load(Ordering::SeqCst);
            if running != 0 && running < job.revision && self.shared.running_preemptible.load(Ordering::SeqCst) {
                c.store(true, Ordering::SeqCst);
            }
        }
        {
            let mut at = self.shared.submitted_at.lock().unwrap_or_else(PoisonError::into_inner);
            *at = Some(Instant::now());
            self.shared.wake.notify_all();
        }
        if let Some(tx) = &self.tx {
            self.shared.pending.fetch_add(1, Ordering::SeqCst);
            // A closed channel means the thread is gone; the job is then simply not run.
            if tx.send(job).is_err() {
                self.shared.pending.fetch_sub(1, Ordering::SeqCst);
            }
        }
    }

    /// Let the watch thread ask where the pointer is before it takes a job's `rest` as over. The window
    /// handles pointer moves only between its frames, and three frames of a software rasterizer can take
    /// longer than the time between two moves of a pointer that moves 30 times a second: by the clock
    /// alone such a pointer rests between almost every two moves, and the preview that was to keep the
    /// map live is cancelled. A pointer that has moved since the newest submission has a move on its way,
    /// so the watch thread waits for it, at most another `rest`; one that has not moved rests.
    pub fn watch_pointer(&self, probe: PointerProbe) {
        *self.shared.pointer.lock().unwrap_or_else(PoisonError::into_inner) = Some(probe);
    }

    /// The newest published result, if any.
    pub fn latest(&self) -> Option<Arc<Published>> {
        self.shared.latest.lock().ok().and_then(|l| l.clone())
    }

    /// Revision being solved now, if any.
    /// When the running job began to simulate; None while nothing runs or the job still waits for the
    /// other plan's standard or fine solve (one at a time).
    pub fn solving_since(&self) -> Option<Instant> {
        self.running()?;
        *self.shared.solving_since.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The running solve's last Newton iteration (a finite-strain model's), if any.
    pub fn newton_progress(&self) -> Option<SolveProgress> {
        self.running()?;
        *self.shared.newton.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    pub fn running(&self) -> Option<u64> {
        match self.shared.running.load(Ordering::SeqCst) {
            0 => None,
            r => Some(r),
        }
    }

    /// Whether the shown result is behind the newest submitted revision (the UI marks it "updating").
    pub fn is_stale(&self) -> bool {
        let newest = self.shared.newest.load(Ordering::SeqCst);
        self.latest().is_none_or(|p| p.revision < newest)
    }

    /// Nothing running and nothing queued (a cancelled job leaves the worker idle, unpublished).
    pub fn idle(&self) -> bool {
        self.shared.pending.load(Ordering::SeqCst) == 0 && self.shared.running.load(Ordering::SeqCst) == 0
    }

    /// Cancel the running job if a newer one has been submitted, preemptible or not (the planner calls
    /// this when the pointer rests during a drag: only the newest position matters then). Returns whether
    /// a job was cancelled.
    pub fn cancel_stale(&self) -> bool {
        cancel_stale(&self.shared)
    }

    /// Cancel whatever is running (the result will not be published).
    pub fn cancel(&self) {
        if let Ok(c) = self.shared.cancel.lock() {
            c.store(true, Ordering::SeqCst);
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.cancel();
        self.tx.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        {
            let _at = self.shared.submitted_at.lock().unwrap_or_else(PoisonError::into_inner);
            self.shared.stop.store(true, Ordering::SeqCst);
            self.shared.wake.notify_all();
        }
        if let Some(t) = self.watch.take() {
            let _ = t.join();
        }
    }
}

fn run(rx: Receiver<Job>, shared: Arc<Shared>, notify: impl Fn()) {
    // The last preview's element matrices: the next preview (a drag's next step) copies those of the
    // elements that did not move instead of integrating them again.
    let mut elements = None;
    while let Ok(mut job) = rx.recv() {
        // Only the newest queued job matters.
        while let Ok(newer) = rx.try_recv() {
            shared.pending.fetch_sub(1, Ordering::SeqCst);
            if newer.revision >= job.revision {
                job = newer;
            }
        }
        let published = shared.latest.lock().ok().and_then(|l| l.as_ref().map(|p| p.revision)).unwrap_or(0);
        if job.revision <= published || shared.newest.load(Ordering::SeqCst) > job.revision {
            // Stale already: a newer job is queued or published.
            shared.pending.fetch_sub(1, Ordering::SeqCst);
            continue;
        }
        let flag = Arc::new(AtomicBool::new(false));
        // The flag and the running revision change together under the lock, so a cancel decided on the
        // old revision can never hit the new job's flag.
        {
            let mut c = shared.cancel.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            *c = Arc::clone(&flag);
            shared.running_preemptible.store(job.preemptible, Ordering::SeqCst);
            let rest_us = job.rest.map_or(0, |r| u64::try_from(r.as_micros()).unwrap_or(u64::MAX).max(1));
            shared.running_rest_us.store(rest_us, Ordering::SeqCst);
            shared.running.store(job.revision, Ordering::SeqCst);
            *shared.solving_since.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = None;
        }
        shared.pending.fetch_sub(1, Ordering::SeqCst);
        // One large solve at a time in the whole program: plans A and B factoring the standard mesh side
        // by side would double the peak memory (about 2 GiB each) and finish no sooner on a few cores.
        let _large = (job.options.mesh.resolution != Resolution::Preview)
            .then(|| LARGE_SOLVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner));
        if flag.load(Ordering::SeqCst) {
            // Cancelled while waiting for the other plan's solve.
            shared.running.store(0, Ordering::SeqCst);
            continue;
        }
        *shared.solving_since.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(Instant::now());
        *shared.newton.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = None;
        // Each Newton iteration is recorded; the toolbar, which ticks twice a second while a solve runs,
        // shows the latest.
        let progress = |p: SolveProgress| {
            *shared.newton.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(p);
        };
        let result = simulate_reporting(&job.eye, &job.plan, &job.options, Some(&flag), &mut elements, &progress);
        let cancelled = || flag.load(Ordering::SeqCst) || matches!(result, Err(SimulationError::Cancelled));
        // A job cancelled during its last stage does not build a scene nobody will see (about 9 ms on the
        // preview mesh, which the newer job is waiting for).
        if cancelled() {
            shared.running.store(0, Ordering::SeqCst);
            continue;
        }
        let scene = match (&result, job.scene) {
            (Ok(outcome), Some(spec)) => {
                let (name, view, scale) = (&job.plan.name, spec.view, spec.displacement_scale);
                Some(BuiltScene { spec, scene: Arc::new(Scene::new(outcome, &job.eye.anterior, name, view, scale)) })
            }
            _ => None,
        };
        if cancelled() {
            shared.running.store(0, Ordering::SeqCst);
            continue;
        }
        if let Ok(mut latest) = shared.latest.lock()
            && latest.as_ref().is_none_or(|p| p.revision < job.revision)
        {
            *latest = Some(Arc::new(Published {
                revision: job.revision,
                eye: Arc::clone(&job.eye),
                tag: job.tag,
                plan: job.plan,
                options: job.options,
                result,
                scene,
            }));
        }
        // Idle only once the result is visible, so "idle" always means "everything finished is published".
        shared.running.store(0, Ordering::SeqCst);
        notify();
    }
}

/// The watch thread: once the newest submission is `rest` old and the running job (which has a `rest`) is
/// older than it, cancel that job; but while the pointer has moved since that submission (when a probe
/// says where it is: `Worker::watch_pointer`), wait for the move, up to twice `rest` in all.
fn watch(shared: &Shared) {
    let lock = || shared.submitted_at.lock().unwrap_or_else(PoisonError::into_inner);
    let pointer = || shared.pointer.lock().unwrap_or_else(PoisonError::into_inner).as_mut().and_then(|probe| probe());
    let mut at = lock();
    // The newest submission looked at, and where the pointer was then.
    let mut seen: Option<(Instant, Option<[i32; 2]>)> = None;
    while !shared.stop.load(Ordering::SeqCst) {
        let Some(submitted) = *at else {
            at = shared.wake.wait(at).unwrap_or_else(PoisonError::into_inner);
            continue;
        };
        let rest = Duration::from_micros(shared.running_rest_us.load(Ordering::SeqCst));
        if rest.is_zero() {
            // The running job (if any) stays until the next one takes over; wait for the next submission.
            *at = None;
            continue;
        }
        // The probe asks the window system, so it runs without the lock the UI's submissions take.
        if seen.is_none_or(|(s, _)| s != submitted) {
            drop(at);
            seen = Some((submitted, pointer()));
            at = lock();
            continue;
        }
        let waited = submitted.elapsed();
        if waited < rest {
            at = shared.wake.wait_timeout(at, rest - waited).unwrap_or_else(PoisonError::into_inner).0;
            continue;
        }
        let then = seen.and_then(|(_, p)| p);
        if then.is_some() && waited < 2 * rest {
            drop(at);
            let moved = pointer().is_some_and(|now| Some(now) != then);
            at = lock();
            if *at != Some(submitted) {
                continue;
            }
            if moved {
                at = shared.wake.wait_timeout(at, POINTER_RECHECK).unwrap_or_else(PoisonError::into_inner).0;
                continue;
            }
        }
        *at = None;
        cancel_stale(shared);
    }
}

/// Cancel the running job if a newer one has been submitted; whether it did.
fn cancel_stale(shared: &Shared) -> bool {
    let Ok(c) = shared.cancel.lock() else { return false };
    let running = shared.running.load(Ordering::SeqCst);
    let stale = running != 0 && running < shared.newest.load(Ordering::SeqCst);
    if stale {
        c.store(true, Ordering::SeqCst);
    }
    stale
}

/// Lower the calling thread's scheduling priority so solver threads yield to the UI: SCHED_IDLE (the
/// thread runs only on cores nothing else wants), else nice 10.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: sched_setscheduler and setpriority only read their arguments; pid/who 0 names the calling
    // thread on Linux. A failure (not permitted) just leaves the policy as it was.
    unsafe {
        let param = libc::sched_param { sched_priority: 0 };
        if libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) != 0 {
            libc::setpriority(libc::PRIO_PROCESS, 0, 10);
        }
    }
}
