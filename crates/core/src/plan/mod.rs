//! Incision plans: incision types, their curves on the anterior surface, validation, and the plan file.

mod file;
mod geometry;
mod presets;

pub use file::{load_plan, parse_plan, plan_to_json};
pub use geometry::{CutPath, Outline, point_segment_distance, point_segment_distance_squared, segments_intersect};
pub use presets::Preset;

use serde::{Deserialize, Serialize};

use crate::cornea::Eye;
use crate::error::{InputError, fixed};

/// How deep an incision goes. In the plan file it is one of the fields `depth_fraction` or `depth_um`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "DepthFields", into = "DepthFields")]
pub enum Depth {
    /// A fraction of the local thickness, measured along the anterior normal.
    Fraction(f64),
    /// Micrometres, converted with the thinnest point of the incision's path (so no point of the cut is
    /// deeper than asked).
    Micrometres(f64),
}

impl Depth {
    pub fn fraction(f: f64) -> Self {
        Depth::Fraction(f)
    }
}

/// The depth as the plan file writes it: exactly one of two fields.
#[derive(Serialize, Deserialize)]
struct DepthFields {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    depth_fraction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    depth_um: Option<f64>,
}

impl TryFrom<DepthFields> for Depth {
    type Error = &'static str;
    fn try_from(d: DepthFields) -> Result<Self, Self::Error> {
        match (d.depth_fraction, d.depth_um) {
            (Some(f), None) => Ok(Depth::Fraction(f)),
            (None, Some(um)) => Ok(Depth::Micrometres(um)),
            (Some(_), Some(_)) => Err("an incision gives either depth_fraction or depth_um, not both"),
            (None, None) => Err("an incision gives its depth: depth_fraction (0.05-0.99) or depth_um"),
        }
    }
}

impl From<Depth> for DepthFields {
    fn from(d: Depth) -> Self {
        match d {
            Depth::Fraction(f) => DepthFields { depth_fraction: Some(f), depth_um: None },
            Depth::Micrometres(um) => DepthFields { depth_fraction: None, depth_um: Some(um) },
        }
    }
}

/// One incision as the surgeon specifies it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum Incision {
    /// Radial keratotomy: `count` cuts from the optical zone outwards, the first on `axis_deg`.
    Radial {
        count: u32,
        optical_zone_mm: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        outer_diameter_mm: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        length_mm: Option<f64>,
        #[serde(default)]
        axis_deg: f64,
        #[serde(flatten)]
        depth: Depth,
    },
    /// Arcuate keratotomy / limbal relaxing incision on the circle of diameter `optical_zone_mm`.
    Arcuate {
        optical_zone_mm: f64,
        arc_deg: f64,
        axis_deg: f64,
        #[serde(default)]
        paired: bool,
        #[serde(flatten)]
        depth: Depth,
    },
    /// A straight transverse cut perpendicular to the meridian `axis_deg`, its middle `distance_mm` from the
    /// apex on that meridian (Ruiz, Arciniegas T-cuts).
    Transverse {
        length_mm: f64,
        distance_mm: f64,
        axis_deg: f64,
        #[serde(default)]
        paired: bool,
        #[serde(flatten)]
        depth: Depth,
    },
    /// Any open polyline (mouse-drawn incisions end up here).
    Polyline {
        points_mm: Vec<[f64; 2]>,
        #[serde(flatten)]
        depth: Depth,
    },
}

