//! Sim-K, keratometry, maps and the elevation-grid surface against analytic values.

mod common;

use keratoplan_core::cornea::Surface;
use keratoplan_core::cornea::{Anterior, AnteriorShape};
use keratoplan_core::cornea::{Conic, CurvatureKind, ElevationGrid, Eye, ReconstructedSurface, ToricConic};
use keratoplan_core::optics::{
    CurvatureMethod, Map, MapQuantity, PolarGrid, axial_curvature, power_from_curvature, sample_meridian_curvature,
    sim_k,
};
use keratoplan_core::optics::{elevation_map, power_map};

#[test]
fn sim_k_of_a_sphere_is_exact_also_after_reconstruction() {
    let sphere = Conic::new(7.8, 0.0);
    let expect = 337.5 / 7.8;
    let data = sample_meridian_curvature(&sphere, CurvatureKind::Axial, &common::sample_radii(0.25, 5.85), 32);
    let rebuilt = ReconstructedSurface::from_meridians("sphere", &data).expect("valid");
    // Exact to round-off on every path: the analytic curvature and the three-point circle on the analytic
    // sphere and on its reconstruction (measured 2e-13 D).
    for (label, s) in [("analytic", &sphere as &dyn Surface), ("reconstructed", &rebuilt)] {
        for method in [CurvatureMethod::Analytic, CurvatureMethod::ThreePointCircle] {
            let k = sim_k(s, 3.0, method);
            let err = (k.k1_d - expect).abs().max((k.k2_d - expect).abs()).max(k.cylinder_d.abs());
            println!("{label} {method:?}: largest error {err:.2e} D");
            assert!(err < 1e-8, "{label} {method:?}: {err:.2e} D off: {k:?}");
        }
    }
}

/// Axial power of a toric conic along one of its principal meridians at radius r (it is that conic's).
fn principal_axial_power(radius: f64, q: f64, r: f64) -> f64 {
    337.5 / Conic::new(radius, q).axial_radius_mm(r)
}

#[test]
fn sim_k_of_a_toric_gives_its_cylinder_and_axis() {
    for axis in [90.0, 0.0, 30.0, 135.0] {
        let t = ToricConic {
            steep_radius_mm: 7.6,
            flat_radius_mm: 7.9,
            steep_axis_deg: axis,
            q_steep: -0.26,
            q_flat: -0.26,
        };
        let k = sim_k(&t, 3.0, CurvatureMethod::Analytic);
        let (steep, flat) = (principal_axial_power(7.6, -0.26, 1.5), principal_axial_power(7.9, -0.26, 1.5));
        let d_axis = ((k.steep_axis_deg - axis + 90.0).rem_euclid(180.0) - 90.0).abs();
        assert!(d_axis < 0.01, "axis {axis}: {k:?}");
        // The fitted second harmonic differs from the principal powers by the small fourth harmonic.
        assert!((k.cylinder_d - (steep - flat)).abs() < 0.02, "axis {axis}: cyl {} vs {}", k.cylinder_d, steep - flat);
        assert!((k.k2_d - steep).abs() < 0.02 && (k.k1_d - flat).abs() < 0.02, "{k:?} {steep} {flat}");
        assert!((k.cylinder_d - (337.5 / 7.6 - 337.5 / 7.9)).abs() < 0.05);
    }
}

#[test]
fn three_point_power_map_agrees_with_analytic_on_a_conic() {
    let c = Conic::new(7.72, -0.26);
    let grid = PolarGrid::new(5.85, 118, 36);
    let a = power_map(&c, MapQuantity::AxialPower, &grid, CurvatureMethod::Analytic, "conic").expect("map");
    let b = power_map(&c, MapQuantity::AxialPower, &grid, CurvatureMethod::ThreePointCircle, "conic").expect("map");
    let diff = Map::difference(&b, &a).expect("same grid");
    let (lo, hi) = diff.min_max();
    assert!(lo.abs().max(hi.abs()) < 0.01, "three-point vs analytic: {lo} .. {hi} D");
    assert!(diff.source.contains("three-point") && diff.source.contains("analytic"));
}

