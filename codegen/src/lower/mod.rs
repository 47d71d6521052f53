//! From expressions to code: lowering to a flat SSA list, and emission of that list as Rust.

pub mod emit;
pub mod module;
pub mod ssa;

pub use emit::{EmitError, EmitOptions, emit_array_fn, emit_statements};
pub use ssa::{Inst, LowerError, Lowerer, OpCount, Ssa, Value, lower};
