// The viewport's rendered frame shown texel for pixel inside egui's render pass. egui draws images with a
// sampler and alpha blending, which on a software rasterizer costs as much per pixel as any fill; this copy
// reads one texel and writes it, nothing else.

@group(0) @binding(0) var frame: texture_2d<f32>;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    // 0..1 across the viewport, which egui sets to the panel's rectangle.
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VertexOut {
    // One triangle covering the whole viewport: uv (0,0), (2,0), (0,2).
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: VertexOut;
    out.clip = vec4<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y, 0.0, 1.0);
    out.uv = uv;
    return out;
}

fn texel(uv: vec2<f32>) -> vec4<f32> {
    let size = vec2<i32>(textureDimensions(frame));
    let at = clamp(vec2<i32>(uv * vec2<f32>(size)), vec2<i32>(0), size - 1);
    return textureLoad(frame, at, 0);
}

// The frame holds display-ready (sRGB-encoded) values, as does a non-sRGB target: copy them.
@fragment
fn fs_encoded(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(texel(v.uv).rgb, 1.0);
}

// An sRGB target encodes what it is given: decode first.
@fragment
fn fs_decode(v: VertexOut) -> @location(0) vec4<f32> {
    let c = texel(v.uv).rgb;
    let low = c / 12.92;
    let high = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return vec4<f32>(select(high, low, c <= vec3<f32>(0.04045)), 1.0);
}
