//! Checks the two hand-written references (`common::paper_hand`, `common::multibody`) against
//! `tests/data/reference_states.csv`, against each other's exact limits, and against physics
//! (energy balance, constraint residuals, a full paper-road run).
//!
//! Run with `--nocapture` to see the measured errors.

mod common;

use common::multibody::{self as mb, BodyState, MultibodyParams, Tolerances};
use common::paper_hand::{self as ph, PaperParams};
use common::reference_csv::{self, ReferenceRow};

/// The agreement expected from a correct implementation (docs/mcpherson.md#verification).
const REL_TOL: f64 = 1e-9;
const ABS_TOL: f64 = 1e-12;

const OUTPUT_NAMES: [&str; 5] = ["yc", "beta", "theta", "l", "ytl"];
const ACCEL_NAMES: [&str; 2] = ["zs_ddot", "zu_ddot"];

/// The largest error seen so far, as a relative error and as a fraction of the allowed tolerance.
#[derive(Default)]
struct Worst {
    relative: f64,
    of_tolerance: f64,
}

impl Worst {
    /// Asserts `got` matches `want` to `REL_TOL` relative or `ABS_TOL` absolute, and records it.
    fn check(&mut self, got: f64, want: f64, what: &str) {
        let err = (got - want).abs();
        let allowed = (REL_TOL * want.abs()).max(ABS_TOL);
        assert!(err <= allowed, "{what}: got {got:e}, want {want:e}, error {err:e} > {allowed:e}");
        if want.abs() > 1e-6 {
            self.relative = self.relative.max(err / want.abs());
        }
        self.of_tolerance = self.of_tolerance.max(err / allowed);
    }
}

fn check_row(worst: &mut Worst, row: &ReferenceRow, acc: [f64; 2], out: [f64; 5], label: &str) {
    for i in 0..2 {
        let what = format!("{label} {} at {:?}", ACCEL_NAMES[i], row.state);
        worst.check(acc[i], row.accelerations[i], &what);
    }
    for i in 0..5 {
        let what = format!("{label} {} at {:?}", OUTPUT_NAMES[i], row.state);
        worst.check(out[i], row.outputs[i], &what);
    }
}

fn paper_rows() -> Vec<ReferenceRow> {
    let rows = reference_csv::rows_of("mcpherson-paper");
    assert_eq!(rows.len(), 6, "six mcpherson-paper states");
    rows
}

#[test]
fn printed_paper_formulas_match_the_reference_rows_away_from_zs_zero() {
    let p = PaperParams::default();
    let mut worst = Worst::default();
    let mut checked = 0;
    for row in paper_rows().iter().filter(|r| r.state[0] != 0.0) {
        let [zs, zu, zs_dot, zu_dot, zr, zr_dot] = row.state;
        let acc = ph::accelerations(&p, zs, zu, zs_dot, zu_dot, zr, zr_dot);
        let out = ph::outputs(&p, zs, zu).as_array();
        check_row(&mut worst, row, acc, out, "printed (37)/(40)");
        checked += 1;
    }
    assert_eq!(checked, 4, "four paper states have Zs != 0");
    println!(
        "printed paper model vs CSV: max relative error {:.2e}, max error / tolerance {:.2e}",
        worst.relative, worst.of_tolerance
    );
}

#[test]
fn paper_limit_formulas_match_every_reference_row() {
    let p = PaperParams::default();
    let mut worst = Worst::default();
    let rows = paper_rows();
    assert!(rows.iter().any(|r| r.state[0] == 0.0), "the CSV covers Zs = 0");
    for row in &rows {
        let [zs, zu, zs_dot, zu_dot, zr, zr_dot] = row.state;
        let acc = ph::limit_accelerations(&p, zs, zu, zs_dot, zu_dot, zr, zr_dot);
        let out = ph::limit_outputs(&p, zs, zu).as_array();
        check_row(&mut worst, row, acc, out, "exact limit");
    }
    println!(
        "paper limit formulas vs CSV: max relative error {:.2e}, max error / tolerance {:.2e}",
        worst.relative, worst.of_tolerance
    );
}

/// The relative deviation of the printed formulas from the limit at one state, worst component.
fn printed_vs_limit(p: &PaperParams, state: [f64; 6]) -> (f64, f64) {
    let [zs, zu, zs_dot, zu_dot, zr, zr_dot] = state;
    let printed = ph::accelerations(p, zs, zu, zs_dot, zu_dot, zr, zr_dot);
    let limit = ph::limit_accelerations(p, zs, zu, zs_dot, zu_dot, zr, zr_dot);
    let acc = (0..2).map(|i| (printed[i] - limit[i]).abs() / limit[i].abs()).fold(0.0, f64::max);
    let printed = ph::outputs(p, zs, zu).as_array();
    let limit = ph::limit_outputs(p, zs, zu).as_array();
    let out = (0..5).map(|i| (printed[i] - limit[i]).abs() / limit[i].abs().max(1e-3)).fold(0.0, f64::max);
    (acc, out)
}

