//! The Python extension module `mechgen._mechgen`: the registered models, their evaluation at many
//! states in SIMD lanes on every core, simulations, sweeps and Monte-Carlo studies with their shards
//! and merges. Everything runs the root crate's library code, the same functions the `mechgen`
//! commands run (`mechgen::cli::*::execute`, `montecarlo::study`, `merge::merge`), so a result and an
//! error message are the command's; the Python package `mechgen` (python/mechgen/) wraps this module
//! with keyword arguments and docs.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use mechgen::cli::{self, CliError};
use mechgen::codegen::Compiled;
use mechgen::registry::{self, ModelEntry};
use mechgen::rows::{self, Quantity};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

create_exception!(mechgen, MechgenError, PyValueError, "Bad input: the message is the one line `mechgen` prints.");
create_exception!(
    mechgen,
    NumericalError,
    MechgenError,
    "A simulation failed numerically (the command's exit status 1)."
);

/// The Python exception of a command's error.
fn py_err(e: CliError) -> PyErr {
    match e {
        CliError::Input(m) => MechgenError::new_err(m),
        CliError::Numerical(m) => NumericalError::new_err(m),
    }
}

fn input_err(message: impl std::fmt::Display) -> PyErr {
    MechgenError::new_err(message.to_string())
}

/// The names of the registered models, in the order `mechgen models` lists them.
#[pyfunction]
fn models() -> Vec<String> {
    registry::models().iter().map(|m| m.name().to_string()).collect()
}

/// The description of a registered model (one line).
#[pyfunction]
fn describe(name: &str) -> PyResult<String> {
    Ok(registry::entry(name).map_err(input_err)?.description.to_string())
}

/// A `.mech` declaration compiled for the interpreter.
struct Mech {
    /// The interpreter memoises inside its expression pool (not `Sync`): one evaluation at a time.
    compiled: Mutex<Compiled>,
    name: String,
    coordinates: Vec<String>,
    inputs: Vec<String>,
    outputs: Vec<String>,
    /// Keys of the interpreter's values: `acc:zs`, `out:beta`.
    acc_keys: Vec<String>,
    out_keys: Vec<String>,
}

/// Where a model's numbers come from.
#[derive(Clone)]
enum Backend {
    /// A registered (compiled-in) model.
    Registry(ModelEntry),
    /// A declaration evaluated by the interpreter.
    Mech(Arc<Mech>),
}

/// A model and its parameter values.
#[pyclass(module = "mechgen._mechgen", name = "Model")]
#[derive(Clone)]
struct Model {
    backend: Backend,
    values: Vec<f64>,
}

/// One parameter: name, unit, default, current value, range.
struct ParamInfo {
    name: String,
    unit: String,
    default: f64,
    lo: f64,
    hi: f64,
}

impl Model {
    fn params(&self) -> Vec<ParamInfo> {
        match &self.backend {
            Backend::Registry(e) => e
                .info
                .parameters
                .iter()
                .map(|p| ParamInfo {
                    name: p.name.into(),
                    unit: p.unit.into(),
                    default: p.default,
                    lo: p.range.lo,
                    hi: p.range.hi,
                })
                .collect(),
            Backend::Mech(m) => m
                .lock()
                .mechanism
                .params
                .iter()
                .map(|p| ParamInfo {
                    name: p.name.clone(),
                    unit: p.unit.clone(),
                    default: p.default,
                    lo: p.range.lo,
                    hi: p.range.hi,
                })
                .collect(),
        }
    }

    fn names(&self) -> (String, Vec<String>, Vec<String>, Vec<String>) {
        match &self.backend {
            Backend::Registry(e) => {
                let strings = |s: &[&str]| s.iter().map(|x| x.to_string()).collect();
                (e.info.name.into(), strings(e.info.coordinates), strings(e.info.inputs), strings(e.info.outputs))
            }
            Backend::Mech(m) => (m.name.clone(), m.coordinates.clone(), m.inputs.clone(), m.outputs.clone()),
        }
    }

    /// The registered model, for what only compiled models do.
    fn entry(&self, what: &str) -> PyResult<ModelEntry> {
        match &self.backend {
            Backend::Registry(e) => Ok(*e),
            Backend::Mech(m) => Err(input_err(format!(
                "model `{}` comes from a .mech file through the interpreter, which evaluates states only; {what} \
                 needs a compiled model (see `mechgen generate`)",
                m.name
            ))),
        }
    }

