//! The corneo-scleral model (boundary "sclera"): one conforming wall from the cornea into a scleral shell,
//! checked against the Lame solution of a pressurised sphere, for the clinical trends of limbal relaxing
//! incisions, and for its bad input.

mod common;

use std::path::Path;

use keratoplan_core::cornea::{AnteriorShape, Conic, Surface};
use keratoplan_core::cornea::{Boundary, Eye, Material, Posterior, ScleraShell, parse_patient};
use keratoplan_core::fem::{FillOrdering, State, inflate};
use keratoplan_core::mesh::{ElementOrder, MeshOptions, Region, Resolution, build};
use keratoplan_core::plan::{Depth, Incision, Plan, cuts_for};
use keratoplan_core::study::{Outcome, SimulationOptions, simulate};

fn on_sclera() -> Eye {
    let mut eye = Eye::seed_linear();
    eye.boundary = Boundary::Sclera;
    eye
}

fn paired_arcs(diameter_mm: f64) -> Plan {
    Plan {
        name: format!("paired 80 deg arcs at {diameter_mm} mm"),
        incisions: vec![Incision::Arcuate {
            optical_zone_mm: diameter_mm,
            arc_deg: 80.0,
            axis_deg: 90.0,
            paired: true,
            depth: Depth::fraction(0.9),
        }],
    }
}

fn rk4(optical_zone_mm: f64) -> Plan {
    Plan {
        name: format!("RK 4, {optical_zone_mm} mm zone"),
        incisions: vec![Incision::Radial {
            count: 4,
            optical_zone_mm,
            outer_diameter_mm: Some(9.0),
            length_mm: None,
            axis_deg: 0.0,
            depth: Depth::fraction(0.9),
        }],
    }
}

fn preview(eye: &Eye, plan: &Plan) -> Outcome {
    let out = simulate(eye, plan, &SimulationOptions::new(Resolution::Preview), None)
        .unwrap_or_else(|e| panic!("{}: {e}", plan.name));
    assert!(out.relative_residual < 1e-8, "{}: residual {:e}", plan.name, out.relative_residual);
    out
}

/// The wall is one mesh: cornea, limbus and sclera elements meet on shared nodes at the limbus and at the
/// zone's end (no node is duplicated there), each region has elements, every element has a positive
/// volume, and the far edge lies at the shell's extent.
#[test]
fn cornea_limbus_and_sclera_are_one_conforming_mesh() {
    let eye = on_sclera();
    let mesh = build(&eye, &paired_arcs(7.0), &MeshOptions::new(Resolution::Preview, ElementOrder::Quadratic))
        .expect("the corneo-scleral mesh");
    assert_eq!(mesh.quality().inverted_elements, 0);
    let mut region_nodes =
        [vec![false; mesh.nodes.len()], vec![false; mesh.nodes.len()], vec![false; mesh.nodes.len()]];
    for e in 0..mesh.element_count() {
        for &v in mesh.element(e) {
            region_nodes[mesh.element_region[e].index()][v] = true;
        }
    }
    for r in Region::ALL {
        assert!(mesh.element_region.contains(&r), "no {} elements", r.name());
    }
    let shared = |a: Region, b: Region| {
        (0..mesh.nodes.len()).filter(|&v| region_nodes[a.index()][v] && region_nodes[b.index()][v]).count()
    };
    let (cl, ls) = (shared(Region::Cornea, Region::Limbus), shared(Region::Limbus, Region::Sclera));
    println!("{} elements; nodes shared by cornea and limbus {cl}, by limbus and sclera {ls}", mesh.element_count());
    assert!(cl > 100 && ls > 100, "the regions do not share their interfaces: {cl}, {ls}");
    assert_eq!(shared(Region::Cornea, Region::Sclera), 0, "cornea and sclera meet only through the limbus");
    // Nodes of the limbal ring sit on the cornea's own surfaces (the shell starts exactly where it ends).
    let rl = eye.limbus_radius_mm();
    for (v, info) in mesh.node_info.iter().enumerate() {
        let r = info.planar[0].hypot(info.planar[1]);
        if (r - rl).abs() < 1e-9 && info.fraction == 0.0 {
            let want = eye.anterior.point(info.planar[0], info.planar[1]);
            let got = mesh.nodes[v];
            assert!((0..3).all(|k| (got[k] - want[k]).abs() < 1e-9), "limbal node {v} off the cornea");
        }
    }
    // The far edge: 30 deg past the equator on the 12 mm sphere (its centre 13 mm behind the apex).
    let geometry = eye.shell().expect("a shell");
    let centre = geometry.centre();
    for v in mesh.limbal_nodes().into_iter().filter(|&v| mesh.node_info[v].fraction == 0.0) {
        let x = mesh.nodes[v];
        let polar = x[0].hypot(x[1]).atan2(x[2] - centre[2]).to_degrees();
        // (The limbal zone's blend shifts the rest of the shell by a fraction of a degree from the sphere
        // through the limbus.)
        assert!((polar - eye.sclera.extent_deg).abs() < 1.0, "far-edge node at {polar} deg");
    }
}

