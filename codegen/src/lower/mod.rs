//! From a derivation to flat SSA lists: the lowerer (CSE, value numbering, balanced trees), the
//! peephole pass, the split of parameter-only values into groupings, and the compiled mechanism that
//! holds one list per emitted function and interprets them.

mod compile;
mod lowerer;
mod peephole;
mod split;
mod ssa;
mod summary;

pub use compile::{
    ACC, CHECKS, Checks, Compiled, DEP, DOMAIN, JAC, Layout, MASS, NZPIVOT, OUT, PIVOT, RESID, jacobian_cell,
};
pub use lowerer::{Lowerer, lower};
pub use ssa::{Inst, LowerError, OpCount, Ssa, Value};
