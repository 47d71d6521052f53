//! Batches of independent simulations in SIMD lanes across cores (Monte-Carlo studies).
//!
//! A batch advances `samples` independent runs of one model. Sample `i` has its own parameter values
//! (a caller's function of `i`, see [`Variation`] for seeded distributions) and its own road
//! realisation (see [`SampleRoads`]; [`Iso8608Roads`] derives each sample's ISO 8608 seed from the study
//! seed and `i` with [`sample_seed`]). Every run starts at rest at zero and takes fixed RK4 steps
//! through [`Model::step_rk4`] (the emitted solvers' fused step) on the grid `t_k = k dt`, the last step
//! shortened to end at `t_end` when `t_end` is not on the grid. The inputs of the step from `t_k` are
//! each lane's road at `t_k`, `t_k + h/2` and `t_{k+1}`; the end values are kept as the next step's
//! start values, so each step evaluates every road twice.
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
//!   [`Model::accelerations`] at the accepted state with the inputs at `t_{k+1}` (the exact
//!   acceleration of the recorded state, as `mechgen simulate` writes it, at the price of a fifth
//!   evaluation per step; the RK4 stages are never at the accepted state).
//! * [`Metric::BodyAccelWkRms`]: the same acceleration through the ISO 2631-1 Wk filter
//!   ([`WkFilter`], fed from the first step on so that it is settled at `metrics_from`), then RMS.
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

use core::fmt;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use rayon::prelude::*;

use crate::metrics::{MaxAbs, MetricsError, Rms, Stats, WkFilter};
use crate::model::MAX_STEP_COORDINATES;
use crate::road::{BoxedRoad, InvalidRoad, Iso8608, Iso8608Options, Road};
use crate::system::MAX_INPUTS;
use crate::{Model, ModelInfo, Scalar, Status};

/// The widest scalar a batch supports (`wide::f64x8`).
pub const MAX_LANES: usize = 8;

/// Default number of samples per work item.
pub const DEFAULT_CHUNK: usize = 64;

/// Most steps one sample may take.
const MAX_STEPS: f64 = 1e12;

/// The stream of [`sample_seed`] from which road `input` of a sample takes its seed: `ROAD_STREAM +
/// input`. Parameter draws of [`Variation`] use the streams `1 + parameter index`, below it.
pub const ROAD_STREAM: u64 = 1 << 32;

// ---------------------------------------------------------------------------------------------------
// Metrics.

/// A per-sample result of a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    /// RMS of the sprung-mass acceleration `zs_ddot` (m/s²).
    BodyAccelRms,
    /// RMS of the ISO 2631-1 Wk-weighted sprung-mass acceleration (m/s²).
    BodyAccelWkRms,
    /// RMS of the dynamic tyre load (N).
    TyreLoadRms,
    /// Largest relative body-wheel displacement `|zs - zu|` from the start (m).
    SuspensionTravelMax,
    /// RMS of the camber change `beta - beta(0)` (rad).
    CamberRms,
}

impl Metric {
    /// Number of metrics.
    pub const COUNT: usize = 5;

    /// Every metric, in report order.
    pub const ALL: [Metric; Metric::COUNT] = [
        Metric::BodyAccelRms,
        Metric::BodyAccelWkRms,
        Metric::TyreLoadRms,
        Metric::SuspensionTravelMax,
        Metric::CamberRms,
    ];

    /// The name used in reports and on the command line (`body_accel_rms`).
    pub fn name(self) -> &'static str {
        match self {
            Self::BodyAccelRms => "body_accel_rms",
            Self::BodyAccelWkRms => "body_accel_wk_rms",
            Self::TyreLoadRms => "tyre_load_rms",
            Self::SuspensionTravelMax => "suspension_travel_max",
            Self::CamberRms => "camber_rms",
        }
    }

    /// The SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Self::BodyAccelRms | Self::BodyAccelWkRms => "m/s^2",
            Self::TyreLoadRms => "N",
            Self::SuspensionTravelMax => "m",
            Self::CamberRms => "rad",
        }
    }

    /// A short description for plots and tables.
    pub fn description(self) -> &'static str {
        match self {
            Self::BodyAccelRms => "RMS body acceleration",
            Self::BodyAccelWkRms => "Wk-weighted RMS body acceleration",
            Self::TyreLoadRms => "RMS dynamic tyre load",
            Self::SuspensionTravelMax => "max suspension travel",
            Self::CamberRms => "RMS camber change",
        }
    }

    /// The metric called `name` (see [`name`](Self::name)).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of [`Metric`]s.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct MetricSet(u8);

impl MetricSet {
    /// No metric.
    pub const EMPTY: MetricSet = MetricSet(0);
    /// Every metric.
    pub const ALL: MetricSet = MetricSet((1 << Metric::COUNT) - 1);

    /// The set of `metrics`.
    pub fn of(metrics: &[Metric]) -> Self {
        metrics.iter().fold(Self::EMPTY, |s, &m| s.with(m))
    }

    /// This set and `metric`.
    pub fn with(self, metric: Metric) -> Self {
        Self(self.0 | 1 << metric.index())
    }

    /// True when `metric` is in the set.
    pub fn contains(self, metric: Metric) -> bool {
        self.0 & (1 << metric.index()) != 0
    }

    /// The metrics of the set, in report order.
    pub fn iter(self) -> impl Iterator<Item = Metric> {
        Metric::ALL.into_iter().filter(move |&m| self.contains(m))
    }

    /// Number of metrics in the set.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// True when the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The metrics that a model with description `info` can give.
    pub fn available(info: &ModelInfo) -> Self {
        Metric::ALL.into_iter().filter(|&m| Plan::resolve(info, Self::EMPTY.with(m)).is_ok()).collect()
    }
}

