//! Errors of the roads: a parameter outside its domain (any road, without `std`) with the checks that
//! report it, and (with `std`) a CSV profile that cannot be loaded or a spec that cannot be parsed.

/// A road parameter outside its domain.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("invalid {road} road: {parameter} = {value} {requirement}")]
pub struct InvalidRoad {
    /// Kind of road (`step`, `pulse`, ...).
    pub road: &'static str,
    /// The parameter.
    pub parameter: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must satisfy.
    pub requirement: &'static str,
}

/// `Ok(value)` when `value` is finite.
pub(super) fn finite(road: &'static str, parameter: &'static str, value: f64) -> Result<f64, InvalidRoad> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InvalidRoad { road, parameter, value, requirement: "must be finite" })
    }
}

/// `Ok(value)` when `value` is finite and positive.
pub(super) fn positive(road: &'static str, parameter: &'static str, value: f64) -> Result<f64, InvalidRoad> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(InvalidRoad { road, parameter, value, requirement: "must be positive and finite" })
    }
}

/// Why a CSV road profile could not be loaded.
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CsvError {
    /// The file could not be opened or read.
    #[error("cannot read road profile {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        kind: std::io::ErrorKind,
        /// The system's message.
        message: String,
    },
    /// A record is not two numbers.
    #[error("road profile {path}, line {line}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// Line number (1-based).
        line: u64,
        /// What is wrong with it.
        message: String,
    },
    /// Fewer than two points.
    #[error("road profile {path}: at least 2 points are needed, found {found}")]
    TooFewPoints {
        /// The file.
        path: String,
        /// Points found.
        found: usize,
    },
    /// The abscissa does not increase strictly.
    #[error("road profile {path}, line {line}: abscissa {value} is not after the previous one, {previous}")]
    NotIncreasing {
        /// The file.
        path: String,
        /// Line number (1-based).
        line: u64,
        /// The abscissa on that line.
        value: f64,
        /// The abscissa before it.
        previous: f64,
    },
}

/// Why a road spec could not be turned into a road. Every message is one line.
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RoadError {
    /// The spec (or one of its `+` terms) is empty.
    #[error("empty road spec")]
    Empty,
    /// The kind before `:` is not known.
    #[error("unknown road kind `{kind}` (known: {known})")]
    UnknownKind {
        /// What was given.
        kind: String,
        /// The known kinds.
        known: &'static str,
    },
    /// A required parameter is missing.
    #[error("{kind}: missing parameter `{name}`")]
    MissingParameter {
        /// Road kind.
        kind: &'static str,
        /// Parameter name.
        name: &'static str,
    },
    /// A parameter that this kind does not take.
    #[error("{kind}: unknown parameter `{name}` (expected {expected})")]
    UnknownParameter {
        /// Road kind.
        kind: &'static str,
        /// What was given.
        name: String,
        /// The parameters it takes.
        expected: &'static str,
    },
    /// A parameter given twice.
    #[error("{kind}: parameter `{name}` given twice")]
    DuplicateParameter {
        /// Road kind.
        kind: &'static str,
        /// Parameter name.
        name: String,
    },
    /// An argument that is not `name=value`.
    #[error("{kind}: malformed argument `{argument}` (expected name=value)")]
    Malformed {
        /// Road kind.
        kind: &'static str,
        /// The argument.
        argument: String,
    },
    /// A value that does not parse as a number.
    #[error("{kind}: `{name}={value}` is not a number")]
    BadNumber {
        /// Road kind.
        kind: &'static str,
        /// Parameter name.
        name: String,
        /// The text given.
        value: String,
    },
    /// A value outside a fixed set of words (an ISO class, an interpolation).
    #[error("{kind}: `{value}` is not a valid {what} (expected {expected})")]
    BadChoice {
        /// Road kind.
        kind: &'static str,
        /// What the value names.
        what: &'static str,
        /// The text given.
        value: String,
        /// The valid choices.
        expected: &'static str,
    },
    /// A parameter outside its domain.
    #[error(transparent)]
    Invalid(#[from] InvalidRoad),
    /// A CSV profile could not be loaded.
    #[error(transparent)]
    Csv(#[from] CsvError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_road_message_is_one_line() {
        let e = InvalidRoad { road: "step", parameter: "t1", value: 1.0, requirement: "must exceed t0 = 2" };
        assert_eq!(e.to_string(), "invalid step road: t1 = 1 must exceed t0 = 2");
    }
}
