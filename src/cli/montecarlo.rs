//! `mechgen montecarlo`: a Monte-Carlo study of a registered model. Each sample draws its varied
//! parameters and its own ISO 8608 road from the study seed, runs fixed-step RK4 in SIMD lanes across
//! cores, and contributes its ride metrics; the summary (JSON), the per-sample table (CSV) and the
//! histograms (PNG or SVG) are written whole or not at all.

use std::collections::BTreeMap;
use std::io::Write;
use std::ops::Range;
use std::path::PathBuf;
use std::time::Instant;

use clap::ArgAction;
use mechgen::registry::{ModelEntry, Study, StudyError};
use mechgen_runtime::batch::{
    BatchError, BatchOptions, BatchOutput, Distribution, Iso8608Roads, Metric, MetricSet, SameRoad, SimdPath,
    StudyRoads, UnknownSimdPath, Variation,
};
use mechgen_runtime::metrics::WK_MIN_SAMPLE_RATE;
use mechgen_runtime::road::{self, Iso8608Class, Iso8608Options};
use mechgen_runtime::{MAX_STEP_COORDINATES, ModelInfo};
use plotters::style::RGBColor;
use serde::Serialize;

use super::CliError;
use super::format::{exact, rounded, short};
use super::limits;
use super::output::{self, Outputs};
use super::plot::{self, Figure, PALETTE, Panel, Series};
use super::progress::Progress;
use super::shards::{self, Fingerprint, Number, RunRecord, Shard};
use super::units;

/// Default lanes per SIMD vector (the fastest in `mechgen bench` on the shipped models here).
pub const DEFAULT_LANES: usize = 4;
/// Failures listed in the summary (all are counted; the CSV has every one).
const LISTED_FAILURES: usize = 20;
/// Colour of the median line of the histograms.
const MEDIAN: RGBColor = RGBColor(60, 60, 60);
/// Default ISO 8608 speed (m/s).
const DEFAULT_SPEED: f64 = 20.0;
/// Shortest ISO 8608 profile synthesised (m); longer runs get a profile as long as the run.
const MIN_ROAD_LENGTH: f64 = 200.0;

const HELP: &str = "\
Distributions (--vary NAME=DIST, several after one --vary or one per --vary; quote them in the shell):
  normal(MEAN, SD)  normal(MEAN, PCT%)      normal; PCT% is a standard deviation of PCT % of |MEAN|
  uniform(LO, HI)                           uniform on [LO, HI]
  lognormal(MEAN, SD)  lognormal(MEAN, PCT%) log-normal with this mean and standard deviation

Roads (--road): iso8608:CLASS[,length=L,nmin=,nmax=,w=] gives every sample its own realisation, seeded
from --seed and the sample index, at --speed m/s (default 20), at least as long as the run and shifted to
start at height 0. Any other road spec (sine:amp=0.01,freq=1.5, paper, ...) drives every sample alike.

Metrics (--metrics, default: all the model supports), over the steps after --warmup:
  body_accel_rms         RMS of zs_ddot (m/s^2)
  body_accel_wk_rms      RMS of zs_ddot through the ISO 2631-1 Wk weighting (m/s^2)
  tyre_load_rms          RMS of kt (zu - zr) less its start value, plus bt (zu_dot - zr_dot) (N)
  suspension_travel_max  largest |zs - zu| from the start (m)
  camber_rms             RMS of beta less its start value (rad)
Every run starts at rest at zero; --warmup 2 leaves the start-up out of the metrics.

Limits: at most 1000000 samples, 10000000 steps per sample (--t-end / --dt) and 1e10 units of work
per study: samples x (steps + the grid points of each sample's ISO 8608 road, 4608 for 200 m of
class C), since synthesising a road costs at most about as much per grid point as a step;
--threads beyond the cores of the machine is capped to them (with a note);
at most 64 MiB read from a csv: road file.

Exit status 1 when some samples failed (numerically, or a parameter draw outside its range); the outputs
are still written and list them. The outputs are written whole when the study is complete, all of them
or none; SIGINT and SIGTERM remove them (exit status 130 and 143).";

