//! The shipped exact McPherson model (nonlinear constraints solved by unrolled Newton steps, full
//! Euler-Lagrange) against the independent multibody formulation of tests/common/multibody.rs: pose,
//! Jacobians, accelerations, the paper road over 50 s, and energy in an undamped free decay.

mod common;

use common::multibody::{self, MultibodyParams, PAPER_ROAD_BREAKPOINTS, Tolerances};
use common::reference_csv;
use mechgen::models::mcpherson_exact as exact;
use mechgen::runtime::integrate::Dopri5Options;
use mechgen::runtime::{Method, SimOptions, road, simulate};

// Table I, written out again so the checks below share nothing with the declaration.
const YC0: f64 = 0.4279;
const ZC0: f64 = 0.0388;
const YP0: f64 = 0.2490;
const ZP0: f64 = -0.0608;
const YT0: f64 = 0.2179;
const ZT0: f64 = 0.3782;
const YM0: f64 = 0.2049;
const ZM0: f64 = 0.5249;

fn pose(zs: f64, zu: f64) -> (f64, f64) {
    let p = exact::Params::<f64>::default();
    let (d, _) = exact::dependents(&p, 0.0, &[zs, zu], &[0.0; 2], &[0.0], &[0.0]);
    (d[0], d[1])
}

/// The two constraints of docs/mcpherson.md#the-two-constraints, by hand.
fn residuals(zs: f64, zu: f64, yc: f64, beta: f64) -> [f64; 2] {
    let (c, s) = (beta.cos(), beta.sin());
    let rot = |y: f64, z: f64| (c * y + s * z, -s * y + c * z);
    let zc = ZC0 + zu;
    let (py, pz) = rot(YP0 - YC0, ZP0 - ZC0);
    let (ty, tz) = rot(YT0 - YC0, ZT0 - ZC0);
    let len = ((YM0 - YT0).powi(2) + (ZM0 - ZT0).powi(2)).sqrt();
    let (uy, uz) = rot((YM0 - YT0) / len, (ZM0 - ZT0) / len);
    let (yp, zp) = (yc + py, zc + pz);
    let (yt, zt) = (yc + ty, zc + tz);
    let arm = yp * yp + (zp - zs).powi(2) - (YP0 * YP0 + ZP0 * ZP0);
    let strut = uy * (ZM0 + zs - zt) - uz * (YM0 - yt);
    [arm, strut]
}

#[test]
fn pose_residual_over_the_travel_range() {
    let mut worst = 0f64;
    for i in 0..=480 {
        let d = -0.12 + 0.24 * i as f64 / 480.0;
        for zs in [-0.05, 0.0, 0.03] {
            let (yc, beta) = pose(zs, zs + d);
            let r = residuals(zs, zs + d, yc, beta);
            worst = worst.max(r[0].abs()).max(r[1].abs());
        }
    }
    eprintln!("worst constraint residual over |zu - zs| <= 0.12: {worst:.2e}");
    assert!(worst <= 1e-12, "{worst}");
}

#[test]
fn kinematic_sweep_matches_the_reference_pose_solver() {
    let mut worst = 0f64;
    for i in 0..=200 {
        let zu = -0.1 + 0.2 * i as f64 / 200.0;
        let (yc, beta) = pose(0.0, zu);
        let (y_ref, b_ref) = multibody::pose(0.0, zu);
        worst = worst.max((yc - y_ref).abs()).max((beta - b_ref).abs());
    }
    eprintln!("worst pose difference to the multibody pose solver: {worst:.2e}");
    assert!(worst <= 1e-12, "{worst}");
}

