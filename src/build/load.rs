//! Opens a solver library built by [`build_solver`](super::build_solver) and resolves its C ABI.
// Loading a shared library and calling its functions is foreign code by nature: the unsafe blocks
// here are the `dlopen`, the symbol look-ups with the signatures the C header declares, and the call
// that reads the library's description; each is commented.
#![allow(unsafe_code)]

use core::ffi::{c_char, c_void};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use mechgen_cabi::{ABI_VERSION, CModelInfo, Description};
use mechgen_runtime::ModelInfo;

/// Why a library could not be loaded. One line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LoadError {
    /// `dlopen` failed or a function is missing.
    Open {
        /// The library.
        path: PathBuf,
        /// The loader's reason.
        reason: String,
    },
    /// The library exports another version of the ABI.
    Version {
        /// The library.
        path: PathBuf,
        /// Its version.
        found: u32,
    },
    /// The library's description is unreadable.
    Description {
        /// The library.
        path: PathBuf,
    },
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { path, reason } => write!(f, "cannot load the solver {}: {reason}", path.display()),
            Self::Version { path, found } => write!(
                f,
                "the solver {} has C ABI version {found}, this mechgen loads version {ABI_VERSION}; rebuild it",
                path.display()
            ),
            Self::Description { path } => write!(f, "the solver {} describes its model unreadably", path.display()),
        }
    }
}

impl std::error::Error for LoadError {}

/// The C ABI's functions, with the signatures the header declares.
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug)]
pub struct Api {
    pub instance_new: unsafe extern "C" fn() -> *mut c_void,
    pub instance_clone: unsafe extern "C" fn(*const c_void) -> *mut c_void,
    pub instance_free: unsafe extern "C" fn(*mut c_void),
    pub set_param: unsafe extern "C" fn(*mut c_void, usize, f64) -> i32,
    pub get_param: unsafe extern "C" fn(*const c_void, usize, *mut f64) -> i32,
    pub accelerations:
        unsafe extern "C" fn(*const c_void, f64, *const f64, usize, *const f64, usize, *mut f64, usize) -> i32,
    pub outputs: unsafe extern "C" fn(*const c_void, f64, *const f64, usize, *const f64, usize, *mut f64, usize) -> i32,
    pub step_rk4: unsafe extern "C" fn(*const c_void, f64, f64, *mut f64, usize, *const f64, usize) -> i32,
    pub step_rk4_from:
        unsafe extern "C" fn(*const c_void, f64, f64, *mut f64, usize, *const f64, usize, *const f64, usize) -> i32,
    pub batch_new: unsafe extern "C" fn(usize) -> *mut c_void,
    pub batch_clone: unsafe extern "C" fn(*const c_void) -> *mut c_void,
    pub batch_free: unsafe extern "C" fn(*mut c_void),
    pub batch_set_param: unsafe extern "C" fn(*mut c_void, usize, usize, f64) -> i32,
    pub batch_get_param: unsafe extern "C" fn(*const c_void, usize, usize, *mut f64) -> i32,
    pub batch_accelerations: unsafe extern "C" fn(
        *const c_void,
        f64,
        *const f64,
        usize,
        *const f64,
        usize,
        *mut f64,
        usize,
        *mut i32,
        usize,
    ) -> i32,
    pub batch_outputs: unsafe extern "C" fn(
        *const c_void,
        f64,
        *const f64,
        usize,
        *const f64,
        usize,
        *mut f64,
        usize,
        *mut i32,
        usize,
    ) -> i32,
    pub batch_step_rk4:
        unsafe extern "C" fn(*const c_void, f64, f64, *mut f64, usize, *const f64, usize, *mut i32, usize) -> i32,
    pub batch_step_rk4_from: unsafe extern "C" fn(
        *const c_void,
        f64,
        f64,
        *mut f64,
        usize,
        *const f64,
        usize,
        *const f64,
        usize,
        *mut i32,
        usize,
    ) -> i32,
    pub status_text: unsafe extern "C" fn(i32) -> *const c_char,
}

/// A loaded solver library. It stays loaded until the process ends (its functions are referenced by
/// `'static` model values), so [`Solver::open`] hands out `'static` references, one per path.
#[derive(Debug)]
pub struct Solver {
    /// The library's path.
    pub path: PathBuf,
    /// Its model, as it describes it.
    pub description: Description,
    /// The same as a runtime [`ModelInfo`].
    pub info: &'static ModelInfo,
    /// Its functions.
    pub api: Api,
    _library: libloading::Library,
}

/// The libraries opened so far, by path.
static OPENED: Mutex<Vec<&'static Solver>> = Mutex::new(Vec::new());

impl Solver {
    /// Opens the library at `path` (or returns the one opened before from the same path), checks its
    /// ABI version and reads its description.
    pub fn open(path: &Path) -> Result<&'static Solver, LoadError> {
        let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        let mut opened = OPENED.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(s) = opened.iter().find(|s| s.path == path) {
            return Ok(s);
        }
        let fail = |reason: String| LoadError::Open { path: path.clone(), reason };
        // SAFETY: the library is a solver written by `mechgen build`, whose initialisers are Rust's
        // (none of its own); loading it runs no code of the user's.
        let library = unsafe { libloading::Library::new(&path) }.map_err(|e| fail(e.to_string()))?;
        macro_rules! get {
            ($name:literal) => {
                // SAFETY: the symbol is a function of the C ABI with the signature of the field it
                // fills, as `mechgen_cabi::export_c_abi!` defines it (the ABI version is checked
                // before any other function is called).
                *unsafe { library.get(concat!($name, "\0").as_bytes()) }.map_err(|e| fail(e.to_string()))?
            };
        }
        let version: unsafe extern "C" fn() -> u32 = get!("mechgen_abi_version");
        // SAFETY: `mechgen_abi_version` takes nothing and returns a number.
        let found = unsafe { version() };
        if found != ABI_VERSION {
            return Err(LoadError::Version { path, found });
        }
        let describe: unsafe extern "C" fn() -> *const CModelInfo = get!("mechgen_model_info");
        let api = Api {
            instance_new: get!("mechgen_instance_new"),
            instance_clone: get!("mechgen_instance_clone"),
            instance_free: get!("mechgen_instance_free"),
            set_param: get!("mechgen_set_param"),
            get_param: get!("mechgen_get_param"),
            accelerations: get!("mechgen_accelerations"),
            outputs: get!("mechgen_outputs"),
            step_rk4: get!("mechgen_step_rk4"),
            step_rk4_from: get!("mechgen_step_rk4_from"),
            batch_new: get!("mechgen_batch_new"),
            batch_clone: get!("mechgen_batch_clone"),
            batch_free: get!("mechgen_batch_free"),
            batch_set_param: get!("mechgen_batch_set_param"),
            batch_get_param: get!("mechgen_batch_get_param"),
            batch_accelerations: get!("mechgen_batch_accelerations"),
            batch_outputs: get!("mechgen_batch_outputs"),
            batch_step_rk4: get!("mechgen_batch_step_rk4"),
            batch_step_rk4_from: get!("mechgen_batch_step_rk4_from"),
            status_text: get!("mechgen_status_text"),
        };
        // SAFETY: a library of this ABI version returns its static description, which
        // `mechgen_cabi::ffi::describe` reads as `build_info` laid it out.
        let description = unsafe { mechgen_cabi::ffi::describe(describe()) }
            .ok_or_else(|| LoadError::Description { path: path.clone() })?;
        let info = description.leak();
        let solver: &'static Solver = Box::leak(Box::new(Solver { path, description, info, api, _library: library }));
        opened.push(solver);
        Ok(solver)
    }
}
