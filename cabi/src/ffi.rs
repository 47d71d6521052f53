//! The generic implementations behind the exported functions of [`export_c_abi!`](crate::export_c_abi):
//! pointer and length checks, handles, and the transposition of batch rows into `f64x4` lanes.
//!
//! Every function runs its body inside [`std::panic::catch_unwind`] and returns a status code, so that
//! no panic unwinds into C.
// The C boundary needs raw pointers: every unsafe block below is a dereference of a pointer that the
// header's contract makes valid, after a NULL, alignment and length check.
#![allow(unsafe_code)]

use core::ffi::{CStr, c_char, c_void};
use std::ffi::CString;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;

use mechgen_runtime::{MAX_INPUTS, MAX_STEP_COORDINATES, Model, ParamRange, Scalar};

pub use wide::f64x4;

use crate::codes::*;
use crate::{CModelInfo, CParamInfo, Description, ParamDescription, status_code};

/// Most outputs a batch evaluates (its lane buffers live on the stack).
pub const MAX_BATCH_OUTPUTS: usize = 64;

/// Rows per SIMD vector in a batch.
pub const LANES: usize = 4;

const INSTANCE_TAG: u64 = 0x6d65_6368_696e_7374; // "mechinst"
const BATCH_TAG: u64 = 0x6d65_6368_6261_7463; // "mechbatc"

/// Runs `body`, turning an error into its code and a panic into [`ERR_PANIC`].
fn guard(body: impl FnOnce() -> Result<i32, i32>) -> i32 {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(code) | Err(code)) => code,
        Err(_) => ERR_PANIC,
    }
}

/// The `(coordinates, inputs, outputs, parameters)` counts of a model.
fn dims<S: Scalar, M: Model<S>>() -> (usize, usize, usize, usize) {
    let info = M::INFO;
    (info.coordinates.len(), info.inputs.len(), info.outputs.len(), info.parameters.len())
}

/// `need` values read from `(ptr, len)`: no pointer is needed for zero values.
///
/// # Safety
/// A non-NULL `ptr` points to `len` readable values that nothing writes during the call.
unsafe fn read<'a>(ptr: *const f64, len: usize, need: usize) -> Result<&'a [f64], i32> {
    if need == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(ERR_NULL);
    }
    if len < need {
        return Err(ERR_LENGTH);
    }
    // SAFETY: non-NULL, aligned, and at least `need` values long by the caller's contract.
    Ok(unsafe { core::slice::from_raw_parts(ptr, need) })
}

/// `need` values written through `(ptr, len)`.
///
/// # Safety
/// A non-NULL `ptr` points to `len` writable values that nothing else reads or writes during the call.
unsafe fn write<'a, T>(ptr: *mut T, len: usize, need: usize) -> Result<&'a mut [T], i32> {
    if need == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(ERR_NULL);
    }
    if len < need {
        return Err(ERR_LENGTH);
    }
    // SAFETY: non-NULL, aligned, at least `need` values long and not aliased by the caller's contract.
    Ok(unsafe { core::slice::from_raw_parts_mut(ptr, need) })
}

/// One writable value.
///
/// # Safety
/// A non-NULL `ptr` points to a writable `T`.
unsafe fn out<'a, T>(ptr: *mut T) -> Result<&'a mut T, i32> {
    if ptr.is_null() || !ptr.is_aligned() {
        return Err(ERR_NULL);
    }
    // SAFETY: non-NULL and aligned; writable by the caller's contract.
    Ok(unsafe { &mut *ptr })
}

// ---------------------------------------------------------------------------------------------------
// The model's description.

/// The lazily built C description of a model, one per library.
pub struct InfoCell(OnceLock<BuiltInfo>);

impl InfoCell {
    /// An empty cell (filled on the first `mechgen_model_info`).
    pub const fn new() -> Self {
        Self(OnceLock::new())
    }
}

impl Default for InfoCell {
    fn default() -> Self {
        Self::new()
    }
}

