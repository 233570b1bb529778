//! Topographer curvature per meridian, and its reconstruction into an elevation surface (the seed method).
//!
//! Along one semi-meridian the slope angle theta of the profile obeys d(sin theta)/dr = kappa_t (tangential
//! curvature, kappa = z''/(1 + z'^2)^(3/2)), and the axial curvature is kappa_a = sin(theta) / r. So sin(theta)
//! is the integral of the tangential curvature or r times the axial curvature, z' = tan(theta), and the sag is
//! the integral of z' from the apex (z(0) = 0, z'(0) = 0). Curvature samples are splined in r (C2, fourth
//! order), profiles are integrated on a fine radial grid, and the meridians are joined by trigonometric
//! interpolation in the polar angle, with quintic Hermite interpolation in r of sag, slope and curvature.

use rayon::prelude::*;

use super::csv_lines::{MAX_SAMPLE_RADIUS_MM, parse_numeric_table};
use super::spline::{CubicSpline, quintic_hermite};
use super::surface::{Sag, Surface};
use crate::error::{InputError, fixed, shown};
use crate::units::KERATOMETRIC_INDEX_CONSTANT;

/// Which curvature a topographer reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CurvatureKind {
    /// Axial (sagittal): distance along the normal to the optical axis.
    Axial,
    /// Tangential (instantaneous, meridional).
    Tangential,
}

/// How curvature values are written: keratometric diopters (337.5 / R) or radius in mm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CurvatureUnit {
    Diopter,
    RadiusMm,
}

/// Curvature samples along one semi-meridian.
#[derive(Debug, Clone, PartialEq)]
pub struct MeridianSamples {
    pub angle_deg: f64,
    pub radii_mm: Vec<f64>,
    /// Curvature in 1/mm.
    pub curvature_per_mm: Vec<f64>,
    /// Source line of each sample (0 for generated data).
    pub lines: Vec<usize>,
}

/// A full topography: equally spaced semi-meridians covering 360 degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct MeridianCurvature {
    pub kind: CurvatureKind,
    pub meridians: Vec<MeridianSamples>,
}

const HEADER: [&str; 3] = ["meridian_deg", "radius_mm", "value"];

/// Most semi-meridians a meridian-curvature file may hold (0.25 deg apart; topographers give 256 or 360).
pub const MAX_MERIDIANS: usize = 1440;

