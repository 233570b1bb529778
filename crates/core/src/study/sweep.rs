//! Parametric sweeps: parameters set to lists of values (several make a grid), one `simulate` per case,
//! each outcome flattened into one row of every number `simulate --json` gives. A sweep can be split into
//! shards by a fixed rule; each shard's part carries the sweep's definition, and parts merge back into the
//! table the whole sweep writes (`table`).

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::params::{ParamError, Target};
use super::{Outcome, SimulationOptions, simulate};
use crate::cornea::Eye;
use crate::mesh::Resolution;
use crate::plan::{Plan, plan_to_json};

/// Most cases one sweep may have: a grid grows fast, and each case is a solve.
pub const MAX_CASES: usize = 10_000;

/// Why a sweep cannot be set up: its command-line pieces, named as given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("--shard {0}: give K/N with 1 <= K <= N, for example 1/4")]
    Shard(String),
    #[error("--values {text}: `{value}` is not a number")]
    NotANumber { text: String, value: String },
    #[error("--values {0}: no values")]
    NoValues(String),
    #[error("--range {0}: give start:stop:step, for example 3:6:0.5")]
    RangeForm(String),
    #[error("--range {0}: start, stop and step must be numbers")]
    RangeNumbers(String),
    #[error("--range {0}: the step must be positive")]
    RangeStep(String),
    #[error("--range {text}: the range is reversed (stop {stop} is below start {start})")]
    RangeReversed { text: String, start: f64, stop: f64 },
    #[error("--range {text}: {count} values, more than the {MAX_CASES} a sweep may have")]
    RangeTooLong { text: String, count: usize },
    #[error("give at least one --param")]
    NoParam,
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("--param {name}: {source}")]
    Value { name: String, source: ParamError },
    #[error("--param {0} is given twice")]
    Twice(String),
    #[error("the grid has more than the {MAX_CASES} cases a sweep may have")]
    TooManyCases,
}

/// A parameter and its values, as given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamSpec {
    pub name: String,
    pub values: Vec<f64>,
}

/// Everything a sweep's table follows from: two parts of one sweep have equal definitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Definition {
    pub program: String,
    /// The patient as given (a schematic eye's name or a file) and the eye's name.
    pub patient: String,
    pub eye: String,
    /// The plan in the plan file's form.
    pub plan: String,
    pub mesh: String,
    pub params: Vec<ParamSpec>,
}

/// The K-th of N slices of the case list (K from 1): the cases whose index leaves K - 1 divided by N, so
/// that every slice gets cases from all over a grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

impl Shard {
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = || SweepError::Shard(text.to_string());
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    pub fn holds(self, case: usize) -> bool {
        case % self.n == self.k - 1
    }
}

/// "a,b,c".
pub fn parse_values(text: &str) -> Result<Vec<f64>, SweepError> {
    let values: Result<Vec<f64>, SweepError> = text
        .split(',')
        .map(|t| {
            let t = t.trim();
            t.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| SweepError::NotANumber { text: text.to_string(), value: t.to_string() })
        })
        .collect();
    let values = values?;
    if values.is_empty() {
        return Err(SweepError::NoValues(text.to_string()));
    }
    Ok(values)
}

/// "start:stop:step", stop included when the steps reach it (to a millionth of a step).
pub fn parse_range(text: &str) -> Result<Vec<f64>, SweepError> {
    let parts: Vec<&str> = text.split(':').map(str::trim).collect();
    let [start, stop, step] = parts.as_slice() else {
        return Err(SweepError::RangeForm(text.to_string()));
    };
    let number = |t: &str| t.parse::<f64>().ok().filter(|v| v.is_finite());
    let (Some(start), Some(stop), Some(step)) = (number(start), number(stop), number(step)) else {
        return Err(SweepError::RangeNumbers(text.to_string()));
    };
    if step <= 0.0 {
        return Err(SweepError::RangeStep(text.to_string()));
    }
    if stop < start {
        return Err(SweepError::RangeReversed { text: text.to_string(), start, stop });
    }
    let n = ((stop - start) / step + 1e-6).floor() as usize + 1;
    if n > MAX_CASES {
        return Err(SweepError::RangeTooLong { text: text.to_string(), count: n });
    }
    // Each value from its index (no accumulated round-off), rounded to what the step resolves.
    let digits = (-step.log10()).ceil().max(0.0) as i32 + 6;
    let scale = 10f64.powi(digits);
    Ok((0..n).map(|i| ((start + i as f64 * step) * scale).round() / scale).collect())
}

/// One case's outcome: every number, or why it failed.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRow {
    pub case: usize,
    pub values: Vec<f64>,
    pub outputs: Result<Vec<(String, serde_json::Value)>, String>,
}

