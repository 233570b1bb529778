//! The model as an Abaqus/CalculiX input deck that `ccx` runs as it is: nodes, C3D6/C3D15 elements (same
//! node order as ours), the material (one ELSET, material and section per region with a scleral shell),
//! the boundary (*BOUNDARY when clamped; the hinge as *EQUATION tying each limbal node to a rotation node per
//! column; the shell's far edge as *EQUATION keeping each node on its line of sliding, `DofMap`), the IOP as
//! *DLOAD on the posterior faces, node set APEX, and *NODE PRINT of U.
//!
//! A finite-strain material (`Material`) is written as CalculiX's `*HYPERELASTIC` law, or for HGO without
//! dispersion as its `ELASTIC_FIBER` user material (one per element, with that element's fibre directions),
//! and solved in an NLGEOM step, where `*DLOAD` is a follower pressure with its load stiffness, as in `newton`.
//!
//! ccx's C3D6 is the plain 6-node wedge: no B-bar and no incompatible modes (`element`), so for a preview
//! (linear) model ccx answers stiffer than keratoplan; the two agree for quadratic wedges (C3D15).

use std::fmt::Write as _;

use super::dofs::{DofMap, State};
use super::hyperelastic::{Fibres, NeoHookean};
use super::problem::{Problem, RegionLaw, Support};
use super::{FemError, fibres, lamellar};
use crate::mesh::{ElementOrder, Mesh, Region};
use crate::tissue::Material;