impl MeridianCurvature {
    /// Parse the meridian-curvature CSV format (README, "Topography files").
    pub fn parse(file: &str, text: &str) -> Result<Self, InputError> {
        let table = parse_numeric_table(file, text, &HEADER)?;
        let kind = match table.directive("curvature") {
            Some((v, l)) => match v.to_ascii_lowercase().as_str() {
                "axial" | "sagittal" => CurvatureKind::Axial,
                "tangential" | "instantaneous" => CurvatureKind::Tangential,
                other => {
                    return Err(InputError::new(file, format!("`{other}` is not `axial` or `tangential`"))
                        .at_line(l)
                        .field("curvature"));
                }
            },
            None => {
                return Err(
                    InputError::new(file, "missing directive line `# curvature: axial|tangential`").field("curvature")
                );
            }
        };
        let unit = match table.directive("unit") {
            Some((v, l)) => match v.to_ascii_lowercase().as_str() {
                "diopter" | "diopters" | "d" => CurvatureUnit::Diopter,
                "mm" | "radius_mm" => CurvatureUnit::RadiusMm,
                other => {
                    return Err(InputError::new(file, format!("`{other}` is not `diopter` or `mm`"))
                        .at_line(l)
                        .field("unit"));
                }
            },
            None => return Err(InputError::new(file, "missing directive line `# unit: diopter|mm`").field("unit")),
        };
        let mut meridians: Vec<MeridianSamples> = Vec::new();
        for (line, row) in &table.rows {
            let (angle, r, value) = (row[0], row[1], row[2]);
            if !(0.0..360.0).contains(&angle) {
                return Err(InputError::new(file, format!("meridian {angle} deg is outside [0, 360)"))
                    .at_line(*line)
                    .field("meridian_deg"));
            }
            if r < 0.0 {
                return Err(InputError::new(file, format!("negative radius {r} mm")).at_line(*line).field("radius_mm"));
            }
            if r > MAX_SAMPLE_RADIUS_MM {
                return Err(InputError::new(
                    file,
                    format!(
                        "radius {} mm is more than {MAX_SAMPLE_RADIUS_MM} mm from the apex (is the column in mm?)",
                        shown(r)
                    ),
                )
                .at_line(*line)
                .field("radius_mm"));
            }
            if value <= 0.0 {
                return Err(InputError::new(file, format!("curvature value {value} must be positive"))
                    .at_line(*line)
                    .field("value"));
            }
            let kappa = match unit {
                CurvatureUnit::Diopter => value / KERATOMETRIC_INDEX_CONSTANT,
                CurvatureUnit::RadiusMm => 1.0 / value,
            };
            let m = match meridians.iter_mut().position(|m| (m.angle_deg - angle).abs() < 1e-6) {
                Some(i) => &mut meridians[i],
                None => {
                    meridians.push(MeridianSamples {
                        angle_deg: angle,
                        radii_mm: vec![],
                        curvature_per_mm: vec![],
                        lines: vec![],
                    });
                    let last = meridians.len() - 1;
                    &mut meridians[last]
                }
            };
            if let Some(&prev) = m.radii_mm.last() {
                let prev_line = m.lines.last().copied().unwrap_or(0);
                if (r - prev).abs() < 1e-9 {
                    return Err(InputError::new(
                        file,
                        format!("duplicate radius {r} mm in meridian {angle} deg (also on line {prev_line})"),
                    )
                    .at_line(*line)
                    .field("radius_mm"));
                }
                if r < prev {
                    return Err(InputError::new(
                        file,
                        format!(
                            "radii of meridian {angle} deg must increase: {r} mm follows {prev} mm (line {prev_line})"
                        ),
                    )
                    .at_line(*line)
                    .field("radius_mm"));
                }
            }
            m.radii_mm.push(r);
            m.curvature_per_mm.push(kappa);
            m.lines.push(*line);
        }
        let data = MeridianCurvature { kind, meridians };
        data.validate(file)?;
        Ok(data)
    }

    /// Check the structure: enough samples, equally spaced meridians, none missing.
    pub fn validate(&self, file: &str) -> Result<(), InputError> {
        let n = self.meridians.len();
        if n < 4 {
            return Err(InputError::new(file, format!("{n} meridian(s) found; at least 4 equally spaced are needed")));
        }
        // The reconstruction's Fourier transform costs n^2 per radial step: 0.8 s at this many (this box), minutes
        // at 20000.
        if n > MAX_MERIDIANS {
            return Err(InputError::new(
                file,
                format!(
                    "{n} meridians found; at most {MAX_MERIDIANS} ({} deg apart) are read: give every k-th meridian",
                    360.0 / MAX_MERIDIANS as f64
                ),
            )
            .field("meridian_deg"));
        }
        for m in &self.meridians {
            let first_line = m.lines.first().copied().filter(|&l| l > 0);
            if m.radii_mm.len() < 4 {
                return Err(InputError::new(
                    file,
                    format!("meridian {} deg has {} samples; at least 4 are needed", m.angle_deg, m.radii_mm.len()),
                )
                .with_line(first_line));
            }
            if m.radii_mm[0] > 1.0 {
                return Err(InputError::new(
                    file,
                    format!(
                        "meridian {} deg starts at r = {} mm; the first sample must lie within 1 mm of the apex",
                        m.angle_deg, m.radii_mm[0]
                    ),
                )
                .with_line(first_line)
                .field("radius_mm"));
            }
        }
        let mut angles: Vec<f64> = self.meridians.iter().map(|m| m.angle_deg).collect();
        angles.sort_by(f64::total_cmp);
        let gaps: Vec<f64> =
            angles.windows(2).map(|w| w[1] - w[0]).chain([angles[0] + 360.0 - angles[n - 1]]).collect();
        let min_gap = gaps.iter().copied().fold(f64::INFINITY, f64::min);
        let expected_n = (360.0 / min_gap).round() as usize;
        let step = 360.0 / n as f64;
        let uniform = gaps.iter().all(|g| (g - step).abs() < 1e-3);
        if !uniform {
            let full_step = 360.0 / expected_n as f64;
            let missing: Vec<String> = (0..expected_n)
                .map(|k| (angles[0] + k as f64 * full_step).rem_euclid(360.0))
                .filter(|a| !angles.iter().any(|b| ((a - b + 180.0).rem_euclid(360.0) - 180.0).abs() < 1e-3))
                .map(|a| format!("{a:.2}"))
                .collect();
            let msg = if missing.is_empty() || expected_n * 2 > 4 * n.max(1) + 8 {
                format!("meridians are not equally spaced over 360 deg (found {n} at {angles:?})")
            } else {
                format!(
                    "meridians must be equally spaced over 360 deg: expected {expected_n} every {full_step:.3} deg, missing meridian(s) at {} deg",
                    missing.join(", ")
                )
            };
            return Err(InputError::new(file, msg).field("meridian_deg"));
        }
        Ok(())
    }

