//! Maps of a surface quantity on a polar grid, and difference maps.

use rayon::prelude::*;
use serde::Serialize;

use super::curvature::{
    CurvatureMethod, axial_curvature, axial_curvature_of, tangential_curvature, three_point_meridian,
};
use super::deformed::DeformedSurface;
use super::power_from_curvature;
use crate::cornea::Surface;
use crate::error::Error;

/// Rings at equally spaced radii from the apex (ring 0 at r = 0) and equally spaced meridians over 360 deg.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolarGrid {
    pub max_radius_mm: f64,
    pub rings: usize,
    pub meridians: usize,
}

impl PolarGrid {
    pub fn new(max_radius_mm: f64, rings: usize, meridians: usize) -> Self {
        Self { max_radius_mm, rings: rings.max(3), meridians: meridians.max(4) }
    }
    pub fn radius(&self, i: usize) -> f64 {
        self.max_radius_mm * i as f64 / (self.rings - 1) as f64
    }
    pub fn radii(&self) -> Vec<f64> {
        (0..self.rings).map(|i| self.radius(i)).collect()
    }
    pub fn angle_deg(&self, j: usize) -> f64 {
        360.0 * j as f64 / self.meridians as f64
    }
    pub fn len(&self) -> usize {
        self.rings * self.meridians
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What a map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MapQuantity {
    /// Axial (sagittal) keratometric power, D.
    AxialPower,
    /// Tangential (instantaneous) keratometric power, D.
    TangentialPower,
    /// Elevation above the best-fit sphere, micrometres.
    ElevationBfs,
    /// After minus before of one of the above.
    Difference,
}

impl MapQuantity {
    pub fn unit(&self) -> &'static str {
        match self {
            MapQuantity::ElevationBfs => "um",
            _ => "D",
        }
    }
    pub fn title(&self) -> &'static str {
        match self {
            MapQuantity::AxialPower => "Axial power",
            MapQuantity::TangentialPower => "Tangential power",
            MapQuantity::ElevationBfs => "Elevation above best-fit sphere",
            MapQuantity::Difference => "Difference",
        }
    }
}

/// Values on a polar grid, labelled with what they are and what they were computed from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Map {
    pub quantity: MapQuantity,
    pub unit: String,
    pub grid: PolarGrid,
    /// values[meridian * rings + ring].
    pub values: Vec<f64>,
    /// What the map was computed from (patient, surface, method), shown on every picture of it.
    pub source: String,
    /// Best-fit sphere (radius mm) for elevation maps.
    pub reference_sphere_mm: Option<f64>,
}

impl Map {
    pub fn value(&self, meridian: usize, ring: usize) -> f64 {
        self.values[meridian * self.grid.rings + ring]
    }

    /// Bilinear interpolation in (r, phi) at (x, y); None outside the grid.
    pub fn value_at(&self, x: f64, y: f64) -> Option<f64> {
        let g = &self.grid;
        let r = x.hypot(y);
        if r > g.max_radius_mm * (1.0 + 1e-12) {
            return None;
        }
        let fr = (r / g.max_radius_mm * (g.rings - 1) as f64).min((g.rings - 1) as f64);
        let i = (fr.floor() as usize).min(g.rings - 2);
        let tr = fr - i as f64;
        let phi = y.atan2(x).to_degrees().rem_euclid(360.0);
        let fp = phi / 360.0 * g.meridians as f64;
        let j = (fp.floor() as usize) % g.meridians;
        let tp = fp - fp.floor();
        let j1 = (j + 1) % g.meridians;
        let v = |jj: usize, ii: usize| self.value(jj, ii);
        Some((1.0 - tp) * ((1.0 - tr) * v(j, i) + tr * v(j, i + 1)) + tp * ((1.0 - tr) * v(j1, i) + tr * v(j1, i + 1)))
    }

    pub fn min_max(&self) -> (f64, f64) {
        self.values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
    }

