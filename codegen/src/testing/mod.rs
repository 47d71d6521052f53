//! Seeded random expressions for property and differential tests, and families of declarations
//! that grow with a size ([`families`]), for benches and tests (not part of the public API).

pub mod families;

use crate::expr::{ExprId, Func, Pool, SymbolId, ratio};

/// A small deterministic generator (SplitMix64), so build scripts and tests need no RNG crate.
#[derive(Clone, Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform integer in `0..n`.
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }

    /// A uniform `f64` in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A random expression tree of depth at most `depth` over `vars`, defined and smooth for every real
/// value of the variables in `[-2, 2]`: logarithms, square roots, divisions and real powers are
/// applied to strictly positive arguments (`1 + x^2`, `2 + sin(x)`, ...).
pub fn random_expr(pool: &mut Pool, rng: &mut SplitMix, vars: &[SymbolId], depth: u32) -> ExprId {
    random_expr_with(pool, rng, vars, depth, 5)
}

/// [`random_expr`] with integer powers of at most `max_pow` (small powers keep expansions small).
pub fn random_expr_with(pool: &mut Pool, rng: &mut SplitMix, vars: &[SymbolId], depth: u32, max_pow: u64) -> ExprId {
    if depth == 0 || rng.below(5) == 0 {
        return if rng.below(3) == 0 {
            let n = rng.below(9) as i64 - 4;
            let d = rng.below(4) as i64 + 1;
            pool.num(ratio(n, d))
        } else {
            let v = vars[rng.below(vars.len() as u64) as usize];
            pool.sym(v)
        };
    }
    let a = random_expr_with(pool, rng, vars, depth - 1, max_pow);
    match rng.below(12) {
        0 | 1 => {
            let b = random_expr_with(pool, rng, vars, depth - 1, max_pow);
            pool.add2(a, b)
        }
        2 => {
            let b = random_expr_with(pool, rng, vars, depth - 1, max_pow);
            pool.sub(a, b)
        }
        3 | 4 => {
            let b = random_expr_with(pool, rng, vars, depth - 1, max_pow);
            pool.mul2(a, b)
        }
        5 => {
            let b = random_expr_with(pool, rng, vars, depth - 1, max_pow);
            let pos = positive(pool, b);
            pool.div(a, pos).expect("positive denominator")
        }
        6 => {
            let k = rng.below(max_pow.max(2) - 1) as i64 + 2;
            pool.powi(a, k).expect("positive exponent")
        }
        7 => {
            let pos = positive(pool, a);
            pool.sqrt(pos)
        }
        8 => {
            let f = [Func::Sin, Func::Cos][rng.below(2) as usize];
            pool.call(f, a).expect("total")
        }
        9 => {
            let pos = positive(pool, a);
            let scaled = pool.scale(&ratio(1, 4), pos);
            let l = pool.call(Func::Ln, scaled).expect("positive");
            pool.add2(l, a)
        }
        10 => {
            let b = random_expr_with(pool, rng, vars, depth - 1, max_pow);
            let pos = positive(pool, b);
            pool.atan2(a, pos)
        }
        _ => {
            // exp of a bounded argument keeps values moderate.
            let s = pool.sin(a);
            let e = pool.call(Func::Exp, s).expect("total");
            let p = positive(pool, a);
            let r = pool.pow(p, &ratio(-3, 2)).expect("positive base");
            pool.add2(e, r)
        }
    }
}

/// `1 + e^2`: strictly positive for real `e`.
fn positive(pool: &mut Pool, e: ExprId) -> ExprId {
    let sq = pool.powi(e, 2).expect("positive exponent");
    let one = pool.one();
    pool.add2(one, sq)
}
