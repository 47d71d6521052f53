//! Semi-implicit (symplectic) Euler for real-time loops: the velocity first, from the accelerations,
//! then the position from the new velocity.

use core::marker::PhantomData;

use super::error::IntegrateError;
use super::method::{
    Integrator, Stats, Stepper, check_len, check_range, check_stop, check_workspace, negligible_gap, parts,
};
use super::ode::SecondOrderSystem;
use crate::scalar::Scalar;

/// Semi-implicit Euler with step `dt` for a [`SecondOrderSystem`]:
///
/// ```text
/// v_{k+1} = v_k + dt * a(t_k, q_k, v_k)
/// q_{k+1} = q_k + dt * v_{k+1}
/// ```
///
/// One evaluation per step and first order, but symplectic for forces derived from a potential, so an
/// undamped oscillator neither gains nor loses energy over long runs (the energy error stays `O(dt)`
/// and bounded instead of drifting). Hairer, Lubich & Wanner, *Geometric Numerical Integration*,
/// 2nd ed., Springer 2006, Theorem VI.3.3. The state is `[q, v]`; interpolation within a step is
/// linear.
#[derive(Clone, Debug)]
pub struct SemiImplicitEuler<S: Scalar, B> {
    dt: f64,
    /// Number of coordinates (the state has `2 * n` entries).
    n: usize,
    /// `[x | x_prev | a]`.
    work: B,
    t: f64,
    t_prev: f64,
    started: bool,
    stats: Stats,
    _scalar: PhantomData<S>,
}

/// Lengths of the workspace parts `[x | x_prev | a]` for `n` coordinates.
fn layout(n: usize) -> [usize; 3] {
    [2 * n, 2 * n, n]
}

impl<S: Scalar, B: AsRef<[S]> + AsMut<[S]>> SemiImplicitEuler<S, B> {
    /// Workspace entries needed for a system of `n` coordinates.
    pub const fn workspace_len(n: usize) -> usize {
        5 * n
    }

    /// Semi-implicit Euler with step `dt` for `n` coordinates, using `work` (at least
    /// [`workspace_len(n)`](Self::workspace_len) entries) as storage.
    pub fn with_workspace(n: usize, dt: f64, work: B) -> Result<Self, IntegrateError> {
        check_workspace(n, Self::workspace_len(n), work.as_ref().len())?;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(IntegrateError::InvalidOption { name: "dt", value: dt });
        }
        Ok(Self { dt, n, work, t: 0.0, t_prev: 0.0, started: false, stats: Stats::default(), _scalar: PhantomData })
    }

    /// The step size.
    pub fn dt(&self) -> f64 {
        self.dt
    }
}

#[cfg(feature = "std")]
impl<S: Scalar> SemiImplicitEuler<S, Vec<S>> {
    /// Semi-implicit Euler with step `dt` for `n` coordinates, with an allocated workspace.
    pub fn new(n: usize, dt: f64) -> Result<Self, IntegrateError> {
        Self::with_workspace(n, dt, vec![S::splat(0.0); Self::workspace_len(n)])
    }
}

impl<S, B, F> Stepper<S, F> for SemiImplicitEuler<S, B>
where
    S: Scalar,
    B: AsRef<[S]> + AsMut<[S]>,
    F: SecondOrderSystem<S> + ?Sized,
{
    fn reset(&mut self, system: &F, t0: f64, x0: &[S]) -> Result<(), IntegrateError> {
        check_len(self.n, system.coordinates())?;
        check_len(2 * self.n, x0.len())?;
        if !t0.is_finite() {
            return Err(IntegrateError::InvalidOption { name: "t0", value: t0 });
        }
        let [x, x_prev, _] = parts(self.work.as_mut(), layout(self.n));
        x.copy_from_slice(x0);
        x_prev.copy_from_slice(x0);
        self.t = t0;
        self.t_prev = t0;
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
        let [x, x_prev, a] = parts(self.work.as_mut(), layout(n));
        if negligible_gap(t, t_stop) {
            x_prev.copy_from_slice(x);
            self.t_prev = t;
            self.t = t_stop;
            return Ok(t_stop);
        }
        let lands = t_stop - t <= self.dt * (1.0 + 1e-9);
        let (h, t_new) = if lands { (t_stop - t, t_stop) } else { (self.dt, t + self.dt) };
        self.stats.rhs_evals += 1;
        let (q, v) = x.split_at(n);
        let status = system.accelerations(t, q, v, a);
        if !status.is_ok() {
            return Err(IntegrateError::ModelFailure { t, status });
        }
        // Compute the new state into x_prev, check it, then swap the roles of the two blocks.
        let hs = S::splat(h);
        for i in 0..n {
            let v_new = x[n + i] + hs * a[i];
            x_prev[n + i] = v_new;
            x_prev[i] = x[i] + hs * v_new;
        }
        if !x_prev.iter().all(|v| v.all_finite()) {
            x_prev.copy_from_slice(x);
            return Err(IntegrateError::NonFinite { t: t_new });
        }
        x.swap_with_slice(x_prev);
        self.t_prev = t;
        self.t = t_new;
        self.stats.steps += 1;
        Ok(t_new)
    }
}

