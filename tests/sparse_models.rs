//! A sparse system through the macro: a ring of 8 masses and springs, whose emitted mass matrix and
//! Jacobians start at 0 and assign their nonzero entries (a dense one is written out as a literal),
//! against the hand-written ring.

use mechgen::runtime::Model as _;

mechgen::mechanism! {
    /// A ring of 8 masses joined by springs and dampers, the last to the first.
    model ring8;
    coordinates x0, x1, x2, x3, x4, x5, x6, x7;
    inputs w;
    parameter m: "kg" = 2;
    parameter k: "N/m" = 100;
    parameter c: "N*s/m" = 0.5;
    parameter kw: "N/m" = 30;
    kinetic = 1/2*m*(x0_dot^2 + x1_dot^2 + x2_dot^2 + x3_dot^2 + x4_dot^2 + x5_dot^2 + x6_dot^2 + x7_dot^2);
    potential = 1/2*k*((x1 - x0)^2 + (x2 - x1)^2 + (x3 - x2)^2 + (x4 - x3)^2 + (x5 - x4)^2 + (x6 - x5)^2
        + (x7 - x6)^2 + (x0 - x7)^2) + 1/2*kw*(x0 - w)^2;
    dissipation = 1/2*c*((x1_dot - x0_dot)^2 + (x2_dot - x1_dot)^2 + (x3_dot - x2_dot)^2 + (x4_dot - x3_dot)^2
        + (x5_dot - x4_dot)^2 + (x6_dot - x5_dot)^2 + (x7_dot - x6_dot)^2 + (x0_dot - x7_dot)^2);
}

const N: usize = 8;

#[test]
fn a_sparse_ring_has_the_accelerations_mass_matrix_and_jacobians_of_the_hand_written_ring() {
    let p = ring8::Params::<f64>::default();
    let (m, k, c, kw) = (p.m(), p.k(), p.c(), p.kw());
    let q: [f64; N] = std::array::from_fn(|i| 0.1 * (i as f64) - 0.3);
    let qd: [f64; N] = std::array::from_fn(|i| 0.05 * (i as f64 * 1.7).sin());
    let (u, ud) = ([0.02], [0.0]);
    let (acc, status) = ring8::rhs(&p, 0.0, &q, &qd, &u, &ud);
    assert!(status.is_ok(), "{status}");
    for i in 0..N {
        let (prev, next) = ((i + N - 1) % N, (i + 1) % N);
        let mut f = k * (q[next] - 2.0 * q[i] + q[prev]) + c * (qd[next] - 2.0 * qd[i] + qd[prev]);
        if i == 0 {
            f -= kw * (q[0] - u[0]);
        }
        assert!((acc[i] - f / m).abs() <= 1e-12, "x{i}_ddot = {} against {}", acc[i], f / m);
    }
    let mass = ring8::mass_matrix(&p, 0.0, &q, &qd, &u, &ud);
    for (i, row) in mass.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            assert_eq!(v, if i == j { m } else { 0.0 }, "M[{i}][{j}]");
        }
    }
    let (jac, status) = ring8::jacobians(&p, 0.0, &q, &qd, &u, &ud);
    assert!(status.is_ok(), "{status}");
    let band = |i: usize, j: usize, gain: f64| match (j + N - i) % N {
        0 => -2.0 * gain,
        1 => gain,
        d if d == N - 1 => gain,
        _ => 0.0,
    };
    for i in 0..N {
        for j in 0..N {
            let spring = band(i, j, k / m) - if i == 0 && j == 0 { kw / m } else { 0.0 };
            assert!((jac.dq[i][j] - spring).abs() <= 1e-12, "dq[{i}][{j}] = {}", jac.dq[i][j]);
            assert!((jac.dqd[i][j] - band(i, j, c / m)).abs() <= 1e-12, "dqd[{i}][{j}] = {}", jac.dqd[i][j]);
        }
        assert_eq!(jac.du[i][0], if i == 0 { kw / m } else { 0.0 }, "du[{i}]");
        assert_eq!(jac.dud[i][0], 0.0, "dud[{i}]");
    }
    // The trait's flat form agrees with the struct.
    let mut flat = vec![0.0; N * (2 * N + 2)];
    assert!(p.jacobian(0.0, &q, &qd, &u, &ud, &mut flat).is_ok());
    assert_eq!(flat[2 * N + 1], jac.dud[0][0]);
    assert_eq!(flat[(2 * N + 2) + 1], jac.dq[1][1]);
}
