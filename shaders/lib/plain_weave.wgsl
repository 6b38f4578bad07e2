// The seed's plain weave's own analytic filter: band-limiting by its harmonics, exact for
// sin(a + pi floor(sin e)) + r |sin e| and for nothing else, and the paper's literal normal
// (eq. 2.7-2.8). The renderer uses either only where the weave file declares
// `analytic=plain_weave` and the GPU check (`check_plain_weave`) finds the loaded pattern equal
// to it; elsewhere it draws with a filter of the loaded pattern and says why.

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
// The square wave's exact harmonics as the user set them (`bl_harmonics`), and the most the
// filter takes (the check compares the filter at its most exact).
fn bandlimit_harmonics() -> u32 {
    return u32(clamp(round(params.bl_harmonics), 0.0, f32(BANDLIMIT_HARMONICS_MAX)));
}
const BANDLIMIT_HARMONICS_MAX: u32 = 32u;

// The footprint's filtered pattern with `count` exact harmonics of the square wave.
fn pattern_filtered(t: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>, count: u32) -> Pattern {
    return weave_filtered(t, dx, dy, count).whole;
}

// The gradient over the two sides of the jump lines a wide footprint holds, sigma =
// sign(sin e) = +1 and -1: where the footprint spans under a cycle or so of a, the warp's
// slope is +cos a on one side and -cos a on the other, two clusters of normals that one
// spread over the whole footprint would fill in between (a highlight between them that
// neither shows). Each side's mean is exact from the filter's own waves (the side's
// indicator is (1 + sigma) / 2, linear in the square wave it already filters); the spread
// within each side is the whole's less the sides' apart, shared by both.
struct JumpSides {
    // The share of the footprint on the side sigma = +1.
    plus: f32,
    // Each side's mean gradient per pattern unit (sigma = +1, -1).
    gradient_plus: vec2<f32>,
    gradient_minus: vec2<f32>,
    // The Cholesky factor of the gradient's covariance within a side.
    within: mat2x2<f32>,
    // How far apart the sides' means lie against the whole spread: the between part's
    // share of the covariance's trace, in [0, 1].
    apart: f32,
}

struct FilteredWeave {
    whole: Pattern,
    sides: JumpSides,
}

