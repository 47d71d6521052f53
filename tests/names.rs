//! Declared names never meet the generator's own: a `let` named like an internal of the derivation
//! (`h_x`, `M_x_y`, `Minv_x_x`, `det_M`, `D_x`, `L_y_x`, `x_ddot_solved`, `S`, `sigma`, `det_Phi_x`,
//! `dy_dx`, `d2y_dx_dx`, `sin_b`, ...) gives the same numbers as the same declaration with harmless names.

use mechgen::codegen::{Compiled, compile_file};

/// The declaration `template` with each `{k}` replaced by `names[k]`.
fn fill(template: &str, names: &[&str]) -> String {
    let mut text = template.to_string();
    for (k, name) in names.iter().enumerate() {
        text = text.replace(&format!("{{{k}}}"), name);
    }
    text
}

fn compiled(text: &str) -> Compiled {
    compile_file(text, "names.mech").unwrap_or_else(|e| panic!("{}\n{text}", e[0]))
}

/// Everything the interpreter computes at a few states (accelerations, mass matrix, outputs,
/// dependents, checks), by name.
fn values(c: &Compiled, states: &[Vec<f64>]) -> Vec<(String, f64)> {
    let params: Vec<f64> = c.mechanism.params.iter().map(|p| p.default).collect();
    let groupings = c.groupings_of(&params);
    let n = c.mechanism.coords.len();
    let nu = c.mechanism.inputs.len();
    let mut out = Vec::new();
    for x in states {
        let (q, qd) = (&x[..n], &x[n..2 * n]);
        let (u, ud) = (&x[2 * n..2 * n + nu], &x[2 * n + nu..]);
        out.extend(c.eval(&params, &groupings, 0.25, q, qd, u, ud));
    }
    out
}

