//! Every structured error of the symbolic core is produced here and asserted on, variant and fields.

use mechgen_codegen::algebra::SolveError;
use mechgen_codegen::{AlgebraError, Func, Pool, SymbolKind};
use mechgen_codegen::{EmitError, EmitOptions, Inst, LowerError, Ssa, Value, emit_array_fn, lower};
use mechgen_codegen::{EvalError, eval_dag};
use mechgen_codegen::{ParseError, ParseErrorKind};
use num_bigint::BigInt;

#[test]
fn division_by_exact_zero() {
    let mut p = Pool::new();
    let x = p.parse("x").unwrap();
    let zero = p.zero();
    assert_eq!(p.div(x, zero), Err(AlgebraError::DivisionByZero));
    assert_eq!(p.powi(zero, -2), Err(AlgebraError::DivisionByZero));
    // Substituting a value that zeroes a denominator is caught too.
    let e = p.parse("1/x").unwrap();
    let xs = p.lookup("x").unwrap();
    assert_eq!(p.subst(e, &[(xs, zero)]), Err(AlgebraError::DivisionByZero));
}

#[test]
fn log_of_non_positive_number() {
    let mut p = Pool::new();
    let m = p.int(-3);
    assert_eq!(p.call(Func::Ln, m), Err(AlgebraError::LogOfNonPositive));
    let z = p.zero();
    assert_eq!(p.call(Func::Ln, z), Err(AlgebraError::LogOfNonPositive));
}

#[test]
fn non_finite_constant() {
    let mut p = Pool::new();
    let huge = p.num(num_rational::BigRational::from_integer(num_traits::pow(BigInt::from(10), 400)));
    assert_eq!(p.declare_constant("big", huge), Err(AlgebraError::NonFiniteConstant { name: "big".into() }));
}

#[test]
fn constant_depending_on_a_parameter() {
    let mut p = Pool::new();
    let e = p.parse("2*ms").unwrap();
    assert_eq!(p.declare_constant("c", e), Err(AlgebraError::NotConstant { name: "c".into() }));
}

#[test]
fn symbol_declared_with_two_kinds() {
    let mut p = Pool::new();
    p.declare("zs", SymbolKind::Coordinate).unwrap();
    assert_eq!(
        p.declare("zs", SymbolKind::Parameter),
        Err(AlgebraError::SymbolKindConflict {
            name: "zs".into(),
            existing: SymbolKind::Coordinate,
            requested: SymbolKind::Parameter,
        })
    );
}

#[test]
fn cyclic_intermediates() {
    let mut p = Pool::new();
    let a = p.declare("a", SymbolKind::Intermediate).unwrap();
    p.declare("b", SymbolKind::Intermediate).unwrap();
    let da = p.parse("b + 1").unwrap();
    let db = p.parse("a*2").unwrap();
    p.declare_intermediate("a", da).unwrap();
    p.declare_intermediate("b", db).unwrap();
    let e = p.sym(a);
    assert_eq!(p.inline_intermediates(e), Err(AlgebraError::CyclicDefinition));
}

#[test]
fn not_polynomial() {
    let mut p = Pool::new();
    let e = p.parse("x_dot*sin(x_dot)").unwrap();
    let v = p.lookup("x_dot").unwrap();
    assert_eq!(p.truncate_degree(e, &[v], 1), Err(AlgebraError::NotPolynomial { variable: "x_dot".into() }));
    let e = p.parse("sqrt(x_dot)").unwrap();
    assert_eq!(p.degrees_in(e, &[v]), Err(AlgebraError::NotPolynomial { variable: "x_dot".into() }));
}

fn solve(text: &str, unknowns: &[&str]) -> Result<(), SolveError> {
    let mut p = Pool::new();
    let xs: Vec<_> = unknowns.iter().map(|n| p.declare(n, SymbolKind::Parameter).unwrap()).collect();
    let eqs: Vec<_> = text.split(';').map(|s| p.parse(s).unwrap()).collect();
    p.solve_linear(&eqs, &xs).map(|_| ())
}

