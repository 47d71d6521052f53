//! Lagrange's equations of a mechanism whose dependents are defined: the Euler–Lagrange expressions,
//! their split into the mass matrix `M(q)` and the bias `h`, the paper's option of dropping velocity
//! products, and the branch-free solve `q̈ = −M⁻¹ h`.

use super::error::{MechError, MechErrorKind};
use super::{Mechanism, at};
use crate::algebra::matrix::ldlt_solve;
use crate::expr::{AlgebraError, ExprId, Node, SymbolId, SymbolKind};

/// The most coordinates the mass matrix may couple into one group (the size of the densest system
/// that generates in a few seconds; any number of such groups may sit side by side).
pub const MAX_COUPLED: usize = 64;

/// The equations of motion `M(q) q̈ + h = 0` and their solution.
pub(super) struct Motion {
    /// `M(q)`, symmetric, by rows.
    pub mass: Vec<Vec<ExprId>>,
    /// `h(q, q̇, u, u̇)`.
    pub bias: Vec<ExprId>,
    /// `q̈ = −M⁻¹ h`.
    pub accelerations: Vec<ExprId>,
    /// Pivots that must stay positive.
    pub pivots: Vec<ExprId>,
}

/// The accelerations and the pivots that must stay positive.
struct Solved {
    accelerations: Vec<ExprId>,
    pivots: Vec<ExprId>,
}

impl Mechanism {
    /// The Euler–Lagrange equations, split and solved (`rates` as for the total time derivative).
    pub(super) fn equations_of_motion(&mut self, rates: &[(SymbolId, SymbolId)]) -> Result<Motion, MechError> {
        let loc = self.name_loc;
        let err = at(loc);
        let kinetic = self.simplify(self.kinetic, self.kinetic_loc)?;
        let potential = self.simplify(self.potential, loc)?;
        let dissipation = self.simplify(self.dissipation, loc)?;
        self.check_quadratic(kinetic)?;
        let lagrangian = self.pool.sub(kinetic, potential);
        let n = self.coords.len();
        let mut el = Vec::with_capacity(n);
        for i in 0..n {
            let p = self.pool.diff(lagrangian, self.vels[i]).map_err(&err)?;
            self.check_no_input_rate(p, i)?;
            let dp = self.pool.time_derivative(p, rates, Some(self.time)).map_err(&err)?;
            let dl = self.pool.diff(lagrangian, self.coords[i]).map_err(&err)?;
            let dd = self.pool.diff(dissipation, self.vels[i]).map_err(&err)?;
            let q = self.simplify(self.forces[i], loc)?;
            let a = self.pool.sub(dp, dl);
            let b = self.pool.sub(dd, q);
            el.push(self.pool.add2(a, b));
        }
        let zero = self.pool.zero();
        let to_zero: std::collections::HashMap<SymbolId, ExprId> = self.accs.iter().map(|&a| (a, zero)).collect();
        let mut mass = vec![vec![zero; n]; n];
        let mut bias = Vec::with_capacity(n);
        for (i, row) in mass.iter_mut().enumerate() {
            // An equation reads few accelerations in a sparse system: the other entries stay 0.
            let deps = self.pool.dependencies(el[i]);
            for (entry, &acc) in row.iter_mut().zip(&self.accs) {
                if deps.binary_search(&acc).is_err() {
                    continue;
                }
                let m = self.pool.diff(el[i], acc).map_err(&err)?;
                *entry = self.pool.subst_map(m, &to_zero).map_err(&err)?;
            }
            let h = self.pool.subst_map(el[i], &to_zero).map_err(&err)?;
            let h = if self.drop_velocity_products { self.drop_products(h)? } else { h };
            bias.push(h);
        }
        self.check_coupling(&mass)?;
        self.check_design_state(&mass, &bias)?;
        let solved = self.solve_accelerations(&mass, &bias)?;
        Ok(Motion { mass, bias, accelerations: solved.accelerations, pivots: solved.pivots })
    }

    /// Refuses a generalized momentum `p = ∂L/∂q̇_i` that reads an input's rate: its time derivative
    /// would need the input's second derivative, which inputs do not have.
    fn check_no_input_rate(&mut self, p: ExprId, i: usize) -> Result<(), MechError> {
        for k in 0..self.input_rates.len() {
            let d = self.pool.diff(p, self.input_rates[k]).map_err(at(self.kinetic_loc))?;
            if d != self.pool.zero() {
                let coordinate = self.name_of(self.coords[i]);
                let rate = self.name_of(self.input_rates[k]);
                return Err(MechError::new(
                    self.kinetic_loc,
                    MechErrorKind::MomentumReadsInputRate { coordinate, rate },
                ));
            }
        }
        Ok(())
    }

