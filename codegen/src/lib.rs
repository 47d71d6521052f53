//! The symbolic core of mechgen: an exact expression pool, algebra (derivatives, series, rational
//! normal form, linear solve), Lagrange mechanics, lowering to a flat SSA list with CSE, and emission
//! of straight-line Rust.
//!
//! The data flows one way, each stage importing only the earlier ones, wired by [`compile`],
//! [`expand`] and [`generate_file`]:
//!
//! 1. front: the declaration language (syn) → a syntax tree free of parser types and a span table;
//! 2. mechanics: validation → [`Mechanism`] → Lagrange derivation → [`Derivation`], errors as
//!    [`MechError`]s at opaque locations;
//! 3. lower: the derivation → SSA lists ([`Ssa`]) of a [`Compiled`] mechanism, parameter groupings
//!    split off;
//! 4. emit: the lists → a `TokenStream` ([`emit_module`]).
//!
//! Under them sit the expression pool ([`Pool`]) with its interpreter ([`eval_dag`]) and the
//! algebra ([`algebra`]).

pub mod algebra;
mod emit;
mod expr;
mod front;
mod hash;
mod loc;
mod lower;
mod mechanics;
mod pipeline;
#[doc(hidden)]
pub mod testing;

pub use emit::{EmitError, EmitOptions, emit_array_fn, emit_module, emit_statements, pretty};
pub use expr::eval::{EvalError, eval_dag, eval_many};
pub use expr::{
    AlgebraError, DisplayExpr, ExprId, Func, MAX_DEPTH, Node, ParseError, ParseErrorKind, Pool, Rational, Symbol,
    SymbolId, SymbolKind, display_rational, int, ratio, short_rational,
};
pub use loc::Loc;
pub use lower::{
    ACC, CHECKS, Checks, Compiled, DEP, DOMAIN, Inst, Layout, LowerError, Lowerer, MASS, NZPIVOT, OUT, OpCount, PIVOT,
    RESID, Ssa, Value, lower,
};
pub use mechanics::{
    Certificate, Derivation, Dim, Dimensions, Domain, LINE_SAMPLES, MAX_COORDINATES, MAX_COUPLED, MAX_STEPS, MechError,
    MechErrorKind, Mechanism, Output, Param, ParamRange, Pose, StartKind, TOLERANCE, UnitError, WARM_ITERATIONS,
    parse_unit,
};
pub use pipeline::{FileError, MAX_DECLARATION_BYTES, compile, compile_file, expand, generate_file};
