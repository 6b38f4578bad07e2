// punos weave shader: a procedural plain weave (warp and weft) drawn by normal mapping.
//
// Model (see README "The weave model"): pattern coordinates (x, y) on the surface,
//   a = x s_o / s_a,  e = y s_o / s_e
//   f_w = sin(a + pi floor(sin e)) + r |sin e|,   f_wn = (f_w + 1) / (2 + r)  in [0, 1]
// The normal is that of bump mapping by the surface gradient (Mikkelsen 2020, "Surface
// Gradient-Based Bump Mapping Framework"): n = normalize(N - k grad_s f_wn), the slope per unit
// of surface length, not per pattern unit (they differ where the mesh's metric is not 1: the
// sphere's parallels). The paper's eq. 2.7-2.8 vector is kept as `normal_mode = paper`.
//
// Entry points: `vs_main` (builds the tangent frame), `vs_plain` (the same without tangents,
// when no effect needs the frame), `fs_main` (shades), `fs_depth` and `fs_classify` (the first
// draws of a band-limited frame drawn split, see `bandlimit_path`), `probe` (compute:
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
// `effect=NAME` (or `effect=NAME:option`) shows the control only while that effect is on.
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
    // @ui label="Bump strength" range=0..10 default=1 effect=bump_mapping
    bump: f32,
    // @ui label="Specular" range=0..1 default=0.25 effect=blinn_phong
    specular: f32,
    // @ui label="Shininess" range=1..512 default=48 log effect=blinn_phong
    shininess: f32,
    // @ui label="Ambient" range=0..1 default=0.12
    ambient: f32,
    // @ui label="Warp colour" color default=0.78,0.66,0.36
    warp_color: vec3<f32>,
    // @ui label="Weft colour" color default=0.62,0.52,0.26 effect=thread_colors
    weft_color: vec3<f32>,
    // @ui label="Central-difference step (pattern units)" range=0.000001..1 default=0.001 log effect=normal_mode:central
    fd_step: f32,
    // @ui label="Phase precision" options=reduced|naive default=reduced
    phase_mode: u32,
    // @ui label="Tangent frame" options=uv|reference|duff default=uv
    frame_mode: u32,
    // @ui label="Supersample grid" options=2x2|3x3|4x4|5x5|6x6|7x7|8x8|16x16 default=4x4 effect=aa_mode:supersample
    ss_grid: u32,
    // @ui label="Per-thread variation" range=0..1 default=0.12 effect=thread_colors
    thread_variation: f32,
    // @ui label="Pattern offset x (pattern units)" range=-100000..100000 default=0
    offset_x: f32,
    // @ui label="Pattern offset y (pattern units)" range=-100000..100000 default=0
    offset_y: f32,
    // @ui label="Sheen strength" range=0..1 default=0.3 effect=yarn_sheen
    aniso_strength: f32,
    // @ui label="Sheen sharpness" range=1..512 default=64 log effect=yarn_sheen
    aniso_shininess: f32,
    // @ui label="Groove occlusion" range=0..1 default=0.6 effect=groove_occlusion
    occlusion_strength: f32,
    // @ui label="Parallax depth (pattern units)" range=0..0.5 default=0.02 effect=parallax
    parallax_depth: f32,
    // @ui label="Parallax steps" range=1..64 default=12 effect=parallax
    parallax_steps: f32,
    // @ui label="Band-limit harmonics" range=0..32 default=4 effect=aa_mode:bandlimit
    bl_harmonics: f32,
    // @ui label="Band-limit sigma points" options=2x2|4x4 default=4x4 effect=aa_mode:bandlimit
    bl_sigma_points: u32,
}

// ---------------------------------------------------------------------------------------
// Effects. Each is an `override` constant, fixed when the renderer builds a pipeline for a
// scene's effect set: an effect that is off is a constant-false branch the compiler removes,
// so it costs nothing (`punos bench effects` measures that against the shader with its code
// deleted). The host reflects every annotated override into a control:
//   // @effect label="Text"                         bool: on / off
//   // @effect label="Text" options=a|b|c           u32: index of one option
// plus `tangents` (bool: needs the mesh's tangent frame when on) or `tangents=a|b` (those
// options need it). Defaults are the overrides' own initialisers.
// ---------------------------------------------------------------------------------------

// @effect label="Bump mapping" tangents
override bump_mapping: bool = true;
// @effect label="Normal method" options=analytic|paper|central|screen|flat
override normal_mode: u32 = 0u;
// @effect label="Diffuse"
override diffuse: bool = true;
// @effect label="Specular highlight (Blinn-Phong)"
override blinn_phong: bool = true;
// @effect label="Yarn sheen (Kajiya-Kay, anisotropic)" tangents
override yarn_sheen: bool = false;
// @effect label="Groove occlusion"
override groove_occlusion: bool = false;
// @effect label="Parallax occlusion mapping" tangents
override parallax: bool = false;
// @effect label="Warp / weft colours, per-thread variation"
override thread_colors: bool = true;
// @effect label="Pattern anti-aliasing" options=none|bandlimit|supersample
override aa_mode: u32 = 0u;
// @effect label="View" options=shaded|height|normal|tangent|uv|check tangents=tangent
override debug_view: u32 = 0u;
// Set by the renderer, not a scene: true when an effect that is on needs the tangent frame.
// Without it the mesh's tangents are neither uploaded nor read (`vs_plain`).
override with_tangents: bool = true;
// Set by the renderer, not a scene: which of band-limiting's two paths a draw takes. 0: each
// pixel its own (one draw); 1: the wide filter only; 2: the cut only. A rasteriser that runs
// both sides of a branch for a group of pixels (llvmpipe) pays for both paths at every pixel
// in one draw; there the renderer marks the wide pixels in the stencil (`fs_classify`) and
// draws each path on its own pixels.
override bandlimit_path: u32 = 0u;

