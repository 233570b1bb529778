//! The parameters a study can vary, by the names the plan and patient files give them: a field of every
//! incision that has it (or of one, `incisions[i].NAME`, counted from 0 as in the file), or one of the eye's.

use crate::cornea::{
    Boundary, EXTENT_RANGE_DEG, Eye, IOP_MMHG_RANGE, LIMBUS_ZONE_RANGE_MM, Material, POISSON_RANGE, Posterior,
    RADIUS_RANGE_MM, ScleraShell, ShellRegion, THICKNESS_RANGE_MM, YOUNG_MPA_RANGE, material_range,
};
use crate::plan::{Incision, Plan};

/// A plan field a study can set, named as in the plan file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanField {
    OpticalZone,
    OuterDiameter,
    Length,
    DepthFraction,
    DepthUm,
    Count,
    Arc,
    Axis,
    Distance,
}

impl PlanField {
    pub const ALL: [PlanField; 9] = [
        PlanField::OpticalZone,
        PlanField::OuterDiameter,
        PlanField::Length,
        PlanField::DepthFraction,
        PlanField::DepthUm,
        PlanField::Count,
        PlanField::Arc,
        PlanField::Axis,
        PlanField::Distance,
    ];

    pub fn name(self) -> &'static str {
        match self {
            PlanField::OpticalZone => "optical_zone_mm",
            PlanField::OuterDiameter => "outer_diameter_mm",
            PlanField::Length => "length_mm",
            PlanField::DepthFraction => "depth_fraction",
            PlanField::DepthUm => "depth_um",
            PlanField::Count => "count",
            PlanField::Arc => "arc_deg",
            PlanField::Axis => "axis_deg",
            PlanField::Distance => "distance_mm",
        }
    }

    /// The axis label of a plot against it.
    pub fn label(self) -> &'static str {
        match self {
            PlanField::OpticalZone => "optical zone (mm)",
            PlanField::OuterDiameter => "outer diameter (mm)",
            PlanField::Length => "incision length (mm)",
            PlanField::DepthFraction => "depth (fraction of thickness)",
            PlanField::DepthUm => "depth (um)",
            PlanField::Count => "number of incisions",
            PlanField::Arc => "arc length (deg)",
            PlanField::Axis => "axis (deg)",
            PlanField::Distance => "distance from the apex (mm)",
        }
    }

    /// Values no incision can have, refused before anything is solved; the plan check refuses the rest
    /// case by case (a cut that reaches the limbus, say), naming the incision.
    fn check(self, v: f64) -> Result<(), ParamError> {
        let ok = match self {
            PlanField::DepthFraction => v > 0.0 && v < 1.0,
            PlanField::Count => (1.0..=64.0).contains(&v) && v.fract() == 0.0,
            PlanField::Axis => true,
            _ => v > 0.0,
        };
        let why = match self {
            PlanField::DepthFraction => "a fraction of the thickness, above 0 and below 1",
            PlanField::Count => "a whole number from 1 to 64",
            PlanField::Axis => "",
            _ => "positive",
        };
        if v.is_finite() && ok { Ok(()) } else { Err(ParamError::NotAllowed { name: self.name(), value: v, why }) }
    }
}

/// An eye field a study can set, named as in the patient file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EyeField {
    Young,
    Poisson,
    Iop,
    /// The patient's age (`Material::at_age`).
    Age,
    CentralThickness,
    /// A parameter of the scleral shell (an eye whose boundary is the sclera).
    Sclera(ScleraField),
    /// A parameter of the cornea's finite-strain model (an eye whose material has it).
    Material(MaterialField),
}

/// A finite-strain model's parameter (`Material`), named as in the patient file's `"material"`; E and nu
/// of the linear and neo-Hookean models are the eye fields `young_mpa` and `poisson`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaterialField {
    C10,
    C01,
    Bulk,
    G,
    K1,
    K2,
    Mu,
    Gamma,
    K1Mpa,
    Kappa,
}

