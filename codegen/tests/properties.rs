//! Property tests on random expression trees: every transformation preserves the value, derivatives
//! agree with finite differences, lowering agrees with the interpreter, and the parser never panics.

use mechgen_codegen::eval_dag;
use mechgen_codegen::lower;
use mechgen_codegen::testing::{SplitMix, random_expr_with};
use mechgen_codegen::{ExprId, Pool, SymbolId, SymbolKind};
use proptest::prelude::*;

fn setup(seed: u64, depth: u32) -> (Pool, Vec<SymbolId>, ExprId) {
    setup_with(seed, depth, 5)
}

fn setup_with(seed: u64, depth: u32, max_pow: u64) -> (Pool, Vec<SymbolId>, ExprId) {
    let mut pool = Pool::new();
    let vars: Vec<SymbolId> =
        ["x", "y", "z"].iter().map(|n| pool.declare(n, SymbolKind::Coordinate).unwrap()).collect();
    let mut rng = SplitMix(seed);
    let e = random_expr_with(&mut pool, &mut rng, &vars, depth, max_pow);
    (pool, vars, e)
}

fn eval_at(pool: &Pool, e: ExprId, vars: &[SymbolId], point: &[f64]) -> f64 {
    eval_dag(pool, e, &|s| vars.iter().position(|&v| v == s).map(|i| point[i])).unwrap()
}

/// `|a - b| <= tol * max(1, |a|, |b|)`; both non-finite in the same way also agree.
fn close(a: f64, b: f64, tol: f64) -> bool {
    if !a.is_finite() || !b.is_finite() {
        return a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    }
    (a - b).abs() <= tol * 1f64.max(a.abs()).max(b.abs())
}

