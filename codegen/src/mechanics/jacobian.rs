//! The exact linearisation of the equations of motion: the partial derivatives of the accelerations
//! `q̈ = −M⁻¹ h` by the coordinates, velocities, inputs and input rates.
//!
//! The accelerations are differentiated as they are solved, through the named entries of `M` and
//! `h` (chain rule over the definitions) and through the dependents of the constraints: a dependent
//! of linear constraints by its solved expression, one of nonlinear constraints by its implicit
//! partials `∂s/∂q = −Φ_s⁻¹ Φ_q`. Nothing is approximated; the derivatives share the DAG of the
//! accelerations, so lowering shares their common subexpressions.

use super::error::MechError;
use super::{Mechanism, at};
use crate::expr::{ExprId, SymbolId};

impl Mechanism {
    /// The variables of the Jacobian's columns: coordinates, velocities, inputs, input rates.
    pub fn jacobian_variables(&self) -> Vec<SymbolId> {
        let mut v = self.coords.clone();
        v.extend(&self.vels);
        v.extend(&self.inputs);
        v.extend(&self.input_rates);
        v
    }

    /// `∂q̈_i/∂x_j` for every acceleration and every variable of [`Mechanism::jacobian_variables`].
    pub(super) fn jacobian(&mut self, accelerations: &[ExprId]) -> Result<Vec<Vec<ExprId>>, MechError> {
        let err = at(self.name_loc);
        let vars = self.jacobian_variables();
        let mut rows = Vec::with_capacity(accelerations.len());
        let zero = self.pool.zero();
        for &a in accelerations {
            // Only the variables an acceleration depends on are differentiated by: in a sparse system
            // (a chain of springs) each depends on a few, and the rest of its row is 0.
            let deps = self.pool.dependencies(a);
            let mut row = Vec::with_capacity(vars.len());
            for &x in &vars {
                row.push(if deps.binary_search(&x).is_ok() { self.pool.diff(a, x).map_err(&err)? } else { zero });
            }
            rows.push(row);
        }
        Ok(rows)
    }
}
