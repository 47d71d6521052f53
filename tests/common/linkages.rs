//! Independent references for the three linkages of tests/linkages.rs, each driven through a full turn
//! of its crank: the slider-crank of issue #11, a four-bar crank-rocker and a crank-and-slotted-lever
//! quick-return (shaper) mechanism. Poses in closed form, their first and second derivatives with
//! respect to the crank angle by hand, and the crank's equation of motion from Lagrange's equation of
//! the one-degree-of-freedom system. Nothing here is shared with the project: the dimensions and
//! parameters of the declarations are written out again.
//!
//! Every linkage has one coordinate, the crank angle `phi`, and dependents `x_i(phi)`. Its kinetic
//! energy is `T = 1/2 M(phi) phi_dot^2`, so Lagrange's equation reads
//!
//! ```text
//! M(phi) phi_ddot + 1/2 M'(phi) phi_dot^2 + V'(phi) + dD/dphi_dot = 0,
//! ```
//!
//! where `'` is `d/dphi`. Each module writes `M`, `1/2 M'` and `V'` out from the positions `x_i`, the
//! first derivatives `x_i'` and the second derivatives `x_i''` of its pose.

/// The crank's angular acceleration from Lagrange's equation, with the scale it is compared on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Acceleration {
    /// `phi_ddot` \[rad/s^2\].
    pub value: f64,
    /// The sum of the magnitudes of the terms of Lagrange's equation divided by the generalized mass,
    /// `(|1/2 M' phi_dot^2| + sum |V'_i| + |dD/dphi_dot|)/M` \[rad/s^2\]: the size of what cancels in
    /// `phi_ddot`, so `|value| <= scale`. Floating-point errors of any evaluation of `phi_ddot` are of
    /// order the machine epsilon times this scale, not times `|value|`, which crosses zero.
    pub scale: f64,
}

impl Acceleration {
    /// `-(sum of terms)/mass`, with the scale of the terms.
    fn from_terms(mass: f64, terms: &[f64]) -> Acceleration {
        let sum: f64 = terms.iter().sum();
        let size: f64 = terms.iter().map(|t| t.abs()).sum();
        Acceleration { value: -sum / mass, scale: size / mass }
    }
}

/// The slider-crank of issue #11: crank `O A` of radius `r` turning about `O`, connecting rod `A B` of
/// length `Lc`, piston `B` on the line through `O` at the distance `s` from `O`; a spring and a damper
/// act on the piston.
///
/// **Pose.** With `A = (r cos phi, r sin phi)` and `B = (s, 0)` the rod constraint
/// `(s - r cos phi)^2 + (r sin phi)^2 = Lc^2` has the roots `s = r cos phi +- w` with
///
/// ```text
/// w = sqrt(Lc^2 - r^2 sin^2 phi)  >= sqrt(Lc^2 - r^2) > 0   (Lc > r: the crank turns fully, no toggle),
/// ```
///
/// and the design value `s = r + Lc` at `phi = 0` picks the `+` root: `s = r cos phi + w`.
///
/// **Derivatives.** `w' = -r^2 sin phi cos phi / w`, so
///
/// ```text
/// s'  = -r sin phi - r^2 sin phi cos phi / w
/// s'' = -r cos phi - r^2 cos 2phi / w - r^4 sin^2 phi cos^2 phi / w^3
/// ```
///
/// (the last two terms are `-r^2 d/dphi (sin phi cos phi / w)`, with `d/dphi (sin cos) = cos 2phi`
/// and `d/dphi (1/w) = r^2 sin phi cos phi / w^3`).
///
/// **Equation of motion.** `T = 1/2 J phi_dot^2 + 1/2 ms (s' phi_dot)^2`, so `M = J + ms s'^2` and
/// `1/2 M' = ms s' s''`; `V = 1/2 k (s - s0)^2` gives `V' = k (s - s0) s'`, and `D = 1/2 c (s' phi_dot)^2`
/// gives `dD/dphi_dot = c s'^2 phi_dot`:
///
/// ```text
/// (J + ms s'^2) phi_ddot + ms s' s'' phi_dot^2 + k (s - s0) s' + c s'^2 phi_dot = 0.
/// ```
pub mod slider_crank {
    use super::Acceleration;

