//! The viewport's rendered frame drawn inside egui's render pass by a paint callback.
//!
//! egui draws an image with a sampler and alpha blending; on a software rasterizer that costs as much per
//! pixel as any fill, and the viewport is the largest thing in the window: on lavapipe it cost about a
//! quarter of every frame. This copy reads one texel per pixel and writes it, with no blending.

use std::sync::Arc;

use eframe::egui;
use eframe::egui_wgpu::{self, CallbackTrait};

/// The copy pipeline for egui's target format.
pub struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl Blit {
    /// `target` is the format egui renders into; a pass with one sample and no depth buffer, as eframe
    /// sets it up with `NativeOptions`' defaults (no multisampling, no depth buffer), and egui_kittest too.
    pub fn new(device: &wgpu::Device, target: wgpu::TextureFormat) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        // The frame's bytes are display-ready sRGB values, copied without blending.
        let source = include_str!("../../shaders/blit.wgsl");
        let pipeline = pass_pipeline(device, "blit", source, &[&layout], &[], target, None);
        Self { pipeline, layout }
    }

    /// What `paint` needs to show `texture`.
    pub fn source(self: &Arc<Self>, device: &wgpu::Device, texture: &wgpu::Texture) -> BlitSource {
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) }],
        });
        BlitSource { blit: Arc::clone(self), bind_group: Arc::new(bind_group) }
    }
}

/// A pipeline drawing into egui's render pass (`target`, one sample, no depth buffer) with the WGSL `source`:
/// `vs_main`, and `fs_encoded` for a plain target or `fs_decode` for an sRGB one (which encodes what it is
/// given, so that shader decodes first).
pub(super) fn pass_pipeline(
    device: &wgpu::Device,
    label: &str,
    source: &str,
    layouts: &[&wgpu::BindGroupLayout],
    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
    target: wgpu::TextureFormat,
    blend: Option<wgpu::BlendState>,
) -> wgpu::RenderPipeline {
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let layouts: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(|l| Some(*l)).collect();
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    let fragment = if target.is_srgb() { "fs_decode" } else { "fs_encoded" };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers,
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &shader,
            entry_point: Some(fragment),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState { format: target, blend, write_mask: wgpu::ColorWrites::ALL })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A rendered frame ready to be drawn: the paint callback of one panel.
#[derive(Clone)]
pub struct BlitSource {
    blit: Arc<Blit>,
    bind_group: Arc<wgpu::BindGroup>,
}

impl CallbackTrait for BlitSource {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        _resources: &egui_wgpu::CallbackResources,
    ) {
        // egui has set the viewport to the callback's rectangle and the scissor to its clip rectangle.
        render_pass.set_pipeline(&self.blit.pipeline);
        render_pass.set_bind_group(0, Some(self.bind_group.as_ref()), &[]);
        render_pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use keratoplan_render::renderer::COLOR_FORMAT;
    use keratoplan_render::{Frame, Gpu, Renderer};

    /// A w x h texture in the offscreen frame's format holding `texels` (RGBA bytes), for blits and images.
    pub(crate) fn source_texture(gpu: &Gpu, w: u32, h: u32, texels: &[u8]) -> wgpu::Texture {
        let extent = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 };
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("source"),
            size: extent,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            texels,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * w), rows_per_image: Some(h) },
            extent,
        );
        texture
    }

    /// A w x h render target of `format` that can be read back.
    pub(crate) fn target_texture(gpu: &Gpu, format: wgpu::TextureFormat, w: u32, h: u32) -> wgpu::Texture {
        gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("target"),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    }

    /// A render pass into `view`, cleared to `clear`, as egui-wgpu's painter takes it.
    pub(crate) fn clear_pass(
        encoder: &mut wgpu::CommandEncoder,
        view: &wgpu::TextureView,
        clear: wgpu::Color,
    ) -> wgpu::RenderPass<'static> {
        encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: None,
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(clear), store: wgpu::StoreOp::Store },
                })],
                ..Default::default()
            })
            .forget_lifetime()
    }

    /// Every byte value through the copy into a plain and an sRGB target: the stored bytes are the
    /// frame's (the sRGB target re-encodes what the shader decoded, so within one level).
    #[test]
    fn copies_every_value_into_plain_and_srgb_targets() {
        let gpu = Gpu::new().unwrap_or_else(|e| panic!("{e} (install mesa-vulkan-drivers for lavapipe)"));
        let device = &gpu.device;
        let (w, h) = (256u32, 2u32);
        // Row 0: v, 255 - v, v / 2; row 1: 255 - v, v, 128.
        let mut texels = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let v = x as u8;
                texels.extend_from_slice(&if y == 0 { [v, 255 - v, v / 2, 255] } else { [255 - v, v, 128, 255] });
            }
        }
        let source = source_texture(&gpu, w, h, &texels);
        let renderer = Renderer::new(&gpu);
        for (format, tolerance) in [(wgpu::TextureFormat::Rgba8Unorm, 0), (wgpu::TextureFormat::Rgba8UnormSrgb, 1)] {
            let blit = Arc::new(Blit::new(device, format));
            let src = blit.source(device, &source);
            let target = target_texture(&gpu, format, w, h);
            let view = target.create_view(&wgpu::TextureViewDescriptor::default());
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            {
                let mut pass = clear_pass(&mut encoder, &view, wgpu::Color::BLACK);
                pass.set_pipeline(&src.blit.pipeline);
                pass.set_bind_group(0, Some(src.bind_group.as_ref()), &[]);
                pass.draw(0..3, 0..1);
            }
            gpu.queue.submit([encoder.finish()]);
            let out = renderer.read_back(&gpu, &Frame { texture: target, width: w, height: h }).expect("reads back");
            for (k, (a, b)) in out.as_raw().iter().zip(&texels).enumerate() {
                assert!(
                    (*a as i32 - *b as i32).abs() <= tolerance,
                    "{format:?}: byte {k} (pixel {}, channel {}) is {a}, the frame's {b}",
                    k / 4,
                    k % 4
                );
            }
        }
    }
}
