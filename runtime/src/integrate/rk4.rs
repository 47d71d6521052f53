//! Classic fourth-order Runge–Kutta with a fixed step, and cubic Hermite interpolation within a step.

use core::marker::PhantomData;

use super::error::IntegrateError;
use super::method::{
    Integrator, Stats, Stepper, check_len, check_range, check_stop, check_workspace, negligible_gap, parts,
};
use super::ode::OdeSystem;
use super::tableau::{RK4, combine, explicit_stages};
use crate::scalar::Scalar;

/// Classic RK4 ([`RK4`](super::tableau::RK4)) with step `dt`: four evaluations per step, global error
/// `O(dt^4)`.
///
/// A step is shortened only to land on a stop. The derivative at the end of each step is kept: it is
/// the first stage of the next step and, with the one at its start, gives the cubic Hermite interpolant
/// used by [`interpolate`](Integrator::interpolate) (error `O(dt^4)`, the order of the method).
#[derive(Clone, Debug)]
pub struct Rk4<S: Scalar, B> {
    dt: f64,
    n: usize,
    /// `[x | x_prev | f_end | k1 k2 k3 k4 | tmp]`, `k1` being the derivative at `(t_prev, x_prev)`.
    work: B,
    t: f64,
    t_prev: f64,
    /// Whether `f_end` is the derivative at `(t, x)` from the right, usable as the next first stage.
    fresh: bool,
    started: bool,
    stats: Stats,
    _scalar: PhantomData<S>,
}

impl<S: Scalar, B: AsRef<[S]> + AsMut<[S]>> Rk4<S, B> {
    /// Workspace entries needed for a system of dimension `n`.
    pub const fn workspace_len(n: usize) -> usize {
        8 * n
    }

    /// RK4 with step `dt` for a system of dimension `n`, using `work` (at least
    /// [`workspace_len(n)`](Self::workspace_len) entries) as storage.
    pub fn with_workspace(n: usize, dt: f64, work: B) -> Result<Self, IntegrateError> {
        check_workspace(n, Self::workspace_len(n), work.as_ref().len())?;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(IntegrateError::InvalidOption { name: "dt", value: dt });
        }
        Ok(Self {
            dt,
            n,
            work,
            t: 0.0,
            t_prev: 0.0,
            fresh: false,
            started: false,
            stats: Stats::default(),
            _scalar: PhantomData,
        })
    }

    /// The step size.
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

#[cfg(feature = "std")]
impl<S: Scalar> Rk4<S, Vec<S>> {
    /// RK4 with step `dt` for a system of dimension `n`, with an allocated workspace.
    pub fn new(n: usize, dt: f64) -> Result<Self, IntegrateError> {
        Self::with_workspace(n, dt, vec![S::splat(0.0); Self::workspace_len(n)])
    }
}

/// Lengths of the workspace parts `[x | x_prev | f_end | k1..k4 | tmp]`.
fn layout(n: usize) -> [usize; 5] {
    [n, n, n, 4 * n, n]
}

