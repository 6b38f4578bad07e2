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

/// The bound on the reduced phase's error in cycles at |x k| cycles of the local
/// coordinate (the offset's own size does not enter): six f32 roundings of a part below 2
/// (2^-24 each: five in `cycles_split`, one adding the offset), the offset's part rounded
/// to f32 (2^-25), and the frequency's pieces, 2^-48 relative, times |x k|, with 2^-9 of
/// that for the rounding of the last, smallest partial products. docs/NUMERICS.md derives
/// it and gives the measured errors.
pub fn phase_bound(xk: f64) -> f64 {
    6.5 * 2f64.powi(-24) + (1.0 + 2f64.powi(-9)) * 2f64.powi(-48) * xk.abs()
}

/// The phase error the reduction is held to at every accepted point, in cycles.
pub const PHASE_TOLERANCE: f64 = 1e-6;

/// The largest |x k| (cycles) accepted from a probe point: 2^27, where [`phase_bound`]
/// is 8.65e-7 cycles, inside [`PHASE_TOLERANCE`] (it would reach it at 1.7e8).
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
}
