//! `mechgen models`: one line per registered model (name, coordinates, inputs, number of outputs,
//! description), and with `--params` its parameters with units and defaults.

use mechgen::registry;

use super::CliError;
use super::format::short;

/// Arguments of `mechgen models`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Also list each model's outputs and parameters (name, default, unit, description).
    #[arg(long)]
    pub params: bool,
}

/// Runs `mechgen models`.
pub fn run(args: &Args) -> Result<(), CliError> {
    // A closed pipe (`mechgen models | head -1`) is not an error of ours; a full disk is.
    super::print_all(&listing(args.params))
}

/// The text `mechgen models` prints.
pub fn listing(params: bool) -> String {
    let models = registry::models();
    let rows: Vec<[String; 5]> = models
        .iter()
        .map(|m| {
            let i = m.info;
            [
                m.name().to_string(),
                format!("coordinates: {}", i.coordinates.join(", ")),
                format!("inputs: {}", i.inputs.join(", ")),
                format!("outputs: {}", i.outputs.len()),
                m.description.to_string(),
            ]
        })
        .collect();
    let mut widths = [0usize; 4];
    for r in &rows {
        for (w, cell) in widths.iter_mut().zip(r) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut text = String::new();
    for (r, m) in rows.iter().zip(&models) {
        let [name, coords, inputs, outputs, description] = r;
        let [w0, w1, w2, w3] = widths;
        text.push_str(&format!("{name:<w0$}  {coords:<w1$}  {inputs:<w2$}  {outputs:<w3$}  {description}\n"));
        if params {
            text.push_str(&format!("    outputs: {}\n", m.info.outputs.join(", ")));
            for p in m.info.parameters {
                let unit = if p.unit.is_empty() { String::new() } else { format!(" {}", p.unit) };
                text.push_str(&format!("    --param {}={}{unit}  {}\n", p.name, short(p.default), p.doc));
            }
        }
    }
    text
}