#[test]
fn paper_limit_formulas_agree_with_the_printed_ones_while_those_are_well_conditioned() {
    let p = PaperParams::default();
    // The CSV's second state with Zs moved off zero, on both sides.
    let base = [0.0, 0.03, 0.2, -0.4, 0.01, 0.5];
    println!("printed vs limit, relative deviation (accelerations, outputs):");
    for exponent in 1..=10 {
        for sign in [1.0, -1.0] {
            let zs = sign * 10f64.powi(-exponent);
            let mut state = base;
            state[0] = zs;
            let (acc, out) = printed_vs_limit(&p, state);
            println!("  zs = {zs:+.0e}: {acc:.2e}, {out:.2e}");
            // The printed formulas divide rounding residues of a', j', k', ... (about 1e-18) by
            // S^2 = (2 YP0 Zs)^2, so their error grows like 1/Zs^2; |Zs| >= 1e-3 keeps it < 1e-10.
            if exponent <= 3 {
                assert!(acc <= REL_TOL, "zs = {zs:e}: accelerations differ by {acc:e}");
                assert!(out <= REL_TOL, "zs = {zs:e}: outputs differ by {out:e}");
            }
        }
    }

    // docs/mcpherson.md#cancelling-the-removable-singularity: near and at Zs = 0 the printed formulas are unusable.
    let mut near = base;
    near[0] = 1e-9;
    let (acc, _) = printed_vs_limit(&p, near);
    assert!(acc > 1.0, "at Zs = 1e-9 the printed Zs'' is off by a factor > 2, got {acc:e}");
    let [_, zu, zs_dot, zu_dot, zr, zr_dot] = base;
    let at_zero = ph::accelerations(&p, 0.0, zu, zs_dot, zu_dot, zr, zr_dot);
    assert!(at_zero.iter().all(|a| a.is_nan()), "B < 0 at Zs = 0: {at_zero:?}");
    assert!(ph::outputs(&p, 0.0, zu).l.is_nan());
}

#[test]
fn paper_constants_satisfy_the_identities_of_equations_md() {
    let p = PaperParams::default();
    let k = ph::PaperConstants::new(p.r);
    // Section 8: with L = ZP0 and m = -YP0 these vanish exactly; in floating point they are
    // rounding residues.
    for (name, value) in [
        ("a'", k.ap),
        ("d'", k.dp),
        ("h'", k.hp),
        ("j'", k.jp),
        ("k'", k.kp),
        ("l'", k.lp),
        ("m'", k.mp),
        ("o'", k.op),
        ("p'", k.pp),
        ("q'", k.qp),
        ("t'", k.tp),
    ] {
        assert!(value.abs() < 1e-16, "{name} = {value:e}");
    }
    assert!((k.big_l - ph::table1::ZP0).abs() < 1e-16);
    assert!((k.m + ph::table1::YP0).abs() < 1e-16);
    // Section 6: k = 2 L1 L2 sin(angle PQM) = 0.28632, L03 = |P0 M0| = 0.58736.
    assert!((k.k - 0.28632).abs() < 5e-6, "k = {}", k.k);
    assert!((k.l03 - 0.58736).abs() < 5e-6, "L03 = {}", k.l03);
    let (yp0, zp0) = (ph::table1::YP0, ph::table1::ZP0);
    let (ym0, zm0) = (ph::table1::YM0, ph::table1::ZM0);
    assert!((k.k - 2.0 * (yp0 * zm0 - zp0 * ym0)).abs() < 1e-15);
    // Camber rate 1/e = -5.590 rad/m.
    assert!((1.0 / k.e + 5.590).abs() < 5e-4);
}

