//! The pose of nonlinear constraints `Phi(x, q) = 0`: the dependents become implicit functions with
//! partial derivatives `J = -Phi_x^-1 Phi_q` (the implicit-function theorem, emitted symbolically)
//! and second partials by the same theorem, and their definition is a fixed number of unrolled Newton
//! steps from a start computed at generation time and certified over the declared domain
//! ([`super::choose`]): a closed form, a polynomial fitted along the invariant combination of the
//! coordinates ([`super::combination`]), or the Taylor polynomial.

use super::choose::{Setup, Start};
use super::constraints::SolvedConstraints;
use super::error::{MechError, MechErrorKind};
use super::newton::Trig;
use super::{Mechanism, Pose, at};
use crate::algebra::matrix::adjugate;
use crate::algebra::numeric::exact_f64;
use crate::expr::{AlgebraError, ExprId, Rational, SymbolId};
use crate::loc::Loc;

/// Newton iterations from a warm start (the previous pose): one fewer, as the start is closer.
pub const WARM_ITERATIONS: usize = 2;

/// The design point `x = x0, q = 0`, inputs 0, parameters at their defaults, for numeric evaluation.
pub(super) struct Design {
    subst: Vec<(SymbolId, ExprId)>,
    /// The parameters at their defaults.
    pub params: Vec<(SymbolId, f64)>,
    loc: Loc,
}

impl Design {
    /// The value of `e` at the design point, `None` when it cannot be evaluated.
    pub fn eval_expr(&self, m: &mut Mechanism, e: ExprId) -> Option<f64> {
        self.eval(m, e).ok().filter(|v| v.is_finite())
    }

    /// A point near the design point (not on the constraints): dependents and coordinates moved by
    /// small, unrelated amounts.
    fn perturbed(&self, m: &mut Mechanism) -> Design {
        let mut subst = self.subst.clone();
        for (k, (s, v)) in subst.iter_mut().enumerate() {
            if m.dependents.contains(s) || m.coords.contains(s) {
                let delta = m.pool.num(exact_f64(0.0137 * (1.0 + 0.618 * k as f64)));
                *v = m.pool.add2(*v, delta);
            }
        }
        Design { subst, params: self.params.clone(), loc: self.loc }
    }

    /// The design value of the symbol `x` (a dependent).
    pub fn value_of(&self, m: &mut Mechanism, x: SymbolId) -> Option<f64> {
        let v = self.subst.iter().find(|p| p.0 == x)?.1;
        self.eval_expr(m, v)
    }

    /// The value of `e` at the design point.
    fn eval(&self, m: &mut Mechanism, e: ExprId) -> Result<f64, MechError> {
        let err = at(self.loc);
        let v = m.pool.inline_intermediates(e).map_err(&err)?;
        let v = m.pool.subst(v, &self.subst).map_err(&err)?;
        let v = m.pool.fold_constants(v).map_err(&err)?;
        crate::expr::eval::eval_dag(&m.pool, v, &|s| self.params.iter().find(|p| p.0 == s).map(|p| p.1))
            .map_err(|e| MechError::new(self.loc, MechErrorKind::DesignEvaluation(e.to_string())))
    }
}

/// The companions defined at the pose `(symbol, sin or cos node)` and the residual checks.
type PoseChecks = (Vec<(SymbolId, ExprId)>, Vec<(ExprId, f64)>);

/// The constraint Jacobians `Phi_x` (by dependent) and `Phi_q` (by coordinate), by rows.
struct Jacobians {
    phix: Vec<Vec<ExprId>>,
    phiq: Vec<Vec<ExprId>>,
}

/// The implicit partials `J = dx/dq` of the dependents, with what computed them.
struct Implicit {
    /// `det(Phi_x)` as a named symbol, and its value at the design point.
    det: ExprId,
    det0: f64,
    /// `adj(Phi_x)` and `1 / det`.
    adj: Vec<Vec<ExprId>>,
    inv_det: ExprId,
    /// `J[j][k] = dx_j/dq_k`, named symbols.
    jac: Vec<Vec<ExprId>>,
    /// The invariant combination `s = c . q` and its leading coordinate, if any.
    reduced: Option<(Vec<Rational>, usize)>,
}