impl<S, B, F> Stepper<S, F> for Rk4<S, B>
where
    S: Scalar,
    B: AsRef<[S]> + AsMut<[S]>,
    F: OdeSystem<S> + ?Sized,
{
    fn reset(&mut self, system: &F, t0: f64, x0: &[S]) -> Result<(), IntegrateError> {
        check_len(self.n, system.dim())?;
        check_len(self.n, x0.len())?;
        if !t0.is_finite() {
            return Err(IntegrateError::InvalidOption { name: "t0", value: t0 });
        }
        let [x, x_prev, _, k, _] = parts(self.work.as_mut(), layout(self.n));
        x.copy_from_slice(x0);
        x_prev.copy_from_slice(x0);
        k.fill(S::splat(0.0));
        self.t = t0;
        self.t_prev = t0;
        self.fresh = false;
        self.started = true;
        self.stats = Stats::default();
        Ok(())
    }

    fn step(&mut self, system: &F, t_stop: f64) -> Result<f64, IntegrateError> {
        if !self.started {
            return Err(IntegrateError::NotStarted);
        }
        let t = self.t;
        check_stop(t, t_stop)?;
        let n = self.n;
        let dt = self.dt;
        let fresh = self.fresh;
        let mut stats = self.stats;
        let [x, x_prev, f_end, k, tmp] = parts(self.work.as_mut(), layout(self.n));
        if negligible_gap(t, t_stop) {
            x_prev.copy_from_slice(x);
            self.t_prev = t;
            self.t = t_stop;
            self.fresh = false;
            return Ok(t_stop);
        }
        // Land on the stop when it is within a step (the slack absorbs the rounding of `t0 + i * dt`).
        let lands = t_stop - t <= dt * (1.0 + 1e-9);
        let (h, t_new, t_cap) =
            if lands { (t_stop - t, t_stop, t_stop.next_down()) } else { (dt, t + dt, f64::INFINITY) };
        if fresh {
            k[..n].copy_from_slice(f_end);
        } else {
            stats.rhs_evals += 1;
            let status = system.rhs(t, x, &mut k[..n]);
            if !status.is_ok() {
                self.stats = stats;
                return Err(IntegrateError::ModelFailure { t, status });
            }
        }
        let result = explicit_stages(&RK4, system, t, h, t_cap, x, k, tmp, 1, &mut stats);
        if let Err(e) = result {
            self.stats = stats;
            return Err(e);
        }
        combine(x, h, &RK4.b, k, tmp);
        if !tmp.iter().all(|v| v.all_finite()) {
            self.stats = stats;
            return Err(IntegrateError::NonFinite { t: t_new });
        }
        stats.rhs_evals += 1;
        let t_end_eval = t_new.min(t_cap);
        let status = system.rhs(t_end_eval, tmp, f_end);
        self.stats = stats;
        if !status.is_ok() {
            return Err(IntegrateError::ModelFailure { t: t_end_eval, status });
        }
        x_prev.copy_from_slice(x);
        x.copy_from_slice(tmp);
        self.t_prev = t;
        self.t = t_new;
        self.fresh = !lands;
        self.stats.steps += 1;
        Ok(t_new)
    }
}

