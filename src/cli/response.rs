//! `mechgen response`: the quarter-car frequency responses from road displacement to body
//! acceleration, dynamic tyre load and suspension travel, from each model linearised about its static
//! equilibrium; a CSV of gains and phases and the three-panel transmissibility plot, several models
//! overlaid.

use std::path::PathBuf;

use mechgen::analysis::{self, Linear, QuarterCar, QuarterCarResponse};
use mechgen::registry::{self, DynModel};

use super::CliError;
use super::format::{Table, short};
use super::limits::MAX_SWEEP_POINTS;
use super::output::{self, Outputs};
use super::plot::{self, Figure, PALETTE, Panel, Series};
use super::simulate::apply_params;
use super::units;

/// Arguments of `mechgen response`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Each model is linearised about its static equilibrium (road at rest at 0) through its \
                        exact Jacobians. Body acceleration is zs'' / zr, dynamic tyre load kt (zr - zu) + bt \
                        (zr' - zu') per unit zr (the tyre's parameters kt and bt or ct), suspension travel \
                        (zu - zs) / zr; phases are leads over the road in degrees. The outputs are written \
                        whole, both or neither.")]
pub struct Args {
    /// Model to analyse (repeatable: several models are overlaid), see `mechgen models`.
    #[arg(long = "model", value_name = "NAME", required = true)]
    pub models: Vec<String>,
    /// Set a parameter of every model that has it (repeatable), e.g. --param ks=30000.
    #[arg(long = "param", short = 'p', value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Lowest frequency (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 0.1)]
    pub from: f64,
    /// Highest frequency (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 30.0)]
    pub to: f64,
    /// Number of frequencies, evenly spaced on a log axis, both ends included.
    #[arg(long, value_name = "N", default_value_t = 400)]
    pub points: usize,
    /// Where to write the responses (CSV: frequency, then gain and phase of each response of each model).
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: PathBuf,
    /// Also draw the three-panel transmissibility plot (.png or .svg).
    #[arg(long, value_name = "OUT.png|OUT.svg")]
    pub plot: Option<PathBuf>,
}

/// The three responses: column name, plot label, unit of the gain.
pub const RESPONSES: [(&str, &str, &str); 3] = [
    ("body_acceleration", "body acceleration / road", "(m/s^2)/m"),
    ("tyre_load", "dynamic tyre load / road", "N/m"),
    ("suspension_travel", "suspension travel / road", "m/m"),
];

/// Runs `mechgen response`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let (lo, hi) = (args.from, args.to);
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi) {
        return Err(CliError::Input(format!(
            "--from {} --to {}: the band must be positive and finite with --from below --to",
            short(lo),
            short(hi)
        )));
    }
    if args.points < 2 || args.points > MAX_SWEEP_POINTS {
        return Err(CliError::Input(format!("--points must be between 2 and {MAX_SWEEP_POINTS}, got {}", args.points)));
    }
    if let Some(p) = &args.plot {
        plot::PlotFormat::of(p)?;
    }
    let mut models: Vec<Box<dyn DynModel>> = Vec::new();
    for name in &args.models {
        if models.iter().any(|m| m.info().name == name) {
            return Err(CliError::Input(format!("--model {name} is given twice")));
        }
        let mut model = registry::find(name).map_err(CliError::input)?;
        apply_shared_params(model.as_mut(), &args.params)?;
        models.push(model);
    }
    unknown_params(&models, &args.params)?;
    let freqs = analysis::log_frequencies(lo, hi, args.points);
    let mut curves = Vec::new();
    for model in &models {
        curves.push(responses(model.as_ref(), &freqs)?);
    }
    let mut outputs = Outputs::new();
    let mut csv = outputs.create("-o", &args.output)?;
    let mut plot_out = args.plot.as_deref().map(|p| outputs.create("--plot", p)).transpose()?;
    let names: Vec<&str> = models.iter().map(|m| m.info().name).collect();
    let table = response_table(&names, &freqs, &curves);
    csv.write_with(|f| table.write_csv(f))?;
    if let Some(out) = &mut plot_out {
        plot::save(&response_figure(&names, &freqs, &curves), out)?;
    }
    let mut written = vec![csv.path().display().to_string()];
    written.extend(plot_out.iter().map(|o| o.path().display().to_string()));
    output::commit_all(std::iter::once(csv).chain(plot_out))?;
    super::say(&format!(
        "{}: {} frequencies from {} to {} Hz; wrote {}",
        names.join(", "),
        args.points,
        short(lo),
        short(hi),
        written.join(", ")
    ));
    Ok(())
}

