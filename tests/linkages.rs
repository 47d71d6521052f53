//! Certified pose solves over a full turn of a crank: the slider-crank of issue #11, a four-bar
//! crank-rocker and a crank-and-slotted-lever quick-return mechanism, each declared with
//! `coordinates phi in -pi..pi;`, against the independent closed forms of tests/common/linkages.rs:
//! the crank's acceleration and the dependents over the whole turn, the domain status inside and
//! outside the declared range, and the interpreter against the emitted solver.

#[path = "common/linkages.rs"]
mod reference;

use std::f64::consts::PI;

use mechgen::runtime::Status;

/// The slider-crank of issue #11, exactly as the issue declares it.
const SLIDER_CRANK: &str = r#"
model slider_crank;
coordinates phi in -pi..pi;
parameter r: "m" = 0.05;
parameter Lc: "m" = 0.18;
parameter J: "kg*m^2" = 0.004;
parameter ms: "kg" = 0.6;
parameter k: "N/m" = 3000;
parameter s0: "m" = 0.17;
parameter c: "N*s/m" = 4;
dependent s = r + Lc;
constraint (s - r*cos(phi))^2 + (r*sin(phi))^2 - Lc^2 = 0;
kinetic = 1/2*J*phi_dot^2 + 1/2*ms*s_dot^2;
potential = 1/2*k*(s - s0)^2;
dissipation = 1/2*c*s_dot^2;
"#;

mechgen::mechanism! {
// BEGIN slider_crank
model slider_crank;
coordinates phi in -pi..pi;
parameter r: "m" = 0.05;
parameter Lc: "m" = 0.18;
parameter J: "kg*m^2" = 0.004;
parameter ms: "kg" = 0.6;
parameter k: "N/m" = 3000;
parameter s0: "m" = 0.17;
parameter c: "N*s/m" = 4;
dependent s = r + Lc;
constraint (s - r*cos(phi))^2 + (r*sin(phi))^2 - Lc^2 = 0;
kinetic = 1/2*J*phi_dot^2 + 1/2*ms*s_dot^2;
potential = 1/2*k*(s - s0)^2;
dissipation = 1/2*c*s_dot^2;
// END slider_crank
}

/// A four-bar crank-rocker (dimensions and their reasoning in tests/common/linkages.rs).
const FOUR_BAR: &str = r#"
/// A four-bar crank-rocker driven through a full turn of its crank (tests/common/linkages.rs).
model four_bar;
coordinates phi in -pi..pi;
/// Crank inertia about its ground pivot O2.
parameter J2: "kg*m^2" = 0.002;
/// Coupler mass, its centre at the middle of A-B.
parameter m3: "kg" = 1.2;
/// Coupler inertia about its centre.
parameter I3: "kg*m^2" = 0.0065;
/// Rocker inertia about its ground pivot O4.
parameter J4: "kg*m^2" = 0.018;
/// Torsion spring on the rocker, unloaded in the design pose.
parameter k4: "N*m/rad" = 40;
/// Torsion damper on the rocker.
parameter c4: "N*m*s/rad" = 0.3;
/// Gravity, along -y.
parameter g: "m/s^2" = 9.81;
// Links (m): the ground O2-O4 along x, the crank O2-A, the coupler A-B, the rocker O4-B.
constant ground = 0.30;
constant crank = 0.08;
constant coupler = 0.25;
constant rocker = 0.20;
// The design pose at phi = 0, the open assembly (B above the ground line): the triangle A-O4-B with
// |A - O4| = ground - crank and its angle at O4 by the cosine law.
constant cos4 = (rocker^2 + (ground - crank)^2 - coupler^2)/(2*rocker*(ground - crank));
constant th40 = atan2(sqrt(1 - cos4^2), -cos4);
constant th30 = atan2(rocker*sin(th40), ground - crank + rocker*cos(th40));
/// Coupler and rocker angles, counter-clockwise from the ground line.
dependent th3 = th30, th4 = th40;
constraint crank*cos(phi) + coupler*cos(th3) = ground + rocker*cos(th4);
constraint crank*sin(phi) + coupler*sin(th3) = rocker*sin(th4);
let xG = crank*cos(phi) + coupler/2*cos(th3);
let yG = crank*sin(phi) + coupler/2*sin(th3);
kinetic = 1/2*J2*phi_dot^2 + 1/2*m3*(xG_dot^2 + yG_dot^2) + 1/2*I3*th3_dot^2 + 1/2*J4*th4_dot^2;
potential = 1/2*k4*(th4 - th40)^2 + m3*g*yG;
dissipation = 1/2*c4*th4_dot^2;
/// Transmission angle between the coupler and the rocker.
output transmission = th4 - th3;
"#;