impl Incision {
    pub fn kind_name(&self) -> &'static str {
        match self {
            Incision::Radial { .. } => "radial",
            Incision::Arcuate { .. } => "arcuate",
            Incision::Transverse { .. } => "transverse",
            Incision::Polyline { .. } => "polyline",
        }
    }

    pub fn depth(&self) -> Depth {
        match self {
            Incision::Radial { depth, .. }
            | Incision::Arcuate { depth, .. }
            | Incision::Transverse { depth, .. }
            | Incision::Polyline { depth, .. } => *depth,
        }
    }

    /// The curves this incision cuts along (before validation against an eye).
    pub fn paths(&self) -> Result<Vec<CutPath>, ShapeError> {
        let finite =
            |v: f64, field: &'static str| if v.is_finite() { Ok(v) } else { Err(ShapeError::NotFinite(field)) };
        // A turn either way is as far as an axis needs to go; beyond about 1e15 deg a double has no
        // fraction of a degree left, so an axis of 1e300 was a meaningless, accepted direction.
        let axis = |v: f64| match finite(v, "axis_deg")? {
            v if v.abs() <= 360.0 => Ok(v),
            v => Err(ShapeError::Axis(v)),
        };
        let zone = |v: f64| match finite(v, "optical_zone_mm")? {
            v if v > 0.0 => Ok(v),
            v => Err(ShapeError::OpticalZone(v)),
        };
        Ok(match *self {
            Incision::Radial { count, optical_zone_mm, outer_diameter_mm, length_mm, axis_deg, .. } => {
                if !(1..=64).contains(&count) {
                    return Err(ShapeError::Count(count));
                }
                let r0 = 0.5 * zone(optical_zone_mm)?;
                let r1 = match (outer_diameter_mm, length_mm) {
                    (Some(d), None) => 0.5 * finite(d, "outer_diameter_mm")?,
                    (None, Some(l)) => r0 + finite(l, "length_mm")?,
                    (Some(_), Some(_)) => return Err(ShapeError::BothEnds),
                    (None, None) => return Err(ShapeError::NoEnd),
                };
                axis(axis_deg)?;
                if r1 <= r0 {
                    return Err(ShapeError::RadialLength { from_mm: r0, to_mm: r1 });
                }
                (0..count)
                    .map(|k| {
                        let a = (axis_deg + 360.0 * f64::from(k) / f64::from(count)).to_radians();
                        CutPath::Polyline(vec![[r0 * a.cos(), r0 * a.sin()], [r1 * a.cos(), r1 * a.sin()]])
                    })
                    .collect()
            }
            Incision::Arcuate { optical_zone_mm, arc_deg, axis_deg, paired, .. } => {
                let radius = 0.5 * zone(optical_zone_mm)?;
                axis(axis_deg)?;
                let max = if paired { 180.0 } else { 359.0 };
                if !(arc_deg > 0.0 && arc_deg < max) {
                    return Err(ShapeError::Arc { arc_deg, max, paired });
                }
                let mut out = vec![CutPath::Arc { radius, centre_deg: axis_deg, arc_deg }];
                if paired {
                    out.push(CutPath::Arc { radius, centre_deg: axis_deg + 180.0, arc_deg });
                }
                out
            }
            Incision::Transverse { length_mm, distance_mm, axis_deg, paired, .. } => {
                let l = finite(length_mm, "length_mm")?;
                let d = finite(distance_mm, "distance_mm")?;
                axis(axis_deg)?;
                if l <= 0.0 {
                    return Err(ShapeError::TransverseLength(l));
                }
                let one = |deg: f64| {
                    let (s, c) = deg.to_radians().sin_cos();
                    let (mx, my) = (d * c, d * s);
                    let (tx, ty) = (-s * 0.5 * l, c * 0.5 * l);
                    CutPath::Polyline(vec![[mx - tx, my - ty], [mx + tx, my + ty]])
                };
                let mut out = vec![one(axis_deg)];
                if paired {
                    out.push(one(axis_deg + 180.0));
                }
                out
            }
            Incision::Polyline { ref points_mm, .. } => {
                if points_mm.len() < 2 {
                    return Err(ShapeError::TooFewPoints(points_mm.len()));
                }
                if points_mm.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(ShapeError::NotFinite("points_mm"));
                }
                let mut points = points_mm.clone();
                let (first, last) = (points[0], points[points.len() - 1]);
                let gap = (last[0] - first[0]).hypot(last[1] - first[1]);
                if gap <= CLOSE_MM && points.len() > 2 {
                    // A loop: it ends exactly where it starts (a ring, no tips).
                    if points.len() < 4 {
                        return Err(ShapeError::TooFewCorners);
                    }
                    let n = points.len();
                    points[n - 1] = first;
                } else if gap < MIN_CUT_GAP_MM && points.len() > 3 {
                    return Err(ShapeError::NearlyClosed { gap_um: gap * 1e3 });
                }
                vec![CutPath::Polyline(points)]
            }
        })
    }
}

