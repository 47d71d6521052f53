//! Independent multibody DAE reference for the exact McPherson model (docs/mcpherson.md#verification).
//!
//! Chassis and wheel assembly are two bodies in absolute coordinates `q = (Zs, Y, Z, beta)` with
//! mass `diag(ms, mu, mu, IC)`, held by two holonomic constraints: the control arm
//! `|P - Q|^2 = YP0^2 + ZP0^2` and the strut `cross(u, M - T) = 0`. The equations of motion are
//! solved in index-1 form with Lagrange multipliers and Baumgarte stabilisation, and integrated by
//! the Dormand–Prince 8(5,3) method (DOP853) implemented below. Jacobians and bias terms are coded by
//! hand. Nothing here is shared with the project or with the paper-model reference.

use nalgebra::{Matrix6, Vector6};

// Table I key points [m] (docs/mcpherson.md#table-i-hardpoints), repeated so this file stands alone.
/// Wheel centre C, lateral.
pub const YC0: f64 = 0.4279;
/// Wheel centre C, vertical.
pub const ZC0: f64 = 0.0388;
/// Ball joint P, lateral.
pub const YP0: f64 = 0.2490;
/// Ball joint P, vertical.
pub const ZP0: f64 = -0.0608;
/// Strut point T on the wheel body, lateral.
pub const YT0: f64 = 0.2179;
/// Strut point T on the wheel body, vertical.
pub const ZT0: f64 = 0.3782;
/// Strut top mount M, lateral.
pub const YM0: f64 = 0.2049;
/// Strut top mount M, vertical.
pub const ZM0: f64 = 0.5249;

/// The ball joint P in the wheel body, relative to the wheel centre C0.
const P_BODY: [f64; 2] = [YP0 - YC0, ZP0 - ZC0];
/// The strut's lower point T in the wheel body, relative to the wheel centre C0.
const T_BODY: [f64; 2] = [YT0 - YC0, ZT0 - ZC0];

/// Index of Zs in `q`.
pub const ZS: usize = 0;
/// Index of the wheel centre's lateral position Y in `q`.
pub const Y: usize = 1;
/// Index of the wheel centre's vertical position Z in `q`.
pub const Z: usize = 2;
/// Index of the camber angle beta in `q`.
pub const BETA: usize = 3;

/// Baumgarte stabilisation rate: the constraint error obeys `Phi'' + 2 a Phi' + a^2 Phi = 0`.
pub const BAUMGARTE_ALPHA: f64 = 20.0;

/// Model parameters (SI units); the default is Table II of the paper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultibodyParams {
    /// Sprung mass \[kg\].
    pub ms: f64,
    /// Unsprung mass \[kg\].
    pub mu: f64,
    /// Strut stiffness \[N/m\].
    pub ks: f64,
    /// Strut damping \[N s/m\].
    pub bs: f64,
    /// Tyre vertical stiffness \[N/m\].
    pub kt: f64,
    /// Tyre lateral stiffness \[N/m\].
    pub ktl: f64,
    /// Tyre vertical damping \[N s/m\].
    pub bt: f64,
    /// Tyre effective radius \[m\].
    pub r: f64,
    /// Wheel inertia about the X axis \[kg m^2\].
    pub ic: f64,
}

impl Default for MultibodyParams {
    fn default() -> Self {
        Self { ms: 439.4, mu: 42.3, ks: 38404.0, bs: 3593.4, kt: 310000.0, ktl: 190000.0, bt: 3100.0, r: 0.3, ic: 1.0 }
    }
}

/// Positions `q = (Zs, Y, Z, beta)` and velocities `v = q'` of the two bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// Absolute coordinates (Zs, Y, Z, beta).
    pub q: [f64; 4],
    /// Their time derivatives.
    pub v: [f64; 4],
}

/// Outputs of the exact model at one pose (docs/mcpherson.md#outputs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactOutputs {
    /// Lateral position of the wheel centre \[m\].
    pub yc: f64,
    /// Camber angle, positive with the wheel top outboard \[rad\].
    pub beta: f64,
    /// Control-arm rotation, clockwise positive \[rad\].
    pub theta: f64,
    /// Strut deflection |M - T| - |M0 - T0| \[m\].
    pub l: f64,
    /// Tyre lateral deflection Y - R sin(beta) - YC0 \[m\].
    pub ytl: f64,
}

impl ExactOutputs {
    /// The outputs as `[yc, beta, theta, l, ytl]`.
    pub fn as_array(&self) -> [f64; 5] {
        [self.yc, self.beta, self.theta, self.l, self.ytl]
    }
}

fn rot(b: f64, x: [f64; 2]) -> [f64; 2] {
    let (s, c) = b.sin_cos();
    [c * x[0] + s * x[1], -s * x[0] + c * x[1]]
}

