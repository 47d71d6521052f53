//! Partial derivatives (memoised over the DAG) and the total time derivative.

use crate::expr::AlgebraError;
use std::sync::Arc;

use crate::expr::{ExprId, Func, Node, Pool, SymbolId, SymbolKind, int};
use crate::hash::{FxHashMap, FxHashSet};

/// The memo of [`Pool::dependencies`]: each node's sorted symbols, and the symbols whose definitions
/// were read (a change to one of them invalidates the memo).
#[derive(Clone, Debug, Default)]
pub struct DepsMemo {
    nodes: FxHashMap<ExprId, Arc<[SymbolId]>>,
    symbols: FxHashSet<SymbolId>,
    /// For a node of many operands (a long sum): the positions of the operands that depend on each
    /// symbol, so differentiating it by one symbol does not scan all of them.
    operands: FxHashMap<ExprId, Arc<FxHashMap<SymbolId, Vec<u32>>>>,
}

/// The number of operands from which a node's operands are indexed by their dependencies.
const INDEXED_OPERANDS: usize = 16;

impl Pool {
    /// The partial derivative `∂e/∂x`. Intermediates are differentiated through their definitions
    /// (chain rule), so `d(l, zs)` with `let l = sqrt(B) - L03` is `d(sqrt(B), zs)`.
    ///
    /// Results are memoised per `(node, x)`, so differentiating a DAG costs one visit per node; the
    /// nodes that do not depend on `x` ([`Pool::dependencies`]) are not visited at all, so the
    /// derivatives of a large sparse sum (a chain's Lagrangian) by each of its variables cost what
    /// depends on that variable.
    pub fn diff(&mut self, e: ExprId, x: SymbolId) -> Result<ExprId, AlgebraError> {
        if let Some(&d) = self.diff_memo.get(&(e, x)) {
            return Ok(d);
        }
        // The nodes below `e` that depend on `x` and are not yet differentiated by it, in increasing
        // (children-first) order. A node's derivative is memoised only after its operands', so the
        // walk stops at memoised nodes; the derivative of a node that does not depend on `x` is 0 and
        // creates nothing, so it is neither computed nor stored.
        let mut todo = Vec::new();
        let mut seen = FxHashSet::default();
        let mut stack = vec![e];
        while let Some(y) = stack.pop() {
            if self.diff_memo.contains_key(&(y, x)) || !seen.insert(y) || !self.depends_on(y, x) {
                continue;
            }
            todo.push(y);
            match self.operands_depending_on(y, x) {
                Some(operands) => stack.extend(operands),
                None => stack.extend(self.node(y).children()),
            }
        }
        if todo.is_empty() {
            return Ok(self.zero());
        }
        todo.sort_unstable();
        for id in todo {
            if self.diff_memo.contains_key(&(id, x)) {
                continue;
            }
            let d = self.diff_node(id, x)?;
            self.diff_memo.insert((id, x), d);
        }
        Ok(self.diff_memo[&(e, x)])
    }

    /// The symbols by which `e` may have a nonzero partial derivative, sorted: those it contains,
    /// those of the intermediates' definitions, and the variables of given partials (see
    /// [`Pool::set_partials`]). Every other symbol's derivative is 0, known without differentiating.
    pub fn dependencies(&mut self, e: ExprId) -> Vec<SymbolId> {
        self.deps_of(e).to_vec()
    }

    fn depends_on(&mut self, e: ExprId, x: SymbolId) -> bool {
        self.deps_of(e).binary_search(&x).is_ok()
    }

