//! The models that the `mechgen` tool knows by name, behind an object-safe view of [`Model<f64>`].
//!
//! [`Model`] has an associated constant (`INFO`) and is generic over the scalar type, so it cannot be a
//! trait object. [`DynModel`] is its object-safe face for the `f64` lane: every
//! `M: Model<f64> + Clone + Default + 'static` implements it through a blanket impl, parameters are
//! addressed by name, and [`DynModel::simulate`] runs [`mechgen_runtime::simulate`] monomorphised for
//! the concrete model (so a run through the registry is exactly as fast as a direct call).
//!
//! Adding a shipped solver is one line in the table of [`models`]:
//!
//! ```text
//! register::<mechgen_generated::mcpherson_exact::Params>("McPherson quarter car, exact kinematics"),
//! ```
//!
//! ```
//! use mechgen::registry;
//!
//! let mut car = registry::find("quarter-car-linear").unwrap();
//! car.set_param("ks", 30000.0).unwrap();
//! assert_eq!(car.param("ks").unwrap(), 30000.0);
//! assert!(car.set_param("nope", 1.0).is_err());
//! assert!(registry::find("no-such-model").unwrap_err().to_string().contains("quarter-car-linear"));
//! ```

use core::cell::Cell;
use core::fmt;

use mechgen_generated::{mcpherson_exact, mcpherson_paper, mcpherson_variant};
use mechgen_runtime::road::Road;
use mechgen_runtime::testing::QuarterCar;
use mechgen_runtime::{Model, ModelInfo, SimError, SimOptions, Status, Trajectory};

/// How often (in evaluations of the accelerations) an observed run reports its time.
const OBSERVE_EVERY: u32 = 512;

/// The table of registered models, in the order `mechgen models` lists them.
const MODELS: &[ModelEntry] = &[
    register::<mcpherson_exact::Params<f64>>(
        "McPherson quarter car with exact planar kinematics (EQUATIONS.md section 11), full Euler-Lagrange",
    ),
    register::<mcpherson_variant::Params<f64>>(
        "McPherson, exact kinematics, a longer-arm what-if variant of Table I declared by hardpoints only",
    ),
    register::<mcpherson_paper::Params<f64>>(
        "McPherson quarter car as printed (Hurel et al. 2012), its 0/0 at zs = 0 cancelled exactly",
    ),
    register::<QuarterCar<f64>>("linear 2-DOF quarter car (Table II masses, springs and damper; no geometry)"),
];

/// An object-safe view of a [`Model<f64>`] with parameters addressed by name.
pub trait DynModel {
    /// What the slices mean: coordinates, inputs, outputs, parameters.
    fn info(&self) -> &'static ModelInfo;

    /// Accelerations of the generalized coordinates (see [`Model::accelerations`]).
    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status;

    /// The declared outputs (see [`Model::outputs`]).
    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status;

    /// Names of the dependent coordinates (see [`Model::dependent_names`]).
    fn dependent_names(&self) -> &'static [&'static str];

    /// The dependent coordinates at a state (see [`Model::dependents`]).
    fn dependents(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status;

    /// The value of the parameter called `name`.
    fn param(&self, name: &str) -> Result<f64, UnknownParameter>;

    /// Sets the parameter called `name` (derived parameter groupings follow).
    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter>;

    /// A boxed copy with the same parameter values.
    fn clone_box(&self) -> Box<dyn DynModel>;

    /// Runs [`mechgen_runtime::simulate`] on this model: `roads[i]` drives input `i`, `x0 = [q0, q0_dot]`.
    fn simulate(&self, roads: &[&dyn Road], x0: &[f64], options: &SimOptions) -> Result<Trajectory<f64>, SimError>;

    /// As [`simulate`](Self::simulate), calling `observer` with the current time every few hundred
    /// evaluations of the model (for progress reports; the numbers are unchanged).
    fn simulate_observed(
        &self,
        roads: &[&dyn Road],
        x0: &[f64],
        options: &SimOptions,
        observer: &dyn Fn(f64),
    ) -> Result<Trajectory<f64>, SimError>;
}

