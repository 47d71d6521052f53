//! The invariant combination of a pose: when every row of the constraints' `Phi_q` is a multiple of one
//! vector `c` (read off a numeric gradient, then proved symbolically), the pose depends on the
//! coordinates only through `s = c . q` (`zu - zs` of a suspension), so it is a function of one
//! variable: certified along a line and fitted by one polynomial.

use super::Mechanism;
use crate::algebra::numeric;
use crate::expr::{AlgebraError, ExprId, Rational};

impl Mechanism {
    /// `c` (with `c[k] = 1`) such that every row of `Phi_q` is proportional to `c` at the design
    /// point and symbolically everywhere, and the index `k`; `None` when there is no such combination.
    pub(super) fn invariant_combination(
        &mut self,
        g: &[Vec<f64>],
        phiq: &[Vec<ExprId>],
    ) -> Result<Option<(Vec<Rational>, usize)>, AlgebraError> {
        let n = g.first().map_or(0, Vec::len);
        if n == 0 {
            return Ok(None);
        }
        let Some(row) = g.iter().max_by(|a, b| numeric::norm(a).total_cmp(&numeric::norm(b))) else { return Ok(None) };
        let k_star = (0..n).max_by(|&a, &b| row[a].abs().total_cmp(&row[b].abs())).unwrap_or(0);
        if row[k_star] == 0.0 {
            return Ok(None);
        }
        let c: Vec<Rational> = row.iter().map(|v| numeric::small_rational(v / row[k_star])).collect();
        for prow in phiq {
            for k in 0..n {
                // c[k] * dPhi/dq[k*] - c[k*] * dPhi/dq[k] == 0, with c[k*] = 1.
                let a = self.pool.scale(&c[k], prow[k_star]);
                let e = self.pool.sub(a, prow[k]);
                if !self.pool.is_zero(e)? {
                    return Ok(None);
                }
            }
        }
        Ok(Some((c, k_star)))
    }
}