    /// The parameters of the declaration, with its defaults.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Params {
        /// Crank radius \[m\].
        pub r: f64,
        /// Connecting-rod length \[m\].
        pub lc: f64,
        /// Crank inertia about its pivot \[kg m^2\].
        pub j: f64,
        /// Piston mass \[kg\].
        pub ms: f64,
        /// Piston spring stiffness \[N/m\].
        pub k: f64,
        /// Unstretched spring position \[m\].
        pub s0: f64,
        /// Piston damping \[N s/m\].
        pub c: f64,
    }

    impl Default for Params {
        fn default() -> Self {
            Params { r: 0.05, lc: 0.18, j: 0.004, ms: 0.6, k: 3000.0, s0: 0.17, c: 4.0 }
        }
    }

    /// The piston position and its first two derivatives with respect to the crank angle.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Kinematics {
        /// `s` \[m\].
        pub s: f64,
        /// `ds/dphi` \[m/rad\].
        pub ds: f64,
        /// `d^2s/dphi^2` \[m/rad^2\].
        pub dds: f64,
    }

    /// `s(phi)`, `s'(phi)` and `s''(phi)` in closed form.
    pub fn kinematics(p: &Params, phi: f64) -> Kinematics {
        let (sn, cs) = phi.sin_cos();
        let w = (p.lc * p.lc - p.r * p.r * sn * sn).sqrt();
        let r2 = p.r * p.r;
        Kinematics {
            s: p.r * cs + w,
            ds: -p.r * sn - r2 * sn * cs / w,
            dds: -p.r * cs - r2 * (cs * cs - sn * sn) / w - r2 * r2 * sn * sn * cs * cs / (w * w * w),
        }
    }

    /// The constraint residual `(s - r cos phi)^2 + (r sin phi)^2 - Lc^2`.
    pub fn residual(p: &Params, phi: f64, s: f64) -> f64 {
        (s - p.r * phi.cos()).powi(2) + (p.r * phi.sin()).powi(2) - p.lc * p.lc
    }

    /// The generalized mass `M = J + ms s'^2` \[kg m^2\].
    pub fn mass(p: &Params, phi: f64) -> f64 {
        let k = kinematics(p, phi);
        p.j + p.ms * k.ds * k.ds
    }

    /// The potential energy `1/2 k (s - s0)^2` \[J\].
    pub fn potential(p: &Params, phi: f64) -> f64 {
        let k = kinematics(p, phi);
        0.5 * p.k * (k.s - p.s0).powi(2)
    }

    /// `phi_ddot` from Lagrange's equation.
    pub fn phi_ddot(p: &Params, phi: f64, phi_dot: f64) -> Acceleration {
        let k = kinematics(p, phi);
        let mass = p.j + p.ms * k.ds * k.ds;
        let velocity = p.ms * k.ds * k.dds * phi_dot * phi_dot;
        let spring = p.k * (k.s - p.s0) * k.ds;
        let damper = p.c * k.ds * k.ds * phi_dot;
        Acceleration::from_terms(mass, &[velocity, spring, damper])
    }
}

