//! Loadable solvers: a declaration compiled by cargo into a shared library that exports the C ABI of
//! [`mechgen_cabi`], cached on disk, and loaded back into this process.
//!
//! [`build_solver`] is the whole machinery (what `mechgen build` and every `--mech` option run):
//!
//! 1. The cache key is a hash of the declaration text, the mechgen version, the C ABI version, the
//!    path of the mechgen sources this binary was built from, the output of `rustc -vV` and
//!    `RUSTFLAGS`. A cache entry that holds a complete build for the key is used as it is: no cargo
//!    run at all, so a second build of the same file is instant.
//! 2. Otherwise the solver is emitted ([`mechgen_codegen::generate_file`]) into a cargo project in
//!    the entry, whose `Cargo.toml` has path dependencies on `mechgen-runtime` and `mechgen-cabi` in
//!    the source tree this binary was built from, and compiled with `cargo build --release` into
//!    one target directory shared by every entry (the dependencies compile once per cache).
//! 3. The library is copied into the entry, loaded, and its own description gives the C header
//!    ([`mechgen_cabi::header`]); a marker file written last makes the entry complete.
//!
//! The cache directory is `$MECHGEN_CACHE` when set, else `$XDG_CACHE_HOME/mechgen`, else
//! `~/.cache/mechgen` ([`default_cache_dir`]). It holds `solvers/<key>/` (the project, `build.log`,
//! `lib<name>.so`, `<name>.h`) and `target/`; deleting it is always safe.
//!
//! [`load`] opens a built library and checks its ABI version; [`loaded`] runs it through the same
//! code paths as a shipped model (simulations, Monte-Carlo batches in SIMD lanes, benchmarks).

use std::fmt;
use std::io::{BufRead, BufReader, IsTerminal as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use mechgen_cabi::Description;

pub mod load;
pub mod loaded;

/// The environment variable that names the cache directory.
pub const CACHE_ENV: &str = "MECHGEN_CACHE";

/// The mechgen sources this binary was built from: the solver projects depend on its crates by path.
pub const SOURCE_ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The name of the file whose presence makes a cache entry complete (written last).
const COMPLETE: &str = "complete";

/// How [`build_solver`] runs.
#[derive(Clone, Debug, Default)]
pub struct BuildOptions {
    /// The cache directory ([`default_cache_dir`] when `None`).
    pub cache: Option<PathBuf>,
    /// Show cargo's progress on standard error (only drawn when it is a terminal).
    pub progress: bool,
}

/// A built (or cached) solver.
#[derive(Clone, Debug)]
pub struct BuiltSolver {
    /// The shared library, inside the cache entry.
    pub library: PathBuf,
    /// Its C header, beside it.
    pub header: PathBuf,
    /// The file stem of both: the mechanism's name as an identifier (`mcpherson_paper`).
    pub stem: String,
    /// The cache key (hexadecimal).
    pub key: String,
    /// True when the entry was found complete and cargo did not run.
    pub cached: bool,
    /// The model's description, as the loaded library reports it.
    pub description: Description,
}

/// Why a solver could not be built. Every message is one line.
#[derive(Debug)]
pub enum BuildError {
    /// The declaration does not compile (the first error and how many more).
    Declaration(String),
    /// cargo or rustc could not be run.
    Toolchain(String),
    /// cargo ran and failed.
    Compile {
        /// The first error line of cargo's output.
        first: String,
        /// The full log.
        log: PathBuf,
    },
    /// A file of the cache could not be written or read.
    Io(String),
    /// The built library could not be loaded.
    Load(load::LoadError),
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Declaration(m) | Self::Toolchain(m) | Self::Io(m) => f.write_str(m),
            Self::Compile { first, log } => {
                write!(f, "compiling the solver failed: {first} (cargo's output is in {})", log.display())
            }
            Self::Load(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for BuildError {}

/// The cache directory: `$MECHGEN_CACHE`, else `$XDG_CACHE_HOME/mechgen`, else `$HOME/.cache/mechgen`
/// (empty variables count as unset); `None` when none of them is set.
pub fn default_cache_dir() -> Option<PathBuf> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    var(CACHE_ENV)
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("mechgen")))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("mechgen")))
}

