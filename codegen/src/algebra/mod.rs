//! Algebra on the pool: derivatives, substitution and expansion, series, polynomials and rational
//! functions, the symbolic linear solve, small dense matrices of expressions, and the generator's
//! floating-point helpers.

pub mod diff;
pub mod matrix;
pub mod numeric;
pub mod poly;
pub mod rational;
pub mod series;
pub mod solve;
pub mod transform;

pub use rational::{PolyCtx, RatFunc};
pub use solve::{Solution, SolveError};