#[test]
fn printed_regrouping_and_derivatives_are_consistent() {
    let p = PaperParams::default();
    let k = ph::PaperConstants::new(p.r);
    let (e, f) = (k.e, k.f);
    for (zs, zu) in [(0.03, -0.02), (-0.04, 0.05), (0.045, 0.0)] {
        let out = ph::outputs(&p, zs, zu);
        // (12)-(14) against (15), (18), (21).
        let (yc, beta, theta) = ph::closed_form_12_14(zs, zu);
        assert!((yc - out.yc).abs() < 1e-13, "(12) vs (15)");
        assert!((beta - out.beta).abs() < 1e-13, "(13) vs (18)");
        assert!((theta - out.theta).abs() < 1e-13, "(14) vs (21)");
        // (23): Ytl = YC - R beta - YC0 against (24).
        let ytl = out.yc - p.r * out.beta - ph::table1::YC0;
        assert!((ytl - out.ytl).abs() < 1e-13, "(23) vs (24)");

        // The partial derivatives of (16), (19), (22), (25), (26) by central differences.
        let h = 1e-6;
        let (up, dn) = (ph::outputs(&p, zs + h, zu), ph::outputs(&p, zs - h, zu));
        let d = |a: f64, b: f64| (a - b) / (2.0 * h);
        let s = k.ap + k.bp * zs;
        let a = (k.jp + 2.0 * k.ap * k.fp * zs + k.bp * k.fp * zs * zs) / (s * s);
        let c = k.qp + 4.0 * k.ap * zs + 2.0 * k.bp * zs * zs;
        let big_f = k.mp + 2.0 * k.ap * k.fp * zs + k.bp * k.fp * zs * zs;
        assert!((d(up.yc, dn.yc) - a).abs() < 1e-8, "(16): A = dYC/dZs");
        assert!((d(up.beta, dn.beta) + k.kp / (e * s * s)).abs() < 1e-8, "(19)");
        assert!((d(up.theta, dn.theta) - c / (s * s)).abs() < 1e-8, "(22)");
        assert!((d(up.ytl, dn.ytl) - big_f / (s * s)).abs() < 1e-8, "(25)");
        let (up, dn) = (ph::outputs(&p, zs, zu + h), ph::outputs(&p, zs, zu - h));
        assert!((d(up.yc, dn.yc) + f / e).abs() < 1e-8, "(16): dYC/dZu");
        assert!((d(up.beta, dn.beta) - 1.0 / e).abs() < 1e-8, "(19): dbeta/dZu");
        assert!((d(up.ytl, dn.ytl) + (f + p.r) / e).abs() < 1e-8, "(26)");
    }
}

#[test]
fn multibody_reference_matches_the_exact_model_rows() {
    let p = MultibodyParams::default();
    let rows = reference_csv::rows_of("mcpherson-exact");
    assert_eq!(rows.len(), 6, "six mcpherson-exact states");
    let mut worst = Worst::default();
    for row in &rows {
        let [zs, zu, zs_dot, zu_dot, zr, zr_dot] = row.state;
        let acc = mb::accelerations(&p, zs, zu, zs_dot, zu_dot, zr, zr_dot);
        let out = mb::outputs(&p, zs, zu).as_array();
        check_row(&mut worst, row, acc, out, "multibody DAE");
    }
    println!(
        "multibody DAE vs CSV: max relative error {:.2e}, max error / tolerance {:.2e}",
        worst.relative, worst.of_tolerance
    );
}

#[test]
fn multibody_jacobian_and_bias_match_finite_differences() {
    let s = BodyState { q: [0.02, 0.431, 0.07, -0.03], v: [0.4, -0.3, 0.9, 1.7] };
    let acc = [1.5, -2.0, 30.0, 12.0];
    let g = mb::constraint_jacobian(&s.q);
    let h = 1e-6;
    for j in 0..4 {
        let (mut up, mut dn) = (s.q, s.q);
        up[j] += h;
        dn[j] -= h;
        let (pu, pd) = (mb::constraints(&up), mb::constraints(&dn));
        for i in 0..2 {
            let fd = (pu[i] - pd[i]) / (2.0 * h);
            assert!((fd - g[i][j]).abs() < 1e-8, "G[{i}][{j}] = {}, fd {fd}", g[i][j]);
        }
    }
    // Phi'' along q(t) = q + v t + acc t^2/2 equals G acc + gamma.
    let path = |t: f64| -> [f64; 2] {
        let q: [f64; 4] = std::array::from_fn(|i| s.q[i] + s.v[i] * t + 0.5 * acc[i] * t * t);
        mb::constraints(&q)
    };
    let second = |h: f64, i: usize| (path(h)[i] - 2.0 * path(0.0)[i] + path(-h)[i]) / (h * h);
    let gamma = mb::constraint_bias(&s);
    for i in 0..2 {
        // Richardson extrapolation removes the O(h^2) truncation error of the second difference.
        let h = 1e-3;
        let fd = (4.0 * second(h / 2.0, i) - second(h, i)) / 3.0;
        let exact: f64 = g[i].iter().zip(&acc).map(|(a, b)| a * b).sum::<f64>() + gamma[i];
        assert!((fd - exact).abs() < 1e-8 * exact.abs().max(1.0), "Phi''[{i}]: {fd} vs {exact}");
    }
}

