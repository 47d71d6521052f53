//! The canonical constructors of the pool: sums, products, powers and calls are built in canonical
//! form (flattened, sorted, like terms and factors merged with exact coefficients), so structurally
//! equal expressions get the same id.

use num_integer::Integer;
use num_traits::{One, Signed, ToPrimitive, Zero};

use super::{AlgebraError, ExprId, Func, Node, Pool, Rational, int, ratio};

/// The largest power of a number folded exactly, in bits of its numerator or denominator (about 4,900
/// decimal digits): a larger one, such as a 30-digit decimal to the 999th, stays the power it is written
/// as (evaluated in floating point), so a declaration cannot ask for numbers of unbounded size.
pub(crate) const MAX_FOLDED_BITS: u64 = 1 << 14;

impl Pool {
    /// Splits a term into its numeric coefficient and the rest (`3*x*y` → `(3, x*y)`).
    pub fn split_coeff(&mut self, id: ExprId) -> (Rational, ExprId) {
        match self.node(id) {
            Node::Num(r) => (r.clone(), self.one),
            Node::Mul(fs) => {
                if let Node::Num(c) = self.node(fs[0]) {
                    let c = c.clone();
                    let rest: Vec<ExprId> = fs[1..].to_vec();
                    let rest = if rest.len() == 1 { rest[0] } else { self.intern(Node::Mul(rest.into())) };
                    (c, rest)
                } else {
                    (Rational::one(), id)
                }
            }
            _ => (Rational::one(), id),
        }
    }

    /// `coeff * base` where `base` has no numeric coefficient.
    fn term(&mut self, coeff: Rational, base: ExprId) -> ExprId {
        if coeff.is_zero() {
            return self.zero;
        }
        if base == self.one {
            return self.num(coeff);
        }
        if coeff.is_one() {
            return base;
        }
        let c = self.num(coeff);
        let mut fs = vec![c];
        match self.node(base) {
            Node::Mul(bs) => fs.extend(bs.iter().copied()),
            _ => fs.push(base),
        }
        self.intern(Node::Mul(fs.into()))
    }

    /// The non-numeric factors of a term (its key when like terms are merged).
    fn term_key<'a>(&'a self, t: &'a ExprId) -> &'a [ExprId] {
        match self.node(*t) {
            Node::Mul(fs) => match self.node(fs[0]) {
                Node::Num(_) => &fs[1..],
                _ => fs,
            },
            _ => std::slice::from_ref(t),
        }
    }

    /// The numeric coefficient of a term (1 when it has none).
    fn term_coeff(&self, t: ExprId) -> Rational {
        match self.node(t) {
            Node::Mul(fs) => match self.node(fs[0]) {
                Node::Num(c) => c.clone(),
                _ => Rational::one(),
            },
            _ => Rational::one(),
        }
    }

    /// The canonical sum of `terms`.
    pub fn add(&mut self, terms: &[ExprId]) -> ExprId {
        let mut constant: Option<Rational> = None;
        let mut items: Vec<ExprId> = Vec::with_capacity(terms.len());
        let mut stack: Vec<ExprId> = terms.iter().rev().copied().collect();
        while let Some(t) = stack.pop() {
            match self.node(t) {
                Node::Num(r) => {
                    if !r.is_zero() {
                        constant = Some(match constant {
                            Some(c) => c + r,
                            None => r.clone(),
                        });
                    }
                }
                Node::Add(xs) => stack.extend(xs.iter().rev().copied()),
                // A scaled sum inside a sum is flattened: `x + 2*(y + z)` is `x + 2*y + 2*z`.
                Node::Mul(fs) if fs.len() == 2 && matches!(self.node(fs[1]), Node::Add(_)) => {
                    match (self.node(fs[0]).clone(), self.node(fs[1]).clone()) {
                        (Node::Num(c), Node::Add(xs)) => {
                            for &x in xs.iter() {
                                stack.push(self.scale(&c, x));
                            }
                        }
                        _ => items.push(t),
                    }
                }
                _ => items.push(t),
            }
        }
        // Like terms have equal keys; merge each run of equal keys.
        items.sort_by(|a, b| self.term_key(a).cmp(self.term_key(b)));
        let mut out: Vec<ExprId> = Vec::with_capacity(items.len() + 1);
        let mut i = 0;
        while i < items.len() {
            let mut j = i + 1;
            while j < items.len() && self.term_key(&items[j]) == self.term_key(&items[i]) {
                j += 1;
            }
            if j == i + 1 {
                out.push(items[i]);
            } else {
                let mut c = Rational::zero();
                for &t in &items[i..j] {
                    c += self.term_coeff(t);
                }
                if !c.is_zero() {
                    let key = self.term_key(&items[i]).to_vec();
                    let base = if key.len() == 1 { key[0] } else { self.intern(Node::Mul(key.into())) };
                    out.push(self.term(c, base));
                }
            }
            i = j;
        }
        out.sort_by(|&a, &b| self.cmp_expr(a, b));
        if let Some(c) = constant.filter(|c| !c.is_zero()) {
            out.insert(0, self.num(c));
        }
        match out.len() {
            0 => self.zero,
            1 => out[0],
            _ => self.intern(Node::Add(out.into())),
        }
    }

