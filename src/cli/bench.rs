//! `mechgen bench`: how fast a registered model runs here, measured in one run of the binary: ns per
//! right-hand side (through the `Model` trait and bare), ns per fused RK4 step (inputs given, and with
//! the job's road evaluated), and the throughput of a stated batch job on one and on every core (see
//! [`mechgen::bench`] for the jobs and what each figure is).

use mechgen::bench::{BenchJob, BenchOptions, BenchReport};
use mechgen::registry::{self, LANE_WIDTHS};
use mechgen::runtime::batch::StudyRoads;
use mechgen::runtime::road::{self, Iso8608};

use super::CliError;
use super::format::short;
use super::limits::{MAX_SAMPLES, MAX_STEPS, MAX_WORK};
use super::montecarlo::{parse_metrics, parse_simd, study_roads};

/// Arguments of `mechgen bench`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Jobs (the batch every sample runs; seed 1):\n  \
    step (default): 1024 samples x 10 s at dt = 1 ms; ms, mu, ks, bs, kt, ktl, bt (those the model has) uniform \
    within +-10 %; road step:t0=1,t1=1.01,h=0.05+step:t0=6,t1=6.01,h=-0.05; metric suspension_travel_max\n  \
    iso: 1024 samples x 10 s at dt = 1 ms; each sample its own ISO 8608 class C road at 20 m/s; every metric\n\
    --road, --metrics, --samples and --t-end replace the job's own; the report's job description says so.")]
pub struct Args {
    /// The model: `--model NAME` (see `mechgen models`) or `--mech FILE.mech`.
    #[command(flatten)]
    pub source: super::source::ModelSource,
    /// The batch job: `step` or `iso`.
    #[arg(long, value_name = "JOB", default_value = "step")]
    pub job: String,
    /// Replace the job's road (a road spec, as for `montecarlo --road`).
    #[arg(long, value_name = "SPEC")]
    pub road: Option<String>,
    /// Replace the job's metrics (comma-separated names, as for `montecarlo --metrics`).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub metrics: Vec<String>,
    /// Replace the job's number of samples.
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
    /// Replace the job's simulated time per sample (s).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub t_end: Option<f64>,
    /// Lanes per SIMD vector of the batches (1, 4 or 8); probed when not given.
    #[arg(long, value_name = "L")]
    pub lanes: Option<usize>,
    /// Threads of the all-core batch (default: every core).
    #[arg(long, value_name = "T", default_value_t = 0)]
    pub threads: usize,
    /// Instruction set of the batches and the lane step: auto (the widest this CPU has for a model
    /// compiled for the AVX registers, as the shipped ones are, else portable), portable, avx2 or
    /// avx512.
    #[arg(long, value_name = "PATH", default_value = "auto")]
    pub simd: String,
    /// Print one JSON object (rhs_ns, rhs_bare_ns, rk4_step_ns, rk4_step_road_ns, rk4_step_lanes_ns,
    /// engine_overhead, batch_sample_steps_per_s_1t, batch_sample_steps_per_s, lanes, threads, simd, job).
    #[arg(long)]
    pub json: bool,
    /// Tiny workloads (for tests; the figures mean little).
    #[arg(long, hide = true)]
    pub quick: bool,
}

/// Runs `mechgen bench`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let entry = args.source.entry()?;
    let simd = parse_simd(&args.simd)?;
    let options =
        BenchOptions { job: job(&entry, args)?, lanes: args.lanes, threads: args.threads, simd, quick: args.quick };
    if let Some(l) = args.lanes.filter(|l| !LANE_WIDTHS.contains(l)) {
        return Err(CliError::Input(format!("--lanes must be 1, 4 or 8, got {l}")));
    }
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    if args.threads > cores {
        return Err(CliError::Input(format!("--threads {} is more than this machine's {cores} cores", args.threads)));
    }
    let report = entry.bench(&options).map_err(CliError::input)?;
    let text = if args.json { json(&report) } else { table(entry.name(), &report) };
    // The figures are the result: a failed write is an error (unlike `say`'s report lines).
    super::print_all(&format!("{text}\n"))
}

