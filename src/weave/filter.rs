//! The plain weave's analytic filter (`shaders/lib/plain_weave.wgsl`) in f64: the box and
//! trapezoid filters of the square wave and of |sin|, the weave averaged over a footprint
//! whole, and a footprint cut into pieces along the weave's jump line.

use super::{
    cycles_per_unit, fract, nearest_edge, pattern_phase, sign0, sinc, square_filtered, WeaveParams,
    WARP_EDGE,
};
use std::f64::consts::{PI, TAU};

/// Antiderivative of |sin 2 pi t|.
pub fn abs_sin_integral(t: f64) -> f64 {
    let halves = (2.0 * t).floor();
    let rest = t - 0.5 * halves;
    (2.0 * halves + 1.0 - (TAU * rest).cos()) / TAU
}

/// |sin 2 pi t| averaged over a box of width w cycles, and the mean's derivative by t. Up to
/// half a cycle the box holds at most one crease: without one |sin| is a sinusoid there
/// (attenuated by sinc w), with one each side is a 1 - cos = 2 sin^2 integral; neither
/// cancels.
pub fn abs_sin_filtered(t: f64, w: f64) -> (f64, f64) {
    if w > 0.5 {
        let mean = (abs_sin_integral(t + 0.5 * w) - abs_sin_integral(t - 0.5 * w)) / w;
        let slope = ((TAU * (t + 0.5 * w)).sin().abs() - (TAU * (t - 0.5 * w)).sin().abs()) / w;
        return (mean.clamp(0.0, 1.0), slope);
    }
    let (d, _) = nearest_edge(t);
    let (sin_d, cos_d) = (TAU * d).sin_cos();
    if d.abs() >= 0.5 * w {
        return (sin_d.abs() * sinc(w), sign0(d) * TAU * cos_d * sinc(w));
    }
    let (lo, hi) = (d - 0.5 * w, d + 0.5 * w);
    let mean = ((PI * lo).sin().powi(2) + (PI * hi).sin().powi(2)) / (PI * w);
    (mean, 2.0 * sin_d * (PI * w).cos() / w)
}

/// Below this product of its two widths (cycles^2) a trapezoid filter is taken as a box: the
/// antiderivative form would lose f32 precision to cancellation.
pub const TRAPEZOID_MIN_AREA: f64 = 1e-4;

/// Second antiderivatives (zero-mean parts) of the square wave and of |sin 2 pi t| - 2/pi,
/// and their first antiderivatives: the pieces of the exact trapezoid filters.
fn square_integral2(t: f64) -> (f64, f64) {
    let r = fract(t);
    if r < 0.5 {
        (r * r / 2.0 - r / 4.0, r - 0.25)
    } else {
        (0.75 * r - r * r / 2.0 - 0.25, 0.75 - r)
    }
}

fn abs_sin_integral2(t: f64) -> (f64, f64) {
    let rho = t - 0.5 * (2.0 * t).floor();
    let (s, c) = (TAU * rho).sin_cos();
    (
        rho / TAU - s / (TAU * TAU) - rho * rho / PI,
        (1.0 - c) / TAU - 2.0 * rho / PI,
    )
}

/// The mean of f(t + X + Y), X and Y uniform over widths b (any order), from a second
/// antiderivative `f2` of f (and its first): the trapezoid filter, with the mean's
/// derivative by t. The caller keeps b[0] b[1] >= TRAPEZOID_MIN_AREA.
fn trapezoid(f2: impl Fn(f64) -> (f64, f64), t: f64, b: [f64; 2]) -> (f64, f64) {
    let (h, q) = (0.5 * (b[0] + b[1]), 0.5 * (b[0] - b[1]).abs());
    let [a, c, d, e] = [f2(t + h), f2(t + q), f2(t - q), f2(t - h)];
    let area = b[0] * b[1];
    (
        (a.0 - c.0 - d.0 + e.0) / area,
        (a.1 - c.1 - d.1 + e.1) / area,
    )
}

