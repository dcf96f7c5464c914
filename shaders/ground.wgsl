// The ground: a horizontal plane with a metric grid (minor lines every `spacing`, major lines
// every `major` cells), fading into the background with distance. Drawn opaque. Uses
// common.wgsl (globals, sRGB).

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    // Two triangles covering the square of half size `extent` about the centre.
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let c = corners[index];
    let extent = globals.ground.z;
    let world = vec3<f32>(globals.ground_center.xy + c * extent, globals.ground.x);
    var out: VertexOut;
    out.clip = globals.clip_from_world * vec4<f32>(world, 1.0);
    out.world = world;
    return out;
}

fn grid_line(coord: vec2<f32>) -> f32 {
    // Distance to the nearest line in pixels, from screen-space derivatives: crisp at any zoom.
    let d = abs(fract(coord - 0.5) - 0.5) / max(fwidth(coord), vec2<f32>(1e-6));
    return 1.0 - min(min(d.x, d.y), 1.0);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let spacing = globals.ground.y;
    let major = globals.ground.w;
    let coord = in.world.xy / spacing;
    let minor_line = grid_line(coord);
    let major_line = grid_line(coord / major);
    var rgb = globals.ground_color.rgb;
    rgb = mix(rgb, rgb * 0.72, minor_line);
    rgb = mix(rgb, rgb * 0.4, major_line);
    // Light the plane like any upward face.
    let l = normalize(globals.light_dir.xyz);
    rgb = rgb * (0.55 + 0.45 * max(l.z, 0.0));
    let r = distance(in.world.xy, globals.ground_center.xy) / globals.ground_center.z;
    let fade = smoothstep(0.6, 1.0, r);
    rgb = mix(rgb, globals.background.rgb, fade);
    return vec4<f32>(srgb_from_linear(rgb), 1.0);
}
