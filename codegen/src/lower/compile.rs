//! From a derivation to SSA lists: one combined lowering of everything a solver computes (so common
//! subexpressions are shared), then the split of parameter-only values into groupings computed once
//! per parameter set, then one list per emitted function.

use super::lowerer::Lowerer;
use super::split::split_invariant;
use super::ssa::{LowerError, Ssa};
use crate::expr::{ExprId, SymbolId};
use crate::mechanics::{Derivation, Mechanism};

/// Output-name prefixes of the combined list.
pub const ACC: &str = "acc:";
/// Pivot outputs (must stay positive).
pub const PIVOT: &str = "pivot:";
/// Pivots that must stay away from zero (`nzpivot:k`, tolerance in the derivation).
pub const NZPIVOT: &str = "nzpivot:";
/// Constraint residuals that must stay small (`resid:k`, tolerance in the derivation).
pub const RESID: &str = "resid:";
/// Mass-matrix outputs `mass:i:j` (upper triangle).
pub const MASS: &str = "mass:";
/// Jacobian outputs `jac:i:j`: `∂q̈_i` by variable `j` (coordinates, velocities, inputs, input rates).
pub const JAC: &str = "jac:";
/// Declared outputs.
pub const OUT: &str = "out:";
/// Dependent coordinates.
pub const DEP: &str = "dep:";
/// Declared ranges (`dom:k`: the combination of domain `k`, bounds in the mechanism).
pub const DOMAIN: &str = "dom:";
/// The checks every function that reads the pose reports: its pivots, residuals and the domain.
pub const CHECKS: [&str; 3] = [NZPIVOT, RESID, DOMAIN];

/// A mechanism lowered and ready to emit or to interpret.
#[derive(Clone, Debug)]
pub struct Compiled {
    /// The mechanism (its pool holds every expression).
    pub mechanism: Mechanism,
    /// Its equations of motion.
    pub derivation: Derivation,
    /// Parameter groupings: inputs are the parameters, outputs the groupings (named).
    pub groupings: Ssa,
    /// Everything else: inputs are `t`, `q`, `q̇`, `u`, `u̇`, the pose (dependents of nonlinear
    /// constraints, if any), then the groupings.
    pub main: Ssa,
    /// The Jacobians (`jac:i:j`) with the checks of `rhs`: inputs are `t`, `q`, `q̇`, `u`, `u̇`, the pose
    /// (as for [`Compiled::main`]), then the parameters.
    pub linear: Ssa,
    /// For nonlinear constraints, the pose solve from its certified start (inputs `q`, then the parameters)
    /// and from a warm start (inputs `q`, the start, then the parameters).
    pub pose: Option<(Ssa, Ssa)>,
}

/// True for the outputs `rhs` checks: pivots, pose pivots and residuals, the domain.
fn is_check(name: &str) -> bool {
    [PIVOT, NZPIVOT, RESID, DOMAIN].iter().any(|p| name.starts_with(p))
}

/// The row and column of a Jacobian output `jac:i:j`.
pub fn jacobian_cell(name: &str) -> Option<(usize, usize)> {
    let (i, j) = name.strip_prefix(JAC)?.split_once(':')?;
    Some((i.parse().ok()?, j.parse().ok()?))
}

/// What a function reports besides its numbers (the interpreter's side of the emitted status).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Checks {
    /// A pivot fell below its tolerance or a pose residual stayed above its tolerance.
    pub singular: bool,
    /// A result is not finite.
    pub non_finite: bool,
    /// The state is outside the declared domain.
    pub out_of_domain: bool,
}

impl Checks {
    /// True when nothing failed.
    pub fn is_ok(&self) -> bool {
        !(self.singular || self.non_finite || self.out_of_domain)
    }
}

/// Input slot layout of [`Compiled::main`].
#[derive(Clone, Copy, Debug)]
pub struct Layout {
    /// Number of coordinates.
    pub n: usize,
    /// Number of inputs.
    pub m: usize,
    /// Number of groupings.
    pub g: usize,
    /// Number of pose inputs (dependents of nonlinear constraints and their trigonometric companions; 0
    /// otherwise).
    pub d: usize,
}

