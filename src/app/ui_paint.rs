//! The window's own egui layer (toolbar, side panels, text, widgets) drawn by this program's pipeline
//! instead of egui-wgpu's, inside egui's render pass.
//!
//! Why: egui-wgpu 0.37's fragment shader keeps a branch for reproducible test images (four texel loads
//! with integer wrap arithmetic), chosen by a uniform. A GPU skips it; Mesa 22.3's lavapipe, the software
//! rasterizer this program runs on without a GPU, runs both sides of a branch for every pixel, and the
//! integer remainders are done lane by lane. Hovering over the window, llvmpipe spent about four times as
//! much CPU a frame with egui-wgpu's shader as with this pipeline (`shaders/ui.wgsl`, one sample a pixel).
//!
//! How: at the end of the frame's UI, the shapes of the layer the planner draws into are taken out of
//! egui's paint list and tessellated here (the work eframe would do with them), and the list gets paint
//! callbacks instead: one per run of triangles, with the layer's own callbacks (the viewports) kept in
//! between, so the order of everything drawn stays the same. Popups, menus, tooltips and dialogs live in
//! other layers, which egui-wgpu still paints, above these. Textures stay egui-wgpu's: each triangle run
//! binds the bind group egui-wgpu made for its texture, which is why the texture layout here repeats
//! egui-wgpu's (wgpu treats equal layouts as one).
//!
//! When this frame's triangles might not match egui-wgpu's textures (a texture not uploaded yet, the font
//! atlas grown or rebuilt this frame: egui-wgpu swaps those textures only while it paints), the shapes stay
//! where they were and egui-wgpu paints them as usual.

use std::collections::HashMap;
use std::ops::Range;
use std::sync::Arc;

use eframe::egui::epaint::{ClippedShape, Primitive, TextOptions};
use eframe::egui::{self, LayerId, PaintCallback, PaintCallbackInfo, Rect, Shape, TextureId};
use eframe::egui_wgpu::{self, CallbackResources, CallbackTrait, ScreenDescriptor};

use super::blit::pass_pipeline;

/// One vertex as `shaders/ui.wgsl` reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuVertex {
    pos: [f32; 2],
    uv: [f32; 2],
    /// sRGBA bytes, premultiplied, as `Color32` holds them.
    color: u32,
}

/// One run of triangles with one texture and one clip rectangle.
struct Draw {
    clip: Rect,
    indices: Range<u32>,
    base_vertex: i32,
    bind_group: wgpu::BindGroup,
}

/// A frame's triangles, uploaded once and drawn by the frame's batches.
struct FrameMeshes {
    vertices: Vec<GpuVertex>,
    indices: Vec<u32>,
    draws: Vec<Draw>,
}

/// The paint callback of one run of draws.
#[derive(Clone)]
struct Batch {
    frame: Arc<FrameMeshes>,
    draws: Range<usize>,
    /// The frame's first batch uploads the frame's triangles for all of them.
    upload: bool,
    target: wgpu::TextureFormat,
}

/// What the batches share between frames: the pipeline and the buffers (in egui's callback resources).
struct Resources {
    pipeline: wgpu::RenderPipeline,
    locals: wgpu::Buffer,
    locals_group: wgpu::BindGroup,
    vertices: Option<wgpu::Buffer>,
    indices: Option<wgpu::Buffer>,
}

/// egui-wgpu's texture bind group layout, entry for entry (texture, filtering sampler, its 16-byte flags).
fn texture_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("ui texture"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    multisampled: false,
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    has_dynamic_offset: false,
                    min_binding_size: std::num::NonZeroU64::new(16),
                    ty: wgpu::BufferBindingType::Uniform,
                },
                count: None,
            },
        ],
    })
}

impl Resources {
    fn new(device: &wgpu::Device, target: wgpu::TextureFormat) -> Self {
        let locals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ui locals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    has_dynamic_offset: false,
                    min_binding_size: std::num::NonZeroU64::new(16),
                    ty: wgpu::BufferBindingType::Uniform,
                },
                count: None,
            }],
        });
        let locals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ui locals"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let locals_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ui locals"),
            layout: &locals_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: locals.as_entire_binding() }],
        });
        let textures = texture_layout(device);
        let vertices = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as wgpu::BufferAddress,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Uint32],
        };
        // Premultiplied alpha, as egui blends.
        let blend = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
        };
        let source = include_str!("../../shaders/ui.wgsl");
        let layouts = [&locals_layout, &textures];
        let pipeline = pass_pipeline(device, "ui", source, &layouts, &[Some(vertices)], target, Some(blend));
        Self { pipeline, locals, locals_group, vertices: None, indices: None }
    }
}

