//! The `mechanism!` procedural macro: a shim over `mechgen_codegen`, where all the logic lives.
