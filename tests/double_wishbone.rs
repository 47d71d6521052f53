//! A planar double-wishbone (short-long arm) quarter car, declared with the conventions of the exact
//! McPherson model and a certified pose solve over `|zu - zs| <= 0.12 m`, against the independent
//! absolute-coordinate formulation of tests/common/wishbone.rs (hardpoints and their reasoning there):
//! accelerations, pose and kinematic outputs over the whole travel, the domain status, and the
//! interpreter.

#[path = "common/wishbone.rs"]
mod reference;

use mechgen::runtime::Status;

/// The declaration, as a `.mech` file would hold it; the `mechanism!` call below is the same text.
const DOUBLE_WISHBONE: &str = r#"
/// Double-wishbone (short-long arm) front suspension, planar quarter car (tests/common/wishbone.rs).
model double_wishbone;

coordinates zs, zu;
inputs zr;
domain zu - zs in -0.12..0.12;

/// Sprung mass (quarter of the chassis).
parameter ms: "kg" = 439.4;
/// Unsprung mass (wheel assembly).
parameter mu: "kg" = 42.3;
/// Coil-over spring stiffness.
parameter ks: "N/m" = 38000;
/// Coil-over damping.
parameter bs: "N*s/m" = 3000;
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

// Hardpoints (m) in the frame of docs/mcpherson.md, the origin at the lower-arm inner pivot A. A, D
// and K move with the chassis; B, E and C with the wheel assembly.
constant YC0 = 0.46;
constant ZC0 = 0.10;
constant YB0 = 0.375;
constant ZB0 = -0.035;
constant YD0 = 0.056;
constant ZD0 = 0.248;
constant YE0 = 0.325;
constant ZE0 = 0.265;
constant YK0 = 0.24;
constant ZK0 = 0.47;
// The spring seat S on the lower arm, as a fraction of the way from A to B; the vehicle centreline.
constant seat = 0.7;
constant YCL = -0.31;

// Body-fixed offsets of the ball joints from the wheel centre, the arm lengths, the free spring length.
constant BY = YB0 - YC0;
constant BZ = ZB0 - ZC0;
constant EY = YE0 - YC0;
constant EZ = ZE0 - ZC0;
constant LAB2 = YB0^2 + ZB0^2;
constant LDE2 = (YE0 - YD0)^2 + (ZE0 - ZD0)^2;
constant LKS = sqrt((YK0 - seat*YB0)^2 + (ZK0 - seat*ZB0)^2);

/// The pose of the wheel assembly: wheel-centre lateral position and camber.
dependent YC = YC0, beta = 0;

// Body points: X = C + Rot(beta) (X0 - C0), Rot(b) = [[cos b, sin b], [-sin b, cos b]].
let ZC = ZC0 + zu;
let YB = YC + cos(beta)*BY + sin(beta)*BZ;
let ZB = ZC - sin(beta)*BY + cos(beta)*BZ;
let YE = YC + cos(beta)*EY + sin(beta)*EZ;
let ZE = ZC - sin(beta)*EY + cos(beta)*EZ;

constraint YB^2 + (ZB - zs)^2 = LAB2;                  // the lower arm A-B
constraint (YE - YD0)^2 + (ZE - ZD0 - zs)^2 = LDE2;    // the upper arm D-E

/// Coil-over deflection |K - S| - |K0 - S0|, S = A + seat (B - A).
let l = sqrt((YK0 - seat*YB)^2 + (ZK0 - seat*(ZB - zs))^2) - LKS;
/// Tyre vertical deflection.
let Zt = zu - zr;
/// Tyre lateral deflection at the lowest point of the wheel disc.
let Ytl = YC - R*sin(beta) - YC0;

// Roll centre: the arm lines A-B and D-E meet at the instant centre, (t_ic uY, zs W + t_ic uZ)/W in
// homogeneous coordinates (so parallel arms need no special case); the line from the contact point
// through it crosses the centreline at the roll centre.
let uY = YB;
let uZ = ZB - zs;
let wY = YE - YD0;
let wZ = ZE - ZD0 - zs;
let arms_cross = uY*wZ - uZ*wY;
let t_ic = YD0*wZ - ZD0*wY;
let YCP = YC - R*sin(beta);
let ZCP = ZC - R*cos(beta);

