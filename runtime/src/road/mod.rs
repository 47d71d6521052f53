//! Road inputs: a height and its time derivative as functions of time, with the times where they are
//! not smooth (which the adaptive driver turns into integrator stops).
//!
//! The analytic roads (steps, pulses, sines, bumps) need no allocation; the combinator, ISO 8608
//! random profiles, CSV profiles and the spec parser need the `std` feature.

mod bump;
mod error;
mod flat;
mod input;
mod periodic;
mod step;

#[cfg(feature = "std")]
mod csv_profile;
#[cfg(feature = "std")]
mod iso8608;
#[cfg(feature = "std")]
mod spec;
#[cfg(feature = "std")]
mod sum;

pub use bump::HalfSine;
pub use error::InvalidRoad;
pub use flat::Constant;
pub use input::Road;
pub use periodic::{Pulse, Sine};
pub use step::{Step, StepShape, step, step5};

#[cfg(feature = "std")]
pub use csv_profile::{Abscissa, CsvRoad, Interpolation};
#[cfg(feature = "std")]
pub use error::{CsvError, RoadError};
#[cfg(feature = "std")]
pub use iso8608::{Iso8608, Iso8608Class, Iso8608Options};
#[cfg(feature = "std")]
pub use spec::parse;
#[cfg(feature = "std")]
pub use sum::{BoxedRoad, Sum, paper};