    /// `--param name=value` for every parameter that is not at its default.
    fn param_args(&self) -> Vec<String> {
        self.params()
            .iter()
            .zip(&self.values)
            .filter(|(p, v)| p.default.to_bits() != v.to_bits())
            .map(|(p, v)| format!("{}={v:?}", p.name))
            .collect()
    }

    /// Evaluates `quantity` at the rows of `states`, without the GIL.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        states: PyReadonlyArray2<'py, f64>,
        quantity: Quantity,
        threads: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (_, coordinates, inputs, outputs) = self.names();
        let width = 2 * (coordinates.len() + inputs.len());
        let shape = states.shape();
        if shape[1] != width {
            return Err(input_err(format!(
                "states of model `{}` are rows [q, q_dot, u, u_dot] of {width} columns ({}); got {} columns",
                self.names().0,
                state_columns(&coordinates, &inputs).join(", "),
                shape[1]
            )));
        }
        let rows = shape[0];
        let cols = match quantity {
            Quantity::Accelerations => coordinates.len(),
            Quantity::Outputs => outputs.len(),
        };
        let view = states.as_array();
        let owned;
        let data: &[f64] = match view.as_slice() {
            Some(s) => s,
            None => {
                owned = view.as_standard_layout().into_owned();
                owned.as_slice().unwrap_or_default()
            }
        };
        let mut out = vec![0.0; rows * cols];
        let (backend, values) = (&self.backend, &self.values);
        py.detach(|| match backend {
            Backend::Registry(e) => {
                e.evaluate_rows(values, data, quantity, &mut out, threads).map_err(|e| e.to_string())
            }
            Backend::Mech(m) => {
                interpret_rows(m, values, data, width, quantity, &mut out);
                Ok(())
            }
        })
        .map_err(input_err)?;
        let array = Array2::from_shape_vec((rows, cols), out).map_err(input_err)?;
        Ok(array.into_pyarray(py))
    }
}

/// The columns of a state row: `q`, `q_dot`, `u`, `u_dot`.
fn state_columns(coordinates: &[String], inputs: &[String]) -> Vec<String> {
    let mut c: Vec<String> = coordinates.to_vec();
    c.extend(coordinates.iter().map(|q| format!("{q}_dot")));
    c.extend(inputs.iter().cloned());
    c.extend(inputs.iter().map(|u| format!("{u}_dot")));
    c
}

