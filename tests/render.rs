//! GPU rendering on whatever adapter exists (in CI: Mesa's software lavapipe/llvmpipe): the refraction view
//! of 4-incision RK shows the flattened centre in its legend bin's colour, four gaping cuts on the right
//! meridians and the legend; it matches the committed reference within a perceptual tolerance; side by side, each
//! panel carries its own "computed from" label; and the headless export needs no display.

use std::path::PathBuf;
use std::process::Command;

use image::RgbImage;
use keratoplan_core::cornea::Eye;
use keratoplan_core::plan::Preset;
use keratoplan_core::study::{SimulationOptions, simulate};
use keratoplan_render::export::{PictureLayout, compose};
use keratoplan_render::{Camera, Gpu, Renderer, Scene, View};

fn gpu() -> Gpu {
    Gpu::new().unwrap_or_else(|e| panic!("{e}"))
}

fn rk4_picture(gpu: &Gpu, width: u32, height: u32) -> (RgbImage, Scene) {
    let eye = Eye::seed_linear();
    let plan = Preset::Rk4.plan();
    let outcome = simulate(&eye, &plan, &SimulationOptions::new(keratoplan_core::mesh::Resolution::Preview), None)
        .expect("simulates");
    let scene = Scene::new(&outcome, &eye.anterior, &plan.name, View::Refraction, 15.0);
    let renderer = Renderer::new(gpu);
    let img = compose(gpu, &renderer, &[&scene], &Camera::top(6.2), width, height).expect("renders");
    (img, scene)
}

fn close(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
    (0..3).all(|k| (a[k] as i32 - b[k] as i32).abs() <= tol)
}

#[test]
fn refraction_view_of_rk4_shows_centre_cuts_and_legend() {
    let gpu = gpu();
    let (w, h) = (900, 600);
    let (img, scene) = rk4_picture(&gpu, w, h);
    let layout = PictureLayout::new(w, h, 1);
    let (pw, ph) = layout.panel_size();
    let cam = Camera::top(6.2);
    let at = |x: f32, y: f32| {
        let (px, py) = cam.top_pixel(x, y, pw, ph);
        img.get_pixel(px as u32, py as u32 + layout.title_h).0
    };
    let scale = Scene::scale_for(View::Refraction, &[&scene]);
    // The apex value of the scene (the vertex nearest the axis) and its bin's colour.
    let apex = scene
        .vertices
        .iter()
        .filter(|v| v.kind < 0.5)
        .min_by(|a, b| (a.position[0].hypot(a.position[1])).total_cmp(&b.position[0].hypot(b.position[1])))
        .expect("vertices");
    assert!(apex.value < -0.5, "RK flattens the centre: {}", apex.value);
    let expected = scale.colour_of(f64::from(apex.value));
    let centre = at(0.3, 0.3);
    assert!(close(centre, expected, 8), "centre {centre:?} vs legend bin {expected:?}");
    assert!(expected[2] > expected[0], "flattening is drawn blue");
    // Four gaping cuts: dark wall pixels on the 0, 90, 180 and 270 deg meridians at r = 3.2 mm, none between.
    let dark = |p: [u8; 3]| p[0] < 70 && p[1] < 70 && p[2] < 70;
    let near_dark = |x: f32, y: f32| {
        let (px, py) = cam.top_pixel(x, y, pw, ph);
        (-4i32..=4).any(|d| {
            let (qx, qy) = ((px as i32 + d) as u32, (py as i32 + d) as u32 + layout.title_h);
            dark(img.get_pixel(qx, py as u32 + layout.title_h).0) || dark(img.get_pixel(px as u32, qy).0)
        })
    };
    for deg in [0.0f32, 90.0, 180.0, 270.0] {
        let (s, c) = deg.to_radians().sin_cos();
        assert!(near_dark(3.2 * c, 3.2 * s), "no gaping cut at {deg} deg");
    }
    for deg in [45.0f32, 135.0, 225.0, 315.0] {
        let (s, c) = deg.to_radians().sin_cos();
        assert!(!near_dark(3.2 * c, 3.2 * s), "a dark gap where no cut is, at {deg} deg");
    }
    // The legend: its column shows the lowest and the highest bin colours.
    let lx = w - layout.legend_w + 20 + 16;
    assert!(close(img.get_pixel(lx, h - 24).0, scale.colours[0], 2), "legend bottom");
    assert!(close(img.get_pixel(lx, layout.title_h + 34).0, scale.colours[scale.colours.len() - 1], 2), "legend top");
}

