//! The patient file (JSON): parsing, defaults from the built-in eye, and validation with located errors.

use std::path::Path;
use std::sync::Arc;

use serde::Deserialize;

use super::conic::{Conic, ToricConic};
use super::elevation_grid::ElevationGrid;
use super::eye::{AnteriorShape, Boundary, Eye, IOP_MMHG_RANGE, Posterior, ZernikeSet};
use super::sclera::{ScleraShell, ShellRegion};
use super::surface::Surface;
use super::topography::{MeridianCurvature, ReconstructedSurface};
use super::zernike::{ZernikeTerm, is_valid_nm, osa_index_to_nm};
use crate::error::{Error, InputError, fixed, json_line_of as line_of};
use crate::tissue::Material;

#[derive(Debug, Deserialize)]
struct PatientFile {
    version: u32,
    name: Option<String>,
    anterior: Option<AnteriorSpec>,
    zernike: Option<ZernikeSpec>,
    posterior: Option<PosteriorSpec>,
    thickness: Option<ThicknessSpec>,
    limbus_diameter_mm: Option<f64>,
    /// `{"model": name, field: value, ...}`, read field by field (`material_from`).
    material: Option<serde_json::Map<String, serde_json::Value>>,
    iop_mmhg: Option<f64>,
    boundary: Option<Boundary>,
    sclera: Option<ScleraSpec>,
    reference: Option<crate::tissue::Reference>,
    /// Years (`tissue::AGE_RANGE_YEARS`); absent: the calibration's reference age.
    age_years: Option<f64>,
}

/// The scleral shell (`ScleraShell`); every field optional, defaults from `ScleraShell::default`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScleraSpec {
    radius_mm: Option<f64>,
    thickness_limbus_mm: Option<f64>,
    thickness_equator_mm: Option<f64>,
    extent_deg: Option<f64>,
    limbus_zone_mm: Option<f64>,
    young_mpa: Option<f64>,
    poisson: Option<f64>,
    limbus_young_mpa: Option<f64>,
    limbus_poisson: Option<f64>,
    /// The sclera's material in the cornea's form (`{"model": ..., ...}`), instead of young_mpa / poisson.
    material: Option<serde_json::Map<String, serde_json::Value>>,
    /// The limbal zone's, instead of limbus_young_mpa / limbus_poisson.
    limbus_material: Option<serde_json::Map<String, serde_json::Value>>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
enum AnteriorSpec {
    Conic {
        radius_mm: f64,
        q: Option<f64>,
    },
    Toric {
        flat_radius_mm: f64,
        steep_radius_mm: f64,
        steep_axis_deg: f64,
        q: Option<f64>,
        q_flat: Option<f64>,
        q_steep: Option<f64>,
    },
    Topography {
        file: String,
        format: TopographyFormat,
    },
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum TopographyFormat {
    MeridianCurvature,
    ElevationGrid,
}

#[derive(Debug, Deserialize)]
struct ZernikeSpec {
    radius_mm: f64,
    terms: Vec<ZernikeTermSpec>,
}

#[derive(Debug, Deserialize)]
struct ZernikeTermSpec {
    n: Option<u32>,
    m: Option<i32>,
    /// OSA/ANSI single index, instead of (n, m).
    j: Option<u32>,
    um: f64,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
enum PosteriorSpec {
    Conic { radius_mm: f64, q: Option<f64> },
}

#[derive(Debug, Deserialize)]
struct ThicknessSpec {
    central_mm: Option<f64>,
    peripheral_mm: Option<f64>,
}

struct Checker<'a> {
    file: &'a str,
    text: &'a str,
}

impl Checker<'_> {
    fn err(&self, field: &str, message: impl Into<String>) -> InputError {
        InputError::new(self.file, message).with_line(line_of(self.text, field)).field(field)
    }

    /// A finite number inside [lo, hi] (inclusive unless told otherwise by the message).
    fn range(&self, field: &str, v: f64, (lo, hi): (f64, f64), what: &str) -> Result<f64, InputError> {
        if !v.is_finite() || v < lo || v > hi {
            return Err(self.err(field, format!("{v} is out of range: {what} must lie in [{lo}, {hi}]")));
        }
        Ok(v)
    }
}