impl FromIterator<Metric> for MetricSet {
    fn from_iter<I: IntoIterator<Item = Metric>>(iter: I) -> Self {
        iter.into_iter().fold(Self::EMPTY, Self::with)
    }
}

/// The metrics of one sample. A metric that was not asked for has no value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleMetrics {
    values: [f64; Metric::COUNT],
}

impl SampleMetrics {
    const NONE: SampleMetrics = SampleMetrics { values: [f64::NAN; Metric::COUNT] };

    /// The value of `metric`, if it was computed.
    pub fn get(&self, metric: Metric) -> Option<f64> {
        let v = self.values[metric.index()];
        (!v.is_nan()).then_some(v)
    }
}

/// What went wrong with one sample.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleFailure {
    /// Index of the sample in the batch.
    pub sample: usize,
    /// Time of the last accepted state (s): the step from here failed (0 when the model already failed
    /// at the initial state).
    pub t: f64,
    /// The last accepted state `[q, q_dot]`.
    pub state: Vec<f64>,
    /// What the model reported (`NON_FINITE` also when the step gave a non-finite state).
    pub status: Status,
}

impl fmt::Display for SampleFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "sample {} failed after t = {} s ({}); state there: [", self.sample, self.t, self.status)?;
        for (i, v) in self.state.iter().enumerate() {
            write!(f, "{}{v}", if i == 0 { "" } else { ", " })?;
        }
        f.write_str("]")
    }
}

/// The result of one sample.
pub type SampleResult = Result<SampleMetrics, SampleFailure>;

/// Everything a batch produced, per sample in index order.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchOutput {
    /// The metrics computed.
    pub metrics: MetricSet,
    /// Sample `i`'s metrics or failure at index `i`.
    pub samples: Vec<SampleResult>,
    /// Steps per sample.
    pub steps: u64,
    /// Lanes of the scalar type the batch ran in.
    pub lanes: usize,
    /// Threads it ran on.
    pub threads: usize,
}

impl BatchOutput {
    /// The values of `metric` over the samples that did not fail, in index order (empty when it was
    /// not computed).
    pub fn values(&self, metric: Metric) -> Vec<f64> {
        self.samples.iter().filter_map(|s| s.as_ref().ok().and_then(|m| m.get(metric))).collect()
    }

    /// Summary statistics of `metric` over the samples that did not fail; `None` when there are none.
    pub fn stats(&self, metric: Metric) -> Option<Stats> {
        Stats::of(&self.values(metric))
    }

    /// The failed samples, in index order.
    pub fn failures(&self) -> impl Iterator<Item = &SampleFailure> {
        self.samples.iter().filter_map(|s| s.as_ref().err())
    }

    /// Number of failed samples.
    pub fn failure_count(&self) -> usize {
        self.failures().count()
    }
}

// ---------------------------------------------------------------------------------------------------
// Options and errors.

/// How to run a batch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatchOptions {
    /// Number of samples.
    pub samples: usize,
    /// End time (s); every run starts at 0.
    pub t_end: f64,
    /// Step (s).
    pub dt: f64,
    /// Metrics are taken over the accepted states at `metrics_from < t <= t_end` (s).
    pub metrics_from: f64,
    /// The metrics to compute.
    pub metrics: MetricSet,
    /// Threads: 1 runs on the calling thread, 0 on a pool of one thread per core, `n` on a pool of `n`.
    pub threads: usize,
    /// Samples per work item (the unit of the fixed work split; a multiple of 8 keeps every SIMD
    /// vector full).
    pub chunk: usize,
}

impl Default for BatchOptions {
    fn default() -> Self {
        Self {
            samples: 1,
            t_end: 10.0,
            dt: 1e-3,
            metrics_from: 0.0,
            metrics: MetricSet::EMPTY,
            threads: 0,
            chunk: DEFAULT_CHUNK,
        }
    }
}

impl BatchOptions {
    /// Steps per sample: `ceil(t_end / dt)`, with a billionth of a step of slack for rounding.
    pub fn steps(&self) -> u64 {
        (self.t_end / self.dt - 1e-9).ceil().max(1.0) as u64
    }
}

/// Why a batch could not run. Every message is one line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BatchError {
    /// An option is out of its domain.
    #[error("invalid batch option {name} = {value}: {requirement}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A metric needs something the model does not have.
    #[error("metric `{metric}` needs {what} `{name}`, which model `{model}` does not have")]
    MetricUnavailable {
        /// The metric.
        metric: Metric,
        /// The model.
        model: &'static str,
        /// What kind of thing is missing (`a coordinate`).
        what: &'static str,
        /// Its name.
        name: &'static str,
    },
    /// The Wk weighting cannot be built for this step.
    #[error("metric `body_accel_wk_rms`: {0}")]
    Weighting(MetricsError),
    /// A sample's road could not be built.
    #[error("road of sample {sample}: {source}")]
    Road {
        /// The sample.
        sample: usize,
        /// Why.
        source: InvalidRoad,
    },
    /// The model has more coordinates than a step supports.
    #[error("the model has {coordinates} coordinates; batches support at most {max}", max = MAX_STEP_COORDINATES)]
    TooManyCoordinates {
        /// Model coordinates.
        coordinates: usize,
    },
    /// The model has more inputs than a batch supports.
    #[error("the model has {inputs} inputs; batches support at most {max}", max = MAX_INPUTS)]
    TooManyInputs {
        /// Model inputs.
        inputs: usize,
    },
    /// The scalar type has more lanes than [`MAX_LANES`].
    #[error("a scalar of {lanes} lanes is wider than the {max} lanes batches support", max = MAX_LANES)]
    TooManyLanes {
        /// Lanes of the scalar.
        lanes: usize,
    },
    /// The thread pool could not be built.
    #[error("cannot start the thread pool: {0}")]
    ThreadPool(String),
}

// ---------------------------------------------------------------------------------------------------
// Seeds, random streams, parameter distributions.

