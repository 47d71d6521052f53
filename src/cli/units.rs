//! Units in CSV headers. A CSV column is headed `name [unit]` (`zs [m]`, `zs_dot [m/s]`, `beta [rad]`,
//! `motion_ratio [1]`), or `name` alone when its unit is not known; the readers accept both.

/// The header of a column: `name [unit]`, or `name` when the unit is empty.
pub fn header(name: &str, unit: &str) -> String {
    if unit.is_empty() { name.to_string() } else { format!("{name} [{unit}]") }
}

/// A header cell split into its name and its unit: `zs [m]` is `("zs", Some("m"))`, `zs` is
/// `("zs", None)`. Whitespace around either part is dropped.
pub fn split_header(cell: &str) -> (&str, Option<&str>) {
    let cell = cell.trim();
    if let Some(inner) = cell.strip_suffix(']')
        && let Some(i) = inner.rfind('[')
    {
        return (inner[..i].trim_end(), Some(inner[i + 1..].trim()));
    }
    (cell, None)
}

/// The unit of the `power`-th time derivative of a quantity in `unit`: `m` gives `m/s` and
/// `m/s^2`, a dimensionless `1` gives `1/s` and `1/s^2`, any other `U` gives `U/s` and `U/s^2`. An
/// unknown (empty) unit stays unknown.
pub fn per_second(unit: &str, power: u32) -> String {
    match (unit, power) {
        ("", _) => String::new(),
        (u, 0) => u.to_string(),
        (u, 1) => format!("{u}/s"),
        (u, p) => format!("{u}/s^{p}"),
    }
}

/// The unit of a ratio of quantities in `num` and `den`: `1` when they are the same, `num/den`
/// otherwise, unknown when either is.
pub fn ratio(num: &str, den: &str) -> String {
    match (num, den) {
        ("", _) | (_, "") => String::new(),
        (n, d) if n == d => "1".to_string(),
        (n, "1") => n.to_string(),
        (n, d) => format!("{n}/{d}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_carry_units_and_read_back() {
        assert_eq!(header("zs", "m"), "zs [m]");
        assert_eq!(header("status", ""), "status");
        assert_eq!(split_header("zs [m]"), ("zs", Some("m")));
        assert_eq!(split_header(" zs_ddot [m/s^2] "), ("zs_ddot", Some("m/s^2")));
        assert_eq!(split_header("zs"), ("zs", None));
        assert_eq!(split_header("zs:mcpherson-exact [m]"), ("zs:mcpherson-exact", Some("m")));
        assert_eq!(split_header("odd]"), ("odd]", None));
    }

    #[test]
    fn rates_and_ratios_of_units() {
        assert_eq!((per_second("m", 1), per_second("m", 2)), ("m/s".to_string(), "m/s^2".to_string()));
        assert_eq!((per_second("1", 1), per_second("1", 2)), ("1/s".to_string(), "1/s^2".to_string()));
        assert_eq!(per_second("rad", 1), "rad/s");
        assert_eq!(per_second("", 2), "");
        assert_eq!(ratio("m", "m"), "1");
        assert_eq!(ratio("N", "m"), "N/m");
        assert_eq!(ratio("m", ""), "");
    }
}