/// d/db of `rot(b, x)`; the second derivative is `-rot(b, x)`.
fn rot_prime(b: f64, x: [f64; 2]) -> [f64; 2] {
    let (s, c) = b.sin_cos();
    [-s * x[0] + c * x[1], -c * x[0] - s * x[1]]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn arm_length_squared() -> f64 {
    YP0 * YP0 + ZP0 * ZP0
}

/// Unit vector of the strut axis in the design pose, u0 = (M0 - T0)/|M0 - T0|.
fn strut_axis0() -> [f64; 2] {
    let d = [YM0 - YT0, ZM0 - ZT0];
    let len = d[0].hypot(d[1]);
    [d[0] / len, d[1] / len]
}

/// Strut length in the design pose, |M0 - T0|.
fn strut_length0() -> f64 {
    (YM0 - YT0).hypot(ZM0 - ZT0)
}

/// Vectors shared by the constraints, their derivatives and the strut force at one pose.
struct Kinematics {
    /// P - Q.
    w: [f64; 2],
    /// Rot(beta) (P0 - C0) and its beta-derivative.
    rp: [f64; 2],
    drp: [f64; 2],
    /// u = Rot(beta) u0 and its beta-derivative.
    u: [f64; 2],
    du: [f64; 2],
    /// M - T.
    mt: [f64; 2],
    /// Rot(beta) (T0 - C0) and its beta-derivative.
    rt: [f64; 2],
    drt: [f64; 2],
}

fn kinematics(q: &[f64; 4]) -> Kinematics {
    let b = q[BETA];
    let rp = rot(b, P_BODY);
    let rt = rot(b, T_BODY);
    let u0 = strut_axis0();
    // Q = (0, Zs) and M = (YM0, ZM0 + Zs) move with the chassis; P = C + Rot(b)(P0 - C0) and
    // T = C + Rot(b)(T0 - C0) with the wheel.
    let w = [q[Y] + rp[0], q[Z] + rp[1] - q[ZS]];
    let mt = [YM0 - q[Y] - rt[0], ZM0 + q[ZS] - q[Z] - rt[1]];
    Kinematics {
        w,
        rp,
        drp: rot_prime(b, P_BODY),
        u: rot(b, u0),
        du: rot_prime(b, u0),
        mt,
        rt,
        drt: rot_prime(b, T_BODY),
    }
}

/// The constraint residuals `[|P - Q|^2 - (YP0^2 + ZP0^2), cross(u, M - T)]`.
pub fn constraints(q: &[f64; 4]) -> [f64; 2] {
    let k = kinematics(q);
    [dot(k.w, k.w) - arm_length_squared(), cross(k.u, k.mt)]
}

/// The constraint Jacobian `G = dPhi/dq` (rows: arm, strut; columns: Zs, Y, Z, beta).
pub fn constraint_jacobian(q: &[f64; 4]) -> [[f64; 4]; 2] {
    let k = kinematics(q);
    let arm = [-2.0 * k.w[1], 2.0 * k.w[0], 2.0 * k.w[1], 2.0 * dot(k.w, k.drp)];
    // d(M - T)/dq: Zs -> (0, 1), Y -> (-1, 0), Z -> (0, -1), beta -> -Rot'(b)(T0 - C0).
    let strut = [k.u[0], k.u[1], -k.u[0], cross(k.du, k.mt) - cross(k.u, k.drt)];
    [arm, strut]
}

/// The bias `gamma` with `Phi'' = G q'' + gamma`: every term of the second time derivative of the
/// constraints that does not contain an acceleration.
pub fn constraint_bias(s: &BodyState) -> [f64; 2] {
    let k = kinematics(&s.q);
    let v = &s.v;
    let bd = v[BETA];
    // Arm: Phi = w.w - n, w' = (Y', Z' - Zs') + Rot' p b', w'' = ... - Rot p b'^2.
    let wd = [v[Y] + k.drp[0] * bd, v[Z] - v[ZS] + k.drp[1] * bd];
    let arm = 2.0 * dot(wd, wd) - 2.0 * bd * bd * dot(k.w, k.rp);
    // Strut: Phi = u x (M - T), u'' = Rot' u0 b'' - u b'^2, (M - T)'' = ... + Rot t b'^2.
    let mtd = [-v[Y] - k.drt[0] * bd, v[ZS] - v[Z] - k.drt[1] * bd];
    let strut = -bd * bd * cross(k.u, k.mt) + 2.0 * bd * cross(k.du, mtd) + bd * bd * cross(k.u, k.rt);
    [arm, strut]
}

fn mat_vec(g: &[[f64; 4]; 2], v: &[f64; 4]) -> [f64; 2] {
    [g[0].iter().zip(v).map(|(a, b)| a * b).sum(), g[1].iter().zip(v).map(|(a, b)| a * b).sum()]
}

/// The constraint velocities `Phi' = G q'`.
pub fn constraint_velocity(s: &BodyState) -> [f64; 2] {
    mat_vec(&constraint_jacobian(&s.q), &s.v)
}

/// Solves `[[a, b], [c, d]] x = rhs` by Cramer's rule.
fn solve2(a: f64, b: f64, c: f64, d: f64, rhs: [f64; 2]) -> [f64; 2] {
    let det = a * d - b * c;
    [(rhs[0] * d - b * rhs[1]) / det, (a * rhs[1] - c * rhs[0]) / det]
}

/// Strut deflection l = |M - T| - |M0 - T0| and its gradient with respect to q.
fn strut_deflection(q: &[f64; 4]) -> (f64, [f64; 4]) {
    let k = kinematics(q);
    let len = k.mt[0].hypot(k.mt[1]);
    let n = [k.mt[0] / len, k.mt[1] / len];
    (len - strut_length0(), [n[1], -n[0], -n[1], -dot(n, k.drt)])
}

fn tyre_lateral(p: &MultibodyParams, q: &[f64; 4]) -> f64 {
    q[Y] - p.r * q[BETA].sin() - YC0
}

/// Generalised applied forces on q: strut spring-damper along M-T, tyre vertical spring-damper on
/// Z - ZC0 - Zr, and the lateral tyre spring at the disc's lowest point. No gravity.
fn applied_forces(p: &MultibodyParams, s: &BodyState, zr: f64, zr_dot: f64) -> [f64; 4] {
    let q = &s.q;
    let (l, grad) = strut_deflection(q);
    let l_dot: f64 = grad.iter().zip(&s.v).map(|(a, b)| a * b).sum();
    let strut = p.ks * l + p.bs * l_dot;
    let mut f = grad.map(|g| -strut * g);
    f[Z] -= p.kt * (q[Z] - ZC0 - zr) + p.bt * (s.v[Z] - zr_dot);
    let ytl = tyre_lateral(p, q);
    f[Y] -= p.ktl * ytl;
    f[BETA] += p.ktl * ytl * p.r * q[BETA].cos();
    f
}

/// Body accelerations `q''` from the index-1 KKT system
/// `[[M, G^T], [G, 0]] [q''; lambda] = [f; -gamma - 2 a Phi' - a^2 Phi]`.
pub fn body_accelerations(p: &MultibodyParams, s: &BodyState, zr: f64, zr_dot: f64) -> [f64; 4] {
    let g = constraint_jacobian(&s.q);
    let gamma = constraint_bias(s);
    let phi = constraints(&s.q);
    let phi_dot = mat_vec(&g, &s.v);
    let f = applied_forces(p, s, zr, zr_dot);

    let mut kkt = Matrix6::<f64>::zeros();
    for (i, m) in [p.ms, p.mu, p.mu, p.ic].into_iter().enumerate() {
        kkt[(i, i)] = m;
    }
    for (r, row) in g.iter().enumerate() {
        for (c, &value) in row.iter().enumerate() {
            kkt[(4 + r, c)] = value;
            kkt[(c, 4 + r)] = value;
        }
    }
    let a = BAUMGARTE_ALPHA;
    let mut rhs = Vector6::<f64>::zeros();
    for i in 0..4 {
        rhs[i] = f[i];
    }
    for r in 0..2 {
        rhs[4 + r] = -gamma[r] - 2.0 * a * phi_dot[r] - a * a * phi[r];
    }
    let x = kkt.lu().solve(&rhs).expect("the KKT matrix is regular for every reachable pose");
    [x[0], x[1], x[2], x[3]]
}

/// The wheel pose `(yc, beta)` that satisfies both constraints for the given Zs and Zu, by Newton's
/// method from a first-order predictor, converged to machine precision.
pub fn pose(zs: f64, zu: f64) -> (f64, f64) {
    let z = ZC0 + zu;
    // Predictor: one linear step from the design pose (at which Phi = 0).
    let g0 = constraint_jacobian(&[0.0, YC0, ZC0, 0.0]);
    let rhs = [-(g0[0][ZS] * zs + g0[0][Z] * zu), -(g0[1][ZS] * zs + g0[1][Z] * zu)];
    let d = solve2(g0[0][Y], g0[0][BETA], g0[1][Y], g0[1][BETA], rhs);
    let (mut y, mut beta) = (YC0 + d[0], d[1]);

    let mut converged_once = false;
    for _ in 0..50 {
        let q = [zs, y, z, beta];
        let phi = constraints(&q);
        let g = constraint_jacobian(&q);
        let d = solve2(g[0][Y], g[0][BETA], g[1][Y], g[1][BETA], [-phi[0], -phi[1]]);
        y += d[0];
        beta += d[1];
        // Stop one iteration after the step reaches rounding level, so the last update polishes.
        if d[0].abs() <= 1e-15 && d[1].abs() <= 1e-15 {
            if converged_once {
                return (y, beta);
            }
            converged_once = true;
        }
    }
    panic!("pose did not converge at zs = {zs}, zu = {zu}");
}

/// A state consistent with both constraints at position and velocity level: the pose from
/// [`pose`] and the wheel's absolute velocities (Y', beta') from `G q' = 0` with Zs', Z' = Zu'.
pub fn consistent_state(zs: f64, zu: f64, zs_dot: f64, zu_dot: f64) -> BodyState {
    let (y, beta) = pose(zs, zu);
    let q = [zs, y, ZC0 + zu, beta];
    let g = constraint_jacobian(&q);
    let rhs = [-(g[0][ZS] * zs_dot + g[0][Z] * zu_dot), -(g[1][ZS] * zs_dot + g[1][Z] * zu_dot)];
    let d = solve2(g[0][Y], g[0][BETA], g[1][Y], g[1][BETA], rhs);
    BodyState { q, v: [zs_dot, d[0], zu_dot, d[1]] }
}

/// `[Zs'', Zu'']` of the exact model at a state given in generalized coordinates, from the DAE.
pub fn accelerations(
    p: &MultibodyParams,
    zs: f64,
    zu: f64,
    zs_dot: f64,
    zu_dot: f64,
    zr: f64,
    zr_dot: f64,
) -> [f64; 2] {
    let s = consistent_state(zs, zu, zs_dot, zu_dot);
    let a = body_accelerations(p, &s, zr, zr_dot);
    [a[ZS], a[Z]]
}

/// Outputs at a body pose `q` (docs/mcpherson.md#outputs).
pub fn body_outputs(p: &MultibodyParams, q: &[f64; 4]) -> ExactOutputs {
    let rp = rot(q[BETA], P_BODY);
    let (yp, zp) = (q[Y] + rp[0], q[Z] + rp[1]);
    ExactOutputs {
        yc: q[Y],
        beta: q[BETA],
        theta: ZP0.atan2(YP0) - (zp - q[ZS]).atan2(yp),
        l: strut_deflection(q).0,
        ytl: tyre_lateral(p, q),
    }
}

/// Outputs of the exact model at (Zs, Zu).
pub fn outputs(p: &MultibodyParams, zs: f64, zu: f64) -> ExactOutputs {
    let (y, beta) = pose(zs, zu);
    body_outputs(p, &[zs, y, ZC0 + zu, beta])
}

/// Total energy T + V of the bodies for road height `zr`, Eq. (27)–(28) with the exact kinematics.
pub fn energy(p: &MultibodyParams, s: &BodyState, zr: f64) -> f64 {
    let v = &s.v;
    let kinetic = 0.5 * (p.ms * v[ZS] * v[ZS] + p.mu * (v[Y] * v[Y] + v[Z] * v[Z]) + p.ic * v[BETA] * v[BETA]);
    let l = strut_deflection(&s.q).0;
    let zt = s.q[Z] - ZC0 - zr;
    let ytl = tyre_lateral(p, &s.q);
    let potential = 0.5 * (p.ks * l * l + p.kt * zt * zt + p.ktl * ytl * ytl);
    kinetic + potential
}

/// Adams' cubic STEP(x, x0, h0, x1, h1) and its derivative with respect to x.
pub fn adams_step(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> (f64, f64) {
    if x <= x0 {
        (h0, 0.0)
    } else if x >= x1 {
        (h1, 0.0)
    } else {
        let s = (x - x0) / (x1 - x0);
        (h0 + (h1 - h0) * s * s * (3.0 - 2.0 * s), (h1 - h0) * 6.0 * s * (1.0 - s) / (x1 - x0))
    }
}

/// The paper's road, Eq. (41) in metres: `(Zr, Zr')` at time `t` (docs/mcpherson.md#road-input).
pub fn paper_road(t: f64) -> (f64, f64) {
    let (a, da) = adams_step(t, 15.0, 0.0, 15.01, 0.05);
    let (b, db) = adams_step(t, 35.0, 0.0, 35.01, -0.05);
    (a + b, da + db)
}

/// Times at which the paper road's second derivative jumps; the integrator stops exactly there.
pub const PAPER_ROAD_BREAKPOINTS: [f64; 4] = [15.0, 15.01, 35.0, 35.01];

/// Error tolerances of the adaptive integrator (mixed absolute/relative, per component).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
}

/// Work counters of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// Why an integration stopped early.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegrationError {
    /// The step size fell below the resolution of `t`.
    StepSizeTooSmall {
        /// Time reached.
        t: f64,
        /// Rejected step size.
        h: f64,
    },
    /// More than the allowed number of steps.
    TooManySteps {
        /// Time reached.
        t: f64,
    },
}

