//! The expression pool: typed ids into one flat, hash-consed store of canonical nodes.
//!
//! Every node's children have smaller ids than the node itself (children-first order), so a forward
//! pass over ids visits operands before their users. Construction canonicalises: n-ary sums and products
//! are flattened and sorted, like terms and like factors are merged with exact rational coefficients,
//! and `x + 0`, `x * 1`, `x ^ 1` never survive. Two structurally equal expressions therefore have the
//! same id, which makes equality a comparison of `u32`s and CSE free.

mod display;
mod order;
mod parse;

use crate::hash::FxHashMap as HashMap;

use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{One, Signed, ToPrimitive, Zero};

pub use display::DisplayExpr;
pub use parse::{ParseError, ParseErrorKind};

use crate::error::AlgebraError;

/// A rewrite step of [`Pool::rebuild`]: given a node's id and its rebuilt children, a replacement, or
/// `None` to keep the node (with the new children).
pub type RebuildFn<'a> = dyn FnMut(&mut Pool, ExprId, &[ExprId]) -> Result<Option<ExprId>, AlgebraError> + 'a;

/// Exact rational numbers, the coefficients of every expression.
pub type Rational = num_rational::BigRational;

/// Id of an expression in a [`Pool`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct ExprId(u32);

impl ExprId {
    /// Index into the pool's node vector.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Id of a symbol in a [`Pool`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct SymbolId(u32);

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
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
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

/// The store of all expressions and symbols of one derivation.
#[derive(Clone, Debug)]
pub struct Pool {
    nodes: Vec<Node>,
    memo: HashMap<Node, ExprId>,
    symbols: Vec<Symbol>,
    symbol_ids: HashMap<String, SymbolId>,
    pub(crate) diff_memo: HashMap<(ExprId, SymbolId), ExprId>,
    /// When set, `d(e, x)` in parsed text becomes a fresh intermediate recorded here, defined later as
    /// `∂e/∂x` (a declaration's derivatives must see the partials of its implicit dependents).
    pub(crate) deferred: Option<Vec<(SymbolId, ExprId, SymbolId)>>,
    zero: ExprId,
    one: ExprId,
}

impl Default for Pool {
    fn default() -> Self {
        Self::new()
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

impl Pool {
    /// An empty pool.
    pub fn new() -> Pool {
        let mut pool = Pool {
            nodes: Vec::new(),
            memo: HashMap::default(),
            symbols: Vec::new(),
            symbol_ids: HashMap::default(),
            diff_memo: HashMap::default(),
            deferred: None,
            zero: ExprId(0),
            one: ExprId(0),
        };
        pool.zero = pool.intern(Node::Num(Rational::zero()));
        pool.one = pool.intern(Node::Num(Rational::one()));
        pool
    }

    /// Number of nodes in the pool.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the pool holds no nodes (never: 0 and 1 are always present).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node of an id.
    pub fn node(&self, id: ExprId) -> &Node {
        &self.nodes[id.index()]
    }

    fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        debug_assert!(node.children().iter().all(|c| c.index() < self.nodes.len()), "children-first order");
        let id = ExprId(u32::try_from(self.nodes.len()).expect("more than 2^32 nodes"));
        self.nodes.push(node.clone());
        self.memo.insert(node, id);
        id
    }

    // ----- symbols -----

    /// Declares a symbol, or returns the existing one of that name.
    ///
    /// Returns [`AlgebraError::SymbolKindConflict`] when the name exists with another kind.
    pub fn declare(&mut self, name: &str, kind: SymbolKind) -> Result<SymbolId, AlgebraError> {
        if let Some(&id) = self.symbol_ids.get(name) {
            let existing = self.symbols[id.index()].kind;
            if existing != kind {
                return Err(AlgebraError::SymbolKindConflict { name: name.to_string(), existing, requested: kind });
            }
            return Ok(id);
        }
        let id = SymbolId(u32::try_from(self.symbols.len()).expect("more than 2^32 symbols"));
        self.symbols.push(Symbol { name: name.to_string(), kind, definition: None, partials: None });
        self.symbol_ids.insert(name.to_string(), id);
        Ok(id)
    }

    /// Declares a constant with an exact value. The value must contain only numbers and other constants.
    pub fn declare_constant(&mut self, name: &str, value: ExprId) -> Result<SymbolId, AlgebraError> {
        let id = self.declare(name, SymbolKind::Constant)?;
        let folded = self.fold_constants(value)?;
        if !self.free_symbols(folded).is_empty() {
            return Err(AlgebraError::NotConstant { name: name.to_string() });
        }
        match self.eval_exact_f64(folded) {
            Some(v) if v.is_finite() => {}
            _ => return Err(AlgebraError::NonFiniteConstant { name: name.to_string() }),
        }
        self.symbols[id.index()].definition = Some(folded);
        Ok(id)
    }

    /// Declares a named intermediate expression.
    pub fn declare_intermediate(&mut self, name: &str, definition: ExprId) -> Result<SymbolId, AlgebraError> {
        let id = self.declare(name, SymbolKind::Intermediate)?;
        self.symbols[id.index()].definition = Some(definition);
        Ok(id)
    }

    /// Gives an intermediate the partial derivatives that differentiation uses for it (the implicit
    /// function theorem's `J = -Phi_x^-1 Phi_q` for dependents of nonlinear constraints). Clears the
    /// derivative memo, whose entries may have treated the symbol as independent.
    pub fn set_partials(&mut self, id: SymbolId, partials: Vec<(SymbolId, ExprId)>) {
        self.symbols[id.index()].partials = Some(partials);
        self.diff_memo.clear();
    }

    /// From now on, `d(e, x)` in parsed text is deferred (see [`Pool::take_deferred`]).
    pub fn defer_derivatives(&mut self) {
        self.deferred.get_or_insert_with(Vec::new);
    }

    /// The deferred derivatives `(symbol, e, x)` parsed so far; define each symbol as `∂e/∂x`.
    pub fn take_deferred(&mut self) -> Vec<(SymbolId, ExprId, SymbolId)> {
        self.deferred.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// The symbol of an id.
    pub fn symbol(&self, id: SymbolId) -> &Symbol {
        &self.symbols[id.index()]
    }

    /// The symbol of a name, if declared.
    pub fn lookup(&self, name: &str) -> Option<SymbolId> {
        self.symbol_ids.get(name).copied()
    }

    /// All symbols in declaration order.
    pub fn symbols(&self) -> impl Iterator<Item = (SymbolId, &Symbol)> {
        self.symbols.iter().enumerate().map(|(i, s)| (SymbolId(i as u32), s))
    }

    // ----- leaves -----

    /// The number 0.
    pub fn zero(&self) -> ExprId {
        self.zero
    }

    /// The number 1.
    pub fn one(&self) -> ExprId {
        self.one
    }

    /// An exact rational number.
    pub fn num(&mut self, value: Rational) -> ExprId {
        self.intern(Node::Num(value))
    }

    /// An integer.
    pub fn int(&mut self, value: i64) -> ExprId {
        self.num(int(value))
    }

    /// A symbol as an expression.
    pub fn sym(&mut self, id: SymbolId) -> ExprId {
        self.intern(Node::Sym(id))
    }

    /// The rational value of a number node.
    pub fn as_num(&self, id: ExprId) -> Option<&Rational> {
        match self.node(id) {
            Node::Num(r) => Some(r),
            _ => None,
        }
    }

    /// The symbol of a symbol node.
    pub fn as_sym(&self, id: ExprId) -> Option<SymbolId> {
        match self.node(id) {
            Node::Sym(s) => Some(*s),
            _ => None,
        }
    }

    // ----- canonical constructors -----

    /// Splits a term into its numeric coefficient and the rest (`3*x*y` → `(3, x*y)`).
    pub fn split_coeff(&mut self, id: ExprId) -> (Rational, ExprId) {
        match self.node(id) {
            Node::Num(r) => (r.clone(), self.one),
            Node::Mul(fs) => {
                if let Node::Num(c) = self.node(fs[0]) {
                    let c = c.clone();
                    let rest: Vec<ExprId> = fs[1..].to_vec();
                    let rest = if rest.len() == 1 { rest[0] } else { self.intern(Node::Mul(rest.into())) };
                    (c, rest)
                } else {
                    (Rational::one(), id)
                }
            }
            _ => (Rational::one(), id),
        }
    }

    /// `coeff * base` where `base` has no numeric coefficient.
    fn term(&mut self, coeff: Rational, base: ExprId) -> ExprId {
        if coeff.is_zero() {
            return self.zero;
        }
        if base == self.one {
            return self.num(coeff);
        }
        if coeff.is_one() {
            return base;
        }
        let c = self.num(coeff);
        let mut fs = vec![c];
        match self.node(base) {
            Node::Mul(bs) => fs.extend(bs.iter().copied()),
            _ => fs.push(base),
        }
        self.intern(Node::Mul(fs.into()))
    }

    /// The non-numeric factors of a term (its key when like terms are merged).
    fn term_key<'a>(&'a self, t: &'a ExprId) -> &'a [ExprId] {
        match self.node(*t) {
            Node::Mul(fs) => match self.node(fs[0]) {
                Node::Num(_) => &fs[1..],
                _ => fs,
            },
            _ => std::slice::from_ref(t),
        }
    }

    /// The numeric coefficient of a term (1 when it has none).
    fn term_coeff(&self, t: ExprId) -> Rational {
        match self.node(t) {
            Node::Mul(fs) => match self.node(fs[0]) {
                Node::Num(c) => c.clone(),
                _ => Rational::one(),
            },
            _ => Rational::one(),
        }
    }

    /// The canonical sum of `terms`.
    pub fn add(&mut self, terms: &[ExprId]) -> ExprId {
        let mut constant: Option<Rational> = None;
        let mut items: Vec<ExprId> = Vec::with_capacity(terms.len());
        let mut stack: Vec<ExprId> = terms.iter().rev().copied().collect();
        while let Some(t) = stack.pop() {
            match self.node(t) {
                Node::Num(r) => {
                    if !r.is_zero() {
                        constant = Some(match constant {
                            Some(c) => c + r,
                            None => r.clone(),
                        });
                    }
                }
                Node::Add(xs) => stack.extend(xs.iter().rev().copied()),
                // A scaled sum inside a sum is flattened: `x + 2*(y + z)` is `x + 2*y + 2*z`.
                Node::Mul(fs) if fs.len() == 2 && matches!(self.node(fs[1]), Node::Add(_)) => {
                    match (self.node(fs[0]).clone(), self.node(fs[1]).clone()) {
                        (Node::Num(c), Node::Add(xs)) => {
                            for &x in xs.iter() {
                                stack.push(self.scale(&c, x));
                            }
                        }
                        _ => items.push(t),
                    }
                }
                _ => items.push(t),
            }
        }
        // Like terms have equal keys; merge each run of equal keys.
        items.sort_by(|a, b| self.term_key(a).cmp(self.term_key(b)));
        let mut out: Vec<ExprId> = Vec::with_capacity(items.len() + 1);
        let mut i = 0;
        while i < items.len() {
            let mut j = i + 1;
            while j < items.len() && self.term_key(&items[j]) == self.term_key(&items[i]) {
                j += 1;
            }
            if j == i + 1 {
                out.push(items[i]);
            } else {
                let mut c = Rational::zero();
                for &t in &items[i..j] {
                    c += self.term_coeff(t);
                }
                if !c.is_zero() {
                    let key = self.term_key(&items[i]).to_vec();
                    let base = if key.len() == 1 { key[0] } else { self.intern(Node::Mul(key.into())) };
                    out.push(self.term(c, base));
                }
            }
            i = j;
        }
        out.sort_by(|&a, &b| self.cmp_expr(a, b));
        if let Some(c) = constant.filter(|c| !c.is_zero()) {
            out.insert(0, self.num(c));
        }
        match out.len() {
            0 => self.zero,
            1 => out[0],
            _ => self.intern(Node::Add(out.into())),
        }
    }

    /// `a + b`.
    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add(&[a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add(&[a, nb])
    }

    /// `-a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        self.scale(&int(-1), a)
    }

    /// `c * a` for an exact rational `c`.
    pub fn scale(&mut self, c: &Rational, a: ExprId) -> ExprId {
        let n = self.num(c.clone());
        self.mul(&[n, a])
    }

    /// The base of a factor (`x` for `x^2`).
    fn factor_base(&self, f: ExprId) -> ExprId {
        match self.node(f) {
            Node::Pow(b, _) => *b,
            _ => f,
        }
    }

    /// The canonical product of `factors`.
    pub fn mul(&mut self, factors: &[ExprId]) -> ExprId {
        let mut coeff = Rational::one();
        let mut items: Vec<ExprId> = Vec::with_capacity(factors.len());
        let mut stack: Vec<ExprId> = factors.iter().rev().copied().collect();
        while let Some(f) = stack.pop() {
            match self.node(f) {
                Node::Num(r) => {
                    if r.is_zero() {
                        return self.zero;
                    }
                    if !r.is_one() {
                        coeff *= r;
                    }
                }
                Node::Mul(xs) => stack.extend(xs.iter().rev().copied()),
                _ => items.push(f),
            }
        }
        items.sort_by_key(|&f| self.factor_base(f));
        // Like factors have equal bases; merge each run of equal bases by adding exponents. Merged
        // powers may fold to numbers (2^(1/2) * 2^(1/2) = 2) or to products that need flattening.
        let mut rest: Vec<ExprId> = Vec::with_capacity(items.len());
        let mut refold = false;
        let mut i = 0;
        while i < items.len() {
            let base = self.factor_base(items[i]);
            let mut j = i + 1;
            while j < items.len() && self.factor_base(items[j]) == base {
                j += 1;
            }
            let p = if j == i + 1 {
                items[i]
            } else {
                let mut e = Rational::zero();
                for &f in &items[i..j] {
                    match self.node(f) {
                        Node::Pow(_, x) => e += x,
                        _ => e += Rational::one(),
                    }
                }
                self.pow_unchecked(base, &e)
            };
            i = j;
            match self.node(p) {
                Node::Num(r) => {
                    if r.is_zero() {
                        return self.zero;
                    }
                    coeff *= r.clone();
                }
                Node::Mul(_) => {
                    refold = true;
                    rest.push(p);
                }
                _ => rest.push(p),
            }
        }
        if refold {
            let c = self.num(coeff);
            rest.push(c);
            return self.mul(&rest);
        }
        if coeff.is_zero() {
            return self.zero;
        }
        rest.sort_by(|&a, &b| self.cmp_factor(a, b));
        let mut out = Vec::with_capacity(rest.len() + 1);
        if !coeff.is_one() {
            out.push(self.num(coeff));
        }
        out.extend(rest);
        match out.len() {
            0 => self.one,
            1 => out[0],
            _ => self.intern(Node::Mul(out.into())),
        }
    }

    /// `a * b`.
    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul(&[a, b])
    }

    /// `a / b`. Fails on division by an exact zero.
    pub fn div(&mut self, a: ExprId, b: ExprId) -> Result<ExprId, AlgebraError> {
        let inv = self.pow(b, &int(-1))?;
        Ok(self.mul(&[a, inv]))
    }

    /// `base ^ exponent` for an exact rational exponent. Fails on `0 ^ negative`.
    pub fn pow(&mut self, base: ExprId, exponent: &Rational) -> Result<ExprId, AlgebraError> {
        if exponent.is_negative() && self.as_num(base).is_some_and(|r| r.is_zero()) {
            return Err(AlgebraError::DivisionByZero);
        }
        Ok(self.pow_unchecked(base, exponent))
    }

    /// `base ^ n` for an integer exponent.
    pub fn powi(&mut self, base: ExprId, n: i64) -> Result<ExprId, AlgebraError> {
        self.pow(base, &int(n))
    }

    /// `sqrt(a)`.
    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        self.pow_unchecked(a, &ratio(1, 2))
    }

