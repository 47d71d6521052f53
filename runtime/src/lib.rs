//! Runtime of mechgen solvers: the scalar and model traits that emitted code implements, the
//! integrators, the road inputs, and (with the `std` feature) the simulation driver.
//!
//! Without `std` the crate needs no allocator: the scalar and model traits, the integrators (which run
//! on caller-provided workspaces), the analytic roads and the model-to-system adapter are all there.
//! With `std` (the default) come the driver [`simulate()`], the road sum and spec parser, ISO 8608
//! random profiles, CSV profiles and Monte-Carlo [`batch`]es.
//!
//! The traits that emitted solvers implement ([`Model`], [`Scalar`]), the driver and the errors are at
//! the crate root; [`integrate`], [`road`], [`metrics`], [`batch`], [`models`] (the hand-written linear
//! quarter car) and [`testing`] (test problems with exact solutions) hold the rest.
//!
//! ```
//! use mechgen_runtime::integrate::Dopri5Options;
//! use mechgen_runtime::models::QuarterCar;
//! use mechgen_runtime::{Method, SimOptions, road, simulate};
//!
//! // The linear quarter car of `models` on the paper's road (a 50 mm step at 15 s).
//! let car = QuarterCar::<f64>::default();
//! let roads = [road::parse("paper").unwrap()];
//! let options = SimOptions {
//!     t0: 14.0,
//!     t_end: 20.0,
//!     method: Method::Dopri5(Dopri5Options::with_tolerances(1e-8, 1e-11)),
//!     output_interval: 0.01,
//!     ..SimOptions::default()
//! };
//! let run = simulate(&car, &roads, &[0.0; 4], &options).unwrap();
//! assert_eq!(run.stops, vec![15.0, 15.01]); // the integrator stopped on both kinks of the step
//! let zs = run.column("zs", 0).unwrap();
//! assert!((zs.last().unwrap() - 0.05).abs() < 1e-4); // the body has settled on the step
//! ```
// Test builds always link `std` (the harness needs it), so test code may use `Vec` and `format!`
// even when the library itself is built without `std`.
#![cfg_attr(not(any(feature = "std", test)), no_std)]

// The modules whose paths users need are public. The others are private and their items are
// re-exported below, so that the traits, the driver and their errors have one path each, at the root.
#[cfg(feature = "std")]
pub mod batch;
pub mod integrate;
pub mod metrics;
mod model;
pub mod models;
pub mod road;
mod scalar;
#[cfg(feature = "std")]
mod scalar_lanes;
mod scalar_wide;
#[cfg(feature = "std")]
mod simulate;
mod system;
pub mod testing;

pub use integrate::IntegrateError;
pub use model::{MAX_STEP_COORDINATES, Model, ModelInfo, ParamInfo, ParamOutOfRange, ParamRange, Status};
#[doc(hidden)]
pub use model::{Rk4Stages, StageAccelerations, rk4_stages};
pub use scalar::Scalar;
#[cfg(feature = "std")]
pub use scalar_lanes::{Lanes4, Lanes8};
#[cfg(feature = "std")]
pub use simulate::{Method, SimError, SimOptions, Trajectory, simulate};
pub use system::{MAX_INPUTS, ModelSystem, SystemError};
