//! Smooth steps: Adams' cubic `STEP` and the quintic `STEP5` (docs/mcpherson.md#road-input, the paper's Eq. (41)).

use super::error::{InvalidRoad, finite};
use super::input::{Road, first_after};

/// How a [`Step`] blends from `h0` to `h1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepShape {
    /// `s^2 (3 - 2 s)`: continuous slope, curvature jumps at both ends (Adams `STEP`).
    Cubic,
    /// `s^3 (10 - 15 s + 6 s^2)`: continuous slope and curvature (Adams `STEP5`).
    Quintic,
}

/// A smooth step from `h0` (before `t0`) to `h1` (after `t1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    t0: f64,
    h0: f64,
    t1: f64,
    h1: f64,
    shape: StepShape,
}

impl Step {
    /// A step of the given shape; `t1` must be after `t0` and all values finite.
    pub fn new(t0: f64, h0: f64, t1: f64, h1: f64, shape: StepShape) -> Result<Self, InvalidRoad> {
        let road = match shape {
            StepShape::Cubic => "step",
            StepShape::Quintic => "step5",
        };
        finite(road, "t0", t0)?;
        finite(road, "h0", h0)?;
        finite(road, "t1", t1)?;
        finite(road, "h1", h1)?;
        if t1 <= t0 {
            return Err(InvalidRoad { road, parameter: "t1", value: t1, requirement: "must be after t0" });
        }
        Ok(Self { t0, h0, t1, h1, shape })
    }

    /// Adams `STEP(t, t0, h0, t1, h1)`.
    pub fn cubic(t0: f64, h0: f64, t1: f64, h1: f64) -> Result<Self, InvalidRoad> {
        Self::new(t0, h0, t1, h1, StepShape::Cubic)
    }

    /// Adams `STEP5(t, t0, h0, t1, h1)`.
    pub fn quintic(t0: f64, h0: f64, t1: f64, h1: f64) -> Result<Self, InvalidRoad> {
        Self::new(t0, h0, t1, h1, StepShape::Quintic)
    }
}

impl Road for Step {
    fn eval(&self, t: f64) -> (f64, f64) {
        blend(self.shape, t, self.t0, self.h0, self.t1, self.h1)
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        first_after(after, [self.t0, self.t1])
    }
}

/// Value and derivative of the blend at `t`.
fn blend(shape: StepShape, t: f64, t0: f64, h0: f64, t1: f64, h1: f64) -> (f64, f64) {
    if t <= t0 {
        return (h0, 0.0);
    }
    if t >= t1 {
        return (h1, 0.0);
    }
    let w = t1 - t0;
    let s = (t - t0) / w;
    let dh = h1 - h0;
    match shape {
        StepShape::Cubic => (h0 + dh * s * s * (3.0 - 2.0 * s), dh * 6.0 * s * (1.0 - s) / w),
        StepShape::Quintic => {
            let s3 = s * s * s;
            let u = 1.0 - s;
            (h0 + dh * s3 * (10.0 + s * (-15.0 + 6.0 * s)), dh * 30.0 * s * s * u * u / w)
        }
    }
}

