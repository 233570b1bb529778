//! The inflation test of the intact cornea: pressure against apex rise and central power, from rest (the
//! eye's reference geometry: as measured, or its stress-free shape) to a given pressure in equal pressure steps, solved by the finite-strain model (`fem::newton`), whose
//! tangent stiffness (d pressure / d apex rise) shows whether the tissue stiffens.

use std::sync::atomic::AtomicBool;

use serde::Serialize;

use super::{SimulationError, SimulationOptions};
use crate::cornea::{Anterior, Eye, Surface};
use crate::fem::newton::{NewtonOptions, NewtonReport, Progress};
use crate::fem::{self, DofMap, FemError, Par, State};
use crate::mesh::{self, ElementOrder};
use crate::model;
use crate::optics::{DeformedSurface, power_from_curvature};
use crate::plan::Plan;
use crate::units::MMHG_TO_MPA;

/// One point of the curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InflationPoint {
    pub pressure_mmhg: f64,
    /// Axial displacement of the anterior apex (um).
    pub apex_rise_um: f64,
    /// Power of the deformed anterior surface at its apex (D, keratometric index).
    pub central_power_d: f64,
    /// d pressure / d apex rise between this point and the one before (mmHg per um); None at rest.
    pub tangent_mmhg_per_um: Option<f64>,
    /// The tangent Young's modulus an inflation experiment reads from that slope (MPa,
    /// `ApparentModulus`); None at rest.
    pub tangent_modulus_mpa: Option<f64>,
}

/// How inflation experiments turn the apex's rise into a modulus (Orssengo & Pye 1999; Knox Cartwright
/// et al. 2011 from a 15 -> 15.5 mmHg step): the thin spherical shell, whose rise under pressure P is
/// w = P R^2 (1 - nu) / (2 E t), so E_t = (dP / dw) R^2 (1 - nu) / (2 t), with R the anterior apical radius,
/// t the central thickness and nu 0.49. Read this way from the program's own inflation, the model's
/// stiffness is compared with the published moduli as the experiments measured them (`study::calibrate`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ApparentModulus {
    pub radius_mm: f64,
    pub thickness_mm: f64,
    pub poisson: f64,
}

impl ApparentModulus {
    /// Poisson's ratio the experiments assume.
    pub const POISSON: f64 = 0.49;

    /// The shell of `eye`: its anterior apical radius and central thickness.
    pub fn of(eye: &Eye) -> Self {
        let curvature = eye.anterior.principal_curvatures(0.0, 0.0).mean();
        ApparentModulus {
            radius_mm: 1.0 / curvature,
            thickness_mm: eye.posterior_below(0.0, 0.0).1,
            poisson: Self::POISSON,
        }
    }

    /// E_t (MPa) of a slope d pressure / d apex rise in mmHg per um.
    pub fn modulus_mpa(&self, tangent_mmhg_per_um: f64) -> f64 {
        let dp_dw = tangent_mmhg_per_um * MMHG_TO_MPA * 1e3;
        dp_dw * self.radius_mm * self.radius_mm * (1.0 - self.poisson) / (2.0 * self.thickness_mm)
    }
}

/// The curve, what it was computed from, and the Newton history.
#[derive(Debug, Clone, Serialize)]
pub struct InflationCurve {
    pub eye: String,
    pub material: String,
    /// The shell the tangent moduli are read with.
    pub apparent_modulus: ApparentModulus,
    pub points: Vec<InflationPoint>,
    pub newton: NewtonReport,
}

impl InflationCurve {
    pub fn to_csv(&self) -> String {
        let mut s =
            String::from("pressure_mmhg,apex_rise_um,central_power_d,tangent_mmhg_per_um,tangent_modulus_mpa\n");
        for p in &self.points {
            let t = p.tangent_mmhg_per_um.map(|t| format!("{t:.6}")).unwrap_or_default();
            let e = p.tangent_modulus_mpa.map(|e| format!("{e:.6}")).unwrap_or_default();
            s.push_str(&format!("{:.4},{:.6},{:.6},{t},{e}\n", p.pressure_mmhg, p.apex_rise_um, p.central_power_d));
        }
        s
    }
}