/// A four-bar crank-rocker: ground pivots `O2 = (0, 0)` and `O4 = (a, 0)`, crank `O2 A` (length `b`,
/// angle `phi` from the ground line, counter-clockwise), coupler `A B` (length `c`, angle `th3`) and
/// rocker `O4 B` (length `d`, angle `th4`). Dimensions of our own choosing: `a = 0.30`, `b = 0.08`,
/// `c = 0.25`, `d = 0.20` m.
///
/// **Why these.** Grashof: the shortest link plus the longest (`b + a = 0.38 m`) is less than the
/// other two (`c + d = 0.45 m`) and the shortest link is the crank, so the crank turns fully and the
/// rocker oscillates. The diagonal `|A - O4|^2 = a^2 + b^2 - 2 a b cos phi` runs over `[0.22^2, 0.38^2]`,
/// so the transmission angle `mu` (between coupler and rocker), `cos mu = (c^2 + d^2 - |A - O4|^2)/(2 c d)`,
/// stays in `[57.3, 114.8]` degrees: far from the toggles `mu = 0` and `mu = 180` degrees, where the
/// pose Jacobian is singular.
///
/// **Loop closure** (the two constraints of the declaration): `A + c e(th3) = O4 + d e(th4)`, with
/// `e(t) = (cos t, sin t)`:
///
/// ```text
/// b cos phi + c cos th3 = a + d cos th4,       b sin phi + c sin th3 = d sin th4.
/// ```
///
/// **Rocker angle, half-angle tangent form.** Let `E = O4 - A = (a - b cos phi, -b sin phi) = (Ex, Ey)`.
/// Then `B - A = E + d e(th4)` has length `c`: `c^2 = |E|^2 + d^2 + 2 d (Ex cos th4 + Ey sin th4)`, i.e.
/// `Ex cos th4 + Ey sin th4 = K` with `K = (c^2 - |E|^2 - d^2)/(2 d)` (Freudenstein's equation in
/// vector form). With `t = tan(th4/2)`, `cos th4 = (1 - t^2)/(1 + t^2)`, `sin th4 = 2t/(1 + t^2)`:
///
/// ```text
/// (K + Ex) t^2 - 2 Ey t + (K - Ex) = 0,      t = (Ey + sigma sqrt(Ex^2 + Ey^2 - K^2))/(K + Ex),
/// ```
///
/// taken as `th4 = 2 atan2(Ey + sigma sqrt(...), K + Ex)` so that `K + Ex = 0` (th4 = pi) needs no
/// special case. The open assembly (B above the ground line, `th4 = 107.1` degrees at `phi = 0`) is
/// `sigma = +1`; `sigma = -1` is the crossed one (B mirrored below the ground line). The coupler
/// angle follows from the loop: `th3 = atan2(d sin th4 - b sin phi, a + d cos th4 - b cos phi)`.
///
/// **First derivatives.** Differentiating the loop equations with respect to `phi`:
///
/// ```text
/// [ -c sin th3   d sin th4 ] [th3']   [  b sin phi ]
/// [  c cos th3  -d cos th4 ] [th4'] = [ -b cos phi ],      det = c d sin(th3 - th4) != 0 off the toggles.
/// ```
///
/// **Second derivatives.** Differentiating once more, the same matrix with
///
/// ```text
/// [th3''; th4''] : right-hand side [ b cos phi + c cos th3 th3'^2 - d cos th4 th4'^2 ;
///                                    b sin phi + c sin th3 th3'^2 - d sin th4 th4'^2 ].
/// ```
///
/// **Equation of motion.** The coupler's centre `G = A + c/2 e(th3)` has
/// `G' = (-b sin phi - c/2 sin th3 th3', b cos phi + c/2 cos th3 th3')` and
/// `G'' = (-b cos phi - c/2 (cos th3 th3'^2 + sin th3 th3''), -b sin phi + c/2 (-sin th3 th3'^2 + cos th3 th3''))`.
/// With the crank inertia `J2` about `O2`, the coupler's mass `m3` and centroidal inertia `I3`, and the
/// rocker inertia `J4` about `O4`:
///
/// ```text
/// M     = J2 + m3 |G'|^2 + I3 th3'^2 + J4 th4'^2
/// M'/2  = m3 G'.G'' + I3 th3' th3'' + J4 th4' th4''
/// V     = 1/2 k4 (th4 - th40)^2 + m3 g Gy,         V' = k4 (th4 - th40) th4' + m3 g Gy'
/// D     = 1/2 c4 (th4' phi_dot)^2,                  dD/dphi_dot = c4 th4'^2 phi_dot
/// ```
///
/// with `th40` the rocker angle at `phi = 0` (the torsion spring is unloaded in the design pose) and
/// gravity `g` along `-y`.
pub mod four_bar {
    use super::Acceleration;

