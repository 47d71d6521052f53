//! Dormand–Prince 5(4) with PI step-size control, dense output and exact stops.

use core::marker::PhantomData;

use super::error::IntegrateError;
use super::method::{
    Integrator, Stats, Stepper, check_len, check_range, check_stop, check_workspace, negligible_gap, parts,
};
use super::ode::OdeSystem;
use super::tableau::{DOPRI5, explicit_stages};
use crate::scalar::Scalar;

/// Error weights `e = b - b_hat` of [`DOPRI5`], as exact fractions (Hairer's `e1..e7`).
const E: [f64; 7] =
    [71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0];

/// Coefficients of the fourth-order continuous extension (Shampine, "Some practical Runge–Kutta
/// formulas", Math. Comp. 46 (1986) 135–150, as used by Hairer's DOPRI5; Hairer, Nørsett & Wanner,
/// *Solving ODEs I*, 2nd ed. (1993), Sec. II.6).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Consecutive failed trial steps (non-finite, or a stage the system reports as failed) after which the
/// error is reported instead of shrinking the step again; each one divides the step by 4.
const MAX_RETRIES: u32 = 24;

/// Options of [`Dopri5`]. The defaults are those of Hairer's DOPRI5 code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dopri5Options {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// First step size; `None` chooses it (Hairer, Nørsett & Wanner (1993), Sec. II.4).
    pub h_init: Option<f64>,
    /// Largest step size.
    pub h_max: f64,
    /// Safety factor on the optimal step size.
    pub safety: f64,
    /// Smallest factor by which one step may shrink the next.
    pub fac_min: f64,
    /// Largest factor by which one step may grow the next.
    pub fac_max: f64,
    /// Exponent of the previous error in the PI controller (0 gives the classic I controller).
    pub beta: f64,
}

impl Default for Dopri5Options {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: 1e-9,
            h_init: None,
            h_max: f64::INFINITY,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
        }
    }
}

impl Dopri5Options {
    /// These options with the given tolerances.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self { rtol, atol, ..Self::default() }
    }

    fn check(&self) -> Result<(), IntegrateError> {
        let bad = |name, value| Err(IntegrateError::InvalidOption { name, value });
        if !(self.rtol >= 0.0 && self.rtol.is_finite()) {
            return bad("rtol", self.rtol);
        }
        if !(self.atol >= 0.0 && self.atol.is_finite()) || self.rtol + self.atol == 0.0 {
            return bad("atol", self.atol);
        }
        if let Some(h) = self.h_init
            && !(h > 0.0 && h.is_finite())
        {
            return bad("h_init", h);
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return bad("h_max", self.h_max);
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return bad("safety", self.safety);
        }
        if !(self.fac_min > 0.0 && self.fac_min <= 1.0) {
            return bad("fac_min", self.fac_min);
        }
        if !(self.fac_max >= 1.0 && self.fac_max.is_finite()) {
            return bad("fac_max", self.fac_max);
        }
        if !(0.0..0.2).contains(&self.beta) {
            return bad("beta", self.beta);
        }
        Ok(())
    }
}

/// The Dormand–Prince 5(4) pair ([`DOPRI5`]) with error per unit step controlled in the scaled RMS
/// norm `sqrt(mean((e_i / (atol + rtol * max(|x_i|, |x_new_i|)))^2)) <= 1` (the worst lane for SIMD
/// scalars), the PI step-size controller of Gustafsson (1991) as in Hairer's DOPRI5
/// (Hairer & Wanner, *Solving ODEs II*, 2nd ed. (1996), Sec. IV.2;
/// `h_new = h * safety * err^-(1/5 - 0.75 beta) * err_prev^beta`), and the fourth-order continuous
/// extension for [`interpolate`](Integrator::interpolate).
///
/// A trial step that produces a non-finite stage, state or error estimate, or whose stage the system
/// reports as failed (a pose not found, a state outside the model's domain), is rejected and retried
/// with a quarter of the step: the stages only probe the trajectory. After 24 consecutive such
/// failures, or when the step would fall below the resolution of time, the system's failure (or
/// [`IntegrateError::NonFinite`]) is returned with the time of the failing trial; the state stays at
/// the last accepted step. A failure of the system at an accepted state is returned at once.
#[derive(Clone, Debug)]
pub struct Dopri5<S: Scalar, B> {
    options: Dopri5Options,
    n: usize,
    /// `[x | k1..k7 | tmp | rcont1..rcont5]`.
    work: B,
    t: f64,
    t_prev: f64,
    /// Proposed next step (`None` until the first step is chosen).
    h: Option<f64>,
    /// Error of the last accepted step, for the PI controller.
    err_prev: f64,
    last_rejected: bool,
    /// Whether `k1` is the derivative at `(t, x)` from the right.
    fresh: bool,
    started: bool,
    stats: Stats,
    _scalar: PhantomData<S>,
}

