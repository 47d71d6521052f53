//! A planar double-wishbone (short-long arm) quarter car against the independent absolute-coordinate
//! formulation of tests/common/wishbone.rs (hardpoints and their reasoning there and in
//! docs/double-wishbone.md). Every check runs on two solvers: the test's own declaration below, written
//! out statement by statement, and the shipped `double-wishbone` (generated/src/double_wishbone.rs,
//! declared through the `double_wishbone` template) as the command line finds it in the registry:
//! accelerations, pose and kinematic outputs over the whole travel, the domain status, the interpreter,
//! and a run on the paper road with the same fixed-step integrator. A further check keeps the two
//! declarations the same model.

mod common;
#[path = "common/wishbone.rs"]
mod reference;

use common::multibody::paper_road;
use mechgen::registry::{self, DynModel};
use mechgen::runtime::{Method, ModelInfo, SimOptions, Status, road};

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

/// The two solvers every check runs on, each as the command line sees a model: the test's own
/// declaration above, and the shipped `double-wishbone` (generated/src/double_wishbone.rs, declared by
/// generated/models/double_wishbone.mech through the `double_wishbone` template) from the registry.
fn solvers() -> [(&'static str, Box<dyn DynModel>); 2] {
    [
        ("the test's declaration", Box::new(double_wishbone::Params::<f64>::default())),
        ("the shipped double-wishbone", registry::find("double-wishbone").expect("the shipped model is registered")),
    ]
}

/// Accelerations `[zs_ddot, zu_ddot]` of `m` at a state.
fn rhs(m: &dyn DynModel, q: [f64; 2], qd: [f64; 2], zr: f64, zr_dot: f64) -> ([f64; 2], Status) {
    let mut qdd = [0.0; 2];
    let status = m.accelerations(0.0, &q, &qd, &[zr], &[zr_dot], &mut qdd);
    (qdd, status)
}

/// The pose `[YC, beta]` of `m` at a state.
fn pose(m: &dyn DynModel, q: [f64; 2], qd: [f64; 2]) -> ([f64; 2], Status) {
    let mut pose = [0.0; 2];
    let status = m.dependents(0.0, &q, &qd, &[0.0], &[0.0], &mut pose);
    (pose, status)
}

/// The declared outputs of `m` at a state, in declaration order.
fn outputs(m: &dyn DynModel, q: [f64; 2], qd: [f64; 2], zr: f64, zr_dot: f64) -> (Vec<f64>, Status) {
    let mut out = vec![0.0; m.info().outputs.len()];
    let status = m.outputs(0.0, &q, &qd, &[zr], &[zr_dot], &mut out);
    (out, status)
}

#[test]
fn the_inline_declaration_is_the_const() {
    let this = include_str!("double_wishbone.rs");
    let start = this.find(&format!("// BEGIN {}", "double_wishbone")).expect("the BEGIN marker");
    let end = this.find(&format!("// END {}", "double_wishbone")).expect("the END marker");
    let inline: proc_macro2::TokenStream = this[start..end].parse().expect("the inline block tokenizes");
    let text: proc_macro2::TokenStream = DOUBLE_WISHBONE.parse().expect("the const tokenizes");
    assert_eq!(inline.to_string(), text.to_string());
}

#[test]
fn the_shipped_solver_is_the_test_declaration() {
    // The two declarations are written differently (constants here, the template's arguments there, and
    // the roll centre's formula in another order), so the numbers agree to rounding, not bit for bit.
    let [(_, ours), (_, shipped)] = solvers();
    let (a, b) = (ours.info(), shipped.info());
    assert_eq!(b.name, "double-wishbone");
    assert_eq!((a.coordinates, a.inputs, a.outputs), (b.coordinates, b.inputs, b.outputs));
    assert_eq!(ours.dependent_names(), shipped.dependent_names());
    let params = |info: &ModelInfo| info.parameters.iter().map(|p| (p.name, p.unit, p.default)).collect::<Vec<_>>();
    assert_eq!(params(a), params(b));
    let close = |x: f64, y: f64, floor: f64| (x - y).abs() <= 1e-14 * x.abs().max(y.abs()).max(floor);
    let mut worst = 0f64;
    for (zs, zs_dot, zu_dot, zr, zr_dot) in MOTIONS {
        for s in travels(zs) {
            let (q, qd) = ([zs, zs + s], [zs_dot, zu_dot]);
            let ((qa, sa), (qb, sb)) = (rhs(&*ours, q, qd, zr, zr_dot), rhs(&*shipped, q, qd, zr, zr_dot));
            assert!(sa.is_ok() && sb.is_ok(), "at {q:?}: {sa:?} {sb:?}");
            let scale = qa[0].abs().max(qa[1].abs()).max(1.0);
            worst = worst.max((qa[0] - qb[0]).abs().max((qa[1] - qb[1]).abs()) / scale);
            assert!((0..2).all(|i| close(qa[i], qb[i], scale)), "accelerations at {q:?}: {qa:?} vs {qb:?}");
            let ((pa, _), (pb, _)) = (pose(&*ours, q, qd), pose(&*shipped, q, qd));
            assert!((0..2).all(|i| close(pa[i], pb[i], 0.1)), "pose at {q:?}: {pa:?} vs {pb:?}");
            let ((oa, _), (ob, _)) = (outputs(&*ours, q, qd, zr, zr_dot), outputs(&*shipped, q, qd, zr, zr_dot));
            for (k, name) in a.outputs.iter().enumerate() {
                // Outputs that cross zero are compared against their size over the travel (0.1 m, 0.1 rad).
                assert!(close(oa[k], ob[k], 0.1), "{name} at {q:?}: {} vs {}", oa[k], ob[k]);
            }
        }
    }
    eprintln!(
        "double wishbone, shipped vs the test's declaration, worst relative acceleration difference: {worst:.2e}"
    );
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
    let rp = reference::Params::default();
    for (name, m) in solvers() {
        let mut worst = 0f64;
        for (zs, zs_dot, zu_dot, zr, zr_dot) in MOTIONS {
            for s in travels(zs) {
                let zu = zs + s;
                let (qdd, status) = rhs(&*m, [zs, zu], [zs_dot, zu_dot], zr, zr_dot);
                assert!(status.is_ok(), "{name}, zs = {zs}, zu = {zu}: {status:?}");
                let want = reference::accelerations(&rp, zs, zu, zs_dot, zu_dot, zr, zr_dot);
                // Relative to the larger component (the two are coupled through the mass matrix), and to
                // 1 m/s^2 at the design state at rest, where both are zero.
                let scale = want[0].abs().max(want[1].abs()).max(1.0);
                for i in 0..2 {
                    let e = (qdd[i] - want[i]).abs() / scale;
                    worst = worst.max(e);
                    assert!(e <= 1e-10, "{name}, acceleration {i} at zs = {zs}, zu = {zu}: {} vs {}", qdd[i], want[i]);
                }
            }
        }
        eprintln!("{name}: worst relative acceleration difference over |zu - zs| <= 0.12: {worst:.2e}");
    }
}

#[test]
fn the_pose_matches_the_reference_over_the_travel() {
    for (name, m) in solvers() {
        assert_eq!(m.dependent_names(), ["YC", "beta"]);
        let mut worst = [0f64; 2];
        for zs in [-0.06, 0.0, 0.05] {
            for s in travels(zs) {
                let zu = zs + s;
                let (pose, status) = pose(&*m, [zs, zu], [0.3, -0.4]);
                assert!(status.is_ok(), "{name}, zs = {zs}, zu = {zu}: {status:?}");
                let (yc, beta) = reference::pose(zs, zu);
                // Residuals within what the certified contract allows (1e-13 of the pose entries, times
                // the constraint gradients of about 0.75 m).
                let r = reference::constraints(&[zs, pose[0], reference::ZC0 + zu, pose[1]]);
                assert!(r[0].abs() <= 5e-14 && r[1].abs() <= 5e-14, "{name}, residuals {r:?} at zs = {zs}, zu = {zu}");
                worst[0] = worst[0].max((pose[0] - yc).abs());
                worst[1] = worst[1].max((pose[1] - beta).abs());
            }
        }
        eprintln!("{name}: worst pose difference: YC {:.2e} m, beta {:.2e} rad", worst[0], worst[1]);
        // The certified contract: 1e-13 relative to each entry's largest magnitude over the domain (YC is
        // about 0.46 m, |beta| reaches 0.08 rad).
        assert!(worst[0] <= 1e-13 * 0.46 && worst[1] <= 1e-13 * 0.08, "{name}: {worst:?}");
    }
}

#[test]
fn kinematic_outputs_match_the_reference_over_the_travel() {
    let rp = reference::Params::default();
    let names = ["beta", "ytl", "yc_shift", "rc_height", "l", "motion_ratio", "wheel_rate"];
    for (solver, m) in solvers() {
        assert_eq!(m.info().outputs, names);
        for zs in [0.0, 0.03] {
            let mut got = Vec::new();
            let mut want = Vec::new();
            for s in travels(zs) {
                let zu = zs + s;
                let (out, status) = outputs(&*m, [zs, zu], [0.0; 2], 0.0, 0.0);
                assert!(status.is_ok(), "{solver}, zs = {zs}, zu = {zu}: {status:?}");
                let o = reference::outputs(&rp, zs, zu);
                got.push(out);
                want.push([o.beta, o.ytl, o.yc_shift, o.rc_height, o.l, o.motion_ratio, o.wheel_rate]);
            }
            // Each output relative to its largest magnitude over the travel: beta, ytl, yc_shift,
            // rc_height and l cross zero.
            for (k, name) in names.iter().enumerate() {
                let scale = want.iter().map(|w| w[k].abs()).fold(0.0, f64::max);
                for (g, w) in got.iter().zip(&want) {
                    assert!(
                        (g[k] - w[k]).abs() <= 1e-10 * scale,
                        "{solver}, {name} at zs = {zs}: {} vs {}",
                        g[k],
                        w[k]
                    );
                }
            }
        }
    }
    // The design values quoted in docs/double-wishbone.md and tests/common/wishbone.rs.
    let o = reference::outputs(&rp, 0.0, 0.0);
    assert!((o.motion_ratio + 0.667).abs() < 1e-3 && (o.wheel_rate - 16907.0).abs() < 1.0, "{o:?}");
    assert!((o.rc_height - 0.1317).abs() < 1e-4, "{o:?}");
}

#[test]
fn states_inside_the_travel_are_ok_and_outside_are_out_of_domain() {
    let qd = [0.2, -0.5];
    for (name, m) in solvers() {
        for (zs, zu) in [(0.0, 0.12), (0.0, -0.12), (0.05, 0.16), (-0.07, -0.18), (0.1, 0.1)] {
            let (_, status) = rhs(&*m, [zs, zu], qd, 0.0, 0.0);
            assert!(status.is_ok(), "{name}, zs = {zs}, zu = {zu}: {status:?}");
        }
        for (zs, zu) in [(0.0, 0.13), (0.0, -0.13), (0.05, 0.18), (-0.02, -0.16), (0.3, 0.0), (0.0, 0.5)] {
            let (_, status) = rhs(&*m, [zs, zu], qd, 0.0, 0.0);
            assert!(status.contains(Status::OUT_OF_DOMAIN), "{name}, rhs at zs = {zs}, zu = {zu}: {status:?}");
            let (_, status) = pose(&*m, [zs, zu], qd);
            assert!(status.contains(Status::OUT_OF_DOMAIN), "{name}, dependents at zs = {zs}, zu = {zu}: {status:?}");
            let (_, status) = outputs(&*m, [zs, zu], qd, 0.0, 0.0);
            assert!(status.contains(Status::OUT_OF_DOMAIN), "{name}, outputs at zs = {zs}, zu = {zu}: {status:?}");
        }
    }
}

#[test]
fn the_interpreter_agrees_with_the_emitted_solvers() {
    let [(_, ours), (_, shipped)] = solvers();
    let shipped_text = include_str!("../generated/models/double_wishbone.mech");
    let declarations = [
        (DOUBLE_WISHBONE, "double_wishbone.mech", ours),
        (shipped_text, "generated/models/double_wishbone.mech", shipped),
    ];
    let close = |a: f64, b: f64, floor: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(floor);
    for (text, origin, m) in declarations {
        let c = mechgen::codegen::compile_file(text, origin).expect("the declaration compiles");
        let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
        let g = c.groupings_of(&params);
        for (zs, zs_dot, zu_dot, zr, zr_dot) in MOTIONS {
            for s in travels(zs).step_by(4) {
                let (q, qd) = ([zs, zs + s], [zs_dot, zu_dot]);
                let vals = c.eval(&params, &g, 0.0, &q, &qd, &[zr], &[zr_dot]);
                let get = |n: &str| vals.iter().find(|(k, _)| k == n).unwrap_or_else(|| panic!("no {n}")).1;
                let (qdd, _) = rhs(&*m, q, qd, zr, zr_dot);
                assert!(close(get("acc:zs"), qdd[0], 1.0) && close(get("acc:zu"), qdd[1], 1.0), "{origin} at {q:?}");
                let (pose, _) = pose(&*m, q, qd);
                for (i, name) in m.dependent_names().iter().enumerate() {
                    assert!(close(get(&format!("dep:{name}")), pose[i], 1e-3), "{origin}: {name} at {q:?}");
                }
                let (out, _) = outputs(&*m, q, qd, zr, zr_dot);
                for (i, name) in m.info().outputs.iter().enumerate() {
                    assert!(close(get(&format!("out:{name}")), out[i], 1e-3), "{origin}: {name} at {q:?}");
                }
            }
        }
    }
}

/// One classic RK4 step of `h` from `(t, x)` for the reference, `x = (zs, zu, zs_dot, zu_dot)`, driven
/// by the paper road written out in tests/common/multibody.rs.
fn reference_rk4_step(p: &reference::Params, t: f64, h: f64, x: [f64; 4]) -> [f64; 4] {
    let f = |t: f64, x: [f64; 4]| {
        let (zr, zr_dot) = paper_road(t);
        let a = reference::accelerations(p, x[0], x[1], x[2], x[3], zr, zr_dot);
        [x[2], x[3], a[0], a[1]]
    };
    let ahead = |k: [f64; 4], c: f64| -> [f64; 4] { std::array::from_fn(|i| x[i] + c * k[i]) };
    let k1 = f(t, x);
    let k2 = f(t + h / 2.0, ahead(k1, h / 2.0));
    let k3 = f(t + h / 2.0, ahead(k2, h / 2.0));
    let k4 = f(t + h, ahead(k3, h));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

#[test]
fn the_paper_road_run_matches_the_reference_with_the_same_integrator() {
    // Both integrated by classic RK4 with dt = 1 ms over 0-50 s from rest at the design state, the
    // solvers by the runtime's driver (`mechgen simulate --model double-wishbone --dt 0.001`), the
    // reference by the loop below on the same grid `t_k = k dt`: with the same method and step, the
    // difference is that of the two models, not an integration error (RK4 at 1 ms is itself about
    // 1e-7 m from the exact trajectory in zu). The requirement is 1e-8 m; the models agree to a few
    // 1e-15 m, and the bound below leaves room for rounding on other platforms only.
    let dt = 1e-3;
    let t_end = 50.0;
    let roads = [road::parse("paper").expect("the paper road")];
    let opts = SimOptions { t0: 0.0, t_end, method: Method::Rk4 { dt }, output_interval: dt, ..SimOptions::default() };
    let rp = reference::Params::default();
    let steps = 50_000;
    let mut reference_run = Vec::with_capacity(steps + 1);
    let mut x = [0.0; 4];
    reference_run.push(x);
    for k in 0..steps {
        let (t, t_next) = (k as f64 * dt, if k + 1 == steps { t_end } else { (k + 1) as f64 * dt });
        x = reference_rk4_step(&rp, t, t_next - t, x);
        reference_run.push(x);
    }
    for (name, m) in solvers() {
        let run = m.simulate(&[&roads[0]], &[0.0; 4], &opts).expect("the run stays inside the travel");
        let (t, zs, zu) = (run.column("t", 0).unwrap(), run.column("zs", 0).unwrap(), run.column("zu", 0).unwrap());
        assert_eq!(t.len(), steps + 1, "{name}");
        let mut worst = [0f64; 2];
        for (k, want) in reference_run.iter().enumerate() {
            assert!((t[k] - k as f64 * dt).abs() <= 1e-9, "{name}: record {k} at t = {}", t[k]);
            worst[0] = worst[0].max((zs[k] - want[0]).abs());
            worst[1] = worst[1].max((zu[k] - want[1]).abs());
        }
        eprintln!(
            "{name}, paper road, rk4 1 ms, 0-50 s: max |dzs| = {:.2e} m, max |dzu| = {:.2e} m",
            worst[0], worst[1]
        );
        assert!(worst[0] <= 1e-10 && worst[1] <= 1e-10, "{name}: {worst:?}");
        // The figures quoted in docs/double-wishbone.md: the body overshoots the 50 mm step to 76.4 mm
        // and settles on it, every spring back at its design length.
        let peak = zs.iter().copied().fold(f64::MIN, f64::max);
        assert!((peak - 0.076405).abs() < 1e-5, "{name}: peak zs {peak}");
        let at_30 = 30_000;
        assert!(
            (zs[at_30] - 0.05).abs() < 1e-9 && (zu[at_30] - 0.05).abs() < 1e-9,
            "{name}: {} {}",
            zs[at_30],
            zu[at_30]
        );
    }
}
