//! Road profiles measured or designed elsewhere, read from two-column CSV files.

use std::io::Read;
use std::path::Path;

use super::error::CsvError;
use super::input::{Road, first_after};

/// What the first column holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Abscissa {
    /// Time (s).
    Time,
    /// Distance (m) along the road, driven at `speed` m/s (`t = x / speed`).
    Distance {
        /// Vehicle speed (m/s), positive.
        speed: f64,
    },
}

/// How heights are interpolated between points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Straight lines: every point is a breakpoint.
    Linear,
    /// The natural cubic spline (zero curvature at the ends): twice continuously differentiable
    /// inside, so only the first and last points are breakpoints.
    Cubic,
}

/// A tabulated road `z(t)`. Before the first point and after the last the height is held (slope 0).
#[derive(Clone, Debug, PartialEq)]
pub struct CsvRoad {
    t: Vec<f64>,
    z: Vec<f64>,
    /// Second derivatives at the points (all 0 for linear interpolation).
    m: Vec<f64>,
    interpolation: Interpolation,
}

impl CsvRoad {
    /// Most bytes [`from_path`](Self::from_path) reads (64 MiB, some three million points).
    pub const MAX_BYTES: u64 = 64 << 20;

    /// Reads a file whose first two columns are the abscissa and the height (m). A first line that is
    /// not numeric is taken as a header; lines starting with `#` are comments; further columns are
    /// ignored.
    ///
    /// The file is a regular file or a pipe of at most [`MAX_BYTES`](Self::MAX_BYTES): a device
    /// (`/dev/zero` never ends), a directory or a socket is refused, and a pipe that goes on is cut
    /// off at the limit with an error.
    pub fn from_path(
        path: impl AsRef<Path>,
        abscissa: Abscissa,
        interpolation: Interpolation,
    ) -> Result<Self, CsvError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let io_error = |kind: std::io::ErrorKind, message: String| CsvError::Io { path: name.clone(), kind, message };
        let meta = std::fs::metadata(path).map_err(|e| io_error(e.kind(), e.to_string()))?;
        let file_type = meta.file_type();
        if !(file_type.is_file() || is_fifo(&file_type)) {
            return Err(io_error(std::io::ErrorKind::InvalidInput, "not a regular file or a pipe".into()));
        }
        let too_large = || {
            io_error(
                std::io::ErrorKind::FileTooLarge,
                format!("larger than the limit of {} MiB", Self::MAX_BYTES >> 20),
            )
        };
        if file_type.is_file() && meta.len() > Self::MAX_BYTES {
            return Err(too_large());
        }
        let file = std::fs::File::open(path).map_err(|e| io_error(e.kind(), e.to_string()))?;
        let mut limited = Limited { inner: file, left: Self::MAX_BYTES, over: false };
        let road = Self::from_reader(&mut limited, &name, abscissa, interpolation);
        if limited.over {
            return Err(too_large());
        }
        road
    }

    /// Reads CSV text from `reader`; `name` is used in error messages.
    pub fn from_reader(
        reader: impl Read,
        name: &str,
        abscissa: Abscissa,
        interpolation: Interpolation,
    ) -> Result<Self, CsvError> {
        let mut rdr = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(Some(b'#'))
            .trim(::csv::Trim::All)
            .from_reader(reader);
        let mut t = Vec::new();
        let mut z = Vec::new();
        let mut lines = Vec::new();
        let mut first = true;
        for record in rdr.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                match e.kind() {
                    ::csv::ErrorKind::Io(io) => {
                        CsvError::Io { path: name.to_string(), kind: io.kind(), message: io.to_string() }
                    }
                    _ => CsvError::Parse { path: name.to_string(), line, message: e.to_string() },
                }
            })?;
            let line = record.position().map_or(0, |p| p.line());
            let parse_error = |message: String| CsvError::Parse { path: name.to_string(), line, message };
            let fields = (record.get(0), record.get(1));
            let is_header = first && fields.0.is_some_and(|s| s.parse::<f64>().is_err());
            first = false;
            if is_header {
                continue;
            }
            let (Some(a), Some(h)) = fields else {
                return Err(parse_error(format!("expected 2 columns, found {}", record.len())));
            };
            let number = |s: &str, what: &str| -> Result<f64, CsvError> {
                match s.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(parse_error(format!("{what} `{s}` is not a finite number"))),
                }
            };
            let a = number(a, "abscissa")?;
            let h = number(h, "height")?;
            if let Some(&previous) = t.last()
                && a <= previous
            {
                return Err(CsvError::NotIncreasing { path: name.to_string(), line, value: a, previous });
            }
            t.push(a);
            z.push(h);
            lines.push(line);
        }
        if let Abscissa::Distance { speed } = abscissa {
            if !(speed > 0.0 && speed.is_finite()) {
                return Err(CsvError::Parse {
                    path: name.to_string(),
                    line: 0,
                    message: format!("speed {speed} must be positive and finite"),
                });
            }
            for ti in &mut t {
                *ti /= speed;
            }
        }
        // Points closer than the heights can be divided by (5e-324 apart, say) would give an infinite
        // slope and a NaN height between them.
        for i in 1..t.len() {
            let spacing = t[i] - t[i - 1];
            if !((z[i] - z[i - 1]) / spacing).is_finite() || !(1.0 / spacing).is_finite() {
                return Err(CsvError::Steep { path: name.to_string(), line: lines[i], spacing });
            }
        }
        let road = Self::from_points(t, z, interpolation)
            .map_err(|found| CsvError::TooFewPoints { path: name.to_string(), found })?;
        if let Some(i) = road.m.iter().position(|m| !m.is_finite()) {
            let spacing = if i > 0 { road.t[i] - road.t[i - 1] } else { road.t[1] - road.t[0] };
            return Err(CsvError::Steep { path: name.to_string(), line: lines[i.max(1)], spacing });
        }
        Ok(road)
    }

    /// A road through the points `(t[i], z[i])`, `t` strictly increasing; `Err(len)` when there are
    /// fewer than two points or the lengths differ.
    pub fn from_points(t: Vec<f64>, z: Vec<f64>, interpolation: Interpolation) -> Result<Self, usize> {
        if t.len() < 2
            || t.len() != z.len()
            || t.windows(2).any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(t.len().min(z.len()));
        }
        let m = match interpolation {
            Interpolation::Linear => vec![0.0; t.len()],
            Interpolation::Cubic => natural_spline(&t, &z),
        };
        Ok(Self { t, z, m, interpolation })
    }

    /// The abscissae (s).
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// The heights (m).
    pub fn heights(&self) -> &[f64] {
        &self.z
    }
}