    /// Refuses a mass matrix that couples more than [`MAX_COUPLED`] coordinates into one group (joined
    /// by nonzero off-diagonal entries): the solve of a coupled group, and the Jacobian through it,
    /// grow with a high power of its size, whereas uncoupled groups cost what they hold.
    fn check_coupling(&self, mass: &[Vec<ExprId>]) -> Result<(), MechError> {
        let n = mass.len();
        let zero = self.pool.zero();
        let mut parent: Vec<usize> = (0..n).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for (i, row) in mass.iter().enumerate() {
            for (j, &e) in row.iter().enumerate().skip(i + 1) {
                if e != zero {
                    let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let mut size = vec![0usize; n];
        for i in 0..n {
            size[root(&mut parent, i)] += 1;
        }
        match (0..n).find(|&r| size[r] > MAX_COUPLED) {
            Some(r) => {
                let kind = MechErrorKind::TooManyCoupled { coupled: size[r], first: self.name_of(self.coords[r]) };
                Err(MechError::new(self.kinetic_loc, kind))
            }
            None => Ok(()),
        }
    }

    /// Checks the equations of motion at the design state (all coordinates, velocities and inputs 0,
    /// parameters at their defaults) when it is inside the declared domain: they must be finite there
    /// (a `sqrt` of a negative number, say, is refused), and the kinetic energy positive definite (an
    /// `LDLᵀ` factorisation of the mass matrix must have positive pivots, relative to the largest
    /// diagonal entry).
    fn check_design_state(&self, mass: &[Vec<ExprId>], bias: &[ExprId]) -> Result<(), MechError> {
        let zero = vec![0.0; self.coords.len()];
        if !self.domains.iter().all(|d| d.contains(&zero)) {
            return Ok(());
        }
        let params: Vec<(SymbolId, f64)> = self.params.iter().map(|p| (p.symbol, p.default)).collect();
        let env = |s: SymbolId| -> Option<f64> {
            if let Some(p) = params.iter().find(|p| p.0 == s) {
                return Some(p.1);
            }
            let state = self.coords.contains(&s)
                || self.vels.contains(&s)
                || self.inputs.contains(&s)
                || self.input_rates.contains(&s)
                || s == self.time;
            state.then_some(0.0)
        };
        let n = mass.len();
        // The entries that are 0 whatever the values (most of a sparse system's) are not evaluated.
        let zero = self.pool.zero();
        let mut places: Vec<usize> = (0..n * n).filter(|&k| mass[k / n][k % n] != zero).collect();
        places.extend(n * n..n * n + n);
        let entries: Vec<ExprId> =
            places.iter().map(|&k| if k < n * n { mass[k / n][k % n] } else { bias[k - n * n] }).collect();
        let Ok(evaluated) = crate::expr::eval::eval_many(&self.pool, &entries, &env) else { return Ok(()) };
        if let Some(p) = evaluated.iter().position(|v| !v.is_finite()) {
            let k = places[p];
            let what = if k < n * n {
                format!("the mass matrix entry M[{}][{}]", k / n, k % n)
            } else {
                format!("the equation of `{}`", self.name_of(self.coords[k - n * n]))
            };
            return Err(MechError::new(self.name_loc, MechErrorKind::NotFiniteAtDesign { what, value: evaluated[p] }));
        }
        let mut values = vec![0.0; n * n];
        for (&k, &v) in places.iter().zip(&evaluated) {
            if k < n * n {
                values[k] = v;
            }
        }
        let m = |i: usize, j: usize| values[i * n + j];
        let scale = (0..n).map(|i| m(i, i).abs()).fold(0.0, f64::max);
        // LDLᵀ over the nonzero entries: `row_nz[i]` holds the columns `k < i` where `L[i][k]` may be
        // nonzero (a structural zero of `M` with no fill-in stays 0).
        let mut l = vec![vec![0.0; n]; n];
        let mut row_nz: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut d = vec![0.0; n];
        for j in 0..n {
            d[j] = m(j, j) - row_nz[j].iter().map(|&k| l[j][k] * l[j][k] * d[k]).sum::<f64>();
            if d[j] <= 1e-12 * scale {
                let coordinate = self.name_of(self.coords[j]);
                return Err(MechError::new(
                    self.kinetic_loc,
                    MechErrorKind::KineticNotPositive { coordinate, pivot: d[j] },
                ));
            }
            for i in j + 1..n {
                let structural = mass[i][j] != zero || row_nz[i].iter().any(|&k| l[j][k] != 0.0);
                if structural {
                    l[i][j] = (m(i, j) - row_nz[i].iter().map(|&k| l[i][k] * l[j][k] * d[k]).sum::<f64>()) / d[j];
                    row_nz[i].push(j);
                }
            }
        }
        Ok(())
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
    fn drop_products(&mut self, h: ExprId) -> Result<ExprId, MechError> {
        let err = at(self.name_loc);
        let vdep = self.velocity_dependent();
        let keep: Vec<SymbolId> = self
            .pool
            .symbols()
            .filter(|(id, s)| s.kind == SymbolKind::Intermediate && !vdep.contains(id))
            .map(|(id, _)| id)
            .collect();
        let inlined = self.inline_except(h, &keep).map_err(&err)?;
        let zero = self.pool.zero();
        let point: Vec<(SymbolId, ExprId)> = self.vels.iter().map(|&v| (v, zero)).collect();
        self.pool.taylor(inlined, &point, 1).map_err(&err)
    }

    /// Checks numerically that T is a quadratic form in the velocities: `T(q, 0) = 0` and
    /// `T(q, 2 v) = 4 T(q, v)` at a few seeded states.
    fn check_quadratic(&mut self, kinetic: ExprId) -> Result<(), MechError> {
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
                crate::expr::eval::eval_dag(&self.pool, kinetic, &env).ok()
            };
            let (Some(t0), Some(t1), Some(t2)) = (eval(0.0), eval(1.0), eval(2.0)) else { continue };
            if !(t0.is_finite() && t1.is_finite() && t2.is_finite()) {
                continue;
            }
            let scale = t1.abs().max(t2.abs()).max(1e-300);
            if t0.abs() > 1e-9 * scale || (t2 - 4.0 * t1).abs() > 1e-9 * scale {
                return Err(MechError::new(self.kinetic_loc, MechErrorKind::KineticNotQuadratic));
            }
        }
        Ok(())
    }

    /// `q̈ = −M⁻¹ h` with the entries of `M` and `h` as named intermediates: Cramer's rule with one
    /// shared determinant for `n ≤ 3`, an unrolled LDLᵀ factorisation otherwise.
    fn solve_accelerations(&mut self, mass: &[Vec<ExprId>], bias: &[ExprId]) -> Result<Solved, MechError> {
        let loc = self.name_loc;
        let n = mass.len();
        let err = at(loc);
        let names: Vec<String> = self.coords.iter().map(|&c| self.name_of(c)).collect();
        let mut m = vec![vec![self.pool.zero(); n]; n];
        for i in 0..n {
            for j in i..n {
                let e = mass[i][j];
                let v = if matches!(self.pool.node(e), Node::Num(_)) {
                    e
                } else {
                    let s = self.pool.fresh_intermediate(&format!("M_{}_{}", names[i], names[j]), e);
                    self.pool.sym(s)
                };
                m[i][j] = v;
                m[j][i] = v;
            }
        }
        let mut h = Vec::with_capacity(n);
        for i in 0..n {
            let s = self.pool.fresh_intermediate(&format!("h_{}", names[i]), bias[i]);
            h.push(self.pool.sym(s));
        }
        if n > 3 {
            let (accelerations, pivots) = ldlt_solve(&mut self.pool, &m, &h, &names).map_err(&err)?;
            return Ok(Solved { accelerations, pivots });
        }
        let unknowns: Vec<SymbolId> = (0..n)
            .map(|i| self.pool.declare(&format!("__qdd{i}"), SymbolKind::Parameter))
            .collect::<Result<_, _>>()
            .map_err(&err)?;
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
            .map_err(|e| MechError::new(loc, MechErrorKind::SingularMass(e.to_string())))?;
        let det = sol.denominator;
        let dname = if self.pool.lookup("det_M").is_none() { "det_M" } else { "__det_M" };
        let d = self.pool.fresh_intermediate(dname, det);
        let de = self.pool.sym(d);
        let inv = self.pool.powi(de, -1).map_err(&err)?;
        if !self.state_independent(mass).map_err(&err)? {
            let accelerations = sol.numerators.iter().map(|&num| self.pool.mul2(num, inv)).collect();
            return Ok(Solved { accelerations, pivots: vec![de] });
        }
        // A constant mass matrix: q'' = -M^-1 h with the entries of -M^-1 named, so they are computed
        // once per parameter set and the accelerations cost n^2 products.
        let hs: Vec<SymbolId> = h.iter().map(|&e| self.pool.as_sym(e).expect("h is named")).collect();
        let mut accelerations = Vec::with_capacity(n);
        for (i, &num) in sol.numerators.iter().enumerate() {
            let mut terms = Vec::with_capacity(n);
            for (j, &hj) in hs.iter().enumerate() {
                let c = self.pool.diff(num, hj).map_err(&err)?;
                let c = self.pool.mul2(c, inv);
                let name = format!("Minv_{}_{}", names[i], names[j]);
                let sym = self.pool.fresh_intermediate(&name, c);
                let ce = self.pool.sym(sym);
                terms.push(self.pool.mul2(ce, h[j]));
            }
            accelerations.push(self.pool.add(&terms));
        }
        Ok(Solved { accelerations, pivots: vec![de] })
    }
}
