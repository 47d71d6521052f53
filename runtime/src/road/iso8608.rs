//! ISO 8608 random road profiles by spectral synthesis, seen at a constant vehicle speed.
//!
//! ISO 8608 classifies roads by the displacement power spectral density (one-sided, in m^3 per
//! cycle/m) `Gd(n) = Gd(n0) (n / n0)^-w`, with `n0 = 0.1` cycles/m and waviness `w = 2`; class A has
//! `Gd(n0) = 16e-6 m^3` and every further class four times more (the geometric means of the class
//! bands). A profile of length `L` is the sum of cosines at the spatial frequencies `n_k = k / L` in
//! the band, `z(x) = sum_k sqrt(2 Gd(n_k) / L) cos(2 pi n_k x + phi_k)`, with independent uniform
//! phases `phi_k` from a seeded ChaCha8 generator (the harmonic superposition of Cebon, *Handbook of
//! Vehicle-Road Interaction* (1999), ch. 3; Agostinacchio, Ciampa & Olita, Eur. Transp. Res. Rev. 6
//! (2014) 267–275). The height, slope and curvature are sampled on a grid of at least 8 points per
//! wavelength of the highest frequency, rounded up to the next even size with no prime factor above 5
//! (4608 points for 200 m of the default band), by two inverse FFTs: one of the grid's length whose
//! real and imaginary parts are the height and the slope, and one of half its length whose real and
//! imaginary parts are the curvature at the even and the odd grid points. Between grid points the
//! profile is the quintic Hermite interpolant of those, so it is twice continuously differentiable
//! and its slope is the exact derivative of what `eval` returns. The profile repeats with period `L`,
//! smoothly.

use core::f64::consts::TAU;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

use super::error::{InvalidRoad, positive};
use super::input::Road;

/// Reference spatial frequency of ISO 8608 (cycles/m).
pub const N0: f64 = 0.1;

/// Largest number of grid points of a synthesised profile (2^22: 100 MB of grid, and 170 MB of
/// synthesis buffers while it is made). It is a size [`fft_size`] may return, so no grid that needs at most as many
/// points is rounded up past it.
const MAX_GRID: usize = 1 << 22;

/// Smallest number of grid points.
const MIN_GRID: usize = 64;

/// Grid points per wavelength of the highest spatial frequency, at least.
const POINTS_PER_WAVELENGTH: f64 = 8.0;

/// The road classes of ISO 8608, A (very good) to H (very poor).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Iso8608Class {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl Iso8608Class {
    /// All classes, best first.
    pub const ALL: [Self; 8] = [Self::A, Self::B, Self::C, Self::D, Self::E, Self::F, Self::G, Self::H];

    /// The class of a letter `A`..`H` (either case).
    pub fn from_letter(letter: char) -> Option<Self> {
        let i = "ABCDEFGH".find(letter.to_ascii_uppercase())?;
        Self::ALL.get(i).copied()
    }

    /// The class letter.
    pub fn letter(self) -> char {
        b"ABCDEFGH"[self as usize] as char
    }

    /// `Gd(n0)` in m^3: 16e-6 for A, times 4 per class (256e-6 for C, 262144e-6 for H).
    pub fn reference_psd(self) -> f64 {
        16e-6 * libm::pow(4.0, self as usize as f64)
    }

    /// `Gd(n) = Gd(n0) (n / n0)^-waviness` (m^3).
    pub fn psd(self, n: f64, waviness: f64) -> f64 {
        self.reference_psd() * libm::pow(n / N0, -waviness)
    }
}

/// What to synthesise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iso8608Options {
    /// Road class.
    pub class: Iso8608Class,
    /// Vehicle speed (m/s): the time signal is `z(speed * t)`.
    pub speed: f64,
    /// Length of the synthesised profile (m), which then repeats.
    pub length: f64,
    /// Seed of the phases.
    pub seed: u64,
    /// Lowest spatial frequency (cycles/m).
    pub n_min: f64,
    /// Highest spatial frequency (cycles/m).
    pub n_max: f64,
    /// Exponent `w` of the PSD.
    pub waviness: f64,
}

impl Iso8608Options {
    /// Class and speed with the defaults: 200 m, seed 0, the band 0.011–2.83 cycles/m of ISO 8608's
    /// classification, `w = 2`.
    pub fn new(class: Iso8608Class, speed: f64) -> Self {
        Self { class, speed, length: 200.0, seed: 0, n_min: 0.011, n_max: 2.83, waviness: 2.0 }
    }
}

