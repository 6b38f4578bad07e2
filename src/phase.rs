//! The phase reduction's CPU half, and the loaded pattern's repeat on a surface.
//!
//! The shader keeps a pattern's phase in repeats (`shaders/lib/waves.wgsl`): the frequency is
//! split here into four 12-bit f32 pieces ([`cycle_pieces`]), the pattern offset reduced in
//! double-double ([`reduce_offset`]); [`cycles_split`] mirrors the shader's f32 half, and
//! [`reference_cycles`] is the truth both are held to ([`phase_bound`]). The frequency is the
//! one the weave file declares (`@pattern`), whatever its parameters are called: [`Repeat`].

use crate::double_double::DoubleDouble;
use crate::shader::{Analytic, CompiledShader, ParamValues};

/// The loaded pattern's repeat as drawn: repeats per pattern unit along x and y (in
/// double-double, snapped on a closed surface), threads per repeat, and the plain weave's
/// roundness where the file claims that filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Repeat {
    pub frequency: [DoubleDouble; 2],
    pub threads: [u32; 2],
    pub roundness: Option<f64>,
}

impl Repeat {
    /// The repeat `shader` declares, at parameter values `values` (f32, as the shader reads
    /// them, widened).
    pub fn of(shader: &CompiledShader, values: &ParamValues) -> Repeat {
        let value = |name: &str| shader.layout.float(values, name).unwrap_or(0.0) as f64;
        let decl = &shader.pattern;
        Repeat {
            frequency: [
                decl.frequency[0].eval(&value),
                decl.frequency[1].eval(&value),
            ],
            threads: decl.threads,
            roundness: decl.analytic.as_ref().map(|a| match a {
                Analytic::PlainWeave { roundness } => roundness.eval(&value).to_f64(),
            }),
        }
    }

    /// The repeat on a surface that closes on itself after `wraps[i]` pattern units along
    /// axis i (None: open that way): the frequency adjusted to a whole number of repeats
    /// around it, at least one, so the pattern meets itself at the seam. The phase and every
    /// chain-rule factor follow from this one adjustment, so the slope is that of the height
    /// drawn.
    pub fn on_surface(self, wraps: [Option<f64>; 2]) -> Repeat {
        let mut out = self;
        for (k, wrap) in out.frequency.iter_mut().zip(wraps) {
            if let Some(wrap) = wrap {
                *k = DoubleDouble::from(snapped_repeats(k.to_f64(), wrap))
                    / DoubleDouble::from(wrap);
            }
        }
        out
    }

    /// The frequencies in f64.
    pub fn frequency_f64(&self) -> [f64; 2] {
        self.frequency.map(|k| k.to_f64())
    }
}

/// The whole number of repeats (at least one) nearest to `k` repeats per unit over `wrap`
/// units.
pub fn snapped_repeats(k: f64, wrap: f64) -> f64 {
    (k * wrap).round().max(1.0)
}

/// Keeps the top 12 significant bits of an f32 (the rest of the mantissa zeroed).
fn top12(v: f32) -> f32 {
    f32::from_bits(v.to_bits() & 0xffff_f000)
}

/// v rounded to the nearest number of 12 significant bits (Veltkamp's split: c - (c - v)
/// keeps 53 - 41 bits).
fn round12(v: f64) -> f64 {
    let c = v * (2f64.powi(41) + 1.0);
    c - (c - v)
}

/// Splits a frequency (cycles per unit) into four f32 pieces of 12 significant bits each,
/// each the remainder so far rounded to nearest, so they sum to it within 2^-48 relative:
/// the uniform data behind the shader's `cycles_split`. With 12-bit pieces and a 12-bit
/// split of x, every product is exact. The remainder is kept in double-double, so a
/// frequency computed in it ([`Repeat::of`]) loses nothing to f64 here.
pub fn cycle_pieces(k: impl Into<DoubleDouble>) -> [f32; 4] {
    let mut rest = k.into();
    let mut out = [0.0f32; 4];
    for piece in &mut out {
        *piece = round12(rest.hi) as f32;
        rest = rest - DoubleDouble::from(*piece as f64);
    }
    out
}