/// Result of [`integrate`]: the final state, the states at the requested sample times, and work.
#[derive(Clone, Debug)]
pub struct Integration<const N: usize> {
    /// State at the end time.
    pub y_end: [f64; N],
    /// States at the requested sample times, in order.
    pub samples: Vec<[f64; N]>,
    /// Work counters.
    pub stats: Stats,
}

/// The Dormand–Prince 8(5,3) tableau (DOP853): E. Hairer, S. P. Nørsett, G. Wanner, *Solving
/// Ordinary Differential Equations I*, 2nd ed., Springer 1993, section II.10, with the 7th-order
/// dense output of the same authors' `dop853.f`. Rows 0–11 are the method's stages, row 12 is its
/// 8th-order solution `b`, rows 13–15 are the extra stages of the dense output. Row `i` of `A` holds
/// the `i` coefficients `a[i][0..i]`.
#[allow(clippy::excessive_precision)] // The digits are as published; rounding happens at parse.
mod dop853 {
    pub(super) const C: [f64; 16] = [
        0.0,
        0.526001519587677318785587544488e-01,
        0.789002279381515978178381316732e-01,
        0.118350341907227396726757197510,
        0.281649658092772603273242802490,
        0.333333333333333333333333333333,
        0.25,
        0.307692307692307692307692307692,
        0.651282051282051282051282051282,
        0.6,
        0.857142857142857142857142857142,
        1.0,
        1.0,
        0.1,
        0.2,
        0.777777777777777777777777777778,
    ];

