//! Units in CSV headers and on plot axes. A CSV column is headed `name [unit]` (`zs [m]`,
//! `zs_dot [m/s]`, `beta [rad]`, `motion_ratio [1]`), or `name` alone when its unit is not known; the
//! readers accept both. Plots show angles in degrees and say so on the axis.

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

/// The factor and unit a quantity in `unit` is plotted in: radians as degrees, everything else as it is.
pub fn plotted(unit: &str) -> (f64, &str) {
    if unit == "rad" { (180.0 / std::f64::consts::PI, "deg") } else { (1.0, unit) }
}

/// A unit as plots print it: `m/s²`, `kg·m²`.
pub fn pretty(unit: &str) -> String {
    unit.replace("^2", "²").replace("^3", "³").replace('*', "·")
}

/// An axis label: `what [unit]`, with the unit pretty-printed, or `what` alone when the unit is unknown.
pub fn axis(what: &str, unit: &str) -> String {
    if unit.is_empty() { what.to_string() } else { format!("{what} [{}]", pretty(unit)) }
}

/// A note for a figure that shows some quantities in other units than `source` has them (each pair
/// is a unit there and the unit plotted): `plotted in mm and deg; m and rad in the CSV`. `None` when
/// nothing is converted.
pub fn conversion_note<'a>(pairs: impl IntoIterator<Item = (&'a str, &'a str)>, source: &str) -> Option<String> {
    let mut converted: Vec<(&str, &str)> = Vec::new();
    for (from, to) in pairs {
        if from != to && !from.is_empty() && !converted.contains(&(from, to)) {
            converted.push((from, to));
        }
    }
    let list = |units: Vec<&str>| {
        let units: Vec<String> = units.into_iter().map(pretty).collect();
        match units.split_last() {
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
            None => String::new(),
        }
    };
    (!converted.is_empty()).then(|| {
        let (from, to): (Vec<&str>, Vec<&str>) = converted.into_iter().unzip();
        format!("plotted in {}; {} in {source}", list(to), list(from))
    })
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
        assert_eq!(plotted("rad").1, "deg");
        assert_eq!(plotted("m"), (1.0, "m"));
        assert_eq!(axis("Acceleration", "m/s^2"), "Acceleration [m/s²]");
        assert_eq!(axis("ic_y", ""), "ic_y");
    }

    #[test]
    fn conversions_are_noted_once_each() {
        let pairs = [("m", "mm"), ("rad", "deg"), ("m", "mm"), ("m/s^2", "m/s^2"), ("", "")];
        assert_eq!(conversion_note(pairs, "the CSV").unwrap(), "plotted in mm and deg; m and rad in the CSV");
        assert_eq!(conversion_note([("rad", "deg")], "the CSV").unwrap(), "plotted in deg; rad in the CSV");
        assert_eq!(conversion_note([("m", "m")], "the CSV"), None);
    }
}
