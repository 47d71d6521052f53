//! Lowering of expressions to a flat SSA list: common subexpressions computed once (hash-consing in the
//! pool plus value numbering here), dead code never emitted, constants folded, numbering deterministic.

use crate::hash::FxHashMap as HashMap;
use std::fmt;

use num_traits::{Signed, ToPrimitive};
use thiserror::Error;

use crate::expr::{ExprId, Func, Node, Pool, Rational, SymbolId, SymbolKind};

/// A value of the SSA list: the index of the instruction that defines it.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Value(pub u32);

impl Value {
    /// Index into [`Ssa::insts`].
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One instruction. Operands are earlier values.
#[derive(Clone, Copy, PartialEq, Debug)]
pub enum Inst {
    /// Input slot `k` (see [`Ssa::inputs`]).
    Input(u32),
    /// A finite constant.
    Const(f64),
    /// `a + b`.
    Add(Value, Value),
    /// `a - b`.
    Sub(Value, Value),
    /// `a * b`.
    Mul(Value, Value),
    /// `a / b`.
    Div(Value, Value),
    /// `-a`.
    Neg(Value),
    /// `1 / a`.
    Recip(Value),
    /// `sqrt(a)`.
    Sqrt(Value),
    /// `sin(a)`.
    Sin(Value),
    /// `cos(a)`.
    Cos(Value),
    /// `tan(a)`.
    Tan(Value),
    /// `exp(a)`.
    Exp(Value),
    /// `ln(a)`.
    Ln(Value),
    /// `atan2(y, x)`.
    Atan2(Value, Value),
    /// `a ^ p` for a non-integer, non-half-integer exponent.
    Powf(Value, f64),
}

impl Inst {
    /// The operands, in order.
    pub fn operands(&self) -> Vec<Value> {
        match *self {
            Inst::Input(_) | Inst::Const(_) => vec![],
            Inst::Add(a, b) | Inst::Sub(a, b) | Inst::Mul(a, b) | Inst::Div(a, b) | Inst::Atan2(a, b) => vec![a, b],
            Inst::Neg(a)
            | Inst::Recip(a)
            | Inst::Sqrt(a)
            | Inst::Sin(a)
            | Inst::Cos(a)
            | Inst::Tan(a)
            | Inst::Exp(a)
            | Inst::Ln(a)
            | Inst::Powf(a, _) => vec![a],
        }
    }

    /// The instruction with each operand replaced by `f(operand)`.
    pub fn map_operands(&self, f: impl Fn(Value) -> Value) -> Inst {
        match *self {
            Inst::Input(k) => Inst::Input(k),
            Inst::Const(c) => Inst::Const(c),
            Inst::Add(a, b) => Inst::Add(f(a), f(b)),
            Inst::Sub(a, b) => Inst::Sub(f(a), f(b)),
            Inst::Mul(a, b) => Inst::Mul(f(a), f(b)),
            Inst::Div(a, b) => Inst::Div(f(a), f(b)),
            Inst::Atan2(a, b) => Inst::Atan2(f(a), f(b)),
            Inst::Neg(a) => Inst::Neg(f(a)),
            Inst::Recip(a) => Inst::Recip(f(a)),
            Inst::Sqrt(a) => Inst::Sqrt(f(a)),
            Inst::Sin(a) => Inst::Sin(f(a)),
            Inst::Cos(a) => Inst::Cos(f(a)),
            Inst::Tan(a) => Inst::Tan(f(a)),
            Inst::Exp(a) => Inst::Exp(f(a)),
            Inst::Ln(a) => Inst::Ln(f(a)),
            Inst::Powf(a, p) => Inst::Powf(f(a), p),
        }
    }

    /// A hashable key: the instruction with its `f64`s as bits.
    fn key(&self) -> (u8, u32, u32, u64) {
        let v = |x: &Value| x.0;
        match self {
            Inst::Input(k) => (0, *k, 0, 0),
            Inst::Const(c) => (1, 0, 0, c.to_bits()),
            Inst::Add(a, b) => (2, v(a).min(v(b)), v(a).max(v(b)), 0),
            Inst::Sub(a, b) => (3, v(a), v(b), 0),
            Inst::Mul(a, b) => (4, v(a).min(v(b)), v(a).max(v(b)), 0),
            Inst::Div(a, b) => (5, v(a), v(b), 0),
            Inst::Neg(a) => (6, v(a), 0, 0),
            Inst::Recip(a) => (7, v(a), 0, 0),
            Inst::Sqrt(a) => (8, v(a), 0, 0),
            Inst::Sin(a) => (9, v(a), 0, 0),
            Inst::Cos(a) => (10, v(a), 0, 0),
            Inst::Tan(a) => (11, v(a), 0, 0),
            Inst::Exp(a) => (12, v(a), 0, 0),
            Inst::Ln(a) => (13, v(a), 0, 0),
            Inst::Atan2(a, b) => (14, v(a), v(b), 0),
            Inst::Powf(a, p) => (15, v(a), 0, p.to_bits()),
        }
    }