// Written by the renderer each frame; not user-tunable. Must match `gpu::FrameUniform`.
struct Frame {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // xyz: direction towards the light (unit), w: intensity.
    light: vec4<f32>,
    // Cycles per pattern unit along x (so / sa / 2pi) and y (so / se / 2pi), each split on the
    // CPU into four 12-bit pieces so that x * piece is exact in f32 (see `cycles_split`).
    cycles_x: vec4<f32>,
    cycles_y: vec4<f32>,
    // The pattern offset times those frequencies, reduced on the CPU in double-double:
    // (whole cycles mod 2^24, part in [0, 1)) for x, then for y. At an offset of 1e5 that is
    // up to 1.6e12 cycles, more than an f32 reduction of the offset could keep.
    offset_cycles: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> frame: Frame;

// Names for the option indices of the mode parameters and effects: `FIELD_OPTION` is the
// index of OPTION in FIELD's `options=` list (the host checks that they agree).
const NORMAL_MODE_ANALYTIC: u32 = 0u;
const NORMAL_MODE_PAPER: u32 = 1u;
const NORMAL_MODE_CENTRAL: u32 = 2u;
const NORMAL_MODE_SCREEN: u32 = 3u;
const NORMAL_MODE_FLAT: u32 = 4u;
const PHASE_MODE_REDUCED: u32 = 0u;
const PHASE_MODE_NAIVE: u32 = 1u;
const FRAME_MODE_UV: u32 = 0u;
const FRAME_MODE_REFERENCE: u32 = 1u;
const FRAME_MODE_DUFF: u32 = 2u;
const AA_MODE_NONE: u32 = 0u;
const AA_MODE_BANDLIMIT: u32 = 1u;
const AA_MODE_SUPERSAMPLE: u32 = 2u;
const DEBUG_VIEW_SHADED: u32 = 0u;
const DEBUG_VIEW_HEIGHT: u32 = 1u;
const DEBUG_VIEW_NORMAL: u32 = 2u;
const DEBUG_VIEW_TANGENT: u32 = 3u;
const DEBUG_VIEW_UV: u32 = 4u;
const DEBUG_VIEW_CHECK: u32 = 5u;
const BL_SIGMA_POINTS_2X2: u32 = 0u;
const BL_SIGMA_POINTS_4X4: u32 = 1u;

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

// A phase in cycles: whole cycles modulo 2^24 (exact) and the part in [0, 1).
struct Cycles {
    whole: i32,
    part: f32,
}

// 2^24: f32 integers are exact below it, so whole cycles are kept modulo it.
const WHOLE_CYCLES: f32 = 16777216.0;

// c plus v cycles, v an exact f32 product. floor, v - floor(v) and the carry are exact, and
// so is the whole part modulo 2^24 (a power-of-two scaling and an exact subtraction).
fn add_cycles(c: Cycles, v: f32) -> Cycles {
    let whole = floor(v);
    let s = c.part + (v - whole);
    let carry = floor(s);
    let wrapped = whole - WHOLE_CYCLES * floor(whole / WHOLE_CYCLES);
    return Cycles((c.whole + i32(wrapped) + i32(carry)) & 0xffffff, s - carry);
}

// x * k in cycles, where k = k.x + k.y + k.z + k.w holds the frequency.
fn cycles_split(x: f32, k: vec4<f32>) -> Cycles {
    let x_hi = bitcast<f32>(bitcast<u32>(x) & 0xfffff000u);
    let x_lo = x - x_hi;
    // Largest partial products first; each is exact, and each running part stays below 2,
    // so every step rounds by at most 2^-24 cycles.
    var c = add_cycles(Cycles(0, 0.0), x_hi * k.x);
    c = add_cycles(c, x_hi * k.y);
    c = add_cycles(c, x_lo * k.x);
    c = add_cycles(c, x_hi * k.z);
    c = add_cycles(c, x_lo * k.y);
    return add_cycles(c, x_hi * k.w + x_lo * k.z + x_lo * k.w);
}

fn cycles_sum(a: Cycles, b: Cycles) -> Cycles {
    let s = a.part + b.part;
    let carry = floor(s);
    return Cycles((a.whole + b.whole + i32(carry)) & 0xffffff, s - carry);
}

// Radians of a per pattern unit of x and of e per unit of y, as the phase uses them: the
// frequency the renderer passes (the warp's snapped to whole cycles around a closed mesh).
// Every chain-rule factor comes from here, so the slope is that of the height drawn.
fn pattern_frequency() -> vec2<f32> {
    return TAU * vec2<f32>(dot(frame.cycles_x, vec4<f32>(1.0)), dot(frame.cycles_y, vec4<f32>(1.0)));
}

// sin and cos of 2 pi t for t in cycles, with the argument kept in [-pi, pi].
fn sincos_cycles(t: f32) -> vec2<f32> {
    let centred = (t - round(t)) * TAU;
    return vec2<f32>(sin(centred), cos(centred));
}

// floor(sin e) for the box wave of eq. 2.4: -1 where sin e < 0, else 0. The paper's floor is
// 1 at sin e = 1, a shift of a by pi; those rows (e = pi/2 + 2 pi n) have measure zero, so 0,
// the value on both sides of them, changes no area of the weave and keeps the height
// continuous. The literal 1 would not stay on a line: f32 sin rounds to 1 within 2.4e-4 rad
// of the crest, a thin band of inverted warp on every other row (docs/WEAVE-MATH.md).
fn box_wave(sin_e: f32) -> f32 {
    return select(0.0, -1.0, sin_e < 0.0);
}

// sign(s) with sign(0) = 0, as d|s|/ds is taken in eq. 2.8.
fn sign0(s: f32) -> f32 {
    return select(select(0.0, -1.0, s < 0.0), 1.0, s > 0.0);
}

// Phases of a (without the box-wave shift) and of e at p, in cycles. The pattern offset comes
// reduced from the CPU (`Frame.offset_cycles`) and is added in cycles, so a far-away tile (a
// 1000 m floor drawn near the origin) keeps the full precision of its small local
// coordinates. Error bound in cycles: 6.5 2^-24 + (1 + 2^-9) 2^-48 |x k| (docs/NUMERICS.md).
fn pattern_cycles(p: vec2<f32>) -> array<Cycles, 2> {
    if params.phase_mode == PHASE_MODE_NAIVE {
        let q = p + vec2<f32>(params.offset_x, params.offset_y);
        let t = vec2<f32>(q.x * params.so / params.sa, q.y * params.so / params.se) / TAU;
        return array<Cycles, 2>(add_cycles(Cycles(0, 0.0), t.x), add_cycles(Cycles(0, 0.0), t.y));
    }
    let o = frame.offset_cycles;
    let cx = cycles_sum(cycles_split(p.x, frame.cycles_x), Cycles(i32(o.x), o.y));
    let cy = cycles_sum(cycles_split(p.y, frame.cycles_y), Cycles(i32(o.z), o.w));
    return array<Cycles, 2>(cx, cy);
}

// The phases of a and e at p in [0, 1).
fn pattern_phase(p: vec2<f32>) -> vec2<f32> {
    let c = pattern_cycles(p);
    return vec2<f32>(c[0].part, c[1].part);
}

// The trigonometric core of eq. 2.5 at p: (sin, cos) of a + pi floor(sin e), then (sin, cos)
// of e. The two phase modes differ only here and in `pattern_phase`.
fn weave_trig(p: vec2<f32>) -> vec4<f32> {
    if params.phase_mode == PHASE_MODE_NAIVE {
        // Naive: the paper's formula evaluated directly in f32, kept to show what it costs.
        let q = p + vec2<f32>(params.offset_x, params.offset_y);
        let e = q.y * params.so / params.se;
        let sin_e = sin(e);
        let a = q.x * params.so / params.sa + PI * box_wave(sin_e);
        return vec4<f32>(sin(a), cos(a), sin_e, cos(e));
    }
    let t = pattern_phase(p);
    let se_sc = sincos_cycles(t.y);
    // pi floor(sin e) is half a cycle per unit of the box wave.
    let phase_a = t.x + 0.5 * box_wave(se_sc.x);
    return vec4<f32>(sincos_cycles(phase_a), se_sc);
}

// The weave at p: x = f_wn in [0, 1], yz = (d f_wn / dx, d f_wn / dy) with the chain-rule
// factors of docs/WEAVE-MATH.md section 2 (floor's derivative taken as 0).
fn weave_sample(p: vec2<f32>) -> vec3<f32> {
    let trig = weave_trig(p);
    let r = params.r;
    let norm = 1.0 / (2.0 + r);
    let f_w = trig.x + r * abs(trig.z);
    let dfw_da = trig.y;
    let dfw_de = r * sign0(trig.z) * trig.w;
    let freq = pattern_frequency();
    return vec3<f32>((f_w + 1.0) * norm, dfw_da * freq.x * norm, dfw_de * freq.y * norm);
}

fn weave_height(p: vec2<f32>) -> f32 {
    return weave_sample(p).x;
}

// Width in cycles of the soft edge between warp and weft in the colour.
const WARP_EDGE: f32 = 0.1;

// Warp indicator in [0, 1]: 1 where the warp is on top, 0 where the weft shows. The sign of
// sin(a + pi floor(sin e)) is sign(sin a) * sign(sin e); the edge of the first factor is
// softened by a box of WARP_EDGE cycles, so the band-limited colour (a wider box) is the same
// expression.
fn warp_visibility(p: vec2<f32>) -> f32 {
    let t = pattern_phase(p);
    return 0.5 + 0.5 * square_filtered(t.x, WARP_EDGE) * square_filtered(t.y, 0.0);
}

// ---------------------------------------------------------------------------------------
// Band-limiting: the pattern averaged over the pixel footprint in closed form. The footprint
// is the parallelogram p + s dpdx(p) + t dpdy(p), s, t in [-1/2, 1/2] (a box pixel filter,
// the area the supersampling grid covers). A plane wave exp(i w.p) averages over it to
// exp(i w.p0) sinc(w.dx / 2 pi) sinc(w.dy / 2 pi). |sin e| depends on e alone, whose
// distribution over the parallelogram is a trapezoid: filtered exactly (below a width product
// of TRAPEZOID_MIN_AREA, a box of the same variance). sign(sin e) =
// (4/pi) sum_{n odd} sin(n e) / n turns each term of sin a sign(sin e) into two plane waves
// cos(a -+ n e): the first `bl_harmonics` terms are exact, the rest (the trapezoid-filtered
// square wave minus those harmonics) is taken as separable, which is exact for a footprint
// aligned with the weave and small where the footprint is wide (its harmonics vanish) or
// narrow (sin a barely changes over it). Filtering commutes with differentiation, so the
// gradient is the filtered analytic gradient; its covariance inside the footprint (plane
// waves too) is kept as a Cholesky factor L, and the shading averages K x K normals at
// mean + L (z_i, z_j), z the K-point Gauss-Chebyshev nodes (see `sigma_normal`). That is
// the filter of a footprint wide in e (half a cycle or more); a narrower one is cut at the
// jump instead (see `shade_bandlimited`).
// ---------------------------------------------------------------------------------------

// sin(pi z) / (pi z), with the argument of sin kept in [-pi, pi].
fn sinc(z: f32) -> f32 {
    let x = PI * z;
    if abs(x) < 1e-3 {
        return 1.0 - x * x / 6.0;
    }
    return sin(PI * (z - 2.0 * round(0.5 * z))) / x;
}

// t (cycles) against the nearest multiple of half a cycle (an edge of the square wave, a
// crease of |sin 2 pi t|): x = t minus it, in [-1/4, 1/4] and exact (Sterbenz), y = the
// square wave's value just after it.
fn nearest_edge(t: f32) -> vec2<f32> {
    let halves = floor(2.0 * t + 0.5);
    let after = select(-1.0, 1.0, halves - 2.0 * floor(0.5 * halves) == 0.0);
    return vec2<f32>(t - 0.5 * halves, after);
}

// Antiderivative of the unit square wave (+1 on [0, 1/2), -1 on [1/2, 1)): a triangle wave.
fn square_integral(t: f32) -> f32 {
    return 0.5 - abs(fract(t) - 0.5);
}

// The square wave at t (cycles) averaged over a box of width w cycles. Up to half a cycle
// the box holds at most one edge and the mean is a ramp in the exact distance to it, so no
// width loses precision to cancellation.
fn square_filtered(t: f32, w: f32) -> f32 {
    if w > 0.5 {
        return clamp((square_integral(t + 0.5 * w) - square_integral(t - 0.5 * w)) / w, -1.0, 1.0);
    }
    if w > 0.0 {
        let edge = nearest_edge(t);
        return edge.y * clamp(2.0 * edge.x / w, -1.0, 1.0);
    }
    return select(-1.0, 1.0, fract(t) < 0.5);
}

// Antiderivative of |sin 2 pi t|: 1/pi per half cycle.
fn abs_sin_integral(t: f32) -> f32 {
    let halves = floor(2.0 * t);
    let rest = t - 0.5 * halves;
    return (2.0 * halves + 1.0 - cos(TAU * rest)) / TAU;
}

// |sin 2 pi t| averaged over a box of width w cycles (x), and its derivative by t (y). Up to
// half a cycle the box holds at most one crease: without one |sin| is a sinusoid there
// (attenuated by sinc w), with one each side is a 1 - cos = 2 sin^2 integral; neither
// cancels.
fn abs_sin_filtered(t: f32, w: f32) -> vec2<f32> {
    if w > 0.5 {
        let mean = (abs_sin_integral(t + 0.5 * w) - abs_sin_integral(t - 0.5 * w)) / w;
        let slope = (abs(sincos_cycles(t + 0.5 * w).x) - abs(sincos_cycles(t - 0.5 * w).x)) / w;
        return vec2<f32>(clamp(mean, 0.0, 1.0), slope);
    }
    let d = nearest_edge(t).x;
    let sc = sincos_cycles(d);
    if abs(d) >= 0.5 * w {
        return vec2<f32>(abs(sc.x), sign0(d) * TAU * sc.y) * sinc(w);
    }
    let lo = sin(PI * (d - 0.5 * w));
    let hi = sin(PI * (d + 0.5 * w));
    return vec2<f32>((lo * lo + hi * hi) / (PI * w), 2.0 * sc.x * cos(PI * w) / w);
}

// Below this product of its widths (cycles^2) a trapezoid filter is not taken through
// second antiderivatives, which would lose f32 precision to cancellation.
const TRAPEZOID_MIN_AREA: f32 = 1e-4;

// Second antiderivative (zero-mean part) of the square wave (x) and its first (y).
fn square_integral2(t: f32) -> vec2<f32> {
    let r = fract(t);
    if r < 0.5 {
        return vec2<f32>(0.5 * r * r - 0.25 * r, r - 0.25);
    }
    return vec2<f32>(0.75 * r - 0.5 * r * r - 0.25, 0.75 - r);
}

// The same for |sin 2 pi t| - 2/pi.
fn abs_sin_integral2(t: f32) -> vec2<f32> {
    let rho = t - 0.5 * floor(2.0 * t);
    let sc = sincos_cycles(rho);
    return vec2<f32>(rho / TAU - sc.x / (TAU * TAU) - rho * rho / PI, (1.0 - sc.y) / TAU - 2.0 * rho / PI);
}

// The offsets of a trapezoid filter of widths b: f(t + X + Y), X, Y uniform over b[0], b[1],
// averages to (F2(t + h) - F2(t + q) - F2(t - q) + F2(t - h)) / (b0 b1), F2'' = f.
fn trapezoid_offsets(b: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(0.5 * (b.x + b.y), 0.5 * abs(b.x - b.y));
}

// The square wave averaged over the trapezoid of widths b: exact, through the nearest edge
// while the trapezoid spans at most half a cycle.
fn square_trapezoid(t: f32, b: vec2<f32>) -> f32 {
    let lo = min(b.x, b.y);
    let hi = max(b.x, b.y);
    if lo * hi >= TRAPEZOID_MIN_AREA {
        let o = trapezoid_offsets(b);
        let f = square_integral2(t + o.x) - square_integral2(t + o.y) - square_integral2(t - o.y)
            + square_integral2(t - o.x);
        return clamp(f.x / (lo * hi), -1.0, 1.0);
    }
    if lo + hi > 0.5 || hi <= 0.0 {
        return square_filtered(t, hi);
    }
    // E sign(d + Z) of the trapezoid density: linear on its plateau, quadratic beyond.
    let edge = nearest_edge(t);
    let d = abs(edge.x);
    let plateau = 0.5 * (hi - lo);
    let half = 0.5 * (hi + lo);
    var ramp = 1.0;
    if d <= plateau {
        ramp = 2.0 * d / hi;
    } else if d < half {
        ramp = 1.0 - (half - d) * (half - d) / (lo * hi);
    }
    return edge.y * sign0(edge.x) * ramp;
}

// |sin 2 pi t| averaged over the trapezoid of widths b (x) and its derivative by t (y); a
// narrow trapezoid is taken as the box of the same variance.
fn abs_sin_trapezoid(t: f32, b: vec2<f32>) -> vec2<f32> {
    if b.x * b.y >= TRAPEZOID_MIN_AREA {
        let o = trapezoid_offsets(b);
        let f = abs_sin_integral2(t + o.x) - abs_sin_integral2(t + o.y)
            - abs_sin_integral2(t - o.y) + abs_sin_integral2(t - o.x);
        return vec2<f32>(clamp(f.x / (b.x * b.y) + 2.0 / PI, 0.0, 1.0), f.y / (b.x * b.y));
    }
    return abs_sin_filtered(t, length(b));
}

// What the shading needs from the pattern at one sample (or one footprint).
struct Pattern {
    height: f32,
    gradient: vec2<f32>,
    // Columns L0, L1 with L0 L0^T + L1 L1^T the covariance of the gradient inside the
    // footprint (a Cholesky factor); zero for a point.
    spread: mat2x2<f32>,
    warp: f32,
}

const NO_SPREAD: mat2x2<f32> = mat2x2<f32>(0.0, 0.0, 0.0, 0.0);


// Lower-triangular L with L L^T = [[xx, xy], [xy, yy]], the matrix first made positive
// semi-definite (rounding may leave it slightly outside).
fn cholesky2(xx_in: f32, xy: f32, yy_in: f32) -> mat2x2<f32> {
    let xx = max(xx_in, 0.0);
    let yy = max(yy_in, 0.0);
    let sx = sqrt(xx);
    if sx <= 1e-6 * sqrt(xx + yy) || sx == 0.0 {
        return mat2x2<f32>(0.0, 0.0, 0.0, sqrt(yy));
    }
    let l10 = clamp(xy / sx, -sqrt(yy), sqrt(yy));
    return mat2x2<f32>(sx, l10, 0.0, sqrt(max(yy - l10 * l10, 0.0)));
}

// Complex numbers as (re, im): the product, and exp(2 pi i t) for t in cycles.
fn cmul(a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

fn conj(a: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(a.x, -a.y);
}

fn cis_cycles(t: f32) -> vec2<f32> {
    let sc = sincos_cycles(t);
    return vec2<f32>(sc.y, sc.x);
}

// sin(pi z) / (pi z) from s = sin(pi z) (computed by the caller's recurrences). Near z = 0
// the series: there s has lost its relative precision.
fn sinc_from(s: f32, z: f32) -> f32 {
    let x = PI * z;
    if abs(x) < 0.03 {
        return 1.0 - x * x / 6.0 * (1.0 - x * x / 20.0);
    }
    return s / x;
}

// The mean of the plane wave exp(2 pi i (u + n v)) over the footprint relative to its
// value at the centre: sinc(fa.x + n fe.x) sinc(fa.y + n fe.y), the sines from
// ha = exp(i pi fa) and hn = exp(i pi n fe) per edge (x: along dpdx, y: along dpdy).
fn wave_attenuation(
    fa: vec2<f32>,
    fe: vec2<f32>,
    n: f32,
    ha_x: vec2<f32>,
    ha_y: vec2<f32>,
    hn_x: vec2<f32>,
    hn_y: vec2<f32>,
) -> f32 {
    return sinc_from(cmul(ha_x, hn_x).y, fa.x + n * fe.x) * sinc_from(cmul(ha_y, hn_y).y, fa.y + n * fe.y);
}

// The weave at p averaged over the footprint spanned by dx = dpdx(p) and dy = dpdy(p).
// Every wave is a product of a few exp(i phase): the harmonics' waves and attenuations come
// from powers taken by complex products, six sines and cosines in all.
fn pattern_filtered(t: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>) -> Pattern {
    let k = pattern_frequency() / TAU;
    // The footprint's edges in cycles of a and of e: what one pixel step moves each phase by.
    let fa = k.x * vec2<f32>(dx.x, dy.x);
    let fe = k.y * vec2<f32>(dx.y, dy.y);
    let widths_e = abs(fe);
    let ea = cis_cycles(t.x);
    let ee = cis_cycles(t.y);
    let ee2 = cmul(ee, ee);
    // Half-turns exp(i pi f) of each edge: sin(pi (fa + n fe)) = Im(ha hn^n).
    let ha_x = cis_cycles(0.5 * fa.x);
    let ha_y = cis_cycles(0.5 * fa.y);
    let he_x = cis_cycles(0.5 * fe.x);
    let he_y = cis_cycles(0.5 * fe.y);
    let he2_x = cmul(he_x, he_x);
    let he2_y = cmul(he_y, he_y);
    let one = vec2<f32>(1.0, 0.0);
    let att_a = wave_attenuation(fa, fe, 0.0, ha_x, ha_y, one, one);
    // The square wave's harmonics n = 1, 3, 5, ...: exact over the parallelogram for sin a
    // and cos a times them, and alone (what the separable rest leaves out).
    var sin_sq = 0.0;
    var cos_sq = 0.0;
    var sq_harmonics = 0.0;
    // exp(i n e), exp(i pi n fe) per edge, advanced by n -> n + 2.
    var en = ee;
    var hn_x = he_x;
    var hn_y = he_y;
    // n = 1: kept for the covariance's cos(a -+ e) below.
    var att_first = vec2<f32>(0.0);
    var first = array<vec2<f32>, 2>(vec2<f32>(0.0), vec2<f32>(0.0));
    let count = u32(clamp(round(params.bl_harmonics), 0.0, 32.0));
    for (var i = 0u; i < max(count, 1u); i++) {
        let n = f32(2u * i + 1u);
        let plus = cmul(ea, en);
        let minus = cmul(ea, conj(en));
        let att_plus = wave_attenuation(fa, fe, n, ha_x, ha_y, hn_x, hn_y);
        let att_minus = wave_attenuation(fa, fe, -n, ha_x, ha_y, conj(hn_x), conj(hn_y));
        if i == 0u {
            att_first = vec2<f32>(att_minus, att_plus);
            first = array<vec2<f32>, 2>(minus, plus);
        }
        if i < count {
            let c = 2.0 / (PI * n);
            sin_sq += c * (att_minus * minus.x - att_plus * plus.x);
            cos_sq += c * (att_plus * plus.y - att_minus * minus.y);
            let att_e = wave_attenuation(vec2<f32>(0.0), fe, n, one, one, hn_x, hn_y);
            sq_harmonics += 2.0 * c * att_e * en.y;
        }
        en = cmul(en, ee2);
        hn_x = cmul(hn_x, he2_x);
        hn_y = cmul(hn_y, he2_y);
    }
    let square_e = square_trapezoid(t.y, widths_e);
    let rest = square_e - sq_harmonics;
    sin_sq = clamp(sin_sq + att_a * ea.y * rest, -1.0, 1.0);
    cos_sq = clamp(cos_sq + att_a * ea.x * rest, -1.0, 1.0);
    let abs_e = abs_sin_trapezoid(t.y, widths_e);

    let r = params.r;
    let norm = 1.0 / (2.0 + r);
    let height = clamp((sin_sq + r * abs_e.x + 1.0) * norm, 0.0, 1.0);
    let amp_x = TAU * k.x * norm;
    let amp_y = r * TAU * k.y * norm;
    let gx = amp_x * cos_sq;
    let gy = clamp(r * norm * k.y * abs_e.y, -amp_y, amp_y);
    // Second moments: gx^2 = amp_x^2 cos^2 a, gy^2 = amp_y^2 cos^2 e (sign^2 = 1) and
    // gx gy = amp_x amp_y cos a cos e, each a sum of plane waves.
    let exx = amp_x * amp_x * 0.5
        * (1.0 + wave_attenuation(2.0 * fa, fe, 0.0, cmul(ha_x, ha_x), cmul(ha_y, ha_y), one, one)
        * cmul(ea, ea).x);
    let eyy = amp_y * amp_y * 0.5
        * (1.0 + wave_attenuation(vec2<f32>(0.0), fe, 2.0, one, one, he2_x, he2_y) * ee2.x);
    let exy = amp_x * amp_y * 0.5 * (att_first.x * first[0].x + att_first.y * first[1].x);
    let spread = cholesky2(exx - gx * gx, exy - gx * gy, eyy - gy * gy);
    // The warp shows where sign(sin a) sign(sin e) > 0 (`warp_visibility`): the first
    // harmonic of its softened square wave in a, (4/pi) sinc(WARP_EDGE) sin a, times the one in
    // e is sin_sq, exact over the footprint; the rest of the wave in a is taken separably.
    let first_a = 4.0 / PI * sinc(WARP_EDGE);
    let rest_a = square_filtered(t.x, sqrt(dot(fa, fa) + WARP_EDGE * WARP_EDGE)) - first_a * att_a * ea.y;
    let warp = clamp(0.5 + 0.5 * (first_a * sin_sq + rest_a * square_e), 0.0, 1.0);
    return Pattern(height, vec2<f32>(gx, gy), spread, warp);
}

// ---------------------------------------------------------------------------------------
// A footprint that spans less than half a cycle of e crosses at most one jump line of the
// weave (sin e = 0, where floor(sin e) switches and |sin e| creases). On either side the
// weave is smooth: f_w = sigma (sin a + r sin e) with sigma = sign(sin e) constant. There
// the footprint is cut along that line and each piece is filtered and shaded on its own:
// its area, centroid and covariance exactly (the pixel square clipped by a half-plane), its
// plane waves attenuated as by a box of that covariance, its normals from its own
// gradient, its colour from its own threads. A resolved weave's pixel thus never averages
// the normals of both sides of the jump into one cloud.
// ---------------------------------------------------------------------------------------

// Area, first moments (of s, t) and second moments (s^2, s t, t^2) of a polygon in the
// pixel square, summed edge by edge (Green's theorem).
struct Moments {
    area: f32,
    first: vec2<f32>,
    second: vec3<f32>,
}

fn add_edge(m: Moments, p: vec2<f32>, q: vec2<f32>) -> Moments {
    let c = p.x * q.y - q.x * p.y;
    let xy = 0.5 * (p.x * q.y + q.x * p.y) + p.x * p.y + q.x * q.y;
    return Moments(
        m.area + 0.5 * c,
        m.first + (p + q) * (c / 6.0),
        m.second + vec3<f32>(p.x * p.x + p.x * q.x + q.x * q.x, xy, p.y * p.y + p.y * q.y + q.y * q.y)
            * (c / 12.0),
    );
}

// A polygon's moments summed edge by edge as its vertices come (`clipped_square`).
struct Outline {
    m: Moments,
    first: vec2<f32>,
    prev: vec2<f32>,
    started: bool,
}

fn outline_to(o: Outline, v: vec2<f32>) -> Outline {
    var out = o;
    if o.started {
        out.m = add_edge(o.m, o.prev, v);
    } else {
        out.first = v;
        out.started = true;
    }
    out.prev = v;
    return out;
}

// The moments of the part of the pixel square [-1/2, 1/2]^2 where dot(w, (s, t)) > d: the
// square clipped by the half-plane (Sutherland-Hodgman), its edges summed as they come.
fn clipped_square(w: vec2<f32>, d: f32) -> Moments {
    var o = Outline(Moments(0.0, vec2<f32>(0.0), vec3<f32>(0.0)), vec2<f32>(0.0), vec2<f32>(0.0), false);
    var p = vec2<f32>(-0.5, -0.5);
    for (var i = 0u; i < 4u; i++) {
        // The next corner, counter-clockwise.
        let q = vec2<f32>(-p.y, p.x);
        let fp = dot(w, p) - d;
        let fq = dot(w, q) - d;
        if fp > 0.0 {
            o = outline_to(o, p);
        }
        if (fp > 0.0) != (fq > 0.0) {
            o = outline_to(o, p + (q - p) * (fp / (fp - fq)));
        }
        p = q;
    }
    if o.started {
        o.m = add_edge(o.m, o.prev, o.first);
    }
    return o.m;
}

// The width of a box (a uniform distribution) of the given variance, in the same units.
fn box_width(variance: f32) -> f32 {
    return sqrt(12.0 * max(variance, 0.0));
}

// One piece of a footprint: its share of the pixel, its centroid and covariance as offsets
// of the phases (a, e) in cycles from the pixel centre's.
struct Piece {
    weight: f32,
    centre: vec2<f32>,
    // (aa, ae, ee), cycles^2.
    cov: vec3<f32>,
}

// The piece with moments m, mapped into phase offsets by the footprint's edges fa (of a) and
// fe (of e) per unit of s and t.
fn piece_from(m: Moments, fa: vec2<f32>, fe: vec2<f32>) -> Piece {
    let area = max(m.area, 1e-12);
    let c = clamp(m.first / area, vec2<f32>(-0.5), vec2<f32>(0.5));
    let ss = clamp(m.second.x / area - c.x * c.x, 0.0, 0.25);
    let tt = clamp(m.second.z / area - c.y * c.y, 0.0, 0.25);
    let st = clamp(m.second.y / area - c.x * c.y, -sqrt(ss * tt), sqrt(ss * tt));
    let cov = vec3<f32>(
        fa.x * fa.x * ss + 2.0 * fa.x * fa.y * st + fa.y * fa.y * tt,
        fa.x * fe.x * ss + (fa.x * fe.y + fa.y * fe.x) * st + fa.y * fe.y * tt,
        fe.x * fe.x * ss + 2.0 * fe.x * fe.y * st + fe.y * fe.y * tt,
    );
    return Piece(max(m.area, 0.0), vec2<f32>(dot(fa, c), dot(fe, c)), cov);
}

// The pattern at p: point-sampled, or band-limited over the footprint (dx, dy).
fn pattern_at(p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>) -> Pattern {
    if aa_mode == AA_MODE_BANDLIMIT {
        return pattern_filtered(pattern_phase(p), dx, dy);
    }
    let s = weave_sample(p);
    return Pattern(s.x, s.yz, NO_SPREAD, warp_visibility(p));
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

// Fraction of a period the central-difference step never exceeds: a step of period / 16
// loses 2.6 % of a sinusoid's slope (sin(kh) / kh); a step of a period or more measures
// nothing of the wave.
const FD_MAX_STEP_PERIODS: f32 = 0.0625;

// Gradient by central differences of the height, per unit of surface length (`metric` turns
// the pattern step into one). Across the floor() jump it sees the groove as a spike: that is
// the method's honest behaviour. Per axis the step is the user's, raised to ~8 ulps of |p|
// (below that p + h rounds to p), and capped at FD_MAX_STEP_PERIODS of that axis's period
// (fd_step's smallest value, 1e-6, is a whole period at 6.3e6 rad per unit). The
// difference is divided by the step p + h - (p - h) actually taken, as rounded.
fn central_gradient(
    p: vec2<f32>,
    h_user: f32,
    dx: vec2<f32>,
    dy: vec2<f32>,
    metric: vec2<f32>,
) -> vec2<f32> {
    let period = TAU / pattern_frequency();
    let h = min(vec2<f32>(max(h_user, 1e-6 * max(abs(p.x), abs(p.y)))), FD_MAX_STEP_PERIODS * period);
    let x_hi = p.x + h.x;
    let x_lo = p.x - h.x;
    let y_hi = p.y + h.y;
    let y_lo = p.y - h.y;
    let dh = vec2<f32>(
        pattern_at(vec2<f32>(x_hi, p.y), dx, dy).height - pattern_at(vec2<f32>(x_lo, p.y), dx, dy).height,
        pattern_at(vec2<f32>(p.x, y_hi), dx, dy).height - pattern_at(vec2<f32>(p.x, y_lo), dx, dy).height,
    );
    // A step that rounded away entirely has dh = 0: no slope, not 0 / 0.
    let taken = vec2<f32>(x_hi - x_lo, y_hi - y_lo) * metric;
    return dh / max(taken, vec2<f32>(1e-30));
}

// The surface gradient from screen derivatives (Mikkelsen 2010, "Bump Mapping Unparametrized
// Surfaces on the GPU"): sigma_s, sigma_t are the world position's derivatives across the
// pixel, dh the height's; the result is expressed along T and B of `tbn`. Independent of the
// pattern coordinates' derivatives and of the metric, so any frame gets the right slope.
fn screen_gradient(dh: vec2<f32>, g: Geometry) -> vec2<f32> {
    let n = g.tbn[2];
    let r1 = cross(g.sigma_t, n);
    let r2 = cross(n, g.sigma_s);
    let det = dot(g.sigma_s, r1);
    if !(abs(det) > 1e-30) {
        return vec2<f32>(0.0);
    }
    let grad = (dh.x * r1 + dh.y * r2) / det;
    return vec2<f32>(dot(grad, g.tbn[0]), dot(grad, g.tbn[1]));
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
    if params.frame_mode == FRAME_MODE_REFERENCE {
        return reference_basis(n);
    }
    if params.frame_mode == FRAME_MODE_DUFF {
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
    // (|dP/dx|, |dP/dy|): surface length per pattern unit along T and B (see src/mesh.rs).
    @location(4) metric: vec2<f32>,
}

// A vertex without its tangent and metric: what `vs_plain` reads when no effect needs the
// frame.
struct PlainVertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(3) pattern: vec2<f32>,
}

struct VertexOut {
    @invariant @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) tangent: vec4<f32>,
    @location(3) pattern: vec2<f32>,
    @location(4) metric: vec2<f32>,
}

fn vertex_out(position: vec3<f32>, normal: vec3<f32>, pattern: vec2<f32>) -> VertexOut {
    // The mesh lives in world space (identity model matrix).
    var out: VertexOut;
    out.clip = frame.view_proj * vec4<f32>(position, 1.0);
    out.world = position;
    out.normal = safe_normalize(normal, vec3<f32>(0.0, 0.0, 1.0));
    out.tangent = vec4<f32>(0.0);
    out.pattern = pattern;
    out.metric = vec2<f32>(1.0);
    return out;
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    // The frame is made orthonormal here; the fragment stage re-orthonormalises after
    // interpolation.
    var out = vertex_out(v.position, v.normal, v.pattern);
    let frame_vs = tangent_frame(out.normal, v.tangent);
    out.tangent = vec4<f32>(frame_vs[0], select(1.0, -1.0, v.tangent.w < 0.0));
    out.metric = v.metric;
    return out;
}

@vertex
fn vs_plain(v: PlainVertexIn) -> VertexOut {
    return vertex_out(v.position, v.normal, v.pattern);
}

fn finite3(v: vec3<f32>) -> bool {
    // NaN fails every comparison; the bound catches Inf.
    return all(abs(v) < vec3<f32>(1e30));
}

// Where the pattern lies on the surface at a fragment: the frame (T, B along increasing
// pattern x and y, N), the metric (surface length per pattern unit along T and B) and the
// world position's screen derivatives (for the screen-space normal).
struct Geometry {
    tbn: mat3x3<f32>,
    metric: vec2<f32>,
    sigma_s: vec3<f32>,
    sigma_t: vec3<f32>,
}

// The surface at one pattern sample: tangent-space normal, height and warp indicator. The
// screen method's derivatives need uniform control flow: every caller is reached through
// branches on uniforms and constants only.
struct Surface {
    n_tangent: vec3<f32>,
    height: f32,
    warp: f32,
}

// Sigma points per axis (`bl_sigma_points`): K x K normals are shaded and averaged. 3 x 3
// is not offered: its centre node (the flat normal, weight 1/9) over-brightens steep weaves.
fn sigma_count() -> u32 {
    return select(2u, 4u, params.bl_sigma_points == BL_SIGMA_POINTS_4X4);
}

// The tangent-space normal at sigma point i (0..K^2-1) of a gradient with mean g and spread
// L: g + L (z_i, z_j), z the K-point Gauss-Chebyshev nodes sqrt 2 cos((2j + 1) pi / 2K)
// (mean 0, variance 1; exact for a fully averaged sinusoid's arcsine distribution up to
// degree 2K - 1; K = 2 gives +-1).
fn sigma_normal(g: vec2<f32>, s: mat2x2<f32>, k: u32, i: u32) -> vec3<f32> {
    let z = vec2<f32>(chebyshev_node(i % k, k), chebyshev_node(i / k, k));
    return bump_normal(g + s * z, params.bump);
}

// Node j of the K-point rule above, for K = 1, 2 or 4.
fn chebyshev_node(j: u32, k: u32) -> f32 {
    let side = select(-1.0, 1.0, 2u * j + 1u < k);
    let outer = j == 0u || j == k - 1u;
    // sqrt 2 cos(pi / 8) and sqrt 2 cos(3 pi / 8).
    let four = select(0.5411961, 1.3065630, outer);
    return side * select(select(0.0, 1.0, k == 2u), four, k == 4u);
}

fn surface_at(p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>, g: Geometry) -> Surface {
    let pat = pattern_at(p, dx, dy);
    // The slopes per unit of surface length: pattern units are surface length only where
    // the metric is 1 (`shade_bandlimited` and `piece_surface` divide by it likewise).
    let gradient = pat.gradient / g.metric;
    var n_t = vec3<f32>(0.0, 0.0, 1.0);
    if !bump_mapping {
        return Surface(n_t, pat.height, pat.warp);
    }
    switch normal_mode {
        case NORMAL_MODE_PAPER: {
            if aa_mode == AA_MODE_BANDLIMIT {
                // The paper's vector from the filtered derivatives and height.
                let norm = 1.0 / (2.0 + params.r);
                let d = pat.gradient / (pattern_frequency() * norm);
                n_t = safe_normalize(vec3<f32>(d, pat.height), vec3<f32>(0.0, 0.0, 1.0));
            } else {
                n_t = paper_normal(p);
            }
        }
        case NORMAL_MODE_CENTRAL: {
            n_t = bump_normal(central_gradient(p, params.fd_step, dx, dy, g.metric), params.bump);
        }
        case NORMAL_MODE_FLAT: {
            // Flat: the pattern's colour on the geometric normal, the baseline that tells
            // what a normal method costs.
            n_t = vec3<f32>(0.0, 0.0, 1.0);
        }
        case NORMAL_MODE_SCREEN: {
            // Screen-space: the height's change across the pixel against the world
            // position's (`screen_gradient`).
            let dh = vec2<f32>(dpdx(pat.height), dpdy(pat.height));
            n_t = bump_normal(screen_gradient(dh, g), params.bump);
        }
        default: {
            n_t = bump_normal(gradient, params.bump);
        }
    }
    return Surface(n_t, pat.height, pat.warp);
}

// ---------------------------------------------------------------------------------------
// Colour and light.
// ---------------------------------------------------------------------------------------

// An integer hash (Wellons' lowbias32): per-thread variation without a texture.
fn hash_u32(v: u32) -> u32 {
    var x = v;
    x ^= x >> 16u;
    x *= 0x7feb352du;
    x ^= x >> 15u;
    x *= 0x846ca68bu;
    x ^= x >> 16u;
    return x;
}

// Seeds of the warp's and the weft's thread hashes.
const WARP_SEED: u32 = 0x9e3779b9u;
const WEFT_SEED: u32 = 0x85ebca6bu;

// A factor in [1 - v, 1 + v] per thread id.
fn thread_tint(id: i32, seed: u32, v: f32) -> f32 {
    let h = f32(hash_u32(bitcast<u32>(id) ^ seed) >> 8u) / 16777216.0;
    return 1.0 + v * (2.0 * h - 1.0);
}

// Each warp thread fills half a cycle of a and each weft thread half a cycle of e, so a
// thread's id is 2 x (whole cycles) + (which half): exact at any distance from the origin,
// as the phase is. Ids live in [0, 2^25): the neighbour of id 0 below it is 2^25 - 1.
const THREAD_ID_MASK: i32 = 0x1ffffff;

// The tint of the threads across a box `width` cycles wide centred on phase t (cycles past
// whole cycle `whole`), each thread weighted by its share of the box; a point for width 0.
// Threads wholly inside a box that holds three or more are taken at their mean tint, 1:
// what that leaves out is their own sampling noise, v / sqrt(3 m) for m of them.
fn tint_filtered(t: f32, whole: i32, width: f32, seed: u32, v: f32) -> f32 {
    let lo = t - 0.5 * width;
    let hi = t + 0.5 * width;
    let first = floor(2.0 * lo);
    let last = floor(2.0 * hi);
    let tint_first = thread_tint((2 * whole + i32(first)) & THREAD_ID_MASK, seed, v);
    let tint_last = thread_tint((2 * whole + i32(last)) & THREAD_ID_MASK, seed, v);
    let head = 0.5 * (first + 1.0) - lo;
    let tail = hi - 0.5 * last;
    let inside = 0.5 * max(last - first - 1.0, 0.0);
    let mean = (tint_first * head + tint_last * tail + inside) / max(head + tail + inside, 1e-30);
    return select(mean, tint_first, last == first);
}

// The yarn colour at p where the warp shows by `warp`, the tints averaged over boxes of
// `widths` cycles of a and of e (0: at the point).
fn albedo_at(p: vec2<f32>, warp: f32, widths: vec2<f32>) -> vec3<f32> {
    return albedo_of(pattern_cycles(p), warp, widths);
}

// The same from the phases at p.
fn albedo_of(c: array<Cycles, 2>, warp: f32, widths: vec2<f32>) -> vec3<f32> {
    if !thread_colors {
        return params.warp_color;
    }
    let v = params.thread_variation;
    let warp_c = params.warp_color * tint_filtered(c[0].part, c[0].whole, widths.x, WARP_SEED, v);
    let weft_c = params.weft_color * tint_filtered(c[1].part, c[1].whole, widths.y, WEFT_SEED, v);
    return mix(weft_c, warp_c, warp);
}

// What the light sees at a sample: the yarn colour, the direction the yarn runs in tangent
// space (warp along B, weft along T) and the height (for the grooves' occlusion).
struct Material {
    albedo: vec3<f32>,
    yarn: vec3<f32>,
    height: f32,
}

// The yarn's direction in tangent space where the warp shows by `warp` (0: weft, 1: warp).
fn yarn_direction(warp: f32) -> vec3<f32> {
    return safe_normalize(vec3<f32>(1.0 - warp, warp, 0.0), vec3<f32>(1.0, 0.0, 0.0));
}

// The light at a pixel in its tangent frame (T, B, N): towards the light (l), the half
// vector (h), and the intensity where the geometric surface faces the light, 0 elsewhere, so
// that bumps do not glint from behind (lit). Every normal of the pixel is lit by it, in
// tangent space, with no transform per normal.
struct Light {
    l: vec3<f32>,
    h: vec3<f32>,
    lit: f32,
}

// n: the geometric normal; tbn: the frame (without tangents, only its N is set, and every
// normal is N).
fn pixel_light(n: vec3<f32>, tbn: mat3x3<f32>, view_dir: vec3<f32>) -> Light {
    let l = frame.light.xyz;
    let h = safe_normalize(l + view_dir, n);
    let to_tangent = transpose(tbn);
    return Light(to_tangent * l, to_tangent * h, select(0.0, frame.light.w, dot(n, l) > 0.0));
}

// What the unit tangent-space normal nb receives of the light: the diffuse cosine (x), the
// Blinn-Phong lobe (y, where `highlight` asks for it) and the Kajiya-Kay sheen lobe (z) of a
// fibre along `yarn`. The colour is linear in them (`shade`), so the normals of one material
// average here, before it.
fn light_terms(nb: vec3<f32>, light: Light, yarn: vec3<f32>, highlight: bool) -> vec3<f32> {
    var terms = vec3<f32>(0.0);
    if diffuse {
        terms.x = max(dot(nb, light.l), 0.0);
    }
    if blinn_phong && highlight {
        terms.y = pow(max(dot(nb, light.h), 0.0), params.shininess);
    }
    if yarn_sheen {
        // Kajiya-Kay: a fibre reflects in a cone around its direction, so the highlight runs
        // across the yarn. The direction is kept tangent to the bumped surface.
        let t = safe_normalize(yarn - nb * dot(nb, yarn), vec3<f32>(0.0));
        let t_h = dot(t, light.h);
        let sin_th = sqrt(max(1.0 - t_h * t_h, 0.0));
        let facing = clamp(4.0 * dot(nb, light.l), 0.0, 1.0);
        terms.z = pow(sin_th, params.aniso_shininess) * facing;
    }
    return terms;
}

// The colour of material m under (averaged) light terms.
fn shade(terms: vec3<f32>, m: Material, light: Light) -> vec3<f32> {
    var light_in = params.ambient + frame.light.w * terms.x;
    if groove_occlusion {
        // The grooves (height 0) see less of the sky and of the light than the crowns.
        light_in *= mix(1.0 - params.occlusion_strength, 1.0, m.height);
    }
    var colour = m.albedo * light_in;
    if blinn_phong {
        colour += vec3<f32>(params.specular * terms.y * light.lit);
    }
    if yarn_sheen {
        colour += m.albedo * (params.aniso_strength * terms.z * light.lit);
    }
    return colour;
}

// The colour of a surface sample.
fn shade_surface(s: Surface, m: Material, light: Light) -> vec3<f32> {
    return shade(light_terms(s.n_tangent, light, m.yarn, true), m, light);
}

fn material_at(p: vec2<f32>, s: Surface) -> Material {
    var m = Material(albedo_at(p, s.warp, vec2<f32>(0.0)), vec3<f32>(0.0), s.height);
    if yarn_sheen {
        m.yarn = yarn_direction(s.warp);
    }
    return m;
}

// What a pixel shows: its colour, and for the debug views the mean bumped normal (before
// normalising) and the mean height.
struct Shaded {
    colour: vec3<f32>,
    n_avg: vec3<f32>,
    height: f32,
}


// A highlight under this (linear colour) is dropped: half an 8-bit step of sRGB where sRGB is
// steepest (1 / (2 x 255 x 12.92), at black), so what is dropped moves no pixel by as much.
const HIGHLIGHT_UNSEEN: f32 = 1.5e-4;

// Below this (normal tilt across a piece)^2 x (sharpness of the lobes) one normal shades a
// piece as well as its sigma points would (the second-order term is under an 8-bit step).
const SPREAD_NEGLIGIBLE: f32 = 1e-3;

// How sharply the shading bends with the normal: 1 for Lambert, plus the highlights' lobes.
fn shading_sharpness() -> f32 {
    var s = 1.0;
    if blinn_phong {
        s += params.specular * params.shininess;
    }
    if yarn_sheen {
        s += params.aniso_strength * params.aniso_shininess;
    }
    return s;
}

// The normals of a gradient g with spread L (both per unit of surface length), lit with
// material m and averaged: `count` x `count` sigma points g + L (z_i, z_j) (see
// `sigma_normal`), or g alone where the spread is negligible.
fn shade_spread(
    tbn: mat3x3<f32>,
    g: vec2<f32>,
    spread: mat2x2<f32>,
    count: u32,
    m: Material,
    light: Light,
) -> Shaded {
    if !bump_mapping || normal_mode == NORMAL_MODE_FLAT {
        let up = vec3<f32>(0.0, 0.0, 1.0);
        return Shaded(shade(light_terms(up, light, m.yarn, true), m, light), tbn[2], m.height);
    }
    let tilt = params.bump * (length(spread[0]) + length(spread[1]));
    // The count is a loop bound, not an `if`: a SIMD rasteriser that runs both sides of a
    // branch (llvmpipe does) still ends a loop when no pixel of the group needs another
    // pass, so the sigma points cost only where some pixel needs them.
    let per_axis = select(count, 1u, tilt * tilt * shading_sharpness() < SPREAD_NEGLIGIBLE);
    let total = per_axis * per_axis;
    var terms = vec3<f32>(0.0);
    var normals = vec3<f32>(0.0);
    var nh_max = 0.0;
    for (var i = 0u; i < total; i++) {
        let nb = sigma_normal(g, spread, per_axis, i);
        terms += light_terms(nb, light, m.yarn, false);
        normals += nb;
        nh_max = max(nh_max, dot(nb, light.h));
    }
    // The highlight's lobes, where one of the normals sees it: where none does, each lobe,
    // and so their mean, adds less than HIGHLIGHT_UNSEEN to the colour. A loop bound, so a
    // group of pixels none of which sees the highlight takes one masked pass, not `total`.
    let seen = params.specular * pow(nh_max, params.shininess) * light.lit > HIGHLIGHT_UNSEEN;
    let lobes = select(0u, total, blinn_phong && seen);
    for (var i = 0u; i < lobes; i++) {
        let nb = sigma_normal(g, spread, per_axis, i);
        terms.y += pow(max(dot(nb, light.h), 0.0), params.shininess);
    }
    let w = 1.0 / f32(total);
    return Shaded(shade(terms * w, m, light), tbn * (normals * w), m.height);
}

// The integral from 0 to u of the warp's softened edge clamp(2 v / WARP_EDGE, -1, 1) (the
// box-filtered square wave next to its edge): even in u.
fn edge_integral(u: f32) -> f32 {
    let d = abs(u);
    return select(d - 0.25 * WARP_EDGE, d * d / WARP_EDGE, d <= 0.5 * WARP_EDGE);
}

// The warp over a piece that spans a box `width` cycles wide in a around phase ta, on the
// side `sigma` of the jump: its share of the piece (x) and that share weighted by the warp
// threads' tints (y). Near an edge of a (every half cycle: where the warp thread changes and
// the softened edge of `warp_visibility` is centred) each side of it is integrated on its
// own, so each thread's tint goes with its own share of the warp; a box too wide for one
// edge takes the share and the tints through boxes, apart.
fn warp_over(ta: f32, width: f32, sigma: f32, whole_a: i32) -> vec2<f32> {
    let v = select(0.0, params.thread_variation, thread_colors);
    let edge = nearest_edge(ta);
    let x = edge.x;
    let side = sigma * edge.y;
    let after = (2 * whole_a + i32(round(2.0 * (ta - x)))) & THREAD_ID_MASK;
    let tint_after = thread_tint(after, WARP_SEED, v);
    let tint_before = thread_tint((after - 1) & THREAD_ID_MASK, WARP_SEED, v);
    let lo = x - 0.5 * width;
    let hi = x + 0.5 * width;
    let past = 0.5 * (max(hi, 0.0) - max(lo, 0.0))
        + 0.5 * side * (edge_integral(max(hi, 0.0)) - edge_integral(max(lo, 0.0)));
    let before = 0.5 * (min(hi, 0.0) - min(lo, 0.0))
        + 0.5 * side * (edge_integral(min(hi, 0.0)) - edge_integral(min(lo, 0.0)));
    let near = vec2<f32>(past + before, tint_after * past + tint_before * before) / max(width, 1e-30);
    let at_point = 0.5 + 0.5 * side * clamp(2.0 * x / WARP_EDGE, -1.0, 1.0);
    let point = vec2<f32>(at_point, at_point * select(tint_before, tint_after, x >= 0.0));
    // Wide enough to reach the next edge (a quarter cycle off at most, less half the soft
    // edge): the share and the tints apart.
    let share = 0.5 + 0.5 * sigma * square_filtered(ta, sqrt(width * width + WARP_EDGE * WARP_EDGE));
    let wide = vec2<f32>(share, share * tint_filtered(ta, whole_a, width, WARP_SEED, v));
    return select(select(near, point, width < 1e-6), wide, width > 0.4);
}

// What the shading needs of a footprint or of one piece of it: the mean gradient and its
// spread (per unit of surface length), the material.
struct Lit {
    gradient: vec2<f32>,
    spread: mat2x2<f32>,
    material: Material,
}

// One piece of a footprint (see `Piece`), on the side `sigma` = sign(sin e) of the jump and
// in weft thread `weft_id`: its pattern through its centroid's phase and its covariance.
// `t` is the pixel centre's phase, `whole_a` its whole cycles of a.
fn piece_surface(
    piece: Piece,
    sigma: f32,
    weft_id: i32,
    t: vec2<f32>,
    whole_a: i32,
    metric: vec2<f32>,
) -> Lit {
    let ta = t.x + piece.centre.x;
    let te = t.y + piece.centre.y;
    // The mean of a plane wave over the piece: its value at the centroid, attenuated as by
    // a box of the piece's variance along it, sinc(sqrt(12 var)): exact to second order in
    // the piece's size, and exact for the long, even pieces of a grazing footprint (a
    // Gaussian would not fall to zero across a whole cycle).
    let ca = cis_cycles(ta);
    let ce = cis_cycles(te);
    let box = vec2<f32>(box_width(piece.cov.x), box_width(piece.cov.z));
    let att_a = sinc(box.x);
    let att_e = sinc(box.y);
    let r = params.r;
    let norm = 1.0 / (2.0 + r);
    let height = clamp((sigma * (att_a * ca.y + r * att_e * ce.y) + 1.0) * norm, 0.0, 1.0);
    // f_w = sigma (sin a + r sin e): its slope per unit of surface length, cos a and cos e
    // scaled, and their covariance across the piece from the waves 2a, 2e, a -+ e.
    let amp = sigma * norm * pattern_frequency() * vec2<f32>(1.0, r) / metric;
    let cos_a = att_a * ca.x;
    let cos_e = att_e * ce.x;
    let gradient = amp * vec2<f32>(cos_a, cos_e);
    let cos2_a = 0.5 * (1.0 + sinc(2.0 * box.x) * cmul(ca, ca).x);
    let cos2_e = 0.5 * (1.0 + sinc(2.0 * box.y) * cmul(ce, ce).x);
    let var_minus = piece.cov.x - 2.0 * piece.cov.y + piece.cov.z;
    let var_plus = piece.cov.x + 2.0 * piece.cov.y + piece.cov.z;
    let cos_ae = 0.5 * (sinc(box_width(var_minus)) * cmul(ca, conj(ce)).x
        + sinc(box_width(var_plus)) * cmul(ca, ce).x);
    let spread = cholesky2(
        amp.x * amp.x * (cos2_a - cos_a * cos_a),
        amp.x * amp.y * (cos_ae - cos_a * cos_e),
        amp.y * amp.y * (cos2_e - cos_e * cos_e),
    );

    // The warp over the piece, in a a box of the piece's variance.
    let warp = warp_over(ta, box.x, sigma, whole_a);
    var m = Material(params.warp_color, vec3<f32>(0.0), height);
    if thread_colors {
        let weft_c = params.weft_color * thread_tint(weft_id, WEFT_SEED, params.thread_variation);
        m.albedo = weft_c * (1.0 - warp.x) + params.warp_color * warp.y;
    }
    if yarn_sheen {
        m.yarn = yarn_direction(warp.x);
    }
    return Lit(gradient, spread, m);
}

// How far the footprint p + s dx + t dy (s, t in [-1/2, 1/2]) reaches from its centre in
// cycles of e.
fn reach_in_e(dx: vec2<f32>, dy: vec2<f32>) -> f32 {
    let fe = pattern_frequency().y / TAU * vec2<f32>(dx.y, dy.y);
    return 0.5 * (abs(fe.x) + abs(fe.y));
}

// Whether a footprint reaching `reach` cycles of e is filtered whole: under a quarter cycle
// it holds at most one jump line and is cut there instead (a non-finite reach is cut).
fn is_wide(reach: f32) -> bool {
    return reach >= 0.25;
}

// The band-limited pixel (analytic or flat normals). A footprint narrow in e (less than
// half a cycle: at most one jump line) is cut along the jump into its pieces; a wider one,
// where many threads meet in a pixel, is filtered whole by `pattern_filtered`. Either way
// each piece is then shaded at its sigma points by the same loop, so a SIMD rasteriser that
// runs both sides of a branch (llvmpipe) shades a pixel's normals once, not once per path.
fn shade_bandlimited(
    p: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
    geo: Geometry,
    light: Light,
) -> Shaded {
    let k = pattern_frequency() / TAU;
    let fa = k.x * vec2<f32>(dx.x, dy.x);
    let fe = k.y * vec2<f32>(dx.y, dy.y);
    let reach_e = reach_in_e(dx, dy);
    var wide = is_wide(reach_e);
    if bandlimit_path != 0u {
        wide = bandlimit_path == 1u;
    }
    let c = pattern_cycles(p);
    let t = vec2<f32>(c[0].part, c[1].part);
    var whole = Lit(vec2<f32>(0.0), NO_SPREAD, Material(vec3<f32>(0.0), vec3<f32>(0.0), 0.0));
    if wide {
        let pat = pattern_filtered(t, dx, dy);
        let spread = mat2x2<f32>(pat.spread[0] / geo.metric, pat.spread[1] / geo.metric);
        // The tints over boxes of the footprint's spread in a and in e.
        let widths = vec2<f32>(length(fa), length(fe));
        var m = Material(albedo_of(c, pat.warp, widths), vec3<f32>(0.0), pat.height);
        if yarn_sheen {
            m.yarn = yarn_direction(pat.warp);
        }
        whole = Lit(pat.gradient / geo.metric, spread, m);
    }
    // The nearest jump line, `beyond` cycles of e below the centre; sign(sin e) just past
    // it, and the weft threads either side of it.
    let edge = nearest_edge(t.y);
    let beyond = edge.x;
    let sign_after = edge.y;
    let id_after = (2 * c[1].whole + i32(round(2.0 * (t.y - beyond)))) & THREAD_ID_MASK;
    let id_before = (id_after - 1) & THREAD_ID_MASK;
    // Two pieces where the line crosses a narrow footprint, else one; a narrow footprint's
    // piece 0 is on the centre's side. A loop, so only groups of pixels with a crossing
    // take the second pass.
    let pieces = select(1u, 2u, !wide && abs(beyond) < reach_e);
    // The e offset over the footprint is dot(fe, (s, t)); the line is where it is -beyond.
    // Piece 1, the side without the centre, is clipped (none of the square where the line
    // misses it); piece 0 is the rest of the square, whose moments are well conditioned as
    // a difference since it holds at least half of it.
    let side_0 = select(-1.0, 1.0, beyond >= 0.0);
    let far = clipped_square(-side_0 * fe, side_0 * beyond);
    let near = Moments(
        1.0 - far.area,
        -far.first,
        vec3<f32>(1.0 / 12.0, 0.0, 1.0 / 12.0) - far.second,
    );
    var sum = Shaded(vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
    var weight = 0.0;
    for (var i = 0u; i < pieces; i++) {
        var lit = whole;
        var share = 1.0;
        if !wide {
            let past = (i == 0u) == (beyond >= 0.0);
            let side = select(-1.0, 1.0, past);
            var moments = near;
            if i == 1u {
                moments = far;
            }
            let piece = piece_from(moments, fa, fe);
            lit = piece_surface(
                piece,
                side * sign_after,
                select(id_before, id_after, past),
                t,
                c[0].whole,
                geo.metric,
            );
            share = piece.weight;
        }
        // The second piece is the side without the centre: never more than half the pixel
        // (a line that misses the centre of a parallelogram leaves it the smaller part), so
        // 2 x 2 sigma points do for it what 4 x 4 do for the first.
        let per_axis = select(sigma_count(), min(sigma_count(), 2u), i == 1u);
        let s = shade_spread(geo.tbn, lit.gradient, lit.spread, per_axis, lit.material, light);
        sum = Shaded(sum.colour + s.colour * share, sum.n_avg + s.n_avg * share, sum.height + s.height * share);
        weight += share;
    }
    let w = 1.0 / max(weight, 1e-12);
    return Shaded(sum.colour * w, sum.n_avg * w, sum.height * w);
}

// Parallax occlusion mapping: where the view ray through p first meets the height field
// sunk `parallax_depth` below the surface, found in `parallax_steps` layers and refined
// linearly between the last two. A fixed trip count keeps control flow uniform (the screen
// normal needs derivatives later); grazing rays are limited to 4 depths of travel, so the
// shift stays bounded and finite. The ray's run along the surface becomes pattern units
// through the metric.
fn parallax_shift(p: vec2<f32>, g: Geometry, view_dir: vec3<f32>) -> vec2<f32> {
    let tbn = g.tbn;
    let v = vec3<f32>(dot(view_dir, tbn[0]), dot(view_dir, tbn[1]), dot(view_dir, tbn[2]));
    let steps = u32(clamp(round(params.parallax_steps), 1.0, 64.0));
    let layer = 1.0 / f32(steps);
    let delta = -v.xy / g.metric / max(v.z, 0.25) * params.parallax_depth * layer;
    var q = p;
    var gap = 1.0 - weave_height(q);
    var prev_q = p;
    var prev_gap = gap;
    for (var i = 1u; i <= steps; i++) {
        if gap > 0.0 {
            prev_q = q;
            prev_gap = gap;
            q = p + f32(i) * delta;
            gap = (1.0 - weave_height(q)) - f32(i) * layer;
        }
    }
    if gap <= 0.0 && prev_gap > 0.0 {
        return mix(prev_q, q, prev_gap / (prev_gap - gap));
    }
    return q;
}

// Samples per axis of the supersampling option (`ss_grid` indexes 2x2 .. 8x8, 16x16).
fn ss_grid_size() -> u32 {
    return select(min(params.ss_grid, 6u) + 2u, 16u, params.ss_grid >= 7u);
}

const MAGENTA: vec4<f32> = vec4<f32>(1.0, 0.0, 1.0, 1.0);

// The split draw (see `bandlimit_path`): the depth alone first (colour writes off), then
// the stencil marked where the footprint is wide, as `shade_bandlimited` decides.
@fragment
fn fs_depth() -> @location(0) vec4<f32> {
    return vec4<f32>(0.0);
}

@fragment
fn fs_classify(in: VertexOut) -> @location(0) vec4<f32> {
    if !is_wide(reach_in_e(dpdx(in.pattern), dpdy(in.pattern))) {
        discard;
    }
    return vec4<f32>(0.0);
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // The pixel footprint in pattern space and in the world, taken first, in uniform
    // control flow.
    let dx = dpdx(in.pattern);
    let dy = dpdy(in.pattern);
    let sigma_s = dpdx(in.world);
    let sigma_t = dpdy(in.world);
    // Interpolated normals can shrink to zero between opposite vertices; back faces see the
    // flipped normal so the bump still faces the viewer, and the flipped handedness, so that
    // B = N x T w still points along increasing pattern y.
    let view_dir = safe_normalize(frame.eye.xyz - in.world, vec3<f32>(0.0, 0.0, 1.0));
    var n = safe_normalize(in.normal, view_dir);
    var tangent = in.tangent;
    if !front {
        n = -n;
        tangent.w = -tangent.w;
    }
    // Without the tangent frame, tbn * (0, 0, 1) is still the normal.
    var tbn = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), n);
    if with_tangents {
        tbn = tangent_frame(n, tangent);
    }
    // Surface length per pattern unit along T and B. Set to 1 it is the unit-tangent bump,
    // which tests/normal_reference.rs shows failing on the sphere.
    let metric = in.metric;
    let geo = Geometry(tbn, metric, sigma_s, sigma_t);
    var p = in.pattern;
    if parallax {
        p = parallax_shift(p, geo, view_dir);
    }
    let light = pixel_light(n, tbn, view_dir);

    var colour = vec3<f32>(0.0);
    var n_avg = vec3<f32>(0.0);
    var height = 0.0;
    if aa_mode == AA_MODE_SUPERSAMPLE {
        // n x n samples of the pattern on a grid over the footprint, shaded and averaged.
        let g = ss_grid_size();
        let inv = 1.0 / f32(g);
        for (var j = 0u; j < g; j++) {
            for (var i = 0u; i < g; i++) {
                let o = (vec2<f32>(f32(i), f32(j)) + 0.5) * inv - 0.5;
                let q = p + o.x * dx + o.y * dy;
                let s = surface_at(q, dx, dy, geo);
                colour += shade_surface(s, material_at(q, s), light);
                n_avg += tbn * s.n_tangent;
                height += s.height;
            }
        }
        let w = inv * inv;
        colour *= w;
        n_avg *= w;
        height *= w;
    } else if aa_mode == AA_MODE_BANDLIMIT
        && (!bump_mapping || normal_mode == NORMAL_MODE_ANALYTIC
        || normal_mode == NORMAL_MODE_FLAT) {
        let s = shade_bandlimited(p, dx, dy, geo, light);
        colour = s.colour;
        n_avg = s.n_avg;
        height = s.height;
    } else {
        let s = surface_at(p, dx, dy, geo);
        n_avg = tbn * s.n_tangent;
        colour = shade_surface(s, material_at(p, s), light);
        height = s.height;
    }
    return view_colour(colour, n_avg, safe_normalize(n_avg, n), height, tbn, p);
}

// What the `debug_view` effect shows of a shaded pixel: the colour, or one of its inputs.
// `n_avg` is the (mean) bumped normal before normalising, `n_world` after.
fn view_colour(
    colour: vec3<f32>,
    n_avg: vec3<f32>,
    n_world: vec3<f32>,
    height: f32,
    tbn: mat3x3<f32>,
    p: vec2<f32>,
) -> vec4<f32> {
    // An if chain on the override, not a switch: the code-absent builds of `bench effects`
    // drop the branches of an `if` on a constant.
    if debug_view == DEBUG_VIEW_HEIGHT {
        return vec4<f32>(vec3<f32>(height), 1.0);
    }
    if debug_view == DEBUG_VIEW_NORMAL {
        return vec4<f32>(n_world * 0.5 + 0.5, 1.0);
    }
    if debug_view == DEBUG_VIEW_TANGENT {
        // The tangent frame: T in red-green-blue as a direction.
        return vec4<f32>(tbn[0] * 0.5 + 0.5, 1.0);
    }
    if debug_view == DEBUG_VIEW_UV {
        return vec4<f32>(fract(p), 0.0, 1.0);
    }
    if debug_view == DEBUG_VIEW_CHECK {
        // Check: magenta where anything is non-finite or outside its range (height outside
        // [0, 1], a (mean) normal longer than 1, a negative colour); cyan where the colour
        // clips above 1 on an 8-bit display; elsewhere the picture in grey.
        let bad = !finite3(colour) || !finite3(n_avg) || !(abs(height - 0.5) <= 0.5001)
            || !(dot(n_avg, n_avg) <= 1.001) || any(colour < vec3<f32>(0.0));
        if bad {
            return MAGENTA;
        }
        if any(colour > vec3<f32>(1.0)) {
            return vec4<f32>(0.0, 1.0, 1.0, 1.0);
        }
        return vec4<f32>(vec3<f32>(0.8 * dot(colour, vec3<f32>(0.2126, 0.7152, 0.0722))), 1.0);
    }
    if !finite3(colour) {
        // Never put NaN on screen: a non-finite result shows as magenta.
        return MAGENTA;
    }
    return vec4<f32>(colour, 1.0);
}

// ---------------------------------------------------------------------------------------
// Probe: weave_sample at each input point, for tests against the f64 twin; the fourth
// channel is the phase of a in cycles as the shader feeds it to sin (see `pattern_phase`).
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
    probe_values[i] = vec4<f32>(s, pattern_phase(probe_points[i]).x);
}
