//! The 3D viewport: the renderer's offscreen frame (the same path the headless export uses) copied into the
//! window by a paint callback (`blit`), overlays of the plan being edited, and the mouse: drawing cuts, dragging handles, orbit and zoom.

use std::sync::Arc;

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, StrokeKind, Vec2};
use eframe::egui_wgpu;

use keratoplan_core::mesh::Resolution;
use keratoplan_core::optics::ColourScale;
use keratoplan_core::plan::Incision;
use keratoplan_render::{Camera, CameraKind, Frame, Gpu, Renderer, Scene, View};

use super::blit::{Blit, BlitSource};
use super::pick::{Projection, surface_point};
use super::state::{Freshness, PerPlan, PlanId, Planner};
use super::tools::{HandleKind, Tool, drag_handle, handle_near, handles, incision_from_drag, incision_near};
use super::worker::{Published, SceneSpec};

/// How results are drawn (shared by both panels in compare mode: linked cameras, one scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewSettings {
    pub view: View,
    pub displacement_scale: f64,
    pub camera: Camera,
}

impl Default for ViewSettings {
    fn default() -> Self {
        Self {
            view: View::Refraction,
            displacement_scale: keratoplan_render::DEFAULT_DISPLACEMENT_SCALE,
            camera: Camera::top(6.3),
        }
    }
}

pub const VIEWS: [View; 5] = [View::Refraction, View::Displacement, View::Axial, View::Tangential, View::Elevation];

/// A scene built for one publication and view.
struct CachedScene {
    source: Arc<Published>,
    view: View,
    displacement_scale: f64,
    scene: Arc<Scene>,
}

#[derive(Debug, Clone, PartialEq)]
struct RenderKey {
    scene: usize,
    camera: Camera,
    size: [u32; 2],
    scale: (f64, f64, usize),
    background: [f64; 3],
}

/// The viewport's colours for the window's theme: a neutral dark grey behind the cornea under the dark
/// theme (white glared beside its panels), white under the light one as in the exported pictures, and
/// text that reads on each.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backdrop {
    /// The frame's clear colour, 0 to 1 per channel as the frame stores it.
    pub clear: [f64; 3],
    pub text: Color32,
    pub warning: Color32,
    pub problem: Color32,
}

impl Backdrop {
    pub fn for_theme(visuals: &egui::Visuals) -> Self {
        if visuals.dark_mode {
            let grey = 48.0 / 255.0;
            Self {
                clear: [grey; 3],
                text: Color32::from_gray(230),
                warning: Color32::from_rgb(255, 165, 70),
                problem: Color32::from_rgb(255, 120, 120),
            }
        } else {
            Self {
                clear: keratoplan_render::renderer::WHITE,
                text: Color32::BLACK,
                warning: Color32::from_rgb(200, 90, 0),
                problem: Color32::from_rgb(200, 0, 0),
            }
        }
    }

    pub fn clear_colour(&self) -> Color32 {
        let c = self.clear.map(|v| (v * 255.0).round() as u8);
        Color32::from_rgb(c[0], c[1], c[2])
    }
}

/// One panel's rendered frame and how to draw it.
#[derive(Default)]
struct PanelTexture {
    source: Option<BlitSource>,
    key: Option<RenderKey>,
    frame: Option<Frame>,
}

