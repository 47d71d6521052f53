//! Errors of the symbolic core. They are data: each variant carries what a front end needs to point at
//! the user's input.

use thiserror::Error;

use super::SymbolKind;

/// A failure of an algebraic operation.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum AlgebraError {
    /// Division by an exact zero (`1/0`, `x^-1` with `x = 0`).
    #[error("division by an exact zero")]
    DivisionByZero,
    /// `ln` of an exact number that is not positive.
    #[error("logarithm of a non-positive number")]
    LogOfNonPositive,
    /// An even root (a square root, say) of an exact negative number.
    #[error("square root (or other even root) of a negative number")]
    RootOfNegative,
    /// A constant whose value is not a finite number.
    #[error("constant `{name}` is not finite")]
    NonFiniteConstant {
        /// The constant.
        name: String,
    },
    /// A constant whose definition depends on something that is not a constant.
    #[error("constant `{name}` depends on a symbol that is not a constant")]
    NotConstant {
        /// The constant.
        name: String,
    },
    /// A name declared twice with different kinds.
    #[error("`{name}` is already declared as {existing:?}, not {requested:?}")]
    SymbolKindConflict {
        /// The name.
        name: String,
        /// Its existing kind.
        existing: SymbolKind,
        /// The kind asked for.
        requested: SymbolKind,
    },
    /// Intermediate definitions that refer to each other in a cycle.
    #[error("intermediate definitions form a cycle")]
    CyclicDefinition,
    /// An expression that is not polynomial in a variable where it must be.
    #[error("expression is not polynomial in `{variable}`")]
    NotPolynomial {
        /// The variable.
        variable: String,
    },
}
