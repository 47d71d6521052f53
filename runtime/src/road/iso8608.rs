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

use super::error::{InvalidRoad, positive};
use super::input::Road;

mod synthesis;
use synthesis::{PHASE_UNIT, fft_size, synthesise};

/// Reference spatial frequency of ISO 8608 (cycles/m).
pub const N0: f64 = 0.1;

/// Largest number of grid points of a synthesised profile (2^22: 100 MB of grid, and 170 MB of
/// synthesis buffers while it is made). [`fft_size`] may return it, so a grid that needs at most as
/// many points is never rounded up past it.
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

/// Largest distance from the origin (in grid cells) that [`Iso8608::at_distance`] tells apart; beyond
/// it the profile is held at its value there (2^50 cells, 5e13 m for 200 m of class C). Below it the
/// wrap onto the period is exact (see [`wrapped`]).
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

    /// Height (m) and slope (m/m) at distance `x` (m). Beyond 2^50 grid cells from the origin (5e13 m
    /// for 200 m of class C) the profile is held at its value there; NaN where `x` is not finite.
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
    use rustfft::num_complex::Complex;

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
