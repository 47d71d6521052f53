//! The vocabulary of the pool: expression and symbol ids, symbol kinds, functions, nodes and exact
//! rationals.

use std::hash::{Hash, Hasher};

use num_bigint::BigInt;

use super::AlgebraError;
use super::Pool;

/// A rewrite step of [`Pool::rebuild`]: given a node's id and its rebuilt children, a replacement, or
/// `None` to keep the node (with the new children).
pub type RebuildFn<'a> = dyn FnMut(&mut Pool, ExprId, &[ExprId]) -> Result<Option<ExprId>, AlgebraError> + 'a;

/// Exact rational numbers, the coefficients of every expression.
pub type Rational = num_rational::BigRational;

/// Id of an expression in a [`Pool`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct ExprId(pub(crate) u32);

impl ExprId {
    /// Index into the pool's node vector.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Id of a symbol in a [`Pool`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct SymbolId(pub(crate) u32);

impl SymbolId {
    /// Index into the pool's symbol table.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a symbol stands for; decides how derivatives, folding and emission treat it.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum SymbolKind {
    /// Time `t`.
    Time,
    /// A generalized coordinate `q`.
    Coordinate,
    /// The velocity `q_dot` of a coordinate.
    Velocity,
    /// The acceleration `q_ddot` of a coordinate.
    Acceleration,
    /// A time-varying input `u`.
    Input,
    /// The first time derivative of an input.
    InputDerivative,
    /// A runtime value (mass, stiffness, ...), constant in time.
    Parameter,
    /// A value known exactly at generation time, folded into emitted code.
    Constant,
    /// A named expression defined by the user (`let l = sqrt(B) - L03;`).
    Intermediate,
}

/// A symbol: a name, a kind, and for constants and intermediates a defining expression.
#[derive(Clone, Debug)]
pub struct Symbol {
    /// Name as written by the user.
    pub name: String,
    /// What the symbol stands for.
    pub kind: SymbolKind,
    /// The exact value of a constant or the definition of an intermediate.
    pub definition: Option<ExprId>,
    /// For an implicitly defined symbol (a dependent coordinate of nonlinear constraints): its partial
    /// derivatives, which differentiation uses instead of differentiating the definition.
    pub partials: Option<Vec<(SymbolId, ExprId)>>,
}

/// Unary functions.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Func {
    /// Cosine.
    Cos,
    /// Natural exponential.
    Exp,
    /// Natural logarithm.
    Ln,
    /// Sine.
    Sin,
    /// Tangent.
    Tan,
}

impl Func {
    /// The function's name in expression text.
    pub fn name(self) -> &'static str {
        match self {
            Func::Cos => "cos",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sin => "sin",
            Func::Tan => "tan",
        }
    }

    /// The function of that name, if any.
    pub fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "cos" => Func::Cos,
            "exp" => Func::Exp,
            "ln" => Func::Ln,
            "sin" => Func::Sin,
            "tan" => Func::Tan,
            _ => return None,
        })
    }
}

/// A node of the pool. Children are ids of nodes created earlier.
#[derive(Clone, PartialEq, Eq, Debug)]
pub enum Node {
    /// An exact rational number.
    Num(Rational),
    /// A symbol.
    Sym(SymbolId),
    /// A canonical sum: at least two terms, no two with the same non-numeric part, at most one number
    /// (first), sorted.
    Add(Box<[ExprId]>),
    /// A canonical product: at least two factors, at most one number (first, never 0 or 1), no two with
    /// the same base, sorted by base. Numbers are not distributed over sums (`2*(x + y)` stays a
    /// product, so the sum stays shared), except that a scaled sum is flattened into a sum it is a term of.
    Mul(Box<[ExprId]>),
    /// A power with an exact rational exponent, never 0 or 1.
    Pow(ExprId, Rational),
    /// A unary function applied to an argument.
    Call(Func, ExprId),
    /// `atan2(y, x)`, as `[y, x]`.
    Atan2([ExprId; 2]),
}

/// Hashes a rational by its numerator and denominator, which are kept reduced with a positive
/// denominator, so equal rationals hash alike. (num-rational's own `Hash` recurses once per partial
/// quotient of the continued fraction: thousands of frames for a number of thousands of digits.)
fn hash_rational<H: Hasher>(r: &Rational, state: &mut H) {
    r.numer().hash(state);
    r.denom().hash(state);
}

impl Hash for Node {
    fn hash<H: Hasher>(&self, state: &mut H) {
        std::mem::discriminant(self).hash(state);
        match self {
            Node::Num(r) => hash_rational(r, state),
            Node::Sym(s) => s.hash(state),
            Node::Add(xs) | Node::Mul(xs) => xs.hash(state),
            Node::Pow(b, e) => {
                b.hash(state);
                hash_rational(e, state);
            }
            Node::Call(f, a) => {
                f.hash(state);
                a.hash(state);
            }
            Node::Atan2(yx) => yx.hash(state),
        }
    }
}

impl Node {
    /// The children of the node, in order.
    pub fn children(&self) -> &[ExprId] {
        match self {
            Node::Num(_) | Node::Sym(_) => &[],
            Node::Add(xs) | Node::Mul(xs) => xs,
            Node::Pow(b, _) => std::slice::from_ref(b),
            Node::Call(_, a) => std::slice::from_ref(a),
            Node::Atan2(yx) => yx,
        }
    }
}

/// Creates an exact rational from an integer.
pub fn int(value: i64) -> Rational {
    Rational::from_integer(BigInt::from(value))
}

/// Creates an exact rational `numer / denom` (`denom != 0`).
pub fn ratio(numer: i64, denom: i64) -> Rational {
    Rational::new(BigInt::from(numer), BigInt::from(denom))
}

/// The canonical text of an exact rational (`3`, `0.4279`, `1/3`).
pub fn display_rational(r: &Rational) -> String {
    super::display::format_rational(r)
}

/// A rational for a message: its canonical text when short, else its order of magnitude (`of order
/// 1e600`), so an error stays one readable line.
pub fn short_rational(r: &Rational) -> String {
    let text = display_rational(r);
    if text.len() <= 32 {
        return text;
    }
    let digits = |x: &BigInt| x.magnitude().to_string().len() as i64;
    let exponent = digits(r.numer()) - digits(r.denom());
    let sign = if r.numer().sign() == num_bigint::Sign::Minus { "-" } else { "" };
    format!("of order {sign}1e{exponent}")
}
