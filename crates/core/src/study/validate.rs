//! Predictions against published tables: the literature file's incision cases (cadaver eyes measured at
//! once, clinical series at follow-up), each point simulated on each model asked for, with whether the
//! prediction lies within the published spread and, for cases with several points, whether the trend
//! does. The file's calibration entries are what the tissue was fitted to (`study::calibrate`), never its
//! cases.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::params::{ParamError, Target};
use super::{Outcome, SimulationError, SimulationOptions, simulate};
use crate::cornea::{Eye, Material, Reference};
use crate::error::InputError;
use crate::plan::{Plan, parse_plan};

/// The literature file shipped with the program (a copy of the published data, with its sources).
pub const BUILT_IN: &str = include_str!("../../../../assets/validation/literature.json");

/// The band a prediction must fall in where the source gives no spread: 30 % of the published value, with
/// its sign.
pub const DEFAULT_BAND: f64 = 0.3;

/// What a case measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CaseKind {
    /// Cadaver eyes measured right after the cuts: the model's immediate mechanical response.
    CadaverImmediate,
    /// Patients at follow-up, wound healing included: compared by trend only until the follow-up
    /// prediction exists.
    Clinical,
}

/// The program output a case compares (the literature file's `measure`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// The mean of the keratometric changes at 1.5 mm on the two principal meridians (D).
    KeratometricMeanD,
    CentralChangeD,
    /// The induced cylinder's magnitude (D).
    InducedCylinderD,
    CouplingRatio,
}

impl Measure {
    pub fn name(self) -> &'static str {
        match self {
            Measure::KeratometricMeanD => "keratometric_mean_d",
            Measure::CentralChangeD => "central_change_d",
            Measure::InducedCylinderD => "induced_cylinder_d",
            Measure::CouplingRatio => "coupling_ratio",
        }
    }

    /// Its value in a simulation's outcome; None where the outcome has none (a coupling ratio without
    /// astigmatic cuts).
    pub fn of(self, o: &Outcome) -> Option<f64> {
        Some(match self {
            Measure::KeratometricMeanD => 0.5 * (o.keratometric_change_d.horizontal + o.keratometric_change_d.vertical),
            Measure::CentralChangeD => o.central_change_d,
            Measure::InducedCylinderD => o.induced_cylinder_d,
            Measure::CouplingRatio => o.coupling_ratio?,
        })
    }
}

/// One case as the file spells it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseSpec {
    id: String,
    kind: CaseKind,
    source: String,
    n: Option<u32>,
    #[serde(default)]
    patient: serde_json::Map<String, serde_json::Value>,
    plan: Option<serde_json::Value>,
    plan_template: Option<serde_json::Map<String, serde_json::Value>>,
    vary: Option<String>,
    points: Option<Vec<serde_json::Map<String, serde_json::Value>>>,
    measure: Measure,
    value: Option<f64>,
    sd: Option<f64>,
    spread: Option<String>,
    notes: Option<String>,
    confidence: Option<String>,
}

#[derive(Debug, Deserialize)]
struct LiteratureSpec {
    version: u32,
    about: Option<String>,
    cases: Vec<serde_json::Value>,
}

/// One published point: the plan it was measured with, its value and spread.
#[derive(Debug, Clone)]
pub struct Point {
    /// The varied parameter's value (`Case::vary`), None for a single-point case.
    pub x: Option<f64>,
    pub plan: Plan,
    pub value: f64,
    pub sd: Option<f64>,
}

impl Point {
    /// The band a prediction must lie in: value +- sd where given, else `DEFAULT_BAND` of the value.
    pub fn band(&self) -> (f64, f64) {
        let half = self.sd.unwrap_or(DEFAULT_BAND * self.value.abs());
        (self.value - half, self.value + half)
    }
}

/// One published case.
#[derive(Debug, Clone)]
pub struct Case {
    pub id: String,
    pub kind: CaseKind,
    pub source: String,
    pub n: Option<u32>,
    /// Eye fields the case sets (study parameter names: `iop_mmhg`, `age_years`, ...), with their values.
    pub patient: Vec<(Target, f64)>,
    pub vary: Option<String>,
    pub points: Vec<Point>,
    pub measure: Measure,
    /// What the file says about the spread, the notes and the assumptions.
    pub spread: Option<String>,
    pub notes: Option<String>,
    pub confidence: Option<String>,
}