    /// `after - before` as a new map, labelled with both sources.
    pub fn difference(after: &Map, before: &Map) -> Result<Map, Error> {
        if after.grid != before.grid {
            return Err(Error::Invalid(format!(
                "cannot subtract maps on different grids ({:?} vs {:?})",
                after.grid, before.grid
            )));
        }
        if after.unit != before.unit {
            return Err(Error::Invalid(format!("cannot subtract a map in {} from one in {}", before.unit, after.unit)));
        }
        Ok(Map {
            quantity: MapQuantity::Difference,
            unit: after.unit.clone(),
            grid: after.grid.clone(),
            values: after.values.iter().zip(&before.values).map(|(a, b)| a - b).collect(),
            source: format!("({}) minus ({})", after.source, before.source),
            reference_sphere_mm: None,
        })
    }
}

/// Keratometric power map (axial or tangential) of a surface.
pub fn power_map(
    surface: &dyn Surface,
    quantity: MapQuantity,
    grid: &PolarGrid,
    method: CurvatureMethod,
    source: &str,
) -> Result<Map, Error> {
    if !matches!(quantity, MapQuantity::AxialPower | MapQuantity::TangentialPower) {
        return Err(Error::Invalid(format!("{quantity:?} is not a power map")));
    }
    check_extent(surface, grid)?;
    let radii = grid.radii();
    // Meridians in parallel: on a deformed surface every point is a local surface fit, and the map of
    // each solve is on the path from the plan to the picture.
    let meridian = |j: usize| -> Vec<f64> {
        let phi = grid.angle_deg(j).to_radians();
        match method {
            CurvatureMethod::Analytic => radii
                .iter()
                .map(|&r| {
                    let (x, y) = (r * phi.cos(), r * phi.sin());
                    let k = match quantity {
                        MapQuantity::AxialPower => axial_curvature(surface, x, y, phi),
                        _ => tangential_curvature(surface, x, y, phi),
                    };
                    power_from_curvature(k)
                })
                .collect(),
            CurvatureMethod::ThreePointCircle => three_point_meridian(surface, phi, &radii)
                .into_iter()
                .map(|(kt, ka)| power_from_curvature(if quantity == MapQuantity::AxialPower { ka } else { kt }))
                .collect(),
        }
    };
    let values: Vec<f64> = (0..grid.meridians).into_par_iter().map(meridian).collect::<Vec<_>>().concat();
    let method_label = match method {
        CurvatureMethod::Analytic => "analytic curvature",
        CurvatureMethod::ThreePointCircle => "three-point circle",
    };
    Ok(Map {
        quantity,
        unit: "D".into(),
        grid: grid.clone(),
        values,
        source: format!("{source}; {method_label}"),
        reference_sphere_mm: None,
    })
}

/// The axial power maps (analytic curvature) of two deformed states of one surface, such as the intact and
/// the incised cornea, fitted together (`DeformedSurface::sag_together`): the maps `power_map` gives for each,
/// for little more than the cost of one. The apex, every meridian's ring 0, is fitted once.
pub fn axial_power_maps_together<S: Surface>(
    a: &DeformedSurface<S>,
    b: &DeformedSurface<S>,
    grid: &PolarGrid,
    sources: [&str; 2],
) -> Result<[Map; 2], Error> {
    check_extent(a, grid)?;
    check_extent(b, grid)?;
    let radii = grid.radii();
    let apex = a.sag_together(b, 0.0, 0.0);
    let meridian = |j: usize| -> Vec<[f64; 2]> {
        let phi = grid.angle_deg(j).to_radians();
        radii
            .iter()
            .map(|&r| {
                let (x, y) = (r * phi.cos(), r * phi.sin());
                let sags = if r == 0.0 { apex } else { a.sag_together(b, x, y) };
                sags.map(|s| power_from_curvature(axial_curvature_of(&s, x, y, phi)))
            })
            .collect()
    };
    let values: Vec<[f64; 2]> = (0..grid.meridians).into_par_iter().map(meridian).collect::<Vec<_>>().concat();
    let map = |k: usize| Map {
        quantity: MapQuantity::AxialPower,
        unit: "D".into(),
        grid: grid.clone(),
        values: values.iter().map(|v| v[k]).collect(),
        source: format!("{}; analytic curvature", sources[k]),
        reference_sphere_mm: None,
    };
    Ok([map(0), map(1)])
}

