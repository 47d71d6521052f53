//! `mechgen generate FILE.mech [-o OUT.rs]`: the emitted Rust of a declared mechanism.

use std::io::Write as _;
use std::path::PathBuf;

use super::CliError;
use super::files;
use super::limits::MAX_MECH_BYTES;
use super::output::{self, Outputs};

/// Arguments of `mechgen generate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The declaration: a regular file or a pipe of at most 1 MiB of UTF-8 text.
    pub file: PathBuf,
    /// Where to write the Rust source (standard output when absent).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The path at which the emitted code reaches the runtime: `mechgen::runtime` (the default) for a
    /// crate that depends on `mechgen`, `mechgen_runtime` for one that depends on `mechgen-runtime`
    /// alone (a `no_std` or embedded build).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_RUNTIME)]
    pub runtime_path: String,
}

/// Where emitted code finds the runtime unless told otherwise.
pub const DEFAULT_RUNTIME: &str = "mechgen::runtime";

/// Reads a `.mech` file (at most [`MAX_MECH_BYTES`]); a missing, unreadable or oversized file is bad
/// input.
pub fn read_mech(path: &std::path::Path) -> Result<String, CliError> {
    files::read_input(path, MAX_MECH_BYTES, ".mech files")
}

/// The one-line form of the first declaration error (all of them are on stderr's single line).
pub fn mech_error(errors: Vec<mechgen::codegen::FileError>) -> CliError {
    let first = errors.first().map(ToString::to_string).unwrap_or_else(|| "invalid declaration".into());
    let more = errors.len().saturating_sub(1);
    if more > 0 { CliError::input(format!("{first} (and {more} more)")) } else { CliError::input(first) }
}

/// Runs `mechgen generate`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let mut outputs = Outputs::new();
    outputs.input(args.file.display().to_string(), &args.file);
    let out = args.output.as_deref().map(|p| outputs.create("-o", p)).transpose()?;
    let text = read_mech(&args.file)?;
    let origin = args.file.display().to_string();
    let mut command = match &args.output {
        Some(out) => format!("mechgen generate {origin} -o {}", out.display()),
        None => format!("mechgen generate {origin}"),
    };
    if args.runtime_path != DEFAULT_RUNTIME {
        command.push_str(&format!(" --runtime-path {}", args.runtime_path));
    }
    let code = mechgen::codegen::generate_file(&text, &origin, &command, &args.runtime_path).map_err(mech_error)?;
    match out {
        Some(mut out) => {
            out.write_with(|f| f.write_all(code.as_bytes()))?;
            output::commit_all([out])
        }
        None => super::print_all(&code),
    }
}