/// The square wave averaged over the distribution of t + X + Y (X, Y uniform over widths
/// b): exact, through the nearest edge while the trapezoid spans at most half a cycle.
pub fn square_trapezoid(t: f64, b: [f64; 2]) -> f64 {
    let (lo, hi) = (b[0].min(b[1]), b[0].max(b[1]));
    if lo * hi >= TRAPEZOID_MIN_AREA {
        return trapezoid(square_integral2, t, b).0.clamp(-1.0, 1.0);
    }
    if lo + hi > 0.5 || hi <= 0.0 {
        return square_filtered(t, hi);
    }
    // E sign(d + Z) of the trapezoid density: linear on its plateau, quadratic beyond.
    let (d, after) = nearest_edge(t);
    let (plateau, half) = (0.5 * (hi - lo), 0.5 * (hi + lo));
    let ramp = if d.abs() <= plateau {
        2.0 * d / hi
    } else if d.abs() < half {
        sign0(d) * (1.0 - (half - d.abs()).powi(2) / (lo * hi))
    } else {
        sign0(d)
    };
    after * ramp
}

/// |sin 2 pi t| averaged over the trapezoid of widths b, and its derivative by t; a narrow
/// trapezoid is taken as the box of the same variance.
pub fn abs_sin_trapezoid(t: f64, b: [f64; 2]) -> (f64, f64) {
    if b[0] * b[1] >= TRAPEZOID_MIN_AREA {
        let (mean, slope) = trapezoid(abs_sin_integral2, t, b);
        return ((mean + 2.0 / PI).clamp(0.0, 1.0), slope);
    }
    abs_sin_filtered(t, b[0].hypot(b[1]))
}

/// A pixel footprint in pattern space: the pattern coordinates' screen derivatives. The
/// band-limiting averages over the parallelogram p + s dx + t dy, s and t in [-1/2, 1/2]
/// (a box pixel filter), as the supersampling grid does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub dx: [f64; 2],
    pub dy: [f64; 2],
}

/// The pattern over a footprint, as the shading uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pattern {
    pub height: f64,
    pub gradient: [f64; 2],
    /// Two columns L0, L1 with L0 L0^T + L1 L1^T the covariance of the gradient inside the
    /// footprint (a Cholesky factor): the sigma points are gradient + L z, z the K-point
    /// Gauss-Chebyshev nodes (the shader's `sigma_normal`). Zero for a point.
    pub spread: [[f64; 2]; 2],
    pub warp: f64,
}

/// The weave averaged over the footprint in closed form (the shader's band-limiting), with
/// `harmonics` odd harmonics of the square wave summed exactly.
///
/// f_w = sin a sign(sin e) + r |sin e|. |sin e| depends on e only, so its mean over the
/// parallelogram is its mean over the distribution of e there, a trapezoid (the sum of two
/// uniform steps): exact. sign(sin e) = (4/pi) sum_{n odd} sin(n e) / n makes each term of
/// sin a sign(sin e) a pair of plane waves cos(a -+ n e), and a plane wave exp(i w.p)
/// averages over the parallelogram to exp(i w.p0) sinc(w.dx / 2 pi) sinc(w.dy / 2 pi):
/// exact for the first `harmonics` terms. The rest (n > 2 harmonics - 1) is the
/// trapezoid-filtered square wave minus the same harmonics, times the mean of sin a: the
/// separable approximation, exact for an axis-aligned footprint, and only left where the
/// footprint is narrow against a period. The gradient is filtered the same way (filtering
/// commutes with differentiation) and its covariance exactly (the squares and the product of
/// its components are plane waves).
pub fn pattern_filtered(x: f64, y: f64, p: &WeaveParams, f: &Footprint, harmonics: u32) -> Pattern {
    weave_filtered(x, y, p, f, harmonics).0
}

