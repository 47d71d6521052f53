//! Axis ranges: the finite range of data, padded and never empty; a robust range that leaves out a far
//! tail (an output going to infinity inside a sweep) with the points beyond it marked on the edge; and
//! the value of data that are constant up to noise, so that a panel of them can be left out.

use super::{Mark, Panel, Series};
use crate::cli::format::rounded;
use crate::cli::units;

impl Panel {
    /// Gives the panel a robust vertical range when its lines have a far tail ([`robust_range`]): the
    /// points beyond it become triangles on the edge they leave by (in the colour of their line, with one
    /// legend entry saying how many and how far, in `unit`), and each line is broken between two
    /// consecutive points off scale, so that a jump through infinity is not drawn across the panel.
    /// Returns the number of points off scale; 0 leaves the panel as it was.
    pub fn clip_far_tails(&mut self, unit: &str) -> usize {
        let values: Vec<f64> =
            self.series.iter().filter(|s| s.mark == Mark::Line).flat_map(|s| s.y.iter().copied()).collect();
        let Some(range) = robust_range(&values) else { return 0 };
        let (lo, hi) = padded(range, 0.06);
        let off = |v: f64| v.is_finite() && !(lo..=hi).contains(&v);
        let mut markers = Vec::new();
        let (mut count, mut min, mut max) = (0, f64::INFINITY, f64::NEG_INFINITY);
        for s in self.series.iter_mut().filter(|s| s.mark == Mark::Line) {
            let (mut x, mut y) = (Vec::with_capacity(s.x.len()), Vec::with_capacity(s.y.len()));
            let (mut above, mut below) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
            for (i, (&a, &b)) in s.x.iter().zip(&s.y).enumerate() {
                if i > 0 && off(b) && off(s.y[i - 1]) {
                    x.push(f64::NAN);
                    y.push(f64::NAN);
                }
                x.push(a);
                y.push(b);
                if off(b) {
                    let side = if b > hi { &mut above } else { &mut below };
                    side.0.push(a);
                    side.1.push(b);
                    (count, min, max) = (count + 1, min.min(b), max.max(b));
                }
            }
            (s.x, s.y) = (x, y);
            for (mark, (x, y)) in [(Mark::Above, above), (Mark::Below, below)] {
                if !x.is_empty() {
                    let (color, opacity) = (s.color, s.opacity);
                    markers.push(Series { label: None, x, y, color, opacity, width: 1, dashed: false, mark });
                }
            }
        }
        if let Some(first) = markers.first_mut() {
            let unit = units::pretty(unit);
            let span = if min == max {
                format!("{} {unit}", rounded(min, 4))
            } else {
                format!("{} to {} {unit}", rounded(min, 4), rounded(max, 4))
            };
            first.label = Some(format!("{count} points off scale ({})", span.trim_end()));
        }
        self.y_range = Some((lo, hi));
        self.series.extend(markers);
        count
    }
}

