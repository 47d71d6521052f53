//! The lanes as AVX registers (x86-64): a [`Lanes4`] is one `__m256d`, a [`Lanes8`] two.
//!
//! The arithmetic is AVX intrinsics, which need a CPU with AVX. The types keep that as an invariant:
//! every value is made by [`Lanes4::from_array`] (or from other values), which checks the CPU first,
//! so an operation on a value runs only where its instructions exist. Always inlined into a function
//! compiled for AVX2 or AVX-512 (the batch's copies), each operation is one instruction there; in
//! code compiled for the baseline it stays a call, which is correct but slow, so the registry uses
//! these types only on the AVX paths and with emitted solvers, whose evaluations the batch compiles
//! for AVX2 (`batch::kernel`).
// The intrinsics are `unsafe` only because they need AVX; see the invariant above.
#![allow(unsafe_code)]

use core::arch::x86_64::{
    __m256d, _CMP_LT_OQ, _CMP_UNORD_Q, _mm256_add_pd, _mm256_andnot_pd, _mm256_blendv_pd, _mm256_cmp_pd, _mm256_div_pd,
    _mm256_movemask_pd, _mm256_mul_pd, _mm256_or_pd, _mm256_sqrt_pd, _mm256_sub_pd, _mm256_xor_pd,
};
use core::fmt;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};
use core::sync::atomic::{AtomicBool, Ordering};

use crate::scalar::{Scalar, nan_padded};

/// Four `f64` lanes in one AVX register. Creating one panics on a CPU without AVX.
#[derive(Clone, Copy)]
#[repr(transparent)]
pub struct Lanes4(__m256d);

/// Eight `f64` lanes: two [`Lanes4`], lanes 0-3 and 4-7, computed side by side (two independent
/// instruction chains, which hides the latency of each).
#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
pub struct Lanes8(Lanes4, Lanes4);

/// Set once the CPU is known to have AVX. A relaxed load of one byte is the whole check (about a
/// third of the instructions of `is_x86_feature_detected!`); a stale `false` only sends a thread to
/// the detection once more. Emitted solvers make their constants with `splat_like`, which needs no
/// check: a load and a branch per constant kept the compiler from treating them as constants.
static HAS_AVX: AtomicBool = AtomicBool::new(false);

/// Panics unless the CPU has AVX: checked before any value exists.
#[inline(always)]
fn require_avx() {
    if !HAS_AVX.load(Ordering::Relaxed) {
        detect_avx()
    }
}

#[cold]
#[inline(never)]
fn detect_avx() {
    if !std::arch::is_x86_feature_detected!("avx") {
        panic!("Lanes4 and Lanes8 need a CPU with AVX; this one has not (use wide's f64x4 or f64x8 instead)")
    }
    HAS_AVX.store(true, Ordering::Relaxed);
}

impl Lanes4 {
    /// The lanes `values`.
    #[inline(always)]
    pub fn from_array(values: [f64; 4]) -> Self {
        require_avx();
        Self::wrap(values)
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; 4] {
        // SAFETY: `__m256d` and `[f64; 4]` are 32 bytes of plain data; every bit pattern is valid.
        unsafe { core::mem::transmute::<__m256d, [f64; 4]>(self.0) }
    }

    /// `values` as a value, without the CPU check: only for values computed from existing ones.
    #[inline(always)]
    fn wrap(values: [f64; 4]) -> Self {
        // SAFETY: as in `to_array`.
        Self(unsafe { core::mem::transmute::<[f64; 4], __m256d>(values) })
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let [a, b, c, d] = self.to_array();
        Self::wrap([f(a), f(b), f(c), f(d)])
    }

    #[inline(always)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let ([a, b, c, d], [e, g, h, i]) = (self.to_array(), other.to_array());
        Self::wrap([f(a, e), f(b, g), f(c, h), f(d, i)])
    }

    /// Every lane `value`, from a value that exists (so the CPU has AVX).
    #[inline(always)]
    fn same(value: f64) -> Self {
        Self::wrap([value; 4])
    }
}

impl Default for Lanes4 {
    #[inline(always)]
    fn default() -> Self {
        Self::from_array([0.0; 4])
    }
}

impl fmt::Debug for Lanes4 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("Lanes4").field(&self.to_array()).finish()
    }
}