#[test]
fn pose_jacobian_matches_finite_differences() {
    // The velocities of the dependents are J q_dot (implicit-function theorem); compare with central
    // differences of the pose.
    let p = exact::Params::<f64>::default();
    for &(zs, zu) in &[(0.0, 0.0), (0.02, -0.05), (-0.03, 0.07)] {
        let h = 1e-6;
        for (k, (dzs, dzu)) in [(1.0, 0.0), (0.0, 1.0)].into_iter().enumerate() {
            let (yp, bp) = pose(zs + h * dzs, zu + h * dzu);
            let (ym, bm) = pose(zs - h * dzs, zu - h * dzu);
            let fd = [(yp - ym) / (2.0 * h), (bp - bm) / (2.0 * h)];
            let qd = if k == 0 { [1.0, 0.0] } else { [0.0, 1.0] };
            let (o, _) = exact::outputs(&p, 0.0, &[zs, zu], &qd, &[0.0], &[0.0]);
            // kinetic_energy with unit velocity along q_k: 1/2 ms qd0^2 + 1/2 mu (YC_dot^2 + zu_dot^2) + 1/2 IC beta_dot^2.
            let i_ke = exact::OUTPUT_NAMES.iter().position(|n| *n == "kinetic_energy").unwrap();
            let ke_fd =
                0.5 * 439.4 * qd[0] * qd[0] + 0.5 * 42.3 * (fd[0] * fd[0] + qd[1] * qd[1]) + 0.5 * 1.0 * fd[1] * fd[1];
            assert!((o[i_ke] - ke_fd).abs() <= 1e-8 * ke_fd, "T along q{k} at ({zs}, {zu}): {} vs {ke_fd}", o[i_ke]);
        }
    }
}

#[test]
fn matches_reference_states_and_the_multibody_accelerations() {
    let p = exact::Params::<f64>::default();
    let mp = MultibodyParams::default();
    for row in reference_csv::rows_of("mcpherson-exact") {
        let [zs, zu, zs_dot, zu_dot, zr, zr_dot] = row.state;
        let (qdd, status) = exact::rhs(&p, 0.0, &[zs, zu], &[zs_dot, zu_dot], &[zr], &[zr_dot]);
        assert!(status.is_ok());
        let mb = multibody::accelerations(&mp, zs, zu, zs_dot, zu_dot, zr, zr_dot);
        for i in 0..2 {
            let b = row.accelerations[i];
            assert!((qdd[i] - b).abs() <= 1e-9 * b.abs() || (qdd[i] - b).abs() <= 1e-12, "acc {i}: {} vs {b}", qdd[i]);
            assert!(
                (qdd[i] - mb[i]).abs() <= 1e-9 * mb[i].abs().max(1e-3),
                "acc {i} vs multibody: {} vs {}",
                qdd[i],
                mb[i]
            );
        }
        let (out, _) = exact::outputs(&p, 0.0, &[zs, zu], &[zs_dot, zu_dot], &[zr], &[zr_dot]);
        for (k, name) in ["yc", "beta", "theta", "l", "ytl"].iter().enumerate() {
            let i = exact::OUTPUT_NAMES.iter().position(|n| n == name).unwrap();
            let b = row.outputs[k];
            assert!((out[i] - b).abs() <= 1e-9 * b.abs() || (out[i] - b).abs() <= 1e-12, "{name}: {} vs {b}", out[i]);
        }
    }
}

#[test]
fn paper_road_agrees_with_the_multibody_reference() {
    let p = exact::Params::<f64>::default();
    let roads = [road::parse("paper").unwrap()];
    let opts = SimOptions {
        t0: 0.0,
        t_end: 50.0,
        method: Method::Dopri5(Dopri5Options::with_tolerances(1e-12, 1e-14)),
        output_interval: 0.01,
        ..SimOptions::default()
    };
    let run = simulate(&p, &roads, &[0.0; 4], &opts).unwrap();
    let t = run.column("t", 0).unwrap();
    let zs = run.column("zs", 0).unwrap();
    let zu = run.column("zu", 0).unwrap();
    let mp = MultibodyParams::default();
    let start = multibody::consistent_state(0.0, 0.0, 0.0, 0.0);
    let tol = Tolerances { rtol: 1e-12, atol: 1e-14 };
    let reference =
        multibody::simulate(&mp, &multibody::paper_road, start, 0.0, 50.0, &PAPER_ROAD_BREAKPOINTS, &t, tol).unwrap();
    let mut dzs = 0f64;
    let mut dzu = 0f64;
    for (i, s) in reference.samples.iter().enumerate() {
        dzs = dzs.max((zs[i] - s.q[0]).abs());
        dzu = dzu.max((zu[i] - (s.q[2] - ZC0)).abs());
    }
    eprintln!("paper road, 0-50 s: max |dZs| = {dzs:.2e} m, max |dZu| = {dzu:.2e} m");
    assert!(dzs <= 1e-8 && dzu <= 1e-8, "{dzs} {dzu}");
    let peak = zs.iter().copied().fold(f64::MIN, f64::max);
    assert!((peak - 0.073159).abs() < 1e-5, "peak zs {peak}");
}