/// The SplitMix64 output function (Steele, Lea & Flood, OOPSLA 2014): a bijective mix of 64 bits.
fn mix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of stream `stream` of sample `sample` of a study seeded with `study_seed`: SplitMix64
/// mixes of the three, so neighbouring samples and streams get unrelated seeds. A sample's seeds do
/// not depend on the number of samples, the threads or the lanes.
pub fn sample_seed(study_seed: u64, sample: u64, stream: u64) -> u64 {
    mix(mix(mix(study_seed) ^ sample) ^ mix(stream))
}

/// A SplitMix64 random stream for one sample and purpose (see [`sample_seed`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleRng {
    state: u64,
}

impl SampleRng {
    /// Stream `stream` of sample `sample` of the study `study_seed`.
    pub fn new(study_seed: u64, sample: u64, stream: u64) -> Self {
        Self { state: sample_seed(study_seed, sample, stream) }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        // `mix` adds the increment itself; undo it so this is exactly SplitMix64.
        mix(self.state.wrapping_sub(0x9E37_79B9_7F4A_7C15))
    }

    /// Uniform in `(0, 1)`: the top 53 bits, offset by half a unit so neither end is reached.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal, by the Box–Muller transform of two uniforms (one value per call; libm's
    /// functions, so the value is the same on every platform).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
    }
}

/// A distribution of a parameter over the samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distribution {
    /// Normal with mean and standard deviation.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (>= 0).
        sd: f64,
    },
    /// Uniform on `[lo, hi]`.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end (>= lo).
        hi: f64,
    },
    /// Log-normal with the given mean and standard deviation of the value itself (not of its log):
    /// `ln x` is normal with `sigma² = ln(1 + (sd / mean)²)` and `mu = ln(mean) - sigma² / 2`.
    LogNormal {
        /// Mean (> 0).
        mean: f64,
        /// Standard deviation (>= 0).
        sd: f64,
    },
}

impl Distribution {
    /// `Err(requirement)` when the distribution's numbers are out of their domain.
    pub fn check(&self) -> Result<(), &'static str> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match *self {
            Self::Normal { mean, sd } if !finite(&[mean, sd]) || sd < 0.0 => {
                Err("normal needs a finite mean and a finite standard deviation >= 0")
            }
            Self::Uniform { lo, hi } if !finite(&[lo, hi]) || hi < lo => Err("uniform needs finite lo <= hi"),
            Self::LogNormal { mean, sd } if !finite(&[mean, sd]) || mean <= 0.0 || sd < 0.0 => {
                Err("lognormal needs a finite mean > 0 and a finite standard deviation >= 0")
            }
            _ => Ok(()),
        }
    }

    /// One draw from the distribution.
    pub fn sample(&self, rng: &mut SampleRng) -> f64 {
        match *self {
            Self::Normal { mean, sd } => mean + sd * rng.normal(),
            Self::Uniform { lo, hi } => lo + (hi - lo) * rng.uniform(),
            Self::LogNormal { mean, sd } => {
                let s2 = libm::log1p((sd / mean) * (sd / mean));
                libm::exp(libm::log(mean) - 0.5 * s2 + libm::sqrt(s2) * rng.normal())
            }
        }
    }
}

/// A parameter drawn from a distribution, independently for every sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variation {
    /// Index of the parameter (order of `INFO.parameters`).
    pub param: usize,
    /// Its distribution.
    pub distribution: Distribution,
}

