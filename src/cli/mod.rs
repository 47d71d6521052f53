//! The `mechgen` command line: argument definitions, the error type every subcommand returns, and
//! dispatch. Each subcommand lives in its own file; the files without a subcommand are shared helpers.
//!
//! It is a module of the library (the binary `src/main.rs` only parses and reports) so that the Python
//! bindings run exactly what the commands run: `montecarlo::run` and `merge::run` take the same
//! arguments as `mechgen montecarlo` and `mechgen merge`.

use std::fmt;

use clap::{Parser, Subcommand};

pub mod bench;
pub mod build;
pub mod eval;
pub mod figures;
pub mod fmu;
pub mod generate;
pub mod interrupt;
pub mod merge;
pub mod models;
pub mod modes;
pub mod montecarlo;
pub mod response;
pub mod shards;
pub mod simulate;
pub mod sweep;

mod files;
mod fmu_build;
mod format;
mod limits;
mod output;
mod plot;
mod progress;
pub mod source;
mod summary;
mod units;

/// Turns declared mechanisms into fast solvers, and runs the shipped ones.
#[derive(Debug, Parser)]
#[command(name = "mechgen", version, propagate_version = true)]
#[command(
    after_help = "Exit status: 0 on success; 2 on bad input (arguments, models, parameters, road specs, files);\n\
                        1 when a simulation fails numerically. Errors are one line on stderr."
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the registered models (one line each).
    Models(models::Args),
    /// Simulate a model driven by a road; write the run as CSV, optionally a plot and a summary.
    Simulate(simulate::Args),
    /// Kinematic sweep: every output against wheel travel zu, with zs = 0 and all velocities zero.
    Sweep(sweep::Args),
    /// Redraw the paper's Figs. 6-9 for every registered model that has the outputs they need.
    Figures(figures::Args),
    /// Accelerations and outputs of a model or a `.mech` declaration at the states of a CSV file.
    Eval(eval::Args),
    /// Emit the Rust solver of a `.mech` declaration.
    Generate(generate::Args),
    /// Export a model or a `.mech` declaration as an FMI 2.0 FMU (Co-Simulation and Model Exchange).
    Fmu(fmu::Args),
    /// Compile a solver into a shared library with a C ABI and write its C header, for another program.
    Build(build::Args),
    /// Monte-Carlo study: many runs with varied parameters and random roads, in SIMD lanes on every core.
    Montecarlo(montecarlo::Args),
    /// Merge the parts of a sharded Monte-Carlo study into the summary, CSV and plot of the whole study.
    Merge(merge::Args),
    /// Static equilibrium and modes: natural frequencies, damping ratios and shapes, from the exact Jacobians.
    Modes(modes::Args),
    /// Frequency responses from the road to body acceleration, tyre load and suspension travel (linearised).
    Response(response::Args),
    /// Measure a model here: ns per rhs and per RK4 step, batch throughput on one and on all cores.
    Bench(bench::Args),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Models(args) => models::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Figures(args) => figures::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Generate(args) => generate::run(&args),
        Command::Fmu(args) => fmu::run(&args),
        Command::Build(args) => build::run(&args),
        Command::Montecarlo(args) => montecarlo::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Modes(args) => modes::run(&args),
        Command::Response(args) => response::run(&args),
        Command::Bench(args) => bench::run(&args),
    }
}

/// Why a command failed. Every message is one line; `main` prints it after `error: `.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CliError {
    /// Bad input: arguments, model or parameter names, road specs, input or output files (exit 2).
    Input(String),
    /// A simulation failed numerically; the message names the time and the state (exit 1).
    Numerical(String),
}

impl CliError {
    /// Bad input, from anything printable.
    pub fn input(message: impl fmt::Display) -> Self {
        Self::Input(one_line(&message.to_string()))
    }

    /// The process exit status for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Input(_) => 2,
            Self::Numerical(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(m) | Self::Numerical(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for CliError {}

/// Prints a line on stdout; a closed pipe (`mechgen figures -o x | head -1`) is not an error.
pub fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}").and_then(|()| out.flush());
}

/// Writes a result to standard output whole; a reader that stops early (`| head`) is not an error,
/// any other failure (`> /dev/full`) is.
pub fn print_all(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::Input(format!("cannot write to standard output: {}", files::describe(&e))))
        }
        _ => Ok(()),
    }
}

/// A message safe to print on a terminal: control characters that came from a file or an argument
/// (a NUL, an escape sequence that would recolour the terminal) are shown escaped (`\u{1b}`).
pub fn printable(message: &str) -> String {
    message.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}

/// Joins the lines of a message (some library errors span several) so the report stays one line.
fn one_line(message: &str) -> String {
    let parts: Vec<&str> = message.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    parts.join("; ")
}

/// Renders a clap usage error as one line: the message, its tips, and where to find help.
pub fn clap_error_line(error: &clap::Error, subcommand: Option<&str>) -> String {
    let text = error.render().to_string();
    let mut paragraphs: Vec<Vec<&str>> = vec![Vec::new()];
    for line in text.lines() {
        if line.trim().is_empty() {
            paragraphs.push(Vec::new());
        } else if let Some(last) = paragraphs.last_mut() {
            last.push(line.trim());
        }
    }
    let mut message = String::new();
    let mut tips = Vec::new();
    for p in paragraphs.iter().filter(|p| !p.is_empty()) {
        let first = p[0];
        if first.starts_with("Usage:") || first.starts_with("For more information") {
            continue;
        }
        if message.is_empty() {
            let head = first.strip_prefix("error:").unwrap_or(first).trim();
            message =
                if p.len() > 1 && head.ends_with(':') { format!("{head} {}", p[1..].join(", ")) } else { p.join(" ") };
            message = message.strip_prefix("error:").unwrap_or(&message).trim().to_string();
        } else {
            tips.extend(p.iter().map(|l| l.to_string()));
        }
    }
    let help = match subcommand {
        Some(s) => format!("see `mechgen {s} --help`"),
        None => "see `mechgen --help`".to_string(),
    };
    tips.push(help);
    format!("{message} ({})", tips.join("; "))
}
