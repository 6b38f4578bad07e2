//! Double-double arithmetic: a number as the unevaluated sum `hi + lo` of two f64 with
//! |lo| <= ulp(hi) / 2, about 106 significant bits (Dekker 1971; Hida, Li and Bailey 2001,
//! the QD library, whose algorithms these are). The CPU half of the phase reduction uses it
//! where f64 alone would lose part of a cycle: a 1e12-cycle offset times a frequency known to
//! 1e-16 relative is off by 1e-4 cycles.

use std::ops::{Add, Div, Mul, Neg, Sub};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DoubleDouble {
    pub hi: f64,
    pub lo: f64,
}

/// s + e = a + b exactly, s = fl(a + b) (Knuth's two-sum).
pub fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let b_virtual = s - a;
    let e = (a - (s - b_virtual)) + (b - b_virtual);
    (s, e)
}

/// two-sum for |a| >= |b| (or a = 0): three operations instead of six.
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

/// p + e = a b exactly (barring overflow and underflow), p = fl(a b): one fma.
pub fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

impl DoubleDouble {
    /// 2 pi to 106 bits: TAU plus the part f64 rounds away (QD's `_2pi`; the test checks it
    /// against libm's sin(TAU) = -lo).
    pub const TAU: DoubleDouble = DoubleDouble {
        hi: std::f64::consts::TAU,
        lo: 2.449_293_598_294_706_4e-16,
    };

    fn renormalized(hi: f64, lo: f64) -> DoubleDouble {
        let (hi, lo) = quick_two_sum(hi, lo);
        DoubleDouble { hi, lo }
    }

    /// The nearest f64.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    pub fn floor(self) -> DoubleDouble {
        let hi = self.hi.floor();
        if hi != self.hi {
            // hi is not an integer, so |lo| < ulp(hi) / 2 cannot reach the next one.
            return DoubleDouble { hi, lo: 0.0 };
        }
        DoubleDouble::renormalized(hi, self.lo.floor())
    }

    pub fn mul_f64(self, b: f64) -> DoubleDouble {
        let (p, e) = two_prod(self.hi, b);
        DoubleDouble::renormalized(p, e + self.lo * b)
    }
}

impl From<f64> for DoubleDouble {
    fn from(hi: f64) -> Self {
        DoubleDouble { hi, lo: 0.0 }
    }
}