impl<M: Model<f64> + Clone + Default + 'static> DynModel for M {
    fn info(&self) -> &'static ModelInfo {
        M::INFO
    }

    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status {
        <M as Model<f64>>::accelerations(self, t, q, qd, u, ud, qdd)
    }

    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status {
        <M as Model<f64>>::outputs(self, t, q, qd, u, ud, out)
    }

    fn dependent_names(&self) -> &'static [&'static str] {
        <M as Model<f64>>::dependent_names(self)
    }

    fn dependents(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status {
        <M as Model<f64>>::dependents(self, t, q, qd, u, ud, out)
    }

    fn param(&self, name: &str) -> Result<f64, UnknownParameter> {
        let index = param_index(M::INFO, name)?;
        Ok(<M as Model<f64>>::param(self, index))
    }

    fn set_param(&mut self, name: &str, value: f64) -> Result<(), UnknownParameter> {
        let index = param_index(M::INFO, name)?;
        <M as Model<f64>>::set_param(self, index, value);
        Ok(())
    }

    fn clone_box(&self) -> Box<dyn DynModel> {
        Box::new(self.clone())
    }

    fn simulate(&self, roads: &[&dyn Road], x0: &[f64], options: &SimOptions) -> Result<Trajectory<f64>, SimError> {
        mechgen_runtime::simulate(self, roads, x0, options)
    }

    fn simulate_observed(
        &self,
        roads: &[&dyn Road],
        x0: &[f64],
        options: &SimOptions,
        observer: &dyn Fn(f64),
    ) -> Result<Trajectory<f64>, SimError> {
        let observed = Observed { model: self, observer, calls: Cell::new(0) };
        mechgen_runtime::simulate(&observed, roads, x0, options)
    }
}

impl Clone for Box<dyn DynModel> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

impl fmt::Debug for dyn DynModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "DynModel({})", self.info().name)
    }
}

fn param_index(info: &'static ModelInfo, name: &str) -> Result<usize, UnknownParameter> {
    info.param_index(name).ok_or_else(|| UnknownParameter { info, name: name.to_string() })
}

/// A model that reports its time to an observer: the wrapper is generic, so its `INFO` is the wrapped
/// model's and the run is the same as without it.
struct Observed<'a, M> {
    model: &'a M,
    observer: &'a dyn Fn(f64),
    calls: Cell<u32>,
}

impl<M: Model<f64>> Model<f64> for Observed<'_, M> {
    const INFO: &'static ModelInfo = M::INFO;

    fn accelerations(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], qdd: &mut [f64]) -> Status {
        let calls = self.calls.get().wrapping_add(1);
        self.calls.set(calls);
        if calls.is_multiple_of(OBSERVE_EVERY) {
            (self.observer)(t);
        }
        self.model.accelerations(t, q, qd, u, ud, qdd)
    }

    fn outputs(&self, t: f64, q: &[f64], qd: &[f64], u: &[f64], ud: &[f64], out: &mut [f64]) -> Status {
        self.model.outputs(t, q, qd, u, ud, out)
    }

    fn param(&self, index: usize) -> f64 {
        self.model.param(index)
    }

    fn set_param(&mut self, _index: usize, _value: f64) {
        // The wrapper only borrows the model; the driver never sets parameters.
    }
}

/// A registered model: its static description, a one-line summary and a constructor of its default
/// parameter set.
#[derive(Clone, Copy)]
pub struct ModelEntry {
    /// What the model's slices mean (its name is `info.name`).
    pub info: &'static ModelInfo,
    /// One-line description for `mechgen models`.
    pub description: &'static str,
    make: fn() -> Box<dyn DynModel>,
}

impl ModelEntry {
    /// The model's name (`quarter-car-linear`).
    pub fn name(&self) -> &'static str {
        self.info.name
    }

    /// A new instance with the declared default parameters.
    pub fn instantiate(&self) -> Box<dyn DynModel> {
        (self.make)()
    }
}

impl fmt::Debug for ModelEntry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ModelEntry").field("name", &self.info.name).field("description", &self.description).finish()
    }
}

fn make_default<M: Model<f64> + Clone + Default + 'static>() -> Box<dyn DynModel> {
    Box::new(M::default())
}

/// The registry entry of model type `M`, named by `M::INFO.name`.
pub const fn register<M: Model<f64> + Clone + Default + 'static>(description: &'static str) -> ModelEntry {
    ModelEntry { info: M::INFO, description, make: make_default::<M> }
}

