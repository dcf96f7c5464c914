// Copies the resolved scene texture into egui's render pass (the paint callback's viewport).
// The scene texture already holds sRGB-encoded bytes: `fs_copy` passes them through to a plain
// UNORM target; `fs_decode` undoes the encoding for an sRGB target, which re-encodes on write.

@group(0) @binding(0) var scene: texture_2d<f32>;
@group(0) @binding(1) var scene_sampler: sampler;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // One triangle that covers the viewport.
    let x = f32((index << 1u) & 2u);
    let y = f32(index & 2u);
    var out: VertexOut;
    out.clip = vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
    out.uv = vec2<f32>(x, y);
    return out;
}

@fragment
fn fs_copy(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(textureSample(scene, scene_sampler, in.uv).rgb, 1.0);
}

fn linear_from_srgb(c: vec3<f32>) -> vec3<f32> {
    let cutoff = c < vec3<f32>(0.04045);
    let lower = c / 12.92;
    let higher = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(higher, lower, cutoff);
}

@fragment
fn fs_decode(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(linear_from_srgb(textureSample(scene, scene_sampler, in.uv).rgb), 1.0);
}
