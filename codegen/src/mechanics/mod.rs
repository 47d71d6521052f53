//! Mechanics: a validated mechanism (coordinates, constraints, energies) and the derivation of its
//! equations of motion by Lagrange's equations, `d/dt(∂L/∂q̇) − ∂L/∂q + ∂D/∂q̇ = Q`, separated as
//! `M(q) q̈ + h(q, q̇, u, u̇) = 0` and solved for `q̈` without branches.

pub mod compile;

use std::collections::HashMap;

use proc_macro2::Span;

use crate::algebra::SolveError;
use crate::error::AlgebraError;
use crate::expr::{ExprId, Node, Pool, SymbolId, SymbolKind};

/// A runtime parameter.
#[derive(Clone, Debug)]
pub struct Param {
    /// Its symbol.
    pub symbol: SymbolId,
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub doc: String,
    /// Default value.
    pub default: f64,
}

/// A declared output.
#[derive(Clone, Debug)]
pub struct Output {
    /// Name.
    pub name: String,
    /// Expression.
    pub expr: ExprId,
    /// Description.
    pub doc: String,
    /// Where it was declared.
    pub span: Span,
}

/// A validated mechanism, its symbols in `pool`.
#[derive(Clone, Debug)]
pub struct Mechanism {
    /// The expression pool.
    pub pool: Pool,
    /// Rust name (module and type).
    pub name: String,
    /// Span of the name.
    pub name_span: Span,
    /// The name users type (`mcpherson-paper`).
    pub display_name: String,
    /// Doc comment.
    pub doc: String,
    /// Time.
    pub time: SymbolId,
    /// Generalized coordinates.
    pub coords: Vec<SymbolId>,
    /// Their velocities.
    pub vels: Vec<SymbolId>,
    /// Their accelerations.
    pub accs: Vec<SymbolId>,
    /// Inputs.
    pub inputs: Vec<SymbolId>,
    /// Their derivatives.
    pub input_rates: Vec<SymbolId>,
    /// Parameters.
    pub params: Vec<Param>,
    /// Dependent coordinates (intermediates defined by the constraints).
    pub dependents: Vec<SymbolId>,
    /// Their design values (needed to solve nonlinear constraints).
    pub design: Vec<Option<ExprId>>,
    /// Constraint equations `lhs - rhs = 0` with the span of each.
    pub constraints: Vec<(ExprId, Span)>,
    /// `X_dot` symbols to define as the time derivative of `X`.
    pub pending_rates: Vec<(SymbolId, SymbolId)>,
    /// Kinetic energy.
    pub kinetic: ExprId,
    /// Span of the kinetic energy's keyword.
    pub kinetic_span: Span,
    /// Potential energy.
    pub potential: ExprId,
    /// Rayleigh dissipation.
    pub dissipation: ExprId,
    /// Generalized forces, one per coordinate.
    pub forces: Vec<ExprId>,
    /// The paper's simplification: drop products of velocities.
    pub drop_velocity_products: bool,
    /// Symbols whose `sin`/`cos` are replaced by first-order series.
    pub small_angle: Vec<SymbolId>,
    /// Residual checks of a nonlinear pose solve (filled by the derivation).
    pub residual_checks: Vec<(ExprId, f64)>,
    /// The warm-start pose of a nonlinear pose solve (filled by the derivation).
    pub warm: Option<(Vec<SymbolId>, Vec<ExprId>)>,
    /// Trigonometric companions of a nonlinear pose (filled by the derivation, see
    /// [`Derivation::pose_trig`]).
    pub pose_trig: Vec<(SymbolId, ExprId)>,
    /// Outputs.
    pub outputs: Vec<Output>,
}

/// The equations of motion.
#[derive(Clone, Debug)]
pub struct Derivation {
    /// `M(q)`, symmetric, by rows.
    pub mass: Vec<Vec<ExprId>>,
    /// `h(q, q̇, u, u̇)`.
    pub bias: Vec<ExprId>,
    /// The accelerations `q̈ = −M⁻¹ h`, in terms of the named entries `M_i_j` and `h_i`.
    pub accelerations: Vec<ExprId>,
    /// Pivots that must stay positive (the determinant for `n ≤ 3`, the LDLᵀ pivots otherwise).
    pub pivots: Vec<ExprId>,
    /// Pivots that must stay away from zero, with their tolerance (the constraint Jacobian's determinant
    /// of nonlinear constraints: zero at a toggle pose).
    pub nonzero_pivots: Vec<(ExprId, f64)>,
    /// Constraint residuals at the emitted pose that must stay below their tolerance.
    pub residual_checks: Vec<(ExprId, f64)>,
    /// Newton iterations of the emitted pose solve (0 for linear constraints).
    pub newton_iterations: usize,
    /// For nonlinear constraints: the symbols of the Newton start (defined as the Taylor start), and the
    /// pose after [`WARM_ITERATIONS`] Newton steps from a start given at run time (a warm start).
    pub warm: Option<(Vec<SymbolId>, Vec<ExprId>)>,
    /// Trigonometric companions of the pose: `(symbol, node)` where `node` is `sin(x)` or `cos(x)` of a
    /// dependent `x` of nonlinear constraints and `symbol` is defined as its value after the Newton
    /// steps. They are Newton unknowns of the pose solve (with `sin^2 + cos^2 = 1`), and the main list
    /// reads them as pose inputs instead of calling `sin`/`cos`. The warm start takes them as part of
    /// its guess. Empty when the constraints read an angle outside its sine and cosine.
    pub pose_trig: Vec<(SymbolId, ExprId)>,
    /// The solved dependent coordinates.
    pub dependents: Vec<(SymbolId, ExprId)>,
    /// The shared denominator of the constraint solution, when one remains after cancellation.
    pub shared_denominator: Option<ExprId>,
    /// Outputs after the options were applied.
    pub outputs: Vec<(String, ExprId)>,
}

/// The solved dependents, the shared denominator if one remains, the non-zero pivots and the number of
/// Newton iterations.
type SolvedConstraints = (Vec<(SymbolId, ExprId)>, Option<ExprId>, Vec<(ExprId, f64)>, usize);