#[test]
fn energy_is_conserved_in_an_undamped_free_decay() {
    let p = exact::Params::<f64>::default().with_bs(0.0).with_bt(0.0);
    let roads = [road::parse("flat").unwrap()];
    let opts = SimOptions {
        t0: 0.0,
        t_end: 10.0,
        method: Method::Dopri5(Dopri5Options::with_tolerances(1e-13, 1e-15)),
        output_interval: 0.05,
        ..SimOptions::default()
    };
    let run = simulate(&p, &roads, &[0.03, -0.02, 0.2, -0.5], &opts).unwrap();
    let ke = run.column("kinetic_energy", 0).unwrap();
    let pe = run.column("potential_energy", 0).unwrap();
    let e0 = ke[0] + pe[0];
    let drift = ke.iter().zip(&pe).map(|(k, v)| ((k + v) - e0).abs() / e0).fold(0.0, f64::max);
    eprintln!("undamped free decay, 10 s: E0 = {e0:.6} J, max relative drift {drift:.2e}");
    assert!(drift <= 1e-9, "{drift}");
}

#[test]
fn motion_ratio_wheel_rate_and_instant_centre() {
    let p = exact::Params::<f64>::default();
    let idx = |name: &str| exact::OUTPUT_NAMES.iter().position(|n| *n == name).unwrap();
    let out = |zs: f64, zu: f64| exact::outputs(&p, 0.0, &[zs, zu], &[0.0; 2], &[0.0], &[0.0]).0;
    for &(zs, zu) in &[(0.0, 0.0), (0.0, 0.06), (0.01, -0.05)] {
        let o = out(zs, zu);
        let h = 1e-5;
        let (op, om) = (out(zs, zu + h), out(zs, zu - h));
        let fd_ratio = (op[idx("l")] - om[idx("l")]) / (2.0 * h);
        assert!(
            (o[idx("motion_ratio")] - fd_ratio).abs() < 1e-8,
            "motion ratio {} vs {fd_ratio}",
            o[idx("motion_ratio")]
        );
        let ks = 38404.0;
        let force = |o: &[f64]| ks * o[idx("l")] * o[idx("motion_ratio")];
        let fd_rate = (force(&op) - force(&om)) / (2.0 * h);
        assert!(
            (o[idx("wheel_rate")] - fd_rate).abs() < 1e-5 * fd_rate.abs(),
            "wheel rate {} vs {fd_rate}",
            o[idx("wheel_rate")]
        );
        // The wheel centre moves perpendicular to the line from the instant centre.
        let (y1, _) = pose(zs, zu + h);
        let (y0, _) = pose(zs, zu - h);
        let v = [(y1 - y0) / (2.0 * h), 1.0];
        let r = [o[idx("yc")] - o[idx("ic_y")], ZC0 + zu - o[idx("ic_z")]];
        let cos =
            (v[0] * r[0] + v[1] * r[1]) / ((v[0] * v[0] + v[1] * v[1]).sqrt() * (r[0] * r[0] + r[1] * r[1]).sqrt());
        assert!(cos.abs() < 1e-6, "C velocity not perpendicular to IC-C: cos = {cos}");
    }
}

/// The hardpoint-level declaration of Table I, as a user would write it without constraint equations.
const TABLE_ONE_BY_HARDPOINTS: &str = r#"
model table1;
geometry mcpherson(Q = (0, 0), P = (0.2490, -0.0608), C = (0.4279, 0.0388), T = (0.2179, 0.3782), M = (0.2049, 0.5249));
parameter ms: "kg" = 439.4;
parameter mu: "kg" = 42.3;
parameter ks: "N/m" = 38404;
parameter bs: "N*s/m" = 3593.4;
parameter kt: "N/m" = 310000;
parameter ktl: "N/m" = 190000;
parameter bt: "N*s/m" = 3100;
parameter R: "m" = 0.3;
parameter IC: "kg*m^2" = 1.0;
"#;

#[test]
fn a_hardpoint_declaration_of_table_one_is_the_exact_model() {
    let c = mechgen::codegen::compile_file(TABLE_ONE_BY_HARDPOINTS, "table1.mech").unwrap();
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let g = c.groupings_of(&params);
    let p = exact::Params::<f64>::default();
    let mut seed = 3u64;
    let mut next = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for _ in 0..50 {
        let s = [0.1 * next(), 0.1 * next(), next(), next(), 0.05 * next(), next()];
        let vals = c.eval(&params, &g, 0.0, &s[0..2], &s[2..4], &s[4..5], &s[5..6]);
        let get = |n: &str| vals.iter().find(|(k, _)| k == n).unwrap().1;
        let (qdd, _) = exact::rhs(&p, 0.0, &[s[0], s[1]], &[s[2], s[3]], &[s[4]], &[s[5]]);
        assert!((get("acc:zs") - qdd[0]).abs() <= 1e-12 * qdd[0].abs().max(1.0));
        assert!((get("acc:zu") - qdd[1]).abs() <= 1e-12 * qdd[1].abs().max(1.0));
    }
}