impl Mechanism {
    /// Solves nonlinear constraints `eqs` (the dependents' design values are all given).
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    pub(super) fn solve_nonlinear(&mut self, eqs: &[ExprId]) -> Result<SolvedConstraints, MechError> {
        let loc = self.constraints.first().map_or(self.name_loc, |c| c.1);
        let err = at(loc);
        let xs = self.dependents.clone();
        let nx = xs.len();
        if nx > 3 {
            return Err(MechError::new(loc, MechErrorKind::TooManyNonlinear));
        }
        let mut x0 = Vec::with_capacity(nx);
        for d in self.design.clone() {
            let v = d.expect("checked by the caller");
            x0.push(self.pool.fold_constants(v).map_err(&err)?);
        }
        for (i, &eq) in eqs.iter().enumerate() {
            let inlined = self.pool.inline_intermediates(eq).map_err(&err)?;
            let read = self.pool.free_symbols(inlined);
            if let Some(&u) = read.iter().find(|s| self.inputs.contains(s) || self.input_rates.contains(s)) {
                return Err(MechError::new(loc, MechErrorKind::ConstraintsReadInput(self.name_of(u))));
            }
            let state = |s: &SymbolId| *s == self.time || self.vels.contains(s) || self.accs.contains(s);
            if let Some(&s) = read.iter().find(|s| state(s)) {
                let what = match s {
                    s if s == self.time => "the time `t`".to_string(),
                    s if self.vels.contains(&s) => format!("the velocity `{}`", self.name_of(s)),
                    s => format!("the acceleration `{}`", self.name_of(s)),
                };
                return Err(MechError::new(self.constraints[i].1, MechErrorKind::ConstraintsRead(what)));
            }
        }
        let jacs = self.constraint_jacobians(eqs).map_err(&err)?;
        let design = self.design_point(&x0, loc);
        for (i, &eq) in eqs.iter().enumerate() {
            let r = design.eval(self, eq)?;
            if r.is_nan() || r.abs() > 1e-12 {
                return Err(MechError::new(self.constraints[i].1, MechErrorKind::DesignResidual(r)));
            }
        }
        let imp = self.implicit_partials(&jacs, &design)?;
        self.second_partials(&jacs, &imp).map_err(&err)?;
        let start = self.taylor_start(&x0, &imp, &design)?;
        let names: Vec<String> = xs.iter().map(|&x| self.name_of(x)).collect();
        // Trigonometric companions: sin(x), cos(x) of the dependents that the constraints use, carried
        // through the Newton steps as values of their own.
        let mut trig = self.companions(eqs, &jacs.phix, &names).map_err(&err)?;
        let mut eqs_t = eqs.to_vec();
        let mut phix_t = jacs.phix.clone();
        for t in &trig {
            for k in 0..2 {
                let to = self.pool.sym(t.syms[k]);
                for e in eqs_t.iter_mut().chain(phix_t.iter_mut().flatten()) {
                    *e = self.pool.replace(*e, t.nodes[k], to).map_err(&err)?;
                }
            }
        }
        // Polynomial mode: when the constraints read the angles only through their sines and cosines,
        // Newton's unknowns are the other dependents and the companions themselves, with
        // sin^2 + cos^2 = 1 as one more equation per angle. The residuals are then polynomials: no
        // trigonometric call on the chain of steps.
        // Otherwise the constraints keep their sines and cosines (one sin_cos per step) and no
        // companions ride along.
        let poly = self.polynomial_system(&eqs_t, &trig).map_err(&err)?;
        if poly.is_none() {
            // The companion symbols declared above stay unused.
            trig.clear();
            eqs_t = eqs.to_vec();
            phix_t = jacs.phix.clone();
        }
        // The start as named symbols: the Taylor start by definition, an input for a warm start; the
        // trigonometric companions start as sin and cos of the start.
        let mut starts = Vec::with_capacity(nx + 2 * trig.len());
        for j in 0..nx {
            starts.push(self.pool.fresh_intermediate(&format!("__start_{}", names[j]), start[j]));
        }
        for t in &trig {
            let xe = self.pool.sym(starts[t.index]);
            let values = [self.pool.sin(xe), self.pool.cos(xe)];
            for k in 0..2 {
                let name = format!("__start_{}", self.name_of(t.syms[k]));
                starts.push(self.pool.fresh_intermediate(&name, values[k]));
            }
        }
        let start_syms: Vec<ExprId> = starts.iter().map(|&s| self.pool.sym(s)).collect();
        let warm = self
            .iterate(&poly, &eqs_t, &phix_t, &trig, start_syms.clone(), WARM_ITERATIONS, "__warm_")
            .map_err(&err)?;
        // Certification: the start and the number of steps that reach the converged pose everywhere in
        // the declared domain, chosen among a closed form, fitted polynomials and the Taylor start.
        // One Newton step as an expression of the start (a single step declares no symbols).
        let one = self.iterate(&poly, &eqs_t, &phix_t, &trig, start_syms.clone(), 1, "__fit_").map_err(&err)?;
        // Fitted: the unknowns' starts (with polynomial Newton the companions are unknowns).
        let fitted: Vec<usize> = match &poly {
            Some(p) => p.positions.clone(),
            None => (0..nx).collect(),
        };
        let closed = if trig.is_empty() { self.closed_form(eqs, &design).map_err(&err)? } else { None };
        let setup = Setup {
            eqs,
            phiq: &jacs.phiq,
            reduced: imp.reduced.as_ref(),
            det: imp.det,
            det0: imp.det0,
            starts: &starts,
            one: &one,
            fitted: &fitted,
            closed,
            loc,
        };
        let plan = self.certify(setup, &design)?;
        self.define_start(&plan.start, &starts, &fitted, &imp, &jacs).map_err(&err)?;
        let iterations = plan.steps;
        let x = self.iterate(&poly, &eqs_t, &phix_t, &trig, start_syms, iterations, "__newton_").map_err(&err)?;
        let mut dependents = Vec::with_capacity(nx);
        for j in 0..nx {
            self.pool.define(xs[j], x[j]);
            dependents.push((xs[j], x[j]));
        }
        let (pose_trig, residual_checks) = self.pose_checks(eqs, &jacs, &design, &trig, &x)?;
        let pose = Pose {
            certificate: plan.certificate,
            iterations,
            warm_iterations: WARM_ITERATIONS,
            starts,
            warm,
            trig: pose_trig,
            nonzero_pivots: vec![(imp.det, 1e-9 * imp.det0.abs())],
            residual_checks,
        };
        Ok(SolvedConstraints { dependents, shared_denominator: None, pose: Some(pose) })
    }

