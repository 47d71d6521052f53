//! What a batch is asked to do, its limits, and why it can refuse to run.

use super::metric::{Metric, MetricSet};
use super::simd::SimdPath;
use crate::metrics::MetricsError;
use crate::model::MAX_STEP_COORDINATES;
use crate::road::InvalidRoad;
use crate::system::MAX_INPUTS;

/// The widest scalar a batch supports (`wide::f64x8`).
pub const MAX_LANES: usize = 8;

/// Default number of samples per work item.
pub const DEFAULT_CHUNK: usize = 64;

/// Most steps one sample may take.
pub(super) const MAX_STEPS: f64 = 1e12;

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
    /// The start state of every sample, `[q, q_dot]` in its first `2n` entries for `n` coordinates
    /// (zero, at rest, by default).
    pub initial: [f64; 2 * MAX_STEP_COORDINATES],
    /// The instruction set of the time loop ([`SimdPath`]); `None` takes the widest the CPU has. The
    /// results are the same on every path.
    pub simd: Option<SimdPath>,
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
            initial: [0.0; 2 * MAX_STEP_COORDINATES],
            simd: None,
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
    /// The SIMD path asked for is not one this CPU can run.
    #[error("this CPU cannot run the {path} SIMD path (it can run: {available})")]
    SimdUnavailable {
        /// The path asked for.
        path: SimdPath,
        /// The paths the CPU can run, comma-separated.
        available: String,
    },
    /// The thread pool could not be built.
    #[error("cannot start the thread pool: {0}")]
    ThreadPool(String),
}
