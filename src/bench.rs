//! What `mechgen bench` measures: a registered model's cost per right-hand side and per RK4 step, and
//! the throughput of a stated batch job, all in one run of the binary so that their ratios compare
//! figures of the same machine state.
//!
//! Two jobs are defined here and named in every report:
//!
//! * **step** (the default): 1024 samples × 10 s at dt = 1 ms (RK4); each of the model's parameters
//!   `ms`, `mu`, `ks`, `bs` (or `cs`), `kt`, `ktl`, `bt` (or `ct`) that it has drawn uniformly within
//!   ±10 % of its default; every sample on the same road, a 50 mm Adams step up at t = 1 s and down at
//!   t = 6 s with 10 ms ramps; the one metric `suspension_travel_max`.
//! * **iso**: 1024 samples × 10 s at dt = 1 ms; no parameter varied; each sample on its own ISO 8608
//!   class C realisation at 20 m/s; every metric the model supports.
//!
//! The seed is 1 for both. A job's road, metrics, samples and duration can be replaced (`--road`,
//! `--metrics`, `--samples`, `--t-end`); the report then says so in its description.

use std::hint::black_box;
use std::time::{Duration, Instant};

use mechgen_runtime::batch::kernel::{Avx2Calls, Inlined, Kernel, Plain};
use mechgen_runtime::batch::{
    self, BatchError, BatchOptions, Distribution, Iso8608Roads, Metric, MetricSet, SameRoad, SimdPath, StudyRoads,
    Variation,
};
use mechgen_runtime::road::{self, BoxedRoad, Iso8608, Iso8608Class, Iso8608Options, Road};
use mechgen_runtime::{MAX_INPUTS, MAX_STEP_COORDINATES, Model, ModelInfo, Rk4Stages, Scalar};
use wide::{f64x4, f64x8};

use crate::registry::{Family, LANE_WIDTHS, Study, run_study};

/// The road of the step job: a 50 mm step up at 1 s and down at 6 s, 10 ms ramps.
pub const STEP_JOB_ROAD: &str = "step:t0=1,t1=1.01,h=0.05+step:t0=6,t1=6.01,h=-0.05";

/// The parameters the step job varies (the first name a model has of each pair).
pub const STEP_JOB_VARIED: [&[&str]; 7] = [&["ms"], &["mu"], &["ks"], &["bs", "cs"], &["kt"], &["ktl"], &["bt", "ct"]];

/// A batch job: what every sample runs.
pub struct BenchJob {
    /// `step`, `iso`, or either with changes.
    pub name: String,
    /// One line saying what the job is.
    pub description: String,
    /// Each sample's roads.
    pub roads: StudyRoads,
    /// The road of one sample, for the scalar step with road evaluation.
    pub road: BoxedRoad,
    /// The metrics computed per sample.
    pub metrics: MetricSet,
    /// The varied parameters.
    pub variations: Vec<Variation>,
    /// The study seed.
    pub seed: u64,
    /// Samples.
    pub samples: usize,
    /// Simulated time per sample (s).
    pub t_end: f64,
    /// RK4 step (s).
    pub dt: f64,
}

impl std::fmt::Debug for BenchJob {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BenchJob").field("name", &self.name).field("description", &self.description).finish()
    }
}

impl BenchJob {
    /// The step job for a model (see the module docs).
    pub fn step(info: &'static ModelInfo) -> Result<BenchJob, String> {
        let mut variations = Vec::new();
        let mut varied = Vec::new();
        for names in STEP_JOB_VARIED {
            if let Some((index, p)) =
                names.iter().find_map(|n| info.parameters.iter().enumerate().find(|(_, p)| p.name == *n))
            {
                let (lo, hi) = (0.9 * p.default, 1.1 * p.default);
                let (lo, hi) = (lo.min(hi), lo.max(hi));
                variations.push(Variation { param: index, distribution: Distribution::Uniform { lo, hi } });
                varied.push(p.name);
            }
        }
        let spec_road = || road::parse(STEP_JOB_ROAD).map_err(|e| e.to_string());
        let metrics = MetricSet::EMPTY.with(Metric::SuspensionTravelMax);
        Ok(BenchJob {
            name: "step".into(),
            description: format!(
                "1024 samples x 10 s at dt = 1 ms (RK4); {} uniform within +-10 %; road {STEP_JOB_ROAD}; metric suspension_travel_max; seed 1",
                if varied.is_empty() { "no parameter".to_string() } else { varied.join(", ") }
            ),
            roads: StudyRoads::Same(SameRoad(spec_road()?)),
            road: spec_road()?,
            metrics,
            variations,
            seed: 1,
            samples: 1024,
            t_end: 10.0,
            dt: 1e-3,
        })
    }