std::thread_local! {
    /// The synthesis workspace of this thread (see [`synthesise`]).
    static WORKSPACE: core::cell::RefCell<Workspace> = core::cell::RefCell::new(Workspace::new());
}

/// Largest distance from the origin (in grid cells) that [`Iso8608::at_distance`] tells apart; beyond it the
/// profile is held at its value there (2^50 cells, 5e13 m for 200 m of class C). Below it the wrap onto
/// the period is exact (see `at_distance`).
const FARTHEST_CELL: f64 = (1u64 << 50) as f64;

/// A synthesised ISO 8608 profile (see the module docs).
#[derive(Clone, Debug)]
pub struct Iso8608 {
    options: Iso8608Options,
    dx: f64,
    /// `1 / dx`.
    per_metre: f64,
    /// Grid points in one period.
    points: usize,
    /// `1 / points`.
    per_point: f64,
    /// At the grid points `j * dx` for `j` in `0..=points` (the last one repeats the first, so that a
    /// cell's two ends are always neighbours): the height `z`, the slope times the spacing `z' dx`
    /// and half the curvature times its square `z'' dx^2 / 2`, the first three coefficients of the
    /// cell's quintic in the position `s` in the cell.
    grid: Vec<[f64; 3]>,
    /// Spectral lines: index `k` (frequency `k / length`), amplitude, phase in units of 2^-53 turns.
    lines: Vec<(usize, f64, u64)>,
}

