//! Two families of declarations that grow with a size `n`, for the generation benches and the tests
//! of large declarations: a ring of masses and springs (sparse: a constant, diagonal mass matrix) and
//! a pendulum of links in absolute angles (dense: every pair of links coupled).

use std::fmt::Write as _;

/// A ring of `n` masses `m` on a line, each joined to the next by a spring `k` and a damper `c`, the
/// last to the first: coordinates `x0..x{n-1}`, `T = Σ m ẋᵢ²/2`, `V = Σ k (xᵢ₊₁ − xᵢ)²/2`,
/// `D = Σ c (ẋᵢ₊₁ − ẋᵢ)²/2` (indices modulo `n`). Its accelerations are
/// `ẍᵢ = (k (xᵢ₊₁ − 2xᵢ + xᵢ₋₁) + c (ẋᵢ₊₁ − 2ẋᵢ + ẋᵢ₋₁)) / m`.
pub fn ring(n: usize) -> String {
    let x: Vec<String> = (0..n).map(|i| format!("x{i}")).collect();
    let next = |i: usize| &x[(i + 1) % n];
    let kinetic: Vec<String> = x.iter().map(|xi| format!("1/2*m*{xi}_dot^2")).collect();
    let potential: Vec<String> = (0..n).map(|i| format!("1/2*k*({} - {})^2", next(i), x[i])).collect();
    let dissipation: Vec<String> = (0..n).map(|i| format!("1/2*c*({}_dot - {}_dot)^2", next(i), x[i])).collect();
    let mut s = String::new();
    let _ = writeln!(s, "/// A ring of {n} masses and springs.");
    let _ = writeln!(s, "model ring{n};");
    let _ = writeln!(s, "coordinates {};", x.join(", "));
    s.push_str("parameter m: \"kg\" = 1;\nparameter k: \"N/m\" = 100;\nparameter c: \"N*s/m\" = 0.5;\n");
    let _ = writeln!(s, "kinetic = {};", kinetic.join(" + "));
    let _ = writeln!(s, "potential = {};", potential.join(" + "));
    let _ = writeln!(s, "dissipation = {};", dissipation.join(" + "));
    s
}

/// A pendulum of `n` massless links of length `l`, each with a point mass `m` at its end, hanging
/// under gravity `g`, in absolute angles `th0..th{n-1}` (each from the downward vertical): mass `i`
/// is at `Σⱼ≤ᵢ l (sin θⱼ, −cos θⱼ)`, so `T = m l²/2 Σⱼ,ₖ (n − max(j, k)) θ̇ⱼ θ̇ₖ cos(θⱼ − θₖ)` and
/// `V = −m g l Σⱼ (n − j) cos θⱼ`. Its mass matrix is dense.
pub fn pendulum(n: usize) -> String {
    let th: Vec<String> = (0..n).map(|i| format!("th{i}")).collect();
    let mut kinetic = Vec::new();
    for j in 0..n {
        kinetic.push(format!("{}/2*m*l^2*{}_dot^2", n - j, th[j]));
        for k in j + 1..n {
            kinetic.push(format!("{}*m*l^2*{}_dot*{}_dot*cos({} - {})", n - k, th[j], th[k], th[j], th[k]));
        }
    }
    let potential: Vec<String> = (0..n).map(|j| format!("{}*m*g*l*cos({})", n - j, th[j])).collect();
    let mut s = String::new();
    let _ = writeln!(s, "/// A pendulum of {n} links in absolute angles.");
    let _ = writeln!(s, "model pendulum{n};");
    let _ = writeln!(s, "coordinates {};", th.join(", "));
    s.push_str("parameter m: \"kg\" = 1;\nparameter l: \"m\" = 0.5;\nparameter g: \"m/s^2\" = 9.81;\n");
    let _ = writeln!(s, "kinetic = {};", kinetic.join(" + "));
    let _ = writeln!(s, "potential = -({});", potential.join(" + "));
    s
}