    pub(super) const A: [&[f64]; 16] = [
        &[],
        &[5.26001519587677318785587544488e-2],
        &[1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2],
        &[2.95875854768068491816892993775e-2, 0.0, 8.87627564304205475450678981324e-2],
        &[
            2.41365134159266685502369798665e-1,
            0.0,
            -8.84549479328286085344864962717e-1,
            9.24834003261792003115737966543e-1,
        ],
        &[
            3.7037037037037037037037037037e-2,
            0.0,
            0.0,
            1.70828608729473871279604482173e-1,
            1.25467687566822425016691814123e-1,
        ],
        &[
            3.7109375e-2,
            0.0,
            0.0,
            1.70252211019544039314978060272e-1,
            6.02165389804559606850219397283e-2,
            -1.7578125e-2,
        ],
        &[
            3.70920001185047927108779319836e-2,
            0.0,
            0.0,
            1.70383925712239993810214054705e-1,
            1.07262030446373284651809199168e-1,
            -1.53194377486244017527936158236e-2,
            8.27378916381402288758473766002e-3,
        ],
        &[
            6.24110958716075717114429577812e-1,
            0.0,
            0.0,
            -3.36089262944694129406857109825,
            -8.68219346841726006818189891453e-1,
            2.75920996994467083049415600797e1,
            2.01540675504778934086186788979e1,
            -4.34898841810699588477366255144e1,
        ],
        &[
            4.77662536438264365890433908527e-1,
            0.0,
            0.0,
            -2.48811461997166764192642586468,
            -5.90290826836842996371446475743e-1,
            2.12300514481811942347288949897e1,
            1.52792336328824235832596922938e1,
            -3.32882109689848629194453265587e1,
            -2.03312017085086261358222928593e-2,
        ],
        &[
            -9.3714243008598732571704021658e-1,
            0.0,
            0.0,
            5.18637242884406370830023853209,
            1.09143734899672957818500254654,
            -8.14978701074692612513997267357,
            -1.85200656599969598641566180701e1,
            2.27394870993505042818970056734e1,
            2.49360555267965238987089396762,
            -3.0467644718982195003823669022,
        ],
        &[
            2.27331014751653820792359768449,
            0.0,
            0.0,
            -1.05344954667372501984066689879e1,
            -2.00087205822486249909675718444,
            -1.79589318631187989172765950534e1,
            2.79488845294199600508499808837e1,
            -2.85899827713502369474065508674,
            -8.87285693353062954433549289258,
            1.23605671757943030647266201528e1,
            6.43392746015763530355970484046e-1,
        ],
        &[
            5.42937341165687622380535766363e-2,
            0.0,
            0.0,
            0.0,
            0.0,
            4.45031289275240888144113950566,
            1.89151789931450038304281599044,
            -5.8012039600105847814672114227,
            3.1116436695781989440891606237e-1,
            -1.52160949662516078556178806805e-1,
            2.01365400804030348374776537501e-1,
            4.47106157277725905176885569043e-2,
        ],
        &[
            5.61675022830479523392909219681e-2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            2.53500210216624811088794765333e-1,
            -2.46239037470802489917441475441e-1,
            -1.24191423263816360469010140626e-1,
            1.5329179827876569731206322685e-1,
            8.20105229563468988491666602057e-3,
            7.56789766054569976138603589584e-3,
            -8.298e-3,
        ],
        &[
            3.18346481635021405060768473261e-2,
            0.0,
            0.0,
            0.0,
            0.0,
            2.83009096723667755288322961402e-2,
            5.35419883074385676223797384372e-2,
            -5.49237485713909884646569340306e-2,
            0.0,
            0.0,
            -1.08347328697249322858509316994e-4,
            3.82571090835658412954920192323e-4,
            -3.40465008687404560802977114492e-4,
            1.41312443674632500278074618366e-1,
        ],
        &[
            -4.28896301583791923408573538692e-1,
            0.0,
            0.0,
            0.0,
            0.0,
            -4.69762141536116384314449447206,
            7.68342119606259904184240953878,
            4.06898981839711007970213554331,
            3.56727187455281109270669543021e-1,
            0.0,
            0.0,
            0.0,
            -1.39902416515901462129418009734e-3,
            2.9475147891527723389556272149,
            -9.15095847217987001081870187138,
        ],
    ];