kinetic = 1/2*ms*zs_dot^2 + 1/2*mu*(YC_dot^2 + zu_dot^2) + 1/2*IC*beta_dot^2;
potential = 1/2*ks*l^2 + 1/2*kt*Zt^2 + 1/2*ktl*Ytl^2;
dissipation = 1/2*bs*l_dot^2 + 1/2*bt*Zt_dot^2;

/// Camber angle, positive when the top of the wheel moves outboard.
output beta = beta;
/// Track change at the contact point (one wheel), positive outboard.
output ytl = Ytl;
/// Lateral shift of the wheel centre from its design position.
output yc_shift = YC - YC0;
/// Roll-centre height above the contact point.
output rc_height = (zs*arms_cross + t_ic*uZ - ZCP*arms_cross)*(YCL - YCP)/(t_ic*uY - YCP*arms_cross);
/// Coil-over deflection.
output l = l;
/// Motion ratio dl/dzu (chassis fixed).
output motion_ratio = d(l, zu);
/// Wheel rate of the coil-over spring, d^2(1/2 ks l^2)/dzu^2 (chassis fixed).
output wheel_rate = d(ks*l*d(l, zu), zu);
"#;

mechgen::mechanism! {
// BEGIN double_wishbone
/// Double-wishbone (short-long arm) front suspension, planar quarter car (tests/common/wishbone.rs).
model double_wishbone;

coordinates zs, zu;
inputs zr;
domain zu - zs in -0.12..0.12;

/// Sprung mass (quarter of the chassis).
parameter ms: "kg" = 439.4;
/// Unsprung mass (wheel assembly).
parameter mu: "kg" = 42.3;
/// Coil-over spring stiffness.
parameter ks: "N/m" = 38000;
/// Coil-over damping.
parameter bs: "N*s/m" = 3000;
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

// Hardpoints (m) in the frame of docs/mcpherson.md, the origin at the lower-arm inner pivot A. A, D
// and K move with the chassis; B, E and C with the wheel assembly.
constant YC0 = 0.46;
constant ZC0 = 0.10;
constant YB0 = 0.375;
constant ZB0 = -0.035;
constant YD0 = 0.056;
constant ZD0 = 0.248;
constant YE0 = 0.325;
constant ZE0 = 0.265;
constant YK0 = 0.24;
constant ZK0 = 0.47;
// The spring seat S on the lower arm, as a fraction of the way from A to B; the vehicle centreline.
constant seat = 0.7;
constant YCL = -0.31;

// Body-fixed offsets of the ball joints from the wheel centre, the arm lengths, the free spring length.
constant BY = YB0 - YC0;
constant BZ = ZB0 - ZC0;
constant EY = YE0 - YC0;
constant EZ = ZE0 - ZC0;
constant LAB2 = YB0^2 + ZB0^2;
constant LDE2 = (YE0 - YD0)^2 + (ZE0 - ZD0)^2;
constant LKS = sqrt((YK0 - seat*YB0)^2 + (ZK0 - seat*ZB0)^2);

/// The pose of the wheel assembly: wheel-centre lateral position and camber.
dependent YC = YC0, beta = 0;

// Body points: X = C + Rot(beta) (X0 - C0), Rot(b) = [[cos b, sin b], [-sin b, cos b]].
let ZC = ZC0 + zu;
let YB = YC + cos(beta)*BY + sin(beta)*BZ;
let ZB = ZC - sin(beta)*BY + cos(beta)*BZ;
let YE = YC + cos(beta)*EY + sin(beta)*EZ;
let ZE = ZC - sin(beta)*EY + cos(beta)*EZ;

constraint YB^2 + (ZB - zs)^2 = LAB2;                  // the lower arm A-B
constraint (YE - YD0)^2 + (ZE - ZD0 - zs)^2 = LDE2;    // the upper arm D-E

/// Coil-over deflection |K - S| - |K0 - S0|, S = A + seat (B - A).
let l = sqrt((YK0 - seat*YB)^2 + (ZK0 - seat*(ZB - zs))^2) - LKS;
/// Tyre vertical deflection.
let Zt = zu - zr;
/// Tyre lateral deflection at the lowest point of the wheel disc.
let Ytl = YC - R*sin(beta) - YC0;

// Roll centre: the arm lines A-B and D-E meet at the instant centre, (t_ic uY, zs W + t_ic uZ)/W in
// homogeneous coordinates (so parallel arms need no special case); the line from the contact point
// through it crosses the centreline at the roll centre.
let uY = YB;
let uZ = ZB - zs;
let wY = YE - YD0;
let wZ = ZE - ZD0 - zs;
let arms_cross = uY*wZ - uZ*wY;
let t_ic = YD0*wZ - ZD0*wY;
let YCP = YC - R*sin(beta);
let ZCP = ZC - R*cos(beta);

kinetic = 1/2*ms*zs_dot^2 + 1/2*mu*(YC_dot^2 + zu_dot^2) + 1/2*IC*beta_dot^2;
potential = 1/2*ks*l^2 + 1/2*kt*Zt^2 + 1/2*ktl*Ytl^2;
dissipation = 1/2*bs*l_dot^2 + 1/2*bt*Zt_dot^2;

/// Camber angle, positive when the top of the wheel moves outboard.
output beta = beta;
/// Track change at the contact point (one wheel), positive outboard.
output ytl = Ytl;
/// Lateral shift of the wheel centre from its design position.
output yc_shift = YC - YC0;
/// Roll-centre height above the contact point.
output rc_height = (zs*arms_cross + t_ic*uZ - ZCP*arms_cross)*(YCL - YCP)/(t_ic*uY - YCP*arms_cross);
/// Coil-over deflection.
output l = l;
/// Motion ratio dl/dzu (chassis fixed).
output motion_ratio = d(l, zu);
/// Wheel rate of the coil-over spring, d^2(1/2 ks l^2)/dzu^2 (chassis fixed).
output wheel_rate = d(ks*l*d(l, zu), zu);
// END double_wishbone
}