mechgen::mechanism! {
// BEGIN four_bar
/// A four-bar crank-rocker driven through a full turn of its crank (tests/common/linkages.rs).
model four_bar;
coordinates phi in -pi..pi;
/// Crank inertia about its ground pivot O2.
parameter J2: "kg*m^2" = 0.002;
/// Coupler mass, its centre at the middle of A-B.
parameter m3: "kg" = 1.2;
/// Coupler inertia about its centre.
parameter I3: "kg*m^2" = 0.0065;
/// Rocker inertia about its ground pivot O4.
parameter J4: "kg*m^2" = 0.018;
/// Torsion spring on the rocker, unloaded in the design pose.
parameter k4: "N*m/rad" = 40;
/// Torsion damper on the rocker.
parameter c4: "N*m*s/rad" = 0.3;
/// Gravity, along -y.
parameter g: "m/s^2" = 9.81;
// Links (m): the ground O2-O4 along x, the crank O2-A, the coupler A-B, the rocker O4-B.
constant ground = 0.30;
constant crank = 0.08;
constant coupler = 0.25;
constant rocker = 0.20;
// The design pose at phi = 0, the open assembly (B above the ground line): the triangle A-O4-B with
// |A - O4| = ground - crank and its angle at O4 by the cosine law.
constant cos4 = (rocker^2 + (ground - crank)^2 - coupler^2)/(2*rocker*(ground - crank));
constant th40 = atan2(sqrt(1 - cos4^2), -cos4);
constant th30 = atan2(rocker*sin(th40), ground - crank + rocker*cos(th40));
/// Coupler and rocker angles, counter-clockwise from the ground line.
dependent th3 = th30, th4 = th40;
constraint crank*cos(phi) + coupler*cos(th3) = ground + rocker*cos(th4);
constraint crank*sin(phi) + coupler*sin(th3) = rocker*sin(th4);
let xG = crank*cos(phi) + coupler/2*cos(th3);
let yG = crank*sin(phi) + coupler/2*sin(th3);
kinetic = 1/2*J2*phi_dot^2 + 1/2*m3*(xG_dot^2 + yG_dot^2) + 1/2*I3*th3_dot^2 + 1/2*J4*th4_dot^2;
potential = 1/2*k4*(th4 - th40)^2 + m3*g*yG;
dissipation = 1/2*c4*th4_dot^2;
/// Transmission angle between the coupler and the rocker.
output transmission = th4 - th3;
// END four_bar
}

