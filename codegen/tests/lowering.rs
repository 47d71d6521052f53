//! Lowering and emission: shared reciprocals, constant folding, dead code, user names, operation counts,
//! and snapshots of the SSA list and the pretty-printed Rust of a small mechanism-like function.

use mechgen_codegen::{EmitOptions, Inst, OpCount, emit_array_fn, lower, pretty};
use mechgen_codegen::{Pool, SymbolId, SymbolKind};

fn coords(p: &mut Pool, names: &[&str]) -> Vec<SymbolId> {
    names.iter().map(|n| p.declare(n, SymbolKind::Coordinate).unwrap()).collect()
}

#[test]
fn shared_denominator_is_one_reciprocal() {
    let mut p = Pool::new();
    let v = coords(&mut p, &["a", "b", "x", "y", "z"]);
    let outs: Vec<(String, _)> = ["x/(a + b)", "y/(a + b)", "2*z/(a + b)"]
        .iter()
        .enumerate()
        .map(|(i, s)| (format!("o{i}"), p.parse(s).unwrap()))
        .collect();
    let ssa = lower(&p, &v, &outs).unwrap();
    let c = ssa.op_count();
    assert_eq!(c.div, 1, "one reciprocal for three uses:\n{ssa}");
    assert!(ssa.insts.iter().any(|i| matches!(i, Inst::Recip(_))));
    assert_eq!(c.mul, 4, "three multiplications by the reciprocal and one by 2:\n{ssa}");
    assert_eq!(c.add, 1);
}

#[test]
fn single_use_denominator_is_one_division() {
    let mut p = Pool::new();
    let v = coords(&mut p, &["a", "b", "x", "y"]);
    let e = p.parse("x*y/(a*b)").unwrap();
    let ssa = lower(&p, &v, &[("f".into(), e)]).unwrap();
    assert_eq!(ssa.op_count(), OpCount { add: 0, mul: 2, div: 1, sqrt: 0, trig: 0, other: 0 }, "{ssa}");
    assert!(!ssa.insts.iter().any(|i| matches!(i, Inst::Recip(_))));
}

#[test]
fn constants_fold_and_dead_code_goes() {
    let mut p = Pool::new();
    let v = coords(&mut p, &["x", "y"]);
    let c = p.parse("sqrt(2)*3").unwrap();
    p.declare_constant("c", c).unwrap();
    let e = p.parse("c*x + sin(0.5)").unwrap();
    let _unused = p.parse("exp(y)*y^7").unwrap();
    let ssa = lower(&p, &v, &[("f".into(), e)]).unwrap();
    assert_eq!(ssa.op_count(), OpCount { add: 1, mul: 1, div: 0, sqrt: 0, trig: 0, other: 0 }, "{ssa}");
    let consts: Vec<f64> =
        ssa.insts.iter().filter_map(|i| if let Inst::Const(k) = i { Some(*k) } else { None }).collect();
    assert!(consts.contains(&(3.0 * 2f64.sqrt())), "{consts:?}");
    assert!(consts.contains(&0.5f64.sin()), "{consts:?}");
    // The unused input `y` is dropped as dead code.
    assert_eq!(ssa.insts.iter().filter(|i| matches!(i, Inst::Input(_))).count(), 1);
}

#[test]
fn integer_powers_are_multiplications() {
    let mut p = Pool::new();
    let v = coords(&mut p, &["x"]);
    let e = p.parse("x^8 + x^3 + x^(5/2) + 1/x^2").unwrap();
    let ssa = lower(&p, &v, &[("f".into(), e)]).unwrap();
    let c = ssa.op_count();
    assert_eq!((c.sqrt, c.other), (1, 0), "x^(5/2) is x^2*sqrt(x), no powf:\n{ssa}");
    // x^2, x^4, x^8 by squaring; x^3 = x^2*x; x^2*sqrt(x); 1/x^2 reuses x^2.
    assert_eq!(c.mul, 5, "{ssa}");
    assert_eq!(c.div, 1, "{ssa}");
}

#[test]
fn sin_and_cos_of_one_argument_are_one_sin_cos() {
    let mut p = Pool::new();
    let v = coords(&mut p, &["b"]);
    let e = p.parse("sin(b)*x0 + cos(b)").unwrap();
    let x0 = p.lookup("x0").unwrap();
    let ssa = lower(&p, &[v[0], x0], &[("f".into(), e)]).unwrap();
    assert_eq!(ssa.op_count().trig, 1, "{ssa}");
    let code = pretty(&emit_array_fn(&ssa, "f", &EmitOptions::default()).unwrap()).unwrap();
    assert!(code.contains("sin_cos(b)"), "{code}");
}

/// The strut of the paper model in its exact limit (docs/mcpherson.md#the-shipped-paper-model-in-closed-form), with named groupings.
fn strut(p: &mut Pool) -> (Vec<SymbolId>, Vec<(String, mechgen_codegen::ExprId)>) {
    let zs = p.declare("zs", SymbolKind::Coordinate).unwrap();
    let zs_dot = p.declare("zs_dot", SymbolKind::Velocity).unwrap();
    let ks = p.declare("ks", SymbolKind::Parameter).unwrap();
    let bs = p.declare("bs", SymbolKind::Parameter).unwrap();
    for (name, text) in [("YP0", "0.2490"), ("ZP0", "-0.0608"), ("YM0", "0.2049"), ("ZM0", "0.5249")] {
        let v = p.parse(text).unwrap();
        p.declare_constant(name, v).unwrap();
    }
    let k = p.parse("2*(YP0*ZM0 - ZP0*YM0)").unwrap();
    p.declare_constant("k", k).unwrap();
    let l03 = p.parse("sqrt((YP0 - YM0)^2 + (ZP0 - ZM0)^2)").unwrap();
    p.declare_constant("L03", l03).unwrap();
    let b = p.parse("L03^2 + k*zs/YP0").unwrap();
    p.declare_intermediate("B", b).unwrap();
    let l = p.parse("sqrt(B) - L03").unwrap();
    p.declare_intermediate("l", l).unwrap();
    let l_sym = p.lookup("l").unwrap();
    let l_e = p.sym(l_sym);
    let dl = p.diff(l_e, zs).unwrap();
    let force = p.parse("ks*l").unwrap();
    let bs_e = p.sym(bs);
    let zd = p.sym(zs_dot);
    let damp = p.mul(&[bs_e, dl, dl, zd]);
    let fl = p.mul2(force, dl);
    let total = p.add2(fl, damp);
    (vec![zs, zs_dot, ks, bs], vec![("strut_force".into(), total), ("l".into(), l_e)])
}

