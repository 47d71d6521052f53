//! The plain streaming accumulators: root mean square and NaN-propagating largest magnitude.

use crate::scalar::Scalar;

/// Root mean square of a stream of samples: `sqrt(Σ x² / n)`.
///
/// The sum of squares is accumulated in `S`, in push order, without compensation: the result is
/// deterministic and identical across lanes and platforms. Its relative rounding error grows like
/// `n · ε` in the worst case (about 1e-10 after 10⁶ samples), far below the accuracy of any ride metric.
#[derive(Clone, Copy, Debug)]
pub struct Rms<S> {
    sum_squares: S,
    count: u64,
}

impl<S: Scalar> Rms<S> {
    /// An accumulator with nothing pushed.
    pub fn new() -> Self {
        Self { sum_squares: S::splat(0.0), count: 0 }
    }

    /// Adds one sample (per lane).
    #[inline(always)]
    pub fn push(&mut self, x: S) {
        self.sum_squares += x * x;
        self.count += 1;
    }

    /// The root mean square of the samples pushed so far; 0 when nothing was pushed. A NaN sample makes
    /// it NaN (in its lane).
    pub fn value(&self) -> S {
        if self.count == 0 {
            return S::splat(0.0);
        }
        (self.sum_squares / S::splat(self.count as f64)).sqrt()
    }

    /// The sum of squares `Σ x²` pushed so far.
    pub fn sum_squares(&self) -> S {
        self.sum_squares
    }

    /// Number of samples pushed (the same for every lane).
    pub fn count(&self) -> u64 {
        self.count
    }
}

impl<S: Scalar> Default for Rms<S> {
    fn default() -> Self {
        Self::new()
    }
}

/// Largest absolute value of a stream of samples, NaN-propagating.
///
/// Unlike `f64::max` (IEEE `maxNum`), which drops a NaN operand, a NaN sample makes the value NaN (in
/// its lane) for good, so a failed run never reports a plausible peak.
#[derive(Clone, Copy, Debug)]
pub struct MaxAbs<S> {
    max: S,
    count: u64,
}

impl<S: Scalar> MaxAbs<S> {
    /// An accumulator with nothing pushed (its value is 0).
    pub fn new() -> Self {
        Self { max: S::splat(0.0), count: 0 }
    }

    /// Adds one sample (per lane).
    #[inline(always)]
    pub fn push(&mut self, x: S) {
        let a = x.abs();
        // Every comparison with NaN is false. `a < max ? max : a` is the larger of the two, or `a` when
        // `a` is NaN; the outer select keeps `max` once it is NaN (`-1 < max` is true for every
        // non-NaN `max`, which is never negative).
        let larger = a.select_lt(self.max, self.max, a);
        self.max = S::splat_like(x, -1.0).select_lt(self.max, larger, self.max);
        self.count += 1;
    }

    /// The largest `|x|` pushed so far; 0 when nothing was pushed, NaN when any sample was NaN.
    pub fn value(&self) -> S {
        self.max
    }

    /// Number of samples pushed (the same for every lane).
    pub fn count(&self) -> u64 {
        self.count
    }
}

impl<S: Scalar> Default for MaxAbs<S> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_of_known_sequences() {
        let of = |xs: &[f64]| {
            let mut rms = Rms::new();
            xs.iter().for_each(|&x| rms.push(x));
            rms
        };
        assert_eq!(of(&[]).value(), 0.0);
        assert_eq!(of(&[]).count(), 0);
        assert_eq!(of(&[3.0, 4.0]).value(), libm::sqrt(12.5));
        assert_eq!(of(&[1.0, -1.0, 1.0, -1.0]).value(), 1.0);
        assert_eq!(of(&[-2.5; 7]).value(), 2.5);
        let r = of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!((r.value(), r.sum_squares(), r.count()), (libm::sqrt(7.5), 30.0, 4));
        assert!(of(&[1.0, f64::NAN, 2.0]).value().is_nan());
    }

    #[test]
    fn max_abs_of_known_sequences_propagates_nan() {
        let of = |xs: &[f64]| {
            let mut m = MaxAbs::new();
            xs.iter().for_each(|&x| m.push(x));
            m.value()
        };
        assert_eq!(of(&[]), 0.0);
        assert_eq!(of(&[-3.0, 2.0, 1.0]), 3.0);
        assert_eq!(of(&[0.5, -0.25, 2.0]), 2.0);
        assert_eq!(of(&[-0.0]).to_bits(), 0.0f64.to_bits());
        assert_eq!(of(&[1.0, f64::NEG_INFINITY, 2.0]), f64::INFINITY);
        for xs in [
            &[f64::NAN][..],
            &[f64::NAN, 1.0, 5.0],
            &[1.0, f64::NAN, 5.0],
            &[1.0, 5.0, f64::NAN],
            &[f64::INFINITY, f64::NAN],
            &[f64::NAN, f64::INFINITY],
        ] {
            assert!(of(xs).is_nan(), "{xs:?}");
        }
        let mut m = MaxAbs::<f64>::new();
        m.push(1.0);
        m.push(2.0);
        assert_eq!(m.count(), 2);
    }
}