/// The material of the patient file's `material` object: its `model` (absent: the region's default's,
/// `default`) with that model's defaults, each given field set and checked; an unknown field or model is
/// an error naming it.
fn material_from(
    c: &Checker<'_>,
    prefix: &str,
    m: &serde_json::Map<String, serde_json::Value>,
    default: Material,
) -> Result<Material, InputError> {
    let model_field = format!("{prefix}.model");
    let model = match m.get("model") {
        None => default.model_name(),
        Some(serde_json::Value::String(s)) => s.as_str(),
        Some(v) => return Err(c.err(&model_field, format!("{v} is not a model name"))),
    };
    let mut material = Material::default_for(model).ok_or_else(|| {
        c.err(&model_field, format!("unknown model \"{model}\": one of {}", Material::MODELS.join(", ")))
    })?;
    for (name, value) in m {
        if name == "model" {
            continue;
        }
        let field = format!("{prefix}.{name}");
        let v = value.as_f64().ok_or_else(|| c.err(&field, format!("{value} is not a number")))?;
        if !material.set(name, v) {
            let known: Vec<&str> = material.parameters().iter().map(|(n, _)| *n).collect();
            return Err(
                c.err(&field, format!("the {model} model has no field {name}: its fields are {}", known.join(", ")))
            );
        }
    }
    material.check().map_err(|(name, why)| c.err(&format!("{prefix}.{name}"), why))?;
    Ok(material)
}

/// A shell region's material: its material object (`sclera.material`, `sclera.limbus_material`), or the
/// linear model of its E and nu (`sclera.young_mpa`, `sclera.limbus_poisson`, ...), each defaulting to
/// `default`'s; the two forms together are refused, since one of them would silently lose.
fn region_material(
    c: &Checker<'_>,
    region: ShellRegion,
    object: Option<&serde_json::Map<String, serde_json::Value>>,
    young_mpa: Option<f64>,
    poisson: Option<f64>,
    default: Material,
) -> Result<Material, InputError> {
    let (e_field, nu_field) = (region.linear_field("young_mpa"), region.linear_field("poisson"));
    let material_field = region.material_field();
    match (object, young_mpa, poisson) {
        (Some(m), None, None) => material_from(c, material_field, m, default),
        (Some(_), ..) => Err(c.err(
            material_field,
            format!("give {material_field} or {e_field} and {nu_field} (a linear material), not both"),
        )),
        (None, e, nu) => {
            let mut m = default;
            for (name, v) in [("young_mpa", e), ("poisson", nu)] {
                if let Some(v) = v {
                    m.set(name, v);
                }
            }
            m.check().map_err(|(name, why)| c.err(&region.field(&m, name), why))?;
            Ok(m)
        }
    }
}

/// Load a patient file; relative topography paths are resolved against the patient file's folder.
pub fn load_patient(path: &Path) -> Result<Eye, Error> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    Ok(parse_patient(&path.display().to_string(), &text, dir)?)
}