impl fmt::Debug for Lanes8 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ([a, b, c, d], [e, g, h, i]) = (self.0.to_array(), self.1.to_array());
        f.debug_tuple("Lanes8").field(&[a, b, c, d, e, g, h, i]).finish()
    }
}

impl PartialEq for Lanes4 {
    fn eq(&self, other: &Self) -> bool {
        self.to_array() == other.to_array()
    }
}

impl PartialEq for Lanes8 {
    fn eq(&self, other: &Self) -> bool {
        self.0 == other.0 && self.1 == other.1
    }
}

/// One AVX instruction on two values. SAFETY of every use: a `Lanes4` exists only when the CPU has
/// AVX (module documentation).
macro_rules! avx {
    ($f:ident($($x:expr),+)) => {
        // SAFETY: a `Lanes4` exists, so the CPU has AVX.
        Lanes4(unsafe { $f($($x.0),+) })
    };
}

macro_rules! binary_op {
    ($trait:ident, $method:ident, $assign_trait:ident, $assign:ident, $intrinsic:ident) => {
        impl $trait for Lanes4 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                avx!($intrinsic(self, rhs))
            }
        }
        impl $assign_trait for Lanes4 {
            #[inline(always)]
            fn $assign(&mut self, rhs: Self) {
                *self = avx!($intrinsic(*self, rhs));
            }
        }
        impl $trait for Lanes8 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                Lanes8(self.0.$method(rhs.0), self.1.$method(rhs.1))
            }
        }
        impl $assign_trait for Lanes8 {
            #[inline(always)]
            fn $assign(&mut self, rhs: Self) {
                *self = Lanes8(self.0.$method(rhs.0), self.1.$method(rhs.1));
            }
        }
    };
}

binary_op!(Add, add, AddAssign, add_assign, _mm256_add_pd);
binary_op!(Sub, sub, SubAssign, sub_assign, _mm256_sub_pd);
binary_op!(Mul, mul, MulAssign, mul_assign, _mm256_mul_pd);
binary_op!(Div, div, DivAssign, div_assign, _mm256_div_pd);

impl Neg for Lanes4 {
    type Output = Self;
    /// The sign bit flipped, as `f64`'s negation does (NaNs included).
    #[inline(always)]
    fn neg(self) -> Self {
        avx!(_mm256_xor_pd(self, Self::same(-0.0)))
    }
}

impl Neg for Lanes8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes8(-self.0, -self.1)
    }
}

/// Lanes where `a < b` (ordered: false where either is NaN), all ones or all zeros.
#[inline(always)]
fn less(a: Lanes4, b: Lanes4) -> Lanes4 {
    // SAFETY: a `Lanes4` exists, so the CPU has AVX.
    Lanes4(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(a.0, b.0) })
}

/// Lanes where `a` is NaN, all ones or all zeros.
#[inline(always)]
fn nan(a: Lanes4) -> Lanes4 {
    // SAFETY: a `Lanes4` exists, so the CPU has AVX.
    Lanes4(unsafe { _mm256_cmp_pd::<_CMP_UNORD_Q>(a.0, a.0) })
}

/// `if_true` where `mask` is set, else `if_false`.
#[inline(always)]
fn blend(mask: Lanes4, if_true: Lanes4, if_false: Lanes4) -> Lanes4 {
    avx!(_mm256_blendv_pd(if_false, if_true, mask))
}

