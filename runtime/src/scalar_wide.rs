//! `Scalar` for the SIMD lanes of `wide`: `f64x4` and `f64x8`, one parameter set or state per lane.
//!
//! Arithmetic, `sqrt`, `abs`, `min`, `max` and `select_lt` use `wide`'s lane-wise instructions, which are
//! IEEE-exact like their `f64` counterparts. The transcendental functions (`sin`, `cos`, `tan`, `atan2`,
//! `exp`, `ln`, `powf`) call `libm` once per lane instead of `wide`'s polynomial approximations, so that
//! every lane of a batch is bit-for-bit the run that `f64` would make with the same inputs. A batch of
//! Monte-Carlo runs can then be checked against single runs exactly; the price is that these functions
//! are not vectorised.

use crate::scalar::Scalar;
use wide::{f64x4, f64x8};

macro_rules! lanewise {
    ($self:ident, $n:literal, |$x:ident| $body:expr) => {{
        let a = $self.to_array();
        let mut out = [0.0f64; $n];
        for (o, &$x) in out.iter_mut().zip(a.iter()) {
            *o = $body;
        }
        Self::from(out)
    }};
}

macro_rules! impl_scalar_wide {
    ($ty:ident, $n:literal) => {
        impl Scalar for $ty {
            const LANES: usize = $n;

            #[inline(always)]
            fn splat(value: f64) -> Self {
                $ty::splat(value)
            }
            #[inline(always)]
            fn from_lanes(values: &[f64]) -> Self {
                Self::from(crate::scalar::nan_padded::<$n>(values))
            }
            /// Lane `index`; an index past the last lane gives NaN rather than a panic.
            #[inline(always)]
            fn lane(self, index: usize) -> f64 {
                self.as_array().get(index).copied().unwrap_or(f64::NAN)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $ty::sqrt(self)
            }
            #[inline(always)]
            fn recip(self) -> Self {
                $ty::ONE / self
            }
            #[inline(always)]
            fn sin(self) -> Self {
                lanewise!(self, $n, |x| libm::sin(x))
            }
            #[inline(always)]
            fn cos(self) -> Self {
                lanewise!(self, $n, |x| libm::cos(x))
            }
            #[inline(always)]
            fn sin_cos(self) -> (Self, Self) {
                let a = self.to_array();
                let mut s = [0.0f64; $n];
                let mut c = [0.0f64; $n];
                for i in 0..$n {
                    (s[i], c[i]) = libm::sincos(a[i]);
                }
                (Self::from(s), Self::from(c))
            }
            #[inline(always)]
            fn tan(self) -> Self {
                lanewise!(self, $n, |x| libm::tan(x))
            }
            #[inline(always)]
            fn atan2(self, x: Self) -> Self {
                let y = self.to_array();
                let x = x.to_array();
                let mut out = [0.0f64; $n];
                for i in 0..$n {
                    out[i] = libm::atan2(y[i], x[i]);
                }
                Self::from(out)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                lanewise!(self, $n, |x| libm::exp(x))
            }
            #[inline(always)]
            fn ln(self) -> Self {
                lanewise!(self, $n, |x| libm::log(x))
            }
            #[inline(always)]
            fn powf(self, exponent: f64) -> Self {
                lanewise!(self, $n, |x| libm::pow(x, exponent))
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $ty::abs(self)
            }
            /// Lane-wise minimum; like `libm::fmin`, a NaN in one operand gives the other operand.
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                $ty::min(self, other)
            }
            /// Lane-wise maximum; like `libm::fmax`, a NaN in one operand gives the other operand.
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                $ty::max(self, other)
            }
            #[inline(always)]
            fn select_lt(self, other: Self, if_true: Self, if_false: Self) -> Self {
                self.simd_lt(other).select(if_true, if_false)
            }
            #[inline(always)]
            fn all_finite(self) -> bool {
                self.is_finite().all()
            }
        }
    };
}

