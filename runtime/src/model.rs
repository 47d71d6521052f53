//! The traits that emitted solvers implement and that the drivers integrate.

use core::fmt;

use crate::scalar::Scalar;

/// Most coordinates the default [`Model::step_rk4`] supports (its stage values live on the stack).
pub const MAX_STEP_COORDINATES: usize = 32;

/// Static description of a parameter of a model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamInfo {
    /// Name as declared (`ms`).
    pub name: &'static str,
    /// Unit as declared (`kg`).
    pub unit: &'static str,
    /// One-line description.
    pub doc: &'static str,
    /// Declared default value.
    pub default: f64,
    /// The values the parameter may take.
    pub range: ParamRange,
}

impl ParamInfo {
    /// `Ok` when `value` is a finite value inside the parameter's range, else the reason, one line.
    pub fn check(&self, value: f64) -> Result<(), ParamOutOfRange> {
        if value.is_finite() && self.range.contains(value) {
            Ok(())
        } else {
            Err(ParamOutOfRange { name: self.name, value, range: self.range })
        }
    }
}

/// An interval of parameter values: `(0, inf)` for a mass, `[0, 1]`, or every finite value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRange {
    /// Lower bound (`-inf` for none).
    pub lo: f64,
    /// Upper bound (`inf` for none).
    pub hi: f64,
    /// Whether the lower bound itself is excluded.
    pub lo_open: bool,
    /// Whether the upper bound itself is excluded.
    pub hi_open: bool,
}

impl ParamRange {
    /// Every finite value.
    pub const ANY: ParamRange = ParamRange { lo: f64::NEG_INFINITY, hi: f64::INFINITY, lo_open: true, hi_open: true };
    /// The positive values `(0, inf)`.
    pub const POSITIVE: ParamRange = ParamRange { lo: 0.0, hi: f64::INFINITY, lo_open: true, hi_open: true };
    /// The values that are not negative `[0, inf)`.
    pub const NON_NEGATIVE: ParamRange = ParamRange { lo: 0.0, hi: f64::INFINITY, lo_open: false, hi_open: true };

    /// True when `value` is inside (NaN is not).
    pub fn contains(&self, value: f64) -> bool {
        let above = if self.lo_open { value > self.lo } else { value >= self.lo };
        let below = if self.hi_open { value < self.hi } else { value <= self.hi };
        above && below
    }
}

impl fmt::Display for ParamRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(if self.lo_open { "(" } else { "[" })?;
        write_bound(f, self.lo)?;
        f.write_str(", ")?;
        write_bound(f, self.hi)?;
        f.write_str(if self.hi_open { ")" } else { "]" })
    }
}

/// A bound as the declaration language writes it (`inf`, `-inf`, or the number).
fn write_bound(f: &mut fmt::Formatter<'_>, v: f64) -> fmt::Result {
    if v == f64::INFINITY {
        f.write_str("inf")
    } else if v == f64::NEG_INFINITY {
        f.write_str("-inf")
    } else {
        write!(f, "{v}")
    }
}

/// A parameter value outside its declared range.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("parameter `{name}` = {value} is outside its range {range}")]
pub struct ParamOutOfRange {
    /// The parameter.
    pub name: &'static str,
    /// The value given.
    pub value: f64,
    /// Its range.
    pub range: ParamRange,
}

/// Static description of a model: what its slices mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelInfo {
    /// Model name (`mcpherson-paper`).
    pub name: &'static str,
    /// Generalized coordinates, in state order. Velocities are `<name>_dot`, accelerations `<name>_ddot`.
    pub coordinates: &'static [&'static str],
    /// The unit of each coordinate (`"m"`, `"1"` for an angle in radians; empty when undetermined).
    pub coordinate_units: &'static [&'static str],
    /// Time-varying inputs (their first derivatives are `<name>_dot`).
    pub inputs: &'static [&'static str],
    /// The unit of each input (empty when undetermined).
    pub input_units: &'static [&'static str],
    /// Named outputs, in the order `Model::outputs` writes them.
    pub outputs: &'static [&'static str],
    /// The unit of each output, declared or inferred (`"m"`, `"rad"`; empty when undetermined).
    pub output_units: &'static [&'static str],
    /// Runtime parameters, in the order of `Model::param`/`Model::set_param` indices.
    pub parameters: &'static [ParamInfo],
}