/// `buffer` holding `bytes` (a larger one when it is too small).
fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    buffer: Option<wgpu::Buffer>,
    bytes: &[u8],
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    let needed = (bytes.len() as u64).max(4);
    let buffer = match buffer {
        Some(b) if b.size() >= needed => b,
        _ => device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("ui triangles"),
            size: needed.next_power_of_two().max(1 << 16),
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        }),
    };
    if !bytes.is_empty() {
        queue.write_buffer(&buffer, 0, bytes);
    }
    buffer
}

/// A clip rectangle in points as a scissor rectangle in pixels, inside a target of `size` pixels (as
/// egui-wgpu rounds it); None when nothing of it is on the target.
fn scissor(clip: Rect, pixels_per_point: f32, size: [u32; 2]) -> Option<[u32; 4]> {
    let px = |v: f32, max: u32| ((v * pixels_per_point).round().max(0.0) as u32).min(max);
    let (x0, y0) = (px(clip.min.x, size[0]), px(clip.min.y, size[1]));
    let (x1, y1) = (px(clip.max.x, size[0]).max(x0), px(clip.max.y, size[1]).max(y0));
    (x1 > x0 && y1 > y0).then_some([x0, y0, x1 - x0, y1 - y0])
}

impl CallbackTrait for Batch {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if !self.upload {
            return Vec::new();
        }
        if resources.get::<Resources>().is_none() {
            resources.insert(Resources::new(device, self.target));
        }
        if let Some(r) = resources.get_mut::<Resources>() {
            let ppp = screen.pixels_per_point;
            let size = [screen.size_in_pixels[0] as f32 / ppp, screen.size_in_pixels[1] as f32 / ppp, 0.0, 0.0];
            queue.write_buffer(&r.locals, 0, bytemuck::cast_slice(&size));
            let vertices = bytemuck::cast_slice(&self.frame.vertices);
            r.vertices = Some(upload(device, queue, r.vertices.take(), vertices, wgpu::BufferUsages::VERTEX));
            let indices = bytemuck::cast_slice(&self.frame.indices);
            r.indices = Some(upload(device, queue, r.indices.take(), indices, wgpu::BufferUsages::INDEX));
        }
        Vec::new()
    }

    fn paint(&self, info: PaintCallbackInfo, pass: &mut wgpu::RenderPass<'static>, resources: &CallbackResources) {
        let Some(r) = resources.get::<Resources>() else { return };
        let (Some(vertices), Some(indices)) = (&r.vertices, &r.indices) else { return };
        let size = info.screen_size_px;
        // egui set the viewport to this callback's rectangle (the whole screen); positions are in points of
        // the whole screen either way.
        pass.set_viewport(0.0, 0.0, size[0] as f32, size[1] as f32, 0.0, 1.0);
        pass.set_pipeline(&r.pipeline);
        pass.set_bind_group(0, Some(&r.locals_group), &[]);
        pass.set_vertex_buffer(0, vertices.slice(..));
        pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
        for draw in &self.frame.draws[self.draws.clone()] {
            let Some([x, y, w, h]) = scissor(draw.clip, info.pixels_per_point, size) else { continue };
            pass.set_scissor_rect(x, y, w, h);
            pass.set_bind_group(1, Some(&draw.bind_group), &[]);
            pass.draw_indexed(draw.indices.clone(), draw.base_vertex, 0..1);
        }
    }
}

/// What the layer's primitives become, in order.
enum Segment {
    Draws(Range<usize>),
    Callback(Rect, PaintCallback),
}

