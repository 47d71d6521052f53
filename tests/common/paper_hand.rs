//! Hand-written reference for the paper model of Hurel, Mandow & García-Cerezo (2012): the printed
//! Eq. (37) and (40) taken literally, and their exact limit at Zs = 0 (docs/mcpherson.md#the-paper-model).
//!
//! Two independent forms are kept on purpose:
//!
//! * [`accelerations`] and [`outputs`] evaluate the regrouped constants a' … u', A, C, E, F and the
//!   printed equations in floating point with no cancellation. `L = L1 sin(theta0)` and
//!   `m = -L1 cos(theta0)` are formed with trigonometry, as the paper defines them, so `a'` is about
//!   1e-18 instead of 0 and `S = a' + b' Zs` vanishes at Zs = 0: the printed formulas are 0/0 there
//!   (docs/mcpherson.md#cancelling-the-removable-singularity) and lose precision as Zs → 0.
//! * [`limit_accelerations`] and [`limit_outputs`] use the exact rational limit derived by hand from
//!   section 8 (theta = Zs/YP0, beta = Zu/e, constant mass matrix). It is valid at every state and
//!   equals the printed formulas wherever those are well conditioned.
//!
//! This file shares no code with the project or with the multibody reference.

/// Table I key points at the initial state \[m\], with the signs of docs/mcpherson.md#table-i-hardpoints.
pub mod table1 {
    /// Wheel centre C, lateral.
    pub const YC0: f64 = 0.4279;
    /// Wheel centre C, vertical.
    pub const ZC0: f64 = 0.0388;
    /// Ball joint P, lateral.
    pub const YP0: f64 = 0.2490;
    /// Ball joint P, vertical.
    pub const ZP0: f64 = -0.0608;
    /// Strut top mount M, lateral.
    pub const YM0: f64 = 0.2049;
    /// Strut top mount M, vertical.
    pub const ZM0: f64 = 0.5249;
}

use table1::{YC0, YM0, YP0, ZC0, ZM0, ZP0};

/// Table II parameters (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperParams {
    /// Sprung mass \[kg\].
    pub ms: f64,
    /// Unsprung mass \[kg\].
    pub mu: f64,
    /// Suspension stiffness \[N/m\].
    pub ks: f64,
    /// Suspension damping \[N s/m\].
    pub bs: f64,
    /// Tyre vertical stiffness \[N/m\].
    pub kt: f64,
    /// Tyre lateral stiffness \[N/m\].
    pub ktl: f64,
    /// Tyre damping \[N s/m\].
    pub bt: f64,
    /// Tyre effective radius \[m\].
    pub r: f64,
    /// Wheel inertia about the X axis \[kg m^2\].
    pub ic: f64,
}

impl Default for PaperParams {
    /// Table II of the paper.
    fn default() -> Self {
        Self { ms: 439.4, mu: 42.3, ks: 38404.0, bs: 3593.4, kt: 310000.0, ktl: 190000.0, bt: 3100.0, r: 0.3, ic: 1.0 }
    }
}

/// The paper's outputs at one state, in the column order of `reference_states.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperOutputs {
    /// Lateral position of the wheel centre \[m\], Eq. (15).
    pub yc: f64,
    /// Camber angle \[rad\], Eq. (18).
    pub beta: f64,
    /// Control-arm rotation, clockwise positive \[rad\], Eq. (21).
    pub theta: f64,
    /// Strut deflection sqrt(B) - L03 \[m\], Eq. (30)–(32).
    pub l: f64,
    /// Tyre lateral deflection \[m\], Eq. (24).
    pub ytl: f64,
}

impl PaperOutputs {
    /// The outputs as `[yc, beta, theta, l, ytl]`.
    pub fn as_array(&self) -> [f64; 5] {
        [self.yc, self.beta, self.theta, self.l, self.ytl]
    }
}