/// The C description and the strings and arrays it points into.
pub struct BuiltInfo {
    info: CModelInfo,
    _strings: Vec<CString>,
    _lists: Vec<Vec<*const c_char>>,
    _params: Vec<CParamInfo>,
}

// SAFETY: the pointers of a `BuiltInfo` point into the strings and vectors it owns, which are never
// written after it is built; sharing it between threads shares immutable data only.
unsafe impl Send for BuiltInfo {}
// SAFETY: as above.
unsafe impl Sync for BuiltInfo {}

/// A C string of `text` (a NUL inside, which no declaration has, becomes a space).
fn c_string(text: &str) -> CString {
    CString::new(text.replace('\0', " ")).unwrap_or_default()
}

fn build_info(d: &Description) -> BuiltInfo {
    let mut strings: Vec<CString> = Vec::new();
    let mut intern = |text: &str| -> *const c_char {
        let s = c_string(text);
        // The heap buffer of a CString does not move when the CString itself moves into the vector.
        let ptr = s.as_ptr();
        strings.push(s);
        ptr
    };
    let name = intern(&d.name);
    let mut lists: Vec<Vec<*const c_char>> = Vec::new();
    for group in [&d.coordinates, &d.inputs, &d.outputs] {
        lists.push(group.iter().map(|(n, _)| intern(n)).collect());
        lists.push(group.iter().map(|(_, u)| intern(u)).collect());
    }
    let params: Vec<CParamInfo> = d
        .parameters
        .iter()
        .map(|p| CParamInfo {
            name: intern(&p.name),
            unit: intern(&p.unit),
            doc: intern(&p.doc),
            default_value: p.default,
            lo: p.range.lo,
            hi: p.range.hi,
            lo_open: i32::from(p.range.lo_open),
            hi_open: i32::from(p.range.hi_open),
        })
        .collect();
    let info = CModelInfo {
        abi_version: crate::ABI_VERSION,
        name,
        n_coordinates: d.coordinates.len(),
        coordinates: lists[0].as_ptr(),
        coordinate_units: lists[1].as_ptr(),
        n_inputs: d.inputs.len(),
        inputs: lists[2].as_ptr(),
        input_units: lists[3].as_ptr(),
        n_outputs: d.outputs.len(),
        outputs: lists[4].as_ptr(),
        output_units: lists[5].as_ptr(),
        n_parameters: d.parameters.len(),
        parameters: params.as_ptr(),
    };
    BuiltInfo { info, _strings: strings, _lists: lists, _params: params }
}

/// `mechgen_model_info`: the description of model `M`, built on the first call (NULL only if building
/// it panicked).
pub fn model_info<M: Model<f64>>(cell: &'static InfoCell) -> *const CModelInfo {
    catch_unwind(|| &cell.0.get_or_init(|| build_info(&Description::of(M::INFO))).info as *const CModelInfo)
        .unwrap_or(core::ptr::null())
}

/// The C string at `ptr` as UTF-8 (`None` for NULL or invalid UTF-8).
///
/// # Safety
/// A non-NULL `ptr` points to a NUL-terminated string that lives as long as `'a`.
unsafe fn text<'a>(ptr: *const c_char) -> Option<&'a str> {
    if ptr.is_null() {
        return None;
    }
    // SAFETY: non-NULL and NUL-terminated by the caller's contract.
    unsafe { CStr::from_ptr(ptr) }.to_str().ok()
}

