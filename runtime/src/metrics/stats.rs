//! Summary statistics of a finished set of values (mean, spread, extremes, percentiles).

/// Summary statistics of a set of values, such as one metric over the runs of a batch.
///
/// Percentiles interpolate linearly between order statistics (Hyndman & Fan type 7, the default of R
/// and NumPy): with the values sorted `x[0] ≤ … ≤ x[n−1]` and `h = (n − 1) p`, the `p` quantile is
/// `x[⌊h⌋] + (h − ⌊h⌋) (x[⌊h⌋+1] − x[⌊h⌋])`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    /// Number of values.
    pub count: usize,
    /// Arithmetic mean, summed in index order.
    pub mean: f64,
    /// Sample standard deviation (divisor `n − 1`); 0 for a single value.
    pub std: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Stats {
    /// The statistics of `values`; `None` when `values` is empty or any value is not finite (NaN or
    /// infinite), so that a failed run cannot hide inside a summary.
    ///
    /// Deterministic: the mean and the sum of squared deviations (a second pass, for accuracy) are
    /// summed in index order, so the result does not depend on the platform or on threading.
    pub fn of(values: &[f64]) -> Option<Stats> {
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            let squares: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
            libm::sqrt(squares / (n - 1) as f64)
        } else {
            0.0
        };
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        Some(Stats {
            count: n,
            mean,
            std,
            min: sorted[0],
            max: sorted[n - 1],
            p5: quantile_sorted(&sorted, 0.05),
            p50: quantile_sorted(&sorted, 0.5),
            p95: quantile_sorted(&sorted, 0.95),
        })
    }
}

/// The type 7 quantile `p` (in [0, 1]) of sorted, non-empty `sorted`.
fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = libm::floor(h) as usize;
    match sorted.get(lo + 1) {
        Some(&above) => sorted[lo] + (h - lo as f64) * (above - sorted[lo]),
        None => sorted[lo],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_one_to_ten() {
        let values: Vec<f64> = (1..=10).map(f64::from).collect();
        let s = Stats::of(&values).unwrap();
        // By hand: Σ(x − 5.5)² = 82.5, 82.5 / 9 = 9.1666…, and type 7 positions h = 9p: 0.45, 4.5, 8.55.
        assert_eq!((s.count, s.mean, s.min, s.max), (10, 5.5, 1.0, 10.0));
        assert!((s.std - 3.0276503540974917).abs() < 1e-15);
        assert!((s.p5 - 1.45).abs() < 1e-12);
        assert!((s.p50 - 5.5).abs() < 1e-12);
        assert!((s.p95 - 9.55).abs() < 1e-12);
        // Order does not matter for anything but the rounding of the mean, which is exact here.
        let reversed: Vec<f64> = values.iter().rev().copied().collect();
        assert_eq!(Stats::of(&reversed), Some(s));
    }

    #[test]
    fn stats_edge_cases() {
        assert_eq!(Stats::of(&[]), None);
        assert_eq!(Stats::of(&[1.0, f64::NAN]), None);
        assert_eq!(Stats::of(&[f64::INFINITY, 1.0]), None);
        assert_eq!(
            Stats::of(&[-4.25]),
            Some(Stats { count: 1, mean: -4.25, std: 0.0, min: -4.25, max: -4.25, p5: -4.25, p50: -4.25, p95: -4.25 })
        );
        let s = Stats::of(&[10.0, 0.0]).unwrap();
        assert_eq!((s.mean, s.min, s.max), (5.0, 0.0, 10.0));
        assert!((s.std - libm::sqrt(50.0)).abs() < 1e-15);
        assert!((s.p5 - 0.5).abs() < 1e-12 && (s.p50 - 5.0).abs() < 1e-12 && (s.p95 - 9.5).abs() < 1e-12);
        // An odd count has the middle value as its median, exactly.
        assert_eq!(Stats::of(&[3.0, 1.0, 2.0]).unwrap().p50, 2.0);
    }
}
