//! Logarithmic axes: a panel with `log_x` or `log_y` is drawn in decades (the logarithm of its data on
//! a linear chart), labelled at whole decades (`0.1`, `1`, `10`, `1e4`) with faint grid lines at 2 to 9
//! times each, so that the rest of the drawing needs no second kind of coordinate.

use super::Panel;
use crate::cli::format::rounded;

/// The panel with its logarithmic axes in decades: values and ranges replaced by their base-10
/// logarithm, values that are not positive by NaN (a gap in the line), a range that is not positive by
/// none (fit to the data).
pub(super) fn in_decades(panel: &Panel) -> Panel {
    let log = |v: f64| if v > 0.0 { v.log10() } else { f64::NAN };
    let range = |r: Option<(f64, f64)>| r.filter(|r| r.0 > 0.0 && r.1 > r.0).map(|(lo, hi)| (lo.log10(), hi.log10()));
    let mut p = panel.clone();
    for s in &mut p.series {
        if p.log_x {
            s.x.iter_mut().for_each(|v| *v = log(*v));
        }
        if p.log_y {
            s.y.iter_mut().for_each(|v| *v = log(*v));
        }
    }
    if p.log_x {
        p.x_range = range(p.x_range);
    }
    if p.log_y {
        p.y_range = range(p.y_range);
    }
    p
}

/// How many labels an axis over `range` (in decades) asks for: one per whole decade when it spans one
/// or more, else `linear` (the labels then fall between decades).
pub(super) fn labels((lo, hi): (f64, f64), linear: usize) -> usize {
    let span = hi - lo;
    if span >= 1.0 { (span.floor() as usize + 1).clamp(2, 12) } else { linear }
}

/// The label of the tick at `v` decades: `10^v` in plain notation from 0.001 to 9999 (`0.1`, `1`,
/// `250`), as `1e4` beyond, to 2 significant digits between whole decades.
pub(super) fn label(v: f64) -> String {
    let value = 10f64.powf(v);
    if (v - v.round()).abs() > 1e-9 {
        return rounded(value, 2);
    }
    let d = v.round() as i32;
    if (-3..=3).contains(&d) { rounded(10f64.powi(d), 1) } else { format!("1e{d}") }
}

/// The positions (in decades) of the faint grid lines at 2 to 9 times each decade inside `range`, when
/// it spans at least one decade (shorter ranges keep the linear grid).
pub(super) fn minor_lines((lo, hi): (f64, f64)) -> Vec<f64> {
    if !(hi - lo >= 1.0 && hi - lo < 40.0) {
        return Vec::new();
    }
    let mut lines = Vec::new();
    for d in (lo.floor() as i32)..=(hi.ceil() as i32) {
        for k in 2..=9 {
            let v = f64::from(d) + f64::from(k).log10();
            if v > lo && v < hi {
                lines.push(v);
            }
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::plot::{GREY, Series};

    #[test]
    fn decades_are_labelled_plainly_and_the_grid_is_logarithmic() {
        assert_eq!([-3.0, -1.0, 0.0, 1.0, 3.0, 4.0, 5.0].map(label), ["0.001", "0.1", "1", "10", "1000", "1e4", "1e5"]);
        assert_eq!(label(0.5), "3.2");
        assert_eq!(labels((-1.0, 1.48), 9), 3);
        assert_eq!(labels((0.1, 0.6), 9), 9);
        let lines = minor_lines((-1.0, 0.0));
        assert_eq!(lines.len(), 8);
        assert!((lines[0] - (0.2f64.log10())).abs() < 1e-12);
        assert!(minor_lines((0.0, 0.5)).is_empty());
    }

    #[test]
    fn a_panel_in_decades_has_the_logarithms_of_its_data() {
        let mut p = Panel::new("f [Hz]", "gain [1]");
        p.series.push(Series::line("g", vec![0.1, 1.0, 10.0], vec![100.0, 0.0, 1.0], GREY));
        (p.log_x, p.log_y, p.x_range) = (true, true, Some((0.1, 10.0)));
        let q = in_decades(&p);
        assert_eq!(q.series[0].x, [-1.0, 0.0, 1.0]);
        assert_eq!((q.series[0].y[0], q.series[0].y[2]), (2.0, 0.0));
        assert!(q.series[0].y[1].is_nan(), "a zero gain is a gap, not minus infinity");
        assert_eq!(q.x_range, Some((-1.0, 1.0)));
        p.log_y = false;
        assert_eq!(in_decades(&p).series[0].y, [100.0, 0.0, 1.0]);
    }
}