/// Newton's method on polynomial residuals (see `Mechanism::polynomial_system`).
struct Poly {
    /// The constraints with companions for sines and cosines, then `sin^2 + cos^2 - 1` per angle.
    eqs: Vec<ExprId>,
    /// Their Jacobian with respect to `unknowns`.
    jac: Vec<Vec<ExprId>>,
    /// The dependents that are not angles, then each angle's sine and cosine companions.
    unknowns: Vec<SymbolId>,
    /// Where each unknown sits in the pose layout (dependents, then companions).
    positions: Vec<usize>,
}

/// A dependent of nonlinear constraints whose sine and cosine the constraints use.
struct Trig {
    /// Its index among the dependents.
    index: usize,
    /// The nodes `sin(x)` and `cos(x)`.
    nodes: [ExprId; 2],
    /// The companion symbols standing for them.
    syms: [SymbolId; 2],
}

/// Newton iterations of the emitted pose solve, from the Taylor start.
pub const NEWTON_ITERATIONS: usize = 3;
/// Newton iterations from a start fitted to the exact pose over [`FIT_TRAVEL`] (see
/// `Mechanism::fit_start`).
pub const FITTED_ITERATIONS: usize = 2;
/// Half-width (in the invariant combination's units, metres for `zu - zs`) of the range over which the
/// Newton start is fitted to the exact pose. Outside it the start extrapolates and the emitted pose
/// check reports a pose that Newton's method did not find.
pub const FIT_TRAVEL: f64 = 0.2;
/// Degree of the fitted start polynomial.
const FIT_DEGREE: usize = 12;
/// Newton iterations from a warm start (the previous pose): one fewer, as the start is closer.
pub const WARM_ITERATIONS: usize = 2;

fn algebra(span: Span, e: AlgebraError) -> syn::Error {
    syn::Error::new(span, e)
}

impl Mechanism {
    fn name_of(&self, s: SymbolId) -> String {
        self.pool.symbol(s).name.clone()
    }

    /// `rates` for the total time derivative: coordinates → velocities, velocities → accelerations,
    /// inputs → input derivatives.
    pub fn rates(&self) -> Vec<(SymbolId, SymbolId)> {
        let mut r: Vec<(SymbolId, SymbolId)> = self.coords.iter().copied().zip(self.vels.iter().copied()).collect();
        r.extend(self.vels.iter().copied().zip(self.accs.iter().copied()));
        r.extend(self.inputs.iter().copied().zip(self.input_rates.iter().copied()));
        r
    }

    fn simplify(&mut self, e: ExprId, span: Span) -> Result<ExprId, syn::Error> {
        let folded = self.pool.fold_constants(e).map_err(|x| algebra(span, x))?;
        if self.small_angle.is_empty() {
            return Ok(folded);
        }
        let angles = self.small_angle.clone();
        self.pool.small_angle(folded, &angles).map_err(|x| algebra(span, x))
    }

    /// Derives the equations of motion.
    pub fn derive(&mut self) -> Result<Derivation, syn::Error> {
        let span = self.name_span;
        // Intermediates: fold constants and apply the options, in declaration order.
        let lets: Vec<(SymbolId, ExprId)> = self
            .pool
            .symbols()
            .filter(|(_, s)| s.kind == SymbolKind::Intermediate)
            .filter_map(|(id, s)| s.definition.map(|d| (id, d)))
            .collect();
        for (s, def) in lets {
            let d = self.simplify(def, span)?;
            let name = self.name_of(s);
            self.pool.declare_intermediate(&name, d).map_err(|e| algebra(span, e))?;
        }
        let (dependents, shared, nonzero_pivots, newton_iterations) = self.solve_constraints()?;
        let residual_checks = std::mem::take(&mut self.residual_checks);
        let warm = self.warm.take();
        let pose_trig = std::mem::take(&mut self.pose_trig);
        // Rates of dependents and intermediates, now that their definitions are known.
        let rates = self.rates();
        for (rate, base) in self.pending_rates.clone() {
            let b = self.pool.sym(base);
            let d = self.pool.time_derivative(b, &rates, Some(self.time)).map_err(|e| algebra(span, e))?;
            let name = self.name_of(rate);
            self.pool.declare_intermediate(&name, d).map_err(|e| algebra(span, e))?;
        }
        // Derivatives written `d(e, x)`, now that implicit dependents have their partials.
        for (sym, e, x) in self.pool.take_deferred() {
            let d = self.pool.diff(e, x).map_err(|e| algebra(span, e))?;
            let name = self.name_of(sym);
            self.pool.declare_intermediate(&name, d).map_err(|e| algebra(span, e))?;
        }
        let kinetic = self.simplify(self.kinetic, self.kinetic_span)?;
        let potential = self.simplify(self.potential, span)?;
        let dissipation = self.simplify(self.dissipation, span)?;
        self.check_quadratic(kinetic)?;
        let lagrangian = self.pool.sub(kinetic, potential);
        let n = self.coords.len();
        let mut el = Vec::with_capacity(n);
        for i in 0..n {
            let p = self.pool.diff(lagrangian, self.vels[i]).map_err(|e| algebra(span, e))?;
            let dp = self.pool.time_derivative(p, &rates, Some(self.time)).map_err(|e| algebra(span, e))?;
            let dl = self.pool.diff(lagrangian, self.coords[i]).map_err(|e| algebra(span, e))?;
            let dd = self.pool.diff(dissipation, self.vels[i]).map_err(|e| algebra(span, e))?;
            let q = self.simplify(self.forces[i], span)?;
            let a = self.pool.sub(dp, dl);
            let b = self.pool.sub(dd, q);
            el.push(self.pool.add2(a, b));
        }
        let zero = self.pool.zero();
        let to_zero: Vec<(SymbolId, ExprId)> = self.accs.iter().map(|&a| (a, zero)).collect();
        let mut mass = vec![vec![zero; n]; n];
        let mut bias = Vec::with_capacity(n);
        for (i, row) in mass.iter_mut().enumerate() {
            for (entry, &acc) in row.iter_mut().zip(&self.accs) {
                let m = self.pool.diff(el[i], acc).map_err(|e| algebra(span, e))?;
                *entry = self.pool.subst(m, &to_zero).map_err(|e| algebra(span, e))?;
            }
            let h = self.pool.subst(el[i], &to_zero).map_err(|e| algebra(span, e))?;
            let h = if self.drop_velocity_products { self.drop_products(h)? } else { h };
            bias.push(h);
        }
        let (accelerations, pivots) = self.solve_accelerations(&mass, &bias)?;
        let mut outputs = Vec::new();
        for o in self.outputs.clone() {
            outputs.push((o.name.clone(), self.simplify(o.expr, o.span)?));
        }
        Ok(Derivation {
            mass,
            bias,
            accelerations,
            pivots,
            nonzero_pivots,
            residual_checks,
            newton_iterations,
            warm,
            pose_trig,
            dependents,
            shared_denominator: shared,
            outputs,
        })
    }