/// The deck as text. Node i of the mesh is node i + 1 of the deck; hinge rotation nodes follow.
pub fn to_inp(mesh: &Mesh, problem: &Problem, state: State, label: &str) -> Result<String, FemError> {
    let cornea = material_card(mesh, problem, problem.cornea)?;
    let fibres = problem.region_laws().iter().any(|l| l.material.has_fibres());
    let dofs = DofMap::new(mesh, &problem.support, state);
    let id = |v: usize| match state {
        State::Intact => mesh.node_info[v].original + 1,
        State::Incised => v + 1,
    };
    let used: Vec<bool> = {
        let mut u = vec![false; mesh.nodes.len()];
        for &v in &mesh.elements {
            u[id(v) - 1] = true;
        }
        u
    };
    let mut s = String::with_capacity(mesh.nodes.len() * 60 + mesh.element_count() * 100);
    let _ = writeln!(s, "** keratoplan {state:?} model");
    let _ = writeln!(s, "** {}", label.replace('\n', " "));
    let _ = writeln!(s, "** units: mm, N, MPa; IOP {} mmHg = {:.6e} MPa", problem.iop_mmhg(), problem.iop_mpa());
    s.push_str("*HEADING\nkeratoplan cornea under intraocular pressure\n*NODE, NSET=NALL\n");
    for (v, x) in mesh.nodes.iter().enumerate() {
        if used[v] {
            let _ = writeln!(s, "{}, {:.12e}, {:.12e}, {:.12e}", v + 1, x[0], x[1], x[2]);
        }
    }
    let first_rotation_node = mesh.nodes.len() + 1;
    for (c, col) in dofs.columns.iter().enumerate() {
        let p = col.pivot;
        let _ = writeln!(s, "{}, {:.12e}, {:.12e}, {:.12e}", first_rotation_node + c, p[0], p[1], p[2]);
    }
    let ty = match mesh.order {
        ElementOrder::Linear => "C3D6",
        ElementOrder::Quadratic => "C3D15",
    };
    let _ = writeln!(s, "*ELEMENT, TYPE={ty}, ELSET=EALL");
    for el in 0..mesh.element_count() {
        let _ = write!(s, "{}", el + 1);
        for &v in mesh.element(el) {
            let _ = write!(s, ", {}", id(v));
        }
        s.push('\n');
    }
    let _ = writeln!(s, "*NSET, NSET=APEX\n{}", id(mesh.apex_node()));
    if let (true, Support::Shell { limbus, sclera, .. }) = (mesh.has_shell(), &problem.support) {
        // One element set, material and section per region (the fibre law's a set per element).
        let cards = [cornea, material_card(mesh, problem, *limbus)?, material_card(mesh, problem, *sclera)?];
        for (region, card) in Region::ALL.into_iter().zip(cards) {
            let members: Vec<usize> =
                (0..mesh.element_count()).filter(|&el| mesh.element_region[el] == region).collect();
            write_sections(&mut s, &region.name().to_uppercase(), &members, &card);
        }
    } else {
        let all: Vec<usize> = (0..mesh.element_count()).collect();
        match &cornea {
            Card::Uniform(card) => {
                let _ = writeln!(s, "*MATERIAL, NAME=STROMA\n{card}");
                s.push_str("*SOLID SECTION, ELSET=EALL, MATERIAL=STROMA\n");
            }
            // EALL already names the cornea's elements; a STROMA set beside it would go unused.
            Card::PerElement(cards) => write_element_sections(&mut s, &all, cards),
            Card::Oriented { card, axes } => {
                let _ = writeln!(s, "*MATERIAL, NAME=STROMA\n{card}");
                write_oriented_sections(&mut s, &all, "STROMA", axes);
            }
        }
    }
    let limbal = mesh.limbal_nodes();
    match problem.support {
        Support::Clamped => {
            s.push_str("*BOUNDARY\n");
            for v in limbal {
                let _ = writeln!(s, "{}, 1, 3, 0.0", id(v));
            }
        }
        Support::Shell { .. } => {
            // Each far-edge node slides along its lever l (the wall's normal there), u = a * l: with k the
            // lever's largest component, u_i = (l_i / l_k) u_k for the other two (u_k is never eliminated).
            let mut fixed = Vec::new();
            s.push_str("*EQUATION\n");
            for v in limbal {
                let Some(l) = dofs.node_lever[v] else { continue };
                let k = (0..3).max_by(|&a, &b| l[a].abs().total_cmp(&l[b].abs())).unwrap_or(0);
                for i in (0..3).filter(|&i| i != k) {
                    let ratio = l[i] / l[k];
                    if ratio.abs() <= 1e-12 {
                        fixed.push((id(v), i + 1));
                    } else {
                        let _ = writeln!(s, "2\n{}, {}, 1.0, {}, {}, {:.12e}", id(v), i + 1, id(v), k + 1, -ratio);
                    }
                }
            }
            s.push_str("*BOUNDARY\n");
            for (n, k) in fixed {
                let _ = writeln!(s, "{n}, {k}, {k}, 0.0");
            }
        }
        Support::Hinged(_) => {
            // Each column rotates rigidly about the ring tangent: u = theta * lever, theta the first degree
            // of freedom of the column's rotation node (its other two are fixed).
            let mut fixed = Vec::new();
            s.push_str("*EQUATION\n");
            for (c, col) in dofs.columns.iter().enumerate() {
                let r = first_rotation_node + c;
                for (v, lever) in &col.nodes {
                    let scale = (lever[0] * lever[0] + lever[1] * lever[1] + lever[2] * lever[2]).sqrt();
                    for (k, &l) in lever.iter().enumerate() {
                        if l.abs() <= 1e-12 * scale.max(1e-12) {
                            fixed.push((id(*v), k + 1));
                        } else {
                            let _ = writeln!(s, "2\n{}, {}, 1.0, {}, 1, {:.12e}", id(*v), k + 1, r, -l);
                        }
                    }
                }
            }
            s.push_str("*BOUNDARY\n");
            for c in 0..dofs.columns.len() {
                let _ = writeln!(s, "{}, 2, 3, 0.0", first_rotation_node + c);
            }
            for (n, k) in fixed {
                let _ = writeln!(s, "{n}, {k}, {k}, 0.0");
            }
        }
    }
    if problem.is_linear() {
        s.push_str("*STEP\n*STATIC\n*DLOAD\n");
    } else {
        // Finite strain: the pressure ramped in increments (first a half, as `newton` starts, cut back by
        // ccx itself where an increment does not converge), *DLOAD a follower load under NLGEOM.
        s.push_str("*STEP, NLGEOM, INC=1000\n*STATIC\n");
        // ccx's fibre law stops the run, with no cutback, where an iterate stretches a fibre so far that
        // k2 (I4 - 1)^2 exceeds 227 (its guard against overflow): short increments keep the iterates near.
        s.push_str(if fibres { "0.25, 1.0, 1e-5, 0.25\n" } else { "0.5, 1.0, 1e-5, 0.5\n" });
        s.push_str("*DLOAD\n");
    }
    for f in mesh.posterior_faces() {
        // Face 1 of C3D6/C3D15 is the bottom triangle (nodes 1-2-3): the posterior surface.
        let _ = writeln!(s, "{}, P1, {:.12e}", f.element + 1, problem.iop_mpa());
    }
    s.push_str("*NODE PRINT, NSET=APEX\nU\n*NODE PRINT, NSET=NALL\nU\n*END STEP\n");
    Ok(s)
}