/// Why an incision's own fields make no curve (before it is checked against an eye).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    #[error("{0} is not a finite number")]
    NotFinite(&'static str),
    #[error("axis_deg {} must lie in [-360, 360]", if .0.abs() < 1e6 { format!("{}", .0) } else { format!("{:e}", .0) })]
    Axis(f64),
    #[error("optical_zone_mm {0} must be positive (the diameter of the zone the cuts keep clear)")]
    OpticalZone(f64),
    #[error("count {0} must lie in 1..=64")]
    Count(u32),
    #[error("give either outer_diameter_mm or length_mm, not both")]
    BothEnds,
    #[error("give the outer end: outer_diameter_mm or length_mm")]
    NoEnd,
    #[error("the cut would have zero or negative length (from r = {from_mm} mm to r = {to_mm} mm)")]
    RadialLength { from_mm: f64, to_mm: f64 },
    #[error("arc_deg {arc_deg} must lie in (0, {max}){}", if *paired { " for a pair" } else { "" })]
    Arc { arc_deg: f64, max: f64, paired: bool },
    #[error("length_mm {0} gives a cut of zero length")]
    TransverseLength(f64),
    #[error("a polyline needs at least 2 points, found {0}")]
    TooFewPoints(usize),
    #[error("a closed polyline needs at least 3 corners")]
    TooFewCorners,
    #[error(
        "it ends {gap_um:.0} um from its start: a loop must end on its start (within {:.0} um, or say \"closed\": true), and ends closer than {:.0} um cannot be meshed apart",
        CLOSE_MM * 1e3,
        MIN_CUT_GAP_MM * 1e3
    )]
    NearlyClosed { gap_um: f64 },
}

/// A plan: a name and its incisions, in the order the user made them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub name: String,
    pub incisions: Vec<Incision>,
}

impl Plan {
    pub fn empty(name: &str) -> Self {
        Self { name: name.into(), incisions: vec![] }
    }

    /// One line saying what the plan is, for labels on results.
    pub fn describe(&self) -> String {
        if self.incisions.is_empty() {
            return format!("{}: no incisions", self.name);
        }
        let parts: Vec<String> = self.incisions.iter().map(describe_incision).collect();
        format!("{}: {}", self.name, parts.join("; "))
    }

    /// The meridian (deg, in [0, 180)) that the plan's arcuate and transverse cuts lie across, which they
    /// flatten: the coupling ratio is measured along it. The cuts' meridians are averaged on the double
    /// angle (a meridian and the one 180 deg round are the same), each weighted by its length. None without
    /// such cuts, or where they balance out, the resultant being under half their total length: cuts on
    /// three meridians 60 deg apart (hexagonal keratotomy) or on two perpendicular ones incise no one
    /// meridian, and a ratio along the first of them would mean nothing.
    pub fn astigmatic_meridian_deg(&self) -> Option<f64> {
        let (mut c, mut s, mut total) = (0.0, 0.0, 0.0);
        for incision in &self.incisions {
            let (length, axis_deg, paired) = match *incision {
                Incision::Arcuate { optical_zone_mm, arc_deg, axis_deg, paired, .. } => {
                    (arc_deg.to_radians() * optical_zone_mm / 2.0, axis_deg, paired)
                }
                Incision::Transverse { length_mm, axis_deg, paired, .. } => (length_mm, axis_deg, paired),
                Incision::Radial { .. } | Incision::Polyline { .. } => continue,
            };
            let w = if paired { 2.0 * length } else { length };
            if !(w.is_finite() && w > 0.0 && axis_deg.is_finite()) {
                continue;
            }
            let double = 2.0 * axis_deg.to_radians();
            c += w * double.cos();
            s += w * double.sin();
            total += w;
        }
        if total == 0.0 || c.hypot(s) < 0.5 * total {
            return None;
        }
        Some((s.atan2(c).to_degrees() / 2.0).rem_euclid(180.0))
    }
}

fn depth_label(d: Depth) -> String {
    match d {
        Depth::Fraction(f) => format!("{:.0} %", f * 100.0),
        Depth::Micrometres(um) => format!("{um:.0} um"),
    }
}

pub fn describe_incision(i: &Incision) -> String {
    match i {
        Incision::Radial { count, optical_zone_mm, outer_diameter_mm, length_mm, axis_deg, depth } => {
            let outer = match (outer_diameter_mm, length_mm) {
                (Some(d), _) => format!("to {d} mm"),
                (None, Some(l)) => format!("{l} mm long"),
                _ => String::new(),
            };
            format!("{count} radial OZ {optical_zone_mm} mm {outer} from {axis_deg} deg, {}", depth_label(*depth))
        }
        Incision::Arcuate { optical_zone_mm, arc_deg, axis_deg, paired, depth } => format!(
            "{}arc {arc_deg} deg at {optical_zone_mm} mm on {axis_deg} deg, {}",
            if *paired { "paired " } else { "" },
            depth_label(*depth)
        ),
        Incision::Transverse { length_mm, distance_mm, axis_deg, paired, depth } => format!(
            "{}transverse {length_mm} mm at {distance_mm} mm on {axis_deg} deg, {}",
            if *paired { "paired " } else { "" },
            depth_label(*depth)
        ),
        Incision::Polyline { points_mm, depth } => {
            let closed = i.paths().is_ok_and(|p| p.first().is_some_and(CutPath::is_closed));
            if closed {
                format!("closed polyline (ring) of {} corners, {}", points_mm.len() - 1, depth_label(*depth))
            } else {
                format!("polyline of {} points, {}", points_mm.len(), depth_label(*depth))
            }
        }
    }
}