/// Parse patient JSON text. `file` names it in errors; `dir` resolves relative topography paths.
pub fn parse_patient(file: &str, text: &str, dir: &Path) -> Result<Eye, InputError> {
    let spec: PatientFile = serde_json::from_str(text).map_err(|e| {
        let line = (e.line() > 0).then_some(e.line());
        InputError::new(file, format!("invalid patient file: {e}")).with_line(line)
    })?;
    let c = Checker { file, text };
    if spec.version != 1 {
        return Err(
            c.err("version", format!("version {} is not supported (this program reads version 1)", spec.version))
        );
    }
    let mut eye = Eye::default_eye();
    eye.name = spec.name.unwrap_or_else(|| {
        Path::new(file).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "patient".into())
    });
    if let Some(d) = spec.limbus_diameter_mm {
        eye.limbus_diameter_mm =
            c.range("limbus_diameter_mm", d, (8.0, 14.0), "the limbus (white-to-white) diameter in mm")?;
    }
    if let Some(a) = spec.anterior {
        eye.anterior.shape = match a {
            AnteriorSpec::Conic { radius_mm, q } => AnteriorShape::Conic(Conic::new(
                c.range("anterior.radius_mm", radius_mm, (5.0, 12.0), "the apical radius in mm")?,
                c.range("anterior.q", q.unwrap_or(0.0), (-2.0, 2.0), "the asphericity Q")?,
            )),
            AnteriorSpec::Toric { flat_radius_mm, steep_radius_mm, steep_axis_deg, q, q_flat, q_steep } => {
                let flat = c.range("anterior.flat_radius_mm", flat_radius_mm, (5.0, 12.0), "the flat radius in mm")?;
                let steep =
                    c.range("anterior.steep_radius_mm", steep_radius_mm, (5.0, 12.0), "the steep radius in mm")?;
                if steep > flat {
                    return Err(c.err(
                        "anterior.steep_radius_mm",
                        format!("the steep radius {steep} mm is larger than the flat radius {flat} mm"),
                    ));
                }
                let q = c.range("anterior.q", q.unwrap_or(0.0), (-2.0, 2.0), "the asphericity Q")?;
                AnteriorShape::Toric(ToricConic {
                    steep_radius_mm: steep,
                    flat_radius_mm: flat,
                    steep_axis_deg: c.range(
                        "anterior.steep_axis_deg",
                        steep_axis_deg,
                        (0.0, 180.0),
                        "the steep axis in degrees",
                    )?,
                    q_steep: c.range("anterior.q_steep", q_steep.unwrap_or(q), (-2.0, 2.0), "the asphericity Q")?,
                    q_flat: c.range("anterior.q_flat", q_flat.unwrap_or(q), (-2.0, 2.0), "the asphericity Q")?,
                })
            }
            AnteriorSpec::Topography { file: topo, format } => load_topography(&c, dir, &topo, format)?,
        };
    }
    if let Some(z) = spec.zernike {
        let radius = c.range("zernike.radius_mm", z.radius_mm, (0.5, 7.0), "the Zernike normalisation radius in mm")?;
        let mut terms = Vec::with_capacity(z.terms.len());
        for t in &z.terms {
            let (n, m) = match (t.n, t.m, t.j) {
                (Some(n), Some(m), None) => (n, m),
                (None, None, Some(j)) => osa_index_to_nm(j),
                _ => return Err(c.err("zernike.terms", "each term needs either `n` and `m`, or the OSA index `j`")),
            };
            if !is_valid_nm(n, m) || n > 20 {
                return Err(c.err(
                    "zernike.terms",
                    format!("(n, m) = ({n}, {m}) is not a Zernike polynomial (need |m| <= n <= 20, n - |m| even)"),
                ));
            }
            let um = c.range("zernike.terms.um", t.um, (-200.0, 200.0), "a coefficient in micrometres")?;
            terms.push(ZernikeTerm { n, m, coefficient_um: um });
        }
        eye.anterior.zernike = Some(ZernikeSet { radius_mm: radius, terms });
    }
    if let Some(t) = &spec.thickness {
        let (mut central, mut peripheral) = (0.55, 0.70);
        if let Some(v) = t.central_mm {
            central = c.range("thickness.central_mm", v, (0.1, 1.5), "the central thickness in mm")?;
        }
        if let Some(v) = t.peripheral_mm {
            peripheral = c.range("thickness.peripheral_mm", v, (0.1, 2.0), "the peripheral thickness in mm")?;
        }
        eye.posterior = Posterior::ThicknessProfile { central_mm: central, peripheral_mm: peripheral };
    }
    if let Some(PosteriorSpec::Conic { radius_mm, q }) = spec.posterior {
        let central = match &eye.posterior {
            Posterior::ThicknessProfile { central_mm, .. } => *central_mm,
            Posterior::Conic { central_thickness_mm, .. } => *central_thickness_mm,
        };
        eye.posterior = Posterior::Conic {
            conic: Conic::new(
                c.range("posterior.radius_mm", radius_mm, (4.0, 12.0), "the posterior apical radius in mm")?,
                c.range("posterior.q", q.unwrap_or(0.0), (-2.0, 2.0), "the posterior asphericity Q")?,
            ),
            central_thickness_mm: central,
        };
    }
    if let Some(m) = spec.material {
        eye.material = material_from(&c, "material", &m, eye.material)?;
    }
    if let Some(p) = spec.iop_mmhg {
        eye.iop_mmhg = c.range("iop_mmhg", p, IOP_MMHG_RANGE, "the intraocular pressure in mmHg")?;
    }
    if let Some(b) = spec.boundary {
        eye.boundary = b;
    }
    if let Some(r) = spec.reference {
        eye.reference = r;
    }
    if let Some(a) = spec.age_years {
        eye.age_years = Some(c.range("age_years", a, crate::tissue::AGE_RANGE_YEARS, "the patient's age in years")?);
    }
    if let Some(sc) = spec.sclera {
        let d = ScleraShell::default();
        eye.sclera = ScleraShell {
            radius_mm: sc.radius_mm.unwrap_or(d.radius_mm),
            thickness_limbus_mm: sc.thickness_limbus_mm.unwrap_or(d.thickness_limbus_mm),
            thickness_equator_mm: sc.thickness_equator_mm.unwrap_or(d.thickness_equator_mm),
            extent_deg: sc.extent_deg.unwrap_or(d.extent_deg),
            limbus_zone_mm: sc.limbus_zone_mm.unwrap_or(d.limbus_zone_mm),
            material: region_material(
                &c,
                ShellRegion::Sclera,
                sc.material.as_ref(),
                sc.young_mpa,
                sc.poisson,
                d.material,
            )?,
            limbus_material: region_material(
                &c,
                ShellRegion::Limbus,
                sc.limbus_material.as_ref(),
                sc.limbus_young_mpa,
                sc.limbus_poisson,
                d.limbus_material,
            )?,
        };
    }
    // Checked with the other boundaries too: a patient file holds no parameter the program cannot use.
    eye.sclera.check(eye.limbus_radius_mm()).map_err(|(field, message)| c.err(&field, message))?;
    validate_geometry(&eye, file, text)?;
    Ok(eye)
}

