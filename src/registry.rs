//! The models that the `mechgen` tool knows by name, behind an object-safe view of [`Model<f64>`].
//!
//! [`Model`] has an associated constant (`INFO`) and is generic over the scalar type, so it cannot be a
//! trait object. [`DynModel`] is its object-safe face for the `f64` lane: every
//! `M: Model<f64> + Clone + Default + 'static` implements it through a blanket impl, parameters are
//! addressed by name, and [`DynModel::simulate`] runs [`mechgen_runtime::simulate`] monomorphised for
//! the concrete model (so a run through the registry is exactly as fast as a direct call).
//!
//! Adding a shipped solver is one line in the table of [`models`] and one [`Family`] line naming its
//! `Params<S>` (so that batches can run it in SIMD lanes):
//!
//! ```text
//! register_family::<mcpherson_exact::Params>("McPherson quarter car, exact kinematics"),
//! family!(mcpherson_exact::Params);
//! ```
//!
//! ([`register`] makes an entry for a model that runs in `f64` only: no batches, no benchmarks.)
//!
//! Each entry also holds monomorphic entry points instantiated for its concrete type: a Monte-Carlo
//! batch ([`ModelEntry::run_batch`], in `f64`, `f64x4` or `f64x8` lanes) and the measurements of
//! `mechgen bench` ([`ModelEntry::bench`], see [`crate::bench`]); neither makes a dynamic call per step.
//!
//! ```
//! use mechgen::registry;
//!
//! let mut car = registry::find("quarter-car-linear").unwrap();
//! car.set_param("ks", 30000.0).unwrap();
//! assert_eq!(car.param("ks").unwrap(), 30000.0);
//! assert!(car.set_param("nope", 1.0).is_err());
//! assert!(registry::find("no-such-model").unwrap_err().to_string().contains("quarter-car-linear"));
//! ```

use core::cell::Cell;
use core::fmt;
use std::hint::black_box;
use std::time::Duration;

use mechgen_generated::{double_wishbone, mcpherson_exact, mcpherson_paper, mcpherson_variant};
use mechgen_runtime::batch::{
    self, BatchError, BatchOptions, BatchOutput, SampleRoads, SimdPath, StudyRoad, StudyRoads,
};
use mechgen_runtime::models::QuarterCar;
use mechgen_runtime::road::{InvalidRoad, Road};
use mechgen_runtime::{Lanes4, Lanes8, Model, ModelInfo, Scalar, SimError, SimOptions, Status, Trajectory};
use wide::{f64x4, f64x8};

use crate::bench::{BenchOptions, BenchReport, bench_model};

/// How often (in evaluations of the accelerations) an observed run reports its time.
const OBSERVE_EVERY: u32 = 512;

/// The table of registered models, in the order `mechgen models` lists them.
const MODELS: &[ModelEntry] = &[
    register_family::<mcpherson_exact::Params<f64>>(
        "McPherson quarter car with exact planar kinematics (docs/mcpherson.md#the-exact-model), full Euler-Lagrange",
    ),
    register_family::<mcpherson_variant::Params<f64>>(
        "McPherson, exact kinematics, a longer-arm what-if variant of Table I declared by hardpoints only",
    ),
    register_family::<mcpherson_paper::Params<f64>>(
        "McPherson quarter car as printed (Hurel et al. 2012), its 0/0 at zs = 0 cancelled exactly",
    ),
    register_family::<double_wishbone::Params<f64>>(
        "planar double wishbone (short-long arm) by hardpoints, exact kinematics (docs/double-wishbone.md)",
    ),
    register_family::<QuarterCar<f64>>("linear 2-DOF quarter car (Table II masses, springs and damper; no geometry)"),
];

/// An object-safe view of a [`Model<f64>`] with parameters addressed by name.
pub trait DynModel {
    /// What the slices mean: coordinates, inputs, outputs, parameters.
    fn info(&self) -> &'static ModelInfo;