impl_scalar_wide!(f64x4, 4);
impl_scalar_wide!(f64x8, 8);

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Arguments that cover signs, zero, tiny and large magnitudes and the special values.
    const VALUES: [f64; 16] = [
        0.0,
        -0.0,
        0.5,
        -0.5,
        1.0,
        -2.75,
        core::f64::consts::PI,
        1e-300,
        -1e-12,
        7.25e8,
        -123.456,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        core::f64::consts::SQRT_2,
        1e300,
    ];

    /// Equal as numbers, or both NaN. The lane-wise operations are the same IEEE operations (or the
    /// same libm calls) as the `f64` ones, so no tolerance is needed.
    fn same(a: f64, b: f64) -> bool {
        a == b || (a.is_nan() && b.is_nan())
    }

    fn check_unary<T: Scalar>(
        name: &str,
        make: impl Fn(&[f64]) -> T,
        op_lanes: impl Fn(T) -> T,
        op_f64: impl Fn(f64) -> f64,
    ) {
        for start in 0..VALUES.len() {
            let args: Vec<f64> = (0..T::LANES).map(|i| VALUES[(start + i) % VALUES.len()]).collect();
            let r = op_lanes(make(&args));
            for (lane, &a) in args.iter().enumerate() {
                let expected = op_f64(a);
                let got = r.lane(lane);
                assert!(same(got, expected), "{name}({a}) lane {lane}: {got} != {expected}");
            }
        }
    }

    fn check_binary<T: Scalar>(
        name: &str,
        make: impl Fn(&[f64]) -> T,
        op_lanes: impl Fn(T, T) -> T,
        op_f64: impl Fn(f64, f64) -> f64,
    ) {
        for shift in 1..VALUES.len() {
            for start in 0..VALUES.len() {
                let a: Vec<f64> = (0..T::LANES).map(|i| VALUES[(start + i) % VALUES.len()]).collect();
                let b: Vec<f64> = (0..T::LANES).map(|i| VALUES[(start + shift + i) % VALUES.len()]).collect();
                let r = op_lanes(make(&a), make(&b));
                for lane in 0..T::LANES {
                    let expected = op_f64(a[lane], b[lane]);
                    let got = r.lane(lane);
                    assert!(same(got, expected), "{name}({}, {}) lane {lane}: {got} != {expected}", a[lane], b[lane]);
                }
            }
        }
    }

    /// Checks every operation of `T` against `f64` lane by lane (used by the other lane types too).
    pub(crate) fn check_all<T: Scalar>(make: impl Fn(&[f64]) -> T + Copy) {
        check_unary("sqrt", make, T::sqrt, f64::sqrt);
        check_unary("recip", make, T::recip, <f64 as Scalar>::recip);
        check_unary("sin", make, T::sin, <f64 as Scalar>::sin);
        check_unary("cos", make, T::cos, <f64 as Scalar>::cos);
        check_unary("sin_cos.0", make, |x| x.sin_cos().0, |x| Scalar::sin_cos(x).0);
        check_unary("sin_cos.1", make, |x| x.sin_cos().1, |x| Scalar::sin_cos(x).1);
        check_unary("tan", make, T::tan, <f64 as Scalar>::tan);
        check_unary("exp", make, T::exp, <f64 as Scalar>::exp);
        check_unary("ln", make, T::ln, <f64 as Scalar>::ln);
        check_unary("powf", make, |x| x.powf(1.7), |x| Scalar::powf(x, 1.7));
        check_unary("powf-int", make, |x| x.powf(-3.0), |x| Scalar::powf(x, -3.0));
        check_unary("abs", make, T::abs, <f64 as Scalar>::abs);
        check_unary("neg", make, |x| -x, |x| -x);
        check_binary("atan2", make, T::atan2, <f64 as Scalar>::atan2);
        check_binary("min", make, T::min, <f64 as Scalar>::min);
        check_binary("max", make, T::max, <f64 as Scalar>::max);
        check_binary("add", make, |a, b| a + b, |a, b| a + b);
        check_binary("sub", make, |a, b| a - b, |a, b| a - b);
        check_binary("mul", make, |a, b| a * b, |a, b| a * b);
        check_binary("div", make, |a, b| a / b, |a, b| a / b);
        check_binary(
            "add_assign",
            make,
            |mut a, b| {
                a += b;
                a
            },
            |a, b| a + b,
        );
        check_binary(
            "sub_assign",
            make,
            |mut a, b| {
                a -= b;
                a
            },
            |a, b| a - b,
        );
        check_binary(
            "mul_assign",
            make,
            |mut a, b| {
                a *= b;
                a
            },
            |a, b| a * b,
        );
        check_binary(
            "div_assign",
            make,
            |mut a, b| {
                a /= b;
                a
            },
            |a, b| a / b,
        );
        // select_lt: lane-wise `a < b ? a + 1 : b - 1`, which distinguishes both branches.
        check_binary(
            "select_lt",
            make,
            |a, b| a.select_lt(b, a + T::splat(1.0), b - T::splat(1.0)),
            |a, b| a.select_lt(b, a + 1.0, b - 1.0),
        );
        for v in VALUES {
            let s = T::splat(v);
            for lane in 0..T::LANES {
                assert!(same(s.lane(lane), v), "splat({v}) lane {lane}");
            }
        }
        assert!(T::splat(1.0).lane(T::LANES).is_nan(), "out-of-range lane is NaN");
        // from_lanes: lane i is values[i]; missing lanes are NaN, extra values are ignored.
        let values: Vec<f64> = (0..T::LANES + 1).map(|i| VALUES[(3 + i) % VALUES.len()]).collect();
        let x = T::from_lanes(&values);
        for lane in 0..T::LANES {
            assert!(same(x.lane(lane), values[lane]), "from_lanes lane {lane}");
            assert!(same(make(&values).lane(lane), x.lane(lane)), "from_lanes agrees with new, lane {lane}");
        }
        let short = T::from_lanes(&values[..T::LANES - 1]);
        assert!(short.lane(T::LANES - 1).is_nan(), "a missing lane is NaN");
        // all_finite: true only when every lane is finite.
        for start in 0..VALUES.len() {
            let args: Vec<f64> = (0..T::LANES).map(|i| VALUES[(start + i) % VALUES.len()]).collect();
            let expected = args.iter().all(|a| a.is_finite());
            assert_eq!(make(&args).all_finite(), expected, "all_finite({args:?})");
        }
        // any_lt / all_lt: the lane-wise `<` (false where either is NaN), reduced by any / all.
        for shift in 0..VALUES.len() {
            for start in 0..VALUES.len() {
                let a: Vec<f64> = (0..T::LANES).map(|i| VALUES[(start + i) % VALUES.len()]).collect();
                let b: Vec<f64> = (0..T::LANES).map(|i| VALUES[(start + shift + 2 * i) % VALUES.len()]).collect();
                let lt: Vec<bool> = a.iter().zip(&b).map(|(x, y)| x < y).collect();
                assert_eq!(make(&a).any_lt(make(&b)), lt.iter().any(|&l| l), "any_lt({a:?}, {b:?})");
                assert_eq!(make(&a).all_lt(make(&b)), lt.iter().all(|&l| l), "all_lt({a:?}, {b:?})");
            }
        }
    }

    #[test]
    fn f64x4_matches_f64_in_every_lane() {
        check_all(|a: &[f64]| f64x4::from([a[0], a[1], a[2], a[3]]));
    }

    #[test]
    fn f64x8_matches_f64_in_every_lane() {
        check_all(|a: &[f64]| f64x8::from([a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]]));
    }

    #[test]
    fn status_helpers_see_a_single_bad_lane() {
        use crate::model::Status;
        let x = f64x4::from([1.0, 2.0, f64::NAN, 4.0]);
        assert_eq!(Status::finite(&[x]), Status::NON_FINITE);
        assert_eq!(Status::finite(&[f64x4::splat(3.0)]), Status::OK);
        let pivot = f64x4::from([1.0, -1.0, 1e-14, 2.0]);
        assert_eq!(Status::pivot(pivot, 1e-12), Status::SINGULAR);
        assert_eq!(Status::pivot(f64x4::splat(0.5), 1e-12), Status::OK);
    }
}