    /// [`Pool::dependencies`], memoised per node: a post-order walk over the operands and, for an
    /// intermediate, its definition (iterative, as definitions may nest deeply).
    fn deps_of(&mut self, e: ExprId) -> Arc<[SymbolId]> {
        if let Some(d) = self.deps_memo.nodes.get(&e) {
            return d.clone();
        }
        let empty: Arc<[SymbolId]> = Arc::from(Vec::new());
        let mut entered = FxHashSet::default();
        let mut stack = vec![(e, false)];
        while let Some((y, done)) = stack.pop() {
            if self.deps_memo.nodes.contains_key(&y) {
                continue;
            }
            let inputs = self.deps_inputs(y);
            if !done {
                if entered.insert(y) {
                    stack.push((y, true));
                    stack.extend(inputs.into_iter().filter(|c| !entered.contains(c)).map(|c| (c, false)));
                }
                continue;
            }
            // An input still without dependencies is on a cycle of definitions (which validation
            // refuses); it adds nothing.
            let known: Vec<Arc<[SymbolId]>> =
                inputs.iter().filter_map(|c| self.deps_memo.nodes.get(c).cloned()).filter(|d| !d.is_empty()).collect();
            let own: Vec<SymbolId> = match self.node(y) {
                &Node::Sym(s) => {
                    self.deps_memo.symbols.insert(s);
                    let mut own = vec![s];
                    if let Some(partials) = &self.symbol(s).partials {
                        own.extend(partials.iter().map(|(v, _)| *v));
                    }
                    own
                }
                _ => Vec::new(),
            };
            let deps = match (own.is_empty(), known.as_slice()) {
                (true, []) => empty.clone(),
                (true, [one]) => one.clone(),
                _ => {
                    let mut out: Vec<SymbolId> = own;
                    out.extend(known.iter().flat_map(|d| d.iter().copied()));
                    out.sort_unstable();
                    out.dedup();
                    Arc::from(out)
                }
            };
            self.deps_memo.nodes.insert(y, deps);
        }
        self.deps_memo.nodes[&e].clone()
    }

    /// What the dependencies of `e` are made of: its operands, or an intermediate's definition (a
    /// symbol with given partials depends on their variables only, as [`Pool::diff`] reads them).
    fn deps_inputs(&self, e: ExprId) -> Vec<ExprId> {
        match self.node(e) {
            &Node::Sym(s) => {
                let sym = self.symbol(s);
                match (&sym.partials, sym.kind, sym.definition) {
                    (None, SymbolKind::Intermediate, Some(def)) => vec![def],
                    _ => Vec::new(),
                }
            }
            node => node.children().to_vec(),
        }
    }

    /// The operands of `e` that depend on `x`, in order, when `e` has many operands (else `None`: scan
    /// them).
    fn operands_depending_on(&mut self, e: ExprId, x: SymbolId) -> Option<Vec<ExprId>> {
        if self.node(e).children().len() < INDEXED_OPERANDS {
            return None;
        }
        let index = match self.deps_memo.operands.get(&e) {
            Some(index) => index.clone(),
            None => {
                let mut index: FxHashMap<SymbolId, Vec<u32>> = FxHashMap::default();
                let children = self.node(e).children().to_vec();
                for (k, c) in children.into_iter().enumerate() {
                    for &s in self.deps_of(c).iter() {
                        index.entry(s).or_default().push(k as u32);
                    }
                }
                let index = Arc::new(index);
                self.deps_memo.operands.insert(e, index.clone());
                index
            }
        };
        let children = self.node(e).children();
        Some(index.get(&x).map_or_else(Vec::new, |ks| ks.iter().map(|&k| children[k as usize]).collect()))
    }

    /// The memoised derivative of an operand of a node being differentiated; one without a memoised
    /// derivative does not depend on `x` (see [`Pool::diff`]), so it is 0.
    fn derivative_of_operand(&self, c: ExprId, x: SymbolId) -> ExprId {
        self.diff_memo.get(&(c, x)).copied().unwrap_or(self.zero)
    }

    /// The derivative of the sum `id` by `x`: the sum of its operands' (those that depend on `x`).
    fn diff_sum(&mut self, id: ExprId, x: SymbolId) -> ExprId {
        let ds: Vec<ExprId> = match self.operands_depending_on(id, x) {
            Some(operands) => operands.iter().map(|&t| self.derivative_of_operand(t, x)).collect(),
            None => self.node(id).children().iter().map(|&t| self.derivative_of_operand(t, x)).collect(),
        };
        self.add(&ds)
    }

