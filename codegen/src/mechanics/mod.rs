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

/// Newton iterations of the emitted pose solve, from the Taylor start.
pub const NEWTON_ITERATIONS: usize = 3;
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
            dependents,
            shared_denominator: shared,
            outputs,
        })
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
        let mut jac = vec![vec![zero; qs.len()]; nx];
        for j in 0..nx {
            for k in 0..qs.len() {
                let mut terms = Vec::with_capacity(nx);
                for i in 0..nx {
                    terms.push(self.pool.mul2(adj[j][i], phiq[i][k]));
                }
                let sum = self.pool.add(&terms);
                let neg = self.pool.neg(sum);
                let value = self.pool.mul2(neg, inv_det);
                let sym =
                    self.pool.declare_intermediate(&format!("d{}_d{}", names[j], qnames[k]), value).map_err(err)?;
                jac[j][k] = self.pool.sym(sym);
            }
        }
        // An invariant combination s = c . q, from the numeric Jacobian at the design point.
        let mut g = vec![vec![0.0; qs.len()]; nx];
        for i in 0..nx {
            for k in 0..qs.len() {
                g[i][k] = numeric(self, phiq[i][k])?;
            }
        }
        let reduced = self.invariant_combination(&g, &phiq).map_err(err)?;
        for (j, &x) in xs.iter().enumerate() {
            let partials: Vec<(SymbolId, ExprId)> = qs.iter().copied().zip(jac[j].iter().copied()).collect();
            self.pool.set_partials(x, partials);
        }
        // The Newton start.
        let mut start = x0.clone();
        match reduced {
            Some((c, k_star)) => {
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
        // The start as named symbols: the Taylor start by definition, an input for a warm start.
        let mut starts = Vec::with_capacity(nx);
        for j in 0..nx {
            starts.push(self.pool.declare_intermediate(&format!("__start_{}", names[j]), start[j]).map_err(err)?);
        }
        let start_syms: Vec<ExprId> = starts.iter().map(|&s| self.pool.sym(s)).collect();
        let warm = self.newton(eqs, &phix, start_syms.clone(), WARM_ITERATIONS).map_err(err)?;
        self.warm = Some((starts, warm));
        let x = self.newton(eqs, &phix, start_syms, NEWTON_ITERATIONS).map_err(err)?;
        let mut out = Vec::with_capacity(nx);
        for j in 0..nx {
            self.pool.declare_intermediate(&names[j], x[j]).map_err(err)?;
            out.push((xs[j], x[j]));
        }
        // The residual at the emitted pose, against a tolerance scaled by the constraint's gradient.
        for i in 0..nx {
            let mut scale = 1f64;
            for j in 0..nx {
                scale = scale.max(numeric(self, phix[i][j])?.abs());
            }
            self.residual_checks.push((eqs[i], 1e-9 * scale));
        }
        Ok((out, None, vec![(det_e, 1e-9 * det0.abs())], NEWTON_ITERATIONS))
    }

    /// `iterations` unrolled Newton steps `x <- x - Phi_x(x)^-1 Phi(x)` from `x`.
    #[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
    fn newton(
        &mut self,
        eqs: &[ExprId],
        phix: &[Vec<ExprId>],
        mut x: Vec<ExprId>,
        iterations: usize,
    ) -> Result<Vec<ExprId>, AlgebraError> {
        let xs = self.dependents.clone();
        let nx = xs.len();
        let zero = self.pool.zero();
        let err = |e| e;
        for _ in 0..iterations {
            let map: Vec<(SymbolId, ExprId)> = xs.iter().copied().zip(x.iter().copied()).collect();
            let mut a = vec![vec![zero; nx]; nx];
            let mut r = vec![zero; nx];
            for i in 0..nx {
                r[i] = self.pool.subst(eqs[i], &map).map_err(err)?;
                for j in 0..nx {
                    a[i][j] = self.pool.subst(phix[i][j], &map).map_err(err)?;
                }
            }
            let (d, ad) = adjugate(&mut self.pool, &a).map_err(err)?;
            let inv = self.pool.powi(d, -1).map_err(err)?;
            let mut next = Vec::with_capacity(nx);
            for j in 0..nx {
                let mut terms = Vec::with_capacity(nx);
                for i in 0..nx {
                    terms.push(self.pool.mul2(ad[j][i], r[i]));
                }
                let sum = self.pool.add(&terms);
                let delta = self.pool.mul2(sum, inv);
                next.push(self.pool.sub(x[j], delta));
            }
            x = next;
        }
        Ok(x)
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
