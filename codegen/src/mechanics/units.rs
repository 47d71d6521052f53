//! Units and dimensions: unit strings (`"N*s/m"`, `"kg*m^2"`, `"rad"`, `"1"`) parsed into dimensions
//! over the seven SI base quantities, and dimensions written back as unit strings. mechgen computes in
//! coherent SI units, so prefixed or non-SI units (`mm`, `g`, `deg`, `km/h`) are refused rather than
//! converted.

use std::fmt;

/// The base quantities, in order: length, mass, time, current, temperature, amount, luminous intensity.
const BASE: [&str; 7] = ["m", "kg", "s", "A", "K", "mol", "cd"];

/// The order in which units are written: mass first (`kg*m^2/s^2`).
pub(super) const SHOWN: [usize; 7] = [1, 0, 2, 3, 4, 5, 6];

/// A dimension: the exponents of the base quantities, doubled (so `m^(1/2)` is representable).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Dim(pub [i32; 7]);

impl Dim {
    /// Dimensionless.
    pub const ONE: Dim = Dim([0; 7]);
    /// Length (m).
    pub const LENGTH: Dim = Dim([2, 0, 0, 0, 0, 0, 0]);
    /// Time (s).
    pub const TIME: Dim = Dim([0, 0, 2, 0, 0, 0, 0]);
    /// Mass (kg).
    pub const MASS: Dim = Dim([0, 2, 0, 0, 0, 0, 0]);
    /// Moment of inertia (kg*m^2).
    pub const INERTIA: Dim = Dim([4, 2, 0, 0, 0, 0, 0]);
    /// Energy (J = kg*m^2/s^2).
    pub const ENERGY: Dim = Dim([4, 2, -4, 0, 0, 0, 0]);
    /// Power (W = J/s).
    pub const POWER: Dim = Dim([4, 2, -6, 0, 0, 0, 0]);

    /// The dimension to the power `p/q` (`None` when an exponent would not be a multiple of 1/2).
    pub fn pow(self, p: i64, q: i64) -> Option<Dim> {
        let mut out = [0; 7];
        for (o, &e) in out.iter_mut().zip(&self.0) {
            let num = i64::from(e).checked_mul(p)?;
            if num % q != 0 {
                return None;
            }
            *o = i32::try_from(num / q).ok()?;
        }
        Some(Dim(out))
    }
}

impl std::ops::Mul for Dim {
    type Output = Dim;
    fn mul(self, o: Dim) -> Dim {
        Dim(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl std::ops::Div for Dim {
    type Output = Dim;
    fn div(self, o: Dim) -> Dim {
        Dim(std::array::from_fn(|i| self.0[i] - o.0[i]))
    }
}

/// Named derived units, tried when writing a dimension (the first match wins).
const NAMED: [(&str, Dim); 8] = [
    ("J", Dim::ENERGY),
    ("W", Dim::POWER),
    ("N", Dim([2, 2, -4, 0, 0, 0, 0])),
    ("N/m", Dim([0, 2, -4, 0, 0, 0, 0])),
    ("N*s/m", Dim([0, 2, -2, 0, 0, 0, 0])),
    ("Pa", Dim([-2, 2, -4, 0, 0, 0, 0])),
    ("kg*m^2", Dim::INERTIA),
    ("1", Dim::ONE),
];

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some((name, _)) = NAMED.iter().find(|(_, d)| d == self) {
            return f.write_str(name);
        }
        let part = |positive: bool| -> Vec<String> {
            SHOWN
                .iter()
                .map(|&i| (BASE[i], self.0[i]))
                .filter(|(_, e)| if positive { *e > 0 } else { *e < 0 })
                .map(|(b, e)| {
                    let e = e.abs();
                    match (e % 2, e / 2) {
                        (0, 1) => b.to_string(),
                        (0, k) => format!("{b}^{k}"),
                        _ => format!("{b}^({e}/2)"),
                    }
                })
                .collect()
        };
        let (num, den) = (part(true), part(false));
        let num = if num.is_empty() { "1".to_string() } else { num.join("*") };
        match den.len() {
            0 => f.write_str(&num),
            1 => write!(f, "{num}/{}", den[0]),
            _ => write!(f, "{num}/({})", den.join("*")),
        }
    }
}

/// Why a unit string is not a unit.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum UnitError {
    /// A symbol that is no SI unit.
    #[error(
        "unknown unit `{symbol}` in \"{text}\" (units are SI symbols such as m, kg, s, N, J, W, Pa, rad, combined with `*`, `/` and `^`: \"N*s/m\", \"kg*m^2\", \"1\")"
    )]
    Unknown {
        /// The symbol.
        symbol: String,
        /// The whole string.
        text: String,
    },
    /// A prefixed or non-SI unit, which mechgen does not convert.
    #[error(
        "`{symbol}` in \"{text}\" is not a coherent SI unit: mechgen computes in SI units without converting, so declare `{si}` and give the value in it"
    )]
    NotCoherent {
        /// The symbol.
        symbol: String,
        /// Its coherent counterpart.
        si: &'static str,
        /// The whole string.
        text: String,
    },
    /// A malformed string (an operator without a unit, a bad exponent).
    #[error("malformed unit \"{0}\" (write SI symbols combined with `*`, `/` and `^`: \"N*s/m\", \"kg*m^2\", \"1\")")]
    Malformed(String),
}