/// Arguments of `mechgen montecarlo`.
#[derive(Debug, clap::Args)]
#[command(after_help = HELP)]
pub struct Args {
    /// The model: `--model NAME` (see `mechgen models`) or `--mech FILE.mech`.
    #[command(flatten)]
    pub source: super::source::ModelSource,
    /// Number of samples (at most 1000000).
    #[arg(long, value_name = "N")]
    pub samples: usize,
    /// Study seed: the same seed gives the same samples, bit for bit, on any threads and lanes.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Varied parameters, e.g. --vary 'ks=normal(38404,5%)' 'ms=uniform(400,480)'.
    #[arg(long, value_name = "NAME=DIST", num_args = 1.., action = ArgAction::Append)]
    pub vary: Vec<String>,
    /// Set a fixed model parameter for every sample (repeatable), e.g. --param bs=3000.
    #[arg(long = "param", short = 'p', value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Road of every sample.
    #[arg(long, value_name = "SPEC", default_value = "iso8608:C")]
    pub road: String,
    /// Vehicle speed on an ISO 8608 road (m/s) [default: 20].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// End time of every run (s).
    #[arg(long, value_name = "S", default_value_t = 10.0, allow_negative_numbers = true)]
    pub t_end: f64,
    /// Fixed RK4 step (s).
    #[arg(long, value_name = "S", default_value_t = 1e-3, allow_negative_numbers = true)]
    pub dt: f64,
    /// Metrics ignore the start of each run up to this time (s); the Wk filter runs from 0.
    #[arg(long, value_name = "S", default_value_t = 0.0, allow_negative_numbers = true)]
    pub warmup: f64,
    /// Start state of every sample by name, coordinates and velocities (`<coordinate>_dot`), e.g.
    /// --initial zs=0.01,zu_dot=-0.2 (repeatable); the others start at zero.
    #[arg(long, value_name = "NAME=VALUE,...", allow_hyphen_values = true)]
    pub initial: Vec<String>,
    /// Comma-separated metrics [default: all the model supports].
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub metrics: Vec<String>,
    /// Threads (0: one per core; more than the cores are capped to them).
    #[arg(long, value_name = "T", default_value_t = 0)]
    pub threads: usize,
    /// Lanes per SIMD vector: 1, 4 or 8 (the results are the same; only the speed differs).
    #[arg(long, value_name = "L", default_value_t = DEFAULT_LANES)]
    pub lanes: usize,
    /// Instruction set of the batch loop: auto (the widest this CPU has for a model compiled for the
    /// AVX registers, as the shipped ones are, else portable), portable, avx2 or avx512 (the results
    /// are the same; only the speed differs).
    #[arg(long, value_name = "PATH", default_value = "auto")]
    pub simd: String,
    /// Where to write the summary (JSON).
    #[arg(short, long, value_name = "SUMMARY.json")]
    pub output: PathBuf,
    /// Also write one row per sample (CSV).
    #[arg(long, value_name = "PER_SAMPLE.csv")]
    pub csv: Option<PathBuf>,
    /// Also plot histograms of the metrics (.png or .svg).
    #[arg(long, value_name = "HIST.png")]
    pub plot: Option<PathBuf>,
    /// Run only shard I of N (from 0) and write its part to -o; `mechgen merge` combines the parts.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
}

/// What a finished study reports besides its outputs.
#[derive(Debug)]
pub struct Done {
    /// The line `mechgen montecarlo` prints: samples, steps, time, throughput, failures and the files
    /// written.
    pub line: String,
    /// The error the command ends with when samples failed (the outputs are written and list them);
    /// `None` when every sample finished. A shard's failures are left to the merge: a shard that ran
    /// is never an error, so a job array does not retry it.
    pub failed: Option<CliError>,
}

/// `--simd`: `auto` (`None`, the widest path the CPU has) or a path this CPU can run.
pub(crate) fn parse_simd(name: &str) -> Result<Option<SimdPath>, CliError> {
    if name == "auto" {
        return Ok(None);
    }
    let path: SimdPath = name.parse().map_err(|e: UnknownSimdPath| CliError::Input(format!("--simd: {e}")))?;
    if !path.is_available() {
        let available: Vec<&str> = SimdPath::available().map(SimdPath::name).collect();
        return Err(CliError::Input(format!(
            "--simd {path}: this CPU cannot run it (it can run: auto, {})",
            available.join(", ")
        )));
    }
    Ok(Some(path))
}

/// Runs `mechgen montecarlo`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let done = study(args)?;
    super::say(&done.line);
    done.failed.map_or(Ok(()), Err)
}