#[test]
fn solve_errors() {
    assert_eq!(solve("a*x + a*y - 1; b*x + b*y - b/a", &["x", "y"]), Err(SolveError::Singular { column: 1 }));
    assert_eq!(solve("x + y + z", &["x", "y", "z"]), Err(SolveError::Underdetermined { rank: 1, unknowns: 3 }));
    assert_eq!(solve("x - 1; x - 2; y", &["x", "y"]), Err(SolveError::Inconsistent { equation: 1 }));
    assert_eq!(solve("x + y; x*y - 1", &["x", "y"]), Err(SolveError::NonLinear { equation: 1, unknown: 0 }));
    assert_eq!(solve("x - 1; y*sin(y)", &["x", "y"]), Err(SolveError::NonLinear { equation: 1, unknown: 1 }));
    // Zero equations for zero unknowns is the empty solution, not an error.
    assert_eq!(solve("1 - 1", &[]), Ok(()));
}

#[test]
fn parse_errors_carry_positions() {
    let mut p = Pool::new();
    let cases: &[(&str, ParseErrorKind, std::ops::Range<usize>)] = &[
        ("a + ", ParseErrorKind::UnexpectedEnd, 4..4),
        ("a ? b", ParseErrorKind::UnexpectedChar('?'), 2..3),
        ("a + )", ParseErrorKind::UnexpectedToken(")".into()), 4..5),
        ("2.3.4", ParseErrorKind::BadNumber("2.3.4".into()), 0..5),
        ("sinh(x)", ParseErrorKind::UnknownFunction("sinh".into()), 0..4),
        ("atan2(x)", ParseErrorKind::WrongArity { name: "atan2".into(), expected: 2, found: 1 }, 0..8),
        ("x^(y + 1)", ParseErrorKind::NonConstantExponent, 2..9),
        ("x^(1.2345678901234567890123456789^999)", ParseErrorKind::ExponentTooLarge, 2..38),
        ("1/(x - x)", ParseErrorKind::Algebra(AlgebraError::DivisionByZero), 2..9),
        ("ln(2 - 2)", ParseErrorKind::Algebra(AlgebraError::LogOfNonPositive), 0..9),
    ];
    for (text, kind, span) in cases {
        assert_eq!(p.parse(text), Err(ParseError { kind: kind.clone(), span: span.clone() }), "{text}");
    }
    // A resolver that knows only `zs` rejects everything else with the name's span.
    let zs = p.declare("zs", SymbolKind::Coordinate).unwrap();
    let got = p.parse_with("zs + zu", &mut |_, name| (name == "zs").then_some(zs));
    assert_eq!(got, Err(ParseError { kind: ParseErrorKind::UnknownSymbol("zu".into()), span: 5..7 }));
    // A multi-byte character is reported with its full span.
    assert_eq!(p.parse("x + é"), Err(ParseError { kind: ParseErrorKind::UnexpectedChar('é'), span: 4..6 }));
}

#[test]
fn lowering_errors() {
    let mut p = Pool::new();
    let x = p.declare("x", SymbolKind::Coordinate).unwrap();
    let e = p.parse("x*k").unwrap();
    assert_eq!(lower(&p, &[x], &[("f".into(), e)]), Err(LowerError::Unbound("k".into())));
    let huge = num_rational::BigRational::from_integer(num_traits::pow(BigInt::from(10), 400));
    let h = p.num(huge);
    let xe = p.sym(x);
    let e = p.mul2(h, xe);
    assert!(matches!(lower(&p, &[x], &[("f".into(), e)]), Err(LowerError::NonFiniteConstant(_))));
}

#[test]
fn emission_errors() {
    let mut p = Pool::new();
    let x = p.declare("x", SymbolKind::Coordinate).unwrap();
    let e = p.parse("2*x").unwrap();
    let ssa = lower(&p, &[x], &[("f".into(), e)]).unwrap();
    assert_eq!(emit_array_fn(&ssa, "fn", &EmitOptions::default()).unwrap_err(), EmitError::BadIdent("fn".into()));
    assert_eq!(emit_array_fn(&ssa, "2f", &EmitOptions::default()).unwrap_err(), EmitError::BadIdent("2f".into()));
    // An SSA list built by hand with an infinite constant is refused, not passed to `Literal` (which
    // would panic).
    let bad = Ssa {
        insts: vec![Inst::Input(0), Inst::Const(f64::INFINITY), Inst::Mul(Value(0), Value(1))],
        names: vec![Some("x".into()), None, None],
        inputs: vec!["x".into()],
        outputs: vec![("f".into(), Value(2))],
    };
    assert_eq!(
        emit_array_fn(&bad, "f", &EmitOptions::default()).unwrap_err(),
        EmitError::NonFiniteConstant("inf".into())
    );
}

