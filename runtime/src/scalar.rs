//! The scalar trait that emitted code is generic over: `f64` for single runs, SIMD lanes for batches.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number type that emitted solvers compute with.
///
/// Emitted code calls every function through this trait with fully qualified paths
/// (`::mechgen_runtime::Scalar::sqrt(x)`), so it never depends on `std` and the same code runs on
/// `f64` and on SIMD lanes such as `wide::f64x4`. All operations are lane-wise and branch-free.
pub trait Scalar:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + 'static
{
    /// Number of `f64` lanes in one value.
    const LANES: usize;

    /// Whether this type's operations become the wide instructions of the function they are
    /// inlined into: true for [`Lanes4`](crate::Lanes4) and [`Lanes8`](crate::Lanes8) (AVX
    /// registers); false for `f64` and for `wide`'s types, whose representation is fixed when the
    /// crate is compiled. The batch engine compiles its AVX2 and AVX-512 time loops, with the model
    /// inlined, only for types that widen; the others run the build's own code.
    #[doc(hidden)]
    const WIDENS: bool = false;

    /// The value with every lane equal to `value`.
    fn splat(value: f64) -> Self;
    /// [`splat`](Self::splat), made beside an existing value of the type (`like` is not read).
    /// Emitted solvers make their constants this way. A lane type whose values prove something
    /// about the CPU needs no check here: a [`Lanes4`](crate::Lanes4) exists only where the CPU has
    /// AVX, and `splat`'s check of that, made for each of a solver's hundreds of constants, kept the
    /// compiler from treating them as constants (it made a pose-solving model three times slower).
    #[inline(always)]
    fn splat_like(like: Self, value: f64) -> Self {
        let _ = like;
        Self::splat(value)
    }
    /// The value whose lane `i` is `values[i]`; lanes past the end of `values` are NaN (as
    /// [`lane`](Self::lane) past the last lane is), extra values are ignored.
    fn from_lanes(values: &[f64]) -> Self;
    /// Lane `index` as an `f64` (`index < LANES`).
    fn lane(self, index: usize) -> f64;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Reciprocal `1 / self`.
    fn recip(self) -> Self;
    /// Sine (radians).
    fn sin(self) -> Self;
    /// Cosine (radians).
    fn cos(self) -> Self;
    /// Sine and cosine of the same argument, computed together where the type allows it.
    fn sin_cos(self) -> (Self, Self) {
        (self.sin(), self.cos())
    }
    /// Tangent (radians).
    fn tan(self) -> Self;
    /// Four-quadrant arctangent of `self / x`.
    fn atan2(self, x: Self) -> Self;
    /// Natural exponential.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// `self` raised to a real power.
    fn powf(self, exponent: f64) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Lane-wise minimum.
    fn min(self, other: Self) -> Self;
    /// Lane-wise maximum.
    fn max(self, other: Self) -> Self;
    /// Lane-wise select: `if_true` where `self < other`, else `if_false` (branch-free).
    fn select_lt(self, other: Self, if_true: Self, if_false: Self) -> Self;
    /// True when every lane is finite.
    fn all_finite(self) -> bool;
    /// True when `self < other` in at least one lane (false in a lane where either is NaN).
    #[inline(always)]
    fn any_lt(self, other: Self) -> bool {
        let mut any = false;
        for lane in 0..Self::LANES {
            any |= self.lane(lane) < other.lane(lane);
        }
        any
    }
    /// True when `self < other` in every lane (false in a lane where either is NaN).
    #[inline(always)]
    fn all_lt(self, other: Self) -> bool {
        let mut all = true;
        for lane in 0..Self::LANES {
            all &= self.lane(lane) < other.lane(lane);
        }
        all
    }
}

/// `values` as `N` lanes: lanes past the end of `values` are NaN, extra values are ignored (what
/// [`Scalar::from_lanes`] promises, for the lane types built from arrays).
#[inline(always)]
pub(crate) fn nan_padded<const N: usize>(values: &[f64]) -> [f64; N] {
    let mut lanes = [f64::NAN; N];
    for (lane, &v) in lanes.iter_mut().zip(values) {
        *lane = v;
    }
    lanes
}

impl Scalar for f64 {
    const LANES: usize = 1;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn from_lanes(values: &[f64]) -> Self {
        values.first().copied().unwrap_or(f64::NAN)
    }
    #[inline(always)]
    fn lane(self, _index: usize) -> f64 {
        self
    }
    /// The correctly rounded square root. With `std` it is `f64::sqrt` (`llvm.sqrt`, a `sqrtsd`
    /// or `vsqrtsd` in the encoding of the code around it); `libm::sqrt` (without `std`, the same
    /// value) is an inline-assembly legacy-SSE `sqrtsd`, which in code compiled for AVX meets the
    /// dirty upper halves of the vector registers and pays a transition penalty on every call.
    #[inline(always)]
    fn sqrt(self) -> Self {
        #[cfg(feature = "std")]
        return f64::sqrt(self);
        #[cfg(not(feature = "std"))]
        return libm::sqrt(self);
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline(always)]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        libm::sincos(self)
    }
    #[inline(always)]
    fn tan(self) -> Self {
        libm::tan(self)
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        libm::atan2(self, x)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        libm::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        libm::log(self)
    }
    #[inline(always)]
    fn powf(self, exponent: f64) -> Self {
        libm::pow(self, exponent)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        libm::fabs(self)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        libm::fmin(self, other)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        libm::fmax(self, other)
    }
    #[inline(always)]
    fn select_lt(self, other: Self, if_true: Self, if_false: Self) -> Self {
        if self < other { if_true } else { if_false }
    }
    #[inline(always)]
    fn all_finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn any_lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn all_lt(self, other: Self) -> bool {
        self < other
    }
}
