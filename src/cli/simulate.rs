//! `mechgen simulate`: integrates a registered model driven by road specs and writes the run as CSV,
//! with an optional plot (PNG or SVG) and a JSON summary of its step-response metrics.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::ValueEnum;
use mechgen::registry::DynModel;
use mechgen_runtime::integrate::Dopri5Options;
use mechgen_runtime::road::{self, BoxedRoad, Road};
use mechgen_runtime::{Method, ModelInfo, SimError, SimOptions, Trajectory};

use super::CliError;
use super::format::{Table, rounded, short, tidy};
use super::limits;
use super::output::{self, Outputs};
use super::plot::{self, Figure, GREY, PALETTE, Panel, Series};
use super::progress::Progress;
use super::summary::{self, MethodSummary, Summary};
use super::units::{self, per_second};

/// Default end time (s) on the paper's road, which ends its second step at 35.01 s.
pub const PAPER_T_END: f64 = 50.0;
/// Default length of a run (s) on any other road.
pub const DEFAULT_DURATION: f64 = 10.0;
/// Default fixed step (s).
pub const DEFAULT_DT: f64 = 1e-3;
/// Default relative tolerance of Dormand–Prince.
pub const DEFAULT_RTOL: f64 = 1e-8;
/// The smallest relative tolerance dopri5 is given: a few units of double precision's resolution.
pub const MIN_RTOL: f64 = 1e-14;

/// Integration methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Integrator {
    /// Classic 4th-order Runge–Kutta, fixed step (default when --dt is given).
    Rk4,
    /// Dormand–Prince 5(4), adaptive, stops exactly on road breakpoints (the default).
    Dopri5,
    /// Semi-implicit (symplectic) Euler, fixed step, as in a real-time loop.
    Euler,
}

const ROAD_HELP: &str = "\
Road specs (--road SPEC; join terms with +, e.g. paper+iso8608:B,speed=15):
  paper                                     eq. (41): 50 mm up at 15-15.01 s, down at 35-35.01 s
  flat, const:h=H                           a level road
  step:t0=T0,t1=T1,h=H   step5:...          Adams STEP (cubic) and STEP5 (quintic), also h0=,h1=
  pulse:amp=,period=,delay=,duty=           Simulink-style pulse; square:amp=,period=,delay=
  sine:amp=,freq=[,phase=]                  a sine (m, Hz, rad)
  bump:t0=,length=,h=[,speed=]              half-sine bump; pothole:t0=,length=,depth=[,speed=]
  iso8608:C,speed=V[,seed=,length=]         ISO 8608 random profile of class A-H at V m/s
  csv:FILE[,speed=V][,interp=linear|cubic]  time (or distance with speed) and height columns

CSV columns: t, the coordinates, their _dot and _ddot, the inputs, the model outputs, then the inputs'
_dot, each headed `name [unit]` with the model's units (zs [m], zs_dot [m/s], zs_ddot [m/s^2],
beta [rad]); `mechgen eval --states` reads the file back. The plot shows lengths in mm and angles in
degrees, as its axes say. The state starts at rest at zero unless --initial sets coordinates or
velocities by name (--initial zs=0.01,zu_dot=-0.2).

Limits: at most 10000000 steps per run (rk4 and euler are checked before the run, dopri5 stops there),
at most 1e7 recorded points, and at most 64 MiB read from a csv: road file (a regular file or a pipe).
Outputs are written whole when the run is complete, all of them or none; SIGINT and SIGTERM remove
them (exit status 130 and 143).";

