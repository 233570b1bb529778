//! Incision plans: every type, validation messages, the plan file, and random valid plans mesh cleanly.

use keratoplan_core::cornea::Eye;
use keratoplan_core::mesh::{ElementOrder, MeshOptions, Resolution, build};
use keratoplan_core::plan::{
    CutPath, Depth, Incision, Plan, Preset, cuts_for, parse_plan, plan_to_json, validate_plan_file,
};
use proptest::prelude::*;

fn plan(incisions: Vec<Incision>) -> Plan {
    Plan { name: "test".into(), incisions }
}

fn error_of(inc: Incision) -> String {
    match cuts_for(&plan(vec![inc]), &Eye::seed_linear()) {
        Ok(_) => panic!("accepted an impossible incision"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "`{msg}` does not mention `{p}`");
    }
}

const D: Depth = Depth::Fraction(0.9);

#[test]
fn incision_types_make_the_right_curves() {
    let eye = Eye::seed_linear();
    let rk = Incision::Radial {
        count: 8,
        optical_zone_mm: 3.0,
        outer_diameter_mm: None,
        length_mm: Some(3.0),
        axis_deg: 10.0,
        depth: D,
    };
    let cuts = cuts_for(&plan(vec![rk]), &eye).expect("valid");
    assert_eq!(cuts.len(), 8);
    for (k, c) in cuts.iter().enumerate() {
        let CutPath::Polyline(p) = &c.path else { panic!("radial cuts are straight") };
        let a = (10.0 + 45.0 * k as f64).to_radians();
        assert!((p[0][0] - 1.5 * a.cos()).abs() < 1e-12 && (p[1][1] - 4.5 * a.sin()).abs() < 1e-12);
    }
    let arcs = Incision::Arcuate { optical_zone_mm: 7.0, arc_deg: 60.0, axis_deg: 90.0, paired: true, depth: D };
    let cuts = cuts_for(&plan(vec![arcs]), &eye).expect("valid");
    assert_eq!(cuts.len(), 2);
    assert!((cuts[0].path.length() - 3.5 * 60f64.to_radians()).abs() < 1e-12);
    let ends = cuts[1].path.ends();
    assert!((ends[0][1] + 3.5 * 30f64.to_radians().cos()).abs() < 1e-9, "{ends:?}");
    let t = Incision::Transverse { length_mm: 3.0, distance_mm: 3.5, axis_deg: 90.0, paired: true, depth: D };
    let cuts = cuts_for(&plan(vec![t]), &eye).expect("valid");
    let CutPath::Polyline(p) = &cuts[1].path else { panic!("straight") };
    assert!(
        (p[0][1] + 3.5).abs() < 1e-12
            && (p[1][1] + 3.5).abs() < 1e-12
            && ((p[0][0] - p[1][0]).abs() - 3.0).abs() < 1e-12
    );
    // Depth in micrometres: the thinnest point of the path decides.
    let um = Incision::Polyline { points_mm: vec![[1.0, 0.0], [5.0, 0.0]], depth: Depth::Micrometres(500.0) };
    let cuts = cuts_for(&plan(vec![um]), &eye).expect("valid");
    assert!((cuts[0].depth_fraction - 0.5 / eye.posterior_below(1.0, 0.0).1).abs() < 1e-3);
}

