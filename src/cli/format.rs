//! Number formatting and column tables: exact numbers for CSV files, short ones for messages.

use std::io::{self, Write};

use super::units;

/// Shortest decimal that reads back to the same `f64`, in plain notation for moderate magnitudes and
/// scientific notation otherwise (so 1e-20 does not become twenty zeros).
pub fn exact(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        // Also for -0.0, which a negated zero force produces and which reads as noise in a table.
        "0".to_string()
    } else if !v.is_finite() || (1e-5..1e15).contains(&a) {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}

/// `v` rounded to a decimal far below `spacing` (9 more digits), so that grid points such as
/// `-0.1 + 0.2 * 0.75` read `0.05`, not `0.05000000000000002`.
pub fn tidy(v: f64, spacing: f64) -> f64 {
    let decimals =
        if spacing > 0.0 && spacing.is_finite() { (9.0 - spacing.log10().floor()).clamp(0.0, 17.0) } else { 17.0 };
    let decimals = decimals as usize;
    format!("{v:.decimals$}").parse().unwrap_or(v)
}

/// Seven significant digits, for messages and labels.
pub fn short(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        return v.to_string();
    }
    if (1e-3..1e7).contains(&a) {
        let decimals = (6 - a.log10().floor() as i32).clamp(0, 9) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
    } else {
        let s = format!("{v:.6e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            _ => s,
        }
    }
}

/// `v` rounded to `digits` significant digits and printed as [`short`] does (`-612.9` for
/// -612.8713 and 4 digits), for labels.
pub fn rounded(v: f64, digits: usize) -> String {
    let r: f64 = format!("{v:.*e}", digits.saturating_sub(1)).parse().unwrap_or(v);
    short(r)
}

/// Named columns of equal length with their units, written as CSV with a header line of
/// `name [unit]` cells.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Column names.
    pub names: Vec<String>,
    /// The unit of each column (empty when unknown).
    pub units: Vec<String>,
    /// Column values, `columns[j][i]` is row `i` of column `j`.
    pub columns: Vec<Vec<f64>>,
}

impl Table {
    /// Appends a column of values in `unit` (empty when unknown).
    pub fn push(&mut self, name: impl Into<String>, unit: impl Into<String>, values: Vec<f64>) {
        debug_assert!(self.columns.first().is_none_or(|c| c.len() == values.len()));
        self.names.push(name.into());
        self.units.push(unit.into());
        self.columns.push(values);
    }

    /// The column called `name`.
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|j| &self.columns[j][..])
    }

    /// The unit of the column called `name` (empty when unknown or there is no such column).
    pub fn unit(&self, name: &str) -> &str {
        self.names.iter().position(|n| n == name).map_or("", |j| &self.units[j])
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Writes the table as CSV (header, then one line per row, [`exact`] numbers).
    pub fn write_csv(&self, w: impl Write) -> io::Result<()> {
        let mut w = io::BufWriter::new(w);
        let header: Vec<String> = self.names.iter().zip(&self.units).map(|(n, u)| units::header(n, u)).collect();
        writeln!(w, "{}", header.join(","))?;
        let mut line = String::new();
        for i in 0..self.rows() {
            line.clear();
            for (j, c) in self.columns.iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                line.push_str(&exact(c[i]));
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        w.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_numbers_read_back_and_short_ones_are_short() {
        for v in [0.0, 0.05, -1.0 / 3.0, 1e-20, 6.02e23, 123456.789, -7.5e-6, 1e15] {
            assert_eq!(exact(v).parse::<f64>().unwrap(), v, "{}", exact(v));
        }
        assert_eq!(exact(1e-20), "1e-20");
        assert_eq!(tidy(0.1 * 3.0, 0.1), 0.3);
        assert_eq!(tidy(-0.1 + 0.2 * 0.75, 0.05), 0.05);
        assert_eq!(tidy(15.01, 1e-3), 15.01);
        assert_eq!(exact(0.05), "0.05");
        assert_eq!(exact(-0.0), "0");
        assert_eq!(short(0.05), "0.05");
        assert_eq!(short(1.0 / 3.0), "0.3333333");
        assert_eq!(short(12.3), "12.3");
        assert_eq!(short(-2.5e-9), "-2.5e-9");
        assert_eq!(short(1.5e200), "1.5e200");
        assert_eq!(short(35.01), "35.01");
        assert_eq!(rounded(-612.8713734501415, 4), "-612.9");
        assert_eq!(rounded(158.14339124341413, 4), "158.1");
        assert_eq!(rounded(0.004508919, 3), "0.00451");
    }

    #[test]
    fn tables_are_csv_with_a_header() {
        let mut t = Table::default();
        t.push("t", "s", vec![0.0, 0.5]);
        t.push("zs", "m", vec![1e-20, -0.25]);
        t.push("n", "", vec![1.0, 2.0]);
        let mut out = Vec::new();
        t.write_csv(&mut out).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), "t [s],zs [m],n\n0,1e-20,1\n0.5,-0.25,2\n");
        assert_eq!(t.get("zs"), Some(&[1e-20, -0.25][..]));
        assert_eq!((t.unit("zs"), t.unit("n"), t.unit("x")), ("m", "", ""));
        assert_eq!(t.rows(), 2);
    }
}
