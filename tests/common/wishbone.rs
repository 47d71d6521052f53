//! Independent absolute-coordinate reference for the double-wishbone (short-long arm) quarter car of
//! tests/double_wishbone.rs: the chassis and the wheel assembly as two bodies in `q = (zs, Y, Z, beta)`
//! with the mass `diag(ms, mu, mu, IC)`, held by the two arm-length constraints through Lagrange
//! multipliers; the pose by Newton's method, velocities and accelerations from the constrained
//! Lagrange equations solved with nalgebra. Nothing here is shared with the project: the hardpoints
//! and parameters of the declaration are written out again.
//!
//! # Frame and bodies
//!
//! The frame of docs/mcpherson.md: `y` lateral, positive outboard, `z` up, fixed to the ground, its
//! origin at the design position of the lower-arm inner pivot `A`. The chassis only translates
//! vertically and carries `A = (0, zs)`, the upper-arm inner pivot `D = (YD0, ZD0 + zs)` and the
//! coil-over mount `K = (YK0, ZK0 + zs)`. The wheel assembly (knuckle, hub, wheel) is a rigid body with
//! the wheel centre `C = (Y, Z)`, `Z = ZC0 + zu`, and the camber `beta` of docs/mcpherson.md: a body
//! point moves as `X = C + Rot(beta) (X0 - C0)`, `Rot(b) = [[cos b, sin b], [-sin b, cos b]]`, so
//! `beta > 0` tilts the top of the wheel outboard. It carries the lower ball joint `B` and the upper
//! ball joint `E`. Both arms are massless.
//!
//! # Hardpoints (our own choosing)
//!
//! A passenger-car short-long-arm front suspension, design positions in m:
//!
//! | point | meaning | y | z |
//! |---|---|---|---|
//! | A | lower-arm inner pivot (origin), chassis | 0 | 0 |
//! | B | lower ball joint, wheel assembly | 0.375 | -0.035 |
//! | D | upper-arm inner pivot, chassis | 0.056 | 0.248 |
//! | E | upper ball joint, wheel assembly | 0.325 | 0.265 |
//! | C | wheel centre, wheel assembly | 0.46 | 0.10 |
//! | K | coil-over top mount, chassis | 0.24 | 0.47 |
//!
//! The reasoning: the wheel centre sits one tyre radius (0.30 m) above the ground, which puts the ground at `z = -0.20`
//! and the lower inner pivot 0.20 m above it. The lower arm is 0.377 m long and falls 5.3 degrees outboard; the upper
//! arm is shorter, 0.270 m (ratio 0.72), and rises 3.7 degrees outboard, so the arm lines meet 1.56 m inboard of `A` (a
//! front-view swing arm of about 2 m), which gives a camber gain of about -0.7 degrees per 25 mm of bump at design and
//! a roll centre 132 mm above the ground. The 9 degrees between the arms keep them from turning parallel before 0.159 m
//! of rebound, beyond the declared travel (the instant centre is 5.3 m inboard at -0.12 m and 0.70 m at +0.12 m). The
//! kingpin `B-E` leans 9.5 degrees inboard with a scrub radius of 58 mm at the ground, and `B` lies 0.16 m from `C`,
//! inside a 16-inch rim. The coil-over runs from the spring seat `S`, 0.7 of the way from `A` to `B` on the lower arm,
//! up to `K` (0.495 m, 2.6 degrees from vertical, passing between the two legs of the upper wishbone): a motion ratio
//! of about -0.67 and a wheel rate of 16.9 kN/m for a 38 kN/m spring (a body frequency of 1.0 Hz with the Table II
//! masses). The vehicle centreline, for the roll centre, is at `y = -0.31` (a track of 1.54 m).
//!
//! The masses, the tyre and the wheel-assembly inertia are those of Table II of docs/mcpherson.md; the coil-over
//! spring (38000 N/m) and damper (3000 N s/m) are ours, chosen for the wheel rate above.
//!
//! # Constraints
//!
//! ```text
//! lower arm:  |B - A|^2 = |B0 - A0|^2        upper arm:  |E - D|^2 = |E0 - D0|^2
//! ```
//!
//! Each is `Phi = |w|^2 - L^2` with `w = P - H`, `P = C + Rot(beta) p` a wheel point (`p = P0 - C0`) and
//! `H = H0 + (0, zs)` a chassis point. Its Jacobian row is `2 w . dw/dq`, with `dw/dzs = (0, -1)`,
//! `dw/dY = (1, 0)`, `dw/dZ = (0, 1)`, `dw/dbeta = Rot'(beta) p`. With
//! `w' = (Y', Z' - zs') + Rot'(beta) p beta'` and `Rot'' = -Rot`, the second time derivative is
//! `Phi'' = G q'' + gamma` with the bias `gamma = 2 |w'|^2 - 2 beta'^2 w . Rot(beta) p`.
//!
//! # Equations of motion
//!
//! `[[M, G^T], [G, 0]] [q''; lambda] = [f; -gamma]`, `M = diag(ms, mu, mu, IC)`, at a state that
//! satisfies the constraints at position and velocity level (pose by Newton, wheel velocities from
//! `G q' = 0`). The applied forces `f = -dV/dq - dD/dq'`:
//!
//! * the coil-over, `l = |K - S| - |K0 - S0|` with `S = (1 - lambda) A + lambda B`: `f -= (ks l + bs l') grad l`,
//!   where with `v = K - S`, `n = v/|v|`: `grad l = n . dv/dq`, `dv/dzs = (0, lambda)`, `dv/dY = (-lambda, 0)`,
//!   `dv/dZ = (0, -lambda)`, `dv/dbeta = -lambda Rot'(beta) b` (`b = B0 - C0`);
//! * the tyre, vertical `f_Z -= kt (Z - ZC0 - zr) + bt (Z' - zr')` and lateral at the lowest point of the
//!   wheel disc, `Ytl = Y - R sin beta - YC0`: `f_Y -= ktl Ytl`, `f_beta += ktl Ytl R cos beta`.
//!
//! # Kinematic outputs
//!
//! Along the wheel travel with the chassis fixed, `q(zu) = (zs, Y, ZC0 + zu, beta)`:
//! `q' = (0, Y', 1, beta')` from `G q' = 0`, and `q'' = (0, Y'', 0, beta'')` from `G q'' = -gamma(q')`. The
//! spring length `|v|` has `|v|' = n . v'` and `|v|'' = (|v'|^2 - (n . v')^2)/|v| + n . v''` with
//! `v' = -lambda B'`, `v'' = -lambda B''`, `B' = (Y', 1) + Rot'(beta) b beta'`,
//! `B'' = (Y'', 0) + Rot'(beta) b beta'' - Rot(beta) b beta'^2`. Motion ratio `l'`, wheel rate
//! `ks (l'^2 + l l'')`. The instant centre of the wheel assembly relative to the chassis is where the
//! arm lines `A-B` and `D-E` meet; the roll centre is where the line from the contact point
//! `CP = C - R (sin beta, cos beta)` through the instant centre crosses the centreline, and its height is
//! taken above `CP`. Written with the instant centre in homogeneous coordinates (`u = B - A`,
//! `w = E - D`, `W = u x w`, `t = (D - A) x w`, instant centre `(t u_y, zs W + t u_z)/W`):
//!
//! ```text
//! rc_height = (zs W + t u_z - CP_z W) (YCL - CP_y) / (t u_y - CP_y W),
//! ```
//!
//! which stays finite when the arms are parallel (`W = 0`).

