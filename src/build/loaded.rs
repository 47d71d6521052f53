//! A loaded solver as a [`Model`] of the runtime, so that simulations, Monte-Carlo batches and
//! benchmarks run it through the same code as a shipped model.
//!
//! [`LoadedModel<S, K>`] implements [`Model<S>`] for every scalar: in `f64` it calls the library's
//! scalar functions on one instance, in SIMD lanes its batch functions on a batch of one row per lane
//! (computed four rows at a time in `f64x4` inside the library). The numbers are bit for bit those of
//! the emitted solver compiled into mechgen: the same code, and lane-wise arithmetic that does not
//! depend on the width of the vector. The model's description is only known at run time, so
//! [`Model::info`] returns it and `INFO` is an empty placeholder that no driver reads.
//!
//! A model value holds no pointer to its library: the library of slot `K` is found in a table of
//! [`SLOTS`] loaded solvers, so that the type can be `Default` (the batch engine and the registry make
//! models from nothing). [`entry`] fills a slot and returns the registry entry of its model.
// Calling the loaded library's functions is FFI: each unsafe block below is one call with pointers
// to buffers of the lengths passed beside them, or the Send/Sync promise of a handle.
#![allow(unsafe_code)]

use core::ffi::c_void;
use core::marker::PhantomData;
use std::cell::RefCell;
use std::hint::black_box;
use std::sync::OnceLock;
use std::time::Duration;

use mechgen_cabi::code_status;
use mechgen_runtime::{Model, ModelInfo, Scalar, Status};
use wide::{f64x4, f64x8};

use super::load::Solver;
use crate::registry::{Family, ModelEntry};

/// How many different solver libraries one process can run as models.
pub const SLOTS: usize = 4;

static SLOT: [OnceLock<&'static Solver>; SLOTS] = [const { OnceLock::new() }; SLOTS];

/// The placeholder `INFO` of a loaded model (the drivers read [`Model::info`]).
static PLACEHOLDER: ModelInfo = ModelInfo {
    name: "loaded-solver",
    coordinates: &[],
    coordinate_units: &[],
    inputs: &[],
    input_units: &[],
    outputs: &[],
    output_units: &[],
    parameters: &[],
};

/// The solver of slot `K`. Only [`entry`] makes models of a slot, after filling it.
fn solver<const K: usize>() -> &'static Solver {
    SLOT[K].get().copied().expect("a loaded model's slot is filled before any model of it is made")
}

/// An instance (one lane) or a batch (several) of the library.
#[derive(Debug)]
struct Handle(*mut c_void);

// SAFETY: a handle is owned by one model value; the library's evaluating functions may run on one
// handle from several threads at once and its setters need `&mut` (the header's contract), which the
// model's `&self`/`&mut self` methods respect.
unsafe impl Send for Handle {}
// SAFETY: as above.
unsafe impl Sync for Handle {}

/// The model of the solver loaded in slot `K`, computing in scalar `S` (one parameter set per lane).
#[derive(Debug)]
pub struct LoadedModel<S, const K: usize> {
    handle: Handle,
    _scalar: PhantomData<S>,
}

impl<S: Scalar, const K: usize> Default for LoadedModel<S, K> {
    /// The declared default parameters in every lane.
    fn default() -> Self {
        let api = &solver::<K>().api;
        // SAFETY: the constructors take a count (or nothing) and return an owned handle or NULL.
        let ptr = unsafe { if S::LANES == 1 { (api.instance_new)() } else { (api.batch_new)(S::LANES) } };
        assert!(!ptr.is_null(), "the solver library could not allocate a parameter set");
        Self { handle: Handle(ptr), _scalar: PhantomData }
    }
}

impl<S: Scalar, const K: usize> Clone for LoadedModel<S, K> {
    fn clone(&self) -> Self {
        let api = &solver::<K>().api;
        // SAFETY: a live handle of the library, of the kind the lane count says.
        let ptr = unsafe {
            if S::LANES == 1 { (api.instance_clone)(self.handle.0) } else { (api.batch_clone)(self.handle.0) }
        };
        assert!(!ptr.is_null(), "the solver library could not copy a parameter set");
        Self { handle: Handle(ptr), _scalar: PhantomData }
    }
}

