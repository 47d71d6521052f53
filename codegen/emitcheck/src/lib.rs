//! Differential test crate of the emitter.
