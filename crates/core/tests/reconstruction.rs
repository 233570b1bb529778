//! The seed method's round trip: curvature per meridian of analytic corneas -> reconstructed elevation ->
//! axial power, compared with the analytic axial power. Criterion: 0.01 D inside 8 mm, 0.05 D to the limbus.

mod common;

use keratoplan_core::cornea::Surface;
use keratoplan_core::cornea::{CurvatureKind, CurvatureUnit, MeridianCurvature, ReconstructedSurface};
use keratoplan_core::optics::{axial_curvature, power_from_curvature, sample_meridian_curvature, tangential_curvature};

const LIMBUS_RADIUS: f64 = 5.85;

/// Worst axial-power error (D) inside 4 mm and between 4 mm and the limbus, and worst tangential-power
/// error out to the limbus, over meridians that do not coincide with the sampled ones (every 1.7 deg) and
/// radii every 0.05 mm.
fn worst_errors(truth: &dyn Surface, rebuilt: &dyn Surface) -> (f64, f64, f64) {
    let (mut inner, mut outer, mut tangential) = (0.0f64, 0.0f64, 0.0f64);
    for j in 0..212 {
        let phi = (j as f64 * 1.7).to_radians();
        for i in 0..=117 {
            let r = i as f64 * 0.05;
            let (x, y) = (r * phi.cos(), r * phi.sin());
            let e = (power_from_curvature(axial_curvature(truth, x, y, phi))
                - power_from_curvature(axial_curvature(rebuilt, x, y, phi)))
            .abs();
            let et = (power_from_curvature(tangential_curvature(truth, x, y, phi))
                - power_from_curvature(tangential_curvature(rebuilt, x, y, phi)))
            .abs();
            if r <= 4.0 + 1e-9 {
                inner = inner.max(e);
            } else {
                outer = outer.max(e);
            }
            tangential = tangential.max(et);
        }
    }
    (inner, outer, tangential)
}

fn round_trip(kind: CurvatureKind) {
    let radii = common::sample_radii(0.25, LIMBUS_RADIUS);
    for (name, surface) in common::analytic_corneas() {
        let data = sample_meridian_curvature(&surface, kind, &radii, 32);
        let rebuilt = ReconstructedSurface::from_meridians("generated", &data).expect("valid data");
        let (inner, outer, tangential) = worst_errors(&surface, &rebuilt);
        println!(
            "{kind:?} {name}: axial error {inner:.2e} D (8 mm), {outer:.2e} D (limbus); tangential {tangential:.2e} D"
        );
        assert!(inner <= 0.01, "{name} ({kind:?}): axial power error {inner} D inside 8 mm");
        assert!(outer <= 0.05, "{name} ({kind:?}): axial power error {outer} D out to the limbus");
        assert!(tangential <= 0.05, "{name} ({kind:?}): tangential power error {tangential} D out to the limbus");
        // Elevation too: a few tenths of a micrometre.
        for &(x, y) in &[(1.0, 2.0), (-3.0, 1.5), (4.0, -3.5)] {
            let dz = (surface.sag(x, y).s - rebuilt.sag(x, y).s).abs();
            assert!(dz < 5e-4, "{name}: sag differs by {dz} mm at ({x}, {y})");
        }
    }
}

#[test]
fn round_trip_from_tangential_curvature() {
    round_trip(CurvatureKind::Tangential);
}

#[test]
fn round_trip_from_axial_curvature() {
    round_trip(CurvatureKind::Axial);
}

/// Through the file format too (CSV in diopters and in mm).
#[test]
fn round_trip_through_csv() {
    let radii = common::sample_radii(0.25, LIMBUS_RADIUS);
    let (_, toric) = &common::analytic_corneas()[2];
    for unit in [CurvatureUnit::Diopter, CurvatureUnit::RadiusMm] {
        let data = sample_meridian_curvature(toric, CurvatureKind::Tangential, &radii, 32);
        let parsed = MeridianCurvature::parse("toric.csv", &data.to_csv(unit)).expect("own output parses");
        let rebuilt = ReconstructedSurface::from_meridians("toric.csv", &parsed).expect("valid");
        let (inner, outer, _) = worst_errors(toric, &rebuilt);
        assert!(inner <= 0.01 && outer <= 0.05, "{unit:?}: {inner} {outer}");
    }
}