/// The smallest and largest finite value.
pub fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values.into_iter().filter(|v| v.is_finite()).fold(None, |r, v| match r {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// `range` widened by `fraction` of its width on each side, and made non-empty.
pub fn padded((lo, hi): (f64, f64), fraction: f64) -> (f64, f64) {
    let width = hi - lo;
    if width > 1e-12 * lo.abs().max(hi.abs()) && width > 0.0 {
        (lo - fraction * width, hi + fraction * width)
    } else {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - half, hi + half)
    }
}

/// Quantiles that bound the bulk of a panel's values, how far beyond the bulk (in bulk widths) a tail
/// must reach for the axis to stop following it, and how much of such a tail is still shown.
const BULK: (f64, f64) = (0.05, 0.95);
const FAR_TAIL: f64 = 1.5;
const SHOWN_TAIL: f64 = 0.5;

/// A vertical range for `values` that leaves out a far tail, or `None` when every value fits: with
/// `[a, b]` the 5 % and 95 % quantiles of the finite values, a side whose extreme lies more than 1.5
/// times `b - a` beyond the bulk is cut at half that width beyond it. Smooth curves over a range keep
/// their whole range (their extremes lie within the bulk's width of it); an output that goes to
/// infinity inside the range is cut. Fewer than 20 values are never cut.
pub fn robust_range(values: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if v.len() < 20 {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let quantile = |p: f64| {
        let at = p * (v.len() - 1) as f64;
        let (i, f) = (at.floor() as usize, at.fract());
        v[i] + f * (v[(i + 1).min(v.len() - 1)] - v[i])
    };
    let (a, b) = (quantile(BULK.0), quantile(BULK.1));
    // Finite values make a finite width.
    let width = b - a;
    if width <= 0.0 {
        return None;
    }
    let (min, max) = (v[0], v[v.len() - 1]);
    let lo = if a - min > FAR_TAIL * width { a - SHOWN_TAIL * width } else { min };
    let hi = if max - b > FAR_TAIL * width { b + SHOWN_TAIL * width } else { max };
    (lo > min || hi < max).then_some((lo, hi))
}

/// The value of `values` when they are all one value up to rounding and solver noise (their spread is
/// below 1e-9 of their magnitude, or of 1 when they are smaller: give them in SI units, where 1e-9 m or
/// 1e-9 rad is nothing to plot), else `None`. Non-finite values are not constant.
pub fn constant_value(values: &[f64]) -> Option<f64> {
    const SPREAD: f64 = 1e-9;
    let (lo, hi) = finite_range(values.iter().copied())?;
    if values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let scale = lo.abs().max(hi.abs()).max(1.0);
    (hi - lo <= SPREAD * scale).then(|| {
        let mid = 0.5 * (lo + hi);
        if mid.abs() <= SPREAD * scale { 0.0 } else { mid }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::plot::GREY;

    #[test]
    fn a_far_tail_is_cut_and_smooth_curves_keep_their_range() {
        let x: Vec<f64> = (0..=200).map(|i| -0.1 + i as f64 * 1e-3).collect();
        let parabola: Vec<f64> = x.iter().map(|x| 2e5 * x * x).collect();
        assert_eq!(robust_range(&parabola), None);
        let line: Vec<f64> = x.iter().map(|x| 3.0 * x).collect();
        assert_eq!(robust_range(&line), None);
        // A pole at x = 0.095: -1/(0.095 - x), minus infinity from the left, plus from the right.
        let pole: Vec<f64> = x.iter().map(|x| -1.0 / (0.0955 - x)).collect();
        let (lo, hi) = robust_range(&pole).expect("the pole is cut");
        assert!(lo > -200.0 && hi < 100.0 && lo < -10.0, "({lo}, {hi})");
        assert_eq!(robust_range(&pole[..19]), None, "too few values to judge");
    }

    #[test]
    fn off_scale_points_become_markers_and_break_the_line() {
        let x: Vec<f64> = (0..=200).map(|i| -0.1 + i as f64 * 1e-3).collect();
        let pole: Vec<f64> = x.iter().map(|x| -1.0 / (0.0955 - x)).collect();
        let mut p = Panel::new("x [m]", "y [m]");
        p.series.push(Series::line("y", x.clone(), pole.clone(), GREY));
        let off = p.clip_far_tails("m");
        let (lo, hi) = p.y_range.expect("a range is set");
        assert_eq!(off, pole.iter().filter(|v| !(lo..=hi).contains(*v)).count());
        assert!(off > 0 && off < 20, "{off}");
        let marks: Vec<Mark> = p.series.iter().map(|s| s.mark).collect();
        assert_eq!(marks, [Mark::Line, Mark::Above, Mark::Below]);
        let label = p.series[1].label.as_deref().unwrap();
        assert!(label.starts_with(&format!("{off} points off scale (")) && label.ends_with(" m)"), "{label}");
        // The line breaks (a NaN) between consecutive off-scale points, and keeps every point.
        let line = &p.series[0];
        assert!(line.y.iter().any(|v| v.is_nan()));
        assert_eq!(line.y.iter().filter(|v| v.is_finite()).count(), pole.len());
        // A panel without a far tail is left alone.
        let mut q = Panel::new("x", "y");
        q.series.push(Series::line("y", x.clone(), x.clone(), GREY));
        assert_eq!(q.clip_far_tails("m"), 0);
        assert_eq!((q.y_range, q.series.len()), (None, 1));
    }

    #[test]
    fn constants_are_found_up_to_noise() {
        assert_eq!(constant_value(&[0.0; 5]), Some(0.0));
        assert_eq!(constant_value(&[1e-20, -3e-19, 0.0]), Some(0.0));
        assert_eq!(constant_value(&[30361.5, 30361.5 + 1e-8]), Some(30361.5 + 5e-9));
        assert_eq!(constant_value(&[0.0, 1e-6]), None);
        assert_eq!(constant_value(&[1.0, f64::NAN]), None);
        assert_eq!(constant_value(&[]), None);
    }

    #[test]
    fn ranges_are_padded_and_never_empty() {
        assert_eq!(padded((0.0, 0.0), 0.05), (-1.0, 1.0));
        assert_eq!(padded((0.0, 10.0), 0.1), (-1.0, 11.0));
        assert_eq!(finite_range([f64::NAN, 2.0, -1.0, f64::INFINITY]), Some((-1.0, 2.0)));
    }
}
