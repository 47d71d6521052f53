//! Structural rewrites: substitution, expansion, collection by a variable, and truncation to a total
//! degree (how "drop products of velocities" is done).

use std::collections::{BTreeMap, HashMap};

use num_traits::{Signed, ToPrimitive, Zero};

use crate::expr::AlgebraError;
use crate::expr::{ExprId, Node, Pool, Rational, SymbolId, int};

impl Pool {
    /// Replaces each symbol `s` of `map` by its expression, simultaneously.
    pub fn subst(&mut self, e: ExprId, map: &[(SymbolId, ExprId)]) -> Result<ExprId, AlgebraError> {
        let lookup: HashMap<SymbolId, ExprId> = map.iter().copied().collect();
        self.subst_map(e, &lookup)
    }

    /// [`Pool::subst`] with the map built once (for many substitutions of one map).
    pub fn subst_map(&mut self, e: ExprId, lookup: &HashMap<SymbolId, ExprId>) -> Result<ExprId, AlgebraError> {
        self.rebuild(e, &mut |pool, id, _| {
            Ok(match pool.node(id) {
                Node::Sym(s) => lookup.get(s).copied(),
                _ => None,
            })
        })
    }

    /// Replaces every occurrence of the subexpression `from` by `to`.
    pub fn replace(&mut self, e: ExprId, from: ExprId, to: ExprId) -> Result<ExprId, AlgebraError> {
        self.rebuild(e, &mut |_, id, _| Ok((id == from).then_some(to)))
    }

    /// Multiplies out products of sums and positive integer powers of sums, everywhere (also inside
    /// function arguments and denominators).
    pub fn expand(&mut self, e: ExprId) -> Result<ExprId, AlgebraError> {
        self.rebuild(e, &mut |pool, id, kids| {
            Ok(match pool.node(id).clone() {
                Node::Mul(_) => Some(pool.expand_product(kids)),
                Node::Pow(_, x) if x.is_integer() && x.is_positive() => {
                    let n = x.to_integer().to_usize().unwrap_or(1);
                    if matches!(pool.node(kids[0]), Node::Add(_)) && n <= 64 {
                        Some(pool.expand_product(&vec![kids[0]; n]))
                    } else {
                        None
                    }
                }
                Node::Pow(_, x) if x.is_integer() && x.is_negative() => {
                    let n = (-x).to_integer().to_usize().unwrap_or(1);
                    if matches!(pool.node(kids[0]), Node::Add(_)) && n <= 64 && n > 1 {
                        let d = pool.expand_product(&vec![kids[0]; n]);
                        Some(pool.powi(d, -1)?)
                    } else {
                        None
                    }
                }
                _ => None,
            })
        })
    }

    /// The expanded product of `factors`, each already expanded.
    fn expand_product(&mut self, factors: &[ExprId]) -> ExprId {
        let mut acc: Vec<ExprId> = vec![self.one()];
        let mut plain: Vec<ExprId> = Vec::new();
        for &f in factors {
            match self.node(f).clone() {
                Node::Add(ts) => {
                    let mut next = Vec::with_capacity(acc.len() * ts.len());
                    for &a in &acc {
                        for &t in ts.iter() {
                            next.push(self.mul2(a, t));
                        }
                    }
                    acc = next;
                }
                Node::Pow(b, x) if x.is_integer() && x.is_positive() && matches!(self.node(b), Node::Add(_)) => {
                    let n = x.to_integer().to_usize().unwrap_or(1);
                    let ex = self.expand_product(&vec![b; n]);
                    let Node::Add(ts) = self.node(ex).clone() else {
                        plain.push(ex);
                        continue;
                    };
                    let mut next = Vec::with_capacity(acc.len() * ts.len());
                    for &a in &acc {
                        for &t in ts.iter() {
                            next.push(self.mul2(a, t));
                        }
                    }
                    acc = next;
                }
                _ => plain.push(f),
            }
        }
        let p = self.mul(&plain);
        let terms: Vec<ExprId> = acc.into_iter().map(|a| self.mul2(a, p)).collect();
        self.add(&terms)
    }

    /// The terms of `e` (the operands of a sum, or `e` itself).
    pub fn terms_of(&self, e: ExprId) -> Vec<ExprId> {
        match self.node(e) {
            Node::Add(ts) => ts.to_vec(),
            _ if e == self.zero() => Vec::new(),
            _ => vec![e],
        }
    }