#[test]
fn difference_map_of_two_spheres_is_their_power_difference() {
    let grid = PolarGrid::new(4.0, 41, 72);
    let before = power_map(&Conic::new(7.8, 0.0), MapQuantity::AxialPower, &grid, CurvatureMethod::Analytic, "7.8")
        .expect("map");
    let after = power_map(&Conic::new(8.0, 0.0), MapQuantity::AxialPower, &grid, CurvatureMethod::Analytic, "8.0")
        .expect("map");
    let d = Map::difference(&after, &before).expect("same grid");
    let expect = 337.5 / 8.0 - 337.5 / 7.8;
    assert!(d.values.iter().all(|v| (v - expect).abs() < 1e-9));
    assert!((d.value_at(1.234, -2.0).expect("inside") - expect).abs() < 1e-9);
    let other = PolarGrid::new(4.0, 40, 72);
    let third =
        power_map(&Conic::new(8.0, 0.0), MapQuantity::AxialPower, &other, CurvatureMethod::Analytic, "x").expect("map");
    assert!(Map::difference(&third, &before).is_err());
}

#[test]
fn elevation_of_a_sphere_above_its_best_fit_sphere_is_zero() {
    let s = Conic::new(7.8, 0.0);
    let m = elevation_map(&s, &PolarGrid::new(5.0, 51, 36), 4.0, "sphere").expect("map");
    assert!((m.reference_sphere_mm.expect("bfs") - 7.8).abs() < 1e-6);
    let (lo, hi) = m.min_max();
    assert!(lo.abs() < 1e-3 && hi.abs() < 1e-3, "{lo} {hi} um");
    // A prolate conic flattens towards the periphery, so its edge stands above the best-fit sphere
    // (positive elevation) and its mid-periphery below it.
    let c = Conic::new(7.72, -0.26);
    let m = elevation_map(&c, &PolarGrid::new(5.85, 60, 36), 4.0, "conic").expect("map");
    assert!(m.value(0, 59) > 20.0, "edge elevation {}", m.value(0, 59));
    assert!(m.value(0, 0) > 0.0 && m.value(0, 30) < 0.0);
}

#[test]
fn elevation_grid_surface_reproduces_axial_power() {
    for (name, surface) in common::analytic_corneas() {
        let grid = ElevationGrid::sample(&surface, 6.0, 0.1);
        let mut worst = 0.0f64;
        for j in 0..72 {
            let phi = (j as f64 * 5.0 + 1.3).to_radians();
            for i in 0..=58 {
                let r = i as f64 * 0.1;
                let (x, y) = (r * phi.cos(), r * phi.sin());
                let e = (power_from_curvature(axial_curvature(&surface, x, y, phi))
                    - power_from_curvature(axial_curvature(&grid, x, y, phi)))
                .abs();
                worst = worst.max(e);
            }
        }
        assert!(worst < 0.05, "{name}: elevation-grid axial power error {worst} D");
    }
}

#[test]
fn default_eye_matches_the_schematic_values() {
    let eye = Eye::seed_linear();
    assert_eq!(eye.limbus_diameter_mm, 11.7);
    let (_, t0) = eye.posterior_below(0.0, 0.0);
    let (_, tl) = eye.posterior_below(5.85, 0.0);
    assert!((t0 - 0.55).abs() < 1e-12 && (tl - 0.70).abs() < 1e-12);
    // Thickness along the normal: the posterior point lies on the inward normal through the anterior point.
    let (p, t) = eye.posterior_below(3.0, 2.0);
    let a = eye.anterior.point(3.0, 2.0);
    let n = eye.anterior.normal(3.0, 2.0);
    for k in 0..3 {
        assert!((a[k] - t * n[k] - p[k]).abs() < 1e-12);
    }
    // The posterior surface's sag agrees with that point.
    assert!((eye.posterior_sag_value(p[0], p[1]) + p[2]).abs() < 1e-10);
    let k = eye.posterior_surface().principal_curvatures(0.0, 0.0);
    assert!(k.k_max > 1.0 / 7.72, "posterior is steeper than anterior: {k:?}");
    let Anterior { shape: AnteriorShape::Conic(c), .. } = eye.anterior else { panic!("default anterior is a conic") };
    assert_eq!((c.radius_mm, c.q), (7.72, -0.26));
}
