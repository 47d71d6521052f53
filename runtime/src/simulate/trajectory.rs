//! A recorded run: times, states, accelerations, outputs and inputs, row by row, with CSV output.

use std::io::{self, Write};

use crate::integrate::Stats;
use crate::model::ModelInfo;
use crate::scalar::Scalar;

/// A recorded run. Row `i` holds the values at `t[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory<S> {
    /// What the columns mean.
    pub info: &'static ModelInfo,
    /// Recorded times (s).
    pub t: Vec<f64>,
    states: Vec<S>,
    accelerations: Vec<S>,
    outputs: Vec<S>,
    inputs: Vec<f64>,
    /// Work done by the integrator.
    pub stats: Stats,
    /// The stops the integrator made inside the run (road breakpoints, adaptive methods only).
    pub stops: Vec<f64>,
}

impl<S: Scalar> Trajectory<S> {
    /// An empty trajectory with room for `capacity` records.
    pub(super) fn new(info: &'static ModelInfo, capacity: usize) -> Self {
        let n = info.coordinates.len();
        Self {
            info,
            t: Vec::with_capacity(capacity),
            states: Vec::with_capacity(capacity * 2 * n),
            accelerations: Vec::with_capacity(capacity * n),
            outputs: Vec::with_capacity(capacity * info.outputs.len()),
            inputs: Vec::with_capacity(capacity * 2 * info.inputs.len()),
            stats: Stats::default(),
            stops: Vec::new(),
        }
    }

    /// Appends one record: the time, the state, the accelerations, the outputs and the inputs (heights,
    /// then derivatives). The vectors were reserved for every record in [`new`](Self::new).
    pub(super) fn push(&mut self, t: f64, state: &[S], accelerations: &[S], outputs: &[S], inputs: &[f64]) {
        self.t.push(t);
        self.states.extend_from_slice(state);
        self.accelerations.extend_from_slice(accelerations);
        self.outputs.extend_from_slice(outputs);
        self.inputs.extend_from_slice(inputs);
    }

    /// Number of recorded points.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The state `[q, q_dot]` at point `i`.
    pub fn state(&self, i: usize) -> Option<&[S]> {
        let m = 2 * self.info.coordinates.len();
        self.states.get(i * m..(i + 1) * m)
    }

    /// The accelerations `q_ddot` at point `i`.
    pub fn acceleration(&self, i: usize) -> Option<&[S]> {
        let n = self.info.coordinates.len();
        self.accelerations.get(i * n..(i + 1) * n)
    }

    /// The model outputs at point `i`.
    pub fn output(&self, i: usize) -> Option<&[S]> {
        let k = self.info.outputs.len();
        self.outputs.get(i * k..(i + 1) * k)
    }

    /// The inputs at point `i`: the road heights, then their derivatives.
    pub fn input(&self, i: usize) -> Option<&[f64]> {
        let m = 2 * self.info.inputs.len();
        self.inputs.get(i * m..(i + 1) * m)
    }

    /// Column names in the order of [`row`](Self::row): `t`, the coordinates, their `_dot` and
    /// `_ddot`, the outputs, the inputs and their `_dot`.
    pub fn columns(&self) -> Vec<String> {
        let info = self.info;
        let mut c = vec!["t".to_string()];
        c.extend(info.coordinates.iter().map(|q| q.to_string()));
        c.extend(info.coordinates.iter().map(|q| format!("{q}_dot")));
        c.extend(info.coordinates.iter().map(|q| format!("{q}_ddot")));
        c.extend(info.outputs.iter().map(|o| o.to_string()));
        c.extend(info.inputs.iter().map(|u| u.to_string()));
        c.extend(info.inputs.iter().map(|u| format!("{u}_dot")));
        c
    }

    /// The values of column `name` (see [`columns`](Self::columns)) in lane `lane`.
    pub fn column(&self, name: &str, lane: usize) -> Option<Vec<f64>> {
        let index = self.columns().iter().position(|c| c == name)?;
        (0..self.len()).map(|i| self.row(i, lane).and_then(|r| r.get(index).copied())).collect()
    }

    /// Row `i` of lane `lane`, in the order of [`columns`](Self::columns).
    pub fn row(&self, i: usize, lane: usize) -> Option<Vec<f64>> {
        if lane >= S::LANES {
            return None;
        }
        let mut r = vec![*self.t.get(i)?];
        r.extend(self.state(i)?.iter().map(|v| v.lane(lane)));
        r.extend(self.acceleration(i)?.iter().map(|v| v.lane(lane)));
        r.extend(self.output(i)?.iter().map(|v| v.lane(lane)));
        r.extend_from_slice(self.input(i)?);
        Some(r)
    }

    /// Writes lane `lane` as CSV with a header line (shortest round-trip decimal numbers).
    pub fn write_csv(&self, mut w: impl Write, lane: usize) -> io::Result<()> {
        writeln!(w, "{}", self.columns().join(","))?;
        for i in 0..self.len() {
            let Some(row) = self.row(i, lane) else {
                return Err(io::Error::new(io::ErrorKind::InvalidInput, format!("no lane {lane}")));
            };
            let text: Vec<String> = row.iter().map(|v| v.to_string()).collect();
            writeln!(w, "{}", text.join(","))?;
        }
        Ok(())
    }
}
