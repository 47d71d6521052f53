//! Running a batch: the work split into chunks across threads, and the time loop of one vector of
//! samples in SIMD lanes with its metrics and per-lane failure handling.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use rayon::prelude::*;

use super::inputs::{Inputs, MAX_TABLE, Source, gather, road_table, step_times};
use super::kernel::{Avx2Calls, Inlined, Kernel, Plain};
use super::metric::{Metric, SampleMetrics};
use super::options::{BatchError, BatchOptions, MAX_LANES, MAX_STEPS};
use super::output::{BatchOutput, SampleFailure, SampleResult};
use super::plan::Plan;
use super::roads::SampleRoads;
use super::simd::SimdPath;
use crate::metrics::{MaxAbs, Rms, WkFilter};
use crate::model::{MAX_STEP_COORDINATES, Model, ParamOutOfRange, Rk4Stages, Status};
use crate::scalar::Scalar;
use crate::system::MAX_INPUTS;

/// Runs a batch: sample `i` is `model` with the parameter values that `params(i, values)` leaves in
/// `values` (which holds `model`'s values, lane 0, on entry; order of `INFO.parameters`), driven by
/// `roads.road(i, input)`. `progress`, when given, is called from the worker threads with the number
/// of samples finished so far after every chunk.
///
/// # Errors
/// A [`BatchError`] when an option is out of its domain, a metric is not available for the model, a
/// road cannot be built or the thread pool cannot start. Numerical failures of single samples are not
/// errors: they are in [`BatchOutput::samples`].
pub fn run<S, M, P, R>(
    model: &M,
    params: &P,
    roads: &R,
    options: &BatchOptions,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<BatchOutput, BatchError>
where
    S: Scalar + Send + Sync,
    M: Model<S> + Clone + Sync,
    P: Fn(usize, &mut [f64]) + Sync + ?Sized,
    R: SampleRoads + ?Sized,
{
    let simd = options.simd.unwrap_or_else(SimdPath::best);
    if !simd.is_available() {
        let available = SimdPath::available().map(SimdPath::name).collect::<Vec<_>>().join(", ");
        return Err(BatchError::SimdUnavailable { path: simd, available });
    }
    let job = Job::new(model, params, roads, options)?;
    let mut samples = vec![Ok(SampleMetrics::NONE); options.samples];
    let done = AtomicUsize::new(0);
    let chunk = options.chunk;
    let work = |(c, out): (usize, &mut [SampleResult])| {
        let result = job.chunk_on(simd, c * chunk, out);
        let finished = done.fetch_add(out.len(), Ordering::Relaxed) + out.len();
        if let Some(report) = progress {
            report(finished);
        }
        result
    };
    // One thread runs on the caller's thread, without a pool; more share a kept pool. Either way the
    // chunks are the same and each writes only its own samples.
    let (outcome, threads): (Vec<Result<(), BatchError>>, usize) = if options.threads == 1 {
        (samples.chunks_mut(chunk).enumerate().map(work).collect(), 1)
    } else {
        let pool = pool(options.threads)?;
        (pool.install(|| samples.par_chunks_mut(chunk).enumerate().map(work).collect()), pool.current_num_threads())
    };
    // The first error in chunk order, whatever order the threads met them in.
    outcome.into_iter().collect::<Result<(), BatchError>>()?;
    Ok(BatchOutput { metrics: options.metrics, samples, steps: options.steps(), lanes: S::LANES, threads, simd })
}

/// The thread pool of `threads` threads (0: one per core), built on first use and kept for the
/// process: repeated batches neither start nor stop threads, and no thread of an earlier batch is
/// still winding down (and allocating) while a later one runs.
fn pool(threads: usize) -> Result<Arc<rayon::ThreadPool>, BatchError> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    let mut pools = POOLS.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(Arc::clone(pool));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("mechgen-batch-{i}"))
        .build()
        .map_err(|e| BatchError::ThreadPool(e.to_string()))?;
    let pool = Arc::new(pool);
    pools.push((threads, Arc::clone(&pool)));
    Ok(pool)
}

