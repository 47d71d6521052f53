//! `mechgen bench`: how fast a registered model runs here, measured in one run of the binary: ns per
//! right-hand side, ns per fused RK4 step with road input, and batch throughput on one and on every
//! core (see [`mechgen::registry::BenchReport`] for what each figure is).

use mechgen::registry::{self, BenchOptions, BenchReport, LANE_WIDTHS};

use super::CliError;
use super::format::short;

/// Arguments of `mechgen bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model to measure (see `mechgen models`).
    #[arg(long, value_name = "NAME")]
    pub model: String,
    /// Print one JSON object with the keys rhs_ns, rk4_step_ns, batch_sample_steps_per_s_1t and
    /// batch_sample_steps_per_s.
    #[arg(long)]
    pub json: bool,
    /// Tiny workloads (for tests; the figures mean little).
    #[arg(long, hide = true)]
    pub quick: bool,
}

/// Runs `mechgen bench`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let entry = registry::entry(&args.model).map_err(CliError::input)?;
    let report = entry.bench(&BenchOptions { quick: args.quick }).map_err(CliError::input)?;
    let text = if args.json { json(&report) } else { table(entry.name(), &report) };
    // The figures are the result: a failed write is an error (unlike `say`'s report lines).
    super::print_all(&format!("{text}\n"))
}

/// The four figures as one JSON object.
fn json(r: &BenchReport) -> String {
    serde_json::json!({
        "rhs_ns": r.rhs_ns,
        "rk4_step_ns": r.rk4_step_ns,
        "batch_sample_steps_per_s_1t": r.batch_sample_steps_per_s_1t,
        "batch_sample_steps_per_s": r.batch_sample_steps_per_s,
    })
    .to_string()
}

fn table(name: &str, r: &BenchReport) -> String {
    let (samples, steps) = r.batch;
    let probe: Vec<String> =
        LANE_WIDTHS.iter().zip(r.probe).map(|(l, rate)| format!("{l} lanes {}", short(rate))).collect();
    let rows = [
        ("rhs_ns", short(r.rhs_ns), "ns per Model::accelerations, 4096 fixed states, minimum over passes".to_string()),
        ("rk4_step_ns", short(r.rk4_step_ns), "ns per fused step_rk4 with two road evaluations, f64".to_string()),
        (
            "batch_sample_steps_per_s_1t",
            short(r.batch_sample_steps_per_s_1t),
            format!("{samples} samples x {steps} steps, ISO 8608 C each, {} lanes, 1 thread", r.lanes),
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
        ("lane probe", String::new(), format!("sample-steps/s on 1 thread: {}", probe.join(", "))),
    ];
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let value_width = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    let mut lines = vec![format!("{name}:")];
    lines.extend(rows.iter().map(|(k, v, note)| format!("  {k:<width$}  {v:>value_width$}  {note}")));
    lines.join("\n")
}