/// Reads a loaded library's description back (the loading side); `None` when a pointer is NULL or a
/// string is not UTF-8.
///
/// # Safety
/// `info` is NULL or what a library exporting this ABI version returned from `mechgen_model_info`.
pub unsafe fn describe(info: *const CModelInfo) -> Option<Description> {
    if info.is_null() {
        return None;
    }
    // SAFETY: non-NULL, and a `CModelInfo` of this ABI version by the caller's contract.
    let c = unsafe { &*info };
    // SAFETY (of the closures): the arrays hold the counts beside them, as `build_info` made them.
    let names = |ptr: *const *const c_char, n: usize| -> Option<Vec<String>> {
        if n == 0 {
            return Some(Vec::new());
        }
        if ptr.is_null() {
            return None;
        }
        // SAFETY: `ptr` holds `n` string pointers.
        let list = unsafe { core::slice::from_raw_parts(ptr, n) };
        // SAFETY: each is a NUL-terminated string of the library.
        list.iter().map(|&p| unsafe { text(p) }.map(str::to_string)).collect()
    };
    let zip = |a: Vec<String>, b: Vec<String>| a.into_iter().zip(b).collect::<Vec<_>>();
    let coordinates = zip(names(c.coordinates, c.n_coordinates)?, names(c.coordinate_units, c.n_coordinates)?);
    let inputs = zip(names(c.inputs, c.n_inputs)?, names(c.input_units, c.n_inputs)?);
    let outputs = zip(names(c.outputs, c.n_outputs)?, names(c.output_units, c.n_outputs)?);
    let params: &[CParamInfo] = if c.n_parameters == 0 {
        &[]
    } else if c.parameters.is_null() {
        return None;
    } else {
        // SAFETY: `parameters` holds `n_parameters` entries.
        unsafe { core::slice::from_raw_parts(c.parameters, c.n_parameters) }
    };
    let parameters = params
        .iter()
        .map(|p| {
            // SAFETY: the strings of a parameter are NUL-terminated strings of the library.
            let (name, unit, doc) = unsafe { (text(p.name)?, text(p.unit)?, text(p.doc)?) };
            Some(ParamDescription {
                name: name.to_string(),
                unit: unit.to_string(),
                doc: doc.to_string(),
                default: p.default_value,
                range: ParamRange { lo: p.lo, hi: p.hi, lo_open: p.lo_open != 0, hi_open: p.hi_open != 0 },
            })
        })
        .collect::<Option<Vec<_>>>()?;
    Some(Description {
        abi_version: c.abi_version,
        // SAFETY: the name is a NUL-terminated string of the library.
        name: unsafe { text(c.name) }?.to_string(),
        coordinates,
        inputs,
        outputs,
        parameters,
    })
}

/// `mechgen_param_index`.
///
/// # Safety
/// `name` is NULL or NUL-terminated; `index` is NULL or writable.
pub unsafe fn param_index<M: Model<f64>>(name: *const c_char, index: *mut usize) -> i32 {
    guard(|| {
        if name.is_null() {
            return Err(ERR_NULL);
        }
        // SAFETY: writable by the caller's contract (NULL checked).
        let index = unsafe { out(index) }?;
        // SAFETY: NUL-terminated by the caller's contract.
        let name = unsafe { text(name) }.ok_or(ERR_NAME)?;
        *index = M::INFO.param_index(name).ok_or(ERR_NAME)?;
        Ok(OK)
    })
}

// ---------------------------------------------------------------------------------------------------
// Instances: one parameter set in `f64`.

/// A handle of `mechgen_instance_new`: a tag (a handle of another kind is refused) and the model.
#[repr(C)]
pub struct Instance<M> {
    tag: u64,
    model: M,
}

/// The instance behind a handle.
///
/// # Safety
/// A non-NULL `ptr` is a live handle of this library (the tag is checked, which catches a batch handle
/// passed for an instance).
unsafe fn instance<'a, M>(ptr: *const c_void) -> Result<&'a Instance<M>, i32> {
    if ptr.is_null() {
        return Err(ERR_NULL);
    }
    let ptr = ptr.cast::<Instance<M>>();
    if !ptr.is_aligned() {
        return Err(ERR_HANDLE);
    }
    // SAFETY: a live handle of this library by the caller's contract.
    let inst = unsafe { &*ptr };
    if inst.tag != INSTANCE_TAG { Err(ERR_HANDLE) } else { Ok(inst) }
}

