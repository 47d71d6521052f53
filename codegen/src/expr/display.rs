//! The canonical printer: one text per expression, which the parser reads back to the same id.

use std::fmt;

use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{One, Signed, Zero};

use super::{ExprId, Node, Pool, Rational};

const PREC_ADD: u8 = 1;
const PREC_MUL: u8 = 2;
const PREC_POW: u8 = 3;

/// An expression together with its pool, for `Display`.
pub struct DisplayExpr<'a> {
    pool: &'a Pool,
    id: ExprId,
}

impl fmt::Display for DisplayExpr<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut s = String::new();
        self.pool.write_expr(&mut s, self.id, 0);
        f.write_str(&s)
    }
}

impl Pool {
    /// A displayable view of `id`.
    pub fn display(&self, id: ExprId) -> DisplayExpr<'_> {
        DisplayExpr { pool: self, id }
    }

    /// The canonical text of `id`.
    pub fn print(&self, id: ExprId) -> String {
        let mut s = String::new();
        self.write_expr(&mut s, id, 0);
        s
    }

    fn write_expr(&self, out: &mut String, id: ExprId, parent: u8) {
        match self.node(id) {
            Node::Num(r) => {
                let needs =
                    (r.is_negative() && parent > 0) || (!r.is_integer() && parent >= PREC_MUL && !is_decimal(r));
                wrap(out, needs, |out| out.push_str(&format_rational(r)));
            }
            Node::Sym(s) => out.push_str(&self.symbol(*s).name),
            Node::Add(ts) => {
                wrap(out, parent > PREC_ADD, |out| {
                    // Numbers go last: `x^2 - 1`.
                    let mut order: Vec<ExprId> = ts.iter().copied().filter(|&t| self.as_num(t).is_none()).collect();
                    order.extend(ts.iter().copied().filter(|&t| self.as_num(t).is_some()));
                    for (i, &t) in order.iter().enumerate() {
                        let neg = self.has_negative_sign(t);
                        if i == 0 {
                            if neg {
                                out.push('-');
                            }
                        } else {
                            out.push_str(if neg { " - " } else { " + " });
                        }
                        self.write_term(out, t, neg, if i == 0 && neg { PREC_MUL } else { PREC_ADD });
                    }
                });
            }
            Node::Mul(_) => {
                let neg = self.has_negative_sign(id);
                wrap(out, neg && parent > PREC_ADD || parent >= PREC_POW, |out| {
                    if neg {
                        out.push('-');
                    }
                    self.write_term(out, id, neg, PREC_MUL);
                });
            }
            Node::Pow(b, e) => {
                if e.is_negative() {
                    wrap(out, parent >= PREC_MUL, |out| {
                        out.push_str("1/");
                        self.write_power(out, *b, &-e, PREC_POW);
                    });
                } else {
                    self.write_power(out, *b, e, parent);
                }
            }
            Node::Call(func, a) => {
                out.push_str(func.name());
                out.push('(');
                self.write_expr(out, *a, 0);
                out.push(')');
            }
            Node::Atan2([y, x]) => {
                out.push_str("atan2(");
                self.write_expr(out, *y, 0);
                out.push_str(", ");
                self.write_expr(out, *x, 0);
                out.push(')');
            }
        }
    }

    /// Writes `b^e` for `e > 0`.
    fn write_power(&self, out: &mut String, b: ExprId, e: &Rational, parent: u8) {
        if e.is_one() {
            self.write_expr(out, b, parent);
            return;
        }
        if *e == Rational::new(1.into(), 2.into()) {
            out.push_str("sqrt(");
            self.write_expr(out, b, 0);
            out.push(')');
            return;
        }
        wrap(out, parent > PREC_POW, |out| {
            self.write_expr(out, b, PREC_POW + 1);
            out.push('^');
            if e.is_integer() {
                out.push_str(&e.to_string());
            } else {
                out.push('(');
                out.push_str(&format!("{}/{}", e.numer(), e.denom()));
                out.push(')');
            }
        });
    }

    /// Writes a term of a sum (or a product), with its sign removed when `drop_sign`.
    fn write_term(&self, out: &mut String, t: ExprId, drop_sign: bool, parent: u8) {
        let (coeff, factors): (Rational, Vec<ExprId>) = match self.node(t) {
            Node::Mul(fs) => match self.as_num(fs[0]) {
                Some(c) => (c.clone(), fs[1..].to_vec()),
                None => (Rational::one(), fs.to_vec()),
            },
            Node::Num(r) => {
                let r = if drop_sign { -r } else { r.clone() };
                let needs = !r.is_integer() && parent >= PREC_MUL && !is_decimal(&r);
                wrap(out, needs, |out| out.push_str(&format_rational(&r)));
                return;
            }
            _ => {
                // Only products and numbers carry a sign; anything else is written as is.
                self.write_expr(out, t, parent);
                return;
            }
        };
        let coeff = if drop_sign { coeff.abs() } else { coeff };
        let mut numer: Vec<(ExprId, Rational)> = Vec::new();
        let mut denom: Vec<(ExprId, Rational)> = Vec::new();
        for f in factors {
            match self.node(f) {
                Node::Pow(b, e) if e.is_negative() => denom.push((*b, -e)),
                Node::Pow(b, e) => numer.push((*b, e.clone())),
                _ => numer.push((f, Rational::one())),
            }
        }
        let mut parts: Vec<String> = Vec::new();
        let mut den_coeff: Option<BigInt> = None;
        if !coeff.is_one() || numer.is_empty() {
            // `2*(a + b)` in a denominator would read back as `(2*a + 2*b)`: keep such a coefficient in front.
            let lone_sum = denom.iter().any(|(b, e)| e.is_one() && matches!(self.node(*b), Node::Add(_)));
            if coeff.is_integer() || is_decimal(&coeff) || denom.is_empty() || lone_sum {
                if coeff.is_negative() {
                    parts.push(format!("({})", format_rational(&coeff)));
                } else {
                    parts.push(format_rational(&coeff));
                }
            } else {
                // `3/4*x/y` would read as ((3/4)*x)/y, which is right, but `3*x/(4*y)` reads better.
                if !coeff.numer().is_one() || numer.is_empty() {
                    parts.push(coeff.numer().to_string());
                }
                den_coeff = Some(coeff.denom().clone());
            }
        }
        for (b, e) in &numer {
            let mut s = String::new();
            self.write_power(&mut s, *b, e, PREC_MUL);
            parts.push(s);
        }
        let mut s = parts.join("*");
        if !denom.is_empty() || den_coeff.is_some() {
            let mut dparts: Vec<String> = Vec::new();
            if let Some(d) = den_coeff {
                dparts.push(d.to_string());
            }
            for (b, e) in &denom {
                let mut p = String::new();
                self.write_power(&mut p, *b, e, PREC_MUL);
                dparts.push(p);
            }
            s.push('/');
            if dparts.len() > 1 {
                s.push('(');
                s.push_str(&dparts.join("*"));
                s.push(')');
            } else {
                s.push_str(&dparts[0]);
            }
        }
        out.push_str(&s);
    }
}

