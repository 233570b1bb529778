//! CPU picture of a map with its colour legend, so a PNG is readable on its own (what it shows, in which
//! unit, computed from what). Orientation: examiner's view, TABO: 0 deg to the right, 90 deg up.

use std::path::Path;

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont, point};
use image::{Rgb, RgbImage};

use super::colour::ColourScale;
use super::map::Map;
use crate::error::Error;

/// Text drawing on an RGB image with the fonts egui ships (no font file to install).
pub struct TextPainter {
    sans: FontRef<'static>,
    mono: FontRef<'static>,
}

impl TextPainter {
    pub fn new() -> Result<Self, Error> {
        let load = |bytes: &'static [u8], name: &str| {
            FontRef::try_from_slice(bytes).map_err(|e| Error::Invalid(format!("built-in font {name} unreadable: {e}")))
        };
        Ok(Self {
            sans: load(epaint_default_fonts::UBUNTU_LIGHT, "Ubuntu-Light")?,
            mono: load(epaint_default_fonts::HACK_REGULAR, "Hack-Regular")?,
        })
    }

    /// Width in pixels of `text` at `size`: where `draw` leaves its caret, kerning included.
    pub fn width(&self, text: &str, size: f32, mono: bool) -> f32 {
        let font = if mono { &self.mono } else { &self.sans };
        layout(&font.as_scaled(PxScale::from(size)), text, |_, _| {})
    }

    /// Split `text` at spaces into at most `max_lines` lines no wider than `width` (the last takes the rest).
    pub fn wrap(&self, text: &str, size: f32, width: f32, max_lines: usize) -> Vec<String> {
        let mut lines: Vec<String> = vec![String::new()];
        for word in text.split(' ') {
            let last = lines.last().map(|l| format!("{l} {word}")).unwrap_or_default();
            if self.width(&last, size, false) > width && lines.len() < max_lines {
                lines.push(word.to_string());
            } else if let Some(l) = lines.last_mut() {
                *l = last.trim_start().to_string();
            }
        }
        lines
    }

    /// `text` in at most `max_lines` lines no wider than `width`, at `size` or, where it does not fit, the
    /// largest smaller size (down to 60 % of it) that holds it all; below that the last line is cut short
    /// with an ellipsis. Returns the size chosen and the lines. A label of what a picture was computed from
    /// must not lose its end (a compared plan's mesh) silently off the picture's edge.
    pub fn fit(&self, text: &str, size: f32, width: f32, max_lines: usize) -> (f32, Vec<String>) {
        let fits = |size: f32, lines: &[String]| lines.iter().all(|l| self.width(l, size, false) <= width);
        let mut s = size;
        while s >= 0.6 * size {
            let lines = self.wrap(text, s, width, max_lines);
            if fits(s, &lines) {
                return (s, lines);
            }
            s -= 0.5;
        }
        let s = 0.6 * size;
        let mut lines = self.wrap(text, s, width, max_lines);
        if let Some(last) = lines.last_mut() {
            while !last.is_empty() && self.width(&format!("{last}..."), s, false) > width {
                last.pop();
            }
            last.push_str("...");
        }
        (s, lines)
    }

    /// Draw `text` with its top-left corner at (x, y).
    // Position, size, colour and face are each a plain value at every one of the callers' 19 labels.
    #[allow(clippy::too_many_arguments)]
    pub fn draw(&self, img: &mut RgbImage, text: &str, x: f32, y: f32, size: f32, colour: [u8; 3], mono: bool) {
        let font = if mono { &self.mono } else { &self.sans };
        let scaled = font.as_scaled(PxScale::from(size));
        let baseline = y + scaled.ascent();
        layout(&scaled, text, |id, caret| {
            let glyph = id.with_scale_and_position(PxScale::from(size), point(x + caret, baseline));
            let Some(outline) = font.outline_glyph(glyph) else { return };
            let bounds = outline.px_bounds();
            outline.draw(|gx, gy, coverage| {
                let px = bounds.min.x as i64 + gx as i64;
                let py = bounds.min.y as i64 + gy as i64;
                if px < 0 || py < 0 || px >= img.width() as i64 || py >= img.height() as i64 {
                    return;
                }
                let p = img.get_pixel_mut(px as u32, py as u32);
                for k in 0..3 {
                    p.0[k] = (p.0[k] as f32 * (1.0 - coverage) + colour[k] as f32 * coverage).round() as u8;
                }
            });
        });
    }
}

