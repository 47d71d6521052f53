//! `Scalar` for plain arrays of lanes, [`Lanes<N>`]: the lane type of the batch kernels compiled for
//! AVX2 and AVX-512 and chosen at run time.
//!
//! `wide` picks its implementation when the crate is compiled, from `cfg(target_feature)`: in the
//! default (baseline x86-64) build an `f64x4` is two SSE2 registers, also inside a function compiled
//! with `#[target_feature(enable = "avx2")]`, where it becomes VEX-encoded 128-bit instructions and
//! nothing wider. `Lanes<N>` instead writes every operation as a loop over the lanes of an aligned
//! array, always inlined, and leaves the width to the compiler: in an AVX2 function a `Lanes<4>` is
//! one 256-bit register, in an AVX-512 function a `Lanes<8>` one 512-bit register, and in baseline
//! code the same loops become SSE2.
//!
//! Every operation is the IEEE operation of the `f64` lanes (`+ - * /`, a correctly rounded `sqrt`,
//! sign-bit `abs`), `min` and `max` are `libm::fmin`/`fmax` lane by lane, and the transcendental
//! functions call `libm` once per lane, exactly as `Scalar for f64` does. No operation mixes lanes and
//! the compiler does not contract a multiply and an add into an FMA (Rust never does without an
//! explicit call), so each lane is bit for bit the run that `f64` makes with the same inputs, whatever
//! instruction set the loops were compiled for.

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
        let mut lanes = [f64::NAN; N];
        for (lane, &v) in lanes.iter_mut().zip(values) {
            *lane = v;
        }
        Self(lanes)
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