#[test]
fn impossible_incisions_are_refused_with_reasons() {
    let poly = |pts: Vec<[f64; 2]>, depth| Incision::Polyline { points_mm: pts, depth };
    assert_names(&error_of(poly(vec![[1.0, 0.0], [6.0, 0.0]], D)), &["incision 1 (polyline)", "inside the limbus"]);
    assert_names(&error_of(poly(vec![[-2.0, 0.1], [2.0, 0.1]], D)), &["optical axis"]);
    assert_names(&error_of(poly(vec![[2.0, 0.0], [2.0, 0.0]], D)), &["long"]);
    assert_names(&error_of(poly(vec![[2.0, 0.0], [3.0, 0.0]], Depth::fraction(0.995))), &["deeper than the 99 %"]);
    assert_names(&error_of(poly(vec![[2.0, 0.0], [3.0, 0.0]], Depth::Micrometres(900.0))), &["deeper"]);
    assert_names(&error_of(poly(vec![[2.0, 0.0], [4.0, 0.0], [4.0, 1.0], [3.0, -1.0]], D)), &["crosses itself"]);
    assert_names(&error_of(poly(vec![[2.0, f64::NAN], [4.0, 0.0]], D)), &["not a finite number"]);
    assert_names(
        &error_of(Incision::Radial {
            count: 4,
            optical_zone_mm: 3.0,
            outer_diameter_mm: Some(2.0),
            length_mm: None,
            axis_deg: 0.0,
            depth: D,
        }),
        &["incision 1 (radial)", "zero or negative length"],
    );
    assert_names(
        &error_of(Incision::Arcuate { optical_zone_mm: 7.0, arc_deg: 200.0, axis_deg: 0.0, paired: true, depth: D }),
        &["arc_deg 200", "for a pair"],
    );
    assert_names(
        &error_of(Incision::Arcuate { optical_zone_mm: 12.0, arc_deg: 30.0, axis_deg: 0.0, paired: false, depth: D }),
        &["inside the limbus"],
    );
    let radial = |optical_zone_mm: f64, axis_deg: f64| Incision::Radial {
        count: 4,
        optical_zone_mm,
        outer_diameter_mm: Some(9.0),
        length_mm: None,
        axis_deg,
        depth: D,
    };
    assert_names(&error_of(radial(-3.0, 0.0)), &["optical_zone_mm -3 must be positive"]);
    assert_names(&error_of(radial(3.0, 1e300)), &["axis_deg 1e300 must lie in [-360, 360]"]);
    assert_names(
        &error_of(Incision::Transverse { length_mm: 3.0, distance_mm: 3.5, axis_deg: -400.0, paired: true, depth: D }),
        &["incision 1 (transverse)", "axis_deg -400"],
    );
    cuts_for(&plan(vec![radial(3.0, -360.0)]), &Eye::seed_linear()).expect("a full turn back is an axis");
    // Cuts reaching far outside the eye are refused before anything is laid along them: sampled every
    // 50 um, the first of these asked for 1e301 points and the process was killed for memory.
    assert_names(&error_of(poly(vec![[0.0, 0.0], [1.0, 1e300]], D)), &["r = 1.00e300 mm", "inside the limbus"]);
    assert_names(
        &error_of(Incision::Radial {
            count: 4,
            optical_zone_mm: 3.0,
            outer_diameter_mm: Some(1e12),
            length_mm: None,
            axis_deg: 0.0,
            depth: D,
        }),
        &["r = 5.00e11 mm", "inside the limbus"],
    );
    assert_names(
        &error_of(Incision::Arcuate { optical_zone_mm: 1e15, arc_deg: 30.0, axis_deg: 0.0, paired: false, depth: D }),
        &["inside the limbus"],
    );
    assert_names(
        &error_of(Incision::Transverse { length_mm: 1e200, distance_mm: 3.0, axis_deg: 0.0, paired: true, depth: D }),
        &["incision 1 (transverse)", "inside the limbus"],
    );
    // The window draws a plan's cuts from their samples, and an unchecked plan (a corrupt autosave) could hold
    // such a curve: sampling stays bounded whatever the curve.
    let far = CutPath::Polyline(vec![[0.0, 0.0], [1.0, 1e300], [2.0, -1e300]]);
    let n = far.sample(0.05).len();
    assert!(n <= 200_001, "{n} samples");
    assert_eq!(far.sample(0.05)[n - 1], [2.0, -1e300], "the curve still ends where it ends");
    let huge_arc = CutPath::Arc { radius: 1e300, centre_deg: 0.0, arc_deg: 30.0 };
    assert!(huge_arc.sample(0.05).len() <= 100_001);
    assert_eq!(CutPath::Polyline(vec![[0.0, 0.0], [f64::NAN, 1.0]]).sample(0.05).len(), 2);
}

