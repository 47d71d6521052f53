//! The derivation on mechanisms with known equations: a 4-DOF chain (the unrolled LDLᵀ solve) against a
//! numerical solve of the same M q̈ = -h with nalgebra, and the fused `step_rk4` against the runtime's
//! RK4 driver.

use mechgen::runtime::{Method, Model, SimOptions, Status, road, simulate};
use nalgebra::{Matrix4, Vector4};

mechgen::mechanism! {
    /// Four masses whose velocities are coupled in T (so M is full) on springs between neighbours.
    model chain4;
    coordinates x1, x2, x3, x4;
    inputs base;
    parameter m: "kg" = 1.5;
    parameter k: "N/m" = 400;
    parameter c: "N*s/m" = 3;
    /// The hardening spring of the last mass and the coupling force, numerically 400 and 0.1.
    constant k3: "N/m^3" = 400;
    constant kf: "N/m" = 0.1;
    kinetic = 1/2*m*(x1_dot^2 + (x2_dot + 1/2*x1_dot)^2 + (x3_dot + 1/2*x2_dot)^2 + (x4_dot + 1/2*x3_dot)^2);
    potential = 1/2*k*((x1 - base)^2 + (x2 - x1)^2 + (x3 - x2)^2 + (x4 - x3)^2) + 1/4*k3*x4^4;
    dissipation = 1/2*c*(x1_dot^2 + x2_dot^2 + x3_dot^2 + x4_dot^2);
    force x2 = kf*x3;
    output stretch = x2 - x1;
}

#[test]
fn ldlt_solve_of_a_full_4x4_mass_matrix() {
    let p = chain4::Params::<f64>::default();
    let (m, k, c): (f64, f64, f64) = (1.5, 400.0, 3.0);
    // M from T by hand: T = 1/2 m (v1^2 + (v2 + v1/2)^2 + (v3 + v2/2)^2 + (v4 + v3/2)^2).
    let mm = Matrix4::new(
        m * 1.25,
        m * 0.5,
        0.0,
        0.0, //
        m * 0.5,
        m * 1.25,
        m * 0.5,
        0.0, //
        0.0,
        m * 0.5,
        m * 1.25,
        m * 0.5, //
        0.0,
        0.0,
        m * 0.5,
        m,
    );
    let q: [f64; 4] = [0.01, -0.02, 0.015, 0.03];
    let qd: [f64; 4] = [0.1, -0.3, 0.2, 0.05];
    let base = 0.005;
    let grad_v = Vector4::new(
        k * (q[0] - base) - k * (q[1] - q[0]),
        k * (q[1] - q[0]) - k * (q[2] - q[1]),
        k * (q[2] - q[1]) - k * (q[3] - q[2]),
        k * (q[3] - q[2]) + k * q[3].powi(3),
    );
    let h: Vector4<f64> =
        grad_v + c * Vector4::new(qd[0], qd[1], qd[2], qd[3]) - Vector4::new(0.0, 0.1 * q[2], 0.0, 0.0);
    let want = mm.lu().solve(&(-h)).unwrap();
    let (got, status) = chain4::rhs(&p, 0.0, &q, &qd, &[base], &[0.0]);
    assert!(status.is_ok());
    for i in 0..4 {
        assert!((got[i] - want[i]).abs() <= 1e-12 * want[i].abs().max(1.0), "q̈{i}: {} vs {}", got[i], want[i]);
    }
    let mass = chain4::mass_matrix(&p, 0.0, &q, &qd, &[base], &[0.0]);
    for i in 0..4 {
        for j in 0..4 {
            assert!((mass[i][j] - mm[(i, j)]).abs() < 1e-12);
        }
    }
}

#[test]
fn fused_step_rk4_equals_the_runtime_rk4_driver() {
    let p = chain4::Params::<f64>::default();
    let roads = [road::parse("sine:amp=0.01,freq=2").unwrap()];
    let dt = 1e-3;
    let opts =
        SimOptions { t0: 0.0, t_end: 0.5, method: Method::Rk4 { dt }, output_interval: dt, ..SimOptions::default() };
    let traj = simulate(&p, &roads, &[0.0; 8], &opts).unwrap();
    let mut x = chain4::State::<f64>::default();
    let input = |t: f64| {
        let (u, ud) = mechgen::runtime::road::Road::eval(&roads[0], t);
        chain4::Input { u: [u], ud: [ud] }
    };
    for step in 0..500 {
        let t = step as f64 * dt;
        let status = chain4::step_rk4(&p, t, dt, &mut x, &input(t), &input(t + dt / 2.0), &input(t + dt));
        assert!(status.is_ok());
    }
    let last = traj.state(traj.len() - 1).unwrap();
    for i in 0..4 {
        assert!((x.q[i] - last[i]).abs() <= 1e-15 + 1e-12 * last[i].abs(), "q{i}: {} vs {}", x.q[i], last[i]);
        assert!((x.qd[i] - last[4 + i]).abs() <= 1e-15 + 1e-12 * last[4 + i].abs(), "qd{i}");
    }
    assert_eq!(<chain4::Params<f64> as Model<f64>>::INFO.coordinates, &["x1", "x2", "x3", "x4"]);
}

