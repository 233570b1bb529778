// Shared by surface.wgsl and lines.wgsl (prepended when the shaders are loaded).

struct Uniforms {
    view_proj: mat4x4<f32>,
    light_dir: vec4<f32>,
    // x: value at the scale's lower edge, y: at its upper edge, z: ambient light, w: unused.
    scale: vec4<f32>,
    wall_colour: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;
