//! `mechgen sweep`: the kinematic sweep of a model. The chassis is held at zs = 0, every velocity and
//! the road input are zero, and the wheel travel zu runs over a range; every output is recorded, plus
//! the motion ratio dl/dzu by central differences when the model has a strut deflection `l`.

use std::path::PathBuf;

use mechgen::registry::DynModel;

use super::CliError;
use super::format::{Table, rounded, short, tidy};
use super::limits::MAX_SWEEP_POINTS;
use super::output::{self, Outputs};
use super::plot::{self, Figure, PALETTE, Panel, Series};
use super::simulate::{apply_params, describe};
use super::units::{self, ratio};

/// Arguments of `mechgen sweep`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Limits: at most 1000000 points (--n). The outputs are written whole once the sweep \
                        is complete, both or neither; SIGINT and SIGTERM remove them (exit status 130 and 143).")]
pub struct Args {
    /// The model: `--model NAME` (see `mechgen models`) or `--mech FILE.mech`.
    #[command(flatten)]
    pub source: super::source::ModelSource,
    /// Wheel travel range LO:HI (m).
    #[arg(long, value_name = "LO:HI", default_value = "-0.1:0.1", allow_hyphen_values = true)]
    pub zu: String,
    /// Number of points (at least 3, at most 1000000), LO and HI included.
    #[arg(long, value_name = "N", default_value_t = 201)]
    pub n: usize,
    /// Set a model parameter (repeatable), e.g. --param ks=30000.
    #[arg(long = "param", short = 'p', value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Where to write the sweep (CSV: zu, then every output, then motion_ratio by differences of `l` unless the model declares it; headers `name [unit]`).
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: PathBuf,
    /// Also plot every column against the wheel travel (.png or .svg).
    #[arg(long, value_name = "OUT.png|OUT.svg")]
    pub plot: Option<PathBuf>,
}

/// Runs `mechgen sweep`.
pub fn run(args: &Args) -> Result<(), CliError> {
    super::say(&execute(args)?);
    Ok(())
}

/// Runs `mechgen sweep` without printing: writes the outputs and returns the line the command prints
/// (what the Python bindings call).
pub fn execute(args: &Args) -> Result<String, CliError> {
    let mut model = args.source.entry()?.instantiate();
    apply_params(model.as_mut(), &args.params)?;
    let (lo, hi) = parse_range(&args.zu)?;
    if args.n < 3 {
        return Err(CliError::Input(format!("--n must be at least 3, got {}", args.n)));
    }
    if args.n > MAX_SWEEP_POINTS {
        return Err(CliError::Input(format!(
            "--n {} is more than the limit of {MAX_SWEEP_POINTS} points per sweep",
            args.n
        )));
    }
    if let Some(p) = &args.plot {
        plot::PlotFormat::of(p)?;
    }
    let mut outputs = Outputs::new();
    let mut csv = outputs.create("-o", &args.output)?;
    let mut plot_out = args.plot.as_deref().map(|p| outputs.create("--plot", p)).transpose()?;
    let table = kinematic_sweep(model.as_ref(), lo, hi, args.n)?;
    csv.write_with(|f| table.write_csv(f))?;
    if let Some(out) = &mut plot_out {
        plot::save(&sweep_figure(model.info().name, &table), out)?;
    }
    let mut written = vec![csv.path().display().to_string()];
    written.extend(plot_out.iter().map(|o| o.path().display().to_string()));
    output::commit_all(std::iter::once(csv).chain(plot_out))?;
    Ok(format!(
        "{}: {} points, zu from {} to {} m; wrote {}",
        model.info().name,
        args.n,
        short(lo),
        short(hi),
        written.join(", ")
    ))
}

/// Parses `LO:HI` (finite, LO < HI).
pub fn parse_range(text: &str) -> Result<(f64, f64), CliError> {
    let bad = || CliError::Input(format!("--zu `{text}` is not a range LO:HI with LO < HI (e.g. -0.1:0.1)"));
    let (a, b) = text.split_once(':').ok_or_else(bad)?;
    let lo: f64 = a.trim().parse().map_err(|_| bad())?;
    let hi: f64 = b.trim().parse().map_err(|_| bad())?;
    if lo.is_finite() && hi.is_finite() && lo < hi { Ok((lo, hi)) } else { Err(bad()) }
}