impl Variation {
    /// Overwrites the varied entries of `values` with sample `sample`'s draws: parameter `p` draws
    /// from stream `1 + p` of [`SampleRng`], so a sample's value of a parameter depends on the seed, the
    /// sample and the parameter only (not on the order of the variations or on the other samples).
    pub fn apply(variations: &[Variation], study_seed: u64, sample: usize, values: &mut [f64]) {
        for v in variations {
            if let Some(slot) = values.get_mut(v.param) {
                let mut rng = SampleRng::new(study_seed, sample as u64, 1 + v.param as u64);
                *slot = v.distribution.sample(&mut rng);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// Roads per sample.

/// Where each sample's roads come from.
pub trait SampleRoads: Sync {
    /// The road of one input of one sample.
    type Road<'a>: Road
    where
        Self: 'a;

    /// The road driving input `input` of sample `sample`.
    fn road(&self, sample: usize, input: usize) -> Result<Self::Road<'_>, InvalidRoad>;
}

/// A fresh ISO 8608 realisation for every sample and input: `options` with the seed
/// `sample_seed(seed, sample, ROAD_STREAM + input)` (the seed in `options` is ignored), shifted
/// vertically to start at height 0 ([`Shifted`]). Every run starts at rest at zero, the static
/// equilibrium on a road at zero: without the shift a sample would start with its tyre deflected by
/// its road's random height at `t = 0` (about 14 mm RMS for class C), and that start-up jolt would
/// dominate its tyre-load metric. ISO 8608 defines a profile up to its mean level anyway.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iso8608Roads {
    /// Class, speed, length and band of every realisation.
    pub options: Iso8608Options,
    /// The study seed.
    pub seed: u64,
}

impl Iso8608Roads {
    /// The options of sample `sample`'s road on input `input`.
    pub fn options_of(&self, sample: usize, input: usize) -> Iso8608Options {
        Iso8608Options { seed: sample_seed(self.seed, sample as u64, ROAD_STREAM + input as u64), ..self.options }
    }
}

impl SampleRoads for Iso8608Roads {
    type Road<'a> = Shifted<Iso8608>;

    fn road(&self, sample: usize, input: usize) -> Result<Shifted<Iso8608>, InvalidRoad> {
        Iso8608::new(self.options_of(sample, input)).map(Shifted::to_start_at_zero)
    }
}

/// A road moved vertically by a constant: heights `z(t) - offset`, the same slopes.
#[derive(Clone, Debug, PartialEq)]
pub struct Shifted<R> {
    road: R,
    offset: f64,
}

impl<R: Road> Shifted<R> {
    /// `road` less its height at `t = 0`.
    pub fn to_start_at_zero(road: R) -> Self {
        let offset = road.eval(0.0).0;
        Self { road, offset }
    }

    /// The unshifted road.
    pub fn inner(&self) -> &R {
        &self.road
    }

    /// What is subtracted from the heights (m).
    pub fn offset(&self) -> f64 {
        self.offset
    }
}

impl<R: Road> Road for Shifted<R> {
    #[inline]
    fn eval(&self, t: f64) -> (f64, f64) {
        let (z, dz) = self.road.eval(t);
        (z - self.offset, dz)
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        self.road.next_breakpoint(after)
    }
}

/// The same road for every sample and input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SameRoad<R>(pub R);

impl<R: Road + Sync> SampleRoads for SameRoad<R> {
    type Road<'a>
        = &'a R
    where
        R: 'a;

    fn road(&self, _sample: usize, _input: usize) -> Result<&R, InvalidRoad> {
        Ok(&self.0)
    }
}

/// The roads of a study chosen at run time: random ISO 8608 per sample, or one road for all.
#[derive(Debug)]
pub enum StudyRoads {
    /// A fresh ISO 8608 realisation per sample and input.
    Iso8608(Iso8608Roads),
    /// One road (any spec) for every sample and input.
    Same(SameRoad<BoxedRoad>),
}

/// A road of [`StudyRoads`].
#[derive(Debug)]
pub enum StudyRoad<'a> {
    /// A sample's own ISO 8608 realisation.
    Iso8608(Shifted<Iso8608>),
    /// The shared road.
    Same(&'a BoxedRoad),
}

impl Road for StudyRoad<'_> {
    #[inline]
    fn eval(&self, t: f64) -> (f64, f64) {
        match self {
            Self::Iso8608(r) => r.eval(t),
            Self::Same(r) => r.eval(t),
        }
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        match self {
            Self::Iso8608(r) => r.next_breakpoint(after),
            Self::Same(r) => r.next_breakpoint(after),
        }
    }
}

impl SampleRoads for StudyRoads {
    type Road<'a> = StudyRoad<'a>;

    fn road(&self, sample: usize, input: usize) -> Result<StudyRoad<'_>, InvalidRoad> {
        match self {
            Self::Iso8608(r) => r.road(sample, input).map(StudyRoad::Iso8608),
            Self::Same(r) => r.road(sample, input).map(StudyRoad::Same),
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// The plan: which metrics, from which slots of the model.

/// The resolved metric inputs: slot indices into the model's coordinates, inputs, parameters, outputs.
#[derive(Clone, Copy, Debug)]
struct Plan {
    metrics: MetricSet,
    zs: usize,
    zu: usize,
    zr: usize,
    kt: usize,
    bt: Option<usize>,
    beta: usize,
    body: bool,
    weighted: bool,
    tyre: bool,
    travel: bool,
    camber: bool,
}

impl Plan {
    fn resolve(info: &ModelInfo, metrics: MetricSet) -> Result<Self, BatchError> {
        let missing = |metric, what, name| BatchError::MetricUnavailable { metric, model: info.name, what, name };
        let coordinate = |metric, name: &'static str| {
            info.coordinates.iter().position(|c| *c == name).ok_or_else(|| missing(metric, "a coordinate", name))
        };
        let mut plan = Plan {
            metrics,
            zs: 0,
            zu: 0,
            zr: 0,
            kt: 0,
            bt: None,
            beta: 0,
            body: metrics.contains(Metric::BodyAccelRms),
            weighted: metrics.contains(Metric::BodyAccelWkRms),
            tyre: metrics.contains(Metric::TyreLoadRms),
            travel: metrics.contains(Metric::SuspensionTravelMax),
            camber: metrics.contains(Metric::CamberRms),
        };
        for metric in metrics.iter() {
            match metric {
                Metric::BodyAccelRms | Metric::BodyAccelWkRms => plan.zs = coordinate(metric, "zs")?,
                Metric::SuspensionTravelMax => {
                    plan.zs = coordinate(metric, "zs")?;
                    plan.zu = coordinate(metric, "zu")?;
                }
                Metric::TyreLoadRms => {
                    plan.zu = coordinate(metric, "zu")?;
                    plan.zr = match info.inputs.iter().position(|u| *u == "zr") {
                        Some(i) => i,
                        None if info.inputs.len() == 1 => 0,
                        None => return Err(missing(metric, "a road input", "zr")),
                    };
                    plan.kt =
                        info.param_index("kt").ok_or_else(|| missing(metric, "a tyre stiffness parameter", "kt"))?;
                    plan.bt = info.param_index("bt").or_else(|| info.param_index("ct"));
                }
                Metric::CamberRms => {
                    plan.beta = info.output_index("beta").ok_or_else(|| missing(metric, "an output", "beta"))?;
                }
            }
        }
        Ok(plan)
    }

    fn accelerations(&self) -> bool {
        self.body || self.weighted
    }
}

// ---------------------------------------------------------------------------------------------------
// Running a batch.

/// Runs a batch: sample `i` is `model` with the parameter values that `params(i, values)` leaves in
/// `values` (which holds `model`'s values, lane 0, on entry; order of `INFO.parameters`), driven by
/// `roads.road(i, input)`. `progress`, when given, is called from the worker threads with the number
/// of samples finished so far after every chunk.
///
/// # Errors
/// A [`BatchError`] when an option is out of its domain, a metric is not available for the model, a
/// road cannot be built or the thread pool cannot start. Numerical failures of single samples are not
/// errors: they are in [`BatchOutput::samples`].
pub fn run<S, M, P, R>(
    model: &M,
    params: &P,
    roads: &R,
    options: &BatchOptions,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<BatchOutput, BatchError>
where
    S: Scalar + Send + Sync,
    M: Model<S> + Clone + Sync,
    P: Fn(usize, &mut [f64]) + Sync + ?Sized,
    R: SampleRoads + ?Sized,
{
    let job = Job::new(model, params, roads, options)?;
    let mut samples = vec![Ok(SampleMetrics::NONE); options.samples];
    let done = AtomicUsize::new(0);
    let chunk = options.chunk;
    let work = |(c, out): (usize, &mut [SampleResult])| {
        let result = job.chunk(c * chunk, out);
        let finished = done.fetch_add(out.len(), Ordering::Relaxed) + out.len();
        if let Some(report) = progress {
            report(finished);
        }
        result
    };
    // One thread runs on the caller's thread, without a pool; more share a kept pool. Either way the
    // chunks are the same and each writes only its own samples.
    let (outcome, threads): (Vec<Result<(), BatchError>>, usize) = if options.threads == 1 {
        (samples.chunks_mut(chunk).enumerate().map(work).collect(), 1)
    } else {
        let pool = pool(options.threads)?;
        (pool.install(|| samples.par_chunks_mut(chunk).enumerate().map(work).collect()), pool.current_num_threads())
    };
    // The first error in chunk order, whatever order the threads met them in.
    outcome.into_iter().collect::<Result<(), BatchError>>()?;
    Ok(BatchOutput { metrics: options.metrics, samples, steps: options.steps(), lanes: S::LANES, threads })
}

/// The thread pool of `threads` threads (0: one per core), built on first use and kept for the
/// process: repeated batches neither start nor stop threads, and no thread of an earlier batch is
/// still winding down (and allocating) while a later one runs.
fn pool(threads: usize) -> Result<Arc<rayon::ThreadPool>, BatchError> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    let mut pools = POOLS.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(Arc::clone(pool));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("mechgen-batch-{i}"))
        .build()
        .map_err(|e| BatchError::ThreadPool(e.to_string()))?;
    let pool = Arc::new(pool);
    pools.push((threads, Arc::clone(&pool)));
    Ok(pool)
}

/// A validated batch, shared by the worker threads.
struct Job<'a, S, M: ?Sized, P: ?Sized, R: ?Sized> {
    model: &'a M,
    params: &'a P,
    roads: &'a R,
    plan: Plan,
    /// A filter at rest, copied for every vector.
    wk: Option<WkFilter<S>>,
    steps: u64,
    dt: f64,
    t_end: f64,
    /// Metrics start at the first accepted state after this time.
    metrics_from: f64,
}

/// The inputs of one step, `[t, t + h/2, t + h]`, and their derivatives.
#[derive(Clone, Copy)]
struct Inputs<S> {
    u: [[S; MAX_INPUTS]; 3],
    ud: [[S; MAX_INPUTS]; 3],
}

/// What a per-lane re-run repeats: the evaluation at the initial state, or a step.
#[derive(Clone, Copy)]
enum Stage {
    Initial,
    Step { t: f64, h: f64, t1: f64 },
}

/// The streaming metrics of one vector of samples.
#[derive(Clone, Copy)]
struct Accumulators<S> {
    body: Rms<S>,
    weighted: Rms<S>,
    tyre: Rms<S>,
    travel: MaxAbs<S>,
    camber: Rms<S>,
}

/// Per-chunk scratch, allocated once before any time loop of the chunk.
struct Scratch<S> {
    /// Parameter values, lane-major (`lanes x parameters`).
    values: Vec<f64>,
    /// The outputs of a vector, and of a per-lane re-run.
    outputs: Vec<S>,
    lane_outputs: Vec<S>,
    /// The last accepted state of each failed lane (`lanes x 2n`).
    failed_states: Vec<f64>,
}

impl<'a, S, M, P, R> Job<'a, S, M, P, R>
where
    S: Scalar,
    M: Model<S> + Clone,
    P: Fn(usize, &mut [f64]) + Sync + ?Sized,
    R: SampleRoads + ?Sized,
{
    fn new(model: &'a M, params: &'a P, roads: &'a R, o: &BatchOptions) -> Result<Self, BatchError> {
        let bad = |name, value: f64, requirement| Err(BatchError::InvalidOption { name, value, requirement });
        if !(o.dt > 0.0 && o.dt.is_finite()) {
            return bad("dt", o.dt, "must be positive and finite");
        }
        if !(o.t_end > 0.0 && o.t_end.is_finite()) {
            return bad("t_end", o.t_end, "must be positive and finite");
        }
        if o.t_end / o.dt > MAX_STEPS {
            return bad("dt", o.dt, "gives more than 1e12 steps per sample");
        }
        if !(o.metrics_from >= 0.0 && o.metrics_from < o.t_end) {
            return bad("metrics_from", o.metrics_from, "must be at least 0 and before t_end");
        }
        if o.chunk == 0 {
            return bad("chunk", 0.0, "must be at least 1");
        }
        if S::LANES > MAX_LANES {
            return Err(BatchError::TooManyLanes { lanes: S::LANES });
        }
        let info = M::INFO;
        if info.coordinates.len() > MAX_STEP_COORDINATES {
            return Err(BatchError::TooManyCoordinates { coordinates: info.coordinates.len() });
        }
        if info.inputs.len() > MAX_INPUTS {
            return Err(BatchError::TooManyInputs { inputs: info.inputs.len() });
        }
        let plan = Plan::resolve(info, o.metrics)?;
        let wk = if plan.weighted { Some(WkFilter::new(o.dt).map_err(BatchError::Weighting)?) } else { None };
        // A bad road option fails for every sample alike: report it before starting the threads.
        if o.samples > 0 {
            for input in 0..info.inputs.len() {
                roads.road(0, input).map_err(|source| BatchError::Road { sample: 0, source })?;
            }
        }
        Ok(Self {
            model,
            params,
            roads,
            plan,
            wk,
            steps: o.steps(),
            dt: o.dt,
            t_end: o.t_end,
            // A billionth of a step of slack: the grid point `metrics_from` itself is not counted.
            metrics_from: o.metrics_from + 1e-9 * o.dt,
        })
    }

    /// Runs samples `first..first + out.len()`, writing their results to `out`.
    fn chunk(&self, first: usize, out: &mut [SampleResult]) -> Result<(), BatchError> {
        let info = M::INFO;
        let (lanes, np, n, m) = (S::LANES, info.parameters.len(), info.coordinates.len(), info.inputs.len());
        let zero = S::splat(0.0);
        let mut scratch = Scratch {
            values: vec![0.0; lanes * np],
            outputs: vec![zero; info.outputs.len()],
            lane_outputs: vec![zero; info.outputs.len()],
            failed_states: vec![0.0; lanes * 2 * n],
        };
        let mut roads = Vec::with_capacity(lanes * m);
        let defaults: Vec<f64> = (0..np).map(|i| self.model.param(i).lane(0)).collect();
        for (v, slots) in out.chunks_mut(lanes).enumerate() {
            let base = first + v * lanes;
            let real = slots.len();
            roads.clear();
            for lane in 0..real {
                for input in 0..m {
                    let road = self
                        .roads
                        .road(base + lane, input)
                        .map_err(|source| BatchError::Road { sample: base + lane, source })?;
                    roads.push(road);
                }
            }
            // Padding lanes (past the last sample) repeat lane 0: same parameters, same road.
            for lane in 0..lanes {
                let values = &mut scratch.values[lane * np..(lane + 1) * np];
                values.copy_from_slice(&defaults);
                (self.params)(if lane < real { base + lane } else { base }, values);
            }
            let mut model = self.model.clone();
            let mut column = [0.0; MAX_LANES];
            for i in 0..np {
                for (lane, c) in column.iter_mut().enumerate().take(lanes) {
                    *c = scratch.values[lane * np + i];
                }
                model.set_param(i, S::from_lanes(&column[..lanes]));
            }
            self.vector(&mut model, &roads, real, base, slots, &mut scratch);
        }
        Ok(())
    }

    /// Runs one vector of `real` samples (the other lanes are padding) from sample `base` on.
    fn vector(
        &self,
        model: &mut M,
        roads: &[R::Road<'_>],
        real: usize,
        base: usize,
        out: &mut [SampleResult],
        scratch: &mut Scratch<S>,
    ) {
        let info = M::INFO;
        let (n, m) = (info.coordinates.len(), info.inputs.len());
        let plan = self.plan;
        let zero = S::splat(0.0);
        let mut v = VectorState {
            road_of: [0; MAX_LANES],
            failed: [true; MAX_LANES],
            failure: [None; MAX_LANES],
            q: [zero; MAX_STEP_COORDINATES],
            qd: [zero; MAX_STEP_COORDINATES],
            qdd: [zero; MAX_STEP_COORDINATES],
            inputs: Inputs { u: [[zero; MAX_INPUTS]; 3], ud: [[zero; MAX_INPUTS]; 3] },
        };
        // Lane `l` evaluates the roads of lane `road_of[l]`; padding lanes copy lane 0.
        for lane in 0..real {
            v.road_of[lane] = lane;
            v.failed[lane] = false;
        }
        gather(roads, &v.road_of, m, 0.0, &mut v.inputs, 2);

        // The initial state: its accelerations and outputs give the reference values.
        let status = self.evaluate(model, 0.0, &v.q[..n], &v.qd[..n], &v.inputs, &mut v.qdd[..n], &mut scratch.outputs);
        if !status.is_ok() {
            let (q0, qd0, qdd0) = (v.q, v.qd, v.qdd);
            let Some(donor) = self.diagnose(model, Stage::Initial, [&q0, &qd0, &qdd0], status, &mut v, real, scratch)
            else {
                return self.finish(out, base, real, &v.failure, scratch, None);
            };
            v.park(model, donor, &mut scratch.outputs, n, m);
        }
        let (mut kt, mut bt) = self.tyre_parameters(model);
        let mut deflection0 = if plan.tyre { v.q[plan.zu] - v.inputs.u[2][plan.zr] } else { zero };
        let mut travel0 = if plan.travel { v.q[plan.zs] - v.q[plan.zu] } else { zero };
        let mut beta0 = if plan.camber { scratch.outputs[plan.beta] } else { zero };

        let mut acc = Accumulators {
            body: Rms::new(),
            weighted: Rms::new(),
            tyre: Rms::new(),
            travel: MaxAbs::new(),
            camber: Rms::new(),
        };
        let mut wk = self.wk;
        for k in 0..self.steps {
            let t = k as f64 * self.dt;
            let last = k + 1 == self.steps;
            let t1 = if last { self.t_end } else { (k + 1) as f64 * self.dt };
            let h = if last { t1 - t } else { self.dt };
            // The previous step's end inputs are this step's start inputs.
            v.inputs.u[0] = v.inputs.u[2];
            v.inputs.ud[0] = v.inputs.ud[2];
            gather(roads, &v.road_of, m, t + 0.5 * h, &mut v.inputs, 1);
            gather(roads, &v.road_of, m, t1, &mut v.inputs, 2);
            // The accelerations at the accepted state are the next step's first stage.
            let (q0, qd0, qdd0) = (v.q, v.qd, v.qdd);
            let status = self.advance(
                model,
                t,
                h,
                t1,
                &mut v.q[..n],
                &mut v.qd[..n],
                &v.inputs,
                (&qdd0[..n], &mut v.qdd[..n]),
                &mut scratch.outputs,
            );
            if !status.is_ok() {
                let stage = Stage::Step { t, h, t1 };
                let Some(donor) = self.diagnose(model, stage, [&q0, &qd0, &qdd0], status, &mut v, real, scratch) else {
                    break;
                };
                v.park(model, donor, &mut scratch.outputs, n, m);
                (kt, bt) = self.tyre_parameters(model);
                for x in [&mut deflection0, &mut travel0, &mut beta0] {
                    copy_lane(x, donor, &v.failed);
                }
            }
            let counted = t1 > self.metrics_from;
            if plan.accelerations() {
                let a = v.qdd[plan.zs];
                if let Some(filter) = &mut wk {
                    let w = filter.push(a);
                    if counted {
                        acc.weighted.push(w);
                    }
                }
                if counted && plan.body {
                    acc.body.push(a);
                }
            }
            if !counted {
                continue;
            }
            if plan.tyre {
                acc.tyre.push(self.tyre_load(kt, bt, deflection0, &v));
            }
            if plan.travel {
                acc.travel.push(v.q[plan.zs] - v.q[plan.zu] - travel0);
            }
            if plan.camber {
                acc.camber.push(scratch.outputs[plan.beta] - beta0);
            }
        }
        self.finish(out, base, real, &v.failure, scratch, Some(&acc));
    }

    /// The tyre stiffness and damping of every lane (zero when the metric or the damping is absent).
    fn tyre_parameters(&self, model: &M) -> (S, S) {
        let zero = S::splat(0.0);
        if !self.plan.tyre {
            return (zero, zero);
        }
        (model.param(self.plan.kt), self.plan.bt.map_or(zero, |b| model.param(b)))
    }

    /// The dynamic tyre load `kt ((zu - zr) - deflection0) + bt (zu_dot - zr_dot)` at the vector's
    /// state and end inputs.
    #[inline(always)]
    fn tyre_load(&self, kt: S, bt: S, deflection0: S, v: &VectorState<S>) -> S {
        let p = &self.plan;
        let f = kt * (v.q[p.zu] - v.inputs.u[2][p.zr] - deflection0);
        if p.bt.is_some() { f + bt * (v.qd[p.zu] - v.inputs.ud[2][p.zr]) } else { f }
    }

    /// Writes the results of a vector.
    fn finish(
        &self,
        out: &mut [SampleResult],
        base: usize,
        real: usize,
        failure: &[Option<(f64, Status)>; MAX_LANES],
        scratch: &Scratch<S>,
        acc: Option<&Accumulators<S>>,
    ) {
        let n2 = 2 * M::INFO.coordinates.len();
        let plan = self.plan;
        for lane in 0..real {
            out[lane] = match (failure[lane], acc) {
                (Some((t, status)), _) => Err(SampleFailure {
                    sample: base + lane,
                    t,
                    state: scratch.failed_states[lane * n2..(lane + 1) * n2].to_vec(),
                    status,
                }),
                (None, Some(acc)) => {
                    let mut values = SampleMetrics::NONE.values;
                    let mut put = |metric: Metric, v: S| {
                        if plan.metrics.contains(metric) {
                            values[metric.index()] = v.lane(lane);
                        }
                    };
                    put(Metric::BodyAccelRms, acc.body.value());
                    put(Metric::BodyAccelWkRms, acc.weighted.value());
                    put(Metric::TyreLoadRms, acc.tyre.value());
                    put(Metric::SuspensionTravelMax, acc.travel.value());
                    put(Metric::CamberRms, acc.camber.value());
                    Ok(SampleMetrics { values })
                }
                // Unreachable: without accumulators every real lane has failed.
                (None, None) => Ok(SampleMetrics::NONE),
            };
        }
    }

    /// Accelerations and outputs (as far as the metrics need them) at an accepted state.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        model: &M,
        t: f64,
        q: &[S],
        qd: &[S],
        inputs: &Inputs<S>,
        qdd: &mut [S],
        out: &mut [S],
    ) -> Status {
        let m = M::INFO.inputs.len();
        let (u, ud) = (&inputs.u[2][..m], &inputs.ud[2][..m]);
        let mut status = Status::finite(q).union(Status::finite(qd));
        match (self.plan.accelerations(), self.plan.camber) {
            // Both at one state: a model with a pose solve solves it once.
            (true, true) => status = status.union(model.accelerations_and_outputs(S::splat(t), q, qd, u, ud, qdd, out)),
            (true, false) => status = status.union(model.accelerations(S::splat(t), q, qd, u, ud, qdd)),
            (false, true) => status = status.union(model.outputs(S::splat(t), q, qd, u, ud, out)),
            (false, false) => {}
        }
        status
    }

    /// One step from `t` to `t1 = t + h`, then [`evaluate`](Self::evaluate) at the new state. `qdd` is
    /// (the accelerations at the start, what `evaluate` wrote there, the accelerations at the end): when
    /// the metrics need accelerations at every accepted state, the step takes the start's as its first
    /// stage ([`Model::step_rk4_from`], the same numbers one evaluation cheaper).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn advance(
        &self,
        model: &M,
        t: f64,
        h: f64,
        t1: f64,
        q: &mut [S],
        qd: &mut [S],
        inputs: &Inputs<S>,
        qdd: (&[S], &mut [S]),
        out: &mut [S],
    ) -> Status {
        let m = M::INFO.inputs.len();
        let u = [&inputs.u[0][..m], &inputs.u[1][..m], &inputs.u[2][..m]];
        let ud = [&inputs.ud[0][..m], &inputs.ud[1][..m], &inputs.ud[2][..m]];
        let (a0, qdd) = qdd;
        let status = if self.plan.accelerations() {
            model.step_rk4_from(S::splat(t), S::splat(h), q, qd, u, ud, a0)
        } else {
            model.step_rk4(S::splat(t), S::splat(h), q, qd, u, ud)
        };
        status.union(self.evaluate(model, t1, q, qd, inputs, qdd, out))
    }