    /// Defines the start symbols of the chosen start (the Taylor start is their definition already).
    fn define_start(
        &mut self,
        start: &Start,
        starts: &[SymbolId],
        fitted: &[usize],
        imp: &Implicit,
        jacs: &Jacobians,
    ) -> Result<(), AlgebraError> {
        match start {
            Start::Taylor => {}
            Start::Closed(values) => {
                for (j, &v) in values.iter().enumerate() {
                    self.pool.define(starts[j], v);
                }
            }
            Start::Fitted { coefs, center } => {
                let reduced = imp.reduced.clone().unwrap_or_else(|| (vec![Rational::from_integer(1.into())], 0));
                let s_e = self.line_variable(&reduced, jacs, *center)?;
                for (&j, coefs) in fitted.iter().zip(coefs) {
                    // A sum of powers, not Horner's rule: a few more products, but the powers are shared
                    // and the sum is a balanced tree, so the start is a short chain ahead of the steps.
                    let mut terms = Vec::with_capacity(coefs.len());
                    for (p, &a) in coefs.iter().enumerate() {
                        let a = self.pool.num(exact_f64(a));
                        let sp = self.pool.powi(s_e, p as i64)?;
                        terms.push(self.pool.mul2(a, sp));
                    }
                    let value = self.pool.add(&terms);
                    self.pool.define(starts[j], value);
                }
            }
        }
        Ok(())
    }

    /// The companions defined at the pose, and the residual checks of the emitted pose: companions on
    /// the unit circle, constraint residuals against a tolerance scaled by the constraint's gradient.
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    fn pose_checks(
        &mut self,
        eqs: &[ExprId],
        jacs: &Jacobians,
        design: &Design,
        trig: &[Trig],
        x: &[ExprId],
    ) -> Result<PoseChecks, MechError> {
        let err = at(design.loc);
        let nx = self.dependents.len();
        let mut residual_checks = Vec::new();
        let mut pose_trig = Vec::new();
        for (t_index, t) in trig.iter().enumerate() {
            for k in 0..2 {
                self.pool.define(t.syms[k], x[nx + 2 * t_index + k]);
                pose_trig.push((t.syms[k], t.nodes[k]));
            }
            // The companions must end on the unit circle: off it (Newton not converged) the pose is not
            // a pose.
            let (sv, cv) = (self.pool.sym(t.syms[0]), self.pool.sym(t.syms[1]));
            let s2 = self.pool.powi(sv, 2).map_err(&err)?;
            let c2 = self.pool.powi(cv, 2).map_err(&err)?;
            let minus_one = self.pool.int(-1);
            let unit = self.pool.add(&[s2, c2, minus_one]);
            residual_checks.push((unit, 1e-12));
        }
        // The residual at the emitted pose, against a tolerance scaled by the constraint's gradient.
        for i in 0..nx {
            let mut scale = 1f64;
            for j in 0..nx {
                scale = scale.max(design.eval(self, jacs.phix[i][j])?.abs());
            }
            residual_checks.push((eqs[i], 1e-9 * scale));
        }
        Ok((pose_trig, residual_checks))
    }