/// The outputs of `model` at `n` wheel travels from `lo` to `hi`, with zs = 0 and everything else zero.
pub fn kinematic_sweep(model: &dyn DynModel, lo: f64, hi: f64, n: usize) -> Result<Table, CliError> {
    let info = model.info();
    let Some(iu) = info.coordinates.iter().position(|c| *c == "zu") else {
        return Err(CliError::Input(format!(
            "model `{}` has no wheel-travel coordinate `zu` (coordinates: {})",
            info.name,
            info.coordinates.join(", ")
        )));
    };
    let nq = info.coordinates.len();
    let nu = info.inputs.len();
    let step = (hi - lo) / (n - 1) as f64;
    let zu: Vec<f64> = (0..n).map(|i| if i + 1 == n { hi } else { tidy(lo + step * i as f64, step) }).collect();
    let mut columns = vec![Vec::with_capacity(n); info.outputs.len()];
    let (mut q, qd, u, ud) = (vec![0.0; nq], vec![0.0; nq], vec![0.0; nu], vec![0.0; nu]);
    let mut out = vec![0.0; info.outputs.len()];
    for &z in &zu {
        q[iu] = z;
        let status = model.outputs(0.0, &q, &qd, &u, &ud, &mut out);
        if !status.is_ok() {
            return Err(CliError::Numerical(format!(
                "{}: the outputs failed at zu = {} m ({})",
                info.name,
                short(z),
                status.name()
            )));
        }
        for (c, v) in columns.iter_mut().zip(&out) {
            c.push(*v);
        }
    }
    let mut table = Table::default();
    let zu_unit = info.coordinate_units.get(iu).copied().unwrap_or("");
    table.push("zu", zu_unit, zu.clone());
    for (j, (name, c)) in info.outputs.iter().zip(columns).enumerate() {
        table.push(*name, info.output_units.get(j).copied().unwrap_or(""), c);
    }
    // A model that declares its own (exact) motion ratio keeps it; otherwise central differences of l.
    if let (Some(l), None) = (table.get("l"), table.get("motion_ratio")) {
        let (values, unit) = (derivative(&zu, l), ratio(table.unit("l"), zu_unit));
        table.push("motion_ratio", unit, values);
    }
    Ok(table)
}

/// dy/dx on a grid: central differences inside, second-order one-sided ones at the ends.
pub fn derivative(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return vec![f64::NAN; n];
    }
    let mut d = Vec::with_capacity(n);
    // Three-point one-sided formula on a possibly uneven grid (exact for quadratics).
    let one_sided = |i0: usize, i1: usize, i2: usize| {
        let (h1, h2) = (x[i1] - x[i0], x[i2] - x[i0]);
        let (d1, d2) = ((y[i1] - y[i0]) / h1, (y[i2] - y[i0]) / h2);
        (d1 * h2 - d2 * h1) / (h2 - h1)
    };
    d.push(one_sided(0, 1, 2));
    for i in 1..n - 1 {
        d.push((y[i + 1] - y[i - 1]) / (x[i + 1] - x[i - 1]));
    }
    d.push(one_sided(n - 1, n - 2, n - 3));
    d
}