    /// Accelerations of the generalized coordinates (see [`Model::accelerations`]).
    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status;

    /// The declared outputs (see [`Model::outputs`]).
    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status;

    /// Names of the dependent coordinates (see [`Model::dependent_names`]).
    fn dependent_names(&self) -> &'static [&'static str];

    /// The dependent coordinates at a state (see [`Model::dependents`]).
    fn dependents(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status;

    /// The exact Jacobian of the accelerations, row-major (see [`Model::jacobian`]).
    fn jacobian(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], jac: &mut [f64]) -> Status;

    /// True when the model has an exact Jacobian (see [`Model::has_jacobian`]).
    fn has_jacobian(&self) -> bool;

    /// The value of the parameter called `name`.
    fn param(&self, name: &str) -> Result<f64, UnknownParameter>;

    /// Sets the parameter called `name` (derived parameter groupings follow); refuses a value that is not
    /// finite or is outside the parameter's declared range.
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter>;

    /// A boxed copy with the same parameter values.
    fn clone_box(&self) -> Box<dyn DynModel>;

    /// Runs [`mechgen_runtime::simulate`] on this model: `roads[i]` drives input `i`, `x0 = [q0, q0_dot]`.
    fn simulate(&self, roads: &[&dyn Road], x0: &[f64], options: &SimOptions) -> Result<Trajectory<f64>, SimError>;

    /// As [`simulate`](Self::simulate), calling `observer` with the current time every few hundred
    /// evaluations of the model (for progress reports; the numbers are unchanged).
    fn simulate_observed(
        &self,
        roads: &[&dyn Road],
        x0: &[f64],
        options: &SimOptions,
        observer: &dyn Fn(f64),
    ) -> Result<Trajectory<f64>, SimError>;
}

impl<M: Model<f64> + Clone + Default + 'static> DynModel for M {
    fn info(&self) -> &'static ModelInfo {
        <M as Model<f64>>::info(self)
    }

    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status {
        <M as Model<f64>>::accelerations(self, t, q, qd, u, ud, qdd)
    }

    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status {
        <M as Model<f64>>::outputs(self, t, q, qd, u, ud, out)
    }

    fn dependent_names(&self) -> &'static [&'static str] {
        <M as Model<f64>>::dependent_names(self)
    }

    fn dependents(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status {
        <M as Model<f64>>::dependents(self, t, q, qd, u, ud, out)
    }

    fn jacobian(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], jac: &mut [f64]) -> Status {
        <M as Model<f64>>::jacobian(self, t, q, qd, u, ud, jac)
    }

    fn has_jacobian(&self) -> bool {
        <M as Model<f64>>::has_jacobian(self)
    }

    fn param(&self, name: &str) -> Result<f64, UnknownParameter> {
        let index = param_index(<M as Model<f64>>::info(self), name)?;
        Ok(<M as Model<f64>>::param(self, index))
    }

    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        let info = <M as Model<f64>>::info(self);
        let index = param_index(info, name)?;
        info.parameters[index].check(value).map_err(UnknownParameter::OutOfRange)?;
        <M as Model<f64>>::set_param(self, index, value);
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn DynModel> {
        Box::new(self.clone())
    }

    fn simulate(&self, roads: &[&dyn Road], x0: &[f64], options: &SimOptions) -> Result<Trajectory<f64>, SimError> {
        mechgen_runtime::simulate(self, roads, x0, options)
    }

    fn simulate_observed(
        &self,
        roads: &[&dyn Road],
        x0: &[f64],
        options: &SimOptions,
        observer: &dyn Fn(f64),
    ) -> Result<Trajectory<f64>, SimError> {
        let observed = Observed { model: self, observer, calls: Cell::new(0) };
        mechgen_runtime::simulate(&observed, roads, x0, options)
    }
}

impl Clone for Box<dyn DynModel> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

impl fmt::Debug for dyn DynModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "DynModel({})", self.info().name)
    }
}

