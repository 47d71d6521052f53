//! Partial derivatives (memoised over the DAG) and the total time derivative.

use crate::expr::AlgebraError;
use crate::hash::FxHashSet;
use crate::expr::{ExprId, Func, Node, Pool, SymbolId, SymbolKind, int};

impl Pool {
    /// The partial derivative `∂e/∂x`. Intermediates are differentiated through their definitions
    /// (chain rule), so `d(l, zs)` with `let l = sqrt(B) - L03` is `d(sqrt(B), zs)`.
    ///
    /// Results are memoised per `(node, x)`, so differentiating a DAG costs one visit per node.
    pub fn diff(&mut self, e: ExprId, x: SymbolId) -> Result<ExprId, AlgebraError> {
        if let Some(&d) = self.diff_memo.get(&(e, x)) {
            return Ok(d);
        }
        // The nodes below `e` not yet differentiated by `x`, in increasing (children-first) order. A
        // node's derivative is memoised only after its operands', so the walk stops at memoised nodes
        // and repeated derivatives of a large DAG cost only what is new.
        let mut todo = Vec::new();
        let mut seen = FxHashSet::default();
        let mut stack = vec![e];
        while let Some(y) = stack.pop() {
            if self.diff_memo.contains_key(&(y, x)) || !seen.insert(y) {
                continue;
            }
            todo.push(y);
            stack.extend(self.node(y).children());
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
    /// [`Pool::set_partials`]). Every other symbol's derivative is 0, found without differentiating.
    pub fn dependencies(&self, e: ExprId) -> Vec<SymbolId> {
        let mut out = Vec::new();
        let mut seen = FxHashSet::default();
        let mut seen_defs = FxHashSet::default();
        let mut stack = vec![e];
        while let Some(y) = stack.pop() {
            if !seen.insert(y) {
                continue;
            }
            let Node::Sym(s) = self.node(y) else {
                stack.extend(self.node(y).children());
                continue;
            };
            out.push(*s);
            let sym = self.symbol(*s);
            if let Some(partials) = &sym.partials {
                out.extend(partials.iter().map(|(v, _)| *v));
            } else if let (SymbolKind::Intermediate, Some(def)) = (sym.kind, sym.definition)
                && seen_defs.insert(*s)
            {
                stack.push(def);
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    fn diff_node(&mut self, id: ExprId, x: SymbolId) -> Result<ExprId, AlgebraError> {
        let zero = self.zero();
        let d = |pool: &Pool, c: ExprId| pool.diff_memo[&(c, x)];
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
            Node::Add(ts) => {
                let ds: Vec<ExprId> = ts.iter().map(|&t| d(self, t)).collect();
                self.add(&ds)
            }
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
