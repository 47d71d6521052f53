//! `mechgen fmu (--model NAME | --mech FILE.mech) -o NAME.fmu [--kind cs|me|both] [--step S]`: an
//! FMI 2.0 FMU of a shipped model or of a declaration, its library compiled by cargo (see
//! `fmu_build.rs`) and zipped with its modelDescription.xml (docs/fmu.md).

use std::io::Write as _;
use std::path::PathBuf;

use super::CliError;
use super::fmu_build::{self, ModelSource};
use super::generate::{mech_error, read_mech};
use super::output::{self, Outputs};

/// Arguments of `mechgen fmu`.
#[derive(Debug, clap::Args)]
#[command(after_help = "The FMU holds modelDescription.xml and binaries/<platform>/<modelIdentifier>.so. Its \
    variables: time, the coordinates and their _dot (continuous states, outputs), their _ddot, the inputs \
    and their _dot (inputs), the declared outputs, and every parameter (tunable, with its unit and \
    default). Co-Simulation integrates with RK4 in sub-steps of at most --step and takes the inputs' \
    first derivatives through fmi2SetRealInputDerivatives. See docs/fmu.md.\n\n\
    The library is compiled by cargo against the mechgen sources this CLI was built from, in \
    fmu/ of the cache mechgen build uses ($MECHGEN_CACHE, else $XDG_CACHE_HOME/mechgen, else \
    ~/.cache/mechgen); the first build takes minutes, later ones seconds.")]
pub struct Args {
    /// A shipped model (see `mechgen models`).
    #[arg(long, value_name = "NAME", required_unless_present = "mech", conflicts_with = "mech")]
    pub model: Option<String>,
    /// A declaration to generate the solver from (a regular file or a pipe of at most 1 MiB).
    #[arg(long, value_name = "FILE.mech")]
    pub mech: Option<PathBuf>,
    /// Where to write the FMU.
    #[arg(short, long, value_name = "NAME.fmu")]
    pub output: PathBuf,
    /// The FMI interfaces: Co-Simulation, Model Exchange, or both.
    #[arg(long, value_enum, default_value = "both")]
    pub kind: KindArg,
    /// The largest RK4 sub-step of Co-Simulation (s); a communication step is cut into equal sub-steps.
    #[arg(long, value_name = "S", default_value_t = 1e-3)]
    pub step: f64,
}

/// `--kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum KindArg {
    /// Co-Simulation.
    Cs,
    /// Model Exchange.
    Me,
    /// Both.
    Both,
}

/// The shipped generated solvers by model name, with their module in `mechgen-generated`.
const SHIPPED: [(&str, &str); 4] = [
    (mechgen_generated::mcpherson_paper::NAME, "mcpherson_paper"),
    (mechgen_generated::mcpherson_exact::NAME, "mcpherson_exact"),
    (mechgen_generated::mcpherson_variant::NAME, "mcpherson_variant"),
    (mechgen_generated::double_wishbone::NAME, "double_wishbone"),
];

/// The module an emitted solver declares (`pub mod mcpherson_paper {`).
fn emitted_module(code: &str) -> Option<String> {
    code.lines().find_map(|line| {
        let name = line.strip_prefix("pub mod ")?.strip_suffix(" {")?;
        (!name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')).then(|| name.to_string())
    })
}

/// Runs `mechgen fmu`.
pub fn run(args: &Args) -> Result<(), CliError> {
    if !(args.step > 0.0 && args.step.is_finite() && args.step <= 1.0) {
        return Err(CliError::input(format!("--step {} must be a number of seconds in (0, 1]", args.step)));
    }
    let mut outputs = Outputs::new();
    if let Some(mech) = &args.mech {
        outputs.input(format!("--mech {}", mech.display()), mech);
    }
    let mut out = outputs.create("-o", &args.output)?;
    let source = match (&args.model, &args.mech) {
        (Some(name), _) => {
            let Some((_, module)) = SHIPPED.iter().find(|(n, _)| n == name) else {
                let known: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
                return Err(CliError::input(format!(
                    "no generated model named `{name}` (FMUs are made of {}; or give --mech FILE.mech)",
                    known.join(", ")
                )));
            };
            ModelSource::Shipped { module: (*module).to_string() }
        }
        (None, Some(path)) => {
            let text = read_mech(path)?;
            let origin = path.display().to_string();
            let command = format!("mechgen fmu --mech {origin}");
            let code =
                mechgen::codegen::generate_file(&text, &origin, &command, "mechgen_runtime").map_err(mech_error)?;
            let module = emitted_module(&code)
                .ok_or_else(|| CliError::input(format!("{origin}: the emitted solver declares no module")))?;
            ModelSource::Emitted { code, module }
        }
        (None, None) => return Err(CliError::input("give --model NAME or --mech FILE.mech")),
    };
    let kinds = match args.kind {
        KindArg::Cs => mechgen_fmi::Kinds::CoSimulation,
        KindArg::Me => mechgen_fmi::Kinds::ModelExchange,
        KindArg::Both => mechgen_fmi::Kinds::Both,
    };
    let built = fmu_build::build(&source, kinds, args.step)?;
    let archive = mechgen_fmi::fmu_archive(
        &built.model_identifier,
        &built.description,
        &built.library,
        &mechgen_fmi::FmuSources::default(),
    )
    .map_err(|e| CliError::input(format!("cannot assemble the FMU: {e}")))?;
    out.write_with(|f| f.write_all(&archive))?;
    let written = out.path().display().to_string();
    output::commit_all([out])?;
    let interfaces = match kinds {
        mechgen_fmi::Kinds::CoSimulation => "Co-Simulation",
        mechgen_fmi::Kinds::ModelExchange => "Model Exchange",
        mechgen_fmi::Kinds::Both => "Co-Simulation and Model Exchange",
    };
    super::say(&format!(
        "{}: FMI 2.0 FMU ({interfaces}, RK4 sub-steps of at most {} s), {} bytes; wrote {written}",
        built.model_identifier,
        args.step,
        archive.len()
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_module_of_emitted_code_is_found() {
        let code = "// banner\n\n/// doc\n#[allow(dead_code)]\npub mod my_car {\n    pub const N: usize = 2;\n}\n";
        assert_eq!(emitted_module(code), Some("my_car".to_string()));
        assert_eq!(emitted_module("fn main() {}\n"), None);
    }
}
