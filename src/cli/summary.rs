//! Step-response metrics of a recorded run, written by `mechgen simulate --summary` as JSON.
//!
//! The response of interest is the one to the last road event: the reference value of a coordinate is
//! its value at the last road breakpoint in the run (or at `t0` when the road has none), and overshoot
//! and settling are measured against the change from there to the final value.

use std::collections::BTreeMap;

use serde::Serialize;

/// Half-width of the settling band, as a fraction of the change since the last breakpoint.
pub const SETTLING_BAND: f64 = 0.02;

/// Everything `--summary` writes.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Model name.
    pub model: String,
    /// Road spec of each input.
    pub roads: Vec<String>,
    /// Integration method and its settings.
    pub method: MethodSummary,
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t_end: f64,
    /// Spacing of the recorded points (s).
    pub output_interval: f64,
    /// Number of recorded points.
    pub points: usize,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive method only).
    pub rejected_steps: u64,
    /// Evaluations of the accelerations by the integrator.
    pub rhs_evaluations: u64,
    /// Wall-clock time of the integration (s).
    pub wall_time_s: f64,
    /// Parameter values used.
    pub parameters: BTreeMap<String, f64>,
    /// The last road breakpoint in `[t0, t_end]`, where the metrics below start.
    pub last_breakpoint: Option<f64>,
    /// Metrics per generalized coordinate.
    pub coordinates: BTreeMap<String, CoordinateSummary>,
    /// Root mean square over the recorded points of every CSV column but `t`.
    pub rms: BTreeMap<String, f64>,
}

/// The integration method as recorded in the summary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "integrator", rename_all = "lowercase")]
pub enum MethodSummary {
    /// Classic RK4.
    Rk4 {
        /// Step (s).
        dt: f64,
    },
    /// Semi-implicit Euler.
    Euler {
        /// Step (s).
        dt: f64,
    },
    /// Dormand–Prince 5(4).
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

/// Metrics of one coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CoordinateSummary {
    /// Largest value over the run.
    pub max: f64,
    /// When it occurs (s).
    pub t_max: f64,
    /// Smallest value over the run.
    pub min: f64,
    /// When it occurs (s).
    pub t_min: f64,
    /// Value at the last breakpoint (or at `t0`).
    pub reference: f64,
    /// Value at `t_end`.
    #[serde(rename = "final")]
    pub final_value: f64,
    /// How far the response went beyond the final value, in the direction of the change since the
    /// reference (0 without overshoot); `None` when nothing changed.
    pub overshoot: Option<f64>,
    /// The overshoot in percent of that change.
    pub overshoot_percent: Option<f64>,
    /// Time after the last breakpoint from which the value stays within 2 % of the change around the
    /// final value (s); `None` when nothing changed or it has not settled before `t_end`.
    pub settling_time_2pct: Option<f64>,
    /// Largest |acceleration| over the run.
    pub peak_abs_acceleration: f64,
    /// When it occurs (s).
    pub t_peak_abs_acceleration: f64,
}

/// Metrics of coordinate values `x` and accelerations `a` at times `t`, after breakpoint `t_break`.
pub fn coordinate(t: &[f64], x: &[f64], a: &[f64], t_break: f64) -> CoordinateSummary {
    let (i_max, max) = extreme(x, |v, best| v > best);
    let (i_min, min) = extreme(x, |v, best| v < best);
    let abs_a: Vec<f64> = a.iter().map(|v| v.abs()).collect();
    let (i_acc, peak_acc) = extreme(&abs_a, |v, best| v > best);
    let last = x.len().saturating_sub(1);
    let start = t.iter().position(|&s| s >= t_break).unwrap_or(last);
    let reference = x.get(start).copied().unwrap_or(f64::NAN);
    let final_value = x.get(last).copied().unwrap_or(f64::NAN);
    let change = final_value - reference;
    let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let changed = change.abs() > 1e-12 * scale.max(1e-300) && change.is_finite();
    let (mut overshoot, mut overshoot_percent, mut settling) = (None, None, None);
    if changed {
        let after = &x[start..];
        let direction = change.signum();
        let beyond = after.iter().map(|v| direction * (v - final_value)).fold(0.0f64, f64::max);
        overshoot = Some(beyond);
        overshoot_percent = Some(100.0 * beyond / change.abs());
        let band = SETTLING_BAND * change.abs();
        let outside = after.iter().rposition(|v| (v - final_value).abs() > band);
        settling = match outside {
            None => Some(0.0),
            // Outside the band at the second-to-last point: not settled within the run.
            Some(j) if start + j + 2 >= x.len() => None,
            Some(j) => Some(t[start + j + 1] - t_break),
        };
    }
    CoordinateSummary {
        max,
        t_max: t.get(i_max).copied().unwrap_or(f64::NAN),
        min,
        t_min: t.get(i_min).copied().unwrap_or(f64::NAN),
        reference,
        final_value,
        overshoot,
        overshoot_percent,
        settling_time_2pct: settling,
        peak_abs_acceleration: peak_acc,
        t_peak_abs_acceleration: t.get(i_acc).copied().unwrap_or(f64::NAN),
    }
}