/// A spherical cornea with the sclera's radius and thickness and one material throughout is a sphere
/// cap cut at 120 deg whose edge slides on its rays: under the IOP it expands as Lame's thick sphere,
/// u(b) = p a^3 b 3 (1 - nu) / (2 E (b^3 - a^3)), at every anterior node, radially.
#[test]
fn a_uniform_corneo_scleral_sphere_inflates_as_lame_says() {
    let mut eye = on_sclera();
    eye.anterior.shape = AnteriorShape::Conic(Conic::new(12.0, 0.0));
    eye.posterior = Posterior::ThicknessProfile { central_mm: 0.8, peripheral_mm: 0.8 };
    eye.sclera = ScleraShell {
        thickness_limbus_mm: 0.8,
        thickness_equator_mm: 0.8,
        material: Material::Linear { young_mpa: 3.0, poisson: 0.45 },
        limbus_material: Material::Linear { young_mpa: 3.0, poisson: 0.45 },
        ..ScleraShell::default()
    };
    let (b, a, nu, e, p) = (12.0, 11.2, 0.45, 3.0, eye.iop_mpa());
    let lame = p * a * a * a * b * 1.5 * (1.0 - nu) / (e * (b * b * b - a * a * a));
    for order in [ElementOrder::Quadratic, ElementOrder::Linear] {
        let mesh = build(
            &eye,
            &Plan { name: "intact".into(), incisions: vec![] },
            &MeshOptions::new(Resolution::Preview, order),
        )
        .expect("mesh");
        let s = inflate(&mesh, &common::model(&eye), State::Intact, FillOrdering::Auto).expect("solves");
        assert!(s.relative_residual < 1e-8);
        let centre = eye.shell().expect("shell").centre();
        let mut worst = 0.0f64;
        for (v, info) in mesh.node_info.iter().enumerate() {
            if info.fraction != 0.0 {
                continue;
            }
            let x = mesh.nodes[v];
            let ray = [x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]];
            let len = (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
            let u = s.displacements[v];
            let radial = (u[0] * ray[0] + u[1] * ray[1] + u[2] * ray[2]) / len;
            let off = ((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) - radial * radial).max(0.0).sqrt();
            worst = worst.max((radial - lame).abs().max(off));
        }
        println!(
            "{order:?}: Lame {:.4} um, worst deviation {:.4} um ({:.3} %)",
            lame * 1e3,
            worst * 1e3,
            100.0 * worst / lame
        );
        let tolerance = match order {
            ElementOrder::Quadratic => 0.003,
            // Flat-faced wedges on a wall of 12 mm radius, 2 mm wide on the shell (`mesh::shell_size_factor`).
            ElementOrder::Linear => 0.05,
        };
        assert!(worst < tolerance * lame, "{order:?}: {:.3} % from Lame", 100.0 * worst / lame);
    }
}