/// A crank-and-slotted-lever quick-return mechanism (dimensions and their reasoning in
/// tests/common/linkages.rs).
const QUICK_RETURN: &str = r#"
/// A crank-and-slotted-lever quick-return (shaper) mechanism driven through a full turn of its crank
/// (tests/common/linkages.rs).
model quick_return;
coordinates phi in -pi..pi;
/// Crank inertia about its pivot O2.
parameter J2: "kg*m^2" = 0.05;
/// Slotted-lever inertia about its pivot O4.
parameter J4: "kg*m^2" = 0.25;
/// Slotted-lever mass, its centre at the middle of the lever (gravity only).
parameter m4: "kg" = 3;
/// Ram mass.
parameter mr: "kg" = 8;
/// Ram spring, unloaded in the design pose.
parameter kr: "N/m" = 2000;
/// Ram damper.
parameter cr: "N*s/m" = 30;
/// Viscous friction of the block in the slot.
parameter cb: "N*s/m" = 5;
/// Gravity, along -y.
parameter g: "m/s^2" = 9.81;
// Dimensions (m): the lever pivot O4 at the origin, the crank pivot O2 = (0, pivots), the ram pin
// R = (x, ram_height) on a horizontal line, the rod P-R from the lever's end P.
constant crank = 0.10;
constant pivots = 0.30;
constant lever = 0.50;
constant ram_height = 0.50;
constant rod = 0.20;
constant th0 = atan2(pivots, crank);
constant x0 = lever*cos(th0) + sqrt(rod^2 - (ram_height - lever*sin(th0))^2);
/// The lever angle from the x axis, the block's distance from O4 along the lever, the ram position.
dependent th = th0, rho = sqrt(crank^2 + pivots^2), x = x0;
constraint rho*cos(th) = crank*cos(phi);
constraint rho*sin(th) = pivots + crank*sin(phi);
constraint (x - lever*cos(th))^2 + (ram_height - lever*sin(th))^2 = rod^2;
kinetic = 1/2*J2*phi_dot^2 + 1/2*J4*th_dot^2 + 1/2*mr*x_dot^2;
potential = m4*g*lever/2*sin(th) + 1/2*kr*(x - x0)^2;
dissipation = 1/2*cb*rho_dot^2 + 1/2*cr*x_dot^2;
/// The ram's displacement from its design position.
output ram = x - x0;
"#;

mechgen::mechanism! {
// BEGIN quick_return
/// A crank-and-slotted-lever quick-return (shaper) mechanism driven through a full turn of its crank
/// (tests/common/linkages.rs).
model quick_return;
coordinates phi in -pi..pi;
/// Crank inertia about its pivot O2.
parameter J2: "kg*m^2" = 0.05;
/// Slotted-lever inertia about its pivot O4.
parameter J4: "kg*m^2" = 0.25;
/// Slotted-lever mass, its centre at the middle of the lever (gravity only).
parameter m4: "kg" = 3;
/// Ram mass.
parameter mr: "kg" = 8;
/// Ram spring, unloaded in the design pose.
parameter kr: "N/m" = 2000;
/// Ram damper.
parameter cr: "N*s/m" = 30;
/// Viscous friction of the block in the slot.
parameter cb: "N*s/m" = 5;
/// Gravity, along -y.
parameter g: "m/s^2" = 9.81;
// Dimensions (m): the lever pivot O4 at the origin, the crank pivot O2 = (0, pivots), the ram pin
// R = (x, ram_height) on a horizontal line, the rod P-R from the lever's end P.
constant crank = 0.10;
constant pivots = 0.30;
constant lever = 0.50;
constant ram_height = 0.50;
constant rod = 0.20;
constant th0 = atan2(pivots, crank);
constant x0 = lever*cos(th0) + sqrt(rod^2 - (ram_height - lever*sin(th0))^2);
/// The lever angle from the x axis, the block's distance from O4 along the lever, the ram position.
dependent th = th0, rho = sqrt(crank^2 + pivots^2), x = x0;
constraint rho*cos(th) = crank*cos(phi);
constraint rho*sin(th) = pivots + crank*sin(phi);
constraint (x - lever*cos(th))^2 + (ram_height - lever*sin(th))^2 = rod^2;
kinetic = 1/2*J2*phi_dot^2 + 1/2*J4*th_dot^2 + 1/2*mr*x_dot^2;
potential = m4*g*lever/2*sin(th) + 1/2*kr*(x - x0)^2;
dissipation = 1/2*cb*rho_dot^2 + 1/2*cr*x_dot^2;
/// The ram's displacement from its design position.
output ram = x - x0;
// END quick_return
}