    /// `a + b`.
    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add(&[a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add(&[a, nb])
    }

    /// `-a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        self.scale(&int(-1), a)
    }

    /// `c * a` for an exact rational `c`.
    pub fn scale(&mut self, c: &Rational, a: ExprId) -> ExprId {
        let n = self.num(c.clone());
        self.mul(&[n, a])
    }

    /// The base of a factor (`x` for `x^2`).
    fn factor_base(&self, f: ExprId) -> ExprId {
        match self.node(f) {
            Node::Pow(b, _) => *b,
            _ => f,
        }
    }

    /// The canonical product of `factors`.
    pub fn mul(&mut self, factors: &[ExprId]) -> ExprId {
        let mut coeff = Rational::one();
        let mut items: Vec<ExprId> = Vec::with_capacity(factors.len());
        let mut stack: Vec<ExprId> = factors.iter().rev().copied().collect();
        while let Some(f) = stack.pop() {
            match self.node(f) {
                Node::Num(r) => {
                    if r.is_zero() {
                        return self.zero;
                    }
                    if !r.is_one() {
                        coeff *= r;
                    }
                }
                Node::Mul(xs) => stack.extend(xs.iter().rev().copied()),
                _ => items.push(f),
            }
        }
        items.sort_by_key(|&f| self.factor_base(f));
        // Like factors have equal bases; merge each run of equal bases by adding exponents. Merged
        // powers may fold to numbers (2^(1/2) * 2^(1/2) = 2) or to products that need flattening.
        let mut rest: Vec<ExprId> = Vec::with_capacity(items.len());
        let mut refold = false;
        let mut i = 0;
        while i < items.len() {
            let base = self.factor_base(items[i]);
            let mut j = i + 1;
            while j < items.len() && self.factor_base(items[j]) == base {
                j += 1;
            }
            let p = if j == i + 1 {
                items[i]
            } else {
                let mut e = Rational::zero();
                for &f in &items[i..j] {
                    match self.node(f) {
                        Node::Pow(_, x) => e += x,
                        _ => e += Rational::one(),
                    }
                }
                self.pow_unchecked(base, &e)
            };
            i = j;
            match self.node(p) {
                Node::Num(r) => {
                    if r.is_zero() {
                        return self.zero;
                    }
                    coeff *= r.clone();
                }
                Node::Mul(_) => {
                    refold = true;
                    rest.push(p);
                }
                _ => rest.push(p),
            }
        }
        if refold {
            let c = self.num(coeff);
            rest.push(c);
            return self.mul(&rest);
        }
        if coeff.is_zero() {
            return self.zero;
        }
        rest.sort_by(|&a, &b| self.cmp_factor(a, b));
        let mut out = Vec::with_capacity(rest.len() + 1);
        if !coeff.is_one() {
            out.push(self.num(coeff));
        }
        out.extend(rest);
        match out.len() {
            0 => self.one,
            1 => out[0],
            _ => self.intern(Node::Mul(out.into())),
        }
    }