/// The gradient over the two sides of the jump lines a wide footprint holds, sigma =
/// sign(sin e) = +1 and -1 (the shader's `JumpSides`): each side's mean exact from the
/// filter's own waves, since the side's indicator (1 + sigma) / 2 is linear in the square
/// wave it filters; the spread within a side the whole's less the sides' apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpSides {
    /// The share of the footprint on the side sigma = +1.
    pub plus: f64,
    pub gradient_plus: [f64; 2],
    pub gradient_minus: [f64; 2],
    /// The Cholesky factor of the gradient's covariance within a side.
    pub within: [[f64; 2]; 2],
    /// The between part's share of the covariance's trace, in [0, 1].
    pub apart: f64,
}

/// The share of a wide footprint's gradient covariance its sides apart must make up for
/// the renderer to shade them apart (the shader's `JUMP_SIDES_APART_FROM`).
pub const JUMP_SIDES_APART_FROM: f64 = 0.4;

/// The sides of the jump lines in the footprint, as the wide filter shades them.
pub fn jump_sides(x: f64, y: f64, p: &WeaveParams, f: &Footprint, harmonics: u32) -> JumpSides {
    weave_filtered(x, y, p, f, harmonics).1
}

fn weave_filtered(
    x: f64,
    y: f64,
    p: &WeaveParams,
    f: &Footprint,
    harmonics: u32,
) -> (Pattern, JumpSides) {
    let (kx, ky) = (cycles_per_unit(p.da_dx()), cycles_per_unit(p.de_dy()));
    // The footprint's edges in cycles of a and of e.
    let fa = [kx * f.dx[0], kx * f.dy[0]];
    let fe = [ky * f.dx[1], ky * f.dy[1]];
    let [ta, te] = pattern_phase(x, y, p);
    // Mean of exp(i 2 pi (i u + j v)) over the footprint, relative to its centre.
    let att = |i: f64, j: f64| sinc(i * fa[0] + j * fe[0]) * sinc(i * fa[1] + j * fe[1]);
    let wave = |i: f64, j: f64| (TAU * (i * ta + j * te)).sin_cos();
    let widths_e = [fe[0].abs(), fe[1].abs()];
    let (sin_a, cos_a) = wave(1.0, 0.0);
    let att_a = att(1.0, 0.0);
    // The square wave's harmonics: exact over the parallelogram for sin a and cos a times
    // them, and alone (for what the separable rest must leave out).
    let (mut sin_sq, mut cos_sq, mut sq_harmonics) = (0.0, 0.0, 0.0);
    for i in 0..harmonics {
        let n = (2 * i + 1) as f64;
        let c = 2.0 / (PI * n);
        let (s_minus, c_minus) = wave(1.0, -n);
        let (s_plus, c_plus) = wave(1.0, n);
        let (att_minus, att_plus) = (att(1.0, -n), att(1.0, n));
        sin_sq += c * (att_minus * c_minus - att_plus * c_plus);
        cos_sq += c * (att_plus * s_plus - att_minus * s_minus);
        sq_harmonics += 2.0 * c * att(0.0, n) * wave(0.0, n).0;
    }
    let square_e = square_trapezoid(te, widths_e);
    let rest = square_e - sq_harmonics;
    let sin_sq = (sin_sq + att_a * sin_a * rest).clamp(-1.0, 1.0);
    let cos_sq = (cos_sq + att_a * cos_a * rest).clamp(-1.0, 1.0);
    let (abs_e, abs_e_slope) = abs_sin_trapezoid(te, widths_e);

    let norm = 1.0 / (2.0 + p.r);
    let height = ((sin_sq + p.r * abs_e + 1.0) * norm).clamp(0.0, 1.0);
    let amp_x = p.da_dx() * norm;
    let amp_y = p.r * p.de_dy() * norm;
    let gx = amp_x * cos_sq;
    let gy = (p.r * norm * ky * abs_e_slope).clamp(-amp_y, amp_y);
    // Second moments: gx^2 = amp_x^2 cos^2 a, gy^2 = amp_y^2 cos^2 e (sign^2 = 1) and
    // gx gy = amp_x amp_y cos a cos e, each a sum of plane waves.
    let exx = amp_x * amp_x * 0.5 * (1.0 + att(2.0, 0.0) * wave(2.0, 0.0).1);
    let eyy = amp_y * amp_y * 0.5 * (1.0 + att(0.0, 2.0) * wave(0.0, 2.0).1);
    let exy = amp_x
        * amp_y
        * 0.5
        * (att(1.0, -1.0) * wave(1.0, -1.0).1 + att(1.0, 1.0) * wave(1.0, 1.0).1);
    // The warp indicator: the first harmonic of its softened square wave in a times the
    // square wave in e is sin_sq, exact; the rest in a separable.
    let first_a = 4.0 / PI * sinc(WARP_EDGE);
    let rest_a =
        square_filtered(ta, (fa[0].hypot(fa[1])).hypot(WARP_EDGE)) - first_a * att_a * sin_a;
    let cov = [exx - gx * gx, exy - gx * gy, eyy - gy * gy];
    let pattern = Pattern {
        height,
        gradient: [gx, gy],
        spread: cholesky2(cov[0], cov[1], cov[2]),
        warp: (0.5 + 0.5 * (first_a * sin_sq + rest_a * square_e)).clamp(0.0, 1.0),
    };
    // E[cos a (1 +- sigma) / 2] from E[cos a] and E[sigma cos a] (cos_sq); the same in e,
    // E[sigma cos e] being abs_e's slope over tau.
    let plus = (0.5 * (1.0 + square_e)).clamp(0.0, 1.0);
    let mean_cos_a = att_a * cos_a;
    let mean_cos_e = att(0.0, 1.0) * wave(0.0, 1.0).1;
    let sigma_cos_e = abs_e_slope / TAU;
    let half_plus = [
        0.5 * amp_x * (cos_sq + mean_cos_a),
        0.5 * amp_y * (sigma_cos_e + mean_cos_e),
    ];
    let half_minus = [
        0.5 * amp_x * (cos_sq - mean_cos_a),
        0.5 * amp_y * (sigma_cos_e - mean_cos_e),
    ];
    let g_plus = half_plus.map(|v| v / plus.max(1e-6));
    let g_minus = half_minus.map(|v| v / (1.0 - plus).max(1e-6));
    let split = plus > 1e-6 && plus < 1.0 - 1e-6;
    let d = if split {
        [g_plus[0] - g_minus[0], g_plus[1] - g_minus[1]]
    } else {
        [0.0, 0.0]
    };
    let w = plus * (1.0 - plus);
    let between = [w * d[0] * d[0], w * d[0] * d[1], w * d[1] * d[1]];
    let within = [0, 1, 2].map(|i| cov[i] - between[i]);
    let sides = JumpSides {
        plus,
        gradient_plus: g_plus,
        gradient_minus: g_minus,
        within: cholesky2(within[0], within[1], within[2]),
        apart: ((between[0] + between[2]) / (cov[0] + cov[2]).max(1e-30)).clamp(0.0, 1.0),
    };
    (pattern, sides)
}