/// As [`instance`], mutable.
///
/// # Safety
/// As [`instance`], and no other reference to the instance is in use during the call.
unsafe fn instance_mut<'a, M>(ptr: *mut c_void) -> Result<&'a mut Instance<M>, i32> {
    // SAFETY: the same handle, checked by `instance`.
    unsafe { instance::<M>(ptr) }?;
    // SAFETY: checked above; exclusive by the caller's contract.
    Ok(unsafe { &mut *ptr.cast::<Instance<M>>() })
}

/// `mechgen_instance_new`: a new instance with the declared default parameters (NULL on failure).
pub fn instance_new<M: Model<f64> + Default>() -> *mut c_void {
    catch_unwind(|| Box::into_raw(Box::new(Instance { tag: INSTANCE_TAG, model: M::default() })).cast::<c_void>())
        .unwrap_or(core::ptr::null_mut())
}

/// `mechgen_instance_clone`: a copy with the same parameters (NULL on a bad handle).
///
/// # Safety
/// A non-NULL `ptr` is a live handle of this library.
pub unsafe fn instance_clone<M: Model<f64> + Clone>(ptr: *const c_void) -> *mut c_void {
    catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a live handle by the caller's contract.
        match unsafe { instance::<M>(ptr) } {
            Ok(inst) => {
                Box::into_raw(Box::new(Instance { tag: INSTANCE_TAG, model: inst.model.clone() })).cast::<c_void>()
            }
            Err(_) => core::ptr::null_mut(),
        }
    }))
    .unwrap_or(core::ptr::null_mut())
}

/// `mechgen_instance_free` (NULL and handles of another kind are ignored).
///
/// # Safety
/// A non-NULL `ptr` came from `mechgen_instance_new` or `mechgen_instance_clone` and is freed once.
pub unsafe fn instance_free<M>(ptr: *mut c_void) {
    // SAFETY: checked and owned by the caller's contract.
    if unsafe { instance_mut::<M>(ptr) }.is_ok() {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: a handle made by `Box::into_raw` in `instance_new`, freed once; the tag is
            // cleared first so that a second free of the same memory is more likely to be refused.
            let mut boxed = unsafe { Box::from_raw(ptr.cast::<Instance<M>>()) };
            boxed.tag = 0;
            drop(boxed);
        }));
    }
}

/// `mechgen_set_param`: checks the index and the declared range.
///
/// # Safety
/// A non-NULL `ptr` is a live handle, not in use by another call.
pub unsafe fn set_param<M: Model<f64>>(ptr: *mut c_void, index: usize, value: f64) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let inst = unsafe { instance_mut::<M>(ptr) }?;
        let p = M::INFO.parameters.get(index).ok_or(ERR_INDEX)?;
        p.check(value).map_err(|_| ERR_RANGE)?;
        inst.model.set_param(index, value);
        Ok(OK)
    })
}

/// `mechgen_get_param`.
///
/// # Safety
/// A non-NULL `ptr` is a live handle; a non-NULL `value` is writable.
pub unsafe fn get_param<M: Model<f64>>(ptr: *const c_void, index: usize, value: *mut f64) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let inst = unsafe { instance::<M>(ptr) }?;
        // SAFETY: the caller's contract.
        let value = unsafe { out(value) }?;
        if index >= M::INFO.parameters.len() {
            return Err(ERR_INDEX);
        }
        *value = inst.model.param(index);
        Ok(OK)
    })
}

/// `mechgen_accelerations`: `state = [q, q_dot]` (2n), `inputs = [u, u_dot]` (2m), `qdd` (n).
///
/// # Safety
/// The pointers are NULL or valid for the lengths given, and do not overlap.
#[allow(clippy::too_many_arguments)]
pub unsafe fn accelerations<M: Model<f64>>(
    ptr: *const c_void,
    t: f64,
    state: *const f64,
    state_len: usize,
    inputs: *const f64,
    inputs_len: usize,
    qdd: *mut f64,
    qdd_len: usize,
) -> i32 {
    guard(|| {
        let (n, m, _, _) = dims::<f64, M>();
        // SAFETY (all four): the caller's contract; lengths checked.
        let inst = unsafe { instance::<M>(ptr) }?;
        let x = unsafe { read(state, state_len, 2 * n) }?;
        let u = unsafe { read(inputs, inputs_len, 2 * m) }?;
        let a = unsafe { write(qdd, qdd_len, n) }?;
        Ok(status_code(inst.model.accelerations(t, &x[..n], &x[n..], &u[..m], &u[m..], a)))
    })
}

