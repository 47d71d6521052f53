//! Where each sample's roads come from: a fresh ISO 8608 realisation per sample, one road for all, or
//! either chosen at run time.

use super::sampling::{ROAD_STREAM, sample_seed};
use crate::road::{BoxedRoad, InvalidRoad, Iso8608, Iso8608Options, Road};

/// Where each sample's roads come from.
pub trait SampleRoads: Sync {
    /// The road of one input of one sample.
    type Road<'a>: Road
    where
        Self: 'a;

    /// The road driving input `input` of sample `sample`.
    fn road(&self, sample: usize, input: usize) -> Result<Self::Road<'_>, InvalidRoad>;

    /// True when every sample has the same roads (input by input), so that a batch may evaluate
    /// them once for all its lanes. The default, false, is always correct.
    fn shared(&self) -> bool {
        false
    }
}

/// A fresh ISO 8608 realisation for every sample and input: `options` with the seed
/// `sample_seed(seed, sample, ROAD_STREAM + input)` (the seed in `options` is ignored), shifted
/// vertically to start at height 0 ([`Shifted`]). Every run starts at rest at zero, the static
/// equilibrium on a road at zero: without the shift a sample would start with its tyre deflected by
/// its road's random height at `t = 0` (about 14 mm RMS for class C), and that start-up jolt would
/// dominate its tyre-load metric. ISO 8608 defines a profile up to its mean level anyway.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iso8608Roads {
    /// Class, speed, length and band of every realisation.
    pub options: Iso8608Options,
    /// The study seed.
    pub seed: u64,
}

impl Iso8608Roads {
    /// The options of sample `sample`'s road on input `input`.
    pub fn options_of(&self, sample: usize, input: usize) -> Iso8608Options {
        Iso8608Options { seed: sample_seed(self.seed, sample as u64, ROAD_STREAM + input as u64), ..self.options }
    }
}

impl SampleRoads for Iso8608Roads {
    type Road<'a> = Shifted<Iso8608>;

    fn road(&self, sample: usize, input: usize) -> Result<Shifted<Iso8608>, InvalidRoad> {
        Iso8608::new(self.options_of(sample, input)).map(Shifted::to_start_at_zero)
    }
}

/// A road moved vertically by a constant: heights `z(t) - offset`, the same slopes.
#[derive(Clone, Debug, PartialEq)]
pub struct Shifted<R> {
    road: R,
    offset: f64,
}

impl<R: Road> Shifted<R> {
    /// `road` less its height at `t = 0`.
    pub fn to_start_at_zero(road: R) -> Self {
        let offset = road.eval(0.0).0;
        Self { road, offset }
    }

    /// The unshifted road.
    pub fn inner(&self) -> &R {
        &self.road
    }

    /// What is subtracted from the heights (m).
    pub fn offset(&self) -> f64 {
        self.offset
    }
}

impl<R: Road> Road for Shifted<R> {
    #[inline]
    fn eval(&self, t: f64) -> (f64, f64) {
        let (z, dz) = self.road.eval(t);
        (z - self.offset, dz)
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        self.road.next_breakpoint(after)
    }
}

/// The same road for every sample and input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SameRoad<R>(pub R);

impl<R: Road + Sync> SampleRoads for SameRoad<R> {
    type Road<'a>
        = &'a R
    where
        R: 'a;

    fn road(&self, _sample: usize, _input: usize) -> Result<&R, InvalidRoad> {
        Ok(&self.0)
    }

    fn shared(&self) -> bool {
        true
    }
}

/// The roads of a study chosen at run time: random ISO 8608 per sample, or one road for all.
#[derive(Debug)]
pub enum StudyRoads {
    /// A fresh ISO 8608 realisation per sample and input.
    Iso8608(Iso8608Roads),
    /// One road (any spec) for every sample and input.
    Same(SameRoad<BoxedRoad>),
}

/// A road of [`StudyRoads`].
#[derive(Debug)]
pub enum StudyRoad<'a> {
    /// A sample's own ISO 8608 realisation.
    Iso8608(Shifted<Iso8608>),
    /// The shared road.
    Same(&'a BoxedRoad),
}

impl Road for StudyRoad<'_> {
    #[inline]
    fn eval(&self, t: f64) -> (f64, f64) {
        match self {
            Self::Iso8608(r) => r.eval(t),
            Self::Same(r) => r.eval(t),
        }
    }

    fn next_breakpoint(&self, after: f64) -> Option<f64> {
        match self {
            Self::Iso8608(r) => r.next_breakpoint(after),
            Self::Same(r) => r.next_breakpoint(after),
        }
    }
}

impl SampleRoads for StudyRoads {
    type Road<'a> = StudyRoad<'a>;

    fn road(&self, sample: usize, input: usize) -> Result<StudyRoad<'_>, InvalidRoad> {
        match self {
            Self::Iso8608(r) => r.road(sample, input).map(StudyRoad::Iso8608),
            Self::Same(r) => r.road(sample, input).map(StudyRoad::Same),
        }
    }

    fn shared(&self) -> bool {
        matches!(self, Self::Same(_))
    }
}