/// One continuous cut ready for meshing: its curve, constant depth fraction, and which incision made it.
#[derive(Debug, Clone, PartialEq)]
pub struct Cut {
    pub incision: usize,
    pub path: CutPath,
    pub depth_fraction: f64,
}

/// Nearest allowed distance of a cut from the apex (mm): a cut into the optical axis would destroy vision.
pub const MIN_APEX_DISTANCE_MM: f64 = 0.5;
/// Margin a cut must keep inside the limbus (mm), where the cornea is supported.
pub const LIMBUS_MARGIN_MM: f64 = 0.25;
/// Deepest allowed cut as a fraction of the local thickness.
pub const MAX_DEPTH_FRACTION: f64 = 0.99;
/// Shallowest cut that is meshed (a thinner layer would be degenerate).
pub const MIN_DEPTH_FRACTION: f64 = 0.05;
/// Closest two cuts may run side by side without meeting (mm). A thinner bridge of tissue between them would
/// need elements a few micrometres wide: two 2 mm cuts 5 um apart gave 2.6 deg triangles, twice the unknowns
/// (281k) and a 20 s standard solve, for a plan no surgeon makes.
pub const MIN_CUT_GAP_MM: f64 = 0.05;
/// A polyline whose last point lies this near its first (mm) is a closed loop, a ring cut without tips.
pub const CLOSE_MM: f64 = 1e-3;
/// Around the points where two cuts meet (cross, or one ends on the other) they come arbitrarily close;
/// the gap is checked only this far (mm) from there, so crossings at under asin(0.05 / 0.3) = 9.6 deg count
/// as running side by side.
const JUNCTION_MM: f64 = 0.3;

/// Why an incision cannot be made on this eye.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("incision {} ({kind}): {message}", index + 1)]
pub struct IncisionError {
    /// 0-based index in the plan.
    pub index: usize,
    pub kind: &'static str,
    pub message: String,
}

/// Validate every incision against the eye and turn the plan into cuts.
pub fn cuts_for(plan: &Plan, eye: &Eye) -> Result<Vec<Cut>, IncisionError> {
    let mut cuts = Vec::new();
    // With a scleral shell a cut may run on into the limbal zone, a short way into the sclera; without
    // one it stays inside the supported limbus.
    let (r_max, limit) = match eye.shell() {
        Some(g) => (
            g.zone_radius_mm() - LIMBUS_MARGIN_MM,
            format!("within the limbal zone, {LIMBUS_MARGIN_MM} mm short of its end (r <= "),
        ),
        None => (eye.limbus_radius_mm() - LIMBUS_MARGIN_MM, format!("{LIMBUS_MARGIN_MM} mm inside the limbus (r <= ")),
    };
    let (rl, wall) = (eye.limbus_radius_mm(), eye.wall());
    for (index, inc) in plan.incisions.iter().enumerate() {
        let err = |message: String| IncisionError { index, kind: inc.kind_name(), message };
        let paths = inc.paths().map_err(|e| err(e.to_string()))?;
        // The thinnest point of all its paths, for a depth in micrometres.
        let mut thinnest = f64::INFINITY;
        for path in &paths {
            // Before sampling: a cut of 1e300 mm would otherwise be laid out 50 um at a time.
            let far = path.farthest_point();
            let r = far[0].hypot(far[1]);
            if r > r_max + 1e-9 {
                return Err(err(format!(
                    "reaches r = {} mm at ({}, {}); it must stay {limit}{r_max:.2} mm)",
                    fixed(r, 2),
                    fixed(far[0], 2),
                    fixed(far[1], 2)
                )));
            }
            let length = path.length();
            if length < 0.1 {
                return Err(err(format!("the cut is {length:.3} mm long; it must be at least 0.1 mm")));
            }
            for p in &path.sample(0.05) {
                let t = if p[0].hypot(p[1]) > rl { wall.thickness_at(*p) } else { eye.posterior_below(p[0], p[1]).1 };
                thinnest = thinnest.min(t);
            }
            let closest = path.min_distance_to_origin();
            if closest < MIN_APEX_DISTANCE_MM {
                return Err(err(format!(
                    "comes within {closest:.2} mm of the optical axis; it must stay {MIN_APEX_DISTANCE_MM} mm away (optical zone of at least 1 mm)"
                )));
            }
            if let Some(at) = path.self_intersection() {
                return Err(err(format!("the cut crosses itself near ({:.2}, {:.2})", at[0], at[1])));
            }
            if let Some((k, len)) = path.short_segment(MIN_CUT_GAP_MM) {
                return Err(err(format!(
                    "segment {k} is {:.0} um long; points of a polyline must be at least {:.0} um apart (a shorter feature cannot be meshed)",
                    len * 1e3,
                    MIN_CUT_GAP_MM * 1e3
                )));
            }
            if let Some((at, d)) = path.self_sliver(MIN_CUT_GAP_MM, JUNCTION_MM) {
                return Err(err(format!(
                    "folds back to {:.0} um from itself near ({:.2}, {:.2}); keep its parts at least {:.0} um apart",
                    d * 1e3,
                    at[0],
                    at[1],
                    MIN_CUT_GAP_MM * 1e3
                )));
            }
        }
        let d = inc.depth();
        let fraction = match d {
            Depth::Fraction(f) => f,
            Depth::Micrometres(um) => {
                if !(um.is_finite() && um > 0.0) {
                    return Err(err(format!("depth_um {um} must be a positive number")));
                }
                um * 1e-3 / thinnest
            }
        };
        if !fraction.is_finite() || fraction > MAX_DEPTH_FRACTION {
            return Err(err(format!(
                "depth {:.1} % of the local thickness is deeper than the {:.0} % allowed (thinnest point {:.0} um)",
                fraction * 100.0,
                MAX_DEPTH_FRACTION * 100.0,
                thinnest * 1e3
            )));
        }
        if fraction < MIN_DEPTH_FRACTION {
            return Err(err(format!(
                "depth {:.1} % is shallower than the {:.0} % that can be meshed",
                fraction * 100.0,
                MIN_DEPTH_FRACTION * 100.0
            )));
        }
        cuts.extend(paths.into_iter().map(|path| Cut { incision: index, path, depth_fraction: fraction }));
    }
    check_gaps(plan, &cuts)?;
    Ok(cuts)
}

