// punos weave shader: a procedural plain weave (warp and weft) drawn by normal mapping.
//
// Model (see README "The weave model"): pattern coordinates (x, y) on the surface,
//   a = x s_o / s_a,  e = y s_o / s_e
//   f_w = sin(a + pi floor(sin e)) + r |sin e|,   f_wn = (f_w + 1) / (2 + r)  in [0, 1]
// The normal of the bumped surface comes from the chain-rule gradient of f_wn; the paper's
// eq. 2.7-2.8 vector is kept as `normal_mode = paper` for comparison.
//
// Entry points: `vs_main` (builds the tangent frame), `fs_main` (shades), `probe` (compute:
// evaluates `weave_sample` at given points so tests can compare it with the f64 twin in
// src/weave.rs, which uses the same function names).
//
// ---------------------------------------------------------------------------------------
// Parameter annotations. Each field of `Params` may be preceded by one `// @ui` line:
//   // @ui label="Text" range=LO..HI default=V [log] [step=S]        f32 slider
//   // @ui label="Text" options=first|second|third default=first    u32 combo box
//   // @ui label="Text" toggle default=true                         u32 checkbox (0 / 1)
//   // @ui label="Text" color default=R,G,B                         vec3<f32> colour picker
// `range` is the documented valid range: values outside it are refused with a message.
// The host reads names, types and offsets from this struct with naga, so a field added
// here gets its control and its place in the uniform buffer with no Rust change.
// ---------------------------------------------------------------------------------------

struct Params {
    // @ui label="Overall scale s_o" range=0.001..100000 default=40 log
    so: f32,
    // @ui label="Warp spacing s_a" range=0.001..1000 default=1 log
    sa: f32,
    // @ui label="Weft width s_e" range=0.001..1000 default=1 log
    se: f32,
    // @ui label="Weft roundness r" range=0..100 default=1
    r: f32,
    // @ui label="Bump strength" range=0..10 default=1
    bump: f32,
    // @ui label="Specular" range=0..1 default=0.25
    specular: f32,
    // @ui label="Shininess" range=1..512 default=48 log
    shininess: f32,
    // @ui label="Ambient" range=0..1 default=0.12
    ambient: f32,
    // @ui label="Warp colour" color default=0.78,0.66,0.36
    warp_color: vec3<f32>,
    // @ui label="Normal method" options=analytic|paper|central|screen default=analytic
    normal_mode: u32,
    // @ui label="Weft colour" color default=0.62,0.52,0.26
    weft_color: vec3<f32>,
    // @ui label="Central-difference step (pattern units)" range=0.000001..1 default=0.001 log
    fd_step: f32,
    // @ui label="Phase precision" options=reduced|naive default=reduced
    phase_mode: u32,
    // @ui label="Tangent frame" options=uv|reference|duff default=uv
    frame_mode: u32,
    // @ui label="View" options=shaded|height|normal|uv default=shaded
    debug_view: u32,
}

// Written by the renderer each frame; not user-tunable. Must match `gpu::FrameUniform`.
struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // xyz: direction towards the light (unit), w: intensity.
    light: vec4<f32>,
    // Cycles per pattern unit along x (so / sa / 2pi) and y (so / se / 2pi), each split on the
    // CPU into four 12-bit pieces so that x * piece is exact in f32 (see `cycles_reduced`).
    cycles_x: vec4<f32>,
    cycles_y: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> frame: Frame;

const PI: f32 = 3.14159265358979;
const TAU: f32 = 6.28318530717959;

// ---------------------------------------------------------------------------------------
// Phase: the weave is periodic, so only the phase modulo one cycle matters. Naive f32
// `sin(x * s_o / s_a)` loses it from about 1e4 rad (rounding of the product alone), and WGSL
// bounds sin's error only on [-pi, pi]. Here x is split into two 12-bit halves with bit
// masks (exact, immune to compiler reassociation) and the frequency into four 12-bit pieces
// on the CPU, so every partial product is exact and its fract() is exact; the sum of the
// fracts carries only a few ulps of one cycle whatever |x| is.
// ---------------------------------------------------------------------------------------