impl MaterialField {
    /// The field's name inside `"material"` and as a study parameter (`material.NAME`).
    fn names(self) -> (&'static str, &'static str) {
        match self {
            MaterialField::C10 => ("c10_mpa", "material.c10_mpa"),
            MaterialField::C01 => ("c01_mpa", "material.c01_mpa"),
            MaterialField::Bulk => ("bulk_mpa", "material.bulk_mpa"),
            MaterialField::G => ("g_mpa", "material.g_mpa"),
            MaterialField::K1 => ("k1", "material.k1"),
            MaterialField::K2 => ("k2", "material.k2"),
            MaterialField::Mu => ("mu_mpa", "material.mu_mpa"),
            MaterialField::Gamma => ("gamma", "material.gamma"),
            MaterialField::K1Mpa => ("k1_mpa", "material.k1_mpa"),
            MaterialField::Kappa => ("kappa", "material.kappa"),
        }
    }
}

/// A scleral shell's parameter (`ScleraShell`), named as in the patient file's `"sclera"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScleraField {
    Radius,
    ThicknessLimbus,
    ThicknessEquator,
    Extent,
    Zone,
    Young,
    Poisson,
    LimbusYoung,
    LimbusPoisson,
}

impl ScleraField {
    /// Name (as `sclera.NAME`), label and allowed range.
    fn describe(self) -> (&'static str, &'static str, (f64, f64)) {
        match self {
            ScleraField::Radius => ("sclera.radius_mm", "scleral radius (mm)", RADIUS_RANGE_MM),
            ScleraField::ThicknessLimbus => {
                ("sclera.thickness_limbus_mm", "scleral thickness at the limbus (mm)", THICKNESS_RANGE_MM)
            }
            ScleraField::ThicknessEquator => {
                ("sclera.thickness_equator_mm", "scleral thickness at the equator (mm)", THICKNESS_RANGE_MM)
            }
            ScleraField::Extent => ("sclera.extent_deg", "scleral extent (deg)", EXTENT_RANGE_DEG),
            ScleraField::Zone => ("sclera.limbus_zone_mm", "limbal zone (mm)", LIMBUS_ZONE_RANGE_MM),
            ScleraField::Young => ("sclera.young_mpa", "sclera's E (MPa)", YOUNG_MPA_RANGE),
            ScleraField::Poisson => ("sclera.poisson", "sclera's Poisson's ratio", POISSON_RANGE),
            ScleraField::LimbusYoung => ("sclera.limbus_young_mpa", "limbus's E (MPa)", YOUNG_MPA_RANGE),
            ScleraField::LimbusPoisson => ("sclera.limbus_poisson", "limbus's Poisson's ratio", POISSON_RANGE),
        }
    }

    /// The shell region and material field of a modulus (None for the geometry).
    fn modulus(self) -> Option<(ShellRegion, &'static str)> {
        match self {
            ScleraField::Young => Some((ShellRegion::Sclera, "young_mpa")),
            ScleraField::Poisson => Some((ShellRegion::Sclera, "poisson")),
            ScleraField::LimbusYoung => Some((ShellRegion::Limbus, "young_mpa")),
            ScleraField::LimbusPoisson => Some((ShellRegion::Limbus, "poisson")),
            _ => None,
        }
    }

    /// The field's value in `shell`; None for the modulus of a region whose model has no E and nu.
    fn get(self, shell: &ScleraShell) -> Option<f64> {
        let mut shell = *shell;
        match self.modulus() {
            Some((region, key)) => shell.region(region).get(key),
            None => self.geometry(&mut shell).map(|v| *v),
        }
    }

    /// Set the field to `v`; false (nothing set) for the modulus of a region whose model has none.
    fn set(self, shell: &mut ScleraShell, v: f64) -> bool {
        match self.modulus() {
            Some((region, key)) => shell.region_mut(region).set(key, v),
            None => self.geometry(shell).map(|slot| *slot = v).is_some(),
        }
    }