/// Every two cuts either meet or keep `MIN_CUT_GAP_MM` apart; the error names the later incision and where.
fn check_gaps(plan: &Plan, cuts: &[Cut]) -> Result<(), IncisionError> {
    let outlines: Vec<Outline> = cuts.iter().map(|c| Outline::new(&c.path)).collect();
    for (j, b) in cuts.iter().enumerate() {
        for (i, a) in cuts[..j].iter().enumerate() {
            let other = if a.incision == b.incision {
                "another of its cuts".to_string()
            } else {
                format!("incision {} ({})", a.incision + 1, plan.incisions[a.incision].kind_name())
            };
            let err = |message: String| IncisionError {
                index: b.incision,
                kind: plan.incisions[b.incision].kind_name(),
                message,
            };
            if let (Some((overlap, apart)), CutPath::Arc { radius, .. }) =
                (b.path.arc_overlap_deg(&a.path, MIN_CUT_GAP_MM), &b.path)
            {
                let circles = if apart < 1e-9 {
                    format!("the same {:.2} mm circle", 2.0 * radius)
                } else {
                    format!("circles {:.2} um apart", apart * 1e3)
                };
                return Err(err(format!(
                    "overlaps {other} by {overlap:.1} deg on {circles}; make them one arc, let them only meet end to end, or keep them at least {:.0} um apart",
                    MIN_CUT_GAP_MM * 1e3
                )));
            }
            let (oa, ob) = (&outlines[i], &outlines[j]);
            let sliver = ob
                .sliver_with(oa, MIN_CUT_GAP_MM, JUNCTION_MM)
                .or_else(|| oa.sliver_with(ob, MIN_CUT_GAP_MM, JUNCTION_MM));
            let Some((at, d)) = sliver else { continue };
            return Err(err(format!(
                "runs {:.0} um from {other} near ({:.2}, {:.2}) without meeting it; keep cuts at least {:.0} um apart or let them meet (a thinner bridge of tissue cannot be meshed)",
                d * 1e3,
                at[0],
                at[1],
                MIN_CUT_GAP_MM * 1e3
            )));
        }
    }
    Ok(())
}

/// Check a plan against an eye; the error names the file, the incision's line and the field at fault.
pub fn validate_plan_file(plan: &Plan, eye: &Eye, file: &str, text: &str) -> Result<Vec<Cut>, InputError> {
    cuts_for(plan, eye).map_err(|e| {
        InputError::new(file, e.to_string())
            .with_line(crate::error::json_line_of(text, &format!("incisions[{}]", e.index)))
            .field(format!("incisions[{}]", e.index))
    })
}