/// Area, first moments (of s, t) and second moments (s^2, s t, t^2) of a region of the
/// pixel square.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    pub area: f64,
    pub first: [f64; 2],
    pub second: [f64; 3],
}

/// The moments of the part of the pixel square [-1/2, 1/2]^2 where w . (s, t) > d: the
/// square clipped by the half-plane, the moments summed over the clipped polygon's edges
/// (Green's theorem). The shader's `clipped_square`.
pub fn clipped_square(w: [f64; 2], d: f64) -> Moments {
    let corners = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
    let inside = |c: [f64; 2]| w[0] * c[0] + w[1] * c[1] - d;
    let mut polygon = Vec::new();
    for i in 0..4 {
        let (p, q) = (corners[i], corners[(i + 1) % 4]);
        let (fp, fq) = (inside(p), inside(q));
        if fp > 0.0 {
            polygon.push(p);
        }
        if (fp > 0.0) != (fq > 0.0) {
            let u = fp / (fp - fq);
            polygon.push([p[0] + (q[0] - p[0]) * u, p[1] + (q[1] - p[1]) * u]);
        }
    }
    let mut m = Moments::default();
    for i in 0..polygon.len() {
        let (p, q) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        let c = p[0] * q[1] - q[0] * p[1];
        m.area += 0.5 * c;
        m.first[0] += (p[0] + q[0]) * c / 6.0;
        m.first[1] += (p[1] + q[1]) * c / 6.0;
        m.second[0] += (p[0] * p[0] + p[0] * q[0] + q[0] * q[0]) * c / 12.0;
        m.second[1] += (0.5 * (p[0] * q[1] + q[0] * p[1]) + p[0] * p[1] + q[0] * q[1]) * c / 12.0;
        m.second[2] += (p[1] * p[1] + p[1] * q[1] + q[1] * q[1]) * c / 12.0;
    }
    m
}

