//! `mechgen modes`: the static equilibrium of a model with its inputs at rest, the model linearised
//! there through its exact Jacobians, and each mode's natural frequency, damping ratio and shape, as a
//! table or as JSON.

use mechgen::analysis::{self, Equilibrium, Mode};
use mechgen::registry::{self, DynModel};

use super::CliError;
use super::format::short as g;
use super::simulate::apply_params;

/// Arguments of `mechgen modes`.
#[derive(Debug, clap::Args)]
#[command(after_help = "The equilibrium is found by Newton's method on the accelerations with every velocity \
                        zero and the inputs held at --at (0 unless given), from the design position; the \
                        modes are the eigenvalues of the linearised state matrix. A real eigenvalue is an \
                        overdamped (non-oscillating) motion: its damping ratio is 1 or more.")]
pub struct Args {
    /// Model to analyse (see `mechgen models`).
    #[arg(long, value_name = "NAME")]
    pub model: String,
    /// Set a model parameter (repeatable), e.g. --param ks=30000.
    #[arg(long = "param", short = 'p', value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Hold an input at a value (repeatable or comma-separated), e.g. --at zr=0.02.
    #[arg(long = "at", value_name = "INPUT=VALUE", allow_hyphen_values = true, value_delimiter = ',')]
    pub at: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `mechgen modes`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let mut model = registry::find(&args.model).map_err(CliError::input)?;
    apply_params(model.as_mut(), &args.params)?;
    let u = held_inputs(model.as_ref(), &args.at)?;
    let (eq, modes) = analyse(model.as_ref(), &u)?;
    let text = if args.json { json(model.as_ref(), &eq, &modes) } else { table(model.as_ref(), &eq, &modes) };
    super::print_all(&text)
}

/// The input values of `--at NAME=VALUE`, every other input 0.
pub fn held_inputs(model: &dyn DynModel, at: &[String]) -> Result<Vec<f64>, CliError> {
    let info = model.info();
    let mut u = vec![0.0; info.inputs.len()];
    let mut seen = Vec::new();
    for item in at {
        let Some((name, value)) = item.split_once('=') else {
            return Err(CliError::Input(format!("--at `{item}` is not of the form input=value")));
        };
        let (name, value) = (name.trim(), value.trim());
        let Some(i) = info.inputs.iter().position(|x| *x == name) else {
            let inputs = if info.inputs.is_empty() { "none".to_string() } else { info.inputs.join(", ") };
            return Err(CliError::Input(format!(
                "--at: model `{}` has no input `{name}` (inputs: {inputs})",
                info.name
            )));
        };
        if seen.contains(&i) {
            return Err(CliError::Input(format!("--at: input `{name}` is given twice")));
        }
        seen.push(i);
        let v: f64 = value.parse().map_err(|_| CliError::Input(format!("--at {name}: `{value}` is not a number")))?;
        if !v.is_finite() {
            return Err(CliError::Input(format!("--at {name}: the value must be finite, got {value}")));
        }
        u[i] = v;
    }
    Ok(u)
}

/// The equilibrium and the modes of a model with its inputs held at `u`.
pub fn analyse(model: &dyn DynModel, u: &[f64]) -> Result<(Equilibrium, Vec<Mode>), CliError> {
    let name = model.info().name;
    let fail = |e: analysis::AnalysisError| CliError::Numerical(format!("{name}: {e}"));
    let n = model.info().coordinates.len();
    let eq = analysis::equilibrium(model, u, &vec![0.0; n]).map_err(fail)?;
    let linear = analysis::linearise(model, &eq).map_err(fail)?;
    let modes = linear.modes().map_err(fail)?;
    Ok((eq, modes))
}

fn unit_of(units: &[&str], i: usize) -> String {
    units.get(i).filter(|u| !u.is_empty()).map_or(String::new(), |u| format!(" {u}"))
}

