//! The lanes as plain arrays (targets other than x86-64): every operation a loop over the lanes,
//! always inlined, vectorised by the compiler as the target allows.

use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

use crate::scalar::Scalar;

/// `N` lanes of `f64`, aligned for the widest register that holds them (64 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const N: usize>(pub [f64; N]);

/// Four lanes: one AVX2 register.
pub type Lanes4 = Lanes<4>;
/// Eight lanes: one AVX-512 register, or two AVX2 registers.
pub type Lanes8 = Lanes<8>;

impl<const N: usize> Default for Lanes<N> {
    fn default() -> Self {
        Self([0.0; N])
    }
}

impl<const N: usize> Lanes<N> {
    // Plain loops over the lanes, not `core::array::from_fn`: that calls its closure through
    // `try_from_fn`, which the compiler may leave out of line in a long function (one call per lane,
    // in the build's instruction set) instead of one vector instruction.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(self.0[i]);
        }
        Self(out)
    }

    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = f(self.0[i], other.0[i]);
        }
        Self(out)
    }
}

macro_rules! binary_op {
    ($trait:ident, $method:ident, $assign_trait:ident, $assign:ident, $op:tt) => {
        impl<const N: usize> $trait for Lanes<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                self.zip(rhs, |a, b| a $op b)
            }
        }
        impl<const N: usize> $assign_trait for Lanes<N> {
            #[inline(always)]
            fn $assign(&mut self, rhs: Self) {
                *self = self.zip(rhs, |a, b| a $op b);
            }
        }
    };
}

binary_op!(Add, add, AddAssign, add_assign, +);
binary_op!(Sub, sub, SubAssign, sub_assign, -);
binary_op!(Mul, mul, MulAssign, mul_assign, *);
binary_op!(Div, div, DivAssign, div_assign, /);

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

impl<const N: usize> Scalar for Lanes<N> {
    const LANES: usize = N;
    const WIDENS: bool = true;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        Self([value; N])
    }
    #[inline(always)]
    fn from_lanes(values: &[f64]) -> Self {
        Self(crate::scalar::nan_padded(values))
    }
    /// Lane `index`; an index past the last lane gives NaN rather than a panic.
    #[inline(always)]
    fn lane(self, index: usize) -> f64 {
        self.0.get(index).copied().unwrap_or(f64::NAN)
    }
    /// The correctly rounded square root (`llvm.sqrt`, so that it vectorises; `libm::sqrt` is an
    /// inline-assembly `sqrtsd` on x86-64), which is the value `libm::sqrt` gives.
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn recip(self) -> Self {
        self.map(|a| 1.0 / a)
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
        let mut s = [0.0; N];
        let mut c = [0.0; N];
        for i in 0..N {
            (s[i], c[i]) = libm::sincos(self.0[i]);
        }
        (Self(s), Self(c))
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
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.zip(other, libm::fmin)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, libm::fmax)
    }
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn select_lt(self, other: Self, if_true: Self, if_false: Self) -> Self {
        let mut out = [0.0; N];
        for i in 0..N {
            out[i] = if self.0[i] < other.0[i] { if_true.0[i] } else { if_false.0[i] };
        }
        Self(out)
    }
    /// True when every lane is finite; all lanes are tested, without an early exit, so that the
    /// test is one vector comparison.
    #[inline(always)]
    fn all_finite(self) -> bool {
        self.0.iter().fold(true, |all, x| all & x.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar_wide::tests::check_all;

    #[test]
    fn lanes4_matches_f64_in_every_lane() {
        check_all(Lanes::<4>::from_lanes);
    }

    #[test]
    fn lanes8_matches_f64_in_every_lane() {
        check_all(Lanes::<8>::from_lanes);
    }
}
