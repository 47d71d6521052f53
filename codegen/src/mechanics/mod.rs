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
    /// The solved dependent coordinates.
    pub dependents: Vec<(SymbolId, ExprId)>,
    /// The shared denominator of the constraint solution, when one remains after cancellation.
    pub shared_denominator: Option<ExprId>,
    /// Outputs after the options were applied.
    pub outputs: Vec<(String, ExprId)>,
}

/// The solved dependents and the shared denominator, if one remains.
type SolvedConstraints = (Vec<(SymbolId, ExprId)>, Option<ExprId>);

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
        let (dependents, shared) = self.solve_constraints()?;
        // Rates of dependents and intermediates, now that their definitions are known.
        let rates = self.rates();
        for (rate, base) in self.pending_rates.clone() {
            let b = self.pool.sym(base);
            let d = self.pool.time_derivative(b, &rates, Some(self.time)).map_err(|e| algebra(span, e))?;
            let name = self.name_of(rate);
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
        Ok(Derivation { mass, bias, accelerations, pivots, dependents, shared_denominator: shared, outputs })
    }

    /// Solves the (linear) constraints for the dependent coordinates and defines them, cancelling
    /// removable singularities exactly (EQUATIONS.md section 8).
    fn solve_constraints(&mut self) -> Result<SolvedConstraints, syn::Error> {
        if self.dependents.is_empty() {
            return Ok((Vec::new(), None));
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
        let sol = self.pool.solve_linear(&eqs, &deps).map_err(|e| match e {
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
        Ok((out, shared))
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
        let all: Vec<SymbolId> = self.pool.symbols().map(|(id, _)| id).filter(|id| !vdep.contains(id)).collect();
        let _ = all;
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