fn weave_filtered(t: vec2<f32>, dx: vec2<f32>, dy: vec2<f32>, count: u32) -> FilteredWeave {
    let k = pattern_frequency();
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

    let r = plain_weave_roundness();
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
    let cov = vec3<f32>(exx - gx * gx, exy - gx * gy, eyy - gy * gy);
    let spread = cholesky2(cov.x, cov.y, cov.z);
    // The sides of the jump lines: E[cos a (1 +- sigma) / 2] from E[cos a] and E[sigma cos a]
    // (cos_sq), the same in e with E[sigma cos e] = abs_e.y / tau.
    let plus = clamp(0.5 * (1.0 + square_e), 0.0, 1.0);
    let mean_cos_a = att_a * ea.x;
    let mean_cos_e = wave_attenuation(vec2<f32>(0.0), fe, 1.0, one, one, he_x, he_y) * ee.x;
    let sigma_cos_e = abs_e.y / TAU;
    let half_plus = 0.5 * vec2<f32>(amp_x * (cos_sq + mean_cos_a), amp_y * (sigma_cos_e + mean_cos_e));
    let half_minus = 0.5 * vec2<f32>(amp_x * (cos_sq - mean_cos_a), amp_y * (sigma_cos_e - mean_cos_e));
    let g_plus = half_plus / max(plus, 1e-6);
    let g_minus = half_minus / max(1.0 - plus, 1e-6);
    let d = select(vec2<f32>(0.0), g_plus - g_minus, plus > 1e-6 && plus < 1.0 - 1e-6);
    let between = plus * (1.0 - plus) * vec3<f32>(d.x * d.x, d.x * d.y, d.y * d.y);
    let within = cov - between;
    let apart = clamp((between.x + between.z) / max(cov.x + cov.z, 1e-30), 0.0, 1.0);
    let sides = JumpSides(plus, g_plus, g_minus, cholesky2(within.x, within.y, within.z), apart);
    // The warp shows where sign(sin a) sign(sin e) > 0 (the weave file's warp): the first
    // harmonic of its softened square wave in a, (4/pi) sinc(WARP_EDGE) sin a, times the one in
    // e is sin_sq, exact over the footprint; the rest of the wave in a is taken separably.
    let first_a = 4.0 / PI * sinc(WARP_EDGE);
    let rest_a = square_filtered(t.x, sqrt(dot(fa, fa) + WARP_EDGE * WARP_EDGE)) - first_a * att_a * ea.y;
    let warp = clamp(0.5 + 0.5 * (first_a * sin_sq + rest_a * square_e), 0.0, 1.0);
    return FilteredWeave(Pattern(height, vec2<f32>(gx, gy), spread, warp), sides);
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

// The integral from 0 to u of the warp's softened edge clamp(2 v / WARP_EDGE, -1, 1) (the
// box-filtered square wave next to its edge): even in u.
fn edge_integral(u: f32) -> f32 {
    let d = abs(u);
    return select(d - 0.25 * WARP_EDGE, d * d / WARP_EDGE, d <= 0.5 * WARP_EDGE);
}

// The warp over a piece that spans a box `width` cycles wide in a around phase ta, on the
// side `sigma` of the jump: its share of the piece (x) and that share weighted by the warp
// threads' tints (y). Near an edge of a (every half cycle: where the warp thread changes and
// the softened edge of the warp is centred) each side of it is integrated on its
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
    let wide = vec2<f32>(share, share * tint_filtered(ta, whole_a, width, 2.0, WARP_SEED, v));
    return select(select(near, point, width < 1e-6), wide, width > 0.4);
}

// What the shading needs of a footprint or of one piece of it: the mean gradient and its
// spread (per unit of surface length), the material.
struct Lit {
    gradient: vec2<f32>,
    spread: mat2x2<f32>,
    material: Material,
    // The warp's share of the footprint or piece (what the check compares).
    warp: f32,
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
    let r = plain_weave_roundness();
    let norm = 1.0 / (2.0 + r);
    let height = clamp((sigma * (att_a * ca.y + r * att_e * ce.y) + 1.0) * norm, 0.0, 1.0);
    // f_w = sigma (sin a + r sin e): its slope per unit of surface length, cos a and cos e
    // scaled, and their covariance across the piece from the waves 2a, 2e, a -+ e.
    let amp = sigma * norm * TAU * pattern_frequency() * vec2<f32>(1.0, r) / metric;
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
    var m = Material(yarn_colour(true), vec3<f32>(0.0), height);
    if thread_colors {
        let weft_c = yarn_colour(false) * thread_tint(weft_id, WEFT_SEED, params.thread_variation);
        m.albedo = weft_c * (1.0 - warp.x) + yarn_colour(true) * warp.y;
    }
    if yarn_sheen {
        m.yarn = yarn_direction(warp.x);
    }
    return Lit(gradient, spread, m, warp.x);
}

// How far the footprint p + s dx + t dy (s, t in [-1/2, 1/2]) reaches from its centre in
// cycles of e.
fn reach_in_e(dx: vec2<f32>, dy: vec2<f32>) -> f32 {
    let fe = pattern_frequency().y * vec2<f32>(dx.y, dy.y);
    return 0.5 * (abs(fe.x) + abs(fe.y));
}

// Whether a footprint reaching `reach` cycles of e is filtered whole: under a quarter cycle
// it holds at most one jump line and is cut there instead (a non-finite reach is cut).
fn is_wide(reach: f32) -> bool {
    return reach >= 0.25;
}

