//! The plan: which metrics, from which slots of the model.

use super::metric::{Metric, MetricSet};
use super::options::BatchError;
use crate::model::ModelInfo;

/// The resolved metric inputs: slot indices into the model's coordinates, inputs, parameters, outputs.
#[derive(Clone, Copy, Debug)]
pub(super) struct Plan {
    pub(super) metrics: MetricSet,
    pub(super) zs: usize,
    pub(super) zu: usize,
    pub(super) zr: usize,
    pub(super) kt: usize,
    pub(super) bt: Option<usize>,
    pub(super) beta: usize,
    pub(super) body: bool,
    pub(super) weighted: bool,
    pub(super) tyre: bool,
    pub(super) travel: bool,
    pub(super) camber: bool,
}

impl Plan {
    /// The slots of `metrics` in a model described by `info`, or the first thing one of them misses.
    pub(super) fn resolve(info: &ModelInfo, metrics: MetricSet) -> Result<Self, BatchError> {
        let missing = |metric, what, name| BatchError::MetricUnavailable { metric, model: info.name, what, name };
        let coordinate = |metric, name: &'static str| {
            info.coordinates.iter().position(|c| *c == name).ok_or_else(|| missing(metric, "a coordinate", name))
        };
        let mut plan = Plan {
            metrics,
            zs: 0,
            zu: 0,
            zr: 0,
            kt: 0,
            bt: None,
            beta: 0,
            body: metrics.contains(Metric::BodyAccelRms),
            weighted: metrics.contains(Metric::BodyAccelWkRms),
            tyre: metrics.contains(Metric::TyreLoadRms),
            travel: metrics.contains(Metric::SuspensionTravelMax),
            camber: metrics.contains(Metric::CamberRms),
        };
        for metric in metrics.iter() {
            match metric {
                Metric::BodyAccelRms | Metric::BodyAccelWkRms => plan.zs = coordinate(metric, "zs")?,
                Metric::SuspensionTravelMax => {
                    plan.zs = coordinate(metric, "zs")?;
                    plan.zu = coordinate(metric, "zu")?;
                }
                Metric::TyreLoadRms => {
                    plan.zu = coordinate(metric, "zu")?;
                    plan.zr = match info.inputs.iter().position(|u| *u == "zr") {
                        Some(i) => i,
                        None if info.inputs.len() == 1 => 0,
                        None => return Err(missing(metric, "a road input", "zr")),
                    };
                    plan.kt =
                        info.param_index("kt").ok_or_else(|| missing(metric, "a tyre stiffness parameter", "kt"))?;
                    plan.bt = info.param_index("bt").or_else(|| info.param_index("ct"));
                }
                Metric::CamberRms => {
                    plan.beta = info.output_index("beta").ok_or_else(|| missing(metric, "an output", "beta"))?;
                }
            }
        }
        Ok(plan)
    }

    /// True when the metrics need the accelerations at every accepted state.
    pub(super) fn accelerations(&self) -> bool {
        self.body || self.weighted
    }
}

impl MetricSet {
    /// The metrics that a model with description `info` can give.
    pub fn available(info: &ModelInfo) -> Self {
        Metric::ALL.into_iter().filter(|&m| Plan::resolve(info, Self::EMPTY.with(m)).is_ok()).collect()
    }
}