#[test]
fn crossing_incisions_are_allowed() {
    let eye = Eye::seed_linear();
    let p = plan(vec![
        Incision::Polyline { points_mm: vec![[-3.0, 2.0], [3.0, 2.0]], depth: D },
        Incision::Radial {
            count: 2,
            optical_zone_mm: 2.0,
            outer_diameter_mm: Some(8.0),
            length_mm: None,
            axis_deg: 90.0,
            depth: Depth::fraction(0.6),
        },
    ]);
    assert_eq!(cuts_for(&p, &eye).expect("crossings are allowed").len(), 3);
}

/// Cuts side by side closer than 50 um without meeting are refused, naming both incisions and where; cuts
/// that cross, overlap, end on one another, or keep the gap are accepted.
#[test]
fn cuts_running_side_by_side_are_refused() {
    let eye = Eye::seed_linear();
    let line = |y0: f64, y1: f64| Incision::Polyline { points_mm: vec![[1.0, y0], [3.0, y1]], depth: D };
    let err = cuts_for(&plan(vec![line(2.0, 2.0), line(2.005, 2.005)]), &eye).expect_err("a 5 um sliver");
    assert_eq!(err.index, 1);
    assert_names(&err.to_string(), &["incision 2 (polyline)", "runs 5 um from incision 1 (polyline)", "50 um"]);
    // A polyline traced over a cut, wobbling 10 um either side of it (crossings at 2.3 deg).
    let trace = Incision::Polyline {
        points_mm: vec![[1.0, 1.99], [1.5, 2.01], [2.0, 1.99], [2.5, 2.01], [3.0, 1.99]],
        depth: D,
    };
    let err = cuts_for(&plan(vec![line(2.0, 2.0), trace]), &eye).expect_err("a wobbling trace");
    assert_names(&err.to_string(), &["incision 2 (polyline)", "from incision 1 (polyline)"]);
    // The densest radial plan keeps 147 um between neighbours at its 3 mm zone.
    let radial = |count: u32, oz: f64| Incision::Radial {
        count,
        optical_zone_mm: oz,
        outer_diameter_mm: Some(8.0),
        length_mm: None,
        axis_deg: 0.0,
        depth: D,
    };
    cuts_for(&plan(vec![radial(64, 3.0)]), &eye).expect("RK 64 at 3 mm keeps 147 um");
    for (what, incisions) in [
        ("100 um apart", vec![line(2.0, 2.0), line(2.1, 2.1)]),
        ("crossing at 20 deg", vec![line(2.0, 2.0), line(1.65, 2.38)]),
        ("the same cut twice", vec![line(2.0, 2.0), line(2.0, 2.0)]),
        (
            "overlapping on one line",
            vec![line(2.0, 2.0), Incision::Polyline { points_mm: vec![[2.0, 2.0], [4.0, 2.0]], depth: D }],
        ),
        (
            "ending 5 um short of another",
            vec![line(2.0, 2.0), Incision::Polyline { points_mm: vec![[2.0, 2.005], [2.0, 3.5]], depth: D }],
        ),
    ] {
        cuts_for(&plan(incisions), &eye).unwrap_or_else(|e| panic!("{what}: refused: {e}"));
    }
    // Arcs of one circle may meet end to end or repeat exactly, not overlap in part (across 0 deg too).
    let arc = |arc_deg: f64, axis_deg: f64| Incision::Arcuate {
        optical_zone_mm: 7.0,
        arc_deg,
        axis_deg,
        paired: false,
        depth: D,
    };
    let err = cuts_for(&plan(vec![arc(45.0, 0.0), arc(60.0, 20.0)]), &eye).expect_err("overlapping arcs");
    assert_names(
        &err.to_string(),
        &["incision 2 (arcuate)", "overlaps incision 1 (arcuate) by 32.5 deg", "7.00 mm circle"],
    );
    let err = cuts_for(&plan(vec![arc(40.0, 350.0), arc(40.0, 20.0)]), &eye).expect_err("overlap across 0 deg");
    assert_names(&err.to_string(), &["by 10.0 deg"]);
    let nearly = Incision::Arcuate { optical_zone_mm: 7.00002, arc_deg: 60.0, axis_deg: 20.0, paired: false, depth: D };
    let err = cuts_for(&plan(vec![arc(45.0, 0.0), nearly]), &eye).expect_err("arcs on circles 10 nm apart");
    assert_names(&err.to_string(), &["by 32.5 deg on circles 0.01 um apart"]);
    for (what, incisions) in [
        ("arcs end to end", vec![arc(40.0, 0.0), arc(40.0, 40.0)]),
        ("one arc twice", vec![arc(40.0, 0.0), arc(40.0, 0.0)]),
        (
            "arcs on two circles 0.1 mm apart",
            vec![
                arc(40.0, 0.0),
                Incision::Arcuate { optical_zone_mm: 7.2, arc_deg: 40.0, axis_deg: 10.0, paired: false, depth: D },
            ],
        ),
    ] {
        cuts_for(&plan(incisions), &eye).unwrap_or_else(|e| panic!("{what}: refused: {e}"));
    }
    // One polyline: a 1 um segment, and a hairpin (arms 20 um apart at their ends, 3 um at 0.3 mm from the
    // turn).
    let poly = |points_mm: Vec<[f64; 2]>| Incision::Polyline { points_mm, depth: D };
    assert_names(&error_of(poly(vec![[1.0, 1.0], [1.001, 1.0], [3.0, 3.0]])), &["segment 1 is 1 um long", "50 um"]);
    assert_names(
        &error_of(poly(vec![[1.0, 1.0], [3.0, 1.0], [1.0, 1.02]])),
        &["incision 1 (polyline)", "folds back to 3 um from itself near (2.68, 1.00)"],
    );
    for (what, points) in [
        ("a repeated point", vec![[1.0, 1.0], [1.0, 1.0], [3.0, 3.0]]),
        ("a repeated corner", vec![[1.0, 1.0], [2.0, 2.0], [2.0, 2.0], [3.0, 1.0]]),
        ("a 20 deg corner", vec![[1.0, 1.0], [3.0, 1.0], [1.0, 1.73]]),
        ("a zigzag 10 um high", vec![[1.0, 1.0], [1.5, 1.01], [2.0, 1.0], [2.5, 1.01], [3.0, 1.0]]),
        ("a U-turn 0.2 mm wide", vec![[1.0, 1.0], [3.0, 1.0], [3.0, 1.2], [1.0, 1.2]]),
    ] {
        cuts_for(&plan(vec![poly(points)]), &eye).unwrap_or_else(|e| panic!("{what}: refused: {e}"));
    }
}