#[test]
fn snapshot_of_ssa_and_emitted_rust() {
    let mut p = Pool::new();
    let (inputs, outputs) = strut(&mut p);
    let ssa = lower(&p, &inputs, &outputs).unwrap();
    let text = format!("{}\n# {}\n", ssa, ssa.op_count());
    insta::assert_snapshot!("strut_ssa", text);
    let code = pretty(&emit_array_fn(&ssa, "strut", &EmitOptions::default()).unwrap()).unwrap();
    insta::assert_snapshot!("strut_rust", code);
    // The user's names survive into both.
    assert!(text.contains("let B = ") && text.contains("let l = "), "{text}");
    assert!(code.contains("let B: S") && code.contains("let l: S"), "{code}");
}

#[test]
fn numbering_is_deterministic() {
    let texts: Vec<String> = (0..3)
        .map(|_| {
            let mut p = Pool::new();
            let (inputs, outputs) = strut(&mut p);
            lower(&p, &inputs, &outputs).unwrap().to_string()
        })
        .collect();
    assert_eq!(texts[0], texts[1]);
    assert_eq!(texts[1], texts[2]);
}

/// Evaluates `e` in the interpreter at `point` (one value per symbol of `v`).
fn dag_value(p: &Pool, e: mechgen_codegen::ExprId, v: &[SymbolId], point: &[f64]) -> f64 {
    mechgen_codegen::eval_dag(p, e, &|s| v.iter().position(|&x| x == s).map(|i| point[i])).unwrap()
}

#[test]
fn a_value_divided_by_b_and_by_its_root_costs_one_division() {
    let mut p = Pool::new();
    let v = coords(&mut p, &["b", "x", "y"]);
    let f = p.parse("x/b + y/sqrt(b)").unwrap();
    let ssa = lower(&p, &v, &[("f".into(), f)]).unwrap();
    let c = ssa.op_count();
    assert_eq!((c.div, c.sqrt), (1, 1), "{ssa}");
    for point in [[2.0, 3.0, -5.0], [0.37, -1.25, 4.5], [1e3, 7.0, 0.1]] {
        let (got, want) = (ssa.eval(&point)[0], dag_value(&p, f, &v, &point));
        assert!((got - want).abs() <= 4.0 * f64::EPSILON * want.abs(), "{got} vs {want}");
    }
}

#[test]
fn scales_of_scales_fold_into_one_product() {
    let mut p = Pool::new();
    let v = coords(&mut p, &["zs"]);
    // theta_ccw = c zs, theta = -theta_ccw, B = L + k theta: one product, as if written k c zs.
    let tc = p.parse("-4.016064257028113*zs").unwrap();
    let tcs = p.declare_intermediate("theta_ccw", tc).unwrap();
    let tce = p.sym(tcs);
    let theta = p.neg(tce);
    let ths = p.declare_intermediate("theta", theta).unwrap();
    let the = p.sym(ths);
    let k = p.parse("0.28631604").unwrap();
    let l = p.parse("0.3449893").unwrap();
    let kt = p.mul2(k, the);
    let b = p.add2(l, kt);
    let ssa = lower(&p, &v, &[("B".into(), b)]).unwrap();
    assert_eq!(ssa.op_count(), OpCount { add: 1, mul: 1, div: 0, sqrt: 0, trig: 0, other: 0 }, "{ssa}");
    let (got, want) = (ssa.eval(&[0.03])[0], dag_value(&p, b, &v, &[0.03]));
    assert!((got - want).abs() <= 2.0 * f64::EPSILON * want.abs(), "{got} vs {want}");
}

#[test]
fn parameter_factors_gather_so_the_split_can_hoist_them() {
    use mechgen_codegen::Lowerer;
    let mut p = Pool::new();
    let v = coords(&mut p, &["y", "ktl", "k8"]);
    // ktl * k8 * (c * y): with ktl, k8 parameters (slots 1..), the product of invariants comes first.
    let e = p.parse("ktl*(k8*(0.25*y))").unwrap();
    let mut lw = Lowerer::new(&p, &v);
    lw.invariant_inputs(1);
    let ssa = lw.lower(&[("f".into(), e)]).unwrap();
    let last = ssa.outputs[0].1;
    let Inst::Mul(a, b) = ssa.insts[last.index()] else { panic!("{ssa}") };
    let y_slot = |x: mechgen_codegen::Value| matches!(ssa.insts[x.index()], Inst::Input(0));
    assert!(y_slot(a) || y_slot(b), "the state factor is multiplied last, once:\n{ssa}");
    let point = [0.7, 1.9e5, -0.55];
    let (got, want) = (ssa.eval(&point)[0], dag_value(&p, e, &v, &point));
    assert!((got - want).abs() <= 4.0 * f64::EPSILON * want.abs(), "{got} vs {want}");
}