#[test]
fn pose_solver_satisfies_the_constraints_to_rounding() {
    let mut worst: f64 = 0.0;
    for i in 0..=240 {
        let relative = -0.12 + 0.001 * f64::from(i);
        for zs in [-0.05, 0.0, 0.037] {
            let zu = zs + relative;
            let (y, beta) = mb::pose(zs, zu);
            let q = [zs, y, mb::ZC0 + zu, beta];
            let r = mb::constraints(&q);
            worst = worst.max(r[0].abs()).max(r[1].abs());
            // The pose depends on Zu - Zs only: a vertical translation of the whole suspension.
            let (y0, beta0) = mb::pose(0.0, relative);
            assert!((y - y0).abs() < 1e-14 && (beta - beta0).abs() < 1e-14);
        }
    }
    println!("pose solver: max constraint residual {worst:.2e} over Zu - Zs in [-0.12, 0.12]");
    assert!(worst <= 1e-12, "residual {worst:e}");
}

#[test]
fn dop853_tableau_satisfies_its_order_conditions() {
    let mb::Tableau { c, a, b, e3, e5 } = mb::dop853_tableau();
    for i in 1..16 {
        assert_eq!(a[i].len(), i);
        let row: f64 = a[i].iter().sum();
        assert!((row - c[i]).abs() < 1e-14, "row {i}: {row} vs c = {}", c[i]);
    }
    // Quadrature conditions of order 8: sum b_i c_i^(q-1) = 1/q.
    for q in 1..=8 {
        let s: f64 = b.iter().zip(&c).map(|(bi, ci)| bi * ci.powi(q - 1)).sum();
        assert!((s - 1.0 / f64::from(q)).abs() < 1e-14, "order {q}: {s}");
    }
    // Both error estimators are differences of consistent weights.
    assert!(e3.iter().sum::<f64>().abs() < 1e-14);
    assert!(e5.iter().sum::<f64>().abs() < 1e-14);
}

#[test]
fn integrator_is_accurate_and_stops_at_breakpoints() {
    // Harmonic oscillator, with dense output at off-step times.
    let mut f = |_: f64, y: &[f64; 2]| [y[1], -y[0]];
    let samples: Vec<f64> = (0..=200).map(|i| 0.1 * f64::from(i) + 0.0137).collect();
    let tol = Tolerances { rtol: 1e-12, atol: 1e-12 };
    let run = mb::integrate(&mut f, 0.0, [1.0, 0.0], 20.1, &[], &samples, tol).unwrap();
    let mut worst: f64 = 0.0;
    for (t, y) in samples.iter().zip(&run.samples) {
        worst = worst.max((y[0] - t.cos()).abs()).max((y[1] + t.sin()).abs());
    }
    assert!(worst < 1e-10, "oscillator error {worst:e}");
    assert!((run.y_end[0] - 20.1f64.cos()).abs() < 1e-10);

    // y' = |t - 1|: integrated exactly (to rounding) only if a step ends at the kink.
    let mut kink = |t: f64, _: &[f64; 1]| [(t - 1.0).abs()];
    let run = mb::integrate(&mut kink, 0.0, [0.0], 2.0, &[1.0], &[1.0, 1.5], tol).unwrap();
    assert!((run.y_end[0] - 1.0).abs() < 1e-14, "{}", run.y_end[0]);
    assert!((run.samples[0][0] - 0.5).abs() < 1e-14);
    assert!((run.samples[1][0] - 0.625).abs() < 1e-14);
}

#[test]
fn multibody_energy_is_conserved_without_damping() {
    let p = MultibodyParams { bs: 0.0, bt: 0.0, ..MultibodyParams::default() };
    let start = mb::consistent_state(0.03, -0.02, 0.2, -0.5);
    let e0 = mb::energy(&p, &start, 0.0);
    let samples: Vec<f64> = (0..=200).map(|i| 0.05 * f64::from(i)).collect();
    let tol = Tolerances { rtol: 1e-12, atol: 1e-12 };
    let run = mb::simulate(&p, &|_| (0.0, 0.0), start, 0.0, 10.0, &[], &samples, tol).unwrap();
    let mut drift: f64 = 0.0;
    let mut residual: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for s in run.samples.iter().chain([&run.end]) {
        drift = drift.max((mb::energy(&p, s, 0.0) - e0).abs() / e0);
        let r = mb::constraints(&s.q);
        residual = residual.max(r[0].abs()).max(r[1].abs());
        moved = moved.max((s.q[mb::ZS] - start.q[mb::ZS]).abs());
    }
    println!(
        "undamped free decay, 10 s: T + V = {e0:.6} J, relative drift {drift:.2e}, \
         constraint residual {residual:.2e}, {:?}",
        run.stats
    );
    assert!(moved > 0.01, "the chassis oscillates");
    assert!(drift <= 1e-9, "energy drift {drift:e}");
    assert!(residual <= 1e-12, "constraint drift {residual:e}");
}