impl<S, const K: usize> Drop for LoadedModel<S, K> {
    fn drop(&mut self) {
        let api = &solver::<K>().api;
        // SAFETY: the handle is owned by this value and freed once; the free functions refuse a
        // handle of the other kind, so a single-lane model frees its instance and a wider one its batch.
        unsafe {
            if lanes_of::<S>() == 1 { (api.instance_free)(self.handle.0) } else { (api.batch_free)(self.handle.0) }
        }
    }
}

/// `S::LANES` where `S` is not known to be a scalar (in `Drop`, which may not add bounds): a model
/// value only exists for scalar `S`, and every scalar is `f64` or wider.
fn lanes_of<S>() -> usize {
    core::mem::size_of::<S>() / core::mem::size_of::<f64>()
}

thread_local! {
    /// Row-major buffers of the values passed to the library, reused by every call of the thread.
    static SCRATCH: RefCell<[Vec<f64>; 4]> = const { RefCell::new([Vec::new(), Vec::new(), Vec::new(), Vec::new()]) };
}

/// Writes `src` (one value per column `offset + j`, one row per lane) into row-major `dst`.
fn put<S: Scalar>(dst: &mut [f64], width: usize, offset: usize, src: &[S]) {
    for (j, v) in src.iter().enumerate() {
        for r in 0..S::LANES {
            dst[r * width + offset + j] = v.lane(r);
        }
    }
}

/// The inverse of [`put`].
fn take<S: Scalar>(src: &[f64], width: usize, offset: usize, dst: &mut [S]) {
    let mut lanes = [0.0; 16];
    for (j, d) in dst.iter_mut().enumerate() {
        for (r, lane) in lanes.iter_mut().enumerate().take(S::LANES) {
            *lane = src[r * width + offset + j];
        }
        *d = S::from_lanes(&lanes[..S::LANES]);
    }
}

/// A status of the library: its failure bits, or `NON_FINITE` for an error (which the length checks
/// here make impossible).
fn status(code: i32) -> Status {
    if code < 0 { Status::NON_FINITE } else { code_status(code) }
}

/// Resizes the scratch buffers to `lens` and runs `f` on them.
fn with_scratch<T>(lens: [usize; 4], f: impl FnOnce(&mut [Vec<f64>; 4]) -> T) -> T {
    SCRATCH.with_borrow_mut(|s| {
        for (v, &len) in s.iter_mut().zip(&lens) {
            if v.len() < len {
                v.resize(len, 0.0);
            }
        }
        f(s)
    })
}