/// Sets each `--param` on the models that have it.
fn apply_shared_params(model: &mut dyn DynModel, params: &[String]) -> Result<(), CliError> {
    let has = |p: &String| p.split_once('=').is_none_or(|(name, _)| model.info().param_index(name.trim()).is_some());
    let mine: Vec<String> = params.iter().filter(|p| has(p)).cloned().collect();
    apply_params(model, &mine)
}

/// A `--param` that no model has is an error (a typo would otherwise be ignored).
fn unknown_params(models: &[Box<dyn DynModel>], params: &[String]) -> Result<(), CliError> {
    for p in params {
        let Some((name, _)) = p.split_once('=') else { continue };
        let name = name.trim();
        if !models.iter().any(|m| m.info().param_index(name).is_some()) {
            let names: Vec<&str> = models.iter().map(|m| m.info().name).collect();
            return Err(CliError::Input(format!("--param {name}: no parameter of that name in {}", names.join(", "))));
        }
    }
    Ok(())
}

/// The responses of one model at `freqs` (Hz), linearised about its equilibrium with the road at 0.
pub fn responses(model: &dyn DynModel, freqs: &[f64]) -> Result<Vec<QuarterCarResponse>, CliError> {
    let name = model.info().name;
    let fail = |e: analysis::AnalysisError| CliError::Numerical(format!("{name}: {e}"));
    let car = QuarterCar::of(model).map_err(|e| CliError::Input(e.to_string()))?;
    let mut u = vec![0.0; model.info().inputs.len()];
    u[car.zr] = 0.0;
    let n = model.info().coordinates.len();
    let eq = analysis::equilibrium(model, &u, &vec![0.0; n]).map_err(fail)?;
    let linear: Linear = analysis::linearise(model, &eq).map_err(fail)?;
    freqs
        .iter()
        .map(|&f| {
            car.response(&linear, f).ok_or_else(|| {
                CliError::Numerical(format!("{name}: an undamped resonance at {} Hz; move the band", short(f)))
            })
        })
        .collect()
}

/// The value of response `k` of `r`.
fn value(r: &QuarterCarResponse, k: usize) -> nalgebra::Complex<f64> {
    match k {
        0 => r.body_acceleration,
        1 => r.tyre_load,
        _ => r.suspension_travel,
    }
}

/// The CSV: `frequency [Hz]`, then per model `MODEL:RESPONSE [unit]` (gain) and `MODEL:RESPONSE_phase
/// [deg]`.
fn response_table(names: &[&str], freqs: &[f64], curves: &[Vec<QuarterCarResponse>]) -> Table {
    let mut t = Table::default();
    t.push("frequency", "Hz", freqs.to_vec());
    for (name, curve) in names.iter().zip(curves) {
        for (k, (column, _, unit)) in RESPONSES.iter().enumerate() {
            t.push(format!("{name}:{column}"), *unit, curve.iter().map(|r| value(r, k).norm()).collect());
            t.push(
                format!("{name}:{column}_phase"),
                "deg",
                curve.iter().map(|r| value(r, k).arg().to_degrees()).collect(),
            );
        }
    }
    t
}

/// The transmissibility plot: one panel per response, gains against frequency on log axes.
fn response_figure(names: &[&str], freqs: &[f64], curves: &[Vec<QuarterCarResponse>]) -> Figure {
    let mut figure = Figure::new("Frequency response to road displacement (linearised)", 1, (900, 330), Vec::new());
    for (k, (_, label, unit)) in RESPONSES.iter().enumerate() {
        let mut panel = Panel::new(units::axis("Frequency", "Hz"), units::axis(label, unit));
        (panel.log_x, panel.log_y) = (true, true);
        for (i, (name, curve)) in names.iter().zip(curves).enumerate() {
            let gains: Vec<f64> = curve.iter().map(|r| value(r, k).norm()).collect();
            panel.series.push(Series::line(*name, freqs.to_vec(), gains, PALETTE[i % PALETTE.len()]));
        }
        figure.panels.push(panel);
    }
    figure
}
