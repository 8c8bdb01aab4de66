// Lit solids, the procedural ground grid and translucent overlays. Lighting is done in
// linear RGB; the output is sRGB-encoded by hand because the target is Rgba8Unorm (egui's
// native framebuffers are non-sRGB, and the PNG wants sRGB bytes).

struct Globals {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    light: vec4<f32>,
};
@group(0) @binding(0) var<uniform> g: Globals;

struct VIn {
    @location(0) pos: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};
struct VOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_main(v: VIn) -> VOut {
    var o: VOut;
    o.clip = g.view_proj * vec4<f32>(v.pos, 1.0);
    o.world = v.pos;
    o.normal = v.normal;
    o.color = v.color;
    return o;
}

fn shade(base: vec3<f32>, n_in: vec3<f32>, world: vec3<f32>) -> vec3<f32> {
    let l = normalize(g.light.xyz);
    var n = normalize(n_in);
    let v = normalize(g.eye.xyz - world);
    // Two-sided: thin plates look the same from both sides.
    if (dot(n, v) < 0.0) { n = -n; }
    let ndl = max(dot(n, l), 0.0);
    let sky = vec3<f32>(0.50, 0.56, 0.66);
    let earth = vec3<f32>(0.22, 0.20, 0.17);
    let hemi = mix(earth, sky, n.z * 0.5 + 0.5);
    let fill = max(dot(n, normalize(vec3<f32>(-l.x, -l.y, 0.3))), 0.0) * 0.18;
    let h = normalize(l + v);
    let spec = pow(max(dot(n, h), 0.0), 40.0) * 0.22 * ndl;
    return base * (hemi * 0.75 + vec3<f32>(1.0, 0.95, 0.88) * ndl * 1.05 + fill) + vec3<f32>(spec);
}

fn encode(c: vec3<f32>) -> vec3<f32> {
    // Gentle tone curve, then sRGB-ish gamma.
    let t = c / (vec3<f32>(1.0) + c * 0.15);
    return pow(clamp(t, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2));
}

fn grid_line(coord: vec2<f32>, spacing: f32, width: f32) -> f32 {
    let c = coord / spacing;
    let d = fwidth(c);
    let f = abs(fract(c - 0.5) - 0.5) / max(d, vec2<f32>(1e-4));
    return 1.0 - clamp(min(f.x, f.y) - width, 0.0, 1.0);
}

@fragment
fn fs_main(i: VOut) -> @location(0) vec4<f32> {
    // Derivatives must be taken in uniform control flow: compute the grid for everyone.
    let minor = grid_line(i.world.xy, 1.0, 0.0);
    let major = grid_line(i.world.xy, 5.0, 0.6);
    let fw = max(fwidth(i.world.xy), vec2<f32>(1e-4));
    var base = i.color.rgb;
    if (i.color.a < 0.5) {
        let dist = length(i.world.xy - g.eye.xy);
        let fade = clamp(1.0 - dist / 60.0, 0.0, 1.0);
        base = mix(base, base * 0.55, minor * 0.6 * fade);
        base = mix(base, vec3<f32>(0.10, 0.11, 0.09), major * 0.8 * fade);
        // Axes of the world frame through the origin: x red, y green.
        let onx = 1.0 - clamp(abs(i.world.y) / fw.y - 1.0, 0.0, 1.0);
        let ony = 1.0 - clamp(abs(i.world.x) / fw.x - 1.0, 0.0, 1.0);
        base = mix(base, vec3<f32>(0.6, 0.05, 0.03), onx * step(0.0, i.world.x) * fade);
        base = mix(base, vec3<f32>(0.05, 0.45, 0.05), ony * step(0.0, i.world.y) * fade);
    }
    var c = shade(base, i.normal, i.world);
    // Aerial perspective: far things fade into the sky colour.
    let d = length(g.eye.xyz - i.world);
    c = mix(c, vec3<f32>(0.62, 0.70, 0.80), clamp((d - 35.0) / 90.0, 0.0, 0.7));
    return vec4<f32>(encode(c), 1.0);
}

@fragment
fn fs_translucent(i: VOut) -> @location(0) vec4<f32> {
    let n = normalize(i.normal);
    let v = normalize(g.eye.xyz - i.world);
    let rim = 1.0 - abs(dot(n, v));
    let c = shade(i.color.rgb, i.normal, i.world);
    return vec4<f32>(encode(c), clamp(i.color.a + rim * 0.35, 0.0, 1.0));
}