    /// The 8th-order weights, row 12 of `A`.
    pub(super) const B: &[f64] = A[12];

    /// b - bhat3 on stages 0..12: the 3rd-order error estimator, b minus the embedded weights
    /// bhh1 = 0.2440944881889763779527559055, bhh2 = 0.7338466882816118573413617415,
    /// bhh3 = 0.2205882352941176470588235294e-1 on stages 0, 8 and 11.
    pub(super) fn e3() -> [f64; 12] {
        let mut e = [0.0; 12];
        e.copy_from_slice(B);
        e[0] -= 0.244094488188976377952755905512;
        e[8] -= 0.733846688281611857341361741547;
        e[11] -= 0.220588235294117647058823529412e-1;
        e
    }

    /// The 5th-order error estimator on stages 0..12.
    pub(super) const E5: [f64; 12] = [
        0.1312004499419488073250102996e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.1225156446376204440720569753e1,
        -0.4957589496572501915214079952,
        0.1664377182454986536961530415e1,
        -0.3503288487499736816886487290,
        0.3341791187130174790297318841,
        0.8192320648511571246570742613e-1,
        -0.2235530786388629525884427845e-1,
    ];

    /// The dense-output coefficients of the 4th to 7th interpolation terms, on all 16 stages.
    pub(super) const D: [[f64; 16]; 4] = [
        [
            -0.84289382761090128651353491142e1,
            0.0,
            0.0,
            0.0,
            0.0,
            0.56671495351937776962531783590,
            -0.30689499459498916912797304727e1,
            0.23846676565120698287728149680e1,
            0.21170345824450282767155149946e1,
            -0.87139158377797299206789907490,
            0.22404374302607882758541771650e1,
            0.63157877876946881815570249290,
            -0.88990336451333310820698117400e-1,
            0.18148505520854727256656404962e2,
            -0.91946323924783554000451984436e1,
            -0.44360363875948939664310572000e1,
        ],
        [
            0.10427508642579134603413151009e2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.24228349177525818288430175319e3,
            0.16520045171727028198505394887e3,
            -0.37454675472269020279518312152e3,
            -0.22113666853125306036270938578e2,
            0.77334326684722638389603898808e1,
            -0.30674084731089398182061213626e2,
            -0.93321305264302278729567221706e1,
            0.15697238121770843886131091075e2,
            -0.31139403219565177677282850411e2,
            -0.93529243588444783865713862664e1,
            0.35816841486394083752465898540e2,
        ],
        [
            0.19985053242002433820987653617e2,
            0.0,
            0.0,
            0.0,
            0.0,
            -0.38703730874935176555105901742e3,
            -0.18917813819516756882830838328e3,
            0.52780815920542364900561016686e3,
            -0.11573902539959630126141871134e2,
            0.68812326946963000169666922661e1,
            -0.10006050966910838403183860980e1,
            0.77771377980534432092869265740,
            -0.27782057523535084065932004339e1,
            -0.60196695231264120758267380846e2,
            0.84320405506677161018159903784e2,
            0.11992291136182789328035130030e2,
        ],
        [
            -0.25693933462703749003312586129e2,
            0.0,
            0.0,
            0.0,
            0.0,
            -0.15418974869023643374053993627e3,
            -0.23152937917604549567536039109e3,
            0.35763911791061412378285349910e3,
            0.93405324183624310003907691704e2,
            -0.37458323136451633156875139351e2,
            0.10409964950896230045147246184e3,
            0.29840293426660503123344363579e2,
            -0.43533456590011143754432175058e2,
            0.96324553959188282948394950600e2,
            -0.39177261675615439165231486172e2,
            -0.14972683625798562581422125276e3,
        ],
    ];
}