/// Crank angles over the full declared turn, both ends included.
fn full_turn(n: usize) -> impl Iterator<Item = f64> {
    (0..=n).map(move |i| if i == n { PI } else { -PI + 2.0 * PI * i as f64 / n as f64 })
}

/// Crank speeds \[rad/s\]: at rest, slow and fast, both directions.
const SPEEDS: [f64; 4] = [0.0, 3.0, -12.0, 40.0];

/// The largest relative error of `got(phi, phi_dot)` against a reference acceleration over the full
/// turn at one crank speed. The error is taken relative to the reference's term scale (the size of
/// the terms of Lagrange's equation that cancel in `phi_ddot`, see `reference::Acceleration`), and at
/// least to 1e-2 of the largest `|phi_ddot|` over the turn: `phi_ddot` crosses zero wherever the
/// velocity, spring, gravity and damper terms balance (and at dead centres where all of them vanish),
/// so its own magnitude is no scale there, while any evaluation errs by some ulps of the terms it
/// sums. The floor keeps the test meaningful (tens of ulps of the largest acceleration) where every
/// term is small at once.
fn worst_acceleration_error(
    reference: impl Fn(f64, f64) -> reference::Acceleration,
    got: impl Fn(f64, f64) -> f64,
    phi_dot: f64,
) -> f64 {
    let grid: Vec<f64> = full_turn(2000).collect();
    let want: Vec<reference::Acceleration> = grid.iter().map(|&phi| reference(phi, phi_dot)).collect();
    let largest = want.iter().map(|a| a.value.abs()).fold(0.0, f64::max);
    let mut worst = 0f64;
    for (&phi, a) in grid.iter().zip(&want) {
        let e = (got(phi, phi_dot) - a.value).abs() / a.scale.max(1e-2 * largest);
        assert!(e.is_finite(), "phi = {phi}, phi_dot = {phi_dot}: {} vs {}", got(phi, phi_dot), a.value);
        worst = worst.max(e);
    }
    worst
}

/// The difference of two angles, wrapped into `[-pi, pi)`.
fn angle_difference(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(2.0 * PI) - PI
}

/// The inline block between `// BEGIN name` and `// END name` of this file, as tokens.
fn inline_block(name: &str) -> proc_macro2::TokenStream {
    let this = include_str!("linkages.rs");
    let start = this.find(&format!("// BEGIN {name}")).expect("the BEGIN marker");
    let end = this.find(&format!("// END {name}")).expect("the END marker");
    this[start..end].parse().expect("the inline block tokenizes")
}

#[test]
fn the_inline_declarations_are_the_consts() {
    for (name, text) in [("slider_crank", SLIDER_CRANK), ("four_bar", FOUR_BAR), ("quick_return", QUICK_RETURN)] {
        let text: proc_macro2::TokenStream = text.parse().expect("the const tokenizes");
        assert_eq!(inline_block(name).to_string(), text.to_string(), "{name}");
    }
}

// ---- The references themselves: constraints, derivatives and the power balance ----

/// The fourth-order central difference of `f` at `x`.
fn derivative(f: impl Fn(f64) -> f64, x: f64) -> f64 {
    let h = 1e-4;
    (f(x - 2.0 * h) - 8.0 * f(x - h) + 8.0 * f(x + h) - f(x + 2.0 * h)) / (12.0 * h)
}

/// Checks a closed-form pose against its own constraints and derivatives over the full turn: the
/// residuals vanish to rounding, and the first and second derivatives match central differences of the
/// pose and of the first derivatives (relative to each one's largest magnitude; the differences are
/// good to about 1e-10 with h = 1e-4).
fn check_pose<const N: usize>(
    name: &str,
    pose: impl Fn(f64) -> ([f64; N], [f64; N], [f64; N]),
    residual: impl Fn(f64, &[f64; N]) -> f64,
) {
    let grid: Vec<f64> = full_turn(360).collect();
    for order in 1..=2 {
        for j in 0..N {
            let exact: Vec<f64> =
                grid.iter().map(|&phi| if order == 1 { pose(phi).1[j] } else { pose(phi).2[j] }).collect();
            let scale = exact.iter().map(|v| v.abs()).fold(0.0, f64::max);
            for (&phi, &want) in grid.iter().zip(&exact) {
                let fd = derivative(|x| if order == 1 { pose(x).0[j] } else { pose(x).1[j] }, phi);
                assert!(
                    (fd - want).abs() <= 1e-8 * scale,
                    "{name}: derivative {order} of entry {j} at phi = {phi}: {want} vs {fd}"
                );
            }
        }
    }
    for &phi in &grid {
        let r = residual(phi, &pose(phi).0);
        assert!(r <= 1e-15, "{name}: residual {r:.2e} at phi = {phi}");
    }
}

