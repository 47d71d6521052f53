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

/// `text` with its control characters escaped (`\n`, `\u{0}`): the messages below quote what the user
/// gave, and must stay one line whatever it holds.
#[cfg(feature = "std")]
fn one_line(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return std::borrow::Cow::Borrowed(text);
    }
    text.chars().map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() }).collect()
}

/// Why a CSV road profile could not be loaded.
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CsvError {
    /// The file could not be opened or read.
    #[error("cannot read road profile {}: {}", one_line(.path), one_line(.message))]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        kind: std::io::ErrorKind,
        /// The system's message.
        message: String,
    },
    /// A record is not two numbers.
    #[error("road profile {}, line {line}: {}", one_line(.path), one_line(.message))]
    Parse {
        /// The file.
        path: String,
        /// Line number (1-based).
        line: u64,
        /// What is wrong with it.
        message: String,
    },
    /// Fewer than two points.
    #[error("road profile {}: at least 2 points are needed, found {found}", one_line(.path))]
    TooFewPoints {
        /// The file.
        path: String,
        /// Points found.
        found: usize,
    },
    /// Two points so close that the slope between them is not a finite number.
    #[error("road profile {}, line {line}: the slope from the previous point is not finite (the points are {spacing:e} apart)", one_line(.path))]
    Steep {
        /// The file.
        path: String,
        /// Line number (1-based) of the second point.
        line: u64,
        /// The distance between the abscissae (in the abscissa's unit).
        spacing: f64,
    },
    /// The abscissa does not increase strictly.
    #[error("road profile {}, line {line}: abscissa {value} is not after the previous one, {previous}", one_line(.path))]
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
    #[error("unknown road kind `{}` (known: {known})", one_line(.kind))]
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
    #[error("{kind}: unknown parameter `{}` (expected {expected})", one_line(.name))]
    UnknownParameter {
        /// Road kind.
        kind: &'static str,
        /// What was given.
        name: String,
        /// The parameters it takes.
        expected: &'static str,
    },
    /// A parameter given twice.
    #[error("{kind}: parameter `{}` given twice", one_line(.name))]
    DuplicateParameter {
        /// Road kind.
        kind: &'static str,
        /// Parameter name.
        name: String,
    },
    /// An argument that is not `name=value`.
    #[error("{kind}: malformed argument `{}` (expected name=value)", one_line(.argument))]
    Malformed {
        /// Road kind.
        kind: &'static str,
        /// The argument.
        argument: String,
    },
    /// A value that does not parse as a number.
    #[error("{kind}: `{}={}` is not a number", one_line(.name), one_line(.value))]
    BadNumber {
        /// Road kind.
        kind: &'static str,
        /// Parameter name.
        name: String,
        /// The text given.
        value: String,
    },
    /// A value outside a fixed set of words (an ISO class, an interpolation).
    #[error("{kind}: `{}` is not a valid {what} (expected {expected})", one_line(.value))]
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

    #[cfg(feature = "std")]
    #[test]
    fn quoted_input_is_escaped_to_one_line() {
        // Found by the road_spec fuzz target: `b\n\0\0\0c,h=1` gave a two-line "unknown road kind".
        let e = RoadError::UnknownKind { kind: "b\n\0c".into(), known: "paper" };
        assert_eq!(e.to_string(), "unknown road kind `b\\n\\0c` (known: paper)");
        let e = RoadError::BadNumber { kind: "step", name: "t0".into(), value: "1\r\n2".into() };
        assert_eq!(e.to_string(), "step: `t0=1\\r\\n2` is not a number");
        let e = CsvError::Parse {
            path: "a\nb.csv".into(),
            line: 2,
            message: "height `1\n2` is not a finite number".into(),
        };
        assert_eq!(e.to_string(), "road profile a\\nb.csv, line 2: height `1\\n2` is not a finite number");
        let e = RoadError::Malformed { kind: "sine", argument: "C:\\road é".into() };
        assert_eq!(
            e.to_string(),
            "sine: malformed argument `C:\\road é` (expected name=value)",
            "only control characters"
        );
    }
}
