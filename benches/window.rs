//! The drag target in the real window (`cargo bench --bench window`): the planner binary under Xvfb on the
//! software adapter, driven through the X server by xdotool as a user would drive it. A radial cut is
//! dragged out over 1.32 s, the button is held until the map shows the last move's draft, then released;
//! the standard solve is awaited, the cut undone, and the next drag begins at another meridian. The drags
//! are made twice: with a pointer move every 33 ms (30 Hz, as `benches/planner.rs` does in egui_kittest)
//! and every 8 ms (125 Hz, what a USB mouse reports).
//!
//! The latency is the one the app measures itself with `gui --drag-report`: from the UI thread's handling
//! of the last pointer move to the start of the frame after the one that painted the draft's result, so
//! that frame's painting and presenting are included. The window handles a move only at its next frame,
//! so the latency from the move itself is reported too: from xdotool's exit right after its last move to
//! the same frame's start, both on the system's monotonic clock. How live the map stayed while the
//! pointer moved (the previews shown during each drag, and the oldest the map was at a pointer move) is
//! reported too.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

/// Drags measured at each pointer rate.
const DRAGS: usize = 8;
/// How long the pointer moves in each drag, and the times between its moves.
const DRAG_TIME: Duration = Duration::from_millis(1320);
const MOVE_EVERY: [Duration; 2] = [Duration::from_millis(33), Duration::from_millis(8)];

/// What the drags at one pointer rate measured, one entry per drag.
#[derive(Default)]
struct Drags {
    /// After xdotool made the last pointer move: the map shown (ms).
    from_move: Vec<f64>,
    /// After the window handled the last pointer move: the map shown, its result taken in, and that
    /// preview's simulate (ms).
    shown: Vec<f64>,
    taken: Vec<f64>,
    simulate: Vec<f64>,
    /// Previews shown during the drag, and the oldest the map was at a pointer move (ms).
    live: Vec<(f64, f64)>,
    /// From the release until both plans settled on the standard mesh (s).
    standard: Vec<f64>,
    /// The time between pointer moves that the driver achieved (ms).
    interval_ms: Vec<f64>,
}

/// A child process killed when the bench ends, however it ends.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn require(program: &str, package: &str) {
    let found = Command::new(program).arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok();
    assert!(found, "{program} not found: install the Debian package {package} (apt-get install {package})");
}

/// The X display the bench started.
static DISPLAY: OnceLock<String> = OnceLock::new();

fn xdotool(args: &[&str]) -> String {
    let display = DISPLAY.get().expect("Xvfb started");
    let out = Command::new("xdotool").args(args).env("DISPLAY", display).output().expect("xdotool runs");
    assert!(out.status.success(), "xdotool {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

/// The numbers in a report line, in order ("(592.0," counts as 592).
fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace().filter_map(|t| t.trim_matches(|c: char| "(),".contains(c)).parse().ok()).collect()
}

/// The next report line containing `what`, within `limit`.
fn wait_for(lines: &Receiver<String>, what: &str, limit: Duration) -> String {
    let until = Instant::now() + limit;
    loop {
        let left = until.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(line) if line.contains(what) => return line,
            Ok(_) => {}
            Err(e) => panic!("no '{what}' from the planner within {limit:?} ({e})"),
        }
    }
}

/// Xvfb, stopped with SIGTERM so that it removes its lock file and socket: a killed one leaves both
/// behind, and a display number then looks taken to whoever looks for a free one.
struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let pid = libc::pid_t::try_from(self.0.id()).expect("a process id");
        // SAFETY: kill only sends a signal to the Xvfb this bench started and has not yet waited for.
        unsafe { libc::kill(pid, libc::SIGTERM) };
        let _ = self.0.wait();
    }
}

/// Start Xvfb on a display it picks itself (`-displayfd`: it skips the displays in use and clears the
/// stale locks of dead servers); returns it and the display name.
fn start_xvfb() -> (Xvfb, String) {
    let mut child = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1400x900x24", "-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts");
    let lines = lines_of(child.stdout.take().expect("piped stdout"), |_| true);
    let xvfb = Xvfb(child);
    // Xvfb writes the number once it listens on the display.
    let line = lines.recv_timeout(Duration::from_secs(10)).expect("Xvfb names its display within 10 s");
    let n: u32 = line.trim().parse().unwrap_or_else(|_| panic!("Xvfb named no display: {line:?}"));
    (xvfb, format!(":{n}"))
}

/// The lines of a child's output that `keep` accepts, read on their own thread as they come.
fn lines_of(output: impl std::io::Read + Send + 'static, keep: fn(&str) -> bool) -> Receiver<String> {
    let (tx, lines) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(output).lines().map_while(Result::ok) {
            if keep(&line) && tx.send(line).is_err() {
                return;
            }
        }
    });
    lines
}

/// The system's monotonic clock (ms), as the planner's drag report gives it.
fn monotonic_ms() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec it is given.
    assert_eq!(unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) }, 0, "the monotonic clock");
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 * 1e-6
}

fn stats(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (s[s.len() / 2], s[(s.len() * 95 / 100).min(s.len() - 1)], s[s.len() - 1])
}