/// Every registered model, in listing order.
pub fn models() -> Vec<ModelEntry> {
    MODELS.to_vec()
}

/// The registry entry called `name`.
pub fn entry(name: &str) -> Result<ModelEntry, UnknownModel> {
    MODELS
        .iter()
        .find(|m| m.name() == name)
        .copied()
        .ok_or_else(|| UnknownModel { name: name.to_string(), known: MODELS.iter().map(ModelEntry::name).collect() })
}

/// A new instance, with default parameters, of the model called `name`.
pub fn find(name: &str) -> Result<Box<dyn DynModel>, UnknownModel> {
    entry(name).map(|e| e.instantiate())
}

/// No registered model has the requested name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownModel {
    /// The name asked for.
    pub name: String,
    /// The registered names.
    pub known: Vec<&'static str>,
}

impl fmt::Display for UnknownModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown model `{}` (known models: {})", self.name, self.known.join(", "))
    }
}

impl std::error::Error for UnknownModel {}

/// A model has no parameter of the requested name.
#[derive(Clone, Debug, PartialEq)]
pub struct UnknownParameter {
    /// The model asked.
    pub info: &'static ModelInfo,
    /// The name asked for.
    pub name: String,
}

impl fmt::Display for UnknownParameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let known: Vec<&str> = self.info.parameters.iter().map(|p| p.name).collect();
        write!(f, "model `{}` has no parameter `{}` (parameters: {})", self.info.name, self.name, known.join(", "))
    }
}

impl std::error::Error for UnknownParameter {}

#[cfg(test)]
mod tests {
    use super::*;
    use mechgen_runtime::road::{self, Constant};
    use mechgen_runtime::{Method, integrate::Dopri5Options};

    #[test]
    fn names_are_unique_and_every_entry_builds_its_model() {
        let all = models();
        for (i, m) in all.iter().enumerate() {
            assert!(all[..i].iter().all(|o| o.name() != m.name()), "{} registered twice", m.name());
            let model = m.instantiate();
            assert_eq!(model.info(), m.info);
            for p in m.info.parameters {
                assert_eq!(model.param(p.name).unwrap(), p.default, "{} {}", m.name(), p.name);
            }
        }
    }

    #[test]
    fn parameters_are_set_by_name_and_unknown_names_are_errors() {
        let mut car = find("quarter-car-linear").unwrap();
        car.set_param("ct", 3100.0).unwrap();
        let copy = car.clone();
        assert_eq!(copy.param("ct").unwrap(), 3100.0);
        let e = car.param("kk").unwrap_err();
        assert_eq!(
            e.to_string(),
            "model `quarter-car-linear` has no parameter `kk` (parameters: ms, mu, ks, cs, kt, ct)"
        );
        let e = find("mcpherson").unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown model `mcpherson` (known models: mcpherson-exact, mcpherson-variant, mcpherson-paper, quarter-car-linear)"
        );
    }

    #[test]
    fn a_run_through_the_registry_is_the_direct_run_and_observing_it_changes_nothing() {
        let car = QuarterCar::<f64> { ks: 30000.0, ..QuarterCar::default() };
        let mut boxed = find("quarter-car-linear").unwrap();
        boxed.set_param("ks", 30000.0).unwrap();
        let paper = road::paper();
        let options = SimOptions {
            t0: 14.0,
            t_end: 17.0,
            method: Method::Dopri5(Dopri5Options::with_tolerances(1e-8, 1e-11)),
            output_interval: 0.01,
            ..SimOptions::default()
        };
        let direct = mechgen_runtime::simulate(&car, &[&paper], &[0.0; 4], &options).unwrap();
        let via = boxed.simulate(&[&paper], &[0.0; 4], &options).unwrap();
        let seen = Cell::new(0.0);
        let observed = boxed.simulate_observed(&[&paper], &[0.0; 4], &options, &|t| seen.set(t)).unwrap();
        assert_eq!(direct, via);
        assert_eq!(direct, observed);
        assert!(seen.get() > 14.0 && seen.get() <= 17.0, "last observed time {}", seen.get());
        let flat = Constant { height: 0.0 };
        assert!(boxed.simulate(&[&flat, &flat], &[0.0; 4], &options).is_err());
    }
}