/// Lays `text` out on one line: calls `glyph` with each glyph and its caret (from 0, kerned against the
/// glyph before) and returns where the caret ends. `width` and `draw` both go through here, so a measured
/// line is as wide as the drawn one.
fn layout<F: Font, S: ScaleFont<F>>(scaled: &S, text: &str, mut glyph: impl FnMut(GlyphId, f32)) -> f32 {
    let mut caret = 0.0;
    let mut prev = None;
    for ch in text.chars() {
        let id = scaled.glyph_id(ch);
        if let Some(p) = prev {
            caret += scaled.kern(p, id);
        }
        prev = Some(id);
        glyph(id, caret);
        caret += scaled.h_advance(id);
    }
    caret
}

/// Where the parts of a map picture are, so tests can look at them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapLayout {
    pub width: u32,
    pub height: u32,
    pub disc_centre: (f64, f64),
    pub disc_radius_px: f64,
    pub legend_x: u32,
    pub legend_top: u32,
    pub legend_bottom: u32,
    pub legend_width: u32,
}

impl MapLayout {
    pub fn new(width: u32, height: u32) -> Self {
        let title_h = 78.0;
        let side = (height as f64 - title_h - 40.0).min(width as f64 - 230.0).max(50.0);
        let disc_radius_px = side / 2.0;
        let disc_centre = (30.0 + disc_radius_px, title_h + 20.0 + disc_radius_px);
        let legend_x = (30.0 + side + 50.0) as u32;
        Self {
            width,
            height,
            disc_centre,
            disc_radius_px,
            legend_x,
            legend_top: (title_h + 20.0) as u32,
            legend_bottom: (title_h + 20.0 + side) as u32,
            legend_width: 36,
        }
    }

    /// Pixel of a point (mm) of a map whose outer radius is `max_radius_mm`.
    pub fn pixel_of(&self, x_mm: f64, y_mm: f64, max_radius_mm: f64) -> (f64, f64) {
        let k = self.disc_radius_px / max_radius_mm;
        (self.disc_centre.0 + x_mm * k, self.disc_centre.1 - y_mm * k)
    }
}

fn fill_rect(img: &mut RgbImage, x0: u32, y0: u32, x1: u32, y1: u32, c: [u8; 3]) {
    for y in y0.min(img.height())..y1.min(img.height()) {
        for x in x0.min(img.width())..x1.min(img.width()) {
            img.put_pixel(x, y, Rgb(c));
        }
    }
}

/// The pictures' size limits (`map` and `render` alike): `render`'s top is wgpu's default texture limit (8192),
/// and a map the same size as a render can be put beside it.
pub const IMAGE_MIN_PX: (u32, u32) = (400, 300);
pub const IMAGE_MAX_PX: u32 = 8192;

/// Check a picture's size against `IMAGE_MIN_PX` and `IMAGE_MAX_PX`.
pub fn check_image_size(width: u32, height: u32) -> Result<(), Error> {
    let (w0, h0) = IMAGE_MIN_PX;
    if (w0..=IMAGE_MAX_PX).contains(&width) && (h0..=IMAGE_MAX_PX).contains(&height) {
        Ok(())
    } else {
        Err(Error::Invalid(format!(
            "image size {width}x{height} must lie within {w0}x{h0} .. {IMAGE_MAX_PX}x{IMAGE_MAX_PX}"
        )))
    }
}