impl ModelInfo {
    /// Index of a parameter by name.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }
    /// Index of an output by name.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|o| o == &name)
    }
    /// The unit of an output (empty when undetermined or the output is unknown).
    pub fn output_unit(&self, name: &str) -> &'static str {
        self.output_index(name).and_then(|i| self.output_units.get(i)).copied().unwrap_or("")
    }
}

/// What an emitted function reports besides its numbers: computed without branches in the hot path and
/// turned into an error with time and state by the drivers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[must_use]
pub struct Status(u8);

impl Status {
    /// Everything was computed.
    pub const OK: Status = Status(0);
    /// A pose or mass matrix was singular (a pivot fell below its tolerance in some lane), or a pose was
    /// not found (a constraint residual stayed above its tolerance).
    pub const SINGULAR: Status = Status(1);
    /// A result was not finite in some lane.
    pub const NON_FINITE: Status = Status(2);
    /// The state is outside the domain the solver is certified for (a declared range of a coordinate
    /// or of a combination of coordinates) in some lane.
    pub const OUT_OF_DOMAIN: Status = Status(4);

    /// True when nothing failed.
    pub fn is_ok(self) -> bool {
        self.0 == 0
    }
    /// True when `other`'s failure bits are all set in `self`.
    pub fn contains(self, other: Status) -> bool {
        self.0 & other.0 == other.0 && other.0 != 0
    }
    /// The union of two statuses.
    pub fn union(self, other: Status) -> Status {
        Status(self.0 | other.0)
    }
    /// A short name for the status (one line, as error messages quote it): `ok`, `singular pose or mass
    /// matrix`, `non-finite result`, `state outside the declared domain`, several joined, or `unknown
    /// failure`.
    pub fn name(self) -> &'static str {
        let outside = self.contains(Status::OUT_OF_DOMAIN);
        match (outside, self.contains(Status::SINGULAR), self.contains(Status::NON_FINITE)) {
            (true, false, false) => "state outside the declared domain",
            (true, true, false) => "state outside the declared domain, singular pose or mass matrix",
            (true, false, true) => "state outside the declared domain, non-finite result",
            (true, true, true) => "state outside the declared domain, singular pose or mass matrix, non-finite result",
            (false, true, true) => "singular pose or mass matrix, and a non-finite result",
            (false, true, false) => "singular pose or mass matrix",
            (false, false, true) => "non-finite result",
            (false, false, false) if self.is_ok() => "ok",
            (false, false, false) => "unknown failure",
        }
    }
    /// `SINGULAR` unless `|pivot| > tolerance` in every lane. (These checks are always inlined: in a
    /// batch's AVX loop their lane types compile to one compare each.)
    #[inline(always)]
    pub fn pivot<S: Scalar>(pivot: S, tolerance: f64) -> Status {
        if pivot.abs().any_lt(S::splat_like(pivot, tolerance)) { Status::SINGULAR } else { Status::OK }
    }
    /// `SINGULAR` unless every pivot is positive in every lane (a NaN pivot is not positive).
    #[inline(always)]
    pub fn positive<S: Scalar>(pivots: &[S]) -> Status {
        let mut all = true;
        for p in pivots {
            all &= S::splat_like(*p, 0.0).all_lt(*p);
        }
        if all { Status::OK } else { Status::SINGULAR }
    }

    /// `SINGULAR` unless `|residual| <= tolerance` in every lane (a pose that Newton's method did not
    /// find: a toggle, or a start too far from the solution; a NaN residual fails too).
    #[inline(always)]
    pub fn small<S: Scalar>(residual: S, tolerance: f64) -> Status {
        if S::splat_like(residual, tolerance).any_lt(residual.abs()) || !residual.all_finite() {
            Status::SINGULAR
        } else {
            Status::OK
        }
    }

    /// `OUT_OF_DOMAIN` unless `lo <= value <= hi` in every lane (a NaN value is outside).
    #[inline(always)]
    pub fn within<S: Scalar>(value: S, lo: f64, hi: f64) -> Status {
        let mut out = false;
        for lane in 0..S::LANES {
            let v = value.lane(lane);
            out |= !(v >= lo && v <= hi);
        }
        if out { Status::OUT_OF_DOMAIN } else { Status::OK }
    }

    /// `NON_FINITE` unless every value is finite in every lane.
    #[inline(always)]
    pub fn finite<S: Scalar>(values: &[S]) -> Status {
        let mut all = true;
        for v in values {
            all &= v.all_finite();
        }
        if all { Status::OK } else { Status::NON_FINITE }
    }
}

