//! Batches of independent simulations in SIMD lanes across cores (Monte-Carlo studies).
//!
//! A batch advances `samples` independent runs of one model. Sample `i` has its own parameter values
//! (a caller's function of `i`, see [`Variation`] for seeded distributions) and its own road
//! realisation (see [`SampleRoads`]; [`Iso8608Roads`] derives each sample's ISO 8608 seed from the study
//! seed and `i` with [`sample_seed`]). Every run starts at rest at zero and takes fixed RK4 steps
//! through [`Model::step_rk4`](crate::Model::step_rk4) (the emitted solvers' fused step) on the grid
//! `t_k = k dt`, the last step shortened to end at `t_end` when `t_end` is not on the grid. The inputs
//! of the step from `t_k` are each lane's road at `t_k`, `t_k + h/2` and `t_{k+1}`; the end values are
//! kept as the next step's start values, so each step evaluates every road twice.
//!
//! ```
//! use mechgen_runtime::batch::{self, BatchOptions, Distribution, Iso8608Roads, Metric, MetricSet, Variation};
//! use mechgen_runtime::road::{Iso8608Class, Iso8608Options};
//! use mechgen_runtime::models::{QUARTER_CAR_INFO, QuarterCar};
//!
//! // 20 linear quarter cars, four to a SIMD vector, with a normally distributed suspension spring,
//! // each on its own class C road at 20 m/s for 2 s.
//! let ks = QUARTER_CAR_INFO.param_index("ks").unwrap();
//! let vary = [Variation { param: ks, distribution: Distribution::Normal { mean: 38404.0, sd: 1920.0 } }];
//! let params = |sample: usize, values: &mut [f64]| Variation::apply(&vary, 42, sample, values);
//! let roads = Iso8608Roads { options: Iso8608Options::new(Iso8608Class::C, 20.0), seed: 42 };
//! let metrics = MetricSet::available(&QUARTER_CAR_INFO); // all but the camber (no `beta` output)
//! let options = BatchOptions { samples: 20, t_end: 2.0, dt: 1e-3, metrics, threads: 2, ..BatchOptions::default() };
//! let out = batch::run(&QuarterCar::<wide::f64x4>::default(), &params, &roads, &options, None).unwrap();
//! assert_eq!(out.failure_count(), 0);
//! let body = out.stats(Metric::BodyAccelRms).unwrap();
//! assert!(body.count == 20 && body.min > 0.0 && body.min < body.max);
//! ```
//!
//! # Metrics
//!
//! After every step the batch updates the requested [`Metric`]s of each sample from the accepted
//! state at `t_{k+1}`, for the states with `metrics_from < t_{k+1} <= t_end` (so the start `t_0` is
//! never a sample, and a window of whole periods holds each phase once):
//!
//! * [`Metric::BodyAccelRms`]: RMS of `zs_ddot`, the sprung-mass acceleration, evaluated by
//!   [`Model::accelerations`](crate::Model::accelerations) at the accepted state with the inputs at
//!   `t_{k+1}` (the exact acceleration of the recorded state, as `mechgen simulate` writes it, at the
//!   price of a fifth evaluation per step; the RK4 stages are never at the accepted state).
//! * [`Metric::BodyAccelWkRms`]: the same acceleration through the ISO 2631-1 Wk filter
//!   ([`WkFilter`](crate::metrics::WkFilter), fed from the first step on so that it is settled at
//!   `metrics_from`), then RMS.
//! * [`Metric::TyreLoadRms`]: RMS of the dynamic tyre load
//!   `kt ((zu - zr) - (zu - zr)(0)) + bt (zu_dot - zr_dot)`: the spring force less its static value
//!   at the start, plus the damper force (zero at rest, so it has no static part). `kt` is the
//!   parameter `kt`; the damping term is included when the model has a tyre damping parameter (`bt`
//!   or `ct`) and left out otherwise; `zr` is the input `zr` (or the model's only input).
//! * [`Metric::SuspensionTravelMax`]: `max |(zs - zu) - (zs - zu)(0)|`, the largest relative
//!   body-wheel displacement from the start.
//! * [`Metric::CamberRms`]: RMS of the output `beta` minus its value at the start (the outputs are
//!   only evaluated when this metric is asked for).
//!
//! A metric needs named coordinates (`zs`, `zu`), inputs, parameters or outputs; asking for one that
//! the model cannot give is a [`BatchError::MetricUnavailable`] at setup, never a column of NaN.
//! [`MetricSet::available`] lists what a model supports.
//!
//! # Determinism
//!
//! Samples are split into chunks of a fixed number of samples ([`BatchOptions::chunk`]), independent of
//! the thread count; each chunk writes the results of its samples at their indices, and nothing is
//! summed across samples (statistics come later, in index order, from [`BatchOutput::stats`]). The
//! lanes of `wide::f64x4` and `f64x8` compute the same IEEE operations as `f64` (see the scalar
//! module), the streaming metrics are lane-wise too, and no operation mixes lanes, so every sample's
//! result is bit-for-bit the same for any thread count, chunk size or lane width (the tests check
//! all three).
//!
//! # Allocation
//!
//! Each chunk allocates its scratch buffers once and each group of lanes builds its roads before its
//! time loop; the time loop itself does not touch the heap, not even when a sample fails (the failure
//! is kept in preallocated storage and turned into a [`SampleFailure`] after the loop).
//!
//! # Failures
//!
//! A step whose status is not OK, or whose state is not finite, is re-run for each live lane on its
//! own (the lane's parameters, state and inputs splatted across the vector), which finds the failing
//! lanes exactly. Each failing sample is reported with its index, the time and state of its last
//! accepted step and the status; its lane then copies a live lane of the same vector (parameters,
//! state, road) so that the other lanes go on unaffected. Should the per-lane re-runs find no
//! failing lane (which lane-exact arithmetic rules out), every live lane of the vector is reported
//! failed rather than risk a silent NaN.

mod engine;
mod inputs;
#[doc(hidden)]
pub mod kernel;
mod metric;
mod options;
mod output;
mod plan;
mod roads;
mod sampling;
mod simd;

pub use engine::run;
pub use metric::{Metric, MetricSet, SampleMetrics};
pub use options::{BatchError, BatchOptions, DEFAULT_CHUNK, MAX_LANES};
pub use output::{BatchOutput, SampleFailure, SampleResult};
pub use roads::{Iso8608Roads, SameRoad, SampleRoads, Shifted, StudyRoad, StudyRoads};
pub use sampling::{Distribution, ROAD_STREAM, SampleRng, Variation, sample_seed};
pub use simd::{SimdPath, UnknownSimdPath};