/// Draw a map with its legend. `title` is the first line (what and whose); the map's `source` follows.
pub fn render_map(map: &Map, scale: &ColourScale, title: &str, width: u32, height: u32) -> Result<RgbImage, Error> {
    check_image_size(width, height)?;
    let text = TextPainter::new()?;
    let layout = MapLayout::new(width, height);
    let mut img = RgbImage::from_pixel(width, height, Rgb([255, 255, 255]));
    let dark = [20, 20, 20];
    text.draw(&mut img, title, 20.0, 10.0, 26.0, dark, false);
    // The source line can be long (a difference map names both plans): at most two lines that fit the width.
    let (size, lines) = text.fit(&map.source, 15.0, width as f32 - 40.0, 2);
    for (k, l) in lines.iter().enumerate() {
        text.draw(&mut img, l, 20.0, 42.0 + 1.13 * size * k as f32, size, [70, 70, 70], false);
    }
    // The map disc.
    let r_mm = map.grid.max_radius_mm;
    let (cx, cy) = layout.disc_centre;
    let rp = layout.disc_radius_px;
    for py in (cy - rp).floor().max(0.0) as u32..((cy + rp).ceil() as u32).min(height) {
        for px in (cx - rp).floor().max(0.0) as u32..((cx + rp).ceil() as u32).min(width) {
            let x_mm = (px as f64 + 0.5 - cx) / rp * r_mm;
            let y_mm = (cy - (py as f64 + 0.5)) / rp * r_mm;
            if let Some(v) = map.value_at(x_mm, y_mm) {
                img.put_pixel(px, py, Rgb(scale.colour_of(v)));
            }
        }
    }
    // Outline and meridian labels.
    for k in 0..2000 {
        let t = std::f64::consts::TAU * k as f64 / 2000.0;
        let (px, py) = (cx + (rp + 1.0) * t.cos(), cy - (rp + 1.0) * t.sin());
        if px >= 0.0 && py >= 0.0 && (px as u32) < width && (py as u32) < height {
            img.put_pixel(px as u32, py as u32, Rgb([60, 60, 60]));
        }
    }
    for deg in [0, 90, 180, 270] {
        let t = (deg as f64).to_radians();
        let label = format!("{deg}");
        let w = text.width(&label, 14.0, true) as f64;
        let (px, py) = (cx + (rp + 12.0) * t.cos() - w / 2.0, cy - (rp + 12.0) * t.sin() - 8.0);
        text.draw(&mut img, &label, px.clamp(0.0, width as f64 - w) as f32, py.max(0.0) as f32, 14.0, dark, true);
    }
    let diameter = format!("{:.1} mm", 2.0 * r_mm);
    text.draw(&mut img, &diameter, 20.0, (height - 26) as f32, 14.0, [70, 70, 70], false);
    draw_legend(&mut img, &text, scale, layout.legend_x, layout.legend_top, layout.legend_bottom, layout.legend_width);
    Ok(img)
}

/// A colour legend: bins from the bottom (lowest) to the top, tick labels on the right, the unit above.
pub fn draw_legend(
    img: &mut RgbImage,
    text: &TextPainter,
    scale: &ColourScale,
    x: u32,
    top: u32,
    bottom: u32,
    width: u32,
) {
    let dark = [20, 20, 20];
    let n = scale.colours.len();
    let (lt, lb) = (top as f64, bottom as f64);
    let bin_h = (lb - lt) / n as f64;
    for (b, &c) in scale.colours.iter().enumerate() {
        let y1 = lb - b as f64 * bin_h;
        let y0 = y1 - bin_h;
        fill_rect(img, x, y0.round() as u32, x + width, y1.round() as u32, c);
    }
    let (lo, hi) = (scale.min(), scale.max());
    for tick in &scale.ticks {
        let y = lb - (tick.value - lo) / (hi - lo) * (lb - lt);
        let tx = x + width;
        fill_rect(img, tx, y.round() as u32, tx + 6, y.round() as u32 + 1, dark);
        text.draw(img, &tick.label, (tx + 9) as f32, (y - 8.0) as f32, 14.0, dark, true);
    }
    text.draw(img, &scale.unit, x as f32, (top as f32 - 20.0).max(0.0), 15.0, dark, false);
}

