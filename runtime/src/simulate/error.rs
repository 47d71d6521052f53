//! Why a simulation stopped, with the time and state of its last accepted step.

use crate::integrate::IntegrateError;
use crate::model::Status;
use crate::system::MAX_INPUTS;

/// Why [`simulate`](super::simulate) stopped.
///
/// States are flattened component-major with the lanes of a SIMD scalar contiguous:
/// entry `i * LANES + lane` is component `i` of lane `lane` (for `f64` simply the state).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The number of roads differs from the number of model inputs.
    #[error("the model has {expected} input(s) but {found} road(s) were given")]
    InputCount {
        /// Model inputs.
        expected: usize,
        /// Roads given.
        found: usize,
    },
    /// The model has more inputs than [`MAX_INPUTS`].
    #[error("the model has {inputs} inputs; at most {max} are supported", max = MAX_INPUTS)]
    TooManyInputs {
        /// Model inputs.
        inputs: usize,
    },
    /// The initial state has the wrong length (twice the number of coordinates).
    #[error("the initial state must have {expected} entries (coordinates then velocities), found {found}")]
    StateLength {
        /// Expected length.
        expected: usize,
        /// Given length.
        found: usize,
    },
    /// An option is out of its domain.
    #[error("invalid option {name} = {value}: {requirement}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The model reported a failure.
    #[error("the model failed at t = {t_eval} ({status}); last good state at t = {t}")]
    ModelFailure {
        /// Time of the last accepted state.
        t: f64,
        /// The last accepted state.
        state: Vec<f64>,
        /// Time of the failing evaluation.
        t_eval: f64,
        /// What the model reported.
        status: Status,
    },
    /// The state became non-finite.
    #[error("the state became non-finite at t = {t_eval}; last finite state at t = {t}")]
    NonFinite {
        /// Time of the last accepted (finite) state.
        t: f64,
        /// The last accepted state.
        state: Vec<f64>,
        /// End time of the step that produced a non-finite state.
        t_eval: f64,
    },
    /// The adaptive step size collapsed.
    #[error("step size too small at t = {t}: h = {h:e}")]
    StepSizeTooSmall {
        /// Time of the last accepted state.
        t: f64,
        /// The last accepted state.
        state: Vec<f64>,
        /// The step size that was too small.
        h: f64,
    },
    /// The step budget `max_steps` ran out.
    #[error("more than {max_steps} steps before t = {t}")]
    TooManySteps {
        /// Time of the last accepted state.
        t: f64,
        /// The last accepted state.
        state: Vec<f64>,
        /// The budget.
        max_steps: u64,
    },
    /// Any other integrator error (an internal inconsistency; reported, never a panic).
    #[error("integrator error at t = {t}: {source}")]
    Integrate {
        /// Time of the last accepted state.
        t: f64,
        /// The integrator's error.
        source: IntegrateError,
    },
}

impl SimError {
    /// Attaches the time and state of the last accepted step to an integrator error.
    pub(crate) fn from_integrate(error: IntegrateError, t: f64, state: Vec<f64>) -> Self {
        match error {
            IntegrateError::ModelFailure { t: t_eval, status } => Self::ModelFailure { t, state, t_eval, status },
            IntegrateError::NonFinite { t: t_eval } => Self::NonFinite { t, state, t_eval },
            IntegrateError::StepSizeTooSmall { h, .. } => Self::StepSizeTooSmall { t, state, h },
            source => Self::Integrate { t, source },
        }
    }

    /// Time of the last accepted state, where there is one.
    pub fn t(&self) -> Option<f64> {
        match self {
            Self::ModelFailure { t, .. }
            | Self::NonFinite { t, .. }
            | Self::StepSizeTooSmall { t, .. }
            | Self::TooManySteps { t, .. }
            | Self::Integrate { t, .. } => Some(*t),
            _ => None,
        }
    }

    /// The last accepted state, where there is one.
    pub fn state(&self) -> Option<&[f64]> {
        match self {
            Self::ModelFailure { state, .. }
            | Self::NonFinite { state, .. }
            | Self::StepSizeTooSmall { state, .. }
            | Self::TooManySteps { state, .. } => Some(state),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_errors_keep_the_last_state() {
        let e = SimError::from_integrate(IntegrateError::NonFinite { t: 1.5 }, 1.25, vec![1.0, 2.0]);
        assert_eq!(e, SimError::NonFinite { t: 1.25, state: vec![1.0, 2.0], t_eval: 1.5 });
        assert_eq!(e.t(), Some(1.25));
        assert_eq!(e.state(), Some(&[1.0, 2.0][..]));
        assert!(!e.to_string().contains('\n'));
    }
}