    fn geometry(self, shell: &mut ScleraShell) -> Option<&mut f64> {
        match self {
            ScleraField::Radius => Some(&mut shell.radius_mm),
            ScleraField::ThicknessLimbus => Some(&mut shell.thickness_limbus_mm),
            ScleraField::ThicknessEquator => Some(&mut shell.thickness_equator_mm),
            ScleraField::Extent => Some(&mut shell.extent_deg),
            ScleraField::Zone => Some(&mut shell.limbus_zone_mm),
            _ => None,
        }
    }
}

impl EyeField {
    pub const ALL: [EyeField; 24] = [
        EyeField::Young,
        EyeField::Poisson,
        EyeField::Iop,
        EyeField::Age,
        EyeField::CentralThickness,
        EyeField::Sclera(ScleraField::Radius),
        EyeField::Sclera(ScleraField::ThicknessLimbus),
        EyeField::Sclera(ScleraField::ThicknessEquator),
        EyeField::Sclera(ScleraField::Extent),
        EyeField::Sclera(ScleraField::Zone),
        EyeField::Sclera(ScleraField::Young),
        EyeField::Sclera(ScleraField::Poisson),
        EyeField::Sclera(ScleraField::LimbusYoung),
        EyeField::Sclera(ScleraField::LimbusPoisson),
        EyeField::Material(MaterialField::C10),
        EyeField::Material(MaterialField::C01),
        EyeField::Material(MaterialField::Bulk),
        EyeField::Material(MaterialField::G),
        EyeField::Material(MaterialField::K1),
        EyeField::Material(MaterialField::K2),
        EyeField::Material(MaterialField::Mu),
        EyeField::Material(MaterialField::Gamma),
        EyeField::Material(MaterialField::K1Mpa),
        EyeField::Material(MaterialField::Kappa),
    ];

    pub fn name(self) -> &'static str {
        match self {
            EyeField::Young => "young_mpa",
            EyeField::Poisson => "poisson",
            EyeField::Iop => "iop_mmhg",
            EyeField::Age => "age_years",
            EyeField::CentralThickness => "central_mm",
            EyeField::Sclera(f) => f.describe().0,
            EyeField::Material(f) => f.names().1,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            EyeField::Young => "Young's modulus E (MPa)",
            EyeField::Poisson => "Poisson's ratio",
            EyeField::Iop => "IOP (mmHg)",
            EyeField::Age => "age (years)",
            EyeField::CentralThickness => "central thickness (mm)",
            EyeField::Sclera(f) => f.describe().1,
            EyeField::Material(f) => Material::label(f.names().0),
        }
    }

    /// The field's name inside the material (`Material::parameters`), for the fields that belong to it.
    fn material_key(self) -> Option<&'static str> {
        match self {
            EyeField::Young => Some("young_mpa"),
            EyeField::Poisson => Some("poisson"),
            EyeField::Material(m) => Some(m.names().0),
            _ => None,
        }
    }

    fn check(self, v: f64) -> Result<(), ParamError> {
        let (lo, hi) = match self {
            EyeField::Young => YOUNG_MPA_RANGE,
            EyeField::Poisson => POISSON_RANGE,
            EyeField::Iop => IOP_MMHG_RANGE,
            EyeField::Age => crate::tissue::AGE_RANGE_YEARS,
            EyeField::CentralThickness => (0.2, 1.2),
            EyeField::Sclera(f) => f.describe().2,
            EyeField::Material(f) => material_range(f.names().0),
        };
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(ParamError::OutOfRange { name: self.name(), value: v, lo, hi })
        }
    }
}