/// `mechgen_outputs`: as [`accelerations`], writing the declared outputs.
///
/// # Safety
/// As [`accelerations`].
#[allow(clippy::too_many_arguments)]
pub unsafe fn outputs<M: Model<f64>>(
    ptr: *const c_void,
    t: f64,
    state: *const f64,
    state_len: usize,
    inputs: *const f64,
    inputs_len: usize,
    values: *mut f64,
    values_len: usize,
) -> i32 {
    guard(|| {
        let (n, m, k, _) = dims::<f64, M>();
        // SAFETY (all four): the caller's contract; lengths checked.
        let inst = unsafe { instance::<M>(ptr) }?;
        let x = unsafe { read(state, state_len, 2 * n) }?;
        let u = unsafe { read(inputs, inputs_len, 2 * m) }?;
        let o = unsafe { write(values, values_len, k) }?;
        Ok(status_code(inst.model.outputs(t, &x[..n], &x[n..], &u[..m], &u[m..], o)))
    })
}

/// The inputs of an RK4 step, `[u, u_dot]` at `t`, `t + dt/2`, `t + dt` (`6m` values), as the
/// [`Model::step_rk4`] arguments.
fn stage_inputs<S>(u: &[S], m: usize) -> ([&[S]; 3], [&[S]; 3]) {
    let at = |k: usize| &u[2 * k * m..(2 * k + 1) * m];
    let rate = |k: usize| &u[(2 * k + 1) * m..(2 * k + 2) * m];
    ([at(0), at(1), at(2)], [rate(0), rate(1), rate(2)])
}

/// `mechgen_step_rk4` and `mechgen_step_rk4_from` (`qdd0` non-NULL): the model's fused RK4 step, in
/// place on `state = [q, q_dot]`.
///
/// # Safety
/// As [`accelerations`].
#[allow(clippy::too_many_arguments)]
pub unsafe fn step_rk4<M: Model<f64>>(
    ptr: *const c_void,
    t: f64,
    dt: f64,
    state: *mut f64,
    state_len: usize,
    inputs: *const f64,
    inputs_len: usize,
    qdd0: *const f64,
    qdd0_len: usize,
) -> i32 {
    guard(|| {
        let (n, m, _, _) = dims::<f64, M>();
        // SAFETY (all four): the caller's contract; lengths checked.
        let inst = unsafe { instance::<M>(ptr) }?;
        let x = unsafe { write(state, state_len, 2 * n) }?;
        let u = unsafe { read(inputs, inputs_len, 6 * m) }?;
        let a0 = if qdd0.is_null() { None } else { Some(unsafe { read(qdd0, qdd0_len, n) }?) };
        let (q, qd) = x.split_at_mut(n);
        let (u, ud) = stage_inputs(u, m);
        let status = match a0 {
            Some(a0) => inst.model.step_rk4_from(t, dt, q, qd, u, ud, a0),
            None => inst.model.step_rk4(t, dt, q, qd, u, ud),
        };
        Ok(status_code(status))
    })
}

// ---------------------------------------------------------------------------------------------------
// Batches: rows in `f64x4` lanes, one parameter set per row.

/// A handle of `mechgen_batch_new`: `rows` parameter sets, four per SIMD vector.
#[repr(C)]
pub struct Batch<W> {
    tag: u64,
    rows: usize,
    chunks: Vec<W>,
}