impl Scalar for Lanes4 {
    const LANES: usize = 4;
    const WIDENS: bool = true;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        Self::from_array([value; 4])
    }
    /// Without the CPU check: `like` exists, so the CPU has AVX.
    #[inline(always)]
    fn splat_like(like: Self, value: f64) -> Self {
        let _ = like;
        Self::wrap([value; 4])
    }
    #[inline(always)]
    fn from_lanes(values: &[f64]) -> Self {
        Self::from_array(nan_padded(values))
    }
    /// Lane `index`; an index past the last lane gives NaN rather than a panic.
    #[inline(always)]
    fn lane(self, index: usize) -> f64 {
        self.to_array().get(index).copied().unwrap_or(f64::NAN)
    }
    /// The correctly rounded square root (`vsqrtpd`), the value `libm::sqrt` gives.
    #[inline(always)]
    fn sqrt(self) -> Self {
        avx!(_mm256_sqrt_pd(self))
    }
    #[inline(always)]
    fn recip(self) -> Self {
        Self::same(1.0) / self
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.map(libm::sin)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.map(libm::cos)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let [a, b, c, d] = self.to_array().map(libm::sincos);
        (Self::wrap([a.0, b.0, c.0, d.0]), Self::wrap([a.1, b.1, c.1, d.1]))
    }
    #[inline(always)]
    fn tan(self) -> Self {
        self.map(libm::tan)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        self.zip(x, libm::atan2)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        self.map(libm::exp)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        self.map(libm::log)
    }
    #[inline(always)]
    fn powf(self, exponent: f64) -> Self {
        self.map(|a| libm::pow(a, exponent))
    }
    /// The sign bit cleared, as `f64::abs` does.
    #[inline(always)]
    fn abs(self) -> Self {
        avx!(_mm256_andnot_pd(Self::same(-0.0), self))
    }
    /// `libm::fmin`'s choice: `self` where `other` is NaN or `self < other`, else `other`.
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        let keep = avx!(_mm256_or_pd(nan(other), less(self, other)));
        blend(keep, self, other)
    }
    /// `libm::fmax`'s choice: `other` where `self` is NaN or `self < other`, else `self`.
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        let take = avx!(_mm256_or_pd(nan(self), less(self, other)));
        blend(take, other, self)
    }
    #[inline(always)]
    fn select_lt(self, other: Self, if_true: Self, if_false: Self) -> Self {
        blend(less(self, other), if_true, if_false)
    }
    /// True when every lane is finite (its magnitude below infinity, which NaN is not): one compare.
    #[inline(always)]
    fn all_finite(self) -> bool {
        let finite = less(self.abs(), Self::same(f64::INFINITY));
        // SAFETY: a `Lanes4` exists, so the CPU has AVX.
        unsafe { _mm256_movemask_pd(finite.0) == 0b1111 }
    }
    #[inline(always)]
    fn any_lt(self, other: Self) -> bool {
        // SAFETY: a `Lanes4` exists, so the CPU has AVX.
        unsafe { _mm256_movemask_pd(less(self, other).0) != 0 }
    }
    #[inline(always)]
    fn all_lt(self, other: Self) -> bool {
        // SAFETY: a `Lanes4` exists, so the CPU has AVX.
        unsafe { _mm256_movemask_pd(less(self, other).0) == 0b1111 }
    }
}

/// `Lanes8` methods that are the `Lanes4` method on each half.
macro_rules! halves {
    (unary: $($f:ident),+) => {$(
        #[inline(always)]
        fn $f(self) -> Self {
            Self(self.0.$f(), self.1.$f())
        }
    )+};
    (binary: $($f:ident),+) => {$(
        #[inline(always)]
        fn $f(self, other: Self) -> Self {
            Self(self.0.$f(other.0), self.1.$f(other.1))
        }
    )+};
}

impl Scalar for Lanes8 {
    const LANES: usize = 8;
    const WIDENS: bool = true;

    halves!(unary: sqrt, recip, sin, cos, tan, exp, ln, abs);
    halves!(binary: atan2, min, max);