/// The declared travel `|zu - zs| <= 0.12 m`.
const TRAVEL: f64 = 0.12;

/// Wheel travels over the declared domain: 49 evenly spaced points, the end points pulled in by a
/// relative 1e-9 so that `zu - zs` stays inside the domain after rounding `zs + s` (at `zs = 0` the
/// end points themselves are tested).
fn travels(zs: f64) -> impl Iterator<Item = f64> {
    let shrink = if zs == 0.0 { 1.0 } else { 1.0 - 1e-9 };
    (0..=48).map(move |k| TRAVEL * shrink * (k as f64 / 24.0 - 1.0))
}

/// Chassis positions, velocities and road inputs `(zs, zs_dot, zu_dot, zr, zr_dot)` at which every
/// travel is tested.
const MOTIONS: [(f64, f64, f64, f64, f64); 5] = [
    (0.0, 0.0, 0.0, 0.0, 0.0),
    (0.0, 0.4, -1.1, 0.02, 0.8),
    (-0.06, -0.9, 1.7, -0.03, -1.5),
    (0.05, 1.3, 2.4, 0.04, 2.0),
    (0.02, -0.2, -2.8, -0.01, -0.6),
];

#[test]
fn the_inline_declaration_is_the_const() {
    let this = include_str!("double_wishbone.rs");
    let start = this.find(&format!("// BEGIN {}", "double_wishbone")).expect("the BEGIN marker");
    let end = this.find(&format!("// END {}", "double_wishbone")).expect("the END marker");
    let inline: proc_macro2::TokenStream = this[start..end].parse().expect("the inline block tokenizes");
    let text: proc_macro2::TokenStream = DOUBLE_WISHBONE.parse().expect("the const tokenizes");
    assert_eq!(inline.to_string(), text.to_string());
}