/// A region's material cards: one for all its elements, or one per element (indexed by element) where the
/// law's fibre directions vary from element to element.
enum Card {
    Uniform(String),
    PerElement(Vec<String>),
    /// One material whose frame turns with each element: the law's axis 3 along `axes` (by element).
    Oriented {
        card: String,
        axes: Vec<nalgebra::Vector3<f64>>,
    },
}

/// The element set, material and section of the region `name` with elements `members`. A per-element card
/// gets a set, material and section of its own for each element: CalculiX's fibre material takes its
/// directions as constants of the material, so the cornea's field of directions needs one per element.
fn write_sections(s: &mut String, name: &str, members: &[usize], card: &Card) {
    if members.is_empty() {
        return;
    }
    let _ = writeln!(s, "*ELSET, ELSET={name}");
    for chunk in members.chunks(16) {
        let line: Vec<String> = chunk.iter().map(|el| (el + 1).to_string()).collect();
        let _ = writeln!(s, "{}", line.join(", "));
    }
    match card {
        Card::Uniform(card) => {
            let _ = writeln!(s, "*MATERIAL, NAME=M{name}\n{card}");
            let _ = writeln!(s, "*SOLID SECTION, ELSET={name}, MATERIAL=M{name}");
        }
        Card::PerElement(cards) => write_element_sections(s, members, cards),
        Card::Oriented { card, axes } => {
            let material = format!("M{name}");
            let _ = writeln!(s, "*MATERIAL, NAME={material}\n{card}");
            write_oriented_sections(s, members, &material, axes);
        }
    }
}

/// One set, orientation and section per element: the lamellar law's frame has its axis 3 along the
/// element's through-thickness direction (ccx's rectangular system: point a on the local x axis, point b
/// in the local x-y plane, so local z is a x b, as `lamellar::frame` builds it).
fn write_oriented_sections(s: &mut String, members: &[usize], material: &str, axes: &[nalgebra::Vector3<f64>]) {
    for &el in members {
        let e = el + 1;
        let r = lamellar::frame(axes[el]);
        let (a, b) = (r.column(0), r.column(1));
        let _ = writeln!(s, "*ELSET, ELSET=F{e}\n{e}");
        let _ = writeln!(
            s,
            "*ORIENTATION, NAME=OR{e}, SYSTEM=RECTANGULAR\n{:.12e}, {:.12e}, {:.12e}, {:.12e}, {:.12e}, {:.12e}",
            a[0], a[1], a[2], b[0], b[1], b[2]
        );
        let _ = writeln!(s, "*SOLID SECTION, ELSET=F{e}, MATERIAL={material}, ORIENTATION=OR{e}");
    }
}

/// One set, material and section per element: the fibre law's directions differ from element to element.
fn write_element_sections(s: &mut String, members: &[usize], cards: &[String]) {
    for &el in members {
        let e = el + 1;
        let _ = writeln!(s, "*ELSET, ELSET=F{e}\n{e}");
        let _ = writeln!(s, "*MATERIAL, NAME=ELASTIC_FIBER_{e}\n{}", cards[el]);
        let _ = writeln!(s, "*SOLID SECTION, ELSET=F{e}, MATERIAL=ELASTIC_FIBER_{e}");
    }
}

