//! The seed pattern's f64 twin: the plain weave of `shaders/weave.wgsl` and its analytic
//! filter (`shaders/lib/plain_weave.wgsl`), with the shader's function names.
//!
//! Tests compare the GPU (through the probe) against these; the renderer never reads them.
//! The phase reduction both share is production code, in [`crate::phase`]. Here: the pattern
//! at a point and the periodic helpers of `shaders/lib/waves.wgsl`; in `filter`, the
//! band-limiting over a pixel's footprint.

mod filter;

pub use filter::{
    abs_sin_filtered, abs_sin_integral, abs_sin_trapezoid, cholesky2, clipped_square,
    footprint_pieces, is_wide, jump_sides, pattern_filtered, piece_pattern, square_trapezoid,
    warp_share, Footprint, JumpSides, Moments, Pattern, Piece, JUMP_SIDES_APART_FROM,
    TRAPEZOID_MIN_AREA,
};

use crate::double_double::DoubleDouble;
use std::f64::consts::{PI, TAU};

/// The four numbers of the paper's model (docs/WEAVE-MATH.md section 1).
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
    /// The seed's parameters from the values of a shader with its field names (f32 values
    /// widened, as the shader sees them).
    pub fn of(
        values: &crate::shader::ParamValues,
        layout: &crate::shader::ParamLayout,
    ) -> WeaveParams {
        let get = |n: &str| layout.float(values, n).unwrap_or(1.0) as f64;
        WeaveParams {
            so: get("so"),
            sa: get("sa"),
            se: get("se"),
            r: get("r"),
        }
    }

    /// Radians of `a` per pattern unit of x.
    pub fn da_dx(&self) -> f64 {
        self.so / self.sa
    }
    /// Radians of `e` per pattern unit of y.
    pub fn de_dy(&self) -> f64 {
        self.so / self.se
    }
    /// Cycles per pattern unit of a and of e, s_o / (s_a 2 pi) and s_o / (s_e 2 pi), in
    /// double-double: what the phase reduction starts from.
    pub fn cycles_per_unit(&self) -> [DoubleDouble; 2] {
        let so = DoubleDouble::from(self.so);
        [self.sa, self.se].map(|spacing| so / (DoubleDouble::TAU.mul_f64(spacing)))
    }

    /// The parameters as drawn on a surface that closes on itself after `wrap_x` pattern
    /// units (None: an open surface, unchanged): the warp spacing that gives the renderer's
    /// snapped repeat (`phase::Repeat::on_surface`), a whole number of cycles around it.
    pub fn on_surface(self, wrap_x: Option<f64>) -> WeaveParams {
        let Some(wrap) = wrap_x else { return self };
        let cycles = crate::phase::snapped_repeats(cycles_per_unit(self.da_dx()), wrap);
        WeaveParams {
            sa: self.so * wrap / (TAU * cycles),
            ..self
        }
    }
}

/// floor(sin e) of eq. 2.4, taken as -1 below zero and 0 otherwise. The paper's floor is 1
/// at sin e = 1, a shift of a by pi; those rows (e = pi/2 + 2 pi n) have measure zero, so 0,
/// the value on both sides of them, changes no area of the weave and keeps the height
/// continuous. The literal 1 would not stay on a line: sin rounds to 1 near the crest
/// (within 2.4e-4 rad in the shader's f32), a band of inverted warp (docs/WEAVE-MATH.md).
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

/// Width in cycles of the soft edge between warp and weft colour (`WARP_EDGE`).
pub const WARP_EDGE: f64 = 0.1;

fn fract(v: f64) -> f64 {
    v - v.floor()
}

/// Phases of a (without the box-wave shift) and of e at (x, y), in cycles in [0, 1).
pub fn pattern_phase(x: f64, y: f64, p: &WeaveParams) -> [f64; 2] {
    [
        fract(x * cycles_per_unit(p.da_dx())),
        fract(y * cycles_per_unit(p.de_dy())),
    ]
}

