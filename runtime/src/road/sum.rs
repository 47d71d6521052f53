//! The sum of several roads, and the paper's input built from two steps.

use super::input::Road;
use super::step::Step;

/// A road behind a box, shareable between threads.
pub type BoxedRoad = Box<dyn Road + Send + Sync>;

impl core::fmt::Debug for dyn Road + Send + Sync {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("dyn Road")
    }
}

/// The sum of several roads: heights and derivatives add, breakpoints are the union.
#[derive(Default)]
pub struct Sum {
    roads: Vec<BoxedRoad>,
}

impl Sum {
    /// The sum of `roads` (an empty sum is a flat road at 0).
    pub fn new(roads: Vec<BoxedRoad>) -> Self {
        Self { roads }
    }

    /// Adds a road to the sum.
    pub fn push(&mut self, road: impl Road + Send + Sync + 'static) {
        self.roads.push(Box::new(road));
    }

    /// The summed roads.
    pub fn roads(&self) -> &[BoxedRoad] {
        &self.roads
    }
}

impl core::fmt::Debug for Sum {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Sum({} roads)", self.roads.len())
    }
}

impl Road for Sum {
    fn eval(&self, t: f64) -> (f64, f64) {
        self.roads.iter().fold((0.0, 0.0), |(z, dz), r| {
            let (a, b) = r.eval(t);
            (z + a, dz + b)
        })
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        self.roads.iter().filter_map(|r| r.next_breakpoint(after)).reduce(f64::min)
    }
}

/// The paper's road, eq. (41) in metres: `STEP(t, 15, 0, 15.01, 0.05) + STEP(t, 35, 0, 35.01, -0.05)`
/// (docs/mcpherson.md#road-input): a 50 mm rise at 15 s, back down at 35 s.
pub fn paper() -> Sum {
    let mut sum = Sum::default();
    // Both steps have finite parameters with t1 > t0, so construction cannot fail; a failure would be
    // a broken constant and is skipped rather than panicking.
    if let Ok(up) = Step::cubic(15.0, 0.0, 15.01, 0.05) {
        sum.push(up);
    }
    if let Ok(down) = Step::cubic(35.0, 0.0, 35.01, -0.05) {
        sum.push(down);
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::input::tests::check_derivative;
    use crate::road::{Constant, Sine};

    #[test]
    fn paper_road_rises_and_falls_by_fifty_millimetres() {
        let r = paper();
        assert_eq!(r.roads().len(), 2);
        assert_eq!(r.eval(10.0), (0.0, 0.0));
        assert_eq!(r.eval(20.0).0, 0.05);
        assert!(r.eval(40.0).0.abs() < 1e-17);
        // Mid-ramp at half height, up to the rounding of the time (see the step tests).
        assert!((r.eval(15.005).0 - 0.025).abs() < 1e-13);
        assert!((r.eval(35.005).0 - 0.025).abs() < 1e-13);
        assert_eq!(r.breakpoints(0.0, 60.0), vec![15.0, 15.01, 35.0, 35.01]);
        check_derivative(&r, 14.99, 15.02, 300, 1e-6);
        check_derivative(&r, 34.99, 35.02, 300, 1e-6);
    }

    #[test]
    fn sums_add_heights_and_derivatives() {
        let mut s = Sum::default();
        assert_eq!(s.eval(1.0), (0.0, 0.0));
        s.push(Constant { height: 0.5 });
        s.push(Sine::new(1.0, 1.0, 0.0).unwrap());
        let (z, dz) = s.eval(0.25);
        assert!((z - 1.5).abs() < 1e-15 && dz.abs() < 1e-12);
        assert_eq!(s.next_breakpoint(0.0), None);
        assert_eq!(format!("{s:?}"), "Sum(2 roads)");
    }
}