// A band-limited footprint: filtered whole, or cut along the jump into its pieces. A
// footprint narrow in e (less than half a cycle: at most one jump line) is cut along the
// jump; a wider one, where many threads meet in a pixel, is filtered whole by
// `pattern_filtered` (with `harmonics` exact terms). `footprint_piece` gives each piece; the shading and the check read
// the same pieces.
struct Footprint {
    wide: bool,
    pieces: u32,
    // The whole footprint's surface where it is wide.
    whole: Lit,
    fa: vec2<f32>,
    fe: vec2<f32>,
    t: vec2<f32>,
    whole_a: i32,
    // The nearest jump line, `beyond` cycles of e below the centre; sign(sin e) just past it,
    // and the weft threads either side of it.
    beyond: f32,
    sign_after: f32,
    id_after: i32,
    id_before: i32,
    near: Moments,
    far: Moments,
    metric: vec2<f32>,
    // A wide footprint's two sides of the jump lines, shaded apart where their normals
    // cluster apart (`JUMP_SIDES_APART_FROM`).
    sides: JumpSides,
}

// The share of a wide footprint's gradient covariance that its sides' means apart must
// make up for the sides to be shaded apart; below it one spread shades them as well.
const JUMP_SIDES_APART_FROM: f32 = 0.4;

// The footprint p + s dx + t dy (s, t in [-1/2, 1/2]) at phases c, on a surface of the
// given metric.
fn bandlimited_footprint(
    c: array<Cycles, 2>,
    dx: vec2<f32>,
    dy: vec2<f32>,
    metric: vec2<f32>,
    harmonics: u32,
) -> Footprint {
    let k = pattern_frequency();
    let fa = k.x * vec2<f32>(dx.x, dy.x);
    let fe = k.y * vec2<f32>(dx.y, dy.y);
    let reach_e = reach_in_e(dx, dy);
    var wide = is_wide(reach_e);
    if filter_path != 0u {
        wide = filter_path == FILTER_PATH_LONG;
    }
    let t = vec2<f32>(c[0].part, c[1].part);
    var whole = Lit(vec2<f32>(0.0), NO_SPREAD, Material(vec3<f32>(0.0), vec3<f32>(0.0), 0.0), 0.0);
    var sides = JumpSides(0.5, vec2<f32>(0.0), vec2<f32>(0.0), NO_SPREAD, 0.0);
    if wide {
        let filtered = weave_filtered(t, dx, dy, harmonics);
        sides = filtered.sides;
        let pat = filtered.whole;
        let spread = mat2x2<f32>(pat.spread[0] / metric, pat.spread[1] / metric);
        // The tints over boxes of the footprint's spread in a and in e.
        let widths = vec2<f32>(length(fa), length(fe));
        var m = Material(albedo_of(c, pat.warp, widths), vec3<f32>(0.0), pat.height);
        if yarn_sheen {
            m.yarn = yarn_direction(pat.warp);
        }
        whole = Lit(pat.gradient / metric, spread, m, pat.warp);
    }
    let edge = nearest_edge(t.y);
    let beyond = edge.x;
    let id_after = (2 * c[1].whole + i32(round(2.0 * (t.y - beyond)))) & THREAD_ID_MASK;
    // Two pieces where the line crosses a narrow footprint, else one; a narrow footprint's
    // piece 0 is on the centre's side. A loop over them, so only groups of pixels with a
    // crossing take the second pass.
    let pieces = select(
        select(1u, 2u, abs(beyond) < reach_e),
        select(1u, 2u, sides.apart > JUMP_SIDES_APART_FROM),
        wide,
    );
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
    return Footprint(
        wide, pieces, whole, fa, fe, t, c[0].whole,
        beyond, edge.y, id_after, (id_after - 1) & THREAD_ID_MASK, near, far, metric, sides,
    );
}

// Piece i of a footprint and its share of the pixel.
struct FootprintPiece {
    lit: Lit,
    share: f32,
}