fn check_extent(surface: &dyn Surface, grid: &PolarGrid) -> Result<(), Error> {
    let extent = surface.extent_radius_mm();
    if grid.max_radius_mm > extent + 1e-9 || !(grid.max_radius_mm > 0.0) {
        return Err(Error::Invalid(format!(
            "map radius {} mm exceeds the surface's extent {extent:.3} mm",
            grid.max_radius_mm
        )));
    }
    Ok(())
}

/// Best-fit sphere (centre on the optical axis) to the sag within `fit_radius_mm`: (radius, vertical offset).
pub fn best_fit_sphere(surface: &dyn Surface, fit_radius_mm: f64) -> (f64, f64) {
    let mut pts = Vec::new();
    for i in 1..=30 {
        let r = fit_radius_mm * i as f64 / 30.0;
        for j in 0..36 {
            let phi = (j as f64 * 10.0).to_radians();
            pts.push((r, surface.sag(r * phi.cos(), r * phi.sin()).s));
        }
    }
    let mut radius = 1.0 / surface.principal_curvatures(0.0, 0.0).mean().max(1e-3);
    let mut z0 = 0.0;
    // Gauss-Newton on s(r) = z0 + R - sqrt(R^2 - r^2); two parameters, so normal equations by hand.
    for _ in 0..50 {
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(r, s) in &pts {
            let root = (radius * radius - r * r).max(1e-12).sqrt();
            let res = s - (z0 + radius - root);
            let (jz, jr) = (1.0, 1.0 - radius / root);
            a11 += jz * jz;
            a12 += jz * jr;
            a22 += jr * jr;
            b1 += jz * res;
            b2 += jr * res;
        }
        let det = a11 * a22 - a12 * a12;
        if det.abs() < 1e-300 {
            break;
        }
        let dz = (a22 * b1 - a12 * b2) / det;
        let dr = (a11 * b2 - a12 * b1) / det;
        z0 += dz;
        radius = (radius + dr).max(fit_radius_mm * 1.01);
        if dz.abs() + dr.abs() < 1e-13 {
            break;
        }
    }
    (radius, z0)
}

/// Elevation above the best-fit sphere (micrometres), the sphere fitted within `fit_radius_mm`.
pub fn elevation_map(surface: &dyn Surface, grid: &PolarGrid, fit_radius_mm: f64, source: &str) -> Result<Map, Error> {
    check_extent(surface, grid)?;
    let (radius, z0) = best_fit_sphere(surface, fit_radius_mm.min(grid.max_radius_mm));
    let radii = grid.radii();
    let mut values = Vec::with_capacity(grid.len());
    for j in 0..grid.meridians {
        let phi = grid.angle_deg(j).to_radians();
        for &r in &radii {
            let s = surface.sag(r * phi.cos(), r * phi.sin()).s;
            let sphere = z0 + radius - (radius * radius - r * r).max(0.0).sqrt();
            values.push((sphere - s) * 1000.0);
        }
    }
    Ok(Map {
        quantity: MapQuantity::ElevationBfs,
        unit: "um".into(),
        grid: grid.clone(),
        values,
        source: format!(
            "{source}; BFS R {radius:.3} mm fitted over {:.1} mm",
            2.0 * fit_radius_mm.min(grid.max_radius_mm)
        ),
        reference_sphere_mm: Some(radius),
    })
}
