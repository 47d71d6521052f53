//! Tests of the Dormand–Prince integrator: convergence, dense output, stops, lanes, failures.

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
    let osc = HarmonicOscillator { omega: f64x4::from(omegas) };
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