/// Arguments of `mechgen simulate`.
#[derive(Debug, clap::Args)]
#[command(after_help = ROAD_HELP)]
pub struct Args {
    /// The model: `--model NAME` (see `mechgen models`) or `--mech FILE.mech`.
    #[command(flatten)]
    pub source: super::source::ModelSource,
    /// Road spec driving the model's input; repeat once per input for models with several.
    #[arg(long = "road", value_name = "SPEC", default_value = "paper")]
    pub roads: Vec<String>,
    /// Start time (s).
    #[arg(long, value_name = "S", default_value_t = 0.0, allow_negative_numbers = true)]
    pub t0: f64,
    /// End time (s) [default: 50 on the paper road, else t0 + 10].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Fixed step (s) for rk4 or euler [default: 0.001; implies rk4].
    #[arg(long, value_name = "S", allow_negative_numbers = true, conflicts_with_all = ["rtol", "atol"])]
    pub dt: Option<f64>,
    /// Relative tolerance of dopri5, at least 1e-14 [default: 1e-8].
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of dopri5 [default: rtol / 1000].
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    pub atol: Option<f64>,
    /// Integration method [default: dopri5, or rk4 when --dt is given].
    #[arg(long, value_enum, value_name = "METHOD")]
    pub integrator: Option<Integrator>,
    /// Set a model parameter (repeatable), e.g. --param ks=30000.
    #[arg(long = "param", short = 'p', value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Start state by name, coordinates and velocities (`<coordinate>_dot`), e.g. --initial
    /// zs=0.01,zu_dot=-0.2 (repeatable); the others start at zero.
    #[arg(long, value_name = "NAME=VALUE,...", allow_hyphen_values = true)]
    pub initial: Vec<String>,
    /// Spacing of the recorded points (s).
    #[arg(long, value_name = "S", default_value_t = 1e-3, allow_negative_numbers = true)]
    pub output_interval: f64,
    /// Where to write the run (CSV).
    #[arg(short, long, value_name = "OUT.csv")]
    pub output: PathBuf,
    /// Also plot the run (.png or .svg).
    #[arg(long, value_name = "OUT.png|OUT.svg")]
    pub plot: Option<PathBuf>,
    /// Also write step-response metrics (JSON).
    #[arg(long, value_name = "OUT.json")]
    pub summary: Option<PathBuf>,
}

/// Runs `mechgen simulate`.
pub fn run(args: &Args) -> Result<(), CliError> {
    super::say(&execute(args)?);
    Ok(())
}

/// Runs `mechgen simulate` without printing: writes the outputs and returns the line the command prints
/// (what the Python bindings call).
pub fn execute(args: &Args) -> Result<String, CliError> {
    let mut model = args.source.entry()?.instantiate();
    apply_params(model.as_mut(), &args.params)?;
    let info = model.info();
    let roads = parse_roads(info, &args.roads)?;
    let (method, method_summary) = method(args)?;
    let t_end = args.t_end.unwrap_or_else(|| {
        if args.roads.iter().any(|r| is_paper(r)) && args.t0 < PAPER_T_END {
            PAPER_T_END
        } else {
            args.t0 + DEFAULT_DURATION
        }
    });
    check_times(args.t0, t_end, args.output_interval)?;
    limits::check_records(t_end - args.t0, args.output_interval)?;
    if let Method::Rk4 { dt } | Method::Euler { dt } = method {
        // A step far longer than the run would round to no step at all and record only the start.
        if dt > t_end - args.t0 {
            return Err(CliError::Input(format!(
                "--dt {} is longer than the run ({} s from --t0 to --t-end)",
                short(dt),
                short(t_end - args.t0)
            )));
        }
        limits::check_steps(&format!("--t-end {} - --t0 {}", short(t_end), short(args.t0)), t_end - args.t0, dt)?;
    }
    let options =
        SimOptions { t0: args.t0, t_end, method, output_interval: args.output_interval, max_steps: limits::MAX_STEPS };

    // Open every output before the run so that a bad path fails in a moment, not after the run.
    if let Some(p) = &args.plot {
        plot::PlotFormat::of(p)?;
    }
    let mut outputs = Outputs::new();
    for spec in &args.roads {
        road_inputs(&mut outputs, spec);
    }
    let mut csv = outputs.create("-o", &args.output)?;
    let mut plot_out = args.plot.as_deref().map(|p| outputs.create("--plot", p)).transpose()?;
    let mut summary_out = args.summary.as_deref().map(|p| outputs.create("--summary", p)).transpose()?;

    let started = Instant::now();
    let x0 = initial_state(info, &args.initial)?;
    let trajectory = run_model_from(model.as_ref(), &roads, &x0, &options)?;
    let wall = started.elapsed().as_secs_f64();
    let table = trajectory_table(&trajectory, args.output_interval);

    csv.write_with(|f| table.write_csv(f))?;
    if let Some(out) = &mut summary_out {
        let s = summarize(model.as_ref(), &args.roads, &roads, &trajectory, &table, &options, method_summary, wall);
        let text = serde_json::to_string_pretty(&s).map_err(CliError::input)?;
        out.write_with(|f| writeln!(f, "{text}"))?;
    }
    if let Some(out) = &mut plot_out {
        let title = format!("{} on road `{}` ({})", info.name, args.roads.join("`, `"), method_label(method_summary));
        plot::save(&run_figure(info, &table, &title), out)?;
    }
    let mut written = vec![csv.path().display().to_string()];
    written.extend(plot_out.iter().chain(&summary_out).map(|o| o.path().display().to_string()));
    output::commit_all(std::iter::once(csv).chain(plot_out).chain(summary_out))?;
    let stats = trajectory.stats;
    Ok(format!(
        "{}: {} to {} s, {} steps, {} evaluations in {:.3} s; wrote {}",
        info.name,
        short(args.t0),
        short(t_end),
        stats.steps,
        stats.rhs_evals,
        wall,
        written.join(", ")
    ))
}