/// Runs the study of `args` and writes its outputs (the summary, or with `--shard` the part), without
/// printing: what `mechgen montecarlo` and the Python `mechgen.montecarlo` do.
pub fn study(args: &Args) -> Result<Done, CliError> {
    let setup = Setup::new(args)?;
    let shard = args.shard;
    if shard.is_some() && (args.csv.is_some() || args.plot.is_some()) {
        return Err(CliError::Input(
            "with --shard, -o is the shard's part file; --csv and --plot are written by `mechgen merge`".into(),
        ));
    }
    // Open every output before the run so that a bad path fails in a moment, not after the study.
    if let Some(p) = &args.plot {
        plot::PlotFormat::of(p)?;
    }
    let mut outputs = Outputs::new();
    super::simulate::road_inputs(&mut outputs, &args.road);
    let mut summary_out = outputs.create("-o", &args.output)?;
    let mut csv_out = args.csv.as_deref().map(|p| outputs.create("--csv", p)).transpose()?;
    let mut plot_out = args.plot.as_deref().map(|p| outputs.create("--plot", p)).transpose()?;

    let range = shard.map_or(0..args.samples, |s| s.range(args.samples));
    let (out, wall) = setup.execute(args, range.clone())?;
    let (samples, failures) = (out.samples.len(), out.failure_count());
    let mut written = vec![summary_out.path().display().to_string()];
    let line = |steps_per_s: f64, written: &[String]| {
        let what = match shard {
            Some(s) => {
                format!("shard {s} of {} ({} samples, {}..{})", setup.entry.info.name, samples, range.start, range.end)
            }
            None => format!("{}: {samples} samples", setup.entry.info.name),
        };
        format!(
            "{what} x {} steps in {wall:.3} s ({} samples/s, {} sample-steps/s; {} lanes, {} threads, {}), \
             {failures} failed; wrote {}",
            out.steps,
            short(samples as f64 / wall.max(1e-9)),
            short(steps_per_s),
            out.lanes,
            out.threads,
            out.simd,
            written.join(", ")
        )
    };
    if let Some(s) = shard {
        let run = RunRecord {
            threads: args.threads,
            threads_used: out.threads,
            lanes: out.lanes,
            steps_per_sample: out.steps,
            wall_time_s: wall,
            simd: out.simd.name().to_string(),
        };
        let text = shards::part_text(&setup.fingerprint(args), s, range.clone(), &out, run);
        summary_out.write_with(|f| f.write_all(text.as_bytes()))?;
        output::commit_all([summary_out])?;
        let steps_per_s = samples as f64 * out.steps as f64 / wall.max(1e-9);
        return Ok(Done { line: line(steps_per_s, &written), failed: None });
    }
    let summary = write_outputs(args, &setup, &out, wall, [&mut summary_out], csv_out.as_mut(), plot_out.as_mut())?;
    written.extend(csv_out.iter().chain(&plot_out).map(|o| o.path().display().to_string()));
    output::commit_all(std::iter::once(summary_out).chain(csv_out).chain(plot_out))?;
    let failed = out.failures().next().map(|first| {
        CliError::Numerical(format!(
            "{failures} of {} samples failed (the outputs list them); the first: {first}",
            args.samples
        ))
    });
    Ok(Done { line: line(summary.throughput.sample_steps_per_s, &written), failed })
}

/// A study checked and ready to run: the model, its parameter values, the variations, roads and
/// batch options of every sample.
pub(super) struct Setup {
    pub(super) entry: ModelEntry,
    values: Vec<f64>,
    variations: Vec<Variation>,
    roads: StudyRoads,
    speed: Option<f64>,
    pub(super) options: BatchOptions,
    threads_note: Option<String>,
}