#[test]
fn evaluation_of_an_unbound_symbol() {
    let mut p = Pool::new();
    let e = p.parse("x + y").unwrap();
    let x = p.lookup("x").unwrap();
    assert_eq!(eval_dag(&p, e, &|s| (s == x).then_some(1.0)), Err(EvalError::Unbound("y".into())));
}

#[test]
fn even_root_of_a_negative_number() {
    let mut p = Pool::new();
    let m = p.int(-4);
    assert_eq!(p.pow(m, &mechgen_codegen::ratio(1, 2)), Err(AlgebraError::RootOfNegative));
    assert_eq!(p.parse("sqrt(-2)").map_err(|e| e.kind), Err(ParseErrorKind::Algebra(AlgebraError::RootOfNegative)));
    // Odd roots of negative numbers are real.
    assert!(p.pow(m, &mechgen_codegen::ratio(1, 3)).is_ok());
}

#[test]
fn nesting_deeper_than_the_limit() {
    let mut p = Pool::new();
    let limit = mechgen_codegen::MAX_DEPTH;
    // At the limit the parser accepts; one level more, and far more, are refused without overflowing
    // the stack, at the token where the limit is passed.
    let nested = |n: usize| format!("{}x{}", "(".repeat(n), ")".repeat(n));
    assert!(p.parse(&nested(limit - 1)).is_ok());
    for n in [limit, 30_000] {
        let e = p.parse(&nested(n)).unwrap_err();
        assert_eq!(e.kind, ParseErrorKind::TooDeep, "{n}");
        assert_eq!(e.span.start, limit, "{n}");
    }
    let signs = p.parse(&format!("{}x", "-".repeat(30_000))).unwrap_err();
    assert_eq!(signs.kind, ParseErrorKind::TooDeep);
    let powers = p.parse(&format!("x{}", "^2".repeat(30_000))).unwrap_err();
    assert_eq!(powers.kind, ParseErrorKind::TooDeep);
    assert_eq!(signs.kind.to_string(), format!("the expression is nested more than {limit} levels deep"));
}

#[test]
fn the_file_door_refuses_pathological_nesting_and_size_before_tokenizing() {
    let deep = format!("model m;\ncoordinates x;\nkinetic = {}x{};\n", "(".repeat(100_000), ")".repeat(100_000));
    let errors = mechgen_codegen::compile_file(&deep, "deep.mech").map(|_| ()).unwrap_err();
    assert_eq!((errors[0].line, errors[0].column), (3, 11 + 4 * mechgen_codegen::MAX_DEPTH));
    assert!(errors[0].message.contains("nested more than"), "{}", errors[0]);
    let big = " ".repeat(mechgen_codegen::MAX_DECLARATION_BYTES + 1);
    let errors = mechgen_codegen::compile_file(&big, "big.mech").map(|_| ()).unwrap_err();
    assert!(errors[0].message.starts_with("the declaration is 1048577 bytes"), "{}", errors[0]);
}

#[test]
fn huge_constants_are_named_by_their_magnitude() {
    let r = num_rational::BigRational::from_integer(num_traits::pow(BigInt::from(10), 600) * 4);
    assert_eq!(mechgen_codegen::short_rational(&r), "of order 1e600");
    assert_eq!(mechgen_codegen::short_rational(&mechgen_codegen::ratio(-3, 7)), "-3/7");
}

