//! Table-driven algebra cases: input text → expected canonical text, one table for every capability of
//! the symbolic core. Each row is `(operation, input, expected)`; all failures are reported together.

use mechgen_codegen::{Pool, SymbolId, SymbolKind};

/// A pool with the symbols the table uses: coordinates `q`, `w` (velocities `q_dot`, `w_dot`,
/// accelerations `q_ddot`, `w_ddot`), input `u` (`u_dot`), time `t`, constants `YP0 = 0.249`,
/// `ZP0 = -0.0608`, and the intermediate `l = sqrt(1 + q^2)`.
fn pool() -> Pool {
    let mut p = Pool::new();
    for (name, kind) in [
        ("q", SymbolKind::Coordinate),
        ("w", SymbolKind::Coordinate),
        ("q_dot", SymbolKind::Velocity),
        ("w_dot", SymbolKind::Velocity),
        ("q_ddot", SymbolKind::Acceleration),
        ("w_ddot", SymbolKind::Acceleration),
        ("u", SymbolKind::Input),
        ("u_dot", SymbolKind::InputDerivative),
        ("t", SymbolKind::Time),
    ] {
        p.declare(name, kind).unwrap();
    }
    let v = p.parse("0.249").unwrap();
    p.declare_constant("YP0", v).unwrap();
    let v = p.parse("-0.0608").unwrap();
    p.declare_constant("ZP0", v).unwrap();
    let def = p.parse("sqrt(1 + q^2)").unwrap();
    p.declare_intermediate("l", def).unwrap();
    p
}

fn rates(p: &Pool) -> Vec<(SymbolId, SymbolId)> {
    ["q", "w", "q_dot", "w_dot", "u"]
        .iter()
        .map(|n| {
            let s = p.lookup(n).unwrap();
            let rate = match *n {
                "q_dot" => "q_ddot",
                "w_dot" => "w_ddot",
                other => return (s, p.lookup(&format!("{other}_dot")).unwrap()),
            };
            (s, p.lookup(rate).unwrap())
        })
        .collect()
}

fn syms(p: &mut Pool, list: &str) -> Vec<SymbolId> {
    list.split(',')
        .map(|n| p.declare(n.trim(), SymbolKind::Parameter).or_else(|_| p.lookup(n.trim()).ok_or(())).unwrap())
        .collect()
}

