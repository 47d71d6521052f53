//! Butcher tableaux as data, and the explicit Runge–Kutta stage loop that the methods share.
//!
//! A tableau with `N` stages is drawn
//!
//! ```text
//!  c_1 |
//!  c_2 | a_21
//!  ... | ...
//!  c_N | a_N1 ... a_N,N-1
//! -----+--------------------
//!      | b_1  ...  b_N        (propagated solution)
//!      | b̂_1  ...  b̂_N        (embedded solution, if any)
//! ```

use super::error::IntegrateError;
use super::method::Stats;
use super::ode::OdeSystem;
use crate::scalar::Scalar;

/// Coefficients of an explicit Runge–Kutta method with `N` stages (`a` strictly lower triangular).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ButcherTableau<const N: usize> {
    /// Name of the method.
    pub name: &'static str,
    /// Where the coefficients come from.
    pub reference: &'static str,
    /// Order of the propagated solution `b`.
    pub order: u32,
    /// Order of the embedded solution `b_hat`, if there is one.
    pub embedded_order: Option<u32>,
    /// Stage coefficients, row `i` used by stage `i`.
    pub a: [[f64; N]; N],
    /// Weights of the propagated solution.
    pub b: [f64; N],
    /// Weights of the embedded solution used for error estimation.
    pub b_hat: Option<[f64; N]>,
    /// Stage times as fractions of the step.
    pub c: [f64; N],
}