impl Mech {
    fn lock(&self) -> std::sync::MutexGuard<'_, Compiled> {
        self.compiled.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The interpreter at every row, one after the other (NaN rows where the declaration's checks fail).
fn interpret_rows(m: &Mech, values: &[f64], states: &[f64], width: usize, quantity: Quantity, out: &mut [f64]) {
    let keys = match quantity {
        Quantity::Accelerations => &m.acc_keys,
        Quantity::Outputs => &m.out_keys,
    };
    let cols = keys.len();
    if cols == 0 {
        return;
    }
    let (n, k) = (m.coordinates.len(), m.inputs.len());
    let compiled = m.lock();
    let groupings = compiled.groupings_of(values);
    for (s, o) in states.chunks(width).zip(out.chunks_mut(cols)) {
        let (q, rest) = s.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let (u, ud) = rest.split_at(k);
        let vals = compiled.eval(values, &groupings, 0.0, q, qd, u, ud);
        let checks = compiled.checks(&vals, &[mechgen::codegen::ACC, mechgen::codegen::OUT]);
        let failed = checks.singular || checks.non_finite || checks.out_of_domain;
        for (slot, key) in o.iter_mut().zip(keys) {
            *slot = if failed { f64::NAN } else { vals.iter().find(|(n, _)| n == key).map_or(f64::NAN, |v| v.1) };
        }
    }
}

#[pymethods]
impl Model {
    /// A registered model by name (see `mechgen.models()`), with its default parameters.
    #[new]
    fn new(name: &str) -> PyResult<Self> {
        let entry = registry::entry(name).map_err(input_err)?;
        let values = entry.info.parameters.iter().map(|p| p.default).collect();
        Ok(Self { backend: Backend::Registry(entry), values })
    }

    /// A user's `.mech` declaration, compiled at run time for the interpreter.
    #[staticmethod]
    fn from_mech(path: PathBuf) -> PyResult<Self> {
        let text = cli::generate::read_mech(&path).map_err(py_err)?;
        let compiled = mechgen::codegen::compile_file(&text, &path.display().to_string())
            .map_err(|e| py_err(cli::generate::mech_error(e)))?;
        let mech = &compiled.mechanism;
        let name = |s| mech.pool.symbol(s).name.clone();
        let coordinates: Vec<String> = mech.coords.iter().map(|&s| name(s)).collect();
        let inputs: Vec<String> = mech.inputs.iter().map(|&s| name(s)).collect();
        let outputs: Vec<String> = compiled.derivation.outputs.iter().map(|(o, _)| o.clone()).collect();
        let acc_keys = coordinates.iter().map(|c| format!("acc:{c}")).collect();
        let out_keys = outputs.iter().map(|o| format!("out:{o}")).collect();
        let values = mech.params.iter().map(|p| p.default).collect();
        let display = if mech.display_name.is_empty() { mech.name.clone() } else { mech.display_name.clone() };
        let m =
            Mech { name: display, coordinates, inputs, outputs, acc_keys, out_keys, compiled: Mutex::new(compiled) };
        Ok(Self { backend: Backend::Mech(Arc::new(m)), values })
    }

    /// The model's name.
    #[getter]
    fn name(&self) -> String {
        self.names().0
    }

    /// True for a model read from a `.mech` file (evaluated by the interpreter).
    #[getter]
    fn interpreted(&self) -> bool {
        matches!(self.backend, Backend::Mech(_))
    }

    /// Generalized coordinates.
    #[getter]
    fn coordinates(&self) -> Vec<String> {
        self.names().1
    }

    /// Inputs (roads).
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.names().2
    }

    /// Declared outputs.
    #[getter]
    fn output_names(&self) -> Vec<String> {
        self.names().3
    }

    /// The columns of a row of states: `[q, q_dot, u, u_dot]`.
    #[getter]
    fn state_columns(&self) -> Vec<String> {
        let (_, c, i, _) = self.names();
        state_columns(&c, &i)
    }

    /// Parameters: a list of dicts with `name`, `unit`, `default`, `value`, `min`, `max`.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.params()
            .iter()
            .zip(&self.values)
            .map(|(p, v)| {
                let d = PyDict::new(py);
                d.set_item("name", &p.name)?;
                d.set_item("unit", &p.unit)?;
                d.set_item("default", p.default)?;
                d.set_item("value", v)?;
                d.set_item("min", p.lo)?;
                d.set_item("max", p.hi)?;
                Ok(d)
            })
            .collect()
    }

    /// The value of parameter `name`.
    fn get(&self, name: &str) -> PyResult<f64> {
        let params = self.params();
        let i = params.iter().position(|p| p.name == name).ok_or_else(|| self.unknown(name, &params))?;
        Ok(self.values[i])
    }

    /// Sets parameters by name; a value outside a parameter's range, or not finite, is refused.
    #[pyo3(signature = (**values))]
    fn set(&mut self, values: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let Some(values) = values else { return Ok(()) };
        let params = self.params();
        let mut next = self.values.clone();
        for (k, v) in values.iter() {
            let name: String = k.extract()?;
            let value: f64 = v.extract()?;
            let i = params.iter().position(|p| p.name == name).ok_or_else(|| self.unknown(&name, &params))?;
            match &self.backend {
                Backend::Registry(e) => {
                    e.info.parameters[i].check(value).map_err(|e| input_err(format!("parameter `{name}`: {e}")))?;
                }
                Backend::Mech(m) => {
                    let compiled = m.lock();
                    let p = &compiled.mechanism.params[i];
                    if !(value.is_finite() && p.range.contains(value)) {
                        return Err(input_err(format!(
                            "parameter `{name}` = {value} is outside its range {}",
                            p.range
                        )));
                    }
                }
            }
            next[i] = value;
        }
        self.values = next;
        Ok(())
    }