/// A reader that ends with an error after `left` bytes, so that a profile past the limit fails rather
/// than being read in part.
struct Limited<R> {
    inner: R,
    left: u64,
    over: bool,
}

impl<R: Read> Read for Limited<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.left == 0 {
            // One more byte tells a file of exactly the limit from a longer one.
            let mut probe = [0u8; 1];
            if self.inner.read(&mut probe)? == 0 {
                return Ok(0);
            }
            self.over = true;
            return Err(std::io::Error::new(std::io::ErrorKind::FileTooLarge, "the road profile is too large"));
        }
        let n = buf.len().min(usize::try_from(self.left).unwrap_or(usize::MAX));
        let read = self.inner.read(&mut buf[..n])?;
        self.left -= read as u64;
        Ok(read)
    }
}

#[cfg(unix)]
fn is_fifo(t: &std::fs::FileType) -> bool {
    std::os::unix::fs::FileTypeExt::is_fifo(t)
}

#[cfg(not(unix))]
fn is_fifo(_: &std::fs::FileType) -> bool {
    false
}

/// Second derivatives of the natural cubic spline through the points (Thomas algorithm on the
/// tridiagonal continuity equations).
fn natural_spline(t: &[f64], z: &[f64]) -> Vec<f64> {
    let n = t.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let mut diag = vec![0.0; n];
    let mut rhs = vec![0.0; n];
    let mut upper = vec![0.0; n];
    for i in 1..n - 1 {
        let (h0, h1) = (t[i] - t[i - 1], t[i + 1] - t[i]);
        let lower = h0;
        let mut d = 2.0 * (h0 + h1);
        let mut r = 6.0 * ((z[i + 1] - z[i]) / h1 - (z[i] - z[i - 1]) / h0);
        if i > 1 {
            let f = lower / diag[i - 1];
            d -= f * upper[i - 1];
            r -= f * rhs[i - 1];
        }
        diag[i] = d;
        upper[i] = h1;
        rhs[i] = r;
    }
    for i in (1..n - 1).rev() {
        let next = if i + 1 < n - 1 { m[i + 1] } else { 0.0 };
        m[i] = (rhs[i] - upper[i] * next) / diag[i];
    }
    m
}

