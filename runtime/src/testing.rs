//! A catalogue of hand-written test problems with their reference solutions, shared by the unit tests,
//! integration tests and benches: an oscillator, an exponential decay, and the observed order of
//! convergence. (The linear quarter car, which the tool ships, is in [`models`](crate::models).)

use crate::integrate::{OdeSystem, SecondOrderSystem};
use crate::model::Status;
use crate::scalar::Scalar;

/// `q'' = -omega^2 q`, one coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HarmonicOscillator<S = f64> {
    /// Angular frequency (rad/s), one per lane.
    pub omega: S,
}

impl<S: Scalar> SecondOrderSystem<S> for HarmonicOscillator<S> {
    fn coordinates(&self) -> usize {
        1
    }
    fn accelerations(&self, _t: f64, q: &[S], _qd: &[S], qdd: &mut [S]) -> Status {
        match (q.first(), qdd.first_mut()) {
            (Some(&q), Some(a)) => {
                *a = -(self.omega * self.omega) * q;
                Status::OK
            }
            _ => Status::NON_FINITE,
        }
    }
}

impl HarmonicOscillator<f64> {
    /// The exact `[q(t), q'(t)]` from `q(0) = q0`, `q'(0) = v0`.
    pub fn exact(&self, t: f64, q0: f64, v0: f64) -> [f64; 2] {
        let w = self.omega;
        let (s, c) = libm::sincos(w * t);
        [q0 * c + v0 / w * s, -q0 * w * s + v0 * c]
    }
}

/// `x' = -rate x`, one component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExponentialDecay {
    /// Decay rate (1/s).
    pub rate: f64,
}

// Implemented for `f64` only: a blanket `impl<S> OdeSystem<S>` would overlap with the one every
// `SecondOrderSystem` gets.
impl OdeSystem<f64> for ExponentialDecay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) -> Status {
        match (x.first(), dx.first_mut()) {
            (Some(&x), Some(d)) => {
                *d = -self.rate * x;
                Status::OK
            }
            _ => Status::NON_FINITE,
        }
    }
}

impl ExponentialDecay {
    /// The exact `x(t)` from `x(0) = x0`.
    pub fn exact(&self, t: f64, x0: f64) -> f64 {
        x0 * libm::exp(-self.rate * t)
    }
}

/// Least-squares slope of `ln(error)` against `ln(h)`: the observed order of convergence.
pub fn convergence_slope(h: &[f64], error: &[f64]) -> f64 {
    let pts = || h.iter().zip(error).map(|(h, e)| (libm::log(*h), libm::log(*e)));
    let n = pts().count() as f64;
    let mx = pts().map(|p| p.0).sum::<f64>() / n;
    let my = pts().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convergence_slope_of_a_power_law() {
        let h = [0.1, 0.05, 0.025];
        let e: Vec<f64> = h.iter().map(|h: &f64| 3.0 * h.powi(4)).collect();
        assert!((convergence_slope(&h, &e) - 4.0).abs() < 1e-12);
    }
}