    /// The factors of a term (the operands of a product, or the term itself).
    pub fn factors_of(&self, e: ExprId) -> Vec<ExprId> {
        match self.node(e) {
            Node::Mul(fs) => fs.to_vec(),
            _ => vec![e],
        }
    }

    /// Splits a term into `x`'s exponent and the rest: `3*x^2*y` → `(2, 3*y)`.
    fn split_power_of(&mut self, term: ExprId, x: ExprId) -> (Rational, ExprId) {
        let mut k = Rational::zero();
        let mut rest = Vec::new();
        for f in self.factors_of(term) {
            match self.node(f) {
                _ if f == x => k += int(1),
                Node::Pow(b, e) if *b == x => k += e.clone(),
                _ => rest.push(f),
            }
        }
        (k, self.mul(&rest))
    }

    /// The expanded `e` as coefficients of powers of the symbol `x`: `e = sum_k c_k * x^k`, in
    /// increasing `k`. Coefficients may still contain `x` inside non-polynomial parts (`sin(x)`).
    pub fn collect(&mut self, e: ExprId, x: SymbolId) -> Result<Vec<(Rational, ExprId)>, AlgebraError> {
        let ex = self.expand(e)?;
        let xs = self.sym(x);
        let mut by_power: BTreeMap<Rational, Vec<ExprId>> = BTreeMap::new();
        for t in self.terms_of(ex) {
            let (k, rest) = self.split_power_of(t, xs);
            by_power.entry(k).or_default().push(rest);
        }
        Ok(by_power.into_iter().map(|(k, ts)| (k, self.add(&ts))).collect())
    }

    /// `e` rewritten as `sum_k c_k * x^k` with each coefficient collected (not distributed).
    pub fn collected(&mut self, e: ExprId, x: SymbolId) -> Result<ExprId, AlgebraError> {
        let xs = self.sym(x);
        let parts = self.collect(e, x)?;
        let mut terms = Vec::with_capacity(parts.len());
        for (k, c) in parts {
            let p = self.pow(xs, &k)?;
            terms.push(self.mul2(c, p));
        }
        Ok(self.add(&terms))
    }

    /// The coefficient of `x^k` in the expanded `e`.
    pub fn coefficient(&mut self, e: ExprId, x: SymbolId, k: i64) -> Result<ExprId, AlgebraError> {
        let k = int(k);
        Ok(self.collect(e, x)?.into_iter().find(|(j, _)| *j == k).map_or(self.zero(), |(_, c)| c))
    }

    /// Total degree of each term of the expanded `e` in `vars`; fails when a variable occurs other than
    /// as a non-negative integer power of itself.
    pub fn degrees_in(&mut self, e: ExprId, vars: &[SymbolId]) -> Result<Vec<(u32, ExprId)>, AlgebraError> {
        let ex = self.expand(e)?;
        let var_ids: Vec<ExprId> = vars.iter().map(|&v| self.sym(v)).collect();
        let mut out = Vec::new();
        for t in self.terms_of(ex) {
            let mut deg = 0u32;
            for f in self.factors_of(t) {
                let (base, k) = match self.node(f) {
                    Node::Pow(b, k) => (*b, k.clone()),
                    _ => (f, int(1)),
                };
                if let Some(i) = var_ids.iter().position(|&v| v == base) {
                    match k.to_integer().to_u32() {
                        Some(k2) if k.is_integer() => deg += k2,
                        _ => return Err(self.not_polynomial(vars[i])),
                    }
                } else if let Some(&v) = vars.iter().find(|&&v| self.contains(f, v)) {
                    return Err(self.not_polynomial(v));
                }
            }
            out.push((deg, t));
        }
        Ok(out)
    }

    fn not_polynomial(&self, v: SymbolId) -> AlgebraError {
        AlgebraError::NotPolynomial { variable: self.symbol(v).name.clone() }
    }

    /// The expanded `e` without the terms of total degree above `k` in `vars`. With the velocities as
    /// `vars` and `k = 1` this drops every product of velocities.
    pub fn truncate_degree(&mut self, e: ExprId, vars: &[SymbolId], k: u32) -> Result<ExprId, AlgebraError> {
        let kept: Vec<ExprId> =
            self.degrees_in(e, vars)?.into_iter().filter(|(d, _)| *d <= k).map(|(_, t)| t).collect();
        Ok(self.add(&kept))
    }
}
