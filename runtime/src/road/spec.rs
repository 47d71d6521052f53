//! Road specs, the text form of a road used on the command line: `kind:name=value,...`, terms joined
//! by `+`.
//!
//! | spec | road |
//! |---|---|
//! | `paper` | [`paper()`](super::paper): the steps of eq. (41) |
//! | `flat`, `const:h=0.01` | [`Constant`] |
//! | `step:t0=15,t1=15.01,h=0.05` (`h0`, `h1` also) | [`Step::cubic`], Adams `STEP` |
//! | `step5:t0=..,t1=..,h=..` | [`Step::quintic`], Adams `STEP5` |
//! | `pulse:amp=0.05,period=40,delay=15,duty=0.5` (`phase` = `delay`) | [`Pulse`] |
//! | `square:amp=..,period=..,delay=..` | [`Pulse::square`] |
//! | `sine:amp=0.01,freq=1.5[,phase=0]` | [`Sine`] |
//! | `bump:t0=1,length=0.1,h=0.05[,speed=v]` | [`HalfSine::bump`]; `length` in s, or in m with `speed` |
//! | `pothole:t0=1,length=0.1,depth=0.03[,speed=v]` | [`HalfSine::pothole`] |
//! | `iso8608:C,speed=20[,seed=1,length=200,nmin=0.011,nmax=2.83,w=2]` | [`Iso8608`] |
//! | `csv:path.csv[,speed=20][,interp=linear\|cubic]` | [`CsvRoad`]; the first column is time, or distance with `speed` |
//! | `a+b` | [`Sum`] of the terms |

use super::bump::HalfSine;
use super::csv_profile::{Abscissa, CsvRoad, Interpolation};
use super::error::RoadError;
use super::flat::Constant;
use super::iso8608::{Iso8608, Iso8608Class, Iso8608Options};
use super::periodic::{Pulse, Sine};
use super::step::Step;
use super::sum::{BoxedRoad, Sum, paper};

const KINDS: &str = "paper, flat, const, step, step5, pulse, square, sine, bump, pothole, iso8608, csv";

/// Parses a road spec (see the module table). Whitespace around terms, names and values is ignored.
pub fn parse(spec: &str) -> Result<BoxedRoad, RoadError> {
    let terms: Vec<&str> = spec.split('+').map(str::trim).collect();
    if terms.len() == 1 {
        return parse_term(terms[0]);
    }
    let roads = terms.into_iter().map(parse_term).collect::<Result<Vec<_>, _>>()?;
    Ok(Box::new(Sum::new(roads)))
}

/// The `name=value` arguments of one term, consumed as they are read so that leftovers are reported.
struct Args {
    kind: &'static str,
    expected: &'static str,
    pairs: Vec<(String, String)>,
}

impl Args {
    fn new(kind: &'static str, expected: &'static str, args: &[&str]) -> Result<Self, RoadError> {
        let mut pairs: Vec<(String, String)> = Vec::new();
        for arg in args {
            let Some((name, value)) = arg.split_once('=') else {
                return Err(RoadError::Malformed { kind, argument: arg.to_string() });
            };
            let (name, value) = (name.trim(), value.trim());
            if name.is_empty() {
                return Err(RoadError::Malformed { kind, argument: arg.to_string() });
            }
            if pairs.iter().any(|(n, _)| n == name) {
                return Err(RoadError::DuplicateParameter { kind, name: name.to_string() });
            }
            pairs.push((name.to_string(), value.to_string()));
        }
        Ok(Self { kind, expected, pairs })
    }

