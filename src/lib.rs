//! mechgen turns a declared mechanism into a specialised, fast solver.
pub use mechgen_codegen as codegen;
pub use mechgen_runtime as runtime;