#[test]
fn the_incised_meridian_is_that_of_the_astigmatic_cuts_and_none_where_they_balance() {
    let arc = |axis_deg: f64, arc_deg: f64| Incision::Arcuate {
        optical_zone_mm: 7.0,
        arc_deg,
        axis_deg,
        paired: true,
        depth: D,
    };
    let t = |axis_deg: f64| Incision::Transverse { length_mm: 2.4, distance_mm: 3.0, axis_deg, paired: true, depth: D };
    let near = |got: Option<f64>, want: f64| {
        let got = got.expect("an incised meridian");
        let off = (got - want).rem_euclid(180.0);
        assert!(off.min(180.0 - off) < 1e-9, "meridian {got}, expected {want}");
    };
    near(plan(vec![arc(90.0, 60.0)]).astigmatic_meridian_deg(), 90.0);
    // 175 and 15 deg are 20 deg apart across 0: the mean is 5 deg, not 95.
    near(plan(vec![arc(175.0, 60.0), arc(15.0, 60.0)]).astigmatic_meridian_deg(), 5.0);
    // The longer cuts pull the mean their way.
    let m = plan(vec![arc(80.0, 90.0), arc(100.0, 30.0)]).astigmatic_meridian_deg().expect("one meridian");
    assert!(m > 80.0 && m < 90.0, "{m}");
    // Radial cuts beside an arc pair leave the arcs' meridian.
    let rk = Preset::Rk4.plan().incisions[0].clone();
    near(plan(vec![rk.clone(), t(30.0)]).astigmatic_meridian_deg(), 30.0);
    assert_eq!(plan(vec![rk]).astigmatic_meridian_deg(), None);
    assert_eq!(Preset::Hexagonal.plan().astigmatic_meridian_deg(), None, "three meridians 60 deg apart");
    assert_eq!(plan(vec![arc(0.0, 60.0), arc(90.0, 60.0)]).astigmatic_meridian_deg(), None, "two perpendicular");
    for preset in [Preset::Arcs45, Preset::Arcs60, Preset::Arcs90, Preset::TCuts] {
        let p = preset.plan();
        let first = p.incisions.iter().find_map(|i| match i {
            Incision::Arcuate { axis_deg, .. } | Incision::Transverse { axis_deg, .. } => Some(*axis_deg),
            _ => None,
        });
        near(p.astigmatic_meridian_deg(), first.expect("an astigmatic preset"));
    }
}

