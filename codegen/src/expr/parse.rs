//! The parser of expression text (`1/2*ms*zs_dot^2 + ks*(zs - zu)^2`), with byte-positioned errors.
//!
//! Grammar, loosest first: `a + b`, `a - b`; `a * b`, `a / b`; unary `-a`, `+a`; `a ^ b` (right
//! associative, the exponent must evaluate to an exact number); numbers (decimal literals such as
//! `0.4279` or `1.5e-3` are exact rationals), names, calls `f(a, ...)` and parentheses. Functions:
//! `sin`, `cos`, `tan`, `exp`, `ln`, `sqrt`, `atan2`, and the partial derivative `d(e, x)`.

use std::fmt;
use std::ops::Range;

use num_bigint::BigInt;

use super::{ExprId, Func, Pool, Rational, SymbolId, SymbolKind};
use crate::expr::AlgebraError;

/// What went wrong while parsing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParseErrorKind {
    /// A character that starts no token.
    UnexpectedChar(char),
    /// The text ended where more was expected.
    UnexpectedEnd,
    /// A token that does not fit the grammar here.
    UnexpectedToken(String),
    /// A malformed number.
    BadNumber(String),
    /// A call of a function that does not exist.
    UnknownFunction(String),
    /// A call with the wrong number of arguments.
    WrongArity {
        /// The function.
        name: String,
        /// Arguments it takes.
        expected: usize,
        /// Arguments given.
        found: usize,
    },
    /// A name the resolver does not know.
    UnknownSymbol(String),
    /// An exponent that is not an exact number.
    NonConstantExponent,
    /// An exponent that is a power of a number too large to fold exactly.
    ExponentTooLarge,
    /// The variable of `d(e, x)` is not a symbol.
    NotASymbol,
    /// An algebra failure while building the expression (division by an exact zero, ...).
    Algebra(AlgebraError),
    /// Parentheses, calls, signs or powers nested deeper than [`MAX_DEPTH`].
    TooDeep,
}

/// How deeply an expression may nest (parentheses, calls, unary signs, powers): the parser recurses
/// once per level, so the limit bounds its stack.
pub const MAX_DEPTH: usize = 256;

/// A parse error and the byte range of the text it concerns.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// What went wrong.
    pub kind: ParseErrorKind,
    /// Byte range in the parsed text.
    pub span: Range<usize>,
}

impl fmt::Display for ParseErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParseErrorKind::UnexpectedChar(c) => write!(f, "unexpected character `{c}`"),
            ParseErrorKind::UnexpectedEnd => write!(f, "unexpected end of expression"),
            ParseErrorKind::UnexpectedToken(t) => write!(f, "unexpected `{t}`"),
            ParseErrorKind::BadNumber(t) => write!(f, "malformed number `{t}`"),
            ParseErrorKind::UnknownFunction(n) => {
                write!(f, "unknown function `{n}` (known: sin, cos, tan, exp, ln, sqrt, atan2, d)")
            }
            ParseErrorKind::WrongArity { name, expected, found } => {
                write!(f, "`{name}` takes {expected} argument(s), found {found}")
            }
            ParseErrorKind::UnknownSymbol(n) => write!(f, "undeclared symbol `{n}`"),
            ParseErrorKind::NonConstantExponent => write!(f, "exponent must be an exact number"),
            ParseErrorKind::ExponentTooLarge => write!(
                f,
                "the exponent is a power too large to compute exactly (more than {} bits); write a smaller exponent",
                super::canon::MAX_FOLDED_BITS
            ),
            ParseErrorKind::NotASymbol => write!(f, "the second argument of `d(e, x)` must be a symbol"),
            ParseErrorKind::Algebra(e) => write!(f, "{e}"),
            ParseErrorKind::TooDeep => write!(f, "the expression is nested more than {MAX_DEPTH} levels deep"),
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at byte {}: {}", self.span.start, self.kind)
    }
}

impl std::error::Error for ParseError {}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(Rational),
    Ident(String),
    Op(char),
}

struct Lexer<'a> {
    text: &'a str,
    toks: Vec<(Tok, Range<usize>)>,
}

fn lex(text: &str) -> Result<Vec<(Tok, Range<usize>)>, ParseError> {
    let mut lx = Lexer { text, toks: Vec::new() };
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || (c == b'.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                let mut j = i + 1;
                if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
                    j += 1;
                }
                if j < bytes.len() && bytes[j].is_ascii_digit() {
                    while j < bytes.len() && bytes[j].is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                }
            }
            let s = &lx.text[start..i];
            let r = parse_decimal(s)
                .ok_or_else(|| ParseError { kind: ParseErrorKind::BadNumber(s.to_string()), span: start..i })?;
            lx.toks.push((Tok::Num(r), start..i));
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            lx.toks.push((Tok::Ident(lx.text[start..i].to_string()), start..i));
        } else if b"+-*/^(),".contains(&c) {
            lx.toks.push((Tok::Op(c as char), i..i + 1));
            i += 1;
        } else {
            let ch = lx.text[i..].chars().next().unwrap_or('?');
            return Err(ParseError { kind: ParseErrorKind::UnexpectedChar(ch), span: i..i + ch.len_utf8() });
        }
    }
    Ok(lx.toks)
}