impl Setup {
    /// Checks the study of `args` (everything but the outputs).
    pub(super) fn new(args: &Args) -> Result<Self, CliError> {
        let entry = args.source.entry()?;
        let info = entry.info;
        let mut model = entry.instantiate();
        super::simulate::apply_params(model.as_mut(), &args.params)?;
        let values: Vec<f64> =
            info.parameters.iter().map(|p| model.param(p.name).map_err(CliError::input)).collect::<Result<_, _>>()?;
        let variations = parse_variations(&entry, &args.vary, &args.params)?;
        if args.samples == 0 {
            return Err(CliError::Input("--samples must be at least 1".into()));
        }
        // The size of the study before the road, whose synthesis grows with the run's length.
        limits::check_study(args.samples, args.t_end, args.dt)?;
        let RoadSetup { roads, speed, grid } = study_roads(&args.road, args.speed, args.t_end, args.seed)?;
        limits::check_work(args.samples, args.t_end, args.dt, grid)?;
        let metrics = parse_metrics(&entry, &args.metrics)?;
        if ![1, 4, 8].contains(&args.lanes) {
            return Err(CliError::Input(format!("--lanes must be 1, 4 or 8, got {}", args.lanes)));
        }
        let simd = parse_simd(&args.simd)?;
        let (threads, threads_note) = limits::threads(args.threads);
        let initial = super::simulate::initial_state(entry.info, &args.initial)?;
        let options = BatchOptions {
            samples: args.samples,
            t_end: args.t_end,
            dt: args.dt,
            metrics_from: args.warmup,
            metrics,
            threads,
            initial: initial_array(&initial)?,
            simd,
            ..BatchOptions::default()
        };
        Ok(Self { entry, values, variations, roads, speed, options, threads_note })
    }

    /// What decides the results of the study of `args` (see [`Fingerprint`]).
    pub(super) fn fingerprint(&self, args: &Args) -> Fingerprint {
        Fingerprint {
            model: self.entry.info.name.to_string(),
            mech: args.source.mech.as_ref().map(|p| p.display().to_string()),
            initial: args.initial.clone(),
            samples: args.samples,
            seed: args.seed,
            vary: args.vary.clone(),
            params: args.params.clone(),
            road: args.road.clone(),
            speed: args.speed.map(Number),
            t_end: Number(args.t_end),
            dt: Number(args.dt),
            warmup: Number(args.warmup),
            metrics: args.metrics.clone(),
            metric_names: self.options.metrics.iter().map(|m| m.name().to_string()).collect(),
            integrator: "rk4".to_string(),
        }
    }

    /// Runs the samples `range` of the study (all of them, or a shard's): their results in order, the
    /// failures numbered in the whole study, and the wall time.
    fn execute(&self, args: &Args, range: Range<usize>) -> Result<(BatchOutput, f64), CliError> {
        let info = self.entry.info;
        let (seed, variations) = (args.seed, &self.variations);
        let vary = |sample: usize, v: &mut [f64]| Variation::apply(variations, seed, sample, v);
        let count = range.len();
        let progress = Progress::new(&format!("{} x {count}", info.name), 0.0, count as f64 * 1e-3);
        let report = |done: usize| progress.update(done as f64 * 1e-3);
        let options = BatchOptions { samples: count, ..self.options };
        let study = Study {
            values: &self.values,
            vary: &vary,
            roads: &self.roads,
            options,
            lanes: args.lanes,
            progress: Some(&report),
        };
        let started = Instant::now();
        // Setup errors of a batch (options, metrics, roads) are bad input; numerical failures of samples
        // are in the output.
        // A shard's samples take the draws and roads of their indices in the whole study.
        let out = self.entry.run_samples_from(&study, range.start).map_err(|e| match e {
            StudyError::Batch(BatchError::Weighting(_)) => CliError::Input(format!(
                "{e} (use --dt {} or less, or --metrics without body_accel_wk_rms)",
                1.0 / WK_MIN_SAMPLE_RATE
            )),
            e => CliError::input(e),
        })?;
        let wall = started.elapsed().as_secs_f64();
        progress.finish();
        if let Some(note) = &self.threads_note {
            eprintln!("{note}");
        }
        Ok((out, wall))
    }
}

/// Writes the summary (into each of `summary_outs`), the CSV and the histograms of the whole study
/// `out` (in memory; the caller commits them): shared by a single run and a merge, so both write the
/// same bytes. Returns the summary.
pub(super) fn write_outputs<'o>(
    args: &Args,
    setup: &Setup,
    out: &BatchOutput,
    wall: f64,
    summary_outs: impl IntoIterator<Item = &'o mut output::Output>,
    csv_out: Option<&mut output::Output>,
    plot_out: Option<&mut output::Output>,
) -> Result<Summary, CliError> {
    let summary = summarize(args, &setup.entry, &setup.values, setup.speed, out, wall);
    let text = serde_json::to_string_pretty(&summary).map_err(CliError::input)?;
    for o in summary_outs {
        o.write_with(|f| writeln!(f, "{text}"))?;
    }
    if let Some(csv) = csv_out {
        let table = per_sample_csv(&setup.entry, &setup.values, &setup.variations, args.seed, out);
        csv.write_with(|f| f.write_all(table.as_bytes()))?;
    }
    if let Some(p) = plot_out {
        plot::save(&histograms(args, setup.entry.name(), out), p)?;
    }
    Ok(summary)
}