/// The batch behind a handle.
///
/// # Safety
/// A non-NULL `ptr` is a live handle of this library.
unsafe fn batch<'a, W>(ptr: *const c_void) -> Result<&'a Batch<W>, i32> {
    if ptr.is_null() {
        return Err(ERR_NULL);
    }
    let ptr = ptr.cast::<Batch<W>>();
    if !ptr.is_aligned() {
        return Err(ERR_HANDLE);
    }
    // SAFETY: a live handle by the caller's contract.
    let b = unsafe { &*ptr };
    if b.tag != BATCH_TAG { Err(ERR_HANDLE) } else { Ok(b) }
}

/// As [`batch`], mutable.
///
/// # Safety
/// As [`batch`], and no other reference to the batch is in use during the call.
unsafe fn batch_mut<'a, W>(ptr: *mut c_void) -> Result<&'a mut Batch<W>, i32> {
    // SAFETY: the same handle, checked by `batch`.
    unsafe { batch::<W>(ptr) }?;
    // SAFETY: checked above; exclusive by the caller's contract.
    Ok(unsafe { &mut *ptr.cast::<Batch<W>>() })
}

/// `mechgen_batch_new`: `rows` rows with the declared default parameters (NULL for zero rows or on
/// failure).
pub fn batch_new<W: Model<f64x4> + Default + Clone>(rows: usize) -> *mut c_void {
    if rows == 0 {
        return core::ptr::null_mut();
    }
    catch_unwind(|| {
        let chunks = vec![W::default(); rows.div_ceil(LANES)];
        Box::into_raw(Box::new(Batch { tag: BATCH_TAG, rows, chunks })).cast::<c_void>()
    })
    .unwrap_or(core::ptr::null_mut())
}

/// `mechgen_batch_clone` (NULL on a bad handle).
///
/// # Safety
/// A non-NULL `ptr` is a live batch handle.
pub unsafe fn batch_clone<W: Model<f64x4> + Clone>(ptr: *const c_void) -> *mut c_void {
    catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the caller's contract.
        match unsafe { batch::<W>(ptr) } {
            Ok(b) => Box::into_raw(Box::new(Batch { tag: BATCH_TAG, rows: b.rows, chunks: b.chunks.clone() }))
                .cast::<c_void>(),
            Err(_) => core::ptr::null_mut(),
        }
    }))
    .unwrap_or(core::ptr::null_mut())
}

/// `mechgen_batch_free` (NULL and handles of another kind are ignored).
///
/// # Safety
/// A non-NULL `ptr` came from `mechgen_batch_new` or `mechgen_batch_clone` and is freed once.
pub unsafe fn batch_free<W>(ptr: *mut c_void) {
    // SAFETY: checked and owned by the caller's contract.
    if unsafe { batch_mut::<W>(ptr) }.is_ok() {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: made by `Box::into_raw` in `batch_new`, freed once.
            let mut boxed = unsafe { Box::from_raw(ptr.cast::<Batch<W>>()) };
            boxed.tag = 0;
            drop(boxed);
        }));
    }
}

/// `mechgen_batch_rows`.
///
/// # Safety
/// A non-NULL `ptr` is a live batch handle; a non-NULL `rows` is writable.
pub unsafe fn batch_rows<W>(ptr: *const c_void, rows: *mut usize) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let b = unsafe { batch::<W>(ptr) }?;
        // SAFETY: the caller's contract.
        *unsafe { out(rows) }? = b.rows;
        Ok(OK)
    })
}

/// `mechgen_batch_set_param`: parameter `index` of row `row`, checked against its declared range.
///
/// # Safety
/// A non-NULL `ptr` is a live batch handle, not in use by another call.
pub unsafe fn batch_set_param<W: Model<f64x4>>(ptr: *mut c_void, row: usize, index: usize, value: f64) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let b = unsafe { batch_mut::<W>(ptr) }?;
        if row >= b.rows {
            return Err(ERR_INDEX);
        }
        let p = W::INFO.parameters.get(index).ok_or(ERR_INDEX)?;
        p.check(value).map_err(|_| ERR_RANGE)?;
        let chunk = &mut b.chunks[row / LANES];
        let mut lanes = chunk.param(index).to_array();
        lanes[row % LANES] = value;
        chunk.set_param(index, f64x4::from(lanes));
        Ok(OK)
    })
}