    /// The value of the instruction from `f64` operands.
    pub fn apply(&self, x: impl Fn(Value) -> f64, inputs: &[f64]) -> f64 {
        match *self {
            Inst::Input(k) => inputs[k as usize],
            Inst::Const(c) => c,
            Inst::Add(a, b) => x(a) + x(b),
            Inst::Sub(a, b) => x(a) - x(b),
            Inst::Mul(a, b) => x(a) * x(b),
            Inst::Div(a, b) => x(a) / x(b),
            Inst::Neg(a) => -x(a),
            Inst::Recip(a) => 1.0 / x(a),
            Inst::Sqrt(a) => x(a).sqrt(),
            Inst::Sin(a) => x(a).sin(),
            Inst::Cos(a) => x(a).cos(),
            Inst::Tan(a) => x(a).tan(),
            Inst::Exp(a) => x(a).exp(),
            Inst::Ln(a) => x(a).ln(),
            Inst::Atan2(a, b) => x(a).atan2(x(b)),
            Inst::Powf(a, p) => x(a).powf(p),
        }
    }
}

/// A failure of lowering.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum LowerError {
    /// A symbol that is neither an input nor defined.
    #[error("symbol `{0}` is not an input of the function and has no definition")]
    Unbound(String),
    /// A constant that is not a finite `f64` (an overflowing literal, or a folded `1/0.0`-like value).
    #[error("constant `{0}` is not a finite f64")]
    NonFiniteConstant(String),
}

/// The flat SSA list of a function.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ssa {
    /// Instructions; value `k` is defined by `insts[k]`.
    pub insts: Vec<Inst>,
    /// A user-given name of a value, if any (named intermediates, named groupings).
    pub names: Vec<Option<String>>,
    /// Names of the input slots.
    pub inputs: Vec<String>,
    /// Named results.
    pub outputs: Vec<(String, Value)>,
}

/// Operation counts of an SSA list, for docs and snapshots.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCount {
    /// Additions, subtractions and negations.
    pub add: usize,
    /// Multiplications.
    pub mul: usize,
    /// Divisions and reciprocals.
    pub div: usize,
    /// Square roots.
    pub sqrt: usize,
    /// `sin`, `cos`, `tan`, `atan2` (a `sin`/`cos` pair of one argument counts once, as one `sin_cos`).
    pub trig: usize,
    /// `exp`, `ln` and real powers.
    pub other: usize,
}

impl fmt::Display for OpCount {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} add, {} mul, {} div, {} sqrt, {} trig, {} exp/ln/pow",
            self.add, self.mul, self.div, self.sqrt, self.trig, self.other
        )
    }
}

impl Ssa {
    /// Evaluates the list at `inputs`, returning the outputs in order.
    pub fn eval(&self, inputs: &[f64]) -> Vec<f64> {
        let mut vals = Vec::with_capacity(self.insts.len());
        for inst in &self.insts {
            let v = inst.apply(|x| vals[x.index()], inputs);
            vals.push(v);
        }
        self.outputs.iter().map(|(_, v)| vals[v.index()]).collect()
    }

    /// Operation counts.
    pub fn op_count(&self) -> OpCount {
        let mut c = OpCount::default();
        let sins: Vec<Value> =
            self.insts.iter().filter_map(|i| if let Inst::Sin(a) = i { Some(*a) } else { None }).collect();
        for inst in &self.insts {
            match inst {
                Inst::Add(..) | Inst::Sub(..) | Inst::Neg(_) => c.add += 1,
                Inst::Mul(..) => c.mul += 1,
                Inst::Div(..) | Inst::Recip(_) => c.div += 1,
                Inst::Sqrt(_) => c.sqrt += 1,
                Inst::Cos(a) if sins.contains(a) => {}
                Inst::Sin(_) | Inst::Cos(_) | Inst::Tan(_) | Inst::Atan2(..) => c.trig += 1,
                Inst::Exp(_) | Inst::Ln(_) | Inst::Powf(..) => c.other += 1,
                Inst::Input(_) | Inst::Const(_) => {}
            }
        }
        c
    }