/// A mouse drag in progress.
#[derive(Debug, Clone)]
pub struct Drag {
    pub slot: PlanId,
    pub start: [f64; 2],
    pub trail: Vec<[f64; 2]>,
    pub mode: DragMode,
    /// Why the drafted incision cannot be made (shown beside the pointer).
    pub problem: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DragMode {
    Draw(Tool),
    Handle { incision: usize, kind: HandleKind },
    Orbit,
}

/// The GPU side of the window: the device egui draws with, our renderer, the panel textures.
pub struct GpuView {
    pub gpu: Gpu,
    pub renderer: Renderer,
    blit: Arc<Blit>,
    scenes: PerPlan<Option<CachedScene>>,
    panels: PerPlan<PanelTexture>,
    /// Time of the last frame render (ms), for the status line.
    pub last_render_ms: f64,
    /// Offscreen renders so far (a panel is re-rendered only when its result, view, camera or size changes).
    pub renders: u64,
    /// Per panel: the drawn surface's sag changes at overlay points, memoised for its scene.
    heights: PerPlan<Heights>,
}

/// Sag changes of a scene's drawn surface (`Scene::surface`) on a 0.01 mm lattice of planar points. The
/// overlays (every incision's path, the snap circle, handles) are the same points frame after frame, and
/// each value is a local surface fit of a few microseconds, so each is fitted once per scene.
#[derive(Default)]
struct Heights {
    /// The scene the values are of (held, so that no other scene can take its address).
    scene: Option<Arc<Scene>>,
    delta: std::collections::HashMap<(i32, i32), f64>,
}

/// Lattice spacing of `Heights` (mm): the sag change varies by well under a micrometre across it.
const HEIGHT_LATTICE_MM: f64 = 0.01;

impl Heights {
    /// The drawn point over planar `p`: on the scene's displaced, exaggerated surface where there is a
    /// scene, else on the eye's reference surface.
    fn point(&mut self, scene: Option<&Arc<Scene>>, eye: &keratoplan_core::cornea::Eye, p: [f64; 2]) -> [f64; 3] {
        let Some(scene) = scene.filter(|s| s.displacement_scale != 0.0) else { return surface_point(eye, p) };
        if !self.scene.as_ref().is_some_and(|s| Arc::ptr_eq(s, scene)) || self.delta.len() > 200_000 {
            self.scene = Some(Arc::clone(scene));
            self.delta.clear();
        }
        let key = ((p[0] / HEIGHT_LATTICE_MM).round() as i32, (p[1] / HEIGHT_LATTICE_MM).round() as i32);
        let delta = *self.delta.entry(key).or_insert_with(|| {
            let q = [f64::from(key.0) * HEIGHT_LATTICE_MM, f64::from(key.1) * HEIGHT_LATTICE_MM];
            scene.drawn_sag_change(q[0], q[1])
        });
        scene.displaced_with(&eye.anterior, p[0], p[1], delta)
    }
}

impl GpuView {
    pub fn new(rs: &egui_wgpu::RenderState) -> Self {
        let info = rs.adapter.get_info();
        let gpu = Gpu {
            device: rs.device.clone(),
            queue: rs.queue.clone(),
            adapter: format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type),
        };
        let renderer = Renderer::new(&gpu);
        Self {
            gpu,
            renderer,
            blit: Arc::new(Blit::new(&rs.device, rs.target_format)),
            scenes: PerPlan([None, None]),
            panels: PerPlan([PanelTexture::default(), PanelTexture::default()]),
            last_render_ms: 0.0,
            renders: 0,
            heights: PerPlan([Heights::default(), Heights::default()]),
        }
    }

    /// The scene of the result shown for slot k (rebuilt only when the result or the view changes).
    pub fn scene(&mut self, planner: &Planner, k: PlanId, settings: &ViewSettings) -> Option<Arc<Scene>> {
        let published = planner.slots[k].shown.as_ref()?;
        let outcome = published.result.as_ref().ok()?;
        let fresh = self.scenes[k].as_ref().is_some_and(|c| {
            Arc::ptr_eq(&c.source, published)
                && c.view == settings.view
                && c.displacement_scale == settings.displacement_scale
        });
        if !fresh {
            // The worker built it already if it knew the view; else build it here (after a view change), from
            // the eye the result was computed for.
            let wanted = SceneSpec { view: settings.view, displacement_scale: settings.displacement_scale };
            let prebuilt =
                published.scene.as_ref().and_then(|built| (built.spec == wanted).then(|| Arc::clone(&built.scene)));
            let scene = prebuilt.unwrap_or_else(|| {
                let (view, scale) = (settings.view, settings.displacement_scale);
                Arc::new(Scene::new(outcome, &published.eye.anterior, &published.plan.name, view, scale))
            });
            self.scenes[k] = Some(CachedScene {
                source: Arc::clone(published),
                view: settings.view,
                displacement_scale: settings.displacement_scale,
                scene,
            });
        }
        self.scenes[k].as_ref().map(|c| Arc::clone(&c.scene))
    }

    /// The frame last rendered for slot k's panel (what its paint callback copies into the window).
    pub fn shown_frame(&self, k: PlanId) -> Option<&Frame> {
        self.panels[k].frame.as_ref()
    }