    /// Finds the live lanes that fail `stage` by re-running it for each on its own, records them, and
    /// returns a live lane to copy (`None` when no real lane is left).
    #[allow(clippy::too_many_arguments)]
    fn diagnose(
        &self,
        model: &M,
        stage: Stage,
        [q0, qd0, qdd0]: [&[S; MAX_STEP_COORDINATES]; 3],
        vector_status: Status,
        v: &mut VectorState<S>,
        real: usize,
        scratch: &mut Scratch<S>,
    ) -> Option<usize> {
        let info = M::INFO;
        let (n, np) = (info.coordinates.len(), info.parameters.len());
        let t_accepted = match stage {
            Stage::Initial => 0.0,
            Stage::Step { t, .. } => t,
        };
        let Scratch { lane_outputs, failed_states, .. } = scratch;
        let mut record = |lane: usize, status: Status, v: &mut VectorState<S>| {
            v.failed[lane] = true;
            v.failure[lane] = Some((t_accepted, status));
            let state = &mut failed_states[lane * 2 * n..(lane + 1) * 2 * n];
            for i in 0..n {
                state[i] = q0[i].lane(lane);
                state[n + i] = qd0[i].lane(lane);
            }
        };
        let mut found = false;
        for lane in 0..real {
            if v.failed[lane] {
                continue;
            }
            let splat = |x: S| S::splat(x.lane(lane));
            let mut single = model.clone();
            for i in 0..np {
                single.set_param(i, splat(model.param(i)));
            }
            let mut q = q0.map(splat);
            let mut qd = qd0.map(splat);
            let inputs = Inputs { u: v.inputs.u.map(|u| u.map(splat)), ud: v.inputs.ud.map(|u| u.map(splat)) };
            let qdd_start = qdd0.map(splat);
            let mut qdd = [S::splat(0.0); MAX_STEP_COORDINATES];
            let status = match stage {
                Stage::Initial => self.evaluate(&single, 0.0, &q[..n], &qd[..n], &inputs, &mut qdd[..n], lane_outputs),
                Stage::Step { t, h, t1 } => self.advance(
                    &single,
                    t,
                    h,
                    t1,
                    &mut q[..n],
                    &mut qd[..n],
                    &inputs,
                    (&qdd_start[..n], &mut qdd[..n]),
                    lane_outputs,
                ),
            };
            if !status.is_ok() {
                found = true;
                record(lane, status, v);
            }
        }
        if !found {
            for lane in 0..real {
                if !v.failed[lane] {
                    record(lane, vector_status, v);
                }
            }
        }
        (0..real).find(|&lane| !v.failed[lane])
    }
}