    /// Forgets the memoised dependencies when the definition or the partials of `s` change after a
    /// node that reads `s` was asked about.
    pub(crate) fn definition_changed(&mut self, s: SymbolId) {
        if self.deps_memo.symbols.contains(&s) {
            self.deps_memo = DepsMemo::default();
        }
    }

    fn diff_node(&mut self, id: ExprId, x: SymbolId) -> Result<ExprId, AlgebraError> {
        // A sum is not cloned: it may have many operands, few of which depend on `x`.
        if matches!(self.node(id), Node::Add(_)) {
            return Ok(self.diff_sum(id, x));
        }
        let zero = self.zero();
        let d = |pool: &Pool, c: ExprId| pool.derivative_of_operand(c, x);
        Ok(match self.node(id).clone() {
            Node::Num(_) => zero,
            Node::Sym(s) if s == x => self.one(),
            Node::Sym(s) => {
                let sym = self.symbol(s);
                if let Some(partials) = &sym.partials {
                    return Ok(partials.iter().find(|(v, _)| *v == x).map_or(zero, |(_, d)| *d));
                }
                match (sym.kind, sym.definition) {
                    (SymbolKind::Intermediate, Some(def)) => self.diff(def, x)?,
                    _ => zero,
                }
            }
            Node::Add(_) => self.diff_sum(id, x),
            Node::Mul(fs) => {
                let mut terms = Vec::new();
                for (i, &f) in fs.iter().enumerate() {
                    let df = d(self, f);
                    if df == zero {
                        continue;
                    }
                    let mut parts: Vec<ExprId> =
                        fs.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, &g)| g).collect();
                    parts.push(df);
                    terms.push(self.mul(&parts));
                }
                self.add(&terms)
            }
            Node::Pow(b, r) => {
                let db = d(self, b);
                if db == zero {
                    return Ok(zero);
                }
                let rm1 = &r - int(1);
                let p = self.pow(b, &rm1)?;
                let c = self.num(r);
                self.mul(&[c, p, db])
            }
            Node::Call(f, a) => {
                let da = d(self, a);
                if da == zero {
                    return Ok(zero);
                }
                let outer = match f {
                    Func::Sin => self.cos(a),
                    Func::Cos => {
                        let s = self.sin(a);
                        self.neg(s)
                    }
                    Func::Tan => {
                        let t = self.call(Func::Tan, a)?;
                        let t2 = self.powi(t, 2)?;
                        let one = self.one();
                        self.add2(one, t2)
                    }
                    Func::Exp => id,
                    Func::Ln => self.powi(a, -1)?,
                };
                self.mul2(outer, da)
            }
            Node::Atan2([y, xx]) => {
                let (dy, dx) = (d(self, y), d(self, xx));
                if dy == zero && dx == zero {
                    return Ok(zero);
                }
                // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
                let a = self.mul2(xx, dy);
                let b = self.mul2(y, dx);
                let num = self.sub(a, b);
                let x2 = self.powi(xx, 2)?;
                let y2 = self.powi(y, 2)?;
                let den = self.add2(x2, y2);
                self.div(num, den)?
            }
        })
    }

    /// The total time derivative `d e / dt`. `rates` maps each time-dependent symbol to the symbol of
    /// its rate (coordinate → velocity, velocity → acceleration, input → input derivative); `time`
    /// is the explicit time symbol, if any.
    pub fn time_derivative(
        &mut self,
        e: ExprId,
        rates: &[(SymbolId, SymbolId)],
        time: Option<SymbolId>,
    ) -> Result<ExprId, AlgebraError> {
        let mut terms = Vec::with_capacity(rates.len() + 1);
        let deps = self.dependencies(e);
        for &(s, ds) in rates {
            if deps.binary_search(&s).is_err() {
                continue;
            }
            let p = self.diff(e, s)?;
            if p != self.zero() {
                let r = self.sym(ds);
                terms.push(self.mul2(p, r));
            }
        }
        if let Some(t) = time
            && deps.binary_search(&t).is_ok()
        {
            terms.push(self.diff(e, t)?);
        }
        Ok(self.add(&terms))
    }
}