    /// The frame of slot k's scene at the given size, re-rendered only when something changed.
    fn texture(
        &mut self,
        k: PlanId,
        scene: &Arc<Scene>,
        camera: &Camera,
        scale: &ColourScale,
        size: [u32; 2],
        background: [f64; 3],
    ) -> Option<BlitSource> {
        let key = RenderKey {
            scene: Arc::as_ptr(scene) as usize,
            camera: *camera,
            size,
            scale: (scale.min(), scale.max(), scale.colours.len()),
            background,
        };
        let panel = &mut self.panels[k];
        if panel.key.as_ref() == Some(&key) && panel.source.is_some() {
            return panel.source.clone();
        }
        let t = std::time::Instant::now();
        // Rendered at the panel's size in physical pixels and copied texel for pixel (`blit`).
        let frame = self.renderer.render_on(&self.gpu, scene, camera, scale, size, background);
        let source = self.blit.source(&self.gpu.device, &frame.texture);
        panel.source = Some(source.clone());
        panel.key = Some(key);
        panel.frame = Some(frame);
        self.last_render_ms = t.elapsed().as_secs_f64() * 1e3;
        self.renders += 1;
        Some(source)
    }
}

/// What the viewport asks the app to do after the frame.
#[derive(Debug, Default)]
pub struct ViewportResponse {
    pub hovered_mm: Option<[f64; 2]>,
    /// The one-line hint drawn across the viewport (an empty plan's), if any.
    pub hint: Option<&'static str>,
    /// Where the panel was drawn.
    pub rect: Option<Rect>,
}

fn to_screen(rect: Rect, proj: &Projection, p: [f64; 3]) -> Option<Pos2> {
    proj.to_pixel(p).map(|q| rect.min + Vec2::new(q[0], q[1]))
}