    /// Write in the meridian-curvature CSV format.
    pub fn to_csv(&self, unit: CurvatureUnit) -> String {
        let mut out = String::from("# keratoplan meridian-curvature\n");
        out += &format!(
            "# curvature: {}\n# unit: {}\n",
            match self.kind {
                CurvatureKind::Axial => "axial",
                CurvatureKind::Tangential => "tangential",
            },
            match unit {
                CurvatureUnit::Diopter => "diopter",
                CurvatureUnit::RadiusMm => "mm",
            }
        );
        out += "meridian_deg,radius_mm,value\n";
        for m in &self.meridians {
            for (r, k) in m.radii_mm.iter().zip(&m.curvature_per_mm) {
                let v = match unit {
                    CurvatureUnit::Diopter => k * KERATOMETRIC_INDEX_CONSTANT,
                    CurvatureUnit::RadiusMm => 1.0 / k,
                };
                out += &format!("{},{},{:.10}\n", m.angle_deg, r, v);
            }
        }
        out
    }
}

/// Fine radial step of the integrated profiles (mm). Far below the topographer's 0.25 mm sample spacing so
/// the quintic Hermite interpolation adds nothing measurable.
const FINE_STEP_MM: f64 = 0.02;

/// The surface reconstructed from meridian curvature.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconstructedSurface {
    /// Angle of the first meridian (rad); meridian j is at phi0 + 2 pi j / n.
    phi0: f64,
    n_meridians: usize,
    dr: f64,
    n_nodes: usize,
    /// Number of Fourier coefficients per node and quantity: a0, (a_k, b_k) for k = 1..=harmonics.
    harmonics: usize,
    /// coefficients[(node * 3 + q) * stride ..]: q = 0 sag, 1 ds/dr, 2 d2s/dr2.
    coefficients: Vec<f64>,
    extent_mm: f64,
}

struct Profile {
    s: Vec<f64>,
    s_r: Vec<f64>,
    s_rr: Vec<f64>,
}

