//! Cameras: the topographer's top view (orthographic, examiner's view: 0 deg right, 90 deg up) and a lit
//! orbit view of the 3D cornea.

use glam::{Mat4, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraKind {
    Top,
    Orbit,
}

/// Camera state (the window's orbit controls change azimuth, elevation and zoom).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub kind: CameraKind,
    /// Orbit: angle about the optical axis from +x (deg) and above the limbal plane (deg).
    pub azimuth_deg: f32,
    pub elevation_deg: f32,
    /// Half the visible height at the cornea, mm.
    pub half_height_mm: f32,
}

impl Camera {
    pub fn top(half_height_mm: f32) -> Self {
        Self { kind: CameraKind::Top, azimuth_deg: -90.0, elevation_deg: 90.0, half_height_mm }
    }
    pub fn orbit(half_height_mm: f32) -> Self {
        Self { kind: CameraKind::Orbit, azimuth_deg: -90.0, elevation_deg: 35.0, half_height_mm }
    }

    /// Pixel (x right, y down) of a world point in the top view of a `width` x `height` image.
    pub fn top_pixel(&self, x_mm: f32, y_mm: f32, width: u32, height: u32) -> (f32, f32) {
        let aspect = width as f32 / height as f32;
        let h = self.half_height_mm * (1.0 / aspect).max(1.0);
        let k = 0.5 * height as f32 / h;
        (0.5 * width as f32 + x_mm * k, 0.5 * height as f32 - y_mm * k)
    }

    /// World-to-clip matrix for an image of `aspect` = width / height, and the light direction (towards the
    /// light, in world space: from the viewer, so surfaces facing the viewer show their true colour).
    pub fn matrices(&self, aspect: f32) -> (Mat4, Vec3) {
        let target = Vec3::new(0.0, 0.0, -1.5);
        // Show at least half_height_mm either side of the centre in both directions.
        let h = self.half_height_mm * (1.0 / aspect).max(1.0);
        match self.kind {
            CameraKind::Top => {
                let view = Mat4::look_at_rh(Vec3::new(0.0, 0.0, 20.0), Vec3::new(0.0, 0.0, 0.0), Vec3::Y);
                let proj = Mat4::orthographic_rh(-h * aspect, h * aspect, -h, h, 0.1, 60.0);
                (proj * view, Vec3::Z)
            }
            CameraKind::Orbit => {
                let (az, el) = (self.azimuth_deg.to_radians(), self.elevation_deg.to_radians());
                let dir = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                let distance = 40.0;
                let eye = target + dir * distance;
                let view = Mat4::look_at_rh(eye, target, Vec3::Z);
                let fov = 2.0 * (h / distance).atan();
                let proj = Mat4::perspective_rh(fov, aspect, 1.0, 100.0);
                (proj * view, dir)
            }
        }
    }
}
