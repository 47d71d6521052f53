//! Errors of the integrators (a plain enum, usable without `std`) and of the simulation driver.

use crate::Status;

/// Why an integrator stopped. The integrator's state is left at its last accepted step.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// A slice had the wrong length (`expected` entries, `found` given), or the dimension was zero.
    #[error("wrong dimension: expected {expected}, found {found}")]
    Dimension {
        /// Expected length.
        expected: usize,
        /// Given length.
        found: usize,
    },
    /// The workspace given to a method is too short.
    #[error("workspace too short: {needed} entries needed, {found} given")]
    Workspace {
        /// Entries needed.
        needed: usize,
        /// Entries given.
        found: usize,
    },
    /// An option or argument is out of its domain (a step size that is not positive and finite, a
    /// tolerance that is not positive, a stop before the current time).
    #[error("invalid {name}: {value}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// `step` or `interpolate` was called before `reset`.
    #[error("the integrator was used before reset")]
    NotStarted,
    /// Event times were not sorted ascending, or one was NaN.
    #[error("event times must be sorted ascending and not NaN")]
    UnsortedEvents,
    /// `interpolate` was asked for a time outside the last step.
    #[error("t = {t} is outside the last step [{start}, {end}]")]
    OutOfRange {
        /// Requested time.
        t: f64,
        /// Start of the last step.
        start: f64,
        /// End of the last step.
        end: f64,
    },
    /// The adaptive step size fell below the resolution of the time variable.
    #[error("step size too small at t = {t}: h = {h:e}")]
    StepSizeTooSmall {
        /// Time of the last accepted state.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The right-hand side reported a failure.
    #[error("the model failed at t = {t}: {status}")]
    ModelFailure {
        /// Time at which the failing evaluation was made.
        t: f64,
        /// What the model reported.
        status: Status,
    },
    /// A step produced a state (or error estimate) that is not finite, and the step size could not be
    /// reduced further.
    #[error("the state is not finite at t = {t}")]
    NonFinite {
        /// End time of the step that produced it.
        t: f64,
    },
}

/// A short name for a failure status.
pub fn status_name(status: Status) -> &'static str {
    status.name()
}

#[cfg(feature = "std")]
pub use sim::SimError;

#[cfg(feature = "std")]
mod sim {
    use super::{IntegrateError, status_name};
    use crate::Status;

    /// Why [`simulate`](crate::simulate::simulate) stopped.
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
        /// The model has more inputs than [`MAX_INPUTS`](crate::system::MAX_INPUTS).
        #[error("the model has {inputs} inputs; at most {max} are supported", max = crate::system::MAX_INPUTS)]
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
        #[error("the model failed at t = {t_eval} ({}); last good state at t = {t}", status_name(*status))]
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_line_and_name_the_numbers() {
        let e = IntegrateError::StepSizeTooSmall { t: 15.0, h: 1e-14 };
        assert_eq!(e.to_string(), "step size too small at t = 15: h = 1e-14");
        let e = IntegrateError::ModelFailure { t: 2.5, status: Status::SINGULAR };
        assert_eq!(e.to_string(), "the model failed at t = 2.5: singular pose or mass matrix");
        assert_eq!(status_name(Status::SINGULAR.union(Status::NON_FINITE)).lines().count(), 1);
    }

    #[test]
    fn every_message_is_the_documented_text() {
        let cases = [
            (IntegrateError::Dimension { expected: 4, found: 3 }, "wrong dimension: expected 4, found 3"),
            (IntegrateError::Workspace { needed: 28, found: 7 }, "workspace too short: 28 entries needed, 7 given"),
            (IntegrateError::InvalidOption { name: "h", value: -0.5 }, "invalid h: -0.5"),
            (IntegrateError::NotStarted, "the integrator was used before reset"),
            (IntegrateError::UnsortedEvents, "event times must be sorted ascending and not NaN"),
            (IntegrateError::OutOfRange { t: 3.0, start: 1.0, end: 2.5 }, "t = 3 is outside the last step [1, 2.5]"),
            (IntegrateError::NonFinite { t: 0.25 }, "the state is not finite at t = 0.25"),
            (
                IntegrateError::ModelFailure { t: 1.0, status: Status::SINGULAR.union(Status::NON_FINITE) },
                "the model failed at t = 1: singular pose or mass matrix, and a non-finite result",
            ),
        ];
        for (error, message) in cases {
            assert_eq!(error.to_string(), message);
        }
    }

    #[cfg(feature = "std")]
    #[test]
    fn sim_errors_keep_the_last_state() {
        let e = SimError::from_integrate(IntegrateError::NonFinite { t: 1.5 }, 1.25, vec![1.0, 2.0]);
        assert_eq!(e, SimError::NonFinite { t: 1.25, state: vec![1.0, 2.0], t_eval: 1.5 });
        assert_eq!(e.t(), Some(1.25));
        assert_eq!(e.state(), Some(&[1.0, 2.0][..]));
        assert!(!e.to_string().contains('\n'));
    }
}
