//! Large declarations: the ring of 200 masses and springs and pendulums of up to 10 links (the
//! families of `testing::families`), their accelerations and Jacobians against hand-written ones, and
//! the structure that keeps a sparse system's generated code proportional to its size. Numbers only:
//! the time generation takes is measured by `benches/generation.rs`, never by a test.

use mechgen_codegen::testing::SplitMix;
use mechgen_codegen::testing::families::{pendulum, ring};
use mechgen_codegen::{Compiled, MAX_COORDINATES, compile_file};

fn compiled(text: &str, origin: &str) -> Compiled {
    compile_file(text, origin).unwrap_or_else(|e| panic!("{e:?}"))
}

/// The values of `prefix` (in list order) among named values.
fn named(vals: &[(String, f64)], prefix: &str) -> Vec<f64> {
    vals.iter().filter(|(name, _)| name.starts_with(prefix)).map(|(_, v)| *v).collect()
}

/// A seeded state of `n` coordinates: positions and velocities in `[-scale, scale]`.
fn state(rng: &mut SplitMix, n: usize, scale: f64) -> (Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|_| rng.uniform(-scale, scale)).collect();
    let qd = (0..n).map(|_| rng.uniform(-scale, scale)).collect();
    (q, qd)
}

#[test]
fn the_ring_of_200_has_the_accelerations_and_jacobians_of_the_hand_written_ring() {
    let n = 200;
    let c = compiled(&ring(n), "ring200.mech");
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let (m, k, damping) = (params[0], params[1], params[2]);
    let groupings = c.groupings_of(&params);
    let mut rng = SplitMix(200);
    for _ in 0..4 {
        let (q, qd) = state(&mut rng, n, 1.0);
        let vals = c.eval(&params, &groupings, 0.0, &q, &qd, &[], &[]);
        let acc = named(&vals, "acc:");
        assert_eq!(acc.len(), n);
        for i in 0..n {
            let (prev, next) = ((i + n - 1) % n, (i + 1) % n);
            let spring = k * (q[next] - 2.0 * q[i] + q[prev]);
            let damper = damping * (qd[next] - 2.0 * qd[i] + qd[prev]);
            let want = (spring + damper) / m;
            let scale = (k * (q[next].abs() + 2.0 * q[i].abs() + q[prev].abs())) / m;
            assert!((acc[i] - want).abs() <= 1e-13 * scale.max(1.0), "x{i}_ddot = {} against {want}", acc[i]);
        }
        // The Jacobian is constant: k/m and c/m on the neighbours, -2k/m and -2c/m on the diagonal.
        let jac = named(&c.eval_linear(&params, 0.0, &q, &qd, &[], &[]), "jac:");
        assert_eq!(jac.len(), n * 2 * n);
        for i in 0..n {
            for j in 0..2 * n {
                let (col, gain) = if j < n { (j, k / m) } else { (j - n, damping / m) };
                let want = match (col + n - i) % n {
                    0 => -2.0 * gain,
                    1 => gain,
                    d if d == n - 1 => gain,
                    _ => 0.0,
                };
                let got = jac[i * 2 * n + j];
                assert!((got - want).abs() <= 1e-14 * want.abs().max(1.0), "jac[{i}][{j}] = {got} against {want}");
            }
        }
    }
}

#[test]
fn a_sparse_system_costs_its_nonzeros() {
    // A diagonal mass matrix is solved entry by entry: no named entries of L, a fixed number of
    // operations per coordinate in `rhs`, three nonzero Jacobian entries per block row, and the
    // zeros of the mass matrix and the Jacobian are not computed at all.
    for n in [50, 200] {
        let c = compiled(&ring(n), "ring.mech");
        assert!(c.mechanism.pool.lookup("L_x1_x0").is_none(), "ring{n}: the factor of a diagonal matrix has no L");
        let rhs = c.function(&["acc:", "pivot:"]);
        assert!(rhs.insts.len() <= 16 * n, "ring{n}: {} instructions in rhs", rhs.insts.len());
        assert_eq!(c.linear.outputs.iter().filter(|(name, _)| name.starts_with("jac:")).count(), 6 * n);
        assert_eq!(c.main.outputs.iter().filter(|(name, _)| name.starts_with("mass:")).count(), n);
    }
}

#[test]
fn the_largest_ring_generates() {
    let c = compiled(&ring(MAX_COORDINATES), "ring.mech");
    assert_eq!(c.layout().n, MAX_COORDINATES);
}

/// The accelerations of the pendulum of `testing::families::pendulum` from its Lagrange equations,
/// `Σₖ aⱼₖ cos(θⱼ − θₖ) θ̈ₖ = −Σₖ aⱼₖ sin(θⱼ − θₖ) θ̇ₖ² − m g l (n − j) sin θⱼ` with
/// `aⱼₖ = m l² (n − max(j, k))`, solved by Gaussian elimination.
fn pendulum_by_hand(th: &[f64], thd: &[f64], m: f64, l: f64, g: f64) -> Vec<f64> {
    let n = th.len();
    let a = |j: usize, k: usize| m * l * l * (n - j.max(k)) as f64;
    let mut rows: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let mut row: Vec<f64> = (0..n).map(|k| a(j, k) * (th[j] - th[k]).cos()).collect();
            let bias: f64 = (0..n).map(|k| a(j, k) * (th[j] - th[k]).sin() * thd[k] * thd[k]).sum::<f64>()
                + m * g * l * (n - j) as f64 * th[j].sin();
            row.push(-bias);
            row
        })
        .collect();
    for p in 0..n {
        let best = (p..n).max_by(|&x, &y| rows[x][p].abs().total_cmp(&rows[y][p].abs())).expect("rows");
        rows.swap(p, best);
        let pivot = rows[p].clone();
        for row in rows.iter_mut().skip(p + 1) {
            let f = row[p] / pivot[p];
            for (x, y) in row.iter_mut().zip(&pivot).skip(p) {
                *x -= f * y;
            }
        }
    }
    let mut x = vec![0.0; n];
    for p in (0..n).rev() {
        let s: f64 = (p + 1..n).map(|c| rows[p][c] * x[c]).sum();
        x[p] = (rows[p][n] - s) / rows[p][p];
    }
    x
}

#[test]
fn pendulums_in_absolute_angles_have_the_accelerations_of_their_lagrange_equations() {
    for n in [1, 2, 3, 4, 6, 10] {
        let c = compiled(&pendulum(n), "pendulum.mech");
        let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
        let groupings = c.groupings_of(&params);
        let mut rng = SplitMix(n as u64);
        for _ in 0..4 {
            let (th, thd) = state(&mut rng, n, 1.0);
            let vals = c.eval(&params, &groupings, 0.0, &th, &thd, &[], &[]);
            let acc = named(&vals, "acc:");
            let want = pendulum_by_hand(&th, &thd, params[0], params[1], params[2]);
            let scale = want.iter().fold(1.0f64, |s, w| s.max(w.abs()));
            for (i, (a, w)) in acc.iter().zip(&want).enumerate() {
                assert!((a - w).abs() <= 1e-9 * scale, "pendulum{n}: th{i}_ddot = {a} against {w}");
            }
        }
    }
}