/// A region's material as CalculiX reads it (its `field` names it in errors), or why it has none: linear
/// elasticity as `*ELASTIC`, or in a finite-strain model (`Problem::is_linear`, any region not linear) as the
/// neo-Hookean law of its constants, as `fem::laws` solves it; neo-Hookean and Mooney-Rivlin as
/// `*HYPERELASTIC` (C10, C01, D1 = 2 / K), HGO without dispersion as the built-in `ELASTIC_FIBER` user
/// material (`fibre_card`). CalculiX has no exponential (the seed's Hart-Smith-type law) or Demiray model
/// and no fibre dispersion: those decks are refused.
fn material_card(mesh: &Mesh, problem: &Problem, law: RegionLaw) -> Result<Card, FemError> {
    let RegionLaw { material, field } = law;
    material.check().map_err(|(name, why)| FemError::Invalid(format!("{field}.{name}: {why}")))?;
    let neo_hooke =
        |law: NeoHookean| format!("*HYPERELASTIC, NEO HOOKE\n{:.9e}, {:.9e}", law.c10_mpa, 2.0 / law.bulk_mpa);
    let card = match material {
        Material::Linear { young_mpa, poisson } if problem.is_linear() => {
            format!("*ELASTIC\n{young_mpa:.9e}, {poisson:.9e}")
        }
        Material::Linear { young_mpa, poisson } | Material::NeoHookean { young_mpa, poisson } => {
            neo_hooke(NeoHookean::from_young(young_mpa, poisson))
        }
        Material::MooneyRivlin { c10_mpa, c01_mpa, bulk_mpa } => {
            format!("*HYPERELASTIC, MOONEY-RIVLIN\n{c10_mpa:.9e}, {c01_mpa:.9e}, {:.9e}", 2.0 / bulk_mpa)
        }
        Material::Hgo { kappa, .. } if kappa != 0.0 => {
            return Err(FemError::Invalid(format!(
                "{field}.kappa: CalculiX's fibre material (ELASTIC_FIBER) has no fibre dispersion, and this \
                 material's kappa is {kappa}: export the HGO material with kappa 0"
            )));
        }
        Material::Hgo { c10_mpa, k1_mpa, k2, bulk_mpa, .. } => {
            let fibres = fibres::per_element(mesh, problem.limbus_radius_mm());
            let cards = fibres.iter().map(|f| fibre_card(c10_mpa, 2.0 / bulk_mpa, k1_mpa, k2, f)).collect();
            return Ok(Card::PerElement(cards));
        }
        // E1 = E2 in the plane, E3 across it; nu12, nu13 = nu23 = nu_pt; G12 = E / 2 (1 + nu), G13 = G23.
        Material::TransverselyIsotropic {
            young_mpa: e,
            poisson: nu,
            young_transverse_mpa: et,
            poisson_transverse: nut,
            shear_transverse_mpa: gt,
        } if problem.is_linear() => {
            let g12 = e / (2.0 * (1.0 + nu));
            let card = format!(
                "*ELASTIC, TYPE=ENGINEERING CONSTANTS\n{e:.9e}, {e:.9e}, {et:.9e}, {nu:.9e}, {nut:.9e}, {nut:.9e}, \
                 {g12:.9e}, {gt:.9e}\n{gt:.9e}"
            );
            let axes = (0..mesh.element_count()).map(|el| lamellar::through_thickness(mesh, el)).collect();
            return Ok(Card::Oriented { card, axes });
        }
        m => {
            return Err(FemError::Invalid(format!(
                "{field}: CalculiX has no equivalent of the {} model (its hyperelastic models are neo-Hookean, \
                 Mooney-Rivlin, Ogden, Arruda-Boyce and polynomials, and its fibre material is HGO without \
                 dispersion): export a neo-Hookean, Mooney-Rivlin or HGO (kappa 0) material instead",
                m.model_name()
            )));
        }
    };
    Ok(Card::Uniform(card))
}

/// One element's `ELASTIC_FIBER` card: C10, D1, then per family the direction's x and y (ccx takes z as
/// the positive root, so a direction pointing down is reversed, which leaves I4 as it is), k1 and k2;
/// eight constants a line, each within the 20 characters ccx reads of a field.
fn fibre_card(c10: f64, d1: f64, k1: f64, k2: f64, fibres: &Fibres) -> String {
    let mut constants = vec![c10, d1];
    for a in fibres.0 {
        let a = if a.z < 0.0 { -a } else { a };
        // ccx stops where nx^2 + ny^2 exceeds 1, which the 13 printed digits can make happen for a direction
        // in the x-y plane (the limbus's circumferential fibres): such a one tilts by 1.4e-5 rad instead.
        let planar = a.x.hypot(a.y);
        let scale = if planar > 1.0 - 1e-10 { (1.0 - 1e-10) / planar } else { 1.0 };
        constants.extend([a.x * scale, a.y * scale, k1, k2]);
    }
    let lines: Vec<String> =
        constants.chunks(8).map(|c| c.iter().map(|v| format!("{v:.12e}")).collect::<Vec<_>>().join(", ")).collect();
    format!("*USER MATERIAL, CONSTANTS={}\n{}", constants.len(), lines.join("\n"))
}

/// Parse the displacement table(s) of a ccx .dat file: node id -> (ux, uy, uz), last occurrence wins.
pub fn parse_ccx_displacements(dat: &str) -> std::collections::HashMap<usize, [f64; 3]> {
    let mut out = std::collections::HashMap::new();
    let mut in_table = false;
    for line in dat.lines() {
        let t = line.trim();
        if t.starts_with("displacements") {
            in_table = true;
            continue;
        }
        if !in_table || t.is_empty() {
            continue;
        }
        let cols: Vec<&str> = t.split_whitespace().collect();
        if cols.len() == 4
            && let (Ok(n), Ok(a), Ok(b), Ok(c)) =
                (cols[0].parse::<usize>(), cols[1].parse::<f64>(), cols[2].parse::<f64>(), cols[3].parse::<f64>())
        {
            out.insert(n, [a, b, c]);
            continue;
        }
        in_table = false;
    }
    out
}