/// The job of the arguments: `--job`, with `--road`, `--metrics`, `--samples` and `--t-end` replacing
/// its own.
fn job(entry: &registry::ModelEntry, args: &Args) -> Result<BenchJob, CliError> {
    let mut job = match args.job.as_str() {
        "step" => BenchJob::step(entry.info),
        "iso" => BenchJob::iso(entry.info),
        other => return Err(CliError::Input(format!("--job `{other}` is not a job (known: step, iso)"))),
    }
    .map_err(CliError::input)?;
    let mut changes = Vec::new();
    if let Some(n) = args.samples {
        if n == 0 || n > MAX_SAMPLES {
            return Err(CliError::Input(format!("--samples must be between 1 and {MAX_SAMPLES}, got {n}")));
        }
        job.samples = n;
        changes.push(format!("{n} samples"));
    }
    if let Some(t) = args.t_end {
        let steps = t / job.dt;
        if !(t.is_finite() && t > 0.0 && steps <= MAX_STEPS as f64) {
            return Err(CliError::Input(format!(
                "--t-end must be positive and at most {} s at dt = 1 ms, got {}",
                short(MAX_STEPS as f64 * job.dt),
                short(t)
            )));
        }
        job.t_end = t;
        changes.push(format!("t_end {} s", short(t)));
    }
    if let Some(spec) = &args.road {
        let setup = study_roads(spec, None, job.t_end, job.seed)?;
        job.road = match &setup.roads {
            StudyRoads::Iso8608(r) => Box::new(
                Iso8608::new(r.options_of(0, 0)).map_err(|e| CliError::Input(format!("--road `{spec}`: {e}")))?,
            ),
            StudyRoads::Same(_) => road::parse(spec).map_err(|e| CliError::Input(format!("--road `{spec}`: {e}")))?,
        };
        job.roads = setup.roads;
        changes.push(format!("road {spec}"));
    }
    if !args.metrics.is_empty() {
        job.metrics = parse_metrics(entry, &args.metrics)?;
        changes.push(format!("metrics {}", args.metrics.join(",")));
    }
    let work = job.samples as f64 * (job.t_end / job.dt);
    if work > MAX_WORK {
        return Err(CliError::Input(format!(
            "the job is {} sample-steps, more than the limit of {}",
            short(work),
            short(MAX_WORK)
        )));
    }
    if !changes.is_empty() {
        job.description = format!("{} [changed: {}]", job.description, changes.join("; "));
        job.name = format!("{}*", job.name);
    }
    Ok(job)
}

/// The figures as one JSON object.
fn json(r: &BenchReport) -> String {
    serde_json::json!({
        "rhs_ns": r.rhs_ns,
        "rhs_bare_ns": r.rhs_bare_ns,
        "rk4_step_ns": r.rk4_step_ns,
        "rk4_step_road_ns": r.rk4_step_road_ns,
        "rk4_step_lanes_ns": r.rk4_step_lanes_ns,
        "engine_overhead": r.engine_overhead(),
        "batch_sample_steps_per_s_1t": r.batch_sample_steps_per_s_1t,
        "batch_sample_steps_per_s": r.batch_sample_steps_per_s,
        "lanes": r.lanes,
        "threads": r.threads,
        "simd": r.simd.name(),
        "job": {"name": r.job.0, "description": r.job.1, "samples": r.batch.0, "steps_per_sample": r.batch.1},
    })
    .to_string()
}

fn table(name: &str, r: &BenchReport) -> String {
    let (samples, steps) = r.batch;
    let probe = r.probe.map_or_else(
        || format!("given: {} lanes", r.lanes),
        |p| {
            let list: Vec<String> =
                LANE_WIDTHS.iter().zip(p).map(|(l, rate)| format!("{l} lanes {}", short(rate))).collect();
            format!("probed, sample-steps/s on 1 thread: {}", list.join(", "))
        },
    );
    let rows = [
        ("rhs_ns", short(r.rhs_ns), "ns per Model::accelerations, 4096 fixed states, minimum over passes".to_string()),
        (
            "rhs_bare_ns",
            r.rhs_bare_ns.map_or_else(|| "-".to_string(), short),
            "ns per emitted rhs on arrays (a loaded solver: its C function), the same states (- for a hand-written model)".to_string(),
        ),
        ("rk4_step_ns", short(r.rk4_step_ns), "ns per fused step_rk4, inputs given, f64".to_string()),
        (
            "rk4_step_road_ns",
            short(r.rk4_step_road_ns),
            "the same with the job's road evaluated twice per step".to_string(),
        ),
        (
            "batch_sample_steps_per_s_1t",
            short(r.batch_sample_steps_per_s_1t),
            format!("{samples} samples x {steps} steps, {} lanes, 1 thread, best of 3 runs", r.lanes),
        ),
        (
            "batch_sample_steps_per_s",
            short(r.batch_sample_steps_per_s),
            format!(
                "the same on {} threads ({:.2} x one thread)",
                r.threads,
                r.batch_sample_steps_per_s / r.batch_sample_steps_per_s_1t
            ),
        ),
        (
            "engine_overhead",
            format!("{:.3}", r.engine_overhead()),
            "batch time per sample-step / fused step time per sample at the same lanes - 1 (1 thread)".to_string(),
        ),
        ("lanes", String::new(), probe),
        ("simd", r.simd.name().to_string(), "instruction set of the batches and of the lane step".to_string()),
        ("job", r.job.0.clone(), r.job.1.clone()),
    ];
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let value_width = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    let mut lines = vec![format!("{name}:")];
    lines.extend(rows.iter().map(|(k, v, note)| format!("  {k:<width$}  {v:>value_width$}  {note}")));
    lines.join("\n")
}