impl Neg for DoubleDouble {
    type Output = DoubleDouble;
    fn neg(self) -> DoubleDouble {
        DoubleDouble {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Add for DoubleDouble {
    type Output = DoubleDouble;
    /// QD's accurate addition: relative error about 2^-106 even under cancellation.
    fn add(self, b: DoubleDouble) -> DoubleDouble {
        let (s, e) = two_sum(self.hi, b.hi);
        let (t, f) = two_sum(self.lo, b.lo);
        let (s, e) = quick_two_sum(s, e + t);
        DoubleDouble::renormalized(s, e + f)
    }
}

impl Sub for DoubleDouble {
    type Output = DoubleDouble;
    fn sub(self, b: DoubleDouble) -> DoubleDouble {
        self + -b
    }
}

impl Mul for DoubleDouble {
    type Output = DoubleDouble;
    fn mul(self, b: DoubleDouble) -> DoubleDouble {
        let (p, e) = two_prod(self.hi, b.hi);
        DoubleDouble::renormalized(p, e + (self.hi * b.lo + self.lo * b.hi))
    }
}

impl Div for DoubleDouble {
    type Output = DoubleDouble;
    /// Long division in three f64 quotient digits, each from the exact-enough remainder.
    fn div(self, b: DoubleDouble) -> DoubleDouble {
        let q1 = self.hi / b.hi;
        let r = self - b.mul_f64(q1);
        let q2 = r.hi / b.hi;
        let r = r - b.mul_f64(q2);
        let q3 = r.hi / b.hi;
        let (q1, q2) = quick_two_sum(q1, q2);
        DoubleDouble { hi: q1, lo: q2 } + DoubleDouble::from(q3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// An integer times 2^exponent with the integer odd (or zero): one form for each value.
    fn canonical((mut m, mut e): (i128, i32)) -> (i128, i32) {
        if m == 0 {
            return (0, 0);
        }
        while m % 2 == 0 {
            m /= 2;
            e += 1;
        }
        (m, e)
    }

    /// An f64 (normal) as an exact odd integer times 2^exponent.
    fn exact(v: f64) -> (i128, i32) {
        if v == 0.0 {
            return (0, 0);
        }
        let bits = v.to_bits();
        let exp = ((bits >> 52) & 0x7ff) as i32;
        let mantissa = (bits & ((1 << 52) - 1)) | (1 << 52);
        let m = if v < 0.0 {
            -(mantissa as i128)
        } else {
            mantissa as i128
        };
        canonical((m, exp - 1075))
    }

    /// a + b exactly as an integer times 2^e, where the exponents are close enough for i128.
    fn exact_sum(a: f64, b: f64) -> (i128, i32) {
        if a == 0.0 || b == 0.0 {
            return exact(a + b);
        }
        let ((ma, ea), (mb, eb)) = (exact(a), exact(b));
        let e = ea.min(eb);
        (ma * (1i128 << (ea - e)) + mb * (1i128 << (eb - e)), e)
    }

    fn random_f64(rng: &mut impl Rng) -> f64 {
        let sign = if rng.random() { 1.0 } else { -1.0 };
        sign * rng.random_range(1.0..2.0) * 2f64.powi(rng.random_range(-30..30))
    }

    #[test]
    fn two_prod_is_exact() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        for _ in 0..10_000 {
            let (a, b) = (random_f64(&mut rng), random_f64(&mut rng));
            let (p, e) = two_prod(a, b);
            let ((ma, ea), (mb, eb)) = (exact(a), exact(b));
            // 53 x 53 bits fit in i128: the product of two odd integers, exactly.
            let want = canonical((ma * mb, ea + eb));
            assert_eq!(canonical(exact_sum(p, e)), want, "{a} * {b}");
        }
    }

    #[test]
    fn two_sum_is_exact() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        for _ in 0..10_000 {
            let a = random_f64(&mut rng);
            let b = -a * rng.random_range(1e-3..1e8);
            let (s, e) = two_sum(a, b);
            assert_eq!(s, a + b);
            assert_eq!(
                canonical(exact_sum(s, e)),
                canonical(exact_sum(a, b)),
                "{a} + {b}"
            );
        }
    }

    #[test]
    fn tau_carries_the_bits_f64_rounds_away() {
        // sin(2 pi - d) = -d for the small d = 2 pi - TAU = TAU.lo; libm's sin is accurate to
        // an ulp of its result here, independently of this constant.
        let d = -std::f64::consts::TAU.sin();
        assert!((d - DoubleDouble::TAU.lo).abs() <= 1e-31, "{d:e}");
        // And 2 pi = 4 (pi / 2) with pi / 2 from FRAC_PI_2 and its own tail, cos(FRAC_PI_2).
        let half_pi_tail = std::f64::consts::FRAC_PI_2.cos();
        let tau = DoubleDouble {
            hi: 4.0 * std::f64::consts::FRAC_PI_2,
            lo: 4.0 * half_pi_tail,
        };
        assert!((tau - DoubleDouble::TAU).to_f64().abs() <= 1e-30);
    }

    /// |x - y| relative to |y|, x and y as double-doubles.
    fn relative(x: DoubleDouble, y: DoubleDouble) -> f64 {
        ((x - y).to_f64() / y.to_f64()).abs()
    }

    #[test]
    fn arithmetic_keeps_about_104_bits() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let dd = |rng: &mut rand::rngs::StdRng| {
            let hi = random_f64(rng);
            DoubleDouble::renormalized(hi, hi * rng.random_range(-1.0..1.0) * 2f64.powi(-53))
        };
        let tol = 2f64.powi(-102);
        for _ in 0..10_000 {
            let (a, b) = (dd(&mut rng), dd(&mut rng));
            // Each checked against an identity in another operation: (a / b) b = a,
            // (a b) / b = a, (a + b) - b = a (relative to the larger operand there).
            assert!(relative((a / b) * b, a) <= 2.0 * tol, "{a:?} / {b:?}");
            assert!(relative((a * b) / b, a) <= 2.0 * tol, "{a:?} * {b:?}");
            let scale = a.hi.abs().max(b.hi.abs());
            assert!((((a + b) - b) - a).to_f64().abs() <= 2.0 * tol * scale);
            assert!(a.floor().to_f64() <= a.to_f64() && (a - a.floor()).to_f64() < 1.0);
        }
        // A quotient known exactly: 1 / 3 to 106 bits.
        let third = DoubleDouble::from(1.0) / DoubleDouble::from(3.0);
        assert!(
            (third.mul_f64(3.0) - DoubleDouble::from(1.0))
                .to_f64()
                .abs()
                <= 2.0 * tol
        );
        assert!(third.lo != 0.0);
    }

    #[test]
    fn floor_sees_the_low_part() {
        let just_below = DoubleDouble {
            hi: 4.0,
            lo: -1e-20,
        };
        assert_eq!(just_below.floor().to_f64(), 3.0);
        let just_above = DoubleDouble { hi: 4.0, lo: 1e-20 };
        assert_eq!(just_above.floor().to_f64(), 4.0);
        assert_eq!(DoubleDouble { hi: -2.5, lo: 0.0 }.floor().to_f64(), -3.0);
    }
}