/// A validated batch, shared by the worker threads.
struct Job<'a, S, M: ?Sized, P: ?Sized, R: ?Sized> {
    model: &'a M,
    params: &'a P,
    roads: &'a R,
    plan: Plan,
    /// A filter at rest, copied for every vector.
    wk: Option<WkFilter<S>>,
    steps: u64,
    dt: f64,
    t_end: f64,
    /// Metrics start at the first accepted state after this time.
    metrics_from: f64,
    /// The start state `[q, q_dot]` of every sample (its first `2n` entries).
    initial: [f64; 2 * MAX_STEP_COORDINATES],
    /// When every sample has the same roads: their heights and rates at every time the time loop
    /// asks for (see [`road_table`]), input after input, so that no step evaluates a road.
    table: Option<Vec<(f64, f64)>>,
}

/// What a per-lane re-run repeats: the evaluation at the initial state, or a step.
#[derive(Clone, Copy)]
enum Stage {
    Initial,
    Step { t: f64, h: f64, t1: f64 },
}

/// The streaming metrics of one vector of samples.
#[derive(Clone, Copy)]
struct Accumulators<S> {
    body: Rms<S>,
    weighted: Rms<S>,
    tyre: Rms<S>,
    travel: MaxAbs<S>,
    camber: Rms<S>,
}

/// Per-chunk scratch, allocated once before any time loop of the chunk.
struct Scratch<S> {
    /// Parameter values, lane-major (`lanes x parameters`).
    values: Vec<f64>,
    /// The outputs of a vector, and of a per-lane re-run.
    outputs: Vec<S>,
    lane_outputs: Vec<S>,
    /// The last accepted state of each failed lane (`lanes x 2n`).
    failed_states: Vec<f64>,
}

