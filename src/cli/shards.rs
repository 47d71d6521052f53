//! Shards of a Monte-Carlo study and the part files they write: the fixed split of the sample indices,
//! the study's fingerprint, and the checks that a set of parts is one whole study.
//!
//! Shard `I` of `N` (`--shard I/N`, `0 <= I < N`) runs the contiguous block of samples
//! `floor(I S / N) .. floor((I + 1) S / N)` of a study of `S` samples. Sample `i` draws its parameters
//! and its road from the study seed and `i` alone (`mechgen_runtime::batch::sample_seed`), and its
//! result is lane-exact, so it is bit for bit the same whichever shard, thread or lane runs it.
//!
//! A part is one JSON object: `format` (`mechgen-montecarlo-part`), the `mechgen` version that wrote
//! it, the `study` (everything that decides the results: model, samples, seed, the varied and fixed
//! parameters as given, road, speed, t_end, dt, warmup, the metrics, and the integrator), the `shard`
//! (index, count and the sample range), how the shard `run` (threads, lanes, wall time) and the
//! `results`, one per sample in index order: the list of metric values in the order of
//! `study.metric_names`, or `{"failed": {...}}`. Numbers are the shortest decimals that read back to
//! the same `f64` (and `"NaN"`, `"inf"`, `"-inf"` for the non-finite), so a merge loses no bit.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use mechgen_runtime::batch::{BatchOutput, Metric, MetricSet, SampleFailure, SampleMetrics, SampleResult, SimdPath};
use mechgen_runtime::{ModelInfo, ParamOutOfRange, Status};
use serde::de::{self, Deserializer, Visitor};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};

use super::CliError;
use super::files;

/// The `format` of a part file.
pub const PART_FORMAT: &str = "mechgen-montecarlo-part";

/// The version of mechgen that writes and reads parts: parts of other versions are refused.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Largest part file read (a part of a million samples with five metrics is about 100 MB).
const MAX_PART_BYTES: u64 = 1 << 30;

/// Shard `index` of `count` (`--shard I/N`, counted from 0 as Slurm array and Kubernetes indexed
/// job indices are).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which shard, `0..count`.
    pub index: usize,
    /// How many shards the study is split into.
    pub count: usize,
}

impl Shard {
    /// The samples of this shard in a study of `samples`: the contiguous block
    /// `floor(index samples / count) .. floor((index + 1) samples / count)`.
    pub fn range(self, samples: usize) -> Range<usize> {
        let at = |i: usize| (i as u128 * samples as u128 / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let usage = || format!("`{text}` is not a shard I/N (0 <= I < N, e.g. 0/4 for the first of four)");
        let (i, n) = text.split_once('/').ok_or_else(usage)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| usage())?, n.trim().parse().map_err(|_| usage())?);
        if count == 0 || index >= count {
            return Err(usage());
        }
        Ok(Self { index, count })
    }
}

/// Everything that decides a study's results, as given on the command line (threads and lanes do
/// not change a result and are left out). Two parts belong to one study when their fingerprints,
/// and the versions that wrote them, are equal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fingerprint {
    /// Model name.
    pub model: String,
    /// `--mech`, the declaration the model was built from (read again by the merge), if any.
    pub mech: Option<String>,
    /// `--initial` specs (empty: at rest).
    pub initial: Vec<String>,
    /// Samples of the whole study.
    pub samples: usize,
    /// Study seed.
    pub seed: u64,
    /// `--vary` specs.
    pub vary: Vec<String>,
    /// `--param` specs.
    pub params: Vec<String>,
    /// `--road`.
    pub road: String,
    /// `--speed`.
    pub speed: Option<Number>,
    /// `--t-end`.
    pub t_end: Number,
    /// `--dt`.
    pub dt: Number,
    /// `--warmup`.
    pub warmup: Number,
    /// `--metrics` as given (empty: all the model supports).
    pub metrics: Vec<String>,
    /// The metrics computed, in the order of the results.
    pub metric_names: Vec<String>,
    /// The integrator of every sample.
    pub integrator: String,
}

impl Fingerprint {
    /// The fields of `self` and `other` that differ, named, with both values.
    fn differences(&self, other: &Self) -> Vec<String> {
        let (a, b) = (serde_json::to_value(self), serde_json::to_value(other));
        let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) = (a, b) else {
            return vec!["the study".into()];
        };
        a.iter()
            .filter(|(k, v)| b.get(k.as_str()) != Some(v))
            .map(|(k, v)| format!("{k} ({v} vs {})", b.get(k.as_str()).unwrap_or(&serde_json::Value::Null)))
            .collect()
    }
}

