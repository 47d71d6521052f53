//! Small floating-point helpers of the generator: a dense solve, rounding to significant digits, exact
//! rationals of floats and small rationals near them. They run at generation time only.

use crate::expr::{Rational, int, ratio};

/// The squared Euclidean norm.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// Solves the small dense system `a x = b` by Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
pub fn solve_dense(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col] == 0.0 || !a[pivot][col].is_finite() {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let tail: f64 = (row + 1..n).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - tail) / a[row][row];
    }
    Some(x)
}

/// `v` rounded to `digits` significant decimal digits.
pub fn round_significant(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - e);
    (v * scale).round() / scale
}

/// The exact rational of an `f64`.
pub fn exact_f64(v: f64) -> Rational {
    Rational::from_float(v).unwrap_or_default()
}

/// A rational with a small denominator near `v` (continued fractions), for a combination such as
/// `zu - zs` read off floating-point gradients; the caller proves it symbolically.
pub fn small_rational(v: f64) -> Rational {
    let (mut h0, mut h1, mut k0, mut k1) = (0i64, 1i64, 1i64, 0i64);
    let mut x = v;
    for _ in 0..12 {
        let a = x.floor();
        if a.abs() > 1e9 {
            break;
        }
        let a = a as i64;
        let (h2, k2) = (a * h1 + h0, a * k1 + k0);
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        if k1 != 0 && (h1 as f64 / k1 as f64 - v).abs() < 1e-12 * v.abs().max(1.0) {
            break;
        }
        let frac = x - a as f64;
        if frac.abs() < 1e-12 {
            break;
        }
        x = 1.0 / frac;
    }
    if k1 == 0 { int(0) } else { ratio(h1, k1) }
}
