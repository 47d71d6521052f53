//! Why a metric could not be set up.

/// Why a metric could not be set up.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The sample interval is not a finite positive number.
    #[error("the sample interval must be finite and positive, got dt = {dt}")]
    InvalidTimeStep {
        /// The sample interval given, in s.
        dt: f64,
    },
    /// The sample rate `1 / dt` is below [`WK_MIN_SAMPLE_RATE`](super::WK_MIN_SAMPLE_RATE): the 100 Hz
    /// band limit of the weighting cannot be represented.
    #[error("sample rate {rate} Hz is too low for the Wk weighting: at least {min} Hz is needed")]
    SampleRateTooLow {
        /// The sample rate given, in Hz.
        rate: f64,
        /// The lowest accepted sample rate, in Hz.
        min: f64,
    },
}