/// One piece of a footprint: its share of the pixel, its centroid and covariance as offsets
/// of the phases (a, e) in cycles (the shader's `Piece`), and sign(sin e) on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub weight: f64,
    pub centre: [f64; 2],
    /// (aa, ae, ee), cycles^2.
    pub cov: [f64; 3],
    pub sign_e: f64,
}

/// The footprint's edges in cycles of a (`.0`) and of e (`.1`) per unit of s and t.
fn footprint_cycles(p: &WeaveParams, f: &Footprint) -> ([f64; 2], [f64; 2]) {
    let (kx, ky) = (cycles_per_unit(p.da_dx()), cycles_per_unit(p.de_dy()));
    ([kx * f.dx[0], kx * f.dy[0]], [ky * f.dx[1], ky * f.dy[1]])
}

/// How far the footprint reaches from its centre in cycles of e.
fn reach_e(fe: [f64; 2]) -> f64 {
    0.5 * (fe[0].abs() + fe[1].abs())
}

/// Whether the band-limiting filters the footprint whole (it spans half a cycle of e or
/// more, so more than one jump line may cross it) rather than cutting it into pieces.
pub fn is_wide(p: &WeaveParams, f: &Footprint) -> bool {
    reach_e(footprint_cycles(p, f).1) >= 0.25
}

/// The width of a box (a uniform distribution) of the given variance.
fn box_width(variance: f64) -> f64 {
    (12.0 * variance.max(0.0)).sqrt()
}

/// The pieces of a footprint narrow in e (see [`is_wide`]): the whole footprint where the
/// nearest jump line of the weave (sin e = 0) misses it, else the two sides of that line.
/// The shader's `shade_bandlimited`.
pub fn footprint_pieces(x: f64, y: f64, p: &WeaveParams, f: &Footprint) -> Vec<Piece> {
    let (fa, fe) = footprint_cycles(p, f);
    let reach = reach_e(fe);
    let te = pattern_phase(x, y, p)[1];
    let (beyond, sign_after) = nearest_edge(te);
    let piece = |m: Moments, sign_e: f64| {
        let area = m.area.max(1e-300);
        let c = [m.first[0] / area, m.first[1] / area];
        let ss = (m.second[0] / area - c[0] * c[0]).max(0.0);
        let tt = (m.second[2] / area - c[1] * c[1]).max(0.0);
        let st = m.second[1] / area - c[0] * c[1];
        let quad = |u: [f64; 2], v: [f64; 2]| {
            u[0] * v[0] * ss + (u[0] * v[1] + u[1] * v[0]) * st + u[1] * v[1] * tt
        };
        Piece {
            weight: m.area,
            centre: [fa[0] * c[0] + fa[1] * c[1], fe[0] * c[0] + fe[1] * c[1]],
            cov: [quad(fa, fa), quad(fa, fe), quad(fe, fe)],
            sign_e,
        }
    };
    if beyond.abs() >= reach {
        let whole = Moments {
            area: 1.0,
            first: [0.0; 2],
            second: [1.0 / 12.0, 0.0, 1.0 / 12.0],
        };
        let sign = if beyond >= 0.0 {
            sign_after
        } else {
            -sign_after
        };
        return vec![piece(whole, sign)];
    }
    // The e offset over the footprint is fe . (s, t); the line is where it is -beyond.
    vec![
        piece(clipped_square(fe, -beyond), sign_after),
        piece(clipped_square([-fe[0], -fe[1]], beyond), -sign_after),
    ]
}