/// Checks Lagrange's equation of an undamped reference against its energies: with the damping off,
/// `d(T + V)/dt = phi_dot (M phi_ddot + 1/2 M' phi_dot^2 + V') = 0`, where `M'` and `V'` are central
/// differences of the reference's own `M(phi)` and `V(phi)`.
fn check_power_balance(
    name: &str,
    undamped: impl Fn(f64, f64) -> reference::Acceleration,
    mass: impl Fn(f64) -> f64,
    potential: impl Fn(f64) -> f64,
) {
    for phi in full_turn(360) {
        for phi_dot in [0.0, 9.0] {
            let a = undamped(phi, phi_dot);
            let balance =
                mass(phi) * a.value + 0.5 * derivative(&mass, phi) * phi_dot * phi_dot + derivative(&potential, phi);
            let scale = mass(phi) * a.scale.max(1.0);
            assert!(
                balance.abs() <= 1e-8 * scale,
                "{name}: power balance {balance:.2e} at phi = {phi}, phi_dot = {phi_dot}"
            );
        }
    }
}

#[test]
fn the_closed_form_references_are_consistent() {
    use reference::{four_bar, quick_return, slider_crank};
    let sc = slider_crank::Params::default();
    check_pose(
        "slider-crank",
        |phi| {
            let k = slider_crank::kinematics(&sc, phi);
            ([k.s], [k.ds], [k.dds])
        },
        |phi, x| slider_crank::residual(&sc, phi, x[0]).abs(),
    );
    check_pose(
        "four-bar",
        |phi| {
            let k = four_bar::kinematics(phi);
            ([k.th3, k.th4], k.d, k.dd)
        },
        |phi, x| four_bar::residuals(phi, x[0], x[1]).iter().fold(0.0, |m, r| m.max(r.abs())),
    );
    check_pose(
        "quick-return",
        |phi| {
            let k = quick_return::kinematics(phi);
            (k.x, k.d, k.dd)
        },
        |phi, x| quick_return::residuals(phi, x[0], x[1], x[2]).iter().fold(0.0, |m, r| m.max(r.abs())),
    );
    let undamped = slider_crank::Params { c: 0.0, ..sc };
    check_power_balance(
        "slider-crank",
        |phi, w| slider_crank::phi_ddot(&undamped, phi, w),
        |phi| slider_crank::mass(&sc, phi),
        |phi| slider_crank::potential(&sc, phi),
    );
    let fb = four_bar::Params::default();
    let undamped = four_bar::Params { c4: 0.0, ..fb };
    check_power_balance(
        "four-bar",
        |phi, w| four_bar::phi_ddot(&undamped, phi, w),
        |phi| four_bar::mass(&fb, phi),
        |phi| four_bar::potential(&fb, phi),
    );
    let qr = quick_return::Params::default();
    let undamped = quick_return::Params { cb: 0.0, cr: 0.0, ..qr };
    check_power_balance(
        "quick-return",
        |phi, w| quick_return::phi_ddot(&undamped, phi, w),
        |phi| quick_return::mass(&qr, phi),
        |phi| quick_return::potential(&qr, phi),
    );
    // The design values of the four-bar declaration pick the open assembly, B above the ground line.
    assert!((four_bar::design_rocker_angle().to_degrees() - 107.12).abs() < 0.01);
}