fn run(op: &str, input: &str, p: &mut Pool) -> Result<String, String> {
    let parse = |p: &mut Pool, s: &str| p.parse(s).map_err(|e| e.to_string());
    let (verb, arg) = op.split_once(' ').unwrap_or((op, ""));
    let out = match verb {
        "print" => parse(p, input)?,
        "d" => {
            let e = parse(p, input)?;
            let x = syms(p, arg)[0];
            p.diff(e, x).map_err(|e| e.to_string())?
        }
        "dt" => {
            let e = parse(p, input)?;
            let r = rates(p);
            let t = p.lookup("t");
            p.time_derivative(e, &r, t).map_err(|e| e.to_string())?
        }
        "subst" => {
            let e = parse(p, input)?;
            let (name, with) = arg.split_once('=').unwrap();
            let x = syms(p, name)[0];
            let w = parse(p, with)?;
            p.subst(e, &[(x, w)]).map_err(|e| e.to_string())?
        }
        "fold" => {
            let e = parse(p, input)?;
            p.fold_constants(e).map_err(|e| e.to_string())?
        }
        "inline" => {
            let e = parse(p, input)?;
            p.inline_intermediates(e).map_err(|e| e.to_string())?
        }
        "expand" => {
            let e = parse(p, input)?;
            p.expand(e).map_err(|e| e.to_string())?
        }
        "collect" => {
            let e = parse(p, input)?;
            let x = syms(p, arg)[0];
            p.collected(e, x).map_err(|e| e.to_string())?
        }
        "coeff" => {
            let e = parse(p, input)?;
            let (name, k) = arg.split_once(' ').unwrap();
            let x = syms(p, name)[0];
            p.coefficient(e, x, k.parse().unwrap()).map_err(|e| e.to_string())?
        }
        "trunc" => {
            let e = parse(p, input)?;
            let (names, k) = arg.rsplit_once(' ').unwrap();
            let vars = syms(p, names);
            p.truncate_degree(e, &vars, k.parse().unwrap()).map_err(|e| e.to_string())?
        }
        "taylor" => {
            let e = parse(p, input)?;
            let (point, k) = arg.rsplit_once(' ').unwrap();
            let mut pt = Vec::new();
            for item in point.split(',') {
                let (n, v) = item.split_once('=').unwrap();
                let x = syms(p, n)[0];
                let v = parse(p, v)?;
                pt.push((x, v));
            }
            p.taylor(e, &pt, k.parse().unwrap()).map_err(|e| e.to_string())?
        }
        "small" => {
            let e = parse(p, input)?;
            let vars = syms(p, arg);
            p.small_angle(e, &vars).map_err(|e| e.to_string())?
        }
        "rnf" => {
            let e = parse(p, input)?;
            p.rational_normal_form(e).map_err(|e| e.to_string())?
        }
        "rnf-folded" => {
            let e = parse(p, input)?;
            let f = p.fold_constants(e).map_err(|e| e.to_string())?;
            p.rational_normal_form(f).map_err(|e| e.to_string())?
        }
        "solve" => {
            let eqs: Vec<_> = input.split(';').map(|s| parse(p, s)).collect::<Result<_, _>>()?;
            let xs = syms(p, arg);
            let sol = p.solve_linear(&eqs, &xs).map_err(|e| format!("{e:?}"))?;
            let vals = sol.values(p).map_err(|e| e.to_string())?;
            let parts: Vec<String> = xs
                .iter()
                .zip(vals)
                .map(|(x, v)| {
                    let r = p.rational_normal_form(v).unwrap();
                    format!("{} = {}", p.symbol(*x).name, p.print(r))
                })
                .collect();
            return Ok(parts.join("; "));
        }
        "solve-den" => {
            let eqs: Vec<_> = input.split(';').map(|s| parse(p, s)).collect::<Result<_, _>>()?;
            let xs = syms(p, arg);
            let sol = p.solve_linear(&eqs, &xs).map_err(|e| format!("{e:?}"))?;
            sol.denominator
        }
        "parse-error" => {
            return match p.parse(input) {
                Ok(e) => Ok(format!("parsed: {}", p.print(e))),
                Err(e) => Ok(e.to_string()),
            };
        }
        "zero?" => {
            let e = parse(p, input)?;
            return Ok(p.is_zero(e).map_err(|e| e.to_string())?.to_string());
        }
        other => panic!("unknown operation {other}"),
    };
    Ok(p.print(out))
}

