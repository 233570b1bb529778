//! Render timings for `keratoplan bench --standard`: headless export beyond the solve, and frame time of
//! redrawing a standard mesh at 1280 x 800.

use std::time::Instant;

use super::camera::Camera;
use super::export::compose;
use super::gpu::Gpu;
use super::renderer::Renderer;
use super::scene::{Scene, View};
use keratoplan_core::cornea::Eye;
use keratoplan_core::plan::Preset;
use keratoplan_core::study::bench::{BenchRow, peak_rss_mib};
use keratoplan_core::study::{SimulationOptions, simulate};

pub fn run(runs: usize) -> Result<Vec<BenchRow>, String> {
    let eye = Eye::default_eye();
    let plan = Preset::Rk4.plan();
    let outcome = simulate(&eye, &plan, &SimulationOptions::new(keratoplan_core::mesh::Resolution::Standard), None)
        .map_err(|e| e.to_string())?;
    let gpu = Gpu::new().map_err(|e| e.to_string())?;
    let renderer = Renderer::new(&gpu);
    let mut rows = Vec::new();
    let mut times = Vec::new();
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let scene = Scene::new(&outcome, &eye.anterior, &plan.name, View::Refraction, 15.0);
        let img = compose(&gpu, &renderer, &[&scene], &Camera::orbit(6.0), 1600, 1000).map_err(|e| e.to_string())?;
        let _ = img.save_with_format(std::env::temp_dir().join("keratoplan-bench.png"), image::ImageFormat::Png);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    rows.push(BenchRow {
        case: format!("render export beyond the solve, standard RK4, 1600x1000 ({})", gpu.adapter),
        unknowns: outcome.unknowns,
        runs: times.len(),
        median_s: times[times.len() / 2],
        min_s: times[0],
        peak_rss_mib: peak_rss_mib(),
    });
    let scene = Scene::new(&outcome, &eye.anterior, &plan.name, View::Refraction, 15.0);
    let scale = Scene::scale_for(View::Refraction, &[&scene]);
    let mut frames = Vec::new();
    for k in 0..(10 * runs.max(1)) {
        let mut cam = Camera::orbit(6.0);
        cam.azimuth_deg += k as f32;
        let t = Instant::now();
        let _frame = renderer.render(&gpu, &scene, &cam, &scale, 1280, 800);
        gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| e.to_string())?;
        frames.push(t.elapsed().as_secs_f64());
    }
    frames.sort_by(f64::total_cmp);
    rows.push(BenchRow {
        case: format!("render frame, standard mesh, 1280x800 ({:.0} fps)", 1.0 / frames[frames.len() / 2]),
        unknowns: outcome.unknowns,
        runs: frames.len(),
        median_s: frames[frames.len() / 2],
        min_s: frames[0],
        peak_rss_mib: peak_rss_mib(),
    });
    Ok(rows)
}