/// The DOP853 coefficients as plain data, for order-condition tests.
#[derive(Clone, Copy, Debug)]
pub struct Tableau {
    /// Nodes of all 16 stages.
    pub c: [f64; 16],
    /// Row `i` holds `a[i][0..i]`.
    pub a: [&'static [f64]; 16],
    /// 8th-order weights on stages 0..12.
    pub b: &'static [f64],
    /// 3rd-order error estimator.
    pub e3: [f64; 12],
    /// 5th-order error estimator.
    pub e5: [f64; 12],
}

/// The DOP853 tableau used by [`integrate`].
pub fn dop853_tableau() -> Tableau {
    Tableau { c: dop853::C, a: dop853::A, b: dop853::B, e3: dop853::e3(), e5: dop853::E5 }
}

/// `y + h * sum_j a[j] k[j]`.
fn combine<const N: usize>(y: &[f64; N], h: f64, a: &[f64], k: &[[f64; N]]) -> [f64; N] {
    let mut out = *y;
    for n in 0..N {
        let mut acc = 0.0;
        for (aj, kj) in a.iter().zip(k) {
            acc += aj * kj[n];
        }
        out[n] += h * acc;
    }
    out
}

fn scaled_rms<const N: usize>(x: &[f64; N], scale: &[f64; N]) -> f64 {
    (x.iter().zip(scale).map(|(a, s)| (a / s).powi(2)).sum::<f64>() / N as f64).sqrt()
}

/// Hairer's starting step size (HNW I, section II.4).
fn initial_step<const N: usize>(
    f: &mut dyn FnMut(f64, &[f64; N]) -> [f64; N],
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    tol: Tolerances,
    span: f64,
) -> f64 {
    let scale = y.map(|v| tol.atol + tol.rtol * v.abs());
    let d0 = scaled_rms(y, &scale);
    let d1 = scaled_rms(f0, &scale);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 }.min(span);
    let y1 = combine(y, h0, &[1.0], std::slice::from_ref(f0));
    let f1 = f(t + h0, &y1);
    let mut diff = [0.0; N];
    for n in 0..N {
        diff[n] = f1[n] - f0[n];
    }
    let d2 = scaled_rms(&diff, &scale) / h0;
    let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(1.0 / 8.0) };
    (100.0 * h0).min(h1).min(span)
}

