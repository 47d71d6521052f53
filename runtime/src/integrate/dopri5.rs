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
mod tests {
    use super::*;
    use crate::model::Status;
    use crate::testing::{ExponentialDecay, HarmonicOscillator, convergence_slope};

    /// Error after five periods of the unit oscillator at `omega = 2 pi`, at tolerance `tol`: the
    /// largest of the position error and the velocity error over `omega` (both relative to the
    /// amplitude).
    fn oscillator_error(tol: f64) -> (f64, Stats) {
        let w = 2.0 * core::f64::consts::PI;
        let osc = HarmonicOscillator { omega: w };
        let mut dp = Dopri5::new(2, Dopri5Options::with_tolerances(tol, tol)).unwrap();
        dp.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        dp.advance_to(&osc, 5.0, &[]).unwrap();
        let exact = osc.exact(5.0, 1.0, 0.0);
        let x = dp.state();
        ((x[0] - exact[0]).abs().max((x[1] - exact[1]).abs() / w), dp.stats())
    }

    #[test]
    fn dopri5_error_follows_the_tolerance() {
        let tols = [1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12];
        let errors: Vec<f64> = tols.iter().map(|&tol| oscillator_error(tol).0).collect();
        for (tol, err) in tols.iter().zip(&errors) {
            // Local control at tolerance tol over 5 periods (140 to 2200 steps) lets the phase error
            // accumulate to a few tol (measured 6.2 to 6.4 tol at every tolerance); twice that would
            // mean the control is broken.
            assert!(*err < 12.0 * tol, "tol {tol}: error {err}");
            assert!(*err > 0.1 * tol, "tol {tol}: error {err} means wasted steps");
        }
        // Tolerance proportionality: the error scales like the tolerance (measured slope 1.001).
        let slope = convergence_slope(&tols, &errors);
        assert!((0.9..1.15).contains(&slope), "log-log slope {slope}, errors {errors:?}");
    }

    #[test]
    fn dopri5_steps_grow_as_tolerance_to_the_one_fifth() {
        // Steps scale like tol^(1/5): 100x tighter tolerance costs 100^(1/5) = 2.5x more steps.
        let (_, loose) = oscillator_error(1e-6);
        let (_, tight) = oscillator_error(1e-8);
        let ratio = tight.steps as f64 / loose.steps as f64;
        assert!((ratio - 2.512).abs() < 0.4, "step ratio {ratio}: {loose:?} vs {tight:?}");
    }

    #[test]
    fn dopri5_dense_output_is_accurate_inside_steps() {
        let osc = HarmonicOscillator { omega: 1.0 };
        let mut dp = Dopri5::new(2, Dopri5Options::with_tolerances(1e-8, 1e-10)).unwrap();
        dp.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        let mut worst: f64 = 0.0;
        let mut out = [0.0; 2];
        while dp.t() < 10.0 {
            let start = dp.state().to_vec();
            dp.step(&osc, 10.0).unwrap();
            // Continuity: the interpolant starts at the previous state.
            dp.interpolate(dp.t_prev(), &mut out).unwrap();
            assert!((out[0] - start[0]).abs() < 1e-15 && (out[1] - start[1]).abs() < 1e-15);
            for j in 1..10 {
                let tj = dp.t_prev() + (dp.t() - dp.t_prev()) * j as f64 / 10.0;
                dp.interpolate(tj, &mut out).unwrap();
                let exact = osc.exact(tj, 1.0, 0.0);
                worst = worst.max((out[0] - exact[0]).abs()).max((out[1] - exact[1]).abs());
            }
        }
        // The continuous extension is of order 4, one below the step, so inside a step it is about as
        // accurate as the tolerance: 1e-7 allows for that and for the global error (about 1e-8).
        assert!(worst < 1e-7, "dense output error {worst}");
    }

