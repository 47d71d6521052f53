//! The ISO 2631-1 Wk frequency weighting: its analog gain, the digital filter, and the weighted RMS.

use core::f64::consts::{PI, SQRT_2};

use super::error::MetricsError;
use super::stream::Rms;
use crate::scalar::Scalar;

/// well inside the Nyquist band.
pub const WK_MIN_SAMPLE_RATE: f64 = 250.0;

/// A second-order analog section `(b0 + b1 s + b2 s²) / (a0 + a1 s + a2 s²)`.
#[derive(Clone, Copy, Debug)]
struct AnalogSection {
    b: [f64; 3],
    a: [f64; 3],
    /// The frequency (rad/s) at which the bilinear transform is prewarped to be exact.
    omega_warp: f64,
}

impl AnalogSection {
    /// `|H(jω)|`.
    fn gain(&self, omega: f64) -> f64 {
        let w2 = omega * omega;
        let num = libm::hypot(self.b[0] - self.b[2] * w2, self.b[1] * omega);
        let den = libm::hypot(self.a[0] - self.a[2] * w2, self.a[1] * omega);
        num / den
    }

    /// The bilinear transform `s = k (1 − z⁻¹) / (1 + z⁻¹)` with `k = ω_p / tan(ω_p dt / 2)`, which maps
    /// `jω_p` exactly onto `e^{jω_p dt}`.
    fn bilinear(&self, dt: f64) -> Biquad {
        let k = self.omega_warp / libm::tan(self.omega_warp * dt / 2.0);
        let k2 = k * k;
        let z = |c: &[f64; 3]| [c[0] + c[1] * k + c[2] * k2, 2.0 * (c[0] - c[2] * k2), c[0] - c[1] * k + c[2] * k2];
        let b = z(&self.b);
        let a = z(&self.a);
        Biquad { b: [b[0] / a[0], b[1] / a[0], b[2] / a[0]], a: [a[1] / a[0], a[2] / a[0]] }
    }
}

/// The parameters of an ISO 2631-1:1997 Annex A frequency weighting (frequencies in Hz).
struct Weighting {
    f1: f64,
    q1: f64,
    f2: f64,
    q2: f64,
    f3: f64,
    f4: f64,
    q4: f64,
    f5: f64,
    q5: f64,
    f6: f64,
    q6: f64,
}

/// Wk, vertical whole-body vibration (z axis; seated, standing, recumbent): ISO 2631-1:1997 Annex A.
/// The same parameters are tabulated in ISO 8041 (reproduced, for example, in Table 3.1 of the Larson
/// Davis HVM200 reference manual).
const WK: Weighting = Weighting {
    f1: 0.4,
    q1: 1.0 / SQRT_2,
    f2: 100.0,
    q2: 1.0 / SQRT_2,
    f3: 12.5,
    f4: 12.5,
    q4: 0.63,
    f5: 2.37,
    q5: 0.91,
    f6: 3.35,
    q6: 0.91,
};

impl Weighting {
    /// The four factors of ISO 2631-1 Annex A, each as a second-order section over a common `s`
    /// (every section is scaled so that its `s²` coefficient in the denominator is 1):
    ///
    /// - high pass `Hh = 1 / (1 + √2 ω1/s + (ω1/s)²)` = `s² / (s² + ω1/Q1 s + ω1²)`,
    /// - low pass `Hl = 1 / (1 + √2 s/ω2 + (s/ω2)²)` = `ω2² / (s² + ω2/Q2 s + ω2²)`,
    /// - acceleration–velocity transition `Ht = (1 + s/ω3) / (1 + s/(Q4 ω4) + (s/ω4)²)`
    ///   = `(ω4² + ω4²/ω3 s) / (s² + ω4/Q4 s + ω4²)`,
    /// - upward step `Hs = (1 + s/(Q5 ω5) + (s/ω5)²) / (1 + s/(Q6 ω6) + (s/ω6)²) · (ω5/ω6)²`
    ///   = `(s² + ω5/Q5 s + ω5²) / (s² + ω6/Q6 s + ω6²)`,
    ///
    /// with `ωi = 2π fi`. Each is prewarped at its own characteristic frequency.
    fn sections(&self) -> [AnalogSection; 4] {
        let w = |f: f64| 2.0 * PI * f;
        let (w1, w2, w3, w4, w5, w6) = (w(self.f1), w(self.f2), w(self.f3), w(self.f4), w(self.f5), w(self.f6));
        [
            AnalogSection { b: [0.0, 0.0, 1.0], a: [w1 * w1, w1 / self.q1, 1.0], omega_warp: w1 },
            AnalogSection { b: [w2 * w2, 0.0, 0.0], a: [w2 * w2, w2 / self.q2, 1.0], omega_warp: w2 },
            AnalogSection { b: [w4 * w4, w4 * w4 / w3, 0.0], a: [w4 * w4, w4 / self.q4, 1.0], omega_warp: w4 },
            AnalogSection {
                b: [w5 * w5, w5 / self.q5, 1.0],
                a: [w6 * w6, w6 / self.q6, 1.0],
                omega_warp: libm::sqrt(w5 * w6),
            },
        ]
    }
}

