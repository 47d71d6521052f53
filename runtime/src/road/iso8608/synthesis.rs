//! The transforms of ISO 8608 synthesis: the grid sizes, the thread's FFT plans, twiddles and buffers,
//! the phasors of the lines and the half-length transform of the curvature.

use core::f64::consts::TAU;
use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

std::thread_local! {
    /// The synthesis workspace of this thread (see [`synthesise`]).
    static WORKSPACE: core::cell::RefCell<Workspace> = core::cell::RefCell::new(Workspace::new());
}

/// The smallest even number at least `need` with no prime factor above 5: the sizes rustfft transforms
/// with its fastest butterflies, dense enough that the grid is at most 12 % above what it needs from
/// 64 points up and 7 % from 1000 up (4608 points for the 4528 of 200 m of class C, where the next
/// power of two is 8192).
pub(super) fn fft_size(need: usize) -> usize {
    let mut best = usize::MAX;
    let mut p5 = 1;
    while p5 < 2 * need {
        let mut p35 = p5;
        while p35 < 2 * need {
            let mut size = 2 * p35;
            while size < need {
                size *= 2;
            }
            best = best.min(size);
            p35 *= 3;
        }
        p5 *= 5;
    }
    best
}

/// Height, slope and curvature on the grid of `points` points `dx` apart from the spectral lines
/// `(k, amplitude, phase)` (the phase in units of [`PHASE_UNIT`]), scaled and laid out as
/// [`Iso8608`](super::Iso8608) keeps them. Line `k` contributes `c = amplitude/2 e^{i phase}` at `k`
/// and its conjugate at `points - k`, times `1`, `i w` and `-w^2` (`w = 2 pi k dn`) for the height,
/// slope and curvature. Height and slope are real, so one inverse FFT of the spectrum `Z + i DZ`
/// gives both (`z` its real part, `dz` its imaginary part); the curvature, also real, comes from an
/// inverse FFT of half the length (see [`add_half_length_line`]). The buffers, the scratch space, the
/// plans and the twiddles are the thread's, kept from one road to the next.
pub(super) fn synthesise(points: usize, dn: f64, dx: f64, lines: &[(usize, f64, u64)]) -> Vec<[f64; 3]> {
    WORKSPACE.with(|cell| {
        let mut w = cell.borrow_mut();
        let Workspace { planner, plans, turns, packed, half, scratch } = &mut *w;
        let plan = plan_of(plans, planner, points);
        let zero = Complex::new(0.0, 0.0);
        packed.clear();
        packed.resize(points, zero);
        half.clear();
        half.resize(points / 2, zero);
        // The scratch space needs no zeros: the transforms write it before reading it.
        let need = plan.full.get_inplace_scratch_len().max(plan.half.get_inplace_scratch_len());
        if scratch.len() < need {
            scratch.resize(need, zero);
        }
        for &(k, a, phase) in lines {
            // The slope and curvature come out times dx and dx^2 / 2 (the grid's scaling) when w is
            // taken per cell instead of per metre.
            let w = TAU * k as f64 * dn * dx;
            let c = turn(turns, phase) * (0.5 * a);
            // Z + i DZ: at k, c + i (i w c) = (1 - w) c; at points - k, c* + i (i w c)* = (1 + w) c*.
            packed[k] += c * (1.0 - w);
            packed[points - k] += c.conj() * (1.0 + w);
            add_half_length_line(half, k, c * (-0.5 * w * w), plan.twiddles[k]);
        }
        plan.full.process_with_scratch(packed, &mut scratch[..plan.full.get_inplace_scratch_len()]);
        plan.half.process_with_scratch(half, &mut scratch[..plan.half.get_inplace_scratch_len()]);
        let mut grid = Vec::with_capacity(points + 1);
        for (p, c) in packed.chunks_exact(2).zip(half.iter()) {
            grid.push([p[0].re, p[0].im, c.re]);
            grid.push([p[1].re, p[1].im, c.im]);
        }
        grid.push(grid[0]);
        grid
    })
}

