//! Linear analysis of a model about its static equilibrium: the equilibrium itself (Newton's method
//! on `q̈ = 0` with the inputs at rest), the linearised system from the model's exact Jacobians, its
//! modes (natural frequency, damping ratio, shape) and its frequency responses from the road.
//!
//! The state is `x = (q, q̇)`; about the equilibrium `q*` with the inputs held at `u*`,
//!
//! ```text
//! ẋ = A x + b(s) ũ,   A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]],   b(s) = [0; ∂q̈/∂u + s ∂q̈/∂u̇]
//! ```
//!
//! for a small input `ũ = u − u*` (its rate enters through `s`, the Laplace variable). Eigenvalues and
//! the Schur decomposition are nalgebra's; the Jacobians are the solver's own, derived symbolically
//! when it was generated (no finite differences here).

use std::fmt;

use nalgebra::{Complex, DMatrix, DVector, Schur};

use crate::registry::DynModel;

/// Why an analysis failed; every message is one line.
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// The model has no exact Jacobian (a hand-written model without one).
    NoJacobian(String),
    /// The model was evaluated where its solver reports a problem (outside its domain, a singular
    /// pose or mass matrix, a value that is not finite).
    Evaluation {
        /// What was being computed.
        what: String,
        /// The state, by name.
        state: Vec<(String, f64)>,
        /// The status the model reported.
        status: String,
    },
    /// Newton's method did not find the equilibrium.
    NoEquilibrium {
        /// Newton steps taken.
        iterations: usize,
        /// The largest acceleration left.
        residual: f64,
        /// The last state, by name.
        state: Vec<(String, f64)>,
    },
    /// The eigenvalue solver did not converge.
    Eigen,
    /// The model lacks what a quarter-car analysis needs.
    NotAQuarterCar(String),
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let state =
            |s: &[(String, f64)]| s.iter().map(|(n, v)| format!("{n} = {v:.6e}")).collect::<Vec<_>>().join(", ");
        match self {
            Self::NoJacobian(model) => write!(f, "model `{model}` has no exact Jacobian, so it cannot be linearised"),
            Self::Evaluation { what, state: s, status } => {
                write!(f, "{what}: the model reports {status} at {}", state(s))
            }
            Self::NoEquilibrium { iterations, residual, state: s } => write!(
                f,
                "no static equilibrium found: {iterations} Newton steps left the accelerations at {residual:.3e} (at {})",
                state(s)
            ),
            Self::Eigen => write!(f, "the eigenvalue solver did not converge"),
            Self::NotAQuarterCar(why) => f.write_str(why),
        }
    }
}

impl std::error::Error for AnalysisError {}

/// A static equilibrium: `q̈(q, 0, u, 0) = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Equilibrium {
    /// The coordinates.
    pub q: Vec<f64>,
    /// The inputs held at rest.
    pub u: Vec<f64>,
    /// Newton steps taken.
    pub iterations: usize,
    /// The largest acceleration left (m/s² or rad/s²).
    pub residual: f64,
}

/// The most Newton steps of the equilibrium search.
pub const MAX_NEWTON_STEPS: usize = 60;

/// The named state `(q, q̇)` of a model, for messages.
fn named(model: &dyn DynModel, q: &[f64], qd: &[f64]) -> Vec<(String, f64)> {
    let c = model.info().coordinates;
    let mut v: Vec<(String, f64)> = c.iter().zip(q).map(|(n, x)| (n.to_string(), *x)).collect();
    v.extend(c.iter().zip(qd).map(|(n, x)| (format!("{n}_dot"), *x)));
    v
}

/// The Jacobian at a state, row-major `n × (2n + 2m)`.
fn jacobian_at(model: &dyn DynModel, q: &[f64], qd: &[f64], u: &[f64], what: &str) -> Result<Vec<f64>, AnalysisError> {
    let info = model.info();
    if !model.has_jacobian() {
        return Err(AnalysisError::NoJacobian(info.name.to_string()));
    }
    let (n, m) = (info.coordinates.len(), info.inputs.len());
    let mut jac = vec![0.0; n * (2 * n + 2 * m)];
    let status = model.jacobian(0.0, q, qd, u, &vec![0.0; m], &mut jac);
    if !status.is_ok() {
        return Err(AnalysisError::Evaluation {
            what: what.to_string(),
            state: named(model, q, qd),
            status: status.name().to_string(),
        });
    }
    Ok(jac)
}