    /// `Phi_x` and `Phi_q` of the constraints.
    fn constraint_jacobians(&mut self, eqs: &[ExprId]) -> Result<Jacobians, AlgebraError> {
        let (xs, qs) = (self.dependents.clone(), self.coords.clone());
        let nx = xs.len();
        let mut phix = vec![vec![self.pool.zero(); nx]; nx];
        let mut phiq = vec![vec![self.pool.zero(); qs.len()]; nx];
        for i in 0..nx {
            for j in 0..nx {
                phix[i][j] = self.pool.diff(eqs[i], xs[j])?;
            }
            for (k, &q) in qs.iter().enumerate() {
                phiq[i][k] = self.pool.diff(eqs[i], q)?;
            }
        }
        Ok(Jacobians { phix, phiq })
    }

    /// The design point of the dependents' design values `x0`.
    fn design_point(&mut self, x0: &[ExprId], loc: Loc) -> Design {
        let zero = self.pool.zero();
        let mut subst: Vec<(SymbolId, ExprId)> = self.dependents.iter().copied().zip(x0.iter().copied()).collect();
        subst.extend(self.coords.iter().map(|&q| (q, zero)));
        subst.extend(self.inputs.iter().chain(&self.input_rates).map(|&u| (u, zero)));
        let params = self.params.iter().map(|p| (p.symbol, p.default)).collect();
        Design { subst, params, loc }
    }

    /// `s - center` for the combination `s = c . q` of `reduced` (`q[k]` alone for a pose of one
    /// coordinate `k`).
    fn line_variable(
        &mut self,
        reduced: &(Vec<Rational>, usize),
        jacs: &Jacobians,
        center: f64,
    ) -> Result<ExprId, AlgebraError> {
        let s_e = if reduced.0.len() == self.coords.len() {
            self.combination(&reduced.0)
        } else {
            // A pose of one coordinate: the one its constraints read.
            let zero = self.pool.zero();
            let k = (0..self.coords.len()).find(|&k| jacs.phiq.iter().any(|r| r[k] != zero)).unwrap_or(0);
            self.pool.sym(self.coords[k])
        };
        if center == 0.0 {
            return Ok(s_e);
        }
        let c = self.pool.num(exact_f64(center));
        Ok(self.pool.sub(s_e, c))
    }

    /// The combination `s = c . q` as an expression.
    fn combination(&mut self, c: &[Rational]) -> ExprId {
        let mut s_terms = Vec::new();
        for (k, ck) in c.iter().enumerate() {
            let q = self.pool.sym(self.coords[k]);
            s_terms.push(self.pool.scale(ck, q));
        }
        self.pool.add(&s_terms)
    }