/// Applies `name=value` settings to `model`.
pub fn apply_params(model: &mut dyn DynModel, params: &[String]) -> Result<(), CliError> {
    for p in params {
        let Some((name, value)) = p.split_once('=') else {
            return Err(CliError::Input(format!("--param `{p}` is not of the form name=value")));
        };
        let (name, value) = (name.trim(), value.trim());
        let v: f64 =
            value.parse().map_err(|_| CliError::Input(format!("--param {name}: `{value}` is not a number")))?;
        if !v.is_finite() {
            return Err(CliError::Input(format!("--param {name}: the value must be finite, got {value}")));
        }
        model.set_param(name, v).map_err(CliError::input)?;
    }
    Ok(())
}

/// Records the files of the `csv:` terms of a road spec as inputs (the terms as the road parser reads
/// them: split at `+`, the path up to the first `,`).
pub fn road_inputs(outputs: &mut Outputs, spec: &str) {
    for term in spec.split('+').map(str::trim) {
        if let Some((kind, rest)) = term.split_once(':')
            && kind.trim().eq_ignore_ascii_case("csv")
        {
            let path = rest.split(',').next().unwrap_or("").trim();
            if !path.is_empty() {
                outputs.input(format!("--road csv:{path}"), Path::new(path));
            }
        }
    }
}

/// True when a road spec has the paper's scenario as one of its terms.
fn is_paper(spec: &str) -> bool {
    spec.split('+').any(|t| t.trim().eq_ignore_ascii_case("paper"))
}

/// One road per model input, from the specs.
pub fn parse_roads(info: &ModelInfo, specs: &[String]) -> Result<Vec<BoxedRoad>, CliError> {
    if specs.len() != info.inputs.len() {
        return Err(CliError::Input(format!(
            "model `{}` has {} input(s) ({}) but {} --road spec(s) were given",
            info.name,
            info.inputs.len(),
            info.inputs.join(", "),
            specs.len()
        )));
    }
    specs.iter().map(|s| road::parse(s).map_err(|e| CliError::Input(format!("road `{s}`: {e}")))).collect()
}

fn method(args: &Args) -> Result<(Method, MethodSummary), CliError> {
    let integrator = args.integrator.unwrap_or(if args.dt.is_some() { Integrator::Rk4 } else { Integrator::Dopri5 });
    let positive = |name: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(CliError::Input(format!("--{name} must be positive and finite, got {v}")))
        }
    };
    match integrator {
        Integrator::Rk4 | Integrator::Euler => {
            if args.rtol.is_some() || args.atol.is_some() {
                return Err(CliError::Input(format!(
                    "--rtol and --atol apply to dopri5, not to {}",
                    if integrator == Integrator::Rk4 { "rk4" } else { "euler" }
                )));
            }
            let dt = positive("dt", args.dt.unwrap_or(DEFAULT_DT))?;
            Ok(if integrator == Integrator::Rk4 {
                (Method::Rk4 { dt }, MethodSummary::Rk4 { dt })
            } else {
                (Method::Euler { dt }, MethodSummary::Euler { dt })
            })
        }
        Integrator::Dopri5 => {
            if args.dt.is_some() {
                return Err(CliError::Input("--dt applies to rk4 and euler; dopri5 takes --rtol".into()));
            }
            let rtol = positive("rtol", args.rtol.unwrap_or(DEFAULT_RTOL))?;
            if rtol < MIN_RTOL {
                return Err(CliError::Input(format!(
                    "--rtol {rtol:e} is below {MIN_RTOL:e}: double precision cannot resolve a tighter relative error"
                )));
            }
            let atol = args.atol.unwrap_or(rtol / 1000.0);
            if !(atol >= 0.0 && atol.is_finite()) {
                return Err(CliError::Input(format!("--atol must be finite and not negative, got {atol}")));
            }
            Ok((Method::Dopri5(Dopri5Options::with_tolerances(rtol, atol)), MethodSummary::Dopri5 { rtol, atol }))
        }
    }
}

