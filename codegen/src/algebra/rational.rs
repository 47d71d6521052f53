//! Rational-function normal form: an expression as `numerator / denominator`, two polynomials over Q
//! in its generators (symbols and non-rational subexpressions such as `sin(x)` or `sqrt(B)`), with
//! their GCD cancelled.
//!
//! This is what cancels a removable singularity exactly: `(2*zs^2 + 0*zs)/(2*YP0*zs)` becomes
//! `zs/YP0` (docs/mcpherson.md#cancelling-the-removable-singularity). Generators are independent variables here, so identities between
//! transcendental functions (`sin(x)^2 + cos(x)^2 = 1`) are not recognised.

use crate::hash::FxHashMap as HashMap;

use num_traits::{ToPrimitive, Zero};

use super::poly::{Poly, gcd};
use crate::expr::AlgebraError;
use crate::expr::{ExprId, Node, Pool, Rational, int};

/// A rational function `num / den` with `gcd(num, den) = 1` and a monic denominator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RatFunc {
    /// Numerator.
    pub num: Poly,
    /// Denominator (never zero).
    pub den: Poly,
}

impl RatFunc {
    fn poly(p: Poly) -> RatFunc {
        RatFunc { num: p, den: Poly::one() }
    }

    /// `num / den`, reduced. Fails when `den` is zero.
    pub fn new(num: Poly, den: Poly) -> Result<RatFunc, AlgebraError> {
        if den.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        if num.is_zero() {
            return Ok(RatFunc::poly(Poly::zero()));
        }
        let g = gcd(&num, &den);
        let (mut num, mut den) = if g.is_one() {
            (num, den)
        } else {
            (num.div_exact(&g).expect("gcd divides"), den.div_exact(&g).expect("gcd divides"))
        };
        if let Some((_, c)) = den.leading() {
            let inv = c.recip();
            num = num.scale(&inv);
            den = den.scale(&inv);
        }
        Ok(RatFunc { num, den })
    }

    fn add(&self, o: &RatFunc) -> Result<RatFunc, AlgebraError> {
        if self.den == o.den {
            return RatFunc::new(self.num.add(&o.num), self.den.clone());
        }
        let g = gcd(&self.den, &o.den);
        let a = self.den.div_exact(&g).expect("gcd divides");
        let b = o.den.div_exact(&g).expect("gcd divides");
        RatFunc::new(self.num.mul(&b).add(&o.num.mul(&a)), a.mul(&o.den))
    }

    fn mul(&self, o: &RatFunc) -> Result<RatFunc, AlgebraError> {
        // Cross-cancel first so the products stay small.
        let g1 = gcd(&self.num, &o.den);
        let g2 = gcd(&o.num, &self.den);
        let n1 = self.num.div_exact(&g1).expect("gcd divides");
        let d2 = o.den.div_exact(&g1).expect("gcd divides");
        let n2 = o.num.div_exact(&g2).expect("gcd divides");
        let d1 = self.den.div_exact(&g2).expect("gcd divides");
        RatFunc::new(n1.mul(&n2), d1.mul(&d2))
    }

    fn powi(&self, n: i64) -> Result<RatFunc, AlgebraError> {
        let k = u32::try_from(n.unsigned_abs()).map_err(|_| AlgebraError::DivisionByZero)?;
        let (num, den) = (self.num.pow(k), self.den.pow(k));
        if n >= 0 { RatFunc::new(num, den) } else { RatFunc::new(den, num) }
    }
}

/// The generators of a family of rational functions: each variable index stands for an expression.
#[derive(Clone, Debug, Default)]
pub struct PolyCtx {
    gens: Vec<ExprId>,
    index: HashMap<ExprId, usize>,
    memo: HashMap<ExprId, RatFunc>,
}

impl PolyCtx {
    /// An empty context.
    pub fn new() -> PolyCtx {
        PolyCtx::default()
    }

    /// The expression of each generator, by variable index.
    pub fn generators(&self) -> &[ExprId] {
        &self.gens
    }

    fn gen_var(&mut self, e: ExprId) -> usize {
        if let Some(&i) = self.index.get(&e) {
            return i;
        }
        self.gens.push(e);
        self.index.insert(e, self.gens.len() - 1);
        self.gens.len() - 1
    }

    /// The rational function of `e`.
    pub fn to_ratfunc(&mut self, pool: &mut Pool, e: ExprId) -> Result<RatFunc, AlgebraError> {
        for id in pool.reachable(&[e]) {
            if self.memo.contains_key(&id) {
                continue;
            }
            let r = self.node(pool, id)?;
            self.memo.insert(id, r);
        }
        Ok(self.memo[&e].clone())
    }

