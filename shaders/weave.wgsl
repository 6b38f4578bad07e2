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
// when no effect needs the frame), `fs_main` (shades), `probe` (compute:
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
    // @ui label="Normal method" options=analytic|paper|central|screen|flat default=analytic effect=bump_mapping
    normal_mode: u32,
    // @ui label="Weft colour" color default=0.62,0.52,0.26 effect=thread_colors
    weft_color: vec3<f32>,
    // @ui label="Central-difference step (pattern units)" range=0.000001..1 default=0.001 log effect=bump_mapping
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
// mean + L (z_i, z_j), z the K-point Gauss-Chebyshev nodes (see `sigma_normal`).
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

fn has_spread(s: mat2x2<f32>) -> bool {
    return any(s[0] != vec2<f32>(0.0)) || any(s[1] != vec2<f32>(0.0));
}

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

// Mean of exp(i 2 pi (i u + j v)) over the footprint (edges fa in cycles of a, fe of e),
// relative to its value at the centre.
fn wave_attenuation(fa: vec2<f32>, fe: vec2<f32>, i: f32, j: f32) -> f32 {
    return sinc(i * fa.x + j * fe.x) * sinc(i * fa.y + j * fe.y);
}

// The weave at p averaged over the footprint spanned by dx = dpdx(p) and dy = dpdy(p).
fn pattern_filtered(p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>) -> Pattern {
    let k = pattern_frequency() / TAU;
    // The footprint's edges in cycles of a and of e: what one pixel step moves each phase by.
    let fa = k.x * vec2<f32>(dx.x, dy.x);
    let fe = k.y * vec2<f32>(dx.y, dy.y);
    let widths_e = abs(fe);
    let t = pattern_phase(p);
    let sc_a = sincos_cycles(t.x);
    let att_a = wave_attenuation(fa, fe, 1.0, 0.0);
    // The square wave's harmonics: exact over the parallelogram for sin a and cos a times
    // them, and alone (what the separable rest leaves out).
    var sin_sq = 0.0;
    var cos_sq = 0.0;
    var sq_harmonics = 0.0;
    let count = u32(clamp(round(params.bl_harmonics), 0.0, 32.0));
    for (var i = 0u; i < count; i++) {
        let n = f32(2u * i + 1u);
        let c = 2.0 / (PI * n);
        let minus = sincos_cycles(t.x - n * t.y);
        let plus = sincos_cycles(t.x + n * t.y);
        let att_minus = wave_attenuation(fa, fe, 1.0, -n);
        let att_plus = wave_attenuation(fa, fe, 1.0, n);
        sin_sq += c * (att_minus * minus.y - att_plus * plus.y);
        cos_sq += c * (att_plus * plus.x - att_minus * minus.x);
        sq_harmonics += 2.0 * c * wave_attenuation(fa, fe, 0.0, n) * sincos_cycles(n * t.y).x;
    }
    let square_e = square_trapezoid(t.y, widths_e);
    let rest = square_e - sq_harmonics;
    sin_sq = clamp(sin_sq + att_a * sc_a.x * rest, -1.0, 1.0);
    cos_sq = clamp(cos_sq + att_a * sc_a.y * rest, -1.0, 1.0);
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
        * (1.0 + wave_attenuation(fa, fe, 2.0, 0.0) * sincos_cycles(2.0 * t.x).y);
    let eyy = amp_y * amp_y * 0.5
        * (1.0 + wave_attenuation(fa, fe, 0.0, 2.0) * sincos_cycles(2.0 * t.y).y);
    let exy = amp_x * amp_y * 0.5
        * (wave_attenuation(fa, fe, 1.0, -1.0) * sincos_cycles(t.x - t.y).y
        + wave_attenuation(fa, fe, 1.0, 1.0) * sincos_cycles(t.x + t.y).y);
    let spread = cholesky2(exx - gx * gx, exy - gx * gy, eyy - gy * gy);
    let warp = 0.5 + 0.5 * square_filtered(t.x, sqrt(dot(fa, fa) + WARP_EDGE * WARP_EDGE))
        * square_e;
    return Pattern(height, vec2<f32>(gx, gy), spread, warp);
}

