//! The background worker: only the newest revision is published, a running job is cancelled by a newer one,
//! errors are published with their revision, and the UI never blocks.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use keratoplan::app::worker::{Job, Worker};
use keratoplan_core::cornea::Eye;
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::{Depth, Incision, Plan, Preset};
use keratoplan_core::study::SimulationOptions;

fn wait_for(worker: &Worker, revision: u64, limit: Duration) -> Arc<keratoplan::app::worker::Published> {
    let start = Instant::now();
    loop {
        if let Some(p) = worker.latest()
            && p.revision >= revision
        {
            return p;
        }
        assert!(start.elapsed() < limit, "revision {revision} not published within {limit:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn job(revision: u64, plan: Plan, resolution: Resolution) -> Job {
    Job::new(revision, Arc::new(Eye::seed_linear()), plan, SimulationOptions::new(resolution))
}

/// A worker and the number of publications it has notified.
fn counting_worker() -> (Worker, Arc<AtomicUsize>) {
    let count = Arc::new(AtomicUsize::new(0));
    let c = Arc::clone(&count);
    let worker = Worker::spawn(move || {
        c.fetch_add(1, Ordering::SeqCst);
    })
    .expect("thread");
    (worker, count)
}

#[test]
fn newest_revision_wins_and_a_running_job_is_cancelled() {
    let (worker, published) = counting_worker();
    // A slow standard solve, immediately superseded by a quick preview of another plan.
    let t = Instant::now();
    worker.submit(job(1, Preset::Rk8.plan(), Resolution::Standard));
    std::thread::sleep(Duration::from_millis(50));
    assert!(t.elapsed() < Duration::from_millis(500), "submit must not block");
    worker.submit(job(2, Preset::Rk4.plan(), Resolution::Preview));
    assert!(worker.is_stale());
    let p2 = wait_for(&worker, 2, Duration::from_secs(60));
    assert_eq!(p2.revision, 2);
    let outcome = p2.result.as_ref().expect("preview solves");
    assert!(outcome.computed_from.plan.contains("RK 4"));
    assert!(!worker.is_stale());
    // Revision 1 was cancelled: nothing older replaces 2, and 2 is the only publication. (Had 1 run to the
    // end, it would have been published first, while 2 waited behind it: two publications.)
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(worker.latest().map(|p| p.revision), Some(2));
    assert_eq!(published.load(Ordering::SeqCst), 1, "revision 1 was published: it was not cancelled");
}

#[test]
fn errors_are_published_with_their_revision() {
    let worker = Worker::spawn(|| {}).expect("thread");
    let bad = Plan {
        name: "into the axis".into(),
        incisions: vec![Incision::Polyline { points_mm: vec![[0.1, 0.0], [2.0, 0.0]], depth: Depth::fraction(0.9) }],
    };
    worker.submit(job(7, bad, Resolution::Preview));
    let p = wait_for(&worker, 7, Duration::from_secs(30));
    let err = p.result.as_ref().expect_err("impossible plan").to_string();
    assert!(err.contains("incision 1") && err.contains("optical axis"), "{err}");
    // The next valid plan replaces it.
    worker.submit(job(8, Preset::Rk4.plan(), Resolution::Preview));
    assert!(wait_for(&worker, 8, Duration::from_secs(30)).result.is_ok());
}

#[test]
fn a_non_preemptible_preview_finishes_before_the_next_job_runs() {
    let worker = Worker::spawn(|| {}).expect("thread");
    let mut first = job(1, Preset::Rk4.plan(), Resolution::Preview);
    first.preemptible = false;
    first.tag = 41;
    worker.submit(first);
    // Wait until it runs, then queue a newer one: the running preview must still be published.
    let start = Instant::now();
    while worker.running().is_none() && worker.latest().is_none() {
        assert!(start.elapsed() < Duration::from_secs(30), "job 1 never started");
        std::thread::sleep(Duration::from_millis(1));
    }
    let mut second = job(2, Preset::Rk8.plan(), Resolution::Preview);
    second.tag = 42;
    worker.submit(second);
    let mut saw_first = false;
    let start = Instant::now();
    loop {
        if let Some(p) = worker.latest() {
            if p.revision == 1 {
                assert_eq!(p.tag, 41);
                saw_first = true;
            }
            if p.revision == 2 {
                assert_eq!(p.tag, 42);
                assert!(
                    p.plan.name.contains("RK 8") || p.plan.describe().contains("8 radial"),
                    "{}",
                    p.plan.describe()
                );
                break;
            }
        }
        assert!(start.elapsed() < Duration::from_secs(60), "job 2 never published");
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(saw_first, "the non-preemptible preview was cancelled instead of finishing");
}

/// A drag's non-preemptible job is not cancelled by the next position, but `cancel_stale` (the pointer came
/// to rest on a newer position) stops it: only the newer one is published.
#[test]
fn cancel_stale_stops_a_non_preemptible_job_behind_a_newer_one() {
    let (worker, publications) = counting_worker();
    // A standard solve takes seconds here, so it is surely still running when cancelled.
    let mut first = job(1, Preset::Rk4.plan(), Resolution::Standard);
    first.preemptible = false;
    worker.submit(first);
    let start = Instant::now();
    while worker.running() != Some(1) {
        assert!(start.elapsed() < Duration::from_secs(30), "job 1 never started");
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(!worker.cancel_stale(), "nothing newer was submitted yet, so nothing is stale");
    let mut second = job(2, Preset::Rk8.plan(), Resolution::Preview);
    second.preemptible = false;
    worker.submit(second);
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(worker.running(), Some(1), "a newer non-preemptible job must not cancel the running one");
    assert!(worker.cancel_stale(), "job 1 is behind job 2");
    let published = wait_for(&worker, 2, Duration::from_secs(60));
    assert_eq!(published.revision, 2);
    assert!(published.result.is_ok());
    assert_eq!(publications.load(Ordering::SeqCst), 1, "the stale job was published too");
}

/// A job with a `rest` survives newer submissions while they keep coming (a pointer still moving), and is
/// cancelled once the newest one has been left alone for that long (the pointer rests): only the newest
/// is then published.
#[test]
fn a_job_with_a_rest_is_cancelled_once_newer_submissions_stop() {
    let (worker, publications) = counting_worker();
    let drag = |revision: u64, plan: Plan, resolution: Resolution| {
        let mut j = job(revision, plan, resolution);
        j.preemptible = false;
        j.rest = Some(Duration::from_millis(40));
        j
    };
    // A standard solve takes seconds here, so it is surely still running throughout.
    worker.submit(drag(1, Preset::Rk4.plan(), Resolution::Standard));
    let start = Instant::now();
    while worker.running() != Some(1) {
        assert!(start.elapsed() < Duration::from_secs(30), "job 1 never started");
        std::thread::sleep(Duration::from_millis(1));
    }
    // Newer positions every 10 ms for half a second: job 1 keeps running.
    let mut revision = 1;
    let moving = Instant::now();
    while moving.elapsed() < Duration::from_millis(500) {
        revision += 1;
        worker.submit(drag(revision, Preset::Rk8.plan(), Resolution::Preview));
        std::thread::sleep(Duration::from_millis(10));
        assert_eq!(worker.running(), Some(1), "job 1 was cancelled while newer jobs kept coming");
    }
    // Then nothing: within a little more than the rest, job 1 is cancelled and the newest one runs.
    let rested = Instant::now();
    while worker.running() == Some(1) {
        assert!(rested.elapsed() < Duration::from_secs(2), "job 1 still runs {:?} after the rest", rested.elapsed());
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(rested.elapsed() >= Duration::from_millis(30), "cancelled before the rest: {:?}", rested.elapsed());
    let published = wait_for(&worker, revision, Duration::from_secs(60));
    assert_eq!(published.revision, revision);
    assert!(published.result.is_ok());
    assert_eq!(publications.load(Ordering::SeqCst), 1, "only the newest job is published");
}

#[test]
fn a_standard_solve_waits_for_the_other_plans_and_says_so() {
    // Two workers (plans A and B) each given a standard-mesh job: one solves, the other waits for it (one
    // large solve at a time) and reports no solving time until its turn, so its progress is not counted
    // from the wait.
    let (a, _) = counting_worker();
    let (b, _) = counting_worker();
    assert!(a.solving_since().is_none(), "idle");
    a.submit(job(1, Preset::Rk4.plan(), Resolution::Standard));
    b.submit(job(1, Preset::Rk4.plan(), Resolution::Standard));
    let start = Instant::now();
    let (first, second) = loop {
        let (sa, sb) = (a.solving_since(), b.solving_since());
        if a.running().is_some() && b.running().is_some() && (sa.is_some() || sb.is_some()) {
            break if sa.is_some() { (&a, &b) } else { (&b, &a) };
        }
        assert!(start.elapsed() < Duration::from_secs(20), "both jobs taken up");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert!(second.running().is_some() && second.solving_since().is_none(), "the second waits");
    let began = first.solving_since().expect("the first solves");
    // Cancelled, the first frees the large solve; the second then begins, later than the first did.
    first.cancel();
    let start = Instant::now();
    while second.solving_since().is_none() {
        assert!(start.elapsed() < Duration::from_secs(20), "the second begins once the first is cancelled");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(second.solving_since().expect("solving") > began);
    second.cancel();
    let start = Instant::now();
    while a.running().is_some() || b.running().is_some() {
        assert!(start.elapsed() < Duration::from_secs(20), "cancelled jobs stop");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(a.solving_since().is_none() && b.solving_since().is_none());
}

/// With a probe of the pointer (`Worker::watch_pointer`), a job with a `rest` is not cancelled while the
/// pointer has moved since the newest submission, its move still on its way to the window: the wait goes
/// on, up to twice the rest. Without a probe the same quiet spell would cancel it at the rest.
#[test]
fn a_pointer_that_has_moved_since_the_newest_submission_is_not_at_rest() {
    let (worker, _) = counting_worker();
    let pointer = Arc::new(std::sync::atomic::AtomicI32::new(0));
    let probe = Arc::clone(&pointer);
    worker.watch_pointer(Box::new(move || Some([probe.load(Ordering::SeqCst), 0])));
    let rest = Duration::from_millis(150);
    let drag = |revision: u64, resolution: Resolution| {
        let mut j = job(revision, Preset::Rk4.plan(), resolution);
        j.preemptible = false;
        j.rest = Some(rest);
        j
    };
    // A standard solve takes seconds here, so it is surely still running throughout.
    worker.submit(drag(1, Resolution::Standard));
    let start = Instant::now();
    while worker.running() != Some(1) {
        assert!(start.elapsed() < Duration::from_secs(30), "job 1 never started");
        std::thread::sleep(Duration::from_millis(1));
    }
    // Past its mesh and ordering, where a cancel is seen within milliseconds.
    std::thread::sleep(Duration::from_millis(700));
    assert_eq!(worker.running(), Some(1), "the standard solve is over already");
    worker.submit(drag(2, Resolution::Preview));
    let submitted = Instant::now();
    // Give the watch thread time to note where the pointer was, then move it on without a submission
    // for a while past the rest: job 1 keeps running.
    std::thread::sleep(Duration::from_millis(30));
    while submitted.elapsed() < rest + Duration::from_millis(100) {
        pointer.fetch_add(1, Ordering::SeqCst);
        std::thread::sleep(Duration::from_millis(10));
        if submitted.elapsed() < rest + Duration::from_millis(90) {
            assert_eq!(worker.running(), Some(1), "cancelled {:?} after the submission", submitted.elapsed());
        }
    }
    // The wait has a bound: twice the rest after the submission, job 1 is cancelled and job 2 runs.
    while worker.running() == Some(1) {
        assert!(submitted.elapsed() < Duration::from_secs(3), "job 1 still runs {:?} on", submitted.elapsed());
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(submitted.elapsed() >= rest + Duration::from_millis(90), "cancelled at {:?}", submitted.elapsed());
    assert_eq!(wait_for(&worker, 2, Duration::from_secs(60)).revision, 2);
}
