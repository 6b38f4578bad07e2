// The pattern interface: the weave file's `weave_pattern`, evaluated on the phase reduced here,
// turned into what every path of the renderer reads (height, gradient per pattern unit, the
// warp's share), and the threads' colours. Nothing below names a particular weave.

// Repeats of the pattern per pattern unit along x and y, as the phase uses them: the
// frequency the weave file declares (snapped to whole repeats around a closed mesh), as the
// renderer passes it. Every chain-rule factor comes from here, so the slope is that of the
// height drawn.
fn pattern_frequency() -> vec2<f32> {
    return vec2<f32>(dot(frame.cycles_x, vec4<f32>(1.0)), dot(frame.cycles_y, vec4<f32>(1.0)));
}

// The phases along x and y at p, in repeats. The pattern offset comes reduced from the CPU
// (`Frame.offset_cycles`) and is added in repeats, so a far-away tile (a 1000 m floor drawn
// near the origin) keeps the full precision of its small local coordinates. Error bound in
// repeats: (9 + 2^-10) 2^-24 + (1 + 2^-9) 2^-48 |x k|, with 7.5 + 2^-10 for 9 + 2^-10 from
// |x k| = 2^24 on (`phase::phase_bound`, docs/NUMERICS.md). `phase_mode = naive` multiplies in
// f32 instead, to show what that costs.
fn pattern_cycles(p: vec2<f32>) -> array<Cycles, 2> {
    if params.phase_mode == PHASE_MODE_NAIVE {
        let t = (p + vec2<f32>(params.offset_x, params.offset_y)) * pattern_frequency();
        return array<Cycles, 2>(add_cycles(Cycles(0, 0.0), t.x), add_cycles(Cycles(0, 0.0), t.y));
    }
    let o = frame.offset_cycles;
    let cx = cycles_sum(cycles_split(p.x, frame.cycles_x), Cycles(i32(o.x), o.y));
    let cy = cycles_sum(cycles_split(p.y, frame.cycles_y), Cycles(i32(o.z), o.w));
    return array<Cycles, 2>(cx, cy);
}

// The phases at p + d, given those at p (c): d (pattern units) added in repeats to c, so the
// point keeps c's precision where p + d would round to the f32 spacing of p, in one addition
// a phase where reducing p + d again takes seven.
fn cycles_moved(c: array<Cycles, 2>, d: vec2<f32>) -> array<Cycles, 2> {
    let t = d * pattern_frequency();
    return array<Cycles, 2>(add_cycles(c[0], t.x), add_cycles(c[1], t.y));
}

// The phases at the point o (each coordinate in [-1/2, 1/2]) of the footprint spanned by dx,
// dy around the point whose phases are c.
fn footprint_point_cycles(
    c: array<Cycles, 2>,
    o: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
) -> array<Cycles, 2> {
    return cycles_moved(c, o.x * dx + o.y * dy);
}

// The phases at p within one repeat, in [0, 1).
fn pattern_phase(p: vec2<f32>) -> vec2<f32> {
    let c = pattern_cycles(p);
    return vec2<f32>(c[0].part, c[1].part);
}

// The weave file's pattern at p, its slope per repeat.
fn yarn_at(p: vec2<f32>) -> Yarn {
    return weave_pattern(pattern_phase(p));
}

// The weave at p: x = the height in [0, 1], yz = its gradient per pattern unit (the slope per
// repeat times repeats per unit: the chain rule, in one place).
fn weave_sample(p: vec2<f32>) -> vec3<f32> {
    let y = yarn_at(p);
    return vec3<f32>(y.height, y.slope * pattern_frequency());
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

// The pattern at p: point-sampled, or filtered over the footprint (dx, dy).
fn pattern_at(p: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>) -> Pattern {
    if aa_mode == AA_MODE_BANDLIMIT {
        return pattern_filtered(pattern_phase(p), dx, dy, bandlimit_harmonics());
    }
    if aa_mode == AA_MODE_PREFILTER {
        return pattern_prefiltered(pattern_cycles(p), dx, dy);
    }
    let y = yarn_at(p);
    return Pattern(y.height, y.slope * pattern_frequency(), NO_SPREAD, y.warp);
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

// Threads per repeat along x (warp) and y (weft), as the weave file declares them: each
// thread fills 1 / n of a repeat, so a thread's id is n x (whole repeats) + (which one): exact
// at any distance from the origin, as the phase is. Ids live in [0, 2^25).
fn threads_per_repeat() -> vec2<f32> {
    return frame.pattern.xy;
}

const THREAD_ID_MASK: i32 = 0x1ffffff;

// The id of thread `local` (0..n-1, or one past either end) of repeat `whole`.
fn thread_id(whole: i32, local: f32, n: f32) -> i32 {
    return (i32(n) * whole + i32(local)) & THREAD_ID_MASK;
}

// The tint of the threads across a box `width` repeats wide centred on phase t (repeats past
// whole repeat `whole`), n threads per repeat, each thread weighted by its share of the box;
// a point for width 0. Threads wholly inside a box that holds three or more are taken at
// their mean tint, 1: what that leaves out is their own sampling noise, v / sqrt(3 m) for m
// of them.
fn tint_filtered(t: f32, whole: i32, width: f32, n: f32, seed: u32, v: f32) -> f32 {
    let lo = t - 0.5 * width;
    let hi = t + 0.5 * width;
    let first = floor(n * lo);
    let last = floor(n * hi);
    let tint_first = thread_tint(thread_id(whole, first, n), seed, v);
    let tint_last = thread_tint(thread_id(whole, last, n), seed, v);
    let head = (first + 1.0) / n - lo;
    let tail = hi - last / n;
    let inside = max(last - first - 1.0, 0.0) / n;
    let mean = (tint_first * head + tint_last * tail + inside) / max(head + tail + inside, 1e-30);
    return select(mean, tint_first, last == first);
}

// The yarn colour at phases c where the warp shows by `warp`, the tints averaged over boxes
// of `widths` repeats along x and y (0: at the point).
fn albedo_of(c: array<Cycles, 2>, warp: f32, widths: vec2<f32>) -> vec3<f32> {
    if !thread_colors {
        return yarn_colour(true);
    }
    let v = params.thread_variation;
    let n = threads_per_repeat();
    let warp_c = yarn_colour(true) * tint_filtered(c[0].part, c[0].whole, widths.x, n.x, WARP_SEED, v);
    let weft_c = yarn_colour(false) * tint_filtered(c[1].part, c[1].whole, widths.y, n.y, WEFT_SEED, v);
    return mix(weft_c, warp_c, warp);
}