#[test]
fn paper_road_is_the_pair_of_adams_steps() {
    for (t, want) in [(0.0, 0.0), (15.005, 0.025), (20.0, 0.05), (35.005, 0.025), (45.0, 0.0)] {
        // 15.005 - 15 is not exactly 0.005 in binary, hence 1e-12 rather than rounding level.
        assert!((mb::paper_road(t).0 - want).abs() < 1e-12, "Zr({t})");
    }
    // The analytic Zr' against central differences, inside both ramps.
    for t in [15.002, 15.007, 35.001, 35.009] {
        let h = 1e-7;
        let fd = (mb::paper_road(t + h).0 - mb::paper_road(t - h).0) / (2.0 * h);
        assert!((fd - mb::paper_road(t).1).abs() < 1e-5, "Zr'({t})");
    }
    // The peak slope of a 50 mm rise in 10 ms is 1.5 * 0.05 / 0.01 = 7.5 m/s (up to the binary
    // rounding of the 10 ms ramp length next to 35 s).
    assert!((mb::paper_road(15.005).1 - 7.5).abs() < 1e-10);
    assert!((mb::paper_road(35.005).1 + 7.5).abs() < 1e-10);
}

fn paper_road_run(tol: f64, samples: &[f64]) -> mb::Trajectory {
    let p = MultibodyParams::default();
    let start = mb::consistent_state(0.0, 0.0, 0.0, 0.0);
    let tol = Tolerances { rtol: tol, atol: tol };
    let breakpoints = mb::PAPER_ROAD_BREAKPOINTS;
    mb::simulate(&p, &mb::paper_road, start, 0.0, 50.0, &breakpoints, samples, tol)
        .expect("the paper-road run completes")
}

#[test]
fn multibody_runs_the_paper_road() {
    let samples: Vec<f64> = (0..=50_000).map(|i| 1e-3 * f64::from(i)).collect();
    let clock = std::time::Instant::now();
    let run = paper_road_run(1e-12, &samples);
    let elapsed = clock.elapsed();
    let zs: Vec<f64> = run.samples.iter().map(|s| s.q[mb::ZS]).collect();
    let (i_max, &peak) = zs.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap();
    let (i_min, &trough) = zs.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).unwrap();
    let residual = run
        .samples
        .iter()
        .map(|s| mb::constraints(&s.q).map(f64::abs).into_iter().fold(0.0, f64::max))
        .fold(0.0, f64::max);
    println!(
        "paper road 0-50 s: peak Zs {peak:.6} m at {:.3} s, min Zs {trough:.6} m at {:.3} s, \
         constraint residual {residual:.2e}, {:?}, {elapsed:?}",
        samples[i_max], samples[i_min], run.stats
    );

    // Bump of 50 mm at 15 s: the underdamped chassis overshoots it once, soon after.
    assert!(peak > 0.06 && peak < 0.085, "peak Zs {peak}");
    assert!(samples[i_max] > 15.0 && samples[i_max] < 16.0);
    // Pothole at 35 s: the chassis drops below the road's base level.
    assert!(trough < -0.01 && trough > -0.05, "min Zs {trough}");
    assert!(samples[i_min] > 35.0 && samples[i_min] < 36.0);
    // Without gravity the design pose, translated by Zr, is the equilibrium on each plateau.
    assert!((zs[14_999]).abs() < 1e-15, "at rest before the bump");
    assert!((zs[34_990] - 0.05).abs() < 1e-9, "settled on the bump");
    assert!(run.end.q[mb::ZS].abs() < 1e-9, "settled after the pothole");
    assert!(residual < 1e-12, "constraint residual {residual:e}");

    // A looser tolerance gives the same peak: the tight run is converged.
    let loose = paper_road_run(1e-9, &samples[i_max..=i_max]);
    let dz = (loose.samples[0].q[mb::ZS] - peak).abs();
    assert!(dz < 1e-9, "peak moves by {dz:e} between tolerances 1e-9 and 1e-12");
}
