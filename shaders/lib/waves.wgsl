// Phases and waves: the reduction that keeps a pattern exact at any distance from the origin,
// and the periodic helpers a weave file may call (all in cycles: 1 = one period).

// ---------------------------------------------------------------------------------------
// Phase: the weave is periodic, so only the phase modulo one cycle matters. Naive f32
// `sin(x * s_o / s_a)` loses it from about 1e4 rad (rounding of the product alone), and WGSL
// bounds sin's error only on [-pi, pi]. Here x is split into two 12-bit halves with bit
// masks (exact, immune to compiler reassociation) and the frequency into four 12-bit pieces
// on the CPU, so every partial product is exact, and so is its fract() but for a product in
// (-1/2, 0), where v + 1 rounds by up to 2^-25; the sum of the fracts carries only a few ulps
// of one cycle whatever |x| is (`phase::phase_bound`, docs/NUMERICS.md).
// ---------------------------------------------------------------------------------------

// A phase in cycles: whole cycles modulo 2^24 (exact) and the part in [0, 1).
struct Cycles {
    whole: i32,
    part: f32,
}

// 2^24: f32 integers are exact below it, so whole cycles are kept modulo it.
const WHOLE_CYCLES: f32 = 16777216.0;

// c plus v cycles, v an exact f32 product. floor and the carry are exact, and so is the whole
// part modulo 2^24 (a power-of-two scaling and an exact subtraction); v - floor(v) is exact but
// for v in (-1/2, 0), where it is v + 1 rounded (by up to 2^-25 cycles).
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
    // so every addition rounds by at most 2^-24 cycles (and the fract of a product in
    // (-1/2, 0) by up to 2^-25 more).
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

// sin and cos of 2 pi t for t in cycles, with the argument kept in [-pi, pi].
fn sincos_cycles(t: f32) -> vec2<f32> {
    let centred = (t - round(t)) * TAU;
    return vec2<f32>(sin(centred), cos(centred));
}

// sign(s) with sign(0) = 0, as d|s|/ds is taken in eq. 2.8.
fn sign0(s: f32) -> f32 {
    return select(select(0.0, -1.0, s < 0.0), 1.0, s > 0.0);
}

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

// Width in cycles of the soft edge between warp and weft in the colour.
const WARP_EDGE: f32 = 0.1;
