//! Unit strings of declarations (`N*s/m`, `kg*m^2`, `m/s^2`) as SI base units: the `<BaseUnit>` of an
//! FMI `<Unit>` definition.

/// The exponents of the SI base units (and the radian) of a unit, with its factor to them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseUnit {
    /// Exponents of kg, m, s, A, K, mol, cd, rad, in that order (the attribute order of FMI 2.0).
    pub exponents: [i32; 8],
    /// The value in base units of one of this unit (`0.001` for `mm`).
    pub factor: f64,
}

/// The attribute names of [`BaseUnit::exponents`], in order.
pub const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

impl BaseUnit {
    const ONE: BaseUnit = BaseUnit { exponents: [0; 8], factor: 1.0 };

    fn of_symbol(symbol: &str) -> Option<BaseUnit> {
        let e = |kg: i32, m: i32, s: i32, rest: [i32; 5], factor: f64| {
            let [a, k, mol, cd, rad] = rest;
            Some(BaseUnit { exponents: [kg, m, s, a, k, mol, cd, rad], factor })
        };
        let none = [0; 5];
        match symbol {
            "1" => Some(BaseUnit::ONE),
            "kg" => e(1, 0, 0, none, 1.0),
            "g" => e(1, 0, 0, none, 1e-3),
            "t" => e(1, 0, 0, none, 1e3),
            "m" => e(0, 1, 0, none, 1.0),
            "mm" => e(0, 1, 0, none, 1e-3),
            "cm" => e(0, 1, 0, none, 1e-2),
            "km" => e(0, 1, 0, none, 1e3),
            "s" => e(0, 0, 1, none, 1.0),
            "ms" => e(0, 0, 1, none, 1e-3),
            "min" => e(0, 0, 1, none, 60.0),
            "h" => e(0, 0, 1, none, 3600.0),
            "Hz" => e(0, 0, -1, none, 1.0),
            "N" => e(1, 1, -2, none, 1.0),
            "kN" => e(1, 1, -2, none, 1e3),
            "J" => e(1, 2, -2, none, 1.0),
            "W" => e(1, 2, -3, none, 1.0),
            "Pa" => e(1, -1, -2, none, 1.0),
            "A" => e(0, 0, 0, [1, 0, 0, 0, 0], 1.0),
            "V" => e(1, 2, -3, [-1, 0, 0, 0, 0], 1.0),
            "K" => e(0, 0, 0, [0, 1, 0, 0, 0], 1.0),
            "mol" => e(0, 0, 0, [0, 0, 1, 0, 0], 1.0),
            "cd" => e(0, 0, 0, [0, 0, 0, 1, 0], 1.0),
            "rad" => e(0, 0, 0, [0, 0, 0, 0, 1], 1.0),
            "deg" => e(0, 0, 0, [0, 0, 0, 0, 1], core::f64::consts::PI / 180.0),
            _ => None,
        }
    }

    fn pow(self, k: i32) -> BaseUnit {
        BaseUnit { exponents: self.exponents.map(|e| e * k), factor: self.factor.powi(k) }
    }

    fn times(self, other: BaseUnit) -> BaseUnit {
        let mut exponents = self.exponents;
        for (e, o) in exponents.iter_mut().zip(other.exponents) {
            *e += o;
        }
        BaseUnit { exponents, factor: self.factor * other.factor }
    }
}

/// The base units of a unit string: factors `symbol` or `symbol^k` (k an integer, possibly negative)
/// joined by `*` and `/` (each `/` divides by the factor right of it). `None` for a symbol it does not
/// know: the unit is then declared without base units.
pub fn parse(unit: &str) -> Option<BaseUnit> {
    let unit = unit.trim();
    if unit.is_empty() {
        return None;
    }
    let mut total = BaseUnit::ONE;
    let mut sign = 1;
    let mut rest = unit;
    loop {
        let end = rest.find(['*', '/']).unwrap_or(rest.len());
        let factor = rest[..end].trim();
        let (symbol, power) = match factor.split_once('^') {
            Some((s, k)) => (s.trim(), k.trim().parse::<i32>().ok().filter(|k| k.abs() <= 12)?),
            None => (factor, 1),
        };
        total = total.times(BaseUnit::of_symbol(symbol)?.pow(sign * power));
        if end == rest.len() {
            return Some(total);
        }
        sign = if rest.as_bytes()[end] == b'/' { -1 } else { 1 };
        rest = &rest[end + 1..];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exps(unit: &str) -> [i32; 8] {
        parse(unit).map(|b| b.exponents).unwrap_or([99; 8])
    }

    #[test]
    fn mechanical_units_reduce_to_kg_m_s() {
        assert_eq!(exps("N/m"), [1, 0, -2, 0, 0, 0, 0, 0]);
        assert_eq!(exps("N*s/m"), [1, 0, -1, 0, 0, 0, 0, 0]);
        assert_eq!(exps("kg*m^2"), [1, 2, 0, 0, 0, 0, 0, 0]);
        assert_eq!(exps("m/s^2"), [0, 1, -2, 0, 0, 0, 0, 0]);
        assert_eq!(exps("1/s"), [0, 0, -1, 0, 0, 0, 0, 0]);
        assert_eq!(exps("rad/s"), [0, 0, -1, 0, 0, 0, 0, 1]);
        assert_eq!(parse("mm").map(|b| b.factor), Some(1e-3));
    }

    #[test]
    fn unknown_symbols_and_malformed_powers_give_none() {
        assert_eq!(parse("furlong/fortnight"), None);
        assert_eq!(parse("m^x"), None);
        assert_eq!(parse(""), None);
        assert_eq!(parse("m/"), None);
    }
}