    /// `J = -Phi_x^-1 Phi_q` with one shared determinant (named `det_Phi_x`), set as the partials of
    /// the dependents. With an invariant combination, `Phi_q[k] = c[k] Phi_q[k*]`: so are the columns of
    /// `J`, and only column `k*` is computed.
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    fn implicit_partials(&mut self, jacs: &Jacobians, design: &Design) -> Result<Implicit, MechError> {
        let err = at(design.loc);
        let (xs, qs) = (self.dependents.clone(), self.coords.clone());
        let nx = xs.len();
        let (det, adj) = adjugate(&mut self.pool, &jacs.phix).map_err(&err)?;
        let det_name = if self.pool.lookup("det_Phi_x").is_none() { "det_Phi_x" } else { "__det_Phi_x" };
        let det_sym = self.pool.fresh_intermediate(det_name, det);
        let det_e = self.pool.sym(det_sym);
        let det0 = design.eval(self, det)?;
        if det0.is_nan() || det0 == 0.0 {
            return Err(MechError::new(design.loc, MechErrorKind::SingularAtDesign));
        }
        let inv_det = self.pool.powi(det_e, -1).map_err(&err)?;
        let names: Vec<String> = xs.iter().map(|&x| self.name_of(x)).collect();
        let qnames: Vec<String> = qs.iter().map(|&q| self.name_of(q)).collect();
        // An invariant combination s = c . q, from the numeric Jacobian at the design point.
        let mut g = vec![vec![0.0; qs.len()]; nx];
        for i in 0..nx {
            for k in 0..qs.len() {
                g[i][k] = design.eval(self, jacs.phiq[i][k])?;
            }
        }
        if g.iter().flatten().all(|v| *v == 0.0) {
            // The gradient vanishes at the design point (a crank at a dead centre): read it off a
            // nearby point instead (the proportionality is checked symbolically everywhere).
            let near = design.perturbed(self);
            for i in 0..nx {
                for k in 0..qs.len() {
                    g[i][k] = near.eval(self, jacs.phiq[i][k])?;
                }
            }
        }
        let reduced = self.invariant_combination(&g, &jacs.phiq).map_err(&err)?;
        let k_star = reduced.as_ref().map(|r| r.1);
        let zero = self.pool.zero();
        let mut jac = vec![vec![zero; qs.len()]; nx];
        let mut order: Vec<usize> = (0..qs.len()).collect();
        if let Some(ks) = k_star {
            order.retain(|&k| k != ks);
            order.insert(0, ks);
        }
        for &k in &order {
            for j in 0..nx {
                let value = match (k_star, reduced.as_ref().map(|(c, _)| c[k].clone())) {
                    (Some(ks), Some(c)) if ks != k => self.pool.scale(&c, jac[j][ks]),
                    _ => {
                        let mut terms = Vec::with_capacity(nx);
                        for i in 0..nx {
                            terms.push(self.pool.mul2(adj[j][i], jacs.phiq[i][k]));
                        }
                        let sum = self.pool.add(&terms);
                        let neg = self.pool.neg(sum);
                        self.pool.mul2(neg, inv_det)
                    }
                };
                let sym = self.pool.fresh_intermediate(&format!("d{}_d{}", names[j], qnames[k]), value);
                jac[j][k] = self.pool.sym(sym);
            }
        }
        Ok(Implicit { det: det_e, det0, adj, inv_det, jac, reduced })
    }

