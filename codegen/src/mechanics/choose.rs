//! The certified start of a pose solve, chosen for one mechanism: the region of the declared domain
//! the pose depends on, its samples, the candidate starts (closed form, fitted polynomials, Taylor)
//! as numbers at every sample, and the choice by [`certify::choose`].

use super::certify::{
    self, Candidate, Certificate, FIT_DEGREES, GRID_SAMPLES, LINE_SAMPLES, MAX_STEPS, Problem, Samples, StartKind,
};
use super::error::{MechError, MechErrorKind};
use super::pose::Design;
use super::{Domain, Mechanism};
use crate::algebra::numeric::round_significant;
use crate::expr::tape::Tape;
use crate::expr::{ExprId, Rational, SymbolId};
use crate::loc::Loc;
use num_traits::ToPrimitive;

/// How to build the chosen start.
pub(super) enum Start {
    /// The start symbols keep their Taylor definitions.
    Taylor,
    /// The dependents' starts are these closed forms.
    Closed(Vec<ExprId>),
    /// The fitted positions' starts are polynomials in `s - center` with these coefficients.
    Fitted {
        /// Coefficients per fitted position, ascending powers.
        coefs: Vec<Vec<f64>>,
        /// The centre of the fitted range.
        center: f64,
    },
}

/// The chosen pose solve.
pub(super) struct Plan {
    /// Its start.
    pub start: Start,
    /// Its unrolled Newton steps.
    pub steps: usize,
    /// What certification proved.
    pub certificate: Certificate,
}

/// What certification needs of the pose solve being built.
pub(super) struct Setup<'a> {
    /// The constraints `Phi(x, q)`.
    pub eqs: &'a [ExprId],
    /// `Phi_q` of the constraints (which coordinates the pose depends on).
    pub phiq: &'a [Vec<ExprId>],
    /// The invariant combination `s = c . q` and its leading coordinate, if any.
    pub reduced: Option<&'a (Vec<Rational>, usize)>,
    /// `det Phi_x` (an expression of the coordinates and the dependents) and its design value.
    pub det: ExprId,
    pub det0: f64,
    /// The start symbols (pose layout), defined as the Taylor start.
    pub starts: &'a [SymbolId],
    /// One Newton step from the start symbols (pose layout).
    pub one: &'a [ExprId],
    /// The positions of the pose layout that Newton's method solves for (and a fit fits).
    pub fitted: &'a [usize],
    /// The closed form of the dependents, if the constraints have one.
    pub closed: Option<Vec<ExprId>>,
    /// Where errors point.
    pub loc: Loc,
}

/// A line `s = c . q` through the design point with its range.
struct Line {
    c: Vec<f64>,
    k_star: usize,
    lo: f64,
    hi: f64,
    text: String,
}