/// The central difference of `f` at `x` along `dx`.
fn along<const N: usize>(f: impl Fn(&[f64; 4]) -> [f64; N], x: &[f64; 4], dx: &[f64; 4]) -> [f64; N] {
    let h = 1e-6;
    let (fp, fm) = (f(&std::array::from_fn(|i| x[i] + h * dx[i])), f(&std::array::from_fn(|i| x[i] - h * dx[i])));
    std::array::from_fn(|k| (fp[k] - fm[k]) / (2.0 * h))
}

#[test]
fn the_reference_is_consistent() {
    // The reference checked against itself by central differences (good to about 1e-9 here): the
    // constraint Jacobian against the constraints, the bias against the Jacobian, the undamped forces
    // against the potential, the wheel rates against the pose, and the motion ratio and wheel rate
    // against the spring deflection.
    let rp = reference::Params::default();
    let undamped = reference::Params { bs: 0.0, bt: 0.0, ..rp };
    let unit = |i: usize| -> [f64; 4] { std::array::from_fn(|k| if k == i { 1.0 } else { 0.0 }) };
    for zs in [-0.06, 0.0, 0.05] {
        for s in travels(zs).step_by(3) {
            let zu = zs + s;
            let (q, v) = reference::consistent_state(zs, zu, 0.7, -1.3);
            let r = reference::constraints(&q);
            assert!(r[0].abs() <= 1e-15 && r[1].abs() <= 1e-15, "residuals {r:?}");
            let g = reference::jacobian(&q);
            for i in 0..4 {
                let fd = along(reference::constraints, &q, &unit(i));
                assert!((0..2).all(|r| (fd[r] - g[r][i]).abs() <= 1e-9), "G column {i}: {fd:?} vs {g:?}");
            }
            let gv =
                |x: &[f64; 4]| reference::jacobian(x).map(|row| row.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>());
            let (fd, gamma) = (along(gv, &q, &v), reference::bias(&q, &v));
            assert!((0..2).all(|r| (fd[r] - gamma[r]).abs() <= 1e-8), "bias {gamma:?} vs {fd:?}");
            let f = reference::applied_forces(&undamped, &q, &v, 0.01, 0.0);
            for i in 0..4 {
                let fd = along(|x| [reference::potential(&rp, x, 0.01)], &q, &unit(i))[0];
                assert!(
                    (fd + f[i]).abs() <= 1e-9 * f.iter().fold(1.0, |m, x| x.abs().max(m)),
                    "force {i}: {} vs {fd}",
                    f[i]
                );
            }
            let h = 1e-6;
            let (ym, bm) = reference::pose(zs - h * 0.7, zu + h * 1.3);
            let (yp, bp) = reference::pose(zs + h * 0.7, zu - h * 1.3);
            assert!(((yp - ym) / (2.0 * h) - v[1]).abs() <= 1e-8 && ((bp - bm) / (2.0 * h) - v[3]).abs() <= 1e-8);
            let o = reference::outputs(&rp, zs, zu);
            let (op, om) = (reference::outputs(&rp, zs, zu + h), reference::outputs(&rp, zs, zu - h));
            assert!(((op.l - om.l) / (2.0 * h) - o.motion_ratio).abs() <= 1e-8, "motion ratio at zu = {zu}");
            let force = |o: &reference::Outputs| rp.ks * o.l * o.motion_ratio;
            assert!(
                ((force(&op) - force(&om)) / (2.0 * h) - o.wheel_rate).abs() <= 1e-8 * o.wheel_rate,
                "wheel rate at zu = {zu}"
            );
        }
    }
}

