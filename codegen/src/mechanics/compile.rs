//! From a derivation to SSA lists: one combined lowering of everything a solver computes (so common
//! subexpressions are shared), then the split of parameter-only values into groupings computed once
//! per parameter set, then one list per emitted function.

use std::fmt::Write as _;

use crate::expr::{ExprId, SymbolId};
use crate::lower::{Inst, LowerError, Lowerer, Ssa, Value};

use super::{Derivation, Mechanism};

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
/// Declared outputs.
pub const OUT: &str = "out:";
/// Dependent coordinates.
pub const DEP: &str = "dep:";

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
    /// For nonlinear constraints, the pose solve from the Taylor start (inputs `q`, then the parameters)
    /// and from a warm start (inputs `q`, the start, then the parameters).
    pub pose: Option<(Ssa, Ssa)>,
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
        let nonlinear = derivation.warm.is_some();
        if nonlinear {
            inputs.extend(derivation.dependents.iter().map(|d| d.0));
            inputs.extend(derivation.pose_trig.iter().map(|d| d.0));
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
        for (k, &(p, _)) in derivation.nonzero_pivots.iter().enumerate() {
            outputs.push((format!("{NZPIVOT}{k}"), p));
        }
        for (k, &(r, _)) in derivation.residual_checks.iter().enumerate() {
            outputs.push((format!("{RESID}{k}"), r));
        }
        for (i, row) in derivation.mass.iter().enumerate() {
            for (j, &e) in row.iter().enumerate().skip(i) {
                outputs.push((format!("{MASS}{i}:{j}"), e));
            }
        }
        for (name, e) in &derivation.outputs {
            outputs.push((format!("{OUT}{name}"), *e));
        }
        for &(s, e) in &derivation.dependents {
            outputs.push((format!("{DEP}{}", pool.symbol(s).name), e));
        }
        let mut lw = Lowerer::new(pool, &inputs);
        lw.invariant_inputs(n_state);
        for &(sym, node) in &derivation.pose_trig {
            lw.bind(node, sym);
        }
        if nonlinear {
            // The solved pose is an input: its Newton expression is not recomputed here.
            for &(sym, e) in &derivation.dependents {
                lw.bind(e, sym);
            }
        }
        for (i, row) in derivation.mass.iter().enumerate() {
            for (j, &e) in row.iter().enumerate().skip(i) {
                lw.name(e, &format!("M_{}_{}", names[i], names[j]));
            }
        }
        let combined = lw.lower(&outputs)?;
        let (groupings, main) = split_invariant(&combined, n_state);
        let pose = match &derivation.warm {
            Some((starts, warm)) => {
                let params: Vec<SymbolId> = m.params.iter().map(|p| p.symbol).collect();
                let mut cold_in = m.coords.clone();
                cold_in.extend(&params);
                let pose_syms: Vec<SymbolId> =
                    derivation.dependents.iter().map(|d| d.0).chain(derivation.pose_trig.iter().map(|t| t.0)).collect();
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
        Ok(Compiled { mechanism, derivation, groupings, main, pose })
    }

    /// The input layout of [`Compiled::main`].
    pub fn layout(&self) -> Layout {
        Layout {
            n: self.mechanism.coords.len(),
            m: self.mechanism.inputs.len(),
            g: self.groupings.outputs.len(),
            d: if self.pose.is_some() { self.derivation.dependents.len() + self.derivation.pose_trig.len() } else { 0 },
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
        x.extend_from_slice(groupings);
        let vals = self.main.eval(&x);
        self.main.outputs.iter().map(|(n, _)| n.clone()).zip(vals).collect()
    }

    /// A text summary of the derivation: coordinates, solved dependents, groupings, mass matrix and
    /// operation counts (snapshot material and documentation).
    pub fn summary(&self) -> String {
        let m = &self.mechanism;
        let p = &m.pool;
        let mut s = String::new();
        let names = |v: &[SymbolId]| v.iter().map(|&x| p.symbol(x).name.clone()).collect::<Vec<_>>().join(", ");
        let _ = writeln!(s, "model {} ({})", m.name, m.display_name);
        let _ = writeln!(s, "coordinates: {}", names(&m.coords));
        let _ = writeln!(s, "inputs: {}", names(&m.inputs));
        let _ = writeln!(s, "parameters: {}", m.params.iter().map(|x| x.name.clone()).collect::<Vec<_>>().join(", "));
        if !self.derivation.dependents.is_empty() {
            let _ = writeln!(s, "\ndependent coordinates (constraints solved exactly):");
            for &(d, e) in &self.derivation.dependents {
                match &self.derivation.warm {
                    // The Newton expression is long and says little: show the start.
                    Some((starts, _)) => {
                        let start =
                            starts.iter().find(|&&st| p.symbol(st).name == format!("__start_{}", p.symbol(d).name));
                        let def =
                            start.and_then(|&st| p.symbol(st).definition).map_or_else(String::new, |x| p.print(x));
                        let _ = writeln!(s, "  {}: Newton steps from {def}", p.symbol(d).name);
                    }
                    None => {
                        let _ = writeln!(s, "  {} = {}", p.symbol(d).name, p.print(e));
                    }
                }
            }
            if !self.derivation.pose_trig.is_empty() {
                let names: Vec<String> = self
                    .derivation
                    .pose_trig
                    .iter()
                    .map(|&(t, n)| format!("{} = {}", p.symbol(t).name, p.print(n)))
                    .collect();
                let _ = writeln!(s, "  Newton unknowns with the pose (sin^2 + cos^2 = 1): {}", names.join(", "));
            }
        }
        if self.derivation.newton_iterations > 0 {
            let _ = writeln!(
                s,
                "pose: {} Newton iterations from a Taylor start; singular when |det_Phi_x| <= {:e}",
                self.derivation.newton_iterations,
                self.derivation.nonzero_pivots.first().map_or(0.0, |p| p.1)
            );
        }
        if let Some(d) = self.derivation.shared_denominator {
            let def = p.as_sym(d).and_then(|x| p.symbol(x).definition).unwrap_or(d);
            let _ = writeln!(s, "shared denominator: S = {}", p.print(def));
        }
        let _ = writeln!(s, "\nmass matrix M(q):");
        for (i, row) in self.derivation.mass.iter().enumerate() {
            for (j, &e) in row.iter().enumerate().skip(i) {
                let _ = writeln!(s, "  M[{i}][{j}] = {}", p.print(e));
            }
        }
        let _ = writeln!(s, "\nparameter groupings (computed once per parameter set):");
        let _ = write!(s, "{}", indent(&self.groupings.to_string()));
        let _ = writeln!(s, "  # {}", self.groupings.op_count());
        let rhs = self.function(&[ACC, PIVOT, NZPIVOT, RESID]);
        let _ = writeln!(s, "\nrhs: {}", rhs.op_count());
        let _ = writeln!(s, "mass_matrix: {}", self.function(&[MASS]).op_count());
        let _ = writeln!(s, "outputs: {}", self.function(&[OUT]).op_count());
        s
    }
}

fn indent(text: &str) -> String {
    text.lines().map(|l| format!("  {l}\n")).collect()
}

/// Splits `ssa` in two: the values that depend only on the input slots `first_invariant..` (the
/// parameters) and are used by the rest become the outputs of the first list and inputs of the second.
fn split_invariant(ssa: &Ssa, first_invariant: usize) -> (Ssa, Ssa) {
    let n = ssa.insts.len();
    let mut inv = vec![false; n];
    for (k, inst) in ssa.insts.iter().enumerate() {
        inv[k] = match inst {
            Inst::Input(i) => *i as usize >= first_invariant,
            Inst::Const(_) => true,
            other => other.operands().iter().all(|v| inv[v.index()]),
        };
    }
    let trivial = |k: usize| matches!(ssa.insts[k], Inst::Const(_));
    let mut hoist = vec![false; n];
    for (k, inst) in ssa.insts.iter().enumerate() {
        if !inv[k] {
            for v in inst.operands() {
                if inv[v.index()] && !trivial(v.index()) {
                    hoist[v.index()] = true;
                }
            }
        }
    }
    for (_, v) in &ssa.outputs {
        if inv[v.index()] && !trivial(v.index()) {
            hoist[v.index()] = true;
        }
    }
    // The groupings list: the invariant part, with the hoisted values as outputs.
    let mut groupings = Ssa {
        insts: Vec::new(),
        names: Vec::new(),
        inputs: ssa.inputs[first_invariant..].to_vec(),
        outputs: Vec::new(),
    };
    let mut gmap = vec![Value(u32::MAX); n];
    let mut hoisted: Vec<usize> = Vec::new();
    for k in 0..n {
        if !inv[k] {
            continue;
        }
        let inst = match ssa.insts[k] {
            Inst::Input(i) => Inst::Input(i - first_invariant as u32),
            other => remap(&other, &gmap),
        };
        gmap[k] = Value(groupings.insts.len() as u32);
        groupings.insts.push(inst);
        groupings.names.push(ssa.names[k].clone());
        if hoist[k] {
            let name = ssa.names[k].clone().unwrap_or_else(|| format!("k{}", hoisted.len()));
            groupings.names[gmap[k].index()] = Some(name.clone());
            groupings.outputs.push((name, gmap[k]));
            hoisted.push(k);
        }
    }
    groupings.dead_code_elimination();
    // The main list: state inputs, then one input per grouping.
    let mut main = Ssa {
        insts: Vec::new(),
        names: Vec::new(),
        inputs: ssa.inputs[..first_invariant].to_vec(),
        outputs: Vec::new(),
    };
    let mut mmap = vec![Value(u32::MAX); n];
    for k in 0..n {
        if let (false, Inst::Input(i)) = (inv[k], ssa.insts[k]) {
            mmap[k] = Value(main.insts.len() as u32);
            main.insts.push(Inst::Input(i));
            main.names.push(ssa.names[k].clone());
        }
    }
    for (slot, &k) in hoisted.iter().enumerate() {
        let name = groupings.outputs[slot].0.clone();
        main.inputs.push(name.clone());
        mmap[k] = Value(main.insts.len() as u32);
        main.insts.push(Inst::Input((first_invariant + slot) as u32));
        main.names.push(Some(name));
    }
    for k in 0..n {
        if mmap[k].0 != u32::MAX {
            continue;
        }
        if inv[k] && !trivial(k) {
            continue; // invariant and not used by state-dependent code
        }
        if !inv[k] || trivial(k) {
            mmap[k] = Value(main.insts.len() as u32);
            main.insts.push(remap(&ssa.insts[k], &mmap));
            main.names.push(ssa.names[k].clone());
        }
    }
    main.outputs = ssa.outputs.iter().map(|(name, v)| (name.clone(), mmap[v.index()])).collect();
    main.dead_code_elimination();
    (groupings, main)
}

fn remap(inst: &Inst, map: &[Value]) -> Inst {
    inst.map_operands(|v| map[v.index()])
}