#[test]
fn plan_file_round_trips_and_reports_lines() {
    for preset in Preset::ALL {
        let p = preset.plan();
        let back = parse_plan("p.json", &plan_to_json(&p)).expect("own output parses");
        assert_eq!(back, p);
    }
    let text = "{\"version\": 1,\n \"incisions\": [\n  {\"type\": \"radial\", \"count\": 4, \"optical_zone_mm\": 3.0, \"outer_diameter_mm\": 9, \"depth_fraction\": 0.9},\n  {\"type\": \"arcuate\", \"optical_zone_mm\": 7.0, \"arc_deg\": 45, \"axis_deg\": 90,\n   \"depth_fraction\": 1.2}\n ]}";
    let plan = parse_plan("plan.json", text).expect("parses");
    let err = validate_plan_file(&plan, &Eye::seed_linear(), "plan.json", text).expect_err("too deep").to_string();
    assert_names(&err, &["plan.json:4:", "field `incisions[1]`", "incision 2 (arcuate)", "deeper"]);
    let err = parse_plan("plan.json", "{\"version\": 1, \"incisions\": [\n {\"type\": \"zigzag\"}]}")
        .expect_err("bad type")
        .to_string();
    assert_names(&err, &["plan.json:2:", "zigzag"]);
    let err = parse_plan("plan.json", "{\"version\": 1, \"incisions\": [\n {\"type\": \"radial\", \"count\": 4,")
        .expect_err("truncated")
        .to_string();
    assert_names(&err, &["plan.json:2:"]);
    // A depth is one of two fields, never none or both: refused where the incision is.
    let no_depth = "{\"version\": 1, \"incisions\": [\n {\"type\": \"polyline\", \"points_mm\": [[2, 0], [3, 0]]}]}";
    let err = parse_plan("plan.json", no_depth).expect_err("no depth").to_string();
    assert_names(&err, &["plan.json:2:", "gives its depth: depth_fraction (0.05-0.99) or depth_um"]);
    let both = "{\"version\": 1, \"incisions\": [\n {\"type\": \"polyline\", \"points_mm\": [[2, 0], [3, 0]],\n  \"depth_fraction\": 0.9, \"depth_um\": 400}]}";
    let err = parse_plan("plan.json", both).expect_err("two depths").to_string();
    assert_names(&err, &["plan.json:3:", "either depth_fraction or depth_um, not both"]);
    let err = parse_plan("plan.json", "{\"version\": 3}").expect_err("version").to_string();
    assert_names(&err, &["field `version`"]);
}

