//! Unrolled Newton steps of a pose solve, as expressions: on the dependents (one `sin_cos` per angle
//! per step), or on a polynomial system where the constraints read their angles only through sine
//! and cosine companions, with `sin^2 + cos^2 = 1` for each angle (no trigonometric call on the chain).

use std::collections::HashSet;

use super::Mechanism;
use crate::algebra::matrix::adjugate;
use crate::expr::{AlgebraError, ExprId, SymbolId};

/// Newton's method on polynomial residuals (see `Mechanism::polynomial_system`).
pub(super) struct Poly {
    /// The constraints with companions for sines and cosines, then `sin^2 + cos^2 - 1` per angle.
    eqs: Vec<ExprId>,
    /// Their Jacobian with respect to `unknowns`.
    jac: Vec<Vec<ExprId>>,
    /// The dependents that are not angles, then each angle's sine and cosine companions.
    unknowns: Vec<SymbolId>,
    /// Where each unknown sits in the pose layout (dependents, then companions).
    pub positions: Vec<usize>,
}

/// A dependent of nonlinear constraints whose sine and cosine the constraints use.
pub(super) struct Trig {
    /// Its index among the dependents.
    pub index: usize,
    /// The nodes `sin(x)` and `cos(x)`.
    pub nodes: [ExprId; 2],
    /// The companion symbols standing for them.
    pub syms: [SymbolId; 2],
}

impl Mechanism {
    /// The dependents whose sine or cosine the constraints (or their Jacobian) read, with companion
    /// symbols `sin_x`, `cos_x` declared for them.
    pub(super) fn companions(
        &mut self,
        eqs: &[ExprId],
        phix: &[Vec<ExprId>],
        names: &[String],
    ) -> Result<Vec<Trig>, AlgebraError> {
        let mut trig: Vec<Trig> = Vec::new();
        let mut roots: Vec<ExprId> = eqs.to_vec();
        roots.extend(phix.iter().flatten());
        let reach: HashSet<ExprId> = self.pool.reachable(&roots).into_iter().collect();
        for (j, &x) in self.dependents.clone().iter().enumerate() {
            let xe = self.pool.sym(x);
            let nodes = [self.pool.sin(xe), self.pool.cos(xe)];
            if nodes.iter().any(|n| reach.contains(n)) {
                let mut syms = [x; 2];
                for (k, f) in ["sin", "cos"].iter().enumerate() {
                    let name = format!("{f}_{}", names[j]);
                    let name = if self.pool.lookup(&name).is_none() { name } else { format!("__{name}") };
                    syms[k] = self.pool.fresh_intermediate(&name, nodes[k]);
                }
                trig.push(Trig { index: j, nodes, syms });
            }
        }
        Ok(trig)
    }

    /// `iterations` unrolled Newton steps `x <- x - Phi_x(x)^-1 Phi(x)` from `x` (the dependents).
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    pub(super) fn newton(
        &mut self,
        eqs: &[ExprId],
        phix: &[Vec<ExprId>],
        mut x: Vec<ExprId>,
        iterations: usize,
        prefix: &str,
    ) -> Result<Vec<ExprId>, AlgebraError> {
        let xs = self.dependents.clone();
        let nx = xs.len();
        let zero = self.pool.zero();
        // Names of the iterates: each step's values are named symbols, so the next step reads them as
        // atoms (a sum substituted into a scaled term would otherwise be multiplied out at every use).
        let bases: Vec<String> = xs.iter().map(|&x| self.name_of(x)).collect();
        for step in 0..iterations {
            let map: Vec<(SymbolId, ExprId)> = xs.iter().copied().zip(x.iter().copied()).collect();
            let mut a = vec![vec![zero; nx]; nx];
            let mut r = vec![zero; nx];
            for i in 0..nx {
                r[i] = self.pool.subst(eqs[i], &map)?;
                for j in 0..nx {
                    a[i][j] = self.pool.subst(phix[i][j], &map)?;
                }
            }
            let (d, ad) = adjugate(&mut self.pool, &a)?;
            let inv = self.pool.powi(d, -1)?;
            let mut next = Vec::with_capacity(nx);
            for j in 0..nx {
                let terms: Vec<ExprId> = (0..nx).map(|i| self.pool.mul2(ad[j][i], r[i])).collect();
                let sum = self.pool.add(&terms);
                let delta = self.pool.mul2(sum, inv);
                next.push(self.pool.sub(x[j], delta));
            }
            if step + 1 < iterations {
                for (k, e) in next.iter_mut().enumerate() {
                    let mut name = format!("{prefix}{}_{}", bases[k], step + 1);
                    while self.pool.lookup(&name).is_some() {
                        name.insert(0, '_');
                    }
                    let sym = self.pool.fresh_intermediate(&name, *e);
                    *e = self.pool.sym(sym);
                }
            }
            x = next;
        }
        Ok(x)
    }

