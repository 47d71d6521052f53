//! The resource limits of the command line: how much work, memory and input one command may ask for.
//! Each is stated in its subcommand's `--help` and in README's command-line section; going past one is
//! a one-line input error that names the limit (exit status 2), checked before any work starts.

use super::CliError;
use super::format::short;

/// Most samples of a Monte-Carlo study (each keeps its metrics, and a row of the per-sample CSV).
pub const MAX_SAMPLES: usize = 1_000_000;
/// Most steps of one run: a fixed-step `simulate` and every sample of a `montecarlo` study. It is the
/// step budget `simulate` gives DOPRI5 too, whose steps cannot be counted in advance.
pub const MAX_STEPS: u64 = 10_000_000;
/// Most work of one study: samples x (steps per sample + the grid points of each sample's own road),
/// since synthesising a road costs about as much per grid point as a step of the model.
pub const MAX_WORK: f64 = 1e10;
/// Most points of a kinematic sweep.
pub const MAX_SWEEP_POINTS: usize = 1_000_000;
/// Most recorded points of one `simulate` run (each row of the CSV; about 100 bytes of memory each).
pub const MAX_RECORDS: f64 = 1e7;
/// Most bytes read from a `.mech` declaration.
pub const MAX_MECH_BYTES: u64 = 1 << 20;
/// Most bytes read from a states CSV (`eval --states`).
pub const MAX_STATES_BYTES: u64 = 16 << 20;

/// Steps of a fixed-step run over `duration` seconds at `dt`, as the integrators count them; `None`
/// when the options are not finite and positive (their own checks report that).
fn steps(duration: f64, dt: f64) -> Option<f64> {
    (duration.is_finite() && duration > 0.0 && dt.is_finite() && dt > 0.0).then(|| (duration / dt - 1e-9).ceil())
}

/// A whole count in full (`10000001`, not `1e7`), or in short notation when it is too large to read.
fn count(n: f64) -> String {
    if n.is_finite() && n < 1e15 { format!("{n:.0}") } else { short(n) }
}

/// Checks the steps of a fixed-step run of `duration` seconds at `dt`; `what` names the window
/// (`--t-end 1e4 - --t0 0`).
pub fn check_steps(what: &str, duration: f64, dt: f64) -> Result<(), CliError> {
    match steps(duration, dt) {
        Some(n) if n > MAX_STEPS as f64 => Err(CliError::Input(format!(
            "{what} at --dt {} is {} steps, more than the limit of {MAX_STEPS} steps per run",
            short(dt),
            count(n)
        ))),
        _ => Ok(()),
    }
}

/// Checks the size of a study before anything is built: the samples, the steps per sample and the
/// sample-steps of `samples` runs of `t_end` at `dt`.
pub fn check_study(samples: usize, t_end: f64, dt: f64) -> Result<(), CliError> {
    if samples > MAX_SAMPLES {
        return Err(CliError::Input(format!("--samples {samples} is more than the limit of {MAX_SAMPLES} samples")));
    }
    check_steps(&format!("--t-end {}", short(t_end)), t_end, dt)?;
    check_work(samples, t_end, dt, 0)
}

/// Checks the work of a study whose samples each synthesise a road of `grid` points.
pub fn check_work(samples: usize, t_end: f64, dt: f64, grid: usize) -> Result<(), CliError> {
    let n = steps(t_end, dt).unwrap_or(1.0).max(1.0);
    let work = samples as f64 * (n + grid as f64);
    if work > MAX_WORK {
        let per_sample = if grid > 0 {
            format!("({} steps + {grid} road grid points)", count(n))
        } else {
            format!("{} steps", count(n))
        };
        return Err(CliError::Input(format!(
            "--samples {samples} x {per_sample} is {} units of work, more than the limit of {} per study",
            short(work),
            short(MAX_WORK)
        )));
    }
    Ok(())
}

/// Checks the recorded points of a run of `duration` seconds every `interval`.
pub fn check_records(duration: f64, interval: f64) -> Result<(), CliError> {
    let records = (duration / interval).floor() + 2.0;
    if records > MAX_RECORDS {
        return Err(CliError::Input(format!(
            "--output-interval {} over {} s gives {} recorded points, more than the limit of {}",
            short(interval),
            short(duration),
            count(records),
            short(MAX_RECORDS)
        )));
    }
    Ok(())
}

/// The cores of this machine (1 when the system does not say).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

/// The threads to use for `--threads asked` (0: one per core), and the note to print once the work
/// has run when they were capped: more than the cores are capped to them, since extra threads only
/// compete for the same cores and the results do not depend on the threads.
pub fn threads(asked: usize) -> (usize, Option<String>) {
    let cores = cores();
    if asked > cores {
        (cores, Some(format!("note: --threads {asked} is more than the {cores} cores here; used {cores}")))
    } else {
        (asked, None)
    }
}