// fract(x * k) in [0, 1), where k = k.x + k.y + k.z + k.w holds the frequency in cycles.
fn cycles_reduced(x: f32, k: vec4<f32>) -> f32 {
    let x_hi = bitcast<f32>(bitcast<u32>(x) & 0xfffff000u);
    let x_lo = x - x_hi;
    // Largest partial products first; each fract is exact and each running sum stays below 2,
    // so every step rounds by at most 2^-24 cycles.
    var acc = fract(x_hi * k.x);
    acc = fract(acc + fract(x_hi * k.y));
    acc = fract(acc + fract(x_lo * k.x));
    acc = fract(acc + fract(x_hi * k.z));
    acc = fract(acc + fract(x_lo * k.y));
    return fract(acc + (x_hi * k.w + x_lo * k.z + x_lo * k.w));
}

// sin and cos of 2 pi t for t in cycles, with the argument kept in [-pi, pi].
fn sincos_cycles(t: f32) -> vec2<f32> {
    let centred = (t - round(t)) * TAU;
    return vec2<f32>(sin(centred), cos(centred));
}

// floor(sin e) for the box wave of eq. 2.4: -1 where sin e < 0, else 0 (sin e = 1 is also 1,
// but at that single value the shift is 2 pi = no shift, so 0 is the same weave).
fn box_wave(sin_e: f32) -> f32 {
    return select(0.0, -1.0, sin_e < 0.0);
}

// sign(s) with sign(0) = 0, as d|s|/ds is taken in eq. 2.8.
fn sign0(s: f32) -> f32 {
    return select(select(0.0, -1.0, s < 0.0), 1.0, s > 0.0);
}

// The trigonometric core of eq. 2.5 at p: (sin, cos) of a + pi floor(sin e), then (sin, cos)
// of e. The two phase modes differ only here.
fn weave_trig(p: vec2<f32>) -> vec4<f32> {
    if params.phase_mode == 1u {
        // Naive: the paper's formula evaluated directly in f32, kept to show what it costs.
        let e = p.y * params.so / params.se;
        let sin_e = sin(e);
        let a = p.x * params.so / params.sa + PI * box_wave(sin_e);
        return vec4<f32>(sin(a), cos(a), sin_e, cos(e));
    }
    let se_sc = sincos_cycles(cycles_reduced(p.y, frame.cycles_y));
    // pi floor(sin e) is half a cycle per unit of the box wave.
    let phase_a = cycles_reduced(p.x, frame.cycles_x) + 0.5 * box_wave(se_sc.x);
    return vec4<f32>(sincos_cycles(phase_a), se_sc);
}

// The weave at p: x = f_wn in [0, 1], yz = (d f_wn / dx, d f_wn / dy) with the chain-rule
// factors of WEAVE-MATH section 2 (floor's derivative taken as 0).
fn weave_sample(p: vec2<f32>) -> vec3<f32> {
    let trig = weave_trig(p);
    let r = params.r;
    let norm = 1.0 / (2.0 + r);
    let f_w = trig.x + r * abs(trig.z);
    let dfw_da = trig.y;
    let dfw_de = r * sign0(trig.z) * trig.w;
    let da_dx = params.so / params.sa;
    let de_dy = params.so / params.se;
    return vec3<f32>((f_w + 1.0) * norm, dfw_da * da_dx * norm, dfw_de * de_dy * norm);
}

fn weave_height(p: vec2<f32>) -> f32 {
    return weave_sample(p).x;
}

fn weave_gradient(p: vec2<f32>) -> vec2<f32> {
    return weave_sample(p).yz;
}