    /// Callers guarantee that `base` is not the number 0 when `exponent < 0`.
    pub(crate) fn pow_unchecked(&mut self, base: ExprId, exponent: &Rational) -> ExprId {
        if exponent.is_zero() {
            return self.one;
        }
        if exponent.is_one() {
            return base;
        }
        match self.node(base).clone() {
            Node::Num(r) => self.pow_num(base, &r, exponent),
            Node::Pow(b, e) => {
                // (b^e)^x = b^(e*x) when x is an integer, or when e is not one (then b >= 0 wherever
                // b^e is real). (x^2)^(1/2) = |x| stays as it is.
                if exponent.is_integer() || !e.is_integer() {
                    let ex = e * exponent;
                    self.pow_unchecked(b, &ex)
                } else {
                    self.intern(Node::Pow(base, exponent.clone()))
                }
            }
            Node::Mul(fs) if exponent.is_integer() => {
                let parts: Vec<ExprId> = fs.iter().map(|&f| self.pow_unchecked(f, exponent)).collect();
                self.mul(&parts)
            }
            Node::Mul(_) => {
                let flat = self.flatten_scaled_sum(base);
                if flat == base {
                    self.intern(Node::Pow(base, exponent.clone()))
                } else {
                    self.pow_unchecked(flat, exponent)
                }
            }
            _ => self.intern(Node::Pow(base, exponent.clone())),
        }
    }

