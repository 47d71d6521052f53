//! Taylor series about a point, and the small-angle rewrite built on it.

use crate::expr::AlgebraError;
use crate::expr::{ExprId, Func, Node, Pool, Rational, SymbolId, SymbolKind, int};

impl Pool {
    /// The Taylor polynomial of `e` of total order `order` in the variables of `point`, about the
    /// values given there: `sum_{j <= order} (1/j!) (d/de)^j e(p + eps (x - p)) |_{eps = 0}`.
    /// Intermediates are opaque: inline the ones that depend on the variables first.
    pub fn taylor(&mut self, e: ExprId, point: &[(SymbolId, ExprId)], order: u32) -> Result<ExprId, AlgebraError> {
        let eps = self.declare("__taylor_eps", SymbolKind::Parameter)?;
        let eps_e = self.sym(eps);
        let mut map = Vec::with_capacity(point.len());
        for &(x, p) in point {
            let xe = self.sym(x);
            let dx = self.sub(xe, p);
            let step = self.mul2(eps_e, dx);
            map.push((x, self.add2(p, step)));
        }
        let mut g = self.subst(e, &map)?;
        let zero = self.zero();
        let mut terms = Vec::new();
        let mut factorial = int(1);
        for j in 0..=order {
            if j > 0 {
                g = self.diff(g, eps)?;
                factorial *= int(i64::from(j));
            }
            let at0 = self.subst(g, &[(eps, zero)])?;
            let c: Rational = factorial.recip();
            terms.push(self.scale(&c, at0));
        }
        Ok(self.add(&terms))
    }

    /// The first-order Taylor polynomial of `e` about `point`.
    pub fn linearize(&mut self, e: ExprId, point: &[(SymbolId, ExprId)]) -> Result<ExprId, AlgebraError> {
        self.taylor(e, point, 1)
    }

    /// Replaces each `sin`, `cos` and `tan` whose argument depends on `angles` by its first-order
    /// Taylor polynomial in those angles about 0: `sin(beta)` → `beta`, `cos(beta)` → `1`,
    /// `sin(t0 + theta)` → `sin(t0) + cos(t0)*theta`.
    pub fn small_angle(&mut self, e: ExprId, angles: &[SymbolId]) -> Result<ExprId, AlgebraError> {
        let zero = self.zero();
        let point: Vec<(SymbolId, ExprId)> = angles.iter().map(|&a| (a, zero)).collect();
        self.rebuild(e, &mut |pool, id, kids| {
            Ok(match pool.node(id).clone() {
                Node::Call(f @ (Func::Sin | Func::Cos | Func::Tan), _) => {
                    let arg = kids[0];
                    if angles.iter().any(|&a| pool.contains(arg, a)) {
                        let call = pool.call(f, arg)?;
                        Some(pool.taylor(call, &point, 1)?)
                    } else {
                        None
                    }
                }
                _ => None,
            })
        })
    }
}
