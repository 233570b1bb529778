//! Inverse planning: the one value of a plan (or eye) parameter that makes an output hit a target, by a
//! bracketing root finder on the FE model. The preview mesh brackets and narrows the root (a few tenths of
//! a second a solve); a finer mesh then finishes from the preview's answer, bracketing again on its own
//! numbers so that the answer is its own and not the preview's.

use std::sync::atomic::AtomicBool;

use serde::Serialize;

use super::outputs::Output;
use super::params::Target;
use super::{SimulationOptions, simulate};
use crate::cornea::Eye;
use crate::mesh::Resolution;
use crate::plan::Plan;

/// Most solves on the preview mesh, bracketing included.
pub const PREVIEW_EVALUATIONS: usize = 10;
/// Most solves on the finishing mesh.
pub const FINISH_EVALUATIONS: usize = 8;

/// What to solve for.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSpec {
    pub param: Target,
    pub lo: f64,
    pub hi: f64,
    pub output: Output,
    pub target: f64,
    /// How near the output must come (its own unit).
    pub tolerance: f64,
    pub mesh: Resolution,
}

/// One solve the finder made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub value: f64,
    pub output: f64,
    pub mesh: String,
}

/// The answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    pub param: String,
    pub value: f64,
    pub output: String,
    pub target: f64,
    pub reached: f64,
    pub evaluations: Vec<Evaluation>,
}

/// Why there is no answer, with the solves made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct FitError {
    pub message: String,
    pub evaluations: Vec<Evaluation>,
}

/// One point the finder tried: (parameter value, output minus the target).
type Probe = (f64, f64);

struct Finder<'a> {
    eye: &'a Eye,
    plan: &'a Plan,
    spec: &'a FitSpec,
    cancel: Option<&'a AtomicBool>,
    evaluations: Vec<Evaluation>,
}

impl Finder<'_> {
    fn fail(&self, message: String) -> FitError {
        FitError { message, evaluations: self.evaluations.clone() }
    }

    /// The output minus the target at `value` on `mesh`.
    fn eval(&mut self, value: f64, mesh: Resolution) -> Result<f64, FitError> {
        let (mut eye, mut plan) = (self.eye.clone(), self.plan.clone());
        let param = self.spec.param.name();
        self.spec.param.apply(&mut eye, &mut plan, value).map_err(|e| self.fail(format!("{param}: {e}")))?;
        let outcome = simulate(&eye, &plan, &SimulationOptions::new(mesh), self.cancel)
            .map_err(|e| self.fail(format!("{param} = {value} on the {mesh:?} mesh: {e}").to_lowercase()))?;
        let Some(output) = self.spec.output.value(&outcome) else {
            return Err(self.fail(format!(
                "`{}` has no value at {param} = {value} (for example a coupling ratio without an astigmatic cut)",
                self.spec.output
            )));
        };
        self.evaluations.push(Evaluation { value, output, mesh: format!("{mesh:?}").to_lowercase() });
        Ok(output - self.spec.target)
    }

    /// Illinois regula falsi on a bracket [a, b] with f(a) f(b) <= 0, until the output is within the
    /// tolerance, the bracket is a thousandth of the range, or `budget` solves are spent. Returns the best
    /// point seen and its residual, and the bracket left.
    fn narrow(
        &mut self,
        (mut a, mut fa): (f64, f64),
        (mut b, mut fb): (f64, f64),
        mesh: Resolution,
        budget: usize,
    ) -> Result<(Probe, [Probe; 2]), FitError> {
        let width = 1e-3 * (self.spec.hi - self.spec.lo);
        let mut best = if fa.abs() <= fb.abs() { (a, fa) } else { (b, fb) };
        for _ in 0..budget {
            if best.1.abs() <= self.spec.tolerance || (b - a).abs() <= width {
                break;
            }
            let mut x = (a * fb - b * fa) / (fb - fa);
            if !x.is_finite() || x <= a.min(b) || x >= a.max(b) {
                x = 0.5 * (a + b);
            }
            let fx = self.eval(x, mesh)?;
            if fx.abs() < best.1.abs() {
                best = (x, fx);
            }
            if fx * fb < 0.0 {
                // The root lies between x and b.
                (a, fa) = (b, fb);
            } else {
                // Between a and x, a kept once more: halve its weight so that the next secant moves it
                // (plain regula falsi would keep an end for ever on a curved output).
                fa *= 0.5;
            }
            (b, fb) = (x, fx);
        }
        Ok((best, [(a, fa), (b, fb)]))
    }
}