/// A literature file's cases.
#[derive(Debug, Clone)]
pub struct Literature {
    pub about: Option<String>,
    pub cases: Vec<Case>,
}

/// Read a literature file (`file` names it in errors); a malformed case is refused naming the case and
/// its field.
pub fn parse_literature(file: &str, text: &str) -> Result<Literature, InputError> {
    let spec: LiteratureSpec = serde_json::from_str(text).map_err(|e| {
        InputError::new(file, format!("invalid literature file: {e}")).with_line((e.line() > 0).then_some(e.line()))
    })?;
    if spec.version != 1 {
        return Err(InputError::new(file, format!("version {} is not supported (this program reads 1)", spec.version)));
    }
    let mut cases = Vec::with_capacity(spec.cases.len());
    for (i, value) in spec.cases.into_iter().enumerate() {
        let id = value.get("id").and_then(|v| v.as_str()).map_or_else(|| format!("cases[{i}]"), str::to_string);
        let at = |field: &str, message: String| InputError::new(file, message).field(format!("{id}.{field}"));
        let case: CaseSpec = serde_json::from_value(value).map_err(|e| at("", format!("case `{id}`: {e}")))?;
        cases.push(case_of(case, &at)?);
    }
    Ok(Literature { about: spec.about, cases })
}

fn case_of(c: CaseSpec, at: &dyn Fn(&str, String) -> InputError) -> Result<Case, InputError> {
    let mut patient = Vec::new();
    for (name, v) in &c.patient {
        let target = Target::parse(name).map_err(|e| at(&format!("patient.{name}"), e.to_string()))?;
        let Target::Eye(_) = target else {
            return Err(at(&format!("patient.{name}"), format!("`{name}` is not a patient field")));
        };
        let v = v.as_f64().ok_or_else(|| at(&format!("patient.{name}"), format!("`{name}` must be a number")))?;
        patient.push((target, v));
    }
    let finite = |field: &str, v: f64| {
        if v.is_finite() { Ok(v) } else { Err(at(field, format!("{v} is not a finite number"))) }
    };
    let points = match (&c.plan, &c.plan_template, &c.points) {
        (Some(plan), None, None) => {
            let value =
                finite("value", c.value.ok_or_else(|| at("value", "a single-plan case gives its value".into()))?)?;
            let plan = parse_plan(&c.id, &plan.to_string()).map_err(|e| at("plan", e.to_string()))?;
            vec![Point { x: None, plan, value, sd: c.sd }]
        }
        (None, Some(template), Some(points)) => {
            let vary =
                c.vary.as_deref().ok_or_else(|| at("vary", "a template case names the field it varies".into()))?;
            let mut out = Vec::with_capacity(points.len());
            for (k, p) in points.iter().enumerate() {
                let field = |name: &str| format!("points[{k}].{name}");
                let number = |name: &str| {
                    p.get(name)
                        .and_then(|v| v.as_f64())
                        .ok_or_else(|| at(&field(name), format!("point {k} gives no number `{name}`")))
                };
                let (x, value) = (finite(&field(vary), number(vary)?)?, finite(&field("value"), number("value")?)?);
                let mut incision = template.clone();
                incision.insert(vary.to_string(), serde_json::json!(x));
                let plan = serde_json::json!({
                    "version": 1,
                    "name": format!("{} {vary} {x}", c.id),
                    "incisions": [serde_json::Value::Object(incision)],
                });
                let plan = parse_plan(&c.id, &plan.to_string()).map_err(|e| at(&field("plan"), e.to_string()))?;
                out.push(Point { x: Some(x), plan, value, sd: p.get("sd").and_then(|v| v.as_f64()) });
            }
            if out.is_empty() {
                return Err(at("points", "a template case has at least one point".into()));
            }
            out
        }
        _ => {
            return Err(at(
                "plan",
                "a case gives either `plan` and `value`, or `plan_template`, `vary` and `points`".into(),
            ));
        }
    };
    Ok(Case {
        id: c.id,
        kind: c.kind,
        source: c.source,
        n: c.n,
        patient,
        vary: c.vary,
        points,
        measure: c.measure,
        spread: c.spread,
        notes: c.notes,
        confidence: c.confidence,
    })
}

