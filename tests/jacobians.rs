//! The exact Jacobians of the accelerations (`∂q̈/∂q`, `∂q̈/∂q̇`, `∂q̈/∂u`, `∂q̈/∂u̇`), derived
//! symbolically when a solver is generated, against Richardson-extrapolated central differences of
//! `rhs`: every shipped model through the registry (emitted code, and the hand-written linear quarter
//! car), declarations through the interpreter (a one-coordinate crank through a full turn, a pendulum
//! on a cart with an input force), and a `mechanism!` solver with a nonlinear pose.

use mechgen::codegen::compile_file;
use mechgen::registry;
use mechgen::runtime::Model as _;

/// A seeded generator of uniform numbers (SplitMix64), so the states are the same on every run.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// The state vector `[q, q̇, u, u̇]` split for a call.
fn split(x: &[f64], n: usize, m: usize) -> (&[f64], &[f64], &[f64], &[f64]) {
    (&x[..n], &x[n..2 * n], &x[2 * n..2 * n + m], &x[2 * n + m..])
}

/// `∂f/∂x_j` by central differences extrapolated once (Richardson), error `O(h^4)`.
fn richardson(f: &dyn Fn(&[f64]) -> Vec<f64>, x: &[f64], j: usize, h: f64) -> Vec<f64> {
    let central = |h: f64| {
        let (mut a, mut b) = (x.to_vec(), x.to_vec());
        a[j] += h;
        b[j] -= h;
        let (fa, fb) = (f(&a), f(&b));
        fa.iter().zip(&fb).map(|(p, m)| (p - m) / (2.0 * h)).collect::<Vec<f64>>()
    };
    let (d1, d2) = (central(h), central(h / 2.0));
    d1.iter().zip(&d2).map(|(a, b)| (4.0 * b - a) / 3.0).collect()
}

/// Checks a row-major Jacobian `jac` (rows the accelerations, columns `x`) against differences of
/// `acc` at `x`: each entry within `1e-7` of its row's largest entry. Returns the worst relative error.
fn check(what: &str, acc: &dyn Fn(&[f64]) -> Vec<f64>, jac: &[f64], x: &[f64], steps: &[f64]) -> f64 {
    let cols = x.len();
    let rows = jac.len() / cols;
    let mut fd = vec![0.0; rows * cols];
    for j in 0..cols {
        for (i, d) in richardson(acc, x, j, steps[j]).into_iter().enumerate() {
            fd[i * cols + j] = d;
        }
    }
    let mut worst: f64 = 0.0;
    for i in 0..rows {
        let row = &jac[i * cols..(i + 1) * cols];
        let scale = row.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
        for j in 0..cols {
            let err = (row[j] - fd[i * cols + j]).abs() / scale;
            assert!(
                err <= 1e-7,
                "{what}: d acc[{i}] / d x[{j}] = {} symbolic, {} by differences (relative error {err:.1e}) at x = {x:?}",
                row[j],
                fd[i * cols + j]
            );
            worst = worst.max(err);
        }
    }
    worst
}

#[test]
fn every_shipped_model_has_an_exact_jacobian_that_matches_finite_differences() {
    let mut rng = Rng(7);
    for entry in registry::models() {
        let model = entry.instantiate();
        let info = model.info();
        let (n, m) = (info.coordinates.len(), info.inputs.len());
        assert!(model.has_jacobian(), "{} has no exact Jacobian", entry.name());
        let cols = 2 * n + 2 * m;
        let mut worst: f64 = 0.0;
        for _ in 0..20 {
            // Inside every shipped domain: wheel travel within 0.1 m, moderate rates.
            let zs = rng.uniform(-0.05, 0.05);
            let zu = zs + rng.uniform(-0.09, 0.09);
            let mut x = vec![zs, zu];
            x.extend((0..n).map(|_| rng.uniform(-1.0, 1.0)));
            x.extend((0..m).map(|_| zu + rng.uniform(-0.02, 0.02)));
            x.extend((0..m).map(|_| rng.uniform(-1.0, 1.0)));
            let mut jac = vec![0.0; n * cols];
            let (q, qd, u, ud) = split(&x, n, m);
            let status = model.jacobian(0.0, q, qd, u, ud, &mut jac);
            assert!(status.is_ok(), "{}: jacobian status {status} at {x:?}", entry.name());
            let acc = |x: &[f64]| {
                let (q, qd, u, ud) = split(x, n, m);
                let mut a = vec![0.0; n];
                let s = model.accelerations(0.0, q, qd, u, ud, &mut a);
                assert!(s.is_ok());
                a
            };
            // Steps of about 1e-3 of each variable's scale (metres, m/s).
            let steps = vec![1e-4; cols];
            worst = worst.max(check(entry.name(), &acc, &jac, &x, &steps));
        }
        eprintln!("{}: worst relative difference {worst:.1e}", entry.name());
    }
}

#[test]
fn a_jacobian_with_short_slices_is_refused_without_panic() {
    for entry in registry::models() {
        let model = entry.instantiate();
        let mut jac = vec![0.0; 3];
        let status = model.jacobian(0.0, &[0.0, 0.0], &[0.0, 0.0], &[0.0], &[0.0], &mut jac);
        assert!(!status.is_ok(), "{}", entry.name());
        assert_eq!(jac, vec![0.0; 3], "{} wrote into a short slice", entry.name());
    }
}