// ---- The slider-crank of issue #11 ----

#[test]
fn slider_crank_accelerations_over_a_full_revolution() {
    let p = slider_crank::Params::<f64>::default();
    let rp = reference::slider_crank::Params::default();
    let got = |phi: f64, phi_dot: f64| {
        let (qdd, status) = slider_crank::rhs(&p, 0.0, &[phi], &[phi_dot], &[], &[]);
        assert!(status.is_ok(), "phi = {phi}, phi_dot = {phi_dot}: {status:?}");
        qdd[0]
    };
    for phi_dot in SPEEDS {
        let worst = worst_acceleration_error(|phi, w| reference::slider_crank::phi_ddot(&rp, phi, w), got, phi_dot);
        eprintln!("slider-crank, phi_dot = {phi_dot}: worst relative phi_ddot error {worst:.2e}");
        assert!(worst <= 1e-12, "phi_dot = {phi_dot}: {worst:.2e}");
    }
}

#[test]
fn slider_crank_piston_position_over_a_full_revolution() {
    let p = slider_crank::Params::<f64>::default();
    let rp = reference::slider_crank::Params::default();
    assert_eq!(slider_crank::DEPENDENT_NAMES, ["s"]);
    let mut worst = 0f64;
    for phi in full_turn(2000) {
        let (d, status) = slider_crank::dependents(&p, 0.0, &[phi], &[5.0], &[], &[]);
        assert!(status.is_ok(), "phi = {phi}: {status:?}");
        let want = reference::slider_crank::kinematics(&rp, phi).s;
        worst = worst.max((d[0] - want).abs() / want);
    }
    eprintln!("slider-crank: worst relative error of s {worst:.2e}");
    assert!(worst <= 1e-13, "{worst:.2e}");
}

// ---- The four-bar crank-rocker ----

#[test]
fn four_bar_accelerations_over_a_full_turn() {
    let p = four_bar::Params::<f64>::default();
    let rp = reference::four_bar::Params::default();
    let got = |phi: f64, phi_dot: f64| {
        let (qdd, status) = four_bar::rhs(&p, 0.0, &[phi], &[phi_dot], &[], &[]);
        assert!(status.is_ok(), "phi = {phi}, phi_dot = {phi_dot}: {status:?}");
        qdd[0]
    };
    for phi_dot in SPEEDS {
        let worst = worst_acceleration_error(|phi, w| reference::four_bar::phi_ddot(&rp, phi, w), got, phi_dot);
        eprintln!("four-bar, phi_dot = {phi_dot}: worst relative phi_ddot error {worst:.2e}");
        assert!(worst <= 1e-10, "phi_dot = {phi_dot}: {worst:.2e}");
    }
}

#[test]
fn four_bar_coupler_and_rocker_angles_over_a_full_turn() {
    let p = four_bar::Params::<f64>::default();
    assert_eq!(four_bar::DEPENDENT_NAMES, ["th3", "th4"]);
    let i_mu = four_bar::OUTPUT_NAMES.iter().position(|n| *n == "transmission").expect("transmission");
    let mut worst = 0f64;
    for phi in full_turn(2000) {
        let (d, status) = four_bar::dependents(&p, 0.0, &[phi], &[5.0], &[], &[]);
        assert!(status.is_ok(), "phi = {phi}: {status:?}");
        let (th3, th4) = reference::four_bar::pose(phi);
        worst = worst.max(angle_difference(d[0], th3).abs()).max(angle_difference(d[1], th4).abs());
        let (out, status) = four_bar::outputs(&p, 0.0, &[phi], &[5.0], &[], &[]);
        assert!(status.is_ok(), "phi = {phi}: {status:?}");
        // The open assembly all the way round: the transmission angle stays within 57-115 degrees.
        let mu = out[i_mu].to_degrees();
        assert!((57.0..115.0).contains(&mu), "transmission angle {mu} at phi = {phi}");
    }
    eprintln!("four-bar: worst angle error {worst:.2e} rad");
    // 1e-13 relative to the largest angle (th4 reaches 2.57 rad), the certified contract.
    assert!(worst <= 2.6e-13, "{worst:.2e}");
}

