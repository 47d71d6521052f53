//! Symbolic solution of linear systems by fraction-free Gauss–Jordan elimination (Bareiss), over
//! polynomials in the system's generators. The solution shares one denominator (the determinant, up to
//! the common factors cancelled at the end), which is how the paper's `S` and `sigma` arise.

use thiserror::Error;

use super::poly::{Poly, gcd};
use super::rational::PolyCtx;
use crate::expr::AlgebraError;
use crate::expr::{ExprId, Pool, SymbolId};

/// Why a linear system has no unique solution.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum SolveError {
    /// A square system whose matrix is singular (its equations are dependent); `column` is the first
    /// unknown that no remaining equation determines.
    #[error("the system is singular: no equation determines unknown {column}")]
    Singular {
        /// Index of the undetermined unknown.
        column: usize,
    },
    /// Fewer independent equations than unknowns.
    #[error("the system is underdetermined: rank {rank} for {unknowns} unknowns")]
    Underdetermined {
        /// Rank of the matrix.
        rank: usize,
        /// Number of unknowns.
        unknowns: usize,
    },
    /// The equations contradict each other; `equation` is one that reduces to `0 = c` with `c != 0`.
    #[error("the system is inconsistent: equation {equation} reduces to 0 = (non-zero)")]
    Inconsistent {
        /// Index of the contradicting equation (in the input order).
        equation: usize,
    },
    /// An equation that is not linear in the unknowns.
    #[error("equation {equation} is not linear in unknown {unknown}")]
    NonLinear {
        /// Index of the equation.
        equation: usize,
        /// Index of the unknown.
        unknown: usize,
    },
    /// An algebra failure while building the system.
    #[error(transparent)]
    Algebra(#[from] AlgebraError),
}

/// The solution `x_j = numerators[j] / denominator` of a linear system.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The unknowns, in the order given.
    pub unknowns: Vec<SymbolId>,
    /// The shared denominator.
    pub denominator: ExprId,
    /// One numerator per unknown.
    pub numerators: Vec<ExprId>,
}

impl Solution {
    /// The value of each unknown, `numerator / denominator`.
    pub fn values(&self, pool: &mut Pool) -> Result<Vec<ExprId>, AlgebraError> {
        self.numerators.iter().map(|&n| pool.div(n, self.denominator)).collect()
    }
}

impl Pool {
    /// Solves the equations `eqs[i] = 0`, linear in `unknowns`, for the unknowns. Intermediates are
    /// opaque here (inline them first to see through them).
    pub fn solve_linear(&mut self, eqs: &[ExprId], unknowns: &[SymbolId]) -> Result<Solution, SolveError> {
        let n = unknowns.len();
        let zero = self.zero();
        let to_zero: Vec<(SymbolId, ExprId)> = unknowns.iter().map(|&u| (u, zero)).collect();
        let mut ctx = PolyCtx::new();
        // Rows of [A | b] as rational functions, then cleared of denominators.
        let mut rows: Vec<Vec<Poly>> = Vec::with_capacity(eqs.len());
        for (i, &eq) in eqs.iter().enumerate() {
            let mut coeffs = Vec::with_capacity(n + 1);
            for (j, &u) in unknowns.iter().enumerate() {
                let a = self.diff(eq, u)?;
                for &v in unknowns {
                    let second = self.diff(a, v)?;
                    if !self.is_zero(second)? {
                        return Err(SolveError::NonLinear { equation: i, unknown: j });
                    }
                }
                coeffs.push(ctx.to_ratfunc(self, a)?);
            }
            let b0 = self.subst(eq, &to_zero)?;
            let b = self.neg(b0);
            coeffs.push(ctx.to_ratfunc(self, b)?);
            let mut lcm = Poly::one();
            for c in &coeffs {
                let g = gcd(&lcm, &c.den);
                lcm = lcm.mul(&c.den.div_exact(&g).expect("gcd divides"));
            }
            rows.push(coeffs.iter().map(|c| c.num.mul(&lcm.div_exact(&c.den).expect("lcm divides"))).collect());
        }
        let m = rows.len();
        let mut order: Vec<usize> = (0..m).collect();
        let mut prev = Poly::one();
        let mut pivots: Vec<usize> = Vec::new();
        let mut r = 0;
        for col in 0..n {
            if r == m {
                break;
            }
            // The simplest non-zero pivot keeps the polynomials small; ties go to the first row.
            let Some(p) = (r..m).filter(|&i| !rows[i][col].is_zero()).min_by_key(|&i| rows[i][col].len()) else {
                continue;
            };
            rows.swap(r, p);
            order.swap(r, p);
            let pivot = rows[r][col].clone();
            for i in 0..m {
                if i == r {
                    continue;
                }
                let factor = rows[i][col].clone();
                let (pivot_row, row) = if i < r {
                    let (a, b) = rows.split_at_mut(r);
                    (&b[0], &mut a[i])
                } else {
                    let (a, b) = rows.split_at_mut(i);
                    (&a[r], &mut b[0])
                };
                for (x, pr) in row.iter_mut().zip(pivot_row.iter()) {
                    let v = pivot.mul(x).sub(&factor.mul(pr));
                    *x = v.div_exact(&prev).expect("Bareiss division is exact");
                }
            }
            // Earlier pivot rows were scaled by pivot/prev; keep them consistent.
            prev = pivot;
            pivots.push(col);
            r += 1;
        }
        let rank = pivots.len();
        if let Some(i) = (rank..m).find(|&i| !rows[i][n].is_zero()) {
            return Err(SolveError::Inconsistent { equation: order[i] });
        }
        if rank < n {
            if m < n {
                return Err(SolveError::Underdetermined { rank, unknowns: n });
            }
            let column = (0..n).find(|c| !pivots.contains(c)).unwrap_or(0);
            return Err(SolveError::Singular { column });
        }
        if n == 0 {
            return Ok(Solution { unknowns: Vec::new(), denominator: self.one(), numerators: Vec::new() });
        }
        // Every pivot row now reads det * x_j = rhs_j.
        let mut den = rows[rank - 1][pivots[rank - 1]].clone();
        let mut nums: Vec<Poly> = (0..n).map(|j| rows[j][n].clone()).collect();
        let mut g = den.clone();
        for num in &nums {
            g = gcd(&g, num);
        }
        if !g.is_one() {
            den = den.div_exact(&g).expect("gcd divides");
            nums = nums.iter().map(|p| p.div_exact(&g).expect("gcd divides")).collect();
        }
        if let Some((_, c)) = den.leading() {
            let inv = c.recip();
            den = den.scale(&inv);
            nums = nums.iter().map(|p| p.scale(&inv)).collect();
        }
        Ok(Solution {
            unknowns: unknowns.to_vec(),
            denominator: ctx.poly_to_expr(self, &den),
            numerators: nums.iter().map(|p| ctx.poly_to_expr(self, p)).collect(),
        })
    }
}