/// The [`name`](Status::name) of the status.
impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A mechanism: second-order equations `q'' = f(t, q, q', u, u')` with named outputs.
///
/// Implemented by the `Params` struct of every emitted solver, for every scalar type, so a value of
/// the implementing type is one parameter set (one per lane for SIMD scalars).
pub trait Model<S: Scalar = f64> {
    /// What the slices mean.
    const INFO: &'static ModelInfo;

    /// Whether the batch engine's AVX2 and AVX-512 time loops inline this model's whole step (its
    /// `*_inline` methods), compiling it for their registers. Emitted solvers set it for models small
    /// enough to compile fast that way. Otherwise (the default, false), in lane types that widen, the
    /// loops call each evaluation compiled once more for AVX2 in a function of its own and step by
    /// stages around it (`batch::kernel`); the `*_inline` evaluations must then be inlined whole,
    /// as the emitted ones are, or their lane operations stay calls.
    #[doc(hidden)]
    const INLINE_STEP: bool = false;

    /// Whether this model's RK4 steps are the classical steps by stages over its accelerations, with
    /// the operations of [`rk4_stages`] in its order, and [`Model::accelerations_and_outputs`] is
    /// the two evaluations at one state: then a batch's AVX loops may step it by stages around its
    /// evaluations compiled for AVX2 (`batch::kernel::Avx2Calls`) and get its bits. Emitted solvers
    /// set it; the default, false, keeps a model's own steps (a hand-written or loaded model may
    /// override them) on every path.
    #[doc(hidden)]
    const STEP_BY_STAGES: bool = false;