/// The accelerations at rest at `q`.
fn accelerations_at_rest(model: &dyn DynModel, q: &[f64], u: &[f64], what: &str) -> Result<Vec<f64>, AnalysisError> {
    let n = q.len();
    let zero = vec![0.0; n];
    let mut a = vec![0.0; n];
    let status = model.accelerations(0.0, q, &zero, u, &vec![0.0; u.len()], &mut a);
    if !status.is_ok() {
        return Err(AnalysisError::Evaluation {
            what: what.to_string(),
            state: named(model, q, &zero),
            status: status.name().to_string(),
        });
    }
    Ok(a)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The static equilibrium with the inputs held at `u`: Newton's method on `q̈(q, 0, u, 0) = 0` from
/// `q0`, with the exact `∂q̈/∂q` and a halving line search; converged when a
/// step moves no coordinate by more than 1e-13 (plus 1e-13 of its size).
pub fn equilibrium(model: &dyn DynModel, u: &[f64], q0: &[f64]) -> Result<Equilibrium, AnalysisError> {
    let n = q0.len();
    let zero = vec![0.0; n];
    let mut q = q0.to_vec();
    let mut a = accelerations_at_rest(model, &q, u, "the equilibrium search")?;
    for k in 0..MAX_NEWTON_STEPS {
        let jac = jacobian_at(model, &q, &zero, u, "the equilibrium search")?;
        let cols = 2 * n + 2 * u.len();
        let jq = DMatrix::from_fn(n, n, |i, j| jac[i * cols + j]);
        let Some(step) = jq.lu().solve(&DVector::from_column_slice(&a)) else {
            return Err(AnalysisError::NoEquilibrium {
                iterations: k,
                residual: max_abs(&a),
                state: named(model, &q, &zero),
            });
        };
        // Halve the step until the accelerations shrink (or the step is negligible).
        let mut t = 1.0;
        let (next, next_a) = loop {
            let trial: Vec<f64> = q.iter().zip(step.iter()).map(|(x, d)| x - t * d).collect();
            let trial_a = accelerations_at_rest(model, &trial, u, "the equilibrium search");
            match trial_a {
                Ok(ta) if max_abs(&ta) <= max_abs(&a) || t < 1e-3 => break (trial, ta),
                Err(e) if t < 1e-3 => return Err(e),
                _ => t *= 0.5,
            }
        };
        let moved = q.iter().zip(&next).all(|(x, y)| (x - y).abs() <= 1e-13 * (1.0 + x.abs()));
        q = next;
        a = next_a;
        if moved {
            return Ok(Equilibrium { q, u: u.to_vec(), iterations: k + 1, residual: max_abs(&a) });
        }
    }
    Err(AnalysisError::NoEquilibrium {
        iterations: MAX_NEWTON_STEPS,
        residual: max_abs(&a),
        state: named(model, &q, &zero),
    })
}

/// A model linearised about an equilibrium.
#[derive(Clone, Debug)]
pub struct Linear {
    /// Coordinates.
    pub n: usize,
    /// Inputs.
    pub m: usize,
    /// `A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]]`, `2n × 2n`.
    pub a: DMatrix<f64>,
    /// `∂q̈/∂u`, `n × m`.
    pub du: DMatrix<f64>,
    /// `∂q̈/∂u̇`, `n × m`.
    pub dud: DMatrix<f64>,
}

/// The linearisation of `model` about `eq` from its exact Jacobian.
pub fn linearise(model: &dyn DynModel, eq: &Equilibrium) -> Result<Linear, AnalysisError> {
    let (n, m) = (eq.q.len(), eq.u.len());
    let jac = jacobian_at(model, &eq.q, &vec![0.0; n], &eq.u, "the linearisation")?;
    Ok(Linear::from_jacobian(n, m, &jac))
}

impl Linear {
    /// From a row-major Jacobian `n × (2n + 2m)` (columns `q`, `q̇`, `u`, `u̇`).
    pub fn from_jacobian(n: usize, m: usize, jac: &[f64]) -> Linear {
        let cols = 2 * n + 2 * m;
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            for j in 0..2 * n {
                a[(n + i, j)] = jac[i * cols + j];
            }
        }
        let du = DMatrix::from_fn(n, m, |i, j| jac[i * cols + 2 * n + j]);
        let dud = DMatrix::from_fn(n, m, |i, j| jac[i * cols + 2 * n + m + j]);
        Linear { n, m, a, du, dud }
    }

    /// The eigenvalues of `A` (nalgebra's Schur decomposition).
    pub fn eigenvalues(&self) -> Result<Vec<Complex<f64>>, AnalysisError> {
        let schur = Schur::try_new(self.a.clone(), 1e-14, 10_000).ok_or(AnalysisError::Eigen)?;
        Ok(schur.complex_eigenvalues().iter().copied().collect())
    }

    /// The modes: one per complex-conjugate pair of eigenvalues (the one with positive imaginary part)
    /// and one per real eigenvalue, sorted by natural frequency.
    pub fn modes(&self) -> Result<Vec<Mode>, AnalysisError> {
        let mut modes = Vec::new();
        for lambda in self.eigenvalues()? {
            let scale = lambda.norm().max(1e-300);
            if lambda.im < -1e-9 * scale {
                continue; // the conjugate of a pair already listed
            }
            let real = lambda.im.abs() <= 1e-9 * scale;
            let lambda = if real { Complex::new(lambda.re, 0.0) } else { lambda };
            let shape = self.shape(lambda);
            modes.push(Mode { eigenvalue: lambda, shape, oscillatory: !real });
        }
        modes.sort_by(|a, b| a.natural_frequency_hz().total_cmp(&b.natural_frequency_hz()));
        Ok(modes)
    }

    /// The coordinate part of an eigenvector of `λ`, by inverse iteration, scaled so that its largest
    /// entry is 1.
    fn shape(&self, lambda: Complex<f64>) -> Vec<Complex<f64>> {
        let k = 2 * self.n;
        let shift = lambda + Complex::new(1e-9 * (1.0 + lambda.norm()), 1e-9 * (1.0 + lambda.norm()));
        let b = DMatrix::from_fn(k, k, |i, j| {
            Complex::new(self.a[(i, j)], 0.0) - if i == j { shift } else { Complex::new(0.0, 0.0) }
        });
        let lu = b.lu();
        let mut v = DVector::from_element(k, Complex::new(1.0, 0.0));
        for _ in 0..3 {
            let Some(next) = lu.solve(&v) else { break };
            let norm = next.norm();
            if !(norm.is_finite() && norm > 0.0) {
                break;
            }
            v = next.unscale(norm);
        }
        let q: Vec<Complex<f64>> = v.iter().take(self.n).copied().collect();
        let top = q.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap_or(Complex::new(1.0, 0.0));
        if top.norm() == 0.0 { q } else { q.iter().map(|c| c / top).collect() }
    }

    /// The state response to a unit harmonic input `j` at `omega` (rad/s): the phasors `X` of
    /// `(q, q̇)` solving `(iω I − A) X = b(iω)`. `None` when `iω` is an eigenvalue.
    pub fn harmonic(&self, j: usize, omega: f64) -> Option<Vec<Complex<f64>>> {
        let k = 2 * self.n;
        let s = Complex::new(0.0, omega);
        let m = DMatrix::from_fn(k, k, |r, c| {
            (if r == c { s } else { Complex::new(0.0, 0.0) }) - Complex::new(self.a[(r, c)], 0.0)
        });
        let mut b = DVector::from_element(k, Complex::new(0.0, 0.0));
        for i in 0..self.n {
            b[self.n + i] = Complex::new(self.du[(i, j)], 0.0) + s * self.dud[(i, j)];
        }
        m.lu().solve(&b).map(|x| x.iter().copied().collect())
    }
}