/// A model a validation runs: the patient's own, the seed's linear cornea as measured, or a finite-strain
/// law with its calibrated defaults from the stress-free shape.
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// The patient's own material and reference (for the default eye: the calibrated Demiray law from the
    /// stress-free shape).
    Patient,
    /// The seed's cornea on the patient's geometry: linear, E 3 MPa, nu 0.45, from the measured shape.
    SeedLinear,
    /// `Material::default_for(name)` (calibrated to inflation data), from the stress-free reference.
    Calibrated(&'static str),
}

impl Model {
    /// The names `parse` takes: `patient`, `linear` and the finite-strain laws (the calibrated ones; the
    /// lamellar law, linear and not calibrated, is validated as a patient's, `--patient P --models patient`).
    pub fn names() -> Vec<&'static str> {
        ["patient", "linear"].into_iter().chain(Self::calibrated()).collect()
    }

    fn calibrated() -> impl Iterator<Item = &'static str> {
        Material::MODELS.into_iter().filter(|m| Material::default_for(m).is_some_and(|l| !l.is_linear()))
    }

    /// `patient`, `linear` (the seed's cornea) or a finite-strain law's name.
    pub fn parse(name: &str) -> Option<Model> {
        match name {
            "patient" => Some(Model::Patient),
            "linear" => Some(Model::SeedLinear),
            _ => Self::calibrated().find(|m| *m == name).map(Model::Calibrated),
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Model::Patient => "patient",
            Model::SeedLinear => "linear",
            Model::Calibrated(m) => m,
        }
    }

    /// The eye this model solves, from the patient's.
    pub fn eye(&self, patient: &Eye) -> Eye {
        match self {
            Model::Patient => patient.clone(),
            Model::SeedLinear => {
                Eye { material: Material::SEED_LINEAR, reference: Reference::AsMeasured, ..patient.clone() }
            }
            Model::Calibrated(m) => Eye {
                material: Material::default_for(m).unwrap_or(patient.material),
                reference: Reference::StressFree,
                ..patient.clone()
            },
        }
    }
}

/// One model's prediction of one point.
#[derive(Debug, Clone, Serialize)]
pub struct Prediction {
    pub model: String,
    /// None where the simulation failed (`error` says why) or the outcome has no such measure.
    pub value: Option<f64>,
    /// Whether it lies within the point's band; None for clinical cases (compared by trend only) and
    /// where there is no value.
    pub within: Option<bool>,
    pub error: Option<String>,
    /// What the prediction was computed from (`ComputedFrom::label`).
    pub computed_from: Option<String>,
}

/// One published point against each model.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub case: String,
    pub source: String,
    pub kind: CaseKind,
    pub measure: Measure,
    pub vary: Option<String>,
    pub x: Option<f64>,
    pub published: f64,
    pub band: (f64, f64),
    pub predictions: Vec<Prediction>,
}

/// A case's trend, the ratio of its first point to its last, published and per model.
#[derive(Debug, Clone, Serialize)]
pub struct Trend {
    pub case: String,
    pub published_ratio: f64,
    pub band: (f64, f64),
    /// Each model's, in the order of `Validation::models`.
    pub models: Vec<TrendPrediction>,
}

/// One model's trend of a case.
#[derive(Debug, Clone, Serialize)]
pub struct TrendPrediction {
    pub model: String,
    /// First point over last; None where a point has no prediction.
    pub ratio: Option<f64>,
    /// Whether the ratio is within the trend's band; None without a ratio.
    pub within: Option<bool>,
}

/// The whole comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Validation {
    pub models: Vec<String>,
    pub mesh: String,
    pub rows: Vec<Row>,
    pub trends: Vec<Trend>,
    /// What the reader must know (clinical cases by trend only, assumptions of the file).
    pub notes: Vec<String>,
}

/// A case's patient fields do not apply to the patient's eye (a shell field on an eye without one).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("case {case}: {source}")]
pub struct ValidateError {
    pub case: String,
    pub source: ParamError,
}

