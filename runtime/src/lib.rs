//! Runtime of mechgen solvers: the scalar and model traits that emitted code implements, and (with the
//! `std` feature) the drivers that integrate them.
#![cfg_attr(not(feature = "std"), no_std)]

pub mod model;
pub mod scalar;

pub use model::{Model, ModelInfo, ParamInfo, Status};
pub use scalar::Scalar;