#[test]
fn mass_matrices_coupling_more_than_the_limit_are_refused_at_the_kinetic_energy() {
    // A chain of masses coupled through the kinetic energy (`(x1_dot - x0_dot)^2`, ...): one coupled
    // group of `n`.
    let decl = |n: usize| {
        let own: Vec<String> = (0..n).map(|i| format!("1/2*m*x{i}_dot^2")).collect();
        let links: Vec<String> = (1..n).map(|i| format!("1/2*mc*(x{i}_dot - x{}_dot)^2", i - 1)).collect();
        let names: Vec<String> = (0..n).map(|i| format!("x{i}")).collect();
        format!(
            "model chain;\ncoordinates {};\nparameter m: \"kg\" = 1;\nparameter mc: \"kg\" = 0.1;\nkinetic = {} + {};\n",
            names.join(", "),
            own.join(" + "),
            links.join(" + ")
        )
    };
    let limit = mechgen_codegen::MAX_COUPLED;
    assert!(mechgen_codegen::compile_file(&decl(limit), "at.mech").is_ok());
    let errors = mechgen_codegen::compile_file(&decl(limit + 1), "past.mech").map(|_| ()).unwrap_err();
    let want = format!(
        "the kinetic energy couples {} coordinates (`x0` and those joined to it through the mass matrix): at most {limit} may be coupled",
        limit + 1
    );
    assert_eq!(errors[0].message, want);
    assert_eq!(errors[0].line, 5);
}

#[test]
fn declarations_past_the_coordinate_limit_are_refused_at_the_first_extra_coordinate() {
    let decl = |n: usize| {
        let names: Vec<String> = (0..n).map(|i| format!("x{i}")).collect();
        let kinetic: Vec<String> = names.iter().map(|x| format!("1/2*m*{x}_dot^2")).collect();
        format!(
            "model big;\ncoordinates {};\nparameter m: \"kg\" = 1;\nkinetic = {};\n",
            names.join(", "),
            kinetic.join(" + ")
        )
    };
    let limit = mechgen_codegen::MAX_COORDINATES;
    assert!(mechgen_codegen::compile_file(&decl(limit), "at.mech").is_ok());
    let errors = mechgen_codegen::compile_file(&decl(limit + 1), "past.mech").map(|_| ()).unwrap_err();
    assert_eq!(errors[0].message, format!("{} generalized coordinates: at most {limit} are supported", limit + 1));
    assert_eq!(errors[0].line, 2);
}

/// A power of a number too large to fold exactly (found by the fuzz campaign: hashing its 30,000-digit
/// numerator overflowed the stack) stays a power and is evaluated in floating point; as an exponent it
/// is refused with the reason.
#[test]
fn huge_powers_of_numbers_are_not_folded() {
    let text = "model m;\ncoordinates x;\nkinetic = 1/2*m*x_dot^2;\nparameter m: \"kg\" = 1.2345678901234567890123456789^999;\n";
    let c = mechgen_codegen::compile_file(text, "power.mech").unwrap();
    let exact = 2.6513205347455156e91; // 1.2345678901234567890123456789^999, rounded from the exact value
    let default = c.mechanism.params[0].default;
    assert!((default - exact).abs() <= 1e-12 * exact, "{default}");
    let text = "model m;\ncoordinates x;\nparameter m: \"kg\" = 2^(1.2345678901234567890123456789^999);\nkinetic = 1/2*m*x_dot^2;\n";
    let errors = mechgen_codegen::compile_file(text, "exponent.mech").map(|_| ()).unwrap_err();
    assert_eq!((errors[0].line, errors[0].column), (3, 23));
    assert!(errors[0].message.starts_with("the exponent is a power too large to compute exactly"), "{}", errors[0]);
}

/// An acceleration in an output or a force is refused at its token, or, read through a let's rate, at
/// the output or force, naming the rate.
#[test]
fn accelerations_in_outputs_and_forces_are_refused() {
    let head =
        "model m;\ncoordinates x: \"m\";\nparameter m: \"kg\" = 1;\nlet speed = 2*x_dot;\nkinetic = 1/2*m*x_dot^2;\n";
    for (line, at, message) in [
        ("output a: \"N\" = m*x_ddot;", 19, "output `a` reads the acceleration `x_ddot`: outputs and forces are"),
        ("force x = -m*x_ddot;", 14, "the force on `x` reads the acceleration `x_ddot`: outputs and forces"),
        ("output a: \"m/s^2\" = speed_dot;", 8, "output `a` reads the acceleration `x_ddot` (through `speed_dot`)"),
        ("force x = -m*speed_dot;", 11, "the force on `x` reads the acceleration `x_ddot` (through `speed_dot`)"),
    ] {
        let errors = mechgen_codegen::compile_file(&format!("{head}{line}\n"), "a.mech").map(|_| ()).unwrap_err();
        assert_eq!((errors[0].line, errors[0].column), (6, at), "{line}: {}", errors[0]);
        assert!(errors[0].message.starts_with(message), "{line}: {}", errors[0]);
    }
}

