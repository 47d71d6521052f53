//! Algebra on the pool: derivatives, substitution and expansion, series, polynomials and rational
//! functions, and the symbolic linear solve.

pub mod diff;
pub mod poly;
pub mod rational;
pub mod series;
pub mod solve;
pub mod transform;

pub use rational::{PolyCtx, RatFunc};
pub use solve::{Solution, SolveError};