impl Road for CsvRoad {
    fn eval(&self, t: f64) -> (f64, f64) {
        let n = self.t.len();
        if t.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        if t <= self.t[0] {
            return (self.z[0], 0.0);
        }
        if t >= self.t[n - 1] {
            return (self.z[n - 1], 0.0);
        }
        // The interval [t_i, t_i+1) containing t.
        let i = self.t.partition_point(|&ti| ti <= t) - 1;
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let (z0, z1) = (self.z[i], self.z[i + 1]);
        let h = t1 - t0;
        let slope = (z1 - z0) / h;
        match self.interpolation {
            Interpolation::Linear => (z0 + slope * (t - t0), slope),
            Interpolation::Cubic => {
                let (m0, m1) = (self.m[i], self.m[i + 1]);
                let a = (t1 - t) / h;
                let b = (t - t0) / h;
                let z = a * z0 + b * z1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
                let dz = slope + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
                (z, dz)
            }
        }
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        let n = self.t.len();
        match self.interpolation {
            Interpolation::Linear => self.t.get(self.t.partition_point(|&ti| ti <= after)).copied(),
            Interpolation::Cubic => first_after(after, [self.t[0], self.t[n - 1]]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::input::tests::check_derivative;

    fn read(text: &str, interpolation: Interpolation) -> Result<CsvRoad, CsvError> {
        CsvRoad::from_reader(text.as_bytes(), "test.csv", Abscissa::Time, interpolation)
    }

    #[test]
    fn linear_profile_with_header_and_comments() {
        let road = read("time,height\n# a comment\n0, 0\n1, 0.1\n3, -0.1, extra\n", Interpolation::Linear).unwrap();
        assert_eq!(road.times(), &[0.0, 1.0, 3.0]);
        assert_eq!(road.eval(-1.0), (0.0, 0.0));
        let (z, dz) = road.eval(0.5);
        assert!((z - 0.05).abs() < 1e-15 && (dz - 0.1).abs() < 1e-15);
        assert_eq!(road.eval(2.0), (0.0, -0.1));
        assert_eq!(road.eval(5.0), (-0.1, 0.0));
        assert_eq!(road.breakpoints(-10.0, 10.0), vec![0.0, 1.0, 3.0]);
        check_derivative(&road, -1.0, 4.0, 300, 1e-9);
    }

    #[test]
    fn cubic_profile_reproduces_a_smooth_function() {
        // The natural spline of sin on a fine grid: error O(h^4) inside (h = 0.05 gives ~1e-7), larger
        // near the ends where the natural condition z'' = 0 holds for sin at 0 but not at 2.
        let t: Vec<f64> = (0..=40).map(|i| i as f64 * 0.05).collect();
        let text: String = t.iter().map(|ti| format!("{ti},{}\n", ti.sin())).collect();
        let road = read(&text, Interpolation::Cubic).unwrap();
        for i in 0..100 {
            let ti = 0.2 + 1.4 * i as f64 / 100.0;
            let (z, dz) = road.eval(ti);
            assert!((z - ti.sin()).abs() < 1e-5, "z at {ti}: {z}");
            assert!((dz - ti.cos()).abs() < 1e-3, "dz at {ti}: {dz}");
        }
        assert_eq!(road.breakpoints(-1.0, 5.0), vec![0.0, 2.0]);
        // |z'''| <= 1 for the spline of sin (piecewise, jumps of O(h)): truncation 1e-12 with d = 1e-6.
        check_derivative(&road, 0.0, 2.0, 500, 1e-6);
    }

    #[test]
    fn distance_profiles_are_driven_at_speed() {
        let road = CsvRoad::from_reader(
            "0,0\n10,0.2\n".as_bytes(),
            "d.csv",
            Abscissa::Distance { speed: 5.0 },
            Interpolation::Linear,
        )
        .unwrap();
        assert_eq!(road.times(), &[0.0, 2.0]);
        assert_eq!(road.eval(1.0), (0.1, 0.1));
    }

    #[test]
    fn bad_files_are_structured_errors() {
        let e = read("0,0\n1\n", Interpolation::Linear).unwrap_err();
        assert_eq!(
            e,
            CsvError::Parse { path: "test.csv".into(), line: 2, message: "expected 2 columns, found 1".into() }
        );
        let e = read("0,0\n1,abc\n", Interpolation::Linear).unwrap_err();
        assert!(matches!(e, CsvError::Parse { line: 2, .. }), "{e:?}");
        assert!(e.to_string().contains("height `abc` is not a finite number"), "{e}");
        let e = read("0,0\n2,1\n1,1\n", Interpolation::Cubic).unwrap_err();
        assert_eq!(e, CsvError::NotIncreasing { path: "test.csv".into(), line: 3, value: 1.0, previous: 2.0 });
        let e = read("t,z\n0,0\n", Interpolation::Linear).unwrap_err();
        assert_eq!(e, CsvError::TooFewPoints { path: "test.csv".into(), found: 1 });
        let e = read("0,nan\n1,0\n", Interpolation::Linear).unwrap_err();
        assert!(matches!(e, CsvError::Parse { line: 1, .. }));
        let e = CsvRoad::from_path("/nonexistent/road.csv", Abscissa::Time, Interpolation::Linear).unwrap_err();
        assert!(matches!(e, CsvError::Io { kind: std::io::ErrorKind::NotFound, .. }), "{e:?}");
        assert!(!e.to_string().contains('\n'));
        let e = CsvRoad::from_reader(
            "0,0\n1,1\n".as_bytes(),
            "x",
            Abscissa::Distance { speed: 0.0 },
            Interpolation::Linear,
        )
        .unwrap_err();
        assert!(matches!(e, CsvError::Parse { .. }));
    }

    #[test]
    fn points_too_close_for_a_finite_slope_are_refused() {
        // Found by fuzzing csv_profile: two abscissae 1.2e-321 apart gave an infinite slope and a NaN
        // height at t = 0.
        for interpolation in [Interpolation::Linear, Interpolation::Cubic] {
            let e = read("-1230.55e-324,0\n.0,1\n5000,1\n", interpolation).unwrap_err();
            assert!(matches!(e, CsvError::Steep { line: 2, .. }), "{e:?}");
            assert!(e.to_string().contains("line 2: the slope from the previous point is not finite"), "{e}");
        }
        // Close but representable points are fine, and evaluate finitely between them.
        let road = read("0,0\n1e-300,1e-300\n1,1\n", Interpolation::Linear).unwrap();
        let (z, dz) = road.eval(5e-301);
        assert!(z.is_finite() && dz.is_finite());
    }

    #[test]
    fn from_points_checks_its_input() {
        assert_eq!(CsvRoad::from_points(vec![0.0], vec![0.0], Interpolation::Linear), Err(1));
        assert!(CsvRoad::from_points(vec![0.0, 0.0], vec![0.0, 1.0], Interpolation::Linear).is_err());
        assert!(CsvRoad::from_points(vec![0.0, 1.0], vec![0.0], Interpolation::Linear).is_err());
    }
}
