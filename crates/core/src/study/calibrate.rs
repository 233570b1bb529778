//! Tissue calibrated to inflation data. Each finite-strain law's constants are fitted so that the program's
//! own inflation of the default eye (intact, from its stress-free shape) reads, as the experiments read
//! it (`inflation::ApparentModulus`), the tangent modulus of the literature's calibration entries: in
//! proportion to the IOP (Orssengo & Pye 1999, over 8-40 mmHg) at the magnitude Knox Cartwright et al.
//! (2011) measured at 15 mmHg for the reference age. No incision data enters.
//!
//! The age rule that moves the calibrated laws along Knox Cartwright's line is `Material::at_age`.

use std::time::Instant;

use serde::Serialize;

use super::inflation::inflation_curve;
use super::{SimulationError, SimulationOptions};
use crate::cornea::{Boundary, Eye, Material, Reference};
pub use crate::tissue::{REFERENCE_AGE_YEARS, knox_cartwright_mpa};

/// The calibration's target: the tangent modulus (MPa) at `pressure_mmhg` for an eye of `age_years`, in
/// proportion to the pressure through Knox Cartwright's value at 15 mmHg.
pub fn target_modulus_mpa(pressure_mmhg: f64, age_years: f64) -> f64 {
    knox_cartwright_mpa(age_years) * pressure_mmhg / 15.0
}

/// The pressures the fit compares at (mmHg): Orssengo & Pye's range.
pub const FIT_RANGE_MMHG: (f64, f64) = (8.0, 40.0);

/// Equal inflation steps from rest to the top of the range: 2.5 mmHg each, 13 secant tangents inside it.
const STEPS: usize = 16;

/// The bulk modulus (MPa) that keeps a shear modulus `mu` nearly incompressible: Poisson's ratio 0.49 at
/// small strain.
pub fn nearly_incompressible_bulk_mpa(mu_mpa: f64) -> f64 {
    let nu = 0.49;
    2.0 * mu_mpa * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu))
}

/// The constants a fit varies: a stress scale (MPa) and, for the laws that stiffen, a stiffening constant.
/// The others are fixed: the bulk modulus by `nearly_incompressible_bulk_mpa`, Mooney-Rivlin's C01 at a
/// quarter of C10, the exponential law's k2 at 0.1, HGO's fibre modulus k1 in the published set's ratio to
/// its ground matrix's C10 (`HGO_K1_PER_C10`) and its dispersion at 0. HGO's scale is C10.
pub fn material_of(model: &str, scale_mpa: f64, stiffening: f64) -> Option<Material> {
    Some(match model {
        "neo-hookean" => Material::NeoHookean { young_mpa: scale_mpa, poisson: 0.49 },
        "linear" => Material::Linear { young_mpa: scale_mpa, poisson: 0.49 },
        "mooney-rivlin" => {
            let (c10, c01) = (0.8 * scale_mpa / 2.0, 0.2 * scale_mpa / 2.0);
            Material::MooneyRivlin { c10_mpa: c10, c01_mpa: c01, bulk_mpa: nearly_incompressible_bulk_mpa(scale_mpa) }
        }
        "exponential" => {
            let k2 = 0.1;
            let mu = 2.0 * scale_mpa * (1.0 + k2);
            Material::Exponential { g_mpa: scale_mpa, k1: stiffening, k2, bulk_mpa: nearly_incompressible_bulk_mpa(mu) }
        }
        "demiray" => Material::Demiray {
            mu_mpa: scale_mpa,
            gamma: stiffening,
            bulk_mpa: nearly_incompressible_bulk_mpa(scale_mpa),
        },
        "hgo" => Material::Hgo {
            c10_mpa: scale_mpa,
            k1_mpa: HGO_K1_PER_C10 * scale_mpa,
            k2: stiffening,
            kappa: 0.0,
            bulk_mpa: nearly_incompressible_bulk_mpa(2.0 * scale_mpa),
        },
        _ => return None,
    })
}

/// HGO's k1 / C10 in the published set the HGO default was before the calibration (0.055 / 0.08,
/// `Material::published_hgo`). A softer matrix under the same fibres fits worse (docs/model.md).
pub const HGO_K1_PER_C10: f64 = 0.055 / 0.08;

/// Whether a model has a stiffening constant for the fit to vary.
pub fn stiffens(model: &str) -> bool {
    matches!(model, "exponential" | "demiray" | "hgo")
}

/// The tangent modulus of one secant of the inflation against its target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitPoint {
    /// The secant's mid pressure (mmHg).
    pub pressure_mmhg: f64,
    pub model_mpa: f64,
    pub target_mpa: f64,
}

/// The calibration eye: the default eye, hinged, inflated from its stress-free shape with `material`.
pub fn calibration_eye(material: Material) -> Eye {
    Eye { material, reference: Reference::StressFree, boundary: Boundary::Hinged, ..Eye::default_eye() }
}