    /// Ground link `O2 O4` \[m\].
    pub const GROUND: f64 = 0.30;
    /// Crank `O2 A` \[m\].
    pub const CRANK: f64 = 0.08;
    /// Coupler `A B` \[m\].
    pub const COUPLER: f64 = 0.25;
    /// Rocker `O4 B` \[m\].
    pub const ROCKER: f64 = 0.20;

    /// The parameters of the declaration, with its defaults.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Params {
        /// Crank inertia about `O2` \[kg m^2\].
        pub j2: f64,
        /// Coupler mass \[kg\].
        pub m3: f64,
        /// Coupler inertia about its centre \[kg m^2\].
        pub i3: f64,
        /// Rocker inertia about `O4` \[kg m^2\].
        pub j4: f64,
        /// Torsion spring on the rocker \[N m/rad\].
        pub k4: f64,
        /// Torsion damper on the rocker \[N m s/rad\].
        pub c4: f64,
        /// Gravity \[m/s^2\].
        pub g: f64,
    }

    impl Default for Params {
        fn default() -> Self {
            Params { j2: 0.002, m3: 1.2, i3: 0.0065, j4: 0.018, k4: 40.0, c4: 0.3, g: 9.81 }
        }
    }

    /// The coupler and rocker angles and their first two derivatives with respect to `phi`.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Kinematics {
        /// Coupler angle `th3` \[rad\].
        pub th3: f64,
        /// Rocker angle `th4` \[rad\].
        pub th4: f64,
        /// `th3'`, `th4'`.
        pub d: [f64; 2],
        /// `th3''`, `th4''`.
        pub dd: [f64; 2],
    }

    /// The pose `(th3, th4)` of the open assembly by the half-angle tangent.
    pub fn pose(phi: f64) -> (f64, f64) {
        let (a, b, c, d) = (GROUND, CRANK, COUPLER, ROCKER);
        let (sn, cs) = phi.sin_cos();
        let (ex, ey) = (a - b * cs, -b * sn);
        let k = (c * c - (ex * ex + ey * ey) - d * d) / (2.0 * d);
        let root = (ex * ex + ey * ey - k * k).sqrt();
        let th4 = 2.0 * (ey + root).atan2(k + ex);
        let th3 = (d * th4.sin() - b * sn).atan2(a + d * th4.cos() - b * cs);
        (th3, th4)
    }

    /// Solves `[[m00, m01], [m10, m11]] x = rhs` by Cramer's rule.
    fn solve2(m: [[f64; 2]; 2], rhs: [f64; 2]) -> [f64; 2] {
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        [(rhs[0] * m[1][1] - m[0][1] * rhs[1]) / det, (m[0][0] * rhs[1] - m[1][0] * rhs[0]) / det]
    }

    /// The pose and its derivatives, from the differentiated loop equations.
    pub fn kinematics(phi: f64) -> Kinematics {
        let (b, c, d) = (CRANK, COUPLER, ROCKER);
        let (th3, th4) = pose(phi);
        let (s2, c2) = phi.sin_cos();
        let (s3, c3) = th3.sin_cos();
        let (s4, c4) = th4.sin_cos();
        let m = [[-c * s3, d * s4], [c * c3, -d * c4]];
        let dv = solve2(m, [b * s2, -b * c2]);
        let rhs2 = [
            b * c2 + c * c3 * dv[0] * dv[0] - d * c4 * dv[1] * dv[1],
            b * s2 + c * s3 * dv[0] * dv[0] - d * s4 * dv[1] * dv[1],
        ];
        Kinematics { th3, th4, d: dv, dd: solve2(m, rhs2) }
    }

    /// The two loop-closure residuals at a pose.
    pub fn residuals(phi: f64, th3: f64, th4: f64) -> [f64; 2] {
        let (a, b, c, d) = (GROUND, CRANK, COUPLER, ROCKER);
        [b * phi.cos() + c * th3.cos() - a - d * th4.cos(), b * phi.sin() + c * th3.sin() - d * th4.sin()]
    }

    /// The rocker angle of the design pose, `th4(0)` \[rad\].
    pub fn design_rocker_angle() -> f64 {
        pose(0.0).1
    }

    /// The coupler's centre `G` and its first two derivatives with respect to `phi`.
    fn coupler_centre(phi: f64, k: &Kinematics) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (b, h) = (CRANK, COUPLER / 2.0);
        let (s2, c2) = phi.sin_cos();
        let (s3, c3) = k.th3.sin_cos();
        let (d3, dd3) = (k.d[0], k.dd[0]);
        let g = [b * c2 + h * c3, b * s2 + h * s3];
        let dg = [-b * s2 - h * s3 * d3, b * c2 + h * c3 * d3];
        let ddg = [-b * c2 - h * (c3 * d3 * d3 + s3 * dd3), -b * s2 + h * (-s3 * d3 * d3 + c3 * dd3)];
        (g, dg, ddg)
    }

    /// The generalized mass `M(phi)` \[kg m^2\].
    pub fn mass(p: &Params, phi: f64) -> f64 {
        let k = kinematics(phi);
        let (_, dg, _) = coupler_centre(phi, &k);
        p.j2 + p.m3 * (dg[0] * dg[0] + dg[1] * dg[1]) + p.i3 * k.d[0] * k.d[0] + p.j4 * k.d[1] * k.d[1]
    }

    /// The potential energy `1/2 k4 (th4 - th40)^2 + m3 g Gy` \[J\].
    pub fn potential(p: &Params, phi: f64) -> f64 {
        let k = kinematics(phi);
        let (g, _, _) = coupler_centre(phi, &k);
        0.5 * p.k4 * (k.th4 - design_rocker_angle()).powi(2) + p.m3 * p.g * g[1]
    }

    /// `phi_ddot` from Lagrange's equation.
    pub fn phi_ddot(p: &Params, phi: f64, phi_dot: f64) -> Acceleration {
        let k = kinematics(phi);
        let (_, dg, ddg) = coupler_centre(phi, &k);
        let mass = p.j2 + p.m3 * (dg[0] * dg[0] + dg[1] * dg[1]) + p.i3 * k.d[0] * k.d[0] + p.j4 * k.d[1] * k.d[1];
        let w2 = phi_dot * phi_dot;
        let terms = [
            p.m3 * (dg[0] * ddg[0] + dg[1] * ddg[1]) * w2,
            p.i3 * k.d[0] * k.dd[0] * w2,
            p.j4 * k.d[1] * k.dd[1] * w2,
            p.k4 * (k.th4 - design_rocker_angle()) * k.d[1],
            p.m3 * p.g * dg[1],
            p.c4 * k.d[1] * k.d[1] * phi_dot,
        ];
        Acceleration::from_terms(mass, &terms)
    }
}