/// The regrouped constants of Eq. (9)–(26) and the strut constants of Eq. (31)–(32), evaluated in
/// floating point from Table I exactly as docs/mcpherson.md#the-paper-model list them (primes written `p`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperConstants {
    /// e = YP0 - YC0.
    pub e: f64,
    /// f = ZP0 - ZC0.
    pub f: f64,
    /// n = YP0^2 + ZP0^2 = L1^2.
    pub n: f64,
    /// Control-arm length L1.
    pub l1: f64,
    /// Arm angle theta0 = atan2(ZP0, YP0), as used in (10)–(11).
    pub theta0: f64,
    /// L = L1 sin(theta0).
    pub big_l: f64,
    /// m = -L1 cos(theta0).
    pub m: f64,
    /// a' = L YP0 + m ZP0 (zero up to rounding).
    pub ap: f64,
    /// b' = -2 m.
    pub bp: f64,
    /// c' = -f ZP0/e - e.
    pub cp: f64,
    /// d'.
    pub dp: f64,
    /// e'.
    pub ep: f64,
    /// f' = 2 L.
    pub fp: f64,
    /// g' = ZP0/e.
    pub gp: f64,
    /// h' = m n + (m^2 + L^2) YP0.
    pub hp: f64,
    /// i' = L YP0 - m ZP0.
    pub ip: f64,
    /// j' = a'e' - b'd'.
    pub jp: f64,
    /// k' = a'i' - b'h'.
    pub kp: f64,
    /// l' = a'^2 f' - b'j' (docs/mcpherson.md#reading-choices).
    pub lp: f64,
    /// o' = n + m YP0 - L ZP0.
    pub op: f64,
    /// p' = 2L - 2 ZP0.
    pub pp: f64,
    /// q' = a'p' - b'o'.
    pub qp: f64,
    /// s' = c' - R g' - YC0.
    pub sp: f64,
    /// t' = d' + R h'/e.
    pub tp: f64,
    /// u' = e' + R i'/e.
    pub up: f64,
    /// m' = a'u' - b't'.
    pub mp: f64,
    /// k = 2 L1 L2 sin(angle PQM), Eq. (32) with docs/mcpherson.md#reading-choices.
    pub k: f64,
    /// L03 = |P0 M0| (docs/mcpherson.md#reading-choices).
    pub l03: f64,
}

impl PaperConstants {
    /// Evaluates every constant for tyre radius `r` (only s', t', u', m' depend on it).
    pub fn new(r: f64) -> Self {
        let e = YP0 - YC0;
        let f = ZP0 - ZC0;
        let n = YP0 * YP0 + ZP0 * ZP0;
        let l1 = n.sqrt();
        let theta0 = ZP0.atan2(YP0);
        let big_l = l1 * theta0.sin();
        let m = -l1 * theta0.cos();
        let ml = m * m + big_l * big_l;

        let ap = big_l * YP0 + m * ZP0;
        let bp = -2.0 * m;
        let cp = -f * ZP0 / e - e;
        let dp = n * (big_l + f * m / e) + ml * (f * YP0 / e - ZP0);
        let ep = -ZP0 * (big_l + f * m / e) + big_l * (f * YP0 / e - ZP0) + 2.0 * ml;
        let fp = 2.0 * big_l;
        let gp = ZP0 / e;
        let hp = m * n + ml * YP0;
        let ip = big_l * YP0 - m * ZP0;
        let jp = ap * ep - bp * dp;
        let kp = ap * ip - bp * hp;
        let lp = ap * ap * fp - bp * jp;
        let op = n + m * YP0 - big_l * ZP0;
        let pp = 2.0 * big_l - 2.0 * ZP0;
        let qp = ap * pp - bp * op;
        let sp = cp - r * gp - YC0;
        let tp = dp + r * hp / e;
        let up = ep + r * ip / e;
        let mp = ap * up - bp * tp;

        // Eq. (32): theta0 inside k is the triangle angle PQM (docs/mcpherson.md#reading-choices), L2 = |QM|.
        let l2 = (YM0 * YM0 + ZM0 * ZM0).sqrt();
        let angle_pqm = ZM0.atan2(YM0) - ZP0.atan2(YP0);
        let k = 2.0 * l1 * l2 * angle_pqm.sin();
        let l03 = ((YM0 - YP0).powi(2) + (ZM0 - ZP0).powi(2)).sqrt();

        Self {
            e,
            f,
            n,
            l1,
            theta0,
            big_l,
            m,
            ap,
            bp,
            cp,
            dp,
            ep,
            fp,
            gp,
            hp,
            ip,
            jp,
            kp,
            lp,
            op,
            pp,
            qp,
            sp,
            tp,
            up,
            mp,
            k,
            l03,
        }
    }
}

/// The Zs-dependent groups of the printed model at one Zs (docs/mcpherson.md#cancelling-the-removable-singularity).
#[derive(Clone, Copy, Debug)]
struct Groups {
    s: f64,
    a: f64,
    c: f64,
    e: f64,
    f: f64,
    theta: f64,
    b: f64,
}