#[test]
fn the_variant_geometry_is_a_different_working_suspension() {
    use mechgen::models::mcpherson_variant as variant;
    let p = variant::Params::<f64>::default();
    let (qdd, status) = variant::rhs(&p, 0.0, &[0.0; 2], &[0.0; 2], &[0.0], &[0.0]);
    assert!(
        status.is_ok() && qdd[0].abs() < 1e-9 && qdd[1].abs() < 1e-9,
        "the design state is an equilibrium: {qdd:?}"
    );
    let idx = |name: &str| variant::OUTPUT_NAMES.iter().position(|n| *n == name).unwrap();
    let (v, _) = variant::outputs(&p, 0.0, &[0.0, 0.08], &[0.0; 2], &[0.0], &[0.0]);
    let (e, _) = exact::outputs(&exact::Params::<f64>::default(), 0.0, &[0.0, 0.08], &[0.0; 2], &[0.0], &[0.0]);
    let ie = |name: &str| exact::OUTPUT_NAMES.iter().position(|n| *n == name).unwrap();
    assert!((v[idx("beta")] - e[ie("beta")]).abs() > 1e-4, "another geometry, another camber curve");
    // The pose is still found over the whole travel: the status stays OK.
    for i in 0..=24 {
        let zu = -0.12 + 0.01 * i as f64;
        let (_, status) = variant::rhs(&p, 0.0, &[0.0, zu], &[0.0; 2], &[0.0], &[0.0]);
        assert!(status.is_ok(), "zu = {zu}: {status:?}");
    }
}

#[test]
fn warm_started_pose_gives_the_same_accelerations() {
    let p = exact::Params::<f64>::default();
    for &(zs, zu) in &[(0.0, 0.0), (0.02, -0.06), (-0.03, 0.08), (0.0, 0.11)] {
        let (qd, u, ud) = ([0.3, -0.7], [0.01], [0.2]);
        let (cold, s1) = exact::rhs(&p, 0.0, &[zs, zu], &qd, &u, &ud);
        let exact_pose = exact::solve_pose(&p, &[zs, zu]);
        // From the pose of a nearby state (a previous RK stage: 0.1 mm of travel away).
        let mut pose = exact::solve_pose(&p, &[zs + 5e-5, zu - 1e-4]);
        let (warm, s2) = exact::rhs_warm(&p, 0.0, &[zs, zu], &qd, &u, &ud, &mut pose);
        assert!(s1.is_ok() && s2.is_ok());
        for i in 0..2 {
            assert!((cold[i] - warm[i]).abs() <= 1e-12 * cold[i].abs().max(1.0), "{} vs {}", cold[i], warm[i]);
            assert!((pose[i] - exact_pose[i]).abs() <= 1e-14, "pose {i}");
        }
    }
    // A warm start from a pose far away is reported, not used.
    let mut far = [0.2, 1.2, 1.2f64.sin(), 1.2f64.cos()];
    let (_, status) = exact::rhs_warm(&p, 0.0, &[0.0, 0.05], &[0.0; 2], &[0.0], &[0.0], &mut far);
    assert!(!status.is_ok(), "{status:?}");
    // A guess whose sine and cosine are slightly off the unit circle: Newton's unknowns are the sine
    // and cosine themselves, with sin^2 + cos^2 = 1 among the equations, so it is pulled back.
    let cold = exact::solve_pose(&p, &[0.0, 0.05]);
    let mut inconsistent = cold;
    inconsistent[2] *= 1.001;
    let (_, status) = exact::rhs_warm(&p, 0.0, &[0.0, 0.05], &[0.0; 2], &[0.0], &[0.0], &mut inconsistent);
    assert!(status.is_ok(), "{status:?}");
    for i in 0..4 {
        assert!((inconsistent[i] - cold[i]).abs() <= 1e-15, "pose entry {i}: {} vs {}", inconsistent[i], cold[i]);
    }
}