impl Iso8608 {
    /// Synthesises the profile.
    pub fn new(options: Iso8608Options) -> Result<Self, InvalidRoad> {
        let o = options;
        positive("iso8608", "speed", o.speed)?;
        positive("iso8608", "length", o.length)?;
        positive("iso8608", "n_min", o.n_min)?;
        positive("iso8608", "n_max", o.n_max)?;
        positive("iso8608", "waviness", o.waviness)?;
        if o.n_max <= o.n_min {
            return Err(InvalidRoad {
                road: "iso8608",
                parameter: "n_max",
                value: o.n_max,
                requirement: "must be above n_min",
            });
        }
        let need = (POINTS_PER_WAVELENGTH * o.n_max * o.length).ceil();
        if need.is_nan() || need > MAX_GRID as f64 {
            return Err(InvalidRoad {
                road: "iso8608",
                parameter: "length",
                value: o.length,
                requirement: "times n_max must be at most 524288 (the grid would be too large)",
            });
        }
        // MAX_GRID is a size fft_size may return, so the grid is at most MAX_GRID.
        let points = fft_size((need as usize).max(MIN_GRID));
        let k_min = (o.n_min * o.length).ceil().max(1.0) as usize;
        let k_max = ((o.n_max * o.length).floor() as usize).min(points / 2 - 1);
        if k_min > k_max {
            return Err(InvalidRoad {
                road: "iso8608",
                parameter: "length",
                value: o.length,
                requirement: "is too short: no spectral line k / length lies in [n_min, n_max]",
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(o.seed);
        let dn = 1.0 / o.length;
        let reference = o.class.reference_psd();
        let lines: Vec<(usize, f64, u64)> = (k_min..=k_max)
            .map(|k| {
                let n = k as f64 * dn;
                // Gd(n) = Gd(n0) (n / n0)^-w, with the usual w = 2 without a call to `pow`.
                let shape = if o.waviness == 2.0 {
                    let r = N0 / n;
                    r * r
                } else {
                    libm::pow(n / N0, -o.waviness)
                };
                let amplitude = (2.0 * reference * shape * dn).sqrt();
                // The top 53 bits: a phase uniform in [0, 2 pi) in units of 2 pi 2^-53.
                (k, amplitude, rng.next_u64() >> 11)
            })
            .collect();
        if lines.iter().any(|&(_, amplitude, _)| !amplitude.is_finite()) {
            return Err(InvalidRoad {
                road: "iso8608",
                parameter: "waviness",
                value: o.waviness,
                requirement: "makes the spectral density infinite at the bottom of the band",
            });
        }
        let dx = o.length / points as f64;
        let grid = synthesise(points, dn, dx, &lines);
        Ok(Self {
            options,
            dx,
            per_metre: points as f64 / o.length,
            points,
            per_point: 1.0 / points as f64,
            grid,
            lines,
        })
    }

    /// The options it was made with.
    pub fn options(&self) -> &Iso8608Options {
        &self.options
    }

    /// Spacing of the interpolation grid (m).
    pub fn spacing(&self) -> f64 {
        self.dx
    }

    /// Grid points in one period (`length / spacing()`).
    pub fn grid_points(&self) -> usize {
        self.points
    }

    /// Heights at the grid points `j * spacing()` of one period, `j` in `0..grid_points()` (m).
    pub fn grid_heights(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        self.grid[..self.points].iter().map(|g| g[0])
    }

    /// Height (m) and slope (m/m) at distance `x` (m).
    pub fn at_distance(&self, x: f64) -> (f64, f64) {
        if !x.is_finite() {
            return (f64::NAN, f64::NAN);
        }
        // The cell and the position in it without `floor`, which is a library call on baseline x86-64
        // (no SSE4.1): a truncating conversion, corrected for negative distances.
        let pos = (x * self.per_metre).clamp(-FARTHEST_CELL, FARTHEST_CELL);
        let cell = pos as i64;
        let cell = cell - i64::from(pos < cell as f64);
        let s = pos - cell as f64;
        let j = wrapped(cell, self.points, self.per_point);
        let [p0, m0, q0] = self.grid[j];
        let [p1, m1, q1] = self.grid[j + 1];
        // The quintic Hermite interpolant of the values, slopes and curvatures at both ends, as
        // p0 + m0 s + q0 s^2 + a3 s^3 + a4 s^4 + a5 s^5.
        let d = p1 - p0;
        let a3 = 10.0 * d - 6.0 * m0 - 4.0 * m1 - 3.0 * q0 + q1;
        let a4 = -15.0 * d + 8.0 * m0 + 7.0 * m1 + 3.0 * q0 - 2.0 * q1;
        let a5 = 6.0 * d - 3.0 * (m0 + m1) - q0 + q1;
        let z = p0 + s * (m0 + s * (q0 + s * (a3 + s * (a4 + s * a5))));
        let dzds = m0 + s * (2.0 * q0 + s * (3.0 * a3 + s * (4.0 * a4 + s * (5.0 * a5))));
        (z, dzds * self.per_metre)
    }

    /// The exact sum of cosines at distance `x`, without interpolation (slow: one term per line).
    pub fn exact_at_distance(&self, x: f64) -> (f64, f64) {
        let dn = 1.0 / self.options.length;
        self.lines.iter().fold((0.0, 0.0), |(z, dz), &(k, a, phase)| {
            let w = TAU * k as f64 * dn;
            let (s, c) = libm::sincos(w * x + phase as f64 * PHASE_UNIT);
            (z + a * c, dz - a * w * s)
        })
    }
}

/// `cell.rem_euclid(points)` for `|cell| <= 2^50` ([`FARTHEST_CELL`]) without an integer division
/// (`per_point = 1 / points`): the number of periods to take off is the truncation of
/// `(cell + 1/2) / points`, which lies at least `1 / (2 points)` from an integer while its rounding
/// error is below a quarter of that, so it is exact (toward zero); what is left, in `[-points,
/// points)`, needs one correction.
#[inline(always)]
fn wrapped(cell: i64, points: usize, per_point: f64) -> usize {
    let n = points as i64;
    let j = cell - ((cell as f64 + 0.5) * per_point) as i64 * n;
    (j + (n & (j >> 63))) as usize
}

/// The smallest even number at least `need` with no prime factor above 5: the sizes rustfft transforms
/// with its fastest butterflies, dense enough that the grid is at most 12 % above what it needs from
/// 64 points up and 7 % from 1000 up (4608 points for the 4528 of 200 m of class C, where the next
/// power of two is 8192).
fn fft_size(need: usize) -> usize {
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
/// `(k, amplitude, phase)`, scaled and laid out as [`Iso8608`] keeps them. Line `k` contributes
/// `c = amplitude/2 e^{i phase}` at `k` and its conjugate at `points - k`, times `1`, `i w` and `-w^2`
/// (`w = 2 pi k dn`) for the height, slope and curvature. Height and slope are real, so one inverse FFT
/// of the spectrum `Z + i DZ` gives both (`z` its real part, `dz` its imaginary part); the curvature,
/// also real, comes from an inverse FFT of half the length (see [`add_half_length_line`]). The
/// buffers, the scratch space, the plans and the twiddles are the thread's, kept from one road to the
/// next.
fn synthesise(points: usize, dn: f64, dx: f64, lines: &[(usize, f64, u64)]) -> Vec<[f64; 3]> {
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
const PHASE_UNIT: f64 = TAU / (1u64 << 53) as f64;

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

impl Road for Iso8608 {
    fn eval(&self, t: f64) -> (f64, f64) {
        let v = self.options.speed;
        let (z, slope) = self.at_distance(v * t);
        (z, v * slope)
    }

    /// None: the interpolant is twice continuously differentiable everywhere.
    fn next_breakpoint(&self, _after: f64) -> Option<f64> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::input::tests::check_derivative;
    use rustfft::FftPlanner;

    fn class_c() -> Iso8608 {
        let mut o = Iso8608Options::new(Iso8608Class::C, 20.0);
        o.seed = 7;
        Iso8608::new(o).unwrap()
    }

    #[test]
    fn class_reference_values_are_the_standard_ones() {
        let expected = [16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0];
        for (class, e) in Iso8608Class::ALL.iter().zip(expected) {
            assert!((class.reference_psd() / 1e-6 - e).abs() < 1e-9, "{class:?}");
            assert_eq!(Iso8608Class::from_letter(class.letter()), Some(*class));
        }
        assert_eq!(Iso8608Class::from_letter('c'), Some(Iso8608Class::C));
        assert_eq!(Iso8608Class::from_letter('I'), None);
        // At n = 1 cycle/m, w = 2 gives a hundredth of Gd(n0).
        assert!((Iso8608Class::C.psd(1.0, 2.0) - 2.56e-6).abs() < 1e-18);
    }

    #[test]
    fn synthesised_psd_matches_the_class_over_the_band() {
        // Sample the interpolated profile (not the grid) over exactly one period at a spacing that is
        // not a multiple of the grid's, then estimate the one-sided PSD from the DFT: for a periodic
        // band-limited signal sampled above Nyquist this periodogram has no leakage, so what is
        // measured is the synthesis (scaling, phases, interpolation). Averaged over third-octave bands
        // it must match Gd(n) averaged over the same lines to within 1e-6. The amplitudes are
        // deterministic (only the phases are random), so there is no statistical scatter to allow
        // for; what is left is the quintic Hermite error, below 1e-8 relative (measured: the worst
        // band is off by 9e-9).
        let road = class_c();
        let o = *road.options();
        let m = 7001usize;
        let dx = o.length / m as f64;
        let mut buf: Vec<Complex<f64>> = (0..m).map(|j| Complex::new(road.at_distance(j as f64 * dx).0, 0.0)).collect();
        FftPlanner::<f64>::new().plan_fft_forward(m).process(&mut buf);
        let dn = 1.0 / o.length;
        let psd = |k: usize| 2.0 * buf[k].norm_sqr() / (m as f64 * m as f64) / dn;
        let mut lo = 0.05;
        let mut bands = 0;
        while lo * 2f64.powf(1.0 / 3.0) <= 2.5 {
            let hi = lo * 2f64.powf(1.0 / 3.0);
            let ks: Vec<usize> = (1..m / 2).filter(|&k| (lo..hi).contains(&(k as f64 * dn))).collect();
            let est: f64 = ks.iter().map(|&k| psd(k)).sum::<f64>() / ks.len() as f64;
            let model: f64 = ks.iter().map(|&k| o.class.psd(k as f64 * dn, 2.0)).sum::<f64>() / ks.len() as f64;
            let ratio = est / model;
            assert!((ratio - 1.0).abs() < 1e-6, "band [{lo:.3}, {hi:.3}): ratio {ratio}");
            bands += 1;
            lo = hi;
        }
        assert!(bands >= 15, "{bands} bands checked");
        // Outside the band there is (almost) nothing: above 3 cycles/m, less than 1e-6 of Gd there.
        let above: f64 = (((3.0 / dn) as usize)..m / 2).map(psd).fold(0.0, f64::max);
        assert!(above < 1e-6 * o.class.psd(3.0, 2.0), "leak above the band: {above}");
        // And Gd(n0) itself puts the profile in class C, between the class limits 128e-6 and 512e-6.
        let k0 = (N0 / dn).round() as usize;
        let g0: f64 = (k0 - 2..=k0 + 2).map(psd).sum::<f64>() / 5.0;
        assert!(g0 > 128e-6 && g0 < 512e-6, "Gd(n0) = {g0}");
    }

    #[test]
    fn interpolant_follows_the_exact_sum_of_cosines() {
        let road = class_c();
        // The quintic Hermite error at (at least) 8 points per shortest wavelength is of relative order
        // (2 pi / 8)^6 / 46080 = 5e-6 for the top line alone, which carries a small part of the height
        // (measured: 1.3e-10 m in height, 1.6e-8 in slope, against an RMS height of 14 mm).
        let mut worst = (0.0f64, 0.0f64);
        let rms: f64 = (road.grid_heights().map(|z| z * z).sum::<f64>() / road.grid_points() as f64).sqrt();
        for i in 0..2000 {
            let x = 0.0973 * i as f64;
            let (z, dz) = road.at_distance(x);
            let (ze, dze) = road.exact_at_distance(x);
            worst = (worst.0.max((z - ze).abs()), worst.1.max((dz - dze).abs()));
        }
        assert!(worst.0 < 1e-6 * rms, "height error {} vs rms {rms}", worst.0);
        assert!(worst.1 < 1e-4 * rms, "slope error {}", worst.1);
    }

    #[test]
    fn derivative_matches_finite_differences_and_the_profile_is_periodic() {
        let road = class_c();
        // At 20 m/s, |z'''| reaches about 1e5 m/s^3 (the top of the band is 57 Hz), so the central
        // difference with d = 1e-6 s (a window of 1 s) has a truncation error below 2e-8 m/s.
        check_derivative(&road, 0.0, 1.0, 2000, 1e-7);
        check_derivative(&road, 7.0, 8.0, 2000, 1e-7);
        let (a, da) = road.eval(0.3);
        let (b, db) = road.eval(0.3 + 200.0 / 20.0);
        assert!((a - b).abs() < 1e-12 && (da - db).abs() < 1e-10);
        assert_eq!(road.next_breakpoint(0.0), None);
    }

    #[test]
    fn seeds_and_classes_change_the_profile_as_they_should() {
        let mut o = Iso8608Options::new(Iso8608Class::B, 10.0);
        o.seed = 1;
        let b1 = Iso8608::new(o).unwrap();
        let again = Iso8608::new(o).unwrap();
        assert!(b1.grid_heights().eq(again.grid_heights()), "same seed, same road");
        o.seed = 2;
        assert!(!b1.grid_heights().eq(Iso8608::new(o).unwrap().grid_heights()));
        // Same seed one class up: the same phases, amplitudes twice as large (PSD four times).
        o.seed = 1;
        o.class = Iso8608Class::C;
        let c1 = Iso8608::new(o).unwrap();
        for (zb, zc) in b1.grid_heights().zip(c1.grid_heights()) {
            assert!((2.0 * zb - zc).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_options_are_errors() {
        let mut o = Iso8608Options::new(Iso8608Class::A, 0.0);
        assert_eq!(Iso8608::new(o).unwrap_err().parameter, "speed");
        o.speed = 10.0;
        o.n_max = 0.005;
        assert_eq!(Iso8608::new(o).unwrap_err().parameter, "n_max");
        o.n_max = 2.83;
        o.length = 1e9;
        assert_eq!(Iso8608::new(o).unwrap_err().parameter, "length");
        o.length = 1.0;
        o.n_min = 0.011;
        o.n_max = 0.5;
        assert_eq!(Iso8608::new(o).unwrap_err().parameter, "length", "no line between 0.011 and 0.5 for 1 m");
        // Found by the road_spec fuzz target (`iso:class=A,speed=0.5,nmax=1,w=4.4e31`): Gd(n) overflowed at
        // the lowest line and the road was NaN everywhere. w = 400 is enough from n_min = 0.011.
        o.length = 200.0;
        o.n_max = 2.83;
        o.waviness = 400.0;
        assert_eq!(Iso8608::new(o).unwrap_err().parameter, "waviness");
        o.waviness = 4.4e31;
        assert_eq!(Iso8608::new(o).unwrap_err().parameter, "waviness");
    }

    #[test]
    fn distances_beyond_the_cells_saturate() {
        // Found by the road_spec fuzz target (`iso8608:C,speed=20,seed=1` at t = -1e300): the
        // truncation saturates at i64::MIN and the correction for negative distances overflowed.
        let road = class_c();
        for x in [-1e300, -9.3e18 * road.spacing(), 9.3e18 * road.spacing(), 1e300] {
            let (z, dz) = road.at_distance(x);
            assert!(z.is_finite() && dz.is_finite(), "at x = {x}: {z}, {dz}");
        }
    }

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
    fn grids_of_other_lengths_and_bands() {
        // 200 m of class C at 20 m/s: 8 x 2.83 x 200 = 4528 points needed, 4608 = 2^9 3^2 made.
        assert_eq!(class_c().grid_points(), 4608);
        // 1000 m up to 10 cycles/m: 80000 = 2^7 5^4 exactly; and a tiny road of two lines on the
        // smallest grid. Both follow their sum of cosines.
        let mut long = Iso8608Options::new(Iso8608Class::D, 20.0);
        long.length = 1000.0;
        long.n_max = 10.0;
        let mut tiny = Iso8608Options::new(Iso8608Class::C, 20.0);
        tiny.length = 1.0;
        tiny.n_min = 1.0;
        for (o, points, lines) in [(long, 80_000, 9990), (tiny, MIN_GRID, 2)] {
            let road = Iso8608::new(o).unwrap();
            assert_eq!((road.grid_points(), road.lines.len()), (points, lines));
            assert_eq!(road.spacing(), o.length / points as f64);
            let rms = (road.grid_heights().map(|z| z * z).sum::<f64>() / points as f64).sqrt();
            for i in 0..200 {
                let x = o.length * ((i as f64 + 0.5) * 0.618_033_988_749_895).fract();
                let ((z, dz), (ze, dze)) = (road.at_distance(x), road.exact_at_distance(x));
                assert!((z - ze).abs() < 1e-6 * rms && (dz - dze).abs() < 1e-4 * rms, "{o:?} at {x}");
            }
        }
        // At the largest grid the refusal still says what the limit is.
        let mut o = Iso8608Options::new(Iso8608Class::C, 20.0);
        o.n_max = 1.0;
        o.length = 524_288.5;
        let e = Iso8608::new(o).unwrap_err();
        assert_eq!(e.parameter, "length");
        assert!(e.to_string().contains("at most 524288"), "{e}");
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

    #[test]
    fn wrapping_is_the_euclidean_remainder() {
        for n in [64usize, 4608, 4800, 80_000, MAX_GRID] {
            let per_point = 1.0 / n as f64;
            let ni = n as i64;
            let limit = FARTHEST_CELL as i64;
            let mut cells = vec![0, 1, -1, limit, -limit, limit - 1, -limit + 1];
            for m in [1, 2, 3, 1000, 123_456_789, limit / ni - 1, limit / ni] {
                for d in [-2, -1, 0, 1, 2] {
                    cells.push(m * ni + d);
                    cells.push(-m * ni + d);
                }
            }
            for c in cells.into_iter().filter(|c| c.abs() <= limit) {
                assert_eq!(wrapped(c, n, per_point), c.rem_euclid(ni) as usize, "cell {c} of {n}");
            }
        }
    }

    #[test]
    fn far_distances_are_the_wrapped_ones() {
        // The wrap is computed independently with `rem_euclid`. Far out, x / dx itself is rounded
        // (its ulp at 1e9 m is 2e-7 m), so the two agree to the slope times that, not bit for bit;
        // a wrong cell would be off by millimetres.
        let road = class_c();
        let length = road.options().length;
        for x in [1e9f64 + 12.345, -1e9 - 37.1, 6e8, -6e8, -0.3, -200.0, 3.1e13 + 0.7, -1e13 - 5.5] {
            let wrapped = x.rem_euclid(length);
            let (z, dz) = road.at_distance(x);
            let (zw, dzw) = road.at_distance(wrapped);
            let ulp = x.abs() * f64::EPSILON * 4.0;
            assert!((z - zw).abs() <= 1e-12 + ulp * dzw.abs() * 2.0, "height at {x}: {z} vs {zw}");
            // The curvature of class C is well below 10 per metre.
            assert!((dz - dzw).abs() <= 1e-10 + ulp * 10.0, "slope at {x}: {dz} vs {dzw}");
        }
    }
}
