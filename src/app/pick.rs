//! Ray picking on the 3D cornea: from a pixel of the viewport through the camera to the anterior surface,
//! and back from a surface point to its pixel (for overlays and handles). No egui types here.

use glam::{Mat4, Vec3, Vec4};

use keratoplan_core::cornea::Eye;
use keratoplan_core::cornea::Surface;
use keratoplan_render::Camera;

/// The camera of a viewport of `width` x `height` pixels.
#[derive(Debug, Clone, Copy)]
pub struct Projection {
    view_proj: Mat4,
    inverse: Mat4,
    width: f32,
    height: f32,
}

impl Projection {
    pub fn new(camera: &Camera, width: f32, height: f32) -> Self {
        let (view_proj, _) = camera.matrices(width.max(1.0) / height.max(1.0));
        Self { view_proj, inverse: view_proj.inverse(), width: width.max(1.0), height: height.max(1.0) }
    }

    /// Pixel (x right, y down, from the viewport's top-left corner) of a world point; None behind the camera.
    pub fn to_pixel(&self, p: [f64; 3]) -> Option<[f32; 2]> {
        let clip = self.view_proj * Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, 1.0);
        if clip.w <= 1e-6 {
            return None;
        }
        let ndc = clip / clip.w;
        Some([(ndc.x + 1.0) * 0.5 * self.width, (1.0 - ndc.y) * 0.5 * self.height])
    }

    /// The ray through a pixel: origin on the near plane and unit direction.
    pub fn ray(&self, pixel: [f32; 2]) -> (Vec3, Vec3) {
        let x = 2.0 * pixel[0] / self.width - 1.0;
        let y = 1.0 - 2.0 * pixel[1] / self.height;
        let near = self.inverse * Vec4::new(x, y, 0.0, 1.0);
        let far = self.inverse * Vec4::new(x, y, 1.0, 1.0);
        let (near, far) = (near.truncate() / near.w, far.truncate() / far.w);
        (near, (far - near).normalize_or_zero())
    }

    /// The anterior-surface point (planar x, y in mm) under a pixel, or None where the ray misses the
    /// cornea inside the limbus.
    pub fn pick(&self, eye: &Eye, pixel: [f32; 2]) -> Option<[f64; 2]> {
        let (o, d) = self.ray(pixel);
        let (o, d) = (o.as_dvec3(), d.as_dvec3());
        // Height of the ray above the surface (positive in front of the cornea).
        let above = |t: f64| {
            let p = o + d * t;
            p.z + eye.anterior.sag(p.x, p.y).s
        };
        // March from the near plane (the camera sits well in front of the eye) to the first crossing.
        let t = first_crossing(above, 0.0, 80.0, 800, 50)?;
        let p = o + d * t;
        (p.x.hypot(p.y) <= eye.limbus_radius_mm()).then_some([p.x, p.y])
    }

    /// `pick` on the surface as drawn, of height `z(x, y)` (a scene's surface, displaced and exaggerated):
    /// the ray's first crossing with it over the limbus disc, marched along the part of the ray above that
    /// disc (about 160 height evaluations). None where the ray does not meet it there.
    pub fn pick_on(&self, eye: &Eye, pixel: [f32; 2], z: impl Fn(f64, f64) -> f64) -> Option<[f64; 2]> {
        let (o, d) = self.ray(pixel);
        let (o, d) = (o.as_dvec3(), d.as_dvec3());
        let limbus = eye.limbus_radius_mm();
        // Where the ray is over the limbus disc: |o + t d| (in x, y) <= limbus.
        let (a, b, c) = (d.x * d.x + d.y * d.y, o.x * d.x + o.y * d.y, o.x * o.x + o.y * o.y - limbus * limbus);
        let (t0, t1) = if a < 1e-12 {
            // Straight down (the top view): over the disc everywhere or nowhere.
            if c > 0.0 {
                return None;
            }
            (0.0, 80.0)
        } else {
            let disc = b * b - a * c;
            if disc < 0.0 {
                return None;
            }
            ((-b - disc.sqrt()) / a, (-b + disc.sqrt()) / a)
        };
        let above = |t: f64| {
            let p = o + d * t;
            p.z - z(p.x, p.y)
        };
        let t = first_crossing(above, t0.max(0.0), t1.max(0.0), 128, 30)?;
        let p = o + d * t;
        (p.x.hypot(p.y) <= limbus * (1.0 + 1e-9)).then_some([p.x, p.y])
    }
}