// ---- The quick-return mechanism ----

#[test]
fn quick_return_accelerations_over_a_full_turn() {
    let p = quick_return::Params::<f64>::default();
    let rp = reference::quick_return::Params::default();
    let got = |phi: f64, phi_dot: f64| {
        let (qdd, status) = quick_return::rhs(&p, 0.0, &[phi], &[phi_dot], &[], &[]);
        assert!(status.is_ok(), "phi = {phi}, phi_dot = {phi_dot}: {status:?}");
        qdd[0]
    };
    for phi_dot in SPEEDS {
        let worst = worst_acceleration_error(|phi, w| reference::quick_return::phi_ddot(&rp, phi, w), got, phi_dot);
        eprintln!("quick-return, phi_dot = {phi_dot}: worst relative phi_ddot error {worst:.2e}");
        assert!(worst <= 1e-10, "phi_dot = {phi_dot}: {worst:.2e}");
    }
}

#[test]
fn quick_return_lever_block_and_ram_over_a_full_turn() {
    let p = quick_return::Params::<f64>::default();
    assert_eq!(quick_return::DEPENDENT_NAMES, ["th", "rho", "x"]);
    let grid: Vec<f64> = full_turn(2000).collect();
    let want: Vec<[f64; 3]> = grid.iter().map(|&phi| reference::quick_return::kinematics(phi).x).collect();
    // Each dependent relative to its largest magnitude over the turn (the certified contract).
    let scale: [f64; 3] = std::array::from_fn(|j| want.iter().map(|w| w[j].abs()).fold(0.0, f64::max));
    let mut worst = [0f64; 3];
    for (&phi, w) in grid.iter().zip(&want) {
        let (d, status) = quick_return::dependents(&p, 0.0, &[phi], &[5.0], &[], &[]);
        assert!(status.is_ok(), "phi = {phi}: {status:?}");
        for j in 0..3 {
            worst[j] = worst[j].max((d[j] - w[j]).abs() / scale[j]);
        }
    }
    let [th, rho, x] = worst;
    eprintln!("quick-return: worst relative errors of th {th:.2e}, rho {rho:.2e}, x {x:.2e}");
    assert!(worst.iter().all(|&e| e <= 1e-13), "th {th:.2e}, rho {rho:.2e}, x {x:.2e}");
    // The quick return itself: the ram's stroke is 0.33 m.
    let stroke =
        want.iter().map(|w| w[2]).fold(f64::MIN, f64::max) - want.iter().map(|w| w[2]).fold(f64::MAX, f64::min);
    assert!((stroke - 0.3333).abs() < 1e-3, "stroke {stroke}");
}

// ---- All three: the domain and the interpreter ----

#[test]
fn crank_angles_outside_the_turn_are_out_of_domain() {
    // The range is closed: the end points -pi and pi (as f64, just inside the true pi) are in it.
    let inside = [-PI, -3.0, 0.0, 1.0, 3.1, PI];
    let outside = [3.3, -3.3, 4.0, -2.0 * PI, 7.0];
    let sc = slider_crank::Params::<f64>::default();
    let fb = four_bar::Params::<f64>::default();
    let qr = quick_return::Params::<f64>::default();
    let statuses = |phi: f64| -> [(&str, Status); 9] {
        let (q, qd) = ([phi], [2.0]);
        [
            ("slider_crank::rhs", slider_crank::rhs(&sc, 0.0, &q, &qd, &[], &[]).1),
            ("slider_crank::dependents", slider_crank::dependents(&sc, 0.0, &q, &qd, &[], &[]).1),
            ("slider_crank::outputs", slider_crank::outputs(&sc, 0.0, &q, &qd, &[], &[]).1),
            ("four_bar::rhs", four_bar::rhs(&fb, 0.0, &q, &qd, &[], &[]).1),
            ("four_bar::dependents", four_bar::dependents(&fb, 0.0, &q, &qd, &[], &[]).1),
            ("four_bar::outputs", four_bar::outputs(&fb, 0.0, &q, &qd, &[], &[]).1),
            ("quick_return::rhs", quick_return::rhs(&qr, 0.0, &q, &qd, &[], &[]).1),
            ("quick_return::dependents", quick_return::dependents(&qr, 0.0, &q, &qd, &[], &[]).1),
            ("quick_return::outputs", quick_return::outputs(&qr, 0.0, &q, &qd, &[], &[]).1),
        ]
    };
    for phi in inside {
        for (what, status) in statuses(phi) {
            assert!(status.is_ok(), "{what} at phi = {phi}: {status:?}");
        }
    }
    for phi in outside {
        for (what, status) in statuses(phi) {
            assert!(status.contains(Status::OUT_OF_DOMAIN), "{what} at phi = {phi}: {status:?}");
        }
    }
}