impl<S: Scalar, const K: usize> LoadedModel<S, K> {
    /// Accelerations (`outputs == false`) or outputs at one state.
    #[allow(clippy::too_many_arguments)]
    fn eval(&self, outputs: bool, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], res: &mut [S]) -> Status {
        let s = solver::<K>();
        let (n, m) = (s.info.coordinates.len(), s.info.inputs.len());
        let k = if outputs { s.info.outputs.len() } else { n };
        if q.len() < n || qd.len() < n || u.len() < m || ud.len() < m || res.len() < k {
            return Status::NON_FINITE;
        }
        let rows = S::LANES;
        with_scratch([rows * 2 * n, rows * 2 * m, rows * k, rows], |[x, i, r, _]| {
            put(x, 2 * n, 0, &q[..n]);
            put(x, 2 * n, n, &qd[..n]);
            put(i, 2 * m, 0, &u[..m]);
            put(i, 2 * m, m, &ud[..m]);
            let mut row_status = [0i32; 16];
            let api = &s.api;
            let (xp, ip, rp) = (x.as_ptr(), i.as_ptr(), r.as_mut_ptr());
            let (xl, il, rl) = (rows * 2 * n, rows * 2 * m, rows * k);
            let (single, batch) =
                if outputs { (api.outputs, api.batch_outputs) } else { (api.accelerations, api.batch_accelerations) };
            // SAFETY: the buffers hold the lengths passed (resized above) and do not overlap; the
            // handle is live and of the kind the lane count says.
            let code = unsafe {
                if rows == 1 {
                    single(self.handle.0, t.lane(0), xp, xl, ip, il, rp, rl)
                } else {
                    batch(self.handle.0, t.lane(0), xp, xl, ip, il, rp, rl, row_status.as_mut_ptr(), rows)
                }
            };
            take(r, k, 0, &mut res[..k]);
            status(code)
        })
    }

    /// The fused RK4 step, the first stage given or not.
    #[allow(clippy::too_many_arguments)]
    fn step(&self, t: S, dt: S, q: &mut [S], qd: &mut [S], u: [&[S]; 3], ud: [&[S]; 3], a0: Option<&[S]>) -> Status {
        let s = solver::<K>();
        let (n, m) = (s.info.coordinates.len(), s.info.inputs.len());
        let short = u.iter().chain(&ud).any(|v| v.len() < m) || a0.is_some_and(|a| a.len() < n);
        if q.len() < n || qd.len() < n || short {
            return Status::NON_FINITE;
        }
        let rows = S::LANES;
        with_scratch([rows * 2 * n, rows * 6 * m, rows * n, rows], |[x, i, a, _]| {
            put(x, 2 * n, 0, &q[..n]);
            put(x, 2 * n, n, &qd[..n]);
            for stage in 0..3 {
                put(i, 6 * m, 2 * stage * m, &u[stage][..m]);
                put(i, 6 * m, (2 * stage + 1) * m, &ud[stage][..m]);
            }
            if let Some(a0) = a0 {
                put(a, n, 0, &a0[..n]);
            }
            let mut row_status = [0i32; 16];
            let api = &s.api;
            let (xp, ip, ap) = (x.as_mut_ptr(), i.as_ptr(), a.as_ptr());
            let (xl, il, al) = (rows * 2 * n, rows * 6 * m, rows * n);
            let (h, t, dt) = (self.handle.0, t.lane(0), dt.lane(0));
            let sp = row_status.as_mut_ptr();
            // SAFETY: the buffers hold the lengths passed (resized above) and do not overlap; the
            // handle is live and of the kind the lane count says.
            let code = unsafe {
                match (rows == 1, a0.is_some()) {
                    (true, false) => (api.step_rk4)(h, t, dt, xp, xl, ip, il),
                    (true, true) => (api.step_rk4_from)(h, t, dt, xp, xl, ip, il, ap, al),
                    (false, false) => (api.batch_step_rk4)(h, t, dt, xp, xl, ip, il, sp, rows),
                    (false, true) => (api.batch_step_rk4_from)(h, t, dt, xp, xl, ip, il, ap, al, sp, rows),
                }
            };
            take(x, 2 * n, 0, &mut q[..n]);
            take(x, 2 * n, n, &mut qd[..n]);
            status(code)
        })
    }
}

impl<S: Scalar, const K: usize> Model<S> for LoadedModel<S, K> {
    const INFO: &'static ModelInfo = &PLACEHOLDER;