    /// Accelerations at every row of `states`.
    #[pyo3(signature = (states, threads = 0))]
    fn accelerations<'py>(
        &self,
        py: Python<'py>,
        states: PyReadonlyArray2<'py, f64>,
        threads: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.evaluate(py, states, Quantity::Accelerations, threads)
    }

    /// Declared outputs at every row of `states`.
    #[pyo3(signature = (states, threads = 0))]
    fn outputs<'py>(
        &self,
        py: Python<'py>,
        states: PyReadonlyArray2<'py, f64>,
        threads: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.evaluate(py, states, Quantity::Outputs, threads)
    }

    /// `mechgen simulate`: returns the columns of the run; writes `csv`, `plot`, `summary` when given.
    #[pyo3(signature = (roads, t0, t_end, dt, integrator, rtol, atol, output_interval, csv, plot, summary))]
    #[allow(clippy::too_many_arguments)]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        roads: Vec<String>,
        t0: f64,
        t_end: Option<f64>,
        dt: Option<f64>,
        integrator: Option<String>,
        rtol: Option<f64>,
        atol: Option<f64>,
        output_interval: f64,
        csv: Option<PathBuf>,
        plot: Option<PathBuf>,
        summary: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let entry = self.entry("simulate")?;
        let integrator = match integrator.as_deref() {
            None => None,
            Some("rk4") => Some(cli::simulate::Integrator::Rk4),
            Some("dopri5") => Some(cli::simulate::Integrator::Dopri5),
            Some("euler") => Some(cli::simulate::Integrator::Euler),
            Some(other) => return Err(input_err(format!("unknown integrator `{other}` (known: rk4, dopri5, euler)"))),
        };
        let dir = tempfile::tempdir().map_err(input_err)?;
        let output = csv.unwrap_or_else(|| dir.path().join("run.csv"));
        let args = cli::simulate::Args {
            source: cli::source::ModelSource { model: Some(entry.name().to_string()), mech: None },
            initial: Vec::new(),
            roads,
            t0,
            t_end,
            dt,
            rtol,
            atol,
            integrator,
            params: self.param_args(),
            output_interval,
            output: output.clone(),
            plot,
            summary,
        };
        py.detach(|| cli::simulate::execute(&args)).map_err(py_err)?;
        columns(py, &output)
    }

    /// `mechgen sweep`: returns the columns; writes `csv` and `plot` when given.
    #[pyo3(signature = (zu, n, csv, plot))]
    fn sweep<'py>(
        &self,
        py: Python<'py>,
        zu: (f64, f64),
        n: usize,
        csv: Option<PathBuf>,
        plot: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let entry = self.entry("sweep")?;
        let dir = tempfile::tempdir().map_err(input_err)?;
        let output = csv.unwrap_or_else(|| dir.path().join("sweep.csv"));
        let args = cli::sweep::Args {
            source: cli::source::ModelSource { model: Some(entry.name().to_string()), mech: None },
            zu: format!("{:?}:{:?}", zu.0, zu.1),
            n,
            params: self.param_args(),
            output: output.clone(),
            plot,
        };
        py.detach(|| cli::sweep::execute(&args)).map_err(py_err)?;
        columns(py, &output)
    }

    /// The `--param` settings of this model's values that are not its defaults.
    #[getter]
    fn param_settings(&self) -> Vec<String> {
        self.param_args()
    }

    fn __repr__(&self) -> String {
        let settings = self.param_args();
        if settings.is_empty() {
            format!("Model({:?})", self.name())
        } else {
            format!("Model({:?}; {})", self.name(), settings.join(", "))
        }
    }
}

impl Model {
    fn unknown(&self, name: &str, params: &[ParamInfo]) -> PyErr {
        let known: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
        input_err(format!("model `{}` has no parameter `{name}` (parameters: {})", self.name(), known.join(", ")))
    }
}

/// The columns of a CSV file that a command wrote (`name [unit]` headers, exact numbers) as a dict of
/// float64 arrays keyed by name.
fn columns<'py>(py: Python<'py>, path: &Path) -> PyResult<Bound<'py, PyDict>> {
    let text = std::fs::read_to_string(path).map_err(|e| input_err(format!("cannot read {}: {e}", path.display())))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(|h| h.split(" [").next().unwrap_or(h).trim().to_string())
        .collect();
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for line in lines.filter(|l| !l.is_empty()) {
        for (col, cell) in data.iter_mut().zip(line.split(',')) {
            col.push(cell.parse().unwrap_or(f64::NAN));
        }
    }
    let d = PyDict::new(py);
    for (name, col) in header.into_iter().zip(data) {
        d.set_item(name, PyArray1::from_vec(py, col))?;
    }
    Ok(d)
}

