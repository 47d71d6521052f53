//! The fitted Newton start of a pose that depends on one invariant combination of the coordinates: the
//! combination read off the constraint gradients (and proved symbolically), the exact pose traced by
//! continuation, and a polynomial interpolating it at Chebyshev nodes, validated to converge in
//! [`FITTED_ITERATIONS`] Newton steps.

use super::Mechanism;
use super::pose::{FIT_DEGREE, FIT_TRAVEL, FITTED_ITERATIONS};
use crate::algebra::numeric;
use crate::expr::{AlgebraError, ExprId, Rational, SymbolId};

impl Mechanism {
    /// Coefficients (ascending powers of `s`) of polynomials fitted to the exact dependents along the
    /// invariant combination `s` (with `q[k_star] = s`, the other coordinates 0) over
    /// `|s| <= FIT_TRAVEL`, or `None` when [`FITTED_ITERATIONS`] Newton steps from the fit do not reach
    /// the exact pose to 1e-14 everywhere in the range.
    ///
    /// `starts` are the start symbols of `step`, one Newton step as an expression of its start: the `nx`
    /// dependents', then their trigonometric companions' (defined as sin and cos of the dependents'
    /// starts). The exact pose is `step` iterated to convergence, by continuation from s = 0 outwards. The polynomial
    /// interpolates at Chebyshev nodes; its coefficients are rounded to 12 significant digits so the
    /// emitted code does not depend on the last bit of the platform's `sin`.
    pub(super) fn fit_start(
        &self,
        starts: &[SymbolId],
        fitted: &[usize],
        one_step: &[ExprId],
        k_star: usize,
        params: &[(SymbolId, f64)],
    ) -> Option<Vec<Vec<f64>>> {
        let pool = &self.pool;
        let mut fixed: Vec<(SymbolId, f64)> = params.to_vec();
        fixed.extend(self.inputs.iter().chain(&self.input_rates).map(|&u| (u, 0.0)));
        let env_at = |s: f64, values: &[(SymbolId, f64)]| {
            let mut env = fixed.clone();
            env.extend(self.coords.iter().enumerate().map(|(k, &q)| (q, if k == k_star { s } else { 0.0 })));
            env.extend_from_slice(values);
            env
        };
        let eval = |e: ExprId, env: &[(SymbolId, f64)]| {
            crate::expr::eval::eval_dag(pool, e, &|x| env.iter().rev().find(|p| p.0 == x).map(|p| p.1)).ok()
        };
        // The full start for the fitted starts' values `x`: the others from their definitions (the
        // companions of fitted angles, say), which may read the fitted ones.
        let full_start = |s: f64, x: &[f64]| -> Option<Vec<f64>> {
            let bound: Vec<(SymbolId, f64)> = fitted.iter().map(|&k| starts[k]).zip(x.iter().copied()).collect();
            let env = env_at(s, &bound);
            let mut v = vec![0.0; starts.len()];
            for (k, &st) in starts.iter().enumerate() {
                v[k] = match fitted.iter().position(|&f| f == k) {
                    Some(i) => x[i],
                    None => eval(pool.symbol(st).definition?, &env)?,
                };
            }
            Some(v)
        };
        let step = |s: f64, guess: &[f64]| -> Option<Vec<f64>> {
            let bound: Vec<(SymbolId, f64)> = starts.iter().copied().zip(guess.iter().copied()).collect();
            let env = env_at(s, &bound);
            let v: Vec<f64> = one_step.iter().map(|&e| eval(e, &env)).collect::<Option<_>>()?;
            v.iter().all(|x| x.is_finite()).then_some(v)
        };
        let exact = |s: f64, guess: &[f64]| -> Option<Vec<f64>> {
            let mut x = guess.to_vec();
            for _ in 0..60 {
                let next = step(s, &x)?;
                let change = next.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                x = next;
                if change <= 1e-15 {
                    return Some(x);
                }
            }
            None
        };
        // The exact pose on a fine grid of s, by continuation from the design pose.
        let grid = 100usize;
        let s_of = |i: usize| FIT_TRAVEL * (i as f64 - grid as f64) / grid as f64;
        // The design start: the Taylor start at s = 0 (its companions from their definitions).
        let design: Vec<f64> = {
            let env = env_at(0.0, &[]);
            let mut v = Vec::with_capacity(starts.len());
            let mut bound: Vec<(SymbolId, f64)> = Vec::new();
            for &st in starts {
                let mut e = env.clone();
                e.extend_from_slice(&bound);
                let value = eval(pool.symbol(st).definition?, &e)?;
                bound.push((st, value));
                v.push(value);
            }
            v
        };
        let mut poses: Vec<Vec<f64>> = vec![Vec::new(); 2 * grid + 1];
        poses[grid] = exact(0.0, &design)?;
        for i in (0..grid).rev() {
            poses[i] = exact(s_of(i), &poses[i + 1])?;
        }
        for i in grid + 1..=2 * grid {
            poses[i] = exact(s_of(i), &poses[i - 1])?;
        }
        // Interpolation at Chebyshev nodes of t = s / FIT_TRAVEL, from the nearest grid pose.
        let n = FIT_DEGREE + 1;
        let nodes: Vec<f64> =
            (0..n).map(|i| -(std::f64::consts::PI * (2 * i + 1) as f64 / (2 * n) as f64).cos()).collect();
        let node_poses: Vec<Vec<f64>> = nodes
            .iter()
            .map(|&t| {
                let i = ((t * grid as f64).round() as i64 + grid as i64).clamp(0, 2 * grid as i64) as usize;
                exact(t * FIT_TRAVEL, &poses[i])
            })
            .collect::<Option<_>>()?;
        let mut fits = Vec::with_capacity(fitted.len());
        for &j in fitted {
            let a: Vec<Vec<f64>> = nodes.iter().map(|&t| (0..n).map(|p| t.powi(p as i32)).collect()).collect();
            let b: Vec<f64> = node_poses.iter().map(|p| p[j]).collect();
            let coef_t = numeric::solve_dense(a, b)?;
            // Powers of s, rounded to 12 significant digits.
            fits.push(
                coef_t
                    .iter()
                    .enumerate()
                    .map(|(p, &c)| numeric::round_significant(c / FIT_TRAVEL.powi(p as i32), 12))
                    .collect(),
            );
        }
        // Validation on the grid: FITTED_ITERATIONS steps from the fit reach the exact pose.
        let horner = |coefs: &[f64], s: f64| coefs.iter().rev().fold(0.0, |acc, &c| acc * s + c);
        for (i, exact_pose) in poses.iter().enumerate() {
            let s = s_of(i);
            let x0: Vec<f64> = fits.iter().map(|c: &Vec<f64>| horner(c, s)).collect();
            let mut x = full_start(s, &x0)?;
            for _ in 0..FITTED_ITERATIONS {
                x = step(s, &x)?;
            }
            if (0..x.len()).any(|j| (x[j] - exact_pose[j]).abs() > 1e-14 * exact_pose[j].abs().max(1.0)) {
                return None;
            }
        }
        Some(fits)
    }

    /// `c` (with `c[k] = 1`) such that every row of `Phi_q` is proportional to `c` at the design
    /// point and symbolically everywhere, and the index `k`; `None` when there is no such combination.
    pub(super) fn invariant_combination(
        &mut self,
        g: &[Vec<f64>],
        phiq: &[Vec<ExprId>],
    ) -> Result<Option<(Vec<Rational>, usize)>, AlgebraError> {
        let n = g.first().map_or(0, Vec::len);
        if n < 2 {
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