const CASES: &[(&str, &str, &str)] = &[
    // 1. Canonical sums and products, exact rationals, powers, functions.
    ("print", "x + y + x", "2*x + y"),
    ("print", "2*(x + y) - x", "x + 2*y"),
    ("print", "x*y*x", "x^2*y"),
    ("print", "y*x", "x*y"),
    ("print", "x + 0", "x"),
    ("print", "x*1", "x"),
    ("print", "x^1", "x"),
    ("print", "x^0", "1"),
    ("print", "x - x", "0"),
    ("print", "0*zs + x", "x"),
    ("print", "x/x", "1"),
    ("print", "0.4279", "0.4279"),
    ("print", "0.4279 - 0.4279", "0"),
    ("print", "0.1 + 0.2", "3/10"),
    ("print", "1.5e-3", "0.0015"),
    ("print", "2.5E2", "250"),
    ("print", "1/3 + 1/6", "1/2"),
    ("print", "1/2*ms*zs_dot^2", "1/2*ms*zs_dot^2"),
    ("print", "3/4*x/y", "3*x/(4*y)"),
    ("print", "x^2*x^3", "x^5"),
    ("print", "x^-2*y", "y/x^2"),
    ("print", "(x*y)^2", "x^2*y^2"),
    ("print", "(x^2)^3", "x^6"),
    ("print", "sqrt(x)*sqrt(x)", "x"),
    ("print", "sqrt(x)^2", "x"),
    ("print", "(x^2)^(1/2)", "sqrt(x^2)"),
    ("print", "sqrt(4)", "2"),
    ("print", "sqrt(9/4)", "3/2"),
    ("print", "2^(1/2)*2^(1/2)", "2"),
    ("print", "8^(2/3)", "4"),
    // Powers of numbers are folded exactly up to 16384 bits; a larger one stays a power (the fuzz
    // campaign's 30-digit decimal to the 999th overflowed the stack when hashed).
    ("print", "2^100", "1267650600228229401496703205376"),
    ("print", "1.2345678901234567890123456789^999", "1.2345678901234567890123456789^999"),
    (
        "print",
        "x*1.2345678901234567890123456789^999*1.2345678901234567890123456789",
        "1.2345678901234567890123456789*1.2345678901234567890123456789^999*x",
    ),
    (
        "parse-error",
        "2^(1.2345678901234567890123456789^999)",
        "at byte 2: the exponent is a power too large to compute exactly (more than 16384 bits); write a smaller exponent",
    ),
    ("print", "x*x^(1/2)", "x^(3/2)"),
    ("print", "1/sqrt(x)*x", "sqrt(x)"),
    ("print", "-(a - b)", "-(a - b)"),
    ("print", "x - (x - y)", "y"),
    ("print", "2*(x + y)*z", "2*z*(x + y)"),
    ("print", "x^2 - 1", "x^2 - 1"),
    ("print", "sin(-x)", "-sin(x)"),
    ("print", "cos(-x)", "cos(x)"),
    ("print", "sin(y - x)", "-sin(x - y)"),
    ("print", "sin(-(x - y)) + sin(y - x)", "-2*sin(x - y)"),
    ("print", "cos(y - x) - cos(x - y)", "0"),
    ("print", "tan(-2*x)", "-tan(2*x)"),
    ("print", "sin(0) + cos(0) + exp(0) + ln(1) + tan(0)", "2"),
    ("print", "ln(exp(x))", "x"),
    ("print", "atan2(0, 2)", "0"),
    ("print", "atan2(y, x)", "atan2(y, x)"),
    ("print", "sqrt(x^2 + y^2)*sin(atan2(y, x))", "y"),
    ("print", "cos(atan2(3, 4))", "4/5"),
    ("fold", "sqrt(YP0^2 + ZP0^2)*sin(atan2(ZP0, YP0))", "-0.0608"),
    ("print", "(a + b)^2", "(a + b)^2"),
    ("print", "-x*y", "-x*y"),
    ("print", "x/(2*y*z)", "x/(2*y*z)"),
    ("print", "2^10", "1024"),
    ("print", "(-2)^3", "-8"),
    ("print", "(2/3)^-2", "9/4"),
    // 3. Partial derivatives.
    ("d x", "sin(x)^2", "2*cos(x)*sin(x)"),
    ("print", "d(x^3*y, x) + d(x*y, y)", "x + 3*x^2*y"),
    ("d x", "x^3", "3*x^2"),
    ("d x", "x*y", "y"),
    ("d x", "y", "0"),
    ("d x", "sqrt(x)", "1/(2*sqrt(x))"),
    ("d x", "1/x", "-1/x^2"),
    ("d x", "exp(2*x)", "2*exp(2*x)"),
    ("d x", "ln(x)", "1/x"),
    ("d x", "tan(x)", "tan(x)^2 + 1"),
    ("d x", "cos(x^2)", "-2*x*sin(x^2)"),
    ("d x", "atan2(y, x)", "-y/(x^2 + y^2)"),
    ("d y", "atan2(y, x)", "x/(x^2 + y^2)"),
    ("d x", "x^(3/2)", "3/2*sqrt(x)"),
    ("d q", "l", "q/sqrt(q^2 + 1)"),
    ("d q", "l^2", "2*l*q/sqrt(q^2 + 1)"),
    // 3. Total time derivative (chain rule through the intermediate l).
    ("dt", "1/2*m*q_dot^2", "m*q_ddot*q_dot"),
    ("dt", "q*w", "q*w_dot + q_dot*w"),
    ("dt", "sin(q)", "q_dot*cos(q)"),
    ("dt", "k*(w - u)", "-k*u_dot + k*w_dot"),
    ("dt", "l", "q*q_dot/sqrt(q^2 + 1)"),
    ("dt", "t*q", "q + q_dot*t"),
    ("dt", "YP0*q", "YP0*q_dot"),
    // 3. Substitution, folding, inlining.
    ("subst x=y + 1", "x^2 + x", "y + (y + 1)^2 + 1"),
    ("subst x=0", "sin(x) + cos(x)", "1"),
    ("subst x=2*y", "x/y", "2"),
    ("fold", "YP0*q + ZP0", "0.249*q - 0.0608"),
    ("fold", "YP0^2 + ZP0^2", "0.06569764"),
    ("inline", "l^2 - q^2", "1"),
    // 3. Expansion and collection.
    ("expand", "(a + b)^2", "2*a*b + a^2 + b^2"),
    ("expand", "(a + b)*(a - b)", "a^2 - b^2"),
    ("expand", "(x + 1)^3", "3*x + 3*x^2 + x^3 + 1"),
    ("expand", "x*(y + z) + 2", "x*y + x*z + 2"),
    ("expand", "sin(x*(y + 1))", "sin(x + x*y)"),
    ("collect x", "a*x + b*x + c*x^2 + d", "c*x^2 + d + x*(a + b)"),
    ("collect x", "(x + a)^2", "2*a*x + a^2 + x^2"),
    ("coeff x 1", "(x + a)*(x + b)", "a + b"),
    ("coeff x 0", "(x + a)*(x + b)", "a*b"),
    ("coeff x 2", "(x + a)*(x + b)", "1"),
    // 3. Truncation by total degree (dropping products of velocities) and series.
    ("trunc q_dot,w_dot 1", "m*q_dot^2 + c*q_dot*w_dot + k*q_dot + f", "f + k*q_dot"),
    ("trunc q_dot,w_dot 1", "(q_dot + w_dot)^2*a + b*w_dot", "b*w_dot"),
    ("trunc q_dot,w_dot 2", "(q_dot + w_dot)^2*a + b*w_dot", "2*a*q_dot*w_dot + a*q_dot^2 + a*w_dot^2 + b*w_dot"),
    ("trunc x 0", "sin(x) + 1", "expression is not polynomial in `x`"),
    ("taylor x=0 3", "sin(x)", "x - 1/6*x^3"),
    ("taylor x=0 4", "cos(x)", "-1/2*x^2 + 1/24*x^4 + 1"),
    ("taylor x=0 2", "exp(x)", "x + 1/2*x^2 + 1"),
    ("taylor x=1 1", "ln(x)", "x - 1"),
    ("taylor x=0 1", "sqrt(1 + x)", "1/2*x + 1"),
    ("taylor x=0,y=0 1", "sin(x + y)*cos(y) + x*y", "x + y"),
    ("taylor x=0,y=0 2", "exp(x)*cos(y)", "x + 1/2*x^2 - 1/2*y^2 + 1"),
    ("taylor x=0 1", "ln(x)", "logarithm of a non-positive number"),
    ("small b,th", "sin(b) + cos(b)", "b + 1"),
    ("small b,th", "sin(t0 + th)", "th*cos(t0) + sin(t0)"),
    ("small b,th", "cos(b)*y + sin(z)", "y + sin(z)"),
    // 4. Rational normal form (the removable singularity of docs/mcpherson.md#cancelling-the-removable-singularity).
    ("rnf", "(2*zs^2 + 0*zs)/(2*YP0*zs)", "zs/YP0"),
    ("rnf-folded", "(2*zs^2 + 0*zs)/(2*YP0*zs)", "1000/249*zs"),
    ("rnf", "(x^2 - y^2)/(x + y)", "x - y"),
    ("rnf", "1/x + 1/y", "(x + y)/(x*y)"),
    ("rnf", "(x^2 - 1)/(x - 1)", "x + 1"),
    ("rnf", "(a*x + a*y)/(b*x + b*y)", "a/b"),
    ("rnf", "x/(x*y + x*z)", "1/(y + z)"),
    ("rnf", "(x^3 - y^3)/(x^2 - y^2)", "(x*y + x^2 + y^2)/(x + y)"),
    ("rnf", "(sin(a)^2 - 1)/(sin(a) + 1)", "sin(a) - 1"),
    ("rnf", "(sqrt(B) + 1)*(sqrt(B) - 1)/(B - 1)", "1"),
    ("rnf", "(x*y - x*z + w*y - w*z)/(y - z)", "w + x"),
    ("rnf", "1/(1/x + 1/y)", "x*y/(x + y)"),
    ("zero?", "(x + 1)^2 - x^2 - 2*x - 1", "true"),
    ("zero?", "x/(x*y) - 1/y", "true"),
    ("zero?", "x - y", "false"),
    // 5. Linear solve with a shared denominator.
    ("solve x,y", "x + y - 3; x - y - 1", "x = 2; y = 1"),
    ("solve x,y", "a*x + b*y - e; c*x + d*y - f", "x = (-b*f + d*e)/(a*d - b*c); y = (a*f - c*e)/(a*d - b*c)"),
    ("solve-den x,y", "a*x + b*y - e; c*x + d*y - f", "a*d - b*c"),
    ("solve x", "2*x - 1", "x = 1/2"),
    ("solve x,y", "x + y; x - y; 2*x + 3*y", "x = 0; y = 0"),
    ("solve x,y", "x + y - 1; 2*x + 2*y - 2", "Singular { column: 1 }"),
    ("solve x,y", "x + y - 1", "Underdetermined { rank: 1, unknowns: 2 }"),
    ("solve x,y", "x + y - 1; x + y - 2", "Inconsistent { equation: 1 }"),
    ("solve x,y", "x*y - 1; x - y", "NonLinear { equation: 0, unknown: 0 }"),
    ("solve x,y", "x - sin(a); y - x*cos(a)", "x = sin(a); y = cos(a)*sin(a)"),
    // 2. Parse errors with byte positions.
    ("parse-error", "x + ", "at byte 4: unexpected end of expression"),
    ("parse-error", "x + $y", "at byte 4: unexpected character `$`"),
    ("parse-error", "foo(x)", "at byte 0: unknown function `foo` (known: sin, cos, tan, exp, ln, sqrt, atan2, d)"),
    ("parse-error", "sin(x, y)", "at byte 0: `sin` takes 1 argument(s), found 2"),
    ("parse-error", "x / (y - y)", "at byte 4: division by an exact zero"),
    ("parse-error", "x^y", "at byte 2: exponent must be an exact number"),
    ("parse-error", "(x + y", "at byte 6: unexpected end of expression"),
    ("parse-error", "x y", "at byte 2: unexpected `y`"),
    ("parse-error", "ln(0)", "at byte 0: logarithm of a non-positive number"),
    ("parse-error", "1..2", "at byte 0: malformed number `1..2`"),
];

