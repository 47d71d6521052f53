//! The peephole pass over an SSA list: shared square roots and reciprocals (`x/B` and `y/sqrt(B)`
//! with one division), folded scale chains, and parameter factors gathered so that they become
//! groupings.

use crate::hash::FxHashMap as HashMap;

use super::ssa::{Inst, Ssa, Value};

impl Ssa {
    /// Local rewrites that save operations, then dead code elimination:
    ///
    /// * scale chains fold: `a * (b * x)` becomes `(a b) * x`, `-(b * x)` becomes `(-b) * x` and
    ///   `a * (-x)` becomes `(-a) * x` for constants `a`, `b`, so a named intermediate
    ///   `theta = -theta_ccw` of `theta_ccw = c * zs` costs nothing downstream. With
    ///   `first_invariant` (the first input slot of the parameters), `a` and `b` may be any values of
    ///   parameters only: `ktl * (c * Ytl)` becomes `(ktl c) * Ytl`, whose factor the split into
    ///   groupings then computes once per parameter set;
    /// * a value divided both by `B` and by `sqrt(B)` costs one division: `r = 1 / sqrt(B)`, then
    ///   `x / sqrt(B) = x r` and `y / B = y (r r)` (a few ulps instead of half an ulp, one division
    ///   instead of two).
    pub fn peephole(&mut self, first_invariant: Option<usize>) {
        let n = self.insts.len();
        // Values used as a divisor (or reciprocal): the sqrt rule pays only when both B and sqrt(B) are.
        let mut divisor = vec![false; n];
        for inst in &self.insts {
            match *inst {
                Inst::Div(_, d) | Inst::Recip(d) => divisor[d.index()] = true,
                _ => {}
            }
        }
        // Old index of sqrt(B) -> old index of B, for B and sqrt(B) both divisors.
        let mut sqrt_of: HashMap<u32, u32> = HashMap::default();
        let mut has_sqrt: HashMap<u32, u32> = HashMap::default(); // old B -> old sqrt(B)
        for (k, inst) in self.insts.iter().enumerate() {
            if let Inst::Sqrt(b) = *inst
                && divisor[k]
                && divisor[b.index()]
                && !has_sqrt.contains_key(&b.0)
            {
                sqrt_of.insert(k as u32, b.0);
                has_sqrt.insert(b.0, k as u32);
            }
        }
        let mut out = Ssa {
            insts: Vec::with_capacity(n),
            names: Vec::with_capacity(n),
            inputs: self.inputs.clone(),
            outputs: Vec::new(),
        };
        let push = |out: &mut Ssa, inst: Inst, name: Option<String>| {
            out.insts.push(inst);
            out.names.push(name);
            Value(out.insts.len() as u32 - 1)
        };
        let mut map: Vec<Value> = Vec::with_capacity(n);
        // Whether each new value depends on constants and parameters only.
        let mut inv: Vec<bool> = Vec::with_capacity(n);
        // Per old B: the new sqrt(B), 1 / sqrt(B) and its square.
        let mut sq: HashMap<u32, Value> = HashMap::default();
        let mut rs: HashMap<u32, Value> = HashMap::default();
        let mut rs2: HashMap<u32, Value> = HashMap::default();
        for (k, old) in self.insts.iter().enumerate() {
            let inst = old.map_operands(|v| map[v.index()]);
            let name = self.names[k].clone();
            // 1 / sqrt(B) for old B, created at first need.
            let mut rsqrt = |out: &mut Ssa, b_old: u32, map: &[Value]| -> Value {
                if let Some(&r) = rs.get(&b_old) {
                    return r;
                }
                let s = *sq.entry(b_old).or_insert_with(|| push(out, Inst::Sqrt(map[b_old as usize]), None));
                let r = push(out, Inst::Recip(s), None);
                rs.insert(b_old, r);
                r
            };
            let new = match *old {
                Inst::Sqrt(b) if sqrt_of.contains_key(&(k as u32)) => {
                    let s = *sq.entry(b.0).or_insert_with(|| push(&mut out, inst, None));
                    if let Some(name) = name {
                        out.names[s.index()].get_or_insert(name);
                    }
                    s
                }
                Inst::Div(_, d) | Inst::Recip(d) if sqrt_of.contains_key(&d.0) => {
                    let r = rsqrt(&mut out, sqrt_of[&d.0], &map);
                    match inst {
                        Inst::Div(x, _) => push(&mut out, Inst::Mul(x, r), name),
                        _ => r,
                    }
                }
                Inst::Div(_, d) | Inst::Recip(d) if has_sqrt.contains_key(&d.0) => {
                    let r2 = match rs2.get(&d.0) {
                        Some(&v) => v,
                        None => {
                            let r = rsqrt(&mut out, d.0, &map);
                            let v = push(&mut out, Inst::Mul(r, r), None);
                            rs2.insert(d.0, v);
                            v
                        }
                    };
                    match inst {
                        Inst::Div(x, _) => push(&mut out, Inst::Mul(x, r2), name),
                        _ => r2,
                    }
                }
                _ => match fold_scale(&out.insts, &inv, inst) {
                    Some((c, vals, x)) if c.is_finite() => {
                        // The invariant factor first (split into groupings later), then the product.
                        let f = vals.iter().copied().reduce(|a, b| push(&mut out, Inst::Mul(a, b), None));
                        match (f, c) {
                            (None, 1.0) => x,
                            (None, -1.0) => push(&mut out, Inst::Neg(x), name),
                            (None, c) => {
                                let cv = push(&mut out, Inst::Const(c), None);
                                push(&mut out, Inst::Mul(cv, x), name)
                            }
                            (Some(f), c) => {
                                let f = match c {
                                    1.0 => f,
                                    -1.0 => push(&mut out, Inst::Neg(f), None),
                                    c => {
                                        let cv = push(&mut out, Inst::Const(c), None);
                                        push(&mut out, Inst::Mul(cv, f), None)
                                    }
                                };
                                push(&mut out, Inst::Mul(f, x), name)
                            }
                        }
                    }
                    _ => push(&mut out, inst, name),
                },
            };
            map.push(new);
            while inv.len() < out.insts.len() {
                let i = &out.insts[inv.len()];
                let v = match *i {
                    Inst::Input(slot) => first_invariant.is_some_and(|f| slot as usize >= f),
                    Inst::Const(_) => true,
                    ref other => other.operands().iter().all(|o| inv[o.index()]),
                };
                inv.push(v);
            }
        }
        out.outputs = self.outputs.iter().map(|(name, v)| (name.clone(), map[v.index()])).collect();
        *self = out;
        self.dead_code_elimination();
    }
}