    /// The ISO job for a model (see the module docs).
    pub fn iso(info: &'static ModelInfo) -> Result<BenchJob, String> {
        let roads = Iso8608Roads { options: Iso8608Options::new(Iso8608Class::C, 20.0), seed: 1 };
        let first = Iso8608::new(roads.options_of(0, 0)).map_err(|e| e.to_string())?;
        Ok(BenchJob {
            name: "iso".into(),
            description: "1024 samples x 10 s at dt = 1 ms (RK4); no parameter varied; each sample its own ISO 8608 class C road at 20 m/s; every metric the model supports; seed 1".into(),
            roads: StudyRoads::Iso8608(roads),
            road: Box::new(first),
            metrics: MetricSet::available(info),
            variations: Vec::new(),
            seed: 1,
            samples: 1024,
            t_end: 10.0,
            dt: 1e-3,
        })
    }
}

/// How `mechgen bench` runs.
#[derive(Debug)]
pub struct BenchOptions {
    /// The batch job.
    pub job: BenchJob,
    /// Lanes per SIMD vector of the batches; `None` probes 1, 4 and 8 on one thread and takes the
    /// widest within 3 % of the fastest.
    pub lanes: Option<usize>,
    /// Threads of the all-core batch (0: every core).
    pub threads: usize,
    /// The instruction set of the batches and of the lane step (`None`: the widest the CPU has).
    pub simd: Option<SimdPath>,
    /// A small version of every measurement (for tests: well under a second; the figures mean little).
    pub quick: bool,
}

/// What `mechgen bench` measures.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// ns per [`Model::accelerations`] call on `f64` over 4096 fixed states (minimum over passes).
    pub rhs_ns: f64,
    /// ns per call of the emitted `rhs` on arrays over the same states (`None` for a hand-written
    /// model).
    pub rhs_bare_ns: Option<f64>,
    /// ns per fused [`Model::step_rk4`] of one `f64` sample, the inputs given (read from a table made
    /// before the clock starts).
    pub rk4_step_ns: f64,
    /// The same with the job's road evaluated at `t + dt/2` and `t + dt` in the loop.
    pub rk4_step_road_ns: f64,
    /// ns per fused step of one vector at the batches' lane width (one sample per lane, inputs given):
    /// the model's share of a batch step, against which the engine's overhead is measured.
    pub rk4_step_lanes_ns: f64,
    /// Sample-steps per second of the job on one thread (the best of three runs).
    pub batch_sample_steps_per_s_1t: f64,
    /// Sample-steps per second of the job on every thread (the best of three runs).
    pub batch_sample_steps_per_s: f64,
    /// The lane width the batches ran in.
    pub lanes: usize,
    /// Threads of the all-core batch.
    pub threads: usize,
    /// The instruction set the batches and the lane step ran on.
    pub simd: SimdPath,
    /// Sample-steps per second of the lane probe for each of [`LANE_WIDTHS`] (one thread, 64 samples
    /// of 2 s of the job), when the lanes were probed.
    pub probe: Option<[f64; 3]>,
    /// The job's name and description.
    pub job: (String, String),
    /// Samples and steps per sample of the measured batches.
    pub batch: (usize, u64),
}

impl BenchReport {
    /// The engine's overhead on one thread: batch time per sample-step over the fused step's time per
    /// sample at the same lane width, minus 1.
    pub fn engine_overhead(&self) -> f64 {
        (1e9 / self.batch_sample_steps_per_s_1t) / (self.rk4_step_lanes_ns / self.lanes as f64) - 1.0
    }
}

