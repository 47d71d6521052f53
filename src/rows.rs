//! A model evaluated at many states at once: the rows of a state table in SIMD lanes on every core.
//!
//! Row `r` of the table is `[q, q_dot, u, u_dot]` (the `2n + 2m` numbers `mechgen eval` reads), at
//! `t = 0`. Four rows at a time go into the lanes of a `wide::f64x4` (the lanes compute the same IEEE
//! operations as `f64`, so every row's result is the one of an `f64` evaluation, bit for bit), and
//! blocks of rows are spread over a rayon pool. A vector whose status is not OK is evaluated again row
//! by row in `f64`, and a row that fails there gets NaN in every column, so a bad state never hides in
//! its neighbours' numbers.

use rayon::prelude::*;
use wide::f64x4;

use crate::registry::Family;
use mechgen_runtime::{Model, Scalar};

/// Rows per work item of the pool.
const BLOCK: usize = 2048;

/// What to evaluate at each row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The accelerations of the coordinates (`n` columns).
    Accelerations,
    /// The declared outputs (one column each).
    Outputs,
}

/// Why rows could not be evaluated. Every message is one line.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RowsError {
    /// The states are not whole rows of the model.
    #[error("states of model `{model}` have {width} columns ([q, q_dot, u, u_dot]); got {len} numbers, not a multiple")]
    Shape {
        /// The model.
        model: &'static str,
        /// Columns a row needs.
        width: usize,
        /// Numbers given.
        len: usize,
    },
    /// The output buffer has the wrong size.
    #[error("the result needs {needed} numbers; the buffer has {len}")]
    Output {
        /// Numbers needed.
        needed: usize,
        /// Numbers in the buffer.
        len: usize,
    },
    /// The model was registered without its family of scalar types.
    #[error("model `{model}` is registered for single runs only (no batches)")]
    NotBatched {
        /// The model.
        model: &'static str,
    },
    /// The thread pool could not start.
    #[error("cannot start the thread pool: {0}")]
    ThreadPool(String),
}

/// The columns a row of `M`'s states has: `2n + 2m`.
pub fn width(info: &mechgen_runtime::ModelInfo) -> usize {
    2 * (info.coordinates.len() + info.inputs.len())
}

/// The columns of the result of `quantity` for a model described by `info`.
pub fn columns(info: &mechgen_runtime::ModelInfo, quantity: Quantity) -> usize {
    match quantity {
        Quantity::Accelerations => info.coordinates.len(),
        Quantity::Outputs => info.outputs.len(),
    }
}

/// Evaluates `quantity` of `M` with parameter `values` at every row of `states` into `out` (see the
/// module docs), on `threads` threads: 1 on the caller's, 0 on rayon's global pool (one per core), `n`
/// on a pool of `n`.
pub(crate) fn evaluate<M: Family>(
    values: &[f64],
    states: &[f64],
    quantity: Quantity,
    out: &mut [f64],
    threads: usize,
) -> Result<(), RowsError> {
    let info = M::INFO;
    let (width, cols) = (width(info), columns(info, quantity));
    if width == 0 || !states.len().is_multiple_of(width) {
        return Err(RowsError::Shape { model: info.name, width, len: states.len() });
    }
    let rows = states.len() / width;
    if out.len() != rows * cols {
        return Err(RowsError::Output { needed: rows * cols, len: out.len() });
    }
    let mut scalar = M::default();
    let mut lanes = <M::At<f64x4>>::default();
    for (i, &v) in values.iter().enumerate().take(info.parameters.len()) {
        <M as Model<f64>>::set_param(&mut scalar, i, v);
        lanes.set_param(i, f64x4::splat(v));
    }
    if cols == 0 {
        return Ok(());
    }
    let work = |(states, out): (&[f64], &mut [f64])| block(&scalar, &lanes, quantity, states, out);
    match threads {
        1 => states.chunks(BLOCK * width).zip(out.chunks_mut(BLOCK * cols)).for_each(work),
        0 => states.par_chunks(BLOCK * width).zip(out.par_chunks_mut(BLOCK * cols)).for_each(work),
        n => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| RowsError::ThreadPool(e.to_string()))?
            .install(|| states.par_chunks(BLOCK * width).zip(out.par_chunks_mut(BLOCK * cols)).for_each(work)),
    }
    Ok(())
}