/// Compiles `template` with harmless names and with `internal` ones and compares all their values.
fn same_numbers(template: &str, harmless: &[&str], internal: &[&str], states: &[Vec<f64>]) {
    let a = values(&compiled(&fill(template, harmless)), states);
    let b = values(&compiled(&fill(template, internal)), states);
    assert_eq!(a.len(), b.len(), "{internal:?}");
    for ((na, va), (nb, vb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        let tol = 1e-12 * va.abs().max(1.0);
        assert!((va - vb).abs() <= tol, "{na}: {va} with harmless names, {vb} with {internal:?}");
    }
}

/// Three coordinates and a constant mass matrix: `M_i_j`, `h_i`, `det_M`, `Minv_i_j`.
const CRAMER: &str = r#"
model names;
coordinates x: "m", y: "m", z: "m";
inputs u: "m";
parameter m: "kg" = 1.5;
parameter k: "N/m" = 100;
parameter c: "N*s/m" = 2;
constant L: "m" = 0.5;
let {0} = x - y;
let {1} = y + z/2 - u;
let {2} = {0}*{1}/L;
let {3}: "m/s" = {0}_dot + {2}_dot;
kinetic = 1/2*m*(x_dot^2 + y_dot^2 + z_dot^2) + 1/4*m*(x_dot + z_dot)^2;
potential = 1/2*k*({0}^2 + {1}^2 + {2}^2);
dissipation = 1/2*c*{3}^2;
output o0: "m" = {0};
output o1: "m" = {1};
output o2: "m" = {2};
output o3: "m/s" = {3};
"#;

/// Four coordinates and a state-dependent mass matrix: the LDLᵀ solve's `D_i`, `L_i_j`, `i_ddot_solved`.
const LDLT: &str = r#"
model names;
coordinates w: "m", x: "m", y: "m", z: "m";
parameter m: "kg" = 1.5;
parameter k: "N/m" = 100;
constant L: "m" = 0.5;
let {0} = 1 + (w/L)^2;
let {1} = x + y;
let {2} = z - w;
let {3} = {1}*{2}/L;
kinetic = 1/2*m*(w_dot^2 + x_dot^2 + y_dot^2 + z_dot^2) + 1/2*m*{0}*(x_dot + y_dot)^2;
potential = 1/2*k*(w^2 + {1}^2 + {2}^2 + {3}^2);
output o0 = {0};
output o1: "m" = {1};
output o2: "m" = {2};
output o3: "m" = {3};
"#;

/// Linear constraints whose solutions share a denominator: `S` and `sigma` (or, when taken,
/// `S_shared` and `sigma_shared`).
const SHARED: &str = r#"
model names;
coordinates x: "m";
parameter m: "kg" = 1.5;
parameter k: "N/m" = 100;
constant L: "m" = 0.5;
dependent p1: "m", p2: "m";
constraint (L^2 + x^2)*p1 = L^2*x;
constraint (L^2 + x^2)*p2 = L^3;
let {0} = p1 + x;
let {1} = p2 - L;
let {2} = {0}*{1}/L;
let {3} = {2} + p1;
kinetic = 1/2*m*(x_dot^2 + p1_dot^2 + p2_dot^2);
potential = 1/2*k*({0}^2 + {1}^2 + {3}^2);
output o0: "m" = {0};
output o1: "m" = {1};
output o2: "m" = {2};
output o3: "m" = {3};
"#;

/// Nonlinear constraints: the pose's `det_Phi_x`, the implicit partials `dy_dx`, `d2y_dx_dx`, and the
/// companions `sin_b`, `cos_b` of an angle read through its sine and cosine.
const POSE: &str = r#"
model names;
coordinates x: "m" in -0.4..0.4;
parameter m: "kg" = 1.5;
parameter k: "N/m" = 100;
constant r: "m" = 1;
dependent y: "m" = r, b = 0;
constraint x^2 + y^2 = r^2;
constraint r*sin(b) = x;
let {0} = y*cos(b);
let {1} = x + y;
let {2} = sin(b)*r;
let {3} = {0} - {1};
let {4} = {2}*{3}/r;
let {5} = {4} + {0};
let {6} = {5} - r;
kinetic = 1/2*m*(x_dot^2 + y_dot^2) + 1/2*m*r^2*b_dot^2;
potential = 1/2*k*({0}^2 + {1}^2 + {2}^2 + {3}^2 + {4}^2 + {5}^2 + {6}^2);
output o0: "m" = {0};
output o1: "m" = {1};
output o2: "m" = {2};
output o3: "m" = {3};
output o4: "m" = {4};
output o5: "m" = {5};
output o6: "m" = {6};
output o7 = d({1}, x);
"#;

fn states(n: usize, nu: usize) -> Vec<Vec<f64>> {
    (0..3).map(|s| (0..2 * n + 2 * nu).map(|i| 0.1 * (((i + 3 * s) as f64) * 0.7).sin()).collect()).collect()
}

#[test]
fn lets_named_like_the_internals_of_cramers_rule_give_the_same_numbers() {
    let harmless = ["a0", "a1", "a2", "a3"];
    same_numbers(CRAMER, &harmless, &["h_x", "M_x_y", "Minv_x_x", "det_M"], &states(3, 1));
    same_numbers(CRAMER, &harmless, &["Minv_z_y", "h_z", "M_y_z", "h_y"], &states(3, 1));
}

#[test]
fn lets_named_like_the_internals_of_the_ldlt_solve_give_the_same_numbers() {
    let harmless = ["a0", "a1", "a2", "a3"];
    same_numbers(LDLT, &harmless, &["D_x", "L_y_x", "x_ddot_solved", "h_w"], &states(4, 0));
    same_numbers(LDLT, &harmless, &["M_w_w", "D_w", "L_z_y", "w_ddot_solved"], &states(4, 0));
}

#[test]
fn lets_named_like_the_shared_denominator_give_the_same_numbers() {
    let harmless = ["a0", "a1", "a2", "a3"];
    same_numbers(SHARED, &harmless, &["S", "sigma", "S_shared", "sigma_shared"], &states(1, 0));
    same_numbers(SHARED, &harmless, &["S_1", "sigma", "h_x", "M_x_x"], &states(1, 0));
}

#[test]
fn lets_named_like_the_internals_of_a_pose_give_the_same_numbers() {
    let harmless = ["a0", "a1", "a2", "a3", "a4", "a5", "a6"];
    let internal = ["det_Phi_x", "dy_dx", "d2y_dx_dx", "sin_b", "cos_b", "db_dx", "d2b_dx_dx"];
    same_numbers(POSE, &harmless, &internal, &states(1, 0));
    let internal = ["det_Phi_x_1", "sin_y", "cos_y", "M_x_x", "h_x", "det_M", "S"];
    same_numbers(POSE, &harmless, &internal, &states(1, 0));
}

mechgen::mechanism! {
    /// Names that are also the emitted functions' arguments (`q`, `qd`, `u`, `ud`, `p`, `pose`, `guess`,
    /// `qdd`, `values`, `status`), the scalar type (`S`), the private `update`, and internals (`h_q`,
    /// `M_q_qd`, and `t0`, `k1` of the emitted locals).
    model odd_names;
    coordinates q: "m" in -0.4..0.4, qd: "m";
    inputs u: "m", ud: "m";
    parameter p: "kg" = 1.5;
    parameter qdd: "N/m" = 100;
    parameter guess: "N*s/m" = 2;
    parameter status: "m" = 1;
    parameter update: "m" = 0.1;
    parameter S: "kg" = 0.5;
    dependent pose: "m" = status, th = 0;
    constraint q^2 + pose^2 = status^2;
    constraint status*sin(th) = q;
    let values = q - u - update;
    let h_q = qd - ud;
    let M_q_qd = pose*cos(th);
    let t0 = values*h_q/status;
    let k1 = t0 + status/2;
    kinetic = 1/2*p*(q_dot^2 + qd_dot^2 + pose_dot^2) + 1/2*S*status^2*th_dot^2;
    potential = 1/2*qdd*(values^2 + h_q^2 + M_q_qd^2 + t0^2 + k1^2);
    dissipation = 1/2*guess*(values_dot^2 + h_q_dot^2);
    output values: "m" = values;
    output pose: "m" = pose;
    output h_q: "m" = h_q + t0;
}

mechgen::mechanism! {
    /// `odd_names` with harmless names.
    model plain_names;
    coordinates a: "m" in -0.4..0.4, b: "m";
    inputs c: "m", e: "m";
    parameter m: "kg" = 1.5;
    parameter k: "N/m" = 100;
    parameter damping: "N*s/m" = 2;
    parameter r: "m" = 1;
    parameter offset: "m" = 0.1;
    parameter J: "kg" = 0.5;
    dependent y: "m" = r, th = 0;
    constraint a^2 + y^2 = r^2;
    constraint r*sin(th) = a;
    let s1 = a - c - offset;
    let s2 = b - e;
    let s3 = y*cos(th);
    let s4 = s1*s2/r;
    let s5 = s4 + r/2;
    kinetic = 1/2*m*(a_dot^2 + b_dot^2 + y_dot^2) + 1/2*J*r^2*th_dot^2;
    potential = 1/2*k*(s1^2 + s2^2 + s3^2 + s4^2 + s5^2);
    dissipation = 1/2*damping*(s1_dot^2 + s2_dot^2);
    output values: "m" = s1;
    output pose: "m" = y;
    output h_q: "m" = s2 + s4;
}

/// Declared names that are also names of the emitted code compile (the emitted locals take a suffix)
/// and give the numbers of the same declaration with harmless names.
#[test]
fn names_of_the_emitted_code_can_be_declared() {
    let odd = odd_names::Params::<f64>::default().with_p(1.7).with_update(0.05);
    let plain = plain_names::Params::<f64>::default().with_m(1.7).with_offset(0.05);
    assert_eq!(odd.values(), plain.values());
    assert_eq!(odd.update(), 0.05);
    assert_eq!(odd_names::PARAMETERS.map(|p| p.name), ["p", "qdd", "guess", "status", "update", "S"]);
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12 * x.abs().max(1.0));
    for s in 0..4 {
        let v = |i: usize| 0.05 * ((s * 4 + i) as f64).sin();
        let (q, qd, u, ud) = ([v(0), v(1)], [v(2), v(3)], [v(4), v(5)], [v(6), v(7)]);
        let (a, sa) = odd_names::rhs(&odd, 0.5, &q, &qd, &u, &ud);
        let (b, sb) = plain_names::rhs(&plain, 0.5, &q, &qd, &u, &ud);
        assert!(sa.is_ok() && sb.is_ok() && close(&a, &b), "{a:?} {b:?}");
        let (a, _) = odd_names::outputs(&odd, 0.5, &q, &qd, &u, &ud);
        let (b, _) = plain_names::outputs(&plain, 0.5, &q, &qd, &u, &ud);
        assert!(close(&a, &b), "{a:?} {b:?}");
        let (a, _) = odd_names::dependents(&odd, 0.5, &q, &qd, &u, &ud);
        let (b, _) = plain_names::dependents(&plain, 0.5, &q, &qd, &u, &ud);
        assert!(close(&a, &b), "{a:?} {b:?}");
        assert!(close(&odd_names::solve_pose(&odd, &q), &plain_names::solve_pose(&plain, &q)));
        let mut xa = odd_names::State { q, qd };
        let mut xb = plain_names::State { q, qd };
        let ia = odd_names::Input { u, ud };
        let ib = plain_names::Input { u, ud };
        let _ = odd_names::step_rk4(&odd, 0.0, 1e-3, &mut xa, &ia, &ia, &ia);
        let _ = plain_names::step_rk4(&plain, 0.0, 1e-3, &mut xb, &ib, &ib, &ib);
        assert!(close(&xa.q, &xb.q) && close(&xa.qd, &xb.qd));
    }
}

/// The names a parameter cannot take: the methods of `Params` and the accessors of another parameter.
#[test]
fn parameters_named_like_accessors_are_refused_at_the_name() {
    for (name, message) in [
        ("values", "`values` cannot name a parameter: the emitted `Params` has methods"),
        ("from_values", "`from_values` cannot name a parameter"),
        ("groupings", "`groupings` cannot name a parameter"),
        ("default", "`default` cannot name a parameter"),
        ("set_m", "`set_m` cannot name a parameter beside `m`: `Params::set_m` sets `m`"),
        ("with_m", "`with_m` cannot name a parameter beside `m`: `Params::with_m` is the copy with another `m`"),
    ] {
        let text = format!(
            "model o;\ncoordinates x: \"m\";\nparameter m: \"kg\" = 1;\nparameter {name}: \"N/m\" = 100;\nkinetic = 1/2*m*x_dot^2;\npotential = 1/2*{name}*x^2;\n"
        );
        let errors = compile_file(&text, "o.mech").map(|_| ()).unwrap_err();
        assert_eq!((errors[0].line, errors[0].column), (4, 11), "{name}");
        assert!(errors[0].message.starts_with(message), "{name}: {}", errors[0].message);
    }
}