/// Run every point of every case on each model, in parallel; `progress` hears of each finished
/// simulation (done, of how many).
pub fn validate(
    literature: &Literature,
    patient: &Eye,
    models: &[Model],
    options: &SimulationOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Validation, ValidateError> {
    let mut jobs = Vec::new();
    for (c, case) in literature.cases.iter().enumerate() {
        let mut eye = patient.clone();
        let mut plan = Plan::empty("patient fields");
        for (target, v) in &case.patient {
            target.apply(&mut eye, &mut plan, *v).map_err(|source| ValidateError { case: case.id.clone(), source })?;
        }
        for (p, _) in case.points.iter().enumerate() {
            for model in models {
                jobs.push((c, p, model.eye(&eye)));
            }
        }
    }
    let done = AtomicUsize::new(0);
    let results: Vec<Result<Outcome, SimulationError>> = jobs
        .par_iter()
        .map(|(c, p, eye)| {
            let r = simulate(eye, &literature.cases[*c].points[*p].plan, options, None);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, jobs.len());
            r
        })
        .collect();
    let mut rows = Vec::new();
    let mut k = 0;
    for case in &literature.cases {
        for point in &case.points {
            let predictions = models
                .iter()
                .map(|model| {
                    let r = &results[k];
                    k += 1;
                    let value = r.as_ref().ok().and_then(|o| case.measure.of(o));
                    let (lo, hi) = point.band();
                    Prediction {
                        model: model.name().to_string(),
                        value,
                        within: value.filter(|_| case.kind == CaseKind::CadaverImmediate).map(|v| v >= lo && v <= hi),
                        error: r.as_ref().err().map(|e| e.to_string()),
                        computed_from: r.as_ref().ok().map(|o| o.computed_from.label()),
                    }
                })
                .collect();
            rows.push(Row {
                case: case.id.clone(),
                source: case.source.clone(),
                kind: case.kind,
                measure: case.measure,
                vary: case.vary.clone(),
                x: point.x,
                published: point.value,
                band: point.band(),
                predictions,
            });
        }
    }
    let trends = literature.cases.iter().filter_map(|case| trend(case, &rows, models)).collect();
    let mut notes = vec![
        "cadaver-immediate cases compare the model's immediate mechanical response with each point's spread (the sd \
         where given, else 30 % of the value with its sign); clinical cases are at follow-up, wound healing \
         included, so they are compared by their trend (first point over last) only, until the program predicts \
         the follow-up"
            .to_string(),
    ];
    notes.extend(literature.cases.iter().filter_map(|c| c.confidence.as_ref().map(|a| format!("{}: {a}", c.id))));
    Ok(Validation {
        models: models.iter().map(|m| m.name().to_string()).collect(),
        mesh: format!("{:?}", options.mesh.resolution),
        rows,
        trends,
        notes,
    })
}

/// The trend of a case with several points: first over last, within 30 % of the published ratio.
fn trend(case: &Case, rows: &[Row], models: &[Model]) -> Option<Trend> {
    let mine: Vec<&Row> = rows.iter().filter(|r| r.case == case.id).collect();
    let (first, last) = (mine.first()?, mine.last()?);
    if mine.len() < 2 || last.published == 0.0 {
        return None;
    }
    let published_ratio = first.published / last.published;
    let half = DEFAULT_BAND * published_ratio.abs();
    let band = (published_ratio - half, published_ratio + half);
    let models = models
        .iter()
        .enumerate()
        .map(|(m, model)| {
            let ratio = match (first.predictions[m].value, last.predictions[m].value) {
                (Some(a), Some(b)) if b != 0.0 => Some(a / b),
                _ => None,
            };
            TrendPrediction {
                model: model.name().to_string(),
                ratio,
                within: ratio.map(|r| r >= band.0 && r <= band.1),
            }
        })
        .collect();
    Some(Trend { case: case.id.clone(), published_ratio, band, models })
}