/// `inst` as `c * prod(vals) * rest` with a constant `c` and invariant values `vals`, when it is a scale
/// (by a constant or an invariant value) of a scale or of a negation.
fn fold_scale(insts: &[Inst], inv: &[bool], inst: Inst) -> Option<(f64, Vec<Value>, Value)> {
    let invariant = |v: Value| inv.get(v.index()).copied().unwrap_or(false);
    // An invariant operand as (constant, values).
    let factor = |v: Value| match insts[v.index()] {
        Inst::Const(c) => (c, Vec::new()),
        _ => (1.0, vec![v]),
    };
    // `v` as (constant, invariant values, rest), if it is a product with one invariant operand or a
    // negation.
    let scale_of = |v: Value| match insts[v.index()] {
        Inst::Mul(p, q) => match (invariant(p), invariant(q)) {
            (true, false) => Some((factor(p), q)),
            (false, true) => Some((factor(q), p)),
            _ => None,
        },
        Inst::Neg(y) if !invariant(y) => Some(((-1.0, Vec::new()), y)),
        _ => None,
    };
    let ((c, mut vals), x) = match inst {
        Inst::Mul(a, b) => match (invariant(a), invariant(b)) {
            (true, false) => (factor(a), b),
            (false, true) => (factor(b), a),
            _ => return None,
        },
        Inst::Neg(x) if matches!(insts[x.index()], Inst::Mul(..)) => ((-1.0, Vec::new()), x),
        _ => return None,
    };
    let ((d, more), rest) = scale_of(x)?;
    vals.extend(more);
    Some((c * d, vals, rest))
}