    /// `a * b`.
    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul(&[a, b])
    }

    /// `a / b`. Fails on division by an exact zero.
    pub fn div(&mut self, a: ExprId, b: ExprId) -> Result<ExprId, AlgebraError> {
        let inv = self.pow(b, &int(-1))?;
        Ok(self.mul(&[a, inv]))
    }

    /// `base ^ exponent` for an exact rational exponent. Fails on `0 ^ negative`.
    pub fn pow(&mut self, base: ExprId, exponent: &Rational) -> Result<ExprId, AlgebraError> {
        if exponent.is_negative() && self.as_num(base).is_some_and(|r| r.is_zero()) {
            return Err(AlgebraError::DivisionByZero);
        }
        if exponent.denom().is_even() && self.as_num(base).is_some_and(|r| r.is_negative()) {
            return Err(AlgebraError::RootOfNegative);
        }
        Ok(self.pow_unchecked(base, exponent))
    }

    /// `base ^ n` for an integer exponent.
    pub fn powi(&mut self, base: ExprId, n: i64) -> Result<ExprId, AlgebraError> {
        self.pow(base, &int(n))
    }

    /// `sqrt(a)`.
    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        self.pow_unchecked(a, &ratio(1, 2))
    }

    /// Callers guarantee that `base` is not the number 0 when `exponent < 0`.
    pub(crate) fn pow_unchecked(&mut self, base: ExprId, exponent: &Rational) -> ExprId {
        if exponent.is_zero() {
            return self.one;
        }
        if exponent.is_one() {
            return base;
        }
        match self.node(base).clone() {
            Node::Num(r) => self.pow_num(base, &r, exponent),
            Node::Pow(b, e) => {
                // (b^e)^x = b^(e*x) when x is an integer, or when e is not one (then b >= 0 wherever
                // b^e is real). (x^2)^(1/2) = |x| stays as it is.
                if exponent.is_integer() || !e.is_integer() {
                    let ex = e * exponent;
                    self.pow_unchecked(b, &ex)
                } else {
                    self.intern(Node::Pow(base, exponent.clone()))
                }
            }
            Node::Mul(fs) if exponent.is_integer() => {
                let parts: Vec<ExprId> = fs.iter().map(|&f| self.pow_unchecked(f, exponent)).collect();
                self.mul(&parts)
            }
            Node::Mul(_) => {
                let flat = self.flatten_scaled_sum(base);
                if flat == base {
                    self.intern(Node::Pow(base, exponent.clone()))
                } else {
                    self.pow_unchecked(flat, exponent)
                }
            }
            _ => self.intern(Node::Pow(base, exponent.clone())),
        }
    }

    fn pow_num(&mut self, base: ExprId, r: &Rational, exponent: &Rational) -> ExprId {
        if r.is_zero() {
            return self.zero;
        }
        if r.is_one() {
            return self.one;
        }
        let whole = exponent.floor();
        let frac = exponent - &whole;
        let w = whole.to_integer().to_i32();
        let bits = r.numer().bits().max(r.denom().bits());
        let mut value = match w {
            Some(w) if w.unsigned_abs() <= 4096 && u64::from(w.unsigned_abs()) * bits <= MAX_FOLDED_BITS => {
                rational_powi(r, w)
            }
            _ => return self.intern(Node::Pow(base, exponent.clone())),
        };
        if frac.is_zero() {
            return self.num(value);
        }
        // r^(p/q) with 0 < p/q < 1: exact when r is a perfect q-th power.
        let q = frac.denom().to_u32();
        if let Some(root) = q.and_then(|q| exact_root(r, q)) {
            let p = frac.numer().to_i32().unwrap_or(1);
            value *= rational_powi(&root, p);
            return self.num(value);
        }
        let irr = self.intern(Node::Pow(base, frac));
        if value.is_one() {
            irr
        } else {
            let c = self.num(value);
            self.intern(Node::Mul(vec![c, irr].into()))
        }
    }

    /// A unary function, with the exact values `sin(0) = 0`, `cos(0) = 1`, `tan(0) = 0`, `exp(0) = 1`,
    /// `ln(1) = 0`, `ln(exp(x)) = x`, and the parities `sin(-x) = -sin(x)`, `cos(-x) = cos(x)`,
    /// `tan(-x) = -tan(x)`. Fails on `ln` of an exact non-positive number.
    pub fn call(&mut self, f: Func, arg: ExprId) -> Result<ExprId, AlgebraError> {
        if let Some(r) = self.as_num(arg) {
            let r = r.clone();
            match f {
                Func::Sin | Func::Tan if r.is_zero() => return Ok(self.zero),
                Func::Cos | Func::Exp if r.is_zero() => return Ok(self.one),
                Func::Ln if r.is_one() => return Ok(self.zero),
                Func::Ln if !r.is_positive() => return Err(AlgebraError::LogOfNonPositive),
                _ => {}
            }
        }
        if let (Func::Ln, Node::Call(Func::Exp, x)) = (f, self.node(arg)) {
            return Ok(*x);
        }
        // sin(atan2(y, x)) = y/sqrt(x^2 + y^2), cos(atan2(y, x)) = x/sqrt(x^2 + y^2): so a constant
        // defined as L1*sin(theta0) with theta0 = atan2(ZP0, YP0) is exactly ZP0.
        if let (Func::Sin | Func::Cos, Node::Atan2([y, x])) = (f, self.node(arg)) {
            let (y, x) = (*y, *x);
            let x2 = self.pow_unchecked(x, &int(2));
            let y2 = self.pow_unchecked(y, &int(2));
            let r2 = self.add2(x2, y2);
            if self.as_num(r2).is_some_and(|r| r.is_zero()) {
                return Err(AlgebraError::DivisionByZero);
            }
            let inv_r = self.pow_unchecked(r2, &ratio(-1, 2));
            let side = if f == Func::Sin { y } else { x };
            return Ok(self.mul2(side, inv_r));
        }
        let arg = self.flatten_scaled_sum(arg);
        if matches!(f, Func::Sin | Func::Cos | Func::Tan) && self.odd_sign(arg) {
            let minus = self.neg(arg);
            let pos = self.flatten_scaled_sum(minus);
            let inner = self.call(f, pos)?;
            return Ok(if f == Func::Cos { inner } else { self.neg(inner) });
        }
        Ok(self.intern(Node::Call(f, arg)))
    }

    /// `sin(a)`.
    pub fn sin(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Sin, a).expect("sin is total")
    }

    /// `cos(a)`.
    pub fn cos(&mut self, a: ExprId) -> ExprId {
        self.call(Func::Cos, a).expect("cos is total")
    }

    /// `atan2(y, x)`; `atan2(0, x) = 0` for an exact positive `x`.
    pub fn atan2(&mut self, y: ExprId, x: ExprId) -> ExprId {
        if self.as_num(y).is_some_and(|r| r.is_zero()) && self.as_num(x).is_some_and(|r| r.is_positive()) {
            return self.zero;
        }
        self.intern(Node::Atan2([y, x]))
    }

    /// True when the canonical form of `e` reads with a leading minus (`-x`, `-2*x*y`, `-x + y`
    /// whose first non-numeric term is negative).
    pub fn has_negative_sign(&self, e: ExprId) -> bool {
        match self.node(e) {
            Node::Num(r) => r.is_negative(),
            Node::Mul(fs) => self.as_num(fs[0]).is_some_and(|r| r.is_negative()),
            Node::Add(ts) => {
                let first = ts.iter().find(|&&t| self.as_num(t).is_none()).copied().unwrap_or(ts[0]);
                self.has_negative_sign(first)
            }
            _ => false,
        }
    }

    /// A scaled sum `c*(x + y)` as the sum `c*x + c*y`; anything else as it is. Applied to function
    /// arguments and to bases of fractional powers, where (unlike inside products) it cannot depend on
    /// the order of construction.
    pub fn flatten_scaled_sum(&mut self, e: ExprId) -> ExprId {
        if let Node::Mul(fs) = self.node(e)
            && fs.len() == 2
            && let (Node::Num(c), Node::Add(ts)) = (self.node(fs[0]), self.node(fs[1]))
        {
            let (c, ts) = (c.clone(), ts.clone());
            let scaled: Vec<ExprId> = ts.iter().map(|&t| self.scale(&c, t)).collect();
            return self.add(&scaled);
        }
        e
    }

    /// The sign convention of parities (`sin(-x) = -sin(x)`): exactly one of `e` and `-e` has it, for
    /// every non-zero `e`, so rewriting by parity always terminates in one canonical form.
    pub fn odd_sign(&self, e: ExprId) -> bool {
        match self.node(e) {
            Node::Num(r) => r.is_negative(),
            Node::Mul(fs) => {
                let c_neg = self.as_num(fs[0]).is_some_and(|r| r.is_negative());
                match fs.len() {
                    2 if self.as_num(fs[0]).is_some() && matches!(self.node(fs[1]), Node::Add(_)) => {
                        c_neg != self.odd_sign(fs[1])
                    }
                    _ => c_neg,
                }
            }
            Node::Add(ts) => {
                let first = ts.iter().find(|&&t| self.as_num(t).is_none()).copied().unwrap_or(ts[0]);
                self.odd_sign(first)
            }
            _ => false,
        }
    }
}

/// `r ^ n` for an integer `n` (`r != 0` when `n < 0`).
fn rational_powi(r: &Rational, n: i32) -> Rational {
    if n >= 0 { num_traits::pow(r.clone(), n as usize) } else { num_traits::pow(r.recip(), n.unsigned_abs() as usize) }
}

/// The exact `q`-th root of `r`, if `r` is a perfect `q`-th power (real roots only).
fn exact_root(r: &Rational, q: u32) -> Option<Rational> {
    if r.is_negative() && q.is_even() {
        return None;
    }
    let n = r.numer().abs().nth_root(q);
    let d = r.denom().nth_root(q);
    if num_traits::pow(n.clone(), q as usize) != r.numer().abs() || num_traits::pow(d.clone(), q as usize) != *r.denom()
    {
        return None;
    }
    let root = Rational::new(n, d);
    Some(if r.is_negative() { -root } else { root })
}
