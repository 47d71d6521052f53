//! The shared library of an FMU, compiled by cargo: a small cargo project written in the cache
//! (`fmu/<key>/` in `$MECHGEN_CACHE`, else `$XDG_CACHE_HOME/mechgen`, else `~/.cache/mechgen`, as for
//! `mechgen build`) with path dependencies on the mechgen crates this CLI was built from, a `cdylib`
//! carrying the model and [`mechgen_fmi::export_fmi2!`], and a binary that prints the model
//! identifier and the modelDescription.xml the same code describes. Every project shares one target directory, so the
//! mechgen crates compile once; a second build of the same model and options is a cargo no-op.
//!
//! Kept in this one file so that it can give way to a general build machinery for loadable solvers.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::CliError;

/// Where the model's Rust comes from.
pub enum ModelSource {
    /// A solver shipped in `mechgen-generated`, by module name (`mcpherson_paper`).
    Shipped {
        /// The module of `mechgen_generated`.
        module: String,
    },
    /// Solver code emitted from a declaration (reaching the runtime at `mechgen_runtime`).
    Emitted {
        /// The emitted source.
        code: String,
        /// The module it declares.
        module: String,
    },
}

/// What the build produced.
pub struct Built {
    /// The FMI `modelIdentifier`.
    pub model_identifier: String,
    /// The modelDescription.xml.
    pub description: String,
    /// The shared library's bytes.
    pub library: Vec<u8>,
}

/// The repository the CLI was built from: the path dependencies of the generated project.
const REPO: &str = env!("CARGO_MANIFEST_DIR");

/// The cache directory, the one `mechgen build` uses ([`crate::build::default_cache_dir`]).
fn cache_root() -> Result<PathBuf, CliError> {
    crate::build::default_cache_dir()
        .ok_or_else(|| CliError::input("no cache directory: set MECHGEN_CACHE (or XDG_CACHE_HOME, or HOME)"))
}