impl Layout {
    /// Slot of time.
    pub fn t(&self) -> usize {
        0
    }
    /// Slot of coordinate `i`.
    pub fn q(&self, i: usize) -> usize {
        1 + i
    }
    /// Slot of velocity `i`.
    pub fn qd(&self, i: usize) -> usize {
        1 + self.n + i
    }
    /// Slot of input `i`.
    pub fn u(&self, i: usize) -> usize {
        1 + 2 * self.n + i
    }
    /// Slot of input derivative `i`.
    pub fn ud(&self, i: usize) -> usize {
        1 + 2 * self.n + self.m + i
    }
    /// Slot of pose value `k`.
    pub fn pose(&self, k: usize) -> usize {
        1 + 2 * self.n + 2 * self.m + k
    }
    /// Slot of grouping `k`.
    pub fn grouping(&self, k: usize) -> usize {
        1 + 2 * self.n + 2 * self.m + self.d + k
    }
}

impl Compiled {
    /// Lowers a derived mechanism.
    pub fn new(mechanism: Mechanism, derivation: Derivation) -> Result<Compiled, LowerError> {
        let m = &mechanism;
        let pool = &m.pool;
        let mut inputs: Vec<SymbolId> = vec![m.time];
        inputs.extend(&m.coords);
        inputs.extend(&m.vels);
        inputs.extend(&m.inputs);
        inputs.extend(&m.input_rates);
        // With nonlinear constraints the pose is an input of the main list, solved by its own lists.
        let nonlinear = derivation.pose.is_some();
        let no_checks = Vec::new();
        let (nonzero_pivots, residual_checks, pose_trig) = match &derivation.pose {
            Some(p) => (&p.nonzero_pivots, &p.residual_checks, &p.trig),
            None => (&no_checks, &no_checks, &Vec::new()),
        };
        if nonlinear {
            inputs.extend(derivation.dependents.iter().map(|d| d.0));
            inputs.extend(pose_trig.iter().map(|d| d.0));
        }
        let n_state = inputs.len();
        inputs.extend(m.params.iter().map(|p| p.symbol));
        let mut outputs: Vec<(String, ExprId)> = Vec::new();
        let names: Vec<String> = m.coords.iter().map(|&c| pool.symbol(c).name.clone()).collect();
        for (i, &a) in derivation.accelerations.iter().enumerate() {
            outputs.push((format!("{ACC}{}", names[i]), a));
        }
        for (k, &p) in derivation.pivots.iter().enumerate() {
            outputs.push((format!("{PIVOT}{k}"), p));
        }
        for (k, &(p, _)) in nonzero_pivots.iter().enumerate() {
            outputs.push((format!("{NZPIVOT}{k}"), p));
        }
        for (k, &(r, _)) in residual_checks.iter().enumerate() {
            outputs.push((format!("{RESID}{k}"), r));
        }
        // Entries that are 0 whatever the values (most of a sparse system's) are left out of the lists;
        // the emitted matrices start at 0.
        let zero = pool.zero();
        for (i, row) in derivation.mass.iter().enumerate() {
            for (j, &e) in row.iter().enumerate().skip(i).filter(|(_, e)| **e != zero) {
                outputs.push((format!("{MASS}{i}:{j}"), e));
            }
        }
        for (name, e) in &derivation.outputs {
            outputs.push((format!("{OUT}{name}"), *e));
        }
        for &(s, e) in &derivation.dependents {
            outputs.push((format!("{DEP}{}", pool.symbol(s).name), e));
        }
        for (k, d) in m.domains.iter().enumerate() {
            outputs.push((format!("{DOMAIN}{k}"), d.expr));
        }
        // The same bindings and names for both lists.
        let prepare = |lw: &mut Lowerer<'_>| {
            for &(sym, node) in pose_trig {
                lw.bind(node, sym);
            }
            if nonlinear {
                // The solved pose is an input: its Newton expression is not recomputed here.
                for &(sym, e) in &derivation.dependents {
                    lw.bind(e, sym);
                }
            }
            for (i, row) in derivation.mass.iter().enumerate() {
                for (j, &e) in row.iter().enumerate().skip(i).filter(|(_, e)| **e != zero) {
                    lw.name(e, &format!("M_{}_{}", names[i], names[j]));
                }
            }
        };
        let mut lw = Lowerer::new(pool, &inputs);
        lw.invariant_inputs(n_state);
        prepare(&mut lw);
        let combined = lw.lower(&outputs)?;
        let (groupings, main) = split_invariant(&combined, n_state);
        // The Jacobians in a list of their own, so they do not change how the hot path is lowered; with
        // the parameters as inputs (no groupings: they are evaluated at linearisation points).
        let mut linear_outputs: Vec<(String, ExprId)> = Vec::new();
        for (i, row) in derivation.jacobian.iter().enumerate() {
            for (j, &e) in row.iter().enumerate().filter(|(_, e)| **e != zero) {
                linear_outputs.push((format!("{JAC}{i}:{j}"), e));
            }
        }
        linear_outputs.extend(outputs.iter().filter(|(name, _)| is_check(name)).cloned());
        let mut lw = Lowerer::new(pool, &inputs);
        prepare(&mut lw);
        let linear = lw.lower(&linear_outputs)?;
        let pose = match &derivation.pose {
            Some(solve) => {
                let (starts, warm) = (&solve.starts, &solve.warm);
                let params: Vec<SymbolId> = m.params.iter().map(|p| p.symbol).collect();
                let mut cold_in = m.coords.clone();
                cold_in.extend(&params);
                let pose_syms: Vec<SymbolId> =
                    derivation.dependents.iter().map(|d| d.0).chain(pose_trig.iter().map(|t| t.0)).collect();
                let cold_out: Vec<(String, ExprId)> = pose_syms
                    .iter()
                    .map(|&d| {
                        let s = pool.symbol(d);
                        (s.name.clone(), s.definition.expect("the pose is defined by the derivation"))
                    })
                    .collect();
                let cold = Lowerer::new(pool, &cold_in).lower(&cold_out)?;
                let mut warm_in = m.coords.clone();
                warm_in.extend(starts);
                warm_in.extend(&params);
                let warm_out: Vec<(String, ExprId)> =
                    pose_syms.iter().zip(warm).map(|(&d, &e)| (pool.symbol(d).name.clone(), e)).collect();
                let warm = Lowerer::new(pool, &warm_in).lower(&warm_out)?;
                Some((cold, warm))
            }
            None => None,
        };
        Ok(Compiled { mechanism, derivation, groupings, main, pose, linear })
    }

    /// The input layout of [`Compiled::main`].
    pub fn layout(&self) -> Layout {
        Layout {
            n: self.mechanism.coords.len(),
            m: self.mechanism.inputs.len(),
            g: self.groupings.outputs.len(),
            d: match (&self.pose, &self.derivation.pose) {
                (Some(_), Some(p)) => self.derivation.dependents.len() + p.trig.len(),
                _ => 0,
            },
        }
    }

    /// The list of one function: the outputs whose names start with one of `prefixes`.
    pub fn function(&self, prefixes: &[&str]) -> Ssa {
        self.main.restricted(|n| prefixes.iter().any(|p| n.starts_with(p)))
    }

    /// Evaluates the groupings of a parameter set.
    pub fn groupings_of(&self, params: &[f64]) -> Vec<f64> {
        self.groupings.eval(params)
    }

    /// What the emitted functions report at a state, from the values of [`Compiled::eval`]: the same
    /// checks the emitted status computes (pivots, pose residuals, domain, finiteness). `values` are the
    /// prefixes of the results the function returns (`acc:` for `rhs`).
    pub fn checks(&self, vals: &[(String, f64)], values: &[&str]) -> Checks {
        let pose = self.derivation.pose.as_ref();
        let tolerance = |list: Option<&Vec<(ExprId, f64)>>, k: &str| {
            k.parse::<usize>().ok().and_then(|k| list.and_then(|l| l.get(k))).map_or(0.0, |p| p.1)
        };
        let mut c = Checks::default();
        let rhs = values.contains(&ACC);
        for (name, v) in vals {
            let v = *v;
            if values.iter().any(|p| name.starts_with(p)) {
                c.non_finite |= !v.is_finite();
            } else if let Some(k) = name.strip_prefix(NZPIVOT) {
                c.singular |= v.abs() < tolerance(pose.map(|p| &p.nonzero_pivots), k);
            } else if let Some(k) = name.strip_prefix(RESID) {
                c.singular |= v.is_nan() || v.abs() > tolerance(pose.map(|p| &p.residual_checks), k);
            } else if let Some(k) = name.strip_prefix(DOMAIN) {
                let d = k.parse::<usize>().ok().and_then(|k| self.mechanism.domains.get(k));
                c.out_of_domain |= d.is_some_and(|d| v.is_nan() || v < d.lo || v > d.hi);
            } else if name.starts_with(PIVOT) && rhs {
                c.singular |= v.is_nan() || v <= 0.0;
            }
        }
        c
    }

    /// Evaluates the Jacobians and the checks of `rhs` at a state, by name: every `jac:i:j` (`∂q̈_i/∂x_j`,
    /// the columns the coordinates, velocities, inputs, input rates; row by row, the entries that
    /// [`Compiled::linear`] leaves out as 0), then the checks.
    #[allow(clippy::too_many_arguments)]
    pub fn eval_linear(
        &self,
        params: &[f64],
        t: f64,
        q: &[f64],
        qd: &[f64],
        u: &[f64],
        ud: &[f64],
    ) -> Vec<(String, f64)> {
        let mut x = self.state_inputs(params, t, q, qd, u, ud);
        x.extend_from_slice(params);
        let vals = self.linear.eval(&x);
        let lay = self.layout();
        let cols = 2 * lay.n + 2 * lay.m;
        let mut grid = vec![0.0; lay.n * cols];
        let mut checks = Vec::new();
        for ((name, _), v) in self.linear.outputs.iter().zip(vals) {
            match jacobian_cell(name) {
                Some((i, j)) if i < lay.n && j < cols => grid[i * cols + j] = v,
                _ => checks.push((name.clone(), v)),
            }
        }
        let mut out: Vec<(String, f64)> =
            grid.into_iter().enumerate().map(|(k, v)| (format!("{JAC}{}:{}", k / cols, k % cols), v)).collect();
        out.extend(checks);
        out
    }

    /// The inputs of the main list before the groupings: the state and the pose.
    fn state_inputs(&self, params: &[f64], t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64]) -> Vec<f64> {
        let mut x = vec![t];
        x.extend_from_slice(q);
        x.extend_from_slice(qd);
        x.extend_from_slice(u);
        x.extend_from_slice(ud);
        if let Some((cold, _)) = &self.pose {
            let mut pin = q.to_vec();
            pin.extend_from_slice(params);
            x.extend(cold.eval(&pin));
        }
        x
    }

    /// Evaluates everything at a state: the outputs of [`Compiled::main`] by name.
    ///
    /// `params` are the parameter values in declaration order and `groupings` their groupings
    /// ([`Compiled::groupings_of`]).
    #[allow(clippy::too_many_arguments)]
    pub fn eval(
        &self,
        params: &[f64],
        groupings: &[f64],
        t: f64,
        q: &[f64],
        qd: &[f64],
        u: &[f64],
        ud: &[f64],
    ) -> Vec<(String, f64)> {
        let mut x = self.state_inputs(params, t, q, qd, u, ud);
        x.extend_from_slice(groupings);
        let vals = self.main.eval(&x);
        self.main.outputs.iter().map(|(n, _)| n.clone()).zip(vals).collect()
    }
}
