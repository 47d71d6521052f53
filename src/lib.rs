//! mechgen turns a declared mechanism into a specialised, fast solver.
//!
//! Declare generalized coordinates, inputs, parameters, constants, dependent coordinates with their
//! constraints, named intermediates, and the energies T, V, D; at compile time mechgen derives the
//! Lagrange equations with exact rational algebra, names the parameter groupings, and emits a module of
//! flat, branch-free, allocation-free functions generic over the runtime's [`runtime::Scalar`] (so one
//! solver runs on `f64` and on SIMD lanes).
//!
//! ```
//! mechgen::mechanism! {
//!     /// A mass on a spring and damper, driven through the spring by a base input.
//!     model oscillator;
//!     coordinates x;
//!     inputs base;
//!     /// Mass.
//!     parameter mass: "kg" = 2.0;
//!     /// Stiffness.
//!     parameter k: "N/m" = 800;
//!     /// Damping.
//!     parameter c: "N*s/m" = 8;
//!     let stretch = x - base;
//!     kinetic = 1/2*mass*x_dot^2;
//!     potential = 1/2*k*stretch^2;
//!     dissipation = 1/2*c*stretch_dot^2;
//!     /// Spring force.
//!     output force = k*stretch;
//! }
//!
//! use mechgen::runtime::{Method, SimOptions, road, simulate};
//! let p = oscillator::Params::<f64>::default();
//! // m x'' = -k (x - base) - c (x' - base'): with x = 0.01 at rest, x'' = -800 * 0.01 / 2.
//! let (qdd, status) = oscillator::rhs(&p, 0.0, &[0.01], &[0.0], &[0.0], &[0.0]);
//! assert!(status.is_ok());
//! assert!((qdd[0] + 4.0).abs() < 1e-12);
//! // Integrate a step of the base with the runtime's driver.
//! let roads = [road::parse("step:t0=0.1,t1=0.11,h=0.01").unwrap()];
//! let run = simulate(&p, &roads, &[0.0, 0.0], &SimOptions { t_end: 4.0, ..SimOptions::default() }).unwrap();
//! let x = run.column("x", 0).unwrap();
//! assert!((x.last().unwrap() - 0.01).abs() < 1e-4); // settled on the raised base
//! ```
//!
//! The shipped models (the McPherson models and the double wishbone, docs/double-wishbone.md) live in
//! [`models`]; the command-line tool `mechgen` simulates them. [`build`] compiles a `.mech` declaration
//! into a shared library with the C ABI of `mechgen-cabi` (cached), loads it back and runs it as a
//! model of the registry: what `mechgen build` and every `--mech` option use.

// The command line's modules name the crate `mechgen::`, as the binary does.
extern crate self as mechgen;

pub use mechgen_codegen as codegen;
pub use mechgen_generated as models;
pub use mechgen_macros::mechanism;
pub use mechgen_runtime as runtime;

pub mod analysis;
pub mod bench;
pub mod build;
/// The command line's implementation, public for the Python bindings (python/), which run the commands'
/// own code; not a stable API. Its docs were written for a binary and link to its private helpers.
#[doc(hidden)]
#[allow(rustdoc::private_intra_doc_links)]
pub mod cli;
pub mod registry;
pub mod rows;