/// `|Wk(j 2π f)|`, the magnitude of the analog Wk weighting of ISO 2631-1:1997 Annex A at frequency `f`
/// (Hz): the product of the band-limiting, acceleration–velocity transition and upward-step factors.
/// About 0.5 from 0.5 Hz to 2 Hz, about 1 from 4 Hz to 12.5 Hz, falling as 1/f above.
pub fn wk_gain(f: f64) -> f64 {
    let omega = 2.0 * PI * f;
    WK.sections().iter().map(|s| s.gain(omega)).product()
}

/// Normalised biquad coefficients: `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    /// `|H(e^{jθ})|`.
    fn gain(&self, theta: f64) -> f64 {
        let (s1, c1) = libm::sincos(theta);
        let (s2, c2) = libm::sincos(2.0 * theta);
        let num = libm::hypot(self.b[0] + self.b[1] * c1 + self.b[2] * c2, self.b[1] * s1 + self.b[2] * s2);
        let den = libm::hypot(1.0 + self.a[0] * c1 + self.a[1] * c2, self.a[0] * s1 + self.a[1] * s2);
        num / den
    }
}

/// The ISO 2631-1:1997 Wk frequency weighting (vertical whole-body vibration) as a causal digital filter.
///
/// Four second-order sections (band-limiting high pass at 0.4 Hz and low pass at 100 Hz, the
/// acceleration–velocity transition at 12.5 Hz, the upward step from 2.37 Hz to 3.35 Hz) are each
/// discretised by the bilinear transform, prewarped at the section's own frequency, and run as Direct
/// Form II transposed biquads. Coefficients are designed in `f64` once; the state is in `S`, one filter
/// per lane. At a 1 kHz sample rate the digital magnitude is within 0.6 % of the analog [`wk_gain`] up to
/// 50 Hz (the bilinear transform compresses frequencies towards Nyquist, so the error grows above).
///
/// The filter starts at rest: feed it long enough (several seconds, the 0.4 Hz high pass settles with a
/// time constant of about 0.6 s) before trusting a steady-state value, or accept the start-up as part of
/// the signal.
#[derive(Clone, Copy, Debug)]
pub struct WkFilter<S> {
    dt: f64,
    coefficients: [Biquad; 4],
    state: [[S; 2]; 4],
}

impl<S: Scalar> WkFilter<S> {
    /// A filter at rest for samples `dt` seconds apart.
    ///
    /// # Errors
    /// [`MetricsError::InvalidTimeStep`] when `dt` is not finite and positive (or so small that the
    /// coefficients overflow),
    /// [`MetricsError::SampleRateTooLow`] when `1 / dt` is below [`WK_MIN_SAMPLE_RATE`].
    pub fn new(dt: f64) -> Result<Self, MetricsError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(MetricsError::InvalidTimeStep { dt });
        }
        let rate = 1.0 / dt;
        if rate < WK_MIN_SAMPLE_RATE {
            return Err(MetricsError::SampleRateTooLow { rate, min: WK_MIN_SAMPLE_RATE });
        }
        let coefficients = WK.sections().map(|s| s.bilinear(dt));
        // Only an absurdly short interval (k² overflows below dt ≈ 1e-154 s) gets here.
        if !coefficients.iter().all(|c| c.b.iter().chain(&c.a).all(|v| v.is_finite())) {
            return Err(MetricsError::InvalidTimeStep { dt });
        }
        Ok(Self { dt, coefficients, state: [[S::splat(0.0); 2]; 4] })
    }

    /// Filters one sample (per lane) and returns the weighted sample.
    #[inline(always)]
    pub fn push(&mut self, x: S) -> S {
        let mut y = x;
        for (c, s) in self.coefficients.iter().zip(self.state.iter_mut()) {
            let input = y;
            y = S::splat_like(x, c.b[0]) * input + s[0];
            s[0] = S::splat_like(x, c.b[1]) * input - S::splat_like(x, c.a[0]) * y + s[1];
            s[1] = S::splat_like(x, c.b[2]) * input - S::splat_like(x, c.a[1]) * y;
        }
        y
    }

    /// Returns the filter to rest (the state of a freshly built filter).
    pub fn reset(&mut self) {
        self.state = [[S::splat(0.0); 2]; 4];
    }

    /// The sample interval, in s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// `|H(e^{j 2π f dt})|`, the magnitude of this digital filter at frequency `f` (Hz, below the Nyquist
    /// frequency `1 / (2 dt)`).
    pub fn gain(&self, f: f64) -> f64 {
        let theta = 2.0 * PI * f * self.dt;
        self.coefficients.iter().map(|c| c.gain(theta)).product()
    }
}