    fn pow_num(&mut self, base: ExprId, r: &Rational, exponent: &Rational) -> ExprId {
        if r.is_zero() {
            return self.zero;
        }
        if r.is_one() {
            return self.one;
        }
        let whole = exponent.floor();
        let frac = exponent - &whole;
        let w = whole.to_integer().to_i32();
        let mut value = match w {
            Some(w) if w.unsigned_abs() <= 4096 => rational_powi(r, w),
            _ => return self.intern(Node::Pow(base, exponent.clone())),
        };
        if frac.is_zero() {
            return self.num(value);
        }
        // r^(p/q) with 0 < p/q < 1: exact when r is a perfect q-th power.
        let q = frac.denom().to_u32();
        if let Some(root) = q.and_then(|q| exact_root(r, q)) {
            let p = frac.numer().to_i32().unwrap_or(1);
            value *= rational_powi(&root, p);
            return self.num(value);
        }
        let irr = self.intern(Node::Pow(base, frac));
        if value.is_one() {
            irr
        } else {
            let c = self.num(value);
            self.intern(Node::Mul(vec![c, irr].into()))
        }
    }

    /// A unary function, with the exact values `sin(0) = 0`, `cos(0) = 1`, `tan(0) = 0`, `exp(0) = 1`,
    /// `ln(1) = 0`, `ln(exp(x)) = x`, and the parities `sin(-x) = -sin(x)`, `cos(-x) = cos(x)`,
    /// `tan(-x) = -tan(x)`. Fails on `ln` of an exact non-positive number.
    pub fn call(&mut self, f: Func, arg: ExprId) -> Result<ExprId, AlgebraError> {
        if let Some(r) = self.as_num(arg) {
            let r = r.clone();
            match f {
                Func::Sin | Func::Tan if r.is_zero() => return Ok(self.zero),
                Func::Cos | Func::Exp if r.is_zero() => return Ok(self.one),
                Func::Ln if r.is_one() => return Ok(self.zero),
                Func::Ln if !r.is_positive() => return Err(AlgebraError::LogOfNonPositive),
                _ => {}
            }
        }
        if let (Func::Ln, Node::Call(Func::Exp, x)) = (f, self.node(arg)) {
            return Ok(*x);
        }
        // sin(atan2(y, x)) = y/sqrt(x^2 + y^2), cos(atan2(y, x)) = x/sqrt(x^2 + y^2): so a constant
        // defined as L1*sin(theta0) with theta0 = atan2(ZP0, YP0) is exactly ZP0.
        if let (Func::Sin | Func::Cos, Node::Atan2([y, x])) = (f, self.node(arg)) {
            let (y, x) = (*y, *x);
            let x2 = self.pow_unchecked(x, &int(2));
            let y2 = self.pow_unchecked(y, &int(2));
            let r2 = self.add2(x2, y2);
            if self.as_num(r2).is_some_and(|r| r.is_zero()) {
                return Err(AlgebraError::DivisionByZero);
            }
            let inv_r = self.pow_unchecked(r2, &ratio(-1, 2));
            let side = if f == Func::Sin { y } else { x };
            return Ok(self.mul2(side, inv_r));
        }
        let arg = self.flatten_scaled_sum(arg);
        if matches!(f, Func::Sin | Func::Cos | Func::Tan) && self.odd_sign(arg) {
            let minus = self.neg(arg);
            let pos = self.flatten_scaled_sum(minus);
            let inner = self.call(f, pos)?;
            return Ok(if f == Func::Cos { inner } else { self.neg(inner) });
        }
        Ok(self.intern(Node::Call(f, arg)))
    }