/// Adams `STEP(x, x0, h0, x1, h1) = h0 + (h1 - h0) s^2 (3 - 2 s)`, `s = (x - x0) / (x1 - x0)` clamped
/// to `[0, 1]`, with its derivative; `h0` when `x1 <= x0` is not a step (and for NaN `x`).
pub fn step(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> (f64, f64) {
    if x1.partial_cmp(&x0) != Some(core::cmp::Ordering::Greater) || x.is_nan() {
        return (h0, 0.0);
    }
    blend(StepShape::Cubic, x, x0, h0, x1, h1)
}

/// Adams `STEP5(x, x0, h0, x1, h1) = h0 + (h1 - h0) s^3 (10 - 15 s + 6 s^2)`, clamped like [`step`].
pub fn step5(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> (f64, f64) {
    if x1.partial_cmp(&x0) != Some(core::cmp::Ordering::Greater) || x.is_nan() {
        return (h0, 0.0);
    }
    blend(StepShape::Quintic, x, x0, h0, x1, h1)
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::road::input::tests::check_derivative;

    #[test]
    fn cubic_step_matches_adams_at_known_points() {
        let s = Step::cubic(15.0, 0.0, 15.01, 0.05).unwrap();
        assert_eq!(s.eval(14.0), (0.0, 0.0));
        assert_eq!(s.eval(16.0), (0.05, 0.0));
        let (z, dz) = s.eval(15.005);
        // s = 1/2: height h/2, slope 1.5 h / (t1 - t0) = 7.5 m/s. The time 15.005 carries a rounding
        // of ulp(15) = 1.8e-15 s, i.e. 1.8e-13 in s, 1.4e-14 m in height.
        assert!((z - 0.025).abs() < 1e-13);
        assert!((dz - 7.5).abs() < 1e-9);
        let (z, _) = s.eval(15.0025);
        assert!((z - 0.05 * 0.0625 * 2.5).abs() < 1e-13, "s = 1/4: s^2 (3 - 2 s) = 0.15625");
    }

    #[test]
    fn quintic_step_has_zero_slope_and_curvature_at_the_ends() {
        let s = Step::quintic(1.0, 0.1, 2.0, -0.1).unwrap();
        assert!((s.eval(1.5).0 - 0.0).abs() < 1e-15);
        // The slope near the ends vanishes like s^2: at s = 1e-3 it is 30 * 0.2 * 1e-6.
        assert!((s.eval(1.001).1 + 30.0 * 0.2 * 1e-6 * 0.998_001).abs() < 1e-12);
        assert_eq!(s.eval(0.0), (0.1, 0.0));
        assert_eq!(s.eval(3.0), (-0.1, 0.0));
    }

    #[test]
    fn step_derivatives_match_finite_differences() {
        // |z'''| <= 12 h / w^3 = 6e5 for the cubic (w = 0.01), so d^2/6 * |z'''| with d = 1e-6 is
        // 1e-7; rounding adds eps * 0.05 / 1e-6 = 1e-11. The quintic's third derivative is 60 h / w^3.
        let s = Step::cubic(15.0, 0.0, 15.01, 0.05).unwrap();
        check_derivative(&s, 14.99, 15.02, 500, 1e-6);
        let s = Step::quintic(15.0, 0.0, 15.01, 0.05).unwrap();
        check_derivative(&s, 14.99, 15.02, 500, 1e-5);
    }

    #[test]
    fn steps_report_both_ends_as_breakpoints() {
        let s = Step::cubic(15.0, 0.0, 15.01, 0.05).unwrap();
        assert_eq!(s.next_breakpoint(0.0), Some(15.0));
        assert_eq!(s.next_breakpoint(15.0), Some(15.01));
        assert_eq!(s.next_breakpoint(15.01), None);
    }

    #[test]
    fn bad_steps_are_errors() {
        let e = Step::cubic(2.0, 0.0, 1.0, 1.0).unwrap_err();
        assert_eq!((e.road, e.parameter, e.value), ("step", "t1", 1.0));
        assert!(Step::quintic(0.0, f64::NAN, 1.0, 1.0).is_err());
        assert_eq!(step(0.5, 1.0, 0.3, 1.0, 2.0), (0.3, 0.0));
        assert_eq!(step5(f64::NAN, 0.0, 0.3, 1.0, 2.0), (0.3, 0.0));
    }

    #[test]
    fn free_functions_are_the_adams_formulas() {
        for i in 0..=20 {
            let x = -0.5 + 0.1 * i as f64;
            let s = (x / 1.0).clamp(0.0, 1.0);
            assert!((step(x, 0.0, 1.0, 1.0, 3.0).0 - (1.0 + 2.0 * s * s * (3.0 - 2.0 * s))).abs() < 1e-15);
            let q = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            assert!((step5(x, 0.0, 1.0, 1.0, 3.0).0 - (1.0 + 2.0 * q)).abs() < 1e-14);
        }
    }
}