/// How a shard ran (does not change its results).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecord {
    /// `--threads` asked for.
    pub threads: usize,
    /// Threads used.
    pub threads_used: usize,
    /// Lanes per SIMD vector.
    pub lanes: usize,
    /// Steps per sample.
    pub steps_per_sample: u64,
    /// Wall-clock time of the shard's batch (s).
    pub wall_time_s: f64,
    /// The instruction set of the time loop (`--simd`; the results are the same on every path).
    pub simd: String,
}

/// The samples a part holds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShardRecord {
    /// Which shard.
    pub index: usize,
    /// Of how many.
    pub count: usize,
    /// First sample.
    pub first: usize,
    /// One past the last sample.
    pub end: usize,
}

/// A part file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Part {
    /// [`PART_FORMAT`].
    pub format: String,
    /// The version of mechgen that wrote it.
    pub mechgen: String,
    /// The study.
    pub study: Fingerprint,
    /// The shard.
    pub shard: ShardRecord,
    /// How it ran.
    pub run: RunRecord,
    /// One result per sample of the shard, in index order.
    pub results: Vec<PartResult>,
}

/// The result of one sample in a part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PartResult {
    /// The metric values, in the order of the study's `metric_names` (null: not computed).
    Ok(Vec<Number>),
    /// A failure.
    Failed {
        /// What failed.
        failed: PartFailure,
    },
}

/// A failed sample in a part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartFailure {
    /// Time of the last accepted state (s).
    pub t: Number,
    /// The last accepted state.
    pub state: Vec<Number>,
    /// The status flags the model reported (`singular`, `non_finite`, `out_of_domain`).
    pub status: Vec<String>,
    /// The parameter drawn outside its range, and the value drawn.
    pub parameter: Option<(String, Number)>,
}

/// An `f64` that reads back bit for bit: a JSON number when finite (shortest round-trip decimal),
/// `"NaN"`, `"inf"` or `"-inf"` otherwise; `null` for a missing value in an `Option`.
#[derive(Clone, Copy, Debug)]
pub struct Number(pub f64);

impl PartialEq for Number {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_bits() == other.0.to_bits()
    }
}