    /// True when no entry of `mass` depends on the state (coordinates, velocities, inputs, time).
    fn state_independent(&mut self, mass: &[Vec<ExprId>]) -> Result<bool, AlgebraError> {
        for row in mass {
            for &e in row {
                let e = self.pool.inline_intermediates(e)?;
                let state = self
                    .pool
                    .free_symbols(e)
                    .into_iter()
                    .any(|s| !matches!(self.pool.symbol(s).kind, SymbolKind::Parameter | SymbolKind::Constant));
                if state {
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }

    /// Solves the (linear) constraints for the dependent coordinates and defines them, cancelling
    /// removable singularities exactly (EQUATIONS.md section 8).
    fn solve_constraints(&mut self) -> Result<SolvedConstraints, syn::Error> {
        if self.dependents.is_empty() {
            return Ok((Vec::new(), None, Vec::new(), 0));
        }
        let mut eqs = Vec::with_capacity(self.constraints.len());
        for (eq, sp) in self.constraints.clone() {
            let e = self.simplify(eq, sp)?;
            // Intermediates other than dependents are seen through.
            let deps = self.dependents.clone();
            let e = self.inline_except(e, &deps).map_err(|x| algebra(sp, x))?;
            eqs.push(e);
        }
        let deps = self.dependents.clone();
        let dep_span = self.constraints.first().map_or(self.name_span, |c| c.1);
        let linear = self.pool.solve_linear(&eqs, &deps);
        if let Err(SolveError::NonLinear { equation, .. }) = &linear {
            if self.design.iter().all(Option::is_some) {
                return self.solve_nonlinear(&eqs);
            }
            let sp = self.constraints[*equation].1;
            return Err(syn::Error::new(
                sp,
                "this constraint is nonlinear in the dependent coordinates: give each dependent its design value (`dependent y = ...;`) so the pose can be solved by Newton's method",
            ));
        }
        let sol = linear.map_err(|e| match e {
            SolveError::Singular { column } => syn::Error::new(
                dep_span,
                format!("the constraints are singular: they do not determine `{}`", self.name_of(deps[column])),
            ),
            SolveError::Underdetermined { rank, unknowns } => syn::Error::new(
                dep_span,
                format!("the constraints determine only {rank} of {unknowns} dependent coordinates"),
            ),
            SolveError::Inconsistent { equation } => {
                syn::Error::new(self.constraints[equation].1, "this constraint contradicts the others")
            }
            SolveError::NonLinear { equation, unknown } => syn::Error::new(
                self.constraints[equation].1,
                format!(
                    "this constraint is not linear in the dependent coordinate `{}` (nonlinear constraints are not supported yet)",
                    self.name_of(deps[unknown])
                ),
            ),
            SolveError::Algebra(a) => syn::Error::new(dep_span, a),
        })?;
        let vals = sol.values(&mut self.pool).map_err(|e| algebra(dep_span, e))?;
        let mut parts = Vec::with_capacity(vals.len());
        for v in vals {
            let (num, den) = self.pool.numer_denom(v).map_err(|e| algebra(dep_span, e))?;
            parts.push((num, den));
        }
        // A denominator shared by several dependents after cancellation is named, as the paper's S.
        let one = self.pool.one();
        let mut shared = None;
        let mut counts: HashMap<ExprId, usize> = HashMap::new();
        for &(_, d) in &parts {
            if d != one && !matches!(self.pool.node(d), Node::Num(_)) {
                *counts.entry(d).or_insert(0) += 1;
            }
        }
        let best = parts.iter().map(|p| p.1).find(|d| counts.get(d).copied().unwrap_or(0) >= 2);
        let mut sigma = None;
        if let Some(d) = best {
            let s_name = if self.pool.lookup("S").is_none() { "S" } else { "S_shared" };
            let s = self.pool.declare_intermediate(s_name, d).map_err(|e| algebra(dep_span, e))?;
            let s_e = self.pool.sym(s);
            let inv = self.pool.powi(s_e, -1).map_err(|e| algebra(dep_span, e))?;
            let g_name = if self.pool.lookup("sigma").is_none() { "sigma" } else { "sigma_shared" };
            let g = self.pool.declare_intermediate(g_name, inv).map_err(|e| algebra(dep_span, e))?;
            sigma = Some((d, self.pool.sym(g)));
            shared = Some(s_e);
        }
        let mut out = Vec::with_capacity(deps.len());
        for (k, &(num, den)) in parts.iter().enumerate() {
            let value = match sigma {
                Some((d, g)) if d == den => self.pool.mul2(num, g),
                _ => self.pool.div(num, den).map_err(|e| algebra(dep_span, e))?,
            };
            let name = self.name_of(deps[k]);
            self.pool.declare_intermediate(&name, value).map_err(|e| algebra(dep_span, e))?;
            out.push((deps[k], value));
        }
        Ok((out, shared, Vec::new(), 0))
    }

    /// Nonlinear constraints `Phi(x, q) = 0`: the dependents become implicit functions with partial
    /// derivatives `J = -Phi_x^-1 Phi_q` (the implicit-function theorem, emitted symbolically) and a
    /// definition that is a fixed number of unrolled Newton steps from a Taylor start. When the
    /// constraints depend on the coordinates only through one linear combination `s = c . q` (found
    /// numerically, then proved symbolically), the start is a quadratic in `s` whose coefficients are
    /// computed at generation time; otherwise it is the first-order Taylor polynomial in `q`.
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    fn solve_nonlinear(&mut self, eqs: &[ExprId]) -> Result<SolvedConstraints, syn::Error> {
        let span = self.constraints.first().map_or(self.name_span, |c| c.1);
        let err = |e| algebra(span, e);
        let xs = self.dependents.clone();
        let nx = xs.len();
        if nx > 3 {
            return Err(syn::Error::new(
                span,
                "at most 3 dependent coordinates of nonlinear constraints are supported",
            ));
        }
        let mut x0 = Vec::with_capacity(nx);
        for d in self.design.clone() {
            let v = d.expect("checked by the caller");
            x0.push(self.pool.fold_constants(v).map_err(err)?);
        }
        let qs = self.coords.clone();
        let mut phix = vec![vec![self.pool.zero(); nx]; nx];
        let mut phiq = vec![vec![self.pool.zero(); qs.len()]; nx];
        for i in 0..nx {
            for j in 0..nx {
                phix[i][j] = self.pool.diff(eqs[i], xs[j]).map_err(err)?;
            }
            for (k, &q) in qs.iter().enumerate() {
                phiq[i][k] = self.pool.diff(eqs[i], q).map_err(err)?;
            }
        }
        // The design point: x = x0, q = 0.
        let zero = self.pool.zero();
        let mut at_design: Vec<(SymbolId, ExprId)> = xs.iter().copied().zip(x0.iter().copied()).collect();
        at_design.extend(qs.iter().map(|&q| (q, zero)));
        at_design.extend(self.inputs.iter().chain(&self.input_rates).map(|&u| (u, zero)));
        let params: Vec<(SymbolId, f64)> = self.params.iter().map(|p| (p.symbol, p.default)).collect();
        let numeric = |this: &mut Self, e: ExprId| -> Result<f64, syn::Error> {
            let v = this.pool.inline_intermediates(e).map_err(err)?;
            let v = this.pool.subst(v, &at_design).map_err(err)?;
            let v = this.pool.fold_constants(v).map_err(err)?;
            crate::eval::eval_dag(&this.pool, v, &|s| params.iter().find(|p| p.0 == s).map(|p| p.1))
                .map_err(|e| syn::Error::new(span, format!("cannot evaluate at the design point: {e}")))
        };
        for (i, &eq) in eqs.iter().enumerate() {
            let r = numeric(self, eq)?;
            if r.is_nan() || r.abs() > 1e-12 {
                return Err(syn::Error::new(
                    self.constraints[i].1,
                    format!("the design values do not satisfy this constraint (residual {r:e})"),
                ));
            }
        }
        // J = -Phi_x^-1 Phi_q with one shared determinant.
        let (det, adj) = adjugate(&mut self.pool, &phix).map_err(err)?;
        let det_name = if self.pool.lookup("det_Phi_x").is_none() { "det_Phi_x" } else { "__det_Phi_x" };
        let det_sym = self.pool.declare_intermediate(det_name, det).map_err(err)?;
        let det_e = self.pool.sym(det_sym);
        let det0 = numeric(self, det)?;
        if det0.is_nan() || det0 == 0.0 {
            return Err(syn::Error::new(span, "the constraints are singular at the design point"));
        }
        let inv_det = self.pool.powi(det_e, -1).map_err(err)?;
        let names: Vec<String> = xs.iter().map(|&x| self.name_of(x)).collect();
        let qnames: Vec<String> = qs.iter().map(|&q| self.name_of(q)).collect();
        // An invariant combination s = c . q, from the numeric Jacobian at the design point.
        let mut g = vec![vec![0.0; qs.len()]; nx];
        for i in 0..nx {
            for k in 0..qs.len() {
                g[i][k] = numeric(self, phiq[i][k])?;
            }
        }
        let reduced = self.invariant_combination(&g, &phiq).map_err(err)?;
        // With an invariant combination, Phi_q[k] = c[k] Phi_q[k*]: so are the columns of J and the
        // second partials, and only column k* is computed.
        let scale_of = |k: usize| reduced.as_ref().map(|(c, _)| c[k].clone());
        let k_star = reduced.as_ref().map(|r| r.1);
        let mut jac = vec![vec![zero; qs.len()]; nx];
        let mut order: Vec<usize> = (0..qs.len()).collect();
        if let Some(ks) = k_star {
            order.retain(|&k| k != ks);
            order.insert(0, ks);
        }
        for &k in &order {
            for j in 0..nx {
                let value = match (k_star, scale_of(k)) {
                    (Some(ks), Some(c)) if ks != k => self.pool.scale(&c, jac[j][ks]),
                    _ => {
                        let mut terms = Vec::with_capacity(nx);
                        for i in 0..nx {
                            terms.push(self.pool.mul2(adj[j][i], phiq[i][k]));
                        }
                        let sum = self.pool.add(&terms);
                        let neg = self.pool.neg(sum);
                        self.pool.mul2(neg, inv_det)
                    }
                };
                let sym =
                    self.pool.declare_intermediate(&format!("d{}_d{}", names[j], qnames[k]), value).map_err(err)?;
                jac[j][k] = self.pool.sym(sym);
            }
        }
        // Second partials of the implicit functions, differentiating Phi(x(q), q) = 0 twice:
        // Phi_x H[.][k][l] = -(Phi_xx[J_k, J_l] + Phi_xq_l J_k + Phi_xq_k J_l + Phi_q_k q_l). They are the
        // partials of the entries of J, so time derivatives of J cost a few products, not the quotient
        // rule on J's definition. The partial derivatives of Phi are taken now, before the dependents
        // have partials (x and q independent).
        let nq = qs.len();
        let mut phixx = vec![vec![vec![zero; nx]; nx]; nx];
        let mut phixq = vec![vec![vec![zero; nq]; nx]; nx];
        let mut phiqq = vec![vec![vec![zero; nq]; nq]; nx];
        for i in 0..nx {
            for a in 0..nx {
                for b in 0..nx {
                    phixx[i][a][b] = self.pool.diff(phix[i][a], xs[b]).map_err(err)?;
                }
                for l in 0..nq {
                    phixq[i][a][l] = self.pool.diff(phix[i][a], qs[l]).map_err(err)?;
                }
            }
            for k in 0..nq {
                for l in 0..nq {
                    phiqq[i][k][l] = self.pool.diff(phiq[i][k], qs[l]).map_err(err)?;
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
                        terms.push(self.pool.mul2(adj[j][i], r[i]));
                    }
                    let sum = self.pool.add(&terms);
                    let neg = self.pool.neg(sum);
                    let value = self.pool.mul2(neg, inv_det);
                    let name = format!("d2{}_d{}_d{}", names[j], qnames[k], qnames[l]);
                    let sym = self.pool.declare_intermediate(&name, value).map_err(err)?;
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
        // The Newton start.
        let mut start = x0.clone();
        match &reduced {
            &Some((ref c, k_star)) => {
                let mut s_terms = Vec::new();
                for (k, ck) in c.iter().enumerate() {
                    let q = self.pool.sym(qs[k]);
                    s_terms.push(self.pool.scale(ck, q));
                }
                let s_e = self.pool.add(&s_terms);
                for j in 0..nx {
                    let d1 = jac[j][k_star];
                    let d2 = self.pool.diff(d1, qs[k_star]).map_err(err)?;
                    let (a1, a2) = (numeric(self, d1)?, numeric(self, d2)?);
                    let a1 = self.pool.num(exact_f64(a1));
                    let a2 = self.pool.num(exact_f64(a2 / 2.0));
                    let s2 = self.pool.powi(s_e, 2).map_err(err)?;
                    let t1 = self.pool.mul2(a1, s_e);
                    let t2 = self.pool.mul2(a2, s2);
                    start[j] = self.pool.add(&[x0[j], t1, t2]);
                }
            }
            None => {
                for j in 0..nx {
                    let mut terms = vec![x0[j]];
                    for (k, &q) in qs.iter().enumerate() {
                        let a = numeric(self, jac[j][k])?;
                        let a = self.pool.num(exact_f64(a));
                        let qe = self.pool.sym(q);
                        terms.push(self.pool.mul2(a, qe));
                    }
                    start[j] = self.pool.add(&terms);
                }
            }
        }
        // Trigonometric companions: sin(x), cos(x) of the dependents that the constraints use, carried
        // through the Newton steps as values of their own.
        let mut trig: Vec<Trig> = Vec::new();
        {
            let mut roots: Vec<ExprId> = eqs.to_vec();
            roots.extend(phix.iter().flatten());
            let reach: std::collections::HashSet<ExprId> = self.pool.reachable(&roots).into_iter().collect();
            for (j, &x) in xs.iter().enumerate() {
                let xe = self.pool.sym(x);
                let nodes = [self.pool.sin(xe), self.pool.cos(xe)];
                if nodes.iter().any(|n| reach.contains(n)) {
                    let mut syms = [x; 2];
                    for (k, f) in ["sin", "cos"].iter().enumerate() {
                        let name = format!("{f}_{}", names[j]);
                        let name = if self.pool.lookup(&name).is_none() { name } else { format!("__{name}") };
                        syms[k] = self.pool.declare_intermediate(&name, nodes[k]).map_err(err)?;
                    }
                    trig.push(Trig { index: j, nodes, syms });
                }
            }
        }
        let mut eqs_t = eqs.to_vec();
        let mut phix_t = phix.clone();
        for t in &trig {
            for k in 0..2 {
                let to = self.pool.sym(t.syms[k]);
                for e in eqs_t.iter_mut().chain(phix_t.iter_mut().flatten()) {
                    *e = self.pool.replace(*e, t.nodes[k], to).map_err(err)?;
                }
            }
        }
        // Polynomial mode: when the constraints read the angles only through their sines and cosines,
        // Newton's unknowns are the other dependents and the companions themselves, with
        // sin^2 + cos^2 = 1 as one more equation per angle. The residuals are then polynomials: no
        // trigonometric call on the chain of steps.
        // Otherwise the constraints keep their sines and cosines (one sin_cos per step) and no
        // companions ride along.
        let poly = self.polynomial_system(&eqs_t, &trig).map_err(err)?;
        if poly.is_none() {
            // The companion symbols declared above stay unused.
            trig.clear();
            eqs_t = eqs.to_vec();
            phix_t = phix.clone();
        }
        // The start as named symbols: the Taylor start by definition, an input for a warm start; the
        // trigonometric companions start as sin and cos of the start.
        let mut starts = Vec::with_capacity(nx + 2 * trig.len());
        for j in 0..nx {
            starts.push(self.pool.declare_intermediate(&format!("__start_{}", names[j]), start[j]).map_err(err)?);
        }
        for t in &trig {
            let xe = self.pool.sym(starts[t.index]);
            let values = [self.pool.sin(xe), self.pool.cos(xe)];
            for k in 0..2 {
                let name = format!("__start_{}", self.name_of(t.syms[k]));
                starts.push(self.pool.declare_intermediate(&name, values[k]).map_err(err)?);
            }
        }
        let start_syms: Vec<ExprId> = starts.iter().map(|&s| self.pool.sym(s)).collect();
        let warm =
            self.iterate(&poly, &eqs_t, &phix_t, &trig, start_syms.clone(), WARM_ITERATIONS, "__warm_").map_err(err)?;
        // With an invariant combination the pose is a function of one variable s: a polynomial fitted
        // to the exact pose over the travel range starts Newton close enough for fewer steps.
        let mut iterations = NEWTON_ITERATIONS;
        if let Some((c, k_star)) = &reduced
            && let Some((fitted, fit)) = {
                // One Newton step as an expression of the start (a single step declares no symbols).
                let one = self.iterate(&poly, &eqs_t, &phix_t, &trig, start_syms.clone(), 1, "__fit_").map_err(err)?;
                // Fitted: the unknowns' starts (with polynomial Newton the companions are unknowns).
                let fitted: Vec<usize> = match &poly {
                    Some(p) => p.positions.clone(),
                    None => (0..nx).collect(),
                };
                self.fit_start(&starts, &fitted, &one, *k_star, &params).map(|f| (fitted, f))
            }
        {
            let mut s_terms = Vec::new();
            for (k, ck) in c.iter().enumerate() {
                let q = self.pool.sym(qs[k]);
                s_terms.push(self.pool.scale(ck, q));
            }
            let s_e = self.pool.add(&s_terms);
            for (&j, coefs) in fitted.iter().zip(&fit) {
                // A sum of powers, not Horner's rule: a few more products, but the powers are shared and
                // the sum is a balanced tree, so the start is a short chain ahead of the Newton steps.
                let mut terms = Vec::with_capacity(coefs.len());
                for (p, &a) in coefs.iter().enumerate() {
                    let a = self.pool.num(exact_f64(a));
                    let sp = self.pool.powi(s_e, p as i64).map_err(err)?;
                    terms.push(self.pool.mul2(a, sp));
                }
                let value = self.pool.add(&terms);
                let name = self.name_of(starts[j]);
                self.pool.declare_intermediate(&name, value).map_err(err)?;
            }
            iterations = FITTED_ITERATIONS;
        }
        self.warm = Some((starts, warm));
        let x = self.iterate(&poly, &eqs_t, &phix_t, &trig, start_syms, iterations, "__newton_").map_err(err)?;
        let mut out = Vec::with_capacity(nx);
        for j in 0..nx {
            self.pool.declare_intermediate(&names[j], x[j]).map_err(err)?;
            out.push((xs[j], x[j]));
        }
        for (t_index, t) in trig.iter().enumerate() {
            for k in 0..2 {
                let name = self.name_of(t.syms[k]);
                self.pool.declare_intermediate(&name, x[nx + 2 * t_index + k]).map_err(err)?;
                self.pose_trig.push((t.syms[k], t.nodes[k]));
            }
            // The companions must end on the unit circle: off it (Newton not converged) the pose is not
            // a pose.
            let (sv, cv) = (self.pool.sym(t.syms[0]), self.pool.sym(t.syms[1]));
            let s2 = self.pool.powi(sv, 2).map_err(err)?;
            let c2 = self.pool.powi(cv, 2).map_err(err)?;
            let minus_one = self.pool.int(-1);
            let unit = self.pool.add(&[s2, c2, minus_one]);
            self.residual_checks.push((unit, 1e-12));
        }
        // The residual at the emitted pose, against a tolerance scaled by the constraint's gradient.
        for i in 0..nx {
            let mut scale = 1f64;
            for j in 0..nx {
                scale = scale.max(numeric(self, phix[i][j])?.abs());
            }
            self.residual_checks.push((eqs[i], 1e-9 * scale));
        }
        Ok((out, None, vec![(det_e, 1e-9 * det0.abs())], iterations))
    }

    /// `iterations` unrolled Newton steps `x <- x - Phi_x(x)^-1 Phi(x)` from `x` (the dependents).
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    fn newton(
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
                    let sym = self.pool.declare_intermediate(&name, *e)?;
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
    fn polynomial_system(&mut self, eqs: &[ExprId], trig: &[Trig]) -> Result<Option<Poly>, AlgebraError> {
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
    fn iterate(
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
    fn newton_poly(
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
                    let sym = self.pool.declare_intermediate(&name, next)?;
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
    fn fit_start(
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
            crate::eval::eval_dag(pool, e, &|x| env.iter().rev().find(|p| p.0 == x).map(|p| p.1)).ok()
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
            let coef_t = solve_dense(a, b)?;
            // Powers of s, rounded to 12 significant digits.
            fits.push(
                coef_t.iter().enumerate().map(|(p, &c)| round_significant(c / FIT_TRAVEL.powi(p as i32), 12)).collect(),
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
    fn invariant_combination(
        &mut self,
        g: &[Vec<f64>],
        phiq: &[Vec<ExprId>],
    ) -> Result<Option<(Vec<crate::expr::Rational>, usize)>, AlgebraError> {
        let n = g.first().map_or(0, Vec::len);
        if n < 2 {
            return Ok(None);
        }
        let Some(row) = g.iter().max_by(|a, b| norm(a).total_cmp(&norm(b))) else { return Ok(None) };
        let k_star = (0..n).max_by(|&a, &b| row[a].abs().total_cmp(&row[b].abs())).unwrap_or(0);
        if row[k_star] == 0.0 {
            return Ok(None);
        }
        let c: Vec<crate::expr::Rational> = row.iter().map(|v| small_rational(v / row[k_star])).collect();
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

    /// Replaces intermediates other than `keep` by their definitions.
    fn inline_except(&mut self, e: ExprId, keep: &[SymbolId]) -> Result<ExprId, AlgebraError> {
        let mut e = e;
        for _ in 0..64 {
            let map: Vec<(SymbolId, ExprId)> = self
                .pool
                .free_symbols(e)
                .into_iter()
                .filter(|s| !keep.contains(s))
                .filter_map(|s| {
                    let sym = self.pool.symbol(s);
                    match (sym.kind, sym.definition) {
                        (SymbolKind::Intermediate, Some(d)) => Some((s, d)),
                        _ => None,
                    }
                })
                .collect();
            if map.is_empty() {
                return Ok(e);
            }
            e = self.pool.subst(e, &map)?;
        }
        Err(AlgebraError::CyclicDefinition)
    }

    /// The intermediates whose value depends on the velocities.
    fn velocity_dependent(&self) -> Vec<SymbolId> {
        let mut dep: Vec<SymbolId> = Vec::new();
        loop {
            let before = dep.len();
            for (id, s) in self.pool.symbols() {
                if s.kind != SymbolKind::Intermediate || dep.contains(&id) {
                    continue;
                }
                if let Some(d) = s.definition {
                    let fs = self.pool.free_symbols(d);
                    if fs.iter().any(|f| self.vels.contains(f) || dep.contains(f)) {
                        dep.push(id);
                    }
                }
            }
            if dep.len() == before {
                return dep;
            }
        }
    }

    /// `h` without the terms of degree two or more in the velocities: its first-order Taylor
    /// polynomial in the velocities about zero (exact, since `h` is quadratic in them).
    fn drop_products(&mut self, h: ExprId) -> Result<ExprId, syn::Error> {
        let span = self.name_span;
        let vdep = self.velocity_dependent();
        let keep: Vec<SymbolId> = self
            .pool
            .symbols()
            .filter(|(id, s)| s.kind == SymbolKind::Intermediate && !vdep.contains(id))
            .map(|(id, _)| id)
            .collect();
        let inlined = self.inline_except(h, &keep).map_err(|e| algebra(span, e))?;
        let zero = self.pool.zero();
        let point: Vec<(SymbolId, ExprId)> = self.vels.iter().map(|&v| (v, zero)).collect();
        self.pool.taylor(inlined, &point, 1).map_err(|e| algebra(span, e))
    }

    /// Checks numerically that T is a quadratic form in the velocities: `T(q, 0) = 0` and
    /// `T(q, 2 v) = 4 T(q, v)` at a few seeded states.
    fn check_quadratic(&mut self, kinetic: ExprId) -> Result<(), syn::Error> {
        let mut rng = crate::testing::SplitMix(0x7175_6164);
        let params: Vec<(SymbolId, f64)> = self.params.iter().map(|p| (p.symbol, p.default)).collect();
        for _ in 0..4 {
            let qs: Vec<f64> = self.coords.iter().map(|_| rng.uniform(-0.01, 0.01)).collect();
            let vs: Vec<f64> = self.vels.iter().map(|_| rng.uniform(-0.5, 0.5)).collect();
            let eval = |scale: f64| {
                let env = |s: SymbolId| -> Option<f64> {
                    if let Some(i) = self.coords.iter().position(|&c| c == s) {
                        return Some(qs[i]);
                    }
                    if let Some(i) = self.vels.iter().position(|&c| c == s) {
                        return Some(scale * vs[i]);
                    }
                    if let Some(p) = params.iter().find(|p| p.0 == s) {
                        return Some(p.1);
                    }
                    (self.inputs.contains(&s) || self.input_rates.contains(&s) || s == self.time).then_some(0.0)
                };
                crate::eval::eval_dag(&self.pool, kinetic, &env).ok()
            };
            let (Some(t0), Some(t1), Some(t2)) = (eval(0.0), eval(1.0), eval(2.0)) else { continue };
            if !(t0.is_finite() && t1.is_finite() && t2.is_finite()) {
                continue;
            }
            let scale = t1.abs().max(t2.abs()).max(1e-300);
            if t0.abs() > 1e-9 * scale || (t2 - 4.0 * t1).abs() > 1e-9 * scale {
                return Err(syn::Error::new(
                    self.kinetic_span,
                    "the kinetic energy must be quadratic in the velocities: T(q, 0) = 0 and T(q, 2v) = 4 T(q, v)",
                ));
            }
        }
        Ok(())
    }

    /// `q̈ = −M⁻¹ h` with the entries of `M` and `h` as named intermediates: Cramer's rule with one
    /// shared determinant for `n ≤ 3`, an unrolled LDLᵀ factorisation otherwise.
    fn solve_accelerations(
        &mut self,
        mass: &[Vec<ExprId>],
        bias: &[ExprId],
    ) -> Result<(Vec<ExprId>, Vec<ExprId>), syn::Error> {
        let span = self.name_span;
        let n = mass.len();
        let err = |e| algebra(span, e);
        let names: Vec<String> = self.coords.iter().map(|&c| self.name_of(c)).collect();
        let mut m = vec![vec![self.pool.zero(); n]; n];
        for i in 0..n {
            for j in i..n {
                let e = mass[i][j];
                let v = if matches!(self.pool.node(e), Node::Num(_)) {
                    e
                } else {
                    let s = self.pool.declare_intermediate(&format!("M_{}_{}", names[i], names[j]), e).map_err(err)?;
                    self.pool.sym(s)
                };
                m[i][j] = v;
                m[j][i] = v;
            }
        }
        let mut h = Vec::with_capacity(n);
        for i in 0..n {
            let s = self.pool.declare_intermediate(&format!("h_{}", names[i]), bias[i]).map_err(err)?;
            h.push(self.pool.sym(s));
        }
        if n <= 3 {
            let unknowns: Vec<SymbolId> = (0..n)
                .map(|i| self.pool.declare(&format!("__qdd{i}"), SymbolKind::Parameter))
                .collect::<Result<_, _>>()
                .map_err(err)?;
            let mut eqs = Vec::with_capacity(n);
            for i in 0..n {
                let mut terms = vec![h[i]];
                for (j, &u) in unknowns.iter().enumerate() {
                    let ue = self.pool.sym(u);
                    terms.push(self.pool.mul2(m[i][j], ue));
                }
                eqs.push(self.pool.add(&terms));
            }
            let sol = self
                .pool
                .solve_linear(&eqs, &unknowns)
                .map_err(|e| syn::Error::new(span, format!("the mass matrix is singular for every state ({e})")))?;
            let det = sol.denominator;
            let dname = if self.pool.lookup("det_M").is_none() { "det_M" } else { "__det_M" };
            let d = self.pool.declare_intermediate(dname, det).map_err(err)?;
            let de = self.pool.sym(d);
            let inv = self.pool.powi(de, -1).map_err(err)?;
            if self.state_independent(mass).map_err(err)? {
                // A constant mass matrix: q'' = -M^-1 h with the entries of -M^-1 named, so they are
                // computed once per parameter set and the accelerations cost n^2 products.
                let hs: Vec<SymbolId> = h.iter().map(|&e| self.pool.as_sym(e).expect("h is named")).collect();
                let mut acc = Vec::with_capacity(n);
                for (i, &num) in sol.numerators.iter().enumerate() {
                    let mut terms = Vec::with_capacity(n);
                    for (j, &hj) in hs.iter().enumerate() {
                        let c = self.pool.diff(num, hj).map_err(err)?;
                        let c = self.pool.mul2(c, inv);
                        let name = format!("Minv_{}_{}", names[i], names[j]);
                        let sym = self.pool.declare_intermediate(&name, c).map_err(err)?;
                        let ce = self.pool.sym(sym);
                        terms.push(self.pool.mul2(ce, h[j]));
                    }
                    acc.push(self.pool.add(&terms));
                }
                return Ok((acc, vec![de]));
            }
            let acc = sol.numerators.iter().map(|&num| self.pool.mul2(num, inv)).collect();
            return Ok((acc, vec![de]));
        }
        // LDLᵀ: M = L D Lᵀ with unit lower L; then L y = −h, D z = y, Lᵀ x = z.
        let mut l = vec![vec![self.pool.zero(); n]; n];
        let mut d = vec![self.pool.zero(); n];
        let mut dinv = vec![self.pool.zero(); n];
        for j in 0..n {
            let mut terms = vec![m[j][j]];
            for k in 0..j {
                let t = self.pool.mul(&[l[j][k], l[j][k], d[k]]);
                terms.push(self.pool.neg(t));
            }
            let dj = self.pool.add(&terms);
            let s = self.pool.declare_intermediate(&format!("D_{}", names[j]), dj).map_err(err)?;
            d[j] = self.pool.sym(s);
            dinv[j] = self.pool.powi(d[j], -1).map_err(err)?;
            for i in j + 1..n {
                let mut terms = vec![m[i][j]];
                for k in 0..j {
                    let t = self.pool.mul(&[l[i][k], l[j][k], d[k]]);
                    terms.push(self.pool.neg(t));
                }
                let s = self.pool.add(&terms);
                let lij = self.pool.mul2(s, dinv[j]);
                let sym = self.pool.declare_intermediate(&format!("L_{}_{}", names[i], names[j]), lij).map_err(err)?;
                l[i][j] = self.pool.sym(sym);
            }
        }
        let mut y = vec![self.pool.zero(); n];
        for i in 0..n {
            let mut terms = vec![self.pool.neg(h[i])];
            for k in 0..i {
                let t = self.pool.mul2(l[i][k], y[k]);
                terms.push(self.pool.neg(t));
            }
            y[i] = self.pool.add(&terms);
        }
        let mut x = vec![self.pool.zero(); n];
        for i in (0..n).rev() {
            let mut terms = vec![self.pool.mul2(y[i], dinv[i])];
            for k in i + 1..n {
                let t = self.pool.mul2(l[k][i], x[k]);
                terms.push(self.pool.neg(t));
            }
            let xi = self.pool.add(&terms);
            let s = self.pool.declare_intermediate(&format!("{}_ddot_solved", names[i]), xi).map_err(err)?;
            x[i] = self.pool.sym(s);
        }
        Ok((x, d))
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// Solves the small dense system `a x = b` by Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
fn solve_dense(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col] == 0.0 || !a[pivot][col].is_finite() {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let tail: f64 = (row + 1..n).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - tail) / a[row][row];
    }
    Some(x)
}

/// `v` rounded to `digits` significant decimal digits.
fn round_significant(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - e);
    (v * scale).round() / scale
}

/// The exact rational of an `f64`.
fn exact_f64(v: f64) -> crate::expr::Rational {
    crate::expr::Rational::from_float(v).unwrap_or_default()
}

/// A rational with a small denominator near `v` (continued fractions), for a combination such as
/// `zu - zs` read off floating-point gradients; the caller proves it symbolically.
fn small_rational(v: f64) -> crate::expr::Rational {
    let (mut h0, mut h1, mut k0, mut k1) = (0i64, 1i64, 1i64, 0i64);
    let mut x = v;
    for _ in 0..12 {
        let a = x.floor();
        if a.abs() > 1e9 {
            break;
        }
        let a = a as i64;
        let (h2, k2) = (a * h1 + h0, a * k1 + k0);
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        if k1 != 0 && (h1 as f64 / k1 as f64 - v).abs() < 1e-12 * v.abs().max(1.0) {
            break;
        }
        let frac = x - a as f64;
        if frac.abs() < 1e-12 {
            break;
        }
        x = 1.0 / frac;
    }
    if k1 == 0 { crate::expr::int(0) } else { crate::expr::ratio(h1, k1) }
}

/// The determinant and the adjugate of a square matrix of expressions (`n <= 3`), so that
/// `A^-1 = adj / det`.
#[allow(clippy::needless_range_loop)] // Cofactor formulas read best with explicit indices.
fn adjugate(pool: &mut Pool, a: &[Vec<ExprId>]) -> Result<(ExprId, Vec<Vec<ExprId>>), AlgebraError> {
    let n = a.len();
    let minor = |pool: &mut Pool, skip_r: usize, skip_c: usize| -> Result<ExprId, AlgebraError> {
        let m: Vec<Vec<ExprId>> = (0..n)
            .filter(|&r| r != skip_r)
            .map(|r| (0..n).filter(|&c| c != skip_c).map(|c| a[r][c]).collect())
            .collect();
        determinant(pool, &m)
    };
    let det = determinant(pool, a)?;
    let mut adj = vec![vec![pool.zero(); n]; n];
    if n == 1 {
        adj[0][0] = pool.one();
        return Ok((det, adj));
    }
    for r in 0..n {
        for c in 0..n {
            let m = minor(pool, r, c)?;
            // adj[c][r] = (-1)^(r+c) M_rc
            adj[c][r] = if (r + c) % 2 == 0 { m } else { pool.neg(m) };
        }
    }
    Ok((det, adj))
}

/// The determinant by cofactor expansion along the first row.
fn determinant(pool: &mut Pool, a: &[Vec<ExprId>]) -> Result<ExprId, AlgebraError> {
    let n = a.len();
    match n {
        0 => Ok(pool.one()),
        1 => Ok(a[0][0]),
        2 => {
            let p = pool.mul2(a[0][0], a[1][1]);
            let q = pool.mul2(a[0][1], a[1][0]);
            Ok(pool.sub(p, q))
        }
        _ => {
            let mut terms = Vec::with_capacity(n);
            for c in 0..n {
                let m: Vec<Vec<ExprId>> =
                    (1..n).map(|r| (0..n).filter(|&k| k != c).map(|k| a[r][k]).collect()).collect();
                let d = determinant(pool, &m)?;
                let t = pool.mul2(a[0][c], d);
                terms.push(if c % 2 == 0 { t } else { pool.neg(t) });
            }
            Ok(pool.add(&terms))
        }
    }
}
