//! `mechgen merge`: puts the parts of a sharded Monte-Carlo study (`mechgen montecarlo --shard I/N`)
//! back together and writes the summary, the per-sample CSV and the histograms that the single run of
//! the same study writes, bit for bit, through the same code (`montecarlo::write_outputs`).
//!
//! Only the record of how the study ran differs: `wall_time_s` is the sum of the parts' times (their
//! compute time), the throughput follows from it, `threads` is the parts' `--threads` (0 where they
//! differ), and `threads_used` and `lanes` are the largest of the parts'.

use std::path::PathBuf;

use super::CliError;
use super::format::short;
use super::montecarlo::{self, Setup};
use super::output::{self, Outputs};
use super::plot;
use super::shards::{self, Merged};

const HELP: &str = "\
The parts must be every shard 0/N .. N-1/N of one study (same model, samples, seed, --vary, --param,
road, times, metrics, and written by this version of mechgen), each once; a part of another study, a
missing or repeated shard and a truncated or malformed part are refused (exit status 2) before
anything is written. Exit status 1 when some samples failed; the outputs are still written and list
them, as `mechgen montecarlo` does.";

/// Arguments of `mechgen merge`.
#[derive(Debug, clap::Args)]
#[command(after_help = HELP)]
pub struct Args {
    /// The part files written by `mechgen montecarlo --shard I/N -o PART`, in any order.
    #[arg(value_name = "PART", required = true)]
    pub parts: Vec<PathBuf>,
    /// Where to write the summary (JSON).
    #[arg(short, long, value_name = "SUMMARY.json")]
    pub output: PathBuf,
    /// Also write one row per sample (CSV).
    #[arg(long, value_name = "PER_SAMPLE.csv")]
    pub csv: Option<PathBuf>,
    /// Also plot histograms of the metrics (.png or .svg).
    #[arg(long, value_name = "HIST.png")]
    pub plot: Option<PathBuf>,
}

/// Runs `mechgen merge`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let done = merge(args)?;
    super::say(&done.line);
    done.failed.map_or(Ok(()), Err)
}

/// Merges the parts of `args` and writes the outputs, without printing (what `mechgen merge` and the
/// Python `mechgen.merge` do).
pub fn merge(args: &Args) -> Result<montecarlo::Done, CliError> {
    if let Some(p) = &args.plot {
        plot::PlotFormat::of(p)?;
    }
    let mut outputs = Outputs::new();
    for p in &args.parts {
        outputs.input(p.display().to_string(), p);
    }
    let mut summary_out = outputs.create("-o", &args.output)?;
    let mut csv_out = args.csv.as_deref().map(|p| outputs.create("--csv", p)).transpose()?;
    let mut plot_out = args.plot.as_deref().map(|p| outputs.create("--plot", p)).transpose()?;

    let parts =
        args.parts.iter().map(|p| shards::read_part(p).map(|part| (p.clone(), part))).collect::<Result<Vec<_>, _>>()?;
    let count = parts.len();
    let merged = shards::merge(parts)?;
    let study = study_args(&merged, args);
    let setup = Setup::new(&study).map_err(|e| CliError::Input(format!("the parts' study: {e}")))?;
    let out = merged.output(setup.entry.info, setup.options.metrics)?;
    let wall = merged.run.wall_time_s;
    let summary =
        montecarlo::write_outputs(&study, &setup, &out, wall, [&mut summary_out], csv_out.as_mut(), plot_out.as_mut())?;
    let mut written = vec![summary_out.path().display().to_string()];
    written.extend(csv_out.iter().chain(&plot_out).map(|o| o.path().display().to_string()));
    output::commit_all(std::iter::once(summary_out).chain(csv_out).chain(plot_out))?;

    let failures = out.failure_count();
    let line = format!(
        "{}: merged {count} parts of {} samples x {} steps ({} s of compute, {} sample-steps/s), {failures} \
         failed; wrote {}",
        setup.entry.info.name,
        study.samples,
        out.steps,
        short(wall),
        short(summary.throughput.sample_steps_per_s),
        written.join(", ")
    );
    let failed = out.failures().next().map(|first| {
        CliError::Numerical(format!(
            "{failures} of {} samples failed (the outputs list them); the first: {first}",
            study.samples
        ))
    });
    Ok(montecarlo::Done { line, failed })
}

/// The `mechgen montecarlo` arguments of the parts' study (the outputs those of the merge).
fn study_args(merged: &Merged, args: &Args) -> montecarlo::Args {
    let s = &merged.study;
    montecarlo::Args {
        source: super::source::ModelSource {
            model: s.mech.is_none().then(|| s.model.clone()),
            mech: s.mech.as_ref().map(std::path::PathBuf::from),
        },
        initial: s.initial.clone(),
        samples: s.samples,
        seed: s.seed,
        vary: s.vary.clone(),
        params: s.params.clone(),
        road: s.road.clone(),
        speed: s.speed.map(|v| v.0),
        t_end: s.t_end.0,
        dt: s.dt.0,
        warmup: s.warmup.0,
        metrics: s.metrics.clone(),
        threads: merged.run.threads,
        lanes: merged.run.lanes,
        output: args.output.clone(),
        csv: args.csv.clone(),
        plot: args.plot.clone(),
        simd: "auto".to_string(),
        shard: None,
    }
}