/// Why a study parameter, or a value of it, is refused: before anything is solved, or by the one case
/// that has the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("unknown parameter `{name}`; valid: {}", valid_names())]
    Unknown { name: String },
    #[error("{name} = {value}: must be {why}")]
    NotAllowed { name: &'static str, value: f64, why: &'static str },
    #[error("{name} = {value} is outside {lo}..{hi}")]
    OutOfRange { name: &'static str, value: f64, lo: f64, hi: f64 },
    #[error(
        "{name} sets the scleral shell, but this eye's boundary is {boundary}: give the patient \"boundary\": \"sclera\""
    )]
    NoShell { name: &'static str, boundary: &'static str },
    #[error("{name} sets a linear or neo-Hookean modulus of the shell, and that region's material is {model}")]
    NoShellModulus { name: &'static str, model: &'static str },
    #[error("{name} is not a parameter of this eye's {model} material (its parameters: {})", own.join(", "))]
    NotInMaterial { name: &'static str, model: &'static str, own: Vec<String> },
    #[error("incisions[{index}]: plan `{plan}` has {count} incisions")]
    NoSuchIncision { index: usize, plan: String, count: usize },
    #[error("incisions[{index}] ({kind}) has no `{field}`")]
    IncisionLacksField { index: usize, kind: &'static str, field: &'static str },
    #[error("no incision of plan `{plan}` has `{field}` (it has: {kinds})")]
    NoIncisionHas { plan: String, field: &'static str, kinds: String },
    /// The value makes the eye's material or shell invalid (a condition between fields), as the patient
    /// file would refuse it.
    #[error("{field}: {why}")]
    Invalid { field: String, why: String },
}

/// What a parameter name sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// A field of every incision that has it, or of the one at `incision` (0-based, as in the file).
    Plan {
        field: PlanField,
        incision: Option<usize>,
    },
    Eye(EyeField),
}

/// Every name a study accepts, for the message that refuses another.
pub fn valid_names() -> String {
    let plan: Vec<&str> = PlanField::ALL.iter().map(|f| f.name()).collect();
    let eye: Vec<&str> = EyeField::ALL.iter().map(|f| f.name()).collect();
    format!(
        "plan fields {} (every incision that has one, or one incision as incisions[i].NAME, i from 0); eye fields {}",
        plan.join(", "),
        eye.join(", ")
    )
}

impl Target {
    /// `optical_zone_mm`, `incisions[1].arc_deg`, `young_mpa`, ...
    pub fn parse(name: &str) -> Result<Target, ParamError> {
        let unknown = || ParamError::Unknown { name: name.to_string() };
        let (incision, field) = match name.strip_prefix("incisions[") {
            Some(rest) => {
                let (index, field) = rest.split_once("].").ok_or_else(unknown)?;
                let i: usize = index.trim().parse().map_err(|_| unknown())?;
                (Some(i), field)
            }
            None => (None, name),
        };
        if let Some(f) = PlanField::ALL.into_iter().find(|f| f.name() == field) {
            return Ok(Target::Plan { field: f, incision });
        }
        match (incision, EyeField::ALL.into_iter().find(|f| f.name() == field)) {
            (None, Some(f)) => Ok(Target::Eye(f)),
            _ => Err(unknown()),
        }
    }

    /// The name `parse` reads back.
    pub fn name(self) -> String {
        match self {
            Target::Plan { field, incision: None } => field.name().to_string(),
            Target::Plan { field, incision: Some(i) } => format!("incisions[{i}].{}", field.name()),
            Target::Eye(f) => f.name().to_string(),
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Target::Plan { field, .. } => field.label(),
            Target::Eye(f) => f.label(),
        }
    }

    /// Refuse a value no case could have.
    pub fn check(self, v: f64) -> Result<(), ParamError> {
        match self {
            Target::Plan { field, .. } => field.check(v),
            Target::Eye(f) => f.check(v),
        }
    }