fn main() {
    require("Xvfb", "xvfb");
    require("xdotool", "xdotool");
    let (_xvfb, display) = start_xvfb();
    DISPLAY.get_or_init(|| display.clone());
    let runtime = tempfile::tempdir().expect("a runtime directory");
    let mut app = Command::new(env!("CARGO_BIN_EXE_keratoplan"))
        // The seed's linear cornea, whose figures docs/performance.md holds: the default cornea's map of a
        // dragged cut is bounded below by its drag preview's simulate (`keratoplan bench`, 1.2 s), and each
        // release's standard solve would take the bench's 16 drags past half an hour.
        .args(["gui", "--no-autosave", "--drag-report", "--patient", "assets/patients/seed-linear.json"])
        .env("DISPLAY", &display)
        .env("XDG_RUNTIME_DIR", runtime.path())
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the planner starts");
    let lines = lines_of(app.stderr.take().expect("piped stderr"), |line| line.starts_with("drag report"));
    let _app = Killed(app);

    let startup = Instant::now();
    let settled = wait_for(&lines, "plans settled", Duration::from_secs(300));
    let startup_s = startup.elapsed().as_secs_f64();
    let [x0, y0, sx, sy] = numbers(&settled)[..] else { panic!("unexpected report: {settled}") };
    let window = xdotool(&["search", "--sync", "--name", "^keratoplan$"]);
    let window = window.lines().next().expect("the planner's window").to_string();
    xdotool(&["windowfocus", "--sync", &window]);
    // The radial tool.
    xdotool(&["key", "2"]);
    let point = |r: f64, deg: f64| {
        let a = deg.to_radians();
        [format!("{:.0}", x0 + r * sx * a.cos()), format!("{:.0}", y0 - r * sy * a.sin())]
    };
    let move_to = |p: [String; 2]| xdotool(&["mousemove", "--window", &window, &p[0], &p[1]]);

    let mut measured = Vec::new();
    for every in MOVE_EVERY {
        let mut m = Drags::default();
        for k in 0..DRAGS {
            // Meridians clear of RK 4's cuts at 0, 90, 180 and 270 degrees.
            let axis = 20.0 + 30.0 * (k % 3) as f64 + 90.0 * (k / 3 % 4) as f64;
            move_to(point(1.5, axis));
            std::thread::sleep(Duration::from_millis(100));
            xdotool(&["mousedown", "1"]);
            std::thread::sleep(Duration::from_millis(50));
            // One xdotool for the whole drag, its moves chained with its own sleeps: a process per move
            // takes 20 ms or more to start on this machine while the planner solves, so it could not move
            // the pointer more often than about 50 Hz.
            let moves = (DRAG_TIME.as_millis() / every.as_millis()) as usize;
            let pause = format!("{:.3}", every.as_secs_f64());
            let mut chain: Vec<String> = Vec::new();
            for i in 0..=moves {
                let t = i as f64 / moves as f64;
                if i > 0 {
                    chain.extend(["sleep".to_string(), pause.clone()]);
                }
                let [x, y] = point(3.0 + 2.0 * t, axis + 10.0 * t);
                chain.extend(["mousemove".to_string(), "--window".to_string(), window.clone(), x, y]);
            }
            let began = Instant::now();
            xdotool(&chain.iter().map(String::as_str).collect::<Vec<_>>());
            let last_move = monotonic_ms();
            m.interval_ms.push(began.elapsed().as_secs_f64() * 1e3 / moves as f64);
            let line = wait_for(&lines, "map showed", Duration::from_secs(60));
            let [shown_ms, taken_ms, solve_ms, previews, oldest_ms, shown_at] = numbers(&line)[..] else {
                panic!("unexpected report: {line}")
            };
            m.from_move.push(shown_at - last_move);
            m.shown.push(shown_ms);
            m.taken.push(taken_ms);
            m.simulate.push(solve_ms);
            m.live.push((previews, oldest_ms));
            let released = Instant::now();
            xdotool(&["mouseup", "1"]);
            wait_for(&lines, "plans settled", Duration::from_secs(120));
            m.standard.push(released.elapsed().as_secs_f64());
            xdotool(&["key", "ctrl+z"]);
            wait_for(&lines, "plans settled", Duration::from_secs(120));
        }
        measured.push((every, m));
    }

    println!("the planner window under Xvfb (1400x900 screen, 1280x800 window), software adapter, xdotool");
    for (every, m) in &measured {
        let hz = 1000.0 / every.as_millis() as f64;
        let (achieved, _, slowest) = stats(&m.interval_ms);
        println!();
        println!("pointer moves at {hz:.0} Hz: every {achieved:.1} ms (median of the drags; slowest {slowest:.1} ms)");
        println!("{:<58} {:>6} {:>7} {:>7} {:>7}", "after the last pointer move (ms)", "drags", "median", "p95", "max");
        for (name, v) in [
            ("map shows the dragged cut, from xdotool's move", &m.from_move),
            ("  from the window's handling of the move", &m.shown),
            ("  its result taken in by the UI", &m.taken),
            ("  the shown preview's simulate", &m.simulate),
        ] {
            let (med, p95, max) = stats(v);
            println!("{name:<58} {:>6} {med:>7.0} {p95:>7.0} {max:>7.0}", v.len());
        }
        let each: Vec<String> = (0..m.shown.len())
            .map(|i| format!("{:.0}/{:.0} ({:.0})", m.from_move[i], m.shown[i], m.simulate[i]))
            .collect();
        println!("{:<58} {}", "  each drag: from the move/handling (simulate), ms", each.join(" "));
        let oldest: Vec<f64> = m.live.iter().map(|l| l.1).collect();
        let (med, p95, max) = stats(&oldest);
        let name = "while the pointer moved, the map at most this old (ms)";
        println!("{name:<58} {:>6} {med:>7.0} {p95:>7.0} {max:>7.0}", oldest.len());
        let each: Vec<String> = m.live.iter().map(|(n, ms)| format!("{n:.0} ({ms:.0})")).collect();
        println!("{:<58} {}", "  each drag: previews shown (oldest map, ms)", each.join(" "));
        let (med, _, max) = stats(&m.standard);
        println!("{:<58} {med:>9.1} s (max {max:.1} s)", "release to both plans settled (standard mesh)");
    }
    println!();
    println!("{:<58} {startup_s:>9.1} s", "start-up to both plans settled");
}