// The pattern at p: point-sampled, or band-limited over the footprint (dx, dy).
fn pattern_at(p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>) -> Pattern {
    if aa_mode == AA_MODE_BANDLIMIT {
        return pattern_filtered(p, dx, dy);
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
    @builtin(position) clip: vec4<f32>,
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

// The surface at one pattern sample: tangent-space normal, height and warp indicator; for
// the band-limited analytic gradient also its mean and spread (normals to average), both per
// unit of surface length. The screen method's derivatives need uniform control flow: every
// caller is reached through branches on uniforms and constants only.
struct Surface {
    n_tangent: vec3<f32>,
    height: f32,
    warp: f32,
    gradient: vec2<f32>,
    spread: mat2x2<f32>,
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
fn sigma_normal(g: vec2<f32>, s: mat2x2<f32>, i: u32) -> vec3<f32> {
    let k = sigma_count();
    let j = vec2<f32>(f32(i % k), f32(i / k));
    let z = sqrt(2.0) * cos((2.0 * j + 1.0) * (PI / (2.0 * f32(k))));
    return bump_normal(g + s * z, params.bump);
}

fn surface_at(p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>, g: Geometry) -> Surface {
    let pat = pattern_at(p, dx, dy);
    // The slopes per unit of surface length: pattern units are surface length only where
    // the metric is 1. The one place the analytic, band-limited and supersampled paths
    // meet it.
    let gradient = pat.gradient / g.metric;
    var n_t = vec3<f32>(0.0, 0.0, 1.0);
    var spread = NO_SPREAD;
    if !bump_mapping {
        return Surface(n_t, pat.height, pat.warp, gradient, spread);
    }
    switch params.normal_mode {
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
            // The spread's factor in surface units too: each gradient component (a row of
            // the factor) per unit of surface length.
            spread = mat2x2<f32>(pat.spread[0] / g.metric, pat.spread[1] / g.metric);
            if has_spread(spread) {
                n_t = vec3<f32>(0.0);
                let count = sigma_count() * sigma_count();
                for (var i = 0u; i < count; i++) {
                    n_t += sigma_normal(gradient, spread, i) / f32(count);
                }
            } else {
                n_t = bump_normal(gradient, params.bump);
            }
        }
    }
    return Surface(n_t, pat.height, pat.warp, gradient, spread);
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

// A factor in [1 - v, 1 + v] per thread id.
fn thread_tint(id: i32, seed: u32, v: f32) -> f32 {
    let h = f32(hash_u32(bitcast<u32>(id) ^ seed) >> 8u) / 16777216.0;
    return 1.0 + v * (2.0 * h - 1.0);
}

// The yarn colour at p. Each warp thread fills half a cycle of a and each weft thread half a
// cycle of e, so a thread's id is 2 x (whole cycles) + (which half): exact at any distance
// from the origin, as the phase is.
fn albedo_at(p: vec2<f32>, warp: f32) -> vec3<f32> {
    if !thread_colors {
        return params.warp_color;
    }
    let c = pattern_cycles(p);
    let warp_id = 2 * c[0].whole + select(0, 1, c[0].part >= 0.5);
    let weft_id = 2 * c[1].whole + select(0, 1, c[1].part >= 0.5);
    let v = params.thread_variation;
    let warp_c = params.warp_color * thread_tint(warp_id, 0x9e3779b9u, v);
    let weft_c = params.weft_color * thread_tint(weft_id, 0x85ebca6bu, v);
    return mix(weft_c, warp_c, warp);
}

// What the light sees at a sample: the yarn colour, the direction the yarn runs (warp along
// the frame's B, weft along T) and the height (for the grooves' occlusion).
struct Material {
    albedo: vec3<f32>,
    yarn: vec3<f32>,
    height: f32,
}

// n: geometric normal; n_bump: the bumped one (unit).
fn shade(n: vec3<f32>, n_bump: vec3<f32>, m: Material, view_dir: vec3<f32>) -> vec3<f32> {
    let l = frame.light.xyz;
    var light_in = params.ambient;
    if diffuse {
        light_in += frame.light.w * max(dot(n_bump, l), 0.0);
    }
    if groove_occlusion {
        // The grooves (height 0) see less of the sky and of the light than the crowns.
        light_in *= mix(1.0 - params.occlusion_strength, 1.0, m.height);
    }
    var colour = m.albedo * light_in;
    // Highlights only where the light reaches the geometric surface, so bumps do not glint
    // from behind.
    let lit = select(0.0, frame.light.w, dot(n, l) > 0.0);
    let half_vec = safe_normalize(l + view_dir, n_bump);
    if blinn_phong {
        colour += vec3<f32>(params.specular * pow(max(dot(n_bump, half_vec), 0.0), params.shininess) * lit);
    }
    if yarn_sheen {
        // Kajiya-Kay: a fibre reflects in a cone around its direction, so the highlight runs
        // across the yarn. The direction is kept tangent to the bumped surface.
        let t = safe_normalize(m.yarn - n_bump * dot(n_bump, m.yarn), vec3<f32>(0.0));
        let t_h = dot(t, half_vec);
        let sin_th = sqrt(max(1.0 - t_h * t_h, 0.0));
        let facing = clamp(4.0 * dot(n_bump, l), 0.0, 1.0);
        colour += m.albedo * (params.aniso_strength * pow(sin_th, params.aniso_shininess) * lit * facing);
    }
    return colour;
}

// The colour of a surface sample; a spread gradient is shaded at its sigma points.
fn shade_surface(
    n: vec3<f32>,
    tbn: mat3x3<f32>,
    s: Surface,
    m: Material,
    view_dir: vec3<f32>,
) -> vec3<f32> {
    if has_spread(s.spread) {
        var c = vec3<f32>(0.0);
        let count = sigma_count() * sigma_count();
        for (var i = 0u; i < count; i++) {
            let nb = safe_normalize(tbn * sigma_normal(s.gradient, s.spread, i), n);
            c += shade(n, nb, m, view_dir) / f32(count);
        }
        return c;
    }
    return shade(n, safe_normalize(tbn * s.n_tangent, n), m, view_dir);
}

fn material_at(p: vec2<f32>, s: Surface, tbn: mat3x3<f32>) -> Material {
    var m = Material(vec3<f32>(0.0), vec3<f32>(0.0), s.height);
    m.albedo = albedo_at(p, s.warp);
    if yarn_sheen {
        m.yarn = safe_normalize(mix(tbn[0], tbn[1], s.warp), tbn[0]);
    }
    return m;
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
                colour += shade_surface(n, tbn, s, material_at(q, s, tbn), view_dir);
                n_avg += tbn * s.n_tangent;
                height += s.height;
            }
        }
        let w = inv * inv;
        colour *= w;
        n_avg *= w;
        height *= w;
    } else {
        let s = surface_at(p, dx, dy, geo);
        n_avg = tbn * s.n_tangent;
        colour = shade_surface(n, tbn, s, material_at(p, s, tbn), view_dir);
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
