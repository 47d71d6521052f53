//! The flat road: a constant height.

use super::input::Road;

/// A constant height (a flat road at `height`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant {
    /// Height (m).
    pub height: f64,
}

impl Road for Constant {
    fn eval(&self, _t: f64) -> (f64, f64) {
        (self.height, 0.0)
    }
    fn next_breakpoint(&self, _after: f64) -> Option<f64> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::input::tests::check_derivative;

    #[test]
    fn constant_road_is_flat() {
        let c = Constant { height: 0.02 };
        assert_eq!(c.eval(3.0), (0.02, 0.0));
        assert_eq!(c.next_breakpoint(0.0), None);
        check_derivative(&c, 0.0, 1.0, 10, 0.0);
    }
}