/// `--vary` specs as variations, after checking the names against the model.
fn parse_variations(entry: &ModelEntry, specs: &[String], fixed: &[String]) -> Result<Vec<Variation>, CliError> {
    let info = entry.info;
    let mut out: Vec<Variation> = Vec::new();
    for spec in specs {
        let bad = |why: String| CliError::Input(format!("--vary `{spec}`: {why}"));
        let Some((name, dist)) = spec.split_once('=') else {
            return Err(bad("not of the form name=distribution(...)".into()));
        };
        let name = name.trim();
        let param = info.param_index(name).ok_or_else(|| {
            let known: Vec<&str> = info.parameters.iter().map(|p| p.name).collect();
            bad(format!("model `{}` has no parameter `{name}` (parameters: {})", info.name, known.join(", ")))
        })?;
        if out.iter().any(|v| v.param == param) {
            return Err(bad(format!("`{name}` is varied twice")));
        }
        if fixed.iter().any(|p| p.split_once('=').is_some_and(|(n, _)| n.trim() == name)) {
            return Err(bad(format!("`{name}` is also fixed by --param")));
        }
        let distribution = parse_distribution(dist.trim()).map_err(bad)?;
        out.push(Variation { param, distribution });
    }
    Ok(out)
}

/// `normal(38404, 5%)`, `uniform(400, 480)`, `lognormal(1, 0.1)`.
fn parse_distribution(text: &str) -> Result<Distribution, String> {
    let usage = "expected normal(mean, sd or pct%), uniform(lo, hi) or lognormal(mean, sd or pct%)";
    let (kind, rest) = text.split_once('(').ok_or_else(|| usage.to_string())?;
    let body = rest.strip_suffix(')').ok_or_else(|| format!("missing `)`; {usage}"))?;
    let parts: Vec<&str> = body.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(format!("{} takes 2 numbers, got {}; {usage}", kind.trim(), parts.len()));
    }
    let number = |s: &str| s.parse::<f64>().map_err(|_| format!("`{s}` is not a number"));
    let first = number(parts[0])?;
    let spread = |s: &str| match s.strip_suffix('%') {
        Some(pct) => Ok(number(pct.trim())? / 100.0 * first.abs()),
        None => number(s),
    };
    let d = match kind.trim().to_ascii_lowercase().as_str() {
        "normal" | "gauss" | "gaussian" => Distribution::Normal { mean: first, sd: spread(parts[1])? },
        "uniform" => Distribution::Uniform { lo: first, hi: number(parts[1])? },
        "lognormal" => Distribution::LogNormal { mean: first, sd: spread(parts[1])? },
        other => return Err(format!("unknown distribution `{other}`; {usage}")),
    };
    d.check().map_err(str::to_string)?;
    Ok(d)
}

/// The roads of a study.
pub(super) struct RoadSetup {
    pub(super) roads: StudyRoads,
    /// The ISO 8608 speed when the road is random.
    speed: Option<f64>,
    /// Grid points synthesised for every sample's own road (0 when all share one).
    grid: usize,
}