/// Lengths of the workspace parts `[x | k1..k7 | tmp | rcont1..rcont5]`.
fn layout(n: usize) -> [usize; 4] {
    [n, 7 * n, n, 5 * n]
}

impl<S: Scalar, B: AsRef<[S]> + AsMut<[S]>> Dopri5<S, B> {
    /// Workspace entries needed for a system of dimension `n`.
    pub const fn workspace_len(n: usize) -> usize {
        14 * n
    }

    /// DOPRI5 for a system of dimension `n`, using `work` (at least
    /// [`workspace_len(n)`](Self::workspace_len) entries) as storage.
    pub fn with_workspace(n: usize, options: Dopri5Options, work: B) -> Result<Self, IntegrateError> {
        check_workspace(n, Self::workspace_len(n), work.as_ref().len())?;
        options.check()?;
        Ok(Self {
            options,
            n,
            work,
            t: 0.0,
            t_prev: 0.0,
            h: None,
            err_prev: 1e-4,
            last_rejected: false,
            fresh: false,
            started: false,
            stats: Stats::default(),
            _scalar: PhantomData,
        })
    }

    /// The options.
    pub fn options(&self) -> &Dopri5Options {
        &self.options
    }

    /// The step size the next step will try, once chosen.
    pub fn next_step_size(&self) -> Option<f64> {
        self.h
    }
}

#[cfg(feature = "std")]
impl<S: Scalar> Dopri5<S, Vec<S>> {
    /// DOPRI5 for a system of dimension `n`, with an allocated workspace.
    pub fn new(n: usize, options: Dopri5Options) -> Result<Self, IntegrateError> {
        Self::with_workspace(n, options, vec![S::splat(0.0); Self::workspace_len(n)])
    }
}

/// Lane-wise `sum((v_i / sk_i)^2)` with `sk_i = atol + rtol * |x_i|`.
fn scaled_sum<S: Scalar>(v: &[S], x: &[S], rtol: f64, atol: f64) -> S {
    let (rtol, atol) = (S::splat(rtol), S::splat(atol));
    let mut sum = S::splat(0.0);
    for (&vi, &xi) in v.iter().zip(x) {
        let r = vi / (atol + rtol * xi.abs());
        sum += r * r;
    }
    sum
}

/// The largest lane of `v`.
fn worst_lane<S: Scalar>(v: S) -> f64 {
    let mut worst = v.lane(0);
    for lane in 1..S::LANES {
        let x = v.lane(lane);
        // NaN wins so that a non-finite error is never hidden by a finite lane.
        if x > worst || x.is_nan() {
            worst = x;
        }
    }
    worst
}