// Warp indicator in [0, 1]: 1 where the warp sine is up (warp on top), 0 where the weft shows.
fn warp_visibility(p: vec2<f32>) -> f32 {
    return smoothstep(-0.35, 0.35, weave_trig(p).x);
}

// normalize() with a fallback: WGSL leaves normalize(0) undefined.
fn safe_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len2 = dot(v, v);
    if !(len2 > 1e-20) || !(len2 < 1e30) {
        return fallback;
    }
    return v * inverseSqrt(len2);
}

// Tangent-space normal of the height field h bumped by k: normalize(-k dh/dx, -k dh/dy, 1).
fn bump_normal(gradient: vec2<f32>, k: f32) -> vec3<f32> {
    return safe_normalize(vec3<f32>(-k * gradient, 1.0), vec3<f32>(0.0, 0.0, 1.0));
}

// The paper's eq. 2.7-2.8 "normal" (d f_w/da, d f_w/de, height), literally, in tangent space,
// with the height min-max normalised as eq. 2.6 intends ("so that it does not go negative").
// It is zero at sin e = 0, sin a = -1: the fallback keeps that pixel defined.
fn paper_normal(p: vec2<f32>) -> vec3<f32> {
    let trig = weave_trig(p);
    let r = params.r;
    let f_wn = (trig.x + r * abs(trig.z) + 1.0) / (2.0 + r);
    let v = vec3<f32>(trig.y, r * sign0(trig.z) * trig.w, f_wn);
    return safe_normalize(v, vec3<f32>(0.0, 0.0, 1.0));
}

// Gradient by central differences of the height, step h in pattern units. Across the
// floor() jump it sees the groove as a spike: that is the method's honest behaviour.
fn central_gradient(p: vec2<f32>, h: f32) -> vec2<f32> {
    let dx = weave_height(p + vec2<f32>(h, 0.0)) - weave_height(p - vec2<f32>(h, 0.0));
    let dy = weave_height(p + vec2<f32>(0.0, h)) - weave_height(p - vec2<f32>(0.0, h));
    return vec2<f32>(dx, dy) / (2.0 * h);
}

// Orthonormal basis around unit n (Duff et al. 2017, "Building an Orthonormal Basis,
// Revisited"): continuous everywhere except the sign flip at n.z = -0, never degenerate.
fn duff_basis(n: vec3<f32>) -> mat3x3<f32> {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    let t = vec3<f32>(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
    let bt = vec3<f32>(b, s + n.y * n.y * a, -n.y);
    return mat3x3<f32>(t, bt, n);
}

// The paper's frame: tangent from a cross product with a fixed reference vector, swapped
// for another when it is (nearly) parallel to the normal.
fn reference_basis(n: vec3<f32>) -> mat3x3<f32> {
    let reference = select(vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), abs(n.y) > 0.99);
    let t = normalize(cross(reference, n));
    return mat3x3<f32>(t, cross(n, t), n);
}

// Tangent frame (T, B, N) from a unit normal and the mesh's UV tangent (w = handedness).
// Gram-Schmidt keeps T orthogonal to N; a tangent parallel to N or zero falls back to Duff.
fn tangent_frame(n: vec3<f32>, tangent: vec4<f32>) -> mat3x3<f32> {
    if params.frame_mode == 1u {
        return reference_basis(n);
    }
    if params.frame_mode == 2u {
        return duff_basis(n);
    }
    let t_raw = tangent.xyz - n * dot(n, tangent.xyz);
    if dot(t_raw, t_raw) < 1e-12 {
        return duff_basis(n);
    }
    let t = normalize(t_raw);
    let handedness = select(1.0, -1.0, tangent.w < 0.0);
    return mat3x3<f32>(t, cross(n, t) * handedness, n);
}

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) pattern: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) pattern: vec2<f32>,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    // The mesh lives in world space (identity model matrix). The frame is made orthonormal
    // here; the fragment stage re-orthonormalises after interpolation.
    let n = safe_normalize(v.normal, vec3<f32>(0.0, 0.0, 1.0));
    let frame_vs = tangent_frame(n, v.tangent);
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = n;
    out.tangent = vec4<f32>(frame_vs[0], select(1.0, -1.0, v.tangent.w < 0.0));
    out.pattern = v.pattern;
    return out;
}