    /// `sin(a)`.
    pub fn sin(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Sin, a).expect("sin is total")
    }

    /// `cos(a)`.
    pub fn cos(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Cos, a).expect("cos is total")
    }

    /// `atan2(y, x)`; `atan2(0, x) = 0` for an exact positive `x`.
    pub fn atan2(&mut self, y: ExprId, x: ExprId) -> ExprId {
        if self.as_num(y).is_some_and(|r| r.is_zero()) && self.as_num(x).is_some_and(|r| r.is_positive()) {
            return self.zero;
        }
        self.intern(Node::Atan2([y, x]))
    }

    /// True when the canonical form of `e` reads with a leading minus (`-x`, `-2*x*y`, `-x + y`
    /// whose first non-numeric term is negative).
    pub fn has_negative_sign(&self, e: ExprId) -> bool {
        match self.node(e) {
            Node::Num(r) => r.is_negative(),
            Node::Mul(fs) => self.as_num(fs[0]).is_some_and(|r| r.is_negative()),
            Node::Add(ts) => {
                let first = ts.iter().find(|&&t| self.as_num(t).is_none()).copied().unwrap_or(ts[0]);
                self.has_negative_sign(first)
            }
            _ => false,
        }
    }

    /// A scaled sum `c*(x + y)` as the sum `c*x + c*y`; anything else as it is. Applied to function
    /// arguments and to bases of fractional powers, where (unlike inside products) it cannot depend on
    /// the order of construction.
    pub fn flatten_scaled_sum(&mut self, e: ExprId) -> ExprId {
        if let Node::Mul(fs) = self.node(e)
            && fs.len() == 2
            && let (Node::Num(c), Node::Add(ts)) = (self.node(fs[0]), self.node(fs[1]))
        {
            let (c, ts) = (c.clone(), ts.clone());
            let scaled: Vec<ExprId> = ts.iter().map(|&t| self.scale(&c, t)).collect();
            return self.add(&scaled);
        }
        e
    }

    /// The sign convention of parities (`sin(-x) = -sin(x)`): exactly one of `e` and `-e` has it, for
    /// every non-zero `e`, so rewriting by parity always terminates in one canonical form.
    pub fn odd_sign(&self, e: ExprId) -> bool {
        match self.node(e) {
            Node::Num(r) => r.is_negative(),
            Node::Mul(fs) => {
                let c_neg = self.as_num(fs[0]).is_some_and(|r| r.is_negative());
                match fs.len() {
                    2 if self.as_num(fs[0]).is_some() && matches!(self.node(fs[1]), Node::Add(_)) => {
                        c_neg != self.odd_sign(fs[1])
                    }
                    _ => c_neg,
                }
            }
            Node::Add(ts) => {
                let first = ts.iter().find(|&&t| self.as_num(t).is_none()).copied().unwrap_or(ts[0]);
                self.odd_sign(first)
            }
            _ => false,
        }
    }

    // ----- queries -----

    /// The symbols that occur in `e` (not looking into definitions), sorted by id.
    pub fn free_symbols(&self, e: ExprId) -> Vec<SymbolId> {
        let mut seen = vec![false; e.index() + 1];
        let mut out = Vec::new();
        let mut stack = vec![e];
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut seen[x.index()], true) {
                continue;
            }
            match self.node(x) {
                Node::Sym(s) => out.push(*s),
                n => stack.extend(n.children()),
            }
        }
        out.sort();
        out.dedup();
        out
    }

    /// True when `e` contains the symbol `s` (not looking into definitions).
    pub fn contains(&self, e: ExprId, s: SymbolId) -> bool {
        self.free_symbols(e).contains(&s)
    }

    /// The ids reachable from `roots`, in increasing (children-first) order.
    pub fn reachable(&self, roots: &[ExprId]) -> Vec<ExprId> {
        let max = roots.iter().map(|r| r.index()).max().map_or(0, |m| m + 1);
        let mut seen = vec![false; max];
        let mut stack: Vec<ExprId> = roots.to_vec();
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut seen[x.index()], true) {
                continue;
            }
            stack.extend(self.node(x).children());
        }
        seen.iter().enumerate().filter(|(_, s)| **s).map(|(i, _)| ExprId(i as u32)).collect()
    }

    /// Number of distinct nodes reachable from `e`.
    pub fn dag_size(&self, e: ExprId) -> usize {
        self.reachable(&[e]).len()
    }

    /// Rebuilds `e` bottom-up, replacing each node by `f(pool, node, rebuilt children)`.
    /// Memoised over the DAG, so shared subexpressions are visited once.
    pub fn rebuild(&mut self, e: ExprId, f: &mut RebuildFn<'_>) -> Result<ExprId, AlgebraError> {
        let order = self.reachable(&[e]);
        let mut map: HashMap<ExprId, ExprId> = HashMap::with_capacity_and_hasher(order.len(), Default::default());
        for id in order {
            let node = self.node(id).clone();
            let kids: Vec<ExprId> = node.children().iter().map(|c| map[c]).collect();
            let new = match f(self, id, &kids)? {
                Some(r) => r,
                None => self.remake(&node, &kids)?,
            };
            map.insert(id, new);
        }
        Ok(map[&e])
    }

    /// The node `node` with its children replaced by `kids`, canonicalised.
    pub fn remake(&mut self, node: &Node, kids: &[ExprId]) -> Result<ExprId, AlgebraError> {
        Ok(match node {
            Node::Num(_) | Node::Sym(_) => self.intern(node.clone()),
            Node::Add(_) => self.add(kids),
            Node::Mul(_) => self.mul(kids),
            Node::Pow(_, e) => self.pow(kids[0], e)?,
            Node::Call(f, _) => self.call(*f, kids[0])?,
            Node::Atan2(_) => self.atan2(kids[0], kids[1]),
        })
    }

    /// Replaces every constant symbol by its exact value.
    pub fn fold_constants(&mut self, e: ExprId) -> Result<ExprId, AlgebraError> {
        self.rebuild(e, &mut |pool, id, _| {
            Ok(match pool.node(id) {
                Node::Sym(s) => {
                    let sym = pool.symbol(*s);
                    match (sym.kind, sym.definition) {
                        (SymbolKind::Constant, Some(v)) => Some(v),
                        _ => None,
                    }
                }
                _ => None,
            })
        })
    }

    /// Replaces every intermediate symbol by its definition, recursively.
    pub fn inline_intermediates(&mut self, e: ExprId) -> Result<ExprId, AlgebraError> {
        let mut cache: HashMap<SymbolId, ExprId> = HashMap::default();
        self.inline_rec(e, &mut cache, 0)
    }

    fn inline_rec(
        &mut self,
        e: ExprId,
        cache: &mut HashMap<SymbolId, ExprId>,
        depth: usize,
    ) -> Result<ExprId, AlgebraError> {
        if depth > 256 {
            return Err(AlgebraError::CyclicDefinition);
        }
        let syms: Vec<SymbolId> = self
            .free_symbols(e)
            .into_iter()
            .filter(|&s| self.symbol(s).kind == SymbolKind::Intermediate && self.symbol(s).definition.is_some())
            .collect();
        if syms.is_empty() {
            return Ok(e);
        }
        let mut map = Vec::new();
        for s in syms {
            let v = match cache.get(&s) {
                Some(&v) => v,
                None => {
                    let def = self.symbol(s).definition.expect("filtered");
                    let v = self.inline_rec(def, cache, depth + 1)?;
                    cache.insert(s, v);
                    v
                }
            };
            map.push((s, v));
        }
        self.subst(e, &map)
    }

    /// Exact value of an expression made of numbers only, as `f64` (`None` if symbols remain).
    pub fn eval_exact_f64(&self, e: ExprId) -> Option<f64> {
        if !self.free_symbols(e).is_empty() {
            return None;
        }
        let v = crate::eval::eval_dag(self, e, &|_| None).ok()?;
        Some(v)
    }
}

/// `r ^ n` for an integer `n` (`r != 0` when `n < 0`).
fn rational_powi(r: &Rational, n: i32) -> Rational {
    if n >= 0 { num_traits::pow(r.clone(), n as usize) } else { num_traits::pow(r.recip(), n.unsigned_abs() as usize) }
}

/// The exact `q`-th root of `r`, if `r` is a perfect `q`-th power (real roots only).
fn exact_root(r: &Rational, q: u32) -> Option<Rational> {
    if r.is_negative() && q.is_even() {
        return None;
    }
    let n = r.numer().abs().nth_root(q);
    let d = r.denom().nth_root(q);
    if num_traits::pow(n.clone(), q as usize) != r.numer().abs() || num_traits::pow(d.clone(), q as usize) != *r.denom()
    {
        return None;
    }
    let root = Rational::new(n, d);
    Some(if r.is_negative() { -root } else { root })
}

/// The canonical text of an exact rational (`3`, `0.4279`, `1/3`).
pub fn display_rational(r: &Rational) -> String {
    display::format_rational(r)
}