impl Validation {
    /// The table as text: one row per point, the published value and band, each model's prediction
    /// (`*` within the band), then the trends.
    pub fn to_text(&self) -> String {
        let mut s = format!("{:<26} {:<17} {:<20} {:>9} {:>17}", "case", "kind", "point", "published", "band");
        for m in &self.models {
            s.push_str(&format!(" {m:>12}"));
        }
        s.push('\n');
        for r in &self.rows {
            let point = match (&r.vary, r.x) {
                (Some(v), Some(x)) => format!("{} {x}", v.trim_end_matches("_mm")),
                _ => r.measure.name().to_string(),
            };
            let kind = match r.kind {
                CaseKind::CadaverImmediate => "cadaver, at once",
                CaseKind::Clinical => "clinical, trend",
            };
            s.push_str(&format!(
                "{:<26} {kind:<17} {point:<20} {:>9.2} {:>17}",
                r.case,
                r.published,
                format!("[{:.2}, {:.2}]", r.band.0, r.band.1)
            ));
            for p in &r.predictions {
                let mark = match p.within {
                    Some(true) => "*",
                    Some(false) => " ",
                    None => "~",
                };
                s.push_str(&match p.value {
                    Some(v) => format!(" {v:>11.2}{mark}"),
                    None => format!(" {:>12}", "failed"),
                });
            }
            s.push('\n');
        }
        s.push_str("\ntrends (first point over last):\n");
        for t in &self.trends {
            s.push_str(&format!(
                "{:<26} published {:.2} [{:.2}, {:.2}]",
                t.case, t.published_ratio, t.band.0, t.band.1
            ));
            for p in &t.models {
                let mark = if p.within == Some(true) { "*" } else { " " };
                s.push_str(&match p.ratio {
                    Some(r) => format!("  {} {r:.2}{mark}", p.model),
                    None => format!("  {} -", p.model),
                });
            }
            s.push('\n');
        }
        s.push_str("\n* within the band; ~ clinical at follow-up: compared by trend only\n");
        s
    }

    /// How many cadaver points each model has within the band, of how many.
    pub fn within_counts(&self) -> Vec<(String, usize, usize)> {
        self.models
            .iter()
            .enumerate()
            .map(|(m, name)| {
                let judged = self.rows.iter().filter_map(|r| r.predictions[m].within);
                let (mut yes, mut all) = (0, 0);
                for w in judged {
                    all += 1;
                    yes += usize::from(w);
                }
                (name.clone(), yes, all)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_file_reads_every_case_with_its_points() {
        let lit = parse_literature("built-in", BUILT_IN).expect("the shipped file reads");
        let ids: Vec<&str> = lit.cases.iter().map(|c| c.id.as_str()).collect();
        assert_eq!(ids, ["salz-1985-rk8", "hexagon-closed-cadaver", "arc-t-coupling", "lri-paralimbal-series"]);
        let salz = &lit.cases[0];
        assert_eq!(salz.points.len(), 4);
        assert_eq!(salz.points[0].x, Some(3.0));
        assert_eq!(salz.points[3].value, -2.29);
        assert_eq!(salz.measure, Measure::KeratometricMeanD);
        assert_eq!(lit.cases[1].points[0].band(), (10.3 - 4.23, 10.3 + 4.23));
        let (lo, hi) = salz.points[0].band();
        assert!((lo + 9.06 * 1.3).abs() < 1e-12 && (hi + 9.06 * 0.7).abs() < 1e-12);
    }

    #[test]
    fn a_malformed_case_is_refused_naming_the_case_and_field() {
        let text = BUILT_IN.replacen("\"optical_zone_mm\": 4.0", "\"optical_zone_mm\": \"four\"", 1);
        let err = parse_literature("mine.json", &text).expect_err("a text zone").to_string();
        assert!(err.contains("salz-1985-rk8.points[1].optical_zone_mm"), "{err}");
        let text = BUILT_IN.replacen("\"iop_mmhg\": 15.0", "\"iop_mmgh\": 15.0", 1);
        let err = parse_literature("mine.json", &text).expect_err("a misspelt field").to_string();
        assert!(err.contains("salz-1985-rk8.patient.iop_mmgh") && err.contains("unknown parameter"), "{err}");
        let text = BUILT_IN.replacen("\"measure\": \"coupling_ratio\"", "\"measure\": \"coupling\"", 1);
        let err = parse_literature("mine.json", &text).expect_err("an unknown measure").to_string();
        assert!(err.contains("arc-t-coupling") && err.contains("coupling"), "{err}");
    }
}
