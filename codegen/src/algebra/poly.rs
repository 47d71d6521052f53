//! Sparse multivariate polynomials over Q with exact division and a recursive GCD.
//!
//! Variables are small indices (the generators of a [`super::rational::PolyCtx`]). A monomial is its
//! exponent vector with trailing zeros trimmed, so the derived lexicographic order of `Vec<u32>` is
//! the lexicographic monomial order whatever the number of variables. The GCD is the classic recursive
//! one: content and primitive part with respect to the lowest variable, and a primitive
//! pseudo-remainder sequence in that variable. It is exact, deterministic, and fast enough for the
//! mechanism-sized rational functions it is used on.

use std::collections::BTreeMap;

use num_traits::{One, Signed, Zero};

use crate::expr::Rational;

/// Exponent vector with trailing zeros trimmed.
pub type Mono = Vec<u32>;

fn mono_mul(a: &Mono, b: &Mono) -> Mono {
    let n = a.len().max(b.len());
    (0..n).map(|i| a.get(i).copied().unwrap_or(0) + b.get(i).copied().unwrap_or(0)).collect()
}

fn mono_div(a: &Mono, b: &Mono) -> Option<Mono> {
    if b.len() > a.len() && b[a.len()..].iter().any(|&e| e > 0) {
        return None;
    }
    let mut out: Mono = Vec::with_capacity(a.len());
    for (i, &ea) in a.iter().enumerate() {
        let eb = b.get(i).copied().unwrap_or(0);
        if eb > ea {
            return None;
        }
        out.push(ea - eb);
    }
    trim(&mut out);
    Some(out)
}

fn trim(m: &mut Mono) {
    while m.last() == Some(&0) {
        m.pop();
    }
}

/// A polynomial: monomials with non-zero rational coefficients.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct Poly {
    terms: BTreeMap<Mono, Rational>,
}

impl Poly {
    /// The zero polynomial.
    pub fn zero() -> Poly {
        Poly::default()
    }

    /// A constant.
    pub fn constant(c: Rational) -> Poly {
        let mut p = Poly::zero();
        if !c.is_zero() {
            p.terms.insert(Vec::new(), c);
        }
        p
    }

    /// The constant 1.
    pub fn one() -> Poly {
        Poly::constant(Rational::one())
    }

    /// The variable `v` to the power `k`.
    pub fn var_pow(v: usize, k: u32) -> Poly {
        let mut m = vec![0; v + 1];
        m[v] = k;
        trim(&mut m);
        let mut p = Poly::zero();
        p.terms.insert(m, Rational::one());
        p
    }

    /// The terms in increasing lexicographic order.
    pub fn terms(&self) -> impl DoubleEndedIterator<Item = (&Mono, &Rational)> {
        self.terms.iter()
    }

    /// Number of terms.
    #[allow(clippy::len_without_is_empty)] // `is_zero` is the emptiness test of a polynomial.
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// True for the constant 1.
    pub fn is_one(&self) -> bool {
        self.terms.len() == 1 && self.terms.get(&Vec::new()).is_some_and(|c| c.is_one())
    }

    /// The value of a constant polynomial.
    pub fn as_constant(&self) -> Option<Rational> {
        match self.terms.len() {
            0 => Some(Rational::zero()),
            1 => self.terms.get(&Vec::new()).cloned(),
            _ => None,
        }
    }

    /// The leading term in lexicographic order.
    pub fn leading(&self) -> Option<(&Mono, &Rational)> {
        self.terms.iter().next_back()
    }

    fn add_term(&mut self, m: Mono, c: Rational) {
        if c.is_zero() {
            return;
        }
        match self.terms.get_mut(&m) {
            Some(x) => {
                *x += c;
                if x.is_zero() {
                    self.terms.remove(&m);
                }
            }
            None => {
                self.terms.insert(m, c);
            }
        }
    }

    /// `self + other`.
    pub fn add(&self, other: &Poly) -> Poly {
        let mut out = self.clone();
        for (m, c) in &other.terms {
            out.add_term(m.clone(), c.clone());
        }
        out
    }

    /// `self - other`.
    pub fn sub(&self, other: &Poly) -> Poly {
        let mut out = self.clone();
        for (m, c) in &other.terms {
            out.add_term(m.clone(), -c.clone());
        }
        out
    }

    /// `-self`.
    pub fn neg(&self) -> Poly {
        Poly { terms: self.terms.iter().map(|(m, c)| (m.clone(), -c.clone())).collect() }
    }

    /// `c * self`.
    pub fn scale(&self, c: &Rational) -> Poly {
        if c.is_zero() {
            return Poly::zero();
        }
        Poly { terms: self.terms.iter().map(|(m, x)| (m.clone(), x * c)).collect() }
    }

    /// `self * other`.
    pub fn mul(&self, other: &Poly) -> Poly {
        let mut out = Poly::zero();
        for (ma, ca) in &self.terms {
            for (mb, cb) in &other.terms {
                out.add_term(mono_mul(ma, mb), ca * cb);
            }
        }
        out
    }

    /// `self ^ k`.
    pub fn pow(&self, k: u32) -> Poly {
        let mut result = Poly::one();
        let mut base = self.clone();
        let mut k = k;
        while k > 0 {
            if k & 1 == 1 {
                result = result.mul(&base);
            }
            k >>= 1;
            if k > 0 {
                base = base.mul(&base);
            }
        }
        result
    }