/// One panel per column against the wheel travel, angles in degrees. Constant columns are left out and
/// their values noted under the title; a column that goes to infinity inside the range gets a robust
/// vertical range with its off-scale points marked.
fn sweep_figure(model: &str, table: &Table) -> Figure {
    let zu = table.get("zu").unwrap_or(&[]).to_vec();
    let x_label = units::axis("Wheel travel zu", table.unit("zu"));
    let mut panels = Vec::new();
    let mut constants = Vec::new();
    for (j, (name, values)) in table.names.iter().zip(&table.columns).enumerate().skip(1) {
        let (factor, unit) = units::plotted(&table.units[j]);
        if let Some(v) = plot::constant_value(values) {
            let unit = if unit == "1" { String::new() } else { units::pretty(unit) };
            constants.push(format!("{name} = {} {unit}", rounded(v * factor, 4)).trim_end().to_string());
            continue;
        }
        let y: Vec<f64> = values.iter().map(|v| v * factor).collect();
        let mut panel = Panel::new(x_label.clone(), units::axis(name, unit));
        panel.title = Some(match describe(name) {
            Some(d) => format!("{name}: {d}"),
            None => name.clone(),
        });
        let mut s = Series::line(name.clone(), zu.clone(), y, PALETTE[panels.len() % PALETTE.len()]);
        s.label = None;
        panel.series.push(s);
        if panel.clip_far_tails(unit) > 0 {
            panel.title = panel.title.map(|t| format!("{t} (axis clipped)"));
        }
        panels.push(panel);
    }
    // Rows of three, or of four where three would leave one panel alone in the last row.
    let columns = match panels.len() {
        0..=3 => panels.len(),
        4 => 2,
        n if n % 3 == 1 => 4,
        _ => 3,
    };
    let mut figure = Figure::new(
        format!("{model}: kinematic sweep (zs = 0, velocities and road at zero)"),
        columns,
        (560, 380),
        panels,
    );
    let shown = table.units.iter().map(|u| (u.as_str(), units::plotted(u).1));
    figure.notes.extend(units::conversion_note(shown, "the CSV"));
    if !constants.is_empty() {
        figure.notes.push(format!("constant over the sweep, not drawn: {}", constants.join(", ")));
    }
    figure
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_are_exact_for_quadratics_and_ranges_parse() {
        let x: Vec<f64> = (0..7).map(|i| -0.1 + 0.2 * i as f64 / 6.0).collect();
        let y: Vec<f64> = x.iter().map(|v| 3.0 * v * v - 2.0 * v + 1.0).collect();
        for (xi, di) in x.iter().zip(derivative(&x, &y)) {
            assert!((di - (6.0 * xi - 2.0)).abs() < 1e-12, "{xi}: {di}");
        }
        assert_eq!(parse_range("-0.1:0.1").unwrap(), (-0.1, 0.1));
        assert!(parse_range("0.1:-0.1").is_err());
        assert!(parse_range("0.1").is_err());
        assert!(parse_range("nan:1").is_err());
    }

    #[test]
    fn the_sweep_figure_leaves_out_constants_and_clips_the_instant_centre() {
        let exact = mechgen::registry::find("mcpherson-exact").unwrap();
        let table = kinematic_sweep(exact.as_ref(), -0.1, 0.1, 201).unwrap();
        let figure = sweep_figure("mcpherson-exact", &table);
        let title = |p: &Panel| p.title.clone().unwrap_or_default();
        assert!(!figure.panels.iter().any(|p| title(p).starts_with("kinetic_energy")));
        assert_eq!(
            figure.notes,
            ["plotted in deg; rad in the CSV", "constant over the sweep, not drawn: kinetic_energy = 0 J"]
        );
        assert_eq!(figure.panels.len(), table.names.len() - 2, "every column but zu and the constant one");
        assert!(figure.panels.iter().all(|p| p.y_label.ends_with(']')), "every vertical axis has a unit");
        for name in ["ic_y", "ic_z"] {
            let p = figure.panels.iter().find(|p| title(p).starts_with(name)).unwrap();
            assert!(title(p).ends_with("(axis clipped)"), "{}", title(p));
            let (lo, hi) = p.y_range.unwrap();
            let column = table.get(name).unwrap();
            let inside = column.iter().filter(|v| (lo..=hi).contains(*v)).count();
            assert!(hi - lo < 50.0 && inside > 180, "{name}: ({lo}, {hi}), {inside} of 201 inside");
        }
        let beta = figure.panels.iter().find(|p| title(p).starts_with("beta")).unwrap();
        assert_eq!(beta.y_label, "beta [deg]");
        assert!(beta.y_range.is_none(), "a smooth curve keeps its whole range");
    }

    #[test]
    fn the_quarter_car_sweep_has_its_outputs_and_no_motion_ratio() {
        let car = mechgen::registry::find("quarter-car-linear").unwrap();
        let t = kinematic_sweep(car.as_ref(), -0.1, 0.1, 5).unwrap();
        assert_eq!(t.names, ["zu", "suspension_deflection", "tyre_deflection", "tyre_force"]);
        assert_eq!(t.get("zu").unwrap(), &[-0.1, -0.05, 0.0, 0.05, 0.1]);
        assert_eq!(t.get("tyre_deflection").unwrap()[1], -0.05);
        assert_eq!(t.get("suspension_deflection").unwrap()[4], -0.1);
    }
}