/// `mechgen montecarlo`: runs the study (or shard `shard = (i, n)`) and writes `output` (summary or
/// part), `csv` and `plot`. Returns the text of `output` and the message of the samples' failures.
#[pyfunction]
#[pyo3(signature = (model, samples, seed, vary, params, road, speed, t_end, dt, warmup, metrics, threads, lanes, output, csv, plot, shard))]
#[allow(clippy::too_many_arguments)]
fn montecarlo(
    py: Python<'_>,
    model: String,
    samples: usize,
    seed: u64,
    vary: Vec<String>,
    params: Vec<String>,
    road: String,
    speed: Option<f64>,
    t_end: f64,
    dt: f64,
    warmup: f64,
    metrics: Vec<String>,
    threads: usize,
    lanes: usize,
    output: Option<PathBuf>,
    csv: Option<PathBuf>,
    plot: Option<PathBuf>,
    shard: Option<(usize, usize)>,
) -> PyResult<(String, Option<String>)> {
    let shard = match shard {
        None => None,
        Some((index, count)) => {
            let spec = format!("{index}/{count}");
            Some(spec.parse::<cli::shards::Shard>().map_err(|e| input_err(format!("shard: {e}")))?)
        }
    };
    let dir = tempfile::tempdir().map_err(input_err)?;
    let output = output.unwrap_or_else(|| dir.path().join("study.json"));
    let args = cli::montecarlo::Args {
        source: cli::source::ModelSource { model: Some(model), mech: None },
        initial: Vec::new(),
        samples,
        seed,
        vary,
        params,
        road,
        speed,
        t_end,
        dt,
        warmup,
        metrics,
        threads,
        lanes,
        simd: "auto".to_string(),
        output: output.clone(),
        csv,
        plot,
        shard,
    };
    let done = py.detach(|| cli::montecarlo::study(&args)).map_err(py_err)?;
    let text =
        std::fs::read_to_string(&output).map_err(|e| input_err(format!("cannot read {}: {e}", output.display())))?;
    Ok((text, done.failed.map(|e| e.to_string())))
}

/// `mechgen merge`: merges the part files and writes `output`, `csv` and `plot`. Returns the summary's
/// text and the message of the samples' failures.
#[pyfunction]
#[pyo3(signature = (parts, output, csv, plot))]
fn merge(
    py: Python<'_>,
    parts: Vec<PathBuf>,
    output: Option<PathBuf>,
    csv: Option<PathBuf>,
    plot: Option<PathBuf>,
) -> PyResult<(String, Option<String>)> {
    let dir = tempfile::tempdir().map_err(input_err)?;
    let output = output.unwrap_or_else(|| dir.path().join("summary.json"));
    let args = cli::merge::Args { parts, output: output.clone(), csv, plot };
    let done = py.detach(|| cli::merge::merge(&args)).map_err(py_err)?;
    let text =
        std::fs::read_to_string(&output).map_err(|e| input_err(format!("cannot read {}: {e}", output.display())))?;
    Ok((text, done.failed.map(|e| e.to_string())))
}

/// The Rust side of the `accelerations` benchmark: the seconds of the fastest of `repeats` calls of the
/// registry's row evaluation (allocating its result, as `Model.accelerations` does) on a Rust copy of
/// `states`, timed in Rust.
#[pyfunction]
#[pyo3(signature = (model, states, repeats, threads = 0))]
fn _rust_rows_seconds(
    py: Python<'_>,
    model: &Model,
    states: PyReadonlyArray2<'_, f64>,
    repeats: usize,
    threads: usize,
) -> PyResult<f64> {
    let entry = model.entry("the benchmark")?;
    let data: Vec<f64> = states.as_array().iter().copied().collect();
    let values = model.values.clone();
    let cols = entry.info.coordinates.len();
    let rows = data.len() / rows::width(entry.info).max(1);
    py.detach(|| {
        let mut best = f64::INFINITY;
        for _ in 0..repeats.max(1) {
            let started = Instant::now();
            let mut out = vec![0.0; rows * cols];
            entry
                .evaluate_rows(&values, &data, Quantity::Accelerations, &mut out, threads)
                .map_err(|e| e.to_string())?;
            std::hint::black_box(&out);
            best = best.min(started.elapsed().as_secs_f64());
        }
        Ok(best)
    })
    .map_err(|e: String| input_err(e))
}

/// The module.
#[pymodule]
fn _mechgen(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("MechgenError", m.py().get_type::<MechgenError>())?;
    m.add("NumericalError", m.py().get_type::<NumericalError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Model>()?;
    m.add_function(wrap_pyfunction!(models, m)?)?;
    m.add_function(wrap_pyfunction!(describe, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_function(wrap_pyfunction!(_rust_rows_seconds, m)?)?;
    Ok(())
}
