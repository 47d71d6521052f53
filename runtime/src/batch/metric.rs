//! What a batch measures: the [`Metric`]s, sets of them, and the metrics of one sample.

use core::fmt;

/// A per-sample result of a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    /// RMS of the sprung-mass acceleration `zs_ddot` (m/s²).
    BodyAccelRms,
    /// RMS of the ISO 2631-1 Wk-weighted sprung-mass acceleration (m/s²).
    BodyAccelWkRms,
    /// RMS of the dynamic tyre load (N).
    TyreLoadRms,
    /// Largest relative body-wheel displacement `|zs - zu|` from the start (m).
    SuspensionTravelMax,
    /// RMS of the camber change `beta - beta(0)` (rad).
    CamberRms,
}

impl Metric {
    /// Number of metrics.
    pub const COUNT: usize = 5;

    /// Every metric, in report order.
    pub const ALL: [Metric; Metric::COUNT] = [
        Metric::BodyAccelRms,
        Metric::BodyAccelWkRms,
        Metric::TyreLoadRms,
        Metric::SuspensionTravelMax,
        Metric::CamberRms,
    ];

    /// The name used in reports and on the command line (`body_accel_rms`).
    pub fn name(self) -> &'static str {
        match self {
            Self::BodyAccelRms => "body_accel_rms",
            Self::BodyAccelWkRms => "body_accel_wk_rms",
            Self::TyreLoadRms => "tyre_load_rms",
            Self::SuspensionTravelMax => "suspension_travel_max",
            Self::CamberRms => "camber_rms",
        }
    }

    /// The SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Self::BodyAccelRms | Self::BodyAccelWkRms => "m/s^2",
            Self::TyreLoadRms => "N",
            Self::SuspensionTravelMax => "m",
            Self::CamberRms => "rad",
        }
    }

    /// A short description for plots and tables.
    pub fn description(self) -> &'static str {
        match self {
            Self::BodyAccelRms => "RMS body acceleration",
            Self::BodyAccelWkRms => "Wk-weighted RMS body acceleration",
            Self::TyreLoadRms => "RMS dynamic tyre load",
            Self::SuspensionTravelMax => "max suspension travel",
            Self::CamberRms => "RMS camber change",
        }
    }

    /// The metric called `name` (see [`name`](Self::name)).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Position in [`ALL`](Self::ALL), the index of the metric's slot in a [`SampleMetrics`].
    pub(super) fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of [`Metric`]s.
///
/// [`MetricSet::available`] is implemented in the plan, which knows what each metric reads from a model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct MetricSet(u8);

impl MetricSet {
    /// No metric.
    pub const EMPTY: MetricSet = MetricSet(0);
    /// Every metric.
    pub const ALL: MetricSet = MetricSet((1 << Metric::COUNT) - 1);

    /// The set of `metrics`.
    pub fn of(metrics: &[Metric]) -> Self {
        metrics.iter().fold(Self::EMPTY, |s, &m| s.with(m))
    }

    /// This set and `metric`.
    pub fn with(self, metric: Metric) -> Self {
        Self(self.0 | 1 << metric.index())
    }

    /// True when `metric` is in the set.
    pub fn contains(self, metric: Metric) -> bool {
        self.0 & (1 << metric.index()) != 0
    }

    /// The metrics of the set, in report order.
    pub fn iter(self) -> impl Iterator<Item = Metric> {
        Metric::ALL.into_iter().filter(move |&m| self.contains(m))
    }

    /// Number of metrics in the set.
    pub fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// True when the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl FromIterator<Metric> for MetricSet {
    fn from_iter<I: IntoIterator<Item = Metric>>(iter: I) -> Self {
        iter.into_iter().fold(Self::EMPTY, Self::with)
    }
}

/// The metrics of one sample. A metric that was not asked for has no value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleMetrics {
    pub(super) values: [f64; Metric::COUNT],
}

impl SampleMetrics {
    /// No metric computed.
    pub(super) const NONE: SampleMetrics = SampleMetrics { values: [f64::NAN; Metric::COUNT] };

    /// The value of `metric`, if it was computed.
    pub fn get(&self, metric: Metric) -> Option<f64> {
        let v = self.values[metric.index()];
        (!v.is_nan()).then_some(v)
    }

    /// The metrics of a sample from their values (a NaN value, like a metric left out, has none): how
    /// the results of a study run in parts are put back together.
    pub fn from_values(values: impl IntoIterator<Item = (Metric, f64)>) -> Self {
        let mut out = Self::NONE;
        for (metric, v) in values {
            out.values[metric.index()] = v;
        }
        out
    }
}