/// One mode of the linearised system.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// The eigenvalue (rad/s), its imaginary part non-negative.
    pub eigenvalue: Complex<f64>,
    /// The coordinate part of its eigenvector, the largest entry 1.
    pub shape: Vec<Complex<f64>>,
    /// False for a real eigenvalue (an overdamped or purely decaying motion).
    pub oscillatory: bool,
}

impl Mode {
    /// The undamped natural frequency `|λ| / 2π` (Hz).
    pub fn natural_frequency_hz(&self) -> f64 {
        self.eigenvalue.norm() / (2.0 * std::f64::consts::PI)
    }

    /// The damping ratio `−Re λ / |λ|` (1 or more for a real eigenvalue of a stable decay; NaN for a zero
    /// eigenvalue).
    pub fn damping_ratio(&self) -> f64 {
        -self.eigenvalue.re / self.eigenvalue.norm()
    }

    /// The damped frequency `Im λ / 2π` (Hz), 0 for a real eigenvalue.
    pub fn damped_frequency_hz(&self) -> f64 {
        self.eigenvalue.im / (2.0 * std::f64::consts::PI)
    }

    /// The index of the coordinate that moves most.
    pub fn dominant(&self) -> usize {
        self.shape.iter().enumerate().max_by(|a, b| a.1.norm().total_cmp(&b.1.norm())).map_or(0, |(i, _)| i)
    }
}