fn incision() -> impl Strategy<Value = Incision> {
    let depth = (0.3..0.95f64).prop_map(Depth::fraction);
    prop_oneof![
        (1u32..=8, 2.5..5.0f64, 0.5..2.0f64, 0.0..360.0f64, depth.clone()).prop_map(|(count, oz, len, axis, depth)| {
            Incision::Radial {
                count,
                optical_zone_mm: oz,
                outer_diameter_mm: None,
                length_mm: Some(len),
                axis_deg: axis,
                depth,
            }
        }),
        (5.0..9.0f64, 20.0..120.0f64, 0.0..180.0f64, any::<bool>(), depth.clone()).prop_map(
            |(oz, arc, axis, paired, depth)| {
                Incision::Arcuate { optical_zone_mm: oz, arc_deg: arc, axis_deg: axis, paired, depth }
            }
        ),
        (1.0..3.0f64, 2.0..4.0f64, 0.0..180.0f64, any::<bool>(), depth.clone()).prop_map(
            |(l, d, axis, paired, depth)| {
                Incision::Transverse { length_mm: l, distance_mm: d, axis_deg: axis, paired, depth }
            }
        ),
        (1.0..4.5f64, 0.0..360.0f64, 0.5..1.5f64, -0.6..0.6f64, depth).prop_map(|(r, a, len, bend, depth)| {
            let a = a.to_radians();
            let p0 = [r * a.cos(), r * a.sin()];
            let p1 = [(r + 0.5 * len) * (a + bend * 0.1).cos(), (r + 0.5 * len) * (a + bend * 0.1).sin()];
            let p2 = [(r + len) * (a + bend * 0.2).cos(), (r + len) * (a + bend * 0.2).sin()];
            Incision::Polyline { points_mm: vec![p0, p1, p2], depth }
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Any plan that validates meshes: no inverted element, watertight volume, every cut opened.
    #[test]
    fn random_valid_plans_give_valid_meshes(incisions in proptest::collection::vec(incision(), 1..4)) {
        let eye = Eye::seed_linear();
        let p = plan(incisions);
        prop_assume!(cuts_for(&p, &eye).is_ok());
        let mesh = build(&eye, &p, &MeshOptions::new(Resolution::Preview, ElementOrder::Linear))
            .map_err(|e| TestCaseError::fail(format!("{e}")))?;
        let q = mesh.quality();
        prop_assert_eq!(q.inverted_elements, 0);
        // Refinement keeps 25 deg except where the input itself has a smaller angle (two cuts crossing or
        // meeting obliquely; a tip that nearly touches another cut is snapped onto it): there the angle
        // between the cuts bounds what any triangulation can reach.
        let mut input_angle = 25.0f64;
        for (i, a) in mesh.cuts.iter().enumerate() {
            for b in &mesh.cuts[i + 1..] {
                let (pa, pb) = (a.path.sample(0.05), b.path.sample(0.05));
                for u in pa.windows(2) {
                    for v in pb.windows(2) {
                        let dist = |p: [f64; 2], s: &[[f64; 2]]| keratoplan_core::plan::point_segment_distance(p, s[0], s[1]);
                        let touching = keratoplan_core::plan::segments_intersect(u[0], u[1], v[0], v[1]).is_some()
                            || [dist(u[0], v), dist(u[1], v), dist(v[0], u), dist(v[1], u)].iter().any(|&d| d < 0.1);
                        if touching {
                            let (du, dv) = ([u[1][0] - u[0][0], u[1][1] - u[0][1]], [v[1][0] - v[0][0], v[1][1] - v[0][1]]);
                            let c = (du[0] * dv[0] + du[1] * dv[1]).abs() / (du[0].hypot(du[1]) * dv[0].hypot(dv[1]));
                            input_angle = input_angle.min(c.clamp(0.0, 1.0).acos().to_degrees());
                        }
                    }
                }
            }
        }
        // Cuts crossing at under 30 deg are meshed (no inverted element, watertight) but the triangles in the
        // narrow wedge between them get thin; the angle guarantee is asserted for the rest.
        // Features closer than 0.3 mm (a cut ending next to another) need triangles smaller than the size
        // field and may be flatter; they are checked for validity only.
        let mut closest_feature = f64::INFINITY;
        for a in &mesh.cuts {
            for b in &mesh.cuts {
                if std::ptr::eq(a, b) {
                    continue;
                }
                let pb = b.path.sample(0.02);
                for tip in a.path.ends() {
                    let d = pb.windows(2).map(|w| keratoplan_core::plan::point_segment_distance(tip, w[0], w[1])).fold(f64::INFINITY, f64::min);
                    if d > 1e-6 {
                        closest_feature = closest_feature.min(d);
                    }
                }
            }
        }
        if input_angle >= 24.0 && closest_feature >= 0.3 {
            prop_assert!(q.min_angle_deg > 20.0, "min angle {}", q.min_angle_deg);
        } else if input_angle >= 10.0 {
            prop_assert!(q.min_angle_deg > 0.1, "min angle {} (input {input_angle})", q.min_angle_deg);
        }
        let empty = build(&eye, &Plan::empty("e"), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
        prop_assert!((q.volume_mm3 - empty.volume()).abs() / empty.volume() < 0.005);
        let open = mesh.open_boundary_edges();
        prop_assert!(open.is_empty(), "{} open boundary edges, e.g. {:?}", open.len(), open.first());
        prop_assert!(mesh.duplicated_nodes > 0);
        prop_assert_eq!(mesh.cut_faces.len() % 2, 0);
        for c in &mesh.cuts {
            prop_assert!(mesh.layer_fractions.contains(&c.depth_fraction));
        }
    }
}

/// A polyline ending on its start (within 1 um) or marked `"closed": true` is a ring; one that ends a few
/// micrometres short is refused, with how near and why, and `closed` on another type is refused by name.
#[test]
fn closed_polylines_are_rings_and_nearly_closed_ones_are_refused() {
    let square = |last: [f64; 2]| Incision::Polyline {
        points_mm: vec![[2.0, -1.0], [3.0, -1.0], [3.0, 1.0], [2.0, 1.0], last],
        depth: D,
    };
    let eye = Eye::seed_linear();
    for last in [[2.0, -1.0], [2.0005, -1.0]] {
        let cuts = cuts_for(&plan(vec![square(last)]), &eye).expect("a ring is a valid cut");
        assert!(cuts[0].path.is_closed(), "ends {last:?}");
        assert!(
            keratoplan_core::plan::describe_incision(&square(last)).contains("closed polyline (ring) of 4 corners")
        );
    }
    let msg = error_of(square([2.0, -0.98]));
    assert_names(&msg, &["incision 1", "ends 20 um from its start", "closed", "cannot be meshed apart"]);
    // An open polyline that comes back near its start is an ordinary open cut where the ends are apart.
    assert!(cuts_for(&plan(vec![square([2.0, -0.8])]), &eye).is_ok());
    let text = r#"{"version": 1, "incisions": [
        {"type": "polyline", "points_mm": [[2, -1], [3, -1], [3, 1], [2, 1]], "closed": true, "depth_fraction": 0.9}]}"#;
    let p = parse_plan("ring.json", text).expect("parses");
    let Incision::Polyline { points_mm, .. } = &p.incisions[0] else { panic!("{:?}", p.incisions[0]) };
    assert_eq!(points_mm.first(), points_mm.last(), "closed: true repeats the start at the end");
    assert_eq!(parse_plan("again.json", &plan_to_json(&p)).expect("round trip").incisions, p.incisions);
    let bad = r#"{"version": 1, "incisions": [
        {"type": "arcuate", "optical_zone_mm": 7, "arc_deg": 45, "axis_deg": 90, "depth_fraction": 0.9,
         "closed": true}]}"#;
    let e = parse_plan("arc.json", bad).expect_err("an arc cannot be closed").to_string();
    assert_names(&e, &["arc.json:3", "incisions[0].closed", "only a polyline can be closed"]);
    let e = parse_plan("x.json", &text.replace("true", "\"yes\"")).expect_err("not a bool").to_string();
    assert_names(&e, &["incisions[0].closed", "must be true or false"]);
    // And it meshes: the ring's walls are cut faces, its island one piece with the rest below the cut.
    let options = MeshOptions::new(Resolution::Preview, ElementOrder::Linear);
    let mesh = build(&eye, &plan(vec![square([2.0, -1.0])]), &options).expect("meshes");
    assert!(!mesh.cut_faces.is_empty());
}