fn param_index(info: &'static ModelInfo, name: &str) -> Result<usize, UnknownParameter> {
    info.param_index(name).ok_or_else(|| UnknownParameter::Unknown { info, name: name.to_string() })
}

/// A model that reports its time to an observer: the wrapper is generic, so its `INFO` is the wrapped
/// model's and the run is the same as without it.
struct Observed<'a, M> {
    model: &'a M,
    observer: &'a dyn Fn(f64),
    calls: Cell<u32>,
}

impl<M: Model<f64>> Model<f64> for Observed<'_, M> {
    const INFO: &'static ModelInfo = M::INFO;

    fn info(&self) -> &'static ModelInfo {
        self.model.info()
    }

    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status {
        let calls = self.calls.get().wrapping_add(1);
        self.calls.set(calls);
        if calls.is_multiple_of(OBSERVE_EVERY) {
            (self.observer)(t);
        }
        self.model.accelerations(t, q, qd, u, ud, qdd)
    }

    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status {
        self.model.outputs(t, q, qd, u, ud, out)
    }

    fn param(&self, index: usize) -> f64 {
        self.model.param(index)
    }

    fn set_param(&mut self, _index: usize, _value: f64) {
        // The wrapper only borrows the model; the driver never sets parameters.
    }
}

/// A registered model: its static description, a one-line summary and a constructor of its default
/// parameter set.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    /// What the model's slices mean (its name is `info.name`).
    pub info: &'static ModelInfo,
    /// One-line description for `mechgen models`.
    pub description: &'static str,
    make: fn() -> Box<dyn DynModel>,
    /// Monomorphic batch and benchmark entry points (models registered with [`register_family`]).
    batch: Option<BatchFn>,
    rows: Option<RowsFn>,
    bench: Option<BenchFn>,
}

/// A monomorphic batch entry point.
type BatchFn = fn(&Study<'_>, usize) -> Result<BatchOutput, BatchError>;
type RowsFn = fn(&[f64], &[f64], crate::rows::Quantity, &mut [f64], usize) -> Result<(), crate::rows::RowsError>;
/// A monomorphic benchmark entry point.
type BenchFn = fn(&BenchOptions) -> Result<BenchReport, BatchError>;

impl ModelEntry {
    /// The model's name (`quarter-car-linear`).
    pub fn name(&self) -> &'static str {
        self.info.name
    }

    /// A new instance with the declared default parameters.
    pub fn instantiate(&self) -> Box<dyn DynModel> {
        (self.make)()
    }

    /// Runs a Monte-Carlo batch of this model ([`mechgen_runtime::batch::run`] instantiated for the
    /// model's `Params<S>` with `S` of `study.lanes` lanes).
    pub fn run_batch(&self, study: &Study<'_>) -> Result<BatchOutput, StudyError> {
        self.run_samples_from(study, 0)
    }

    /// Runs samples `first..first + study.options.samples` of a study (a shard of it): batch sample `i`
    /// takes the parameters (`study.vary`) and roads of study sample `first + i`, and its failure, if
    /// any, is numbered `first + i`. Each sample's result is the one the whole study gives it.
    pub fn run_samples_from(&self, study: &Study<'_>, first: usize) -> Result<BatchOutput, StudyError> {
        let run = self.batch.ok_or(StudyError::NotBatched { model: self.info.name })?;
        run(study, first).map_err(StudyError::Batch)
    }

    /// The accelerations or outputs of this model with parameter `values` (order of `info.parameters`)
    /// at every row `[q, q_dot, u, u_dot]` of `states` (row-major), into the rows of `out`, in SIMD
    /// lanes on `threads` threads (0: every core); see [`crate::rows`].
    pub fn evaluate_rows(
        &self,
        values: &[f64],
        states: &[f64],
        quantity: crate::rows::Quantity,
        out: &mut [f64],
        threads: usize,
    ) -> Result<(), crate::rows::RowsError> {
        let rows = self.rows.ok_or(crate::rows::RowsError::NotBatched { model: self.info.name })?;
        rows(values, states, quantity, out, threads)
    }

    /// Measures this model (what `mechgen bench` prints).
    pub fn bench(&self, options: &BenchOptions) -> Result<BenchReport, StudyError> {
        let bench = self.bench.ok_or(StudyError::NotBatched { model: self.info.name })?;
        bench(options).map_err(StudyError::Batch)
    }
}

