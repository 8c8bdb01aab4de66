// Full-screen triangle that copies the rendered scene into egui's pass.
struct BlitOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_blit(@builtin(vertex_index) idx: u32) -> BlitOut {
    var o: BlitOut;
    let uv = vec2<f32>(f32((idx << 1u) & 2u), f32(idx & 2u));
    o.clip = vec4<f32>(uv * vec2<f32>(2.0, -2.0) + vec2<f32>(-1.0, 1.0), 0.0, 1.0);
    o.uv = uv;
    return o;
}

@group(0) @binding(0) var blit_tex: texture_2d<f32>;
@group(0) @binding(1) var blit_sampler: sampler;

@fragment
fn fs_blit(i: BlitOut) -> @location(0) vec4<f32> {
    return textureSample(blit_tex, blit_sampler, i.uv);
}

@fragment
fn fs_blit_to_srgb(i: BlitOut) -> @location(0) vec4<f32> {
    let c = textureSample(blit_tex, blit_sampler, i.uv);
    return vec4<f32>(pow(c.rgb, vec3<f32>(2.2)), c.a);
}
