//! Road inputs: a height and its time derivative as functions of time, with the times where they are
//! not smooth (which the adaptive driver turns into integrator stops).
//!
//! The analytic roads (steps, pulses, sines, bumps) need no allocation; the combinator, ISO 8608
//! random profiles, CSV profiles and the spec parser need the `std` feature.

mod bump;
mod periodic;
mod step;

#[cfg(feature = "std")]
mod csv_profile;
#[cfg(feature = "std")]
mod error;
#[cfg(feature = "std")]
mod iso8608;
#[cfg(feature = "std")]
mod spec;
#[cfg(feature = "std")]
mod sum;

pub use bump::HalfSine;
pub use periodic::{Pulse, Sine};
pub use step::{Step, StepShape, step, step5};

#[cfg(feature = "std")]
pub use csv_profile::{Abscissa, CsvRoad, Interpolation};
#[cfg(feature = "std")]
pub use error::{CsvError, RoadError};
#[cfg(feature = "std")]
pub use iso8608::{Iso8608, Iso8608Class, Iso8608Options};
#[cfg(feature = "std")]
pub use spec::parse;
#[cfg(feature = "std")]
pub use sum::{BoxedRoad, Sum, paper};

/// A road input `z_r(t)` seen by the tyre.
pub trait Road {
    /// Height (m) and its time derivative (m/s) at time `t` (s). Where the height jumps, the value
    /// right of the jump; where the derivative jumps, the derivative right of the kink.
    fn eval(&self, t: f64) -> (f64, f64);

    /// The first time strictly after `after` where the height or one of its first two derivatives is
    /// not continuous, if any.
    fn next_breakpoint(&self, after: f64) -> Option<f64>;

    /// All breakpoints in `[t_start, t_end]`, ascending.
    #[cfg(feature = "std")]
    fn breakpoints(&self, t_start: f64, t_end: f64) -> Vec<f64> {
        let mut out = Vec::new();
        if t_start.is_nan() || t_end.is_nan() || t_end < t_start {
            return out;
        }
        let mut after = t_start.next_down();
        while let Some(b) = self.next_breakpoint(after) {
            // A breakpoint must lie after its query; anything else would loop forever.
            if b > t_end || b <= after || b.is_nan() {
                break;
            }
            out.push(b);
            after = b;
        }
        out
    }
}

impl<R: Road + ?Sized> Road for &R {
    fn eval(&self, t: f64) -> (f64, f64) {
        (**self).eval(t)
    }
    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        (**self).next_breakpoint(after)
    }
}

#[cfg(feature = "std")]
impl<R: Road + ?Sized> Road for Box<R> {
    fn eval(&self, t: f64) -> (f64, f64) {
        (**self).eval(t)
    }
    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        (**self).next_breakpoint(after)
    }
}

/// A constant height (a flat road at `height`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant {
    /// Height (m).
    pub height: f64,
}

impl Road for Constant {
    fn eval(&self, _t: f64) -> (f64, f64) {
        (self.height, 0.0)
    }
    fn next_breakpoint(&self, _after: f64) -> Option<f64> {
        None
    }
}

/// A road parameter outside its domain.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("invalid {road} road: {parameter} = {value} {requirement}")]
pub struct InvalidRoad {
    /// Kind of road (`step`, `pulse`, ...).
    pub road: &'static str,
    /// The parameter.
    pub parameter: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must satisfy.
    pub requirement: &'static str,
}

/// `Ok(value)` when `value` is finite.
pub(crate) fn finite(road: &'static str, parameter: &'static str, value: f64) -> Result<f64, InvalidRoad> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InvalidRoad { road, parameter, value, requirement: "must be finite" })
    }
}

/// `Ok(value)` when `value` is finite and positive.
pub(crate) fn positive(road: &'static str, parameter: &'static str, value: f64) -> Result<f64, InvalidRoad> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(InvalidRoad { road, parameter, value, requirement: "must be positive and finite" })
    }
}

/// The smallest of the candidates strictly after `after`.
pub(crate) fn first_after(after: f64, candidates: impl IntoIterator<Item = f64>) -> Option<f64> {
    candidates.into_iter().filter(|&c| c > after).fold(None, |best, c| match best {
        Some(b) if b <= c => Some(b),
        _ => Some(c),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Checks `eval`'s derivative against central differences of its height at points away from the
    /// breakpoints. With step `d`, the difference has truncation error `d^2 / 6 * |z'''|` and rounding
    /// error `eps * |z| / d`; the caller's tolerance accounts for the road's scales.
    #[cfg_attr(not(feature = "std"), allow(dead_code))]
    pub(crate) fn check_derivative(road: &dyn Road, t_start: f64, t_end: f64, samples: usize, tol: f64) {
        let d = 1e-6 * (t_end - t_start).max(1.0);
        let breaks: Vec<f64> = {
            let mut v = Vec::new();
            let mut after = t_start - 1.0;
            while let Some(b) = road.next_breakpoint(after) {
                if b > t_end + 1.0 || v.len() > 100_000 {
                    break;
                }
                v.push(b);
                after = b;
            }
            v
        };
        let mut checked = 0;
        for i in 0..samples {
            // An irrational fraction spreads the points without hitting round numbers.
            let t = t_start + (t_end - t_start) * ((i as f64 + 0.5) * 0.618_033_988_749_895).fract();
            if breaks.iter().any(|&b| (b - t).abs() < 2.0 * d) {
                continue;
            }
            let (_, dz) = road.eval(t);
            let fd = (road.eval(t + d).0 - road.eval(t - d).0) / (2.0 * d);
            assert!((dz - fd).abs() <= tol, "at t = {t}: derivative {dz}, finite difference {fd}");
            checked += 1;
        }
        assert!(checked > samples / 2, "only {checked} of {samples} points were away from breakpoints");
    }

    #[test]
    fn constant_road_is_flat() {
        let c = Constant { height: 0.02 };
        assert_eq!(c.eval(3.0), (0.02, 0.0));
        assert_eq!(c.next_breakpoint(0.0), None);
        check_derivative(&c, 0.0, 1.0, 10, 0.0);
    }

    #[test]
    fn first_after_picks_the_smallest_later_candidate() {
        assert_eq!(first_after(1.0, [3.0, 1.0, 2.0, 0.5]), Some(2.0));
        assert_eq!(first_after(5.0, [3.0, 1.0]), None);
    }

    #[test]
    fn invalid_road_message_is_one_line() {
        let e = InvalidRoad { road: "step", parameter: "t1", value: 1.0, requirement: "must exceed t0 = 2" };
        assert_eq!(e.to_string(), "invalid step road: t1 = 1 must exceed t0 = 2");
    }

    #[cfg(feature = "std")]
    #[test]
    fn breakpoints_lists_the_window_in_order() {
        let p = Pulse::new(1.0, 2.0, 0.5, 0.25).unwrap();
        assert_eq!(p.breakpoints(0.0, 5.0), vec![0.5, 1.0, 2.5, 3.0, 4.5, 5.0]);
        assert_eq!(p.breakpoints(1.0, 1.0), vec![1.0]);
        assert!(p.breakpoints(2.0, 1.0).is_empty());
    }
}