/// The tangent moduli the inflation of `eye` reads inside `FIT_RANGE_MMHG`, against the target of
/// `age_years`.
pub fn tangent_moduli(
    eye: &Eye,
    age_years: f64,
    options: &SimulationOptions,
) -> Result<Vec<FitPoint>, SimulationError> {
    let curve = inflation_curve(eye, options, FIT_RANGE_MMHG.1, STEPS, None, &|_| {})?;
    let (lo, hi) = FIT_RANGE_MMHG;
    Ok(curve
        .points
        .windows(2)
        .filter_map(|w| {
            let p = 0.5 * (w[0].pressure_mmhg + w[1].pressure_mmhg);
            let e = w[1].tangent_modulus_mpa?;
            (p >= lo && p <= hi).then(|| FitPoint {
                pressure_mmhg: p,
                model_mpa: e,
                target_mpa: target_modulus_mpa(p, age_years),
            })
        })
        .collect())
}

/// The pressure a law that does not stiffen is fitted at (mmHg): Knox Cartwright's step, the physiological
/// IOP.
pub const PHYSIOLOGICAL_MMHG: f64 = 15.0;

/// log(model / target) at `p` mmHg, interpolated between the secants' mid pressures (infinite outside them).
pub fn log_error_at(points: &[FitPoint], p: f64) -> f64 {
    points.windows(2).find(|w| w[0].pressure_mmhg <= p && p <= w[1].pressure_mmhg).map_or(f64::INFINITY, |w| {
        let t = (p - w[0].pressure_mmhg) / (w[1].pressure_mmhg - w[0].pressure_mmhg);
        let lerp = |a: f64, b: f64| a + t * (b - a);
        (lerp(w[0].model_mpa, w[1].model_mpa) / lerp(w[0].target_mpa, w[1].target_mpa)).ln()
    })
}

/// The misfit of a set of points: the root mean square of log(model / target).
pub fn rms_log_error(points: &[FitPoint]) -> f64 {
    let n = points.len().max(1) as f64;
    (points.iter().map(|p| (p.model_mpa / p.target_mpa).ln().powi(2)).sum::<f64>() / n).sqrt()
}

/// One law's fit.
#[derive(Debug, Clone, Serialize)]
pub struct LawFit {
    pub model: String,
    pub material: Material,
    pub age_years: f64,
    pub points: Vec<FitPoint>,
    /// rms of log(model / target) over the points.
    pub rms_log_error: f64,
    /// Inflations run.
    pub evaluations: usize,
    pub seconds: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error("unknown model `{0}`: one of neo-hookean, mooney-rivlin, exponential, demiray, hgo")]
    UnknownModel(String),
    #[error(
        "{model}: none of the {evaluations} laws tried converged; start from other constants (--scale, --stiffening)"
    )]
    NoConvergence { model: String, evaluations: usize },
    #[error("{model} with scale {scale_mpa} MPa and stiffening {stiffening}: {source}")]
    Inflation { model: String, scale_mpa: f64, stiffening: f64, source: SimulationError },
}