/// Limbal relaxing incisions on the scleral shell (the planner's preview): paired arcs flatten their meridian
/// and steepen the one 90 deg away about 1:1 at 7 mm, and the same arcs do less the nearer they lie to the
/// limbus, less than 0.6 times at 11 mm what they do at 8 mm (the hinge's effect falls less and turns up again
/// at 11 mm). RK keeps its optical-zone trend. Not asserted, because this model does not show it: the fall is
/// not steepest in the last millimetre, and from 9-10 mm on the incised meridian no longer flattens (the
/// coupling ratio falls below 0); docs/validation.md has both boundaries' numbers.
#[test]
fn limbal_relaxing_incisions_fall_off_towards_the_limbus_on_the_sclera() {
    let sclera = on_sclera();
    let hinged = Eye::seed_linear();
    let mut cylinder = Vec::new();
    for d in [7.0, 8.0, 9.0, 10.0, 11.0] {
        let s = preview(&sclera, &paired_arcs(d));
        let h = preview(&hinged, &paired_arcs(d));
        let ratio = |o: &Outcome| o.coupling_ratio.map_or("-".into(), |c| format!("{c:.2}"));
        println!(
            "arcs at {d:>4} mm: sclera cylinder {:.3} D, coupling {}, flattening {:+.3} D | hinged {:.3} D, coupling {}",
            s.induced_cylinder_d,
            ratio(&s),
            s.keratometric_change_d.vertical,
            h.induced_cylinder_d,
            ratio(&h)
        );
        if d == 7.0 {
            let c = s.coupling_ratio.expect("a coupling ratio");
            assert!((0.7..1.3).contains(&c), "coupling ratio {c:.2} at 7 mm");
            assert!(s.keratometric_change_d.vertical < -0.5 && s.keratometric_change_d.horizontal > 0.5);
        }
        cylinder.push(s.induced_cylinder_d);
    }
    assert!(cylinder.windows(2).all(|w| w[1] < w[0]), "the effect must fall off towards the limbus: {cylinder:?}");
    assert!(
        cylinder[4] < 0.6 * cylinder[1],
        "arcs at 11 mm do {:.2} D against {:.2} D at 8 mm",
        cylinder[4],
        cylinder[1]
    );
    let oz: Vec<f64> = [3.0, 4.0, 5.0].iter().map(|&z| preview(&sclera, &rk4(z)).central_change_d).collect();
    assert!(oz[0] < oz[1] && oz[1] < oz[2] && oz[2] < 0.0, "a larger optical zone must flatten less: {oz:?}");
}

/// What the surgery does to the limbal column on a meridian: its in-plane radial translation (mean of the
/// anterior and posterior nodes, um) and its rotation (their relative displacement over the wall, mrad).
fn limbal_motion(out: &Outcome, limbus_mm: f64, angle_deg: f64) -> (f64, f64) {
    let f = &out.fields;
    let (c, s) = (angle_deg.to_radians().cos(), angle_deg.to_radians().sin());
    let column = |fraction: f64| {
        let nearest = (0..f.mesh.nodes.len())
            .filter(|&n| f.mesh.node_info[n].fraction == fraction)
            .min_by(|&a, &b| {
                let d = |n: usize| {
                    let p = f.mesh.node_info[n].planar;
                    (p[0] - limbus_mm * c).powi(2) + (p[1] - limbus_mm * s).powi(2)
                };
                d(a).total_cmp(&d(b))
            })
            .expect("limbal nodes");
        let (ui, uc) = (f.intact.displacements[nearest], f.incised.displacements[nearest]);
        let change: [f64; 3] = std::array::from_fn(|k| uc[k] - ui[k]);
        (f.mesh.nodes[nearest], change)
    };
    let ((xa, da), (xp, dp)) = (column(0.0), column(1.0));
    let radial = |d: [f64; 3]| d[0] * c + d[1] * s;
    let wall = ((xa[0] - xp[0]).powi(2) + (xa[1] - xp[1]).powi(2) + (xa[2] - xp[2]).powi(2)).sqrt();
    let relative = ((da[0] - dp[0]).powi(2) + (da[1] - dp[1]).powi(2) + (da[2] - dp[2]).powi(2)).sqrt();
    (0.5 * (radial(da) + radial(dp)) * 1e3, relative / wall * 1e3)
}