/// Whole cycles are kept modulo 2^24, where f32 integers are exact (`WHOLE_CYCLES`).
pub const WHOLE_CYCLES: f32 = 16_777_216.0;

/// The pattern offset times the frequency k as (whole cycles mod 2^24, part in [0, 1)),
/// computed in double-double on the CPU: at offset 1e5 and k 1.6e7 that is 1.6e12 cycles,
/// which an f32 product of the shader or an f64 frequency (1e-16 relative) could not keep
/// to a part of a cycle. The part is rounded to f32 once (2^-25 cycles at most).
pub fn reduce_offset(offset: f64, k: DoubleDouble) -> (i32, f32) {
    let t = k.mul_f64(offset);
    let whole = t.floor();
    let mut part = (t - whole).to_f64() as f32;
    let mut whole = whole.to_f64().rem_euclid(WHOLE_CYCLES as f64);
    if part >= 1.0 {
        // Rounded up to a full cycle.
        part = 0.0;
        whole = (whole + 1.0).rem_euclid(WHOLE_CYCLES as f64);
    }
    (whole as i32, part)
}

/// c plus v cycles, as the shader's `add_cycles`: (whole mod 2^24, part in [0, 1)).
fn add_cycles((whole_in, part): (i32, f32), v: f32) -> (i32, f32) {
    let whole = v.floor();
    let s = part + (v - whole);
    let carry = s.floor();
    let wrapped = whole - WHOLE_CYCLES * (whole / WHOLE_CYCLES).floor();
    (
        (whole_in + wrapped as i32 + carry as i32) & 0xff_ffff,
        s - carry,
    )
}

/// The sum of two phases in cycles, as the shader's `cycles_sum`.
fn cycles_sum(a: (i32, f32), b: (i32, f32)) -> (i32, f32) {
    let s = a.1 + b.1;
    let carry = s.floor();
    ((a.0 + b.0 + carry as i32) & 0xff_ffff, s - carry)
}

/// x k in cycles the way the shader computes it, in f32: the mirror of the WGSL
/// `cycles_split` (whole cycles mod 2^24, the part in [0, 1)), for property tests of the
/// f32 algorithm itself.
pub fn cycles_split(x: f32, k: [f32; 4]) -> (i32, f32) {
    let x_hi = top12(x);
    let x_lo = x - x_hi;
    let mut c = add_cycles((0, 0.0), x_hi * k[0]);
    c = add_cycles(c, x_hi * k[1]);
    c = add_cycles(c, x_lo * k[0]);
    c = add_cycles(c, x_hi * k[2]);
    c = add_cycles(c, x_lo * k[1]);
    add_cycles(c, x_hi * k[3] + x_lo * k[2] + x_lo * k[3])
}

/// (x + offset) k in cycles as the shader's `pattern_cycles` computes it: x reduced in f32
/// by `cycles_split`, the offset's reduction ([`reduce_offset`]) added.
pub fn pattern_cycles(x: f32, k: [f32; 4], offset: (i32, f32)) -> (i32, f32) {
    cycles_sum(cycles_split(x, k), offset)
}

/// The truth the reduction is held to: (x + offset) k in cycles as (whole cycles mod 2^24,
/// part in [0, 1)), in double-double, in one product, without the split into pieces or any
/// f32 step.
pub fn reference_cycles(x: f64, offset: f64, k: DoubleDouble) -> (f64, f64) {
    let t = (DoubleDouble::from(x) + DoubleDouble::from(offset)) * k;
    let whole = t.floor();
    (
        whole.to_f64().rem_euclid(WHOLE_CYCLES as f64),
        (t - whole).to_f64(),
    )
}