/// One block of rows: four at a time in lanes, the rest (and any failing vector) row by row.
fn block<M: Family>(scalar: &M, lanes: &M::At<f64x4>, quantity: Quantity, states: &[f64], out: &mut [f64]) {
    let info = M::INFO;
    let (n, m) = (info.coordinates.len(), info.inputs.len());
    let (width, cols) = (width(info), columns(info, quantity));
    let mut x = vec![f64x4::splat(0.0); width];
    let mut y = vec![f64x4::splat(0.0); cols];
    let mut column = [0.0; 4];
    let mut quads = states.chunks_exact(4 * width).zip(out.chunks_exact_mut(4 * cols));
    for (rows, results) in &mut quads {
        for (j, slot) in x.iter_mut().enumerate() {
            for (lane, c) in column.iter_mut().enumerate() {
                *c = rows[lane * width + j];
            }
            *slot = f64x4::from_lanes(&column);
        }
        let (q, rest) = x.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let (u, ud) = rest.split_at(m);
        let status = match quantity {
            Quantity::Accelerations => lanes.accelerations(f64x4::splat(0.0), q, qd, u, ud, &mut y),
            Quantity::Outputs => lanes.outputs(f64x4::splat(0.0), q, qd, u, ud, &mut y),
        };
        if status.is_ok() {
            for (j, v) in y.iter().enumerate() {
                for lane in 0..4 {
                    results[lane * cols + j] = v.lane(lane);
                }
            }
        } else {
            for (row, result) in rows.chunks_exact(width).zip(results.chunks_exact_mut(cols)) {
                single(scalar, quantity, row, result);
            }
        }
    }
    let rest = states.len() / width % 4;
    let (rows, results) = (&states[states.len() - rest * width..], out.len() - rest * cols);
    for (row, result) in rows.chunks_exact(width).zip(out[results..].chunks_exact_mut(cols)) {
        single(scalar, quantity, row, result);
    }
}

/// One row in `f64`; NaN in every column when the model fails there.
fn single<M: Model<f64>>(model: &M, quantity: Quantity, row: &[f64], out: &mut [f64]) {
    let info = M::INFO;
    let (n, m) = (info.coordinates.len(), info.inputs.len());
    let (q, rest) = row.split_at(n);
    let (qd, rest) = rest.split_at(n);
    let (u, ud) = rest.split_at(m);
    let status = match quantity {
        Quantity::Accelerations => model.accelerations(0.0, q, qd, u, ud, out),
        Quantity::Outputs => model.outputs(0.0, q, qd, u, ud, out),
    };
    if !status.is_ok() {
        out.fill(f64::NAN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mechgen_runtime::models::QuarterCar;

    #[test]
    fn rows_of_the_linear_quarter_car_are_its_equations_of_motion() {
        // ms zs'' = -ks (zs - zu) - cs (zs' - zu'); mu zu'' = ks (zs - zu) + cs (zs' - zu') - kt (zu - zr)
        // - ct (zu' - zr'), with the parameters set below.
        let (ms, mu, ks, cs, kt, ct) = (400.0, 40.0, 30000.0, 2000.0, 200000.0, 100.0);
        let values = [ms, mu, ks, cs, kt, ct];
        let rows = 4 * 3 + 3; // three full vectors and a remainder
        let states: Vec<f64> = (0..rows * 6).map(|i| ((i * 37 % 101) as f64 - 50.0) * 1e-3).collect();
        let mut out = vec![0.0; rows * 2];
        for threads in [1, 0, 2] {
            evaluate::<QuarterCar<f64>>(&values, &states, Quantity::Accelerations, &mut out, threads).unwrap();
            for (r, s) in states.chunks(6).enumerate() {
                let (zs, zu, zsd, zud, zr, zrd) = (s[0], s[1], s[2], s[3], s[4], s[5]);
                let suspension = ks * (zs - zu) + cs * (zsd - zud);
                let tyre = kt * (zu - zr) + ct * (zud - zrd);
                let expected = [-suspension / ms, (suspension - tyre) / mu];
                for j in 0..2 {
                    let got = out[r * 2 + j];
                    assert!((got - expected[j]).abs() <= 1e-12 * expected[j].abs().max(1.0), "row {r}: {got}");
                }
            }
        }
        let e = evaluate::<QuarterCar<f64>>(&values, &states[1..], Quantity::Accelerations, &mut out, 1).unwrap_err();
        assert!(e.to_string().contains("have 6 columns"), "{e}");
    }
}