/// Why an LRI stops coupling on the sclera (docs/model.md): the limbus moves differently. With paired arcs
/// at 11 mm the hinge keeps the limbal ring in place and lets its columns rotate, so the gaping wound's extra
/// length bulges the cornea and the incised meridian flattens; on the sclera the limbus ovalises instead,
/// outwards on the incised meridian and inwards 90 deg away, and the columns barely turn, so the extra length
/// goes into a longer chord and the meridian 90 deg away steepens.
#[test]
fn near_the_limbus_the_sclera_ovalises_where_the_hinge_rotates() {
    let lri = paired_arcs(11.0);
    let (hinged, sclera) = (preview(&Eye::seed_linear(), &lri), preview(&on_sclera(), &lri));
    let rl = Eye::seed_linear().limbus_radius_mm();
    let (h90, s90, s0) =
        (limbal_motion(&hinged, rl, 90.0), limbal_motion(&sclera, rl, 90.0), limbal_motion(&sclera, rl, 0.0));
    println!(
        "arcs at 11 mm, limbal column on the incised meridian: hinged {:+.1} um, {:.1} mrad; sclera {:+.1} um, {:.1} mrad; sclera 90 deg away {:+.1} um",
        h90.0, h90.1, s90.0, s90.1, s0.0
    );
    println!(
        "coupling: hinged {:.2}, sclera {:.2}",
        hinged.coupling_ratio.unwrap_or(f64::NAN),
        sclera.coupling_ratio.unwrap_or(f64::NAN)
    );
    assert!(h90.0.abs() < 1.0 && h90.1 > 50.0, "the hinge's ring stays and its column turns: {h90:?}");
    assert!(s90.0 > 10.0 && s0.0 < -4.0, "the sclera's limbus ovalises: {s90:?}, {s0:?}");
    assert!(s90.1 < 0.3 * h90.1, "the sclera's column turns far less than the hinge's: {s90:?} against {h90:?}");
    assert!(hinged.coupling_ratio.is_some_and(|c| c > 0.5) && sclera.coupling_ratio.is_some_and(|c| c < 0.2));
}