impl Serialize for Number {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.0;
        if v.is_finite() {
            s.serialize_f64(v)
        } else if v.is_nan() {
            s.serialize_str("NaN")
        } else if v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Number;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number, \"NaN\", \"inf\" or \"-inf\"")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Number, E> {
                Ok(Number(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Number, E> {
                Ok(Number(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Number, E> {
                match v {
                    "NaN" => Ok(Number(f64::NAN)),
                    "inf" => Ok(Number(f64::INFINITY)),
                    "-inf" => Ok(Number(f64::NEG_INFINITY)),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// The status flags and their names in a part.
const STATUS_FLAGS: [(Status, &str); 3] =
    [(Status::SINGULAR, "singular"), (Status::NON_FINITE, "non_finite"), (Status::OUT_OF_DOMAIN, "out_of_domain")];

impl PartResult {
    /// A sample's result as a part holds it.
    fn of(result: &SampleResult, metrics: MetricSet) -> Self {
        match result {
            Ok(m) => Self::Ok(metrics.iter().map(|k| Number(m.get(k).unwrap_or(f64::NAN))).collect()),
            Err(f) => Self::Failed {
                failed: PartFailure {
                    t: Number(f.t),
                    state: f.state.iter().map(|&v| Number(v)).collect(),
                    status: STATUS_FLAGS
                        .iter()
                        .filter(|(s, _)| f.status.contains(*s))
                        .map(|(_, n)| n.to_string())
                        .collect(),
                    parameter: f.parameter.map(|p| (p.name.to_string(), Number(p.value))),
                },
            },
        }
    }

    /// The sample's result again, as the batch gave it; `Err(why)` when the part is inconsistent with
    /// the study.
    fn result(&self, sample: usize, metrics: MetricSet, info: &ModelInfo) -> Result<SampleResult, String> {
        match self {
            Self::Ok(values) => {
                if values.len() != metrics.len() {
                    return Err(format!("sample {sample} has {} metric values, not {}", values.len(), metrics.len()));
                }
                Ok(Ok(SampleMetrics::from_values(metrics.iter().zip(values.iter().map(|v| v.0)))))
            }
            Self::Failed { failed } => {
                let mut status = Status::OK;
                for flag in &failed.status {
                    let (s, _) = STATUS_FLAGS
                        .iter()
                        .find(|(_, n)| n == flag)
                        .ok_or_else(|| format!("sample {sample} has an unknown status `{flag}`"))?;
                    status = status.union(*s);
                }
                let parameter = match &failed.parameter {
                    None => None,
                    Some((name, value)) => {
                        let p = info
                            .parameters
                            .iter()
                            .find(|p| p.name == name)
                            .ok_or_else(|| format!("sample {sample} names an unknown parameter `{name}`"))?;
                        Some(ParamOutOfRange { name: p.name, value: value.0, range: p.range })
                    }
                };
                if failed.state.len() != 2 * info.coordinates.len() {
                    return Err(format!("sample {sample} has a state of {} values", failed.state.len()));
                }
                Ok(Err(SampleFailure {
                    sample,
                    t: failed.t.0,
                    state: failed.state.iter().map(|v| v.0).collect(),
                    status,
                    parameter,
                }))
            }
        }
    }
}

/// The text of the part of `shard` (samples `range`) of the study `study`, from its batch output (whose
/// samples are those of the range, failures numbered in the whole study).
pub fn part_text(study: &Fingerprint, shard: Shard, range: Range<usize>, out: &BatchOutput, run: RunRecord) -> String {
    let part = Part {
        format: PART_FORMAT.to_string(),
        mechgen: VERSION.to_string(),
        study: study.clone(),
        shard: ShardRecord { index: shard.index, count: shard.count, first: range.start, end: range.end },
        run,
        results: out.samples.iter().map(|r| PartResult::of(r, out.metrics)).collect(),
    };
    // A part is written by the code above alone; its serialisation cannot fail.
    let mut text = serde_json::to_string(&part).unwrap_or_default();
    text.push('\n');
    text
}

/// Reads and checks a part file.
pub fn read_part(path: &Path) -> Result<Part, CliError> {
    let text = files::read_input(path, MAX_PART_BYTES, "part files")?;
    let bad = |why: String| CliError::Input(format!("{}: {why}", path.display()));
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        bad(if e.is_eof() {
            format!("the part ends early ({e}); it is truncated or still being written")
        } else {
            format!("not a mechgen montecarlo part: {e}")
        })
    })?;
    let format = value.get("format").and_then(|f| f.as_str());
    if format != Some(PART_FORMAT) {
        return Err(bad("not a mechgen montecarlo part (no `\"format\": \"mechgen-montecarlo-part\"`)".into()));
    }
    let version = value.get("mechgen").and_then(|f| f.as_str()).unwrap_or("an unknown version");
    if version != VERSION {
        return Err(bad(format!(
            "written by mechgen {version}; this is mechgen {VERSION}, which merges its own parts only"
        )));
    }
    let part: Part = serde_json::from_value(value).map_err(|e| bad(format!("malformed part: {e}")))?;
    let s = part.shard;
    let expected = Shard { index: s.index, count: s.count };
    if s.count == 0 || s.index >= s.count || expected.range(part.study.samples) != (s.first..s.end) {
        return Err(bad(format!(
            "shard {}/{} of {} samples says it holds samples {}..{}, which is not that shard",
            s.index, s.count, part.study.samples, s.first, s.end
        )));
    }
    if part.results.len() != s.end - s.first {
        return Err(bad(format!(
            "shard {expected} should hold {} samples and holds {}; the part is incomplete",
            s.end - s.first,
            part.results.len()
        )));
    }
    Ok(part)
}

/// A whole study put back together from its parts.
#[derive(Debug)]
pub struct Merged {
    /// The study.
    pub study: Fingerprint,
    /// How the parts ran: the wall time is the sum of theirs (their compute time, not the elapsed time
    /// of a parallel run), `threads` theirs (0 where they differ), threads used and lanes the largest.
    pub run: RunRecord,
    /// The parts' results in sample order (`BatchOutput::samples` of the whole study).
    pub samples: Vec<PartResult>,
}

/// Checks that `parts` (with the paths they were read from) are every shard of one study, once each,
/// and puts their results in sample order.
pub fn merge(parts: Vec<(PathBuf, Part)>) -> Result<Merged, CliError> {
    let Some((first_path, first)) = parts.first() else {
        return Err(CliError::Input("no part files given".into()));
    };
    let (first_path, study, count) = (first_path.clone(), first.study.clone(), first.shard.count);
    let mut slots: Vec<Option<(PathBuf, Part)>> = (0..count).map(|_| None).collect();
    for (path, part) in parts {
        if part.study != study {
            return Err(CliError::Input(format!(
                "{} and {} are parts of different studies: they differ in {}",
                first_path.display(),
                path.display(),
                study.differences(&part.study).join(", ")
            )));
        }
        if part.shard.count != count {
            return Err(CliError::Input(format!(
                "{} is a shard of {} and {} a shard of {count}; all parts must come from one split",
                path.display(),
                part.shard.count,
                first_path.display()
            )));
        }
        let slot = &mut slots[part.shard.index];
        if let Some((other, _)) = slot {
            return Err(CliError::Input(format!(
                "shard {}/{count} is given twice ({} and {})",
                part.shard.index,
                other.display(),
                path.display()
            )));
        }
        *slot = Some((path, part));
    }
    let missing: Vec<String> =
        slots.iter().enumerate().filter(|(_, s)| s.is_none()).map(|(i, _)| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        let (many, are) = if missing.len() == 1 { ("shard", "is") } else { ("shards", "are") };
        return Err(CliError::Input(format!("{many} {} of the study {are} missing", missing.join(", "))));
    }
    let mut run =
        RunRecord { threads: 0, threads_used: 0, lanes: 0, steps_per_sample: 0, wall_time_s: 0.0, simd: String::new() };
    let mut samples = Vec::with_capacity(study.samples);
    for (i, (_, part)) in slots.into_iter().flatten().enumerate() {
        run.threads = if i == 0 || run.threads == part.run.threads { part.run.threads } else { 0 };
        run.threads_used = run.threads_used.max(part.run.threads_used);
        run.lanes = run.lanes.max(part.run.lanes);
        run.steps_per_sample = part.run.steps_per_sample;
        run.wall_time_s += part.run.wall_time_s;
        if i == 0 {
            run.simd.clone_from(&part.run.simd);
        }
        samples.extend(part.results);
    }
    Ok(Merged { study, run, samples })
}

impl Merged {
    /// The batch output of the whole study, checked against the model and metrics of the study.
    pub fn output(&self, info: &ModelInfo, metrics: MetricSet) -> Result<BatchOutput, CliError> {
        let names: Vec<&str> = metrics.iter().map(Metric::name).collect();
        if names != self.study.metric_names {
            return Err(CliError::Input(format!(
                "the parts list the metrics {} where this study computes {}",
                self.study.metric_names.join(", "),
                names.join(", ")
            )));
        }
        let samples = self
            .samples
            .iter()
            .enumerate()
            .map(|(i, r)| r.result(i, metrics, info))
            .collect::<Result<Vec<_>, String>>()
            .map_err(|why| CliError::Input(format!("the parts do not fit the study: {why}")))?;
        Ok(BatchOutput {
            metrics,
            samples,
            steps: self.run.steps_per_sample,
            lanes: self.run.lanes,
            threads: self.run.threads_used,
            simd: self.run.simd.parse().unwrap_or(SimdPath::Portable),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_the_samples_once_in_order() {
        for samples in [0, 1, 7, 64, 1000, 999_999] {
            for count in [1, 2, 3, 7, 16] {
                let mut next = 0;
                for index in 0..count {
                    let r = Shard { index, count }.range(samples);
                    assert_eq!(r.start, next);
                    assert!(r.len() == samples / count || r.len() == samples / count + 1);
                    next = r.end;
                }
                assert_eq!(next, samples);
            }
        }
        assert_eq!(Shard { index: 1, count: 3 }.range(10), 3..6);
    }

    #[test]
    fn shard_specs_are_i_of_n_from_zero() {
        assert_eq!("2/4".parse(), Ok(Shard { index: 2, count: 4 }));
        for bad in ["4/4", "0/0", "1", "-1/3", "a/b", "1/2/3"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains("is not a shard I/N"), "{e}");
        }
    }

    #[test]
    fn numbers_read_back_bit_for_bit() {
        let values = [0.1, 1.0 / 3.0, -2.5e-300, 5e-324, f64::MAX, f64::INFINITY, f64::NEG_INFINITY, -0.0];
        for v in values {
            let text = serde_json::to_string(&Number(v)).unwrap();
            let back: Number = serde_json::from_str(&text).unwrap();
            assert_eq!(back.0.to_bits(), v.to_bits(), "{v} as {text}");
        }
        let nan: Number = serde_json::from_str("\"NaN\"").unwrap();
        assert!(nan.0.is_nan());
        assert!(serde_json::from_str::<Number>("\"nan\"").is_err());
    }
}