/// `mechgen_batch_get_param`.
///
/// # Safety
/// A non-NULL `ptr` is a live batch handle; a non-NULL `value` is writable.
pub unsafe fn batch_get_param<W: Model<f64x4>>(ptr: *const c_void, row: usize, index: usize, value: *mut f64) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let b = unsafe { batch::<W>(ptr) }?;
        // SAFETY: the caller's contract.
        let value = unsafe { out(value) }?;
        if row >= b.rows || index >= W::INFO.parameters.len() {
            return Err(ERR_INDEX);
        }
        *value = b.chunks[row / LANES].param(index).to_array()[row % LANES];
        Ok(OK)
    })
}

/// Lanes `[lo, lo + 4)` of column block `offset..offset + dst.len()` of row-major `rows` of `width`
/// values; a lane past the last row repeats the chunk's first row (so it computes a valid state whose
/// result is dropped).
fn gather(src: &[f64], width: usize, offset: usize, lo: usize, valid: usize, dst: &mut [f64x4]) {
    for (j, d) in dst.iter_mut().enumerate() {
        let mut lanes = [0.0; LANES];
        for (l, lane) in lanes.iter_mut().enumerate() {
            let row = lo + if l < valid { l } else { 0 };
            *lane = src[row * width + offset + j];
        }
        *d = f64x4::from(lanes);
    }
}

/// The inverse of [`gather`] for the `valid` lanes.
fn scatter(src: &[f64x4], width: usize, offset: usize, lo: usize, valid: usize, dst: &mut [f64]) {
    for (j, s) in src.iter().enumerate() {
        let lanes = s.to_array();
        for (l, &v) in lanes.iter().enumerate().take(valid) {
            dst[(lo + l) * width + offset + j] = v;
        }
    }
}

/// What a batch evaluation computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Eval {
    /// `mechgen_batch_accelerations`: `n` values per row.
    Accelerations,
    /// `mechgen_batch_outputs`: the declared outputs per row.
    Outputs,
}

fn check_batch_dims(n: usize, m: usize, k: usize) -> Result<(), i32> {
    if n > MAX_STEP_COORDINATES || m > MAX_INPUTS || k > MAX_BATCH_OUTPUTS { Err(ERR_TOO_LARGE) } else { Ok(()) }
}

/// `mechgen_batch_accelerations` and `mechgen_batch_outputs`: every row's `[q, q_dot]` (2n values a
/// row) and `[u, u_dot]` (2m), at the common time `t`; `status[row]` is the status of the row's
/// group of four (the lanes of a vector share one), the return value the union over all rows.
///
/// # Safety
/// As [`accelerations`], the lengths counting every row.
#[allow(clippy::too_many_arguments)]
pub unsafe fn batch_eval<W: Model<f64x4>>(
    what: Eval,
    ptr: *const c_void,
    t: f64,
    states: *const f64,
    states_len: usize,
    inputs: *const f64,
    inputs_len: usize,
    values: *mut f64,
    values_len: usize,
    status: *mut i32,
    status_len: usize,
) -> i32 {
    guard(|| {
        let (n, m, k, _) = dims::<f64x4, W>();
        check_batch_dims(n, m, k)?;
        // SAFETY (all five): the caller's contract; lengths checked.
        let b = unsafe { batch::<W>(ptr) }?;
        let rows = b.rows;
        let x = unsafe { read(states, states_len, rows * 2 * n) }?;
        let u = unsafe { read(inputs, inputs_len, rows * 2 * m) }?;
        let width = if what == Eval::Accelerations { n } else { k };
        let v = unsafe { write(values, values_len, rows * width) }?;
        let st = unsafe { write(status, status_len, rows) }?;
        let zero = f64x4::splat(0.0);
        let (mut q, mut qd, mut ui, mut udi) =
            ([zero; MAX_STEP_COORDINATES], [zero; MAX_STEP_COORDINATES], [zero; MAX_INPUTS], [zero; MAX_INPUTS]);
        let mut res = [zero; MAX_BATCH_OUTPUTS];
        let mut all = OK;
        for (c, chunk) in b.chunks.iter().enumerate() {
            let lo = c * LANES;
            let valid = (rows - lo).min(LANES);
            gather(x, 2 * n, 0, lo, valid, &mut q[..n]);
            gather(x, 2 * n, n, lo, valid, &mut qd[..n]);
            gather(u, 2 * m, 0, lo, valid, &mut ui[..m]);
            gather(u, 2 * m, m, lo, valid, &mut udi[..m]);
            let tt = f64x4::splat(t);
            let s = match what {
                Eval::Accelerations => chunk.accelerations(tt, &q[..n], &qd[..n], &ui[..m], &udi[..m], &mut res[..n]),
                Eval::Outputs => chunk.outputs(tt, &q[..n], &qd[..n], &ui[..m], &udi[..m], &mut res[..k]),
            };
            scatter(&res[..width], width, 0, lo, valid, v);
            let code = status_code(s);
            st[lo..lo + valid].fill(code);
            all |= code;
        }
        Ok(all)
    })
}

