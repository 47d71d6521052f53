//! Certification of a pose solve at generation time: the converged pose traced over a dense sample of
//! the declared domain (by continuation from the design pose, which also finds poses that do not exist
//! and toggle points), and every candidate start (closed form, fitted polynomials of rising degree,
//! the Taylor polynomial) followed by 0 to [`MAX_STEPS`] Newton steps evaluated at every sample, so the
//! cheapest combination that reaches the converged pose everywhere is chosen — or the declaration is
//! refused, naming the worst point.
//!
//! Density: a pose that depends on one combination of the coordinates (the common case: `zu - zs` of
//! a suspension, a crank angle) is sampled at [`LINE_SAMPLES`] evenly spaced points plus the Chebyshev
//! nodes of every fit; a pose of 2 or 3 independent coordinates on a grid of [`GRID_SAMPLES`]`[d - 1]`
//! points per coordinate (16641 and 35937 points).

use super::error::{MechError, MechErrorKind};
use crate::expr::tape::Tape;
use crate::loc::Loc;

/// Most unrolled Newton steps a certified pose solve may take.
pub const MAX_STEPS: usize = 6;
/// Samples of a pose that depends on one combination of the coordinates.
pub const LINE_SAMPLES: usize = 2049;
/// Samples per coordinate of a pose of 1, 2 or 3 independent coordinates.
pub const GRID_SAMPLES: [usize; 3] = [LINE_SAMPLES, 129, 33];
/// The accuracy a certified pose solve reaches everywhere in its domain, relative to each pose entry's
/// largest magnitude over the domain (the contract).
pub const TOLERANCE: f64 = 1e-13;
/// The accuracy preferred when some candidate reaches it: the converged pose up to rounding.
pub const PREFERRED: f64 = 1e-14;
/// Degrees of the fitted start polynomials tried, cheapest first.
pub const FIT_DEGREES: [usize; 10] = [4, 6, 8, 10, 12, 16, 20, 24, 28, 32];

/// How the emitted pose solve starts.
#[derive(Clone, Debug, PartialEq)]
pub enum StartKind {
    /// The constraints solved in closed form (a quadratic in one dependent at a time).
    ClosedForm,
    /// A polynomial fitted to the converged pose along the combination.
    Fitted {
        /// Its degree.
        degree: usize,
    },
    /// The Taylor polynomial about the design pose.
    Taylor,
}

impl std::fmt::Display for StartKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StartKind::ClosedForm => f.write_str("closed form"),
            StartKind::Fitted { degree } => write!(f, "fitted polynomial of degree {degree}"),
            StartKind::Taylor => f.write_str("Taylor polynomial"),
        }
    }
}

/// What certification proved of the chosen pose solve.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    /// The certified region, as text (`zu - zs in [-0.2, 0.2]`).
    pub region: String,
    /// Number of points sampled.
    pub points: usize,
    /// The start of the emitted solve.
    pub start: StartKind,
    /// Its unrolled Newton steps.
    pub steps: usize,
    /// The largest error of the emitted pose over the samples, relative to each entry's magnitude.
    pub worst: f64,
    /// Where it occurs.
    pub worst_at: String,
}

/// The domain sampled: points `q` (all coordinates) with a label for messages.
pub(super) struct Samples {
    /// The coordinates of each point.
    pub points: Vec<Vec<f64>>,
    /// For each point after the first, the index of an earlier point it is traced from (continuation),
    /// `usize::MAX` for the point traced from the design pose.
    pub from: Vec<usize>,
    /// Names of the coordinates, for labels.
    pub names: Vec<String>,
    /// The line's combination, when the pose depends on one: its text and coefficients.
    pub line: Option<(String, Vec<f64>)>,
    /// The region as text.
    pub region: String,
}

impl Samples {
    /// A point as text (`zu - zs = 0.12` or `zs = 0.1, zu = 0.02`).
    pub fn label(&self, q: &[f64]) -> String {
        match &self.line {
            Some((text, c)) => {
                let s: f64 = c.iter().zip(q).map(|(c, q)| c * q).sum();
                format!("{text} = {}", short(s))
            }
            None => {
                let parts: Vec<String> = self
                    .names
                    .iter()
                    .zip(q)
                    .filter(|(_, v)| **v != 0.0)
                    .map(|(n, v)| format!("{n} = {}", short(*v)))
                    .collect();
                if parts.is_empty() { "the design point".to_string() } else { parts.join(", ") }
            }
        }
    }
}

