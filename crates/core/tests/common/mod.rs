//! Surfaces and helpers shared by the integration tests.
#![allow(dead_code)]

use keratoplan_core::cornea::{Anterior, AnteriorShape, ZernikeSet};
use keratoplan_core::cornea::{Conic, ToricConic, ZernikeTerm};

/// The four analytic test corneas of the reconstruction criterion, with names.
pub fn analytic_corneas() -> Vec<(&'static str, Anterior)> {
    let plain = |shape| Anterior { shape, zernike: None };
    // Coma Z(3,1) contains a tilt (-2 rho); curvature data cannot carry an apex tilt (the topographer's axis
    // is the vertex normal, z'(0) = 0), so the tilt is cancelled with Z(1,1) = 2 rho: sqrt(8) * c31 of it.
    let coma_um = 0.5;
    let trefoil_um = 0.4;
    let irregular = Anterior {
        shape: AnteriorShape::Conic(Conic::new(7.72, -0.26)),
        zernike: Some(ZernikeSet {
            radius_mm: 4.0,
            terms: vec![
                ZernikeTerm { n: 3, m: 1, coefficient_um: coma_um },
                ZernikeTerm { n: 1, m: 1, coefficient_um: 8f64.sqrt() * coma_um },
                ZernikeTerm { n: 3, m: -3, coefficient_um: trefoil_um },
            ],
        }),
    };
    vec![
        ("sphere 7.8", plain(AnteriorShape::Conic(Conic::new(7.8, 0.0)))),
        ("conic 7.72 Q -0.26", plain(AnteriorShape::Conic(Conic::new(7.72, -0.26)))),
        (
            "toric 7.6/7.9 @ 90",
            plain(AnteriorShape::Toric(ToricConic {
                steep_radius_mm: 7.6,
                flat_radius_mm: 7.9,
                steep_axis_deg: 90.0,
                q_steep: -0.26,
                q_flat: -0.26,
            })),
        ),
        ("conic + coma + trefoil", irregular),
    ]
}

/// Radii 0, 0.25, ... up to and including the first sample at or beyond `outer`.
pub fn sample_radii(step: f64, outer: f64) -> Vec<f64> {
    let n = (outer / step).ceil() as usize;
    (0..=n).map(|i| i as f64 * step).collect()
}

/// The problem fem solves for `eye` (the model stage).
pub fn model(eye: &keratoplan_core::cornea::Eye) -> keratoplan_core::fem::Problem {
    keratoplan_core::model::problem(eye).expect("the eye is a valid model")
}