/// A kinetic energy that couples a coordinate's velocity with an input's rate, directly or through a
/// dependent of a linear constraint, is refused at `kinetic` (its equation would need the input's second
/// derivative); a term of the input's rate alone is fine.
#[test]
fn input_rates_coupled_in_the_kinetic_energy_are_refused() {
    let head = "model m;\ncoordinates x: \"m\";\ninputs u: \"m\";\nparameter m: \"kg\" = 1;\ndependent y: \"m\";\nconstraint y = x + u;\n";
    for kinetic in ["kinetic = 1/2*m*(x_dot - u_dot)^2;", "kinetic = 1/2*m*y_dot^2;"] {
        let errors = mechgen_codegen::compile_file(&format!("{head}{kinetic}\n"), "k.mech").map(|_| ()).unwrap_err();
        assert_eq!((errors[0].line, errors[0].column), (7, 1), "{kinetic}: {}", errors[0]);
        assert!(
            errors[0].message.starts_with("the kinetic energy couples `x_dot` with the input rate `u_dot`"),
            "{kinetic}: {}",
            errors[0]
        );
    }
    let fine = format!("{head}kinetic = 1/2*m*x_dot^2 + 1/2*m*u_dot^2 + 0*y;\n");
    assert!(mechgen_codegen::compile_file(&fine, "k.mech").is_ok());
}

/// A parameter without a declared range is positive when its unit is a mass or a moment of inertia,
/// whatever the spelling of the unit.
#[test]
fn masses_and_inertias_are_positive_by_their_dimension() {
    let decl = |unit: &str, default: &str| {
        format!(
            "model m;\ncoordinates x: \"rad\";\nparameter p: \"{unit}\" = {default};\nparameter J: \"kg*m^2\" = 1;\nkinetic = 1/2*J*x_dot^2;\n"
        )
    };
    for unit in ["kg", "kg*m^2", "kg m^2", "m^2*kg", "kg.m^2", "J*s^2", "N*s^2/m", "kg*m^2/rad"] {
        let c = mechgen_codegen::compile_file(&decl(unit, "1"), "p.mech").unwrap();
        assert_eq!(c.mechanism.params[0].range.to_string(), "(0, inf)", "{unit}");
        let errors = mechgen_codegen::compile_file(&decl(unit, "-1"), "p.mech").map(|_| ()).unwrap_err();
        assert_eq!(errors[0].message, "the default -1 of `p` is outside its range (0, inf)", "{unit}");
    }
    for unit in ["N/m", "kg/m", "1", "m"] {
        let c = mechgen_codegen::compile_file(&decl(unit, "-1"), "p.mech").unwrap();
        assert_eq!(c.mechanism.params[0].range.to_string(), "(-inf, inf)", "{unit}");
    }
}

/// Mistakes at the end of a `.mech` text or in its tokens are reported at their line and column with
/// what was expected (they were reported at 1:1, or as "cannot parse string into token stream").
#[test]
fn the_file_door_says_where_and_what_was_expected() {
    let head = "model m;\ncoordinates x: \"m\";\nparameter m: \"kg\" = 1;\n";
    for (rest, line, column, message) in [
        ("kinetic = 1/2*m*x_dot^2", 4, 23, "expected `;` at the end of the last statement"),
        ("kinetic = 1/2*m*x_dot^2;\n/// dangling\n", 5, 1, "a doc comment (`///`) must be followed by the statement"),
        ("parameter k: \"N/m\" = 1 in [0];\n", 4, 27, "expected two bounds: `(lo, hi)` or `[lo, hi]`"),
        ("kinetic = 1/2*m*x_dot^2;\n//! inner\n", 5, 1, "inner doc comments (`//!`) are not allowed"),
        ("parameter k: \"N/m\" = 1 in (0, 1];\n", 4, 32, "`]` does not close the `(` opened at 4:27 (a range is"),
        ("kinetic = 1/2*m*(x_dot^2;\n", 4, 17, "`(` is never closed by `)`"),
        ("kinetic = 1/2*m*x_dot^2);\n", 4, 24, "`)` closes no bracket: none is open here"),
        ("output o: \"m = x;\n", 4, 11, "unterminated string: the `\"` here is never closed"),
        ("kinetic = 1/2*m*x_dot^2; /* open\n", 4, 26, "unterminated comment: the `/*` here is never closed by `*/`"),
        ("kinetic = 1/2*m*x_dot^2;\nparameter\n", 5, 9, "unexpected end of input, expected identifier"),
    ] {
        let errors = mechgen_codegen::compile_file(&format!("{head}{rest}"), "e.mech").map(|_| ()).unwrap_err();
        assert_eq!((errors[0].line, errors[0].column), (line, column), "{rest:?}: {}", errors[0]);
        assert!(errors[0].message.starts_with(message), "{rest:?}: {}", errors[0]);
    }
}

