//! What every method offers: the [`Integrator`] and [`Stepper`] traits, their work counters, and the
//! argument and workspace checks the methods share.

use super::error::IntegrateError;
use crate::scalar::Scalar;

/// Work counters of an integrator since its last [`reset`](Stepper::reset).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive methods only).
    pub rejected: u64,
    /// Evaluations of the right-hand side.
    pub rhs_evals: u64,
}

/// A one-step integration method with its state: what can be asked of it without the system.
///
/// Stepping needs the system and is [`Stepper`]; the two are split so that these methods can be
/// called without naming the system type.
pub trait Integrator<S: Scalar> {
    /// Order of accuracy of the method (of the propagated solution, for embedded pairs).
    fn order(&self) -> u32;

    /// Time of the current state.
    fn t(&self) -> f64;

    /// Time at which the last accepted step started (equal to [`t`](Self::t) before the first step).
    fn t_prev(&self) -> f64;

    /// The current state.
    fn state(&self) -> &[S];

    /// The solution at `t` within the last step, `t_prev() <= t <= t()`, written to `out`.
    fn interpolate(&self, t: f64, out: &mut [S]) -> Result<(), IntegrateError>;

    /// Work done since the last reset.
    fn stats(&self) -> Stats;
}

/// Stepping an [`Integrator`] on the system `F`: the Runge–Kutta methods accept any
/// [`OdeSystem`](super::OdeSystem), semi-implicit Euler any [`SecondOrderSystem`](super::SecondOrderSystem).
///
/// **Stops.** [`step`](Self::step) never passes `t_stop` and lands on it exactly (bit for bit) when it
/// gets there. A stop is treated as a possible discontinuity of the right-hand side (a jump or a kink of a
/// road input): stages of the step that ends there are evaluated at the float just before `t_stop`, so
/// they see the input's left limit, and the next step starts from a fresh evaluation at `t_stop`.
pub trait Stepper<S: Scalar, F: ?Sized>: Integrator<S> {
    /// Starts at `(t0, x0)`, forgetting any previous run; `x0.len()` must be the system's dimension.
    fn reset(&mut self, system: &F, t0: f64, x0: &[S]) -> Result<(), IntegrateError>;

    /// Takes one accepted step towards `t_stop` (which must not lie before [`t`](Integrator::t)) and
    /// returns the new time. On error the state is left at the last accepted step.
    fn step(&mut self, system: &F, t_stop: f64) -> Result<f64, IntegrateError>;

    /// Steps until `t() == t_end`, landing exactly on every event time in `(t(), t_end)`.
    ///
    /// `events` must be sorted ascending; events outside the interval are ignored.
    fn advance_to(&mut self, system: &F, t_end: f64, events: &[f64]) -> Result<(), IntegrateError> {
        check_events(events)?;
        if t_end.is_nan() || t_end < self.t() {
            return Err(IntegrateError::InvalidOption { name: "t_end", value: t_end });
        }
        while self.t() < t_end {
            let t = self.t();
            let next = events.partition_point(|&e| e <= t);
            let stop = match events.get(next) {
                Some(&e) if e < t_end => e,
                _ => t_end,
            };
            self.step(system, stop)?;
        }
        Ok(())
    }
}

/// `Ok` when `events` is sorted ascending and free of NaN.
pub fn check_events(events: &[f64]) -> Result<(), IntegrateError> {
    if events.iter().any(|e| e.is_nan()) || events.windows(2).any(|w| w[0] > w[1]) {
        return Err(IntegrateError::UnsortedEvents);
    }
    Ok(())
}

/// Splits a workspace into consecutive parts of the given lengths (the rest is dropped).
///
/// The caller has checked the total length when the method was built.
pub(super) fn parts<S, const K: usize>(buf: &mut [S], sizes: [usize; K]) -> [&mut [S]; K] {
    let mut rest = buf;
    sizes.map(|len| {
        let (head, tail) = core::mem::take(&mut rest).split_at_mut(len);
        rest = tail;
        head
    })
}

/// Checks a workspace length and the dimension when a method is built.
pub(super) fn check_workspace(n: usize, needed: usize, found: usize) -> Result<(), IntegrateError> {
    if n == 0 {
        return Err(IntegrateError::Dimension { expected: 1, found: 0 });
    }
    if found < needed {
        return Err(IntegrateError::Workspace { needed, found });
    }
    Ok(())
}

/// Checks that `x` has `n` entries.
pub(super) fn check_len(n: usize, found: usize) -> Result<(), IntegrateError> {
    if n != found {
        return Err(IntegrateError::Dimension { expected: n, found });
    }
    Ok(())
}

/// Checks a requested stop: not NaN and not before the current time.
pub(super) fn check_stop(t: f64, t_stop: f64) -> Result<(), IntegrateError> {
    if t_stop.is_nan() || t_stop < t {
        return Err(IntegrateError::InvalidOption { name: "t_stop", value: t_stop });
    }
    Ok(())
}

/// True when `t_stop` is so close to `t` that a step there is below the time resolution; the method
/// then snaps to `t_stop` without integrating (the state changes by at most `h * |x'|` with
/// `h <= 16 ulp(t)`).
pub(super) fn negligible_gap(t: f64, t_stop: f64) -> bool {
    t_stop - t <= 16.0 * f64::EPSILON * t.abs().max(t_stop.abs())
}

/// Checks that `t` lies in `[start, end]` (with a relative slack of a few ulps).
pub(super) fn check_range(t: f64, start: f64, end: f64) -> Result<(), IntegrateError> {
    let slack = 4.0 * f64::EPSILON * start.abs().max(end.abs());
    if t.is_nan() || t < start - slack || t > end + slack {
        return Err(IntegrateError::OutOfRange { t, start, end });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_consecutive_and_disjoint() {
        let mut buf = [0, 1, 2, 3, 4, 5, 6];
        let [a, b, c] = parts(&mut buf, [2, 3, 1]);
        assert_eq!((&*a, &*b, &*c), (&[0, 1][..], &[2, 3, 4][..], &[5][..]));
    }

    #[test]
    fn events_must_be_sorted() {
        assert_eq!(check_events(&[1.0, 2.0, 2.0, 3.0]), Ok(()));
        assert_eq!(check_events(&[2.0, 1.0]), Err(IntegrateError::UnsortedEvents));
        assert_eq!(check_events(&[f64::NAN]), Err(IntegrateError::UnsortedEvents));
    }

    #[test]
    fn gaps_below_time_resolution_are_negligible() {
        assert!(negligible_gap(15.0, 15.0));
        assert!(negligible_gap(15.0, 15.0f64.next_up()));
        assert!(!negligible_gap(15.0, 15.0 + 1e-12));
        assert!(!negligible_gap(0.0, 1e-300));
    }
}