    /// Check that the plan has what this target sets (before any value is tried).
    pub fn check_applies(self, eye: &Eye, plan: &Plan) -> Result<(), ParamError> {
        let (field, incision) = match self {
            Target::Plan { field, incision } => (field, incision),
            // A shell the eye does not have would change nothing: refused, not swept in vain.
            Target::Eye(f @ EyeField::Sclera(_)) if eye.boundary != Boundary::Sclera => {
                return Err(ParamError::NoShell { name: f.name(), boundary: eye.boundary.name() });
            }
            Target::Eye(f @ EyeField::Sclera(field)) if field.get(&eye.sclera).is_none() => {
                let model = field.modulus().map_or("?", |(r, _)| eye.sclera.region(r).model_name());
                return Err(ParamError::NoShellModulus { name: f.name(), model });
            }
            // A material field the eye's model lacks: refused by name with the model's own fields.
            Target::Eye(f @ (EyeField::Young | EyeField::Poisson | EyeField::Material(_)))
                if Target::Eye(f).current(eye, plan).is_none() =>
            {
                let own: Vec<String> = eye
                    .material
                    .parameters()
                    .iter()
                    .map(|(name, _)| match *name {
                        "young_mpa" | "poisson" => name.to_string(),
                        other => format!("material.{other}"),
                    })
                    .collect();
                return Err(ParamError::NotInMaterial { name: f.name(), model: eye.material.model_name(), own });
            }
            Target::Eye(_) => return Ok(()),
        };
        let has = |inc: &Incision| set_field(inc, field, 1.0).is_some();
        match incision {
            Some(i) => match plan.incisions.get(i) {
                None => {
                    Err(ParamError::NoSuchIncision { index: i, plan: plan.name.clone(), count: plan.incisions.len() })
                }
                Some(inc) if !has(inc) => {
                    Err(ParamError::IncisionLacksField { index: i, kind: inc.kind_name(), field: field.name() })
                }
                Some(_) => Ok(()),
            },
            None if plan.incisions.iter().any(has) => Ok(()),
            None => {
                let kinds: Vec<&str> = plan.incisions.iter().map(|i| i.kind_name()).collect();
                Err(ParamError::NoIncisionHas {
                    plan: plan.name.clone(),
                    field: field.name(),
                    kinds: if kinds.is_empty() { "none".to_string() } else { kinds.join(", ") },
                })
            }
        }
    }

    /// The value this target has in the eye and plan (the first incision that has the field).
    pub fn current(self, eye: &Eye, plan: &Plan) -> Option<f64> {
        match self {
            Target::Plan { field, incision } => plan
                .incisions
                .iter()
                .enumerate()
                .filter(|(i, _)| incision.is_none_or(|only| only == *i))
                .find_map(|(_, inc)| serde_json::to_value(inc).ok()?.get(field.name())?.as_f64()),
            Target::Eye(f) => Some(match f {
                EyeField::Young | EyeField::Poisson | EyeField::Material(_) => {
                    let key = f.material_key()?;
                    return eye.material.get(key);
                }
                EyeField::Iop => eye.iop_mmhg,
                EyeField::Age => eye.age(),
                EyeField::CentralThickness => match eye.posterior {
                    Posterior::ThicknessProfile { central_mm, .. } => central_mm,
                    Posterior::Conic { central_thickness_mm, .. } => central_thickness_mm,
                },
                EyeField::Sclera(f) => return f.get(&eye.sclera),
            }),
        }
    }