    fn node(&mut self, pool: &mut Pool, id: ExprId) -> Result<RatFunc, AlgebraError> {
        let node = pool.node(id).clone();
        Ok(match node {
            Node::Num(r) => RatFunc::poly(Poly::constant(r)),
            Node::Sym(_) => RatFunc::poly(Poly::var_pow(self.gen_var(id), 1)),
            Node::Add(ts) => {
                let mut acc = RatFunc::poly(Poly::zero());
                for t in ts.iter() {
                    acc = acc.add(&self.memo[t])?;
                }
                acc
            }
            Node::Mul(fs) => {
                let mut acc = RatFunc::poly(Poly::one());
                for f in fs.iter() {
                    acc = acc.mul(&self.memo[f])?;
                }
                acc
            }
            Node::Pow(b, x) => {
                if x.is_integer() {
                    let n = x.to_integer().to_i64().ok_or(AlgebraError::DivisionByZero)?;
                    self.memo[&b].powi(n)?
                } else {
                    // b^(p/q) = (b^(1/q))^p with the normalised b^(1/q) as a generator.
                    let base = self.from_ratfunc(pool, &self.memo[&b].clone())?;
                    let q = Rational::from_integer(x.denom().clone());
                    let root = pool.pow(base, &q.recip())?;
                    let p = x.numer().to_i64().ok_or(AlgebraError::DivisionByZero)?;
                    let g = self.gen_var(root);
                    RatFunc::poly(Poly::var_pow(g, 1)).powi(p)?
                }
            }
            Node::Call(f, a) => {
                let a = self.from_ratfunc(pool, &self.memo[&a].clone())?;
                let e = pool.call(f, a)?;
                self.atom(pool, e)?
            }
            Node::Atan2([y, x]) => {
                let y = self.from_ratfunc(pool, &self.memo[&y].clone())?;
                let x = self.from_ratfunc(pool, &self.memo[&x].clone())?;
                let e = pool.atan2(y, x);
                self.atom(pool, e)?
            }
        })
    }

    /// A generator for the (already normalised) atom `e`, unless normalising its argument made it
    /// rational (`sin(0)` is 0).
    fn atom(&mut self, pool: &mut Pool, e: ExprId) -> Result<RatFunc, AlgebraError> {
        match pool.node(e) {
            Node::Call(..) | Node::Atan2(_) | Node::Sym(_) => Ok(RatFunc::poly(Poly::var_pow(self.gen_var(e), 1))),
            _ => self.to_ratfunc(pool, e),
        }
    }

    /// The expression of a polynomial.
    pub fn poly_to_expr(&self, pool: &mut Pool, p: &Poly) -> ExprId {
        let mut terms = Vec::with_capacity(p.len());
        for (m, c) in p.terms() {
            let mut fs = vec![pool.num(c.clone())];
            for (v, &k) in m.iter().enumerate() {
                if k > 0 {
                    fs.push(pool.pow_unchecked(self.gens[v], &int(i64::from(k))));
                }
            }
            terms.push(pool.mul(&fs));
        }
        pool.add(&terms)
    }

    /// The expression `num / den` of a rational function.
    pub fn from_ratfunc(&self, pool: &mut Pool, r: &RatFunc) -> Result<ExprId, AlgebraError> {
        let n = self.poly_to_expr(pool, &r.num);
        if r.den.is_one() {
            return Ok(n);
        }
        let d = self.poly_to_expr(pool, &r.den);
        pool.div(n, d)
    }
}

impl Pool {
    /// The rational-function normal form of `e`: one numerator over one denominator, with their GCD
    /// cancelled and the denominator's leading coefficient 1.
    pub fn rational_normal_form(&mut self, e: ExprId) -> Result<ExprId, AlgebraError> {
        let mut ctx = PolyCtx::new();
        let r = ctx.to_ratfunc(self, e)?;
        ctx.from_ratfunc(self, &r)
    }

    /// Numerator and denominator of the rational-function normal form of `e`.
    pub fn numer_denom(&mut self, e: ExprId) -> Result<(ExprId, ExprId), AlgebraError> {
        let mut ctx = PolyCtx::new();
        let r = ctx.to_ratfunc(self, e)?;
        Ok((ctx.poly_to_expr(self, &r.num), ctx.poly_to_expr(self, &r.den)))
    }

    /// True when `e` is identically zero as a rational function of its generators.
    pub fn is_zero(&mut self, e: ExprId) -> Result<bool, AlgebraError> {
        if let Some(r) = self.as_num(e) {
            return Ok(r.is_zero());
        }
        let mut ctx = PolyCtx::new();
        Ok(ctx.to_ratfunc(self, e)?.num.is_zero())
    }
}
