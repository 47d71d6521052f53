//! A small, versioned C ABI over any mechgen solver, and the C header that documents it.
//!
//! A solver crate built as a `cdylib` invokes [`export_c_abi!`] with its emitted `Params` type:
//!
//! ```text
//! mechgen_cabi::export_c_abi!(mcpherson_paper::Params);
//! ```
//!
//! and the library exports the `mechgen_*` functions that [`header`] declares: the ABI version, the
//! model's description ([`CModelInfo`]), instances that own one parameter set, parameters by index or
//! name, accelerations, outputs and the emitted fused RK4 step on `f64`, and the same on batches of
//! rows computed four at a time in `wide::f64x4` lanes. `mechgen build` writes such a crate, compiles
//! it and writes the header beside the library.
//!
//! Every function returns a status code ([`codes`]): zero or the model's failure bits (positive), or a
//! negative error for a NULL pointer, a short array, an index or a value out of range, a handle of the
//! wrong kind, a model too large for the batch buffers, or a panic caught at the boundary (no Rust panic
//! ever unwinds into the caller). [`status_text`] names each code.
//!
//! The loading side (the `mechgen` CLI) reads the same structures back through [`Description`].

use core::ffi::{CStr, c_char};

use mechgen_runtime::{ModelInfo, ParamInfo, ParamRange, Status};

pub mod ffi;
mod header;

pub use header::header;

/// The version of the C ABI that this crate exports. It changes whenever a function's signature or
/// meaning, a structure's layout or a status code changes; a loader refuses a library of another
/// version.
pub const ABI_VERSION: u32 = 1;

/// The status codes of the C ABI: zero, the model's failure bits, or a negative error.
pub mod codes {
    /// Everything was computed.
    pub const OK: i32 = 0;
    /// A pose or mass matrix was singular, or a pose was not found (a model failure bit).
    pub const SINGULAR: i32 = 1;
    /// A result was not finite (a model failure bit).
    pub const NON_FINITE: i32 = 2;
    /// The state is outside the declared domain (a model failure bit).
    pub const OUT_OF_DOMAIN: i32 = 4;
    /// A required pointer was NULL or not aligned for its type.
    pub const ERR_NULL: i32 = -1;
    /// An array is shorter than the model needs.
    pub const ERR_LENGTH: i32 = -2;
    /// A parameter or row index is out of range.
    pub const ERR_INDEX: i32 = -3;
    /// A parameter value is not finite or outside its declared range.
    pub const ERR_RANGE: i32 = -4;
    /// No parameter has the given name (or the name is not UTF-8).
    pub const ERR_NAME: i32 = -5;
    /// The handle is not an instance (or a batch) of this library.
    pub const ERR_HANDLE: i32 = -6;
    /// The model has more coordinates, inputs or outputs than the batch buffers hold.
    pub const ERR_TOO_LARGE: i32 = -7;
    /// A panic was caught at the boundary (a bug in mechgen: please report it).
    pub const ERR_PANIC: i32 = -8;
    /// The allocation of an instance or a batch failed, or a batch of zero rows was asked for.
    pub const ERR_ALLOC: i32 = -9;
}