    /// What the slices mean for this value: [`Model::INFO`] unless the model's description is only
    /// known at run time (a solver loaded from a library), which overrides this. The drivers read
    /// the description through this method, so they run both kinds.
    fn info(&self) -> &'static ModelInfo {
        Self::INFO
    }

    /// Accelerations `qdd` of the generalized coordinates.
    /// Slice lengths: `q`, `qd`, `qdd`: coordinates; `u`, `ud`: inputs.
    fn accelerations(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], qdd: &mut [S]) -> Status;

    /// The declared outputs (`out.len() == INFO.outputs.len()`).
    fn outputs(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], out: &mut [S]) -> Status;

    /// [`Model::accelerations`] and [`Model::outputs`] at one state, in one call: a model with a pose
    /// solve solves it once for both. The statuses are united.
    #[allow(clippy::too_many_arguments)]
    fn accelerations_and_outputs(
        &self,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
        out: &mut [S],
    ) -> Status {
        self.accelerations(t, q, qd, u, ud, qdd).union(self.outputs(t, q, qd, u, ud, out))
    }

    /// Names of the dependent coordinates (the values that [`Model::dependents`] writes); none unless
    /// the model has constraints.
    fn dependent_names(&self) -> &'static [&'static str] {
        &[]
    }

    /// The dependent coordinates at a state (`out.len() == self.dependent_names().len()`).
    fn dependents(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], out: &mut [S]) -> Status {
        let _ = (t, q, qd, u, ud, out);
        Status::OK
    }

    /// One classical fourth-order Runge–Kutta step of size `dt` from `(t, q, qd)`, in place.
    ///
    /// `u[k]`, `ud[k]` are the inputs and their derivatives at `t`, `t + dt/2` and `t + dt` for `k = 0,
    /// 1, 2`. Emitted solvers override this with their fused `step_rk4` (no slices, no copies); this
    /// default calls [`Model::accelerations`] four times on stack buffers and supports models of at
    /// most [`MAX_STEP_COORDINATES`] coordinates (more gives `NON_FINITE` and leaves the state alone).
    /// The statuses of the four stages are united.
    fn step_rk4(&self, t: S, dt: S, q: &mut [S], qd: &mut [S], u: [&[S]; 3], ud: [&[S]; 3]) -> Status {
        rk4_by_stages(self, t, dt, q, qd, u, ud, None)
    }

    /// [`Model::step_rk4`] with its first stage given: `a0` must be the accelerations at
    /// `(t, q, qd, u[0], ud[0])`, as a driver that evaluates them at every accepted state has them (the
    /// end of one step is the start of the next). The result is bit for bit that of `step_rk4`, one
    /// evaluation cheaper; the status covers the three stages computed.
    #[allow(clippy::too_many_arguments)]
    fn step_rk4_from(&self, t: S, dt: S, q: &mut [S], qd: &mut [S], u: [&[S]; 3], ud: [&[S]; 3], a0: &[S]) -> Status {
        rk4_by_stages(self, t, dt, q, qd, u, ud, Some(a0))
    }

    /// [`Model::accelerations`], always inlined into its caller. The batch engine calls the
    /// `*_inline` methods from its time loops compiled for AVX2 and AVX-512, so that the model's
    /// arithmetic is compiled for the copy's registers (a function that is not inlined keeps the
    /// instruction set of the build). The numbers are those of the plain method; emitted solvers
    /// implement the plain method by this one, and the defaults here call the plain methods.
    #[doc(hidden)]
    #[inline(always)]
    fn accelerations_inline(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], qdd: &mut [S]) -> Status {
        self.accelerations(t, q, qd, u, ud, qdd)
    }

    /// [`Model::outputs`], always inlined (see [`Model::accelerations_inline`]).
    #[doc(hidden)]
    #[inline(always)]
    fn outputs_inline(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], out: &mut [S]) -> Status {
        self.outputs(t, q, qd, u, ud, out)
    }

    /// [`Model::accelerations_and_outputs`], always inlined (see [`Model::accelerations_inline`]).
    #[doc(hidden)]
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn accelerations_and_outputs_inline(
        &self,
        t: S,
        q: &[S],
        qd: &[S],
        u: &[S],
        ud: &[S],
        qdd: &mut [S],
        out: &mut [S],
    ) -> Status {
        self.accelerations_inline(t, q, qd, u, ud, qdd).union(self.outputs_inline(t, q, qd, u, ud, out))
    }

    /// [`Model::step_rk4`], always inlined (see [`Model::accelerations_inline`]).
    #[doc(hidden)]
    #[inline(always)]
    fn step_rk4_inline(&self, t: S, dt: S, q: &mut [S], qd: &mut [S], u: [&[S]; 3], ud: [&[S]; 3]) -> Status {
        self.step_rk4(t, dt, q, qd, u, ud)
    }

    /// [`Model::step_rk4_from`], always inlined (see [`Model::accelerations_inline`]).
    #[doc(hidden)]
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn step_rk4_from_inline(
        &self,
        t: S,
        dt: S,
        q: &mut [S],
        qd: &mut [S],
        u: [&[S]; 3],
        ud: [&[S]; 3],
        a0: &[S],
    ) -> Status {
        self.step_rk4_from(t, dt, q, qd, u, ud, a0)
    }

    /// The exact Jacobian of the accelerations at a state, row-major: row `i` is `q̈_i`, the columns
    /// are the coordinates, the velocities, the inputs and the input rates (`jac.len()` at least
    /// `n * (2n + 2m)` for `n` coordinates and `m` inputs), with the status of
    /// [`Model::accelerations`] at the state. Emitted solvers derive it symbolically when they are
    /// generated; the default, for hand-written models without one, writes nothing and reports
    /// `NON_FINITE` (see [`Model::has_jacobian`]).
    fn jacobian(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], jac: &mut [S]) -> Status {
        let _ = (t, q, qd, u, ud, jac);
        Status::NON_FINITE
    }

    /// True when [`Model::jacobian`] is implemented.
    fn has_jacobian(&self) -> bool {
        false
    }

    /// Value of parameter `index` (order of `INFO.parameters`).
    fn param(&self, index: usize) -> S;

    /// Sets parameter `index` (order of `INFO.parameters`). Derived parameter groupings are updated.
    fn set_param(&mut self, index: usize, value: S);
}

/// The default RK4 step of [`Model::step_rk4`] through [`Model::accelerations`], the first stage
/// given or computed.
#[allow(clippy::too_many_arguments)]
fn rk4_by_stages<S: Scalar, M: Model<S> + ?Sized>(
    model: &M,
    t: S,
    dt: S,
    q: &mut [S],
    qd: &mut [S],
    u: [&[S]; 3],
    ud: [&[S]; 3],
    a0: Option<&[S]>,
) -> Status {
    /// The stages through the model's own method.
    struct Own<'a, M: ?Sized>(&'a M);
    impl<S: Scalar, M: Model<S> + ?Sized> StageAccelerations<S> for Own<'_, M> {
        #[inline(always)]
        fn stage(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], qdd: &mut [S]) -> Status {
            self.0.accelerations(t, q, qd, u, ud, qdd)
        }
    }
    rk4_stages(&Own(model), &mut Rk4Stages::new(), t, dt, q, qd, u, ud, a0)
}