/// Radians per unit of the lines' phases: `2 pi 2^-53`.
pub(super) const PHASE_UNIT: f64 = TAU / (1u64 << 53) as f64;

/// Bits of a phase that index the table of [`turn`].
const TURN_BITS: u32 = 8;

/// `e^{2 pi i phase / 2^53}` for `phase < 2^53`, without a `sincos` per line: `table[j] = e^{2 pi i j /
/// 256}` for the top 8 bits times a Taylor series for the rest, an angle below `2 pi / 256`, to the
/// 6th order in the cosine and the 7th in the sine (truncation below 4e-18).
fn turn(table: &[Complex<f64>], phase: u64) -> Complex<f64> {
    let top = (phase >> (53 - TURN_BITS)) as usize;
    let theta = (phase & ((1 << (53 - TURN_BITS)) - 1)) as f64 * PHASE_UNIT;
    let t2 = theta * theta;
    let cos = 1.0 - t2 * (1.0 / 2.0 - t2 * (1.0 / 24.0 - t2 * (1.0 / 720.0)));
    let sin = theta * (1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 * (1.0 / 5040.0))));
    table[top] * Complex::new(cos, sin)
}

/// Adds a line of a real signal of even length `n` to the spectrum `half` (length `n / 2`) whose
/// unnormalised inverse DFT is the signal's even samples plus `i` times its odd ones: `c` at `k` and
/// its conjugate at `n - k` of the signal's spectrum `X`, with `0 < k < n / 2` and `twiddle =
/// e^{2 pi i k / n}`.
///
/// With `M = n / 2`, `x[2m] = sum_{k<M} E[k] e^{2 pi i k m / M}` and `x[2m + 1] = sum_{k<M} O[k] e^{2
/// pi i k m / M}` for `E[k] = X[k] + X[k + M]` and `O[k] = (X[k] - X[k + M]) e^{2 pi i k / n}`, both
/// real since `x` is, so `half = E + i O`. The line at `k` is in `E` and `O` at `k`; its conjugate at
/// `n - k = (M - k) + M` is in them at `M - k`, with the twiddle `e^{2 pi i (M - k) / n} = -t*`.
fn add_half_length_line(half: &mut [Complex<f64>], k: usize, c: Complex<f64>, twiddle: Complex<f64>) {
    let m = half.len();
    let it = Complex::new(-twiddle.im, twiddle.re);
    // At k: E = c and O = c t. At M - k: E = c* and O = -c* (-t*) = c* t*, so E + i O = (c (1 - i t))*.
    half[k] += c * (1.0 + it);
    half[m - k] += (c * (1.0 - it)).conj();
}

/// The transforms of one grid size and the twiddles of its half-length packing.
struct Plan {
    points: usize,
    full: Arc<dyn Fft<f64>>,
    half: Arc<dyn Fft<f64>>,
    /// `e^{2 pi i k / points}` for `k < points / 2`.
    twiddles: Vec<Complex<f64>>,
}

/// The plan of `points` from `plans` (the latest few sizes used, newest last), made if it is not there.
fn plan_of<'a>(plans: &'a mut Vec<Plan>, planner: &mut FftPlanner<f64>, points: usize) -> &'a Plan {
    let at = match plans.iter().position(|p| p.points == points) {
        Some(at) => at,
        None => {
            if plans.len() == KEPT_PLANS {
                plans.remove(0);
            }
            let twiddles = (0..points / 2)
                .map(|k| {
                    let (s, c) = libm::sincos(TAU * k as f64 / points as f64);
                    Complex::new(c, s)
                })
                .collect();
            plans.push(Plan {
                points,
                full: planner.plan_fft_inverse(points),
                half: planner.plan_fft_inverse(points / 2),
                twiddles,
            });
            plans.len() - 1
        }
    };
    &plans[at]
}

/// Grid sizes whose plans and twiddles a thread keeps.
const KEPT_PLANS: usize = 4;