mechgen::mechanism! {
    /// A bead on a circle of radius 1 m driven along x: the pose y(x) is singular (a toggle) at x = 1,
    /// outside the declared range.
    model toggle;
    coordinates x in -0.9..0.9;
    parameter m: "kg" = 1.0;
    constant r: "m" = 1;
    dependent y = r;
    constraint x^2 + y^2 = r^2;
    kinetic = 1/2*m*(x_dot^2 + y_dot^2);
    potential = 0;
    output height = y;
}

#[test]
fn a_singular_pose_is_reported_by_status_not_as_a_silent_nan() {
    let p = toggle::Params::<f64>::default();
    let (qdd, status) = toggle::rhs(&p, 0.0, &[0.3], &[0.2], &[], &[]);
    assert!(status.is_ok(), "{status:?}");
    // y = sqrt(1 - x^2) in closed form (the constraint is a quadratic in y): exact to rounding.
    let h = toggle::outputs(&p, 0.0, &[0.3], &[0.2], &[], &[]).0[0];
    assert!((h - (1.0f64 - 0.09).sqrt()).abs() < 1e-12, "{h}");
    // The exact equation of motion: (1 + x^2/y^2) x'' + x x'^2 / y^4 = 0.
    let y2: f64 = 0.91;
    let want = -(0.3 * 0.04 / (y2 * y2)) / (1.0 + 0.09 / y2);
    assert!((qdd[0] - want).abs() < 1e-10, "{} vs {want}", qdd[0]);
    let (_, status) = toggle::rhs(&p, 0.0, &[1.0], &[0.1], &[], &[]);
    assert!(status.contains(mechgen::runtime::Status::SINGULAR), "{status:?}");
    assert!(status.contains(mechgen::runtime::Status::OUT_OF_DOMAIN), "{status:?}");
    // Through the driver it becomes an error with the time and the state.
    let opts = mechgen::runtime::SimOptions {
        t_end: 20.0,
        method: mechgen::runtime::Method::Rk4 { dt: 1e-3 },
        ..Default::default()
    };
    let err =
        mechgen::runtime::simulate(&p, &[] as &[mechgen::runtime::road::BoxedRoad], &[0.0, 0.1], &opts).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("t ="), "{text}");
}

/// `Model::step_rk4` and `step_rk4_from` check their slices like the other methods: one shorter than
/// the model's dimensions gives `NON_FINITE` and leaves the state as it is (they indexed, and panicked).
#[test]
fn the_model_steps_refuse_short_slices() {
    let p = chain4::Params::<f64>::default();
    let (u, ud) = ([0.01], [0.0]);
    let full: [&[f64]; 3] = [&u, &u, &u];
    let rates: [&[f64]; 3] = [&ud, &ud, &ud];
    let none: [&[f64]; 3] = [&[], &u, &u];
    let (mut q, mut qd) = ([0.1, 0.2, 0.3, 0.4], [0.0; 4]);
    assert_eq!(Model::step_rk4(&p, 0.0, 1e-3, &mut q[..3], &mut qd, full, rates), Status::NON_FINITE);
    assert_eq!(Model::step_rk4(&p, 0.0, 1e-3, &mut q, &mut qd, none, rates), Status::NON_FINITE);
    assert_eq!(Model::step_rk4_from(&p, 0.0, 1e-3, &mut q, &mut qd, full, rates, &[0.0; 3]), Status::NON_FINITE);
    assert_eq!((q, qd), ([0.1, 0.2, 0.3, 0.4], [0.0; 4]), "the state is left as it is");
    assert!(Model::step_rk4(&p, 0.0, 1e-3, &mut q, &mut qd, full, rates).is_ok());
    assert_ne!(qd, [0.0; 4]);
}