/// The roads of the study.
pub(super) fn study_roads(spec: &str, speed: Option<f64>, t_end: f64, seed: u64) -> Result<RoadSetup, CliError> {
    let bad = |why: String| CliError::Input(format!("--road `{spec}`: {why}"));
    let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
    let kind = kind.trim().to_ascii_lowercase();
    if (kind == "iso8608" || kind == "iso") && !spec.contains('+') {
        let mut class = None;
        let mut options = Iso8608Options::new(Iso8608Class::C, DEFAULT_SPEED);
        let mut length = None;
        let mut spec_speed = None;
        for arg in rest.split(',').map(str::trim).filter(|a| !a.is_empty()) {
            let (key, value) = match arg.split_once('=') {
                Some((k, v)) => (k.trim().to_ascii_lowercase(), v.trim()),
                None => ("class".to_string(), arg),
            };
            let number = || value.parse::<f64>().map_err(|_| bad(format!("{key}: `{value}` is not a number")));
            match key.as_str() {
                "class" => {
                    let mut letters = value.chars();
                    let c = match (letters.next(), letters.next()) {
                        (Some(c), None) => Iso8608Class::from_letter(c),
                        _ => None,
                    };
                    class = Some(c.ok_or_else(|| bad(format!("`{value}` is not a road class (a letter A to H)")))?);
                }
                "speed" => spec_speed = Some(number()?),
                "length" => length = Some(number()?),
                "nmin" => options.n_min = number()?,
                "nmax" => options.n_max = number()?,
                "w" => options.waviness = number()?,
                "seed" => return Err(bad("each sample's seed comes from --seed and the sample index".into())),
                _ => {
                    return Err(bad(format!("unknown parameter `{key}` (known: class, speed, length, nmin, nmax, w)")));
                }
            }
        }
        options.class = class.ok_or_else(|| bad("a road class A to H is needed, e.g. iso8608:C".into()))?;
        options.speed = match (speed, spec_speed) {
            (Some(_), Some(_)) => return Err(bad("the speed is given twice (--speed and speed=)".into())),
            (Some(v), None) | (None, Some(v)) => v,
            (None, None) => DEFAULT_SPEED,
        };
        let run_length =
            if t_end.is_finite() && options.speed.is_finite() { (options.speed * t_end).ceil() } else { 0.0 };
        options.length = length.unwrap_or(run_length.max(MIN_ROAD_LENGTH));
        // Check the options once here; the batch would report them as the road of sample 0.
        let roads = Iso8608Roads { options, seed };
        let first = mechgen_runtime::road::Iso8608::new(roads.options_of(0, 0)).map_err(|e| bad(e.to_string()))?;
        let study = StudyRoads::Iso8608(roads);
        return Ok(RoadSetup { roads: study, speed: Some(options.speed), grid: first.grid_points() });
    }
    if speed.is_some() {
        return Err(bad("--speed applies to iso8608 roads only (give other roads their speed in the spec)".into()));
    }
    let road = road::parse(spec).map_err(|e| bad(e.to_string()))?;
    Ok(RoadSetup { roads: StudyRoads::Same(SameRoad(road)), speed: None, grid: 0 })
}

/// The metrics asked for (all the model supports when none are named).
pub(super) fn parse_metrics(entry: &ModelEntry, names: &[String]) -> Result<MetricSet, CliError> {
    let available = MetricSet::available(entry.info);
    if names.is_empty() {
        if available.is_empty() {
            return Err(CliError::Input(format!("model `{}` supports none of the metrics", entry.name())));
        }
        return Ok(available);
    }
    let mut set = MetricSet::EMPTY;
    for name in names.iter().map(|n| n.trim()) {
        let metric = Metric::from_name(name).ok_or_else(|| {
            let known: Vec<&str> = Metric::ALL.iter().map(|m| m.name()).collect();
            CliError::Input(format!("--metrics: unknown metric `{name}` (known: {})", known.join(", ")))
        })?;
        set = set.with(metric);
    }
    Ok(set)
}

/// The start state as the batch options hold it; a model with more coordinates than the batch
/// engine supports is refused by the engine itself.
fn initial_array(x0: &[f64]) -> Result<[f64; 2 * MAX_STEP_COORDINATES], CliError> {
    let mut initial = [0.0; 2 * MAX_STEP_COORDINATES];
    if x0.len() > initial.len() {
        return Err(CliError::Input(format!(
            "the model has {} coordinates; a study supports at most {MAX_STEP_COORDINATES}",
            x0.len() / 2
        )));
    }
    initial[..x0.len()].copy_from_slice(x0);
    Ok(initial)
}

/// The start state of `--initial` (already checked when the study started).
fn out_initial(args: &Args, info: &ModelInfo) -> Vec<f64> {
    super::simulate::initial_state(info, &args.initial).unwrap_or_default()
}

/// The start state by name, the values that are not zero (empty for a start at rest).
fn initial_by_name(info: &ModelInfo, x0: &[f64]) -> BTreeMap<String, f64> {
    let names =
        info.coordinates.iter().map(|c| c.to_string()).chain(info.coordinates.iter().map(|c| format!("{c}_dot")));
    names.zip(x0).filter(|(_, v)| **v != 0.0).map(|(n, v)| (n, *v)).collect()
}