/// sin(pi z) / (pi z).
pub fn sinc(z: f64) -> f64 {
    let x = PI * z;
    if x.abs() < 1e-3 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// Where t (cycles) lies against the nearest multiple of half a cycle (an edge of the square
/// wave, a crease of |sin 2 pi t|): t minus that multiple, in [-1/4, 1/4] and exact, and the
/// square wave's value just after it (+1 or -1).
fn nearest_edge(t: f64) -> (f64, f64) {
    let halves = (2.0 * t + 0.5).floor();
    let after = if halves.rem_euclid(2.0) == 0.0 {
        1.0
    } else {
        -1.0
    };
    (t - 0.5 * halves, after)
}

/// Antiderivative of the unit square wave (+1 on [0, 1/2), -1 on [1/2, 1)).
pub fn square_integral(t: f64) -> f64 {
    0.5 - (fract(t) - 0.5).abs()
}

/// The square wave at t (cycles) averaged over a box of width w cycles. Up to half a cycle
/// the box holds at most one edge and the mean is a ramp in the (exact) distance to it, so
/// no width loses precision to cancellation.
pub fn square_filtered(t: f64, w: f64) -> f64 {
    if w > 0.5 {
        return ((square_integral(t + 0.5 * w) - square_integral(t - 0.5 * w)) / w)
            .clamp(-1.0, 1.0);
    }
    if w > 0.0 {
        let (d, after) = nearest_edge(t);
        after * (2.0 * d / w).clamp(-1.0, 1.0)
    } else if fract(t) < 0.5 {
        1.0
    } else {
        -1.0
    }
}

/// Warp indicator in [0, 1] with the soft edge of the colour.
pub fn warp_visibility(x: f64, y: f64, p: &WeaveParams) -> f64 {
    let [ta, te] = pattern_phase(x, y, p);
    0.5 + 0.5 * square_filtered(ta, WARP_EDGE) * square_filtered(te, 0.0)
}

/// Distance between two phases in cycles, modulo one cycle, in [0, 0.5].
pub fn cycle_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phase::*;

    /// The seed's parameters; the filter's tests use them too.
    pub(super) const P: WeaveParams = WeaveParams {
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
    fn on_a_closed_surface_the_warp_makes_whole_cycles() {
        let wrap = 0.6 * TAU;
        for (so, cycles) in [
            (40.0, 24.0),
            (10.0, 6.0),
            (2.2, 1.0),
            (0.5, 1.0),
            (1e-3, 1.0),
        ] {
            let p = WeaveParams { so, ..P }.on_surface(Some(wrap));
            let got = cycles_per_unit(p.da_dx()) * wrap;
            assert!((got - cycles).abs() < 1e-12, "s_o {so}: {got} cycles");
            assert_eq!((p.so, p.se, p.r), (so, P.se, P.r));
        }
        assert_eq!(P.on_surface(None), P);
    }

    #[test]
    fn pieces_sum_to_the_frequency() {
        for k in [
            1.6e-7,
            1e-3,
            0.37,
            6.366_197_723_675_814,
            1234.5678,
            1.59e4,
            1.6e7,
        ] {
            let s: f64 = cycle_pieces(k).iter().map(|&v| v as f64).sum();
            assert!((s - k).abs() <= k * 2f64.powi(-48), "{k} {s}");
        }
        // From a double-double frequency, the pieces hold bits beyond f64's.
        let k = WeaveParams {
            so: 1e5,
            sa: 1e-3,
            se: 1.0,
            r: 0.0,
        }
        .cycles_per_unit()[0];
        let sum = cycle_pieces(k)
            .iter()
            .fold(DoubleDouble::from(0.0), |s, &v| {
                s + DoubleDouble::from(v as f64)
            });
        assert!(((sum - k).to_f64() / k.hi).abs() <= 2f64.powi(-48));
    }

    /// (s_o, s_a, s_e) at the ends of their documented ranges, and the offsets' ends.
    fn range_ends() -> Vec<(WeaveParams, f64)> {
        let mut out = Vec::new();
        for so in [1e-3, 1e5] {
            for (sa, se) in [(1e-3, 1e3), (1e3, 1e-3), (1e-3, 1e-3), (1e3, 1e3)] {
                for offset in [-1e5, 0.0, 1e5] {
                    // The values as the shader holds them.
                    let f = |v: f64| v as f32 as f64;
                    let p = WeaveParams {
                        so: f(so),
                        sa: f(sa),
                        se: f(se),
                        r: 1.0,
                    };
                    out.push((p, offset));
                }
            }
        }
        out
    }

    /// Coordinates from 0 to the largest a probe point may have at frequency k, both signs,
    /// spread over every magnitude, the largest included.
    fn coordinates_to_the_limit(k: f64, n: usize) -> Vec<f32> {
        let mut max = (MAX_PHASE_CYCLES / k) as f32;
        while check_phase_reach("x", max, k).is_err() {
            max = max.next_down();
        }
        assert!(check_phase_reach("x", max.next_up(), k).is_err());
        let mut xs = vec![0.0, max, -max, max.next_down(), 1e-3 * max, 1.0];
        for i in 0..n {
            let t = i as f64 / n as f64;
            let v = (max as f64 * 1e-9f64.powf(t)) as f32 * if i % 2 == 0 { 1.0 } else { -1.0 };
            xs.push(v);
        }
        xs
    }

    /// The worst (error, error / bound) of the f32 mirror against the double-double
    /// reference, with `offset_reduction` producing the offset's cycles.
    fn mirror_errors(
        p: &WeaveParams,
        offset: f64,
        offset_reduction: impl Fn(usize, DoubleDouble) -> (i32, f32),
        frequency_pieces: impl Fn(usize, DoubleDouble) -> [f32; 4],
    ) -> (f64, f64) {
        let (mut worst, mut ratio) = (0.0f64, 0.0f64);
        for (axis, k) in p.cycles_per_unit().into_iter().enumerate() {
            let pieces = frequency_pieces(axis, k);
            let reduced = offset_reduction(axis, k);
            for x in coordinates_to_the_limit(k.to_f64(), 400) {
                let (whole, part) = pattern_cycles(x, pieces, reduced);
                let (want_whole, want) = reference_cycles(x as f64, offset, k);
                let e = cycle_distance(part as f64, want);
                let bound = phase_bound(x as f64 * k.to_f64());
                worst = worst.max(e);
                ratio = ratio.max(e / bound);
                // The thread ids follow the whole cycles, exact (mod 2^24) off the boundary.
                if (1e-5..1.0 - 1e-5).contains(&want) && e < 1e-5 {
                    assert_eq!(whole as f64, want_whole, "{p:?} axis {axis} x={x}");
                }
            }
        }
        (worst, ratio)
    }

    #[test]
    fn f32_reduction_keeps_its_bound_at_the_range_ends() {
        for (p, offset) in range_ends() {
            let (worst, ratio) = mirror_errors(
                &p,
                offset,
                |_, k| reduce_offset(offset, k),
                |_, k| cycle_pieces(k),
            );
            eprintln!(
                "so={:e} sa={:e} se={:e} offset={offset:e}: worst {worst:.2e}, {ratio:.2} of the bound",
                p.so, p.sa, p.se
            );
            assert!(
                ratio <= 1.0,
                "{p:?} offset {offset}: {worst:e} is {ratio} x the bound"
            );
            assert!(worst <= PHASE_TOLERANCE, "{p:?} offset {offset}: {worst:e}");
        }
    }

    #[test]
    fn an_offset_reduced_in_f32_from_an_f64_frequency_breaks_the_bound() {
        // The reduction this replaces: the offset split in f32 like x, with the frequency
        // from f64 (1e-16 relative): at s_o 1e5, s_a 1e-3 and offset 1e5, 1.6e12 cycles.
        let p = WeaveParams {
            so: 1e5,
            sa: 1e-3_f32 as f64,
            se: 1e-3_f32 as f64,
            r: 1.0,
        };
        let f64_pieces = |axis: usize| cycle_pieces(cycles_per_unit([p.da_dx(), p.de_dy()][axis]));
        let (worst, ratio) = mirror_errors(
            &p,
            1e5,
            |axis, _| cycles_split(1e5, f64_pieces(axis)),
            |axis, _| f64_pieces(axis),
        );
        eprintln!("offset reduced in f32: worst {worst:.2e}, {ratio:.0} x the bound");
        assert!(worst > 1e-5 && ratio > 10.0, "{worst:e} {ratio}");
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

    /// The thread ids of the per-thread colour come from the whole cycles: they must be
    /// exact far from the origin too, where f32 `floor(x k)` is off by many threads.
    #[test]
    fn f32_whole_cycles_are_exact_at_large_arguments() {
        let k = cycles_per_unit(40.0 / 0.37);
        let pieces = cycle_pieces(k);
        let mut checked = 0;
        for i in 0..5000 {
            let x = -99_000.0 + (i as f32) * 39.71;
            let exact = x as f64 * k;
            let frac = exact - exact.floor();
            if !(1e-5..=1.0 - 1e-5).contains(&frac) {
                continue; // at a cycle boundary either side is right
            }
            let want = exact.floor().rem_euclid(WHOLE_CYCLES as f64) as i32;
            let (whole, part) = cycles_split(x, pieces);
            assert_eq!(whole, want, "x={x}: whole cycles {whole}, f64 says {want}");
            assert!((part as f64 - frac).abs() < 1e-6, "x={x}");
            checked += 1;
        }
        assert!(checked > 4900);
    }
}
