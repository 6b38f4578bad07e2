//! The f64 twin of the weave functions in `shaders/weave.wgsl`, with the same names.
//!
//! Tests compare the GPU (through the probe) against these. Where the shader does something
//! deliberately in f32 (the phase reduction), the f32 algorithm is mirrored here too
//! ([`cycles_reduced`]), together with the CPU half of it ([`cycle_pieces`]).

use std::f64::consts::{PI, TAU};

/// The four numbers of the paper's model (WEAVE-MATH section 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WeaveParams {
    /// Overall scale s_o: larger means a denser weave.
    pub so: f64,
    /// Warp spacing s_a (x direction).
    pub sa: f64,
    /// Weft width s_e (y direction).
    pub se: f64,
    /// Weft roundness r; 0 gives an angular weft.
    pub r: f64,
}

impl WeaveParams {
    /// Radians of `a` per pattern unit of x.
    pub fn da_dx(&self) -> f64 {
        self.so / self.sa
    }
    /// Radians of `e` per pattern unit of y.
    pub fn de_dy(&self) -> f64 {
        self.so / self.se
    }
}

/// floor(sin e) of eq. 2.4, taken as -1 below zero and 0 otherwise (at sin e = 1 the
/// paper's value 1 shifts by 2 pi, which is the same weave).
pub fn box_wave(sin_e: f64) -> f64 {
    if sin_e < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// sign with sign(0) = 0, as eq. 2.8 takes d|s|/ds.
pub fn sign0(s: f64) -> f64 {
    if s > 0.0 {
        1.0
    } else if s < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// (sin, cos) of a + pi floor(sin e), then (sin, cos) of e, at pattern point (x, y).
pub fn weave_trig(x: f64, y: f64, p: &WeaveParams) -> [f64; 4] {
    let e = y * p.de_dy();
    let a = x * p.da_dx() + PI * box_wave(e.sin());
    [a.sin(), a.cos(), e.sin(), e.cos()]
}

/// [f_wn, d f_wn/dx, d f_wn/dy] at (x, y): eq. 2.5-2.6 with the chain-rule factors.
pub fn weave_sample(x: f64, y: f64, p: &WeaveParams) -> [f64; 3] {
    let [sin_a, cos_a, sin_e, cos_e] = weave_trig(x, y, p);
    let norm = 1.0 / (2.0 + p.r);
    let f_w = sin_a + p.r * sin_e.abs();
    let dfw_de = p.r * sign0(sin_e) * cos_e;
    [
        (f_w + 1.0) * norm,
        cos_a * p.da_dx() * norm,
        dfw_de * p.de_dy() * norm,
    ]
}

/// f_wn in [0, 1].
pub fn weave_height(x: f64, y: f64, p: &WeaveParams) -> f64 {
    weave_sample(x, y, p)[0]
}

/// (d f_wn/dx, d f_wn/dy).
pub fn weave_gradient(x: f64, y: f64, p: &WeaveParams) -> [f64; 2] {
    let s = weave_sample(x, y, p);
    [s[1], s[2]]
}

/// normalize(v), or `fallback` where v is zero or not finite.
pub fn safe_normalize(v: [f64; 3], fallback: [f64; 3]) -> [f64; 3] {
    let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if !(len2 > 1e-20 && len2 < 1e30) {
        return fallback;
    }
    let inv = 1.0 / len2.sqrt();
    [v[0] * inv, v[1] * inv, v[2] * inv]
}

/// Tangent-space normal of the height field bumped by k.
pub fn bump_normal(gradient: [f64; 2], k: f64) -> [f64; 3] {
    safe_normalize([-k * gradient[0], -k * gradient[1], 1.0], [0.0, 0.0, 1.0])
}

/// The paper's eq. 2.7-2.8 vector (d f_w/da, d f_w/de, f_wn), normalised (zero -> +z).
pub fn paper_normal(x: f64, y: f64, p: &WeaveParams) -> [f64; 3] {
    let [sin_a, cos_a, sin_e, cos_e] = weave_trig(x, y, p);
    let f_wn = (sin_a + p.r * sin_e.abs() + 1.0) / (2.0 + p.r);
    safe_normalize([cos_a, p.r * sign0(sin_e) * cos_e, f_wn], [0.0, 0.0, 1.0])
}

/// Phase of `a` in cycles, exactly (in f64): x s_o / s_a / 2 pi.
pub fn phase_cycles(x: f64, cycles_per_unit: f64) -> f64 {
    x * cycles_per_unit
}

/// Cycles per pattern unit: the frequency the reduction works with.
pub fn cycles_per_unit(radians_per_unit: f64) -> f64 {
    radians_per_unit / TAU
}

/// Keeps the top 12 significant bits of an f32 (the rest of the mantissa zeroed).
fn top12(v: f32) -> f32 {
    f32::from_bits(v.to_bits() & 0xffff_f000)
}

/// Splits a frequency (cycles per unit) into four f32 pieces of 12 significant bits each,
/// summing to it within about 2^-44 relative: the uniform data behind the shader's
/// `cycles_reduced`. With 12-bit pieces and a 12-bit split of x, every product is exact.
pub fn cycle_pieces(k: f64) -> [f32; 4] {
    let mut rest = k;
    let mut out = [0.0f32; 4];
    for piece in &mut out {
        *piece = top12(rest as f32);
        rest -= *piece as f64;
    }
    out
}

/// fract(x k) in [0, 1) the way the shader computes it, in f32: the mirror of the WGSL
/// `cycles_reduced`, for property tests of the f32 algorithm itself.
pub fn cycles_reduced(x: f32, k: [f32; 4]) -> f32 {
    fn fract(v: f32) -> f32 {
        v - v.floor()
    }
    let x_hi = top12(x);
    let x_lo = x - x_hi;
    let mut acc = fract(x_hi * k[0]);
    acc = fract(acc + fract(x_hi * k[1]));
    acc = fract(acc + fract(x_lo * k[0]));
    acc = fract(acc + fract(x_hi * k[2]));
    acc = fract(acc + fract(x_lo * k[1]));
    fract(acc + (x_hi * k[3] + x_lo * k[2] + x_lo * k[3]))
}

/// Distance between two phases in cycles, modulo one cycle, in [0, 0.5].
pub fn cycle_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d)
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: WeaveParams = WeaveParams {
        so: 40.0,
        sa: 1.0,
        se: 1.0,
        r: 1.0,
    };

    #[test]
    fn height_spans_unit_interval() {
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for i in 0..4000 {
            for j in 0..50 {
                let h = weave_height(i as f64 * 1e-3, j as f64 * 7e-3, &P);
                lo = lo.min(h);
                hi = hi.max(h);
            }
        }
        assert!(lo >= 0.0 && hi <= 1.0, "{lo} {hi}");
        assert!(lo < 0.01 && hi > 0.99, "{lo} {hi}");
    }

    #[test]
    fn gradient_matches_finite_differences_away_from_the_jump() {
        let h = 1e-7;
        for i in 0..200 {
            let (x, y) = (0.013 * i as f64, 0.0071 * i as f64 + 0.01);
            if (y * P.de_dy()).sin().abs() < 1e-2 {
                continue;
            }
            let g = weave_gradient(x, y, &P);
            let gx = (weave_height(x + h, y, &P) - weave_height(x - h, y, &P)) / (2.0 * h);
            let gy = (weave_height(x, y + h, &P) - weave_height(x, y - h, &P)) / (2.0 * h);
            assert!((g[0] - gx).abs() < 1e-4 * P.da_dx(), "{g:?} {gx}");
            assert!((g[1] - gy).abs() < 1e-4 * P.de_dy(), "{g:?} {gy}");
        }
    }

    #[test]
    fn paper_normal_is_defined_where_its_vector_vanishes() {
        // sin e = 0 and sin a = -1: the paper's vector is (0, 0, 0).
        let x = -std::f64::consts::FRAC_PI_2 / P.da_dx();
        let n = paper_normal(x, 0.0, &P);
        assert_eq!(n, [0.0, 0.0, 1.0]);
        let n = paper_normal(x + 1e-3, 0.01, &P);
        assert!(n != [0.0, 0.0, 1.0] && (n.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn pieces_sum_to_the_frequency() {
        for k in [1e-3, 0.37, 6.366_197_723_675_814, 1234.5678, 1.59e4] {
            let s: f64 = cycle_pieces(k).iter().map(|&v| v as f64).sum();
            assert!((s - k).abs() <= k * 2f64.powi(-43), "{k} {s}");
        }
    }

    #[test]
    fn f32_reduction_keeps_the_phase_at_large_arguments() {
        let k = cycles_per_unit(40.0);
        let pieces = cycle_pieces(k);
        for i in 0..1000 {
            let x = (i as f32) * 13.37 + 0.123;
            let exact = phase_cycles(x as f64, k);
            let got = cycles_reduced(x, pieces) as f64;
            assert!(cycle_distance(exact, got) < 1e-6, "x={x} {exact} {got}");
        }
    }
}
