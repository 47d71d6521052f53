//! Ride and handling metrics computed while a simulation runs: streaming RMS and extrema, the
//! ISO 2631-1 Wk frequency weighting, and summary statistics of a set of samples.
//!
//! The streaming accumulators ([`Rms`], [`MaxAbs`], [`WkFilter`], [`WeightedRms`]) are `Copy`, hold no
//! heap memory and are generic over [`Scalar`](crate::Scalar), so a batch of simulations in SIMD lanes
//! accumulates one metric per lane. They use only lane-wise IEEE-exact operations (`+ − × ÷`, `sqrt`,
//! `abs`, selects), so lane `i` of a `wide::f64x4` accumulator is bit for bit the `f64` accumulator fed
//! lane `i`'s samples. [`Stats`] (with the `std` feature) summarises a finished set of values, such as
//! one metric over the runs of a Monte-Carlo batch.
//!
//! Units are the caller's: the weighting is dimensionless, so accelerations in m/s² give weighted
//! accelerations in m/s². Frequencies are in Hz and time steps in seconds.

mod error;
#[cfg(feature = "std")]
mod stats;
mod stream;
mod weighting;

pub use error::MetricsError;
#[cfg(feature = "std")]
pub use stats::Stats;
pub use stream::{MaxAbs, Rms};
pub use weighting::{WK_MIN_SAMPLE_RATE, WeightedRms, WkFilter, wk_gain};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Scalar;
    use core::f64::consts::PI;
    use wide::f64x4;

    /// Four lanes of different data, one of them with a NaN and one with a huge value.
    fn lane_input(n: usize, lane: usize) -> f64 {
        let t = n as f64 * 1e-3;
        let x = (1.0 + lane as f64) * libm::sin(2.0 * PI * (1.0 + 3.0 * lane as f64) * t) + 0.1 * lane as f64;
        match (lane, n) {
            (2, 1234) => f64::NAN,
            (3, 777) => 1e300,
            _ => x,
        }
    }

    #[test]
    fn lanes_equal_f64_runs_bit_for_bit() {
        let steps = 3000;
        let mut rms = Rms::<f64x4>::new();
        let mut max = MaxAbs::<f64x4>::new();
        let mut weighted = WeightedRms::<f64x4>::new(1e-3).unwrap();
        let mut outputs = Vec::new();
        for n in 0..steps {
            let x = f64x4::from(core::array::from_fn(|lane| lane_input(n, lane)));
            rms.push(x);
            max.push(x);
            outputs.push(weighted.push(x));
        }
        for lane in 0..4 {
            let mut rms1 = Rms::<f64>::new();
            let mut max1 = MaxAbs::<f64>::new();
            let mut weighted1 = WeightedRms::<f64>::new(1e-3).unwrap();
            for (n, out) in outputs.iter().enumerate() {
                let x = lane_input(n, lane);
                rms1.push(x);
                max1.push(x);
                assert_eq!(weighted1.push(x).to_bits(), out.lane(lane).to_bits(), "lane {lane} step {n}");
            }
            assert_eq!(rms.value().lane(lane).to_bits(), rms1.value().to_bits(), "rms lane {lane}");
            assert_eq!(max.value().lane(lane).to_bits(), max1.value().to_bits(), "max lane {lane}");
            assert_eq!(weighted.value().lane(lane).to_bits(), weighted1.value().to_bits(), "a_w lane {lane}");
        }
        // The NaN stayed in its lane; the others are finite.
        let peaks = max.value().to_array();
        assert!(peaks[2].is_nan());
        assert!(peaks[0].is_finite() && peaks[1].is_finite() && peaks[3] == 1e300);
    }
}