/// The weave over one piece (the shader's `piece_surface`): on it f_w = sign_e (sin a + r
/// sin e) is smooth, and each wave's mean is its value at the centroid attenuated as by a
/// box of the piece's variance along it; the gradient's covariance comes from the waves 2a,
/// 2e and a -+ e alike. Gradient per pattern unit.
pub fn piece_pattern(x: f64, y: f64, p: &WeaveParams, piece: &Piece) -> Pattern {
    let [ta, te] = pattern_phase(x, y, p);
    let (a, e) = (TAU * (ta + piece.centre[0]), TAU * (te + piece.centre[1]));
    let [vaa, vae, vee] = piece.cov;
    let att = |var: f64| sinc(box_width(var));
    let (box_a, box_e) = (box_width(vaa), box_width(vee));
    let (sign, norm) = (piece.sign_e, 1.0 / (2.0 + p.r));
    let height =
        ((sign * (att(vaa) * a.sin() + p.r * att(vee) * e.sin()) + 1.0) * norm).clamp(0.0, 1.0);
    let amp = [sign * norm * p.da_dx(), sign * norm * p.r * p.de_dy()];
    let (cos_a, cos_e) = (att(vaa) * a.cos(), att(vee) * e.cos());
    let cos2_a = 0.5 * (1.0 + sinc(2.0 * box_a) * (2.0 * a).cos());
    let cos2_e = 0.5 * (1.0 + sinc(2.0 * box_e) * (2.0 * e).cos());
    let cos_ae = 0.5
        * (att(vaa - 2.0 * vae + vee) * (a - e).cos() + att(vaa + 2.0 * vae + vee) * (a + e).cos());
    Pattern {
        height,
        gradient: [amp[0] * cos_a, amp[1] * cos_e],
        spread: cholesky2(
            amp[0] * amp[0] * (cos2_a - cos_a * cos_a),
            amp[0] * amp[1] * (cos_ae - cos_a * cos_e),
            amp[1] * amp[1] * (cos2_e - cos_e * cos_e),
        ),
        warp: warp_share(ta + piece.centre[0], box_a, sign),
    }
}

/// The warp's share of a piece that spans a box `width` cycles wide in a around phase ta, on
/// the side `sign_e` of the jump (the shader's `warp_over`, without the tints): near an edge
/// of a (every half cycle), the softened edge of [`warp_visibility`] integrated across the
/// box exactly; a box that may reach the next edge through a box of the summed variances.
///
/// [`warp_visibility`]: super::warp_visibility
pub fn warp_share(ta: f64, width: f64, sign_e: f64) -> f64 {
    let (x, after) = nearest_edge(ta);
    let side = sign_e * after;
    if width > 0.4 {
        return 0.5 + 0.5 * sign_e * square_filtered(ta, width.hypot(WARP_EDGE));
    }
    if width < 1e-6 {
        return 0.5 + 0.5 * side * (2.0 * x / WARP_EDGE).clamp(-1.0, 1.0);
    }
    // The integral from 0 to u of clamp(2 v / WARP_EDGE, -1, 1).
    let edge = |u: f64| {
        let d = u.abs();
        if d <= 0.5 * WARP_EDGE {
            d * d / WARP_EDGE
        } else {
            d - 0.25 * WARP_EDGE
        }
    };
    let (lo, hi) = (x - 0.5 * width, x + 0.5 * width);
    let ramp = edge(hi.max(0.0)) - edge(lo.max(0.0)) + edge(hi.min(0.0)) - edge(lo.min(0.0));
    0.5 + 0.5 * side * ramp / width
}

