//! Seeds, random streams and parameter distributions: what makes sample `i` of a study the same
//! whatever the threads, chunks or lanes.

/// The stream of [`sample_seed`] from which road `input` of a sample takes its seed: `ROAD_STREAM +
/// input`. Parameter draws of [`Variation`] use the streams `1 + parameter index`, below it.
pub const ROAD_STREAM: u64 = 1 << 32;

/// The SplitMix64 output function (Steele, Lea & Flood, OOPSLA 2014): a bijective mix of 64 bits.
fn mix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of stream `stream` of sample `sample` of a study seeded with `study_seed`: SplitMix64
/// mixes of the three, so neighbouring samples and streams get unrelated seeds. A sample's seeds do
/// not depend on the number of samples, the threads or the lanes.
pub fn sample_seed(study_seed: u64, sample: u64, stream: u64) -> u64 {
    mix(mix(mix(study_seed) ^ sample) ^ mix(stream))
}

/// A SplitMix64 random stream for one sample and purpose (see [`sample_seed`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleRng {
    state: u64,
}

impl SampleRng {
    /// Stream `stream` of sample `sample` of the study `study_seed`.
    pub fn new(study_seed: u64, sample: u64, stream: u64) -> Self {
        Self { state: sample_seed(study_seed, sample, stream) }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        // `mix` adds the increment itself; undo it so this is exactly SplitMix64.
        mix(self.state.wrapping_sub(0x9E37_79B9_7F4A_7C15))
    }

    /// Uniform in `(0, 1)`: the top 53 bits, offset by half a unit so neither end is reached.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal, by the Box–Muller transform of two uniforms (one value per call; libm's
    /// functions, so the value is the same on every platform).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
    }
}

/// A distribution of a parameter over the samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distribution {
    /// Normal with mean and standard deviation.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (>= 0).
        sd: f64,
    },
    /// Uniform on `[lo, hi]`.
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end (>= lo).
        hi: f64,
    },
    /// Log-normal with the given mean and standard deviation of the value itself (not of its log):
    /// `ln x` is normal with `sigma² = ln(1 + (sd / mean)²)` and `mu = ln(mean) - sigma² / 2`.
    LogNormal {
        /// Mean (> 0).
        mean: f64,
        /// Standard deviation (>= 0).
        sd: f64,
    },
}

impl Distribution {
    /// `Err(requirement)` when the distribution's numbers are out of their domain.
    pub fn check(&self) -> Result<(), &'static str> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match *self {
            Self::Normal { mean, sd } if !finite(&[mean, sd]) || sd < 0.0 => {
                Err("normal needs a finite mean and a finite standard deviation >= 0")
            }
            Self::Uniform { lo, hi } if !finite(&[lo, hi]) || hi < lo => Err("uniform needs finite lo <= hi"),
            Self::LogNormal { mean, sd } if !finite(&[mean, sd]) || mean <= 0.0 || sd < 0.0 => {
                Err("lognormal needs a finite mean > 0 and a finite standard deviation >= 0")
            }
            _ => Ok(()),
        }
    }

    /// One draw from the distribution.
    pub fn sample(&self, rng: &mut SampleRng) -> f64 {
        match *self {
            Self::Normal { mean, sd } => mean + sd * rng.normal(),
            Self::Uniform { lo, hi } => lo + (hi - lo) * rng.uniform(),
            Self::LogNormal { mean, sd } => {
                let s2 = libm::log1p((sd / mean) * (sd / mean));
                libm::exp(libm::log(mean) - 0.5 * s2 + libm::sqrt(s2) * rng.normal())
            }
        }
    }
}

/// A parameter drawn from a distribution, independently for every sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Variation {
    /// Index of the parameter (order of `INFO.parameters`).
    pub param: usize,
    /// Its distribution.
    pub distribution: Distribution,
}

impl Variation {
    /// Overwrites the varied entries of `values` with sample `sample`'s draws: parameter `p` draws
    /// from stream `1 + p` of [`SampleRng`], so a sample's value of a parameter depends on the seed, the
    /// sample and the parameter only (not on the order of the variations or on the other samples).
    pub fn apply(variations: &[Variation], study_seed: u64, sample: usize, values: &mut [f64]) {
        for v in variations {
            if let Some(slot) = values.get_mut(v.param) {
                let mut rng = SampleRng::new(study_seed, sample as u64, 1 + v.param as u64);
                *slot = v.distribution.sample(&mut rng);
            }
        }
    }
}