impl Mechanism {
    /// Certifies the pose solve over the declared domain and chooses its start and step count.
    pub(super) fn certify(&mut self, setup: Setup<'_>, design: &Design) -> Result<Plan, MechError> {
        let problem = self.problem(&setup, design)?;
        let line = self.line(&setup)?;
        let samples = match &line {
            Some(l) => self.line_samples(l),
            None => self.grid_samples(&setup)?,
        };
        let q_and_tail = self.q_and_tail();
        let start_values: Vec<ExprId> = setup.starts.iter().map(|&s| self.pool.sym(s)).collect();
        let taylor = Tape::new(&self.pool, &q_and_tail, &start_values).map_err(tape_error(setup.loc))?;
        let design_pose = taylor.eval(&problem_inputs(&vec![0.0; self.coords.len()], &problem.fixed));
        let reference = problem.trace(&samples, &design_pose)?;
        let scale = certify::scales(&reference);
        let inputs_at = |q: &[f64]| problem_inputs(q, &problem.fixed);
        let taylor_starts: Vec<Vec<f64>> = samples.points.iter().map(|q| taylor.eval(&inputs_at(q))).collect();
        let mut candidates: Vec<Candidate<Start>> = Vec::new();
        if let Some(closed) = &setup.closed {
            let tape = Tape::new(&self.pool, &q_and_tail, closed).map_err(tape_error(setup.loc))?;
            let starts: Vec<Vec<f64>> = samples.points.iter().map(|q| tape.eval(&inputs_at(q))).collect();
            let errors = problem.errors(&samples, &reference, &scale, &starts, 0);
            candidates.push(Candidate {
                start: Start::Closed(closed.clone()),
                kind: StartKind::ClosedForm,
                cost: tape.cost(),
                errors,
            });
        }
        if let Some(l) = &line {
            for degree in FIT_DEGREES {
                let Some((coefs, center)) = self.fit(&problem, l, &samples, &reference, setup.fitted, degree) else {
                    continue;
                };
                let starts: Vec<Vec<f64>> = samples
                    .points
                    .iter()
                    .zip(&taylor_starts)
                    .map(|(q, t)| {
                        let s: f64 = l.c.iter().zip(q).map(|(c, q)| c * q).sum();
                        let mut v = t.clone();
                        for (&j, a) in setup.fitted.iter().zip(&coefs) {
                            v[j] = polynomial(a, s - center);
                        }
                        v
                    })
                    .collect();
                let errors = problem.errors(&samples, &reference, &scale, &starts, 1);
                let cost = degree + 2 * degree * setup.fitted.len();
                candidates.push(Candidate {
                    start: Start::Fitted { coefs, center },
                    kind: StartKind::Fitted { degree },
                    cost,
                    errors,
                });
            }
        }
        let errors = problem.errors(&samples, &reference, &scale, &taylor_starts, 1);
        candidates.push(Candidate { start: Start::Taylor, kind: StartKind::Taylor, cost: taylor.cost(), errors });
        let Some((c, steps)) = certify::choose(&candidates, problem.step.cost()) else {
            let best = candidates
                .iter()
                .map(|c| c.errors[MAX_STEPS])
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap_or((f64::INFINITY, 0));
            return Err(MechError::new(
                setup.loc,
                MechErrorKind::NotCertified {
                    at: samples.label(&samples.points[best.1]),
                    error: best.0,
                    steps: MAX_STEPS,
                },
            ));
        };
        let chosen = candidates.swap_remove(c);
        let (worst, at) = chosen.errors[steps];
        let certificate = Certificate {
            region: samples.region.clone(),
            points: samples.points.len(),
            start: chosen.kind,
            steps,
            worst,
            worst_at: samples.label(&samples.points[at]),
        };
        Ok(Plan { start: chosen.start, steps, certificate })
    }

    /// The inputs of a tape of `q` alone: the coordinates, then [`Mechanism::tail_symbols`].
    fn q_and_tail(&self) -> Vec<SymbolId> {
        let mut syms = self.coords.clone();
        syms.extend(self.tail_symbols());
        syms
    }

    /// Parameters, inputs, input rates and time, in the order of [`Problem::fixed`].
    fn tail_symbols(&self) -> Vec<SymbolId> {
        let mut syms: Vec<SymbolId> = self.params.iter().map(|p| p.symbol).collect();
        syms.extend(&self.inputs);
        syms.extend(&self.input_rates);
        syms.push(self.time);
        syms
    }

    /// The numeric problem: one step and `det Phi_x` as tapes.
    fn problem(&mut self, setup: &Setup<'_>, design: &Design) -> Result<Problem, MechError> {
        let err = tape_error(setup.loc);
        let tail = self.tail_symbols();
        let mut step_in = self.coords.clone();
        step_in.extend(setup.starts);
        step_in.extend(&tail);
        let step = Tape::new(&self.pool, &step_in, setup.one).map_err(&err)?;
        let mut det_in = self.coords.clone();
        det_in.extend(&self.dependents);
        det_in.extend(&tail);
        let det = Tape::new(&self.pool, &det_in, &[setup.det]).map_err(&err)?;
        let residual = Tape::new(&self.pool, &det_in, setup.eqs).map_err(&err)?;
        let mut fixed: Vec<f64> = design.params.iter().map(|p| p.1).collect();
        fixed.extend(std::iter::repeat_n(0.0, tail.len() - self.params.len()));
        Ok(Problem {
            step,
            det,
            residual,
            fixed,
            n: self.coords.len(),
            nx: self.dependents.len(),
            det0: setup.det0,
            loc: setup.loc,
        })
    }