    /// The display name of a value: its user name, or `t<k>`.
    pub fn value_name(&self, v: Value) -> String {
        match &self.names[v.index()] {
            Some(n) => n.clone(),
            None => format!("t{}", v.0),
        }
    }

    /// The list restricted to the outputs whose names satisfy `keep`, without the code they do not use.
    pub fn restricted(&self, keep: impl Fn(&str) -> bool) -> Ssa {
        let mut s = self.clone();
        s.outputs.retain(|(n, _)| keep(n));
        s.dead_code_elimination();
        s
    }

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

    /// Removes instructions no output depends on and renumbers the rest in order.
    pub fn dead_code_elimination(&mut self) {
        let mut live = vec![false; self.insts.len()];
        for (_, v) in &self.outputs {
            live[v.index()] = true;
        }
        for k in (0..self.insts.len()).rev() {
            if live[k] {
                for op in self.insts[k].operands() {
                    live[op.index()] = true;
                }
            }
        }
        let mut remap = vec![Value(0); self.insts.len()];
        let mut insts = Vec::new();
        let mut names = Vec::new();
        for k in 0..self.insts.len() {
            if live[k] {
                remap[k] = Value(insts.len() as u32);
                insts.push(self.insts[k].map_operands(|v| remap[v.index()]));
                names.push(self.names[k].clone());
            }
        }
        self.insts = insts;
        self.names = names;
        for (_, v) in &mut self.outputs {
            *v = remap[v.index()];
        }
    }
}

impl fmt::Display for Ssa {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, inst) in self.insts.iter().enumerate() {
            let n = |v: &Value| self.value_name(*v);
            let rhs = match inst {
                Inst::Input(i) => format!("input {}", self.inputs[*i as usize]),
                Inst::Const(c) => format!("{c:?}"),
                Inst::Add(a, b) => format!("{} + {}", n(a), n(b)),
                Inst::Sub(a, b) => format!("{} - {}", n(a), n(b)),
                Inst::Mul(a, b) => format!("{} * {}", n(a), n(b)),
                Inst::Div(a, b) => format!("{} / {}", n(a), n(b)),
                Inst::Neg(a) => format!("-{}", n(a)),
                Inst::Recip(a) => format!("1 / {}", n(a)),
                Inst::Sqrt(a) => format!("sqrt({})", n(a)),
                Inst::Sin(a) => format!("sin({})", n(a)),
                Inst::Cos(a) => format!("cos({})", n(a)),
                Inst::Tan(a) => format!("tan({})", n(a)),
                Inst::Exp(a) => format!("exp({})", n(a)),
                Inst::Ln(a) => format!("ln({})", n(a)),
                Inst::Atan2(a, b) => format!("atan2({}, {})", n(a), n(b)),
                Inst::Powf(a, p) => format!("powf({}, {p:?})", n(a)),
            };
            writeln!(f, "let {} = {};", self.value_name(Value(k as u32)), rhs)?;
        }
        for (name, v) in &self.outputs {
            writeln!(f, "out {} = {};", name, self.value_name(*v))?;
        }
        Ok(())
    }
}

/// Lowers expressions of one pool into one SSA list.
pub struct Lowerer<'p> {
    pool: &'p Pool,
    ssa: Ssa,
    done: HashMap<ExprId, Value>,
    dedup: HashMap<(u8, u32, u32, u64), Value>,
    inputs: HashMap<SymbolId, Value>,
    names: HashMap<ExprId, String>,
    uses: HashMap<ExprId, usize>,
    invariant_from: Option<usize>,
}

