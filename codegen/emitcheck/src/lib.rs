//! Differential test crate of the emitter: `build.rs` emits seeded random expressions and their
//! derivatives with `mechgen-codegen`; this crate compiles them, and `tests/emitted.rs` compares them
//! with the interpreter, in `f64` and in SIMD lanes.
#![no_std]
#![allow(missing_docs, clippy::all)]

include!(concat!(env!("OUT_DIR"), "/emitted.rs"));

/// Number of emitted functions.
pub const COUNT: usize = FUNCTIONS.len();
/// Seed of the first function (function `k` is `random_expr` from `SplitMix(SEED + k)`, depth 5).
pub const SEED: u64 = 0x6d65_6368_6765_6e00;