/// How the stages of an RK4 step by stages ([`rk4_stages`]) evaluate the accelerations: through a
/// model's method, or (in a batch's AVX loops) through a copy of it compiled for wider registers.
#[doc(hidden)]
pub trait StageAccelerations<S> {
    /// The accelerations at one stage, as [`Model::accelerations`].
    fn stage(&self, t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], qdd: &mut [S]) -> Status;
}

/// The buffers of an RK4 step by stages, sized for [`MAX_STEP_COORDINATES`]: a caller that takes many
/// steps keeps one, so that they are not set up again for each step (at eight lanes they are 24 KiB).
#[doc(hidden)]
#[derive(Clone, Debug)]
pub struct Rk4Stages<S> {
    start: [[S; MAX_STEP_COORDINATES]; 2],
    a: [[S; MAX_STEP_COORDINATES]; 4],
    qs: [[S; MAX_STEP_COORDINATES]; 3],
    vs: [[S; MAX_STEP_COORDINATES]; 3],
}

impl<S: Scalar> Rk4Stages<S> {
    /// Buffers of zeros.
    pub fn new() -> Self {
        let zero = [S::splat(0.0); MAX_STEP_COORDINATES];
        Self { start: [zero; 2], a: [zero; 4], qs: [zero; 3], vs: [zero; 3] }
    }
}

impl<S: Scalar> Default for Rk4Stages<S> {
    fn default() -> Self {
        Self::new()
    }
}

/// One classical RK4 step from `(t, q, qd)` in place, the accelerations of each stage from `acc`, the
/// first stage given (`a0`) or computed: the operations of the emitted solvers' fused step, in the
/// same order, so the result is bit for bit theirs. More than [`MAX_STEP_COORDINATES`] coordinates, or
/// slices of unequal lengths, give `NON_FINITE` and leave the state alone. Always inlined, so that a
/// loop compiled for wider registers compiles the step's arithmetic for them too.
#[doc(hidden)]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_stages<S: Scalar, A: StageAccelerations<S> + ?Sized>(
    acc: &A,
    buffers: &mut Rk4Stages<S>,
    t: S,
    dt: S,
    q: &mut [S],
    qd: &mut [S],
    u: [&[S]; 3],
    ud: [&[S]; 3],
    a0: Option<&[S]>,
) -> Status {
    let n = q.len();
    if n > MAX_STEP_COORDINATES || qd.len() != n || a0.is_some_and(|a| a.len() < n) {
        return Status::NON_FINITE;
    }
    let half = dt * S::splat_like(dt, 0.5);
    let sixth = dt * S::splat_like(dt, 1.0 / 6.0);
    let two = S::splat_like(dt, 2.0);
    let Rk4Stages { start, a, qs, vs } = buffers;
    start[0][..n].copy_from_slice(q);
    start[1][..n].copy_from_slice(qd);
    let (q0, v0) = (&start[0][..n], &start[1][..n]);
    let [a1, a2, a3, a4] = a;
    let mut status = match a0 {
        Some(given) => {
            a1[..n].copy_from_slice(&given[..n]);
            Status::OK
        }
        None => acc.stage(t, q0, v0, u[0], ud[0], &mut a1[..n]),
    };
    for i in 0..n {
        qs[0][i] = q0[i] + half * v0[i];
        vs[0][i] = v0[i] + half * a1[i];
    }
    status = status.union(acc.stage(t + half, &qs[0][..n], &vs[0][..n], u[1], ud[1], &mut a2[..n]));
    for i in 0..n {
        qs[1][i] = q0[i] + half * vs[0][i];
        vs[1][i] = v0[i] + half * a2[i];
    }
    status = status.union(acc.stage(t + half, &qs[1][..n], &vs[1][..n], u[1], ud[1], &mut a3[..n]));
    for i in 0..n {
        qs[2][i] = q0[i] + dt * vs[1][i];
        vs[2][i] = v0[i] + dt * a3[i];
    }
    status = status.union(acc.stage(t + dt, &qs[2][..n], &vs[2][..n], u[2], ud[2], &mut a4[..n]));
    for i in 0..n {
        let dq = v0[i] + two * (vs[0][i] + vs[1][i]) + vs[2][i];
        let dv = a1[i] + two * (a2[i] + a3[i]) + a4[i];
        q[i] = q0[i] + sixth * dq;
        qd[i] = v0[i] + sixth * dv;
    }
    status
}