/// Columns of a lower-triangular L with L L^T = [[xx, xy], [xy, yy]], the matrix first made
/// positive semi-definite (rounding may leave it slightly outside).
pub fn cholesky2(xx: f64, xy: f64, yy: f64) -> [[f64; 2]; 2] {
    let (xx, yy) = (xx.max(0.0), yy.max(0.0));
    let sx = xx.sqrt();
    if sx <= 1e-12 * (xx + yy).sqrt().max(f64::MIN_POSITIVE) {
        return [[0.0, 0.0], [0.0, yy.sqrt()]];
    }
    let l10 = (xy / sx).clamp(-yy.sqrt(), yy.sqrt());
    [[sx, l10], [0.0, (yy - l10 * l10).max(0.0).sqrt()]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weave::tests::P;
    use crate::weave::{warp_visibility, weave_gradient, weave_height, weave_sample};

    /// Brute-force mean over an axis-aligned footprint of (w_x, w_y) pattern units.
    fn box_mean(f: impl Fn(f64, f64) -> f64, x: f64, y: f64, wx: f64, wy: f64) -> f64 {
        // Fine in y: the floor jump and the crease lie along y.
        let (nx, ny) = (300, 3000);
        let mut sum = 0.0;
        for i in 0..nx {
            for j in 0..ny {
                let u = (i as f64 + 0.5) / nx as f64 - 0.5;
                let v = (j as f64 + 0.5) / ny as f64 - 0.5;
                sum += f(x + u * wx, y + v * wy);
            }
        }
        sum / (nx * ny) as f64
    }

    #[test]
    fn band_limited_pattern_is_the_box_average() {
        // Axis-aligned footprints from a tenth of a period to several periods.
        let period = TAU / 40.0;
        for (i, (wx, wy)) in [(0.1, 0.2), (0.7, 0.45), (2.3, 1.1), (6.0, 5.0)]
            .into_iter()
            .enumerate()
        {
            let (wx, wy) = (wx * period, wy * period);
            let (x, y) = (0.123 + 0.05 * i as f64, 0.377 - 0.03 * i as f64);
            let f = Footprint {
                dx: [wx, 0.0],
                dy: [0.0, wy],
            };
            let got = pattern_filtered(x, y, &P, &f, 8);
            let h = box_mean(|x, y| weave_height(x, y, &P), x, y, wx, wy);
            let gx = box_mean(|x, y| weave_gradient(x, y, &P)[0], x, y, wx, wy);
            let gy = box_mean(|x, y| weave_gradient(x, y, &P)[1], x, y, wx, wy);
            let gx2 = box_mean(|x, y| weave_gradient(x, y, &P)[0].powi(2), x, y, wx, wy);
            let warp = box_mean(|x, y| warp_visibility(x, y, &P), x, y, wx, wy);
            let amp = P.da_dx() / (2.0 + P.r);
            assert!(
                (got.height - h).abs() < 3e-3,
                "{i}: height {} vs {h}",
                got.height
            );
            assert!(
                (got.gradient[0] - gx).abs() < 3e-3 * amp,
                "{i}: gx {} vs {gx}",
                got.gradient[0]
            );
            assert!(
                (got.gradient[1] - gy).abs() < 3e-3 * amp,
                "{i}: gy {} vs {gy}",
                got.gradient[1]
            );
            let sx = (gx2 - gx * gx).max(0.0).sqrt();
            assert!(
                (got.spread[0][0] - sx).abs() < 1e-2 * amp,
                "{i}: sx {} vs {sx}",
                got.spread[0][0]
            );
            // The colour edge is a box of WARP_EDGE combined with the footprint's box by
            // variance: close, not exact.
            assert!(
                (got.warp - warp).abs() < 0.03,
                "{i}: warp {} vs {warp}",
                got.warp
            );
        }
    }

    /// The box and trapezoid filters of the square wave and |sin 2 pi t| against midpoint
    /// sums, from widths far below to above the switches of their closed forms.
    #[test]
    fn one_dimensional_filters_are_the_average() {
        let square = |t: f64| if fract(t) < 0.5 { 1.0 } else { -1.0 };
        let abs_sin = |t: f64| (TAU * t).sin().abs();
        let n = 400;
        for b in [
            [1e-6, 0.0],
            [1e-4, 0.0],
            [2e-4, 1e-5],
            [0.01, 0.009],
            [0.3, 0.0],
            [0.2, 0.25],
            [0.5, 0.001],
            [0.7, 0.4],
        ] {
            for i in 0..40 {
                // Points near an edge (within the widths) and anywhere.
                let t = if i % 2 == 0 {
                    0.5 * (i / 2) as f64 + (i as f64 / 40.0 - 0.5) * (b[0] + b[1])
                } else {
                    i as f64 * 0.0377
                };
                let mean = |f: &dyn Fn(f64) -> f64| {
                    let mut sum = 0.0;
                    for j in 0..n {
                        for k in 0..n {
                            let u = (j as f64 + 0.5) / n as f64 - 0.5;
                            let v = (k as f64 + 0.5) / n as f64 - 0.5;
                            sum += f(t + u * b[0] + v * b[1]);
                        }
                    }
                    sum / (n * n) as f64
                };
                let got = square_trapezoid(t, b);
                let want = mean(&square);
                assert!(
                    (got - want).abs() < 2.0 / n as f64 + 1e-9,
                    "{b:?} {t}: {got} {want}"
                );
                let (got, _) = abs_sin_trapezoid(t, b);
                // A narrow trapezoid as a box of its variance: about 0.1 of its width off at
                // a crease.
                let tol = if b[0] * b[1] < TRAPEZOID_MIN_AREA {
                    0.1 * (b[0] + b[1])
                } else {
                    0.0
                };
                let want = mean(&abs_sin);
                assert!((got - want).abs() < tol + 1e-4, "{b:?} {t}: {got} {want}");
                if b[1] == 0.0 {
                    let (got, slope) = abs_sin_filtered(t, b[0]);
                    assert!((got - want).abs() < 1e-4, "{b:?} {t}: {got} {want}");
                    let h = 1e-3 * b[0];
                    let fd = (abs_sin_filtered(t + h, b[0]).0 - abs_sin_filtered(t - h, b[0]).0)
                        / (2.0 * h);
                    assert!(
                        (slope - fd).abs() < 1e-3 * TAU + 1e-3 * fd.abs(),
                        "{b:?} {t}: {slope} {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_point_footprint_is_the_point_sample() {
        let f = Footprint {
            dx: [0.0; 2],
            dy: [0.0; 2],
        };
        for i in 0..100 {
            let (x, y) = (0.0137 * i as f64, 0.0093 * i as f64 + 0.001);
            let got = pattern_filtered(x, y, &P, &f, 8);
            let want = weave_sample(x, y, &P);
            assert!((got.height - want[0]).abs() < 1e-9);
            assert!((got.gradient[0] - want[1]).abs() < 1e-7 * P.da_dx());
            assert!((got.gradient[1] - want[2]).abs() < 1e-7 * P.de_dy());
            assert!(got.spread.iter().flatten().all(|s| s.abs() < 1e-6));
            // The same expression but for the first harmonic taken apart and put back.
            assert!((got.warp - warp_visibility(x, y, &P)).abs() < 1e-12);
        }
    }
}