fn groups(k: &PaperConstants, zs: f64) -> Groups {
    let s = k.ap + k.bp * zs;
    let a = (k.jp + 2.0 * k.ap * k.fp * zs + k.bp * k.fp * zs * zs) / (s * s);
    let c = k.qp + 4.0 * k.ap * zs + 2.0 * k.bp * zs * zs;
    let e = (k.tp + k.up * zs + k.fp * zs * zs) / s;
    let f = k.mp + 2.0 * k.ap * k.fp * zs + k.bp * k.fp * zs * zs;
    // Eq. (21), then B of Eq. (32).
    let theta = (k.op + k.pp * zs + 2.0 * zs * zs) / s;
    let b = k.l03 * k.l03 + k.k * theta;
    Groups { s, a, c, e, f, theta, b }
}

/// Solves `[[m11, m12], [m21, m22]] x = rhs` by Cramer's rule.
fn solve2(m11: f64, m12: f64, m21: f64, m22: f64, rhs: [f64; 2]) -> [f64; 2] {
    let det = m11 * m22 - m12 * m21;
    [(rhs[0] * m22 - m12 * rhs[1]) / det, (m11 * rhs[1] - m21 * rhs[0]) / det]
}

/// Zs'' and Zu'' from the printed Eq. (37) and (40), solved as a 2x2 linear system.
///
/// Literal: no cancellation, so this is 0/0 (NaN or garbage) at Zs = 0 and ill-conditioned for
/// small |Zs|; use [`limit_accelerations`] there.
pub fn accelerations(p: &PaperParams, zs: f64, zu: f64, zs_dot: f64, zu_dot: f64, zr: f64, zr_dot: f64) -> [f64; 2] {
    let k = PaperConstants::new(p.r);
    let g = groups(&k, zs);
    let (e, f) = (k.e, k.f);
    let s2 = g.s * g.s;
    let s4 = s2 * s2;
    let fre = (f + p.r) / e;

    // Eq. (37).
    let m11 = p.ms + p.mu * g.a * g.a + p.ic * k.kp * k.kp / (e * e * s4);
    let m12 = -(f * p.mu * g.a / e + p.ic * k.kp / (e * e * s2));
    let rest1 = (k.k * g.c).powi(2) * p.bs / (4.0 * g.b * s4) * zs_dot
        + k.k * g.c * p.ks / (2.0 * s2) * (1.0 - k.l03 / g.b.sqrt())
        + p.ktl * g.f * g.e / s2
        + p.ktl * g.f / s2 * (k.sp - fre * zu);

    // Eq. (40).
    let m22 = p.mu + f * f * p.mu / (e * e) + p.ic / (e * e);
    let m21 = -(f * p.mu * g.a / e + k.kp * p.ic / (e * e * s2));
    let rest2 =
        -p.ktl * g.e * fre + p.ktl * fre * fre * zu - p.ktl * k.sp * fre + p.kt * (zu - zr) + p.bt * (zu_dot - zr_dot);

    solve2(m11, m12, m21, m22, [-rest1, -rest2])
}

/// yc, beta, theta, l, ytl from the printed Eq. (15), (18), (21), (30)–(32) and (24).
///
/// Literal: 0/0 at Zs = 0; use [`limit_outputs`] there.
pub fn outputs(p: &PaperParams, zs: f64, zu: f64) -> PaperOutputs {
    let k = PaperConstants::new(p.r);
    let g = groups(&k, zs);
    let (e, f) = (k.e, k.f);
    PaperOutputs {
        // Eq. (15).
        yc: k.cp - (f / e) * zu + (k.dp + k.ep * zs + k.fp * zs * zs) / g.s,
        // Eq. (18).
        beta: k.gp + zu / e - (k.hp + k.ip * zs) / (e * g.s),
        // Eq. (21).
        theta: g.theta,
        // Eq. (30)–(32).
        l: g.b.sqrt() - k.l03,
        // Eq. (24), with the '-' of docs/mcpherson.md#reading-choices.
        ytl: k.sp - ((f + p.r) / e) * zu + g.e,
    }
}

