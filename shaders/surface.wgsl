// The cornea: displaced anterior surface and cut walls, lit, coloured by a scalar through the colour-scale
// texture (one texel per legend bin, nearest sampling, so bins stay crisp like a topographer's map).

@group(0) @binding(1) var scale_texture: texture_2d<f32>;
@group(0) @binding(2) var scale_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) value: f32,
    // 0: surface coloured by value, 1: cut wall.
    @location(3) kind: f32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) value: f32,
    @location(2) kind: f32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    out.value = v.value;
    out.kind = v.kind;
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    let t = clamp((v.value - u.scale.x) / (u.scale.y - u.scale.x), 0.0, 0.999999);
    var base = textureSample(scale_texture, scale_sampler, vec2<f32>(t, 0.5)).rgb;
    if (v.kind > 1.5) {
        // The scleral shell: a neutral ivory, not a value of the map.
        base = vec3<f32>(0.80, 0.78, 0.72);
    } else if (v.kind > 0.5) {
        base = u.wall_colour.rgb;
    }
    let n = normalize(v.normal);
    let diffuse = abs(dot(n, normalize(u.light_dir.xyz)));
    let shade = u.scale.z + (1.0 - u.scale.z) * diffuse;
    return vec4<f32>(base * shade, 1.0);
}