/// The synthesis workspace of one thread.
struct Workspace {
    planner: FftPlanner<f64>,
    plans: Vec<Plan>,
    /// The table of [`turn`].
    turns: Vec<Complex<f64>>,
    packed: Vec<Complex<f64>>,
    half: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Workspace {
    fn new() -> Self {
        let turns = (0..1usize << TURN_BITS)
            .map(|j| {
                let (s, c) = libm::sincos(TAU * j as f64 / (1 << TURN_BITS) as f64);
                Complex::new(c, s)
            })
            .collect();
        Self {
            planner: FftPlanner::new(),
            plans: Vec::new(),
            turns,
            packed: Vec::new(),
            half: Vec::new(),
            scratch: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::iso8608::MAX_GRID;
    use rand_chacha::ChaCha8Rng;
    use rand_chacha::rand_core::{Rng, SeedableRng};

    #[test]
    fn grid_sizes_are_the_smallest_even_5_smooth_numbers() {
        // Checked against trial division: the smallest even number at least `need` whose prime
        // factors are all 2, 3 or 5.
        let smooth = |mut m: usize| {
            for p in [2, 3, 5] {
                while m.is_multiple_of(p) {
                    m /= p;
                }
            }
            m == 1
        };
        let mut next = usize::MAX;
        for need in (1..=20_000usize).rev() {
            if need % 2 == 0 && smooth(need) {
                next = need;
            }
            if need <= 19_000 {
                assert_eq!(fft_size(need), next, "need {need}");
            }
        }
        assert_eq!(fft_size(4528), 4608);
        assert_eq!(fft_size(MAX_GRID), MAX_GRID);
    }

    #[test]
    fn half_length_curvature_transform_equals_the_full_length_one() {
        // A random spectrum on every line 0 < k < n/2 (not only the band's), so that lines k and
        // n/2 - k share a bin of the half-length spectrum; sizes with odd factors 3 and 5 as well.
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        let mut uniform = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64) - 0.5;
        let mut planner = FftPlanner::<f64>::new();
        for n in [64, 96, 162, 250, 4608, 4800, 6750] {
            let lines: Vec<(usize, Complex<f64>)> =
                (1..n / 2).map(|k| (k, Complex::new(uniform(), uniform()) / k as f64)).collect();
            let mut full = vec![Complex::new(0.0, 0.0); n];
            for &(k, c) in &lines {
                full[k] += c;
                full[n - k] += c.conj();
            }
            planner.plan_fft_inverse(n).process(&mut full);
            let half = WORKSPACE.with(|cell| {
                let mut w = cell.borrow_mut();
                let Workspace { planner, plans, .. } = &mut *w;
                let plan = plan_of(plans, planner, n);
                let mut half = vec![Complex::new(0.0, 0.0); n / 2];
                for &(k, c) in &lines {
                    add_half_length_line(&mut half, k, c, plan.twiddles[k]);
                }
                plan.half.process(&mut half);
                half
            });
            let scale = full.iter().map(|c| c.re.abs()).fold(0.0, f64::max);
            let worst = (0..n)
                .map(|j| {
                    let h = half[j / 2];
                    (if j % 2 == 0 { h.re } else { h.im } - full[j].re).abs()
                })
                .fold(0.0, f64::max);
            assert!(worst < 1e-12 * scale, "n = {n}: {worst} against {scale}");
        }
    }

    #[test]
    fn phasors_from_the_table_are_those_of_sincos() {
        let mut rng = ChaCha8Rng::seed_from_u64(8608);
        let table = Workspace::new().turns;
        let ends = [0, 1, (1 << 45) - 1, 1 << 45, (1 << 53) - 1];
        for phase in ends.into_iter().chain((0..10_000).map(|_| rng.next_u64() >> 11)) {
            let (s, c) = libm::sincos(phase as f64 * PHASE_UNIT);
            let t = turn(&table, phase);
            assert!((t.re - c).abs() < 1e-15 && (t.im - s).abs() < 1e-15, "phase {phase}: {t} vs {c} + {s} i");
        }
    }
}
