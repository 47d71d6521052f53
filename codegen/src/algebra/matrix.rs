//! Dense symbolic linear algebra on small matrices of expressions: determinants, adjugates (so that
//! `A^-1 = adj(A) / det(A)` shares one determinant), and an unrolled LDLᵀ solve.

use crate::expr::{AlgebraError, ExprId, Pool};

/// The determinant and the adjugate of a square matrix of expressions (`n <= 3`), so that
/// `A^-1 = adj / det`.
#[allow(clippy::needless_range_loop)] // Cofactor formulas read best with explicit indices.
pub fn adjugate(pool: &mut Pool, a: &[Vec<ExprId>]) -> Result<(ExprId, Vec<Vec<ExprId>>), AlgebraError> {
    let n = a.len();
    let minor = |pool: &mut Pool, skip_r: usize, skip_c: usize| -> Result<ExprId, AlgebraError> {
        let m: Vec<Vec<ExprId>> = (0..n)
            .filter(|&r| r != skip_r)
            .map(|r| (0..n).filter(|&c| c != skip_c).map(|c| a[r][c]).collect())
            .collect();
        determinant(pool, &m)
    };
    let det = determinant(pool, a)?;
    let mut adj = vec![vec![pool.zero(); n]; n];
    if n == 1 {
        adj[0][0] = pool.one();
        return Ok((det, adj));
    }
    for r in 0..n {
        for c in 0..n {
            let m = minor(pool, r, c)?;
            // adj[c][r] = (-1)^(r+c) M_rc
            adj[c][r] = if (r + c) % 2 == 0 { m } else { pool.neg(m) };
        }
    }
    Ok((det, adj))
}

/// The determinant by cofactor expansion along the first row.
pub fn determinant(pool: &mut Pool, a: &[Vec<ExprId>]) -> Result<ExprId, AlgebraError> {
    let n = a.len();
    match n {
        0 => Ok(pool.one()),
        1 => Ok(a[0][0]),
        2 => {
            let p = pool.mul2(a[0][0], a[1][1]);
            let q = pool.mul2(a[0][1], a[1][0]);
            Ok(pool.sub(p, q))
        }
        _ => {
            let mut terms = Vec::with_capacity(n);
            for c in 0..n {
                let m: Vec<Vec<ExprId>> =
                    (1..n).map(|r| (0..n).filter(|&k| k != c).map(|k| a[r][k]).collect()).collect();
                let d = determinant(pool, &m)?;
                let t = pool.mul2(a[0][c], d);
                terms.push(if c % 2 == 0 { t } else { pool.neg(t) });
            }
            Ok(pool.add(&terms))
        }
    }
}

/// The unrolled LDLᵀ solve of `M x = -h` for a symmetric `M` (`m`, by rows) with `M = L D Lᵀ`, unit lower
/// `L`: `L y = -h`, `D z = y`, `Lᵀ x = z`. The entries `D_i`, `L_i_j` and the solution `<name>_ddot_solved`
/// are named intermediates (`names` are the unknowns' names). Returns the solution and the pivots `D`.
///
/// Structural zeros are kept out: an entry of `L` that is 0 whatever the values (no entry of `M` and no
/// fill-in from earlier columns) is not named and takes no part in the sums, so a banded or diagonal
/// `M` (a chain of masses) costs its nonzeros, not `n³`.
#[allow(clippy::needless_range_loop)] // Matrix formulas read best with explicit indices.
pub fn ldlt_solve(
    pool: &mut Pool,
    m: &[Vec<ExprId>],
    h: &[ExprId],
    names: &[String],
) -> Result<(Vec<ExprId>, Vec<ExprId>), AlgebraError> {
    let n = m.len();
    let zero = pool.zero();
    let mut l = vec![vec![zero; n]; n];
    // The columns `k < i` of row `i` of `L` that are not 0, increasing, and the rows `i > k` of column
    // `k`, increasing.
    let mut row_nz: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut col_nz: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut d = vec![zero; n];
    let mut dinv = vec![zero; n];
    for j in 0..n {
        let mut terms = vec![m[j][j]];
        for &k in &row_nz[j] {
            let t = pool.mul(&[l[j][k], l[j][k], d[k]]);
            terms.push(pool.neg(t));
        }
        let dj = pool.add(&terms);
        let s = pool.fresh_intermediate(&format!("D_{}", names[j]), dj);
        d[j] = pool.sym(s);
        dinv[j] = pool.powi(d[j], -1)?;
        for i in j + 1..n {
            if m[i][j] == zero && !row_nz[i].iter().any(|&k| l[j][k] != zero) {
                continue;
            }
            let mut terms = vec![m[i][j]];
            for &k in &row_nz[i] {
                if l[j][k] == zero {
                    continue;
                }
                let t = pool.mul(&[l[i][k], l[j][k], d[k]]);
                terms.push(pool.neg(t));
            }
            let s = pool.add(&terms);
            if s == zero {
                continue;
            }
            let lij = pool.mul2(s, dinv[j]);
            let sym = pool.fresh_intermediate(&format!("L_{}_{}", names[i], names[j]), lij);
            l[i][j] = pool.sym(sym);
            row_nz[i].push(j);
            col_nz[j].push(i);
        }
    }
    let mut y = vec![zero; n];
    for i in 0..n {
        let mut terms = vec![pool.neg(h[i])];
        for &k in &row_nz[i] {
            let t = pool.mul2(l[i][k], y[k]);
            terms.push(pool.neg(t));
        }
        y[i] = pool.add(&terms);
    }
    let mut x = vec![zero; n];
    for i in (0..n).rev() {
        let mut terms = vec![pool.mul2(y[i], dinv[i])];
        for &k in &col_nz[i] {
            let t = pool.mul2(l[k][i], x[k]);
            terms.push(pool.neg(t));
        }
        let xi = pool.add(&terms);
        let s = pool.fresh_intermediate(&format!("{}_ddot_solved", names[i]), xi);
        x[i] = pool.sym(s);
    }
    Ok((x, d))
}
