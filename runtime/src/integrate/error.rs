//! Why an integrator stopped: a plain enum of numbers and names, usable without `std`.

use crate::model::Status;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_line_and_name_the_numbers() {
        let e = IntegrateError::StepSizeTooSmall { t: 15.0, h: 1e-14 };
        assert_eq!(e.to_string(), "step size too small at t = 15: h = 1e-14");
        let e = IntegrateError::ModelFailure { t: 2.5, status: Status::SINGULAR };
        assert_eq!(e.to_string(), "the model failed at t = 2.5: singular pose or mass matrix");
        assert_eq!(Status::SINGULAR.union(Status::NON_FINITE).name().lines().count(), 1);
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
}