/// `mechgen_batch_step_rk4` and `mechgen_batch_step_rk4_from` (`qdd0` non-NULL, `n` values a row):
/// every row's fused RK4 step in place, inputs `6m` values a row (`[u, u_dot]` at `t`, `t + dt/2`,
/// `t + dt`).
///
/// # Safety
/// As [`accelerations`], the lengths counting every row.
#[allow(clippy::too_many_arguments)]
pub unsafe fn batch_step_rk4<W: Model<f64x4>>(
    ptr: *const c_void,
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
    guard(|| {
        let (n, m, k, _) = dims::<f64x4, W>();
        check_batch_dims(n, m, k)?;
        // SAFETY (all five): the caller's contract; lengths checked.
        let b = unsafe { batch::<W>(ptr) }?;
        let rows = b.rows;
        let x = unsafe { write(states, states_len, rows * 2 * n) }?;
        let u = unsafe { read(inputs, inputs_len, rows * 6 * m) }?;
        let a0 = if qdd0.is_null() { None } else { Some(unsafe { read(qdd0, qdd0_len, rows * n) }?) };
        let st = unsafe { write(status, status_len, rows) }?;
        let zero = f64x4::splat(0.0);
        let (mut q, mut qd, mut a) =
            ([zero; MAX_STEP_COORDINATES], [zero; MAX_STEP_COORDINATES], [zero; MAX_STEP_COORDINATES]);
        let mut ui = [zero; 6 * MAX_INPUTS];
        let mut all = OK;
        for (c, chunk) in b.chunks.iter().enumerate() {
            let lo = c * LANES;
            let valid = (rows - lo).min(LANES);
            gather(x, 2 * n, 0, lo, valid, &mut q[..n]);
            gather(x, 2 * n, n, lo, valid, &mut qd[..n]);
            gather(u, 6 * m, 0, lo, valid, &mut ui[..6 * m]);
            let (us, uds) = stage_inputs(&ui[..6 * m], m);
            let (tt, hh) = (f64x4::splat(t), f64x4::splat(dt));
            let s = match a0 {
                Some(a0) => {
                    gather(a0, n, 0, lo, valid, &mut a[..n]);
                    chunk.step_rk4_from(tt, hh, &mut q[..n], &mut qd[..n], us, uds, &a[..n])
                }
                None => chunk.step_rk4(tt, hh, &mut q[..n], &mut qd[..n], us, uds),
            };
            scatter(&q[..n], 2 * n, 0, lo, valid, x);
            scatter(&qd[..n], 2 * n, n, lo, valid, x);
            let code = status_code(s);
            st[lo..lo + valid].fill(code);
            all |= code;
        }
        Ok(all)
    })
}