    /// Set this target to `v` in a copy of the eye and the plan.
    pub fn apply(self, eye: &mut Eye, plan: &mut Plan, v: f64) -> Result<(), ParamError> {
        self.check(v)?;
        match self {
            Target::Plan { field, incision } => {
                let mut any = false;
                for (i, inc) in plan.incisions.iter_mut().enumerate() {
                    if incision.is_some_and(|only| only != i) {
                        continue;
                    }
                    if let Some(changed) = set_field(inc, field, v) {
                        *inc = changed;
                        any = true;
                    }
                }
                if !any {
                    return self.check_applies(eye, plan);
                }
            }
            Target::Eye(f) => match f {
                EyeField::Young | EyeField::Poisson | EyeField::Material(_) => {
                    self.check_applies(eye, plan)?;
                    if let Some(key) = f.material_key() {
                        eye.material.set(key, v);
                    }
                    // Conditions between fields (C10 + C01 > 0, ...), as the patient file checks them.
                    eye.material
                        .check()
                        .map_err(|(name, why)| ParamError::Invalid { field: format!("material.{name}"), why })?;
                }
                EyeField::Iop => eye.iop_mmhg = v,
                EyeField::Age => eye.age_years = Some(v),
                EyeField::CentralThickness => match &mut eye.posterior {
                    Posterior::ThicknessProfile { central_mm, .. } => *central_mm = v,
                    Posterior::Conic { central_thickness_mm, .. } => *central_thickness_mm = v,
                },
                EyeField::Sclera(field) => {
                    self.check_applies(eye, plan)?;
                    if !field.set(&mut eye.sclera, v) {
                        let model = field.modulus().map_or("?", |(r, _)| eye.sclera.region(r).model_name());
                        return Err(ParamError::NoShellModulus { name: f.name(), model });
                    }
                    eye.sclera
                        .check(eye.limbus_radius_mm())
                        .map_err(|(field, why)| ParamError::Invalid { field, why })?;
                }
            },
        }
        Ok(())
    }
}