fn patient_error(text: &str) -> String {
    match parse_patient("patient.json", text, Path::new(".")) {
        Ok(_) => panic!("accepted bad patient file:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_scleral_parameters_name_file_field_and_reason() {
    let msg = patient_error("{\"version\": 1, \"boundary\": \"sclera\",\n \"sclera\": {\"radius_mm\": 6.0}}");
    assert!(msg.contains("patient.json:2:") && msg.contains("sclera.radius_mm") && msg.contains("9..16"), "{msg}");
    let msg = patient_error("{\"version\": 1,\n \"sclera\": {\n  \"extent_deg\": 200}}");
    assert!(msg.contains("patient.json:3:") && msg.contains("sclera.extent_deg"), "{msg}");
    let msg = patient_error("{\"version\": 1, \"sclera\": {\"young_mpa\": -2}}");
    assert!(msg.contains("sclera.young_mpa") && msg.contains("out of range"), "{msg}");
    let msg = patient_error("{\"version\": 1,\n \"sclera\": {\"thickness_far_mm\": 0.5}}");
    assert!(msg.contains("patient.json:2:") && msg.contains("thickness_far_mm"), "{msg}");
    let msg = patient_error("{\"version\": 1, \"boundary\": \"scleral\"}");
    assert!(msg.contains("scleral") && msg.contains("sclera"), "{msg}");
    // A shell that ends too soon after its limbal zone on this small sphere and large limbus.
    let msg = patient_error(
        "{\"version\": 1, \"limbus_diameter_mm\": 14, \"sclera\": {\"radius_mm\": 9, \"limbus_zone_mm\": 3, \"extent_deg\": 75}}",
    );
    assert!(msg.contains("sclera.extent_deg") && msg.contains("past the limbal zone"), "{msg}");
    // Good values are taken.
    let eye = parse_patient(
        "patient.json",
        "{\"version\": 1, \"boundary\": \"sclera\", \"sclera\": {\"young_mpa\": 15, \"extent_deg\": 100}}",
        Path::new("."),
    )
    .expect("a valid shell");
    assert_eq!(
        (eye.boundary, eye.sclera.material, eye.sclera.extent_deg),
        (Boundary::Sclera, Material::Linear { young_mpa: 15.0, poisson: 0.45 }, 100.0)
    );
    assert_eq!(eye.sclera.radius_mm, ScleraShell::default().radius_mm);
    // An eye made in code with an impossible shell is refused by the mesher, by the field.
    let mut eye = on_sclera();
    eye.sclera.radius_mm = 4.0;
    let err = build(&eye, &paired_arcs(7.0), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear))
        .expect_err("no shell of 4 mm around an 11.7 mm limbus")
        .to_string();
    assert!(err.contains("sclera.radius_mm"), "{err}");
}

/// On the sclera a cut may run into the limbal zone (a limbal relaxing incision at 11.8 mm); beyond the
/// zone it leaves the modelled tissue and is refused with where and why. The hinged cornea refuses it
/// at its own limbus.
#[test]
fn cuts_may_reach_the_limbal_zone_and_no_further() {
    let sclera = on_sclera();
    let lri = paired_arcs(11.8);
    let cuts = cuts_for(&lri, &sclera).expect("an arc in the limbal zone");
    assert_eq!(cuts.len(), 2);
    let out = preview(&sclera, &lri);
    println!("arcs at 11.8 mm on the sclera: {:.3} D", out.induced_cylinder_d);
    assert!(out.induced_cylinder_d > 0.02 && out.induced_cylinder_d < 1.0);
    let err = cuts_for(&lri, &Eye::seed_linear()).expect_err("outside the hinged cornea").to_string();
    assert!(err.contains("inside the limbus") && err.contains("5.90"), "{err}");
    let err = cuts_for(&paired_arcs(13.5), &sclera).expect_err("past the limbal zone").to_string();
    assert!(err.contains("within the limbal zone") && err.contains("r <= 6.60"), "{err}");
    // A radial cut crossing the limbus into the zone meshes: the limbal circle is split where it crosses.
    let radial = Plan {
        name: "radial into the limbus".into(),
        incisions: vec![Incision::Radial {
            count: 2,
            optical_zone_mm: 8.0,
            outer_diameter_mm: Some(12.6),
            length_mm: None,
            axis_deg: 45.0,
            depth: Depth::fraction(0.5),
        }],
    };
    let mesh = build(&sclera, &radial, &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    assert_eq!(mesh.quality().inverted_elements, 0);
}

/// The shell's parameters are study parameters: set by their patient-file names on an eye on the sclera
/// (and read back), refused up front for an eye on another boundary, where they would change nothing.
#[test]
fn the_shell_s_parameters_can_be_swept_on_an_eye_that_has_one() {
    use keratoplan_core::study::params::Target;
    use keratoplan_core::study::sweep::{ParamSpec, Sweep};
    let target = Target::parse("sclera.young_mpa").expect("a study parameter");
    let plan = paired_arcs(10.0);
    let cylinder = |e: f64| {
        let (mut eye, mut plan) = (on_sclera(), plan.clone());
        target.apply(&mut eye, &mut plan, e).expect("applies");
        assert_eq!(target.current(&eye, &plan), Some(e));
        preview(&eye, &plan).induced_cylinder_d
    };
    let (soft, stiff) = (cylinder(6.0), cylinder(24.0));
    println!("arcs at 10 mm: sclera of 6 MPa {soft:.3} D, of 24 MPa {stiff:.3} D");
    assert!((soft - stiff).abs() > 0.02, "the sclera's modulus changes the effect: {soft} against {stiff}");
    let (mut hinged, mut p) = (Eye::seed_linear(), plan.clone());
    let err = target.apply(&mut hinged, &mut p, 6.0).expect_err("no shell to set").to_string();
    assert!(err.contains("boundary is hinged") && err.contains("sclera.young_mpa"), "{err}");
    let params = vec![ParamSpec { name: "sclera.extent_deg".into(), values: vec![100.0] }];
    let err = Sweep::new("default", Eye::seed_linear(), plan.clone(), Resolution::Preview, params)
        .expect_err("refused before solving")
        .to_string();
    assert!(err.contains("sclera.extent_deg") && err.contains("boundary is hinged"), "{err}");
    let err = Target::parse("sclera.extent_deg").expect("a parameter").apply(&mut on_sclera(), &mut p, 40.0);
    assert!(err.expect_err("out of range").to_string().contains("sclera.extent_deg"));
}

/// Each shell region takes any model the cornea takes: read from the patient file's `material` and
/// `limbus_material`, solved at finite strain (the linear cornea too, as the neo-Hookean law of its
/// constants), and the limbus's law changes the effect. The linear shorthand and the object together, a
/// field of another model, a value out of range and a modulus study parameter on a region without E are
/// refused by name.
#[test]
fn each_shell_region_takes_any_model() {
    use keratoplan_core::fem::Method;
    use keratoplan_core::study::params::Target;
    let text = r#"{"version": 1, "boundary": "sclera", "material": {"model": "linear"}, "sclera": {
        "material": {"model": "neo-hookean", "young_mpa": 12, "poisson": 0.45},
        "limbus_material": {"model": "hgo", "c10_mpa": 0.5, "k1_mpa": 2.0, "k2": 50, "bulk_mpa": 5.5}}}"#;
    let eye = parse_patient("patient.json", text, Path::new(".")).expect("a valid shell");
    assert_eq!(eye.sclera.material, Material::NeoHookean { young_mpa: 12.0, poisson: 0.45 });
    assert!(matches!(eye.sclera.limbus_material, Material::Hgo { k1_mpa, k2, .. } if k1_mpa == 2.0 && k2 == 50.0));
    assert!(eye.material.is_linear() && !eye.is_linear(), "a linear cornea on a nonlinear shell");
    let plan = paired_arcs(10.0);
    let fibred = preview(&eye, &plan);
    let from = &fibred.computed_from;
    assert!(matches!(from.solver.incised, Method::Newton { .. }), "{:?}", from.solver);
    assert!(from.label().contains("at finite strain"), "{}", from.label());
    assert!(from.eye.contains("limbus hgo") && from.eye.contains("sclera neo-hookean"), "{}", from.eye);
    let mut plain = eye.clone();
    plain.sclera.limbus_material = Material::NeoHookean { young_mpa: 10.8, poisson: 0.45 };
    let neo_hookean = preview(&plain, &plan);
    println!(
        "arcs at 10 mm: fibred limbus {:.3} D (coupling {:?}), neo-Hookean limbus {:.3} D (coupling {:?})",
        fibred.induced_cylinder_d, fibred.coupling_ratio, neo_hookean.induced_cylinder_d, neo_hookean.coupling_ratio
    );
    assert!(
        (fibred.induced_cylinder_d - neo_hookean.induced_cylinder_d).abs() > 0.01,
        "the limbus's law changes the effect: {} against {}",
        fibred.induced_cylinder_d,
        neo_hookean.induced_cylinder_d
    );
    let msg = patient_error(r#"{"version": 1, "sclera": {"young_mpa": 12, "material": {"model": "hgo"}}}"#);
    assert!(msg.contains("sclera.material") && msg.contains("not both"), "{msg}");
    let msg = patient_error(r#"{"version": 1, "sclera": {"limbus_material": {"model": "hgo", "young_mpa": 3}}}"#);
    assert!(msg.contains("sclera.limbus_material.young_mpa") && msg.contains("no field"), "{msg}");
    let msg = patient_error(r#"{"version": 1, "sclera": {"limbus_material": {"model": "hgo", "kappa": 0.5}}}"#);
    assert!(msg.contains("sclera.limbus_material.kappa"), "{msg}");
    let err = Target::parse("sclera.limbus_young_mpa").expect("a parameter").check_applies(&eye, &plan);
    let err = err.expect_err("the fibred limbus has no E").to_string();
    assert!(err.contains("sclera.limbus_young_mpa") && err.contains("hgo"), "{err}");
    let (mut stiffer, mut p) = (eye.clone(), plan.clone());
    Target::parse("sclera.young_mpa").expect("a parameter").apply(&mut stiffer, &mut p, 20.0).expect("NH has E");
    assert_eq!(stiffer.sclera.material, Material::NeoHookean { young_mpa: 20.0, poisson: 0.45 });
}