/// Render and write a PNG.
pub fn write_map_png(map: &Map, scale: &ColourScale, title: &str, size: (u32, u32), out: &Path) -> Result<(), Error> {
    let img = render_map(map, scale, title, size.0, size.1)?;
    img.save_with_format(out, image::ImageFormat::Png).map_err(|e| match e {
        image::ImageError::IoError(source) => Error::Write { path: out.to_path_buf(), source },
        other => Error::Image { path: out.to_path_buf(), message: other.to_string() },
    })
}

#[cfg(test)]
mod tests {
    use super::{TextPainter, check_image_size};

    /// A measured line ends where the drawn one does: the last inked column lies within a pixel or two of
    /// the measured width (a glyph's ink can overhang its advance by a little, never by a glyph).
    #[test]
    fn measured_width_is_the_drawn_width() {
        let painter = TextPainter::new().expect("fonts");
        for (text, mono) in [("AVAWAY To Ta", false), ("Sim-K 43.25 / 43.75 D", false), ("xx 0.5 D", true)] {
            let width = painter.width(text, 18.0, mono);
            let mut img = image::RgbImage::from_pixel(600, 40, image::Rgb([255, 255, 255]));
            painter.draw(&mut img, text, 10.0, 5.0, 18.0, [0, 0, 0], mono);
            let last_inked = (0..img.width())
                .rev()
                .find(|&x| (0..img.height()).any(|y| img.get_pixel(x, y).0[0] < 200))
                .expect("something drawn");
            let ends = 10.0 + width;
            assert!((last_inked as f32 - ends).abs() < 3.0, "{text}: ink ends at {last_inked}, measured {ends}");
        }
    }

    #[test]
    fn maps_and_renders_share_one_size_range() {
        assert!(check_image_size(8192, 8192).is_ok() && check_image_size(400, 300).is_ok());
        for (w, h) in [(8193, 300), (400, 8193), (399, 300), (400, 299), (0, 0)] {
            let e = check_image_size(w, h).expect_err("out of range").to_string();
            assert!(e.contains(&format!("{w}x{h}")) && e.contains("8192x8192"), "{e}");
        }
    }

    #[test]
    fn a_long_label_shrinks_to_fit_and_is_cut_visibly_only_past_that() {
        let text = TextPainter::new().expect("fonts");
        let label = "A: default schematic eye | RK 4 incisions, 3 mm optical zone: 4 radial OZ 3 mm to 9 mm from 0 deg, 90 % | Standard mesh, Quadratic wedges | B: default schematic eye | paired 60 deg arcs at 7 mm: paired arcs 60 deg at 7 mm on 90 deg, 90 % | Preview mesh, Linear wedges";
        let width = 600.0;
        // At 15 px it needs three lines of 600 px; in two, it takes a smaller size and keeps every word.
        assert!(text.wrap(label, 15.0, width, 3).len() == 3);
        let (size, lines) = text.fit(label, 15.0, width, 2);
        assert!((9.0..15.0).contains(&size), "{size}");
        assert!(lines.len() <= 2);
        assert!(lines.iter().all(|l| text.width(l, size, false) <= width), "{lines:?}");
        assert_eq!(lines.join(" "), label);
        // A label that fits keeps its size.
        assert_eq!(
            text.fit("default schematic eye", 15.0, width, 2),
            (15.0, vec!["default schematic eye".to_string()])
        );
        // One that cannot fit even at 60 % ends in an ellipsis, inside the width.
        let (size, lines) = text.fit(&label.repeat(3), 15.0, width, 2);
        assert_eq!(size, 9.0);
        let last = lines.last().expect("a line");
        assert!(last.ends_with("...") && text.width(last, size, false) <= width, "{last}");
    }
}
