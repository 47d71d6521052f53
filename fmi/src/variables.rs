//! The FMI variables of a model and their value references: one list, in value-reference order, that
//! the model description and the instance both read, so the two cannot disagree.
//!
//! For `n` coordinates, `m` inputs, `k` outputs and `p` parameters the value references are:
//!
//! | value references          | variables                                   |
//! |---------------------------|---------------------------------------------|
//! | `0`                       | `time`                                      |
//! | `1 ..= n`                 | the coordinates `q` (continuous states)     |
//! | `n+1 ..= 2n`              | the velocities `q_dot` (continuous states)  |
//! | `2n+1 ..= 3n`             | the accelerations `q_ddot`                  |
//! | `3n+1 ..= 3n+m`           | the inputs `u`                              |
//! | `3n+m+1 ..= 3n+2m`        | the input rates `u_dot`                     |
//! | `3n+2m+1 ..= 3n+2m+k`     | the outputs                                 |
//! | `3n+2m+k+1 ..= 3n+2m+k+p` | the parameters                              |
//!
//! A variable's value reference is its 0-based position in `<ModelVariables>`.

use mechgen_runtime::ModelInfo;

/// One FMI variable of a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Var {
    /// The independent variable.
    Time,
    /// Coordinate `i`.
    Q(usize),
    /// Velocity `i`.
    Qd(usize),
    /// Acceleration `i`.
    Qdd(usize),
    /// Input `j`.
    U(usize),
    /// Rate of input `j`.
    Ud(usize),
    /// Output `k`.
    Out(usize),
    /// Parameter `l`.
    Param(usize),
}

/// A variable of a group from its index in the group.
type MakeVar = fn(usize) -> Var;

/// The sizes that fix the value references of a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Coordinates.
    pub n: usize,
    /// Inputs.
    pub m: usize,
    /// Outputs.
    pub k: usize,
    /// Parameters.
    pub p: usize,
}

impl Layout {
    /// The layout of a model.
    pub fn of(info: &ModelInfo) -> Layout {
        Layout { n: info.coordinates.len(), m: info.inputs.len(), k: info.outputs.len(), p: info.parameters.len() }
    }

    /// Number of variables.
    pub fn count(&self) -> usize {
        1 + 3 * self.n + 2 * self.m + self.k + self.p
    }

    /// The variable of a value reference, if any.
    pub fn var(&self, vr: u32) -> Option<Var> {
        let Layout { n, m, k, p } = *self;
        let mut i = usize::try_from(vr).ok()?;
        if i == 0 {
            return Some(Var::Time);
        }
        i -= 1;
        let groups: [(usize, MakeVar); 7] =
            [(n, Var::Q), (n, Var::Qd), (n, Var::Qdd), (m, Var::U), (m, Var::Ud), (k, Var::Out), (p, Var::Param)];
        for (len, make) in groups {
            if i < len {
                return Some(make(i));
            }
            i -= len;
        }
        None
    }

    /// The value reference of a variable.
    pub fn vr(&self, var: Var) -> u32 {
        let Layout { n, m, k, .. } = *self;
        let i = match var {
            Var::Time => 0,
            Var::Q(i) => 1 + i,
            Var::Qd(i) => 1 + n + i,
            Var::Qdd(i) => 1 + 2 * n + i,
            Var::U(j) => 1 + 3 * n + j,
            Var::Ud(j) => 1 + 3 * n + m + j,
            Var::Out(o) => 1 + 3 * n + 2 * m + o,
            Var::Param(l) => 1 + 3 * n + 2 * m + k + l,
        };
        u32::try_from(i).unwrap_or(u32::MAX)
    }

    /// Every variable, in value-reference order.
    pub fn all(&self) -> impl Iterator<Item = Var> + '_ {
        (0..self.count()).filter_map(|i| u32::try_from(i).ok().and_then(|vr| self.var(vr)))
    }
}

/// The name of a variable in the model description.
pub fn name(info: &ModelInfo, var: Var) -> String {
    let at = |names: &[&str], i: usize| names.get(i).copied().unwrap_or("?").to_string();
    match var {
        Var::Time => "time".into(),
        Var::Q(i) => at(info.coordinates, i),
        Var::Qd(i) => format!("{}_dot", at(info.coordinates, i)),
        Var::Qdd(i) => format!("{}_ddot", at(info.coordinates, i)),
        Var::U(j) => at(info.inputs, j),
        Var::Ud(j) => format!("{}_dot", at(info.inputs, j)),
        Var::Out(k) => at(info.outputs, k),
        Var::Param(l) => info.parameters.get(l).map_or_else(|| "?".into(), |p| p.name.to_string()),
    }
}

/// The unit of a variable as the model declares it (`m`, `m/s`, `N/m`), or `None` for a dimensionless
/// or undetermined one.
pub fn unit(info: &ModelInfo, var: Var) -> Option<String> {
    fn at(units: &'static [&'static str], i: usize) -> &'static str {
        units.get(i).copied().unwrap_or("")
    }
    let base = match var {
        Var::Time => "s",
        Var::Q(i) | Var::Qd(i) | Var::Qdd(i) => at(info.coordinate_units, i),
        Var::U(j) | Var::Ud(j) => at(info.input_units, j),
        Var::Out(k) => at(info.output_units, k),
        Var::Param(l) => info.parameters.get(l).map_or("", |p| p.unit),
    };
    let per = match var {
        Var::Qd(_) | Var::Ud(_) => "/s",
        Var::Qdd(_) => "/s^2",
        _ => "",
    };
    match (base, per) {
        ("" | "1", "") => None,
        ("", _) => None,
        ("1", per) => Some(format!("1{per}")),
        (base, per) => Some(format!("{base}{per}")),
    }
}
