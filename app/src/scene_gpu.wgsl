// The 3-D view's bodies (app/src/scene_gpu.rs): flat-shaded triangles in world coordinates,
// through the camera's clip matrix (crisp_env::perspective::OrbitCamera::clip_matrix), shaded as
// crisp_env::perspective::shade shades the painter's polygons.

struct Uniforms {
    // World to clip coordinates, column-major.
    clip: mat4x4<f32>,
    // The view's forward unit vector (xyz).
    forward: vec4<f32>,
    // Toward the key light, unit (xyz).
    light: vec4<f32>,
    // x: 1 when the target stores linear colour (an sRGB format), 0 when it stores sRGB bytes.
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec3<f32>,
};

@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) rgb: vec4<f32>) -> VertexOut {
    var out: VertexOut;
    out.position = u.clip * vec4<f32>(position, 1.0);
    let n = normalize(normal);
    let intensity = 0.42 + 0.43 * max(dot(n, u.light.xyz), 0.0) + 0.15 * max(-dot(n, u.forward.xyz), 0.0);
    // Shaded in sRGB space, as the painter's polygons are.
    out.color = min(rgb.rgb * intensity, vec3<f32>(1.0));
    return out;
}

fn linear_from_srgb(c: vec3<f32>) -> vec3<f32> {
    let low = c / 12.92;
    let high = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(high, low, c <= vec3<f32>(0.04045));
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    var c = v.color;
    if u.params.x > 0.5 {
        c = linear_from_srgb(c);
    }
    return vec4<f32>(c, 1.0);
}