/// Checks the time window and output spacing, naming the options as the user typed them.
pub fn check_times(t0: f64, t_end: f64, output_interval: f64) -> Result<(), CliError> {
    if !t0.is_finite() {
        return Err(CliError::Input(format!("--t0 must be finite, got {t0}")));
    }
    if !(t_end.is_finite() && t_end > t0) {
        return Err(CliError::Input(format!("--t-end must be finite and after --t0 = {t0}, got {t_end}")));
    }
    if !(output_interval > 0.0 && output_interval.is_finite()) {
        return Err(CliError::Input(format!("--output-interval must be positive and finite, got {output_interval}")));
    }
    Ok(())
}

/// Runs `model` from rest through [`DynModel::simulate_observed`], with a progress bar on a terminal.
pub fn run_model(model: &dyn DynModel, roads: &[BoxedRoad], options: &SimOptions) -> Result<Trajectory<f64>, CliError> {
    run_model_from(model, roads, &vec![0.0; 2 * model.info().coordinates.len()], options)
}

/// The start state `[q, q_dot]` of `--initial NAME=VALUE,...`: coordinates by name, velocities as
/// `<coordinate>_dot`, zero where not given. An unknown name, a repeated one or a value that is not
/// a finite number is bad input.
pub fn initial_state(info: &ModelInfo, items: &[String]) -> Result<Vec<f64>, CliError> {
    let n = info.coordinates.len();
    let mut x0 = vec![0.0; 2 * n];
    let mut seen: Vec<String> = Vec::new();
    for item in items.iter().flat_map(|i| i.split(',')).map(str::trim).filter(|i| !i.is_empty()) {
        let Some((name, value)) = item.split_once('=') else {
            return Err(CliError::Input(format!("--initial `{item}` is not of the form name=value")));
        };
        let (name, value) = (name.trim(), value.trim());
        let index = info.coordinates.iter().position(|c| *c == name).or_else(|| {
            let base = name.strip_suffix("_dot")?;
            info.coordinates.iter().position(|c| *c == base).map(|i| n + i)
        });
        let Some(index) = index else {
            let known: Vec<String> = info
                .coordinates
                .iter()
                .map(|c| c.to_string())
                .chain(info.coordinates.iter().map(|c| format!("{c}_dot")))
                .collect();
            return Err(CliError::Input(format!(
                "--initial: model `{}` has no coordinate or velocity `{name}` (known: {})",
                info.name,
                known.join(", ")
            )));
        };
        if seen.iter().any(|s| s == name) {
            return Err(CliError::Input(format!("--initial: `{name}` is given twice")));
        }
        seen.push(name.to_string());
        let v: f64 =
            value.parse().map_err(|_| CliError::Input(format!("--initial {name}: `{value}` is not a number")))?;
        if !v.is_finite() {
            return Err(CliError::Input(format!("--initial {name}: the value must be finite, got {value}")));
        }
        x0[index] = v;
    }
    Ok(x0)
}

/// Runs `model` from `x0 = [q, q_dot]` through [`DynModel::simulate_observed`], with a progress bar on
/// a terminal.
pub fn run_model_from(
    model: &dyn DynModel,
    roads: &[BoxedRoad],
    x0: &[f64],
    options: &SimOptions,
) -> Result<Trajectory<f64>, CliError> {
    let info = model.info();
    let refs: Vec<&dyn Road> = roads.iter().map(|r| &**r as &dyn Road).collect();
    let progress = Progress::new(&format!("simulating {}", info.name), options.t0, options.t_end);
    let result = model.simulate_observed(&refs, x0, options, &|t| progress.update(t));
    progress.finish();
    result.map_err(|e| sim_error(&e, info))
}