/// Parses a decimal literal (`12`, `0.4279`, `1.5e-3`) into an exact rational.
pub fn parse_decimal(s: &str) -> Option<Rational> {
    let (mantissa, exp) = match s.find(['e', 'E']) {
        Some(k) => (&s[..k], s[k + 1..].parse::<i32>().ok()?),
        None => (s, 0),
    };
    let (int_part, frac_part) = match mantissa.split_once('.') {
        Some((a, b)) => (a, b),
        None => (mantissa, ""),
    };
    if (int_part.is_empty() && frac_part.is_empty())
        || !int_part.bytes().all(|b| b.is_ascii_digit())
        || !frac_part.bytes().all(|b| b.is_ascii_digit())
        || exp.unsigned_abs() > 4000
    {
        return None;
    }
    let digits: BigInt = format!("{int_part}{frac_part}0").parse::<BigInt>().ok()? / BigInt::from(10);
    let scale = exp - frac_part.len() as i32;
    let ten = BigInt::from(10);
    Some(if scale >= 0 {
        Rational::from_integer(digits * num_traits::pow(ten, scale as usize))
    } else {
        Rational::new(digits, num_traits::pow(ten, scale.unsigned_abs() as usize))
    })
}

/// Resolves names to symbols while parsing.
pub type Resolver<'r> = dyn FnMut(&mut Pool, &str) -> Option<SymbolId> + 'r;

struct Parser<'p, 'r> {
    pool: &'p mut Pool,
    toks: Vec<(Tok, Range<usize>)>,
    pos: usize,
    end: usize,
    resolve: &'p mut Resolver<'r>,
    /// The current nesting depth (levels of `unary`, through which every recursion passes).
    depth: usize,
}

impl Pool {
    /// Parses `text`, declaring every unknown name as a parameter. Meant for tests and quick use.
    pub fn parse(&mut self, text: &str) -> Result<ExprId, ParseError> {
        self.parse_with(text, &mut |pool, name| match pool.lookup(name) {
            Some(s) => Some(s),
            None => pool.declare(name, SymbolKind::Parameter).ok(),
        })
    }

    /// Parses `text`, resolving names with `resolve`; a name it rejects is an `UnknownSymbol` error.
    pub fn parse_with(&mut self, text: &str, resolve: &mut Resolver<'_>) -> Result<ExprId, ParseError> {
        let toks = lex(text)?;
        let mut p = Parser { pool: self, toks, pos: 0, end: text.len(), resolve, depth: 0 };
        let e = p.expr()?;
        if let Some((t, span)) = p.toks.get(p.pos) {
            return Err(ParseError { kind: ParseErrorKind::UnexpectedToken(tok_text(t)), span: span.clone() });
        }
        Ok(e)
    }
}

fn tok_text(t: &Tok) -> String {
    match t {
        Tok::Num(r) => super::display::format_rational(r),
        Tok::Ident(s) => s.clone(),
        Tok::Op(c) => c.to_string(),
    }
}

impl Parser<'_, '_> {
    fn peek_op(&self) -> Option<char> {
        match self.toks.get(self.pos) {
            Some((Tok::Op(c), _)) => Some(*c),
            _ => None,
        }
    }

    fn here(&self) -> Range<usize> {
        self.toks.get(self.pos).map_or(self.end..self.end, |(_, s)| s.clone())
    }

    fn alg<T>(&self, r: Result<T, AlgebraError>, span: Range<usize>) -> Result<T, ParseError> {
        r.map_err(|e| ParseError { kind: ParseErrorKind::Algebra(e), span })
    }

    fn expr(&mut self) -> Result<ExprId, ParseError> {
        // The terms are summed once at the end: adding them one by one would canonicalise a growing
        // sum at every `+` (quadratic in the number of terms, as in an energy of many springs).
        let mut terms = vec![self.term()?];
        while let Some(op @ ('+' | '-')) = self.peek_op() {
            self.pos += 1;
            let rhs = self.term()?;
            terms.push(if op == '+' { rhs } else { self.pool.neg(rhs) });
        }
        Ok(match terms.as_slice() {
            [one] => *one,
            _ => self.pool.add(&terms),
        })
    }

    fn term(&mut self) -> Result<ExprId, ParseError> {
        let mut acc = self.unary()?;
        while let Some(op @ ('*' | '/')) = self.peek_op() {
            self.pos += 1;
            let start = self.here().start;
            let rhs = self.unary()?;
            let span = start..self.toks.get(self.pos.saturating_sub(1)).map_or(self.end, |t| t.1.end);
            acc = if op == '*' {
                self.pool.mul2(acc, rhs)
            } else {
                let r = self.pool.div(acc, rhs);
                self.alg(r, span)?
            };
        }
        Ok(acc)
    }

    fn unary(&mut self) -> Result<ExprId, ParseError> {
        if self.depth >= MAX_DEPTH {
            return Err(ParseError { kind: ParseErrorKind::TooDeep, span: self.here() });
        }
        self.depth += 1;
        let e = self.unary_inner();
        self.depth -= 1;
        e
    }