impl<'p> Lowerer<'p> {
    /// A lowerer for `pool` whose function takes `inputs` (in slot order).
    pub fn new(pool: &'p Pool, inputs: &[SymbolId]) -> Lowerer<'p> {
        let mut lw = Lowerer {
            pool,
            ssa: Ssa::default(),
            done: HashMap::default(),
            dedup: HashMap::default(),
            inputs: HashMap::default(),
            names: HashMap::default(),
            uses: HashMap::default(),
            invariant_from: None,
        };
        for (k, &s) in inputs.iter().enumerate() {
            let name = pool.symbol(s).name.clone();
            lw.ssa.inputs.push(name.clone());
            let v = lw.push(Inst::Input(k as u32));
            lw.ssa.names[v.index()] = Some(name);
            lw.inputs.insert(s, v);
        }
        lw
    }

    /// Makes the input `symbol` stand for the subexpression `e` wherever it occurs (so `sin(beta)` is
    /// read from a pose input instead of computed). `symbol` must be one of the inputs.
    pub fn bind(&mut self, e: ExprId, symbol: SymbolId) {
        if let Some(&v) = self.inputs.get(&symbol) {
            self.done.insert(e, v);
        }
    }

    /// Declares the input slots from `first` on as parameters (constant per parameter set), so products
    /// can be reassociated to put their parameter-only factors together (see [`Ssa::peephole`]).
    pub fn invariant_inputs(&mut self, first: usize) {
        self.invariant_from = Some(first);
    }

    /// Gives the value of `e` a name in the SSA list and the emitted code.
    pub fn name(&mut self, e: ExprId, name: &str) {
        self.names.insert(e, name.to_string());
    }

    /// Lowers all `outputs` together (so use counts, and with them the choice between one reciprocal
    /// and several divisions, see every user), then removes dead code.
    pub fn lower(mut self, outputs: &[(String, ExprId)]) -> Result<Ssa, LowerError> {
        let roots: Vec<ExprId> = outputs.iter().map(|(_, e)| *e).collect();
        self.count_uses(&roots);
        for (name, e) in outputs {
            let v = self.value(*e)?;
            self.ssa.outputs.push((name.clone(), v));
        }
        self.ssa.peephole(self.invariant_from);
        Ok(self.ssa)
    }

    fn count_uses(&mut self, roots: &[ExprId]) {
        let mut all: Vec<ExprId> = roots.to_vec();
        let mut seen_defs: Vec<SymbolId> = Vec::new();
        let mut k = 0;
        while k < all.len() {
            let batch = self.pool.reachable(&all[k..]);
            k = all.len();
            for id in batch {
                if let Node::Sym(s) = self.pool.node(id) {
                    let sym = self.pool.symbol(*s);
                    if let (SymbolKind::Intermediate | SymbolKind::Constant, Some(d)) = (sym.kind, sym.definition)
                        && !seen_defs.contains(s)
                    {
                        seen_defs.push(*s);
                        all.push(d);
                    }
                }
            }
        }
        for id in self.pool.reachable(&all) {
            for &c in self.pool.node(id).children() {
                *self.uses.entry(c).or_insert(0) += 1;
            }
        }
    }

    fn push(&mut self, inst: Inst) -> Value {
        // Fold instructions on constants.
        let ops = inst.operands();
        let inst = if !ops.is_empty() && ops.iter().all(|v| matches!(self.ssa.insts[v.index()], Inst::Const(_))) {
            let c = inst.apply(
                |v| match self.ssa.insts[v.index()] {
                    Inst::Const(c) => c,
                    _ => f64::NAN,
                },
                &[],
            );
            Inst::Const(c)
        } else {
            inst
        };
        let key = inst.key();
        if let Some(&v) = self.dedup.get(&key) {
            return v;
        }
        let v = Value(self.ssa.insts.len() as u32);
        self.ssa.insts.push(inst);
        self.ssa.names.push(None);
        self.dedup.insert(key, v);
        v
    }

    /// A constant; `what` describes it for the error, and is only called on failure.
    fn konst(&mut self, c: f64, what: impl FnOnce() -> String) -> Result<Value, LowerError> {
        if !c.is_finite() {
            return Err(LowerError::NonFiniteConstant(what()));
        }
        Ok(self.push(Inst::Const(c)))
    }

    fn rational(&mut self, r: &Rational) -> Result<Value, LowerError> {
        let c = r.to_f64().unwrap_or(f64::INFINITY);
        self.konst(c, || crate::expr::display_rational(r))
    }

    /// The value of `e`, lowering it and its operands first.
    pub fn value(&mut self, e: ExprId) -> Result<Value, LowerError> {
        if let Some(&v) = self.done.get(&e) {
            return Ok(v);
        }
        for id in self.pool.reachable(&[e]) {
            if self.done.contains_key(&id) {
                continue;
            }
            let v = self.lower_node(id)?;
            if let Some(n) = self.names.get(&id)
                && self.ssa.names[v.index()].is_none()
                && !matches!(self.ssa.insts[v.index()], Inst::Const(_))
            {
                self.ssa.names[v.index()] = Some(n.clone());
            }
            self.done.insert(id, v);
        }
        Ok(self.done[&e])
    }

    fn lower_node(&mut self, id: ExprId) -> Result<Value, LowerError> {
        let pool = self.pool;
        Ok(match pool.node(id) {
            Node::Num(r) => self.rational(r)?,
            Node::Sym(s) => {
                if let Some(&v) = self.inputs.get(s) {
                    return Ok(v);
                }
                let sym = pool.symbol(*s);
                match (sym.kind, sym.definition) {
                    (SymbolKind::Constant | SymbolKind::Intermediate, Some(d)) => {
                        let v = self.value(d)?;
                        if sym.kind == SymbolKind::Intermediate
                            && self.ssa.names[v.index()].is_none()
                            && !matches!(self.ssa.insts[v.index()], Inst::Const(_) | Inst::Input(_))
                        {
                            self.ssa.names[v.index()] = Some(sym.name.clone());
                        }
                        if sym.kind == SymbolKind::Constant && !matches!(self.ssa.insts[v.index()], Inst::Const(_)) {
                            return Err(LowerError::NonFiniteConstant(sym.name.clone()));
                        }
                        v
                    }
                    _ => return Err(LowerError::Unbound(sym.name.clone())),
                }
            }
            Node::Add(ts) => self.lower_sum(ts)?,
            Node::Mul(fs) => self.lower_product(fs)?,
            Node::Pow(b, x) => {
                let b = self.done[b];
                if x.is_negative() {
                    let p = self.power(b, &-x)?;
                    self.push(Inst::Recip(p))
                } else {
                    self.power(b, x)?
                }
            }
            Node::Call(f, a) => {
                let a = self.done[a];
                self.push(match f {
                    Func::Sin => Inst::Sin(a),
                    Func::Cos => Inst::Cos(a),
                    Func::Tan => Inst::Tan(a),
                    Func::Exp => Inst::Exp(a),
                    Func::Ln => Inst::Ln(a),
                })
            }
            Node::Atan2([y, x]) => {
                let (y, x) = (self.done[y], self.done[x]);
                self.push(Inst::Atan2(y, x))
            }
        })
    }

    /// `b ^ x` for `x > 0`: multiplications for integers, a square root for halves, `powf` otherwise.
    fn power(&mut self, b: Value, x: &Rational) -> Result<Value, LowerError> {
        let p = x.numer().to_u64();
        let q = x.denom().to_u64();
        match (p, q) {
            (Some(p), Some(1)) => Ok(self.powi(b, p)),
            (Some(p), Some(2)) => {
                let s = self.push(Inst::Sqrt(b));
                if p == 1 {
                    return Ok(s);
                }
                let whole = self.powi(b, p / 2);
                Ok(self.push(Inst::Mul(whole, s)))
            }
            _ => {
                let e = x.to_f64().unwrap_or(f64::NAN);
                if !e.is_finite() {
                    return Err(LowerError::NonFiniteConstant(crate::expr::display_rational(x)));
                }
                Ok(self.push(Inst::Powf(b, e)))
            }
        }
    }

    /// `b ^ n` by square-and-multiply, sharing the squares.
    fn powi(&mut self, b: Value, n: u64) -> Value {
        match n {
            0 => self.push(Inst::Const(1.0)),
            1 => b,
            _ if n.is_multiple_of(2) => {
                let h = self.powi(b, n / 2);
                self.push(Inst::Mul(h, h))
            }
            _ => {
                let h = self.powi(b, n - 1);
                self.push(Inst::Mul(h, b))
            }
        }
    }

    fn lower_sum(&mut self, ts: &[ExprId]) -> Result<Value, LowerError> {
        let mut pos: Vec<Value> = Vec::new();
        let mut neg: Vec<Value> = Vec::new();
        for &t in ts {
            let negative = self.pool.has_negative_sign(t) && !matches!(self.pool.node(t), Node::Add(_));
            if negative {
                neg.push(self.negated_term(t)?);
            } else {
                pos.push(self.done[&t]);
            }
        }
        // Balanced trees, not chains: the same number of operations with a critical path of log2 of
        // the number of terms (what bounds a latency-bound rhs such as a Newton pose solve).
        let p = self.tree(&pos, Inst::Add);
        let n = self.tree(&neg, Inst::Add);
        Ok(match (p, n) {
            (Some(p), Some(n)) => self.push(Inst::Sub(p, n)),
            (Some(p), None) => p,
            (None, Some(n)) => self.push(Inst::Neg(n)),
            (None, None) => self.push(Inst::Const(0.0)),
        })
    }

    /// `op` over `values` as a balanced tree (pairs of neighbours, level by level), `None` when empty.
    fn tree(&mut self, values: &[Value], op: fn(Value, Value) -> Inst) -> Option<Value> {
        let mut level: Vec<Value> = values.to_vec();
        while level.len() > 1 {
            let mut next = Vec::with_capacity(level.len().div_ceil(2));
            for pair in level.chunks(2) {
                next.push(match *pair {
                    [a, b] => self.push(op(a, b)),
                    [a] => a,
                    _ => unreachable!("chunks of two"),
                });
            }
            level = next;
        }
        level.first().copied()
    }

    /// The value of `-t` for a term `t` with a negative coefficient, without a negation.
    fn negated_term(&mut self, t: ExprId) -> Result<Value, LowerError> {
        match self.pool.node(t) {
            Node::Num(r) => self.rational(&-r),
            Node::Mul(fs) => {
                let Some(c) = self.pool.as_num(fs[0]) else { return Ok(self.done[&t]) };
                let c = -c;
                self.term_value(&c, &fs[1..])
            }
            _ => Ok(self.done[&t]),
        }
    }

    fn lower_product(&mut self, fs: &[ExprId]) -> Result<Value, LowerError> {
        match self.pool.as_num(fs[0]) {
            Some(c) => {
                let c = c.clone();
                self.term_value(&c, &fs[1..])
            }
            None => self.term_value(&Rational::from_integer(1.into()), fs),
        }
    }

    /// `c * prod(fs)`: numerator factors multiplied, single-use denominators divided once, shared
    /// reciprocals (one denominator used by several products) computed once and multiplied.
    fn term_value(&mut self, c: &Rational, fs: &[ExprId]) -> Result<Value, LowerError> {
        let mut num: Vec<Value> = Vec::new();
        let mut den: Vec<Value> = Vec::new();
        for &f in fs {
            match self.pool.node(f) {
                Node::Pow(b, x) if x.is_negative() && self.uses.get(&f).copied().unwrap_or(0) <= 1 => {
                    let b = self.value(*b)?;
                    den.push(self.power(b, &-x)?);
                }
                _ => num.push(self.value(f)?),
            }
        }
        // Constant factors (folded constants such as `sqrt(2)` or a constant symbol's value) merge with
        // the coefficient into one literal.
        let konst = |lw: &Self, v: Value| match lw.ssa.insts[v.index()] {
            Inst::Const(k) => Some(k),
            _ => None,
        };
        let mut scale = c.to_f64().unwrap_or(f64::INFINITY);
        num.retain(|&v| match konst(self, v) {
            Some(k) => {
                scale *= k;
                false
            }
            None => true,
        });
        den.retain(|&v| match konst(self, v) {
            Some(k) => {
                scale /= k;
                false
            }
            None => true,
        });
        let negate = scale == -1.0;
        if scale != 1.0 && !negate {
            let v = self.konst(scale, || crate::expr::display_rational(c))?;
            num.insert(0, v);
        }
        let mut acc = self.tree(&num, Inst::Mul);
        if let Some(d) = self.tree(&den, Inst::Mul) {
            acc = Some(match acc {
                Some(a) => self.push(Inst::Div(a, d)),
                None => self.push(Inst::Recip(d)),
            });
        }
        let acc = match acc {
            Some(a) => a,
            None => self.push(Inst::Const(1.0)),
        };
        Ok(if negate { self.push(Inst::Neg(acc)) } else { acc })
    }
}

/// Lowers `outputs` of a function of `inputs` in one call.
pub fn lower(pool: &Pool, inputs: &[SymbolId], outputs: &[(String, ExprId)]) -> Result<Ssa, LowerError> {
    Lowerer::new(pool, inputs).lower(outputs)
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
