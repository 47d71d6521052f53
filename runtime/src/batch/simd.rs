//! The instruction sets a batch's time loop is compiled for, and the choice among them at run time.
//!
//! The default build targets baseline x86-64 (SSE2), so that one binary runs on every x86-64 machine.
//! The batch engine's loop over a chunk of samples is compiled three times: for the baseline, for AVX2
//! and for AVX-512F (`#[target_feature]` copies, with the model's evaluations compiled for each: see
//! [`kernel`](super::kernel)), and the copy is chosen when the batch starts from what the CPU reports
//! (`is_x86_feature_detected!`). The wider copies pay with lane types that are AVX registers,
//! [`Lanes4`](crate::Lanes4) and [`Lanes8`](crate::Lanes8) (the registry's studies of emitted solvers
//! use them on those paths); `wide`'s types are fixed to the baseline's SSE2 registers when the crate
//! is compiled.
//! Every path computes the same IEEE operations in the same order on every lane, so the results are
//! bit for bit the same on all of them.

use core::fmt;
use core::str::FromStr;

/// The instruction set a batch's time loop runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SimdPath {
    /// The code of the build's own target (SSE2 on baseline x86-64), available everywhere.
    Portable,
    /// A copy compiled for AVX2 (256-bit registers), on x86-64 CPUs that have it.
    Avx2,
    /// A copy compiled for AVX-512F (512-bit registers), on x86-64 CPUs that have it.
    Avx512,
}

impl SimdPath {
    /// Every path, narrowest first.
    pub const ALL: [SimdPath; 3] = [SimdPath::Portable, SimdPath::Avx2, SimdPath::Avx512];

    /// The name of the path as the command line spells it (`portable`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Portable => "portable",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }

    /// Whether this CPU can run the path.
    pub fn is_available(self) -> bool {
        match self {
            Self::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Self::Avx2 | Self::Avx512 => false,
        }
    }

    /// The widest path this CPU can run.
    pub fn best() -> Self {
        Self::ALL.into_iter().rev().find(|p| p.is_available()).unwrap_or(Self::Portable)
    }

    /// The path `auto` means: for a model computing in lane types that widen
    /// ([`Scalar::WIDENS`](crate::Scalar::WIDENS)), the widest this CPU has; else the portable one
    /// (the AVX copies of the loop would run the portable path's code).
    pub fn auto(widens: bool) -> Self {
        if widens { Self::best() } else { Self::Portable }
    }

    /// The paths this CPU can run, narrowest first.
    pub fn available() -> impl Iterator<Item = SimdPath> {
        Self::ALL.into_iter().filter(|p| p.is_available())
    }
}

impl fmt::Display for SimdPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`SimdPath`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown SIMD path `{0}` (expected portable, avx2 or avx512)")]
pub struct UnknownSimdPath(pub String);

impl FromStr for SimdPath {
    type Err = UnknownSimdPath;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| UnknownSimdPath(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_the_portable_path_is_always_there() {
        for p in SimdPath::ALL {
            assert_eq!(p.name().parse::<SimdPath>(), Ok(p));
        }
        assert_eq!("sse9".parse::<SimdPath>(), Err(UnknownSimdPath("sse9".into())));
        assert!(SimdPath::Portable.is_available());
        assert!(SimdPath::best().is_available());
        assert_eq!(SimdPath::available().next(), Some(SimdPath::Portable));
        // `auto` is the widest path only for lane types that widen.
        assert_eq!(SimdPath::auto(true), SimdPath::best());
        assert_eq!(SimdPath::auto(false), SimdPath::Portable);
    }
}