/// A crank-and-slotted-lever quick-return (shaper) mechanism, dimensions of our own choosing: the lever
/// pivot `O4` at the origin, the crank pivot `O2 = (0, a)` above it (`a = 0.30` m), the crank `O2 A`
/// (`r = 0.10` m, angle `phi`) carrying a block that slides in the slotted lever `O4 P` (length
/// `L = 0.50` m, angle `th`; the block at the distance `rho` from `O4`), and a connecting rod `P R`
/// (`l5 = 0.20` m) to the ram pin `R = (x, h)` sliding on the horizontal line `y = h = 0.50` m. The rod
/// is massless; the crank, the lever and the ram carry inertia, a spring and a damper act on the ram,
/// viscous friction on the block in its slot, and gravity on the lever.
///
/// **Why these.** `a > r`, so the lever oscillates (it is tangent to the crank circle at
/// `th = 90 +- asin(r/a) = 90 +- 19.47` degrees) and `rho` stays in `[a - r, a + r] = [0.2, 0.4]` m, never
/// zero: the pose is regular over the full turn. The cutting stroke takes `180 + 2 asin(r/a) = 218.9`
/// degrees of crank and the return `141.1`: the quick return. The rod's vertical offset
/// `h - L sin th` stays in `[0, 0.029]` m, far below `l5`, so the ram never toggles; the ram stroke is
/// about `2 L r/a = 0.33` m.
///
/// **Constraints** (three, all nonlinear): the block is on the lever, `rho cos th = r cos phi` and
/// `rho sin th = a + r sin phi`; the rod has its length, `(x - L cos th)^2 + (h - L sin th)^2 = l5^2`.
///
/// **Pose in closed form.** `rho = sqrt(r^2 + a^2 + 2 a r sin phi)`, `th = atan2(a + r sin phi, r cos phi)`
/// (in `(0, pi)` since `a + r sin phi > 0`), and with `u = h - L sin th`, `w = sqrt(l5^2 - u^2)`,
/// `x = L cos th + w` (the design value puts the ram outboard of `P`, the `+` root).
///
/// **Derivatives.** With `Y = a + r sin phi`, `X = r cos phi`, `th' = (X Y' - Y X')/rho^2`:
///
/// ```text
/// th'   = (r^2 + a r sin phi)/rho^2            rho'  = a r cos phi/rho
/// th''  = (a r cos phi/rho^2) (1 - 2 th')       rho'' = -(a r sin phi + rho'^2)/rho
/// ```
///
/// (`th'' = a r cos phi/rho^2 - (r^2 + a r sin phi) 2 rho rho'/rho^4`). The ram position as a function
/// of `th`: `u_th = -L cos th`, `w_th = -u u_th/w = u L cos th/w`, so
///
/// ```text
/// x_th  = -L sin th + u L cos th / w
/// x_thth = -L cos th + L ((-L cos^2 th - u sin th)/w - u^2 L cos^2 th/w^3),
/// x'    = x_th th',       x'' = x_thth th'^2 + x_th th''.
/// ```
///
/// **Equation of motion.** `T = 1/2 (J2 + J4 th'^2 + mr x'^2) phi_dot^2`,
/// `V = m4 g (L/2) sin th + 1/2 kr (x - x0)^2` (the lever's centre at `L/2`, `x0` the design ram
/// position), `D = 1/2 (cb rho'^2 + cr x'^2) phi_dot^2`:
///
/// ```text
/// M = J2 + J4 th'^2 + mr x'^2,   M'/2 = J4 th' th'' + mr x' x'',
/// V' = m4 g (L/2) cos th th' + kr (x - x0) x',   dD/dphi_dot = (cb rho'^2 + cr x'^2) phi_dot.
/// ```
pub mod quick_return {
    use super::Acceleration;