/// The numbers of an outcome as `simulate --json` writes them, flattened to dotted names
/// (`keratometric_change_d.horizontal`, `apex_displacement_mm.2`); the map and the text fields are left out.
pub fn outcome_numbers(outcome: &Outcome) -> Vec<(String, serde_json::Value)> {
    let mut out = vec![];
    if let Ok(serde_json::Value::Object(mut top)) = serde_json::to_value(outcome) {
        top.remove("refractive_change_map");
        flatten("", &serde_json::Value::Object(top), &mut out);
    }
    out
}

fn flatten(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
    let key = |k: &str| if prefix.is_empty() { k.to_string() } else { format!("{prefix}.{k}") };
    match v {
        serde_json::Value::Object(m) => m.iter().for_each(|(k, v)| flatten(&key(k), v, out)),
        serde_json::Value::Array(a) => a.iter().enumerate().for_each(|(i, v)| flatten(&key(&i.to_string()), v, out)),
        serde_json::Value::Number(_) | serde_json::Value::Null => out.push((prefix.to_string(), v.clone())),
        serde_json::Value::Bool(_) | serde_json::Value::String(_) => {}
    }
}

/// A sweep ready to run: the eye and plan, and each parameter's target and values.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub definition: Definition,
    eye: Eye,
    plan: Plan,
    resolution: Resolution,
    params: Vec<(Target, Vec<f64>)>,
}