/// The classic fourth-order Runge–Kutta method.
///
/// ```text
///  0   |
///  1/2 | 1/2
///  1/2 | 0    1/2
///  1   | 0    0    1
/// -----+--------------------
///      | 1/6  1/3  1/3  1/6
/// ```
///
/// W. Kutta, "Beitrag zur näherungsweisen Integration totaler Differentialgleichungen",
/// Z. Math. Phys. 46 (1901) 435–453; Hairer, Nørsett & Wanner, *Solving Ordinary Differential
/// Equations I*, 2nd ed., Springer 1993, Table II.1.2.
pub const RK4: ButcherTableau<4> = ButcherTableau {
    name: "classic Runge-Kutta 4",
    reference: "Kutta (1901); Hairer, Norsett & Wanner, Solving ODEs I (1993), Table II.1.2",
    order: 4,
    embedded_order: None,
    a: [[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
    b: [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    b_hat: None,
    c: [0.0, 0.5, 0.5, 1.0],
};

/// The Dormand–Prince 5(4) pair (DOPRI5), with the first-same-as-last property: the seventh stage is
/// evaluated at the propagated solution and is the first stage of the next step.
///
/// ```text
///  0    |
///  1/5  | 1/5
///  3/10 | 3/40        9/40
///  4/5  | 44/45      -56/15       32/9
///  8/9  | 19372/6561 -25360/2187  64448/6561 -212/729
///  1    | 9017/3168  -355/33      46732/5247  49/176  -5103/18656
///  1    | 35/384      0           500/1113    125/192 -2187/6784    11/84
/// ------+------------------------------------------------------------------------
///  b    | 35/384      0           500/1113    125/192 -2187/6784    11/84     0
///  b̂    | 5179/57600  0           7571/16695  393/640 -92097/339200 187/2100  1/40
/// ```
///
/// J. R. Dormand & P. J. Prince, "A family of embedded Runge–Kutta formulae", J. Comput. Appl. Math.
/// 6 (1980) 19–26; Hairer, Nørsett & Wanner (1993), Table II.5.2.
pub const DOPRI5: ButcherTableau<7> = ButcherTableau {
    name: "Dormand-Prince 5(4)",
    reference: "Dormand & Prince, J. Comput. Appl. Math. 6 (1980) 19-26; Hairer, Norsett & Wanner, \
                Solving ODEs I (1993), Table II.5.2",
    order: 5,
    embedded_order: Some(4),
    a: [
        [0.0; 7],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
    ],
    b: [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
    b_hat: Some([
        5179.0 / 57600.0,
        0.0,
        7571.0 / 16695.0,
        393.0 / 640.0,
        -92097.0 / 339200.0,
        187.0 / 2100.0,
        1.0 / 40.0,
    ]),
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
};

/// Evaluates stages `first..N` of an explicit method into `k` (stage `i` in `k[i*n..(i+1)*n]`).
///
/// Stages `0..first` must already be in `k` (the FSAL stage). Stage times are capped at `t_cap`: the
/// caller passes the float just before a stop the step lands on, so that no stage sees the right-hand
/// side beyond a discontinuity, and `f64::INFINITY` otherwise. `tmp` holds the last stage's argument on
/// return (for a FSAL tableau, the propagated solution). A non-finite stage argument gives
/// [`IntegrateError::NonFinite`], a failing evaluation [`IntegrateError::ModelFailure`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn explicit_stages<S: Scalar, F: OdeSystem<S> + ?Sized, const N: usize>(
    tableau: &ButcherTableau<N>,
    system: &F,
    t: f64,
    h: f64,
    t_cap: f64,
    x: &[S],
    k: &mut [S],
    tmp: &mut [S],
    first: usize,
    stats: &mut Stats,
) -> Result<(), IntegrateError> {
    let n = x.len();
    for i in first..N {
        let (done, rest) = k.split_at_mut(i * n);
        tmp.copy_from_slice(x);
        for (j, &a) in tableau.a[i][..i].iter().enumerate() {
            if a != 0.0 {
                let ha = S::splat(h * a);
                for (y, &kj) in tmp.iter_mut().zip(&done[j * n..(j + 1) * n]) {
                    *y += ha * kj;
                }
            }
        }
        let ti = (t + tableau.c[i] * h).min(t_cap);
        // A stage argument that is no longer finite means the step was too large (or the state blew
        // up); that is not the model's failure, and adaptive methods retry with a smaller step.
        if !tmp.iter().all(|v| v.all_finite()) {
            return Err(IntegrateError::NonFinite { t: ti });
        }
        stats.rhs_evals += 1;
        let status = system.rhs(ti, tmp, &mut rest[..n]);
        if !status.is_ok() {
            return Err(IntegrateError::ModelFailure { t: ti, status });
        }
    }
    Ok(())
}

/// `x + h * sum_j w_j k_j` into `out`.
pub(crate) fn combine<S: Scalar>(x: &[S], h: f64, w: &[f64], k: &[S], out: &mut [S]) {
    let n = x.len();
    out.copy_from_slice(x);
    for (j, &wj) in w.iter().enumerate() {
        if wj != 0.0 {
            let hw = S::splat(h * wj);
            for (o, &kj) in out.iter_mut().zip(&k[j * n..(j + 1) * n]) {
                *o += hw * kj;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Residuals of the order conditions up to order `p` (at most 5) for the weights `b`: one entry per
    /// rooted tree, `sum(b * Phi(tree)) - 1 / gamma(tree)`.
    fn order_residuals<const N: usize>(t: &ButcherTableau<N>, b: &[f64; N], p: u32) -> Vec<f64> {
        let a = &t.a;
        let c = &t.c;
        let dot = |u: &[f64; N], v: &[f64; N]| u.iter().zip(v).map(|(x, y)| x * y).sum::<f64>();
        let mul = |u: &[f64; N], v: &[f64; N]| core::array::from_fn::<f64, N, _>(|i| u[i] * v[i]);
        let amul = |v: &[f64; N]| core::array::from_fn::<f64, N, _>(|i| dot(&a[i], v));
        let ones = [1.0; N];
        let c2 = mul(c, c);
        let c3 = mul(&c2, c);
        let ac = amul(c);
        let ac2 = amul(&c2);
        let aac = amul(&ac);
        let mut r = vec![dot(b, &ones) - 1.0];
        if p >= 2 {
            r.push(dot(b, c) - 1.0 / 2.0);
        }
        if p >= 3 {
            r.push(dot(b, &c2) - 1.0 / 3.0);
            r.push(dot(b, &ac) - 1.0 / 6.0);
        }
        if p >= 4 {
            r.push(dot(b, &c3) - 1.0 / 4.0);
            r.push(dot(b, &mul(c, &ac)) - 1.0 / 8.0);
            r.push(dot(b, &ac2) - 1.0 / 12.0);
            r.push(dot(b, &aac) - 1.0 / 24.0);
        }
        if p >= 5 {
            r.push(dot(b, &mul(&c3, c)) - 1.0 / 5.0);
            r.push(dot(b, &mul(&c2, &ac)) - 1.0 / 10.0);
            r.push(dot(b, &mul(c, &ac2)) - 1.0 / 15.0);
            r.push(dot(b, &mul(c, &aac)) - 1.0 / 30.0);
            r.push(dot(b, &mul(&ac, &ac)) - 1.0 / 20.0);
            r.push(dot(b, &amul(&c3)) - 1.0 / 20.0);
            r.push(dot(b, &amul(&mul(c, &ac))) - 1.0 / 40.0);
            r.push(dot(b, &amul(&ac2)) - 1.0 / 60.0);
            r.push(dot(b, &amul(&aac)) - 1.0 / 120.0);
        }
        r
    }

    fn assert_consistent<const N: usize>(t: &ButcherTableau<N>) {
        for i in 0..N {
            let row: f64 = t.a[i].iter().sum();
            assert!((row - t.c[i]).abs() < 1e-15, "{}: row {i} sums to {row}, c = {}", t.name, t.c[i]);
            assert!(t.a[i][i..].iter().all(|&x| x == 0.0), "{}: row {i} is not explicit", t.name);
        }
        // The conditions are sums of a few dozen products of O(1) coefficients: 1e-14 allows for
        // their rounding and nothing else.
        for (tree, r) in order_residuals(t, &t.b, t.order).iter().enumerate() {
            assert!(r.abs() < 1e-14, "{}: order condition {tree} residual {r}", t.name);
        }
        if let (Some(b_hat), Some(p)) = (t.b_hat, t.embedded_order) {
            for (tree, r) in order_residuals(t, &b_hat, p).iter().enumerate() {
                assert!(r.abs() < 1e-14, "{}: embedded condition {tree} residual {r}", t.name);
            }
            // The embedded solution is of order p exactly: some condition of order p + 1 fails.
            let next = order_residuals(t, &b_hat, p + 1);
            assert!(next.iter().any(|r| r.abs() > 1e-6), "{}: embedded order is higher", t.name);
        }
    }

    #[test]
    fn rk4_satisfies_the_order_conditions_up_to_four() {
        assert_consistent(&RK4);
        // And not those of order five (so the convergence test measures a real 4).
        assert!(order_residuals(&RK4, &RK4.b, 5).iter().any(|r| r.abs() > 1e-3));
    }

    #[test]
    fn dopri5_satisfies_the_order_conditions_up_to_five_and_is_fsal() {
        assert_consistent(&DOPRI5);
        assert_eq!(DOPRI5.a[6], DOPRI5.b, "the last stage is at the propagated solution");
        assert_eq!(DOPRI5.b[6], 0.0);
    }

    #[test]
    fn combine_adds_weighted_stages() {
        let x = [1.0, 2.0];
        let k = [1.0, 0.0, 0.0, 1.0];
        let mut out = [0.0; 2];
        combine(&x, 0.5, &[2.0, 4.0], &k, &mut out);
        assert_eq!(out, [2.0, 4.0]);
    }
}