/// Every status code with its name in the header and its text, in header order.
pub const CODES: &[(i32, &str, &CStr)] = &[
    (codes::OK, "MECHGEN_OK", c"ok"),
    (codes::SINGULAR, "MECHGEN_SINGULAR", c"singular pose or mass matrix"),
    (codes::NON_FINITE, "MECHGEN_NON_FINITE", c"non-finite result"),
    (codes::OUT_OF_DOMAIN, "MECHGEN_OUT_OF_DOMAIN", c"state outside the declared domain"),
    (codes::ERR_NULL, "MECHGEN_ERR_NULL", c"NULL or misaligned pointer"),
    (codes::ERR_LENGTH, "MECHGEN_ERR_LENGTH", c"array shorter than the model needs"),
    (codes::ERR_INDEX, "MECHGEN_ERR_INDEX", c"index out of range"),
    (codes::ERR_RANGE, "MECHGEN_ERR_RANGE", c"parameter value not finite or outside its declared range"),
    (codes::ERR_NAME, "MECHGEN_ERR_NAME", c"no parameter of that name"),
    (codes::ERR_HANDLE, "MECHGEN_ERR_HANDLE", c"not a handle of this library"),
    (codes::ERR_TOO_LARGE, "MECHGEN_ERR_TOO_LARGE", c"model too large for the batch buffers"),
    (codes::ERR_PANIC, "MECHGEN_ERR_PANIC", c"internal error (a panic was caught)"),
    (codes::ERR_ALLOC, "MECHGEN_ERR_ALLOC", c"allocation failed or zero rows"),
];

/// The text of a status code: its name for a single code, `failed` for a positive combination of
/// model failure bits, `unknown status code` otherwise. Never NULL; the text is static.
pub fn status_text(code: i32) -> &'static CStr {
    if let Some((_, _, text)) = CODES.iter().find(|(c, _, _)| *c == code) {
        return text;
    }
    if code > 0 && code & !(codes::SINGULAR | codes::NON_FINITE | codes::OUT_OF_DOMAIN) == 0 {
        return c"several model failures (singular, non-finite, outside the domain)";
    }
    c"unknown status code"
}

/// The C code of a model status: its failure bits (zero when it is OK).
pub fn status_code(status: Status) -> i32 {
    let mut code = 0;
    for (bit, flag) in [
        (codes::SINGULAR, Status::SINGULAR),
        (codes::NON_FINITE, Status::NON_FINITE),
        (codes::OUT_OF_DOMAIN, Status::OUT_OF_DOMAIN),
    ] {
        if status.contains(flag) {
            code |= bit;
        }
    }
    code
}

/// The model status of a non-negative C code (its failure bits).
pub fn code_status(code: i32) -> Status {
    let mut status = Status::OK;
    for (bit, flag) in [
        (codes::SINGULAR, Status::SINGULAR),
        (codes::NON_FINITE, Status::NON_FINITE),
        (codes::OUT_OF_DOMAIN, Status::OUT_OF_DOMAIN),
    ] {
        if code & bit != 0 {
            status = status.union(flag);
        }
    }
    status
}

/// One parameter as `mechgen_model_info` describes it (C layout: `mechgen_param_info_t`).
#[repr(C)]
#[derive(Debug)]
pub struct CParamInfo {
    /// Name as declared, NUL-terminated.
    pub name: *const c_char,
    /// Unit as declared.
    pub unit: *const c_char,
    /// One-line description.
    pub doc: *const c_char,
    /// Declared default value.
    pub default_value: f64,
    /// Lower bound of the range (`-INFINITY` for none).
    pub lo: f64,
    /// Upper bound of the range (`INFINITY` for none).
    pub hi: f64,
    /// Nonzero when the lower bound itself is excluded.
    pub lo_open: i32,
    /// Nonzero when the upper bound itself is excluded.
    pub hi_open: i32,
}

/// The model's description as `mechgen_model_info` returns it (C layout: `mechgen_model_info_t`).
///
/// Every pointer is valid for the life of the loaded library; arrays have the counts beside them.
#[repr(C)]
#[derive(Debug)]
pub struct CModelInfo {
    /// [`ABI_VERSION`] of the library.
    pub abi_version: u32,
    /// Model name (`mcpherson-paper`).
    pub name: *const c_char,
    /// Number of generalized coordinates `n`.
    pub n_coordinates: usize,
    /// Their names, in state order.
    pub coordinates: *const *const c_char,
    /// Their units (empty strings where undetermined).
    pub coordinate_units: *const *const c_char,
    /// Number of inputs `m`.
    pub n_inputs: usize,
    /// Their names.
    pub inputs: *const *const c_char,
    /// Their units.
    pub input_units: *const *const c_char,
    /// Number of outputs.
    pub n_outputs: usize,
    /// Their names, in the order `mechgen_outputs` writes them.
    pub outputs: *const *const c_char,
    /// Their units.
    pub output_units: *const *const c_char,
    /// Number of parameters.
    pub n_parameters: usize,
    /// The parameters, in index order.
    pub parameters: *const CParamInfo,
}