use nalgebra::{Matrix2, Matrix6, Vector2, Vector6};

/// Wheel centre C, lateral \[m\].
pub const YC0: f64 = 0.46;
/// Wheel centre C, vertical \[m\].
pub const ZC0: f64 = 0.10;
/// Lower ball joint B, lateral \[m\].
pub const YB0: f64 = 0.375;
/// Lower ball joint B, vertical \[m\].
pub const ZB0: f64 = -0.035;
/// Upper-arm inner pivot D, lateral \[m\].
pub const YD0: f64 = 0.056;
/// Upper-arm inner pivot D, vertical \[m\].
pub const ZD0: f64 = 0.248;
/// Upper ball joint E, lateral \[m\].
pub const YE0: f64 = 0.325;
/// Upper ball joint E, vertical \[m\].
pub const ZE0: f64 = 0.265;
/// Coil-over top mount K, lateral \[m\].
pub const YK0: f64 = 0.24;
/// Coil-over top mount K, vertical \[m\].
pub const ZK0: f64 = 0.47;
/// The spring seat S as a fraction of the way from A to B.
pub const SEAT: f64 = 0.7;
/// Lateral position of the vehicle centreline \[m\].
pub const YCL: f64 = -0.31;

/// Index of zs in `q`.
const ZS: usize = 0;
/// Index of the wheel centre's lateral position Y in `q`.
const Y: usize = 1;
/// Index of the wheel centre's height Z in `q`.
const Z: usize = 2;
/// Index of the camber beta in `q`.
const BETA: usize = 3;

