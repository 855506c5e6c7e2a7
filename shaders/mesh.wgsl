// Mesh rendering for the viewer and `isoscope render`: per-vertex scalars through a colormap
// lookup table, isolines from screen-space derivatives, smooth or flat shading with a headlight,
// per-vertex colours, and a wireframe pass drawn over a depth-biased surface.

struct Uniforms {
    view_proj: mat4x4<f32>,
    model: mat4x4<f32>,
    // Camera position in world space (w unused).
    eye: vec4<f32>,
    // x = value at the bottom of the colour range, y = at the top, z = isolines per range,
    // w = 1 to draw isolines.
    range: vec4<f32>,
    // x = colour mode (0 scalar, 1 categorical, 2 vertex colour, 3 plain), y = 1 for flat shading.
    flags: vec4<u32>,
    // Plain surface colour (mode 3) and, in the wireframe pass, the line colour.
    base: vec4<f32>,
    wire: vec4<f32>,
}

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var lut: texture_2d<f32>;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) scalar: f32,
    @location(3) color: vec4<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) scalar: f32,
    @location(3) color: vec4<f32>,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = u.model * vec4<f32>(v.position, 1.0);
    out.clip = u.view_proj * world;
    out.world = world.xyz;
    out.normal = (u.model * vec4<f32>(v.normal, 0.0)).xyz;
    out.scalar = v.scalar;
    out.color = v.color;
    return out;
}

fn is_missing(s: f32) -> bool {
    // NaN or ±inf (unreachable vertices of a distance field).
    return !(abs(s) < 3.0e38);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    // Derivatives first, in uniform control flow.
    let face_normal = cross(dpdx(in.world), dpdy(in.world));
    let lo = u.range.x;
    let span = max(u.range.y - u.range.x, 1.0e-30);
    let s = (in.scalar - lo) / span * u.range.z;
    let width = fwidth(s);

    var n = normalize(in.normal);
    if u.flags.y == 1u {
        n = normalize(face_normal);
    }
    let to_eye = normalize(u.eye.xyz - in.world);
    let ndl = abs(dot(n, to_eye));

    var base = u.base.rgb;
    let mode = u.flags.x;
    if mode == 0u {
        if is_missing(in.scalar) {
            base = vec3<f32>(0.55, 0.55, 0.55);
        } else {
            let t = clamp((in.scalar - lo) / span, 0.0, 1.0);
            base = textureLoad(lut, vec2<i32>(i32(t * 255.0 + 0.5), 0), 0).rgb;
            if u.range.w > 0.5 {
                let f = fract(s);
                let d = min(f, 1.0 - f);
                let line = 1.0 - smoothstep(0.0, max(width, 1.0e-6) * 1.25, d);
                base = mix(base, vec3<f32>(0.08, 0.08, 0.08), line * 0.85);
            }
        }
    } else if mode == 1u {
        if is_missing(in.scalar) {
            base = vec3<f32>(0.55, 0.55, 0.55);
        } else {
            let label = u32(max(round(in.scalar), 0.0)) % 10u;
            base = textureLoad(lut, vec2<i32>(i32(label), 0), 0).rgb;
        }
    } else if mode == 2u {
        base = pow(in.color.rgb, vec3<f32>(2.2));  // sRGB bytes to linear
    }
    let lit = base * (0.28 + 0.72 * ndl) + vec3<f32>(0.12, 0.12, 0.12) * pow(ndl, 48.0);
    return vec4<f32>(lit, 1.0);
}

@fragment
fn fs_wire(in: VertexOut) -> @location(0) vec4<f32> {
    return u.wire;
}