    /// The coordinates the pose depends on (a column of `Phi_q` that is not identically zero).
    fn involved(&self, phiq: &[Vec<ExprId>]) -> Vec<usize> {
        let zero = self.pool.zero();
        (0..self.coords.len()).filter(|&k| phiq.iter().any(|row| row[k] != zero)).collect()
    }

    /// The line of the invariant combination with its range from the declared domain, if the pose
    /// depends on one combination.
    fn line(&self, setup: &Setup<'_>) -> Result<Option<Line>, MechError> {
        let involved = self.involved(setup.phiq);
        let (c, k_star) = match setup.reduced {
            Some((c, k)) => (c.iter().map(|r| r.to_f64().unwrap_or(f64::NAN)).collect::<Vec<f64>>(), *k),
            None if involved.len() == 1 => {
                let mut c = vec![0.0; self.coords.len()];
                c[involved[0]] = 1.0;
                (c, involved[0])
            }
            None => return Ok(None),
        };
        let names: Vec<String> = self.coords.iter().map(|&q| self.name_of(q)).collect();
        let text = combination_text(&c, k_star, &names);
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        // Declared ranges of this combination (any multiple of it).
        for d in &self.domains {
            let lambda = d.coeffs[k_star];
            if lambda != 0.0 && d.coeffs.iter().zip(&c).all(|(w, c)| (w - lambda * c).abs() <= 1e-12 * lambda.abs()) {
                let (a, b) = ((d.lo - d.offset) / lambda, (d.hi - d.offset) / lambda);
                lo = lo.max(a.min(b));
                hi = hi.min(a.max(b));
            }
        }
        // Ranges of the coordinates it combines.
        let ranges: Vec<Option<(f64, f64)>> =
            (0..self.coords.len()).map(|k| coordinate_range(&self.domains, k)).collect();
        if c.iter().enumerate().all(|(k, &ck)| ck == 0.0 || ranges[k].is_some()) {
            let (mut a, mut b) = (0.0, 0.0);
            for (k, &ck) in c.iter().enumerate() {
                if let Some((l, h)) = ranges[k].filter(|_| ck != 0.0) {
                    a += (ck * l).min(ck * h);
                    b += (ck * l).max(ck * h);
                }
            }
            lo = lo.max(a);
            hi = hi.min(b);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(MechError::new(setup.loc, MechErrorKind::NoDomain(text)));
        }
        if lo >= hi {
            return Err(MechError::new(setup.loc, MechErrorKind::EmptyDomain(text)));
        }
        Ok(Some(Line { c, k_star, lo, hi, text }))
    }

    /// Evenly spaced samples along the line, ordered for continuation outwards from the design point.
    fn line_samples(&self, l: &Line) -> Samples {
        let n = LINE_SAMPLES;
        let s_of = |i: usize| l.lo + (l.hi - l.lo) * i as f64 / (n - 1) as f64;
        let center = (0..n).min_by(|&a, &b| s_of(a).abs().total_cmp(&s_of(b).abs())).unwrap_or(0);
        let order: Vec<usize> = (center..n).chain((0..center).rev()).collect();
        let mut points = Vec::with_capacity(n);
        let mut from = Vec::with_capacity(n);
        for (pos, &i) in order.iter().enumerate() {
            let mut q = vec![0.0; self.coords.len()];
            q[l.k_star] = s_of(i) / l.c[l.k_star];
            points.push(q);
            from.push(match pos {
                0 => usize::MAX,
                _ if i == center + 1 || i + 1 == center => 0,
                _ => pos - 1,
            });
        }
        let names = self.coords.iter().map(|&q| self.name_of(q)).collect();
        let region = format!("{} in [{}, {}]", l.text, certify::short(l.lo), certify::short(l.hi));
        Samples { points, from, names, line: Some((l.text.clone(), l.c.clone())), region }
    }