#[test]
fn picture_matches_the_reference_within_tolerance() {
    let gpu = gpu();
    let (img, _) = rk4_picture(&gpu, 900, 600);
    let reference_path = PathBuf::from("tests/reference/rk4_refraction_top.png");
    let out_dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("render-test-output");
    std::fs::create_dir_all(&out_dir).expect("output dir");
    let reference = image::open(&reference_path)
        .unwrap_or_else(|e| {
            img.save(out_dir.join("rk4_refraction_top.actual.png")).ok();
            panic!(
                "no reference image {} ({e}); the actual image is in {}",
                reference_path.display(),
                out_dir.display()
            )
        })
        .to_rgb8();
    assert_eq!(reference.dimensions(), img.dimensions());
    // Perceptual tolerance: software rasterisers differ in edge pixels and rounding, so count pixels whose
    // colour moved by more than 48 (sum over channels) and allow 1.5 % of them.
    let mut diff = RgbImage::new(img.width(), img.height());
    let mut off = 0usize;
    for (x, y, p) in img.enumerate_pixels() {
        let q = reference.get_pixel(x, y);
        let d: i32 = (0..3).map(|k| (p.0[k] as i32 - q.0[k] as i32).abs()).sum();
        if d > 48 {
            off += 1;
        }
        let v = (d.min(255)) as u8;
        diff.put_pixel(x, y, image::Rgb([v, v, v]));
    }
    let fraction = off as f64 / (img.width() * img.height()) as f64;
    if fraction > 0.015 {
        img.save(out_dir.join("rk4_refraction_top.actual.png")).ok();
        diff.save(out_dir.join("rk4_refraction_top.diff.png")).ok();
        panic!(
            "{:.2} % of pixels differ from the reference; actual and difference images written to {}",
            fraction * 100.0,
            out_dir.display()
        );
    }
}

#[test]
fn headless_export_needs_no_display() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = dir.path().join("compare.png");
    let run = Command::new(env!("CARGO_BIN_EXE_keratoplan"))
        .args([
            "render",
            "--mesh",
            "preview",
            "--view",
            "displacement",
            "--size",
            "800x500",
            "--compare",
            "assets/plans/arcs60-oz7.json",
        ])
        .arg("--out")
        .arg(&out)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("binary runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let img = image::open(&out).expect("PNG written").to_rgb8();
    assert_eq!(img.dimensions(), (800, 500));
    // Two panels: each has a coloured (not white) cornea.
    let layout = PictureLayout::new(800, 500, 2);
    let (pw, ph) = layout.panel_size();
    for k in 0..2 {
        let (ox, oy) = layout.panel_origin(k);
        let p = img.get_pixel(ox + pw / 2, oy + ph / 2).0;
        assert!(p != [255, 255, 255], "panel {k} is empty");
        // The whole cornea, limbus included: nothing drawn in the panel's outer columns (the orbit view
        // framed 5 mm either side, and side by side the panels are narrower than tall).
        for x in [ox + 1, ox + pw - 2] {
            let drawn = (oy + 60..oy + ph).filter(|&y| img.get_pixel(x, y).0 != [255, 255, 255]).count();
            assert_eq!(drawn, 0, "panel {k}: {drawn} pixels drawn in column {x}, at the panel's edge");
        }
    }
}

/// Grey label pixels (the "computed from" text colour, anti-aliased) in a band of the picture.
fn label_pixels(img: &RgbImage, x: std::ops::Range<u32>, y: std::ops::Range<u32>) -> usize {
    y.flat_map(|y| x.clone().map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let p = img.get_pixel(x, y).0;
            // Text over white: grey, not the white background nor the disc's light grey.
            p.iter().all(|&c| c < 150) && p.iter().max().zip(p.iter().min()).is_some_and(|(hi, lo)| hi - lo < 12)
        })
        .count()
}

#[test]
fn side_by_side_each_panel_names_what_it_was_computed_from() {
    let gpu = gpu();
    let eye = Eye::seed_linear();
    let plan = Preset::Rk4.plan();
    let preview = simulate(&eye, &plan, &SimulationOptions::new(keratoplan_core::mesh::Resolution::Preview), None)
        .expect("simulates");
    let a = Scene::new(&preview, &eye.anterior, "A", View::Refraction, 15.0);
    let mut b = a.clone();
    b.label = format!("{} (the second panel's own label)", b.label);
    let renderer = Renderer::new(&gpu);
    let (w, h) = (2200, 1000);
    let img = compose(&gpu, &renderer, &[&a, &b], &Camera::top(6.2), w, h).expect("renders");
    let layout = PictureLayout::new(w, h, 2);
    for k in 0..2 {
        let (ox, oy) = layout.panel_origin(k);
        let band = label_pixels(&img, ox + 12..ox + 400, oy + 32..oy + 48);
        assert!(band > 150, "panel {k}: {band} label pixels under its plan name");
    }
}

