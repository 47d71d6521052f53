//! The systems the integrators solve: a first-order [`OdeSystem`], and a [`SecondOrderSystem`], which
//! is also a first-order one with the velocities on top.

use crate::model::Status;
use crate::scalar::Scalar;

/// A first-order system `x' = f(t, x)` of fixed dimension.
pub trait OdeSystem<S: Scalar> {
    /// Length of the state `x`.
    fn dim(&self) -> usize;
    /// Writes `dx = f(t, x)`; both slices have length [`dim`](Self::dim).
    fn rhs(&self, t: f64, x: &[S], dx: &mut [S]) -> Status;
}

/// A second-order system `q'' = a(t, q, q')`, which is also the first-order system with state
/// `x = [q, q']` (see the blanket implementation of [`OdeSystem`]).
///
/// Semi-implicit Euler needs this split; the Runge–Kutta methods use the first-order view.
pub trait SecondOrderSystem<S: Scalar> {
    /// Number of coordinates `q` (the first-order state has twice as many entries).
    fn coordinates(&self) -> usize;
    /// Writes the accelerations `qdd = a(t, q, qd)`; all slices have length
    /// [`coordinates`](Self::coordinates).
    fn accelerations(&self, t: f64, q: &[S], qd: &[S], qdd: &mut [S]) -> Status;
}

impl<S: Scalar, T: SecondOrderSystem<S> + ?Sized> OdeSystem<S> for T {
    fn dim(&self) -> usize {
        2 * self.coordinates()
    }
    fn rhs(&self, t: f64, x: &[S], dx: &mut [S]) -> Status {
        let n = self.coordinates();
        if x.len() != 2 * n || dx.len() != 2 * n {
            return Status::NON_FINITE;
        }
        let (q, qd) = x.split_at(n);
        let (dq, dqd) = dx.split_at_mut(n);
        dq.copy_from_slice(qd);
        self.accelerations(t, q, qd, dqd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::HarmonicOscillator;

    #[test]
    fn second_order_system_is_a_first_order_system_with_velocity_on_top() {
        let osc = HarmonicOscillator { omega: 2.0 };
        assert_eq!(OdeSystem::<f64>::dim(&osc), 2);
        let mut dx = [0.0; 2];
        assert!(osc.rhs(0.0, &[0.5, -1.5], &mut dx).is_ok());
        assert_eq!(dx, [-1.5, -2.0]);
        // A state of the wrong length is reported, not a panic.
        assert!(!osc.rhs(0.0, &[0.5], &mut dx).is_ok());
    }
}