/// Evaluates the 7th-order DOP853 interpolant of one step at `x = (t - t_old)/h` in `[0, 1]`.
fn dense_eval<const N: usize>(y_old: &[f64; N], r: &[[f64; N]; 7], x: f64) -> [f64; N] {
    let mut out = [0.0; N];
    for n in 0..N {
        let mut acc = 0.0;
        for (i, ri) in r.iter().enumerate().rev() {
            acc += ri[n];
            acc *= if i % 2 == 0 { x } else { 1.0 - x };
        }
        out[n] = y_old[n] + acc;
    }
    out
}

const MAX_STEPS: usize = 5_000_000;

/// Integrates `y' = f(t, y)` from `t0` to `t_end` with DOP853 and step-size control.
///
/// Every time in `breakpoints` that lies in `(t0, t_end)` is hit exactly by a step end, so a
/// right-hand side that is smooth only between breakpoints is never stepped across a kink.
/// `samples` (ascending, within `[t0, t_end]`) are filled by the dense output.
pub fn integrate<const N: usize>(
    f: &mut dyn FnMut(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    breakpoints: &[f64],
    samples: &[f64],
    tol: Tolerances,
) -> Result<Integration<N>, IntegrationError> {
    use dop853::{A, B, C, D, E5};
    let e3 = dop853::e3();
    let mut stats = Stats::default();
    let mut out = Vec::with_capacity(samples.len());
    let mut next_sample = 0;
    while next_sample < samples.len() && samples[next_sample] <= t0 {
        out.push(y0);
        next_sample += 1;
    }

    let mut ends: Vec<f64> = breakpoints.iter().copied().filter(|&b| b > t0 && b < t_end).collect();
    ends.sort_by(f64::total_cmp);
    ends.push(t_end);

    let mut t = t0;
    let mut y = y0;
    let mut k = [[0.0; N]; 16];
    k[0] = f(t, &y);
    stats.evaluations += 1;
    let mut h = initial_step(f, t, &y, &k[0], tol, t_end - t0);
    stats.evaluations += 1;
    let mut last_rejected = false;

    for &te in &ends {
        while t < te {
            if stats.accepted + stats.rejected >= MAX_STEPS {
                return Err(IntegrationError::TooManySteps { t });
            }
            // Land exactly on the segment end; avoid leaving a sliver shorter than 1% of h.
            let reaches_end = t + 1.01 * h >= te;
            let h_step = if reaches_end { te - t } else { h };
            if h_step <= 16.0 * f64::EPSILON * t.abs().max(1.0) {
                return Err(IntegrationError::StepSizeTooSmall { t, h: h_step });
            }

            for i in 1..12 {
                let yi = combine(&y, h_step, A[i], &k[..i]);
                k[i] = f(t + C[i] * h_step, &yi);
            }
            stats.evaluations += 11;
            let y_new = combine(&y, h_step, B, &k[..12]);

            let mut err5 = 0.0;
            let mut err3 = 0.0;
            for n in 0..N {
                let scale = tol.atol + tol.rtol * y[n].abs().max(y_new[n].abs());
                let (mut a5, mut a3) = (0.0, 0.0);
                for j in 0..12 {
                    a5 += E5[j] * k[j][n];
                    a3 += e3[j] * k[j][n];
                }
                err5 += (a5 / scale).powi(2);
                err3 += (a3 / scale).powi(2);
            }
            let err =
                if err5 == 0.0 && err3 == 0.0 { 0.0 } else { h_step * err5 / ((err5 + 0.01 * err3) * N as f64).sqrt() };
            if !err.is_finite() || err > 1.0 {
                let factor = if err.is_finite() { (0.9 * err.powf(-1.0 / 8.0)).max(0.2) } else { 0.2 };
                h = h_step * factor;
                last_rejected = true;
                stats.rejected += 1;
                continue;
            }

            let t_new = if reaches_end { te } else { t + h_step };
            k[12] = f(t_new, &y_new);
            stats.evaluations += 1;

            if next_sample < samples.len() && samples[next_sample] <= t_new {
                for s in 13..16 {
                    let yi = combine(&y, h_step, A[s], &k[..s]);
                    k[s] = f(t + C[s] * h_step, &yi);
                }
                stats.evaluations += 3;
                let mut r = [[0.0; N]; 7];
                for n in 0..N {
                    let dy = y_new[n] - y[n];
                    r[0][n] = dy;
                    r[1][n] = h_step * k[0][n] - dy;
                    r[2][n] = 2.0 * dy - h_step * (k[12][n] + k[0][n]);
                }
                for (i, d) in D.iter().enumerate() {
                    for n in 0..N {
                        r[3 + i][n] = h_step * d.iter().zip(&k).map(|(a, kj)| a * kj[n]).sum::<f64>();
                    }
                }
                while next_sample < samples.len() && samples[next_sample] <= t_new {
                    let x = (samples[next_sample] - t) / h_step;
                    out.push(dense_eval(&y, &r, x));
                    next_sample += 1;
                }
            }

            let mut factor = if err == 0.0 { 10.0 } else { (0.9 * err.powf(-1.0 / 8.0)).min(10.0) };
            if last_rejected {
                factor = factor.min(1.0);
            }
            // After a step shortened to reach a breakpoint, keep the longer proposal.
            h = if reaches_end && h_step < h { h.max(h_step * factor) } else { h_step * factor };
            last_rejected = false;
            stats.accepted += 1;
            t = t_new;
            y = y_new;
            k[0] = k[12];
        }
    }

    Ok(Integration { y_end: y, samples: out, stats })
}

/// A simulated trajectory of the multibody model.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// State at the end time.
    pub end: BodyState,
    /// States at the requested sample times.
    pub samples: Vec<BodyState>,
    /// Work counters of the integrator.
    pub stats: Stats,
}

