//! `Scalar` for four and eight `f64` lanes, [`Lanes4`] and [`Lanes8`]: the lane types of the batch
//! kernels compiled for AVX2 and AVX-512 and chosen at run time.
//!
//! `wide` picks its implementation when the crate is compiled, from `cfg(target_feature)`: in the
//! default (baseline x86-64) build an `f64x4` is two SSE2 registers, also inside a function compiled
//! with `#[target_feature(enable = "avx2")]`, where it becomes VEX-encoded 128-bit instructions and
//! nothing wider. On x86-64 a `Lanes4` is instead one 256-bit AVX register and every operation one AVX
//! instruction (`Lanes8` is two of them, side by side): inlined into a function compiled for AVX2 or
//! AVX-512 they are the instructions the loop runs, with no reliance on the compiler re-discovering
//! vectors in scalar code. Creating a value checks once that the CPU has AVX and panics if it has
//! not; the batch engine and the registry only use these types on the AVX paths they have detected.
//! On other targets the lanes are plain arrays whose loops the compiler vectorises as it can.
//!
//! Every operation is the IEEE operation of the `f64` lanes (`+ - * /`, a correctly rounded `sqrt`,
//! sign-bit `abs` and negation), `min` and `max` are `libm::fmin`/`fmax`'s choice lane by lane, and
//! the transcendental functions call `libm` once per lane, exactly as `Scalar for f64` does. No
//! operation mixes lanes and nothing contracts a multiply and an add into an FMA, so each lane is bit
//! for bit the run that `f64` makes with the same inputs, whatever instruction set runs it.

#[cfg(not(target_arch = "x86_64"))]
mod array;
#[cfg(target_arch = "x86_64")]
mod avx;

#[cfg(not(target_arch = "x86_64"))]
pub use array::{Lanes4, Lanes8};
#[cfg(target_arch = "x86_64")]
pub use avx::{Lanes4, Lanes8};
