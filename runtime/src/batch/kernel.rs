//! How a batch's time loop calls the model: the kernel of each compiled copy of the loop.
//!
//! The loop is compiled once per instruction set ([`SimdPath`](super::SimdPath)). A function that is
//! not inlined into a copy keeps the build's instruction set, so the way the copy calls the model
//! decides what the model's arithmetic is compiled for:
//! - [`Plain`]: the model's methods as they are (the portable copy, and lane types that do not widen);
//! - [`Inlined`]: the model's `*_inline` methods, its whole step inlined into the copy (a small model
//!   whose solver says so, `Model::INLINE_STEP`);
//! - [`Avx2Calls`]: a model too large to inline four times into one loop (the pose-solving ones) is
//!   compiled once more, each evaluation in a function of its own compiled for AVX2, which the step
//!   calls ([`rk4_stages`]: the operations of the emitted fused step, in its order). The loop's copies
//!   for AVX2 and AVX-512 use it with the `Lanes` types, which are AVX registers.
//!
//! `Avx2Calls` replaces the model's own steps by [`rk4_stages`], so the loops use it only for a model
//! that declares its steps to be exactly those (`Model::STEP_BY_STAGES`, set by the emitted solvers);
//! then every kernel computes the same IEEE operations in the same order, and the results are bit for
//! bit the same whichever runs.

use crate::model::{Model, Rk4Stages, StageAccelerations, Status, rk4_stages};
use crate::scalar::Scalar;

/// One way of calling a model from a batch's time loop (see the module documentation). The methods
/// are those of [`Model`], always inlined into the loop.
#[doc(hidden)]
pub trait Kernel: Copy {
    /// [`Model::accelerations`].
    #[allow(clippy::too_many_arguments)]
    fn accelerations<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
    ) -> Status;

    /// [`Model::outputs`].
    #[allow(clippy::too_many_arguments)]
    fn outputs<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        out: &mut [S],
    ) -> Status;

    /// [`Model::accelerations_and_outputs`].
    #[allow(clippy::too_many_arguments)]
    fn accelerations_and_outputs<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
        out: &mut [S],
    ) -> Status;

    /// [`Model::step_rk4_from`] with `a0` given, else [`Model::step_rk4`]. `buffers` are the stage
    /// buffers of a kernel that steps by stages, kept by the caller across steps.
    #[allow(clippy::too_many_arguments)]
    fn step_rk4<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        buffers: &mut Rk4Stages<S>,
        t: S,
        dt: S,
        q: &mut [S],
        qd: &mut [S],
        u: [&[S]; 3],
        ud: [&[S]; 3],
        a0: Option<&[S]>,
    ) -> Status;
}

/// The model's methods as they are, compiled wherever the model is.
#[doc(hidden)]
#[derive(Clone, Copy, Debug)]
pub struct Plain;

/// The model's `*_inline` methods: its whole step inlined into the loop.
#[doc(hidden)]
#[derive(Clone, Copy, Debug)]
pub struct Inlined;

/// A kernel that calls the named methods of the model: accelerations, outputs, both, the step and
/// the step with its first stage given.
macro_rules! delegating_kernel {
    ($kernel:ident: $acc:ident, $out:ident, $acc_out:ident, $step:ident, $step_from:ident) => {
        impl Kernel for $kernel {
            #[inline(always)]
            fn accelerations<S: Scalar, M: Model<S>>(
                self,
                model: &M,
                t: S,
                q: &[S],
                qd: &[S],
                u: &[S],
                ud: &[S],
                qdd: &mut [S],
            ) -> Status {
                model.$acc(t, q, qd, u, ud, qdd)
            }

            #[inline(always)]
            fn outputs<S: Scalar, M: Model<S>>(
                self,
                model: &M,
                t: S,
                q: &[S],
                qd: &[S],
                u: &[S],
                ud: &[S],
                out: &mut [S],
            ) -> Status {
                model.$out(t, q, qd, u, ud, out)
            }

            #[inline(always)]
            fn accelerations_and_outputs<S: Scalar, M: Model<S>>(
                self,
                model: &M,
                t: S,
                q: &[S],
                qd: &[S],
                u: &[S],
                ud: &[S],
                qdd: &mut [S],
                out: &mut [S],
            ) -> Status {
                model.$acc_out(t, q, qd, u, ud, qdd, out)
            }

            #[inline(always)]
            fn step_rk4<S: Scalar, M: Model<S>>(
                self,
                model: &M,
                _: &mut Rk4Stages<S>,
                t: S,
                dt: S,
                q: &mut [S],
                qd: &mut [S],
                u: [&[S]; 3],
                ud: [&[S]; 3],
                a0: Option<&[S]>,
            ) -> Status {
                match a0 {
                    Some(a0) => model.$step_from(t, dt, q, qd, u, ud, a0),
                    None => model.$step(t, dt, q, qd, u, ud),
                }
            }
        }
    };
}

