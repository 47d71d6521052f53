//! A text summary of a compiled mechanism: coordinates, solved dependents, the pose solve, groupings,
//! mass matrix and operation counts (snapshot material and documentation).

use std::fmt::Write as _;

use super::compile::{ACC, Compiled, MASS, NZPIVOT, OUT, PIVOT, RESID};
use crate::expr::SymbolId;

impl Compiled {
    /// A text summary of the derivation: coordinates, solved dependents, groupings, mass matrix and
    /// operation counts (snapshot material and documentation).
    pub fn summary(&self) -> String {
        let m = &self.mechanism;
        let p = &m.pool;
        let mut s = String::new();
        let names = |v: &[SymbolId]| v.iter().map(|&x| p.symbol(x).name.clone()).collect::<Vec<_>>().join(", ");
        let _ = writeln!(s, "model {} ({})", m.name, m.display_name);
        let _ = writeln!(s, "coordinates: {}", names(&m.coords));
        let _ = writeln!(s, "inputs: {}", names(&m.inputs));
        let _ = writeln!(s, "parameters: {}", m.params.iter().map(|x| x.name.clone()).collect::<Vec<_>>().join(", "));
        let dims = &self.derivation.dimensions;
        let unit_list = |names: &[SymbolId], units: &[Option<crate::mechanics::Dim>]| -> String {
            names
                .iter()
                .zip(units)
                .map(|(&x, d)| format!("{} {}", p.symbol(x).name, d.map_or_else(|| "?".to_string(), |d| d.to_string())))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(s, "units (declared or inferred): {}", unit_list(&m.coords, &dims.coordinates));
        if !m.inputs.is_empty() {
            let _ = writeln!(s, "input units: {}", unit_list(&m.inputs, &dims.inputs));
        }
        if !self.derivation.dependents.is_empty() {
            let _ = writeln!(s, "\ndependent coordinates (constraints solved exactly):");
            for &(d, e) in &self.derivation.dependents {
                match &self.derivation.pose {
                    // The Newton expression is long and says little: show the start.
                    Some(pose) => {
                        let starts = &pose.starts;
                        let start =
                            starts.iter().find(|&&st| p.symbol(st).name == format!("__start_{}", p.symbol(d).name));
                        let def =
                            start.and_then(|&st| p.symbol(st).definition).map_or_else(String::new, |x| p.print(x));
                        let _ = writeln!(s, "  {}: Newton steps from {def}", p.symbol(d).name);
                    }
                    None => {
                        let _ = writeln!(s, "  {} = {}", p.symbol(d).name, p.print(e));
                    }
                }
            }
            if let Some(pose) = self.derivation.pose.as_ref().filter(|p| !p.trig.is_empty()) {
                let names: Vec<String> =
                    pose.trig.iter().map(|&(t, n)| format!("{} = {}", p.symbol(t).name, p.print(n))).collect();
                let _ = writeln!(s, "  Newton unknowns with the pose (sin^2 + cos^2 = 1): {}", names.join(", "));
            }
        }
        if let Some(pose) = &self.derivation.pose {
            let c = &pose.certificate;
            let _ = writeln!(
                s,
                "pose: {} then {} Newton step(s), certified over {} ({} points): worst error {:.1e} relative, at {}; singular when |det_Phi_x| <= {:e}",
                c.start,
                c.steps,
                c.region,
                c.points,
                c.worst,
                c.worst_at,
                pose.nonzero_pivots.first().map_or(0.0, |p| p.1)
            );
        }
        if let Some(d) = self.derivation.shared_denominator {
            let def = p.as_sym(d).and_then(|x| p.symbol(x).definition).unwrap_or(d);
            let _ = writeln!(s, "shared denominator: S = {}", p.print(def));
        }
        let _ = writeln!(s, "\nmass matrix M(q):");
        for (i, row) in self.derivation.mass.iter().enumerate() {
            for (j, &e) in row.iter().enumerate().skip(i) {
                let _ = writeln!(s, "  M[{i}][{j}] = {}", p.print(e));
            }
        }
        let _ = writeln!(s, "\nparameter groupings (computed once per parameter set):");
        let _ = write!(s, "{}", indent(&self.groupings.to_string()));
        let _ = writeln!(s, "  # {}", self.groupings.op_count());
        let rhs = self.function(&[ACC, PIVOT, NZPIVOT, RESID]);
        let _ = writeln!(s, "\nrhs: {}", rhs.op_count());
        let _ = writeln!(s, "mass_matrix: {}", self.function(&[MASS]).op_count());
        let _ = writeln!(s, "outputs: {}", self.function(&[OUT]).op_count());
        s
    }
}

fn indent(text: &str) -> String {
    text.lines().map(|l| format!("  {l}\n")).collect()
}