/// The layer's primitives as triangle runs and callbacks; None when a mesh's texture has no bind group.
fn segments(
    primitives: Vec<egui::ClippedPrimitive>,
    bind_group: &mut impl FnMut(TextureId) -> Option<wgpu::BindGroup>,
) -> Option<(FrameMeshes, Vec<Segment>)> {
    let mut frame = FrameMeshes { vertices: Vec::new(), indices: Vec::new(), draws: Vec::new() };
    let mut out = Vec::new();
    let mut run_start = 0;
    for p in primitives {
        match p.primitive {
            Primitive::Mesh(mesh) => {
                if mesh.indices.is_empty() {
                    continue;
                }
                let bind_group = bind_group(mesh.texture_id)?;
                let first = frame.indices.len() as u32;
                let base_vertex = i32::try_from(frame.vertices.len()).ok()?;
                frame.indices.extend_from_slice(&mesh.indices);
                frame.vertices.extend(mesh.vertices.iter().map(|v| GpuVertex {
                    pos: [v.pos.x, v.pos.y],
                    uv: [v.uv.x, v.uv.y],
                    color: u32::from_le_bytes(v.color.to_array()),
                }));
                let end = frame.indices.len() as u32;
                frame.draws.push(Draw { clip: p.clip_rect, indices: first..end, base_vertex, bind_group });
            }
            Primitive::Callback(callback) => {
                if frame.draws.len() > run_start {
                    out.push(Segment::Draws(run_start..frame.draws.len()));
                    run_start = frame.draws.len();
                }
                out.push(Segment::Callback(p.clip_rect, callback));
            }
        }
    }
    if frame.draws.len() > run_start {
        out.push(Segment::Draws(run_start..frame.draws.len()));
    }
    Some((frame, out))
}

/// The layer's shapes for egui's paint list: the segments' callbacks, covering `screen`.
fn callback_shapes(
    frame: FrameMeshes,
    segments: Vec<Segment>,
    screen: Rect,
    target: wgpu::TextureFormat,
) -> Vec<(Rect, Shape)> {
    let frame = Arc::new(frame);
    let mut upload = true;
    segments
        .into_iter()
        .map(|s| match s {
            Segment::Draws(draws) => {
                let batch = Batch { frame: Arc::clone(&frame), draws, upload, target };
                upload = false;
                (screen, Shape::Callback(egui_wgpu::Callback::new_paint_callback(screen, batch)))
            }
            Segment::Callback(clip, callback) => (clip, Shape::Callback(callback)),
        })
        .collect()
}

/// Draws the planner's egui layer with `shaders/ui.wgsl` (see the module comment).
pub struct UiPainter {
    target: wgpu::TextureFormat,
    /// The font atlas's options last frame: a change rebuilds the atlas.
    text_options: Option<TextOptions>,
    /// Frames drawn here, and frames left to egui-wgpu (start-up, while the font atlas grows).
    pub frames_here: u64,
    pub frames_egui: u64,
}

impl UiPainter {
    pub fn new(target: wgpu::TextureFormat) -> Self {
        Self { target, text_options: None, frames_here: 0, frames_egui: 0 }
    }

    /// Replace the shapes of `layer` by paint callbacks of this pipeline, once the frame's UI is laid out;
    /// returns whether it did (otherwise egui-wgpu paints them this frame).
    pub fn take_layer(&mut self, ctx: &egui::Context, layer: LayerId, render_state: &egui_wgpu::RenderState) -> bool {
        let taken = self.try_take(ctx, layer, render_state);
        if taken {
            self.frames_here += 1;
        } else {
            self.frames_egui += 1;
        }
        taken
    }

