//! The values of the deformed anterior surface that the pictures colour, at given points: computed here
//! from the surfaces `study::simulate`'s optics stage fitted and measured (with the stress-free
//! reference's offsets, the incised surface aligned to the intact one), so a picture and the numbers
//! beside it come from one path.

use rayon::prelude::*;

use super::curvature::{axial_curvature, axial_curvature_of, tangential_curvature};
use super::deformed::DeformedSurface;
use super::map::best_fit_sphere;
use super::power_from_curvature;
use crate::cornea::{Anterior, Surface};

/// A quantity of the cornea at IOP that a picture colours, per point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SurfaceQuantity {
    /// Axial refractive change, incised minus intact (D).
    RefractiveChange,
    /// Axial power of the incised cornea (D).
    AxialPower,
    /// Tangential power of the incised cornea (D).
    TangentialPower,
    /// Elevation of the incised cornea above its best-fit sphere over the central 8 mm (um).
    Elevation,
}

/// Radius (mm) over which `SurfaceQuantity::Elevation`'s sphere is fitted.
pub const ELEVATION_FIT_RADIUS_MM: f64 = 4.0;

/// `quantity` at each of `points` (planar mm), from the intact and the incised deformed surfaces.
pub fn surface_values(
    intact: &DeformedSurface<Anterior>,
    incised: &DeformedSurface<Anterior>,
    points: &[[f64; 2]],
    quantity: SurfaceQuantity,
) -> Vec<f64> {
    let phi = |x: f64, y: f64| y.atan2(x);
    match quantity {
        SurfaceQuantity::RefractiveChange => at_each(points, |x, y| {
            let [a, b] = incised.sag_together(intact, x, y);
            power_from_curvature(axial_curvature_of(&a, x, y, phi(x, y)) - axial_curvature_of(&b, x, y, phi(x, y)))
        }),
        SurfaceQuantity::AxialPower => {
            at_each(points, |x, y| power_from_curvature(axial_curvature(incised, x, y, phi(x, y))))
        }
        SurfaceQuantity::TangentialPower => {
            at_each(points, |x, y| power_from_curvature(tangential_curvature(incised, x, y, phi(x, y))))
        }
        SurfaceQuantity::Elevation => {
            let (radius, z0) = best_fit_sphere(incised, ELEVATION_FIT_RADIUS_MM);
            at_each(points, |x, y| {
                let on_sphere = z0 + radius - (radius * radius - x * x - y * y).max(0.0).sqrt();
                (on_sphere - incised.sag(x, y).s) * 1e3
            })
        }
    }
}

/// `value` at each point, in parallel: each is a local fit of the deformed surface (two for the
/// refractive change), and a picture is made for every result the planner shows, drag previews included.
fn at_each(points: &[[f64; 2]], value: impl Fn(f64, f64) -> f64 + Sync) -> Vec<f64> {
    points.par_iter().map(|&[x, y]| value(x, y)).collect()
}