/// Builds the solver of a declaration (`origin` names it in messages), or finds it in the cache.
/// See the [module documentation](self) for the steps and the cache.
pub fn build_solver(declaration: &str, origin: &str, options: &BuildOptions) -> Result<BuiltSolver, BuildError> {
    let cache = match &options.cache {
        Some(c) => c.clone(),
        None => default_cache_dir().ok_or_else(|| {
            BuildError::Io(format!("no cache directory: set {CACHE_ENV} (or XDG_CACHE_HOME or HOME)"))
        })?,
    };
    let rustc = toolchain_version()?;
    let key = cache_key(declaration, &rustc);
    let entry = cache.join("solvers").join(&key);
    // One build per entry at a time: a second process (or thread) waits here and then finds the
    // entry complete.
    let solvers = cache.join("solvers");
    std::fs::create_dir_all(&solvers)
        .map_err(|e| BuildError::Io(format!("cannot create the cache directory {}: {e}", solvers.display())))?;
    let lock_path = solvers.join(format!("{key}.lock"));
    let lock = std::fs::File::create(&lock_path)
        .and_then(|f| f.lock().map(|()| f))
        .map_err(|e| BuildError::Io(format!("cannot lock {}: {e}", lock_path.display())))?;
    let built = build_locked(declaration, origin, options, &cache, &entry, key);
    drop(lock);
    built
}

/// [`build_solver`] once the entry is locked.
fn build_locked(
    declaration: &str,
    origin: &str,
    options: &BuildOptions,
    cache: &Path,
    entry: &Path,
    key: String,
) -> Result<BuiltSolver, BuildError> {
    let entry = entry.to_path_buf();
    if let Some(stem) = complete_entry(&entry) {
        let library = entry.join(library_name(&stem));
        let solver = load::Solver::open(&library).map_err(BuildError::Load)?;
        return Ok(BuiltSolver {
            header: entry.join(format!("{stem}.h")),
            library,
            stem,
            key,
            cached: true,
            description: solver.description.clone(),
        });
    }
    let command = format!("mechgen build --mech {origin}");
    let code = mechgen_codegen::generate_file(declaration, origin, &command, "mechgen_runtime").map_err(|errors| {
        let first = errors.first().map(ToString::to_string).unwrap_or_else(|| "invalid declaration".into());
        let more = errors.len().saturating_sub(1);
        BuildError::Declaration(if more > 0 { format!("{first} (and {more} more)") } else { first })
    })?;
    let stem = module_name(&code)
        .ok_or_else(|| BuildError::Declaration(format!("{origin}: the emitted solver has no module")))?;
    let crate_name = format!("mechgen_solver_{}", &key[..16]);
    write_project(&entry, &crate_name, &stem, declaration, &code)?;
    let target = cache.join("target");
    run_cargo(&entry, &target, options.progress)?;
    let built = target.join("release").join(format!("lib{crate_name}.so"));
    let library = entry.join(library_name(&stem));
    copy_whole(&built, &library)?;
    let solver = load::Solver::open(&library).map_err(BuildError::Load)?;
    let header = entry.join(format!("{stem}.h"));
    write_whole(&header, mechgen_cabi::header(&solver.description, &stem).as_bytes())?;
    write_whole(&entry.join(COMPLETE), stem.as_bytes())?;
    Ok(BuiltSolver { library, header, stem, key, cached: false, description: solver.description.clone() })
}

/// The stem of the files of a declaration's solver (its mechanism's name as an identifier), found
/// without compiling it; a declaration that does not parse is refused with its first error.
pub fn stem_of(declaration: &str) -> Result<String, BuildError> {
    // The statement `model NAME "name";` names the mechanism; the full check happens in the build.
    declaration
        .lines()
        .map(|l| l.split("//").next().unwrap_or("").trim())
        .find_map(|l| l.strip_prefix("model")?.strip_prefix(char::is_whitespace))
        .and_then(|rest| {
            let name: String = rest.trim_start().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            (!name.is_empty()).then_some(name)
        })
        .ok_or_else(|| BuildError::Declaration("the declaration has no `model NAME` statement".into()))
}

/// The file name of a solver library (`libmcpherson_paper.so`).
pub fn library_name(stem: &str) -> String {
    format!("lib{stem}.so")
}