impl<S: Scalar, B: AsRef<[S]> + AsMut<[S]>> Integrator<S> for SemiImplicitEuler<S, B> {
    fn order(&self) -> u32 {
        1
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn t_prev(&self) -> f64 {
        self.t_prev
    }

    fn state(&self) -> &[S] {
        &self.work.as_ref()[..2 * self.n]
    }

    fn interpolate(&self, t: f64, out: &mut [S]) -> Result<(), IntegrateError> {
        if !self.started {
            return Err(IntegrateError::NotStarted);
        }
        let m = 2 * self.n;
        check_len(m, out.len())?;
        check_range(t, self.t_prev, self.t)?;
        let w = self.work.as_ref();
        let (x, x_prev) = (&w[..m], &w[m..2 * m]);
        if t >= self.t {
            out.copy_from_slice(x);
        } else if t <= self.t_prev {
            out.copy_from_slice(x_prev);
        } else {
            let s = S::splat((t - self.t_prev) / (self.t - self.t_prev));
            for i in 0..m {
                out[i] = x_prev[i] + s * (x[i] - x_prev[i]);
            }
        }
        Ok(())
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::testing::{HarmonicOscillator, convergence_slope};

    fn error_at(dt: f64) -> f64 {
        let osc = HarmonicOscillator { omega: 2.0 };
        let mut e = SemiImplicitEuler::new(1, dt).unwrap();
        e.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        e.advance_to(&osc, 3.0, &[]).unwrap();
        let exact = osc.exact(3.0, 1.0, 0.0);
        (e.state()[0] - exact[0]).abs().max((e.state()[1] - exact[1]).abs())
    }

    #[test]
    fn semi_implicit_euler_converges_with_order_one() {
        let dts = [0.01, 0.005, 0.0025, 0.00125];
        let errors: Vec<f64> = dts.iter().map(|&dt| error_at(dt)).collect();
        let slope = convergence_slope(&dts, &errors);
        assert!((slope - 1.0).abs() < 0.1, "slope {slope}, errors {errors:?}");
    }

    #[test]
    fn semi_implicit_euler_updates_velocity_first() {
        // One step from q = 1, v = 0 with omega = 1: v = -dt, then q = 1 - dt^2 (explicit Euler would
        // leave q at 1).
        let osc = HarmonicOscillator { omega: 1.0 };
        let mut e = SemiImplicitEuler::new(1, 0.1).unwrap();
        e.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        e.step(&osc, 1.0).unwrap();
        assert_eq!(e.state(), &[1.0 - 0.1 * 0.1, -0.1]);
        assert_eq!(e.t(), 0.1);
    }

    #[test]
    fn semi_implicit_euler_keeps_the_energy_of_an_oscillator_bounded() {
        // 1000 periods with 40 steps per period: the energy error of a symplectic method stays O(dt)
        // (here about omega * dt / 2 = 8%), while explicit Euler would grow it by (1 + (omega dt)^2)
        // per step, a factor e^{1580} here.
        let osc = HarmonicOscillator { omega: 1.0 };
        let period = 2.0 * core::f64::consts::PI;
        let mut e = SemiImplicitEuler::new(1, period / 40.0).unwrap();
        e.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..=1000 {
            e.advance_to(&osc, k as f64 * period, &[]).unwrap();
            let x = e.state();
            worst = worst.max((0.5 * (x[0] * x[0] + x[1] * x[1]) - 0.5).abs());
        }
        assert!(worst < 0.1, "energy error {worst}");
    }

    #[test]
    fn semi_implicit_euler_stops_on_non_finite_state_and_keeps_the_last_one() {
        let osc = HarmonicOscillator { omega: 1.0 };
        let mut e = SemiImplicitEuler::new(1, 0.1).unwrap();
        e.reset(&osc, 0.0, &[f64::MAX, f64::MAX]).unwrap();
        assert_eq!(e.step(&osc, 1.0), Err(IntegrateError::NonFinite { t: 0.1 }));
        assert_eq!(e.state(), &[f64::MAX, f64::MAX]);
        assert_eq!(e.t(), 0.0);
    }
}