/// The dimension of a unit symbol, or the error for it.
fn symbol(s: &str, text: &str) -> Result<Dim, UnitError> {
    let d = |m: i32, kg: i32, sec: i32| Dim([2 * m, 2 * kg, 2 * sec, 0, 0, 0, 0]);
    Ok(match s {
        "m" => d(1, 0, 0),
        "kg" => d(0, 1, 0),
        "s" => d(0, 0, 1),
        "A" => Dim([0, 0, 0, 2, 0, 0, 0]),
        "K" => Dim([0, 0, 0, 0, 2, 0, 0]),
        "mol" => Dim([0, 0, 0, 0, 0, 2, 0]),
        "cd" => Dim([0, 0, 0, 0, 0, 0, 2]),
        "N" => d(1, 1, -2),
        "J" => d(2, 1, -2),
        "W" => d(2, 1, -3),
        "Pa" => d(-1, 1, -2),
        "Hz" => d(0, 0, -1),
        "rad" | "sr" | "1" => Dim::ONE,
        "C" => Dim([0, 0, 2, 2, 0, 0, 0]),
        "V" => Dim([4, 2, -6, -2, 0, 0, 0]),
        _ => {
            let si = match s {
                "mm" | "cm" | "km" | "um" | "in" | "ft" => "m",
                "g" | "mg" | "t" | "lb" => "kg",
                "ms" | "min" | "h" => "s",
                "deg" | "degree" | "degrees" | "rev" => "rad",
                "kN" | "mN" | "lbf" => "N",
                "kJ" => "J",
                "kW" => "W",
                "kPa" | "MPa" | "bar" => "Pa",
                _ => return Err(UnitError::Unknown { symbol: s.to_string(), text: text.to_string() }),
            };
            return Err(UnitError::NotCoherent { symbol: s.to_string(), si, text: text.to_string() });
        }
    })
}

/// The dimension of a unit string: factors `SYMBOL[^EXP]` joined by `*` (or `.`, or a space), each `/`
/// dividing by the factor after it; `EXP` is an integer, possibly negative, or `(p/q)` with `q` 1 or 2.
pub fn parse_unit(text: &str) -> Result<Dim, UnitError> {
    let bad = || UnitError::Malformed(text.to_string());
    let t = text.trim();
    if t.is_empty() {
        return Err(bad());
    }
    let mut dim = Dim::ONE;
    let mut chars = t.chars().peekable();
    let mut divide = false;
    let mut expect_factor = true;
    while let Some(&c) = chars.peek() {
        if c.is_whitespace() || c == '*' || c == '.' || c == '/' {
            chars.next();
            if c.is_whitespace() {
                continue;
            }
            if expect_factor {
                return Err(bad());
            }
            divide = c == '/';
            expect_factor = true;
            continue;
        }
        let mut name = String::new();
        if c.is_ascii_digit() {
            while let Some(&d) = chars.peek().filter(|d| d.is_ascii_digit()) {
                name.push(d);
                chars.next();
            }
            if name != "1" {
                return Err(bad());
            }
        } else if c.is_ascii_alphabetic() {
            while let Some(&l) = chars.peek().filter(|l| l.is_ascii_alphabetic()) {
                name.push(l);
                chars.next();
            }
        } else {
            return Err(bad());
        }
        let base = symbol(&name, text)?;
        let (p, q) = exponent(&mut chars).ok_or_else(bad)?;
        let factor = base.pow(p, q).ok_or_else(bad)?;
        dim = if divide { dim / factor } else { dim * factor };
        divide = false;
        expect_factor = false;
    }
    if expect_factor {
        return Err(bad());
    }
    Ok(dim)
}

/// An optional `^EXP` (`^2`, `^-1`, `^(1/2)`) as `(p, q)`; `(1, 1)` when absent.
fn exponent(chars: &mut std::iter::Peekable<std::str::Chars<'_>>) -> Option<(i64, i64)> {
    if chars.peek() != Some(&'^') {
        return Some((1, 1));
    }
    chars.next();
    let paren = chars.peek() == Some(&'(');
    if paren {
        chars.next();
    }
    let mut text = String::new();
    while let Some(&c) = chars.peek() {
        if c.is_ascii_digit() || c == '-' || (paren && c == '/') {
            text.push(c);
            chars.next();
        } else {
            break;
        }
    }
    if paren && chars.next() != Some(')') {
        return None;
    }
    let (p, q) = match text.split_once('/') {
        Some((p, q)) => (p.parse().ok()?, q.parse().ok()?),
        None => (text.parse().ok()?, 1),
    };
    (q == 1 || q == 2).then_some((p, q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_parse_into_dimensions_and_print_back() {
        for (text, shown) in [
            ("N*s/m", "N*s/m"),
            ("kg*m^2", "kg*m^2"),
            ("kg m^2", "kg*m^2"),
            ("N/m", "N/m"),
            ("m/s^2", "m/s^2"),
            ("rad", "1"),
            ("1", "1"),
            ("1/s", "1/s"),
            ("J", "J"),
            ("N*m", "J"),
            ("W", "W"),
            ("kg*m/s^2", "N"),
            ("m^(1/2)", "m^(1/2)"),
            ("kg/m/s", "kg/(m*s)"),
            ("Hz", "1/s"),
        ] {
            assert_eq!(parse_unit(text).map(|d| d.to_string()), Ok(shown.to_string()), "{text}");
        }
    }

    #[test]
    fn malformed_and_non_si_units_are_refused() {
        assert!(matches!(parse_unit("N per meter"), Err(UnitError::Unknown { symbol, .. }) if symbol == "per"));
        assert!(matches!(parse_unit("mm"), Err(UnitError::NotCoherent { si: "m", .. })));
        assert!(matches!(parse_unit("deg"), Err(UnitError::NotCoherent { si: "rad", .. })));
        for bad in ["", "*m", "m*", "m^", "m^x", "m^(1/3)", "kg//m", "m)"] {
            assert!(parse_unit(bad).is_err(), "{bad:?}");
        }
    }
}
