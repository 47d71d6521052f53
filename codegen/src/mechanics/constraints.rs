//! The constraints of a mechanism solved for its dependent coordinates: linear constraints exactly,
//! with removable singularities cancelled and a denominator shared by several dependents named (as
//! the paper's `S`); nonlinear constraints by the pose solve of [`super::pose`].

use std::collections::HashMap;

use super::error::{MechError, MechErrorKind};
use super::{Mechanism, Pose, at};
use crate::algebra::SolveError;
use crate::expr::{ExprId, Node, SymbolId};
use crate::loc::Loc;

/// The dependent coordinates, defined.
pub(super) struct SolvedConstraints {
    /// Each dependent and its value (an expression of the coordinates, or the Newton pose).
    pub dependents: Vec<(SymbolId, ExprId)>,
    /// The shared denominator of a linear solution, when one remains after cancellation.
    pub shared_denominator: Option<ExprId>,
    /// The pose solve of nonlinear constraints.
    pub pose: Option<Pose>,
}

impl Mechanism {
    /// Solves the constraints for the dependent coordinates and defines them, cancelling removable
    /// singularities of linear constraints exactly.
    pub(super) fn solve_constraints(&mut self) -> Result<SolvedConstraints, MechError> {
        if self.dependents.is_empty() {
            return Ok(SolvedConstraints { dependents: Vec::new(), shared_denominator: None, pose: None });
        }
        let mut eqs = Vec::with_capacity(self.constraints.len());
        for (eq, loc) in self.constraints.clone() {
            let e = self.simplify(eq, loc)?;
            // Intermediates other than dependents are seen through.
            let deps = self.dependents.clone();
            let e = self.inline_except(e, &deps).map_err(at(loc))?;
            eqs.push(e);
        }
        let deps = self.dependents.clone();
        let dep_loc = self.constraints.first().map_or(self.name_loc, |c| c.1);
        let linear = self.pool.solve_linear(&eqs, &deps);
        if let Err(SolveError::NonLinear { equation, .. }) = &linear {
            if self.design.iter().all(Option::is_some) {
                return self.solve_nonlinear(&eqs);
            }
            return Err(MechError::new(self.constraints[*equation].1, MechErrorKind::NonlinearWithoutDesign));
        }
        let sol = linear.map_err(|e| self.solve_error(e, dep_loc))?;
        let vals = sol.values(&mut self.pool).map_err(at(dep_loc))?;
        let mut parts = Vec::with_capacity(vals.len());
        for v in vals {
            let (num, den) = self.pool.numer_denom(v).map_err(at(dep_loc))?;
            parts.push((num, den));
        }
        // A denominator shared by several dependents after cancellation is named, as the paper's S.
        let one = self.pool.one();
        let mut shared = None;
        let mut counts: HashMap<ExprId, usize> = HashMap::new();
        for &(_, d) in &parts {
            if d != one && !matches!(self.pool.node(d), Node::Num(_)) {
                *counts.entry(d).or_insert(0) += 1;
            }
        }
        let best = parts.iter().map(|p| p.1).find(|d| counts.get(d).copied().unwrap_or(0) >= 2);
        let mut sigma = None;
        if let Some(d) = best {
            let err = at(dep_loc);
            let s_name = if self.pool.lookup("S").is_none() { "S" } else { "S_shared" };
            let s = self.pool.fresh_intermediate(s_name, d);
            let s_e = self.pool.sym(s);
            let inv = self.pool.powi(s_e, -1).map_err(&err)?;
            let g_name = if self.pool.lookup("sigma").is_none() { "sigma" } else { "sigma_shared" };
            let g = self.pool.fresh_intermediate(g_name, inv);
            sigma = Some((d, self.pool.sym(g)));
            shared = Some(s_e);
        }
        let mut dependents = Vec::with_capacity(deps.len());
        for (k, &(num, den)) in parts.iter().enumerate() {
            let value = match sigma {
                Some((d, g)) if d == den => self.pool.mul2(num, g),
                _ => self.pool.div(num, den).map_err(at(dep_loc))?,
            };
            self.pool.define(deps[k], value);
            dependents.push((deps[k], value));
        }
        Ok(SolvedConstraints { dependents, shared_denominator: shared, pose: None })
    }

    /// The user's error for a failed linear solve.
    fn solve_error(&self, e: SolveError, dep_loc: Loc) -> MechError {
        let deps = &self.dependents;
        match e {
            SolveError::Singular { column } => {
                MechError::new(dep_loc, MechErrorKind::SingularConstraints(self.name_of(deps[column])))
            }
            SolveError::Underdetermined { rank, unknowns } => {
                MechError::new(dep_loc, MechErrorKind::Underdetermined { rank, unknowns })
            }
            SolveError::Inconsistent { equation } => {
                MechError::new(self.constraints[equation].1, MechErrorKind::Inconsistent)
            }
            // Reached only when a design value is missing (otherwise the constraints are solved as
            // nonlinear ones): the same error as there.
            SolveError::NonLinear { equation, .. } => {
                MechError::new(self.constraints[equation].1, MechErrorKind::NonlinearWithoutDesign)
            }
            SolveError::Algebra(a) => MechError::new(dep_loc, a.into()),
        }
    }
}