#[test]
fn the_pose_carries_the_sine_and_cosine_of_its_angle() {
    // Sine and cosine are Newton unknowns and beta is their atan2: they must be sin and cos of the
    // returned angle to about an ulp, over the whole travel.
    let p = exact::Params::<f64>::default();
    assert_eq!(exact::DEPENDENT_NAMES, ["YC", "beta"]);
    for k in 0..=40 {
        let zu = -0.12 + 0.006 * k as f64;
        for zs in [-0.06, 0.0, 0.05] {
            let pose = exact::solve_pose(&p, &[zs, zu]);
            let beta = pose[1];
            assert!((pose[2] - beta.sin()).abs() <= 2.5e-16, "sin at zs={zs} zu={zu}: {} vs {}", pose[2], beta.sin());
            assert!((pose[3] - beta.cos()).abs() <= 2.5e-16, "cos at zs={zs} zu={zu}: {} vs {}", pose[3], beta.cos());
        }
    }
}

#[test]
fn the_cold_pose_is_converged_over_the_whole_fitted_travel() {
    // Two Newton steps from the fitted start must already be the pose: more steps change nothing
    // beyond rounding, for every |zu - zs| <= 0.2 m (the fit range) and any split between zs and zu.
    let p = exact::Params::<f64>::default();
    let mut worst = 0f64;
    for k in 0..=80 {
        let s = -0.2 + 0.005 * k as f64;
        for zs in [-0.08, -0.02, 0.0, 0.03, 0.07] {
            let q = [zs, zs + s];
            let pose = exact::solve_pose(&p, &q);
            let refined = exact::solve_pose_from(&p, &q, &exact::solve_pose_from(&p, &q, &pose));
            for i in 0..2 {
                worst = worst.max((pose[i] - refined[i]).abs());
            }
        }
    }
    assert!(worst <= 1e-15, "largest change from two more warm steps: {worst:e}");
}

#[test]
fn a_step_from_a_given_first_stage_is_the_same_step() {
    use mechgen_runtime::Model;
    use mechgen_runtime::models::QuarterCar;
    // The emitted override (exact model) and the trait's default (the linear quarter car): given the
    // accelerations at the start, the step is bit for bit the full step.
    fn check<M: Model<f64>>(model: &M) {
        let (t, dt) = (0.3, 1e-3);
        let (u, ud) = ([[0.01], [0.012], [0.013]], [[0.4], [0.41], [0.42]]);
        let (uu, udu) = ([&u[0][..], &u[1][..], &u[2][..]], [&ud[0][..], &ud[1][..], &ud[2][..]]);
        let (mut q1, mut qd1) = ([0.02, -0.03], [0.5, -0.8]);
        let (mut q2, mut qd2) = (q1, qd1);
        let mut a0 = [0.0; 2];
        assert!(model.accelerations(t, &q1, &qd1, uu[0], udu[0], &mut a0).is_ok());
        let s1 = model.step_rk4(t, dt, &mut q1, &mut qd1, uu, udu);
        let s2 = model.step_rk4_from(t, dt, &mut q2, &mut qd2, uu, udu, &a0);
        assert!(s1.is_ok() && s2.is_ok());
        assert_eq!((q1, qd1), (q2, qd2));
    }
    check(&exact::Params::<f64>::default());
    check(&QuarterCar::<f64>::default());
}

#[test]
fn accelerations_and_outputs_share_one_pose_and_change_nothing() {
    use mechgen_runtime::Model;
    let p = exact::Params::<f64>::default();
    let n_out = exact::OUTPUT_NAMES.len();
    for &(zs, zu) in &[(0.0, 0.0), (0.03, -0.07), (-0.05, 0.1)] {
        let (q, qd, u, ud) = ([zs, zu], [0.4, -0.9], [0.02], [0.3]);
        let (mut a1, mut o1) = ([0.0; 2], vec![0.0; n_out]);
        let s1 = p.accelerations(0.0, &q, &qd, &u, &ud, &mut a1).union(p.outputs(0.0, &q, &qd, &u, &ud, &mut o1));
        let (mut a2, mut o2) = ([0.0; 2], vec![0.0; n_out]);
        let s2 = p.accelerations_and_outputs(0.0, &q, &qd, &u, &ud, &mut a2, &mut o2);
        assert!(s1.is_ok() && s2.is_ok());
        assert_eq!((a1, &o1), (a2, &o2), "bit for bit at zs={zs} zu={zu}");
    }
}