/// Model parameters (SI units), the defaults of the declaration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Sprung mass \[kg\].
    pub ms: f64,
    /// Unsprung mass \[kg\].
    pub mu: f64,
    /// Coil-over spring \[N/m\].
    pub ks: f64,
    /// Coil-over damper \[N s/m\].
    pub bs: f64,
    /// Tyre vertical stiffness \[N/m\].
    pub kt: f64,
    /// Tyre lateral stiffness \[N/m\].
    pub ktl: f64,
    /// Tyre vertical damping \[N s/m\].
    pub bt: f64,
    /// Tyre radius \[m\].
    pub r: f64,
    /// Wheel-assembly inertia about the wheel centre \[kg m^2\].
    pub ic: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            ms: 439.4,
            mu: 42.3,
            ks: 38000.0,
            bs: 3000.0,
            kt: 310000.0,
            ktl: 190000.0,
            bt: 3100.0,
            r: 0.3,
            ic: 1.0,
        }
    }
}

/// One arm: a wheel point at a fixed distance from a chassis point.
struct Arm {
    /// The ball joint relative to the wheel centre, `P0 - C0`.
    body: [f64; 2],
    /// The inner pivot's design position.
    pivot: [f64; 2],
}

impl Arm {
    fn length_squared(&self) -> f64 {
        (YC0 + self.body[0] - self.pivot[0]).powi(2) + (ZC0 + self.body[1] - self.pivot[1]).powi(2)
    }
}

const ARMS: [Arm; 2] =
    [Arm { body: [YB0 - YC0, ZB0 - ZC0], pivot: [0.0, 0.0] }, Arm { body: [YE0 - YC0, ZE0 - ZC0], pivot: [YD0, ZD0] }];

fn rot(b: f64, x: [f64; 2]) -> [f64; 2] {
    let (s, c) = b.sin_cos();
    [c * x[0] + s * x[1], -s * x[0] + c * x[1]]
}

