//! The shipped paper model: the generated solver against the printed Eq. (37)/(40) implemented by hand,
//! against the exact limits at Zs = 0 (docs/mcpherson.md#the-shipped-paper-model-in-closed-form), against the independent reference
//! states, and against the same declaration expanded inline by `mechgen::mechanism!`.

// Parallel arrays (generated, hand-derived, reference) are compared index by index.
#![allow(clippy::needless_range_loop)]

mod common;

use common::paper_hand::{self, PaperParams};
use common::reference_csv;
use mechgen::models::mcpherson_paper as paper;
use mechgen::runtime::Scalar;

// The same declaration as generated/models/mcpherson_paper.mech, through the macro door.
mechgen::mechanism! {
// BEGIN INLINE
    // The McPherson quarter-car of Hurel, Mandow & Garcia-Cerezo (IEEE AMC 2012), as printed: the
    // linearised kinematics of Eq. (3)-(11), the strut of Eq. (30)-(33), the tyre of Eq. (23), the
    // energies of Eq. (27)-(29) and the paper's simplification (products of velocities dropped).
    // Signs follow docs/mcpherson.md (#the-paper-model, Table I signs in #table-i-hardpoints).
    // With exact constants a' = L*YP0 + m*ZP0 = 0, so the printed formulas are 0/0 at Zs = 0; the
    // constraint solve cancels that removable singularity exactly (docs/mcpherson.md#the-shipped-paper-model-in-closed-form).

    /// McPherson suspension, paper model (Hurel et al. 2012, Eq. 3-40).
    model mcpherson_paper "mcpherson-paper";

    coordinates zs, zu;
    inputs zr;

    /// Sprung mass (quarter of the chassis).
    parameter ms: "kg" = 439.4;
    /// Unsprung mass (wheel assembly).
    parameter mu: "kg" = 42.3;
    /// Strut spring stiffness.
    parameter ks: "N/m" = 38404;
    /// Strut damping.
    parameter bs: "N*s/m" = 3593.4;
    /// Tyre vertical stiffness.
    parameter kt: "N/m" = 310000;
    /// Tyre lateral stiffness.
    parameter ktl: "N/m" = 190000;
    /// Tyre vertical damping.
    parameter bt: "N*s/m" = 3100;
    /// Wheel radius.
    parameter R: "m" = 0.3;
    /// Wheel-assembly moment of inertia about the wheel centre.
    parameter IC: "kg*m^2" = 1.0;

    // Table I (m), with the signs of docs/mcpherson.md#table-i-hardpoints. Q is the origin.
    constant YC0 = 0.4279;
    constant ZC0 = 0.0388;
    constant YN0 = 0.2341;
    constant ZN0 = 0.1803;
    constant YP0 = 0.2490;
    constant ZP0 = -0.0608;
    constant YT0 = 0.2179;
    constant ZT0 = 0.3782;
    constant YM0 = 0.2049;
    constant ZM0 = 0.5249;

    // Offsets of the wheel-assembly points from the wheel centre (section 2).
    constant a = YN0 - YC0;
    constant b = ZN0 - ZC0;
    constant c = YT0 - YC0;
    constant d = ZT0 - ZC0;
    constant e = YP0 - YC0;
    constant f = ZP0 - ZC0;
    // Control arm (section 3): n = L1^2, theta0 the arm angle; then L = ZP0 and m = -YP0 exactly.
    constant n = YP0^2 + ZP0^2;
    constant L1 = sqrt(n);
    constant theta0 = atan2(ZP0, YP0);
    constant L = L1*sin(theta0);
    constant m = -L1*cos(theta0);
    // Strut (section 6): k = 2 L1 L2 sin(angle PQM) = 2 |QP x QM|, L03 = |P0 M0| (resolutions A4, A8).
    constant k = 2*(YP0*ZM0 - ZP0*YM0);
    constant L03 = sqrt((YP0 - YM0)^2 + (ZP0 - ZM0)^2);

    // Eq. (3)-(11). theta_ccw is the solution of (9)-(11); the paper prints its opposite (A3).
    dependent YN, ZN, YT, ZT, YP, ZP, YC, beta, theta_ccw;
    constraint YN - YC - b*beta = a;                      // (3)
    constraint ZN + a*beta = ZN0 + zu;                    // (4)
    constraint YT - YC - d*beta = c;                      // (5)
    constraint ZT + c*beta = ZT0 + zu;                    // (6)
    constraint YP - YC - f*beta = e;                      // (7)
    constraint ZP + e*beta = ZP0 + zu;                    // (8)
    constraint YP0*YP + (ZP0 - 2*zs)*ZP = n - ZP0*zs;     // (9)
    constraint YP + L*theta_ccw = -m;                     // (10)
    constraint ZP + m*theta_ccw = L + zs;                 // (11)

    /// Control-arm rotation, clockwise positive (the paper's sign, Eq. 14 and 21).
    let theta = -theta_ccw;
    /// Eq. (31)-(32): the squared strut length by the cosine law.
    let B = L03^2 + k*theta;
    /// Eq. (30): strut deflection.
    let l = sqrt(B) - L03;
    /// Eq. (33): tyre vertical deflection.
    let Zt = zu - zr;
    /// Eq. (23): tyre lateral deflection.
    let Ytl = YC - R*beta - YC0;

    kinetic = 1/2*ms*zs_dot^2 + 1/2*mu*(YC_dot^2 + zu_dot^2) + 1/2*IC*beta_dot^2;   // (27)
    potential = 1/2*ks*l^2 + 1/2*kt*Zt^2 + 1/2*ktl*Ytl^2;                            // (28)
    dissipation = 1/2*bs*l_dot^2 + 1/2*bt*Zt_dot^2;                                  // (29)

    option drop_velocity_products;

    /// Lateral position of the wheel centre C.
    output yc: "m" = YC;
    /// Camber angle, positive when the top of the wheel moves outboard.
    output beta: "rad" = beta;
    /// Control-arm rotation, clockwise positive.
    output theta: "rad" = theta;
    /// Strut deflection.
    output l: "m" = l;
    /// Tyre lateral deflection.
    output ytl: "m" = Ytl;
// END INLINE
}