impl<S: Scalar, B: AsRef<[S]> + AsMut<[S]>> Integrator<S> for Rk4<S, B> {
    fn order(&self) -> u32 {
        RK4.order
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    fn state(&self) -> &[S] {
        &self.work.as_ref()[..self.n]
    }

    fn interpolate(&self, t: f64, out: &mut [S]) -> Result<(), IntegrateError> {
        if !self.started {
            return Err(IntegrateError::NotStarted);
        }
        check_len(self.n, out.len())?;
        check_range(t, self.t_prev, self.t)?;
        let n = self.n;
        let w = self.work.as_ref();
        let (x, x_prev, f_end, f_prev) = (&w[..n], &w[n..2 * n], &w[2 * n..3 * n], &w[3 * n..4 * n]);
        let h = self.t - self.t_prev;
        if t >= self.t {
            out.copy_from_slice(x);
        } else if t <= self.t_prev {
            out.copy_from_slice(x_prev);
        } else if negligible_gap(self.t_prev, self.t) {
            // A snapped step has no stages: blend linearly.
            let s = S::splat((t - self.t_prev) / h);
            for i in 0..n {
                out[i] = x_prev[i] + s * (x[i] - x_prev[i]);
            }
        } else {
            hermite(x_prev, f_prev, x, f_end, h, (t - self.t_prev) / h, out);
        }
        Ok(())
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}

/// The cubic Hermite interpolant through `(0, x0, f0)` and `(h, x1, f1)` at `s * h`.
pub(crate) fn hermite<S: Scalar>(x0: &[S], f0: &[S], x1: &[S], f1: &[S], h: f64, s: f64, out: &mut [S]) {
    let s2 = s * s;
    let h00 = S::splat((1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s));
    let h10 = S::splat(h * s * (1.0 - s) * (1.0 - s));
    let h01 = S::splat(s2 * (3.0 - 2.0 * s));
    let h11 = S::splat(h * s2 * (s - 1.0));
    for i in 0..out.len() {
        out[i] = h00 * x0[i] + h10 * f0[i] + h01 * x1[i] + h11 * f1[i];
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::testing::{ExponentialDecay, HarmonicOscillator, convergence_slope};

    fn rk4_error_oscillator(dt: f64) -> f64 {
        let osc = HarmonicOscillator { omega: 2.0 };
        let mut rk = Rk4::new(2, dt).unwrap();
        rk.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        rk.advance_to(&osc, 5.0, &[]).unwrap();
        let exact = osc.exact(5.0, 1.0, 0.0);
        let x = rk.state();
        (x[0] - exact[0]).abs().max((x[1] - exact[1]).abs())
    }

    #[test]
    fn rk4_converges_with_order_four() {
        let dts = [0.1, 0.05, 0.025, 0.0125];
        let errors: Vec<f64> = dts.iter().map(|&dt| rk4_error_oscillator(dt)).collect();
        let slope = convergence_slope(&dts, &errors);
        assert!((slope - 4.0).abs() < 0.2, "RK4 slope {slope}, errors {errors:?}");
    }

    #[test]
    fn rk4_solves_exponential_decay() {
        let sys = ExponentialDecay { rate: 1.5 };
        let mut rk = Rk4::new(1, 0.01).unwrap();
        rk.reset(&sys, 0.0, &[2.0]).unwrap();
        rk.advance_to(&sys, 2.0, &[]).unwrap();
        // RK4's amplification factor exceeds e^{-kh} by (k h)^5 / 120 to leading order, so the
        // global error is t k^5 h^4 / 120 x(t) = 1.26e-10, from above; 5% covers the next term.
        let exact = sys.exact(2.0, 2.0);
        let predicted = 2.0 * 1.5f64.powi(5) * 1e-8 / 120.0 * exact;
        let err = rk.state()[0] - exact;
        assert!((err / predicted - 1.0).abs() < 0.05, "error {err}, predicted {predicted}");
        assert_eq!(rk.stats().steps, 200);
        assert_eq!(rk.t(), 2.0);
    }

    #[test]
    fn rk4_lands_exactly_on_stops_and_interpolates_to_order_four() {
        let osc = HarmonicOscillator { omega: 1.0 };
        let mut rk = Rk4::new(2, 0.1).unwrap();
        rk.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        let events = [0.123456789, 0.5, 1.0 / 3.0 + 0.5];
        let mut visited = Vec::new();
        while rk.t() < 2.0 {
            let t = rk.t();
            let stop = events.iter().copied().find(|&e| e > t).unwrap_or(2.0);
            let t_new = rk.step(&osc, stop).unwrap();
            visited.push(t_new);
            // Midpoint interpolation against the exact solution: the Hermite error h^4 / 384 =
            // 2.6e-7 plus the global RK4 error t h^4 / 120 <= 1.7e-6 for t <= 2, h <= 0.1.
            let tm = 0.5 * (rk.t_prev() + rk.t());
            let mut mid = [0.0; 2];
            rk.interpolate(tm, &mut mid).unwrap();
            let exact = osc.exact(tm, 1.0, 0.0);
            assert!((mid[0] - exact[0]).abs() < 2.5e-6, "at {tm}: {} vs {}", mid[0], exact[0]);
        }
        for e in events {
            assert!(visited.contains(&e), "stop {e} not hit exactly: {visited:?}");
        }
        assert_eq!(rk.t(), 2.0);
        let mut out = [0.0; 2];
        assert_eq!(
            rk.interpolate(0.0, &mut out),
            Err(IntegrateError::OutOfRange { t: 0.0, start: rk.t_prev(), end: 2.0 })
        );
    }

    #[test]
    fn rk4_rejects_bad_options_and_slices() {
        assert_eq!(
            Rk4::<f64, Vec<f64>>::new(2, 0.0).unwrap_err(),
            IntegrateError::InvalidOption { name: "dt", value: 0.0 }
        );
        assert_eq!(
            Rk4::<f64, _>::with_workspace(2, 0.1, [0.0; 3]).unwrap_err(),
            IntegrateError::Workspace { needed: 16, found: 3 }
        );
        let osc = HarmonicOscillator { omega: 1.0 };
        let mut rk = Rk4::new(2, 0.1).unwrap();
        assert_eq!(rk.step(&osc, 1.0), Err(IntegrateError::NotStarted));
        assert_eq!(rk.reset(&osc, 0.0, &[1.0]), Err(IntegrateError::Dimension { expected: 2, found: 1 }));
        rk.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        assert_eq!(rk.step(&osc, -1.0), Err(IntegrateError::InvalidOption { name: "t_stop", value: -1.0 }));
    }

    #[test]
    fn rk4_runs_without_allocation_on_an_array_workspace() {
        let osc = HarmonicOscillator { omega: 1.0 };
        let mut rk = Rk4::<f64, [f64; 16]>::with_workspace(2, 0.01, [0.0; 16]).unwrap();
        rk.reset(&osc, 0.0, &[0.0, 1.0]).unwrap();
        rk.advance_to(&osc, 1.0, &[]).unwrap();
        assert!((rk.state()[0] - 1.0f64.sin()).abs() < 1e-9);
    }
}