fn finite3(v: vec3<f32>) -> bool {
    // NaN fails every comparison; the bound catches Inf.
    return all(abs(v) < vec3<f32>(1e30));
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Interpolated normals can shrink to zero between opposite vertices; back faces see the
    // flipped normal so the bump still faces the viewer.
    let view_dir = safe_normalize(frame.eye.xyz - in.world, vec3<f32>(0.0, 0.0, 1.0));
    var n = safe_normalize(in.normal, view_dir);
    if !front {
        n = -n;
    }
    let tbn = tangent_frame(n, in.tangent);
    let p = in.pattern;

    var grad: vec2<f32>;
    var n_tangent: vec3<f32>;
    switch params.normal_mode {
        case 1u: {
            n_tangent = paper_normal(p);
        }
        case 2u: {
            n_tangent = bump_normal(central_gradient(p, params.fd_step), params.bump);
        }
        case 3u: {
            // Screen-space: the height's change across the pixel, mapped back to pattern space
            // through the pattern coordinates' own screen derivatives.
            let h = weave_height(p);
            let dpx = dpdx(p);
            let dpy = dpdy(p);
            let dh = vec2<f32>(dpdx(h), dpdy(h));
            let det = dpx.x * dpy.y - dpx.y * dpy.x;
            if abs(det) > 1e-30 {
                grad = vec2<f32>(dh.x * dpy.y - dh.y * dpx.y, dh.y * dpx.x - dh.x * dpy.x) / det;
            } else {
                grad = vec2<f32>(0.0);
            }
            n_tangent = bump_normal(grad, params.bump);
        }
        default: {
            n_tangent = bump_normal(weave_gradient(p), params.bump);
        }
    }
    let n_world = safe_normalize(tbn * n_tangent, n);

    if params.debug_view == 1u {
        return vec4<f32>(vec3<f32>(weave_height(p)), 1.0);
    }
    if params.debug_view == 2u {
        return vec4<f32>(n_world * 0.5 + 0.5, 1.0);
    }
    if params.debug_view == 3u {
        return vec4<f32>(fract(p), 0.0, 1.0);
    }

    let albedo = mix(params.weft_color, params.warp_color, warp_visibility(p));
    let l = frame.light.xyz;
    let diffuse = max(dot(n_world, l), 0.0);
    let half_vec = safe_normalize(l + view_dir, n_world);
    // Specular only where the light reaches the geometric surface, so bumps do not glint
    // from behind.
    let lit = select(0.0, 1.0, dot(n, l) > 0.0);
    let spec = params.specular * pow(max(dot(n_world, half_vec), 0.0), params.shininess) * lit;
    let colour = albedo * (params.ambient + frame.light.w * diffuse) + vec3<f32>(spec * frame.light.w);
    if !finite3(colour) {
        // Never put NaN on screen: a non-finite result shows as magenta.
        return vec4<f32>(1.0, 0.0, 1.0, 1.0);
    }
    return vec4<f32>(colour, 1.0);
}

// ---------------------------------------------------------------------------------------
// Probe: weave_sample at each input point, for tests against the f64 twin.
// ---------------------------------------------------------------------------------------

@group(1) @binding(0) var<storage, read> probe_points: array<vec2<f32>>;
@group(1) @binding(1) var<storage, read_write> probe_values: array<vec4<f32>>;

@compute @workgroup_size(64)
fn probe(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&probe_points) {
        return;
    }
    let s = weave_sample(probe_points[i]);
    probe_values[i] = vec4<f32>(s, 0.0);
}