/// Draw one plan panel and handle its mouse input.
#[allow(clippy::too_many_arguments)]
pub fn show_panel(
    ui: &mut egui::Ui,
    planner: &mut Planner,
    gpu: &mut GpuView,
    settings: &mut ViewSettings,
    k: PlanId,
    scale: &ColourScale,
    drag: &mut Option<Drag>,
    size: Vec2,
) -> ViewportResponse {
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
    let painter = ui.painter_at(rect);
    let ppp = ui.ctx().pixels_per_point();
    let px = [(rect.width() * ppp).round().max(1.0) as u32, (rect.height() * ppp).round().max(1.0) as u32];
    let backdrop = Backdrop::for_theme(ui.visuals());
    let scene = gpu.scene(planner, k, settings);
    let texture = scene.as_ref().and_then(|scene| gpu.texture(k, scene, &settings.camera, scale, px, backdrop.clear));
    // One layer of pixels only: on a software rasterizer every full-panel layer costs tens of milliseconds.
    match texture {
        Some(source) => {
            painter.add(egui_wgpu::Callback::new_paint_callback(rect, source));
        }
        None => {
            painter.rect_filled(rect, 0.0, backdrop.clear_colour());
        }
    }
    let proj = Projection::new(&settings.camera, rect.width(), rect.height());
    let eye = Arc::clone(&planner.eye);
    // Overlays and picking on the surface as drawn (displaced and exaggerated), not the reference one:
    // in the 3D view at x20 they would lie up to a millimetre off the cuts the GPU draws.
    let heights = std::cell::RefCell::new(std::mem::take(&mut gpu.heights[k]));
    let point = |p: [f64; 2]| heights.borrow_mut().point(scene.as_ref(), &eye, p);
    let on_screen = |p: [f64; 2]| to_screen(rect, &proj, point(p));

    // Overlays: the plan being edited (it differs from the rendered one while a solve is pending), the
    // optical-zone circle the tools snap to, and the selected incision's handles.
    let fresh = planner.freshness(k);
    let slot = &planner.slots[k];
    let plan = slot.plan().clone();
    let stale = !matches!(fresh, Freshness::Current | Freshness::Refining | Freshness::DragPreview);
    let cut_colour = if stale { Color32::from_rgb(230, 120, 0) } else { Color32::from_rgb(30, 30, 30) };
    for (i, inc) in plan.incisions.iter().enumerate() {
        let selected = k == planner.active && slot.selected == Some(i);
        let stroke = if selected {
            Stroke::new(3.0, Color32::from_rgb(0, 170, 255))
        } else {
            Stroke::new(if stale { 2.0 } else { 1.0 }, cut_colour)
        };
        if let Ok(paths) = inc.paths() {
            for path in paths {
                let pts: Vec<Pos2> = path.sample(0.1).into_iter().filter_map(on_screen).collect();
                painter.add(egui::Shape::line(pts, stroke));
            }
        }
    }
    if k == planner.active && planner.tool != Tool::Select && planner.snap.enabled {
        let r = 0.5 * planner.snap.optical_zone_mm;
        let pts: Vec<Pos2> = (0..=120).filter_map(|j| on_screen(super::tools::polar(r, 3.0 * j as f64))).collect();
        painter.add(egui::Shape::dashed_line(&pts, Stroke::new(1.0, Color32::from_rgb(0, 120, 200)), 4.0, 4.0));
    }
    if k == planner.active
        && let Some(inc) = slot.selected.and_then(|i| plan.incisions.get(i))
    {
        for h in handles(inc) {
            if let Some(c) = on_screen(h.at) {
                let r = Rect::from_center_size(c, Vec2::splat(9.0));
                painter.rect_filled(r, 1.0, Color32::from_rgb(0, 170, 255));
                painter.rect_stroke(r, 1.0, Stroke::new(1.0, Color32::BLACK), StrokeKind::Outside);
            }
        }
    }
    let label = match fresh {
        Freshness::None => "solving...".to_string(),
        Freshness::Current if slot.draft.is_some() && planner.resolution != Resolution::Preview => {
            "preview mesh while drawing".to_string()
        }
        Freshness::Current => String::new(),
        Freshness::Refining => format!("preview mesh - solving the {:?} mesh...", planner.resolution).to_lowercase(),
        Freshness::DragPreview if slot.draft.is_some() => {
            "drag preview: the reference carried, not recovered".to_string()
        }
        Freshness::DragPreview => "drag preview - solving the final result...".to_string(),
        Freshness::Stale => format!("updating: the map shows {}", planner.stale_source(k)),
    };
    painter.text(
        rect.left_top() + Vec2::new(8.0, 6.0),
        egui::Align2::LEFT_TOP,
        format!("{} - {}", slot.name, plan.name),
        egui::FontId::proportional(15.0),
        backdrop.text,
    );
    if !label.is_empty() {
        painter.text(
            rect.left_top() + Vec2::new(8.0, 26.0),
            egui::Align2::LEFT_TOP,
            label,
            egui::FontId::proportional(14.0),
            backdrop.warning,
        );
    }
    // A newcomer's first question: what does a drag do here?
    let shown_hint = (k == planner.active && plan.incisions.is_empty() && drag.is_none()).then(|| planner.tool.hint());
    if let Some(text) = shown_hint {
        hint(&painter, rect, text);
    }
    if let Some(problem) = drag.as_ref().filter(|d| d.slot == k).and_then(|d| d.problem.clone()) {
        painter.text(
            rect.left_bottom() + Vec2::new(8.0, -8.0),
            egui::Align2::LEFT_BOTTOM,
            problem,
            egui::FontId::proportional(14.0),
            backdrop.problem,
        );
    }

    let mut out = ViewportResponse { rect: Some(rect), hint: shown_hint, ..Default::default() };
    let pick = |pos: Pos2| proj.pick_on(&eye, [pos.x - rect.min.x, pos.y - rect.min.y], |x, y| point([x, y])[2]);
    if let Some(pos) = response.hover_pos() {
        out.hovered_mm = pick(pos);
    }
    // Zoom with the wheel, orbit with the secondary button (or the primary in Select mode on empty space).
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            settings.camera.half_height_mm =
                (settings.camera.half_height_mm * (-scroll * 0.002).exp()).clamp(1.0, 12.0);
        }
    }
    if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
        orbit(settings, response.drag_delta());
    }
    let press_origin = ui.input(|i| i.pointer.press_origin());
    handle_primary(planner, settings, k, &response, press_origin, drag, &pick);
    gpu.heights[k] = heights.into_inner();
    out
}

/// A one-line hint across the viewport's top, on a backing that reads over the map and the background.
fn hint(painter: &egui::Painter, rect: Rect, text: &str) {
    let galley = painter.layout(
        text.to_string(),
        egui::FontId::proportional(14.0),
        Color32::WHITE,
        (rect.width() - 24.0).max(100.0),
    );
    let at = egui::pos2(rect.center().x - 0.5 * galley.size().x, rect.top() + 48.0);
    painter.rect_filled(Rect::from_min_size(at, galley.size()).expand(4.0), 4.0, Color32::from_black_alpha(200));
    painter.galley(at, galley, Color32::WHITE);
}

fn orbit(settings: &mut ViewSettings, delta: Vec2) {
    let c = &mut settings.camera;
    if c.kind == CameraKind::Top && delta.length() > 0.0 {
        *c = Camera { kind: CameraKind::Orbit, ..*c };
    }
    c.azimuth_deg = (c.azimuth_deg - 0.4 * delta.x).rem_euclid(360.0);
    c.elevation_deg = (c.elevation_deg + 0.4 * delta.y).clamp(5.0, 90.0);
}