/// The interpreter's `jac:` values against differences of its `acc:` values, for a declaration.
fn interpreted(text: &str, states: &[Vec<f64>], steps: &[f64]) -> f64 {
    let c = compile_file(text, "test.mech").unwrap_or_else(|e| panic!("{e:?}"));
    let lay = c.layout();
    let (n, m) = (lay.n, lay.m);
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let groupings = c.groupings_of(&params);
    let values = |x: &[f64], prefix: &str| -> Vec<f64> {
        let (q, qd, u, ud) = split(x, n, m);
        let vals = if prefix == "jac:" {
            c.eval_linear(&params, 0.0, q, qd, u, ud)
        } else {
            c.eval(&params, &groupings, 0.0, q, qd, u, ud)
        };
        vals.into_iter().filter(|(name, _)| name.starts_with(prefix)).map(|(_, v)| v).collect()
    };
    let mut worst: f64 = 0.0;
    for x in states {
        let jac = values(x, "jac:");
        assert_eq!(jac.len(), n * (2 * n + 2 * m));
        let acc = |x: &[f64]| values(x, "acc:");
        worst = worst.max(check("interpreter", &acc, &jac, x, steps));
    }
    worst
}

#[test]
fn a_crank_through_a_full_turn_has_exact_jacobians_through_its_implicit_pose() {
    // One coordinate, a nonlinear constraint solved by certified Newton steps: the slider's position
    // depends on the crank angle only through the implicit partials of the constraint.
    let text = "model slider_crank;
        coordinates phi in -pi..pi;
        parameter r: \"m\" = 0.05;
        parameter Lc: \"m\" = 0.18;
        parameter J: \"kg*m^2\" = 0.004;
        parameter ms: \"kg\" = 0.6;
        parameter k: \"N/m\" = 3000;
        parameter s0: \"m\" = 0.17;
        parameter c: \"N*s/m\" = 4;
        dependent s = r + Lc;
        constraint (s - r*cos(phi))^2 + (r*sin(phi))^2 - Lc^2 = 0;
        kinetic = 1/2*J*phi_dot^2 + 1/2*ms*s_dot^2;
        potential = 1/2*k*(s - s0)^2;
        dissipation = 1/2*c*s_dot^2;";
    let states: Vec<Vec<f64>> = (0..12).map(|k| vec![-3.0 + 0.5 * k as f64, 2.0 - 0.3 * k as f64]).collect();
    let worst = interpreted(text, &states, &[1e-3, 1e-3]);
    eprintln!("slider-crank: worst relative difference {worst:.1e}");
}

#[test]
fn a_pendulum_on_a_driven_cart_has_exact_input_jacobians() {
    // The input enters as a generalized force and through the dissipation (a damper to a moving
    // anchor), so ∂q̈/∂u and ∂q̈/∂u̇ are both non-zero.
    let text = "model cart_pendulum;
        coordinates x, th;
        inputs f;
        parameter M: \"kg\" = 2;
        parameter m: \"kg\" = 0.5;
        parameter l: \"m\" = 0.4;
        parameter g: \"m/s^2\" = 9.81;
        parameter b: \"N*s/m\" = 0.7;
        parameter k: \"N/m\" = 30;
        kinetic = 1/2*(M + m)*x_dot^2 + m*l*x_dot*th_dot*cos(th) + 1/2*m*l^2*th_dot^2;
        potential = -m*g*l*cos(th) + 1/2*k*(x - f)^2;
        dissipation = 1/2*b*(x_dot - f_dot)^2;";
    let mut rng = Rng(11);
    let states: Vec<Vec<f64>> =
        (0..12).map(|_| (0..6).map(|k| rng.uniform(-1.5, 1.5) * if k == 1 { 2.0 } else { 1.0 }).collect()).collect();
    let worst = interpreted(text, &states, &[1e-3; 6]);
    eprintln!("cart-pendulum: worst relative difference {worst:.1e}");
}

mechgen::mechanism! {
    /// A mass on a spring whose far end rides a lever: a nonlinear pose of two coordinates.
    model lever;
    coordinates a, y;
    inputs w;
    parameter m: "kg" = 1.5;
    parameter I: "kg*m^2" = 0.02;
    parameter L: "m" = 0.3;
    parameter k: "N/m" = 400;
    parameter c: "N*s/m" = 3;
    dependent z = L;
    constraint z^2 + (y - L*sin(a))^2 = L^2;
    domain y in -0.1..0.1;
    domain a in -0.5..0.5;
    kinetic = 1/2*I*a_dot^2 + 1/2*m*(y_dot^2 + z_dot^2);
    potential = 1/2*k*(z - L + w)^2;
    dissipation = 1/2*c*z_dot^2;
}

#[test]
fn a_macro_solver_with_a_nonlinear_pose_matches_its_differences() {
    let p = lever::Params::<f64>::default();
    let mut rng = Rng(3);
    for _ in 0..20 {
        let x: Vec<f64> = vec![
            rng.uniform(-0.4, 0.4),
            rng.uniform(-0.08, 0.08),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-0.01, 0.01),
            rng.uniform(-0.5, 0.5),
        ];
        let mut jac = vec![0.0; 2 * 6];
        let status = p.jacobian(0.0, &x[0..2], &x[2..4], &x[4..5], &x[5..6], &mut jac);
        assert!(status.is_ok(), "{status} at {x:?}");
        let acc = |x: &[f64]| {
            let (a, s) = lever::rhs(&p, 0.0, &[x[0], x[1]], &[x[2], x[3]], &[x[4]], &[x[5]]);
            assert!(s.is_ok());
            a.to_vec()
        };
        check("lever", &acc, &jac, &x, &[1e-4; 6]);
        // The struct form and the flat form agree.
        let (j, _) = lever::jacobians(&p, 0.0, &[x[0], x[1]], &[x[2], x[3]], &[x[4]], &[x[5]]);
        assert_eq!(j.dq[1][0], jac[6]);
        assert_eq!(j.dud[0][0], jac[5]);
    }
}