    fn try_take(&mut self, ctx: &egui::Context, layer: LayerId, render_state: &egui_wgpu::RenderState) -> bool {
        let (atlas_size, options) = ctx.fonts(|f| (f.font_image_size(), *f.options()));
        let rebuilt = self.text_options.replace(options).is_some_and(|last| last != options);
        // A layer moved or scaled as a whole is transformed when egui gathers the layers, after this.
        let transformed = ctx.layer_transform_to_global(layer).is_some_and(|t| t != egui::emath::TSTransform::IDENTITY);
        if rebuilt || transformed {
            return false;
        }
        let renderer = render_state.renderer.read();
        // The font atlas's texture as egui-wgpu holds it must have the size the atlas has now; a grown atlas
        // is uploaded as a new texture while egui-wgpu paints, after this.
        let font_texture = renderer.texture(&TextureId::default()).and_then(|t| t.texture.as_ref());
        if font_texture.is_none_or(|t| [t.width() as usize, t.height() as usize] != atlas_size) {
            return false;
        }
        let list = ctx.graphics_mut(|g| std::mem::take(g.entry(layer)));
        let shapes: Vec<ClippedShape> = list.all_entries().cloned().collect();
        let primitives = ctx.tessellate(shapes, ctx.pixels_per_point());
        let mut groups: HashMap<TextureId, Option<wgpu::BindGroup>> = HashMap::new();
        let mut bind_group = |id: TextureId| {
            groups.entry(id).or_insert_with(|| renderer.texture(&id).map(|t| t.bind_group.clone())).clone()
        };
        let Some((frame, segments)) = segments(primitives, &mut bind_group) else {
            // A texture egui-wgpu has not uploaded yet: give the shapes back untouched.
            ctx.graphics_mut(|g| *g.entry(layer) = list);
            return false;
        };
        let shapes = callback_shapes(frame, segments, ctx.viewport_rect(), self.target);
        ctx.graphics_mut(|g| {
            let entry = g.entry(layer);
            for (clip, shape) in shapes {
                entry.add(clip, shape);
            }
        });
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::blit::Blit;
    use crate::app::blit::tests::{clear_pass, source_texture, target_texture};
    use eframe::egui::{Color32, ColorImage, Pos2, TextureOptions, Vec2, pos2, vec2};
    use keratoplan_render::{Frame, Gpu, Renderer};

    const W: u32 = 360;
    const H: u32 = 240;

    /// A window's worth of egui: text in three sizes, a button, translucent and rounded fills, an image of
    /// its own texture, and a paint callback (the viewport's copy) with fills under it and text over it.
    fn frame_of_ui(gpu: &Gpu, format: wgpu::TextureFormat) -> (egui::Context, egui::FullOutput) {
        let ctx = egui::Context::default();
        let image = ColorImage::new(
            [64, 16],
            (0..64 * 16).map(|i| Color32::from_rgb((i % 64 * 4) as u8, 90, 255 - (i / 64 * 16) as u8)).collect(),
        );
        let texture = ctx.load_texture("gradient", image, TextureOptions::LINEAR);
        let blit = Arc::new(Blit::new(&gpu.device, format));
        let solid = source_texture(gpu, 8, 8, &[30, 160, 90, 255].repeat(64));
        let source = blit.source(&gpu.device, &solid);
        let input = egui::RawInput {
            screen_rect: Some(Rect::from_min_size(Pos2::ZERO, vec2(W as f32, H as f32))),
            ..Default::default()
        };
        let output = ctx.run_ui(input, |ui| {
            ui.heading("Results A");
            ui.label("Central change -1.94 D");
            ui.small("computed from: default schematic eye");
            let _ = ui.button("RK 4");
            ui.image((texture.id(), Vec2::new(128.0, 32.0)));
            let painter = ui.painter();
            painter.rect_filled(Rect::from_min_size(pos2(200.0, 20.0), vec2(120.0, 80.0)), 12.0, Color32::DARK_RED);
            let view = Rect::from_min_size(pos2(220.0, 40.0), vec2(100.0, 120.0));
            painter.add(egui_wgpu::Callback::new_paint_callback(view, source.clone()));
            painter.rect_filled(view.shrink(30.0), 0.0, Color32::from_rgba_unmultiplied(255, 255, 255, 120));
            painter.circle_stroke(pos2(270.0, 100.0), 35.0, (2.0, Color32::BLACK));
            painter.text(
                pos2(225.0, 150.0),
                egui::Align2::LEFT_BOTTOM,
                "A - RK 4",
                egui::FontId::proportional(16.0),
                Color32::BLACK,
            );
        });
        (ctx, output)
    }

    /// The primitives drawn by egui-wgpu into a target of `format`, cleared to the panel colour.
    fn render(
        gpu: &Gpu,
        renderer: &mut egui_wgpu::Renderer,
        primitives: &[egui::ClippedPrimitive],
        format: wgpu::TextureFormat,
    ) -> Vec<u8> {
        let (device, queue) = (&gpu.device, &gpu.queue);
        let target = target_texture(gpu, format, W, H);
        let view = target.create_view(&wgpu::TextureViewDescriptor::default());
        let screen = ScreenDescriptor { size_in_pixels: [W, H], pixels_per_point: 1.0 };
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let mut commands = renderer.update_buffers(device, queue, &mut encoder, primitives, &screen);
        {
            let mut pass = clear_pass(&mut encoder, &view, wgpu::Color { r: 0.03, g: 0.03, b: 0.03, a: 1.0 });
            renderer.render(&mut pass, primitives, &screen);
        }
        commands.push(encoder.finish());
        queue.submit(commands);
        let out =
            Renderer::new(gpu).read_back(gpu, &Frame { texture: target, width: W, height: H }).expect("reads back");
        out.into_raw()
    }

    /// The same window drawn by egui-wgpu and by the batches here comes out the same, pixel for pixel
    /// (within one level: egui-wgpu's sRGB path rounds once more), in a plain and an sRGB target; the
    /// callback stays between the fills under it and the text over it.
    #[test]
    fn batches_draw_what_egui_wgpu_draws() {
        let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e} (install mesa-vulkan-drivers for lavapipe)"));
        for format in [wgpu::TextureFormat::Rgba8Unorm, wgpu::TextureFormat::Rgba8UnormSrgb] {
            let options = egui_wgpu::RendererOptions { dithering: false, ..Default::default() };
            let mut renderer = egui_wgpu::Renderer::new(&gpu.device, format, options);
            let (ctx, output) = frame_of_ui(&gpu, format);
            for (id, deltas) in &output.textures_delta.set {
                for delta in deltas {
                    renderer.update_texture(&gpu.device, &gpu.queue, *id, delta);
                }
            }
            let primitives = ctx.tessellate(output.shapes, 1.0);
            let egui_pixels = render(&gpu, &mut renderer, &primitives, format);

            let (frame, segments) = segments(primitives, &mut |id| renderer.texture(&id).map(|t| t.bind_group.clone()))
                .expect("every texture is uploaded");
            let kinds: Vec<&str> =
                segments.iter().map(|s| if matches!(s, Segment::Draws(_)) { "draws" } else { "callback" }).collect();
            assert_eq!(kinds, ["draws", "callback", "draws"], "{format:?}: the callback splits the triangles");
            let screen = Rect::from_min_size(Pos2::ZERO, vec2(W as f32, H as f32));
            let batches: Vec<egui::ClippedPrimitive> = callback_shapes(frame, segments, screen, format)
                .into_iter()
                .map(|(clip_rect, shape)| match shape {
                    Shape::Callback(cb) => egui::ClippedPrimitive { clip_rect, primitive: Primitive::Callback(cb) },
                    other => panic!("only callbacks, got {other:?}"),
                })
                .collect();
            let our_pixels = render(&gpu, &mut renderer, &batches, format);

            let background = [8u8, 8, 8];
            let drawn =
                egui_pixels.chunks(4).filter(|p| p[..3].iter().zip(background).any(|(a, b)| a.abs_diff(b) > 8)).count();
            assert!(drawn > 5_000, "{format:?}: only {drawn} pixels drawn: the test window is nearly empty");
            let callback_green = egui_pixels.chunks(4).filter(|p| p[..3] == [30, 160, 90]).count();
            assert!(callback_green > 2_000, "{format:?}: the callback's colour shows in {callback_green} pixels only");
            for (k, (a, b)) in our_pixels.iter().zip(&egui_pixels).enumerate() {
                assert!(
                    a.abs_diff(*b) <= 1,
                    "{format:?}: pixel ({}, {}) channel {} is {a} here, {b} from egui-wgpu",
                    k / 4 % W as usize,
                    k / 4 / W as usize,
                    k % 4
                );
            }
        }
    }

    /// A mesh whose texture egui-wgpu does not hold gives no batches (egui-wgpu then paints the frame).
    #[test]
    fn a_texture_not_uploaded_leaves_the_frame_to_egui() {
        let mut mesh = egui::Mesh::with_texture(TextureId::Managed(7));
        mesh.add_rect_with_uv(Rect::from_min_size(Pos2::ZERO, vec2(10.0, 10.0)), Rect::ZERO, Color32::WHITE);
        let primitives = vec![egui::ClippedPrimitive { clip_rect: Rect::EVERYTHING, primitive: Primitive::Mesh(mesh) }];
        assert!(segments(primitives, &mut |_| None).is_none());
    }
}