    /// Crank radius `O2 A` \[m\].
    pub const CRANK: f64 = 0.10;
    /// Distance `O4 O2` \[m\].
    pub const PIVOTS: f64 = 0.30;
    /// Lever length `O4 P` \[m\].
    pub const LEVER: f64 = 0.50;
    /// Height of the ram line above `O4` \[m\].
    pub const RAM_HEIGHT: f64 = 0.50;
    /// Connecting rod `P R` \[m\].
    pub const ROD: f64 = 0.20;

    /// The parameters of the declaration, with its defaults.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Params {
        /// Crank inertia about `O2` \[kg m^2\].
        pub j2: f64,
        /// Lever inertia about `O4` \[kg m^2\].
        pub j4: f64,
        /// Lever mass (gravity only) \[kg\].
        pub m4: f64,
        /// Ram mass \[kg\].
        pub mr: f64,
        /// Ram spring \[N/m\].
        pub kr: f64,
        /// Ram damper \[N s/m\].
        pub cr: f64,
        /// Viscous friction of the block in the slot \[N s/m\].
        pub cb: f64,
        /// Gravity \[m/s^2\].
        pub g: f64,
    }

    impl Default for Params {
        fn default() -> Self {
            Params { j2: 0.05, j4: 0.25, m4: 3.0, mr: 8.0, kr: 2000.0, cr: 30.0, cb: 5.0, g: 9.81 }
        }
    }

    /// The pose `(th, rho, x)` and its first two derivatives with respect to `phi`.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Kinematics {
        /// Lever angle, block distance, ram position.
        pub x: [f64; 3],
        /// Their first derivatives.
        pub d: [f64; 3],
        /// Their second derivatives.
        pub dd: [f64; 3],
    }

    /// The pose and its derivatives in closed form.
    pub fn kinematics(phi: f64) -> Kinematics {
        let (r, a, l, h, l5) = (CRANK, PIVOTS, LEVER, RAM_HEIGHT, ROD);
        let (sn, cs) = phi.sin_cos();
        let rho2 = r * r + a * a + 2.0 * a * r * sn;
        let rho = rho2.sqrt();
        let th = (a + r * sn).atan2(r * cs);
        let dth = (r * r + a * r * sn) / rho2;
        let drho = a * r * cs / rho;
        let ddth = a * r * cs / rho2 * (1.0 - 2.0 * dth);
        let ddrho = -(a * r * sn + drho * drho) / rho;
        let (st, ct) = th.sin_cos();
        let u = h - l * st;
        let w = (l5 * l5 - u * u).sqrt();
        let x = l * ct + w;
        let x_th = -l * st + u * l * ct / w;
        let x_thth = -l * ct + l * ((-l * ct * ct - u * st) / w - u * u * l * ct * ct / (w * w * w));
        Kinematics { x: [th, rho, x], d: [dth, drho, x_th * dth], dd: [ddth, ddrho, x_thth * dth * dth + x_th * ddth] }
    }

    /// The three constraint residuals at a pose.
    pub fn residuals(phi: f64, th: f64, rho: f64, x: f64) -> [f64; 3] {
        let (r, a, l, h, l5) = (CRANK, PIVOTS, LEVER, RAM_HEIGHT, ROD);
        [
            rho * th.cos() - r * phi.cos(),
            rho * th.sin() - a - r * phi.sin(),
            (x - l * th.cos()).powi(2) + (h - l * th.sin()).powi(2) - l5 * l5,
        ]
    }

    /// The ram position of the design pose, `x(0)` \[m\].
    pub fn design_ram_position() -> f64 {
        kinematics(0.0).x[2]
    }

    /// The generalized mass `M(phi)` \[kg m^2\].
    pub fn mass(p: &Params, phi: f64) -> f64 {
        let k = kinematics(phi);
        p.j2 + p.j4 * k.d[0] * k.d[0] + p.mr * k.d[2] * k.d[2]
    }

    /// The potential energy \[J\].
    pub fn potential(p: &Params, phi: f64) -> f64 {
        let k = kinematics(phi);
        p.m4 * p.g * LEVER / 2.0 * k.x[0].sin() + 0.5 * p.kr * (k.x[2] - design_ram_position()).powi(2)
    }

    /// `phi_ddot` from Lagrange's equation.
    pub fn phi_ddot(p: &Params, phi: f64, phi_dot: f64) -> Acceleration {
        let k = kinematics(phi);
        let mass = p.j2 + p.j4 * k.d[0] * k.d[0] + p.mr * k.d[2] * k.d[2];
        let w2 = phi_dot * phi_dot;
        let terms = [
            p.j4 * k.d[0] * k.dd[0] * w2,
            p.mr * k.d[2] * k.dd[2] * w2,
            p.m4 * p.g * LEVER / 2.0 * k.x[0].cos() * k.d[0],
            p.kr * (k.x[2] - design_ram_position()) * k.d[2],
            p.cb * k.d[1] * k.d[1] * phi_dot,
            p.cr * k.d[2] * k.d[2] * phi_dot,
        ];
        Acceleration::from_terms(mass, &terms)
    }
}
