// Instanced, lit meshes: boxes, cylinders, spheres, cones. One instance = a world-from-local
// transform, its normal matrix and a linear RGBA colour. Uses common.wgsl (globals, sRGB).

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

struct InstanceIn {
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    @location(6) n0: vec4<f32>,
    @location(7) n1: vec4<f32>,
    @location(8) n2: vec4<f32>,
    @location(9) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn, i: InstanceIn) -> VertexOut {
    let world_from_local = mat4x4<f32>(i.m0, i.m1, i.m2, i.m3);
    let normal_from_local = mat3x3<f32>(i.n0.xyz, i.n1.xyz, i.n2.xyz);
    let world = world_from_local * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = globals.clip_from_world * world;
    out.world = world.xyz;
    out.normal = normal_from_local * v.normal;
    out.color = i.color;
    return out;
}

fn shade(albedo: vec3<f32>, n: vec3<f32>, world: vec3<f32>) -> vec3<f32> {
    let l = normalize(globals.light_dir.xyz);
    let v = normalize(globals.eye.xyz - world);
    let h = normalize(l + v);
    let key = max(dot(n, l), 0.0);
    // A dim fill from the opposite side and a sky term keep shadowed faces readable.
    let fill = 0.25 * max(dot(n, normalize(vec3<f32>(-l.x, -l.y, 0.3))), 0.0);
    let sky = 0.22 + 0.1 * n.z;
    let specular = 0.3 * pow(max(dot(n, h), 0.0), 40.0) * step(0.0, key);
    return albedo * (sky + 0.7 * key + fill) + vec3<f32>(specular);
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let rgb = shade(in.color.rgb, n, in.world);
    return vec4<f32>(srgb_from_linear(rgb), in.color.a);
}
