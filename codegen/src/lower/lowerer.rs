//! The lowerer: expressions of one pool to one SSA list, with value numbering, use counts, user names
//! kept, balanced-tree sums and products, and constants folded.

use crate::hash::{FxHashMap as HashMap, FxHashSet};

use num_traits::{Signed, ToPrimitive};

use super::ssa::{Inst, LowerError, Ssa, Value};
use crate::expr::{ExprId, Func, Node, Pool, Rational, SymbolId, SymbolKind};

/// Lowers expressions of one pool into one SSA list.
pub struct Lowerer<'p> {
    pool: &'p Pool,
    ssa: Ssa,
    done: HashMap<ExprId, Value>,
    /// The subexpressions [`Lowerer::bind`] made inputs (done, but their operands are not).
    bound: FxHashSet<ExprId>,
    dedup: HashMap<(u8, u32, u32, u64), Value>,
    inputs: HashMap<SymbolId, Value>,
    names: HashMap<ExprId, String>,
    uses: HashMap<ExprId, usize>,
    invariant_from: Option<usize>,
}

impl<'p> Lowerer<'p> {
    /// A lowerer for `pool` whose function takes `inputs` (in slot order).
    pub fn new(pool: &'p Pool, inputs: &[SymbolId]) -> Lowerer<'p> {
        let mut lw = Lowerer {
            pool,
            ssa: Ssa::default(),
            done: HashMap::default(),
            bound: FxHashSet::default(),
            dedup: HashMap::default(),
            inputs: HashMap::default(),
            names: HashMap::default(),
            uses: HashMap::default(),
            invariant_from: None,
        };
        for (k, &s) in inputs.iter().enumerate() {
            let name = pool.symbol(s).name.clone();
            lw.ssa.inputs.push(name.clone());
            let v = lw.push(Inst::Input(k as u32));
            lw.ssa.names[v.index()] = Some(name);
            lw.inputs.insert(s, v);
        }
        lw
    }

    /// Makes the input `symbol` stand for the subexpression `e` wherever it occurs (so `sin(beta)` is
    /// read from a pose input instead of computed). `symbol` must be one of the inputs.
    pub fn bind(&mut self, e: ExprId, symbol: SymbolId) {
        if let Some(&v) = self.inputs.get(&symbol) {
            self.done.insert(e, v);
            self.bound.insert(e);
        }
    }

    /// Declares the input slots from `first` on as parameters (constant per parameter set), so products
    /// can be reassociated to put their parameter-only factors together (see [`Ssa::peephole`]).
    pub fn invariant_inputs(&mut self, first: usize) {
        self.invariant_from = Some(first);
    }

    /// Gives the value of `e` a name in the SSA list and the emitted code.
    pub fn name(&mut self, e: ExprId, name: &str) {
        self.names.insert(e, name.to_string());
    }

    /// Lowers all `outputs` together (so use counts, and with them the choice between one reciprocal
    /// and several divisions, see every user), then removes dead code.
    pub fn lower(mut self, outputs: &[(String, ExprId)]) -> Result<Ssa, LowerError> {
        let roots: Vec<ExprId> = outputs.iter().map(|(_, e)| *e).collect();
        self.count_uses(&roots);
        for (name, e) in outputs {
            let v = self.value(*e)?;
            self.ssa.outputs.push((name.clone(), v));
        }
        self.ssa.peephole(self.invariant_from);
        Ok(self.ssa)
    }

    fn count_uses(&mut self, roots: &[ExprId]) {
        let mut all: Vec<ExprId> = roots.to_vec();
        let mut seen_defs: FxHashSet<SymbolId> = FxHashSet::default();
        let mut k = 0;
        while k < all.len() {
            let batch = self.pool.reachable(&all[k..]);
            k = all.len();
            for id in batch {
                if let Node::Sym(s) = self.pool.node(id) {
                    let sym = self.pool.symbol(*s);
                    if let (SymbolKind::Intermediate | SymbolKind::Constant, Some(d)) = (sym.kind, sym.definition)
                        && seen_defs.insert(*s)
                    {
                        all.push(d);
                    }
                }
            }
        }
        for id in self.pool.reachable(&all) {
            for &c in self.pool.node(id).children() {
                *self.uses.entry(c).or_insert(0) += 1;
            }
        }
    }

    fn push(&mut self, inst: Inst) -> Value {
        // Fold instructions on constants.
        let ops = inst.operands();
        let inst = if !ops.is_empty() && ops.iter().all(|v| matches!(self.ssa.insts[v.index()], Inst::Const(_))) {
            let c = inst.apply(
                |v| match self.ssa.insts[v.index()] {
                    Inst::Const(c) => c,
                    _ => f64::NAN,
                },
                &[],
            );
            Inst::Const(c)
        } else {
            inst
        };
        let key = inst.key();
        if let Some(&v) = self.dedup.get(&key) {
            return v;
        }
        let v = Value(self.ssa.insts.len() as u32);
        self.ssa.insts.push(inst);
        self.ssa.names.push(None);
        self.dedup.insert(key, v);
        v
    }

    /// A constant; `what` describes it for the error, and is only called on failure.
    fn konst(&mut self, c: f64, what: impl FnOnce() -> String) -> Result<Value, LowerError> {
        if !c.is_finite() {
            return Err(LowerError::NonFiniteConstant(what()));
        }
        Ok(self.push(Inst::Const(c)))
    }

    fn rational(&mut self, r: &Rational) -> Result<Value, LowerError> {
        let c = r.to_f64().unwrap_or(f64::INFINITY);
        self.konst(c, || crate::expr::short_rational(r))
    }

    /// The value of `e`, lowering it and its operands first.
    pub fn value(&mut self, e: ExprId) -> Result<Value, LowerError> {
        if let Some(&v) = self.done.get(&e) {
            return Ok(v);
        }
        // The nodes below `e` not lowered yet, in increasing (children-first) order. A lowered node's
        // operands were lowered before it, so the walk stops there; a bound node was not lowered, and
        // its operands are visited (and lowered) as if it were not bound.
        let mut todo = Vec::new();
        let mut seen = FxHashSet::default();
        let mut stack = vec![e];
        while let Some(y) = stack.pop() {
            if !seen.insert(y) {
                continue;
            }
            if self.done.contains_key(&y) {
                if !self.bound.contains(&y) {
                    continue;
                }
            } else {
                todo.push(y);
            }
            stack.extend(self.pool.node(y).children());
        }
        todo.sort_unstable();
        for id in todo {
            if self.done.contains_key(&id) {
                continue;
            }
            let v = self.lower_node(id)?;
            if let Some(n) = self.names.get(&id)
                && self.ssa.names[v.index()].is_none()
                && !matches!(self.ssa.insts[v.index()], Inst::Const(_))
            {
                self.ssa.names[v.index()] = Some(n.clone());
            }
            self.done.insert(id, v);
        }
        Ok(self.done[&e])
    }

    fn lower_node(&mut self, id: ExprId) -> Result<Value, LowerError> {
        let pool = self.pool;
        Ok(match pool.node(id) {
            Node::Num(r) => self.rational(r)?,
            Node::Sym(s) => {
                if let Some(&v) = self.inputs.get(s) {
                    return Ok(v);
                }
                let sym = pool.symbol(*s);
                match (sym.kind, sym.definition) {
                    (SymbolKind::Constant | SymbolKind::Intermediate, Some(d)) => {
                        let v = self.value(d)?;
                        if sym.kind == SymbolKind::Intermediate
                            && self.ssa.names[v.index()].is_none()
                            && !matches!(self.ssa.insts[v.index()], Inst::Const(_) | Inst::Input(_))
                        {
                            self.ssa.names[v.index()] = Some(sym.name.clone());
                        }
                        if sym.kind == SymbolKind::Constant && !matches!(self.ssa.insts[v.index()], Inst::Const(_)) {
                            return Err(LowerError::NonFiniteConstant(sym.name.clone()));
                        }
                        v
                    }
                    _ => return Err(LowerError::Unbound(sym.name.clone())),
                }
            }
            Node::Add(ts) => self.lower_sum(ts)?,
            Node::Mul(fs) => self.lower_product(fs)?,
            Node::Pow(b, x) => {
                let b = self.done[b];
                if x.is_negative() {
                    let p = self.power(b, &-x)?;
                    self.push(Inst::Recip(p))
                } else {
                    self.power(b, x)?
                }
            }
            Node::Call(f, a) => {
                let a = self.done[a];
                self.push(match f {
                    Func::Sin => Inst::Sin(a),
                    Func::Cos => Inst::Cos(a),
                    Func::Tan => Inst::Tan(a),
                    Func::Exp => Inst::Exp(a),
                    Func::Ln => Inst::Ln(a),
                })
            }
            Node::Atan2([y, x]) => {
                let (y, x) = (self.done[y], self.done[x]);
                self.push(Inst::Atan2(y, x))
            }
        })
    }

    /// `b ^ x` for `x > 0`: multiplications for integers, a square root for halves, `powf` otherwise.
    fn power(&mut self, b: Value, x: &Rational) -> Result<Value, LowerError> {
        let p = x.numer().to_u64();
        let q = x.denom().to_u64();
        match (p, q) {
            (Some(p), Some(1)) => Ok(self.powi(b, p)),
            (Some(p), Some(2)) => {
                let s = self.push(Inst::Sqrt(b));
                if p == 1 {
                    return Ok(s);
                }
                let whole = self.powi(b, p / 2);
                Ok(self.push(Inst::Mul(whole, s)))
            }
            _ => {
                let e = x.to_f64().unwrap_or(f64::NAN);
                if !e.is_finite() {
                    return Err(LowerError::NonFiniteConstant(crate::expr::short_rational(x)));
                }
                Ok(self.push(Inst::Powf(b, e)))
            }
        }
    }

    /// `b ^ n` by square-and-multiply, sharing the squares.
    fn powi(&mut self, b: Value, n: u64) -> Value {
        match n {
            0 => self.push(Inst::Const(1.0)),
            1 => b,
            _ if n.is_multiple_of(2) => {
                let h = self.powi(b, n / 2);
                self.push(Inst::Mul(h, h))
            }
            _ => {
                let h = self.powi(b, n - 1);
                self.push(Inst::Mul(h, b))
            }
        }
    }

    fn lower_sum(&mut self, ts: &[ExprId]) -> Result<Value, LowerError> {
        let mut pos: Vec<Value> = Vec::new();
        let mut neg: Vec<Value> = Vec::new();
        for &t in ts {
            let negative = self.pool.has_negative_sign(t) && !matches!(self.pool.node(t), Node::Add(_));
            if negative {
                neg.push(self.negated_term(t)?);
            } else {
                pos.push(self.done[&t]);
            }
        }
        // Balanced trees, not chains: the same number of operations with a critical path of log2 of
        // the number of terms (what bounds a latency-bound rhs such as a Newton pose solve).
        let p = self.tree(&pos, Inst::Add);
        let n = self.tree(&neg, Inst::Add);
        Ok(match (p, n) {
            (Some(p), Some(n)) => self.push(Inst::Sub(p, n)),
            (Some(p), None) => p,
            (None, Some(n)) => self.push(Inst::Neg(n)),
            (None, None) => self.push(Inst::Const(0.0)),
        })
    }

    /// `op` over `values` as a balanced tree (pairs of neighbours, level by level), `None` when empty.
    fn tree(&mut self, values: &[Value], op: fn(Value, Value) -> Inst) -> Option<Value> {
        let mut level: Vec<Value> = values.to_vec();
        while level.len() > 1 {
            let mut next = Vec::with_capacity(level.len().div_ceil(2));
            for pair in level.chunks(2) {
                next.push(match *pair {
                    [a, b] => self.push(op(a, b)),
                    [a] => a,
                    _ => unreachable!("chunks of two"),
                });
            }
            level = next;
        }
        level.first().copied()
    }

    /// The value of `-t` for a term `t` with a negative coefficient, without a negation.
    fn negated_term(&mut self, t: ExprId) -> Result<Value, LowerError> {
        match self.pool.node(t) {
            Node::Num(r) => self.rational(&-r),
            Node::Mul(fs) => {
                let Some(c) = self.pool.as_num(fs[0]) else { return Ok(self.done[&t]) };
                let c = -c;
                self.term_value(&c, &fs[1..])
            }
            _ => Ok(self.done[&t]),
        }
    }

    fn lower_product(&mut self, fs: &[ExprId]) -> Result<Value, LowerError> {
        match self.pool.as_num(fs[0]) {
            Some(c) => {
                let c = c.clone();
                self.term_value(&c, &fs[1..])
            }
            None => self.term_value(&Rational::from_integer(1.into()), fs),
        }
    }

    /// `c * prod(fs)`: numerator factors multiplied, single-use denominators divided once, shared
    /// reciprocals (one denominator used by several products) computed once and multiplied.
    fn term_value(&mut self, c: &Rational, fs: &[ExprId]) -> Result<Value, LowerError> {
        let mut num: Vec<Value> = Vec::new();
        let mut den: Vec<Value> = Vec::new();
        for &f in fs {
            match self.pool.node(f) {
                Node::Pow(b, x) if x.is_negative() && self.uses.get(&f).copied().unwrap_or(0) <= 1 => {
                    let b = self.value(*b)?;
                    den.push(self.power(b, &-x)?);
                }
                _ => num.push(self.value(f)?),
            }
        }
        // Constant factors (folded constants such as `sqrt(2)` or a constant symbol's value) merge with
        // the coefficient into one literal.
        let konst = |lw: &Self, v: Value| match lw.ssa.insts[v.index()] {
            Inst::Const(k) => Some(k),
            _ => None,
        };
        let mut scale = c.to_f64().unwrap_or(f64::INFINITY);
        num.retain(|&v| match konst(self, v) {
            Some(k) => {
                scale *= k;
                false
            }
            None => true,
        });
        den.retain(|&v| match konst(self, v) {
            Some(k) => {
                scale /= k;
                false
            }
            None => true,
        });
        let negate = scale == -1.0;
        if scale != 1.0 && !negate {
            let v = self.konst(scale, || crate::expr::short_rational(c))?;
            num.insert(0, v);
        }
        let mut acc = self.tree(&num, Inst::Mul);
        if let Some(d) = self.tree(&den, Inst::Mul) {
            acc = Some(match acc {
                Some(a) => self.push(Inst::Div(a, d)),
                None => self.push(Inst::Recip(d)),
            });
        }
        let acc = match acc {
            Some(a) => a,
            None => self.push(Inst::Const(1.0)),
        };
        Ok(if negate { self.push(Inst::Neg(acc)) } else { acc })
    }
}

/// Lowers `outputs` of a function of `inputs` in one call.
pub fn lower(pool: &Pool, inputs: &[SymbolId], outputs: &[(String, ExprId)]) -> Result<Ssa, LowerError> {
    Lowerer::new(pool, inputs).lower(outputs)
}
