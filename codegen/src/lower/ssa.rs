//! Lowering of expressions to a flat SSA list: common subexpressions computed once (hash-consing in the
//! pool plus value numbering here), dead code never emitted, constants folded, numbering deterministic.

use std::fmt;

use thiserror::Error;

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
    pub(super) fn key(&self) -> (u8, u32, u32, u64) {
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