/// The equilibrium as `zs = 1.2e-5 m, zu = ...`.
fn equilibrium_line(model: &dyn DynModel, eq: &Equilibrium) -> String {
    let info = model.info();
    let held: Vec<String> = info
        .inputs
        .iter()
        .zip(&eq.u)
        .enumerate()
        .map(|(i, (n, v))| format!("{n} = {}{}", g(*v), unit_of(info.input_units, i)))
        .collect();
    let coords: Vec<String> = info
        .coordinates
        .iter()
        .zip(&eq.q)
        .enumerate()
        .map(|(i, (n, v))| format!("{n} = {}{}", g(*v), unit_of(info.coordinate_units, i)))
        .collect();
    let held = if held.is_empty() { String::new() } else { format!(" with {}", held.join(", ")) };
    format!(
        "{}{held}: static equilibrium {} ({} Newton step{}, accelerations left {:.1e})",
        info.name,
        coords.join(", "),
        eq.iterations,
        if eq.iterations == 1 { "" } else { "s" },
        eq.residual
    )
}

/// The modes as a table.
fn table(model: &dyn DynModel, eq: &Equilibrium, modes: &[Mode]) -> String {
    let coords = model.info().coordinates;
    let mut out = equilibrium_line(model, eq);
    out.push('\n');
    let header = ["mode", "dominant", "natural [Hz]", "damping ratio", "damped [Hz]", "shape (amplitude, phase)"];
    let mut rows: Vec<[String; 6]> = Vec::new();
    for (k, m) in modes.iter().enumerate() {
        let shape: Vec<String> = coords
            .iter()
            .zip(&m.shape)
            .map(|(c, v)| format!("{c} {:.3} {:+.1}°", v.norm(), v.arg().to_degrees()))
            .collect();
        rows.push([
            (k + 1).to_string(),
            coords.get(m.dominant()).map_or(String::new(), |c| c.to_string()),
            format!("{:.4}", m.natural_frequency_hz()),
            format!("{:.4}", m.damping_ratio()),
            if m.oscillatory { format!("{:.4}", m.damped_frequency_hz()) } else { "overdamped".to_string() },
            shape.join(", "),
        ]);
    }
    let mut widths = header.map(str::len);
    for r in &rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: [&str; 6]| {
        let mut s = String::new();
        for (i, (c, w)) in cells.iter().zip(widths).enumerate() {
            let pad = w - c.chars().count();
            if i == 5 {
                s.push_str(c);
            } else if i >= 2 {
                s.push_str(&format!("{}{c}  ", " ".repeat(pad)));
            } else {
                s.push_str(&format!("{c}{}  ", " ".repeat(pad)));
            }
        }
        s.trim_end().to_string() + "\n"
    };
    out.push_str(&line(header));
    for r in &rows {
        out.push_str(&line([&r[0], &r[1], &r[2], &r[3], &r[4], &r[5]]));
    }
    out
}

/// The modes as JSON.
fn json(model: &dyn DynModel, eq: &Equilibrium, modes: &[Mode]) -> String {
    use serde_json::{Map, Value, json};
    let info = model.info();
    let named = |names: &[&str], values: &[f64]| -> Map<String, Value> {
        names.iter().zip(values).map(|(n, v)| (n.to_string(), json!(v))).collect()
    };
    let modes: Vec<Value> = modes
        .iter()
        .map(|m| {
            let shape: Map<String, Value> = info
                .coordinates
                .iter()
                .zip(&m.shape)
                .map(|(c, v)| {
                    (
                        c.to_string(),
                        json!({"amplitude": v.norm(), "phase_deg": v.arg().to_degrees(), "re": v.re, "im": v.im}),
                    )
                })
                .collect();
            json!({
                "natural_frequency_hz": m.natural_frequency_hz(),
                "damping_ratio": m.damping_ratio(),
                "damped_frequency_hz": m.damped_frequency_hz(),
                "oscillatory": m.oscillatory,
                "eigenvalue": {"re": m.eigenvalue.re, "im": m.eigenvalue.im},
                "dominant": info.coordinates.get(m.dominant()),
                "shape": shape,
            })
        })
        .collect();
    let value = json!({
        "model": info.name,
        "inputs": named(info.inputs, &eq.u),
        "equilibrium": named(info.coordinates, &eq.q),
        "newton_steps": eq.iterations,
        "residual": eq.residual,
        "modes": modes,
    });
    serde_json::to_string_pretty(&value).unwrap_or_default() + "\n"
}
