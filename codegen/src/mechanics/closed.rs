//! Closed-form poses: nonlinear constraints that can be solved one dependent at a time, each a
//! quadratic (or linear) equation in it once the dependents solved before are substituted, with the
//! root chosen by the design values. A slider-crank's piston position is one. The closed form is a
//! candidate start of the certified pose solve (zero Newton steps when it is accurate enough).

use super::Mechanism;
use super::pose::Design;
use crate::expr::{AlgebraError, ExprId, Rational, SymbolId};
use num_traits::ToPrimitive;

impl Mechanism {
    /// The dependents in closed form (expressions of the coordinates and parameters), or `None` when
    /// the constraints `eqs` are not solvable one quadratic at a time or no root meets the design
    /// values.
    pub(super) fn closed_form(&mut self, eqs: &[ExprId], design: &Design) -> Result<Option<Vec<ExprId>>, AlgebraError> {
        let xs = self.dependents.clone();
        let mut solved: Vec<Option<ExprId>> = vec![None; xs.len()];
        let mut used = vec![false; eqs.len()];
        for _ in 0..xs.len() {
            let subst: Vec<(SymbolId, ExprId)> =
                xs.iter().zip(&solved).filter_map(|(&x, s)| s.map(|s| (x, s))).collect();
            let mut progress = false;
            for (i, &eq) in eqs.iter().enumerate() {
                if used[i] {
                    continue;
                }
                let e = self.pool.subst(eq, &subst)?;
                let free: Vec<usize> =
                    (0..xs.len()).filter(|&j| solved[j].is_none() && self.pool.contains(e, xs[j])).collect();
                let [j] = free[..] else { continue };
                let Some(root) = self.quadratic_root(e, xs[j], design)? else { continue };
                solved[j] = Some(root);
                used[i] = true;
                progress = true;
                break;
            }
            if !progress {
                return Ok(None);
            }
        }
        Ok(solved.into_iter().collect())
    }

    /// The root of `e = 0`, quadratic or linear in `x` with coefficients free of `x`, that equals the
    /// design value of `x` at the design point; written so that the design point's root involves no
    /// cancellation.
    fn quadratic_root(&mut self, e: ExprId, x: SymbolId, design: &Design) -> Result<Option<ExprId>, AlgebraError> {
        let parts = self.pool.collect(e, x)?;
        let mut coef = [self.pool.zero(); 3];
        for (k, c) in parts {
            let power = if k.is_integer() { k.to_integer().to_usize() } else { None };
            let Some(power) = power.filter(|&p| p <= 2) else { return Ok(None) };
            if self.pool.contains(c, x) {
                return Ok(None);
            }
            coef[power] = c;
        }
        let [c0, c1, c2] = coef;
        let target = design.value_of(self, x);
        let at = |m: &mut Mechanism, v: ExprId| design.eval_expr(m, v);
        if c2 == self.pool.zero() {
            if c1 == self.pool.zero() {
                return Ok(None);
            }
            let neg = self.pool.neg(c0);
            let root = self.pool.div(neg, c1)?;
            return Ok(matches(at(self, root), target).then_some(root));
        }
        // disc = c1^2 - 4 c0 c2, expanded when that is no larger (like terms cancel: sin^2 + cos^2).
        let b2 = self.pool.powi(c1, 2)?;
        let four = self.pool.int(4);
        let ac = self.pool.mul(&[four, c0, c2]);
        let disc = self.pool.sub(b2, ac);
        let expanded = self.pool.expand(disc)?;
        let disc = if self.pool.dag_size(expanded) <= self.pool.dag_size(disc) { expanded } else { disc };
        let root_disc = self.pool.sqrt(disc);
        let minus_b = self.pool.neg(c1);
        for sign in [1i64, -1] {
            let signed = self.pool.scale(&Rational::from_integer(sign.into()), root_disc);
            // (-b + s sqrt(D)) / (2a) and the same root as 2c / (-b - s sqrt(D)).
            let num = self.pool.add2(minus_b, signed);
            let other = self.pool.sub(minus_b, signed);
            let two = self.pool.int(2);
            let den = self.pool.mul2(two, c2);
            let standard = self.pool.div(num, den)?;
            if !matches(at(self, standard), target) {
                continue;
            }
            let (n_value, o_value) = (at(self, num).unwrap_or(0.0), at(self, other).unwrap_or(0.0));
            if n_value.abs() >= o_value.abs() || o_value == 0.0 {
                return Ok(Some(standard));
            }
            let two_c = self.pool.mul2(two, c0);
            return Ok(Some(self.pool.div(two_c, other)?));
        }
        Ok(None)
    }
}

/// True when a root's value at the design point is the design value.
fn matches(value: Option<f64>, target: Option<f64>) -> bool {
    match (value, target) {
        (Some(v), Some(t)) => (v - t).abs() <= 1e-9 * t.abs().max(1.0),
        _ => false,
    }
}