/// Deterministic states for the rhs benchmark: `n` coordinates in ±0.08 m with |q| >= 1 mm (where the
/// printed paper formulas are defined), velocities in ±1 m/s, road heights in ±0.05 m and road
/// velocities in ±1 m/s, from a SplitMix64 stream. Each state is `[q, qd, u, ud]`.
pub fn bench_states(n: usize, m: usize, count: usize) -> Vec<f64> {
    let mut rng = batch::SampleRng::new(0x5eed, 0, 0);
    let mut out = Vec::with_capacity(count * 2 * (n + m));
    for _ in 0..count {
        for _ in 0..n {
            let magnitude = 0.001 + 0.079 * rng.uniform();
            out.push(if rng.uniform() < 0.5 { -magnitude } else { magnitude });
        }
        out.extend((0..n).map(|_| 2.0 * rng.uniform() - 1.0));
        out.extend((0..m).map(|_| 0.1 * rng.uniform() - 0.05));
        out.extend((0..m).map(|_| 2.0 * rng.uniform() - 1.0));
    }
    out
}

/// Repeats `pass` (which does `per_pass` operations) until `budget` has elapsed (and at least
/// `min_passes` times), and returns the minimum time per operation in ns: the least disturbed pass on
/// a shared machine.
pub(crate) fn min_ns_per_op(per_pass: usize, budget: Duration, min_passes: usize, mut pass: impl FnMut()) -> f64 {
    let started = Instant::now();
    let mut best = f64::INFINITY;
    let mut passes = 0;
    while passes < min_passes || started.elapsed() < budget {
        let t = Instant::now();
        pass();
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / per_pass.max(1) as f64);
        passes += 1;
    }
    best
}

/// ns per RK4 step of one `S` (one sample per lane) over `steps` steps from rest, every lane on the
/// same road: its values read from a table made before the clock starts when `given`, evaluated in the
/// loop otherwise. The loop runs in the copy compiled for `simd` (which the CPU must have), as a
/// batch's time loop does.
#[allow(clippy::too_many_arguments)]
fn step_ns<S: Scalar, M: Model<S>>(
    model: &M,
    m: usize,
    steps: usize,
    dt: f64,
    budget: Duration,
    road: &dyn Road,
    given: bool,
    simd: SimdPath,
) -> f64 {
    let table: Vec<(S, S)> = if given {
        (0..=2 * steps).map(|k| road.eval(k as f64 * 0.5 * dt)).map(|(z, dz)| (S::splat(z), S::splat(dz))).collect()
    } else {
        Vec::new()
    };
    let pass = StepPass { model, m, steps, dt, road, table: if given { Some(&table[..]) } else { None } };
    min_ns_per_op(steps, budget, 3, || {
        black_box(pass.run_on(simd));
    })
}

/// One timed pass of [`step_ns`].
struct StepPass<'a, S, M> {
    model: &'a M,
    m: usize,
    steps: usize,
    dt: f64,
    road: &'a dyn Road,
    table: Option<&'a [(S, S)]>,
}

impl<S: Scalar, M: Model<S>> StepPass<'_, S, M> {
    /// [`run`](Self::run) in the copy compiled for `simd`.
    #[allow(unsafe_code)]
    fn run_on(&self, simd: SimdPath) -> bool {
        match simd {
            // SAFETY: the CPU has AVX2 (`SimdPath::is_available`, the guard).
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 if simd.is_available() => unsafe { self.run_avx2() },
            // SAFETY: the CPU has AVX-512F (`SimdPath::is_available`, the guard).
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 if simd.is_available() => unsafe { self.run_avx512() },
            // `bench_model` refuses a path the CPU lacks; the portable copy runs everywhere.
            _ => self.run(Plain),
        }
    }

    /// The AVX2 copy; a lane type that widens has the model compiled for AVX2, as in a batch.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_avx2(&self) -> bool {
        self.run_wide()
    }

    /// The AVX-512F copy, as [`run_avx2`](Self::run_avx2).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn run_avx512(&self) -> bool {
        self.run_wide()
    }

    /// The kernel choice of the wide copies, as a batch's (`Job::chunk_wide` in the runtime).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn run_wide(&self) -> bool {
        match Avx2Calls::detect() {
            _ if S::WIDENS && M::INLINE_STEP => self.run(Inlined),
            Some(calls) if S::WIDENS && M::STEP_BY_STAGES => self.run(calls),
            _ => self.run(Plain),
        }
    }

    /// The steps from rest; whether every status was OK. `kernel` calls the model as a batch's
    /// time loop on the same path does.
    #[inline(always)]
    fn run<K: Kernel>(&self, kernel: K) -> bool {
        let (m, steps, dt) = (self.m, self.steps, self.dt);
        let n = self.model.info().coordinates.len();
        let zero = S::splat(0.0);
        let mut q = [zero; MAX_STEP_COORDINATES];
        let mut qd = [zero; MAX_STEP_COORDINATES];
        let mut u = [[zero; MAX_INPUTS]; 3];
        let mut ud = [[zero; MAX_INPUTS]; 3];
        let model = black_box(self.model);
        let table = black_box(self.table);
        // Every input sees the road (the shipped models have one); the end inputs of a step are the
        // start inputs of the next, as in a batch.
        let set = |u: &mut [S], ud: &mut [S], (z, dz): (S, S)| {
            u[..m].fill(z);
            ud[..m].fill(dz);
        };
        let at = |k: usize| match table {
            Some(table) => table[k],
            None => {
                let (z, dz) = self.road.eval(k as f64 * 0.5 * dt);
                (S::splat(z), S::splat(dz))
            }
        };
        set(&mut u[2], &mut ud[2], at(0));
        let mut ok = true;
        let mut stages = Rk4Stages::new();
        for k in 0..steps {
            let t = S::splat(k as f64 * dt);
            (u[0], ud[0]) = (u[2], ud[2]);
            set(&mut u[1], &mut ud[1], at(2 * k + 1));
            set(&mut u[2], &mut ud[2], at(2 * k + 2));
            let (u, ud) = ([&u[0][..m], &u[1][..m], &u[2][..m]], [&ud[0][..m], &ud[1][..m], &ud[2][..m]]);
            let status = kernel.step_rk4(model, &mut stages, t, S::splat(dt), &mut q[..n], &mut qd[..n], u, ud, None);
            ok &= status.is_ok();
        }
        black_box((q, qd));
        ok
    }
}