impl Sweep {
    /// Check every parameter (its name, that the plan has it, each value) before anything is solved.
    pub fn new(
        patient: &str,
        eye: Eye,
        plan: Plan,
        resolution: Resolution,
        params: Vec<ParamSpec>,
    ) -> Result<Self, SweepError> {
        if params.is_empty() {
            return Err(SweepError::NoParam);
        }
        let mut targets = vec![];
        for p in &params {
            let target = Target::parse(&p.name)?;
            target.check_applies(&eye, &plan)?;
            for &v in &p.values {
                target.check(v).map_err(|source| SweepError::Value { name: p.name.clone(), source })?;
            }
            if targets.iter().any(|(t, _)| *t == target) {
                return Err(SweepError::Twice(p.name.clone()));
            }
            targets.push((target, p.values.clone()));
        }
        let cases = targets.iter().try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()));
        if cases.is_none_or(|n| n > MAX_CASES) {
            return Err(SweepError::TooManyCases);
        }
        let definition = Definition {
            program: format!("keratoplan {}", env!("CARGO_PKG_VERSION")),
            patient: patient.to_string(),
            eye: eye.name.clone(),
            plan: plan_to_json(&plan),
            mesh: format!("{resolution:?}").to_lowercase(),
            params,
        };
        Ok(Self { definition, eye, plan, resolution, params: targets })
    }

    pub fn case_count(&self) -> usize {
        self.params.iter().map(|(_, v)| v.len()).product()
    }

    pub fn param_names(&self) -> Vec<String> {
        self.definition.params.iter().map(|p| p.name.clone()).collect()
    }

    /// Axis labels of the parameters (with units).
    pub fn param_labels(&self) -> Vec<&'static str> {
        self.params.iter().map(|(t, _)| t.label()).collect()
    }

    pub fn resolution(&self) -> Resolution {
        self.resolution
    }

    /// The parameter values of case `index`: the first parameter changes slowest.
    pub fn case_values(&self, index: usize) -> Vec<f64> {
        let mut rest = index;
        let mut values = vec![0.0; self.params.len()];
        for (slot, (_, v)) in values.iter_mut().zip(&self.params).rev() {
            *slot = v[rest % v.len()];
            rest /= v.len();
        }
        values
    }

    /// The eye and plan of case `index`.
    pub fn case(&self, index: usize) -> Result<(Eye, Plan), ParamError> {
        let (mut eye, mut plan) = (self.eye.clone(), self.plan.clone());
        for ((target, _), v) in self.params.iter().zip(self.case_values(index)) {
            target.apply(&mut eye, &mut plan, v)?;
        }
        Ok((eye, plan))
    }

    /// The cases a shard runs (all of them without one).
    pub fn cases(&self, shard: Option<Shard>) -> Vec<usize> {
        (0..self.case_count()).filter(|&c| shard.is_none_or(|s| s.holds(c))).collect()
    }

    fn run_case(&self, index: usize, cancel: Option<&AtomicBool>) -> CaseRow {
        let outputs = self.case(index).map_err(|e| e.to_string()).and_then(|(eye, plan)| {
            simulate(&eye, &plan, &SimulationOptions::new(self.resolution), cancel)
                .map(|o| outcome_numbers(&o))
                .map_err(|e| e.to_string())
        });
        CaseRow { case: index, values: self.case_values(index), outputs }
    }

    /// Run `cases`, `jobs` at a time on rayon's pool (a case's own solve shares the same two threads, so
    /// nothing is oversubscribed); `done` hears of each case as it finishes (with its seconds). A failed case
    /// is reported in its row and the others go on; once `cancel` is set no new case starts. Rows come back
    /// in case order, those of cases not started left out.
    pub fn run(
        &self,
        cases: &[usize],
        jobs: usize,
        cancel: Option<&AtomicBool>,
        done: &(dyn Fn(&CaseRow, f64) + Sync),
    ) -> Vec<CaseRow> {
        let next = AtomicUsize::new(0);
        let rows = Mutex::new(Vec::with_capacity(cases.len()));
        rayon::scope(|s| {
            for _ in 0..jobs.clamp(1, cases.len().max(1)) {
                s.spawn(|_| {
                    loop {
                        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                            break;
                        }
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&case) = cases.get(i) else { break };
                        let started = Instant::now();
                        let row = self.run_case(case, cancel);
                        done(&row, started.elapsed().as_secs_f64());
                        if let Ok(mut rows) = rows.lock() {
                            rows.push(row);
                        }
                    }
                });
            }
        });
        let mut rows = rows.into_inner().unwrap_or_default();
        rows.sort_by_key(|r| r.case);
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Preset;

    #[test]
    fn ranges_and_lists_parse_and_bad_ones_say_why() {
        assert_eq!(parse_range("3:5:0.5"), Ok(vec![3.0, 3.5, 4.0, 4.5, 5.0]));
        assert_eq!(parse_range("0.1:0.3:0.1"), Ok(vec![0.1, 0.2, 0.3]), "the stop is reached despite round-off");
        assert_eq!(parse_range("1:1:1"), Ok(vec![1.0]));
        assert!(parse_range("5:3:0.5").unwrap_err().to_string().contains("reversed"));
        assert!(parse_range("3:5:0").unwrap_err().to_string().contains("positive"));
        assert!(parse_range("3:5").unwrap_err().to_string().contains("start:stop:step"));
        assert!(parse_range("0:1e9:1").unwrap_err().to_string().contains("more than"));
        assert_eq!(parse_values("1, 2.5,4"), Ok(vec![1.0, 2.5, 4.0]));
        assert!(parse_values("1,,2").unwrap_err().to_string().contains("is not a number"));
        assert!(parse_values("1,nan").is_err());
    }

    #[test]
    fn a_grid_runs_the_first_parameter_slowest_and_shards_split_it_whole() {
        let params = vec![
            ParamSpec { name: "optical_zone_mm".into(), values: vec![3.0, 4.0] },
            ParamSpec { name: "iop_mmhg".into(), values: vec![10.0, 15.0, 20.0] },
        ];
        let sweep = Sweep::new("default", Eye::seed_linear(), Preset::Rk4.plan(), Resolution::Preview, params).unwrap();
        assert_eq!(sweep.case_count(), 6);
        assert_eq!(sweep.case_values(0), vec![3.0, 10.0]);
        assert_eq!(sweep.case_values(2), vec![3.0, 20.0]);
        assert_eq!(sweep.case_values(4), vec![4.0, 15.0]);
        let (eye, plan) = sweep.case(4).unwrap();
        assert_eq!(eye.iop_mmhg, 15.0);
        assert!(
            matches!(plan.incisions[0], crate::plan::Incision::Radial { optical_zone_mm, .. } if optical_zone_mm == 4.0)
        );
        let mut all: Vec<usize> = (1..=4).flat_map(|k| sweep.cases(Some(Shard { k, n: 4 }))).collect();
        all.sort();
        assert_eq!(all, sweep.cases(None), "the shards hold every case once");
        assert_eq!(Shard::parse("2/3"), Ok(Shard { k: 2, n: 3 }));
        for bad in ["0/3", "4/3", "2", "a/b"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn bad_parameters_are_refused_before_anything_is_solved() {
        let sweep = |name: &str, values: Vec<f64>| {
            Sweep::new(
                "default",
                Eye::seed_linear(),
                Preset::Rk4.plan(),
                Resolution::Preview,
                vec![ParamSpec { name: name.into(), values }],
            )
        };
        assert!(sweep("zone", vec![1.0]).unwrap_err().to_string().contains("valid: plan fields"));
        assert!(sweep("arc_deg", vec![30.0]).unwrap_err().to_string().contains("no incision of plan"));
        assert!(
            sweep("depth_fraction", vec![0.5, 1.2])
                .unwrap_err()
                .to_string()
                .contains("--param depth_fraction: depth_fraction = 1.2")
        );
        assert!(sweep("young_mpa", vec![f64::NAN]).is_err());
    }
}