/// Root mean square of the finite values.
pub fn rms(values: &[f64]) -> f64 {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return f64::NAN;
    }
    (finite.iter().map(|v| v * v).sum::<f64>() / finite.len() as f64).sqrt()
}

/// The first index whose value beats all others under `better`, and that value (NaN when empty).
fn extreme(values: &[f64], better: impl Fn(f64, f64) -> bool) -> (usize, f64) {
    let mut best = (0, f64::NAN);
    for (i, &v) in values.iter().enumerate() {
        if v.is_finite() && (best.1.is_nan() || better(v, best.1)) {
            best = (i, v);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped step response from 0 to 1 starting at t = 1: x = 1 - e^{-(t-1)} cos(4 (t-1)).
    fn step_response() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..=10_000).map(|i| i as f64 * 1e-3).collect();
        let x =
            t.iter().map(|&s| if s < 1.0 { 0.0 } else { 1.0 - (-(s - 1.0)).exp() * (4.0 * (s - 1.0)).cos() }).collect();
        let a = t.iter().map(|&s| if (s - 2.0).abs() < 1e-9 { -3.0 } else { 0.1 }).collect();
        (t, x, a)
    }

    #[test]
    fn overshoot_and_settling_of_a_damped_step() {
        let (t, x, a) = step_response();
        let s = coordinate(&t, &x, &a, 1.0);
        assert_eq!((s.reference, s.min), (0.0, 0.0));
        // The first peak of 1 - e^-u cos 4u is at tan 4u = -1/4: u = (pi - atan(1/4)) / 4.
        let u = (std::f64::consts::PI - 0.25f64.atan()) / 4.0;
        let peak = 1.0 - (-u).exp() * (4.0 * u).cos();
        assert!((s.max - peak).abs() < 1e-5, "{}", s.max);
        assert!((s.t_max - (1.0 + u)).abs() < 1e-3);
        let final_value = x[x.len() - 1];
        assert!((s.overshoot.unwrap() - (peak - final_value)).abs() < 1e-5);
        assert!((s.overshoot_percent.unwrap() - 100.0 * (peak - final_value) / final_value).abs() < 1e-3);
        // The envelope e^-u falls below 2 % at u = ln 50 = 3.91; the last exit is a little before.
        let settle = s.settling_time_2pct.unwrap();
        assert!(settle > 3.3 && settle < 3.92, "{settle}");
        assert_eq!((s.peak_abs_acceleration, s.t_peak_abs_acceleration), (3.0, 2.0));
    }

    #[test]
    fn nothing_changed_means_no_overshoot_and_an_unsettled_end_is_none() {
        let t = [0.0, 1.0, 2.0];
        let s = coordinate(&t, &[0.0, 0.0, 0.0], &[0.0; 3], 0.5);
        assert_eq!((s.overshoot, s.settling_time_2pct), (None, None));
        let s = coordinate(&t, &[0.0, 5.0, 1.0], &[0.0; 3], 0.0);
        assert_eq!(s.settling_time_2pct, None);
        assert_eq!(s.overshoot, Some(4.0));
        assert_eq!(rms(&[3.0, -4.0]), (12.5f64).sqrt());
    }
}