/// Inflate the intact cornea of `eye` from 0 to `to_mmhg` in `steps` equal steps with its finite-strain law
/// (a linear material inflates as the neo-Hookean law with its constants, `fem::laws`).
pub fn inflation_curve(
    eye: &Eye,
    options: &SimulationOptions,
    to_mmhg: f64,
    steps: usize,
    cancel: Option<&AtomicBool>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<InflationCurve, SimulationError> {
    let fem_err = |source| match source {
        FemError::Cancelled => SimulationError::Cancelled,
        source => SimulationError::Fem { state: State::Intact, source },
    };
    if !(to_mmhg.is_finite() && to_mmhg > 0.0 && to_mmhg <= crate::cornea::IOP_MMHG_RANGE.1) {
        return Err(fem_err(FemError::Invalid(format!(
            "--to {to_mmhg} mmHg: the final pressure must lie in (0, {}] mmHg",
            crate::cornea::IOP_MMHG_RANGE.1
        ))));
    }
    if !(1..=1000).contains(&steps) {
        return Err(fem_err(FemError::Invalid(format!("--steps {steps}: between 1 and 1000 steps"))));
    }
    let measured = mesh::build(eye, &Plan::empty("intact"), &options.mesh)?;
    // A stress-free eye inflates from the shape recovered at its own IOP; its offsets from the measured
    // nodes are added back to measure the surface.
    let problem = model::problem(eye).map_err(SimulationError::Model)?;
    let (nodes, _) = fem::reference::reference_nodes(&measured, &problem, options.ordering, cancel).map_err(fem_err)?;
    let offsets: Vec<[f64; 3]> =
        nodes.iter().zip(&measured.nodes).map(|(r, m)| [r[0] - m[0], r[1] - m[1], r[2] - m[2]]).collect();
    let mesh = mesh::Mesh { nodes, ..measured };
    let mut eye = eye.clone();
    eye.iop_mmhg = to_mmhg;
    let problem = model::problem(&eye).map_err(SimulationError::Model)?;
    let mut dofs = DofMap::new(&mesh, &problem.support, State::Intact);
    let stations: Vec<f64> = (1..=steps).map(|k| k as f64 / steps as f64).collect();
    // Each station is a load step of its own at least, so the curve's points are converged states.
    let newton = NewtonOptions { first_increment: 1.0 / steps as f64, ..NewtonOptions::default() };
    let solved = fem::inflate_finite_strain(
        &mesh,
        &problem,
        &mut dofs,
        None,
        options.ordering,
        &newton,
        &stations,
        Par::rayon(0),
        cancel,
        progress,
    )
    .map_err(fem_err)?;
    let anterior: Vec<usize> =
        (0..mesh.nodes.len()).filter(|&v| mesh.node_info[v].fraction == 0.0 && mesh.is_corneal(v)).collect();
    let points: Vec<[f64; 2]> = anterior.iter().map(|&v| mesh.node_info[v].planar).collect();
    let fit_radius = options.surface_fit_radius_mm.unwrap_or(match options.mesh.order {
        ElementOrder::Quadratic => 0.75,
        ElementOrder::Linear => 3.0 * options.mesh.size_field().far_mm,
    });
    let apex = mesh.apex_node();
    let power = |u: &[[f64; 3]]| {
        let at: Vec<[f64; 3]> = anterior
            .iter()
            .map(|&v| [u[v][0] + offsets[v][0], u[v][1] + offsets[v][1], u[v][2] + offsets[v][2]])
            .collect();
        let surface: DeformedSurface<Anterior> =
            DeformedSurface::new(eye.anterior.clone(), points.clone(), &at, fit_radius, eye.limbus_radius_mm());
        power_from_curvature(surface.principal_curvatures(0.0, 0.0).mean())
    };
    let rest = vec![[0.0; 3]; mesh.nodes.len()];
    let mut out = vec![InflationPoint {
        pressure_mmhg: 0.0,
        apex_rise_um: 0.0,
        central_power_d: power(&rest),
        tangent_mmhg_per_um: None,
        tangent_modulus_mpa: None,
    }];
    let shell = ApparentModulus::of(&eye);
    for (k, u) in solved.stations.iter().enumerate() {
        let pressure_mmhg = to_mmhg * stations[k];
        let apex_rise_um = u[apex][2] * 1e3;
        let before = out[out.len() - 1];
        let rise = apex_rise_um - before.apex_rise_um;
        let tangent = (rise != 0.0).then(|| (pressure_mmhg - before.pressure_mmhg) / rise);
        out.push(InflationPoint {
            pressure_mmhg,
            apex_rise_um,
            central_power_d: power(u),
            tangent_mmhg_per_um: tangent,
            tangent_modulus_mpa: tangent.map(|t| shell.modulus_mpa(t)),
        });
    }
    Ok(InflationCurve {
        eye: eye.describe(),
        material: eye.aged_material().describe(),
        apparent_modulus: shell,
        points: out,
        newton: solved.report,
    })
}