fn wrap(out: &mut String, parens: bool, body: impl FnOnce(&mut String)) {
    if parens {
        out.push('(');
    }
    body(out);
    if parens {
        out.push(')');
    }
}

/// True when `r` prints as a terminating decimal rather than a fraction.
fn is_decimal(r: &Rational) -> bool {
    decimal_places(r).is_some()
}

/// Number of decimal places of `r` when it prints as a decimal: denominators of the form 2^a 5^b larger
/// than 16 (so `1/2` stays a fraction and `0.4279` stays a decimal).
fn decimal_places(r: &Rational) -> Option<u32> {
    let mut d = r.denom().clone();
    if d <= BigInt::from(16) {
        return None;
    }
    let (mut twos, mut fives) = (0u32, 0u32);
    let two = BigInt::from(2);
    let five = BigInt::from(5);
    while d.is_even() {
        d /= &two;
        twos += 1;
    }
    while (&d % &five).is_zero() {
        d /= &five;
        fives += 1;
    }
    if d.is_one() && twos.max(fives) <= 40 { Some(twos.max(fives)) } else { None }
}

/// The canonical text of a rational: an integer, a decimal, or `p/q`.
pub(crate) fn format_rational(r: &Rational) -> String {
    if r.is_integer() {
        return r.numer().to_string();
    }
    if let Some(places) = decimal_places(r) {
        let scaled = r * Rational::from_integer(num_traits::pow(BigInt::from(10), places as usize));
        let digits = scaled.to_integer().abs().to_string();
        let places = places as usize;
        let padded = if digits.len() <= places {
            format!("{}{}", "0".repeat(places + 1 - digits.len()), digits)
        } else {
            digits
        };
        let (int_part, frac_part) = padded.split_at(padded.len() - places);
        let sign = if r.is_negative() { "-" } else { "" };
        return format!("{sign}{int_part}.{frac_part}");
    }
    format!("{}/{}", r.numer(), r.denom())
}
