// egui's triangles (the window's panels, text and widgets) drawn with one texture sample per pixel.
//
// The same contract as egui's own shader: positions in points, vertex colours sRGB-encoded with
// premultiplied alpha, textures holding sRGB-encoded values, blending done on encoded values. What it
// leaves out is the branch egui-wgpu 0.37 keeps for reproducible test images (four texel loads with
// integer wrap arithmetic): a software rasterizer (Mesa 22.3's lavapipe) runs both sides of a branch for
// every pixel, and that untaken branch was two thirds of the window's drawing time (src/app/ui_paint.rs).

struct Locals {
    screen_size_points: vec2<f32>,
    _pad: vec2<f32>,
};
@group(0) @binding(0) var<uniform> locals: Locals;

// egui's texture bind group: the texture, its sampler (egui's filtering options) and egui's flags,
// which this shader has no use for.
@group(1) @binding(0) var tex: texture_2d<f32>;
@group(1) @binding(1) var tex_sampler: sampler;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    // sRGB-encoded, premultiplied.
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(@location(0) pos: vec2<f32>, @location(1) uv: vec2<f32>, @location(2) color: u32) -> VertexOut {
    var out: VertexOut;
    out.clip = vec4<f32>(
        2.0 * pos.x / locals.screen_size_points.x - 1.0,
        1.0 - 2.0 * pos.y / locals.screen_size_points.y,
        0.0,
        1.0,
    );
    out.uv = uv;
    out.color = vec4<f32>(
        f32(color & 255u),
        f32((color >> 8u) & 255u),
        f32((color >> 16u) & 255u),
        f32(color >> 24u),
    ) / 255.0;
    return out;
}

// A plain (non-sRGB) target stores the encoded values as they are.
@fragment
fn fs_encoded(v: VertexOut) -> @location(0) vec4<f32> {
    return v.color * textureSample(tex, tex_sampler, v.uv);
}

// An sRGB target encodes what it is given: decode the colour first (alpha stays linear).
@fragment
fn fs_decode(v: VertexOut) -> @location(0) vec4<f32> {
    let c = v.color * textureSample(tex, tex_sampler, v.uv);
    let low = c.rgb / 12.92;
    let high = pow((c.rgb + 0.055) / 1.055, vec3<f32>(2.4));
    return vec4<f32>(select(high, low, c.rgb <= vec3<f32>(0.04045)), c.a);
}