    /// A grid over the ranges of the coordinates the pose depends on (at most 3), in breadth-first
    /// order from the grid point nearest the design point; points outside a declared range are left out.
    fn grid_samples(&self, setup: &Setup<'_>) -> Result<Samples, MechError> {
        let involved = self.involved(setup.phiq);
        let names: Vec<String> = self.coords.iter().map(|&q| self.name_of(q)).collect();
        if involved.len() > GRID_SAMPLES.len() {
            return Err(MechError::new(setup.loc, MechErrorKind::TooManyDimensions(involved.len())));
        }
        let m = GRID_SAMPLES[involved.len().max(1) - 1];
        let mut axes = Vec::with_capacity(involved.len());
        for &k in &involved {
            let Some((lo, hi)) = coordinate_range(&self.domains, k) else {
                return Err(MechError::new(setup.loc, MechErrorKind::NoDomain(names[k].clone())));
            };
            axes.push((0..m).map(|i| lo + (hi - lo) * i as f64 / (m - 1) as f64).collect::<Vec<f64>>());
        }
        let applies = |d: &Domain| d.coeffs.iter().enumerate().all(|(k, &w)| w == 0.0 || involved.contains(&k));
        let inside = |q: &[f64]| self.domains.iter().filter(|d| applies(d)).all(|d| d.contains(q));
        let dims = involved.len();
        let start: Vec<usize> =
            axes.iter().map(|a| (0..m).min_by(|&x, &y| a[x].abs().total_cmp(&a[y].abs())).unwrap_or(0)).collect();
        let point = |idx: &[usize]| {
            let mut q = vec![0.0; self.coords.len()];
            for (d, &k) in involved.iter().enumerate() {
                q[k] = axes[d][idx[d]];
            }
            q
        };
        // Breadth-first over the grid: each point traced from a neighbour already traced.
        let mut seen = vec![usize::MAX; m.pow(dims as u32)];
        let flat = |idx: &[usize]| idx.iter().fold(0, |acc, &i| acc * m + i);
        let mut queue = std::collections::VecDeque::from([start.clone()]);
        seen[flat(&start)] = 0;
        let (mut points, mut from) = (vec![point(&start)], vec![usize::MAX]);
        while let Some(idx) = queue.pop_front() {
            let here = seen[flat(&idx)];
            for d in 0..dims {
                for step in [-1i64, 1] {
                    let v = idx[d] as i64 + step;
                    if v < 0 || v >= m as i64 {
                        continue;
                    }
                    let mut next = idx.clone();
                    next[d] = v as usize;
                    if seen[flat(&next)] != usize::MAX {
                        continue;
                    }
                    seen[flat(&next)] = points.len();
                    points.push(point(&next));
                    from.push(here);
                    queue.push_back(next);
                }
            }
        }
        // Leave out the points outside a declared range (they still carry the continuation).
        let keep: Vec<bool> = points.iter().map(|q| inside(q)).collect();
        let region = involved
            .iter()
            .map(|&k| {
                let (lo, hi) = coordinate_range(&self.domains, k).unwrap_or((0.0, 0.0));
                format!("{} in [{}, {}]", names[k], certify::short(lo), certify::short(hi))
            })
            .collect::<Vec<_>>()
            .join(", ");
        if keep.iter().all(|&k| k) {
            return Ok(Samples { points, from, names, line: None, region });
        }
        Ok(Samples { points, from, names, line: None, region: format!("{region} (within the declared ranges)") })
    }