/// Names of other characters than ASCII letters, digits and `_` are refused where declared; so is the
/// implied rate of a dependent or let, whichever comes first; a one-letter name gets no suggestion.
#[test]
fn names_that_cannot_be_declared_and_suggestions() {
    let head = "model m;\ncoordinates x: \"m\";\nparameter m: \"kg\" = 1;\n";
    for (rest, line, column, message) in [
        ("coordinates θ: \"m\";\nkinetic = 1/2*m*x_dot^2;", 4, 13, "`θ` cannot be a name: names are ASCII letters"),
        ("parameter r#k: \"m\" = 1;\nkinetic = 1/2*m*x_dot^2;", 4, 11, "`r#k` cannot be a name"),
        (
            "let s = 2*x;\nlet s_dot = 5*x;\nkinetic = 1/2*m*s_dot^2;",
            5,
            5,
            "`s_dot` cannot be declared: it is the implied rate of `s`",
        ),
        (
            "constant y_dot = 1;\ndependent y: \"m\";\nconstraint y = x;\nkinetic = 1/2*m*x_dot^2;",
            4,
            10,
            "`y_dot` cannot be declared: it is the implied rate of `y`",
        ),
        ("kinetic = 1/2*m*x_dot^2 + 0*z;", 4, 29, "undeclared symbol `z`"),
        (
            "let stretch = x;\nkinetic = 1/2*m*x_dot^2 + 0*strech;",
            5,
            29,
            "undeclared symbol `strech` (did you mean `stretch`?)",
        ),
    ] {
        let errors = mechgen_codegen::compile_file(&format!("{head}{rest}\n"), "n.mech").map(|_| ()).unwrap_err();
        assert_eq!((errors[0].line, errors[0].column), (line, column), "{rest:?}: {}", errors[0]);
        assert!(errors[0].message.starts_with(message), "{rest:?}: {}", errors[0]);
    }
    // `t` was suggested for any one-letter name when it was the only other one-letter name.
    let text = "model m;\ncoordinates zs: \"m\";\nparameter ms: \"kg\" = 1;\nkinetic = 1/2*ms*zs_dot^2 + 0*y;\n";
    let errors = mechgen_codegen::compile_file(text, "n.mech").map(|_| ()).unwrap_err();
    assert_eq!(errors[0].message, "undeclared symbol `y`");
}

/// A parameter's default and range bounds may use constants (declared anywhere); another parameter is
/// refused as before.
#[test]
fn parameter_defaults_may_use_constants() {
    let text = "model m;\ncoordinates x: \"m\";\nparameter m: \"kg\" = 2*m0 in (0, 10*m0);\nparameter L: \"m\" = L0/2;\nconstant L0: \"m\" = 0.3;\nconstant m0 = 2;\nkinetic = 1/2*m*x_dot^2;\n";
    let c = mechgen_codegen::compile_file(text, "d.mech").unwrap();
    let params: Vec<(f64, String)> = c.mechanism.params.iter().map(|p| (p.default, p.range.to_string())).collect();
    assert_eq!(params, [(4.0, "(0, 20)".to_string()), (0.15, "(-inf, inf)".to_string())]);
    let text = "model m;\ncoordinates x: \"m\";\nparameter m: \"kg\" = 1;\nparameter k: \"N/m\" = 100*m;\nkinetic = 1/2*m*x_dot^2;\n";
    let errors = mechgen_codegen::compile_file(text, "d.mech").map(|_| ()).unwrap_err();
    assert_eq!(errors[0].message, "default of `k` must be a constant expression");
}