/// True when the value is moderate enough that the comparison is meaningful.
fn moderate(v: f64) -> bool {
    v.is_finite() && v.abs() < 1e8
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    #[test]
    fn derivative_matches_finite_differences(seed in any::<u64>(), x in -1.5..1.5f64, y in -1.5..1.5f64, z in -1.5..1.5f64) {
        let (mut pool, vars, e) = setup(seed, 4);
        let d = pool.diff(e, vars[0]).unwrap();
        let f = |dx: f64| eval_at(&pool, e, &vars, &[x + dx, y, z]);
        let f0 = f(0.0);
        prop_assume!(moderate(f0));
        // Five-point stencil: error O(h^4), rounding O(eps/h). Where two step sizes disagree the
        // function varies too fast for finite differences at this point, and the case says nothing.
        let stencil = |h: f64| (f(-2.0 * h) - 8.0 * f(-h) + 8.0 * f(h) - f(2.0 * h)) / (12.0 * h);
        let (coarse, fd) = (stencil(2e-3), stencil(1e-3));
        let exact = eval_at(&pool, d, &vars, &[x, y, z]);
        prop_assume!(moderate(fd) && moderate(exact));
        prop_assume!(close(coarse, fd, 1e-7 * 1f64.max(f0.abs())));
        prop_assert!(close(exact, fd, 1e-6 * 1f64.max(f0.abs())), "d/dx {} = {} at ({x},{y},{z}): exact {exact}, fd {fd}", pool.print(e), pool.print(d));
    }

    #[test]
    fn transformations_preserve_value(seed in any::<u64>(), x in -1.5..1.5f64, y in -1.5..1.5f64, z in -1.5..1.5f64) {
        // Small powers and depth: expansion is exponential in both.
        let (mut pool, vars, e) = setup_with(seed, 3, 2);
        prop_assume!(pool.dag_size(e) <= 60);
        let pt = [x, y, z];
        let v = eval_at(&pool, e, &vars, &pt);
        prop_assume!(moderate(v));
        let expanded = pool.expand(e).unwrap();
        prop_assert!(close(eval_at(&pool, expanded, &vars, &pt), v, 1e-9), "expand of {}", pool.print(e));
        let collected = pool.collected(e, vars[1]).unwrap();
        prop_assert!(close(eval_at(&pool, collected, &vars, &pt), v, 1e-9), "collect of {}", pool.print(e));
        // Substituting x -> (x + y) - y is the identity.
        let xs = pool.sym(vars[0]);
        let ys = pool.sym(vars[1]);
        let xy = pool.add2(xs, ys);
        let back = pool.sub(xy, ys);
        let same = pool.subst(e, &[(vars[0], back)]).unwrap();
        prop_assert_eq!(same, e);
    }

    #[test]
    fn rational_normal_form_preserves_value(seed in any::<u64>(), x in -1.5..1.5f64, y in -1.5..1.5f64, z in -1.5..1.5f64) {
        let (mut pool, vars, e) = setup_with(seed, 3, 2);
        // The polynomial GCD is exponential in the worst case: keep the trees small so every case is
        // quick (a rare large one once ran for minutes).
        prop_assume!(pool.dag_size(e) <= 40);
        let pt = [x, y, z];
        let v = eval_at(&pool, e, &vars, &pt);
        prop_assume!(moderate(v));
        let r = pool.rational_normal_form(e).unwrap();
        let w = eval_at(&pool, r, &vars, &pt);
        prop_assert!(close(w, v, 1e-8), "rnf of {} is {}: {v} vs {w}", pool.print(e), pool.print(r));
    }

    #[test]
    fn lowering_matches_interpreter(seed in any::<u64>(), x in -1.5..1.5f64, y in -1.5..1.5f64, z in -1.5..1.5f64) {
        let (mut pool, vars, e) = setup(seed, 5);
        let d = pool.diff(e, vars[2]).unwrap();
        let pt = [x, y, z];
        let ssa = lower(&pool, &vars, &[("f".into(), e), ("df".into(), d)]).unwrap();
        let out = ssa.eval(&pt);
        let v = eval_at(&pool, e, &vars, &pt);
        let dv = eval_at(&pool, d, &vars, &pt);
        // Where a change of 1e-14 in one coordinate (relative to max(1, |coordinate|), the scale `close`
        // uses) moves the values by more than 1e-12 (sin of a huge power, say), the rounding of
        // intermediates alone separates two evaluation orders (the lowering sums in balanced trees, the
        // interpreter left to right): such cases say nothing. Each coordinate is nudged on its own, so
        // effects cannot cancel between them; a purely relative nudge would miss small coordinates.
        for i in 0..3 {
            let mut nudged = pt;
            nudged[i] += 1e-14 * nudged[i].abs().max(1.0);
            prop_assume!(close(eval_at(&pool, e, &vars, &nudged), v, 1e-12));
            prop_assume!(close(eval_at(&pool, d, &vars, &nudged), dv, 1e-12));
        }
        prop_assert!(close(out[0], v, 1e-12), "{}: ssa {} vs dag {v}", pool.print(e), out[0]);
        prop_assert!(close(out[1], dv, 1e-12), "d {}: ssa {} vs dag {dv}", pool.print(e), out[1]);
    }

    #[test]
    fn print_parse_round_trip(seed in any::<u64>()) {
        let (mut pool, _, e) = setup(seed, 5);
        let text = pool.print(e);
        let back = pool.parse(&text).unwrap();
        prop_assert_eq!(back, e, "{}", text);
    }

    #[test]
    fn parser_never_panics(text in "[-+*/^()., xyz0-9a-z$]{0,40}") {
        let mut pool = Pool::new();
        let _ = pool.parse(&text);
    }

    #[test]
    fn parser_never_panics_on_any_string(text in any::<String>()) {
        let mut pool = Pool::new();
        let _ = pool.parse(&text);
    }

    #[test]
    fn linear_solve_satisfies_equations(seed in any::<u64>(), x in -1.5..1.5f64) {
        // A random 3x3 system with polynomial coefficients in x.
        let mut pool = Pool::new();
        let xv = pool.declare("x", SymbolKind::Parameter).unwrap();
        let unknowns: Vec<SymbolId> = ["u0", "u1", "u2"].iter().map(|n| pool.declare(n, SymbolKind::Parameter).unwrap()).collect();
        let mut rng = SplitMix(seed);
        let mut eqs = Vec::new();
        for _ in 0..3 {
            let mut terms = Vec::new();
            for &u in &unknowns {
                let c = rng.below(7) as i64 - 3;
                let d = rng.below(3) as i64;
                let xe = pool.sym(xv);
                let xd = pool.powi(xe, d).unwrap();
                let k = pool.int(c);
                let one = pool.one();
                let kx = pool.mul2(k, xd);
                let coef = pool.add2(kx, one);
                let ue = pool.sym(u);
                terms.push(pool.mul2(coef, ue));
            }
            let b = pool.int(rng.below(5) as i64 - 2);
            terms.push(b);
            eqs.push(pool.add(&terms));
        }
        match pool.solve_linear(&eqs, &unknowns) {
            Ok(sol) => {
                let vals = sol.values(&mut pool).unwrap();
                let env_vals: Vec<f64> = vals.iter().map(|&v| eval_dag(&pool, v, &|s| (s == xv).then_some(x)).unwrap()).collect();
                prop_assume!(env_vals.iter().all(|v| moderate(*v)));
                for &eq in &eqs {
                    let r = eval_dag(&pool, eq, &|s| {
                        if s == xv { Some(x) } else { unknowns.iter().position(|&u| u == s).map(|i| env_vals[i]) }
                    }).unwrap();
                    let scale = env_vals.iter().fold(1f64, |m, v| m.max(v.abs())) * (1.0 + x.abs()).powi(2) * 4.0;
                    prop_assert!(r.abs() <= 1e-9 * scale, "residual {r}");
                }
            }
            Err(e) => {
                // A singular random system: its determinant must vanish identically.
                prop_assert!(matches!(e, mechgen_codegen::algebra::SolveError::Singular { .. } | mechgen_codegen::algebra::SolveError::Inconsistent { .. }), "{e:?}");
            }
        }
    }
}