#[test]
fn accelerations_match_the_absolute_coordinate_reference_over_the_travel() {
    let p = double_wishbone::Params::<f64>::default();
    let rp = reference::Params::default();
    let mut worst = 0f64;
    for (zs, zs_dot, zu_dot, zr, zr_dot) in MOTIONS {
        for s in travels(zs) {
            let zu = zs + s;
            let (qdd, status) = double_wishbone::rhs(&p, 0.0, &[zs, zu], &[zs_dot, zu_dot], &[zr], &[zr_dot]);
            assert!(status.is_ok(), "zs = {zs}, zu = {zu}: {status:?}");
            let want = reference::accelerations(&rp, zs, zu, zs_dot, zu_dot, zr, zr_dot);
            // Relative to the larger component (the two are coupled through the mass matrix), and to
            // 1 m/s^2 at the design state at rest, where both are zero.
            let scale = want[0].abs().max(want[1].abs()).max(1.0);
            for i in 0..2 {
                let e = (qdd[i] - want[i]).abs() / scale;
                worst = worst.max(e);
                assert!(e <= 1e-10, "acceleration {i} at zs = {zs}, zu = {zu}: {} vs {}", qdd[i], want[i]);
            }
        }
    }
    eprintln!("double wishbone, worst relative acceleration difference over |zu - zs| <= 0.12: {worst:.2e}");
}

#[test]
fn the_pose_matches_the_reference_over_the_travel() {
    let p = double_wishbone::Params::<f64>::default();
    assert_eq!(double_wishbone::DEPENDENT_NAMES, ["YC", "beta"]);
    let mut worst = [0f64; 2];
    for zs in [-0.06, 0.0, 0.05] {
        for s in travels(zs) {
            let zu = zs + s;
            let (pose, status) = double_wishbone::dependents(&p, 0.0, &[zs, zu], &[0.3, -0.4], &[0.0], &[0.0]);
            assert!(status.is_ok(), "zs = {zs}, zu = {zu}: {status:?}");
            let (yc, beta) = reference::pose(zs, zu);
            // Residuals within what the certified contract allows (1e-13 of the pose entries, times the
            // constraint gradients of about 0.75 m).
            let r = reference::constraints(&[zs, pose[0], reference::ZC0 + zu, pose[1]]);
            assert!(r[0].abs() <= 5e-14 && r[1].abs() <= 5e-14, "residuals {r:?} at zs = {zs}, zu = {zu}");
            worst[0] = worst[0].max((pose[0] - yc).abs());
            worst[1] = worst[1].max((pose[1] - beta).abs());
        }
    }
    eprintln!("double wishbone, worst pose difference: YC {:.2e} m, beta {:.2e} rad", worst[0], worst[1]);
    // The certified contract: 1e-13 relative to each entry's largest magnitude over the domain (YC is
    // about 0.46 m, |beta| reaches 0.08 rad).
    assert!(worst[0] <= 1e-13 * 0.46 && worst[1] <= 1e-13 * 0.08, "{worst:?}");
}

#[test]
fn kinematic_outputs_match_the_reference_over_the_travel() {
    let p = double_wishbone::Params::<f64>::default();
    let rp = reference::Params::default();
    let names = ["beta", "ytl", "yc_shift", "rc_height", "l", "motion_ratio", "wheel_rate"];
    let idx = |name: &str| double_wishbone::OUTPUT_NAMES.iter().position(|n| *n == name).expect(name);
    for zs in [0.0, 0.03] {
        let mut got = Vec::new();
        let mut want = Vec::new();
        for s in travels(zs) {
            let zu = zs + s;
            let (out, status) = double_wishbone::outputs(&p, 0.0, &[zs, zu], &[0.0; 2], &[0.0], &[0.0]);
            assert!(status.is_ok(), "zs = {zs}, zu = {zu}: {status:?}");
            let o = reference::outputs(&rp, zs, zu);
            got.push(names.map(|n| out[idx(n)]));
            want.push([o.beta, o.ytl, o.yc_shift, o.rc_height, o.l, o.motion_ratio, o.wheel_rate]);
        }
        // Each output relative to its largest magnitude over the travel: beta, ytl, yc_shift, rc_height
        // and l cross zero.
        for (k, name) in names.iter().enumerate() {
            let scale = want.iter().map(|w| w[k].abs()).fold(0.0, f64::max);
            for (g, w) in got.iter().zip(&want) {
                assert!((g[k] - w[k]).abs() <= 1e-10 * scale, "{name} at zs = {zs}: {} vs {}", g[k], w[k]);
            }
        }
    }
    // The design values quoted in tests/common/wishbone.rs.
    let o = reference::outputs(&rp, 0.0, 0.0);
    assert!((o.motion_ratio + 0.667).abs() < 1e-3 && (o.wheel_rate - 16907.0).abs() < 1.0, "{o:?}");
    assert!((o.rc_height - 0.1317).abs() < 1e-4, "{o:?}");
}