fn load_topography(
    c: &Checker<'_>,
    dir: &Path,
    topo: &str,
    format: TopographyFormat,
) -> Result<AnteriorShape, InputError> {
    let path = dir.join(topo);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| c.err("anterior.file", format!("cannot read topography file {}: {e}", path.display())))?;
    let name = path.display().to_string();
    Ok(match format {
        TopographyFormat::MeridianCurvature => {
            let data = MeridianCurvature::parse(&name, &text)?;
            let surface = ReconstructedSurface::from_meridians(&name, &data)?;
            AnteriorShape::Topography { surface: Arc::new(surface), source: topo.to_string() }
        }
        TopographyFormat::ElevationGrid => {
            let grid = ElevationGrid::parse(&name, &text)?;
            AnteriorShape::ElevationGrid { surface: Arc::new(grid), source: topo.to_string() }
        }
    })
}

/// Apical radii of curvature (mm) a cornea can have: 96 to 17 D. A conic's radius is held to 5-12 mm; a
/// topography may be steeper (keratoconus) or flatter (after surgery), but beyond these it is a unit error or
/// a broken export, and every number computed from it would be nonsense.
const APICAL_RADIUS_RANGE_MM: (f64, f64) = (3.5, 20.0);

/// Sag (mm into the eye) a cornea can reach inside its limbus: a conic of radius 5 mm at 6 mm from the apex
/// is 3.3 mm deep; in front of the apex it cannot lie by more than a tilted apex allows.
const SAG_RANGE_MM: (f64, f64) = (-0.5, 6.0);

