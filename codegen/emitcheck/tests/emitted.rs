//! The emitted, compiled functions agree with the interpreter to 1e-12 relative, and SIMD lanes agree
//! with `f64`.

use mechgen_codegen::eval_dag;
use mechgen_codegen::testing::{SplitMix, random_expr};
use mechgen_codegen::{Pool, SymbolKind};
use mechgen_emitcheck::{COUNT, FUNCTIONS, FUNCTIONS_X4, SEED};
use mechgen_runtime::Scalar;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * 1f64.max(a.abs()).max(b.abs())
}

#[test]
fn emitted_code_matches_interpreter() {
    let mut pool = Pool::new();
    let vars: Vec<_> = ["x", "y", "z"].iter().map(|n| pool.declare(n, SymbolKind::Coordinate).unwrap()).collect();
    let mut points = SplitMix(42);
    let mut compared = 0;
    for (k, function) in FUNCTIONS.iter().enumerate() {
        let mut rng = SplitMix(SEED + k as u64);
        let e = random_expr(&mut pool, &mut rng, &vars, 5);
        let d = pool.diff(e, vars[0]).unwrap();
        for _ in 0..20 {
            let pt = [points.uniform(-1.5, 1.5), points.uniform(-1.5, 1.5), points.uniform(-1.5, 1.5)];
            let env = |s| vars.iter().position(|&v| v == s).map(|i| pt[i]);
            let want = [eval_dag(&pool, e, &env).unwrap(), eval_dag(&pool, d, &env).unwrap()];
            let got = function(&pt);
            for j in 0..2 {
                if !want[j].is_finite() || want[j].abs() > 1e12 {
                    continue;
                }
                assert!(
                    close(got[j], want[j], 1e-12),
                    "function {k} output {j} at {pt:?}: emitted {} vs interpreted {} for {}",
                    got[j],
                    want[j],
                    pool.print(if j == 0 { e } else { d })
                );
                compared += 1;
            }
        }
    }
    assert!(compared > COUNT * 30, "too few finite comparisons: {compared}");
}

#[test]
fn simd_lanes_match_f64() {
    let mut points = SplitMix(7);
    for (k, (simd, scalar)) in FUNCTIONS_X4.iter().zip(FUNCTIONS.iter()).enumerate() {
        let pts: Vec<[f64; 3]> =
            (0..4).map(|_| [points.uniform(-1.5, 1.5), points.uniform(-1.5, 1.5), points.uniform(-1.5, 1.5)]).collect();
        let lanes: [wide::f64x4; 3] =
            core::array::from_fn(|i| wide::f64x4::from([pts[0][i], pts[1][i], pts[2][i], pts[3][i]]));
        let got = simd(&lanes);
        for (lane, pt) in pts.iter().enumerate() {
            let want = scalar(pt);
            for j in 0..2 {
                let g = got[j].lane(lane);
                if !want[j].is_finite() || want[j].abs() > 1e12 {
                    continue;
                }
                // wide's transcendental functions are not libm's: allow a few ulps of difference.
                assert!(close(g, want[j], 1e-11), "function {k} lane {lane} output {j}: simd {g} vs f64 {}", want[j]);
            }
        }
    }
}