fn integrate_meridian(
    file: &str,
    kind: CurvatureKind,
    m: &MeridianSamples,
    dr: f64,
    n_nodes: usize,
) -> Result<Profile, InputError> {
    let spline = CubicSpline::new(&m.radii_mm, &m.curvature_per_mm).ok_or_else(|| {
        InputError::new(file, format!("meridian {} deg: radii are not strictly increasing", m.angle_deg))
    })?;
    let base = spline.integral_to(0.0);
    // sin(theta) and its r-derivative at radius r.
    let sin_theta = |r: f64| -> (f64, f64) {
        match kind {
            CurvatureKind::Tangential => (spline.integral_to(r) - base, spline.eval(r).0),
            CurvatureKind::Axial => {
                let (k, dk, _) = spline.eval(r);
                (r * k, k + r * dk)
            }
        }
    };
    let steep_error = |r: f64, psi: f64| {
        let nearest = m.radii_mm.iter().zip(&m.lines).min_by(|a, b| (a.0 - r).abs().total_cmp(&(b.0 - r).abs()));
        let line = nearest.map(|(_, &l)| l).filter(|&l| l > 0);
        InputError::new(
            file,
            format!(
                "meridian {} deg: curvature too steep to integrate at r = {r:.3} mm (profile slope angle would reach {:.1} deg; sin(theta) = {})",
                m.angle_deg,
                psi.clamp(-1.0, 1.0).asin().to_degrees(),
                fixed(psi, 4)
            ),
        )
        .with_line(line)
        .field("value")
    };
    let slope = |r: f64| -> Result<f64, InputError> {
        let (psi, _) = sin_theta(r);
        if psi.abs() >= 0.995 { Err(steep_error(r, psi)) } else { Ok(psi / (1.0 - psi * psi).sqrt()) }
    };
    // 4-point Gauss-Legendre on each fine interval: the slope is smooth, so this is exact to round-off.
    const GL: [(f64, f64); 4] = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    ];
    let mut p = Profile { s: vec![0.0; n_nodes], s_r: vec![0.0; n_nodes], s_rr: vec![0.0; n_nodes] };
    for i in 0..n_nodes {
        let r = i as f64 * dr;
        let (psi, dpsi) = sin_theta(r);
        if psi.abs() >= 0.995 {
            return Err(steep_error(r, psi));
        }
        let c2 = 1.0 - psi * psi;
        p.s_r[i] = psi / c2.sqrt();
        p.s_rr[i] = dpsi / (c2 * c2.sqrt());
        if i > 0 {
            let (a, mid) = (0.5 * dr, r - 0.5 * dr);
            let mut acc = 0.0;
            for (x, w) in GL {
                acc += w * slope(mid + a * x)?;
            }
            p.s[i] = p.s[i - 1] + a * acc;
        }
    }
    Ok(p)
}

impl ReconstructedSurface {
    /// Reconstruct the surface; `file` names the source in errors.
    pub fn from_meridians(file: &str, data: &MeridianCurvature) -> Result<Self, InputError> {
        data.validate(file)?;
        let mut order: Vec<&MeridianSamples> = data.meridians.iter().collect();
        order.sort_by(|a, b| a.angle_deg.total_cmp(&b.angle_deg));
        let n = order.len();
        let extent = order.iter().map(|m| m.radii_mm[m.radii_mm.len() - 1]).fold(f64::INFINITY, f64::min);
        let n_nodes = (extent / FINE_STEP_MM).ceil() as usize + 1;
        let dr = extent / (n_nodes - 1) as f64;
        let profiles: Vec<Profile> =
            order.iter().map(|m| integrate_meridian(file, data.kind, m, dr, n_nodes)).collect::<Result<_, _>>()?;
        let harmonics = n / 2;
        let stride = 2 * harmonics + 1;
        // cos and sin of 2 pi m / n: every angle k j of the transform is one of these (m = k j mod n), so
        // the transform looks them up instead of calling sincos n_nodes * 3 * n * n / 2 times (a second for 360
        // meridians, most of loading such a file).
        let table: Vec<(f64, f64)> =
            (0..n).map(|m| (2.0 * std::f64::consts::PI * m as f64 / n as f64).sin_cos()).map(|(s, c)| (c, s)).collect();
        // One radial node's three quantities per chunk, the nodes side by side on the cores.
        let mut coefficients = vec![0.0; n_nodes * 3 * stride];
        coefficients.par_chunks_mut(3 * stride).enumerate().for_each(|(node, chunk)| {
            let mut values = vec![0.0; n];
            for (q, out) in chunk.chunks_mut(stride).enumerate() {
                // The node's values gathered first: the transform then reads one short array n / 2 times
                // instead of every meridian's profile.
                for (j, v) in values.iter_mut().enumerate() {
                    let p = &profiles[j];
                    *v = match q {
                        0 => p.s[node],
                        1 => p.s_r[node],
                        _ => p.s_rr[node],
                    };
                }
                out[0] = values.iter().sum::<f64>() / n as f64;
                for k in 1..=harmonics {
                    // The Nyquist harmonic (k = n/2 for even n) has only a cosine part, weighted 1/n.
                    let nyquist = 2 * k == n;
                    let w = if nyquist { 1.0 / n as f64 } else { 2.0 / n as f64 };
                    let (mut a, mut b) = (0.0, 0.0);
                    // m = k j mod n, stepped instead of divided.
                    let mut m = 0;
                    for &v in &values {
                        let (cos, sin) = table[m];
                        a += v * cos;
                        b += v * sin;
                        m += k;
                        if m >= n {
                            m -= n;
                        }
                    }
                    out[2 * k - 1] = w * a;
                    out[2 * k] = if nyquist { 0.0 } else { w * b };
                }
            }
        });
        Ok(Self {
            phi0: order[0].angle_deg.to_radians(),
            n_meridians: n,
            dr,
            n_nodes,
            harmonics,
            coefficients,
            extent_mm: extent,
        })
    }