/// Compiles `text` for the interpreter and checks `acc:phi` and every `dep:` entry against the emitted
/// `rhs` and `dependents` at crank angles over the full turn and two speeds, to 1e-12.
fn interpreter_agrees(
    text: &str,
    origin: &str,
    dependent_names: &[&str],
    emitted: impl Fn(f64, f64) -> (f64, Vec<f64>),
) {
    let c = mechgen::codegen::compile_file(text, origin).expect("the declaration compiles");
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let g = c.groupings_of(&params);
    let close = |a: f64, b: f64, floor: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(floor);
    for phi in full_turn(72) {
        for phi_dot in [0.0, -7.5] {
            let vals = c.eval(&params, &g, 0.0, &[phi], &[phi_dot], &[], &[]);
            let get = |n: &str| vals.iter().find(|(k, _)| k == n).unwrap_or_else(|| panic!("{origin}: no {n}")).1;
            let (acc, deps) = emitted(phi, phi_dot);
            // Accelerations relative to 1 rad/s^2 at least: they vanish at dead centres at rest.
            assert!(close(get("acc:phi"), acc, 1.0), "{origin} acc:phi at phi = {phi}: {} vs {acc}", get("acc:phi"));
            for (name, &value) in dependent_names.iter().zip(&deps) {
                assert!(close(get(&format!("dep:{name}")), value, 1e-3), "{origin} dep:{name} at phi = {phi}");
            }
        }
    }
}

#[test]
fn the_interpreter_agrees_with_the_emitted_solvers() {
    let sc = slider_crank::Params::<f64>::default();
    interpreter_agrees(SLIDER_CRANK, "slider_crank.mech", &slider_crank::DEPENDENT_NAMES, |phi, w| {
        let (q, qd) = ([phi], [w]);
        (
            slider_crank::rhs(&sc, 0.0, &q, &qd, &[], &[]).0[0],
            slider_crank::dependents(&sc, 0.0, &q, &qd, &[], &[]).0.to_vec(),
        )
    });
    let fb = four_bar::Params::<f64>::default();
    interpreter_agrees(FOUR_BAR, "four_bar.mech", &four_bar::DEPENDENT_NAMES, |phi, w| {
        let (q, qd) = ([phi], [w]);
        (four_bar::rhs(&fb, 0.0, &q, &qd, &[], &[]).0[0], four_bar::dependents(&fb, 0.0, &q, &qd, &[], &[]).0.to_vec())
    });
    let qr = quick_return::Params::<f64>::default();
    interpreter_agrees(QUICK_RETURN, "quick_return.mech", &quick_return::DEPENDENT_NAMES, |phi, w| {
        let (q, qd) = ([phi], [w]);
        (
            quick_return::rhs(&qr, 0.0, &q, &qd, &[], &[]).0[0],
            quick_return::dependents(&qr, 0.0, &q, &qd, &[], &[]).0.to_vec(),
        )
    });
}
