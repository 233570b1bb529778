//! Property tests over random corneas: exact derivatives agree with the sag, and the reconstruction meets
//! its accuracy criterion for any plausible toric cornea, not only the four named ones.

mod common;

use keratoplan_core::cornea::Surface;
use keratoplan_core::cornea::{Anterior, AnteriorShape, ZernikeSet};
use keratoplan_core::cornea::{CurvatureKind, ReconstructedSurface, ToricConic, ZernikeTerm};
use keratoplan_core::optics::{ColourScale, axial_curvature, power_from_curvature, sample_meridian_curvature};
use proptest::prelude::*;

fn toric() -> impl Strategy<Value = ToricConic> {
    (7.0..8.4f64, 0.0..0.6f64, 0.0..180.0f64, -0.6..0.2f64, -0.6..0.2f64).prop_map(|(r, d, axis, qs, qf)| ToricConic {
        steep_radius_mm: r,
        flat_radius_mm: r + d,
        steep_axis_deg: axis,
        q_steep: qs,
        q_flat: qf,
    })
}

fn irregular() -> impl Strategy<Value = Anterior> {
    (toric(), -1.0..1.0f64, -1.0..1.0f64, -0.5..0.5f64).prop_map(|(t, c31, c3m3, c40)| Anterior {
        shape: AnteriorShape::Toric(t),
        zernike: Some(ZernikeSet {
            radius_mm: 4.0,
            terms: vec![
                ZernikeTerm { n: 3, m: 1, coefficient_um: c31 },
                ZernikeTerm { n: 1, m: 1, coefficient_um: 8f64.sqrt() * c31 },
                ZernikeTerm { n: 3, m: -3, coefficient_um: c3m3 },
                ZernikeTerm { n: 4, m: 0, coefficient_um: c40 },
            ],
        }),
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn sag_derivatives_match_finite_differences(a in irregular(), x in -5.0..5.0f64, y in -5.0..5.0f64) {
        let h = 1e-4;
        let s = |dx: f64, dy: f64| a.sag(x + dx, y + dy).s;
        let d = a.sag(x, y);
        prop_assert!((d.sx - (s(h, 0.0) - s(-h, 0.0)) / (2.0 * h)).abs() < 1e-7);
        prop_assert!((d.sy - (s(0.0, h) - s(0.0, -h)) / (2.0 * h)).abs() < 1e-7);
        prop_assert!((d.sxx - (s(h, 0.0) - 2.0 * d.s + s(-h, 0.0)) / (h * h)).abs() < 1e-4);
        prop_assert!((d.syy - (s(0.0, h) - 2.0 * d.s + s(0.0, -h)) / (h * h)).abs() < 1e-4);
        let dxy = (s(h, h) - s(h, -h) - s(-h, h) + s(-h, -h)) / (4.0 * h * h);
        prop_assert!((d.sxy - dxy).abs() < 1e-4);
        let k = a.principal_curvatures(x, y);
        prop_assert!(k.k_max >= k.k_min && k.k_min > 0.0);
    }

    #[test]
    fn reconstruction_meets_the_criterion_for_random_corneas(a in irregular(), tangential in any::<bool>()) {
        let kind = if tangential { CurvatureKind::Tangential } else { CurvatureKind::Axial };
        let data = sample_meridian_curvature(&a, kind, &common::sample_radii(0.25, 5.85), 32);
        let rebuilt = ReconstructedSurface::from_meridians("random", &data).map_err(|e| TestCaseError::fail(e.to_string()))?;
        for j in 0..37 {
            let phi = (j as f64 * 9.7).to_radians();
            for i in 0..=39 {
                let r = i as f64 * 0.15;
                let (x, y) = (r * phi.cos(), r * phi.sin());
                let e = (power_from_curvature(axial_curvature(&a, x, y, phi)) - power_from_curvature(axial_curvature(&rebuilt, x, y, phi))).abs();
                prop_assert!(e <= if r <= 4.0 { 0.01 } else { 0.05 }, "error {} D at r {} phi {}", e, r, phi.to_degrees());
            }
        }
    }

    #[test]
    fn diverging_scale_orders_values(max in 0.01..500.0f64, a in -1.0..1.0f64, b in -1.0..1.0f64) {
        let s = ColourScale::diverging(max, "D");
        prop_assert!(s.max() >= max && -s.min() >= max);
        let (lo, hi) = if a < b { (a * max, b * max) } else { (b * max, a * max) };
        prop_assert!(s.bin_of(lo) <= s.bin_of(hi));
        prop_assert!(s.colours.len() <= 17);
    }
}