    /// Second partials of the implicit functions, differentiating `Phi(x(q), q) = 0` twice:
    /// `Phi_x H[.][k][l] = -(Phi_xx[J_k, J_l] + Phi_xq_l J_k + Phi_xq_k J_l + Phi_q_k q_l)`. They are the
    /// partials of the entries of `J`, so time derivatives of `J` cost a few products, not the quotient
    /// rule on `J`'s definition. The partial derivatives of `Phi` are taken before the dependents have
    /// partials (`x` and `q` independent); then the partials of the dependents and of `J` are set.
    #[allow(clippy::needless_range_loop)] // Tensor formulas read best with explicit indices.
    fn second_partials(&mut self, jacs: &Jacobians, imp: &Implicit) -> Result<(), AlgebraError> {
        let (xs, qs) = (self.dependents.clone(), self.coords.clone());
        let (nx, nq) = (xs.len(), qs.len());
        let zero = self.pool.zero();
        let (phix, phiq, jac) = (&jacs.phix, &jacs.phiq, &imp.jac);
        let k_star = imp.reduced.as_ref().map(|r| r.1);
        let scale_of = |k: usize| imp.reduced.as_ref().map(|(c, _)| c[k].clone());
        let names: Vec<String> = xs.iter().map(|&x| self.name_of(x)).collect();
        let qnames: Vec<String> = qs.iter().map(|&q| self.name_of(q)).collect();
        let mut phixx = vec![vec![vec![zero; nx]; nx]; nx];
        let mut phixq = vec![vec![vec![zero; nq]; nx]; nx];
        let mut phiqq = vec![vec![vec![zero; nq]; nq]; nx];
        for i in 0..nx {
            for a in 0..nx {
                for b in 0..nx {
                    phixx[i][a][b] = self.pool.diff(phix[i][a], xs[b])?;
                }
                for l in 0..nq {
                    phixq[i][a][l] = self.pool.diff(phix[i][a], qs[l])?;
                }
            }
            for k in 0..nq {
                for l in 0..nq {
                    phiqq[i][k][l] = self.pool.diff(phiq[i][k], qs[l])?;
                }
            }
        }
        let mut hess = vec![vec![vec![zero; nq]; nq]; nx];
        for k in 0..nq {
            for l in k..nq {
                if k_star.is_some_and(|ks| (k, l) != (ks, ks)) {
                    continue; // scaled from (k*, k*) below
                }
                let mut r = Vec::with_capacity(nx);
                for i in 0..nx {
                    let mut terms = vec![phiqq[i][k][l]];
                    for a in 0..nx {
                        for b in 0..nx {
                            terms.push(self.pool.mul(&[phixx[i][a][b], jac[a][k], jac[b][l]]));
                        }
                        terms.push(self.pool.mul2(phixq[i][a][l], jac[a][k]));
                        terms.push(self.pool.mul2(phixq[i][a][k], jac[a][l]));
                    }
                    r.push(self.pool.add(&terms));
                }
                for j in 0..nx {
                    let mut terms = Vec::with_capacity(nx);
                    for i in 0..nx {
                        terms.push(self.pool.mul2(imp.adj[j][i], r[i]));
                    }
                    let sum = self.pool.add(&terms);
                    let neg = self.pool.neg(sum);
                    let value = self.pool.mul2(neg, imp.inv_det);
                    let name = format!("d2{}_d{}_d{}", names[j], qnames[k], qnames[l]);
                    let sym = self.pool.fresh_intermediate(&name, value);
                    hess[j][k][l] = self.pool.sym(sym);
                    hess[j][l][k] = hess[j][k][l];
                }
            }
        }
        if let Some(ks) = k_star {
            for j in 0..nx {
                for k in 0..nq {
                    for l in 0..nq {
                        if let (Some(ck), Some(cl)) = (scale_of(k), scale_of(l))
                            && (k, l) != (ks, ks)
                        {
                            hess[j][k][l] = self.pool.scale(&(ck * cl), hess[j][ks][ks]);
                        }
                    }
                }
            }
        }
        for (j, &x) in xs.iter().enumerate() {
            let partials: Vec<(SymbolId, ExprId)> = qs.iter().copied().zip(jac[j].iter().copied()).collect();
            self.pool.set_partials(x, partials);
        }
        for j in 0..nx {
            for k in 0..nq {
                // Scaled columns are differentiated through their definitions (c_k J[k*]).
                if k_star.is_some_and(|ks| ks != k) {
                    continue;
                }
                let Some(sym) = self.pool.as_sym(jac[j][k]) else { continue };
                let partials: Vec<(SymbolId, ExprId)> = (0..nq).map(|l| (qs[l], hess[j][k][l])).collect();
                self.pool.set_partials(sym, partials);
            }
        }
        Ok(())
    }

    /// The Taylor start of Newton's method about the design point: quadratic in the invariant
    /// combination when there is one, first order in `q` otherwise.
    fn taylor_start(&mut self, x0: &[ExprId], imp: &Implicit, design: &Design) -> Result<Vec<ExprId>, MechError> {
        let err = at(design.loc);
        let nx = x0.len();
        let mut start = x0.to_vec();
        match &imp.reduced {
            &Some((ref c, k_star)) => {
                let s_e = self.combination(c);
                for j in 0..nx {
                    let d1 = imp.jac[j][k_star];
                    let d2 = self.pool.diff(d1, self.coords[k_star]).map_err(&err)?;
                    let (a1, a2) = (design.eval(self, d1)?, design.eval(self, d2)?);
                    let a1 = self.pool.num(exact_f64(a1));
                    let a2 = self.pool.num(exact_f64(a2 / 2.0));
                    let s2 = self.pool.powi(s_e, 2).map_err(&err)?;
                    let t1 = self.pool.mul2(a1, s_e);
                    let t2 = self.pool.mul2(a2, s2);
                    start[j] = self.pool.add(&[x0[j], t1, t2]);
                }
            }
            None => {
                for j in 0..nx {
                    let mut terms = vec![x0[j]];
                    for k in 0..self.coords.len() {
                        let a = design.eval(self, imp.jac[j][k])?;
                        let a = self.pool.num(exact_f64(a));
                        let qe = self.pool.sym(self.coords[k]);
                        terms.push(self.pool.mul2(a, qe));
                    }
                    start[j] = self.pool.add(&terms);
                }
            }
        }
        Ok(start)
    }
}
