//! What a road is: the [`Road`] trait (a height and its slope against time, and the breakpoints where
//! they are not smooth), its implementations for references and boxes, and a breakpoint helper.

/// A road input `z_r(t)` seen by the tyre.
pub trait Road {
    /// Height (m) and its time derivative (m/s) at time `t` (s). Where the height jumps, the value
    /// right of the jump; where the derivative jumps, the derivative right of the kink.
    fn eval(&self, t: f64) -> (f64, f64);

    /// The first time strictly after `after` where the height or one of its first two derivatives is
    /// not continuous, if any.
    fn next_breakpoint(&self, after: f64) -> Option<f64>;

    /// All breakpoints in `[t_start, t_end]`, ascending.
    #[cfg(feature = "std")]
    fn breakpoints(&self, t_start: f64, t_end: f64) -> Vec<f64> {
        let mut out = Vec::new();
        if t_start.is_nan() || t_end.is_nan() || t_end < t_start {
            return out;
        }
        let mut after = t_start.next_down();
        while let Some(b) = self.next_breakpoint(after) {
            // A breakpoint must lie after its query; anything else would loop forever.
            if b > t_end || b <= after || b.is_nan() {
                break;
            }
            out.push(b);
            after = b;
        }
        out
    }
}

impl<R: Road + ?Sized> Road for &R {
    fn eval(&self, t: f64) -> (f64, f64) {
        (**self).eval(t)
    }
    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        (**self).next_breakpoint(after)
    }
}

#[cfg(feature = "std")]
impl<R: Road + ?Sized> Road for Box<R> {
    fn eval(&self, t: f64) -> (f64, f64) {
        (**self).eval(t)
    }
    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        (**self).next_breakpoint(after)
    }
}

/// The smallest of the candidates strictly after `after`.
pub(super) fn first_after(after: f64, candidates: impl IntoIterator<Item = f64>) -> Option<f64> {
    candidates.into_iter().filter(|&c| c > after).fold(None, |best, c| match best {
        Some(b) if b <= c => Some(b),
        _ => Some(c),
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Checks `eval`'s derivative against central differences of its height at points away from the
    /// breakpoints. With step `d`, the difference has truncation error `d^2 / 6 * |z'''|` and rounding
    /// error `eps * |z| / d`; the caller's tolerance accounts for the road's scales.
    #[cfg_attr(not(feature = "std"), allow(dead_code))]
    pub(crate) fn check_derivative(road: &dyn Road, t_start: f64, t_end: f64, samples: usize, tol: f64) {
        let d = 1e-6 * (t_end - t_start).max(1.0);
        let breaks: Vec<f64> = {
            let mut v = Vec::new();
            let mut after = t_start - 1.0;
            while let Some(b) = road.next_breakpoint(after) {
                if b > t_end + 1.0 || v.len() > 100_000 {
                    break;
                }
                v.push(b);
                after = b;
            }
            v
        };
        let mut checked = 0;
        for i in 0..samples {
            // An irrational fraction spreads the points without hitting round numbers.
            let t = t_start + (t_end - t_start) * ((i as f64 + 0.5) * 0.618_033_988_749_895).fract();
            if breaks.iter().any(|&b| (b - t).abs() < 2.0 * d) {
                continue;
            }
            let (_, dz) = road.eval(t);
            let fd = (road.eval(t + d).0 - road.eval(t - d).0) / (2.0 * d);
            assert!((dz - fd).abs() <= tol, "at t = {t}: derivative {dz}, finite difference {fd}");
            checked += 1;
        }
        assert!(checked > samples / 2, "only {checked} of {samples} points were away from breakpoints");
    }

    #[test]
    fn first_after_picks_the_smallest_later_candidate() {
        assert_eq!(first_after(1.0, [3.0, 1.0, 2.0, 0.5]), Some(2.0));
        assert_eq!(first_after(5.0, [3.0, 1.0]), None);
    }

    #[cfg(feature = "std")]
    #[test]
    fn breakpoints_lists_the_window_in_order() {
        let p = crate::road::Pulse::new(1.0, 2.0, 0.5, 0.25).unwrap();
        assert_eq!(p.breakpoints(0.0, 5.0), vec![0.5, 1.0, 2.5, 3.0, 4.5, 5.0]);
        assert_eq!(p.breakpoints(1.0, 1.0), vec![1.0]);
        assert!(p.breakpoints(2.0, 1.0).is_empty());
    }
}