/// A TOML basic string.
fn toml_str(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Compiles the FMU library of `source` with `kinds` and Co-Simulation `step` (s), showing cargo's
/// progress on stderr.
pub fn build(source: &ModelSource, kinds: mechgen_fmi::Kinds, step: f64) -> Result<Built, CliError> {
    let repo = Path::new(REPO);
    if !repo.join("fmi").join("Cargo.toml").is_file() {
        return Err(CliError::input(format!(
            "the mechgen sources this CLI was built from are gone ({REPO}); an FMU is compiled against them"
        )));
    }
    let kinds_expr = match kinds {
        mechgen_fmi::Kinds::CoSimulation => "CoSimulation",
        mechgen_fmi::Kinds::ModelExchange => "ModelExchange",
        mechgen_fmi::Kinds::Both => "Both",
    };
    let (model_mod, ty, generated_dep) = match source {
        ModelSource::Shipped { module } => (
            String::new(),
            format!("mechgen_generated::{module}::Params<f64>"),
            format!("mechgen-generated = {{ path = {} }}\n", toml_str(&repo.join("generated").display().to_string())),
        ),
        ModelSource::Emitted { module, .. } => (
            "#[path = \"model.rs\"]\n#[allow(clippy::all, dead_code)]\nmod model;\n".to_string(),
            format!("model::{module}::Params<f64>"),
            String::new(),
        ),
    };
    let config = format!("mechgen_fmi::Config {{ kinds: mechgen_fmi::Kinds::{kinds_expr}, step: {step:?} }}");
    let lib_rs = format!(
        "//! The FMU library written by `mechgen fmu`.\n{model_mod}\nmechgen_fmi::export_fmi2!({ty}, {config});\n"
    );
    let main_rs = format!(
        "//! Prints the model identifier and the modelDescription.xml of the FMU library beside it.\n{model_mod}\n\
         fn main() {{\n    let config = {config};\n    let info = <{ty} as mechgen_runtime::Model<f64>>::INFO;\n    \
         let described = mechgen_fmi::model_identifier(info.name).and_then(|id| {{\n        \
         let guid = mechgen_fmi::guid(info, &config)?;\n        \
         Ok((id, mechgen_fmi::model_description_xml(info, &guid, config.kinds, config.step)?))\n    }});\n    \
         match described {{\n        Ok((id, xml)) => print!(\"{{id}}\\n{{xml}}\"),\n        \
         Err(e) => {{\n            eprintln!(\"{{e}}\");\n            std::process::exit(2);\n        }}\n    }}\n}}\n"
    );
    let model_rs = match source {
        ModelSource::Emitted { code, .. } => Some(code.as_str()),
        ModelSource::Shipped { .. } => None,
    };
    let deps = format!(
        "mechgen-runtime = {{ path = {}, default-features = false }}\nmechgen-fmi = {{ path = {}, default-features = false }}\n{generated_dep}",
        toml_str(&repo.join("runtime").display().to_string()),
        toml_str(&repo.join("fmi").display().to_string()),
    );
    let key_text = format!("{}\n{deps}\n{lib_rs}\n{main_rs}\n{}", env!("CARGO_PKG_VERSION"), model_rs.unwrap_or(""));
    let key = format!("{:032x}", mechgen_fmi::description::hash128(key_text.as_bytes()));
    let crate_name = format!("mechgen_fmu_{}", &key[..16]);
    let manifest = format!(
        "# Written by `mechgen fmu`; rewritten on every build.\n[package]\nname = \"{crate_name}\"\nversion = \"0.0.0\"\n\
         edition = \"2024\"\npublish = false\n\n[lib]\ncrate-type = [\"cdylib\"]\npath = \"src/lib.rs\"\n\n\
         [[bin]]\nname = \"{crate_name}_describe\"\npath = \"src/main.rs\"\n\n[dependencies]\n{deps}\n\
         [profile.release]\nopt-level = 3\npanic = \"unwind\"\ndebug = false\n\n# Not a member of any workspace around the cache.\n[workspace]\n"
    );

    let root = cache_root()?.join("fmu");
    let project = root.join(&crate_name);
    let write = |path: &Path, text: &str| -> Result<(), CliError> {
        if std::fs::read_to_string(path).is_ok_and(|old| old == text) {
            return Ok(());
        }
        std::fs::write(path, text).map_err(|e| CliError::input(format!("cannot write {}: {e}", path.display())))
    };
    std::fs::create_dir_all(project.join("src"))
        .map_err(|e| CliError::input(format!("cannot create the build directory {}: {e}", project.display())))?;
    write(&project.join("Cargo.toml"), &manifest)?;
    write(&project.join("src").join("lib.rs"), &lib_rs)?;
    write(&project.join("src").join("main.rs"), &main_rs)?;
    if let Some(code) = model_rs {
        write(&project.join("src").join("model.rs"), code)?;
    }
    // The repository's lockfile pins the dependencies to the versions mechgen is tested with.
    let lock = project.join("Cargo.lock");
    if !lock.exists()
        && let Ok(text) = std::fs::read_to_string(repo.join("Cargo.lock"))
    {
        write(&lock, &text)?;
    }

    let target = root.join("target");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    eprintln!("mechgen fmu: compiling the FMU library in {} (the first build takes minutes)", project.display());
    let status = Command::new(&cargo)
        .arg("build")
        .arg("--release")
        .arg("--manifest-path")
        .arg(project.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target)
        .status()
        .map_err(|e| CliError::input(format!("cannot run cargo ({}): {e}", Path::new(&cargo).display())))?;
    if !status.success() {
        return Err(CliError::input(format!(
            "cargo could not compile the FMU library (see above; project in {})",
            project.display()
        )));
    }
    let release = target.join("release");
    let describe = release.join(format!("{crate_name}_describe{}", std::env::consts::EXE_SUFFIX));
    let out = Command::new(&describe)
        .output()
        .map_err(|e| CliError::input(format!("cannot run {}: {e}", describe.display())))?;
    if !out.status.success() {
        return Err(CliError::input(format!(
            "the model cannot be described as an FMU: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        )));
    }
    let text = String::from_utf8(out.stdout).map_err(|_| CliError::input("the model description is not UTF-8"))?;
    let Some((model_identifier, description)) = text.split_once('\n') else {
        return Err(CliError::input("the model description printed by the build is empty"));
    };
    let library_path =
        release.join(format!("{}{crate_name}{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX));
    let library = std::fs::read(&library_path)
        .map_err(|e| CliError::input(format!("cannot read the built library {}: {e}", library_path.display())))?;
    Ok(Built { model_identifier: model_identifier.to_string(), description: description.to_string(), library })
}