/// Solve for the parameter value in [lo, hi] at which the output equals the target.
pub fn fit(eye: &Eye, plan: &Plan, spec: &FitSpec, cancel: Option<&AtomicBool>) -> Result<Fit, FitError> {
    let none = |message: String| FitError { message, evaluations: vec![] };
    if !(spec.lo.is_finite() && spec.hi.is_finite() && spec.lo < spec.hi) {
        return Err(none(format!("--range {}:{}: give lo:hi with lo below hi", spec.lo, spec.hi)));
    }
    if !(spec.target.is_finite() && spec.tolerance.is_finite() && spec.tolerance > 0.0) {
        return Err(none("the target and the tolerance must be finite, the tolerance positive".into()));
    }
    spec.param.check_applies(eye, plan).map_err(|e| none(e.to_string()))?;
    for v in [spec.lo, spec.hi] {
        spec.param.check(v).map_err(|e| none(format!("--range: {e}")))?;
    }
    let mut f = Finder { eye, plan, spec, cancel, evaluations: vec![] };
    let preview = Resolution::Preview;
    // Bracket on the preview mesh: both ends, then the middle if they lie on one side (an output that
    // turns within the range can still cross the target between them).
    let (lo, hi) = (spec.lo, spec.hi);
    let (flo, fhi) = (f.eval(lo, preview)?, f.eval(hi, preview)?);
    let mut bracket = (flo * fhi <= 0.0).then_some(((lo, flo), (hi, fhi)));
    if bracket.is_none() {
        let mid = 0.5 * (lo + hi);
        let fmid = f.eval(mid, preview)?;
        if flo * fmid <= 0.0 {
            bracket = Some(((lo, flo), (mid, fmid)));
        } else if fmid * fhi <= 0.0 {
            bracket = Some(((mid, fmid), (hi, fhi)));
        }
    }
    let Some((a, b)) = bracket else {
        let nearest = f
            .evaluations
            .iter()
            .min_by(|x, y| (x.output - spec.target).abs().total_cmp(&(y.output - spec.target).abs()));
        let (value, output) = nearest.map_or((f64::NAN, f64::NAN), |e| (e.value, e.output));
        return Err(f.fail(format!(
            "{} = {} is out of reach for {} in {lo}..{hi}: the nearest reached is {output:.4} at {} = {value}",
            spec.output,
            spec.target,
            spec.param.name(),
            spec.param.name()
        )));
    };
    let budget = PREVIEW_EVALUATIONS - f.evaluations.len();
    let (best, narrowed) = f.narrow(a, b, preview, budget)?;
    if spec.mesh == preview {
        return finish(f, best);
    }
    // On the finer mesh: from the preview's root, step toward the target by the preview's slope until the
    // residual changes sign, then narrow on this mesh's own numbers.
    let slope = {
        let [(a, fa), (b, fb)] = narrowed;
        if (b - a).abs() > 0.0 && (fb - fa) != 0.0 { (fb - fa) / (b - a) } else { (fhi - flo) / (hi - lo) }
    };
    let mesh = spec.mesh;
    let x0 = best.0;
    let f0 = f.eval(x0, mesh)?;
    if f0.abs() <= spec.tolerance || slope == 0.0 {
        return finish(f, (x0, f0));
    }
    let step = (-f0 / slope).clamp(-(hi - lo), hi - lo);
    let mut far = (x0, f0);
    let mut near = (x0, f0);
    for grow in [1.0, 2.0, 4.0] {
        let x = (x0 + grow * step * 1.2).clamp(lo, hi);
        let fx = f.eval(x, mesh)?;
        near = far;
        far = (x, fx);
        if fx * f0 <= 0.0 || x == lo || x == hi {
            break;
        }
    }
    if far.1 * near.1 > 0.0 {
        let best = if far.1.abs() < near.1.abs() { far } else { near };
        if best.1.abs() <= spec.tolerance {
            return finish(f, best);
        }
        return Err(f.fail(format!(
            "{} = {} is out of reach for {} on the {mesh:?} mesh near the preview's answer {x0:.4}: the nearest reached is {:.4} at {} = {:.4}",
            spec.output,
            spec.target,
            spec.param.name(),
            best.1 + spec.target,
            spec.param.name(),
            best.0
        ).to_lowercase()));
    }
    let (best, _) = f.narrow(near, far, mesh, FINISH_EVALUATIONS.saturating_sub(4))?;
    finish(f, best)
}

fn finish(f: Finder<'_>, (value, residual): (f64, f64)) -> Result<Fit, FitError> {
    Ok(Fit {
        param: f.spec.param.name(),
        value,
        output: f.spec.output.name().to_string(),
        target: f.spec.target,
        reached: residual + f.spec.target,
        evaluations: f.evaluations,
    })
}