/// ns per fused RK4 step of one vector of `lanes` samples (inputs given), in the family's model at
/// that width and in the scalar type a batch on `simd` uses.
fn lane_step_ns<F: Family>(
    lanes: usize,
    simd: SimdPath,
    (m, steps, dt): (usize, usize, f64),
    budget: Duration,
    road: &dyn Road,
) -> f64 {
    // The lane types the registry's studies run in (`registry::run_study_from`).
    let portable = simd == SimdPath::Portable;
    match lanes {
        4 if portable => step_ns(&F::At::<f64x4>::default(), m, steps, dt, budget, road, true, simd),
        4 => step_ns(&F::At::<F::Avx4>::default(), m, steps, dt, budget, road, true, simd),
        8 if portable => step_ns(&F::At::<f64x8>::default(), m, steps, dt, budget, road, true, simd),
        8 => step_ns(&F::At::<F::Avx8>::default(), m, steps, dt, budget, road, true, simd),
        _ => step_ns(&F::At::<f64>::default(), m, steps, dt, budget, road, true, simd),
    }
}

/// ns per `Model::accelerations` over slices of the flat `states` (`[q, qd, u, ud]` each).
pub(crate) fn rhs_ns_on_slices<M: Model<f64>>(
    model: &M,
    states: &[f64],
    (n, m): (usize, usize),
    budget: Duration,
) -> f64 {
    min_ns_per_op(states.len() / (2 * (n + m)), budget, 3, || {
        let mut qdd = [0.0; MAX_STEP_COORDINATES];
        let mut acc = 0.0;
        let model = black_box(model);
        for s in black_box(states).chunks_exact(2 * (n + m)) {
            let (q, rest) = s.split_at(n);
            let (qd, rest) = rest.split_at(n);
            let (u, ud) = rest.split_at(m);
            let status = model.accelerations(0.0, q, qd, u, ud, &mut qdd[..n]);
            acc += qdd[0] + f64::from(status.is_ok());
        }
        black_box(acc);
    })
}

/// Runs of each batch figure, of which the fastest is reported.
const BATCH_RUNS: usize = 3;