impl<'a, S, M, P, R> Job<'a, S, M, P, R>
where
    S: Scalar,
    M: Model<S> + Clone,
    P: Fn(usize, &mut [f64]) + Sync + ?Sized,
    R: SampleRoads + ?Sized,
{
    fn new(model: &'a M, params: &'a P, roads: &'a R, o: &BatchOptions) -> Result<Self, BatchError> {
        let bad = |name, value: f64, requirement| Err(BatchError::InvalidOption { name, value, requirement });
        if !(o.dt > 0.0 && o.dt.is_finite()) {
            return bad("dt", o.dt, "must be positive and finite");
        }
        if !(o.t_end > 0.0 && o.t_end.is_finite()) {
            return bad("t_end", o.t_end, "must be positive and finite");
        }
        if o.t_end / o.dt > MAX_STEPS {
            return bad("dt", o.dt, "gives more than 1e12 steps per sample");
        }
        if !(o.metrics_from >= 0.0 && o.metrics_from < o.t_end) {
            return bad("metrics_from", o.metrics_from, "must be at least 0 and before t_end");
        }
        if o.chunk == 0 {
            return bad("chunk", 0.0, "must be at least 1");
        }
        if S::LANES > MAX_LANES {
            return Err(BatchError::TooManyLanes { lanes: S::LANES });
        }
        let info = model.info();
        if info.coordinates.len() > MAX_STEP_COORDINATES {
            return Err(BatchError::TooManyCoordinates { coordinates: info.coordinates.len() });
        }
        if info.inputs.len() > MAX_INPUTS {
            return Err(BatchError::TooManyInputs { inputs: info.inputs.len() });
        }
        let plan = Plan::resolve(info, o.metrics)?;
        let wk = if plan.weighted { Some(WkFilter::new(o.dt).map_err(BatchError::Weighting)?) } else { None };
        // A bad road option fails for every sample alike: report it before starting the threads.
        let m = info.inputs.len();
        let entries = 2 * o.steps() as usize + 1;
        let mut table = (roads.shared() && entries.saturating_mul(m) <= MAX_TABLE && m > 0)
            .then(|| Vec::with_capacity(entries * m));
        if o.samples > 0 {
            for input in 0..m {
                let road = roads.road(0, input).map_err(|source| BatchError::Road { sample: 0, source })?;
                if let Some(table) = &mut table {
                    road_table(&road, o.steps(), o.dt, o.t_end, table);
                }
            }
        }
        Ok(Self {
            model,
            params,
            roads,
            plan,
            wk,
            steps: o.steps(),
            dt: o.dt,
            t_end: o.t_end,
            // A billionth of a step of slack: the grid point `metrics_from` itself is not counted.
            metrics_from: o.metrics_from + 1e-9 * o.dt,
            initial: o.initial,
            table,
        })
    }

    /// [`chunk`](Self::chunk) in the copy compiled for `path`, which the caller has checked the CPU
    /// can run ([`SimdPath::is_available`]).
    #[allow(unsafe_code)]
    fn chunk_on(&self, path: SimdPath, first: usize, out: &mut [SampleResult]) -> Result<(), BatchError> {
        debug_assert!(path.is_available());
        match path {
            SimdPath::Portable => self.chunk(Plain, first, out),
            // SAFETY: `run` refuses a path that `SimdPath::is_available` denies, and that is
            // `is_x86_feature_detected!` of the features these copies are compiled for.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => unsafe { self.chunk_avx2(first, out) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => unsafe { self.chunk_avx512(first, out) },
            #[cfg(not(target_arch = "x86_64"))]
            SimdPath::Avx2 | SimdPath::Avx512 => self.chunk(Plain, first, out),
        }
    }

    /// [`chunk`](Self::chunk) compiled for AVX2. For a lane type that widens ([`Scalar::WIDENS`]) the
    /// model is compiled for 256-bit registers too: its whole step inlined here when it allows it
    /// ([`Model::INLINE_STEP`], the [`Inlined`] kernel), else, for a model stepped by stages
    /// ([`Model::STEP_BY_STAGES`]: the emitted solvers), each evaluation in a function of its own
    /// ([`Avx2Calls`]). Otherwise the model is called as it is ([`Plain`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn chunk_avx2(&self, first: usize, out: &mut [SampleResult]) -> Result<(), BatchError> {
        self.chunk_wide(first, out)
    }

    /// [`chunk`](Self::chunk) compiled for AVX-512F, as [`chunk_avx2`](Self::chunk_avx2) (a model out
    /// of line runs in its AVX2 copy: the `Lanes` types are AVX registers).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn chunk_avx512(&self, first: usize, out: &mut [SampleResult]) -> Result<(), BatchError> {
        self.chunk_wide(first, out)
    }

    /// The kernel choice of the wide copies (see [`chunk_avx2`](Self::chunk_avx2)), inlined into each.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn chunk_wide(&self, first: usize, out: &mut [SampleResult]) -> Result<(), BatchError> {
        match Avx2Calls::detect() {
            _ if S::WIDENS && M::INLINE_STEP => self.chunk(Inlined, first, out),
            Some(calls) if S::WIDENS && M::STEP_BY_STAGES => self.chunk(calls, first, out),
            _ => self.chunk(Plain, first, out),
        }
    }

    /// Runs samples `first..first + out.len()`, writing their results to `out`. Always inlined, so
    /// that each of the `chunk_*` copies compiles the whole time loop for its instruction set; `kernel`
    /// calls the model.
    #[inline(always)]
    fn chunk<K: Kernel>(&self, kernel: K, first: usize, out: &mut [SampleResult]) -> Result<(), BatchError> {
        let info = self.model.info();
        let (lanes, np, n, m) = (S::LANES, info.parameters.len(), info.coordinates.len(), info.inputs.len());
        let zero = S::splat(0.0);
        let mut scratch = Scratch {
            values: vec![0.0; lanes * np],
            outputs: vec![zero; info.outputs.len()],
            lane_outputs: vec![zero; info.outputs.len()],
            failed_states: vec![0.0; lanes * 2 * n],
        };
        let mut roads = Vec::with_capacity(lanes * m);
        let defaults: Vec<f64> = (0..np).map(|i| self.model.param(i).lane(0)).collect();
        for (v, slots) in out.chunks_mut(lanes).enumerate() {
            let base = first + v * lanes;
            let real = slots.len();
            roads.clear();
            for lane in 0..real {
                for input in 0..m {
                    let road = self
                        .roads
                        .road(base + lane, input)
                        .map_err(|source| BatchError::Road { sample: base + lane, source })?;
                    roads.push(road);
                }
            }
            // Padding lanes (past the last sample) repeat lane 0: same parameters, same road. A draw
            // outside a parameter's range fails its sample; the lane computes with the defaults instead,
            // so the other lanes are unaffected.
            let mut refused: [Option<ParamOutOfRange>; MAX_LANES] = [None; MAX_LANES];
            for (lane, refusal) in refused.iter_mut().enumerate().take(lanes) {
                let values = &mut scratch.values[lane * np..(lane + 1) * np];
                values.copy_from_slice(&defaults);
                (self.params)(if lane < real { base + lane } else { base }, values);
                let bad = self.model.info().parameters.iter().zip(values.iter()).find_map(|(p, &v)| p.check(v).err());
                if let Some(e) = bad {
                    values.copy_from_slice(&defaults);
                    *refusal = Some(e);
                }
            }
            let mut model = self.model.clone();
            let mut column = [0.0; MAX_LANES];
            for i in 0..np {
                for (lane, c) in column.iter_mut().enumerate().take(lanes) {
                    *c = scratch.values[lane * np + i];
                }
                model.set_param(i, S::from_lanes(&column[..lanes]));
            }
            self.vector(kernel, &mut model, &roads, real, base, slots, &mut scratch);
            for (lane, slot) in slots.iter_mut().enumerate() {
                if let Some(e) = refused[lane] {
                    *slot = Err(SampleFailure::parameter(base + lane, e, 2 * self.model.info().coordinates.len()));
                }
            }
        }
        Ok(())
    }

    /// Runs one vector of `real` samples (the other lanes are padding) from sample `base` on.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn vector<K: Kernel>(
        &self,
        kernel: K,
        model: &mut M,
        roads: &[R::Road<'_>],
        real: usize,
        base: usize,
        out: &mut [SampleResult],
        scratch: &mut Scratch<S>,
    ) {
        let info = model.info();
        let (n, m) = (info.coordinates.len(), info.inputs.len());
        let plan = self.plan;
        let zero = S::splat(0.0);
        let mut v = VectorState {
            road_of: [0; MAX_LANES],
            failed: [true; MAX_LANES],
            failure: [None; MAX_LANES],
            q: [zero; MAX_STEP_COORDINATES],
            qd: [zero; MAX_STEP_COORDINATES],
            qdd: [zero; MAX_STEP_COORDINATES],
            inputs: Inputs { u: [[zero; MAX_INPUTS]; 3], ud: [[zero; MAX_INPUTS]; 3] },
        };
        for i in 0..n {
            v.q[i] = S::splat(self.initial[i]);
            v.qd[i] = S::splat(self.initial[n + i]);
        }
        // Lane `l` evaluates the roads of lane `road_of[l]`; padding lanes copy lane 0.
        for lane in 0..real {
            v.road_of[lane] = lane;
            v.failed[lane] = false;
        }
        // Roads shared by every sample are looked up in their table, or evaluated once for all lanes.
        let source = match &self.table {
            Some(table) => Source::Table(table, table.len() / m.max(1)),
            None if self.roads.shared() => Source::Shared,
            None => Source::PerLane,
        };
        gather(roads, &v.road_of, source, m, (0.0, 0), &mut v.inputs, 2);

        // The initial state: its accelerations and outputs give the reference values.
        let mut stages = Rk4Stages::new();
        let status =
            self.evaluate(kernel, model, 0.0, &v.q[..n], &v.qd[..n], &v.inputs, &mut v.qdd[..n], &mut scratch.outputs);
        if !status.is_ok() {
            let (q0, qd0, qdd0) = (v.q, v.qd, v.qdd);
            let Some(donor) = self.diagnose(model, Stage::Initial, [&q0, &qd0, &qdd0], status, &mut v, real, scratch)
            else {
                return self.finish(out, base, real, &v.failure, scratch, None);
            };
            v.park(model, donor, &mut scratch.outputs, n, m);
        }
        let (mut kt, mut bt) = self.tyre_parameters(model);
        let mut deflection0 = if plan.tyre { v.q[plan.zu] - v.inputs.u[2][plan.zr] } else { zero };
        let mut travel0 = if plan.travel { v.q[plan.zs] - v.q[plan.zu] } else { zero };
        let mut beta0 = if plan.camber { scratch.outputs[plan.beta] } else { zero };

        let mut acc = Accumulators {
            body: Rms::new(),
            weighted: Rms::new(),
            tyre: Rms::new(),
            travel: MaxAbs::new(),
            camber: Rms::new(),
        };
        let mut wk = self.wk;
        let (mut q0, mut qd0, mut qdd0) = (v.q, v.qd, v.qdd);
        for k in 0..self.steps {
            let (t, h, t1) = step_times(k, self.steps, self.dt, self.t_end);
            // The previous step's end inputs are this step's start inputs.
            // Only the model's entries are copied: the arrays are sized for the largest model.
            let Inputs { u: [u0, _, u1], ud: [ud0, _, ud1] } = &mut v.inputs;
            u0[..m].copy_from_slice(&u1[..m]);
            ud0[..m].copy_from_slice(&ud1[..m]);
            let j = 2 * k as usize;
            gather(roads, &v.road_of, source, m, (t + 0.5 * h, j + 1), &mut v.inputs, 1);
            gather(roads, &v.road_of, source, m, (t1, j + 2), &mut v.inputs, 2);
            // The accepted state, kept for a per-lane re-run should the step fail. The accelerations
            // at the accepted state are the next step's first stage.
            q0[..n].copy_from_slice(&v.q[..n]);
            qd0[..n].copy_from_slice(&v.qd[..n]);
            qdd0[..n].copy_from_slice(&v.qdd[..n]);
            let status = self.advance(
                kernel,
                model,
                &mut stages,
                t,
                h,
                t1,
                &mut v.q[..n],
                &mut v.qd[..n],
                &v.inputs,
                (&qdd0[..n], &mut v.qdd[..n]),
                &mut scratch.outputs,
            );
            if !status.is_ok() {
                let stage = Stage::Step { t, h, t1 };
                let Some(donor) = self.diagnose(model, stage, [&q0, &qd0, &qdd0], status, &mut v, real, scratch) else {
                    break;
                };
                v.park(model, donor, &mut scratch.outputs, n, m);
                (kt, bt) = self.tyre_parameters(model);
                for x in [&mut deflection0, &mut travel0, &mut beta0] {
                    copy_lane(x, donor, &v.failed);
                }
            }
            let counted = t1 > self.metrics_from;
            if plan.accelerations() {
                let a = v.qdd[plan.zs];
                if let Some(filter) = &mut wk {
                    let w = filter.push(a);
                    if counted {
                        acc.weighted.push(w);
                    }
                }
                if counted && plan.body {
                    acc.body.push(a);
                }
            }
            if !counted {
                continue;
            }
            if plan.tyre {
                acc.tyre.push(self.tyre_load(kt, bt, deflection0, &v));
            }
            if plan.travel {
                acc.travel.push(v.q[plan.zs] - v.q[plan.zu] - travel0);
            }
            if plan.camber {
                acc.camber.push(scratch.outputs[plan.beta] - beta0);
            }
        }
        self.finish(out, base, real, &v.failure, scratch, Some(&acc));
    }

    /// The tyre stiffness and damping of every lane (zero when the metric or the damping is absent).
    fn tyre_parameters(&self, model: &M) -> (S, S) {
        let zero = S::splat(0.0);
        if !self.plan.tyre {
            return (zero, zero);
        }
        (model.param(self.plan.kt), self.plan.bt.map_or(zero, |b| model.param(b)))
    }

    /// The dynamic tyre load `kt ((zu - zr) - deflection0) + bt (zu_dot - zr_dot)` at the vector's
    /// state and end inputs.
    #[inline(always)]
    fn tyre_load(&self, kt: S, bt: S, deflection0: S, v: &VectorState<S>) -> S {
        let p = &self.plan;
        let f = kt * (v.q[p.zu] - v.inputs.u[2][p.zr] - deflection0);
        if p.bt.is_some() { f + bt * (v.qd[p.zu] - v.inputs.ud[2][p.zr]) } else { f }
    }

    /// Writes the results of a vector.
    fn finish(
        &self,
        out: &mut [SampleResult],
        base: usize,
        real: usize,
        failure: &[Option<(f64, Status)>; MAX_LANES],
        scratch: &Scratch<S>,
        acc: Option<&Accumulators<S>>,
    ) {
        let n2 = 2 * self.model.info().coordinates.len();
        let plan = self.plan;
        for lane in 0..real {
            out[lane] = match (failure[lane], acc) {
                (Some((t, status)), _) => Err(SampleFailure {
                    sample: base + lane,
                    t,
                    state: scratch.failed_states[lane * n2..(lane + 1) * n2].to_vec(),
                    status,
                    parameter: None,
                }),
                (None, Some(acc)) => {
                    let mut values = SampleMetrics::NONE.values;
                    let mut put = |metric: Metric, v: S| {
                        if plan.metrics.contains(metric) {
                            values[metric.index()] = v.lane(lane);
                        }
                    };
                    put(Metric::BodyAccelRms, acc.body.value());
                    put(Metric::BodyAccelWkRms, acc.weighted.value());
                    put(Metric::TyreLoadRms, acc.tyre.value());
                    put(Metric::SuspensionTravelMax, acc.travel.value());
                    put(Metric::CamberRms, acc.camber.value());
                    Ok(SampleMetrics { values })
                }
                // Unreachable: without accumulators every real lane has failed.
                (None, None) => Ok(SampleMetrics::NONE),
            };
        }
    }

    /// Accelerations and outputs (as far as the metrics need them) at an accepted state.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<K: Kernel>(
        &self,
        kernel: K,
        model: &M,
        t: f64,
        q: &[S],
        qd: &[S],
        inputs: &Inputs<S>,
        qdd: &mut [S],
        out: &mut [S],
    ) -> Status {
        let m = model.info().inputs.len();
        let (u, ud) = (&inputs.u[2][..m], &inputs.ud[2][..m]);
        let t = S::splat(t);
        let status = Status::finite(q).union(Status::finite(qd));
        status.union(match (self.plan.accelerations(), self.plan.camber) {
            // Both at one state: a model with a pose solve solves it once.
            (true, true) => kernel.accelerations_and_outputs(model, t, q, qd, u, ud, qdd, out),
            (true, false) => kernel.accelerations(model, t, q, qd, u, ud, qdd),
            (false, true) => kernel.outputs(model, t, q, qd, u, ud, out),
            (false, false) => Status::OK,
        })
    }

    /// One step from `t` to `t1 = t + h`, then [`evaluate`](Self::evaluate) at the new state. `qdd` is
    /// (the accelerations at the start, what `evaluate` wrote there, the accelerations at the end): when
    /// the metrics need accelerations at every accepted state, the step takes the start's as its first
    /// stage ([`Model::step_rk4_from`], the same numbers one evaluation cheaper). `stages`: the stage
    /// buffers of a kernel that steps by stages.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn advance<K: Kernel>(
        &self,
        kernel: K,
        model: &M,
        stages: &mut Rk4Stages<S>,
        t: f64,
        h: f64,
        t1: f64,
        q: &mut [S],
        qd: &mut [S],
        inputs: &Inputs<S>,
        qdd: (&[S], &mut [S]),
        out: &mut [S],
    ) -> Status {
        let m = model.info().inputs.len();
        let u = [&inputs.u[0][..m], &inputs.u[1][..m], &inputs.u[2][..m]];
        let ud = [&inputs.ud[0][..m], &inputs.ud[1][..m], &inputs.ud[2][..m]];
        let (a0, qdd) = qdd;
        let a0 = self.plan.accelerations().then_some(a0);
        let status = kernel.step_rk4(model, stages, S::splat(t), S::splat(h), q, qd, u, ud, a0);
        status.union(self.evaluate(kernel, model, t1, q, qd, inputs, qdd, out))
    }

    /// Finds the live lanes that fail `stage` by re-running it for each on its own, records them, and
    /// returns a live lane to copy (`None` when no real lane is left).
    #[allow(clippy::too_many_arguments)]
    fn diagnose(
        &self,
        model: &M,
        stage: Stage,
        [q0, qd0, qdd0]: [&[S; MAX_STEP_COORDINATES]; 3],
        vector_status: Status,
        v: &mut VectorState<S>,
        real: usize,
        scratch: &mut Scratch<S>,
    ) -> Option<usize> {
        let info = model.info();
        let (n, np) = (info.coordinates.len(), info.parameters.len());
        let t_accepted = match stage {
            Stage::Initial => 0.0,
            Stage::Step { t, .. } => t,
        };
        let Scratch { lane_outputs, failed_states, .. } = scratch;
        let mut record = |lane: usize, status: Status, v: &mut VectorState<S>| {
            v.failed[lane] = true;
            v.failure[lane] = Some((t_accepted, status));
            let state = &mut failed_states[lane * 2 * n..(lane + 1) * 2 * n];
            for i in 0..n {
                state[i] = q0[i].lane(lane);
                state[n + i] = qd0[i].lane(lane);
            }
        };
        let mut found = false;
        for lane in 0..real {
            if v.failed[lane] {
                continue;
            }
            let splat = |x: S| S::splat(x.lane(lane));
            let mut single = model.clone();
            for i in 0..np {
                single.set_param(i, splat(model.param(i)));
            }
            let mut q = q0.map(splat);
            let mut qd = qd0.map(splat);
            let inputs = Inputs { u: v.inputs.u.map(|u| u.map(splat)), ud: v.inputs.ud.map(|u| u.map(splat)) };
            let qdd_start = qdd0.map(splat);
            let mut qdd = [S::splat(0.0); MAX_STEP_COORDINATES];
            let status = match stage {
                Stage::Initial => {
                    self.evaluate(Plain, &single, 0.0, &q[..n], &qd[..n], &inputs, &mut qdd[..n], lane_outputs)
                }
                Stage::Step { t, h, t1 } => self.advance(
                    Plain,
                    &single,
                    &mut Rk4Stages::new(),
                    t,
                    h,
                    t1,
                    &mut q[..n],
                    &mut qd[..n],
                    &inputs,
                    (&qdd_start[..n], &mut qdd[..n]),
                    lane_outputs,
                ),
            };
            if !status.is_ok() {
                found = true;
                record(lane, status, v);
            }
        }
        if !found {
            for lane in 0..real {
                if !v.failed[lane] {
                    record(lane, vector_status, v);
                }
            }
        }
        (0..real).find(|&lane| !v.failed[lane])
    }
}