/// The state of one vector of samples in its time loop.
struct VectorState<S> {
    /// Lane `l` evaluates the roads of lane `road_of[l]`.
    road_of: [usize; MAX_LANES],
    /// Lanes whose results are not used: failed samples and padding.
    failed: [bool; MAX_LANES],
    /// The failure of each real lane: time of its last accepted state and status.
    failure: [Option<(f64, Status)>; MAX_LANES],
    q: [S; MAX_STEP_COORDINATES],
    qd: [S; MAX_STEP_COORDINATES],
    qdd: [S; MAX_STEP_COORDINATES],
    inputs: Inputs<S>,
}

impl<S: Scalar> VectorState<S> {
    /// Makes every failed lane a copy of lane `donor`: parameters, state, accelerations, outputs, the
    /// end inputs of the step (the next step's start inputs) and the roads.
    fn park<M: Model<S>>(&mut self, model: &mut M, donor: usize, outputs: &mut [S], n: usize, m: usize) {
        let failed = self.failed;
        for i in 0..M::INFO.parameters.len() {
            let mut p = model.param(i);
            copy_lane(&mut p, donor, &failed);
            model.set_param(i, p);
        }
        let state = self.q[..n].iter_mut().chain(&mut self.qd[..n]).chain(&mut self.qdd[..n]);
        for x in state.chain(outputs.iter_mut()) {
            copy_lane(x, donor, &failed);
        }
        for x in self.inputs.u[2][..m].iter_mut().chain(&mut self.inputs.ud[2][..m]) {
            copy_lane(x, donor, &failed);
        }
        let donor_road = self.road_of[donor];
        for (road, _) in self.road_of.iter_mut().zip(failed).take(S::LANES).filter(|(_, f)| *f) {
            *road = donor_road;
        }
    }
}

/// Evaluates every lane's roads at `t` into slot `slot` of `inputs`.
#[inline(always)]
fn gather<S: Scalar, R: Road>(
    roads: &[R],
    road_of: &[usize; MAX_LANES],
    m: usize,
    t: f64,
    inputs: &mut Inputs<S>,
    slot: usize,
) {
    for input in 0..m {
        let mut z = [0.0; MAX_LANES];
        let mut dz = [0.0; MAX_LANES];
        for lane in 0..S::LANES {
            (z[lane], dz[lane]) = roads[road_of[lane] * m + input].eval(t);
        }
        inputs.u[slot][input] = S::from_lanes(&z[..S::LANES]);
        inputs.ud[slot][input] = S::from_lanes(&dz[..S::LANES]);
    }
}

/// Every failed lane of `x` replaced by lane `donor`.
fn copy_lane<S: Scalar>(x: &mut S, donor: usize, failed: &[bool; MAX_LANES]) {
    let mut values = [0.0; MAX_LANES];
    for (lane, (v, &failed)) in values.iter_mut().zip(failed).enumerate().take(S::LANES) {
        *v = x.lane(if failed { donor } else { lane });
    }
    *x = S::from_lanes(&values[..S::LANES]);
}
