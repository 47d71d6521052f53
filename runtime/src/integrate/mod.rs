//! Time integration: the first- and second-order system traits, the shared method trait, and one file per
//! method (classic RK4, Dormand–Prince 5(4) with dense output, semi-implicit Euler).
//!
//! Every method works on any [`Scalar`](crate::Scalar): with SIMD lanes, all lanes share the time and the
//! step size (adaptive methods control the error of the worst lane). Methods own a flat workspace `B` (an
//! array in `no_std`, a `Vec` with the `std` feature) so that stepping never allocates.

mod dopri5;
mod error;
mod euler;
mod method;
mod ode;
mod rk4;
pub mod tableau;

pub use dopri5::{Dopri5, Dopri5Options};
pub use error::IntegrateError;
pub use euler::SemiImplicitEuler;
pub use method::{Integrator, Stats, Stepper, check_events};
pub use ode::{OdeSystem, SecondOrderSystem};
pub use rk4::Rk4;
pub use tableau::ButcherTableau;