impl<S, B, F> Stepper<S, F> for Dopri5<S, B>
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
        let [x, k, _, rcont] = parts(self.work.as_mut(), layout(self.n));
        x.copy_from_slice(x0);
        k.fill(S::splat(0.0));
        set_constant(rcont, x0);
        self.t = t0;
        self.t_prev = t0;
        self.h = self.options.h_init;
        self.err_prev = 1e-4;
        self.last_rejected = false;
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
        let o = self.options;
        let [x, k, tmp, rcont] = parts(self.work.as_mut(), layout(n));
        if negligible_gap(t, t_stop) {
            set_constant(rcont, x);
            self.t_prev = t;
            self.t = t_stop;
            self.fresh = false;
            return Ok(t_stop);
        }
        if !self.fresh {
            self.stats.rhs_evals += 1;
            let status = system.rhs(t, x, &mut k[..n]);
            if !status.is_ok() {
                return Err(IntegrateError::ModelFailure { t, status });
            }
            self.fresh = true;
        }
        let h_planned = match self.h {
            Some(h) => h,
            None => {
                let h = initial_step(system, t, t_stop, x, k, tmp, &o, &mut self.stats)?;
                self.h = Some(h);
                h
            }
        };
        let mut h_try = h_planned.min(o.h_max);
        let mut retries = 0;
        // Why the last trial failed, when a stage's model evaluation did: reported if the retries end.
        let mut trial_failure = None;
        let expo = 0.2 - 0.75 * o.beta;
        loop {
            // Land on the stop when the step would reach it or overshoot it by less than 1%.
            let lands = t + 1.01 * h_try >= t_stop;
            let h = if lands { t_stop - t } else { h_try };
            if 0.1 * h <= t.abs() * f64::EPSILON || h < f64::MIN_POSITIVE {
                return Err(IntegrateError::StepSizeTooSmall { t, h });
            }
            let t_cap = if lands { t_stop.next_down() } else { f64::INFINITY };
            let t_new = if lands { t_stop } else { t + h };
            let staged = explicit_stages(&DOPRI5, system, t, h, t_cap, x, k, tmp, 1, &mut self.stats);
            // The error estimate, h * sum(e_j k_j), scaled component by component.
            let err = match staged {
                Ok(()) => {
                    let (rtol, atol) = (S::splat(o.rtol), S::splat(o.atol));
                    let mut sum = S::splat(0.0);
                    for i in 0..n {
                        let mut e = S::splat(0.0);
                        for (j, &ej) in E.iter().enumerate() {
                            if ej != 0.0 {
                                e += S::splat(h * ej) * k[j * n + i];
                            }
                        }
                        let sk = atol + rtol * x[i].abs().max(tmp[i].abs());
                        let r = e / sk;
                        sum += r * r;
                    }
                    let err = (worst_lane(sum) / n as f64).sqrt();
                    if tmp.iter().all(|v| v.all_finite()) { err } else { f64::NAN }
                }
                Err(IntegrateError::NonFinite { .. }) => f64::NAN,
                // A trial stage whose model evaluation failed (a pose not found, a state outside the
                // domain, a singular mass matrix) is a step too long, like a non-finite one: the
                // accepted states are the trajectory, the stages only probe it.
                Err(e @ IntegrateError::ModelFailure { .. }) => {
                    trial_failure = Some(e);
                    f64::NAN
                }
                Err(e) => return Err(e),
            };
            if !err.is_finite() {
                retries += 1;
                self.stats.rejected += 1;
                self.last_rejected = true;
                if retries > MAX_RETRIES || 0.25 * h <= t.abs() * f64::EPSILON * 10.0 {
                    self.h = Some(h_try);
                    return Err(trial_failure.unwrap_or(IntegrateError::NonFinite { t: t_new }));
                }
                h_try = 0.25 * h;
                continue;
            }
            let fac11 = err.powf(expo);
            if err <= 1.0 {
                // Accepted: PI control of the next step.
                let fac = (fac11 / self.err_prev.powf(o.beta) / o.safety).clamp(1.0 / o.fac_max, 1.0 / o.fac_min);
                let mut h_new = h / fac;
                if self.last_rejected {
                    h_new = h_new.min(h);
                }
                if lands && h < h_try && !self.last_rejected {
                    // A step shortened only to reach a stop says little about the step size: keep
                    // the plan (but not one that was just rejected).
                    h_new = h_new.max(h_try);
                }
                self.err_prev = err.max(1e-4);
                self.last_rejected = false;
                self.h = Some(h_new.min(o.h_max));
                dense_coefficients(x, tmp, k, h, rcont);
                x.copy_from_slice(tmp);
                if lands {
                    // The last stages saw the left limit at the stop; the next step starts afresh.
                    self.fresh = false;
                } else {
                    let (k1, rest) = k.split_at_mut(n);
                    k1.copy_from_slice(&rest[5 * n..6 * n]);
                }
                self.t_prev = t;
                self.t = t_new;
                self.stats.steps += 1;
                return Ok(t_new);
            }
            // Rejected: shrink, by at most 1 / fac_min.
            self.stats.rejected += 1;
            self.last_rejected = true;
            h_try = h / (1.0 / o.fac_min).min(fac11 / o.safety);
        }
    }
}