/// The Wk-weighted RMS acceleration `a_w` of ISO 2631-1 (basic evaluation method, Eq. (1)): samples
/// through a [`WkFilter`] into an [`Rms`].
#[derive(Clone, Copy, Debug)]
pub struct WeightedRms<S> {
    filter: WkFilter<S>,
    rms: Rms<S>,
}

impl<S: Scalar> WeightedRms<S> {
    /// An accumulator for samples `dt` seconds apart.
    ///
    /// # Errors
    /// As [`WkFilter::new`].
    pub fn new(dt: f64) -> Result<Self, MetricsError> {
        Ok(Self { filter: WkFilter::new(dt)?, rms: Rms::new() })
    }

    /// Adds one unweighted sample (per lane) and returns its weighted value, for peak or crest-factor
    /// metrics on the same weighted signal.
    #[inline(always)]
    pub fn push(&mut self, x: S) -> S {
        let y = self.filter.push(x);
        self.rms.push(y);
        y
    }

    /// The RMS of the weighted samples so far; 0 when nothing was pushed.
    pub fn value(&self) -> S {
        self.rms.value()
    }

    /// Number of samples pushed.
    pub fn count(&self) -> u64 {
        self.rms.count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wide::f64x8;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    /// ISO 2631-1:1997 Table 3, Wk weighting factors ×1000 at the one-third-octave band centres
    /// 0.1 Hz … 400 Hz: the standard's own numbers, not computed here. Quoted as reproduced in open
    /// ride-comfort codes on GitHub: the bands 0.5 Hz … 80 Hz are identical in four of them (a C#
    /// `RideComfortUC` evaluator and three Python ISO 2631 scripts); the bands below 0.5 Hz and above
    /// 80 Hz come from one of them.
    const TABLE3_WK: [(f64, f64); 37] = [
        (0.1, 31.2),
        (0.125, 48.6),
        (0.16, 79.0),
        (0.2, 121.0),
        (0.25, 182.0),
        (0.315, 263.0),
        (0.4, 352.0),
        (0.5, 418.0),
        (0.63, 459.0),
        (0.8, 477.0),
        (1.0, 482.0),
        (1.25, 484.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (3.15, 804.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (12.5, 902.0),
        (16.0, 768.0),
        (20.0, 636.0),
        (25.0, 513.0),
        (31.5, 405.0),
        (40.0, 314.0),
        (50.0, 246.0),
        (63.0, 186.0),
        (80.0, 132.0),
        (100.0, 88.7),
        (125.0, 54.0),
        (160.0, 28.5),
        (200.0, 15.2),
        (250.0, 7.90),
        (315.0, 3.98),
        (400.0, 1.95),
    ];

    #[test]
    fn analog_gain_matches_iso_2631_table_3() {
        // The table is computed at the nominal band centres (0.125 Hz, not 10^-0.9 Hz) and printed to
        // three significant figures (four at and above 1000). Every entry must be the Annex A formula
        // to within one unit in its last printed digit (at most 0.8 %; most entries are within half a
        // unit, the worst is 16 Hz: 768.7 against 768).
        let mut worst: f64 = 0.0;
        for (f, factor) in TABLE3_WK {
            let unit = libm::pow(10.0, libm::floor(libm::log10(factor)) - 2.0).min(1.0);
            let computed = 1000.0 * wk_gain(f);
            let error = (computed - factor).abs() / unit;
            worst = worst.max(error);
            assert!(error <= 1.0, "{f} Hz: 1000 |Wk| = {computed}, Table 3 gives {factor}");
        }
        println!("worst deviation from Table 3: {worst:.3} units in the last printed digit");
        assert_eq!(wk_gain(0.0), 0.0);
    }

    #[test]
    fn digital_gain_follows_analog_at_1_ms() {
        let filter = WkFilter::<f64>::new(1e-3).unwrap();
        let mut worst: f64 = 0.0;
        for i in 0..=100 {
            // 0.1 Hz to 50 Hz, log-spaced.
            let f = 0.1 * libm::pow(500.0, i as f64 / 100.0);
            let error = rel(filter.gain(f), wk_gain(f));
            worst = worst.max(error);
            assert!(error < 0.01, "{f} Hz: digital {} analog {}", filter.gain(f), wk_gain(f));
        }
        println!("worst digital/analog deviation up to 50 Hz: {worst:e}");
        // The bilinear low pass has its zero at the Nyquist frequency.
        assert!(filter.gain(500.0) < 1e-12);
    }

    #[test]
    fn sine_through_filter_has_weighted_rms() {
        let dt = 1e-3;
        let amplitude = 1.7;
        for f in [0.5, 1.0, 4.0, 8.0, 16.0, 31.5] {
            let mut filter = WkFilter::<f64>::new(dt).unwrap();
            let mut rms = Rms::<f64>::new();
            let settle = 20_000; // 20 s: the slowest pole (0.4 Hz, ζ = 0.71) has decayed by e⁻³⁵.
            let window = 20_000; // 20 s: a whole number of periods at each f.
            for n in 0..settle + window {
                let y = filter.push(amplitude * libm::sin(2.0 * PI * f * n as f64 * dt));
                if n >= settle {
                    rms.push(y);
                }
            }
            let expected = amplitude / SQRT_2 * wk_gain(f);
            assert!(rel(rms.value(), expected) < 0.01, "{f} Hz: rms {} expected {expected}", rms.value());
            // The recursion itself and the closed-form digital magnitude agree much more tightly.
            let digital = amplitude / SQRT_2 * filter.gain(f);
            assert!(rel(rms.value(), digital) < 1e-6, "{f} Hz: rms {} digital {digital}", rms.value());
        }
    }

    #[test]
    fn weighted_rms_is_filter_then_rms() {
        let mut weighted = WeightedRms::<f64>::new(1e-3).unwrap();
        let mut filter = WkFilter::<f64>::new(1e-3).unwrap();
        let mut rms = Rms::new();
        for n in 0..5000 {
            let x = libm::sin(0.037 * n as f64) + 0.3 * libm::cos(0.61 * n as f64);
            let y = filter.push(x);
            rms.push(y);
            assert_eq!(weighted.push(x).to_bits(), y.to_bits());
        }
        assert_eq!(weighted.value().to_bits(), rms.value().to_bits());
        assert_eq!(weighted.count(), 5000);
        assert_eq!(WeightedRms::<f64>::new(1e-3).unwrap().value(), 0.0);
    }

    #[test]
    fn reset_returns_the_filter_to_rest() {
        let mut filter = WkFilter::<f64>::new(1e-3).unwrap();
        let fresh = filter;
        for n in 0..100 {
            filter.push(n as f64);
        }
        filter.reset();
        let mut fresh = fresh;
        for n in 0..100 {
            assert_eq!(filter.push(libm::sin(n as f64)).to_bits(), fresh.push(libm::sin(n as f64)).to_bits());
        }
        assert_eq!(filter.dt(), 1e-3);
    }

    #[test]
    fn filter_rejects_bad_sample_intervals() {
        for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY, 1e-300] {
            let error = WkFilter::<f64>::new(dt).unwrap_err();
            assert!(matches!(error, MetricsError::InvalidTimeStep { dt: d } if d.to_bits() == dt.to_bits()));
        }
        assert_eq!(
            WkFilter::<f64>::new(0.005).unwrap_err(),
            MetricsError::SampleRateTooLow { rate: 200.0, min: WK_MIN_SAMPLE_RATE }
        );
        assert!(WeightedRms::<f64>::new(0.01).is_err());
        assert!(WkFilter::<f64>::new(1.0 / 256.0).is_ok());
        assert_eq!(
            MetricsError::SampleRateTooLow { rate: 200.0, min: 250.0 }.to_string(),
            "sample rate 200 Hz is too low for the Wk weighting: at least 250 Hz is needed"
        );
        assert_eq!(
            MetricsError::InvalidTimeStep { dt: -0.5 }.to_string(),
            "the sample interval must be finite and positive, got dt = -0.5"
        );
    }

    #[test]
    fn eight_lanes_filter_like_f64() {
        let mut filter = WkFilter::<f64x8>::new(0.5e-3).unwrap();
        let mut singles = [WkFilter::<f64>::new(0.5e-3).unwrap(); 8];
        for n in 0..2000 {
            let xs: [f64; 8] = core::array::from_fn(|lane| libm::cos(0.01 * (lane + 1) as f64 * n as f64));
            let y = filter.push(f64x8::from(xs)).to_array();
            for lane in 0..8 {
                assert_eq!(y[lane].to_bits(), singles[lane].push(xs[lane]).to_bits());
            }
        }
    }
}
