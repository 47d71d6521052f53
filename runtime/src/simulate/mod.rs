//! The simulation driver: integrates a model driven by roads and records its state, accelerations,
//! outputs and inputs on a regular output grid.

mod driver;
mod error;
mod trajectory;

pub use driver::{Method, SimOptions, simulate};
pub use error::SimError;
pub use trajectory::Trajectory;