    #[test]
    fn dopri5_stops_exactly_on_events() {
        let osc = HarmonicOscillator { omega: 3.0 };
        let mut dp = Dopri5::new(2, Dopri5Options::with_tolerances(1e-6, 1e-9)).unwrap();
        dp.reset(&osc, 0.0, &[1.0, 0.0]).unwrap();
        let events = [0.1, 0.1 + 1e-9, 0.7 / 3.0, 1.5, 2.0];
        let mut visited = Vec::new();
        while dp.t() < 3.0 {
            let t = dp.t();
            let stop = events.iter().copied().find(|&e| e > t).unwrap_or(3.0);
            visited.push(dp.step(&osc, stop).unwrap());
            assert!(visited.last().copied().unwrap() <= stop);
        }
        for e in events {
            assert!(visited.contains(&e), "event {e} missed: {visited:?}");
        }
        assert_eq!(dp.t(), 3.0);
        let exact = osc.exact(3.0, 1.0, 0.0);
        assert!((dp.state()[0] - exact[0]).abs() < 1e-5);
    }

    /// `x' = u(t)` with `u` a unit jump at `t = 1`: the solution is `max(t - 1, 0)`.
    struct JumpInput;
    impl OdeSystem<f64> for JumpInput {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, _x: &[f64], dx: &mut [f64]) -> Status {
            dx[0] = if t < 1.0 { 0.0 } else { 1.0 };
            Status::OK
        }
    }

    #[test]
    fn dopri5_integrates_across_a_jump_exactly_when_told_where_it_is() {
        let opts = Dopri5Options::with_tolerances(1e-8, 1e-10);
        let mut dp = Dopri5::new(1, opts).unwrap();
        dp.reset(&JumpInput, 0.0, &[0.0]).unwrap();
        dp.advance_to(&JumpInput, 2.5, &[1.0]).unwrap();
        // Piecewise constant right-hand side and a stop at the jump: every step is exact up to rounding.
        assert!((dp.state()[0] - 1.5).abs() < 1e-13, "{}", dp.state()[0]);
        assert_eq!(dp.stats().rejected, 0);
        let with_event = dp.stats();

        dp.reset(&JumpInput, 0.0, &[0.0]).unwrap();
        dp.advance_to(&JumpInput, 2.5, &[]).unwrap();
        let without = dp.stats();
        assert!(without.rejected > 0, "stepping across the jump must be rejected at least once");
        assert!((dp.state()[0] - 1.5).abs() < 1e-6);
        assert!(without.rhs_evals > with_event.rhs_evals);
    }

    #[test]
    fn dopri5_works_lane_wise_on_simd_scalars() {
        use wide::f64x4;
        let omegas = [0.5, 1.0, 2.0, 4.0];
        let osc = HarmonicOscillator { omega: f64x4::new(omegas) };
        let mut dp = Dopri5::new(2, Dopri5Options::with_tolerances(1e-9, 1e-12)).unwrap();
        dp.reset(&osc, 0.0, &[f64x4::splat(1.0), f64x4::splat(0.0)]).unwrap();
        dp.advance_to(&osc, 4.0, &[]).unwrap();
        for (lane, &w) in omegas.iter().enumerate() {
            let exact = HarmonicOscillator { omega: w }.exact(4.0, 1.0, 0.0);
            let got = dp.state()[0].lane(lane);
            assert!((got - exact[0]).abs() < 1e-8, "lane {lane}: {got} vs {}", exact[0]);
        }
    }

    #[test]
    fn dopri5_decays_like_the_exponential() {
        let sys = ExponentialDecay { rate: 3.0 };
        let mut dp = Dopri5::new(1, Dopri5Options::with_tolerances(1e-10, 1e-14)).unwrap();
        dp.reset(&sys, 0.0, &[1.0]).unwrap();
        dp.advance_to(&sys, 4.0, &[]).unwrap();
        let exact = sys.exact(4.0, 1.0);
        assert!(((dp.state()[0] - exact) / exact).abs() < 1e-8, "{} vs {exact}", dp.state()[0]);
    }

    /// `x' = x^2` from `x(0) = 1`: the solution `1 / (1 - t)` blows up at `t = 1`.
    struct BlowUp;
    impl OdeSystem<f64> for BlowUp {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) -> Status {
            dx[0] = x[0] * x[0];
            Status::OK
        }
    }

    #[test]
    fn dopri5_reports_a_blow_up_near_its_time() {
        let mut dp = Dopri5::new(1, Dopri5Options::default()).unwrap();
        dp.reset(&BlowUp, 0.0, &[1.0]).unwrap();
        let err = dp.advance_to(&BlowUp, 2.0, &[]).unwrap_err();
        match err {
            // The time of a non-finite trial step is its end, which may lie just past the pole.
            IntegrateError::StepSizeTooSmall { t, .. } | IntegrateError::NonFinite { t } => {
                assert!(t > 0.99 && t < 1.01, "stopped at {t}");
            }
            other => panic!("unexpected error {other:?}"),
        }
        // The last accepted state is finite and huge. Its time may lie a little past 1: the numerical
        // solution has its own pole, t + 1 / x, shifted by the accumulated relative error (measured
        // 2.4e-7 at rtol 1e-6).
        let (t, x) = (dp.t(), dp.state()[0]);
        assert!((t - 1.0).abs() < 1e-4 && x.is_finite() && x > 1e6, "t = {t}, x = {x}, {err:?}");
    }

    /// `x' = 1`, but the model fails once `x > 0.5`.
    struct FailsAboveHalf;
    impl OdeSystem<f64> for FailsAboveHalf {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) -> Status {
            dx[0] = 1.0;
            if x[0] > 0.5 { Status::SINGULAR } else { Status::OK }
        }
    }

    /// `x' = -x`, but the model fails where `x < 0`: only a trial step far too long gets there.
    struct FailsBelowZero;
    impl OdeSystem<f64> for FailsBelowZero {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) -> Status {
            dx[0] = -x[0];
            if x[0] < 0.0 { Status::OUT_OF_DOMAIN } else { Status::OK }
        }
    }

    #[test]
    fn dopri5_rejects_trial_steps_whose_stages_fail_and_goes_on_smaller() {
        // A first step of 10 s overshoots below zero in its stages; the step is retried smaller and
        // the run follows exp(-t) as if nothing had happened.
        let options = Dopri5Options { h_init: Some(10.0), ..Dopri5Options::with_tolerances(1e-10, 1e-12) };
        let mut dp = Dopri5::new(1, options).unwrap();
        dp.reset(&FailsBelowZero, 0.0, &[1.0]).unwrap();
        dp.advance_to(&FailsBelowZero, 5.0, &[]).unwrap();
        assert!((dp.state()[0] - (-5.0f64).exp()).abs() < 1e-10, "{}", dp.state()[0]);
        assert!(dp.stats().rejected > 0, "the failing trials were rejected: {:?}", dp.stats());
    }

    #[test]
    fn dopri5_reports_model_failure_with_the_last_good_state() {
        let mut dp = Dopri5::new(1, Dopri5Options::default()).unwrap();
        dp.reset(&FailsAboveHalf, 0.0, &[0.0]).unwrap();
        let err = dp.advance_to(&FailsAboveHalf, 1.0, &[]).unwrap_err();
        let IntegrateError::ModelFailure { t, status } = err else {
            panic!("unexpected error {err:?}");
        };
        assert_eq!(status, Status::SINGULAR);
        // Here x = t: the failing stage was past 0.5, the state kept is the last accepted one, before.
        assert!(t > 0.5 && t <= 1.0, "failed at {t}");
        let x = dp.state()[0];
        assert!(x <= 0.5 && (x - dp.t()).abs() < 1e-12, "state {x} at t = {}", dp.t());
    }

    #[test]
    fn dopri5_rejects_bad_options() {
        let bad = Dopri5Options { rtol: -1.0, ..Dopri5Options::default() };
        assert_eq!(
            Dopri5::<f64, Vec<f64>>::new(1, bad).unwrap_err(),
            IntegrateError::InvalidOption { name: "rtol", value: -1.0 }
        );
        let bad = Dopri5Options::with_tolerances(0.0, 0.0);
        assert!(Dopri5::<f64, Vec<f64>>::new(1, bad).is_err());
        let bad = Dopri5Options { h_init: Some(f64::NAN), ..Dopri5Options::default() };
        assert!(Dopri5::<f64, Vec<f64>>::new(1, bad).is_err());
    }
}
