// Overlays: incision outlines, the optical zone, meridian axes. Flat colour per vertex.


struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) colour: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec3<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    // Pull lines slightly towards the viewer so they are not hidden by the surface they lie on.
    out.clip.z = out.clip.z - 0.01 * out.clip.w;
    out.colour = v.colour;
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(v.colour, 1.0);
}
