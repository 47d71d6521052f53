//! The symbolic core of mechgen.