/// The phase at x + d from the phase c at x, as the shader's `cycles_moved`: d k added in
/// f32, k the frequency's pieces summed in f32 (`pattern_frequency`).
pub fn cycles_moved(c: (i32, f32), d: f32, k: [f32; 4]) -> (i32, f32) {
    let k32 = ((k[0] + k[1]) + k[2]) + k[3];
    add_cycles(c, d * k32)
}

/// The bound on the error of [`cycles_moved`]'s phase at x + d, in cycles, where the phase at
/// x is within [`phase_bound`]: the f32 frequency (its two roundings, 2 2^-24 of |d k|), the
/// product (2^-24 of it), and `add_cycles` (the `fract` of a product in (-1/2, 0) by 2^-25,
/// the sum by 2^-24).
pub fn moved_phase_bound(xk: f64, dk: f64) -> f64 {
    phase_bound(xk) + (3.0 * dk.abs() + 1.5 + 2f64.powi(-10)) * 2f64.powi(-24)
}

/// The bound on the reduced phase's error in cycles at |x k| cycles of the local coordinate
/// (the offset's own size does not enter): c 2^-24 + (1 + 2^-9) 2^-48 |x k|, c 2^-24 for the
/// f32 roundings of a part of a cycle:
/// - the `fract` of a partial product v in (-1/2, 0) is v + 1 rounded, by up to 2^-25; five
///   of the six can round (x_hi k_0 lies there only where |x k| is below about 1/2, and then
///   the sixth is below 2^-35);
/// - each addition of a part below 2 rounds by up to 2^-24: five in `cycles_split` (the
///   first, to zero, is exact) and one adding the offset's part;
/// - the offset's part is rounded to f32 once, by up to 2^-25;
///
/// c = 9 in all. From |x k| = 2^24 on, x_hi k_0 is a whole number (its `fract` is 0 and the
/// next addition exact) and |x_lo k_0| is 0 or over 1/2 (its `fract` exact): c = 7.5. 2^-10
/// more in c covers what is left (that sixth `fract`, the offset's double-double, subnormal
/// products). The frequency's pieces miss 2^-48 of k, 2^-48 |x k|, and the rounding of the
/// last, smallest partial products adds 2^-9 of that. docs/NUMERICS.md derives it term by term
/// and gives the measured errors; the tests below search for the worst case.
pub fn phase_bound(xk: f64) -> f64 {
    let x_k = xk.abs();
    let roundings = if x_k < 16_777_216.0 { 9.0 } else { 7.5 };
    (roundings + 2f64.powi(-10)) * 2f64.powi(-24) + (1.0 + 2f64.powi(-9)) * 2f64.powi(-48) * x_k
}

/// The phase error the reduction is held to at every accepted point, in cycles.
pub const PHASE_TOLERANCE: f64 = 1e-6;

/// The largest |x k| (cycles) accepted from a probe point: 2^27, where [`phase_bound`]
/// is 9.25e-7 cycles, inside [`PHASE_TOLERANCE`] (it would reach it at 1.55e8).
pub const MAX_PHASE_CYCLES: f64 = 134_217_728.0;

/// A coordinate whose phase is beyond [`MAX_PHASE_CYCLES`]; the message gives the limit.
#[derive(Debug, thiserror::Error)]
#[error(
    "{name} = {v:e} is beyond the phase precision: {cycles:.3e} cycles at {k:.3e} cycles per \
     unit; the most is 2^27 cycles (|{name}| <= {limit:.3e} here), where the phase error bound \
     reaches {bound:.1e} cycles",
    cycles = *.v as f64 * .k,
    limit = MAX_PHASE_CYCLES / .k,
    bound = phase_bound(MAX_PHASE_CYCLES)
)]
pub struct PhaseReachError {
    pub name: String,
    pub v: f32,
    pub k: f64,
}

/// Refuses a coordinate whose phase v k (k in cycles per unit) is beyond
/// [`MAX_PHASE_CYCLES`].
pub fn check_phase_reach(name: &str, v: f32, k: f64) -> Result<(), PhaseReachError> {
    if (v as f64 * k).abs() <= MAX_PHASE_CYCLES {
        return Ok(());
    }
    Err(PhaseReachError {
        name: name.to_string(),
        v,
        k,
    })
}

