//! Half-sine obstacles: a bump, or (with a negative height) a pothole.

use core::f64::consts::PI;

use super::error::{InvalidRoad, finite, positive};
use super::input::{Road, first_after};

/// `height * sin(pi (t - t0) / duration)` on `[t0, t0 + duration]`, 0 elsewhere.
///
/// A bump of length `L` m crossed at `v` m/s lasts `L / v` s. The slope jumps at both ends, which are
/// the breakpoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSine {
    t0: f64,
    duration: f64,
    height: f64,
}

impl HalfSine {
    /// A half-sine of signed `height` (m) starting at `t0` (s) and lasting `duration` (s, positive).
    pub fn new(t0: f64, duration: f64, height: f64) -> Result<Self, InvalidRoad> {
        finite("bump", "t0", t0)?;
        positive("bump", "duration", duration)?;
        finite("bump", "height", height)?;
        Ok(Self { t0, duration, height })
    }

    /// A bump of `height` m (upwards).
    pub fn bump(t0: f64, duration: f64, height: f64) -> Result<Self, InvalidRoad> {
        Self::new(t0, duration, height)
    }

    /// A pothole of `depth` m (a downward half-sine of depth `|depth|`).
    pub fn pothole(t0: f64, duration: f64, depth: f64) -> Result<Self, InvalidRoad> {
        Self::new(t0, duration, -depth.abs())
    }
}

impl Road for HalfSine {
    fn eval(&self, t: f64) -> (f64, f64) {
        let t1 = self.t0 + self.duration;
        if !(t > self.t0 && t < t1) {
            return (0.0, 0.0);
        }
        let w = PI / self.duration;
        let (s, c) = libm::sincos(w * (t - self.t0));
        (self.height * s, self.height * w * c)
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        first_after(after, [self.t0, self.t0 + self.duration])
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::road::input::tests::check_derivative;

    #[test]
    fn bump_peaks_in_the_middle() {
        let b = HalfSine::bump(1.0, 0.1, 0.05).unwrap();
        let (z, dz) = b.eval(1.05);
        assert!((z - 0.05).abs() < 1e-15 && dz.abs() < 1e-12);
        assert_eq!(b.eval(0.9), (0.0, 0.0));
        assert_eq!(b.eval(1.2), (0.0, 0.0));
        assert_eq!(b.breakpoints(0.0, 2.0), vec![1.0, 1.0 + 0.1]);
        // |z'''| = h (pi/d)^3 = 1550: truncation d^2/6 * 1550 with d = 1e-6 is 3e-10.
        check_derivative(&b, 0.95, 1.15, 400, 1e-7);
    }

    #[test]
    fn pothole_goes_down() {
        let p = HalfSine::pothole(2.0, 0.5, 0.03).unwrap();
        assert!((p.eval(2.25).0 + 0.03).abs() < 1e-15);
        let (_, dz) = p.eval(2.0 + 1e-9);
        assert!(dz < 0.0, "the wheel starts down into the hole");
        check_derivative(&p, 1.9, 2.6, 400, 1e-8);
    }

    #[test]
    fn bad_bumps_are_errors() {
        assert_eq!(HalfSine::bump(0.0, 0.0, 1.0).unwrap_err().parameter, "duration");
        assert_eq!(HalfSine::bump(f64::NAN, 1.0, 1.0).unwrap_err().parameter, "t0");
    }
}
