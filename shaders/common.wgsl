// Shared by the scene pipelines (prepended to mesh.wgsl and ground.wgsl when they are loaded):
// the per-frame globals and the sRGB encoding every scene shader ends with.

struct Globals {
    clip_from_world: mat4x4<f32>,
    eye: vec4<f32>,
    // Direction toward the key light (normalized), w unused.
    light_dir: vec4<f32>,
    // Ground plane: height, grid spacing, half extent, major line every N cells.
    ground: vec4<f32>,
    // Ground centre (xy) and fade radius (z).
    ground_center: vec4<f32>,
    ground_color: vec4<f32>,
    background: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;

// The scene target is a plain Rgba8Unorm texture (the same bytes go to PNG files and to egui),
// so the shaders encode sRGB themselves.
fn srgb_from_linear(c: vec3<f32>) -> vec3<f32> {
    let cutoff = c < vec3<f32>(0.0031308);
    let lower = c * 12.92;
    let higher = 1.055 * pow(max(c, vec3<f32>(0.0)), vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(higher, lower, cutoff);
}
