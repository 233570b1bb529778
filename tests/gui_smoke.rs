//! The real binary in a real window: under Xvfb it opens the planner, solves the default plan, draws a
//! frame, captures the window to a PNG and exits cleanly.

use std::process::Command;

#[test]
fn planner_window_starts_renders_screenshots_and_exits() {
    let have_xvfb = Command::new("xvfb-run").arg("--help").output().is_ok();
    assert!(have_xvfb, "xvfb-run not found: install the Debian packages xvfb and xauth (.ci/run does)");
    let dir = tempfile::tempdir().expect("tmp");
    let shot = dir.path().join("window.png");
    let runtime = dir.path().join("runtime");
    std::fs::create_dir(&runtime).expect("runtime dir");
    let out = Command::new("timeout")
        .args(["240", "xvfb-run", "-a", "-s", "-screen 0 1600x1000x24"])
        .arg(env!("CARGO_BIN_EXE_keratoplan"))
        .args(["gui", "--mesh", "preview", "--no-autosave", "--screenshot-and-exit"])
        .arg(&shot)
        .env("XDG_RUNTIME_DIR", &runtime)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("xvfb-run starts");
    let log = format!("{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "the planner did not exit cleanly ({}):\n{log}", out.status);
    assert!(log.contains("screenshot written"), "{log}");
    // Under X11 a file dialog is the window's child, and the workers can ask the X server where the
    // pointer is (`app::pointer`).
    assert!(log.contains("file dialogs open as children of X11 window 0x"), "{log}");
    assert!(log.contains("a drag's rest is checked against where the X server has the pointer"), "{log}");
    // Light or dark as the desktop prefers (Xvfb reports no preference).
    assert!(log.contains("theme: the system's preference"), "{log}");
    let img = image::open(&shot).expect("the screenshot is a PNG").to_rgb8();
    assert_eq!((img.width(), img.height()), (1280, 800), "the default window size");
    // The tool palette is on screen, inside the window, with the tool in hand's button drawn selected.
    let line = log.lines().find(|l| l.starts_with("tool palette at")).unwrap_or_else(|| panic!("{log}"));
    let n: Vec<f64> = line.split(|c: char| !(c.is_ascii_digit() || c == '.')).filter_map(|t| t.parse().ok()).collect();
    let (x0, y0, x1, y1) = (n[0] as u32, n[1] as u32, n[2] as u32, n[3] as u32);
    assert!(x0 < x1 && y0 < y1 && x1 <= img.width() && y1 <= img.height(), "{line}");
    let hex = line.rsplit('#').next().expect("a colour");
    let fill: Vec<i32> = (0..3).map(|i| i32::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("hex")).collect();
    let selected = (x0..x1)
        .flat_map(|x| (y0..y1).map(move |y| (x, y)))
        .filter(|&(x, y)| (0..3).all(|c| (img.get_pixel(x, y).0[c] as i32 - fill[c]).abs() <= 6))
        .count();
    assert!(selected > 300, "the selected tool's button should show in the palette: {selected} pixels of #{hex}");
    // The refractive-change map of RK 4 is on screen: many clearly blue pixels (flattening) in the middle.
    let (w, h) = (img.width(), img.height());
    let mut blue = 0;
    for y in h / 4..3 * h / 4 {
        for x in w / 4..3 * w / 4 {
            let p = img.get_pixel(x, y).0;
            if p[2] > 150 && p[2] as i32 - p[0] as i32 > 60 {
                blue += 1;
            }
        }
    }
    assert!(blue > 5000, "the map should be on screen; {blue} blue pixels");
}