/// Everything the summary JSON holds.
#[derive(Debug, Serialize)]
pub(super) struct Summary {
    model: String,
    samples: usize,
    seed: u64,
    /// The distribution of each varied parameter, as given.
    vary: BTreeMap<String, String>,
    /// The values of the parameters that are not varied (and the base of those that are).
    parameters: BTreeMap<String, f64>,
    road: String,
    /// ISO 8608 speed (m/s); null for other roads.
    speed: Option<f64>,
    t_end: f64,
    dt: f64,
    warmup: f64,
    /// The start state, coordinates and velocities that are not zero (absent for a start at rest).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    initial: BTreeMap<String, f64>,
    /// Threads asked for (0: all) and used.
    threads: usize,
    threads_used: usize,
    lanes: usize,
    steps_per_sample: u64,
    /// Statistics of each metric over the samples that did not fail (null when all failed).
    metrics: BTreeMap<String, Option<MetricSummary>>,
    failures: usize,
    /// The first failures (all are in the CSV).
    failed_samples: Vec<FailureSummary>,
    wall_time_s: f64,
    pub(super) throughput: Throughput,
}

#[derive(Debug, Serialize)]
struct MetricSummary {
    unit: &'static str,
    count: usize,
    mean: f64,
    std: f64,
    p5: f64,
    p50: f64,
    p95: f64,
    min: f64,
    max: f64,
}

#[derive(Debug, Serialize)]
struct FailureSummary {
    sample: usize,
    t: f64,
    status: &'static str,
    state: Vec<f64>,
}

#[derive(Debug, Serialize)]
pub(super) struct Throughput {
    pub(super) samples_per_s: f64,
    pub(super) sample_steps_per_s: f64,
}

fn summarize(
    args: &Args,
    entry: &ModelEntry,
    values: &[f64],
    speed: Option<f64>,
    out: &BatchOutput,
    wall: f64,
) -> Summary {
    let info = entry.info;
    let vary = args
        .vary
        .iter()
        .filter_map(|s| s.split_once('='))
        .map(|(n, d)| (n.trim().to_string(), d.trim().to_string()))
        .collect();
    let parameters = info.parameters.iter().zip(values).map(|(p, &v)| (p.name.to_string(), v)).collect();
    let metrics = out
        .metrics
        .iter()
        .map(|m| {
            let s = out.stats(m).map(|s| MetricSummary {
                unit: m.unit(),
                count: s.count,
                mean: s.mean,
                std: s.std,
                p5: s.p5,
                p50: s.p50,
                p95: s.p95,
                min: s.min,
                max: s.max,
            });
            (m.name().to_string(), s)
        })
        .collect();
    let failed_samples = out
        .failures()
        .take(LISTED_FAILURES)
        .map(|f| FailureSummary { sample: f.sample, t: f.t, status: failure_name(f), state: f.state.clone() })
        .collect();
    let wall_s = wall.max(1e-9);
    Summary {
        model: info.name.to_string(),
        samples: args.samples,
        seed: args.seed,
        vary,
        parameters,
        road: args.road.clone(),
        speed,
        t_end: args.t_end,
        dt: args.dt,
        warmup: args.warmup,
        initial: initial_by_name(info, &out_initial(args, info)),
        threads: args.threads,
        threads_used: out.threads,
        lanes: out.lanes,
        steps_per_sample: out.steps,
        metrics,
        failures: out.failure_count(),
        failed_samples,
        wall_time_s: wall,
        throughput: Throughput {
            samples_per_s: args.samples as f64 / wall_s,
            sample_steps_per_s: args.samples as f64 * out.steps as f64 / wall_s,
        },
    }
}

/// What a failed sample reports in the outputs: the model's status, or that a parameter draw was outside
/// its range (the sample did not run).
fn failure_name(f: &mechgen::runtime::batch::SampleFailure) -> &'static str {
    if f.parameter.is_some() { "parameter outside its range" } else { f.status.name() }
}