impl fmt::Debug for ModelEntry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ModelEntry").field("name", &self.info.name).field("description", &self.description).finish()
    }
}

fn make_default<M: Model<f64> + Clone + Default + 'static>() -> Box<dyn DynModel> {
    Box::new(M::default())
}

/// The registry entry of model type `M`, named by `M::INFO.name`. It runs single simulations only;
/// [`register_family`] adds batches and benchmarks.
pub const fn register<M: Model<f64> + Clone + Default + 'static>(description: &'static str) -> ModelEntry {
    ModelEntry { info: M::INFO, description, make: make_default::<M>, batch: None, bench: None, rows: None }
}

/// The registry entry of model family `M` (see [`Family`]): single runs, and Monte-Carlo batches and
/// benchmarks in `f64`, `f64x4` and `f64x8` lanes, each monomorphised for the concrete model type.
pub const fn register_family<M: Family>(description: &'static str) -> ModelEntry {
    ModelEntry {
        info: M::INFO,
        description,
        make: make_default::<M>,
        batch: Some(run_study_from::<M>),
        bench: Some(bench_model::<M>),
        rows: Some(crate::rows::evaluate::<M>),
    }
}

/// The entry of a model family whose description is only known at run time (a solver loaded from a
/// library, see [`crate::build::loaded`]): like [`register_family`], with the description given.
pub(crate) fn register_loaded<M: Family>(info: &'static ModelInfo, description: &'static str) -> ModelEntry {
    ModelEntry {
        info,
        description,
        make: make_default::<M>,
        batch: Some(run_study_from::<M>),
        bench: Some(bench_model::<M>),
        // The row evaluation reads `M::INFO`, which a loaded solver knows only at run time.
        rows: None,
    }
}

/// Every registered model, in listing order.
pub fn models() -> Vec<ModelEntry> {
    MODELS.to_vec()
}

/// The registry entry called `name`.
pub fn entry(name: &str) -> Result<ModelEntry, UnknownModel> {
    MODELS
        .iter()
        .find(|m| m.name() == name)
        .copied()
        .ok_or_else(|| UnknownModel { name: name.to_string(), known: MODELS.iter().map(ModelEntry::name).collect() })
}

/// A new instance, with default parameters, of the model called `name`.
pub fn find(name: &str) -> Result<Box<dyn DynModel>, UnknownModel> {
    entry(name).map(|e| e.instantiate())
}

/// No registered model has the requested name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownModel {
    /// The name asked for.
    pub name: String,
    /// The registered names.
    pub known: Vec<&'static str>,
}

impl fmt::Display for UnknownModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown model `{}` (known models: {})", self.name, self.known.join(", "))
    }
}

impl std::error::Error for UnknownModel {}

/// A model has no parameter of the requested name, or the value is outside the parameter's range.
#[derive(Clone, Debug, PartialEq)]
pub enum UnknownParameter {
    /// No parameter of that name.
    Unknown {
        /// The model asked.
        info: &'static ModelInfo,
        /// The name asked for.
        name: String,
    },
    /// The value is not finite or outside the declared range.
    OutOfRange(mechgen_runtime::ParamOutOfRange),
}