/// Fit `model`'s scale and stiffening to the target of `age_years` over `FIT_RANGE_MMHG` (the laws without
/// stiffening: the scale alone, to the target at `PHYSIOLOGICAL_MMHG`), by Nelder-Mead on the logarithms of the constants from `start` (scale MPa, stiffening).
/// `progress` hears of each inflation with the misfit so far.
pub fn calibrate(
    model: &str,
    start: (f64, f64),
    age_years: f64,
    options: &SimulationOptions,
    max_evaluations: usize,
    progress: &(dyn Fn(usize, f64) + Sync),
) -> Result<LawFit, CalibrationError> {
    let t0 = Instant::now();
    if material_of(model, 1.0, 1.0).is_none() || model == "linear" {
        return Err(CalibrationError::UnknownModel(model.to_string()));
    }
    let mut evaluations = 0usize;
    // The best law inflated so far with its secants: the search's answer, so it is not inflated again.
    let mut best: Option<(f64, Material, Vec<FitPoint>)> = None;
    let mut misfit = |x: &[f64]| -> Result<f64, CalibrationError> {
        let (scale_mpa, stiffening) = (x[0].exp(), x.get(1).map_or(start.1, |s| s.exp()));
        let material =
            material_of(model, scale_mpa, stiffening).ok_or_else(|| CalibrationError::UnknownModel(model.into()))?;
        evaluations += 1;
        let e = match tangent_moduli(&calibration_eye(material), age_years, options) {
            Ok(points) => {
                let e = if stiffens(model) {
                    rms_log_error(&points)
                } else {
                    // A law that does not stiffen cannot follow the pressure: it is fitted where surgery happens.
                    log_error_at(&points, PHYSIOLOGICAL_MMHG).abs()
                };
                if best.as_ref().is_none_or(|(b, _, _)| e < *b) {
                    best = Some((e, material, points));
                }
                e
            }
            // A law too soft or too stiff to converge is a poor candidate, not the end of the fit.
            Err(SimulationError::Fem { .. }) => f64::INFINITY,
            Err(source) => {
                return Err(CalibrationError::Inflation { model: model.into(), scale_mpa, stiffening, source });
            }
        };
        progress(evaluations, best.as_ref().map_or(f64::INFINITY, |b| b.0));
        Ok(e)
    };
    let x0 = if stiffens(model) { vec![start.0.ln(), start.1.ln()] } else { vec![start.0.ln()] };
    nelder_mead(&mut misfit, &x0, 0.3, 1e-3, max_evaluations)?;
    let Some((_, material, points)) = best else {
        return Err(CalibrationError::NoConvergence { model: model.into(), evaluations });
    };
    Ok(LawFit {
        model: model.into(),
        material,
        age_years,
        rms_log_error: rms_log_error(&points),
        points,
        evaluations,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Nelder-Mead's simplex search for a minimum of `f` from `x0` (initial step `step` in every coordinate),
/// until the simplex's values agree to `tolerance` or `max_evaluations` are spent.
fn nelder_mead<E>(
    f: &mut impl FnMut(&[f64]) -> Result<f64, E>,
    x0: &[f64],
    step: f64,
    tolerance: f64,
    max_evaluations: usize,
) -> Result<Vec<f64>, E> {
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((x0.to_vec(), f(x0)?));
    for i in 0..n {
        let mut x = x0.to_vec();
        x[i] += step;
        let v = f(&x)?;
        simplex.push((x, v));
    }
    let mut evaluations = n + 1;
    let along = |a: &[f64], b: &[f64], t: f64| -> Vec<f64> { a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect() };
    while evaluations < max_evaluations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[n].1 - simplex[0].1).abs() <= tolerance && simplex[0].1.is_finite() {
            break;
        }
        let centroid: Vec<f64> =
            (0..n).map(|i| simplex[..n].iter().map(|(x, _)| x[i]).sum::<f64>() / n as f64).collect();
        let worst = simplex[n].clone();
        let reflected = along(&centroid, &worst.0, -1.0);
        let fr = f(&reflected)?;
        evaluations += 1;
        if fr < simplex[0].1 {
            let expanded = along(&centroid, &worst.0, -2.0);
            let fe = f(&expanded)?;
            evaluations += 1;
            simplex[n] = if fe < fr { (expanded, fe) } else { (reflected, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (reflected, fr);
        } else {
            let contracted = along(&centroid, &worst.0, 0.5);
            let fc = f(&contracted)?;
            evaluations += 1;
            if fc < worst.1 {
                simplex[n] = (contracted, fc);
            } else {
                let best = simplex[0].0.clone();
                for entry in simplex.iter_mut().skip(1) {
                    entry.0 = along(&best, &entry.0, 0.5);
                    entry.1 = f(&entry.0)?;
                    evaluations += 1;
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    Ok(simplex.swap_remove(0).0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nelder_mead_finds_the_minimum_of_a_valley() {
        let mut f = |x: &[f64]| Ok::<_, ()>((x[0] - 1.0).powi(2) + 10.0 * (x[1] + 0.5).powi(2));
        let x = nelder_mead(&mut f, &[0.0, 0.0], 0.3, 1e-12, 400).expect("no error");
        assert!((x[0] - 1.0).abs() < 1e-4 && (x[1] + 0.5).abs() < 1e-4, "{x:?}");
    }

    #[test]
    fn the_age_rule_follows_knox_cartwright_s_line() {
        assert!((knox_cartwright_mpa(20.0) - 0.27).abs() < 1e-12 && (knox_cartwright_mpa(100.0) - 0.52).abs() < 1e-12);
        let d = Material::Demiray { mu_mpa: 0.03, gamma: 20.0, bulk_mpa: 1.5 };
        assert_eq!(d.at_age(REFERENCE_AGE_YEARS), d);
        let k = knox_cartwright_mpa(80.0) / knox_cartwright_mpa(REFERENCE_AGE_YEARS);
        let Material::Demiray { mu_mpa, gamma, bulk_mpa } = d.at_age(80.0) else { panic!("demiray") };
        assert_eq!((mu_mpa, bulk_mpa), (0.03, 1.5), "the small-strain moduli stay");
        assert!((gamma - 20.0 * k * k).abs() < 1e-12);
        let Material::NeoHookean { young_mpa, .. } =
            Material::NeoHookean { young_mpa: 0.3, poisson: 0.49 }.at_age(80.0)
        else {
            panic!("neo-hookean")
        };
        assert!((young_mpa - 0.3 * k).abs() < 1e-12);
    }

    #[test]
    fn the_bulk_modulus_keeps_poisson_s_ratio_at_0_49() {
        let mu = 0.04;
        let k = nearly_incompressible_bulk_mpa(mu);
        let nu = (3.0 * k - 2.0 * mu) / (2.0 * (3.0 * k + mu));
        assert!((nu - 0.49).abs() < 1e-12, "{nu}");
    }
}