/// The first t in [t0, t1] where `above` goes from positive to not, marched in `steps` and bisected
/// `bisections` times.
fn first_crossing(above: impl Fn(f64) -> f64, t0: f64, t1: f64, steps: usize, bisections: usize) -> Option<f64> {
    let mut a = t0;
    let mut fa = above(a);
    for k in 1..=steps {
        let b = t0 + (t1 - t0) * k as f64 / steps as f64;
        let fb = above(b);
        if fa > 0.0 && fb <= 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..bisections {
                let m = 0.5 * (lo + hi);
                if above(m) > 0.0 { lo = m } else { hi = m }
            }
            return Some(0.5 * (lo + hi));
        }
        (a, fa) = (b, fb);
    }
    None
}

/// The anterior-surface point over planar (x, y).
pub fn surface_point(eye: &Eye, p: [f64; 2]) -> [f64; 3] {
    [p[0], p[1], -eye.anterior.sag(p[0], p[1]).s]
}

#[cfg(test)]
mod tests {
    use super::*;
    use keratoplan_render::Camera;

    #[test]
    fn pick_inverts_projection_in_both_cameras() {
        let eye = Eye::seed_linear();
        for camera in [Camera::top(6.5), Camera::orbit(6.5)] {
            let proj = Projection::new(&camera, 800.0, 600.0);
            for p in [[0.0, 0.0], [2.0, 1.0], [-3.5, 2.5], [4.0, -4.0]] {
                let pixel = proj.to_pixel(surface_point(&eye, p)).expect("in front");
                let back = proj.pick(&eye, pixel).expect("hits the cornea");
                assert!((back[0] - p[0]).hypot(back[1] - p[1]) < 1e-3, "{camera:?} {p:?} -> {back:?}");
            }
            // A corner of the viewport misses the cornea.
            assert!(proj.pick(&eye, [1.0, 1.0]).is_none());
        }
    }

    #[test]
    fn pick_on_finds_the_drawn_surface_not_the_reference_one() {
        let eye = Eye::seed_linear();
        // A drawn surface raised by up to 0.6 mm toward the viewer, more at the centre (an exaggerated
        // inflation): a pixel of its point picks that point back, where picking the reference surface
        // would land elsewhere in the 3D view.
        let lift = |x: f64, y: f64| 0.6 * (-(x * x + y * y) / 20.0).exp();
        let z = |x: f64, y: f64| surface_point(&eye, [x, y])[2] + lift(x, y);
        let proj = Projection::new(&Camera::orbit(6.5), 800.0, 600.0);
        for p in [[0.0, 0.0], [2.0, 1.0], [-3.5, 2.5], [1.0, -4.0]] {
            let pixel = proj.to_pixel([p[0], p[1], z(p[0], p[1])]).expect("in front");
            let back = proj.pick_on(&eye, pixel, z).unwrap_or_else(|| panic!("{p:?} hits the cornea"));
            assert!((back[0] - p[0]).hypot(back[1] - p[1]) < 1e-3, "{p:?} -> {back:?}");
            // Picking the reference surface lands elsewhere, or beyond the cornea.
            let reference = proj.pick(&eye, pixel);
            assert!(reference.is_none_or(|q| (q[0] - p[0]).hypot(q[1] - p[1]) > 0.05), "{p:?}: {reference:?}");
        }
        // On the reference surface itself it agrees with `pick`, in both cameras; off the cornea, nothing.
        for camera in [Camera::top(6.5), Camera::orbit(6.5)] {
            let proj = Projection::new(&camera, 800.0, 600.0);
            let pixel = proj.to_pixel(surface_point(&eye, [2.0, 1.0])).expect("in front");
            let (a, b) = (proj.pick_on(&eye, pixel, |x, y| surface_point(&eye, [x, y])[2]), proj.pick(&eye, pixel));
            let (a, b) = (a.expect("hit"), b.expect("hit"));
            assert!((a[0] - b[0]).hypot(a[1] - b[1]) < 1e-6, "{a:?} {b:?}");
            assert!(proj.pick_on(&eye, [1.0, 1.0], |x, y| surface_point(&eye, [x, y])[2]).is_none());
        }
    }
}