/// The stem of a complete cache entry.
fn complete_entry(entry: &Path) -> Option<String> {
    let stem = std::fs::read_to_string(entry.join(COMPLETE)).ok()?;
    let ok = entry.join(library_name(&stem)).is_file() && entry.join(format!("{stem}.h")).is_file();
    ok.then_some(stem)
}

/// The module the emitted solver declares (`pub mod mcpherson_paper {` at the start of a line).
fn module_name(code: &str) -> Option<String> {
    code.lines().find_map(|l| l.strip_prefix("pub mod ")?.strip_suffix(" {")).map(str::to_string)
}

/// `rustc -vV` (of `$RUSTC` when set): the toolchain part of the cache key.
fn toolchain_version() -> Result<String, BuildError> {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let out = Command::new(&rustc).arg("-vV").stdin(Stdio::null()).output().map_err(|e| {
        BuildError::Toolchain(format!(
            "cannot run `{} -vV` ({e}): building a solver needs a Rust toolchain (rustc and cargo) on PATH",
            rustc.to_string_lossy()
        ))
    })?;
    if !out.status.success() {
        return Err(BuildError::Toolchain(format!("`{} -vV` failed ({})", rustc.to_string_lossy(), out.status)));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// 64-bit FNV-1a of `bytes` from `seed`.
fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(seed, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The cache key: two independent 64-bit hashes of every input of a build, as 32 hex digits.
fn cache_key(declaration: &str, rustc: &str) -> String {
    let rustflags = std::env::var("RUSTFLAGS").unwrap_or_default();
    let parts = [
        env!("CARGO_PKG_VERSION"),
        &mechgen_cabi::ABI_VERSION.to_string(),
        SOURCE_ROOT,
        rustc,
        &rustflags,
        &sources_stamp(),
        declaration,
    ];
    let mut text = Vec::new();
    for p in parts {
        // Each part with its length, so that no two different lists give the same bytes.
        text.extend_from_slice(&(p.len() as u64).to_le_bytes());
        text.extend_from_slice(p.as_bytes());
    }
    let a = fnv1a(0xcbf2_9ce4_8422_2325, &text);
    let b = fnv1a(0x8422_2325_cbf2_9ce4, &text.iter().rev().copied().collect::<Vec<u8>>());
    format!("{a:016x}{b:016x}")
}

/// The size and modification time of every file of the crates a solver compiles against (the runtime,
/// the C ABI and the lock file), so that a changed source tree never reuses an old build.
fn sources_stamp() -> String {
    fn walk(dir: &Path, out: &mut Vec<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            if p.is_dir() {
                walk(&p, out);
            } else if let Ok(meta) = p.metadata() {
                let modified = meta.modified().ok().and_then(|m| m.duration_since(std::time::UNIX_EPOCH).ok());
                out.push(format!("{} {} {:?}", p.display(), meta.len(), modified));
            }
        }
    }
    let root = Path::new(SOURCE_ROOT);
    let mut lines = Vec::new();
    for dir in ["runtime/src", "cabi/src"] {
        walk(&root.join(dir), &mut lines);
    }
    for file in ["runtime/Cargo.toml", "cabi/Cargo.toml", "Cargo.lock"] {
        walk_file(&root.join(file), &mut lines);
    }
    fn walk_file(p: &Path, out: &mut Vec<String>) {
        if let Ok(meta) = p.metadata() {
            let modified = meta.modified().ok().and_then(|m| m.duration_since(std::time::UNIX_EPOCH).ok());
            out.push(format!("{} {} {:?}", p.display(), meta.len(), modified));
        }
    }
    lines.join("\n")
}

/// Writes the cargo project of a solver into `entry`.
fn write_project(entry: &Path, crate_name: &str, stem: &str, declaration: &str, code: &str) -> Result<(), BuildError> {
    let root = Path::new(SOURCE_ROOT);
    for krate in ["runtime", "cabi"] {
        if !root.join(krate).join("Cargo.toml").is_file() {
            return Err(BuildError::Toolchain(format!(
                "the mechgen sources this binary was built from are not at {} any more; `mechgen build` compiles against them",
                root.display()
            )));
        }
    }
    let quote = |p: PathBuf| p.display().to_string().replace('\\', "\\\\").replace('"', "\\\"");
    let manifest = format!(
        "# Written by `mechgen build`; the cache key names the directory.
[package]
name = \"{}\"
version = \"0.0.0\"
edition = \"2024\"
publish = false

[lib]
crate-type = [\"cdylib\"]
path = \"src/lib.rs\"

[dependencies]
mechgen-runtime = {{ path = \"{}\", default-features = false }}
mechgen-cabi = {{ path = \"{}\" }}

[profile.release]
opt-level = 3
debug = false
# The C boundary catches panics, which needs unwinding.
panic = \"unwind\"

# A project of its own, even when the cache lies inside another workspace.
[workspace]
",
        crate_name.replace('_', "-"),
        quote(root.join("runtime")),
        quote(root.join("cabi")),
    );
    let lib = format!(
        "//! The loadable solver of the declaration in `declaration.mech`, written by `mechgen build`.
#![allow(missing_docs)]

#[path = \"solver.rs\"]
mod solver_impl;

pub use solver_impl::{stem};

mechgen_cabi::export_c_abi!({stem}::Params);
"
    );
    let io = |p: &Path, e: std::io::Error| BuildError::Io(format!("cannot write {}: {e}", p.display()));
    std::fs::create_dir_all(entry.join("src")).map_err(|e| io(entry, e))?;
    write_whole(&entry.join("Cargo.toml"), manifest.as_bytes())?;
    write_whole(&entry.join("declaration.mech"), declaration.as_bytes())?;
    write_whole(&entry.join("src").join("solver.rs"), code.as_bytes())?;
    write_whole(&entry.join("src").join("lib.rs"), lib.as_bytes())?;
    // The versions this mechgen was tested with: the project resolves to them without the network.
    if let Ok(lock) = std::fs::read(root.join("Cargo.lock")) {
        write_whole(&entry.join("Cargo.lock"), &lock)?;
    }
    Ok(())
}

/// Runs `cargo build --release` on the project in `entry`, its output in `entry/build.log`; on a
/// terminal a spinner shows what is compiling.
fn run_cargo(entry: &Path, target: &Path, progress: bool) -> Result<(), BuildError> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let log_path = entry.join("build.log");
    let mut log = std::fs::File::create(&log_path)
        .map_err(|e| BuildError::Io(format!("cannot write {}: {e}", log_path.display())))?;
    let mut child = Command::new(&cargo)
        .args(["build", "--release", "--color", "never", "--manifest-path"])
        .arg(entry.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(target)
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("CARGO_BUILD_TARGET")
        .env("CARGO_TERM_PROGRESS_WHEN", "never")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            BuildError::Toolchain(format!(
                "cannot run `{}` ({e}): building a solver needs cargo on PATH",
                cargo.to_string_lossy()
            ))
        })?;
    let spinner = (progress && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new_spinner();
        bar.set_message("compiling the solver (the first build in a cache compiles its dependencies too)");
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        bar
    });
    let mut first_error = None;
    if let Some(stderr) = child.stderr.take() {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = writeln!(log, "{line}");
            let trimmed = line.trim_start();
            if first_error.is_none() && trimmed.starts_with("error") {
                first_error = Some(trimmed.to_string());
            }
            if let (Some(bar), Some(what)) = (&spinner, trimmed.strip_prefix("Compiling ")) {
                bar.set_message(format!("compiling {what}"));
            }
        }
    }
    let status = child.wait().map_err(|e| BuildError::Toolchain(format!("cargo did not finish: {e}")))?;
    if let Some(bar) = spinner {
        bar.finish_and_clear();
    }
    if status.success() {
        Ok(())
    } else {
        let first = first_error.unwrap_or_else(|| format!("cargo exited with {status}"));
        Err(BuildError::Compile { first, log: log_path })
    }
}

/// Writes `bytes` to `path` whole: a temporary file beside it, renamed over it.
fn write_whole(path: &Path, bytes: &[u8]) -> Result<(), BuildError> {
    let io = |e: std::io::Error| BuildError::Io(format!("cannot write {}: {e}", path.display()));
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut temp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    temp.write_all(bytes).and_then(|()| temp.as_file().sync_all()).map_err(io)?;
    temp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// Copies `from` to `to` whole.
fn copy_whole(from: &Path, to: &Path) -> Result<(), BuildError> {
    let bytes = std::fs::read(from)
        .map_err(|e| BuildError::Io(format!("cannot read the built library {}: {e}", from.display())))?;
    write_whole(to, &bytes)
}
