//! Ray picking on the 3D cornea: from a pixel of the viewport through the camera to the anterior surface,
//! and back from a surface point to its pixel (for overlays and handles). No egui types here.

use glam::{Mat4, Vec3, Vec4};

use crate::cornea::Eye;
use crate::cornea::surface::Surface;
use crate::render::Camera;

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
        let limbus = eye.limbus_radius_mm();
        // Height of the ray above the surface (positive in front of the cornea).
        let above = |t: f64| {
            let p = o + d * t;
            p.z + eye.anterior.sag(p.x, p.y).s
        };
        // March from the near plane (the camera sits well in front of the eye) to the first crossing.
        let (t_max, steps) = (80.0, 800);
        let mut t0 = 0.0;
        let mut f0 = above(t0);
        for k in 1..=steps {
            let t1 = t_max * k as f64 / steps as f64;
            let f1 = above(t1);
            if f0 > 0.0 && f1 <= 0.0 {
                let (mut a, mut b) = (t0, t1);
                for _ in 0..50 {
                    let m = 0.5 * (a + b);
                    if above(m) > 0.0 { a = m } else { b = m }
                }
                let p = o + d * (0.5 * (a + b));
                return (p.x.hypot(p.y) <= limbus).then_some([p.x, p.y]);
            }
            (t0, f0) = (t1, f1);
        }
        None
    }
}

/// The anterior-surface point over planar (x, y).
pub fn surface_point(eye: &Eye, p: [f64; 2]) -> [f64; 3] {
    [p[0], p[1], -eye.anterior.sag(p[0], p[1]).s]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Camera;

    #[test]
    fn pick_inverts_projection_in_both_cameras() {
        let eye = Eye::default_eye();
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
}