#[test]
fn algebra_table() {
    let mut failures = Vec::new();
    for &(op, input, expected) in CASES {
        let mut p = pool();
        let got = match run(op, input, &mut p) {
            Ok(s) | Err(s) => s,
        };
        if got != expected {
            failures.push(format!("{op:>14} | {input:<45} | expected {expected:<30} | got {got}"));
        }
    }
    assert!(CASES.len() >= 60, "the table documents the algebra: keep at least 60 cases");
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), CASES.len(), failures.join("\n"));
}

#[test]
fn canonical_text_round_trips() {
    for &(op, input, _) in CASES {
        if op == "parse-error" || op == "solve" || op == "zero?" || op.starts_with("solve") {
            continue;
        }
        let mut p = pool();
        if let Ok(text) = run(op, input, &mut p) {
            if text.contains(' ') && text.contains('`') {
                continue; // an error message, not an expression
            }
            let e = p.parse(&text).unwrap();
            assert_eq!(p.print(e), text, "print(parse(print(e))) for {op} {input}");
        }
    }
}

/// The canonical order of the members of a deep chain (`sin(sin(...(q)...))`, which the chain rule
/// multiplies together): each comparison descends until the two differ, so without memoising, sorting
/// their cosines took time of the third power of the depth (a 250-deep chain's second derivative took
/// seconds); with the memo, each pair after the first costs a few steps. Here it takes 0.2 s, and took
/// 11 s before: the bound lies 20 times above the one and a third of the other.
#[test]
fn the_order_of_a_deep_chain_is_cheap() {
    let mut p = pool();
    let q = p.lookup("q").unwrap();
    let mut chain = vec![p.sym(q)];
    for _ in 0..1500 {
        let last = *chain.last().unwrap();
        chain.push(p.sin(last));
    }
    let cosines: Vec<_> = chain.iter().map(|&s| p.cos(s)).collect();
    let started = std::time::Instant::now();
    let mut less = 0;
    for (k, &a) in cosines.iter().enumerate() {
        for &b in &cosines[k + 1..] {
            less += usize::from(p.cmp_factor(a, b) == std::cmp::Ordering::Less);
        }
    }
    let product = p.mul(&cosines);
    let elapsed = started.elapsed();
    assert_eq!(less, cosines.len() * (cosines.len() - 1) / 2, "a deeper chain member sorts after");
    assert_eq!(p.print(product).matches("cos(").count(), cosines.len());
    assert!(elapsed.as_secs_f64() < 4.0, "ordering a 1500-deep chain took {elapsed:?}");
}
