//! The numeric interpreter of the expression DAG in `f64`, for tests and for evaluating a declared
//! mechanism without compiling it.

use crate::hash::FxHashMap as HashMap;

use num_traits::ToPrimitive;
use thiserror::Error;

use super::{ExprId, Func, Node, Pool, SymbolId, SymbolKind};

/// A failure of numeric evaluation.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub enum EvalError {
    /// A symbol without a value.
    #[error("symbol `{0}` has no value")]
    Unbound(String),
}

/// Evaluates `e` with symbol values from `env`. Constants and intermediates without a value in `env`
/// are evaluated from their definitions.
pub fn eval_dag(pool: &Pool, e: ExprId, env: &dyn Fn(SymbolId) -> Option<f64>) -> Result<f64, EvalError> {
    let mut ev = Evaluator { pool, env, cache: HashMap::default(), symbols: HashMap::default() };
    ev.eval(e)
}

/// Evaluates several expressions sharing one cache.
pub fn eval_many(pool: &Pool, es: &[ExprId], env: &dyn Fn(SymbolId) -> Option<f64>) -> Result<Vec<f64>, EvalError> {
    let mut ev = Evaluator { pool, env, cache: HashMap::default(), symbols: HashMap::default() };
    es.iter().map(|&e| ev.eval(e)).collect()
}

struct Evaluator<'a> {
    pool: &'a Pool,
    env: &'a dyn Fn(SymbolId) -> Option<f64>,
    cache: HashMap<ExprId, f64>,
    symbols: HashMap<SymbolId, f64>,
}

impl Evaluator<'_> {
    fn eval(&mut self, e: ExprId) -> Result<f64, EvalError> {
        for id in self.pool.reachable(&[e]) {
            if self.cache.contains_key(&id) {
                continue;
            }
            let v = self.node(id)?;
            self.cache.insert(id, v);
        }
        Ok(self.cache[&e])
    }

    fn node(&mut self, id: ExprId) -> Result<f64, EvalError> {
        let pool = self.pool;
        let c = |x: &ExprId| self.cache[x];
        Ok(match pool.node(id) {
            Node::Num(r) => r.to_f64().unwrap_or(f64::NAN),
            Node::Sym(s) => return self.symbol(*s),
            Node::Add(ts) => ts.iter().map(c).sum(),
            Node::Mul(fs) => fs.iter().map(c).product(),
            Node::Pow(b, x) => powr(c(b), x),
            Node::Call(f, a) => {
                let a = c(a);
                match f {
                    Func::Sin => a.sin(),
                    Func::Cos => a.cos(),
                    Func::Tan => a.tan(),
                    Func::Exp => a.exp(),
                    Func::Ln => a.ln(),
                }
            }
            Node::Atan2([y, x]) => c(y).atan2(c(x)),
        })
    }

    fn symbol(&mut self, s: SymbolId) -> Result<f64, EvalError> {
        if let Some(v) = (self.env)(s) {
            return Ok(v);
        }
        if let Some(&v) = self.symbols.get(&s) {
            return Ok(v);
        }
        let sym = self.pool.symbol(s);
        match (sym.kind, sym.definition) {
            (SymbolKind::Constant | SymbolKind::Intermediate, Some(def)) => {
                let v = self.eval(def)?;
                self.symbols.insert(s, v);
                Ok(v)
            }
            _ => Err(EvalError::Unbound(sym.name.clone())),
        }
    }
}

/// `b ^ x` for an exact rational exponent, computed the way emitted code computes it.
pub(crate) fn powr(b: f64, x: &super::Rational) -> f64 {
    let p = x.numer().to_i64().unwrap_or(i64::MAX);
    let q = x.denom().to_i64().unwrap_or(i64::MAX);
    match q {
        1 => powi(b, p),
        2 => powi(b.sqrt(), p),
        _ => b.powf(x.to_f64().unwrap_or(f64::NAN)),
    }
}

/// `b ^ n` by multiplications (and one division for `n < 0`).
pub(crate) fn powi(b: f64, n: i64) -> f64 {
    let mut result = 1.0;
    let mut base = b;
    let mut k = n.unsigned_abs();
    while k > 0 {
        if k & 1 == 1 {
            result *= base;
        }
        base *= base;
        k >>= 1;
    }
    if n < 0 { 1.0 / result } else { result }
}
