//! `--model NAME | --mech FILE.mech`: where a command finds its model. A shipped model comes from the
//! registry; a declaration is built as a loadable solver (or found in the cache) and loaded, and then
//! runs through the same code as a shipped model.

use std::path::PathBuf;

use mechgen::build::{self, BuildOptions, BuiltSolver, load::Solver, loaded};
use mechgen::registry::{self, ModelEntry};

use super::CliError;
use super::generate::read_mech;

/// The model of a command: a registered name or a declaration.
#[derive(Debug, Clone, clap::Args)]
#[group(required = true, multiple = false)]
pub struct ModelSource {
    /// Registered model (see `mechgen models`).
    #[arg(long, value_name = "NAME")]
    pub model: Option<String>,
    /// A declaration instead of a registered model: compiled once into a loadable solver (cached, see
    /// `mechgen build`) and run at full speed, with the same outputs as a shipped model.
    #[arg(long, value_name = "FILE.mech")]
    pub mech: Option<PathBuf>,
}

impl ModelSource {
    /// The registry entry of the model, building and loading a declaration's solver first.
    pub fn entry(&self) -> Result<ModelEntry, CliError> {
        match (&self.model, &self.mech) {
            (Some(name), _) => registry::entry(name).map_err(CliError::input),
            (None, Some(path)) => {
                let built = build_declaration(path, true)?;
                let solver = Solver::open(&built.library).map_err(CliError::input)?;
                loaded::entry(solver).map_err(CliError::input)
            }
            (None, None) => Err(CliError::Input("give --model NAME or --mech FILE.mech".into())),
        }
    }
}

/// Builds the solver of the declaration at `path` (or finds it in the cache), with cargo's progress
/// on a terminal when `progress` is set.
pub fn build_declaration(path: &std::path::Path, progress: bool) -> Result<BuiltSolver, CliError> {
    let text = read_mech(path)?;
    let origin = path.display().to_string();
    build::build_solver(&text, &origin, &BuildOptions { cache: None, progress }).map_err(CliError::input)
}