/// The unregrouped closed form (12)–(14): `(yc, beta, theta)`, with theta carrying the printed
/// sign of (14) (docs/mcpherson.md#reading-choices). Kept to check the regrouping into (15), (18), (21).
pub fn closed_form_12_14(zs: f64, zu: f64) -> (f64, f64, f64) {
    let k = PaperConstants::new(0.0);
    let (e, f, n, big_l, m) = (k.e, k.f, k.n, k.big_l, k.m);
    let sigma = 1.0 / (big_l * YP0 + m * ZP0 - 2.0 * m * zs);
    let yc = -e - f * (ZP0 + zu) / e
        + sigma
            * ((big_l + f * m / e) * (n - ZP0 * zs)
                + (m * m + big_l * big_l + big_l * zs) * (f * YP0 / e - ZP0 + 2.0 * zs));
    let beta = (ZP0 + zu) / e - sigma * (YP0 * m * m / e + m * (n - ZP0 * zs) / e + big_l * YP0 * (big_l + zs) / e);
    let theta = sigma * (n - ZP0 * zs + YP0 * m - (big_l + zs) * (ZP0 - 2.0 * zs));
    (yc, beta, theta)
}

/// The hand-derived constants of the exact limit (docs/mcpherson.md#cancelling-the-removable-singularity), all from Table I with no
/// trigonometry: L = ZP0, m = -YP0, so a' = 0 and S = 2 YP0 Zs cancel out of every formula.
#[derive(Clone, Copy, Debug)]
struct Limit {
    /// e = YP0 - YC0.
    e: f64,
    /// f = ZP0 - ZC0.
    f: f64,
    /// A = dYC/dZs = dYtl/dZs = ZP0/YP0 (also F/S^2 in the limit).
    a: f64,
    /// k = 2 L1 L2 sin(angle PQM) = 2 (QP x QM), the cross product of the design arm and Q-M.
    k: f64,
    /// L03 = |P0 M0|.
    l03: f64,
}

fn limit_constants() -> Limit {
    Limit {
        e: YP0 - YC0,
        f: ZP0 - ZC0,
        a: ZP0 / YP0,
        k: 2.0 * (YP0 * ZM0 - ZP0 * YM0),
        l03: ((YM0 - YP0).powi(2) + (ZM0 - ZP0).powi(2)).sqrt(),
    }
}

/// Zs'' and Zu'' of the paper model in its exact limit (docs/mcpherson.md#cancelling-the-removable-singularity), valid at every
/// state including Zs = 0.
///
/// With theta = Zs/YP0 the strut term of (37) is `Ks l dl/dZs` with `dl/dZs = k/(2 YP0 sqrt(B))`,
/// the Bs term is `Bs (dl/dZs)^2 Zs'`, both tyre-lateral terms collapse to `Ktl Ytl dYtl/dZs` and
/// `-Ktl Ytl (f+R)/e`, and k' = 0 removes the IC/S^2 entries of the mass matrix.
pub fn limit_accelerations(
    p: &PaperParams,
    zs: f64,
    zu: f64,
    zs_dot: f64,
    zu_dot: f64,
    zr: f64,
    zr_dot: f64,
) -> [f64; 2] {
    let c = limit_constants();
    let out = limit_outputs(p, zs, zu);
    let sqrt_b = (c.l03 * c.l03 + c.k * zs / YP0).sqrt();
    let dl_dzs = c.k / (2.0 * YP0 * sqrt_b);
    let fe = c.f / c.e;
    let fre = (c.f + p.r) / c.e;

    let m11 = p.ms + p.mu * c.a * c.a;
    let m12 = -fe * p.mu * c.a;
    let m22 = p.mu * (1.0 + fe * fe) + p.ic / (c.e * c.e);
    let rest1 = p.bs * dl_dzs * dl_dzs * zs_dot + p.ks * out.l * dl_dzs + p.ktl * out.ytl * c.a;
    let rest2 = -p.ktl * out.ytl * fre + p.kt * (zu - zr) + p.bt * (zu_dot - zr_dot);
    solve2(m11, m12, m12, m22, [-rest1, -rest2])
}

/// yc, beta, theta, l, ytl of the paper model in its exact limit (docs/mcpherson.md#cancelling-the-removable-singularity).
pub fn limit_outputs(p: &PaperParams, zs: f64, zu: f64) -> PaperOutputs {
    let c = limit_constants();
    let theta = zs / YP0;
    let b = c.l03 * c.l03 + c.k * theta;
    PaperOutputs {
        yc: YC0 + c.a * zs - (c.f / c.e) * zu,
        beta: zu / c.e,
        theta,
        l: b.sqrt() - c.l03,
        ytl: c.a * zs - ((c.f + p.r) / c.e) * zu,
    }
}