/// The state of one vector of samples in its time loop.
struct VectorState<S> {
    /// Lane `l` evaluates the roads of lane `road_of[l]`.
    road_of: [usize; MAX_LANES],
    /// Lanes whose results are not used: failed samples and padding.
    failed: [bool; MAX_LANES],
    /// The failure of each real lane: time of its last accepted state and status.
    failure: [Option<(f64, Status)>; MAX_LANES],
    q: [S; MAX_STEP_COORDINATES],
    qd: [S; MAX_STEP_COORDINATES],
    qdd: [S; MAX_STEP_COORDINATES],
    inputs: Inputs<S>,
}

impl<S: Scalar> VectorState<S> {
    /// Makes every failed lane a copy of lane `donor`: parameters, state, accelerations, outputs, the
    /// end inputs of the step (the next step's start inputs) and the roads.
    fn park<M: Model<S>>(&mut self, model: &mut M, donor: usize, outputs: &mut [S], n: usize, m: usize) {
        let failed = self.failed;
        for i in 0..model.info().parameters.len() {
            let mut p = model.param(i);
            copy_lane(&mut p, donor, &failed);
            model.set_param(i, p);
        }
        let state = self.q[..n].iter_mut().chain(&mut self.qd[..n]).chain(&mut self.qdd[..n]);
        for x in state.chain(outputs.iter_mut()) {
            copy_lane(x, donor, &failed);
        }
        for x in self.inputs.u[2][..m].iter_mut().chain(&mut self.inputs.ud[2][..m]) {
            copy_lane(x, donor, &failed);
        }
        let donor_road = self.road_of[donor];
        for (road, _) in self.road_of.iter_mut().zip(failed).take(S::LANES).filter(|(_, f)| *f) {
            *road = donor_road;
        }
    }
}

/// Every failed lane of `x` replaced by lane `donor`.
fn copy_lane<S: Scalar>(x: &mut S, donor: usize, failed: &[bool; MAX_LANES]) {
    let mut values = [0.0; MAX_LANES];
    for (lane, (v, &failed)) in values.iter_mut().zip(failed).enumerate().take(S::LANES) {
        *v = x.lane(if failed { donor } else { lane });
    }
    *x = S::from_lanes(&values[..S::LANES]);
}