fn rot_prime(b: f64, x: [f64; 2]) -> [f64; 2] {
    let (s, c) = b.sin_cos();
    [-s * x[0] + c * x[1], -c * x[0] - s * x[1]]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// `w = P - H` of an arm.
fn arm_vector(arm: &Arm, q: &[f64; 4]) -> [f64; 2] {
    let p = rot(q[BETA], arm.body);
    [q[Y] + p[0] - arm.pivot[0], q[Z] + p[1] - arm.pivot[1] - q[ZS]]
}

/// The constraint residuals `|w|^2 - L^2` of the lower and the upper arm.
pub fn constraints(q: &[f64; 4]) -> [f64; 2] {
    ARMS.each_ref().map(|arm| {
        let w = arm_vector(arm, q);
        dot(w, w) - arm.length_squared()
    })
}

/// The constraint Jacobian `G = dPhi/dq` (rows: lower, upper arm; columns: zs, Y, Z, beta).
pub fn jacobian(q: &[f64; 4]) -> [[f64; 4]; 2] {
    ARMS.each_ref().map(|arm| {
        let w = arm_vector(arm, q);
        [-2.0 * w[1], 2.0 * w[0], 2.0 * w[1], 2.0 * dot(w, rot_prime(q[BETA], arm.body))]
    })
}

/// The bias `gamma` of `Phi'' = G q'' + gamma` at positions `q` and velocities `v`.
pub fn bias(q: &[f64; 4], v: &[f64; 4]) -> [f64; 2] {
    ARMS.each_ref().map(|arm| {
        let w = arm_vector(arm, q);
        let dp = rot_prime(q[BETA], arm.body);
        let wd = [v[Y] + dp[0] * v[BETA], v[Z] - v[ZS] + dp[1] * v[BETA]];
        2.0 * dot(wd, wd) - 2.0 * v[BETA] * v[BETA] * dot(w, rot(q[BETA], arm.body))
    })
}

/// Solves `G_dep x = -(G_indep v_indep) + extra` for the wheel's lateral and camber rates.
fn dependent_rates(g: &[[f64; 4]; 2], rhs: [f64; 2]) -> [f64; 2] {
    let m = Matrix2::new(g[0][Y], g[0][BETA], g[1][Y], g[1][BETA]);
    let x = m.lu().solve(&Vector2::new(rhs[0], rhs[1])).expect("the pose Jacobian is regular over the travel");
    [x[0], x[1]]
}

/// The wheel pose `(Y, beta)` at `(zs, zu)`: Newton's method from the design pose, iterated until the
/// step is at rounding level and then once more.
pub fn pose(zs: f64, zu: f64) -> (f64, f64) {
    let (mut y, mut beta) = (YC0, 0.0);
    let mut polished = false;
    for _ in 0..50 {
        let q = [zs, y, ZC0 + zu, beta];
        let phi = constraints(&q);
        let d = dependent_rates(&jacobian(&q), [-phi[0], -phi[1]]);
        y += d[0];
        beta += d[1];
        if d[0].abs() <= 1e-15 && d[1].abs() <= 1e-15 {
            if polished {
                return (y, beta);
            }
            polished = true;
        }
    }
    panic!("the wishbone pose did not converge at zs = {zs}, zu = {zu}");
}

/// Absolute positions and velocities `(q, v)` consistent with both constraints: the pose, and the
/// wheel rates from `G v = 0` with `v_zs = zs_dot`, `v_Z = zu_dot`.
pub fn consistent_state(zs: f64, zu: f64, zs_dot: f64, zu_dot: f64) -> ([f64; 4], [f64; 4]) {
    let (y, beta) = pose(zs, zu);
    let q = [zs, y, ZC0 + zu, beta];
    let g = jacobian(&q);
    let d = dependent_rates(&g, [0, 1].map(|r| -(g[r][ZS] * zs_dot + g[r][Z] * zu_dot)));
    (q, [zs_dot, d[0], zu_dot, d[1]])
}

/// The coil-over: `v = K - S`, its length `|v|`, and `dv/dq` per coordinate.
fn coil_over(q: &[f64; 4]) -> ([f64; 2], f64, [[f64; 2]; 4]) {
    let b = rot(q[BETA], [YB0 - YC0, ZB0 - ZC0]);
    let (yb, zb) = (q[Y] + b[0], q[Z] + b[1]);
    // S = (1 - SEAT) A + SEAT B with A = (0, zs); K = (YK0, ZK0 + zs).
    let s = [SEAT * yb, (1.0 - SEAT) * q[ZS] + SEAT * zb];
    let v = [YK0 - s[0], ZK0 + q[ZS] - s[1]];
    let db = rot_prime(q[BETA], [YB0 - YC0, ZB0 - ZC0]);
    let dv = [[0.0, SEAT], [-SEAT, 0.0], [0.0, -SEAT], [-SEAT * db[0], -SEAT * db[1]]];
    (v, v[0].hypot(v[1]), dv)
}

fn spring_free_length() -> f64 {
    (YK0 - SEAT * YB0).hypot(ZK0 - SEAT * ZB0)
}

/// Spring deflection `l = |K - S| - |K0 - S0|` and its gradient with respect to `q`.
fn spring(q: &[f64; 4]) -> (f64, [f64; 4]) {
    let (v, len, dv) = coil_over(q);
    let n = [v[0] / len, v[1] / len];
    (len - spring_free_length(), dv.map(|d| dot(n, d)))
}

/// The potential energy `1/2 ks l^2 + 1/2 kt (Z - ZC0 - zr)^2 + 1/2 ktl Ytl^2` at absolute positions.
pub fn potential(p: &Params, q: &[f64; 4], zr: f64) -> f64 {
    let (l, _) = spring(q);
    let ytl = q[Y] - p.r * q[BETA].sin() - YC0;
    0.5 * p.ks * l * l + 0.5 * p.kt * (q[Z] - ZC0 - zr).powi(2) + 0.5 * p.ktl * ytl * ytl
}

/// The generalized applied forces on `q`: `-dV/dq - dD/dq'`.
pub fn applied_forces(p: &Params, q: &[f64; 4], v: &[f64; 4], zr: f64, zr_dot: f64) -> [f64; 4] {
    let (l, grad) = spring(q);
    let l_dot: f64 = grad.iter().zip(v).map(|(a, b)| a * b).sum();
    let strut = p.ks * l + p.bs * l_dot;
    let mut f = grad.map(|g| -strut * g);
    f[Z] -= p.kt * (q[Z] - ZC0 - zr) + p.bt * (v[Z] - zr_dot);
    let ytl = q[Y] - p.r * q[BETA].sin() - YC0;
    f[Y] -= p.ktl * ytl;
    f[BETA] += p.ktl * ytl * p.r * q[BETA].cos();
    f
}

/// `[zs_ddot, zu_ddot]` from the constrained Lagrange equations at a state in generalized coordinates.
pub fn accelerations(p: &Params, zs: f64, zu: f64, zs_dot: f64, zu_dot: f64, zr: f64, zr_dot: f64) -> [f64; 2] {
    let (q, v) = consistent_state(zs, zu, zs_dot, zu_dot);
    let g = jacobian(&q);
    let gamma = bias(&q, &v);
    let f = applied_forces(p, &q, &v, zr, zr_dot);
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
    let rhs = Vector6::new(f[0], f[1], f[2], f[3], -gamma[0], -gamma[1]);
    let x = kkt.lu().solve(&rhs).expect("the constrained mass matrix is regular over the travel");
    [x[ZS], x[Z]]
}

/// The kinematic outputs of the declaration at one pose, chassis fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outputs {
    /// Wheel-centre lateral position `Y` \[m\].
    pub yc: f64,
    /// Camber \[rad\].
    pub beta: f64,
    /// Track change at the contact point, `Y - R sin beta - YC0` \[m\].
    pub ytl: f64,
    /// Wheel-centre lateral shift `Y - YC0` \[m\].
    pub yc_shift: f64,
    /// Roll-centre height above the contact point \[m\].
    pub rc_height: f64,
    /// Coil-over deflection \[m\].
    pub l: f64,
    /// `dl/dzu` \[m/m\].
    pub motion_ratio: f64,
    /// `d^2(1/2 ks l^2)/dzu^2` \[N/m\].
    pub wheel_rate: f64,
}