/// A one-line report of a failed run: bad options are input errors; numerical failures name the time
/// and the state.
pub fn sim_error(e: &SimError, info: &ModelInfo) -> CliError {
    match e {
        SimError::InvalidOption { .. }
        | SimError::InputCount { .. }
        | SimError::TooManyInputs { .. }
        | SimError::StateLength { .. } => CliError::Input(format!("cannot simulate {}: {e}", info.name)),
        _ => {
            let names = state_names(info);
            let state = |x: &[f64]| -> String {
                let pairs: Vec<String> = names.iter().zip(x).map(|(n, v)| format!("{n} = {}", short(*v))).collect();
                pairs.join(", ")
            };
            let what = match e {
                SimError::ModelFailure { t, state: x, t_eval, status } => format!(
                    "the model failed at t = {} s ({}); last good state at t = {} s: {}",
                    short(*t_eval),
                    status.name(),
                    short(*t),
                    state(x)
                ),
                SimError::NonFinite { t, state: x, t_eval } => format!(
                    "the state became non-finite at t = {} s; last finite state at t = {} s: {}",
                    short(*t_eval),
                    short(*t),
                    state(x)
                ),
                SimError::StepSizeTooSmall { t, state: x, h } => {
                    format!("the step size fell to {h:e} s at t = {} s; state: {}", short(*t), state(x))
                }
                SimError::TooManySteps { t, state: x, max_steps } => {
                    format!("more than {max_steps} steps before t = {} s; state: {}", short(*t), state(x))
                }
                other => other.to_string(),
            };
            CliError::Numerical(format!("simulation of {} failed: {what}", info.name))
        }
    }
}

fn state_names(info: &ModelInfo) -> Vec<String> {
    let mut names: Vec<String> = info.coordinates.iter().map(|c| c.to_string()).collect();
    names.extend(info.coordinates.iter().map(|c| format!("{c}_dot")));
    names
}

/// The run as CSV columns: `t`, coordinates, `_dot`, `_ddot`, inputs, outputs, the inputs' `_dot`, each
/// with the unit the model gives it (rates in the unit per `s` and `s^2`).
///
/// Times are printed rounded to far below the output spacing so that the grid reads `0.3`, not
/// `0.30000000000000004`.
pub fn trajectory_table(tr: &Trajectory<f64>, output_interval: f64) -> Table {
    let info = tr.info;
    let n = info.coordinates.len();
    let m = info.inputs.len();
    let k = info.outputs.len();
    let mut table = Table::default();
    table.push("t", "s", tr.t.iter().map(|&t| tidy(t, output_interval)).collect());
    let column = |f: &dyn Fn(usize) -> f64| (0..tr.len()).map(f).collect::<Vec<f64>>();
    for j in 0..n {
        let u = unit(info.coordinate_units, j);
        table.push(info.coordinates[j], u, column(&|i| tr.state(i).map_or(f64::NAN, |x| x[j])));
    }
    for j in 0..n {
        let (name, u) = (format!("{}_dot", info.coordinates[j]), per_second(unit(info.coordinate_units, j), 1));
        table.push(name, u, column(&|i| tr.state(i).map_or(f64::NAN, |x| x[n + j])));
    }
    for j in 0..n {
        let (name, u) = (format!("{}_ddot", info.coordinates[j]), per_second(unit(info.coordinate_units, j), 2));
        table.push(name, u, column(&|i| tr.acceleration(i).map_or(f64::NAN, |a| a[j])));
    }
    for j in 0..m {
        table.push(info.inputs[j], unit(info.input_units, j), column(&|i| tr.input(i).map_or(f64::NAN, |u| u[j])));
    }
    for j in 0..k {
        table.push(info.outputs[j], unit(info.output_units, j), column(&|i| tr.output(i).map_or(f64::NAN, |o| o[j])));
    }
    // Last, so that the columns before keep their places: with them the file is a states file for `eval`.
    for j in 0..m {
        let (name, u) = (format!("{}_dot", info.inputs[j]), per_second(unit(info.input_units, j), 1));
        table.push(name, u, column(&|i| tr.input(i).map_or(f64::NAN, |u| u[m + j])));
    }
    table
}