/// An owned copy of a model's description: built from a [`ModelInfo`] (the exporting side, and the
/// header) or read back from a loaded library's [`CModelInfo`] (the loading side).
#[derive(Clone, Debug, PartialEq)]
pub struct Description {
    /// The library's ABI version.
    pub abi_version: u32,
    /// Model name.
    pub name: String,
    /// Coordinates and their units.
    pub coordinates: Vec<(String, String)>,
    /// Inputs and their units.
    pub inputs: Vec<(String, String)>,
    /// Outputs and their units.
    pub outputs: Vec<(String, String)>,
    /// Parameters: name, unit, doc, default and range.
    pub parameters: Vec<ParamDescription>,
}

/// One parameter of a [`Description`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDescription {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// One-line description.
    pub doc: String,
    /// Declared default.
    pub default: f64,
    /// Declared range.
    pub range: ParamRange,
}

impl Description {
    /// The description of a model's static info.
    pub fn of(info: &ModelInfo) -> Description {
        let pairs = |names: &[&str], units: &[&str]| -> Vec<(String, String)> {
            names.iter().enumerate().map(|(i, n)| (n.to_string(), units.get(i).unwrap_or(&"").to_string())).collect()
        };
        Description {
            abi_version: ABI_VERSION,
            name: info.name.to_string(),
            coordinates: pairs(info.coordinates, info.coordinate_units),
            inputs: pairs(info.inputs, info.input_units),
            outputs: pairs(info.outputs, info.output_units),
            parameters: info
                .parameters
                .iter()
                .map(|p| ParamDescription {
                    name: p.name.to_string(),
                    unit: p.unit.to_string(),
                    doc: p.doc.to_string(),
                    default: p.default,
                    range: p.range,
                })
                .collect(),
        }
    }

    /// A [`ModelInfo`] with the same contents, its strings leaked: the loading side needs a `'static`
    /// description of a library that stays loaded until the process ends. Call it once per library.
    pub fn leak(&self) -> &'static ModelInfo {
        fn s(text: &str) -> &'static str {
            Box::leak(text.to_string().into_boxed_str())
        }
        fn list(items: impl Iterator<Item = &'static str>) -> &'static [&'static str] {
            Box::leak(items.collect::<Vec<_>>().into_boxed_slice())
        }
        let parameters: Vec<ParamInfo> = self
            .parameters
            .iter()
            .map(|p| ParamInfo {
                name: s(&p.name),
                unit: s(&p.unit),
                doc: s(&p.doc),
                default: p.default,
                range: p.range,
            })
            .collect();
        Box::leak(Box::new(ModelInfo {
            name: s(&self.name),
            coordinates: list(self.coordinates.iter().map(|(n, _)| s(n))),
            coordinate_units: list(self.coordinates.iter().map(|(_, u)| s(u))),
            inputs: list(self.inputs.iter().map(|(n, _)| s(n))),
            input_units: list(self.inputs.iter().map(|(_, u)| s(u))),
            outputs: list(self.outputs.iter().map(|(n, _)| s(n))),
            output_units: list(self.outputs.iter().map(|(_, u)| s(u))),
            parameters: Box::leak(parameters.into_boxed_slice()),
        }))
    }
}