impl fmt::Display for UnknownParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Unknown { info, name } => {
                let known: Vec<&str> = info.parameters.iter().map(|p| p.name).collect();
                write!(f, "model `{}` has no parameter `{name}` (parameters: {})", info.name, known.join(", "))
            }
            Self::OutOfRange(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for UnknownParameter {}

// ---------------------------------------------------------------------------------------------------
// Monomorphic batch and benchmark entry points.

/// A model type at every scalar: the `f64` instance of an emitted solver's `Params<S>` names the
/// whole family, so that the registry can instantiate batches in SIMD lanes for it.
pub trait Family: Model<f64> + Clone + Default + Send + Sync + 'static {
    /// The same model computing in scalar `S` (one parameter set per lane).
    type At<S: Scalar + Send + Sync>: Model<S> + Clone + Default + Send + Sync;
    /// The four- and eight-lane types of the AVX paths: `Lanes4`/`Lanes8` (AVX registers) for an
    /// emitted solver, whose evaluations the AVX loops compile for those registers (inlined whole,
    /// or each in a function of its own: `batch::kernel`), else `wide`'s (a hand-written model's
    /// methods are compiled for the baseline only, where each `Lanes` operation would be a call).
    /// `auto` picks the AVX paths only for a family whose types widen.
    type Avx4: Scalar + Send + Sync;
    /// See [`Avx4`](Self::Avx4).
    type Avx8: Scalar + Send + Sync;

    /// ns per call of `Model::accelerations` and of the emitted `rhs`, both on the same arrays over
    /// `states` (`[q, qd, u, ud]` each, laid out before the clock starts, so that the two loops differ
    /// only in the call), the minimum over passes within `budget` each; `None` for a hand-written
    /// model without an emitted `rhs`.
    fn rhs_ns_and_bare(&self, states: &[f64], budget: Duration) -> Option<(f64, f64)> {
        let _ = (states, budget);
        None
    }
}

/// The [`Family`] of an emitted solver's module: its `Params` at every scalar and its bare `rhs`.
macro_rules! family {
    ($module:ident, $four:ty, $eight:ty) => {
        // `SimdPath::auto` asks the eight-lane type for both widths.
        const _: () = assert!(<$four as Scalar>::WIDENS == <$eight as Scalar>::WIDENS);

        impl Family for $module::Params<f64> {
            type At<S: Scalar + Send + Sync> = $module::Params<S>;
            type Avx4 = $four;
            type Avx8 = $eight;

            fn rhs_ns_and_bare(&self, states: &[f64], budget: Duration) -> Option<(f64, f64)> {
                // The states as the emitted arrays, built before the clock starts.
                let mut prepared: Vec<($module::State<f64>, $module::Input<f64>)> = Vec::new();
                let (n, m) = ($module::State::<f64>::default().q.len(), $module::Input::<f64>::default().u.len());
                for s in states.chunks_exact(2 * (n + m)) {
                    let (mut x, mut i) = ($module::State::<f64>::default(), $module::Input::<f64>::default());
                    x.q.copy_from_slice(&s[..n]);
                    x.qd.copy_from_slice(&s[n..2 * n]);
                    i.u.copy_from_slice(&s[2 * n..2 * n + m]);
                    i.ud.copy_from_slice(&s[2 * n + m..]);
                    prepared.push((x, i));
                }
                let through_trait = crate::bench::min_ns_per_op(prepared.len(), budget, 3, || {
                    let p = black_box(self);
                    let mut acc = 0.0;
                    let mut qdd = $module::State::<f64>::default().q;
                    for (x, i) in black_box(&prepared[..]) {
                        let status = Model::<f64>::accelerations(p, 0.0, &x.q, &x.qd, &i.u, &i.ud, &mut qdd);
                        acc += qdd[0] + f64::from(status.is_ok());
                    }
                    black_box(acc);
                });
                let bare = crate::bench::min_ns_per_op(prepared.len(), budget, 3, || {
                    let p = black_box(self);
                    let mut acc = 0.0;
                    for (x, i) in black_box(&prepared[..]) {
                        let (a, status) = $module::rhs(p, 0.0, &x.q, &x.qd, &i.u, &i.ud);
                        acc += a[0] + f64::from(status.is_ok());
                    }
                    black_box(acc);
                });
                Some((through_trait, bare))
            }
        }
    };
}

