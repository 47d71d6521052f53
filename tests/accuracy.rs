//! Accuracy of the runtime's integrators on the paper scenario (50 mm step up at 15 s, down at 35 s,
//! 0-50 s) with the shipped paper model: Dormand-Prince 5(4) at rtol 1e-10 against an independent
//! integrator (the DOP853 of tests/common/multibody.rs) driving the hand-written exact-limit equations of
//! docs/mcpherson.md#the-shipped-paper-model-in-closed-form, and RK4 at dt = 1 ms against that Dormand-Prince run.

mod common;

use common::multibody::{self, MultibodyParams};
use common::multibody::{PAPER_ROAD_BREAKPOINTS, Tolerances, integrate, paper_road};
use common::paper_hand::{PaperParams, limit_accelerations};
use mechgen::models::mcpherson_exact as exact;
use mechgen::models::mcpherson_paper as paper;
use mechgen::runtime::integrate::Dopri5Options;
use mechgen::runtime::{Method, SimOptions, road, simulate};

fn run(method: Method) -> (Vec<f64>, Vec<f64>) {
    let p = paper::Params::<f64>::default();
    let roads = [road::parse("paper").unwrap()];
    let options = SimOptions { t0: 0.0, t_end: 50.0, method, output_interval: 0.01, ..SimOptions::default() };
    let traj = simulate(&p, &roads, &[0.0; 4], &options).unwrap();
    (traj.column("t", 0).unwrap(), traj.column("zs", 0).unwrap())
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn dopri5_matches_an_independent_integrator_and_rk4_is_close() {
    let (t, dp) = run(Method::Dopri5(Dopri5Options::with_tolerances(1e-10, 1e-13)));
    let hp = PaperParams::default();
    let mut f = |t: f64, y: &[f64; 4]| -> [f64; 4] {
        let (zr, zr_dot) = paper_road(t);
        let a = limit_accelerations(&hp, y[0], y[1], y[2], y[3], zr, zr_dot);
        [y[2], y[3], a[0], a[1]]
    };
    let tol = Tolerances { rtol: 1e-12, atol: 1e-14 };
    let reference = integrate(&mut f, 0.0, [0.0; 4], 50.0, &PAPER_ROAD_BREAKPOINTS, &t, tol).unwrap();
    let zs_ref: Vec<f64> = reference.samples.iter().map(|y| y[0]).collect();
    let d_ref = max_diff(&dp, &zs_ref);
    eprintln!("max |dZs| dopri5(1e-10) vs independent DOP853(1e-12): {d_ref:.3e} m");
    assert!(d_ref <= 1e-7, "{d_ref}");
    let peak = dp.iter().copied().fold(f64::MIN, f64::max);
    assert!(peak > 0.04 && peak < 0.05, "peak zs {peak}");

    let (_, rk) = run(Method::Rk4 { dt: 1e-3 });
    let d_rk = max_diff(&rk, &dp);
    eprintln!("max |dZs| rk4(1 ms) vs dopri5(1e-10): {d_rk:.3e} m");
    assert!(d_rk <= 1e-8, "{d_rk}");
}

#[test]
fn exact_model_dopri5_matches_the_multibody_reference_and_rk4_is_close() {
    let p = exact::Params::<f64>::default();
    let roads = [road::parse("paper").unwrap()];
    let run_with = |method| {
        let options = SimOptions { t0: 0.0, t_end: 50.0, method, output_interval: 0.01, ..SimOptions::default() };
        let traj = simulate(&p, &roads, &[0.0; 4], &options).unwrap();
        (traj.column("t", 0).unwrap(), traj.column("zs", 0).unwrap())
    };
    let (t, dp) = run_with(Method::Dopri5(Dopri5Options::with_tolerances(1e-10, 1e-13)));
    let start = multibody::consistent_state(0.0, 0.0, 0.0, 0.0);
    let tol = Tolerances { rtol: 1e-12, atol: 1e-14 };
    let reference = multibody::simulate(
        &MultibodyParams::default(),
        &paper_road,
        start,
        0.0,
        50.0,
        &PAPER_ROAD_BREAKPOINTS,
        &t,
        tol,
    )
    .unwrap();
    let zs_ref: Vec<f64> = reference.samples.iter().map(|s| s.q[0]).collect();
    let d_ref = max_diff(&dp, &zs_ref);
    eprintln!("exact model: max |dZs| dopri5(1e-10) vs multibody DOP853(1e-12): {d_ref:.3e} m");
    assert!(d_ref <= 1e-7, "{d_ref}");
    let (_, rk) = run_with(Method::Rk4 { dt: 1e-3 });
    let d_rk = max_diff(&rk, &dp);
    eprintln!("exact model: max |dZs| rk4(1 ms) vs dopri5(1e-10): {d_rk:.3e} m");
    assert!(d_rk <= 1e-7, "{d_rk}");
}

/// The command line's default integrator (dopri5 at rtol 1e-8, atol 1e-11) through a bump and a pothole
/// on the exact model: trial stages that leave the model's domain (or where its pose is not found) are
/// rejected and retried smaller, so both runs succeed, and agree with a tight dopri5 (rtol 1e-11) to
/// 1e-9 m. RK4 steps across the obstacles' slope jumps (a fixed step samples the road as a real-time
/// loop would, so the step that starts on a jump sees the slope before it), which makes it first order
/// there: at 0.1 ms it is off by up to 1.4e-6 m in zs and 5.5e-6 m in zu on the pothole, half that at
/// 0.05 ms. Its Richardson extrapolation `2 RK4(h/2) - RK4(h)` cancels that first-order term and agrees
/// with dopri5 to 1e-9 m.
#[test]
fn dopri5_rides_a_bump_and_a_pothole_and_agrees_with_rk4() {
    let p = exact::Params::<f64>::default();
    for spec in ["bump:t0=1,length=0.5,h=0.05", "pothole:t0=1,length=0.1,depth=0.03"] {
        let roads = [road::parse(spec).unwrap()];
        let run_with = |method| {
            let options = SimOptions { t0: 0.0, t_end: 3.0, method, output_interval: 1e-3, ..SimOptions::default() };
            let traj = simulate(&p, &roads, &[0.0; 4], &options).unwrap_or_else(|e| panic!("{spec}: {e}"));
            (traj.column("zs", 0).unwrap(), traj.column("zu", 0).unwrap())
        };
        let (zs_dp, zu_dp) = run_with(Method::Dopri5(Dopri5Options::with_tolerances(1e-8, 1e-11)));
        let (zs_tight, zu_tight) = run_with(Method::Dopri5(Dopri5Options::with_tolerances(1e-11, 1e-14)));
        let (zs_h, zu_h) = run_with(Method::Rk4 { dt: 1e-4 });
        let (zs_h2, zu_h2) = run_with(Method::Rk4 { dt: 5e-5 });
        assert_eq!(zs_dp.len(), zs_h.len(), "{spec}: the same output grid");
        let tight = max_diff(&zs_dp, &zs_tight).max(max_diff(&zu_dp, &zu_tight));
        let raw = max_diff(&zs_dp, &zs_h).max(max_diff(&zu_dp, &zu_h));
        let extrapolate =
            |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(fine, coarse)| 2.0 * fine - coarse).collect::<Vec<_>>();
        let (zs_x, zu_x) = (extrapolate(&zs_h2, &zs_h), extrapolate(&zu_h2, &zu_h));
        let extrapolated = max_diff(&zs_dp, &zs_x).max(max_diff(&zu_dp, &zu_x));
        eprintln!(
            "{spec}: dopri5 vs tight dopri5 {tight:.1e} m, vs rk4 0.1 ms {raw:.1e} m, vs extrapolated rk4 {extrapolated:.1e} m"
        );
        assert!(tight <= 1e-9, "{spec}: {tight}");
        assert!(raw <= 1e-5, "{spec}: {raw}");
        assert!(extrapolated <= 1e-9, "{spec}: {extrapolated}");
        let travel = zs_tight.iter().zip(&zu_tight).map(|(s, u)| (u - s).abs()).fold(0.0, f64::max);
        assert!(travel > 0.01 && travel < 0.2, "{spec}: wheel travel {travel}");
    }
}