    fn info(&self) -> &'static ModelInfo {
        solver::<K>().info
    }

    fn accelerations(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], qdd: &mut [S]) -> Status {
        self.eval(false, t, q, qd, u, ud, qdd)
    }

    fn outputs(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], out: &mut [S]) -> Status {
        self.eval(true, t, q, qd, u, ud, out)
    }

    fn step_rk4(&self, t: S, dt: S, q: &mut [S], qd: &mut [S], u: [&[S]; 3], ud: [&[S]; 3]) -> Status {
        self.step(t, dt, q, qd, u, ud, None)
    }

    fn step_rk4_from(&self, t: S, dt: S, q: &mut [S], qd: &mut [S], u: [&[S]; 3], ud: [&[S]; 3], a0: &[S]) -> Status {
        self.step(t, dt, q, qd, u, ud, Some(a0))
    }

    fn param(&self, index: usize) -> S {
        let api = &solver::<K>().api;
        let mut lanes = [f64::NAN; 16];
        for (row, lane) in lanes.iter_mut().enumerate().take(S::LANES) {
            // SAFETY: a live handle and a writable value; an index out of range leaves NaN.
            unsafe {
                if S::LANES == 1 {
                    (api.get_param)(self.handle.0, index, lane);
                } else {
                    (api.batch_get_param)(self.handle.0, row, index, lane);
                }
            }
        }
        S::from_lanes(&lanes[..S::LANES])
    }

    /// Sets parameter `index` in every lane. The library refuses a value outside the declared range
    /// and keeps the old one; the callers check the range first.
    fn set_param(&mut self, index: usize, value: S) {
        let api = &solver::<K>().api;
        for row in 0..S::LANES {
            // SAFETY: a live handle used by nothing else (`&mut self`).
            unsafe {
                if S::LANES == 1 {
                    (api.set_param)(self.handle.0, index, value.lane(0));
                } else {
                    (api.batch_set_param)(self.handle.0, row, index, value.lane(row));
                }
            }
        }
    }
}

impl<const K: usize> Family for LoadedModel<f64, K> {
    type At<S: Scalar + Send + Sync> = LoadedModel<S, K>;
    // The solver computes in its library, through the C ABI: the lanes only carry the values.
    type Avx4 = f64x4;
    type Avx8 = f64x8;

    /// ns per `Model::accelerations` over slices of `states` (`[q, qd, u, ud]` each), and per call
    /// of the library's `mechgen_accelerations` on packed arrays (what a C caller pays).
    fn rhs_ns_and_bare(&self, states: &[f64], budget: Duration) -> Option<(f64, f64)> {
        let s = solver::<K>();
        let (n, m) = (s.info.coordinates.len(), s.info.inputs.len());
        let width = 2 * (n + m);
        let count = states.len() / width.max(1);
        let mut qdd = vec![0.0; n];
        let handle = self.handle.0;
        let ns = crate::bench::min_ns_per_op(count, budget, 3, || {
            let mut acc = 0;
            for state in black_box(states).chunks_exact(width) {
                let (x, u) = state.split_at(2 * n);
                // SAFETY: the arrays hold the lengths passed; the handle is a live instance.
                acc += unsafe {
                    (s.api.accelerations)(handle, 0.0, x.as_ptr(), x.len(), u.as_ptr(), u.len(), qdd.as_mut_ptr(), n)
                };
            }
            black_box((acc, &qdd));
        });
        Some((crate::bench::rhs_ns_on_slices(self, states, (n, m), budget), ns))
    }
}

/// Why a loaded solver cannot become a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NoFreeSlot;

impl std::fmt::Display for NoFreeSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "at most {SLOTS} loaded solvers can run in one process")
    }
}

impl std::error::Error for NoFreeSlot {}

/// The registry entry of a loaded solver (the same entry for the same library): single runs, and
/// Monte-Carlo batches and benchmarks in `f64`, `f64x4` and `f64x8` lanes.
pub fn entry(solver: &'static Solver) -> Result<ModelEntry, NoFreeSlot> {
    let slot = (0..SLOTS)
        .find(|&k| {
            let filled = SLOT[k].get_or_init(|| solver);
            core::ptr::eq(*filled, solver)
        })
        .ok_or(NoFreeSlot)?;
    let description = "a solver built from a .mech declaration";
    Ok(match slot {
        0 => crate::registry::register_loaded::<LoadedModel<f64, 0>>(solver.info, description),
        1 => crate::registry::register_loaded::<LoadedModel<f64, 1>>(solver.info, description),
        2 => crate::registry::register_loaded::<LoadedModel<f64, 2>>(solver.info, description),
        _ => crate::registry::register_loaded::<LoadedModel<f64, 3>>(solver.info, description),
    })
}