    /// The fitted start of `degree` along the line: coefficients per fitted position in powers of
    /// `s - center`, rounded to 12 significant digits (so the emitted code does not depend on the last
    /// bit of the platform's `sin`), or `None` when a node's pose cannot be traced.
    fn fit(
        &self,
        problem: &Problem,
        l: &Line,
        samples: &Samples,
        reference: &[Vec<f64>],
        fitted: &[usize],
        degree: usize,
    ) -> Option<(Vec<Vec<f64>>, f64)> {
        let (center, half) = (0.5 * (l.lo + l.hi), 0.5 * (l.hi - l.lo));
        let center = if center.abs() <= 1e-12 * half { 0.0 } else { center };
        let nodes = certify::chebyshev_nodes(degree + 1);
        let s_of_sample: Vec<f64> = samples.points.iter().map(|q| q[l.k_star] * l.c[l.k_star]).collect();
        let mut node_poses = Vec::with_capacity(nodes.len());
        for &t in &nodes {
            let s = center + half * t;
            let nearest = (0..samples.points.len())
                .min_by(|&a, &b| (s_of_sample[a] - s).abs().total_cmp(&(s_of_sample[b] - s).abs()))?;
            let mut q = vec![0.0; self.coords.len()];
            q[l.k_star] = s / l.c[l.k_star];
            node_poses.push(problem.pose_near(&samples.points[nearest], &reference[nearest], &q)?);
        }
        let coefs = fitted
            .iter()
            .map(|&j| {
                let values: Vec<f64> = node_poses.iter().map(|p| p[j]).collect();
                certify::chebyshev_fit(&values)
                    .iter()
                    .enumerate()
                    .map(|(p, &a)| round_significant(a / half.powi(p as i32), 12))
                    .collect()
            })
            .collect();
        Some((coefs, center))
    }
}

/// `sum_p a_p u^p`, the fitted start (powers by repeated squaring). The emitted code computes the
/// same polynomial in another order (positive and negative terms in separate sums); the difference,
/// about 1e-15 of the value, is far below what the mandatory Newton step after a fit removes.
fn polynomial(a: &[f64], u: f64) -> f64 {
    a.iter().enumerate().map(|(p, &c)| c * crate::expr::eval::powi(u, p as i64)).sum()
}

fn problem_inputs(q: &[f64], fixed: &[f64]) -> Vec<f64> {
    let mut x = q.to_vec();
    x.extend_from_slice(fixed);
    x
}

fn tape_error(loc: Loc) -> impl Fn(crate::expr::tape::TapeError) -> MechError {
    move |e| MechError::new(loc, MechErrorKind::DesignEvaluation(e.to_string()))
}

/// The declared range of coordinate `k` alone (the intersection of its ranges), if any.
fn coordinate_range(domains: &[Domain], k: usize) -> Option<(f64, f64)> {
    let mut range: Option<(f64, f64)> = None;
    for d in domains {
        let w = d.coeffs[k];
        if w == 0.0 || d.coeffs.iter().enumerate().any(|(j, &c)| j != k && c != 0.0) {
            continue;
        }
        let (a, b) = ((d.lo - d.offset) / w, (d.hi - d.offset) / w);
        let (a, b) = (a.min(b), a.max(b));
        range = Some(match range {
            Some((lo, hi)) => (lo.max(a), hi.min(b)),
            None => (a, b),
        });
    }
    range
}

/// `c . q` as text, the leading coordinate first (`zu - zs`, `phi`, `2*x + y`).
fn combination_text(c: &[f64], k_star: usize, names: &[String]) -> String {
    let mut order: Vec<usize> = vec![k_star];
    order.extend((0..c.len()).filter(|&k| k != k_star && c[k] != 0.0));
    let mut text = String::new();
    for (i, &k) in order.iter().enumerate() {
        let v = c[k];
        let mag = v.abs();
        let factor = if mag == 1.0 { String::new() } else { format!("{}*", certify::short(mag)) };
        match (i, v < 0.0) {
            (0, false) => text.push_str(&format!("{factor}{}", names[k])),
            (0, true) => text.push_str(&format!("-{factor}{}", names[k])),
            (_, false) => text.push_str(&format!(" + {factor}{}", names[k])),
            (_, true) => text.push_str(&format!(" - {factor}{}", names[k])),
        }
    }
    text
}