delegating_kernel!(Plain: accelerations, outputs, accelerations_and_outputs, step_rk4, step_rk4_from);
delegating_kernel!(
    Inlined: accelerations_inline,
    outputs_inline,
    accelerations_and_outputs_inline,
    step_rk4_inline,
    step_rk4_from_inline
);

/// Each evaluation in a function of its own compiled for AVX2 (the model's `*_inline` methods inlined
/// into it), the step by stages around them. Only [`detect`](Self::detect) makes one, on a CPU with
/// AVX2, which is what makes its calls sound.
#[doc(hidden)]
#[derive(Clone, Copy, Debug)]
pub struct Avx2Calls(());

impl Avx2Calls {
    /// The kernel, when this CPU has AVX2.
    pub fn detect() -> Option<Self> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Some(Self(()));
        }
        None
    }
}

/// The stages of [`Avx2Calls`]' step.
struct Staged<'a, M>(Avx2Calls, &'a M);

impl<S: Scalar, M: Model<S>> StageAccelerations<S> for Staged<'_, M> {
    #[inline(always)]
    fn stage(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], qdd: &mut [S]) -> Status {
        self.0.accelerations(self.1, t, q, qd, u, ud, qdd)
    }
}

#[allow(unsafe_code)]
impl Kernel for Avx2Calls {
    #[inline(always)]
    fn accelerations<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
    ) -> Status {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: an `Avx2Calls` exists only on a CPU with AVX2 (`detect`).
        return unsafe { avx2::accelerations(model, t, q, qd, u, ud, qdd) };
        #[cfg(not(target_arch = "x86_64"))]
        model.accelerations(t, q, qd, u, ud, qdd)
    }

    #[inline(always)]
    fn outputs<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        out: &mut [S],
    ) -> Status {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `accelerations`.
        return unsafe { avx2::outputs(model, t, q, qd, u, ud, out) };
        #[cfg(not(target_arch = "x86_64"))]
        model.outputs(t, q, qd, u, ud, out)
    }

    #[inline(always)]
    fn accelerations_and_outputs<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
        out: &mut [S],
    ) -> Status {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as in `accelerations`.
        return unsafe { avx2::accelerations_and_outputs(model, t, q, qd, u, ud, qdd, out) };
        #[cfg(not(target_arch = "x86_64"))]
        model.accelerations_and_outputs(t, q, qd, u, ud, qdd, out)
    }

    #[inline(always)]
    fn step_rk4<S: Scalar, M: Model<S>>(
        self,
        model: &M,
        buffers: &mut Rk4Stages<S>,
        t: S,
        dt: S,
        q: &mut [S],
        qd: &mut [S],
        u: [&[S]; 3],
        ud: [&[S]; 3],
        a0: Option<&[S]>,
    ) -> Status {
        rk4_stages(&Staged(self, model), buffers, t, dt, q, qd, u, ud, a0)
    }
}

/// The evaluations compiled for AVX2, one function each. Never inlined: inlined into the time loop
/// (four stages into one function), a pose-solving model takes the compiler minutes.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use crate::model::{Model, Status};
    use crate::scalar::Scalar;

    #[target_feature(enable = "avx2")]
    #[inline(never)]
    pub(super) fn accelerations<S: Scalar, M: Model<S>>(
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
    ) -> Status {
        model.accelerations_inline(t, q, qd, u, ud, qdd)
    }

    #[target_feature(enable = "avx2")]
    #[inline(never)]
    pub(super) fn outputs<S: Scalar, M: Model<S>>(
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        out: &mut [S],
    ) -> Status {
        model.outputs_inline(t, q, qd, u, ud, out)
    }

    #[target_feature(enable = "avx2")]
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn accelerations_and_outputs<S: Scalar, M: Model<S>>(
        model: &M,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
        out: &mut [S],
    ) -> Status {
        model.accelerations_and_outputs_inline(t, q, qd, u, ud, qdd, out)
    }
}