fn footprint_piece(f: Footprint, i: u32) -> FootprintPiece {
    if f.wide && f.pieces == 1u {
        return FootprintPiece(f.whole, 1.0);
    }
    if f.wide {
        // Piece 0 is the larger side, piece 1 the other: never more than half the pixel.
        let plus = (i == 0u) == (f.sides.plus >= 0.5);
        let g = select(f.sides.gradient_minus, f.sides.gradient_plus, plus);
        let within = mat2x2<f32>(f.sides.within[0] / f.metric, f.sides.within[1] / f.metric);
        let lit = Lit(g / f.metric, within, f.whole.material, f.whole.warp);
        return FootprintPiece(lit, select(1.0 - f.sides.plus, f.sides.plus, plus));
    }
    let past = (i == 0u) == (f.beyond >= 0.0);
    let side = select(-1.0, 1.0, past);
    var moments = f.near;
    if i == 1u {
        moments = f.far;
    }
    let piece = piece_from(moments, f.fa, f.fe);
    let lit = piece_surface(
        piece,
        side * f.sign_after,
        select(f.id_before, f.id_after, past),
        f.t,
        f.whole_a,
        f.metric,
    );
    return FootprintPiece(lit, piece.weight);
}

// The band-limited pixel (analytic or flat normals): each piece of the footprint shaded at
// its sigma points by the same loop, so a SIMD rasteriser that runs both sides of a branch
// (llvmpipe) shades a pixel's normals once, not once per path.
fn shade_bandlimited(
    p: vec2<f32>,
    dx: vec2<f32>,
    dy: vec2<f32>,
    geo: Geometry,
    light: Light,
) -> Shaded {
    let f = bandlimited_footprint(pattern_cycles(p), dx, dy, geo.metric, bandlimit_harmonics());
    var sum = Shaded(vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
    var weight = 0.0;
    for (var i = 0u; i < f.pieces; i++) {
        let piece = footprint_piece(f, i);
        let lit = piece.lit;
        // The second piece is the side without the centre (or a wide footprint's smaller
        // side): never more than half the pixel (a line that misses the centre of a
        // parallelogram leaves it the smaller part), so 2 x 2 sigma points do for it what
        // 4 x 4 do for the first.
        let per_axis = select(sigma_count(), min(sigma_count(), 2u), i == 1u);
        let s = shade_spread(geo.tbn, lit.gradient, lit.spread, per_axis, lit.material, light);
        sum = Shaded(sum.colour + s.colour * piece.share, sum.n_avg + s.n_avg * piece.share, sum.height + s.height * piece.share);
        weight += piece.share;
    }
    let w = 1.0 / max(weight, 1e-12);
    return Shaded(sum.colour * w, sum.n_avg * w, sum.height * w);
}

// The plain weave's roundness r, from the weave file's `@pattern roundness=`.
fn plain_weave_roundness() -> f32 {
    return frame.pattern.z;
}

// The paper's eq. 2.7-2.8 "normal" (d f_w/da, d f_w/de, height), literally, in tangent space,
// with the height min-max normalised as eq. 2.6 intends ("so that it does not go negative").
// It is zero at sin e = 0, sin a = -1: the fallback keeps that pixel defined. floor(sin e) is
// taken as -1 below zero and 0 elsewhere, as in the weave file.
fn paper_normal(p: vec2<f32>) -> vec3<f32> {
    let t = pattern_phase(p);
    let e = sincos_cycles(t.y);
    let a = sincos_cycles(t.x + select(0.0, -0.5, e.x < 0.0));
    let r = plain_weave_roundness();
    let f_wn = (a.x + r * abs(e.x) + 1.0) / (2.0 + r);
    let v = vec3<f32>(a.y, r * sign0(e.x) * e.y, f_wn);
    return safe_normalize(v, vec3<f32>(0.0, 0.0, 1.0));
}

// The paper's vector from a filtered pattern (height and gradient per pattern unit).
fn paper_normal_filtered(pat: Pattern) -> vec3<f32> {
    let norm = 1.0 / (2.0 + plain_weave_roundness());
    let d = pat.gradient / (TAU * pattern_frequency() * norm);
    return safe_normalize(vec3<f32>(d, pat.height), vec3<f32>(0.0, 0.0, 1.0));
}

// ---------------------------------------------------------------------------------------
// The check that the loaded pattern is this weave: drawn as bands of texels, one band per
// footprint the renderer gives (an instance each: its edges in repeats, its rows). Each
// texel is a phase t within one repeat; it holds the filter's (height, slope per repeat
// along x and y, warp) over the footprint at t, less the same of the weave file's own
// pattern averaged over that footprint by a samples x samples midpoint rule (one sample at
// zero width). A fragment pass, so it runs where compute shaders do not (WebGL2); the
// renderer reduces the texels on the CPU.
// ---------------------------------------------------------------------------------------

struct CheckBand {
    @builtin(position) position: vec4<f32>,
    // The footprint's edges dx (xy) and dy (zw) in repeats.
    @location(0) @interpolate(flat) footprint: vec4<f32>,
    // The band's first row and rows, the target's columns and rows.
    @location(1) @interpolate(flat) rows: vec4<f32>,
    // The quadrature's points and the lattice's step, and the shear of the phase in y per
    // column.
    @location(2) @interpolate(flat) lattice: vec4<f32>,
}

@vertex
fn check_vertex(
    @builtin(vertex_index) corner: u32,
    @location(0) footprint: vec4<f32>,
    @location(1) rows: vec4<f32>,
    @location(2) lattice: vec4<f32>,
) -> CheckBand {
    // Two triangles over the band's rows, the full width of the target.
    let quad = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(0.0, 1.0),
        vec2<f32>(0.0, 1.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
    );
    let q = quad[corner];
    let y = (rows.x + q.y * rows.y) / rows.w;
    return CheckBand(vec4<f32>(2.0 * q.x - 1.0, 1.0 - 2.0 * y, 0.0, 1.0), footprint, rows, lattice);
}

@fragment
fn check_plain_weave(band: CheckBand) -> @location(0) vec4<u32> {
    let col = floor(band.position.x);
    let row = floor(band.position.y) - band.rows.x;
    let t = vec2<f32>(
        (col + 0.37) / band.rows.z,
        fract((row + 0.61) / band.rows.y + col * band.lattice.z),
    );
    let dx = band.footprint.xy;
    let dy = band.footprint.zw;
    // A Fibonacci lattice of n = F_k points with step F_(k-1) over the footprint (n = 1: its
    // centre): a jump line at any angle is missed by O(log n / n) of its length, where a
    // square grid aligned with it misses by up to half a strip.
    let n = max(u32(band.lattice.x), 1u);
    let step = u32(band.lattice.y);
    var height = 0.0;
    var slope = vec2<f32>(0.0);
    var warp = 0.0;
    for (var i = 0u; i < n; i++) {
        let s = vec2<f32>(f32(i) + 0.5, f32((i * step) % n) + 0.5) / f32(n) - 0.5;
        let y = weave_pattern(fract(t + s.x * dx + s.y * dy));
        height += y.height;
        slope += y.slope;
        warp += y.warp;
    }
    let w = 1.0 / f32(n);
    // The filter over the same footprint, in pattern units, at the phase t.
    let k = pattern_frequency();
    let f = bandlimited_footprint(
        array<Cycles, 2>(Cycles(0, t.x), Cycles(0, t.y)),
        dx / k,
        dy / k,
        vec2<f32>(1.0),
        BANDLIMIT_HARMONICS_MAX,
    );
    var f_height = 0.0;
    var f_gradient = vec2<f32>(0.0);
    var f_warp = 0.0;
    var share = 0.0;
    for (var i = 0u; i < f.pieces; i++) {
        let piece = footprint_piece(f, i);
        f_height += piece.share * piece.lit.material.height;
        f_gradient += piece.share * piece.lit.gradient;
        f_warp += piece.share * piece.lit.warp;
        share += piece.share;
    }
    let fw = 1.0 / max(share, 1e-12);
    return float_bits(vec4<f32>(
        height * w - f_height * fw,
        slope * w - f_gradient * fw / k,
        warp * w - f_warp * fw,
    ));
}