/// The quarter-car frequency responses at one frequency, per unit road displacement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuarterCarResponse {
    /// Frequency (Hz).
    pub frequency_hz: f64,
    /// Body acceleration `z̈s / zr` ((m/s²)/m).
    pub body_acceleration: Complex<f64>,
    /// Dynamic tyre load `F / zr` (N/m), positive pushing the wheel up: `kt (zr − zu) + bt (żr − żu)`.
    pub tyre_load: Complex<f64>,
    /// Suspension travel `(zu − zs) / zr` (m/m), positive in bump (the wheel closer to the body).
    pub suspension_travel: Complex<f64>,
}

/// Where a quarter car's quantities are: the indices of `zs` and `zu`, of the road input `zr`, and the
/// tyre's stiffness and damping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuarterCar {
    /// Index of the body coordinate `zs`.
    pub zs: usize,
    /// Index of the wheel coordinate `zu`.
    pub zu: usize,
    /// Index of the road input `zr`.
    pub zr: usize,
    /// Tyre vertical stiffness (parameter `kt`).
    pub kt: f64,
    /// Tyre vertical damping (parameter `bt` or `ct`; 0 when the model has neither).
    pub bt: f64,
}

impl QuarterCar {
    /// Finds the quarter-car quantities of a model: coordinates `zs` and `zu`, an input `zr`, a tyre
    /// stiffness `kt` and optionally a tyre damping `bt` (or `ct`).
    pub fn of(model: &dyn DynModel) -> Result<QuarterCar, AnalysisError> {
        let info = model.info();
        let find = |names: &[&str], name: &str| names.iter().position(|c| *c == name);
        let missing = |what: &str| {
            AnalysisError::NotAQuarterCar(format!(
                "model `{}` is not a quarter car for the response: it has no {what} (coordinates {}; inputs {})",
                info.name,
                info.coordinates.join(", "),
                if info.inputs.is_empty() { "none".to_string() } else { info.inputs.join(", ") }
            ))
        };
        let zs = find(info.coordinates, "zs").ok_or_else(|| missing("body coordinate `zs`"))?;
        let zu = find(info.coordinates, "zu").ok_or_else(|| missing("wheel coordinate `zu`"))?;
        let zr = find(info.inputs, "zr").ok_or_else(|| missing("road input `zr`"))?;
        let kt = model.param("kt").map_err(|_| missing("tyre stiffness parameter `kt`"))?;
        let bt = model.param("bt").or_else(|_| model.param("ct")).unwrap_or(0.0);
        Ok(QuarterCar { zs, zu, zr, kt, bt })
    }

    /// The responses at `frequency_hz`; `None` at an undamped resonance.
    pub fn response(&self, linear: &Linear, frequency_hz: f64) -> Option<QuarterCarResponse> {
        let omega = 2.0 * std::f64::consts::PI * frequency_hz;
        let x = linear.harmonic(self.zr, omega)?;
        let s = Complex::new(0.0, omega);
        let (zs, zu) = (x[self.zs], x[self.zu]);
        let one = Complex::new(1.0, 0.0);
        Some(QuarterCarResponse {
            frequency_hz,
            body_acceleration: s * s * zs,
            tyre_load: (one - zu) * (self.kt + s * self.bt),
            suspension_travel: zu - zs,
        })
    }
}

/// `count` frequencies from `lo` to `hi` (Hz), evenly spaced on a log axis, both ends included.
pub fn log_frequencies(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..count)
        .map(|i| match i {
            0 => lo,
            i if i + 1 == count => hi,
            i => (a + (b - a) * i as f64 / (count - 1) as f64).exp(),
        })
        .collect()
}