/// The value under a point is the scene's own field: at a surface vertex its value, between vertices the
/// interpolation the GPU colours, and it agrees with the outcome's refractive-change map within the colour
/// scale's step (both are the same axial-power difference, sampled on different points).
#[test]
fn the_value_under_a_point_is_the_scene_s_field_there() {
    let eye = Eye::seed_linear();
    let plan = Preset::Rk4.plan();
    let outcome = simulate(&eye, &plan, &SimulationOptions::new(keratoplan_core::mesh::Resolution::Preview), None)
        .expect("simulates");
    let scene = Scene::new(&outcome, &eye.anterior, &plan.name, View::Refraction, 15.0);
    for (v, p) in scene.vertices.iter().zip(&scene.planar).filter(|(v, _)| v.kind < 0.5).step_by(37) {
        let got = scene.value_at(f64::from(p[0]), f64::from(p[1])).expect("a vertex lies on the surface");
        assert!((got - f64::from(v.value)).abs() < 1e-4, "at {p:?}: {got} against the vertex's {}", v.value);
    }
    let step = {
        let s = Scene::scale_for(View::Refraction, &[&scene]);
        s.edges[1] - s.edges[0]
    };
    let map = &outcome.refractive_change_map;
    let mut compared = 0;
    for r in [0.0, 0.6, 1.1, 2.5, 3.6] {
        for deg in [20.0f64, 45.0, 100.0, 200.0, 300.0] {
            let (x, y) = (r * deg.to_radians().cos(), r * deg.to_radians().sin());
            let (Some(shown), Some(mapped)) = (scene.value_at(x, y), map.value_at(x, y)) else { continue };
            assert!(
                (shown - mapped).abs() <= step,
                "at ({x:.2}, {y:.2}): scene {shown} D, map {mapped} D, step {step}"
            );
            compared += 1;
        }
    }
    assert!(compared >= 20, "only {compared} points compared");
    assert_eq!(scene.value_at(20.0, 0.0), None, "off the cornea");
}

/// On the scleral shell the cornea is drawn as before and the shell around it in the neutral ivory, with
/// the limbus marked: the pixel beyond the limbus has the shell's colour (shaded), and the shell gives no
/// value under the pointer (its vertices are no part of the corneal map).
#[test]
fn the_scleral_shell_is_drawn_in_a_neutral_colour_outside_the_map() {
    let gpu = gpu();
    let mut eye = Eye::seed_linear();
    eye.boundary = keratoplan_core::cornea::Boundary::Sclera;
    let plan = Preset::Rk4.plan();
    let outcome = simulate(&eye, &plan, &SimulationOptions::new(keratoplan_core::mesh::Resolution::Preview), None)
        .expect("simulates");
    let scene = Scene::new(&outcome, &eye.anterior, &plan.name, View::Refraction, 15.0);
    assert!(scene.vertices.iter().any(|v| v.kind > 1.5), "no shell vertices");
    assert!(scene.value_at(2.0, 0.0).is_some(), "the cornea has values");
    assert_eq!(scene.value_at(6.6, 0.0), None, "the shell has no value of the map");
    assert!(scene.label.contains("sclera"), "the label names the boundary: {}", scene.label);
    let renderer = Renderer::new(&gpu);
    let (w, h) = (900, 600);
    let cam = Camera::top(7.5);
    let img = compose(&gpu, &renderer, &[&scene], &cam, w, h).expect("renders");
    let layout = PictureLayout::new(w, h, 1);
    let (pw, ph) = layout.panel_size();
    let (px, py) = cam.top_pixel(0.0, 6.6, pw, ph);
    let p = img.get_pixel(px as u32, py as u32 + layout.title_h).0;
    // Ivory (0.80, 0.78, 0.72) shaded: red and green nearly equal, above blue, and not a map colour.
    let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
    assert!((r - g).abs() <= 12 && r > b && r - b < 60 && r > 80, "shell pixel {p:?}");
}

/// The picture's surface values come from the surfaces the numbers were measured on, the stress-free
/// reference's offsets included: the axial view of a stress-free eye at the apex shows the incised central
/// power simulate reports (before, the scene refitted the surface from the displacements alone, without the
/// reference's offsets, and showed another cornea's power).
#[test]
fn the_axial_view_of_a_stress_free_eye_shows_the_power_simulate_measured() {
    use keratoplan_core::cornea::Reference;
    let mut eye = Eye::seed_linear();
    eye.reference = Reference::StressFree;
    let plan = Preset::Rk4.plan();
    let outcome = simulate(&eye, &plan, &SimulationOptions::new(keratoplan_core::mesh::Resolution::Preview), None)
        .expect("simulates");
    assert!(outcome.reference.iterations > 0, "the reference was recovered");
    let scene = Scene::new(&outcome, &eye.anterior, &plan.name, View::Axial, 15.0);
    let apex = scene.value_at(0.0, 0.0).expect("the apex is on the surface");
    let central = outcome.intact.central_power_d + outcome.central_change_d;
    println!("axial view at the apex {apex:.4} D, simulate's central power {central:.4} D");
    assert!((apex - central).abs() < 0.05, "the axial view shows {apex} D at the apex, simulate {central} D");
}