fn to_body(y: &[f64; 8]) -> BodyState {
    BodyState { q: [y[0], y[1], y[2], y[3]], v: [y[4], y[5], y[6], y[7]] }
}

/// Simulates the DAE from `initial` over `[t0, t_end]` for road `road(t) -> (Zr, Zr')`.
///
/// `breakpoints` are the road's kinks (for the paper road, [`PAPER_ROAD_BREAKPOINTS`]); the states
/// at `samples` come from the integrator's dense output.
#[allow(clippy::too_many_arguments)] // Mirrors `integrate`, plus the model and its road.
pub fn simulate(
    p: &MultibodyParams,
    road: &dyn Fn(f64) -> (f64, f64),
    initial: BodyState,
    t0: f64,
    t_end: f64,
    breakpoints: &[f64],
    samples: &[f64],
    tol: Tolerances,
) -> Result<Trajectory, IntegrationError> {
    let mut rhs = |t: f64, y: &[f64; 8]| -> [f64; 8] {
        let s = to_body(y);
        let (zr, zr_dot) = road(t);
        let a = body_accelerations(p, &s, zr, zr_dot);
        [y[4], y[5], y[6], y[7], a[0], a[1], a[2], a[3]]
    };
    let mut y0 = [0.0; 8];
    y0[..4].copy_from_slice(&initial.q);
    y0[4..].copy_from_slice(&initial.v);
    let run = integrate(&mut rhs, t0, y0, t_end, breakpoints, samples, tol)?;
    Ok(Trajectory { end: to_body(&run.y_end), samples: run.samples.iter().map(to_body).collect(), stats: run.stats })
}
