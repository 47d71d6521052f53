//! Periodic inputs: the Simulink-style pulse (square wave) and the sine.

use core::f64::consts::TAU;

use super::error::{InvalidRoad, finite, positive};
use super::input::{Road, first_after};

/// Simulink's time-based Pulse Generator: `amplitude` for the first `duty` fraction of every
/// `period`, 0 otherwise, starting after the phase delay `delay` (0 before it).
///
/// The height jumps, so its derivative is 0 everywhere except at the jumps, which are the breakpoints.
/// At a jump time `eval` gives the value after the jump. The paper's input is
/// `Pulse::new(0.05, 40.0, 15.0, 0.5)` (docs/mcpherson.md#road-input), with instantaneous edges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pulse {
    amplitude: f64,
    period: f64,
    delay: f64,
    duty: f64,
}

impl Pulse {
    /// A pulse train; `period > 0`, `0 < duty <= 1`, all finite.
    pub fn new(amplitude: f64, period: f64, delay: f64, duty: f64) -> Result<Self, InvalidRoad> {
        finite("pulse", "amplitude", amplitude)?;
        positive("pulse", "period", period)?;
        finite("pulse", "delay", delay)?;
        if !(duty > 0.0 && duty <= 1.0) {
            return Err(InvalidRoad {
                road: "pulse",
                parameter: "duty",
                value: duty,
                requirement: "must be in (0, 1]",
            });
        }
        Ok(Self { amplitude, period, delay, duty })
    }

    /// A square wave: a pulse with 50% duty.
    pub fn square(amplitude: f64, period: f64, delay: f64) -> Result<Self, InvalidRoad> {
        Self::new(amplitude, period, delay, 0.5)
    }

    /// Index and start time of the period containing `t >= delay`, with the start computed as
    /// `delay + k * period` everywhere so that `eval` and the breakpoints agree bit for bit.
    fn period_of(&self, t: f64) -> (f64, f64) {
        let mut k = libm::floor((t - self.delay) / self.period);
        if self.delay + k * self.period > t {
            k -= 1.0;
        } else if self.delay + (k + 1.0) * self.period <= t {
            k += 1.0;
        }
        (k, self.delay + k * self.period)
    }

    fn end_of_high(&self, start: f64) -> f64 {
        start + self.duty * self.period
    }
}

impl Road for Pulse {
    fn eval(&self, t: f64) -> (f64, f64) {
        if t.is_nan() || t < self.delay {
            return (0.0, 0.0);
        }
        if self.duty >= 1.0 {
            return (self.amplitude, 0.0);
        }
        let (_, start) = self.period_of(t);
        if t < self.end_of_high(start) { (self.amplitude, 0.0) } else { (0.0, 0.0) }
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        if after.is_nan() {
            return None;
        }
        if after < self.delay {
            return Some(self.delay);
        }
        if self.duty >= 1.0 {
            return None;
        }
        let (k, start) = self.period_of(after);
        let next = self.delay + (k + 1.0) * self.period;
        first_after(after, [start, self.end_of_high(start), next, self.end_of_high(next)])
    }
}

/// `amplitude * sin(2 pi frequency t + phase)`, smooth everywhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sine {
    amplitude: f64,
    frequency: f64,
    phase: f64,
}

impl Sine {
    /// A sine of `frequency` Hz (finite, not negative) and `phase` rad.
    pub fn new(amplitude: f64, frequency: f64, phase: f64) -> Result<Self, InvalidRoad> {
        finite("sine", "amplitude", amplitude)?;
        if !(frequency >= 0.0 && frequency.is_finite()) {
            return Err(InvalidRoad {
                road: "sine",
                parameter: "frequency",
                value: frequency,
                requirement: "must be finite and not negative",
            });
        }
        finite("sine", "phase", phase)?;
        Ok(Self { amplitude, frequency, phase })
    }
}

impl Road for Sine {
    fn eval(&self, t: f64) -> (f64, f64) {
        let w = TAU * self.frequency;
        let (s, c) = libm::sincos(w * t + self.phase);
        (self.amplitude * s, self.amplitude * w * c)
    }

    fn next_breakpoint(&self, _after: f64) -> Option<f64> {
        None
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::road::input::tests::check_derivative;

    #[test]
    fn pulse_is_the_paper_square_wave() {
        let p = Pulse::new(0.05, 40.0, 15.0, 0.5).unwrap();
        assert_eq!(p.eval(0.0).0, 0.0);
        assert_eq!(p.eval(14.999).0, 0.0);
        assert_eq!(p.eval(15.0).0, 0.05, "the value after the jump at the jump");
        assert_eq!(p.eval(34.999).0, 0.05);
        assert_eq!(p.eval(35.0).0, 0.0);
        assert_eq!(p.eval(55.0).0, 0.05);
        assert_eq!(p.eval(20.0).1, 0.0);
        assert_eq!(p.breakpoints(0.0, 100.0), vec![15.0, 35.0, 55.0, 75.0, 95.0]);
    }

    #[test]
    fn pulse_value_changes_only_at_breakpoints() {
        // Over many periods with awkward numbers, the value is constant between consecutive
        // breakpoints and differs across each one.
        let p = Pulse::new(1.0, 0.3, 0.1, 0.37).unwrap();
        let b = p.breakpoints(0.0, 30.0);
        assert!(b.len() > 190);
        for w in b.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            assert_eq!(p.eval(w[0]).0, p.eval(mid).0, "constant on [{}, {})", w[0], w[1]);
            assert_eq!(p.eval(w[1].next_down()).0, p.eval(mid).0, "left limit at {}", w[1]);
            assert_ne!(p.eval(w[1]).0, p.eval(mid).0, "jump at {}", w[1]);
        }
        check_derivative(&p, 0.0, 30.0, 1000, 0.0);
    }

    #[test]
    fn full_duty_pulse_is_a_delayed_constant() {
        let p = Pulse::new(2.0, 1.0, 3.0, 1.0).unwrap();
        assert_eq!(p.eval(2.0).0, 0.0);
        assert_eq!(p.eval(100.0).0, 2.0);
        assert_eq!(p.breakpoints(0.0, 10.0), vec![3.0]);
    }

    #[test]
    fn bad_pulses_are_errors() {
        assert_eq!(Pulse::new(1.0, 0.0, 0.0, 0.5).unwrap_err().parameter, "period");
        assert_eq!(Pulse::new(1.0, 1.0, 0.0, 0.0).unwrap_err().parameter, "duty");
        assert_eq!(Pulse::new(1.0, 1.0, f64::INFINITY, 0.5).unwrap_err().parameter, "delay");
    }

    #[test]
    fn sine_and_its_derivative() {
        let s = Sine::new(0.01, 1.5, 0.3).unwrap();
        let (z, dz) = s.eval(0.0);
        assert!((z - 0.01 * 0.3f64.sin()).abs() < 1e-17);
        assert!((dz - 0.01 * TAU * 1.5 * 0.3f64.cos()).abs() < 1e-15);
        // |z'''| = A w^3 = 8.0: truncation d^2/6 * 8 with d = 1e-5 is 1.3e-10.
        check_derivative(&s, 0.0, 10.0, 500, 1e-8);
        assert_eq!(s.next_breakpoint(0.0), None);
        assert!(Sine::new(1.0, -1.0, 0.0).is_err());
    }
}
