//! A PNG that is readable on its own: the rendered panel(s), one shared colour legend, the view, the unit,
//! the plan names and what the result was computed from.

use std::path::Path;

use image::{Rgb, RgbImage};

use super::camera::Camera;
use super::gpu::{Gpu, GpuError};
use super::renderer::Renderer;
use super::scene::Scene;
use keratoplan_core::error::Error;
use keratoplan_core::optics::{TextPainter, draw_legend};

/// Where the parts of an exported picture lie.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PictureLayout {
    pub width: u32,
    pub height: u32,
    pub title_h: u32,
    pub legend_w: u32,
    pub panels: u32,
}

impl PictureLayout {
    pub fn new(width: u32, height: u32, panels: u32) -> Self {
        Self { width, height, title_h: 78, legend_w: 150, panels: panels.max(1) }
    }
    /// Size of one rendered panel.
    pub fn panel_size(&self) -> (u32, u32) {
        ((self.width - self.legend_w) / self.panels, self.height - self.title_h)
    }
    /// Top-left corner of panel k.
    pub fn panel_origin(&self, k: u32) -> (u32, u32) {
        (k * self.panel_size().0, self.title_h)
    }
}

/// Render the scenes side by side with one scale and compose the picture.
pub fn compose(
    gpu: &Gpu,
    renderer: &Renderer,
    scenes: &[&Scene],
    camera: &Camera,
    width: u32,
    height: u32,
) -> Result<RgbImage, Error> {
    keratoplan_core::optics::check_image_size(width, height)?;
    if scenes.is_empty() {
        return Err(Error::Invalid("no scene to draw".into()));
    }
    let view = scenes[0].view;
    let scale = Scene::scale_for(view, scenes);
    let layout = PictureLayout::new(width, height, scenes.len() as u32);
    let (pw, ph) = layout.panel_size();
    let mut img = RgbImage::from_pixel(width, height, Rgb([255, 255, 255]));
    let text = TextPainter::new()?;
    let dark = [20, 20, 20];
    for (k, scene) in scenes.iter().enumerate() {
        let frame = renderer.render(gpu, scene, camera, &scale, pw, ph);
        let rgba = renderer.read_back(gpu, &frame).map_err(|e: GpuError| Error::Invalid(e.to_string()))?;
        let (ox, oy) = layout.panel_origin(k as u32);
        for (x, y, p) in rgba.enumerate_pixels() {
            img.put_pixel(ox + x, oy + y, Rgb([p.0[0], p.0[1], p.0[2]]));
        }
        text.draw(&mut img, &scene.plan_name, (ox + 12) as f32, (oy + 8) as f32, 18.0, dark, false);
        // Side by side, each panel says what it was computed from: the two plans may differ in mesh (one
        // still on its preview) or eye revision, and a header naming only the first would mislabel the other.
        if scenes.len() > 1 {
            let (size, lines) = text.fit(&scene.label, 12.0, pw as f32 - 24.0, 3);
            for (j, line) in lines.iter().enumerate() {
                let y = (oy + 32) as f32 + 1.15 * size * j as f32;
                text.draw(&mut img, line, (ox + 12) as f32, y, size, [70, 70, 70], false);
            }
        }
    }
    let title = format!("{} ({}), displacement x{}", view.title(), view.unit(), scenes[0].displacement_scale);
    text.draw(&mut img, &title, 16.0, 8.0, 24.0, dark, false);
    let from = match scenes {
        [one] => format!("{} | {}", one.label, gpu.adapter),
        _ => format!("rendered on {}; each panel names what it was computed from", gpu.adapter),
    };
    let (size, lines) = text.fit(&from, 13.0, width as f32 - 32.0, 2);
    for (k, line) in lines.iter().enumerate() {
        text.draw(&mut img, line, 16.0, 38.0 + 1.15 * size * k as f32, size, [70, 70, 70], false);
    }
    let lx = width - layout.legend_w + 20;
    draw_legend(&mut img, &text, &scale, lx, layout.title_h + 30, height - 20, 32);
    Ok(img)
}

pub fn write_png(img: &RgbImage, out: &Path) -> Result<(), Error> {
    img.save_with_format(out, image::ImageFormat::Png).map_err(|e| match e {
        image::ImageError::IoError(source) => Error::Write { path: out.to_path_buf(), source },
        other => Error::Image { path: out.to_path_buf(), message: other.to_string() },
    })
}