    /// The polynomial Newton system of [`Mechanism::solve_nonlinear`], when the constraints `eqs` (with
    /// the companions of `trig` in place of sines and cosines) no longer read the angles themselves and
    /// the unknowns are at most three; `None` otherwise (plain Newton on the dependents then).
    pub(super) fn polynomial_system(&mut self, eqs: &[ExprId], trig: &[Trig]) -> Result<Option<Poly>, AlgebraError> {
        if trig.is_empty() {
            return Ok(None);
        }
        let nx = self.dependents.len();
        let mut free = std::collections::HashSet::new();
        for &e in eqs {
            free.extend(self.pool.free_symbols(e));
        }
        if trig.iter().any(|t| free.contains(&self.dependents[t.index])) || nx + trig.len() > 3 {
            return Ok(None);
        }
        let mut unknowns = Vec::new();
        let mut positions = Vec::new();
        for j in 0..nx {
            if !trig.iter().any(|t| t.index == j) {
                unknowns.push(self.dependents[j]);
                positions.push(j);
            }
        }
        let mut all = eqs.to_vec();
        for (t_index, t) in trig.iter().enumerate() {
            for k in 0..2 {
                unknowns.push(t.syms[k]);
                positions.push(nx + 2 * t_index + k);
            }
            let (sv, cv) = (self.pool.sym(t.syms[0]), self.pool.sym(t.syms[1]));
            let s2 = self.pool.powi(sv, 2)?;
            let c2 = self.pool.powi(cv, 2)?;
            let minus_one = self.pool.int(-1);
            all.push(self.pool.add(&[s2, c2, minus_one]));
        }
        let mut jac = vec![Vec::with_capacity(unknowns.len()); all.len()];
        for (i, &e) in all.iter().enumerate() {
            for &u in &unknowns {
                jac[i].push(self.pool.diff(e, u)?);
            }
        }
        Ok(Some(Poly { eqs: all, jac, unknowns, positions }))
    }

    /// Newton steps in the pose layout (dependents, then companions): polynomial when `poly` is
    /// given, else on the dependents alone ([`Mechanism::newton`]; there are no companions then).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn iterate(
        &mut self,
        poly: &Option<Poly>,
        eqs: &[ExprId],
        phix: &[Vec<ExprId>],
        trig: &[Trig],
        x: Vec<ExprId>,
        iterations: usize,
        prefix: &str,
    ) -> Result<Vec<ExprId>, AlgebraError> {
        match poly {
            None => self.newton(eqs, phix, x, iterations, prefix),
            Some(p) => self.newton_poly(p, trig, x, iterations, prefix),
        }
    }

    /// `iterations` Newton steps on the polynomial system `p`, in the pose layout; the angles of `trig`
    /// are `atan2(sin, cos)` of the result (they are not unknowns).
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    pub(super) fn newton_poly(
        &mut self,
        p: &Poly,
        trig: &[Trig],
        mut x: Vec<ExprId>,
        iterations: usize,
        prefix: &str,
    ) -> Result<Vec<ExprId>, AlgebraError> {
        let n = p.unknowns.len();
        let bases: Vec<String> = p.unknowns.iter().map(|&u| self.name_of(u)).collect();
        for step in 0..iterations {
            let map: Vec<(SymbolId, ExprId)> = p.unknowns.iter().zip(&p.positions).map(|(&u, &k)| (u, x[k])).collect();
            let mut a = vec![Vec::with_capacity(n); n];
            let mut r = Vec::with_capacity(n);
            for i in 0..n {
                r.push(self.pool.subst(p.eqs[i], &map)?);
                for j in 0..n {
                    let v = self.pool.subst(p.jac[i][j], &map)?;
                    a[i].push(v);
                }
            }
            let (d, ad) = adjugate(&mut self.pool, &a)?;
            let inv = self.pool.powi(d, -1)?;
            for u in 0..n {
                let terms: Vec<ExprId> = (0..n).map(|i| self.pool.mul2(ad[u][i], r[i])).collect();
                let sum = self.pool.add(&terms);
                let delta = self.pool.mul2(sum, inv);
                let k = p.positions[u];
                let next = self.pool.sub(x[k], delta);
                x[k] = if step + 1 < iterations {
                    let mut name = format!("{prefix}{}_{}", bases[u], step + 1);
                    while self.pool.lookup(&name).is_some() {
                        name.insert(0, '_');
                    }
                    let sym = self.pool.fresh_intermediate(&name, next);
                    self.pool.sym(sym)
                } else {
                    next
                };
            }
        }
        let nx = self.dependents.len();
        for (t_index, t) in trig.iter().enumerate() {
            x[t.index] = self.pool.atan2(x[nx + 2 * t_index], x[nx + 2 * t_index + 1]);
        }
        Ok(x)
    }
}