/// Exports the C ABI of an emitted solver from the crate that invokes it (a `cdylib`).
///
/// The argument is the path of the emitted `Params` type without its scalar (`model::Params`); the
/// macro needs `Params<f64>` (scalar entry points) and `Params<wide::f64x4>` (batches). It defines the
/// `#[no_mangle]` functions that [`header`] declares, each a thin call into [`ffi`] inside
/// `catch_unwind`. Invoke it once per library: the symbols are not prefixed by the model's name.
#[macro_export]
macro_rules! export_c_abi {
    ($($params:ident)::+) => {
        /// The C ABI of the solver (see the generated header).
        #[allow(unsafe_code, missing_docs, clippy::missing_safety_doc)]
        pub mod mechgen_c_abi {
            use ::core::ffi::{c_char, c_void};
            use $crate::ffi;

            type One = super::$($params)::+<f64>;
            type Four = super::$($params)::+<$crate::ffi::f64x4>;

            static INFO: ffi::InfoCell = ffi::InfoCell::new();

            #[unsafe(no_mangle)]
            pub extern "C" fn mechgen_abi_version() -> u32 {
                $crate::ABI_VERSION
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn mechgen_model_info() -> *const $crate::CModelInfo {
                ffi::model_info::<One>(&INFO)
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn mechgen_status_text(code: i32) -> *const c_char {
                $crate::status_text(code).as_ptr()
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_param_index(name: *const c_char, index: *mut usize) -> i32 {
                // SAFETY: the caller passes a NUL-terminated string and a writable index, as the
                // header documents (NULL is checked).
                unsafe { ffi::param_index::<One>(name, index) }
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn mechgen_instance_new() -> *mut c_void {
                ffi::instance_new::<One>()
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_instance_clone(instance: *const c_void) -> *mut c_void {
                // SAFETY: the handle came from this library (checked by its tag) and is alive.
                unsafe { ffi::instance_clone::<One>(instance) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_instance_free(instance: *mut c_void) {
                // SAFETY: the handle came from `mechgen_instance_new` and is freed once.
                unsafe { ffi::instance_free::<One>(instance) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_set_param(instance: *mut c_void, index: usize, value: f64) -> i32 {
                // SAFETY: as for every instance function: a live handle of this library.
                unsafe { ffi::set_param::<One>(instance, index, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_get_param(instance: *const c_void, index: usize, value: *mut f64) -> i32 {
                // SAFETY: a live handle and a writable value (NULL is checked).
                unsafe { ffi::get_param::<One>(instance, index, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_accelerations(
                instance: *const c_void,
                t: f64,
                state: *const f64,
                state_len: usize,
                inputs: *const f64,
                inputs_len: usize,
                qdd: *mut f64,
                qdd_len: usize,
            ) -> i32 {
                // SAFETY: the arrays hold at least the lengths given and do not overlap.
                unsafe { ffi::accelerations::<One>(instance, t, state, state_len, inputs, inputs_len, qdd, qdd_len) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_outputs(
                instance: *const c_void,
                t: f64,
                state: *const f64,
                state_len: usize,
                inputs: *const f64,
                inputs_len: usize,
                out: *mut f64,
                out_len: usize,
            ) -> i32 {
                // SAFETY: the arrays hold at least the lengths given and do not overlap.
                unsafe { ffi::outputs::<One>(instance, t, state, state_len, inputs, inputs_len, out, out_len) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_step_rk4(
                instance: *const c_void,
                t: f64,
                dt: f64,
                state: *mut f64,
                state_len: usize,
                inputs: *const f64,
                inputs_len: usize,
            ) -> i32 {
                // SAFETY: the arrays hold at least the lengths given and do not overlap.
                unsafe { ffi::step_rk4::<One>(instance, t, dt, state, state_len, inputs, inputs_len, ::core::ptr::null(), 0) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_step_rk4_from(
                instance: *const c_void,
                t: f64,
                dt: f64,
                state: *mut f64,
                state_len: usize,
                inputs: *const f64,
                inputs_len: usize,
                qdd0: *const f64,
                qdd0_len: usize,
            ) -> i32 {
                // SAFETY: the arrays hold at least the lengths given and do not overlap; `qdd0` is
                // checked for NULL here, where it is required.
                if qdd0.is_null() {
                    return $crate::codes::ERR_NULL;
                }
                unsafe { ffi::step_rk4::<One>(instance, t, dt, state, state_len, inputs, inputs_len, qdd0, qdd0_len) }
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn mechgen_batch_new(rows: usize) -> *mut c_void {
                ffi::batch_new::<Four>(rows)
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_clone(batch: *const c_void) -> *mut c_void {
                // SAFETY: a live batch handle of this library.
                unsafe { ffi::batch_clone::<Four>(batch) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_free(batch: *mut c_void) {
                // SAFETY: the handle came from `mechgen_batch_new` and is freed once.
                unsafe { ffi::batch_free::<Four>(batch) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_rows(batch: *const c_void, rows: *mut usize) -> i32 {
                // SAFETY: a live batch handle and a writable count (NULL is checked).
                unsafe { ffi::batch_rows::<Four>(batch, rows) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_set_param(batch: *mut c_void, row: usize, index: usize, value: f64) -> i32 {
                // SAFETY: a live batch handle.
                unsafe { ffi::batch_set_param::<Four>(batch, row, index, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_get_param(batch: *const c_void, row: usize, index: usize, value: *mut f64) -> i32 {
                // SAFETY: a live batch handle and a writable value (NULL is checked).
                unsafe { ffi::batch_get_param::<Four>(batch, row, index, value) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_accelerations(
                batch: *const c_void,
                t: f64,
                states: *const f64,
                states_len: usize,
                inputs: *const f64,
                inputs_len: usize,
                qdd: *mut f64,
                qdd_len: usize,
                status: *mut i32,
                status_len: usize,
            ) -> i32 {
                // SAFETY: the arrays hold at least the lengths given and do not overlap.
                unsafe {
                    ffi::batch_eval::<Four>(ffi::Eval::Accelerations, batch, t, states, states_len, inputs, inputs_len, qdd, qdd_len, status, status_len)
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_outputs(
                batch: *const c_void,
                t: f64,
                states: *const f64,
                states_len: usize,
                inputs: *const f64,
                inputs_len: usize,
                out: *mut f64,
                out_len: usize,
                status: *mut i32,
                status_len: usize,
            ) -> i32 {
                // SAFETY: the arrays hold at least the lengths given and do not overlap.
                unsafe {
                    ffi::batch_eval::<Four>(ffi::Eval::Outputs, batch, t, states, states_len, inputs, inputs_len, out, out_len, status, status_len)
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_step_rk4(
                batch: *const c_void,
                t: f64,
                dt: f64,
                states: *mut f64,
                states_len: usize,
                inputs: *const f64,
                inputs_len: usize,
                status: *mut i32,
                status_len: usize,
            ) -> i32 {
                // SAFETY: the arrays hold at least the lengths given and do not overlap.
                unsafe {
                    ffi::batch_step_rk4::<Four>(batch, t, dt, states, states_len, inputs, inputs_len, ::core::ptr::null(), 0, status, status_len)
                }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn mechgen_batch_step_rk4_from(
                batch: *const c_void,
                t: f64,
                dt: f64,
                states: *mut f64,
                states_len: usize,
                inputs: *const f64,
                inputs_len: usize,
                qdd0: *const f64,
                qdd0_len: usize,
                status: *mut i32,
                status_len: usize,
            ) -> i32 {
                if qdd0.is_null() {
                    return $crate::codes::ERR_NULL;
                }
                // SAFETY: the arrays hold at least the lengths given and do not overlap.
                unsafe { ffi::batch_step_rk4::<Four>(batch, t, dt, states, states_len, inputs, inputs_len, qdd0, qdd0_len, status, status_len) }
            }
        }
    };
}