/// The `j`-th of a model's units (empty when the model lists fewer).
fn unit(units: &[&'static str], j: usize) -> &'static str {
    units.get(j).copied().unwrap_or("")
}

#[allow(clippy::too_many_arguments)]
fn summarize(
    model: &dyn DynModel,
    specs: &[String],
    roads: &[BoxedRoad],
    tr: &Trajectory<f64>,
    table: &Table,
    options: &SimOptions,
    method: MethodSummary,
    wall: f64,
) -> Summary {
    let info = model.info();
    let last_breakpoint = roads
        .iter()
        .flat_map(|r| r.breakpoints(options.t0, options.t_end))
        .filter(|&b| b < options.t_end)
        .fold(None, |m: Option<f64>, b| Some(m.map_or(b, |m| m.max(b))));
    let t = table.get("t").unwrap_or(&[]);
    let mut coordinates = BTreeMap::new();
    for q in info.coordinates {
        let x = table.get(q).unwrap_or(&[]);
        let a = table.get(&format!("{q}_ddot")).unwrap_or(&[]);
        coordinates.insert(q.to_string(), summary::coordinate(t, x, a, last_breakpoint.unwrap_or(options.t0)));
    }
    let rms = table.names.iter().zip(&table.columns).skip(1).map(|(n, c)| (n.clone(), summary::rms(c))).collect();
    let parameters =
        info.parameters.iter().map(|p| (p.name.to_string(), model.param(p.name).unwrap_or(f64::NAN))).collect();
    Summary {
        model: info.name.to_string(),
        roads: specs.to_vec(),
        method,
        t0: options.t0,
        t_end: options.t_end,
        output_interval: options.output_interval,
        points: tr.len(),
        steps: tr.stats.steps,
        rejected_steps: tr.stats.rejected,
        rhs_evaluations: tr.stats.rhs_evals,
        wall_time_s: wall,
        parameters,
        last_breakpoint,
        coordinates,
        rms,
    }
}

fn method_label(m: MethodSummary) -> String {
    match m {
        MethodSummary::Rk4 { dt } => format!("rk4, dt = {} s", short(dt)),
        MethodSummary::Euler { dt } => format!("euler, dt = {} s", short(dt)),
        MethodSummary::Dopri5 { rtol, .. } => format!("dopri5, rtol = {}", short(rtol)),
    }
}

/// What a coordinate, input or output is, for legends.
pub fn describe(name: &str) -> Option<&'static str> {
    Some(match name {
        "zs" => "sprung mass (chassis)",
        "zu" => "unsprung mass (wheel centre)",
        "zr" => "road",
        "yc" => "lateral position of the wheel centre",
        "beta" => "camber angle",
        "theta" => "control-arm rotation",
        "l" => "strut deflection",
        "ytl" => "tyre lateral deflection",
        "suspension_deflection" => "zs - zu",
        "tyre_deflection" => "zu - zr",
        "tyre_force" => "vertical tyre force on the wheel",
        "motion_ratio" => "dl/dzu",
        "yc_shift" => "wheel-centre shift from design",
        "strut_length" => "strut length |M - T|",
        "wheel_rate" => "wheel rate of the strut spring",
        "ic_y" => "instant centre, lateral",
        "ic_z" => "instant centre, vertical",
        "rc_height" => "roll-centre height",
        "kinetic_energy" => "kinetic energy T",
        "potential_energy" => "potential energy V",
        _ => return None,
    })
}

fn legend_label(name: &str) -> String {
    match describe(name) {
        Some(d) => format!("{name}: {d}"),
        None => name.to_string(),
    }
}

/// Time histories: displacements with the road (one panel per unit, lengths in mm), the acceleration
/// of the first coordinate, and the camber angle when the model has one (in degrees). A panel whose
/// every curve is constant is left out and its values are noted under the title.
fn run_figure(info: &ModelInfo, table: &Table, title: &str) -> Figure {
    let t = table.get("t").unwrap_or(&[]).to_vec();
    let time = units::axis("Time", table.unit("t"));
    // Lengths in millimetres, angles in degrees, anything else as it is.
    let shown = |name: &str| -> (f64, String) {
        match table.unit(name) {
            "m" => (1e3, "mm".to_string()),
            u => {
                let (f, u) = units::plotted(u);
                (f, u.to_string())
            }
        }
    };
    let scaled = |name: &str, factor: f64| table.get(name).unwrap_or(&[]).iter().map(|v| v * factor).collect();
    // Each panel with the unit it is plotted in and the names of its curves.
    let mut panels: Vec<(Panel, String, Vec<String>)> = Vec::new();

    // The coordinates and inputs grouped by the unit they are plotted in, in order of appearance.
    let mut groups: Vec<(String, Vec<(&str, bool)>)> = Vec::new();
    let inputs = info.inputs.iter().map(|u| (*u, true));
    for (name, is_input) in info.coordinates.iter().map(|q| (*q, false)).chain(inputs) {
        let unit = shown(name).1;
        match groups.iter_mut().find(|(u, _)| *u == unit) {
            Some((_, members)) => members.push((name, is_input)),
            None => groups.push((unit, vec![(name, is_input)])),
        }
    }
    for (unit, members) in groups {
        let what = if unit == "mm" { "Displacement" } else { "Coordinate" };
        let mut panel = Panel::new(time.clone(), units::axis(what, &unit));
        for (j, &(name, is_input)) in members.iter().enumerate() {
            let y = scaled(name, shown(name).0);
            let line = if is_input {
                Series::line(legend_label(name), t.clone(), y, GREY).dashed().width(2)
            } else {
                Series::line(legend_label(name), t.clone(), y, PALETTE[j % PALETTE.len()])
            };
            panel.series.push(line);
        }
        panels.push((panel, unit, members.iter().map(|m| m.0.to_string()).collect()));
    }

    let lead = if info.coordinates.contains(&"zs") { "zs" } else { info.coordinates.first().copied().unwrap_or("") };
    let acceleration = format!("{lead}_ddot");
    if table.get(&acceleration).is_some() {
        let (factor, unit) = shown(&acceleration);
        let mut acc = Panel::new(time.clone(), units::axis(&format!("Acceleration {acceleration}"), &unit));
        let label = match describe(lead) {
            Some(d) => format!("{acceleration}: {d}"),
            None => acceleration.clone(),
        };
        acc.series.push(Series::line(label, t.clone(), scaled(&acceleration, factor), PALETTE[0]));
        panels.push((acc, unit, vec![acceleration]));
    }
    if table.get("beta").is_some() {
        let (factor, unit) = shown("beta");
        let mut camber = Panel::new(time, units::axis("Camber angle beta", &unit));
        camber.series.push(Series::line("beta: camber angle", t.clone(), scaled("beta", factor), PALETTE[4]));
        panels.push((camber, unit, vec!["beta".to_string()]));
    }

    let shown_units: Vec<(String, String)> =
        panels.iter().flat_map(|(_, _, names)| names.iter().map(|n| (table.unit(n).to_string(), shown(n).1))).collect();
    let conversion = units::conversion_note(shown_units.iter().map(|(a, b)| (a.as_str(), b.as_str())), "the CSV");

    // A panel of constant curves says nothing a note cannot.
    let mut constants = Vec::new();
    let mut kept = Vec::new();
    for (panel, unit, names) in panels {
        // Judged in the CSV's units, shown in the plot's.
        let values: Option<Vec<f64>> =
            names.iter().map(|n| plot::constant_value(table.get(n).unwrap_or(&[])).map(|v| v * shown(n).0)).collect();
        match values {
            Some(values) => constants.extend(names.iter().zip(values).map(|(name, v)| {
                format!("{name} = {} {}", rounded(v, 4), units::pretty(&unit)).trim_end().to_string()
            })),
            None => kept.push(panel),
        }
    }
    let mut figure = Figure::new(title, 1, (1200, 360), kept);
    figure.notes.extend(conversion);
    if !constants.is_empty() {
        figure.notes.push(format!("constant throughout, not drawn: {}", constants.join(", ")));
    }
    figure
}