/// A number in messages: six significant digits.
pub(super) fn short(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

/// The numeric problem: one Newton step and the constraint determinant as tapes, with the fixed
/// inputs (parameters at their defaults, inputs and time 0).
pub(super) struct Problem {
    /// One Newton step: inputs `q`, the pose (layout of the pose), then `fixed`.
    pub step: Tape,
    /// `det Phi_x`: inputs `q`, the dependents, then `fixed`.
    pub det: Tape,
    /// The constraint residuals: inputs as `det`.
    pub residual: Tape,
    /// Parameters at their defaults, then zeros for inputs, their rates and time.
    pub fixed: Vec<f64>,
    /// Coordinates.
    pub n: usize,
    /// Dependents.
    pub nx: usize,
    /// `det Phi_x` at the design pose.
    pub det0: f64,
    /// Where errors point (the first constraint).
    pub loc: Loc,
}

impl Problem {
    fn inputs(&self, q: &[f64], pose: &[f64]) -> Vec<f64> {
        let mut x = Vec::with_capacity(q.len() + pose.len() + self.fixed.len());
        x.extend_from_slice(q);
        x.extend_from_slice(pose);
        x.extend_from_slice(&self.fixed);
        x
    }

    /// One Newton step from `pose` at `q`.
    pub fn step(&self, q: &[f64], pose: &[f64], scratch: &mut Vec<f64>, out: &mut Vec<f64>) {
        self.step.eval_into(&self.inputs(q, pose), scratch, out);
    }

    fn det(&self, q: &[f64], pose: &[f64]) -> f64 {
        self.det.eval(&self.inputs(q, &pose[..self.nx]))[0]
    }

    /// The largest constraint residual at `pose`.
    fn residual(&self, q: &[f64], pose: &[f64]) -> f64 {
        self.residual
            .eval(&self.inputs(q, &pose[..self.nx]))
            .iter()
            .fold(0.0, |m, r| if r.is_nan() { f64::NAN } else { m.max(r.abs()) })
    }

    /// Newton's method iterated to convergence from `guess` at `q`: the pose, or the last iterate
    /// when it does not settle.
    fn converge(&self, q: &[f64], guess: &[f64]) -> Result<Vec<f64>, Vec<f64>> {
        let (mut scratch, mut next) = (Vec::new(), Vec::new());
        let mut x = guess.to_vec();
        let mut last = f64::INFINITY;
        for _ in 0..60 {
            self.step(q, &x, &mut scratch, &mut next);
            if next.iter().any(|v| !v.is_finite()) {
                return Err(x);
            }
            let change = next.iter().zip(&x).map(|(a, b)| (a - b).abs() / b.abs().max(1.0)).fold(0.0, f64::max);
            std::mem::swap(&mut x, &mut next);
            if change <= 1e-15 || (change < 1e-12 && change >= last) {
                return Ok(x);
            }
            last = change;
        }
        Err(x)
    }

    /// The pose at `to` traced from the pose `from_pose` at `from`, halving the way where Newton's
    /// method does not settle or the constraint determinant changes sign (a toggle on the way).
    fn walk(&self, from: &[f64], from_pose: &[f64], to: &[f64], depth: u32) -> Result<Vec<f64>, WalkError> {
        let sign = self.det(from, from_pose).signum();
        match self.converge(to, from_pose) {
            Ok(p) if self.det(to, &p).signum() == sign => return Ok(p),
            Ok(p) if depth >= 16 => return Err(WalkError::Toggle(self.det(to, &p))),
            Err(x) if depth >= 16 => return Err(WalkError::NoPose(self.residual(to, &x))),
            _ => {}
        }
        let mid: Vec<f64> = from.iter().zip(to).map(|(a, b)| 0.5 * (a + b)).collect();
        let p = self.walk(from, from_pose, &mid, depth + 1)?;
        self.walk(&mid, &p, to, depth + 1)
    }

    /// The converged pose at `to`, traced from the converged `from_pose` at `from` (`None` when the way
    /// fails).
    pub fn pose_near(&self, from: &[f64], from_pose: &[f64], to: &[f64]) -> Option<Vec<f64>> {
        self.walk(from, from_pose, to, 0).ok()
    }

    /// The converged pose at every sample, by continuation from the design pose `design` at `q = 0`.
    pub fn trace(&self, samples: &Samples, design: &[f64]) -> Result<Vec<Vec<f64>>, MechError> {
        let zero = vec![0.0; self.n];
        let mut poses: Vec<Vec<f64>> = Vec::with_capacity(samples.points.len());
        for (i, q) in samples.points.iter().enumerate() {
            let (from, from_pose) = match samples.from[i] {
                usize::MAX => (&zero, design),
                k => (&samples.points[k], poses[k].as_slice()),
            };
            let pose = self.walk(from, from_pose, q, 0).map_err(|e| self.walk_error(e, samples, q))?;
            let det = self.det(q, &pose);
            if det.abs() <= 1e-6 * self.det0.abs() {
                return Err(self.walk_error(WalkError::Toggle(det), samples, q));
            }
            poses.push(pose);
        }
        Ok(poses)
    }

    fn walk_error(&self, e: WalkError, samples: &Samples, q: &[f64]) -> MechError {
        let at = samples.label(q);
        let kind = match e {
            WalkError::NoPose(residual) => MechErrorKind::NoPose { at, residual },
            WalkError::Toggle(det) => MechErrorKind::Toggle { at, ratio: det / self.det0 },
        };
        MechError::new(self.loc, kind)
    }

    /// The largest error over the samples after `k` Newton steps from `starts`, for `k = 0..=MAX_STEPS`:
    /// `(error, sample)` relative to `scale` per pose entry.
    pub fn errors(
        &self,
        samples: &Samples,
        reference: &[Vec<f64>],
        scale: &[f64],
        starts: &[Vec<f64>],
        min_steps: usize,
    ) -> Vec<(f64, usize)> {
        let mut worst = vec![(0.0f64, 0usize); MAX_STEPS + 1];
        let (mut scratch, mut next) = (Vec::new(), Vec::new());
        for (i, (q, start)) in samples.points.iter().zip(starts).enumerate() {
            let mut x = start.clone();
            for (k, w) in worst.iter_mut().enumerate() {
                if k > 0 {
                    self.step(q, &x, &mut scratch, &mut next);
                    std::mem::swap(&mut x, &mut next);
                }
                if k < min_steps {
                    continue;
                }
                let e = x
                    .iter()
                    .zip(&reference[i])
                    .zip(scale)
                    .map(|((a, b), s)| if a.is_finite() { (a - b).abs() / s } else { f64::INFINITY })
                    .fold(0.0, f64::max);
                if e > w.0 || e.is_nan() {
                    *w = (if e.is_nan() { f64::INFINITY } else { e }, i);
                }
            }
        }
        for w in worst.iter_mut().take(min_steps) {
            *w = (f64::INFINITY, 0);
        }
        worst
    }
}

/// Why a continuation failed.
enum WalkError {
    /// Newton's method does not settle (the constraint residual where it stops).
    NoPose(f64),
    /// The constraint determinant vanishes or changes sign (its value).
    Toggle(f64),
}

/// Each pose entry's largest magnitude over the samples (at least a tiny positive number).
pub(super) fn scales(reference: &[Vec<f64>]) -> Vec<f64> {
    let width = reference.first().map_or(0, Vec::len);
    (0..width).map(|j| reference.iter().map(|p| p[j].abs()).fold(1e-300, f64::max)).collect()
}

/// A candidate: its start, the cost of the start and of one step, and its errors by step count.
pub(super) struct Candidate<T> {
    /// What the start is (and what building it needs).
    pub start: T,
    /// Its kind, for the certificate.
    pub kind: StartKind,
    /// Operations of the start.
    pub cost: usize,
    /// The largest error by number of steps.
    pub errors: Vec<(f64, usize)>,
}

/// The cheapest `(candidate, steps)` whose error is at most `PREFERRED`, else at most `TOLERANCE`.
pub(super) fn choose<T>(candidates: &[Candidate<T>], step_cost: usize) -> Option<(usize, usize)> {
    for tol in [PREFERRED, TOLERANCE] {
        let mut best: Option<(usize, usize, usize)> = None;
        for (c, cand) in candidates.iter().enumerate() {
            if let Some(k) = cand.errors.iter().position(|e| e.0 <= tol) {
                let cost = cand.cost + k * step_cost;
                if best.is_none_or(|b| cost < b.2) {
                    best = Some((c, k, cost));
                }
            }
        }
        if let Some((c, k, _)) = best {
            return Some((c, k));
        }
    }
    None
}

/// Coefficients of the interpolating polynomial of degree `values.len() - 1` at the Chebyshev nodes
/// `t_i = -cos(pi (2i + 1) / (2n))` of `[-1, 1]`, in ascending powers of `t`: Chebyshev coefficients
/// by the discrete cosine transform, then the monomial form by the three-term recurrence.
pub(super) fn chebyshev_fit(values: &[f64]) -> Vec<f64> {
    let n = values.len();
    let pi = std::f64::consts::PI;
    // values[i] is at t_i = -cos(theta_i) = cos(pi - theta_i).
    let mut cheb = vec![0.0; n];
    for (j, c) in cheb.iter_mut().enumerate() {
        let sum: f64 = values
            .iter()
            .enumerate()
            .map(|(i, v)| v * (j as f64 * (pi - pi * (2 * i + 1) as f64 / (2 * n) as f64)).cos())
            .sum();
        *c = sum * 2.0 / n as f64;
    }
    cheb[0] *= 0.5;
    // T_0 = 1, T_1 = t, T_{j+1} = 2 t T_j - T_{j-1}, as monomial coefficient vectors.
    let mut mono = vec![0.0; n];
    let (mut prev, mut cur) = (vec![0.0; n], vec![0.0; n]);
    prev[0] = 1.0;
    if n > 1 {
        cur[1] = 1.0;
    }
    for (j, &c) in cheb.iter().enumerate() {
        let t = if j == 0 { &prev } else { &cur };
        for (m, v) in mono.iter_mut().zip(t) {
            *m += c * v;
        }
        if j >= 1 && j + 1 < n {
            let mut next = vec![0.0; n];
            for k in 0..n - 1 {
                next[k + 1] += 2.0 * cur[k];
            }
            for k in 0..n {
                next[k] -= prev[k];
            }
            prev = std::mem::replace(&mut cur, next);
        }
    }
    mono
}

/// The Chebyshev nodes of `[-1, 1]` for `n` points, ascending.
pub(super) fn chebyshev_nodes(n: usize) -> Vec<f64> {
    (0..n).map(|i| -(std::f64::consts::PI * (2 * i + 1) as f64 / (2 * n) as f64).cos()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chebyshev_fit_interpolates_a_polynomial_exactly() {
        let p = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t * t;
        let nodes = chebyshev_nodes(4);
        let values: Vec<f64> = nodes.iter().map(|&t| p(t)).collect();
        let c = chebyshev_fit(&values);
        for (got, want) in c.iter().zip([1.0, -2.0, 0.0, 0.5]) {
            assert!((got - want).abs() < 1e-14, "{c:?}");
        }
    }

    #[test]
    fn the_cheapest_candidate_within_the_preferred_accuracy_wins() {
        let cand = |cost, errors: Vec<f64>| Candidate {
            start: (),
            kind: StartKind::Taylor,
            cost,
            errors: errors.into_iter().map(|e| (e, 0)).collect(),
        };
        let c = [cand(10, vec![1.0, 1e-5, 1e-15]), cand(30, vec![1.0, 1e-16]), cand(2, vec![1.0, 1.0, 1e-13])];
        // Step cost 50: 10 + 2 * 50 = 110 against 30 + 50 = 80 (both within 1e-14); the third only reaches
        // the contract.
        assert_eq!(choose(&c, 50), Some((1, 1)));
        assert_eq!(choose(&c[2..], 50), Some((0, 2)));
        assert_eq!(choose(&[cand(1, vec![1.0; 7])], 50), None);
    }

    #[test]
    fn labels_name_the_point() {
        let s = Samples {
            points: vec![],
            from: vec![],
            names: vec!["zs".into(), "zu".into()],
            line: Some(("zu - zs".into(), vec![-1.0, 1.0])),
            region: String::new(),
        };
        assert_eq!(s.label(&[0.0, 0.125]), "zu - zs = 0.125");
        assert_eq!(short(-0.0), "0");
    }
}