/// Measures model family `F` on `options`' job.
pub(crate) fn bench_model<F: Family>(options: &BenchOptions) -> Result<BenchReport, BatchError> {
    let (quick, job) = (options.quick, &options.job);
    let model = F::default();
    let info = model.info();
    let (n, m) = (info.coordinates.len(), info.inputs.len());
    if n > MAX_STEP_COORDINATES || m > MAX_INPUTS {
        return Err(BatchError::TooManyCoordinates { coordinates: n });
    }

    // rhs: Model::accelerations, then the emitted rhs on arrays, over 4096 fixed states.
    let states = bench_states(n, m, 4096);
    let budget = Duration::from_millis(if quick { 20 } else { 1000 });
    // An emitted solver measures both calls on the same arrays; a hand-written model through
    // slices of the flat states.
    let (rhs_ns, rhs_bare_ns) = match model.rhs_ns_and_bare(&states, budget) {
        Some((through_trait, bare)) => (through_trait, Some(bare)),
        None => (rhs_ns_on_slices(&model, &states, (n, m), budget), None),
    };

    // One scalar sample of the job: the fused step with the inputs given, then with the road.
    let steps = if quick { 1000 } else { 10_000 };
    let portable = SimdPath::Portable;
    let rk4_step_ns = step_ns::<f64, F>(&model, m, steps, job.dt, budget, job.road.as_ref(), true, portable);
    let rk4_step_road_ns = step_ns::<f64, F>(&model, m, steps, job.dt, budget, job.road.as_ref(), false, portable);
    let simd = options.simd.unwrap_or_else(|| SimdPath::auto(<F::Avx8 as Scalar>::WIDENS));
    if !simd.is_available() {
        let available = SimdPath::available().map(SimdPath::name).collect::<Vec<_>>().join(", ");
        return Err(BatchError::SimdUnavailable { path: simd, available });
    }

    let values: Vec<f64> = (0..info.parameters.len()).map(|i| Model::<f64>::param(&model, i)).collect();
    let vary = |sample: usize, v: &mut [f64]| Variation::apply(&job.variations, job.seed, sample, v);
    let base = BatchOptions {
        samples: if quick { 32 } else { job.samples },
        t_end: if quick { job.t_end.min(0.2) } else { job.t_end },
        dt: job.dt,
        metrics: job.metrics,
        threads: 1,
        chunk: 64,
        simd: Some(simd),
        ..BatchOptions::default()
    };
    let run = |options: BatchOptions, lanes: usize| -> Result<(f64, usize), BatchError> {
        let study = Study { values: &values, vary: &vary, roads: &job.roads, options, lanes, progress: None };
        let started = Instant::now();
        let out = black_box(run_study::<F>(&study)?);
        let work = (out.samples.len() as u64 * out.steps) as f64;
        Ok((work / started.elapsed().as_secs_f64(), out.threads))
    };
    // The lanes: given, or the widest within 3 % of the fastest in a probe of the job on one thread
    // (wider vectors give the same numbers and pay off on machines with wider registers).
    let (lanes, probe) = match options.lanes {
        Some(lanes) => (lanes, None),
        None => {
            let probe_options =
                BatchOptions { samples: if quick { 16 } else { 64 }, t_end: base.t_end.min(2.0), ..base };
            let mut probe = [0.0; 3];
            for (rate, lanes) in probe.iter_mut().zip(LANE_WIDTHS) {
                *rate = run(probe_options, lanes)?.0;
            }
            let fastest = probe.iter().copied().fold(0.0, f64::max);
            let best = (0..3).rev().find(|&i| probe[i] >= 0.97 * fastest).unwrap_or(0);
            (LANE_WIDTHS[best], Some(probe))
        }
    };
    let rk4_step_lanes_ns = lane_step_ns::<F>(lanes, simd, (m, steps, job.dt), budget, job.road.as_ref());
    // The best of three runs each (one when quick), one thread and all threads alternated, so that
    // both see the same spells of a shared machine's load; a batch is seconds, not a loop of calls,
    // so the best run stands for the least disturbed one, as the minimum does for the ns figures.
    let (mut batch_sample_steps_per_s_1t, mut batch_sample_steps_per_s, mut threads) = (0.0_f64, 0.0_f64, 1);
    for _ in 0..if quick { 1 } else { BATCH_RUNS } {
        batch_sample_steps_per_s_1t = batch_sample_steps_per_s_1t.max(run(base, lanes)?.0);
        let (rate, used) = run(BatchOptions { threads: options.threads, ..base }, lanes)?;
        (batch_sample_steps_per_s, threads) = (batch_sample_steps_per_s.max(rate), used);
    }
    Ok(BenchReport {
        rhs_ns,
        rhs_bare_ns,
        rk4_step_ns,
        rk4_step_road_ns,
        rk4_step_lanes_ns,
        batch_sample_steps_per_s_1t,
        batch_sample_steps_per_s,
        lanes,
        threads,
        simd,
        probe,
        job: (job.name.clone(), job.description.clone()),
        batch: (base.samples, base.steps()),
    })
}
