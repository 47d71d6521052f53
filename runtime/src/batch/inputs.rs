//! The inputs of the batch's time loop: the times of its steps, the table of a road every sample
//! shares, and the gathering of each lane's road values into the vector's inputs.

use super::options::MAX_LANES;
use crate::road::Road;
use crate::scalar::Scalar;
use crate::system::MAX_INPUTS;

/// The most entries of a shared road's table (2^21 times 16 bytes, 32 MB, per input: a million
/// steps); a longer run evaluates its roads at every step instead.
pub(super) const MAX_TABLE: usize = 1 << 21;

/// The times of step `k` of `steps` of size `dt` to `t_end`: its start `t`, its size `h` and its end
/// `t1` (the last step ends exactly at `t_end`). The time loop and the road table both use it, so
/// a table entry is the road at exactly the time the loop would evaluate it.
#[inline(always)]
pub(super) fn step_times(k: u64, steps: u64, dt: f64, t_end: f64) -> (f64, f64, f64) {
    let t = k as f64 * dt;
    let last = k + 1 == steps;
    let t1 = if last { t_end } else { (k + 1) as f64 * dt };
    let h = if last { t1 - t } else { dt };
    (t, h, t1)
}

/// The heights and rates of `road` at the times of the time loop: entry 0 at `t = 0`, entries
/// `2k + 1` and `2k + 2` at the middle and the end of step `k`.
pub(super) fn road_table<R: Road>(road: &R, steps: u64, dt: f64, t_end: f64, out: &mut Vec<(f64, f64)>) {
    out.push(road.eval(0.0));
    for k in 0..steps {
        let (t, h, t1) = step_times(k, steps, dt, t_end);
        out.push(road.eval(t + 0.5 * h));
        out.push(road.eval(t1));
    }
}

/// The inputs of one step, `[t, t + h/2, t + h]`, and their derivatives.
#[derive(Clone, Copy)]
pub(super) struct Inputs<S> {
    pub u: [[S; MAX_INPUTS]; 3],
    pub ud: [[S; MAX_INPUTS]; 3],
}

/// Where the time loop takes its inputs from.
#[derive(Clone, Copy)]
pub(super) enum Source<'a> {
    /// Every sample has the same roads, tabulated: the table (input after input) and its length per
    /// input.
    Table(&'a [(f64, f64)], usize),
    /// Every sample has the same roads, evaluated once for all lanes.
    Shared,
    /// Each lane evaluates its own sample's roads.
    PerLane,
}

/// Every lane's roads at `t`, which is entry `j` of a road table, into slot `slot` of `inputs`.
#[inline(always)]
pub(super) fn gather<S: Scalar, R: Road>(
    roads: &[R],
    road_of: &[usize; MAX_LANES],
    source: Source<'_>,
    m: usize,
    (t, j): (f64, usize),
    inputs: &mut Inputs<S>,
    slot: usize,
) {
    match source {
        Source::Table(table, len) => {
            for input in 0..m {
                let (z, dz) = table[input * len + j];
                inputs.u[slot][input] = S::splat(z);
                inputs.ud[slot][input] = S::splat(dz);
            }
            return;
        }
        Source::Shared => {
            for (input, road) in roads.iter().take(m).enumerate() {
                let (z, dz) = road.eval(t);
                inputs.u[slot][input] = S::splat(z);
                inputs.ud[slot][input] = S::splat(dz);
            }
            return;
        }
        Source::PerLane => {}
    }
    for input in 0..m {
        let mut z = [0.0; MAX_LANES];
        let mut dz = [0.0; MAX_LANES];
        for lane in 0..S::LANES {
            (z[lane], dz[lane]) = roads[road_of[lane] * m + input].eval(t);
        }
        inputs.u[slot][input] = S::from_lanes(&z[..S::LANES]);
        inputs.ud[slot][input] = S::from_lanes(&dz[..S::LANES]);
    }
}
