//! `mechgen build (--model NAME | --mech FILE.mech) -o DIR`: a solver compiled into a shared library
//! with a C ABI, and its C header, for use in another program.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use mechgen::build::{self, BuildOptions};

use super::CliError;
use super::output::{self, CreatedDir, Outputs};
use super::source::ModelSource;

/// The declarations of the shipped models, by registered name (the hand-written linear quarter car has
/// none).
const SHIPPED: &[(&str, &str, &str)] = &[
    (
        "mcpherson-exact",
        "generated/models/mcpherson_exact.mech",
        include_str!("../../generated/models/mcpherson_exact.mech"),
    ),
    (
        "mcpherson-variant",
        "generated/models/mcpherson_variant.mech",
        include_str!("../../generated/models/mcpherson_variant.mech"),
    ),
    (
        "mcpherson-paper",
        "generated/models/mcpherson_paper.mech",
        include_str!("../../generated/models/mcpherson_paper.mech"),
    ),
    (
        "double-wishbone",
        "generated/models/double_wishbone.mech",
        include_str!("../../generated/models/double_wishbone.mech"),
    ),
];

/// What `mechgen build --help` says after the options.
const AFTER_HELP: &str = "\
Writes DIR/lib<name>.so (the solver with a C ABI: model info, parameters, accelerations, outputs,
the fused RK4 step, and batch entry points computed in SIMD lanes) and DIR/<name>.h (the C header that
documents every function), <name> being the mechanism's name as an identifier (mcpherson_paper).

The build runs `cargo build --release` against the mechgen sources this binary was built from (Rust
and cargo must be installed) and is cached: the cache directory is $MECHGEN_CACHE, else
$XDG_CACHE_HOME/mechgen, else ~/.cache/mechgen, and the key is a hash of the declaration, the mechgen
version and the toolchain. The first build in a cache compiles the runtime too (about a minute); a
second build of the same declaration runs no cargo at all. The two files are written whole, both or
neither.";

/// Arguments of `mechgen build`.
#[derive(Debug, clap::Args)]
#[command(after_help = AFTER_HELP)]
pub struct Args {
    /// The model to build.
    #[command(flatten)]
    pub source: ModelSource,
    /// The directory to write the library and the header to (created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

/// The declaration text and its origin for `mechgen build`.
fn declaration(source: &ModelSource) -> Result<(String, String), CliError> {
    match (&source.model, &source.mech) {
        (Some(name), _) => {
            if let Some((_, origin, text)) = SHIPPED.iter().find(|(n, _, _)| n == name) {
                return Ok((text.to_string(), origin.to_string()));
            }
            // A registered model without a declaration, or an unknown name (the registry says which).
            mechgen::registry::entry(name).map_err(CliError::input)?;
            Err(CliError::Input(format!(
                "model `{name}` is written by hand in Rust and has no declaration to build; give --mech FILE.mech"
            )))
        }
        (None, Some(path)) => Ok((super::generate::read_mech(path)?, path.display().to_string())),
        (None, None) => Err(CliError::Input("give --model NAME or --mech FILE.mech".into())),
    }
}

/// Runs `mechgen build`.
pub fn run(args: &Args) -> Result<(), CliError> {
    if args.output.is_file() {
        return Err(CliError::Input(format!("-o {} is a file; give a directory", args.output.display())));
    }
    let (text, origin) = declaration(&args.source)?;
    let dir = CreatedDir::create(&args.output)?;
    // The outputs are checked before the build, which can take a minute.
    let stem = build::stem_of(&text).map_err(CliError::input)?;
    let mut outputs = Outputs::new();
    if let Some(p) = &args.source.mech {
        outputs.input(format!("--mech {}", p.display()), p);
    }
    let mut library = outputs.create("", &args.output.join(build::library_name(&stem)))?;
    let mut header = outputs.create("", &args.output.join(format!("{stem}.h")))?;
    let built =
        build::build_solver(&text, &origin, &BuildOptions { cache: None, progress: true }).map_err(CliError::input)?;
    if built.stem != stem {
        return Err(CliError::Input(format!(
            "the solver is named `{}`, not `{stem}` as the `model` statement reads",
            built.stem
        )));
    }
    copy_into(&mut library, &built.library)?;
    copy_into(&mut header, &built.header)?;
    let written = [library.path().display().to_string(), header.path().display().to_string()];
    output::commit_all([library, header])?;
    dir.keep();
    let d = &built.description;
    super::say(&format!(
        "{}: {} coordinate(s), {} input(s), {} output(s), {} parameter(s); {}; wrote {}",
        d.name,
        d.coordinates.len(),
        d.inputs.len(),
        d.outputs.len(),
        d.parameters.len(),
        if built.cached { "from the cache" } else { "compiled" },
        written.join(", ")
    ));
    Ok(())
}

/// Fills output `out` with the bytes of `from`.
fn copy_into(out: &mut output::Output, from: &Path) -> Result<(), CliError> {
    let bytes = std::fs::read(from)
        .map_err(|e| CliError::Input(format!("cannot read {}: {}", from.display(), super::files::describe(&e))))?;
    out.write_with(|f| f.write_all(&bytes))
}