    #[inline(always)]
    fn splat(value: f64) -> Self {
        let half = Lanes4::splat(value);
        Self(half, half)
    }
    /// Without the CPU check, as `Lanes4`'s.
    #[inline(always)]
    fn splat_like(like: Self, value: f64) -> Self {
        let half = Lanes4::splat_like(like.0, value);
        Self(half, half)
    }
    #[inline(always)]
    fn from_lanes(values: &[f64]) -> Self {
        let [a, b, c, d, e, f, g, h] = nan_padded(values);
        Self(Lanes4::from_array([a, b, c, d]), Lanes4::from_array([e, f, g, h]))
    }
    /// Lane `index`; an index past the last lane gives NaN rather than a panic.
    #[inline(always)]
    fn lane(self, index: usize) -> f64 {
        if index < 4 { self.0.lane(index) } else { self.1.lane(index - 4) }
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let ((s0, c0), (s1, c1)) = (self.0.sin_cos(), self.1.sin_cos());
        (Self(s0, s1), Self(c0, c1))
    }
    #[inline(always)]
    fn powf(self, exponent: f64) -> Self {
        Self(self.0.powf(exponent), self.1.powf(exponent))
    }
    #[inline(always)]
    fn select_lt(self, other: Self, if_true: Self, if_false: Self) -> Self {
        Self(self.0.select_lt(other.0, if_true.0, if_false.0), self.1.select_lt(other.1, if_true.1, if_false.1))
    }
    #[inline(always)]
    fn all_finite(self) -> bool {
        self.0.all_finite() & self.1.all_finite()
    }
    #[inline(always)]
    fn any_lt(self, other: Self) -> bool {
        self.0.any_lt(other.0) | self.1.any_lt(other.1)
    }
    #[inline(always)]
    fn all_lt(self, other: Self) -> bool {
        self.0.all_lt(other.0) & self.1.all_lt(other.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar_wide::tests::check_all;

    #[test]
    fn lanes4_matches_f64_in_every_lane() {
        check_all(Lanes4::from_lanes);
    }

    #[test]
    fn lanes8_matches_f64_in_every_lane() {
        check_all(Lanes8::from_lanes);
    }

    /// Arguments where the instructions and `f64`'s operations could part: signed zeros, NaNs of
    /// both signs, infinities, subnormals, and ordinary values.
    const EDGES: [f64; 12] =
        [0.0, -0.0, f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 5e-324, -5e-324, 1.5, -2.25, 1e308, 3.0];

    /// Every operation that is an instruction, against `f64` bit for bit on every pair of `EDGES`
    /// in every lane position (`check_all` compares numbers, so it takes -0 for +0).
    #[test]
    fn instructions_give_the_bits_of_f64() {
        let bits4 = |x: Lanes4| x.to_array().map(f64::to_bits);
        for (i, &a) in EDGES.iter().enumerate() {
            for (j, &b) in EDGES.iter().enumerate() {
                let x = Lanes4::from_array([a, b, EDGES[(i + j) % EDGES.len()], 1.0]);
                let y = Lanes4::from_array([b, a, EDGES[(i + 2 * j + 1) % EDGES.len()], -0.0]);
                let (xs, ys) = (x.to_array(), y.to_array());
                let check = |name: &str, got: Lanes4, f: &dyn Fn(f64, f64) -> f64| {
                    let expected: [u64; 4] = core::array::from_fn(|l| f(xs[l], ys[l]).to_bits());
                    assert_eq!(bits4(got), expected, "{name}({xs:?}, {ys:?})");
                };
                check("add", x + y, &|a, b| a + b);
                check("sub", x - y, &|a, b| a - b);
                check("mul", x * y, &|a, b| a * b);
                check("div", x / y, &|a, b| a / b);
                check("sqrt", x.sqrt(), &|a, _| <f64 as Scalar>::sqrt(a));
                check("recip", x.recip(), &|a, _| <f64 as Scalar>::recip(a));
                check("neg", -x, &|a, _| -a);
                check("abs", x.abs(), &|a, _| <f64 as Scalar>::abs(a));
                check("min", x.min(y), &|a, b| <f64 as Scalar>::min(a, b));
                check("max", x.max(y), &|a, b| <f64 as Scalar>::max(a, b));
                check("select_lt", x.select_lt(y, x * y, x - y), &|a, b| if a < b { a * b } else { a - b });
                let lt: Vec<bool> = xs.iter().zip(&ys).map(|(a, b)| a < b).collect();
                assert_eq!(x.any_lt(y), lt.iter().any(|&l| l), "any_lt({xs:?}, {ys:?})");
                assert_eq!(x.all_lt(y), lt.iter().all(|&l| l), "all_lt({xs:?}, {ys:?})");
                let finite = xs.iter().all(|v| v.is_finite());
                assert_eq!(x.all_finite(), finite, "all_finite({xs:?})");
                let wide = Lanes8(x, y);
                assert_eq!(wide.all_finite(), finite && ys.iter().all(|v| v.is_finite()), "{xs:?} {ys:?}");
            }
        }
    }

    #[test]
    fn lanes8_keeps_its_halves_in_order() {
        let values: Vec<f64> = (0..8).map(|i| i as f64 * 1.5 - 2.0).collect();
        let x = Lanes8::from_lanes(&values);
        for (i, &v) in values.iter().enumerate() {
            assert_eq!(x.lane(i).to_bits(), v.to_bits());
        }
        assert!(x.lane(8).is_nan());
        let short = Lanes8::from_lanes(&values[..5]);
        assert_eq!(short.lane(4), values[4]);
        assert!(short.lane(5).is_nan() && short.lane(7).is_nan());
        assert_eq!(format!("{:?}", Lanes8::splat(1.0)), "Lanes8([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])");
    }
}