impl<S: Scalar, B: AsRef<[S]> + AsMut<[S]>> Integrator<S> for Dopri5<S, B> {
    fn order(&self) -> u32 {
        DOPRI5.order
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
        if t >= self.t {
            out.copy_from_slice(&w[..n]);
            return Ok(());
        }
        let rcont = &w[9 * n..14 * n];
        let h = self.t - self.t_prev;
        let theta = if h > 0.0 { ((t - self.t_prev) / h).max(0.0) } else { 0.0 };
        let th = S::splat(theta);
        let th1 = S::splat(1.0 - theta);
        for i in 0..n {
            let [r1, r2, r3, r4, r5] = [0, 1, 2, 3, 4].map(|j| rcont[j * n + i]);
            out[i] = r1 + th * (r2 + th1 * (r3 + th * (r4 + th1 * r5)));
        }
        Ok(())
    }

    fn stats(&self) -> Stats {
        self.stats
    }
}

/// Dense output that returns `x` everywhere (after a snap or a reset).
fn set_constant<S: Scalar>(rcont: &mut [S], x: &[S]) {
    let n = x.len();
    rcont[..n].copy_from_slice(x);
    rcont[n..].fill(S::splat(0.0));
}

/// Hairer's `rcont1..rcont5` for the step from `x` to `y` with stages `k` and size `h`.
fn dense_coefficients<S: Scalar>(x: &[S], y: &[S], k: &[S], h: f64, rcont: &mut [S]) {
    let n = x.len();
    let hs = S::splat(h);
    for i in 0..n {
        let ydiff = y[i] - x[i];
        let bspl = hs * k[i] - ydiff;
        let mut d = S::splat(0.0);
        for (j, &dj) in D.iter().enumerate() {
            if dj != 0.0 {
                d += S::splat(h * dj) * k[j * n + i];
            }
        }
        rcont[i] = x[i];
        rcont[n + i] = ydiff;
        rcont[2 * n + i] = bspl;
        rcont[3 * n + i] = ydiff - hs * k[6 * n + i] - bspl;
        rcont[4 * n + i] = d;
    }
}

/// Hairer's initial step size (Hairer, Nørsett & Wanner (1993), Sec. II.4): from the sizes of `x`,
/// `f(t, x)` (in `k1`) and an estimate of the second derivative; the smallest over the lanes.
#[allow(clippy::too_many_arguments)]
fn initial_step<S: Scalar, F: OdeSystem<S> + ?Sized>(
    system: &F,
    t: f64,
    t_stop: f64,
    x: &[S],
    k: &mut [S],
    tmp: &mut [S],
    o: &Dopri5Options,
    stats: &mut Stats,
) -> Result<f64, IntegrateError> {
    let n = x.len();
    let (f0, rest) = k.split_at_mut(n);
    let f1 = &mut rest[..n];
    let dnf = scaled_sum(f0, x, o.rtol, o.atol);
    let dny = scaled_sum(x, x, o.rtol, o.atol);
    let mut h = f64::INFINITY;
    for lane in 0..S::LANES {
        let (f, y) = (dnf.lane(lane), dny.lane(lane));
        let hl = if f <= 1e-10 || y <= 1e-10 { 1e-6 } else { 0.01 * (y / f).sqrt() };
        h = h.min(hl);
    }
    h = h.min(o.h_max).min(t_stop - t);
    if h.is_nan() || h <= 0.0 {
        h = 1e-6;
    }
    let hs = S::splat(h);
    for i in 0..n {
        tmp[i] = x[i] + hs * f0[i];
    }
    stats.rhs_evals += 1;
    let status = system.rhs(t + h, tmp, f1);
    if !status.is_ok() {
        // The probe left the model's domain: keep the cautious first estimate (the steps shrink
        // further where their stages fail).
        return Ok(h);
    }
    for i in 0..n {
        tmp[i] = f1[i] - f0[i];
    }
    let der2 = scaled_sum(tmp, x, o.rtol, o.atol);
    let mut h1 = f64::INFINITY;
    for lane in 0..S::LANES {
        let d2 = der2.lane(lane).sqrt() / h;
        let der12 = d2.max(dnf.lane(lane).sqrt());
        let hl = if der12 <= 1e-15 { (h * 1e-3).max(1e-6) } else { (0.01 / der12).powf(0.2) };
        h1 = h1.min(hl);
    }
    let h = (100.0 * h).min(h1).min(o.h_max);
    if h.is_finite() && h > 0.0 { Ok(h) } else { Ok(1e-6f64.min(o.h_max)) }
}

#[cfg(all(test, feature = "std"))]
#[path = "dopri5_tests.rs"]
mod tests;