/// fract(x k) in [0, 1) the way the shader computes it: the part of `cycles_split`.
pub fn cycles_reduced(x: f32, k: [f32; 4]) -> f32 {
    cycles_split(x, k).1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::double_double::{two_prod, two_sum};

    fn shader(source: &str) -> CompiledShader {
        crate::shader::compile("w.wgsl", source).unwrap()
    }

    #[test]
    fn the_repeat_is_the_declared_frequency_snapped_to_whole_repeats() {
        let seed = shader(crate::DEFAULT_SHADER);
        let values = ParamValues::new();
        let open = Repeat::of(&seed, &values);
        // s_o 40, s_a = s_e = 1: 40 / tau repeats per unit along each axis, in double-double.
        let want = DoubleDouble::from(40.0) / DoubleDouble::TAU;
        for (k, t) in open.frequency.iter().zip([want, want]) {
            assert!(
                ((*k - t).to_f64()).abs() <= 1e-30 * t.to_f64(),
                "{k:?} {t:?}"
            );
        }
        assert_eq!(open.threads, [2, 2]);
        assert_eq!(open.roundness, Some(1.0));
        // Around a closed surface of 1.3 units along x (and open along y): a whole number.
        let wrap = 1.3;
        let closed = open.on_surface([Some(wrap), None]);
        let repeats = closed.frequency[0].to_f64() * wrap;
        assert_eq!(repeats, (open.frequency[0].to_f64() * wrap).round());
        assert_eq!(closed.frequency[1], open.frequency[1]);
        // A weave of another repeat snaps its own repeat (4 threads), not the seed's.
        let twill = crate::Pattern::named("twill_2_2").unwrap();
        let twill = shader(twill.source);
        let r = Repeat::of(&twill, &ParamValues::new()).on_surface([Some(wrap), Some(wrap)]);
        for k in r.frequency {
            let n = k.to_f64() * wrap;
            assert!((n - n.round()).abs() < 1e-12 && n >= 1.0, "{n}");
        }
        assert_eq!(r.threads, [4, 4]);
        assert_eq!(r.roundness, None);
        // At least one repeat, however coarse the weave.
        let tiny = open.on_surface([Some(1e-6), None]);
        assert!((tiny.frequency[0].to_f64() * 1e-6 - 1.0).abs() < 1e-12);
    }

    /// An exact sum of f64 values: Shewchuk's expansion, non-overlapping components,
    /// smallest first, each addition error-free (two-sum).
    struct Expansion {
        parts: [f64; 12],
        len: usize,
    }

    impl Expansion {
        fn new() -> Expansion {
            Expansion {
                parts: [0.0; 12],
                len: 0,
            }
        }

        fn add(&mut self, b: f64) {
            let mut q = b;
            let mut len = 0;
            for i in 0..self.len {
                let (s, e) = two_sum(q, self.parts[i]);
                if e != 0.0 {
                    self.parts[len] = e;
                    len += 1;
                }
                q = s;
            }
            if q != 0.0 {
                self.parts[len] = q;
                len += 1;
            }
            self.len = len;
        }

        /// The sum, rounded once (the components added smallest first).
        fn value(&self) -> f64 {
            self.parts[..self.len].iter().sum()
        }
    }

    /// `part` minus the exact (x + offset) k, modulo one cycle, in [-1/2, 1/2]. Each product
    /// of x (24 bits) or the offset (53) with k's high or low f64 is split exactly into two
    /// f64 (`two_prod`), each of those reduced exactly modulo 1 (v - round(v) is exact in f64),
    /// and they are summed exactly: the only rounding is the last, of the error itself to f64.
    fn exact_error(x: f32, offset: f64, k: DoubleDouble, part: f32) -> f64 {
        let mut sum = Expansion::new();
        sum.add(part as f64);
        for a in [x as f64, offset] {
            for b in [k.hi, k.lo] {
                let (p, e) = two_prod(a, b);
                for v in [p, e] {
                    sum.add(v.round() - v);
                }
            }
        }
        let whole = sum.value().round();
        sum.add(-whole);
        sum.value()
    }

    /// The seed weave's frequency along x, s_o / (2 pi s_a) in double-double, at s_o and s_a as
    /// the shader holds them.
    fn frequency(so: f32, sa: f32) -> DoubleDouble {
        DoubleDouble::from(so as f64) / DoubleDouble::TAU.mul_f64(sa as f64)
    }

    /// A point of the search: the weave's s_o and s_a, x and the pattern offset (all f32, as
    /// the renderer holds them).
    #[derive(Clone, Copy, Debug)]
    struct Case {
        so: f32,
        sa: f32,
        x: f32,
        offset: f32,
    }

    /// The case that broke the earlier bound, 6.5 2^-24 + (1 + 2^-9) 2^-48 |x k|, which took
    /// every `fract` as exact: x < 0, so x_hi k_1, x_lo k_0, x_hi k_2 and x_lo k_1 all lie in
    /// (-1/2, 0), and v + 1 rounds for each.
    const NEGATIVE_FRACTS: Case = Case {
        so: 1404.4899,
        sa: 0.1930231,
        x: -0.021964615,
        // 95582.734375 exactly.
        offset: 95_582.734,
    };

    /// The frequency's pieces and the offset's reduction for one (s_o, s_a, offset): what the
    /// renderer uploads.
    struct Uniforms {
        k: DoubleDouble,
        pieces: [f32; 4],
        offset: f64,
        reduced: (i32, f32),
    }

    impl Uniforms {
        fn new(so: f32, sa: f32, offset: f32) -> Uniforms {
            let k = frequency(so, sa);
            Uniforms {
                k,
                pieces: cycle_pieces(k),
                offset: offset as f64,
                reduced: reduce_offset(offset as f64, k),
            }
        }

        /// (the mirror's error, signed, the bound) at x, the bound checked.
        fn error(&self, x: f32) -> (f64, f64) {
            let part = pattern_cycles(x, self.pieces, self.reduced).1;
            let e = exact_error(x, self.offset, self.k, part);
            let bound = phase_bound(x as f64 * self.k.to_f64());
            assert!(
                e.abs() <= bound,
                "x={x:e} k={:?} offset={}: {e:e} > {bound:e}",
                self.k,
                self.offset
            );
            (e, bound)
        }
    }

    fn error_of(c: Case) -> (f64, f64) {
        Uniforms::new(c.so, c.sa, c.offset).error(c.x)
    }

    #[test]
    fn a_negative_partial_product_rounds_its_fract() {
        let (e, bound) = error_of(NEGATIVE_FRACTS);
        let k = frequency(NEGATIVE_FRACTS.so, NEGATIVE_FRACTS.sa);
        let xk = NEGATIVE_FRACTS.x as f64 * k.to_f64();
        let earlier = 6.5 * 2f64.powi(-24) + (1.0 + 2f64.powi(-9)) * 2f64.powi(-48) * xk.abs();
        assert!((e + 4.11251e-7).abs() < 1e-12, "{e:e}");
        assert!(
            e.abs() > 1.05 * earlier && e.abs() <= bound,
            "{e:e} {bound:e}"
        );
        // The double-double reference agrees with the exact error to its own precision.
        let c = NEGATIVE_FRACTS;
        let got = pattern_cycles(c.x, cycle_pieces(k), reduce_offset(c.offset as f64, k)).1;
        let want = reference_cycles(c.x as f64, c.offset as f64, k).1;
        assert!(
            (got as f64 - want - e).abs() < 2f64.powi(-52),
            "{}",
            got as f64 - want
        );
    }

    /// Steps from `v` towards 1 by `n` ulps (down from above 1, up from below).
    fn inwards(v: f32, n: u32) -> f32 {
        f32::from_bits(if v > 1.0 {
            v.to_bits() - n
        } else {
            v.to_bits() + n
        })
    }

    /// The worst x at frequency (s_o, s_a) with |x k| in `cycles`: of the 2 x 2048 values of
    /// x_hi in the binade of cycles.start / k (its sign and 11 free bits) with x_lo = 0, the
    /// one with the largest error, then of the 4096 values of x_lo with it, the one with the
    /// largest error of the same sign (every value checked against the bound). Returns (that
    /// error, signed, and x).
    fn worst_x(u: &Uniforms, cycles: std::ops::Range<f64>) -> (f64, f32) {
        let binade = ((cycles.start / u.k.to_f64()) as f32).to_bits() & 0x7f80_0000;
        let in_range = |x: f32| cycles.contains(&(x.abs() as f64 * u.k.to_f64()));
        let mut hi = (0.0f64, 0u32);
        for bits in 0..4096u32 {
            let x = binade | (bits & 0x800) << 20 | (bits & 0x7ff) << 12;
            let e = u.error(f32::from_bits(x)).0;
            if e.abs() > hi.0.abs() && in_range(f32::from_bits(x)) {
                hi = (e, x);
            }
        }
        let sign = hi.0.signum();
        let mut worst = (0.0f64, f32::from_bits(hi.1));
        for lo in 0..4096u32 {
            let x = f32::from_bits(hi.1 | lo);
            let e = u.error(x).0 * sign;
            if e > worst.0 && in_range(x) {
                worst = (e, x);
            }
        }
        (worst.0 * sign, worst.1)
    }

    /// The offset adds two roundings (its part to f32, and the sum): for the `n` worst of
    /// `cases`, of 4096 offsets stepping in from +-1e5 by ulps, the one that adds the most in
    /// the direction of the error. Returns (the error, its ratio to the bound, the case).
    fn with_the_worst_offset(cases: &mut [(f64, Case)], n: usize) -> (f64, f64, Case) {
        cases.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
        let mut best = (0.0f64, 0.0f64, cases[0].1);
        for &(e, c) in cases.iter().take(n) {
            let sign = e.signum();
            for j in 0..4096u32 {
                let end = if j % 2 == 0 { 1.0 } else { -1.0 };
                let c = Case {
                    offset: end * inwards(1e5, j / 2),
                    ..c
                };
                let (e, bound) = error_of(c);
                if e * sign / bound > best.1 {
                    best = (e, e * sign / bound, c);
                }
            }
        }
        best
    }

    /// A sample of a footprint or a layer of the march at x + d takes the phase at x moved by d
    /// k (`cycles_moved`): within [`moved_phase_bound`] at every frequency corner, |x k| from 4
    /// to 2^26 cycles and d from a hundredth of a repeat to 400 repeats, either sign, each
    /// stepped by ulps. Reduced again from the f32 sum x + d instead, the phase carries that
    /// sum's rounding: at |x k| = 2^20 cycles and more, over a hundred times the bound.
    #[test]
    fn a_moved_phase_keeps_the_centres_precision() {
        let mut worst: f64 = 0.0;
        let mut again_worst: f64 = 0.0;
        for (so, sa) in [
            (1e-3f32, 1e-3f32),
            (1e-3, 1e3),
            (1e5, 1e-3),
            (1e5, 1e3),
            (40.0, 1.0),
        ] {
            let u = Uniforms::new(so, sa, 0.0);
            let k = u.k.to_f64();
            for xk in [4.0, 300.0, 4096.0, 1048576.0, 16777216.0, 67108864.0] {
                for sign in [1.0, -1.0] {
                    for step in 0..8u32 {
                        let x = inwards((sign * xk / k) as f32, 5 * step);
                        let centre = pattern_cycles(x, u.pieces, (0, 0.0));
                        for dk in [0.01, 0.37, 1.0, 2.6, 5.2, 400.0] {
                            for d_sign in [1.0, -1.0] {
                                let d = inwards((d_sign * dk / k) as f32, step);
                                let moved = cycles_moved(centre, d, u.pieces).1;
                                let e = exact_error(x, d as f64, u.k, moved);
                                let bound = moved_phase_bound(x as f64 * k, d as f64 * k);
                                assert!(
                                    e.abs() <= bound,
                                    "x={x:e} d={d:e} k={k:e}: {e:e} > {bound:e}"
                                );
                                worst = worst.max(e.abs() / bound);
                                if xk >= 1048576.0 {
                                    let again = pattern_cycles(x + d, u.pieces, (0, 0.0)).1;
                                    let e = exact_error(x, d as f64, u.k, again);
                                    again_worst = again_worst.max(e.abs() / bound);
                                }
                            }
                        }
                    }
                }
            }
        }
        eprintln!("moved: {worst:.3} of the bound at worst; reduced again: {again_worst:.1}x it");
        assert!(again_worst > 100.0, "{again_worst}");
    }

    #[test]
    fn phase_bound_holds_and_is_reached_in_an_adversarial_search() {
        let start = std::time::Instant::now();
        // Frequencies near the four corners of s_o in [1e-3, 1e5] and s_a in [1e-3, 1e3],
        // stepping inwards by a few ulps, where k_1 and k_2 are positive: then for x < 0 the
        // partial products x_hi k_0..2 and x_lo k_0..1 are all negative, and so may round in
        // their `fract`. At |x k| from 2^2 to 2^12 (five `fract`s may round there; the worst
        // cases found are there), and from 2^24 to 2^27 (the bound's second regime).
        let mut small = Vec::new();
        let mut large = Vec::new();
        for (so, sa) in [(1e-3f32, 1e-3f32), (1e-3, 1e3), (1e5, 1e-3), (1e5, 1e3)] {
            for i in 0..130u32 {
                let (so, sa) = (inwards(so, 7 * i), inwards(sa, 3 * i));
                let u = Uniforms::new(so, sa, 0.0);
                if u.pieces[1] <= 0.0 || u.pieces[2] <= 0.0 {
                    continue;
                }
                let cycles = 2f64.powi(2 + (i % 10) as i32);
                let (e, x) = worst_x(&u, cycles..2.0 * cycles);
                small.push((
                    e,
                    Case {
                        so,
                        sa,
                        x,
                        offset: 0.0,
                    },
                ));
                if i % 4 == 0 {
                    let cycles = 2f64.powi(24 + (i / 4 % 3) as i32);
                    let (e, x) = worst_x(&u, cycles..MAX_PHASE_CYCLES);
                    large.push((
                        e,
                        Case {
                            so,
                            sa,
                            x,
                            offset: 0.0,
                        },
                    ));
                }
            }
        }
        let (e, ratio, case) = with_the_worst_offset(&mut small, 8);
        let (large_e, large_ratio, large_case) = with_the_worst_offset(&mut large, 2);
        let named = error_of(NEGATIVE_FRACTS).0;
        eprintln!(
            "worst below 2^24 cycles: {e:.3e} ({:.2} 2^-24), {ratio:.3} of the bound, at {case:?} \
             (x k = {:.3e}); from 2^24 on: {large_e:.3e}, {large_ratio:.3} of the bound, at \
             {large_case:?} (x k = {:.3e}); the named case: {named:.3e}; {} frequencies, {:.1} s",
            e / 2f64.powi(-24),
            case.x as f64 * frequency(case.so, case.sa).to_f64(),
            large_case.x as f64 * frequency(large_case.so, large_case.sa).to_f64(),
            small.len(),
            start.elapsed().as_secs_f64()
        );
        assert!(e.abs() >= named.abs(), "{e:e} < {named:e}");
        // The bound is reached within 1.25 below 2^24 cycles, and within 2 from there on.
        assert!(ratio >= 0.8, "the search reaches only {ratio} of the bound");
        assert!(
            large_ratio >= 0.5,
            "from 2^24 on only {large_ratio} of the bound"
        );
    }
}