family!(mcpherson_exact, Lanes4, Lanes8);
family!(mcpherson_variant, Lanes4, Lanes8);
family!(mcpherson_paper, Lanes4, Lanes8);
family!(double_wishbone, Lanes4, Lanes8);

impl Family for QuarterCar<f64> {
    type At<S: Scalar + Send + Sync> = QuarterCar<S>;
    type Avx4 = f64x4;
    type Avx8 = f64x8;
}

/// Why a study or a benchmark through the registry did not run.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyError {
    /// The model was registered with [`register`], without its family of scalar types.
    NotBatched {
        /// The model.
        model: &'static str,
    },
    /// The batch could not start (options, metrics, roads).
    Batch(BatchError),
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotBatched { model } => write!(f, "model `{model}` is registered for single runs only (no batches)"),
            Self::Batch(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for StudyError {}

/// The lane widths a batch can run in.
pub const LANE_WIDTHS: [usize; 3] = [1, 4, 8];

/// A Monte-Carlo study of a registered model (see [`ModelEntry::run_batch`]).
#[derive(Clone, Copy)]
pub struct Study<'a> {
    /// Every sample's parameter values before `vary`, in the order of `info.parameters`.
    pub values: &'a [f64],
    /// Sets sample `i`'s varied parameters in the values (see [`mechgen_runtime::batch::run`]).
    pub vary: &'a (dyn Fn(usize, &mut [f64]) + Sync),
    /// Each sample's roads.
    pub roads: &'a StudyRoads,
    /// Samples, times, metrics, threads, chunk.
    pub options: BatchOptions,
    /// Lanes per SIMD vector: 1 (`f64`), 4 (`f64x4`) or 8 (`f64x8`). The results do not depend on it.
    pub lanes: usize,
    /// Called with the number of finished samples after every chunk.
    pub progress: Option<&'a (dyn Fn(usize) + Sync)>,
}

impl fmt::Debug for Study<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Study").field("options", &self.options).field("lanes", &self.lanes).finish_non_exhaustive()
    }
}

pub(crate) fn run_study<F: Family>(study: &Study<'_>) -> Result<BatchOutput, BatchError> {
    run_study_from::<F>(study, 0)
}

/// [`run_study`] of the samples `first..` of a study (see [`ModelEntry::run_samples_from`]).
pub(crate) fn run_study_from<F: Family>(study: &Study<'_>, first: usize) -> Result<BatchOutput, BatchError> {
    // The portable path computes in `wide`'s types, fixed to the build's SSE2 registers; the AVX
    // paths in the family's AVX lane types (`Family::Avx4`: `Lanes` for an emitted solver, else
    // `wide`'s again).
    let simd = study.options.simd.unwrap_or_else(|| SimdPath::auto(<F::Avx8 as Scalar>::WIDENS));
    let study = &Study { options: BatchOptions { simd: Some(simd), ..study.options }, ..*study };
    let portable = simd == SimdPath::Portable;
    match study.lanes {
        1 => run_study_in::<f64, F::At<f64>>(study, first),
        4 if portable => run_study_in::<f64x4, F::At<f64x4>>(study, first),
        4 => run_study_in::<F::Avx4, F::At<F::Avx4>>(study, first),
        8 if portable => run_study_in::<f64x8, F::At<f64x8>>(study, first),
        8 => run_study_in::<F::Avx8, F::At<F::Avx8>>(study, first),
        lanes => {
            Err(BatchError::InvalidOption { name: "lanes", value: lanes as f64, requirement: "must be 1, 4 or 8" })
        }
    }
}