fn handle_primary(
    planner: &mut Planner,
    settings: &mut ViewSettings,
    k: PlanId,
    response: &egui::Response,
    press_origin: Option<Pos2>,
    drag: &mut Option<Drag>,
    pick: &dyn Fn(Pos2) -> Option<[f64; 2]>,
) {
    let primary = egui::PointerButton::Primary;
    if response.drag_started_by(primary) {
        let start = press_origin.and_then(pick);
        if k != planner.active {
            planner.active = k;
        }
        let mode = match (planner.tool, start) {
            (Tool::Select, Some(p)) => {
                let slot = &planner.slots[k];
                let on_handle = slot
                    .selected
                    .and_then(|i| slot.doc.plan.incisions.get(i).map(|inc| (i, inc)))
                    .and_then(|(i, inc)| handle_near(inc, p, 0.35).map(|kind| (i, kind)));
                match on_handle {
                    Some((incision, kind)) => DragMode::Handle { incision, kind },
                    None => DragMode::Orbit,
                }
            }
            (Tool::Select, None) | (_, None) => DragMode::Orbit,
            (tool, Some(_)) => DragMode::Draw(tool),
        };
        *drag = Some(Drag { slot: k, start: start.unwrap_or([0.0, 0.0]), trail: vec![], mode, problem: None });
    }
    let Some(d) = drag.as_mut().filter(|d| d.slot == k) else {
        if response.clicked() && planner.tool == Tool::Select {
            select_at(planner, k, response, pick);
        }
        return;
    };
    if response.dragged_by(primary) {
        match d.mode {
            DragMode::Orbit => orbit(settings, response.drag_delta()),
            DragMode::Draw(tool) => {
                if let Some(p) = response.interact_pointer_pos().and_then(pick) {
                    d.trail.push(p);
                    let snap = planner.snap;
                    if let Some(inc) = incision_from_drag(tool, d.start, p, &d.trail, &snap, planner.new_depth) {
                        let mut plan = planner.slots[k].doc.plan.clone();
                        plan.incisions.push(inc);
                        d.problem = planner.set_draft(plan).err();
                    }
                }
            }
            DragMode::Handle { incision, kind } => {
                if let Some(p) = response.interact_pointer_pos().and_then(pick) {
                    let mut plan = planner.slots[k].doc.plan.clone();
                    if let Some(moved) =
                        plan.incisions.get(incision).and_then(|i| drag_handle(i, kind, p, &planner.snap))
                    {
                        plan.incisions[incision] = moved;
                        d.problem = planner.set_draft(plan).err();
                    }
                }
            }
        }
    }
    if response.drag_stopped() {
        let finished = drag.take();
        if let Some(d) = finished {
            match d.mode {
                DragMode::Orbit => {}
                DragMode::Draw(_) | DragMode::Handle { .. } => {
                    if let Some(problem) = d.problem {
                        planner.discard_draft();
                        planner
                            .error(format!("Plan {}: {problem}. The plan was left as it was.", planner.slots[k].name));
                    } else {
                        let drawn = matches!(d.mode, DragMode::Draw(_));
                        planner.commit_draft();
                        if drawn {
                            let n = planner.slots[k].doc.plan.incisions.len();
                            planner.slots[k].selected = n.checked_sub(1);
                        }
                    }
                }
            }
        }
    }
}

fn select_at(planner: &mut Planner, k: PlanId, response: &egui::Response, pick: &dyn Fn(Pos2) -> Option<[f64; 2]>) {
    planner.active = k;
    let hit = response
        .interact_pointer_pos()
        .and_then(pick)
        .and_then(|p| incision_near(&planner.slots[k].doc.plan.incisions, p, 0.3));
    planner.slots[k].selected = hit;
}

/// Screen position of a planar point of the reference surface in the last drawn panel rect (tests drive
/// the mouse with this). In the top view it is also the drawn surface's point (the view is along z); in
/// the 3D view the drawn surface is displaced and exaggerated (`Scene::displaced_point`).
pub fn panel_point(
    rect: Rect,
    settings: &ViewSettings,
    eye: &keratoplan_core::cornea::Eye,
    p: [f64; 2],
) -> Option<Pos2> {
    let proj = Projection::new(&settings.camera, rect.width(), rect.height());
    to_screen(rect, &proj, surface_point(eye, p))
}

/// Description of an incision for the editor list.
pub fn incision_label(i: usize, inc: &Incision) -> String {
    format!("{}. {}", i + 1, keratoplan_core::plan::describe_incision(inc))
}