    pub fn meridian_count(&self) -> usize {
        self.n_meridians
    }

    /// Fourier series of quantity q at `node`: value, d/dphi, d2/dphi2.
    fn series(&self, node: usize, q: usize, cs: &[(f64, f64)]) -> [f64; 3] {
        let stride = 2 * self.harmonics + 1;
        let c = &self.coefficients[(node * 3 + q) * stride..(node * 3 + q + 1) * stride];
        let mut out = [c[0], 0.0, 0.0];
        for (k, &(cos_k, sin_k)) in cs.iter().enumerate().skip(1) {
            let (a, b) = (c[2 * k - 1], c[2 * k]);
            let kf = k as f64;
            out[0] += a * cos_k + b * sin_k;
            out[1] += kf * (b * cos_k - a * sin_k);
            out[2] -= kf * kf * (a * cos_k + b * sin_k);
        }
        out
    }
}

impl Surface for ReconstructedSurface {
    fn sag(&self, x: f64, y: f64) -> Sag {
        // Polar forms divide by r; a point 1e-6 mm off the apex changes nothing measurable.
        let r = x.hypot(y).max(1e-6);
        let phi = if x.hypot(y) < 1e-6 { 0.0 } else { y.atan2(x) };
        let psi = phi - self.phi0;
        // cos and sin of k psi by turning through psi k times (angle addition): one sincos per evaluation
        // instead of one per harmonic, the rounding growing by about one ulp a step (1e-14 at 180 harmonics).
        let (sin_1, cos_1) = psi.sin_cos();
        let mut cs: Vec<(f64, f64)> = Vec::with_capacity(self.harmonics + 1);
        let (mut c, mut s) = (1.0, 0.0);
        for _ in 0..=self.harmonics {
            cs.push((c, s));
            (c, s) = (c * cos_1 - s * sin_1, s * cos_1 + c * sin_1);
        }
        let node = ((r / self.dr).floor() as usize).min(self.n_nodes - 2);
        let t = r - node as f64 * self.dr;
        let at = |nd: usize| [self.series(nd, 0, &cs), self.series(nd, 1, &cs), self.series(nd, 2, &cs)];
        let (left, right) = (at(node), at(node + 1));
        // Quantities indexed [radial derivative order][angular derivative order].
        let radial = |ang: usize| {
            quintic_hermite(
                self.dr,
                t,
                [left[0][ang], left[1][ang], left[2][ang]],
                [right[0][ang], right[1][ang], right[2][ang]],
            )
        };
        let [s, s_r, s_rr] = radial(0);
        let [s_p, s_rp, _] = radial(1);
        let [s_pp, _, _] = radial(2);
        let (sn, c) = phi.sin_cos();
        let (u, w) = (s_r / r + s_pp / (r * r), s_rp / r - s_p / (r * r));
        Sag {
            s,
            sx: c * s_r - sn / r * s_p,
            sy: sn * s_r + c / r * s_p,
            sxx: c * c * s_rr + sn * sn * u - 2.0 * c * sn * w,
            syy: sn * sn * s_rr + c * c * u + 2.0 * c * sn * w,
            sxy: c * sn * (s_rr - u) + (c * c - sn * sn) * w,
        }
    }

    fn extent_radius_mm(&self) -> f64 {
        self.extent_mm
    }
}