    fn unary_inner(&mut self) -> Result<ExprId, ParseError> {
        match self.peek_op() {
            Some('-') => {
                self.pos += 1;
                let a = self.unary()?;
                Ok(self.pool.neg(a))
            }
            Some('+') => {
                self.pos += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<ExprId, ParseError> {
        let base = self.primary()?;
        if self.peek_op() == Some('^') {
            self.pos += 1;
            let start = self.here().start;
            let exp = self.unary()?;
            let span = start..self.toks.get(self.pos.saturating_sub(1)).map_or(self.end, |t| t.1.end);
            let Some(e) = self.pool.as_num(exp).cloned() else {
                let kind = if self.pool.free_symbols(exp).is_empty() {
                    ParseErrorKind::ExponentTooLarge
                } else {
                    ParseErrorKind::NonConstantExponent
                };
                return Err(ParseError { kind, span });
            };
            let r = self.pool.pow(base, &e);
            return self.alg(r, span);
        }
        Ok(base)
    }

    fn primary(&mut self) -> Result<ExprId, ParseError> {
        let Some((tok, span)) = self.toks.get(self.pos).cloned() else {
            return Err(ParseError { kind: ParseErrorKind::UnexpectedEnd, span: self.end..self.end });
        };
        self.pos += 1;
        match tok {
            Tok::Num(r) => Ok(self.pool.num(r)),
            Tok::Op('(') => {
                let e = self.expr()?;
                self.expect(')')?;
                Ok(e)
            }
            Tok::Ident(name) => {
                if self.peek_op() == Some('(') {
                    self.pos += 1;
                    let args = self.args()?;
                    let full = span.start..self.toks.get(self.pos - 1).map_or(self.end, |t| t.1.end);
                    return self.call(&name, span, full, &args);
                }
                match (self.resolve)(self.pool, &name) {
                    Some(s) => Ok(self.pool.sym(s)),
                    None => Err(ParseError { kind: ParseErrorKind::UnknownSymbol(name), span }),
                }
            }
            Tok::Op(c) => Err(ParseError { kind: ParseErrorKind::UnexpectedToken(c.to_string()), span }),
        }
    }

    fn args(&mut self) -> Result<Vec<ExprId>, ParseError> {
        let mut args = Vec::new();
        if self.peek_op() == Some(')') {
            self.pos += 1;
            return Ok(args);
        }
        loop {
            args.push(self.expr()?);
            match self.peek_op() {
                Some(',') => self.pos += 1,
                Some(')') => {
                    self.pos += 1;
                    return Ok(args);
                }
                _ => return self.unexpected(),
            }
        }
    }

    fn call(
        &mut self,
        name: &str,
        span: Range<usize>,
        full: Range<usize>,
        args: &[ExprId],
    ) -> Result<ExprId, ParseError> {
        let arity = |expected: usize| -> Result<(), ParseError> {
            if args.len() == expected {
                Ok(())
            } else {
                Err(ParseError {
                    kind: ParseErrorKind::WrongArity { name: name.to_string(), expected, found: args.len() },
                    span: full.clone(),
                })
            }
        };
        match name {
            "d" => {
                arity(2)?;
                let Some(x) = self.pool.as_sym(args[1]) else {
                    return Err(ParseError { kind: ParseErrorKind::NotASymbol, span: full });
                };
                if self.pool.deferred.is_some() {
                    let k = self.pool.deferred.as_ref().map_or(0, Vec::len);
                    let name = format!("__d{k}");
                    let declared = self.pool.declare(&name, SymbolKind::Intermediate);
                    let s = self.alg(declared, full.clone())?;
                    if let Some(list) = self.pool.deferred.as_mut() {
                        list.push((s, args[0], x));
                    }
                    return Ok(self.pool.sym(s));
                }
                let r = self.pool.diff(args[0], x);
                self.alg(r, full)
            }
            "sqrt" => {
                arity(1)?;
                let r = self.pool.pow(args[0], &super::ratio(1, 2));
                self.alg(r, full)
            }
            "atan2" => {
                arity(2)?;
                Ok(self.pool.atan2(args[0], args[1]))
            }
            _ => match Func::from_name(name) {
                Some(f) => {
                    arity(1)?;
                    let r = self.pool.call(f, args[0]);
                    self.alg(r, full)
                }
                None => Err(ParseError { kind: ParseErrorKind::UnknownFunction(name.to_string()), span }),
            },
        }
    }

    fn expect(&mut self, c: char) -> Result<(), ParseError> {
        if self.peek_op() == Some(c) {
            self.pos += 1;
            Ok(())
        } else {
            self.unexpected()
        }
    }

    fn unexpected<T>(&self) -> Result<T, ParseError> {
        match self.toks.get(self.pos) {
            Some((t, span)) => {
                Err(ParseError { kind: ParseErrorKind::UnexpectedToken(tok_text(t)), span: span.clone() })
            }
            None => Err(ParseError { kind: ParseErrorKind::UnexpectedEnd, span: self.end..self.end }),
        }
    }
}
