//! `mechgen eval (--model NAME | --mech FILE.mech) --states IN.csv [-o OUT.csv]`: accelerations,
//! dependent coordinates and outputs at given states, at full precision.

use std::io::Write as _;
use std::path::PathBuf;

use super::CliError;
use super::files;
use super::format::exact;
use super::generate::{mech_error, read_mech};
use super::limits::MAX_STATES_BYTES;
use super::output::{self, Output, Outputs};
use super::units::{self, per_second};
use mechgen::codegen::{ACC, DEP, OUT};
use mechgen::runtime::Status;

/// Arguments of `mechgen eval`.
#[derive(Debug, clap::Args)]
#[command(group = clap::ArgGroup::new("source").required(true).args(["model", "mech"]))]
pub struct Args {
    /// A shipped model (see `mechgen models`).
    #[arg(long)]
    pub model: Option<String>,
    /// A declaration, evaluated through the interpreter without compiling it (at most 1 MiB).
    #[arg(long)]
    pub mech: Option<PathBuf>,
    /// CSV whose header names the coordinates, their velocities and the inputs with their derivatives,
    /// in any order (`zs,zu,zs_dot,zu_dot,zr,zr_dot`, or with units as `simulate` writes them:
    /// `zs [m],zs_dot [m/s]`); a regular file or a pipe of at most 16 MiB.
    #[arg(long)]
    pub states: PathBuf,
    /// Parameter overrides, `name=value`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Where to write the result (standard output when absent).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Results (accelerations, dependents, outputs) of one state `[q, q_dot, u, u_dot]`, and the status of
/// the functions that computed them.
type Evaluator = Box<dyn Fn(&[f64]) -> (Vec<f64>, Status)>;

/// A column: its name and its unit (empty when unknown).
type Column = (String, String);

/// What one evaluation needs to know about a model: its columns.
struct Columns {
    coords: Vec<Column>,
    inputs: Vec<Column>,
    results: Vec<Column>,
}

impl Columns {
    /// The columns a states file must have, with their units: coordinates, their velocities, inputs
    /// and their derivatives.
    fn needed(&self) -> Vec<Column> {
        let mut needed = self.coords.clone();
        needed.extend(self.coords.iter().map(|(c, u)| (format!("{c}_dot"), per_second(u, 1))));
        needed.extend(self.inputs.iter().cloned());
        needed.extend(self.inputs.iter().map(|(i, u)| (format!("{i}_dot"), per_second(u, 1))));
        needed
    }
}

/// Names with units, the units of the same length or shorter (missing ones unknown).
fn with_units(names: &[&str], units: &[&str]) -> Vec<Column> {
    names.iter().enumerate().map(|(j, n)| (n.to_string(), units.get(j).copied().unwrap_or("").to_string())).collect()
}

fn parse_param(text: &str) -> Result<(String, f64), CliError> {
    let (name, value) =
        text.split_once('=').ok_or_else(|| CliError::input(format!("--param `{text}`: expected NAME=VALUE")))?;
    let v: f64 =
        value.trim().parse().map_err(|_| CliError::input(format!("--param `{text}`: `{value}` is not a number")))?;
    if !v.is_finite() {
        return Err(CliError::input(format!("--param `{text}`: the value must be finite")));
    }
    Ok((name.trim().to_string(), v))
}

/// Reads the states: one row per state, the columns found by name. A header cell is `name` or
/// `name [unit]`; a unit given must be the model's.
fn read_states(path: &std::path::Path, cols: &Columns) -> Result<(Vec<Column>, Vec<Vec<f64>>), CliError> {
    let text = files::read_input(path, MAX_STATES_BYTES, "states files")?;
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<(String, Option<String>)> = reader
        .headers()
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?
        .iter()
        .map(|cell| {
            let (name, unit) = units::split_header(cell);
            (name.to_string(), unit.map(str::to_string))
        })
        .collect();
    let needed = cols.needed();
    let mut index = Vec::with_capacity(needed.len());
    for (n, unit) in &needed {
        // Two columns of one name would leave which one is meant to chance.
        if header.iter().filter(|h| h.0 == *n).count() > 1 {
            return Err(CliError::input(format!("{}: column `{n}` appears more than once", path.display())));
        }
        match header.iter().position(|h| h.0 == *n) {
            Some(i) => {
                if let Some(given) = &header[i].1
                    && !unit.is_empty()
                    && given != unit
                {
                    return Err(CliError::input(format!(
                        "{}: column `{n} [{given}]` is in the wrong unit: the model takes {n} in {unit}",
                        path.display()
                    )));
                }
                index.push(i);
            }
            None => {
                let names: Vec<&str> = needed.iter().map(|(n, _)| n.as_str()).collect();
                return Err(CliError::input(format!(
                    "{}: missing column `{n}` (needed: {})",
                    path.display(),
                    names.join(",")
                )));
            }
        }
    }
    let mut rows = Vec::new();
    for (line, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        let mut row = Vec::with_capacity(index.len());
        for (&i, (name, _)) in index.iter().zip(&needed) {
            let cell = rec.get(i).unwrap_or("");
            let v: f64 = cell.parse().map_err(|_| {
                CliError::input(format!(
                    "{}: row {}: `{cell}` in column `{name}` is not a number",
                    path.display(),
                    line + 2
                ))
            })?;
            if !v.is_finite() {
                return Err(CliError::input(format!(
                    "{}: row {}: column `{name}` is not finite",
                    path.display(),
                    line + 2
                )));
            }
            row.push(v);
        }
        rows.push(row);
    }
    Ok((needed, rows))
}

/// Runs `mechgen eval`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let mut outputs = Outputs::new();
    outputs.input(format!("--states {}", args.states.display()), &args.states);
    if let Some(mech) = &args.mech {
        outputs.input(format!("--mech {}", mech.display()), mech);
    }
    let out = args.output.as_deref().map(|p| outputs.create("-o", p)).transpose()?;
    let overrides: Vec<(String, f64)> = args.params.iter().map(|p| parse_param(p)).collect::<Result<_, _>>()?;
    let (cols, eval): (Columns, Evaluator) = match (&args.model, &args.mech) {
        (Some(name), _) => {
            let mut model = mechgen::registry::find(name).map_err(CliError::input)?;
            for (n, v) in &overrides {
                model.set_param(n, *v).map_err(CliError::input)?;
            }
            let info = model.info();
            let n = info.coordinates.len();
            let m = info.inputs.len();
            let k = info.outputs.len();
            let deps = model.dependent_names();
            let nd = deps.len();
            // A dependent with an output of the same name is the output's column.
            let shown: Vec<usize> = (0..nd).filter(|&i| !info.outputs.contains(&deps[i])).collect();
            let coords = with_units(info.coordinates, info.coordinate_units);
            let mut results: Vec<Column> =
                coords.iter().map(|(c, u)| (format!("{c}_ddot"), per_second(u, 2))).collect();
            // The runtime gives no units for dependents.
            results.extend(shown.iter().map(|&i| (deps[i].to_string(), String::new())));
            results.extend(with_units(info.outputs, info.output_units));
            let cols = Columns { coords, inputs: with_units(info.inputs, info.input_units), results };
            let f = move |s: &[f64]| -> (Vec<f64>, Status) {
                let (q, rest) = s.split_at(n);
                let (qd, rest) = rest.split_at(n);
                let (u, ud) = rest.split_at(m);
                let mut qdd = vec![0.0; n];
                let st = model.accelerations(0.0, q, qd, u, ud, &mut qdd);
                let mut dep = vec![0.0; nd];
                let st1 = model.dependents(0.0, q, qd, u, ud, &mut dep);
                let mut out = vec![0.0; k];
                let st2 = model.outputs(0.0, q, qd, u, ud, &mut out);
                qdd.extend(shown.iter().map(|&i| dep[i]));
                qdd.extend(out);
                (qdd, st.union(st1).union(st2))
            };
            (cols, Box::new(f))
        }
        (None, Some(path)) => {
            let text = read_mech(path)?;
            let compiled = mechgen::codegen::compile_file(&text, &path.display().to_string()).map_err(mech_error)?;
            let mech = &compiled.mechanism;
            let mut params: Vec<f64> = mech.params.iter().map(|p| p.default).collect();
            for (n, v) in &overrides {
                let i = mech.params.iter().position(|p| &p.name == n).ok_or_else(|| {
                    let known: Vec<&str> = mech.params.iter().map(|p| p.name.as_str()).collect();
                    CliError::input(format!("unknown parameter `{n}` (parameters: {})", known.join(", ")))
                })?;
                let p = &mech.params[i];
                if !p.range.contains(*v) {
                    return Err(CliError::input(format!("parameter `{n}` = {v} is outside its range {}", p.range)));
                }
                params[i] = *v;
            }
            let name = |s| mech.pool.symbol(s).name.clone();
            // Units as the emitted solver's `ModelInfo` has them: declared, else inferred.
            let dims = &compiled.derivation.dimensions;
            let inferred = |d: &Option<mechgen::codegen::Dim>| d.map_or_else(String::new, |d| d.to_string());
            let coords: Vec<Column> =
                mech.coords.iter().zip(&dims.coordinates).map(|(&s, d)| (name(s), inferred(d))).collect();
            let inputs: Vec<Column> =
                mech.inputs.iter().zip(&dims.inputs).map(|(&s, d)| (name(s), inferred(d))).collect();
            let mut results: Vec<Column> =
                coords.iter().map(|(c, u)| (format!("{c}_ddot"), per_second(u, 2))).collect();
            let outputs: Vec<Column> = compiled
                .derivation
                .outputs
                .iter()
                .zip(mech.outputs.iter().zip(&dims.outputs))
                .map(|((o, _), (decl, d))| {
                    (o.clone(), if decl.unit.is_empty() { inferred(d) } else { decl.unit.clone() })
                })
                .collect();
            let shown: Vec<String> = compiled
                .derivation
                .dependents
                .iter()
                .map(|&(d, _)| name(d))
                .filter(|d| !outputs.iter().any(|(o, _)| o == d))
                .collect();
            results.extend(shown.iter().map(|d| (d.clone(), String::new())));
            results.extend(outputs.iter().cloned());
            let mut keys: Vec<String> = coords.iter().map(|(c, _)| format!("acc:{c}")).collect();
            keys.extend(shown.iter().map(|d| format!("dep:{d}")));
            keys.extend(compiled.derivation.outputs.iter().map(|(o, _)| format!("out:{o}")));
            let (n, m) = (coords.len(), inputs.len());
            let groupings = compiled.groupings_of(&params);
            let cols = Columns { coords, inputs, results };
            let f = move |s: &[f64]| -> (Vec<f64>, Status) {
                let (q, rest) = s.split_at(n);
                let (qd, rest) = rest.split_at(n);
                let (u, ud) = rest.split_at(m);
                let vals = compiled.eval(&params, &groupings, 0.0, q, qd, u, ud);
                // The checks of `rhs`, `dependents` and `outputs` together, as the emitted solver reports them.
                let checks = compiled.checks(&vals, &[ACC, DEP, OUT]);
                let mut status = Status::OK;
                for (failed, bit) in [
                    (checks.singular, Status::SINGULAR),
                    (checks.non_finite, Status::NON_FINITE),
                    (checks.out_of_domain, Status::OUT_OF_DOMAIN),
                ] {
                    if failed {
                        status = status.union(bit);
                    }
                }
                let values = keys.iter().map(|k| vals.iter().find(|(n, _)| n == k).map_or(f64::NAN, |v| v.1)).collect();
                (values, status)
            };
            (cols, Box::new(f))
        }
        (None, None) => return Err(CliError::input("give --model NAME or --mech FILE.mech")),
    };
    let (names, rows) = read_states(&args.states, &cols)?;
    let mut text = String::new();
    let header: Vec<String> = names.iter().chain(&cols.results).map(|(n, u)| units::header(n, u)).collect();
    text.push_str(&header.join(","));
    text.push_str(",status\n");
    let mut failed: Vec<(usize, Status)> = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let (res, status) = eval(row);
        let cells: Vec<String> = row.iter().chain(res.iter()).map(|&v| exact(v)).collect();
        text.push_str(&cells.join(","));
        text.push(',');
        text.push_str(status_cell(status));
        text.push('\n');
        if !status.is_ok() {
            failed.push((i, status));
        }
    }
    write_text(out, &text)?;
    match failed.first() {
        None => Ok(()),
        Some(&(first, status)) => Err(CliError::Numerical(format!(
            "{} of {} states are not ok (the status column says why); the first is row {} ({}): {}",
            failed.len(),
            rows.len(),
            first + 2,
            status_cell(status),
            status.name()
        ))),
    }
}

/// The `status` column: `ok`, or the failures joined by `+` (`out_of_domain+singular`).
fn status_cell(status: Status) -> &'static str {
    let flags = (
        status.contains(Status::OUT_OF_DOMAIN),
        status.contains(Status::SINGULAR),
        status.contains(Status::NON_FINITE),
    );
    match flags {
        (false, false, false) if status.is_ok() => "ok",
        (false, false, false) => "unknown",
        (true, false, false) => "out_of_domain",
        (false, true, false) => "singular",
        (false, false, true) => "non_finite",
        (true, true, false) => "out_of_domain+singular",
        (true, false, true) => "out_of_domain+non_finite",
        (false, true, true) => "singular+non_finite",
        (true, true, true) => "out_of_domain+singular+non_finite",
    }
}

/// Writes the result whole (to the output file, or to standard output).
fn write_text(out: Option<Output>, text: &str) -> Result<(), CliError> {
    match out {
        Some(mut out) => {
            out.write_with(|f| f.write_all(text.as_bytes()))?;
            output::commit_all([out])
        }
        None => super::print_all(text),
    }
}
