//! `mechgen generate FILE.mech [-o OUT.rs]`: the emitted Rust of a declared mechanism.

use std::io::Write as _;
use std::path::PathBuf;

use super::CliError;
use super::output::Output;

/// Arguments of `mechgen generate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The declaration.
    pub file: PathBuf,
    /// Where to write the Rust source (standard output when absent).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

/// Reads a `.mech` file; a missing or unreadable file is bad input.
pub fn read_mech(path: &std::path::Path) -> Result<String, CliError> {
    std::fs::read_to_string(path).map_err(|e| CliError::input(format!("cannot read {}: {e}", path.display())))
}

/// The one-line form of the first declaration error (all of them are on stderr's single line).
pub fn mech_error(errors: Vec<mechgen::codegen::FileError>) -> CliError {
    let first = errors.first().map(ToString::to_string).unwrap_or_else(|| "invalid declaration".into());
    let more = errors.len().saturating_sub(1);
    if more > 0 { CliError::input(format!("{first} (and {more} more)")) } else { CliError::input(first) }
}

/// Runs `mechgen generate`.
pub fn run(args: &Args) -> Result<(), CliError> {
    let text = read_mech(&args.file)?;
    let origin = args.file.display().to_string();
    let command = match &args.output {
        Some(out) => format!("mechgen generate {origin} -o {}", out.display()),
        None => format!("mechgen generate {origin}"),
    };
    let code = mechgen::codegen::generate_file(&text, &origin, &command).map_err(mech_error)?;
    match &args.output {
        Some(path) => {
            let mut out = Output::create(path)?;
            out.write_with(|f| f.write_all(code.as_bytes()))?;
            out.commit()
        }
        None => {
            let mut stdout = std::io::stdout().lock();
            stdout
                .write_all(code.as_bytes())
                .map_err(|e| CliError::input(format!("cannot write to standard output: {e}")))
        }
    }
}
