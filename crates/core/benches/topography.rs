//! Topography throughput: reconstruction from a topographer's export, a full axial map, the PNG picture.
//! Run: cargo bench --bench topography

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use keratoplan_core::cornea::{CurvatureKind, Eye, ReconstructedSurface, load_patient};
use keratoplan_core::optics::power_map;
use keratoplan_core::optics::render_map;
use keratoplan_core::optics::{
    ColourScale, CurvatureMethod, DiopterStep, MapQuantity, PolarGrid, sample_meridian_curvature,
};

fn benches(c: &mut Criterion) {
    let eye = load_patient(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/patients/astigmatic-irregular.json"
    )))
    .unwrap_or_else(|_| Eye::default_eye());
    let radii: Vec<f64> = (0..=24).map(|i| i as f64 * 0.25).collect();
    let data = sample_meridian_curvature(&eye.anterior, CurvatureKind::Tangential, &radii, 32);
    c.bench_function("reconstruct 32 meridians x 25 radii", |b| {
        b.iter(|| ReconstructedSurface::from_meridians("bench", black_box(&data)))
    });
    let rebuilt = ReconstructedSurface::from_meridians("bench", &data).expect("valid data");
    let grid = PolarGrid::new(5.85, 121, 360);
    c.bench_function("axial map 121 x 360 of reconstructed surface", |b| {
        b.iter(|| power_map(black_box(&rebuilt), MapQuantity::AxialPower, &grid, CurvatureMethod::Analytic, "bench"))
    });
    let map = power_map(&rebuilt, MapQuantity::AxialPower, &grid, CurvatureMethod::Analytic, "bench").expect("map");
    let scale = ColourScale::absolute_diopter(DiopterStep::OneAndHalf);
    c.bench_function("map picture 900 x 700", |b| b.iter(|| render_map(black_box(&map), &scale, "bench", 900, 700)));
}

criterion_group!(topography, benches);
criterion_main!(topography);
