//! A compiled form of the interpreter for repeated evaluation: the DAG of some outputs, intermediates
//! and constants inlined, flattened once into a tape of `f64` operations in children-first order. The
//! generator evaluates candidate pose solves at thousands of points with it; the arithmetic is the
//! interpreter's ([`super::eval`]), so results agree with it bit for bit.

use num_traits::ToPrimitive;

use super::eval::powr;
use super::{AlgebraError, ExprId, Func, Node, Pool, Rational, SymbolId, SymbolKind};
use crate::hash::FxHashMap as HashMap;

/// One operation of a tape; operands are earlier slots.
#[derive(Clone, Debug)]
enum Op {
    Input(usize),
    Const(f64),
    Add(Vec<usize>),
    Mul(Vec<usize>),
    Pow(usize, Rational),
    Call(Func, usize),
    Atan2(usize, usize),
}

/// Expressions compiled for fast repeated evaluation at points given by value of `inputs`.
#[derive(Clone, Debug)]
pub struct Tape {
    ops: Vec<Op>,
    outputs: Vec<usize>,
    inputs: usize,
}

/// Why a tape could not be built.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TapeError {
    /// A symbol that is neither an input nor defined.
    #[error("symbol `{0}` has no value")]
    Unbound(String),
    /// An algebra failure while inlining.
    #[error(transparent)]
    Algebra(#[from] AlgebraError),
}

struct Builder<'p> {
    pool: &'p Pool,
    inputs: &'p [SymbolId],
    ops: Vec<Op>,
    nodes: HashMap<ExprId, usize>,
    symbols: HashMap<SymbolId, usize>,
}

impl Builder<'_> {
    fn slot(&mut self, e: ExprId) -> Result<usize, TapeError> {
        if let Some(&s) = self.nodes.get(&e) {
            return Ok(s);
        }
        // Children first, iteratively over the reachable nodes (no recursion on deep sums).
        for id in self.pool.reachable(&[e]) {
            if self.nodes.contains_key(&id) {
                continue;
            }
            let op = match self.pool.node(id) {
                Node::Num(r) => Op::Const(r.to_f64().unwrap_or(f64::NAN)),
                Node::Sym(s) => {
                    let slot = self.symbol(*s)?;
                    self.nodes.insert(id, slot);
                    continue;
                }
                Node::Add(ts) => Op::Add(ts.iter().map(|t| self.nodes[t]).collect()),
                Node::Mul(fs) => Op::Mul(fs.iter().map(|f| self.nodes[f]).collect()),
                Node::Pow(b, x) => Op::Pow(self.nodes[b], x.clone()),
                Node::Call(f, a) => Op::Call(*f, self.nodes[a]),
                Node::Atan2([y, x]) => Op::Atan2(self.nodes[y], self.nodes[x]),
            };
            self.ops.push(op);
            self.nodes.insert(id, self.ops.len() - 1);
        }
        Ok(self.nodes[&e])
    }

    fn symbol(&mut self, s: SymbolId) -> Result<usize, TapeError> {
        if let Some(&slot) = self.symbols.get(&s) {
            return Ok(slot);
        }
        let slot = match self.inputs.iter().position(|&i| i == s) {
            Some(k) => {
                self.ops.push(Op::Input(k));
                self.ops.len() - 1
            }
            None => {
                let sym = self.pool.symbol(s);
                match (sym.kind, sym.definition) {
                    (SymbolKind::Constant | SymbolKind::Intermediate, Some(def)) => self.slot(def)?,
                    _ => return Err(TapeError::Unbound(sym.name.clone())),
                }
            }
        };
        self.symbols.insert(s, slot);
        Ok(slot)
    }
}

impl Tape {
    /// The tape of `outputs` as functions of `inputs` (constants and intermediates are inlined).
    pub fn new(pool: &Pool, inputs: &[SymbolId], outputs: &[ExprId]) -> Result<Tape, TapeError> {
        let mut b = Builder { pool, inputs, ops: Vec::new(), nodes: HashMap::default(), symbols: HashMap::default() };
        let outs = outputs.iter().map(|&e| b.slot(e)).collect::<Result<Vec<_>, _>>()?;
        Ok(Tape { ops: b.ops, outputs: outs, inputs: inputs.len() })
    }

    /// An estimate of the cost of evaluating the tape, in additions: sums and products by their
    /// operations, a square root or division as 4, a transcendental call as 20 and `atan2` as 25 (the
    /// ratios of their latencies on current x86-64 cores, roughly).
    pub fn cost(&self) -> usize {
        self.ops
            .iter()
            .map(|op| match op {
                Op::Input(_) | Op::Const(_) => 0,
                Op::Add(xs) | Op::Mul(xs) => xs.len().saturating_sub(1),
                Op::Pow(_, x) if x.is_integer() && *x.numer() > 0.into() => 1,
                Op::Pow(_, x) if x.is_integer() || *x.denom() == 2.into() => 4,
                Op::Pow(..) => 20,
                Op::Call(..) => 20,
                Op::Atan2(..) => 25,
            })
            .sum()
    }

    /// Evaluates the outputs at `inputs` (in the order given to [`Tape::new`]); `scratch` is reused
    /// between calls.
    pub fn eval_into(&self, inputs: &[f64], scratch: &mut Vec<f64>, out: &mut Vec<f64>) {
        debug_assert_eq!(inputs.len(), self.inputs, "one value per input");
        scratch.clear();
        for op in &self.ops {
            let v = match op {
                Op::Input(k) => inputs.get(*k).copied().unwrap_or(f64::NAN),
                Op::Const(c) => *c,
                Op::Add(ts) => ts.iter().map(|&t| scratch[t]).sum(),
                Op::Mul(fs) => fs.iter().map(|&f| scratch[f]).product(),
                Op::Pow(b, x) => powr(scratch[*b], x),
                Op::Call(f, a) => {
                    let a = scratch[*a];
                    match f {
                        Func::Sin => a.sin(),
                        Func::Cos => a.cos(),
                        Func::Tan => a.tan(),
                        Func::Exp => a.exp(),
                        Func::Ln => a.ln(),
                    }
                }
                Op::Atan2(y, x) => scratch[*y].atan2(scratch[*x]),
            };
            scratch.push(v);
        }
        out.clear();
        out.extend(self.outputs.iter().map(|&o| scratch[o]));
    }

    /// Evaluates the outputs at `inputs`.
    pub fn eval(&self, inputs: &[f64]) -> Vec<f64> {
        let (mut scratch, mut out) = (Vec::with_capacity(self.ops.len()), Vec::new());
        self.eval_into(inputs, &mut scratch, &mut out);
        out
    }
}