    /// The highest power of `v` that occurs.
    pub fn degree_in(&self, v: usize) -> u32 {
        self.terms.keys().map(|m| m.get(v).copied().unwrap_or(0)).max().unwrap_or(0)
    }

    /// True when `v` occurs.
    pub fn has_var(&self, v: usize) -> bool {
        self.terms.keys().any(|m| m.get(v).is_some_and(|&e| e > 0))
    }

    /// The lowest variable that occurs.
    pub fn min_var(&self) -> Option<usize> {
        self.terms.keys().filter_map(|m| m.iter().position(|&e| e > 0)).min()
    }

    /// Coefficients with respect to `v`: `self = sum_k coeffs[k] * v^k`, each coefficient free of `v`.
    pub fn coeffs_in(&self, v: usize) -> BTreeMap<u32, Poly> {
        let mut out: BTreeMap<u32, Poly> = BTreeMap::new();
        for (m, c) in &self.terms {
            let k = m.get(v).copied().unwrap_or(0);
            let mut rest = m.clone();
            if v < rest.len() {
                rest[v] = 0;
                trim(&mut rest);
            }
            out.entry(k).or_default().add_term(rest, c.clone());
        }
        out
    }

    fn mul_var_pow(&self, v: usize, k: u32) -> Poly {
        if k == 0 {
            return self.clone();
        }
        self.mul(&Poly::var_pow(v, k))
    }

    /// The leading coefficient with respect to `v` (a polynomial free of `v`).
    pub fn lc_in(&self, v: usize) -> Poly {
        self.coeffs_in(v).into_iter().next_back().map(|(_, c)| c).unwrap_or_default()
    }

    /// `self / d` when `d` divides `self` exactly.
    pub fn div_exact(&self, d: &Poly) -> Option<Poly> {
        let (dm, dc) = d.leading()?;
        let (dm, dc) = (dm.clone(), dc.clone());
        let mut rem = self.clone();
        let mut quot = Poly::zero();
        while let Some((rm, rc)) = rem.leading() {
            let m = mono_div(rm, &dm)?;
            let c = rc / &dc;
            let mut t = Poly::zero();
            t.terms.insert(m, c);
            rem = rem.sub(&t.mul(d));
            quot = quot.add(&t);
        }
        Some(quot)
    }

    /// The pseudo-remainder of `self` by `b` with respect to `v` (`deg_v(b) > 0`).
    fn prem(&self, b: &Poly, v: usize) -> Poly {
        let db = b.degree_in(v);
        let lb = b.lc_in(v);
        let mut r = self.clone();
        while !r.is_zero() && r.degree_in(v) >= db {
            let dr = r.degree_in(v);
            let lr = r.lc_in(v);
            r = r.mul(&lb).sub(&b.mul(&lr).mul_var_pow(v, dr - db));
        }
        r
    }

    /// `self` scaled so that its leading coefficient is 1 (zero stays zero).
    pub fn monic(&self) -> Poly {
        match self.leading() {
            Some((_, c)) => {
                let inv = c.recip();
                self.scale(&inv)
            }
            None => Poly::zero(),
        }
    }

    /// The content with respect to `v`: the GCD of the coefficients in `v`, monic.
    fn content_in(&self, v: usize) -> Poly {
        let mut g = Poly::zero();
        for c in self.coeffs_in(v).into_values() {
            g = gcd(&g, &c);
            if g.is_one() {
                break;
            }
        }
        g
    }

    /// Evaluates with `f64` values of the variables.
    pub fn eval(&self, vals: &[f64]) -> f64 {
        use num_traits::ToPrimitive;
        self.terms
            .iter()
            .map(|(m, c)| {
                m.iter().enumerate().fold(c.to_f64().unwrap_or(f64::NAN), |acc, (i, &e)| acc * vals[i].powi(e as i32))
            })
            .sum()
    }

    /// True when the leading coefficient is negative.
    pub fn leading_negative(&self) -> bool {
        self.leading().is_some_and(|(_, c)| c.is_negative())
    }
}

/// The monic greatest common divisor of two polynomials (`gcd(0, 0) = 0`).
pub fn gcd(a: &Poly, b: &Poly) -> Poly {
    if a.is_zero() {
        return b.monic();
    }
    if b.is_zero() {
        return a.monic();
    }
    if a.as_constant().is_some() || b.as_constant().is_some() {
        return Poly::one();
    }
    if a == b {
        return a.monic();
    }
    let v = match (a.min_var(), b.min_var()) {
        (Some(x), Some(y)) => x.min(y),
        _ => return Poly::one(),
    };
    if !a.has_var(v) {
        return gcd(a, &b.content_in(v));
    }
    if !b.has_var(v) {
        return gcd(&a.content_in(v), b);
    }
    let ca = a.content_in(v);
    let cb = b.content_in(v);
    let pa = a.div_exact(&ca).expect("content divides");
    let pb = b.div_exact(&cb).expect("content divides");
    let c = gcd(&ca, &cb);
    let (mut r0, mut r1) = if pa.degree_in(v) >= pb.degree_in(v) { (pa, pb) } else { (pb, pa) };
    loop {
        let r = r0.prem(&r1, v);
        if r.is_zero() {
            break;
        }
        if r.degree_in(v) == 0 {
            r1 = Poly::one();
            break;
        }
        let cr = r.content_in(v);
        r0 = r1;
        r1 = r.div_exact(&cr).expect("content divides");
    }
    let cp = r1.content_in(v);
    let pp = r1.div_exact(&cp).expect("content divides");
    c.mul(&pp).monic()
}