/// The incision with `field` set to `v`, through the plan file's own form (so the names are the file's and
/// a depth given the other way round is replaced); None if the incision has no such field.
fn set_field(inc: &Incision, field: PlanField, v: f64) -> Option<Incision> {
    let mut value = serde_json::to_value(inc).ok()?;
    let object = value.as_object_mut()?;
    let number = if field == PlanField::Count {
        serde_json::Value::from(v as u64)
    } else {
        serde_json::Value::from(serde_json::Number::from_f64(v)?)
    };
    let radial = object.get("type").and_then(|t| t.as_str()) == Some("radial");
    match field {
        // Every incision has a depth, given one way or the other.
        PlanField::DepthFraction | PlanField::DepthUm => {
            object.remove("depth_fraction");
            object.remove("depth_um");
        }
        // A radial cut ends at an outer diameter or after a length, whichever is given: setting one replaces
        // the other.
        PlanField::OuterDiameter | PlanField::Length if radial => {
            object.remove("outer_diameter_mm");
            object.remove("length_mm");
        }
        _ if !object.contains_key(field.name()) => return None,
        _ => {}
    }
    object.insert(field.name().to_string(), number);
    serde_json::from_value(value).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Depth, Preset};

    #[test]
    fn names_parse_to_their_targets_and_others_list_the_valid_ones() {
        assert_eq!(
            Target::parse("optical_zone_mm"),
            Ok(Target::Plan { field: PlanField::OpticalZone, incision: None })
        );
        assert_eq!(
            Target::parse("incisions[1].arc_deg"),
            Ok(Target::Plan { field: PlanField::Arc, incision: Some(1) })
        );
        assert_eq!(Target::parse("iop_mmhg"), Ok(Target::Eye(EyeField::Iop)));
        let e = Target::parse("zone").expect_err("unknown").to_string();
        assert!(
            e.contains("unknown parameter `zone`") && e.contains("optical_zone_mm") && e.contains("young_mpa"),
            "{e}"
        );
        assert!(Target::parse("incisions[x].arc_deg").is_err());
        assert!(Target::parse("incisions[0].young_mpa").is_err(), "an eye field is not an incision's");
    }

    #[test]
    fn a_plan_field_is_set_in_every_incision_that_has_it() {
        let (mut eye, mut plan) = (Eye::seed_linear(), Preset::Arcs60.plan());
        Target::parse("arc_deg").unwrap().apply(&mut eye, &mut plan, 75.0).unwrap();
        assert!(plan.incisions.iter().all(|i| matches!(i, Incision::Arcuate { arc_deg, .. } if *arc_deg == 75.0)));
        Target::parse("depth_um").unwrap().apply(&mut eye, &mut plan, 400.0).unwrap();
        assert!(plan.incisions.iter().all(|i| i.depth() == Depth::Micrometres(400.0)));
        let mut rk = Preset::Rk4.plan();
        Target::parse("count").unwrap().apply(&mut eye, &mut rk, 8.0).unwrap();
        assert!(matches!(rk.incisions[0], Incision::Radial { count: 8, .. }));
        let e = Target::parse("arc_deg")
            .unwrap()
            .check_applies(&Eye::seed_linear(), &rk)
            .expect_err("RK has no arcs")
            .to_string();
        assert!(e.contains("no incision of plan") && e.contains("radial"), "{e}");
        assert!(Target::parse("count").unwrap().apply(&mut eye, &mut rk, 2.5).is_err(), "not a whole number");
        assert_eq!(Target::parse("count").unwrap().current(&eye, &rk), Some(8.0));
        assert_eq!(Target::parse("optical_zone_mm").unwrap().current(&eye, &rk), Some(3.0));
        Target::parse("central_mm").unwrap().apply(&mut eye, &mut rk, 0.6).unwrap();
        assert_eq!(Target::parse("central_mm").unwrap().current(&eye, &rk), Some(0.6));
        assert!(matches!(eye.posterior, Posterior::ThicknessProfile { central_mm, .. } if central_mm == 0.6));
        let e = Target::parse("poisson").unwrap().apply(&mut eye, &mut rk, 0.6).expect_err("out of range").to_string();
        assert!(e.contains("poisson = 0.6 is outside"), "{e}");
    }

    #[test]
    fn a_material_field_is_set_where_the_model_has_it_and_refused_by_name_where_not() {
        let plan = Preset::Rk4.plan();
        let mut eye = Eye::seed_linear();
        eye.material = Material::seed_exponential();
        let k1 = Target::parse("material.k1").expect("a name");
        k1.apply(&mut eye, &mut plan.clone(), 250.0).expect("the exponential model has k1");
        assert_eq!(k1.current(&eye, &plan), Some(250.0));
        assert!(matches!(eye.material, Material::Exponential { k1, .. } if k1 == 250.0));
        // young_mpa is no field of the exponential model: refused before solving, naming its own.
        let e =
            Target::parse("young_mpa").unwrap().check_applies(&eye, &plan).expect_err("not this model's").to_string();
        assert!(e.contains("exponential") && e.contains("material.g_mpa") && e.contains("material.k1"), "{e}");
        // A field of another model on a linear eye.
        let linear = Eye::seed_linear();
        let e = Target::parse("material.kappa").unwrap().check_applies(&linear, &plan).expect_err("linear").to_string();
        assert!(e.contains("material.kappa is not a parameter of this eye's linear material"), "{e}");
        assert_eq!(Target::parse("material.kappa").unwrap().current(&linear, &plan), None);
        // Conditions between fields are the patient file's: C10 + C01 must stay positive.
        let mut mr = Eye::seed_linear();
        mr.material = Material::MooneyRivlin { c10_mpa: 0.2, c01_mpa: 0.0, bulk_mpa: 10.0 };
        let e = Target::parse("material.c10_mpa")
            .unwrap()
            .apply(&mut mr, &mut plan.clone(), 0.0)
            .expect_err("C10 + C01 = 0")
            .to_string();
        assert!(e.contains("material.c10_mpa") || e.contains("material.c01_mpa"), "{e}");
        let e = Target::parse("material.kappa")
            .unwrap()
            .apply(&mut eye, &mut plan.clone(), 0.5)
            .expect_err("range")
            .to_string();
        assert!(e.contains("material.kappa = 0.5 is outside"), "{e}");
    }
}