    fn take_text(&mut self, names: &[&'static str]) -> Option<String> {
        let i = self.pairs.iter().position(|(n, _)| names.contains(&n.as_str()))?;
        Some(self.pairs.remove(i).1)
    }

    fn optional(&mut self, names: &[&'static str]) -> Result<Option<f64>, RoadError> {
        let Some(i) = self.pairs.iter().position(|(n, _)| names.contains(&n.as_str())) else {
            return Ok(None);
        };
        let (name, value) = self.pairs.remove(i);
        match value.parse::<f64>() {
            Ok(v) => Ok(Some(v)),
            Err(_) => Err(RoadError::BadNumber { kind: self.kind, name, value }),
        }
    }

    fn required(&mut self, names: &[&'static str]) -> Result<f64, RoadError> {
        self.optional(names)?.ok_or(RoadError::MissingParameter { kind: self.kind, name: names[0] })
    }

    fn or(&mut self, names: &[&'static str], default: f64) -> Result<f64, RoadError> {
        Ok(self.optional(names)?.unwrap_or(default))
    }

    /// Reports the first argument nobody asked for.
    fn finish(self) -> Result<(), RoadError> {
        match self.pairs.into_iter().next() {
            Some((name, _)) => Err(RoadError::UnknownParameter { kind: self.kind, name, expected: self.expected }),
            None => Ok(()),
        }
    }
}

fn parse_term(term: &str) -> Result<BoxedRoad, RoadError> {
    if term.is_empty() {
        return Err(RoadError::Empty);
    }
    let (kind, rest) = match term.split_once(':') {
        Some((k, r)) => (k.trim(), r.trim()),
        None => (term, ""),
    };
    let args: Vec<&str> = if rest.is_empty() { Vec::new() } else { rest.split(',').map(str::trim).collect() };
    let kind_lower = kind.to_ascii_lowercase();
    let road: BoxedRoad = match kind_lower.as_str() {
        "paper" => {
            Args::new("paper", "no parameters", &args)?.finish()?;
            Box::new(paper())
        }
        "flat" | "zero" => {
            Args::new("flat", "no parameters", &args)?.finish()?;
            Box::new(Constant { height: 0.0 })
        }
        "const" => {
            let mut a = Args::new("const", "h", &args)?;
            let height = a.required(&["h"])?;
            a.finish()?;
            Box::new(Constant { height: super::error::finite("const", "h", height)? })
        }
        "step" | "step5" => {
            let name = if kind_lower == "step" { "step" } else { "step5" };
            let mut a = Args::new(name, "t0, t1, h (or h0, h1)", &args)?;
            let t0 = a.required(&["t0"])?;
            let t1 = a.required(&["t1"])?;
            let h0 = a.or(&["h0"], 0.0)?;
            let h1 = a.required(&["h", "h1"])?;
            a.finish()?;
            if name == "step" {
                Box::new(Step::cubic(t0, h0, t1, h1)?)
            } else {
                Box::new(Step::quintic(t0, h0, t1, h1)?)
            }
        }
        "pulse" | "square" => {
            let name = if kind_lower == "pulse" { "pulse" } else { "square" };
            let expected = if name == "pulse" { "amp, period, delay, duty" } else { "amp, period, delay" };
            let mut a = Args::new(name, expected, &args)?;
            let amp = a.required(&["amp"])?;
            let period = a.required(&["period"])?;
            let delay = a.or(&["delay", "phase"], 0.0)?;
            let duty = if name == "pulse" { a.or(&["duty"], 0.5)? } else { 0.5 };
            a.finish()?;
            Box::new(Pulse::new(amp, period, delay, duty)?)
        }
        "sine" | "sin" => {
            let mut a = Args::new("sine", "amp, freq, phase", &args)?;
            let amp = a.required(&["amp"])?;
            let freq = a.required(&["freq"])?;
            let phase = a.or(&["phase"], 0.0)?;
            a.finish()?;
            Box::new(Sine::new(amp, freq, phase)?)
        }
        "bump" | "pothole" => {
            let name = if kind_lower == "bump" { "bump" } else { "pothole" };
            let expected = if name == "bump" { "t0, length, h, speed" } else { "t0, length, depth, speed" };
            let mut a = Args::new(name, expected, &args)?;
            let t0 = a.required(&["t0"])?;
            let length = a.required(&["length"])?;
            let height = if name == "bump" { a.required(&["h"])? } else { a.required(&["depth", "h"])? };
            let duration = match a.optional(&["speed"])? {
                Some(speed) => length / super::error::positive(name, "speed", speed)?,
                None => length,
            };
            a.finish()?;
            if name == "bump" {
                Box::new(HalfSine::bump(t0, duration, height)?)
            } else {
                Box::new(HalfSine::pothole(t0, duration, height)?)
            }
        }
        "iso8608" | "iso" => parse_iso8608(&args)?,
        "csv" => parse_csv(&args)?,
        _ => {
            return Err(RoadError::UnknownKind { kind: kind.to_string(), known: KINDS });
        }
    };
    Ok(road)
}

/// The `iso8608` term: a class letter first (or `class=`), then named numbers.
fn parse_iso8608(args: &[&str]) -> Result<BoxedRoad, RoadError> {
    let (class_text, named) = match args.split_first() {
        Some((first, rest)) if !first.contains('=') => (Some(*first), rest),
        _ => (None, args),
    };
    let mut a = Args::new("iso8608", "a class A-H, speed, seed, length, nmin, nmax, w", named)?;
    let class_text = match class_text {
        Some(c) => c.to_string(),
        None => a.take_text(&["class"]).ok_or(RoadError::MissingParameter { kind: "iso8608", name: "class" })?,
    };
    let mut letters = class_text.chars();
    let class = match (letters.next(), letters.next()) {
        (Some(c), None) => Iso8608Class::from_letter(c),
        _ => None,
    }
    .ok_or(RoadError::BadChoice {
        kind: "iso8608",
        what: "road class",
        value: class_text.clone(),
        expected: "a letter A to H",
    })?;
    let mut o = Iso8608Options::new(class, a.required(&["speed"])?);
    o.length = a.or(&["length"], o.length)?;
    o.n_min = a.or(&["nmin"], o.n_min)?;
    o.n_max = a.or(&["nmax"], o.n_max)?;
    o.waviness = a.or(&["w"], o.waviness)?;
    if let Some(seed) = a.optional(&["seed"])? {
        if !(seed >= 0.0 && seed.fract() == 0.0 && seed < 2f64.powi(64)) {
            return Err(RoadError::BadChoice {
                kind: "iso8608",
                what: "seed",
                value: seed.to_string(),
                expected: "a whole number from 0 to 2^64 - 1",
            });
        }
        o.seed = seed as u64;
    }
    a.finish()?;
    Ok(Box::new(Iso8608::new(o)?))
}

/// The `csv` term: a path first, then named options.
fn parse_csv(args: &[&str]) -> Result<BoxedRoad, RoadError> {
    let Some((path, named)) = args.split_first() else {
        return Err(RoadError::MissingParameter { kind: "csv", name: "path" });
    };
    if path.is_empty() {
        return Err(RoadError::MissingParameter { kind: "csv", name: "path" });
    }
    let mut a = Args::new("csv", "a path, speed, interp", named)?;
    let abscissa = match a.optional(&["speed"])? {
        Some(speed) => Abscissa::Distance { speed: super::error::positive("csv", "speed", speed)? },
        None => Abscissa::Time,
    };
    let interpolation = match a.take_text(&["interp"]).as_deref() {
        None | Some("linear") => Interpolation::Linear,
        Some("cubic") => Interpolation::Cubic,
        Some(other) => {
            return Err(RoadError::BadChoice {
                kind: "csv",
                what: "interpolation",
                value: other.to_string(),
                expected: "linear or cubic",
            });
        }
    };
    a.finish()?;
    Ok(Box::new(CsvRoad::from_path(path, abscissa, interpolation)?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::Road;
    use crate::road::input::tests::check_derivative;

    fn same_road(a: &dyn Road, b: &dyn Road) {
        for i in 0..400 {
            let t = 0.137 * i as f64;
            assert_eq!(a.eval(t), b.eval(t), "at t = {t}");
        }
        assert_eq!(a.breakpoints(0.0, 60.0), b.breakpoints(0.0, 60.0));
    }

    #[test]
    fn specs_build_the_roads_they_name() {
        same_road(&*parse("paper").unwrap(), &paper());
        same_road(&*parse("step:t0=15,t1=15.01,h=0.05 + step:t0=35,t1=35.01,h=-0.05").unwrap(), &paper());
        same_road(&*parse("step5:t0=1,t1=2,h0=0.1,h1=0.2").unwrap(), &Step::quintic(1.0, 0.1, 2.0, 0.2).unwrap());
        same_road(&*parse("sine:amp=0.01,freq=1.5").unwrap(), &Sine::new(0.01, 1.5, 0.0).unwrap());
        same_road(&*parse("square:amp=0.05,period=40,phase=15").unwrap(), &Pulse::new(0.05, 40.0, 15.0, 0.5).unwrap());
        same_road(
            &*parse("pulse: amp = 1, period = 2, delay = 0.5, duty = 0.25").unwrap(),
            &Pulse::new(1.0, 2.0, 0.5, 0.25).unwrap(),
        );
        same_road(&*parse("bump:t0=1,length=0.1,h=0.05").unwrap(), &HalfSine::bump(1.0, 0.1, 0.05).unwrap());
        same_road(
            &*parse("pothole:t0=1,length=2,depth=0.03,speed=10").unwrap(),
            &HalfSine::pothole(1.0, 0.2, 0.03).unwrap(),
        );
        same_road(&*parse("flat").unwrap(), &Constant { height: 0.0 });
        same_road(&*parse("const:h=0.02").unwrap(), &Constant { height: 0.02 });
        let mut o = Iso8608Options::new(Iso8608Class::C, 20.0);
        o.seed = 1;
        o.length = 200.0;
        same_road(&*parse("iso8608:C,speed=20,seed=1,length=200").unwrap(), &Iso8608::new(o).unwrap());
    }

    #[test]
    fn csv_specs_read_files() {
        let dir = std::env::temp_dir().join(format!("mechgen-runtime-spec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("road.csv");
        std::fs::write(&path, "x,z\n0,0\n10,0.1\n20,0\n").unwrap();
        let spec = format!("csv:{},speed=10,interp=cubic", path.display());
        let road = parse(&spec).unwrap();
        assert_eq!(road.breakpoints(-1.0, 5.0), vec![0.0, 2.0]);
        assert!((road.eval(1.0).0 - 0.1).abs() < 1e-15);
        check_derivative(&*road, 0.0, 2.0, 200, 1e-6);
        let e = parse(&format!("csv:{},interp=quadratic", path.display())).unwrap_err();
        assert_eq!(e.to_string(), "csv: `quadratic` is not a valid interpolation (expected linear or cubic)");
        std::fs::remove_dir_all(&dir).unwrap();
        let e = parse("csv:/nonexistent/road.csv").unwrap_err();
        assert!(matches!(e, RoadError::Csv(_)), "{e:?}");
    }

    #[test]
    fn malformed_specs_are_one_line_errors() {
        let cases: [(&str, &str); 14] = [
            ("", "empty road spec"),
            ("paper+", "empty road spec"),
            (
                "gravel",
                "unknown road kind `gravel` (known: paper, flat, const, step, step5, pulse, square, sine, bump, pothole, iso8608, csv)",
            ),
            ("step:t0=15,h=0.05", "step: missing parameter `t1`"),
            ("step:t0=15,t1=abc,h=1", "step: `t1=abc` is not a number"),
            ("step:t0=15,t1=16,h=1,x=2", "step: unknown parameter `x` (expected t0, t1, h (or h0, h1))"),
            ("step:t0=15,t0=16", "step: parameter `t0` given twice"),
            ("sine:amp", "sine: malformed argument `amp` (expected name=value)"),
            ("step:t0=16,t1=15,h=1", "invalid step road: t1 = 15 must be after t0"),
            ("iso8608:Z,speed=20", "iso8608: `Z` is not a valid road class (expected a letter A to H)"),
            ("iso8608:C", "iso8608: missing parameter `speed`"),
            (
                "iso8608:C,speed=20,seed=1.5",
                "iso8608: `1.5` is not a valid seed (expected a whole number from 0 to 2^64 - 1)",
            ),
            ("paper:h=1", "paper: unknown parameter `h` (expected no parameters)"),
            ("csv:", "csv: missing parameter `path`"),
        ];
        for (spec, message) in cases {
            let e = parse(spec).err().unwrap_or_else(|| panic!("`{spec}` parsed"));
            assert_eq!(e.to_string(), message, "spec `{spec}`");
            assert!(!e.to_string().contains('\n'));
        }
    }
}
