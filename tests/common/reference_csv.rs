//! Reader for `tests/data/reference_states.csv`: six states per McPherson model with the outputs of
//! an independent derivation (docs/mcpherson.md#verification).

use std::path::Path;

/// One row of the reference table.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceRow {
    /// `mcpherson-paper` or `mcpherson-exact`.
    pub model: String,
    /// State `[zs, zu, zs_dot, zu_dot, zr, zr_dot]`.
    pub state: [f64; 6],
    /// `[zs_ddot, zu_ddot]`.
    pub accelerations: [f64; 2],
    /// `[yc, beta, theta, l, ytl]`.
    pub outputs: [f64; 5],
}

/// The column names, in file order.
pub const COLUMNS: [&str; 14] =
    ["model", "zs", "zu", "zs_dot", "zu_dot", "zr", "zr_dot", "zs_ddot", "zu_ddot", "yc", "beta", "theta", "l", "ytl"];

/// Parses the reference table from its text.
pub fn parse(text: &str) -> Vec<ReferenceRow> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().expect("a header line").split(',').collect();
    assert_eq!(header, COLUMNS, "unexpected reference_states.csv header");
    lines
        .map(|line| {
            let cells: Vec<&str> = line.split(',').collect();
            assert_eq!(cells.len(), COLUMNS.len(), "bad row: {line}");
            let v: Vec<f64> =
                cells[1..].iter().map(|c| c.trim().parse().unwrap_or_else(|e| panic!("{c}: {e}"))).collect();
            ReferenceRow {
                model: cells[0].to_string(),
                state: [v[0], v[1], v[2], v[3], v[4], v[5]],
                accelerations: [v[6], v[7]],
                outputs: [v[8], v[9], v[10], v[11], v[12]],
            }
        })
        .collect()
}

/// Loads `tests/data/reference_states.csv` of this package.
pub fn load() -> Vec<ReferenceRow> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference_states.csv");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    parse(&text)
}

/// The rows of one model.
pub fn rows_of(model: &str) -> Vec<ReferenceRow> {
    load().into_iter().filter(|r| r.model == model).collect()
}
