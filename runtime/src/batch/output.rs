//! What a batch produced: each sample's metrics or failure, in index order.

use core::fmt;

use super::metric::{Metric, MetricSet, SampleMetrics};
use super::simd::SimdPath;
use crate::metrics::Stats;
use crate::model::{ParamOutOfRange, Status};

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
    /// A parameter value drawn outside its range (the sample did not run).
    pub parameter: Option<ParamOutOfRange>,
}

impl SampleFailure {
    /// The failure of a sample whose parameter draw is outside its range (at the initial state, `n2`
    /// state entries).
    pub fn parameter(sample: usize, error: ParamOutOfRange, n2: usize) -> SampleFailure {
        SampleFailure { sample, t: 0.0, state: vec![0.0; n2], status: Status::OK, parameter: Some(error) }
    }
}

impl fmt::Display for SampleFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.parameter {
            Some(e) => write!(f, "sample {} did not run: {e}", self.sample),
            None => write!(
                f,
                "sample {} failed after t = {} s ({}); state there: [{}]",
                self.sample,
                self.t,
                self.status,
                Numbers(&self.state)
            ),
        }
    }
}

impl core::error::Error for SampleFailure {}

/// Numbers separated by `, `, as a message lists a state.
struct Numbers<'a>(&'a [f64]);

impl fmt::Display for Numbers<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, v) in self.0.iter().enumerate() {
            write!(f, "{}{v}", if i == 0 { "" } else { ", " })?;
        }
        Ok(())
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
    /// The instruction set its time loop ran on.
    pub simd: SimdPath,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failure_is_one_line_naming_the_sample_time_status_and_state() {
        let failure =
            SampleFailure { sample: 3, t: 0.5, state: vec![1.0, -2.5], status: Status::NON_FINITE, parameter: None };
        assert_eq!(failure.to_string(), "sample 3 failed after t = 0.5 s (non-finite result); state there: [1, -2.5]");
        let failure = SampleFailure { state: Vec::new(), status: Status::SINGULAR, ..failure };
        assert_eq!(
            failure.to_string(),
            "sample 3 failed after t = 0.5 s (singular pose or mass matrix); state there: []"
        );
    }
}