#[test]
fn states_inside_the_travel_are_ok_and_outside_are_out_of_domain() {
    let p = double_wishbone::Params::<f64>::default();
    let qd = [0.2, -0.5];
    for (zs, zu) in [(0.0, 0.12), (0.0, -0.12), (0.05, 0.16), (-0.07, -0.18), (0.1, 0.1)] {
        let (_, status) = double_wishbone::rhs(&p, 0.0, &[zs, zu], &qd, &[0.0], &[0.0]);
        assert!(status.is_ok(), "zs = {zs}, zu = {zu}: {status:?}");
    }
    for (zs, zu) in [(0.0, 0.13), (0.0, -0.13), (0.05, 0.18), (-0.02, -0.16), (0.3, 0.0), (0.0, 0.5)] {
        let (_, status) = double_wishbone::rhs(&p, 0.0, &[zs, zu], &qd, &[0.0], &[0.0]);
        assert!(status.contains(Status::OUT_OF_DOMAIN), "rhs at zs = {zs}, zu = {zu}: {status:?}");
        let (_, status) = double_wishbone::dependents(&p, 0.0, &[zs, zu], &qd, &[0.0], &[0.0]);
        assert!(status.contains(Status::OUT_OF_DOMAIN), "dependents at zs = {zs}, zu = {zu}: {status:?}");
        let (_, status) = double_wishbone::outputs(&p, 0.0, &[zs, zu], &qd, &[0.0], &[0.0]);
        assert!(status.contains(Status::OUT_OF_DOMAIN), "outputs at zs = {zs}, zu = {zu}: {status:?}");
    }
}

#[test]
fn the_interpreter_agrees_with_the_emitted_solver() {
    let c = mechgen::codegen::compile_file(DOUBLE_WISHBONE, "double_wishbone.mech").expect("the declaration compiles");
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let g = c.groupings_of(&params);
    let p = double_wishbone::Params::<f64>::default();
    let close = |a: f64, b: f64, floor: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(floor);
    for (zs, zs_dot, zu_dot, zr, zr_dot) in MOTIONS {
        for s in travels(zs).step_by(4) {
            let (q, qd, u, ud) = ([zs, zs + s], [zs_dot, zu_dot], [zr], [zr_dot]);
            let vals = c.eval(&params, &g, 0.0, &q, &qd, &u, &ud);
            let get = |n: &str| vals.iter().find(|(k, _)| k == n).unwrap_or_else(|| panic!("no {n}")).1;
            let (qdd, _) = double_wishbone::rhs(&p, 0.0, &q, &qd, &u, &ud);
            assert!(close(get("acc:zs"), qdd[0], 1.0) && close(get("acc:zu"), qdd[1], 1.0), "at {q:?}");
            let (pose, _) = double_wishbone::dependents(&p, 0.0, &q, &qd, &u, &ud);
            for (i, name) in double_wishbone::DEPENDENT_NAMES.iter().enumerate() {
                assert!(close(get(&format!("dep:{name}")), pose[i], 1e-3), "{name} at {q:?}");
            }
            let (out, _) = double_wishbone::outputs(&p, 0.0, &q, &qd, &u, &ud);
            for (i, name) in double_wishbone::OUTPUT_NAMES.iter().enumerate() {
                assert!(close(get(&format!("out:{name}")), out[i], 1e-3), "{name} at {q:?}");
            }
        }
    }
}
