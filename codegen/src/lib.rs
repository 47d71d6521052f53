//! The symbolic core of mechgen: an exact expression pool, algebra (derivatives, series, rational
//! normal form, linear solve), lowering to a flat SSA list with CSE, and emission of straight-line Rust.
//!
//! The pipeline has three printable representations: the expression DAG ([`expr::Pool`]), the SSA list
//! ([`lower::Ssa`]), and the emitted `TokenStream` ([`lower::emit`]).

pub mod algebra;
pub mod error;
pub mod eval;
pub mod expr;
pub mod front;
pub mod hash;
pub mod lower;
pub mod mechanics;
#[doc(hidden)]
pub mod testing;

pub use error::AlgebraError;
pub use expr::{ExprId, Func, Node, Pool, Rational, Symbol, SymbolId, SymbolKind};

pub use front::{FileError, compile, compile_file, expand, generate_file};