/// A small seeded generator, so the states are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    /// A magnitude in [lo, hi] with a random sign.
    fn signed(&mut self, lo: f64, hi: f64) -> f64 {
        let m = self.uniform(lo, hi);
        if self.next() < 0.5 { -m } else { m }
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

fn generated(zs: f64, zu: f64, zs_dot: f64, zu_dot: f64, zr: f64, zr_dot: f64) -> ([f64; 2], [f64; 5]) {
    let p = paper::Params::<f64>::default();
    let (qdd, status) = paper::rhs(&p, 0.0, &[zs, zu], &[zs_dot, zu_dot], &[zr], &[zr_dot]);
    assert!(status.is_ok(), "status {status:?} at {zs} {zu}");
    let (out, _) = paper::outputs(&p, 0.0, &[zs, zu], &[zs_dot, zu_dot], &[zr], &[zr_dot]);
    (qdd, out)
}

#[test]
fn generated_matches_hand_derived_eq_37_40() {
    let hand = PaperParams::default();
    let mut rng = Rng(2012);
    let mut worst = 0f64;
    for _ in 0..2000 {
        let zs = rng.signed(0.001, 0.08);
        let zu = rng.uniform(-0.08, 0.08);
        let (zs_dot, zu_dot) = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        let (zr, zr_dot) = (rng.uniform(-0.05, 0.05), rng.uniform(-1.0, 1.0));
        let (qdd, out) = generated(zs, zu, zs_dot, zu_dot, zr, zr_dot);
        let want = paper_hand::accelerations(&hand, zs, zu, zs_dot, zu_dot, zr, zr_dot);
        for i in 0..2 {
            let e = rel(qdd[i], want[i]);
            worst = worst.max(e);
            assert!(e <= 1e-9, "acceleration {i} at zs={zs} zu={zu}: generated {} vs Eq. 37/40 {}", qdd[i], want[i]);
        }
        let o = paper_hand::outputs(&hand, zs, zu);
        let want = [o.yc, o.beta, o.theta, o.l, o.ytl];
        for i in 0..5 {
            assert!(
                (out[i] - want[i]).abs() <= 1e-9 * want[i].abs().max(1e-3),
                "output {} at zs={zs}: {} vs {}",
                paper::OUTPUT_NAMES[i],
                out[i],
                want[i]
            );
        }
    }
    eprintln!("worst relative difference to Eq. 37/40 over 2000 states: {worst:.2e}");
}

#[test]
fn finite_at_zs_zero_and_equal_to_the_exact_limits() {
    let hand = PaperParams::default();
    let mut rng = Rng(8);
    for _ in 0..500 {
        let zu = rng.uniform(-0.08, 0.08);
        let (zs_dot, zu_dot) = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        let (zr, zr_dot) = (rng.uniform(-0.05, 0.05), rng.uniform(-1.0, 1.0));
        let (qdd, out) = generated(0.0, zu, zs_dot, zu_dot, zr, zr_dot);
        assert!(qdd.iter().chain(out.iter()).all(|v| v.is_finite()));
        let want = paper_hand::limit_accelerations(&hand, 0.0, zu, zs_dot, zu_dot, zr, zr_dot);
        for i in 0..2 {
            assert!(
                (qdd[i] - want[i]).abs() <= 1e-12 * want[i].abs().max(1.0),
                "acc {i}: {} vs limit {}",
                qdd[i],
                want[i]
            );
        }
        let o = paper_hand::limit_outputs(&hand, 0.0, zu);
        // theta = Zs/YP0 = 0 and beta = Zu/e exactly.
        assert_eq!(out[2], 0.0);
        assert!((out[1] - o.beta).abs() <= 1e-12 * o.beta.abs().max(1e-3));
        assert!((out[0] - o.yc).abs() <= 1e-12);
    }
    // The mass matrix is constant (docs/mcpherson.md#the-shipped-paper-model-in-closed-form).
    let p = paper::Params::<f64>::default();
    let m0 = paper::mass_matrix(&p, 0.0, &[0.0, 0.0], &[0.0; 2], &[0.0], &[0.0]);
    let m1 = paper::mass_matrix(&p, 0.0, &[0.05, -0.03], &[0.3; 2], &[0.01], &[0.0]);
    assert_eq!(m0, m1);
}

#[test]
fn matches_reference_states() {
    for row in reference_csv::rows_of("mcpherson-paper") {
        let [zs, zu, zs_dot, zu_dot, zr, zr_dot] = row.state;
        let (qdd, out) = generated(zs, zu, zs_dot, zu_dot, zr, zr_dot);
        for i in 0..2 {
            let (a, b) = (qdd[i], row.accelerations[i]);
            assert!(
                (a - b).abs() <= 1e-9 * b.abs() || (a - b).abs() <= 1e-12,
                "acc {i} at {:?}: {a} vs {b}",
                row.state
            );
        }
        for i in 0..5 {
            let (a, b) = (out[i], row.outputs[i]);
            assert!(
                (a - b).abs() <= 1e-9 * b.abs() || (a - b).abs() <= 1e-12,
                "{} at {:?}: {a} vs {b}",
                paper::OUTPUT_NAMES[i],
                row.state
            );
        }
    }
}

#[test]
fn inline_macro_is_the_checked_in_declaration() {
    // Same text: the macro body of this file and the .mech file are one declaration.
    let this = include_str!("paper_model.rs");
    let start = this.find("// BEGIN INLINE").unwrap();
    let end = this.find("// END INLINE").unwrap();
    let inline: proc_macro2::TokenStream = this[start..end].parse().unwrap();
    let file: proc_macro2::TokenStream = include_str!("../generated/models/mcpherson_paper.mech").parse().unwrap();
    assert_eq!(inline.to_string(), file.to_string());
    // Same behaviour, bit for bit, at random states, in f64 and in SIMD lanes.
    let a = paper::Params::<f64>::default();
    let b = mcpherson_paper::Params::<f64>::default();
    assert_eq!(a.groupings(), b.groupings());
    let mut rng = Rng(99);
    for _ in 0..200 {
        let q = [rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08)];
        let qd = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        let u = [rng.uniform(-0.05, 0.05)];
        let ud = [rng.uniform(-1.0, 1.0)];
        assert_eq!(paper::rhs(&a, 0.0, &q, &qd, &u, &ud), mcpherson_paper::rhs(&b, 0.0, &q, &qd, &u, &ud));
        assert_eq!(paper::outputs(&a, 0.0, &q, &qd, &u, &ud), mcpherson_paper::outputs(&b, 0.0, &q, &qd, &u, &ud));
    }
    let lanes = paper::Params::<wide::f64x4>::default();
    let q = [wide::f64x4::from([0.01, -0.02, 0.0, 0.05]), wide::f64x4::from([0.03, 0.0, -0.04, 0.02])];
    let zero = [wide::f64x4::splat(0.0); 2];
    let (qdd4, _) =
        paper::rhs(&lanes, wide::f64x4::splat(0.0), &q, &zero, &[wide::f64x4::splat(0.0)], &[wide::f64x4::splat(0.0)]);
    for lane in 0..4 {
        let (qdd1, _) = paper::rhs(&a, 0.0, &[q[0].lane(lane), q[1].lane(lane)], &[0.0; 2], &[0.0], &[0.0]);
        assert_eq!([qdd4[0].lane(lane), qdd4[1].lane(lane)], qdd1);
    }
}

#[test]
fn the_interpreter_agrees_with_the_generated_solver() {
    let text = include_str!("../generated/models/mcpherson_paper.mech");
    let c = mechgen::codegen::compile_file(text, "mcpherson_paper.mech").unwrap();
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let g = c.groupings_of(&params);
    let mut rng = Rng(5);
    for _ in 0..200 {
        let s = [
            rng.uniform(-0.08, 0.08),
            rng.uniform(-0.08, 0.08),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-0.05, 0.05),
            rng.uniform(-1.0, 1.0),
        ];
        let vals = c.eval(&params, &g, 0.0, &s[0..2], &s[2..4], &s[4..5], &s[5..6]);
        let get = |n: &str| vals.iter().find(|(k, _)| k == n).unwrap().1;
        let (qdd, out) = generated(s[0], s[1], s[2], s[3], s[4], s[5]);
        assert!(rel(get("acc:zs"), qdd[0]) <= 1e-12 && rel(get("acc:zu"), qdd[1]) <= 1e-12);
        for (i, name) in paper::OUTPUT_NAMES.iter().enumerate() {
            assert!((get(&format!("out:{name}")) - out[i]).abs() <= 1e-12 * out[i].abs().max(1e-3));
        }
    }
}