/// Checks that need the assembled eye: the anterior surface covers the limbus, has the sag and the apical
/// curvature of a cornea, and the cornea has a positive thickness everywhere inside it.
pub fn validate_geometry(eye: &Eye, file: &str, text: &str) -> Result<(), InputError> {
    let c = Checker { file, text };
    let apex = eye.anterior.principal_curvatures(0.0, 0.0);
    let (lo, hi) = APICAL_RADIUS_RANGE_MM;
    for k in [apex.k_min, apex.k_max] {
        if !(k.is_finite() && (1.0 / hi..=1.0 / lo).contains(&k)) {
            let radius = match k {
                k if !k.is_finite() => "is undefined (its curvature is not a finite number)".to_string(),
                k if k.abs() < 1e-12 => "is infinite (the surface is flat there)".to_string(),
                k => format!("is {} mm", fixed(1.0 / k, 3)),
            };
            return Err(c.err(
                "anterior",
                format!(
                    "the anterior surface's radius of curvature at the apex {radius}; a cornea's lies between {lo} and {hi} mm (96 to 17 D): check the file's values and units"
                ),
            ));
        }
    }
    let rl = eye.limbus_radius_mm();
    let extent = eye.anterior.extent_radius_mm();
    if extent + 1e-9 < rl {
        return Err(c.err(
            "anterior",
            format!(
                "the anterior surface is defined out to r = {extent:.3} mm but the limbus is at r = {rl:.3} mm: give data out to the limbus or a smaller limbus_diameter_mm"
            ),
        ));
    }
    for i in 0..=24 {
        let r = rl * i as f64 / 24.0;
        for k in 0..16 {
            let phi = (k as f64 * 22.5).to_radians();
            let (x, y) = (r * phi.cos(), r * phi.sin());
            let d = eye.anterior.sag(x, y);
            if ![d.s, d.sx, d.sy, d.sxx, d.sxy, d.syy].iter().all(|v| v.is_finite()) {
                return Err(c.err("anterior", format!("the anterior surface is undefined at ({x:.2}, {y:.2}) mm")));
            }
            let (lo, hi) = SAG_RANGE_MM;
            if !(lo..=hi).contains(&d.s) {
                return Err(c.err(
                    "anterior",
                    format!(
                        "the anterior surface lies {} mm behind the apex at ({x:.2}, {y:.2}) mm; inside the limbus a cornea's sag lies between {lo} and {hi} mm",
                        fixed(d.s, 2)
                    ),
                ));
            }
            let (_, t) = eye.posterior_below(x, y);
            if !(t.is_finite() && t > 0.05) {
                let field = if matches!(eye.posterior, Posterior::Conic { .. }) { "posterior" } else { "thickness" };
                return Err(c.err(
                    field,
                    format!("the cornea would be {t:.3} mm thick at ({x:.2}, {y:.2}) mm; it must be thicker than 0.05 mm everywhere inside the limbus"),
                ));
            }
        }
    }
    Ok(())
}

/// `base` with its anterior surface replaced by a topography file (meridian-curvature CSV, else elevation-grid
/// CSV, told apart by their headers), checked like a patient file's topography.
pub fn eye_with_topography(base: &Eye, path: &Path) -> Result<Eye, Error> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    let name = path.display().to_string();
    let shape = match MeridianCurvature::parse(&name, &text) {
        Ok(data) => {
            let surface = ReconstructedSurface::from_meridians(&name, &data)?;
            AnteriorShape::Topography { surface: Arc::new(surface), source: name.clone() }
        }
        Err(meridian_error) => match ElevationGrid::parse(&name, &text) {
            Ok(grid) => AnteriorShape::ElevationGrid { surface: Arc::new(grid), source: name.clone() },
            // Report the error of the format the file looks like it was meant to be.
            Err(grid_error) => {
                let looks_like_grid =
                    text.lines().find(|l| !l.trim().is_empty() && !l.starts_with('#')).is_some_and(|l| {
                        l.to_ascii_lowercase().contains("y_mm") || l.to_ascii_lowercase().contains("x_mm")
                    });
                return Err(if looks_like_grid { grid_error } else { meridian_error }.into());
            }
        },
    };
    let mut eye = base.clone();
    eye.anterior = super::eye::Anterior { shape, zernike: None };
    eye.name =
        format!("{} (topography {})", base.name, path.file_name().map(|f| f.to_string_lossy()).unwrap_or_default());
    validate_geometry(&eye, &name, &text)?;
    Ok(eye)
}