/// The outputs at `(zs, zu)`, from the pose and its first two derivatives along the wheel travel.
pub fn outputs(p: &Params, zs: f64, zu: f64) -> Outputs {
    let (q, dq) = consistent_state(zs, zu, 0.0, 1.0);
    let beta = q[BETA];
    let g = jacobian(&q);
    let gamma = bias(&q, &dq);
    let dd = dependent_rates(&g, [-gamma[0], -gamma[1]]);
    // Spring deflection and its derivatives along the travel.
    let (v, len, _) = coil_over(&q);
    let n = [v[0] / len, v[1] / len];
    let b = [YB0 - YC0, ZB0 - ZC0];
    let (rb, drb) = (rot(beta, b), rot_prime(beta, b));
    let db = [dq[Y] + drb[0] * dq[BETA], 1.0 + drb[1] * dq[BETA]];
    let ddb = [dd[0] + drb[0] * dd[1] - rb[0] * dq[BETA].powi(2), drb[1] * dd[1] - rb[1] * dq[BETA].powi(2)];
    let dv = [-SEAT * db[0], -SEAT * db[1]];
    let ddv = [-SEAT * ddb[0], -SEAT * ddb[1]];
    let dlen = dot(n, dv);
    let ddlen = (dot(dv, dv) - dlen * dlen) / len + dot(n, ddv);
    let l = len - spring_free_length();
    // Roll centre, the instant centre in homogeneous coordinates.
    let u = arm_vector(&ARMS[0], &q);
    let w = arm_vector(&ARMS[1], &q);
    let big_w = cross(u, w);
    let t = cross([YD0, ZD0], w);
    let cp = [q[Y] - p.r * beta.sin(), q[Z] - p.r * beta.cos()];
    let rc_height = (zs * big_w + t * u[1] - cp[1] * big_w) * (YCL - cp[0]) / (t * u[0] - cp[0] * big_w);
    Outputs {
        yc: q[Y],
        beta,
        ytl: q[Y] - p.r * beta.sin() - YC0,
        yc_shift: q[Y] - YC0,
        rc_height,
        l,
        motion_ratio: dlen,
        wheel_rate: p.ks * (dlen * dlen + l * ddlen),
    }
}