/// One row per sample: index, the varied parameters, the metrics, the status and the failure time,
/// headed `name [unit]` where the unit is known.
fn per_sample_csv(entry: &ModelEntry, base: &[f64], variations: &[Variation], seed: u64, out: &BatchOutput) -> String {
    let info = entry.info;
    let mut text = String::from("sample");
    for v in variations {
        let p = &info.parameters[v.param];
        text.push(',');
        text.push_str(&units::header(p.name, p.unit));
    }
    for m in out.metrics.iter() {
        text.push(',');
        text.push_str(&units::header(m.name(), m.unit()));
    }
    text.push_str(",status,");
    text.push_str(&units::header("t_fail", "s"));
    text.push('\n');
    let mut values = base.to_vec();
    for (i, result) in out.samples.iter().enumerate() {
        values.copy_from_slice(base);
        Variation::apply(variations, seed, i, &mut values);
        text.push_str(&i.to_string());
        for v in variations {
            text.push(',');
            text.push_str(&exact(values[v.param]));
        }
        match result {
            Ok(metrics) => {
                for m in out.metrics.iter() {
                    text.push(',');
                    text.push_str(&metrics.get(m).map(exact).unwrap_or_default());
                }
                text.push_str(",ok,\n");
            }
            Err(f) => {
                text.push_str(&",".repeat(out.metrics.len()));
                text.push_str(&format!(",{},{}\n", failure_name(f), exact(f.t)));
            }
        }
    }
    text
}

/// A histogram of every metric (angles in degrees): the outline of the bars, and the median dashed. A
/// far tail ([`plot::robust_range`]) is left off the bins and counted in the panel's title; a metric
/// that is the same for every sample, or that no sample has, is left out and noted under the title.
fn histograms(args: &Args, model: &str, out: &BatchOutput) -> Figure {
    let mut panels = Vec::new();
    let mut notes = Vec::new();
    for (k, m) in out.metrics.iter().enumerate() {
        let (factor, unit) = units::plotted(m.unit());
        let raw = out.values(m);
        let values: Vec<f64> = raw.iter().map(|v| v * factor).collect();
        let (Some((min, max)), Some(stats)) = (plot::finite_range(values.iter().copied()), out.stats(m)) else {
            notes.push(format!("{}: no sample finished", m.name()));
            continue;
        };
        let pretty = units::pretty(unit);
        if let Some(v) = plot::constant_value(&raw) {
            notes.push(format!("{} = {} {pretty} in every sample", m.name(), rounded(v * factor, 4)));
            continue;
        }
        let mut panel = Panel::new(units::axis(m.description(), unit), "Count [samples per bin]".to_string());
        let (lo, hi) = plot::padded(plot::robust_range(&values).unwrap_or((min, max)), 0.02);
        let inside: Vec<f64> = values.iter().copied().filter(|v| (lo..=hi).contains(v)).collect();
        let beyond = values.len() - inside.len();
        panel.title = Some(if beyond == 0 {
            m.name().to_string()
        } else {
            let span = if min < lo && max > hi {
                format!("{} to {}", rounded(min, 3), rounded(max, 3))
            } else if max > hi {
                format!("up to {}", rounded(max, 3))
            } else {
                format!("down to {}", rounded(min, 3))
            };
            format!("{} ({beyond} beyond the axis, {span} {pretty})", m.name())
        });
        let bins = ((inside.len() as f64).sqrt().round() as usize).clamp(5, 60);
        let width = (hi - lo) / bins as f64;
        let mut counts = vec![0usize; bins];
        for v in &inside {
            counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
        }
        let (mut x, mut y) = (vec![lo], vec![0.0]);
        for (j, &c) in counts.iter().enumerate() {
            let left = lo + j as f64 * width;
            x.extend([left, left + width]);
            y.extend([c as f64, c as f64]);
        }
        x.push(hi);
        y.push(0.0);
        let top = counts.iter().copied().max().unwrap_or(1) as f64;
        let median = stats.p50 * factor;
        panel.x_range = Some((lo, hi));
        panel.y_range = Some((0.0, 1.08 * top));
        panel.series.push(Series::line(format!("{} samples", values.len()), x, y, PALETTE[k % PALETTE.len()]));
        panel.series.push(
            Series::line(format!("median {} {pretty}", rounded(median, 4)), vec![median; 2], vec![0.0, top], MEDIAN)
                .dashed()
                .width(1),
        );
        panels.push(panel);
    }
    let columns = match panels.len() {
        0..=3 => panels.len(),
        4 => 2,
        _ => 3,
    };
    let title = format!("{}: {} samples, road {}, seed {}", model, args.samples, args.road, args.seed);
    let mut figure = Figure::new(title, columns, (560, 380), panels);
    let shown = out.metrics.iter().map(|m| (m.unit(), units::plotted(m.unit()).1));
    figure.notes.extend(units::conversion_note(shown, "the summary and the CSV"));
    figure.notes.extend(notes);
    figure
}