fn run_study_in<S, M>(study: &Study<'_>, first: usize) -> Result<BatchOutput, BatchError>
where
    S: Scalar + Send + Sync,
    M: Model<S> + Clone + Default + Sync,
{
    let mut model = M::default();
    for (i, &v) in study.values.iter().enumerate().take(model.info().parameters.len()) {
        model.set_param(i, S::splat(v));
    }
    if first == 0 {
        return batch::run(&model, study.vary, study.roads, &study.options, study.progress);
    }
    let vary = |sample: usize, values: &mut [f64]| (study.vary)(first + sample, values);
    let roads = Offset { roads: study.roads, first };
    let mut out = batch::run(&model, &vary, &roads, &study.options, study.progress).map_err(|e| match e {
        BatchError::Road { sample, source } => BatchError::Road { sample: first + sample, source },
        e => e,
    })?;
    for failure in out.samples.iter_mut().filter_map(|s| s.as_mut().err()) {
        failure.sample += first;
    }
    Ok(out)
}

/// The roads of samples `first..` of a study as the roads of samples `0..` of a batch.
struct Offset<'a> {
    roads: &'a StudyRoads,
    first: usize,
}

impl SampleRoads for Offset<'_> {
    type Road<'r>
        = StudyRoad<'r>
    where
        Self: 'r;

    fn road(&self, sample: usize, input: usize) -> Result<StudyRoad<'_>, InvalidRoad> {
        self.roads.road(self.first + sample, input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mechgen_runtime::road::{self, Constant};
    use mechgen_runtime::{Method, integrate::Dopri5Options};

    #[test]
    fn names_are_unique_and_every_entry_builds_its_model() {
        let all = models();
        for (i, m) in all.iter().enumerate() {
            assert!(all[..i].iter().all(|o| o.name() != m.name()), "{} registered twice", m.name());
            let model = m.instantiate();
            assert_eq!(model.info(), m.info);
            for p in m.info.parameters {
                assert_eq!(model.param(p.name).unwrap(), p.default, "{} {}", m.name(), p.name);
            }
        }
    }

    #[test]
    fn parameters_are_set_by_name_and_unknown_names_are_errors() {
        let mut car = find("quarter-car-linear").unwrap();
        car.set_param("ct", 3100.0).unwrap();
        let copy = car.clone();
        assert_eq!(copy.param("ct").unwrap(), 3100.0);
        let e = car.param("kk").unwrap_err();
        assert_eq!(
            e.to_string(),
            "model `quarter-car-linear` has no parameter `kk` (parameters: ms, mu, ks, cs, kt, ct)"
        );
        let e = find("mcpherson").unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown model `mcpherson` (known models: mcpherson-exact, mcpherson-variant, mcpherson-paper, double-wishbone, quarter-car-linear)"
        );
    }

    #[test]
    fn a_run_through_the_registry_is_the_direct_run_and_observing_it_changes_nothing() {
        let car = QuarterCar::<f64> { ks: 30000.0, ..QuarterCar::default() };
        let mut boxed = find("quarter-car-linear").unwrap();
        boxed.set_param("ks", 30000.0).unwrap();
        let paper = road::paper();
        let options = SimOptions {
            t0: 14.0,
            t_end: 17.0,
            method: Method::Dopri5(Dopri5Options::with_tolerances(1e-8, 1e-11)),
            output_interval: 0.01,
            ..SimOptions::default()
        };
        let direct = mechgen_runtime::simulate(&car, &[&paper], &[0.0; 4], &options).unwrap();
        let via = boxed.simulate(&[&paper], &[0.0; 4], &options).unwrap();
        let seen = Cell::new(0.0);
        let observed = boxed.simulate_observed(&[&paper], &[0.0; 4], &options, &|t| seen.set(t)).unwrap();
        assert_eq!(direct, via);
        assert_eq!(direct, observed);
        assert!(seen.get() > 14.0 && seen.get() <= 17.0, "last observed time {}", seen.get());
        let flat = Constant { height: 0.0 };
        assert!(boxed.simulate(&[&flat, &flat], &[0.0; 4], &options).is_err());
    }
}
