//! The linear quarter car, a hand-written [`Model`] that the tool ships as `quarter-car-linear`, with its
//! exact reference solutions (modes, free response, harmonic response).

use core::f64::consts::PI;

use crate::model::{Model, ModelInfo, ParamInfo, ParamRange, Status};
use crate::scalar::Scalar;

/// The linear quarter car: sprung mass `ms` on a spring `ks` and damper `cs` over the unsprung mass
/// `mu`, which stands on the road through a tyre spring `kt` and damper `ct`. No gravity (positions
/// are measured from the static equilibrium), coordinates `zs`, `zu` (m, up), input `zr` (m).
///
/// ```text
/// ms zs'' = -ks (zs - zu) - cs (zs' - zu')
/// mu zu'' =  ks (zs - zu) + cs (zs' - zu') - kt (zu - zr) - ct (zu' - zr')
/// ```
///
/// The defaults are Table II of the paper (docs/mcpherson.md#table-ii-parameters), without tyre damping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuarterCar<S = f64> {
    /// Sprung mass (kg).
    pub ms: S,
    /// Unsprung mass (kg).
    pub mu: S,
    /// Suspension stiffness (N/m).
    pub ks: S,
    /// Suspension damping (N s/m).
    pub cs: S,
    /// Tyre stiffness (N/m).
    pub kt: S,
    /// Tyre damping (N s/m).
    pub ct: S,
}

const QUARTER_CAR_PARAMS: [ParamInfo; 6] = [
    ParamInfo { name: "ms", unit: "kg", doc: "sprung mass", default: 439.4, range: ParamRange::POSITIVE },
    ParamInfo { name: "mu", unit: "kg", doc: "unsprung mass", default: 42.3, range: ParamRange::POSITIVE },
    ParamInfo { name: "ks", unit: "N/m", doc: "suspension stiffness", default: 38404.0, range: ParamRange::ANY },
    ParamInfo { name: "cs", unit: "N*s/m", doc: "suspension damping", default: 3593.4, range: ParamRange::ANY },
    ParamInfo { name: "kt", unit: "N/m", doc: "tyre stiffness", default: 310000.0, range: ParamRange::ANY },
    ParamInfo { name: "ct", unit: "N*s/m", doc: "tyre damping", default: 0.0, range: ParamRange::ANY },
];

/// What the slices of [`QuarterCar`] mean.
pub const QUARTER_CAR_INFO: ModelInfo = ModelInfo {
    name: "quarter-car-linear",
    coordinates: &["zs", "zu"],
    coordinate_units: &["m", "m"],
    inputs: &["zr"],
    input_units: &["m"],
    outputs: &["suspension_deflection", "tyre_deflection", "tyre_force"],
    output_units: &["m", "m", "N"],
    parameters: &QUARTER_CAR_PARAMS,
};

impl<S: Scalar> Default for QuarterCar<S> {
    fn default() -> Self {
        let p = |i: usize| S::splat(QUARTER_CAR_PARAMS[i].default);
        Self { ms: p(0), mu: p(1), ks: p(2), cs: p(3), kt: p(4), ct: p(5) }
    }
}

impl<S: Scalar> Model<S> for QuarterCar<S> {
    const INFO: &'static ModelInfo = &QUARTER_CAR_INFO;

    fn accelerations(&self, _t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], qdd: &mut [S]) -> Status {
        let ([zs, zu], [vs, vu], [zr], [vr], [a_s, a_u]) = (q, qd, u, ud, qdd) else {
            return Status::NON_FINITE;
        };
        let suspension = self.ks * (*zs - *zu) + self.cs * (*vs - *vu);
        let tyre = self.kt * (*zu - *zr) + self.ct * (*vu - *vr);
        *a_s = -suspension / self.ms;
        *a_u = (suspension - tyre) / self.mu;
        Status::finite(&[*a_s, *a_u])
    }

    fn outputs(&self, _t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], out: &mut [S]) -> Status {
        let ([zs, zu], [_, vu], [zr], [vr], [defl, tyre_defl, force]) = (q, qd, u, ud, out) else {
            return Status::NON_FINITE;
        };
        *defl = *zs - *zu;
        *tyre_defl = *zu - *zr;
        *force = self.kt * (*zr - *zu) + self.ct * (*vr - *vu);
        Status::finite(&[*defl, *tyre_defl, *force])
    }

    /// Columns `zs, zu, zs', zu', zr, zr'`.
    fn jacobian(&self, _t: S, q: &[S], qd: &[S], u: &[S], ud: &[S], jac: &mut [S]) -> Status {
        let (Some(_), Some(_), Some(_), Some(_), Some(jac)) = (
            q.first_chunk::<2>(),
            qd.first_chunk::<2>(),
            u.first_chunk::<1>(),
            ud.first_chunk::<1>(),
            jac.first_chunk_mut::<12>(),
        ) else {
            return Status::NON_FINITE;
        };
        let zero = S::splat(0.0);
        let (ms, mu) = (self.ms, self.mu);
        *jac = [
            -self.ks / ms,
            self.ks / ms,
            -self.cs / ms,
            self.cs / ms,
            zero,
            zero,
            self.ks / mu,
            -(self.ks + self.kt) / mu,
            self.cs / mu,
            -(self.cs + self.ct) / mu,
            self.kt / mu,
            self.ct / mu,
        ];
        Status::finite(jac)
    }

    fn has_jacobian(&self) -> bool {
        true
    }

    fn param(&self, index: usize) -> S {
        match index {
            0 => self.ms,
            1 => self.mu,
            2 => self.ks,
            3 => self.cs,
            4 => self.kt,
            5 => self.ct,
            _ => S::splat(f64::NAN),
        }
    }

    fn set_param(&mut self, index: usize, value: S) {
        match index {
            0 => self.ms = value,
            1 => self.mu = value,
            2 => self.ks = value,
            3 => self.cs = value,
            4 => self.kt = value,
            5 => self.ct = value,
            _ => {}
        }
    }
}

/// A complex amplitude `amplitude * e^{i phase}` of a harmonic response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phasor {
    /// Amplitude ratio to the input.
    pub amplitude: f64,
    /// Phase lead over the input (rad).
    pub phase: f64,
}

#[derive(Clone, Copy)]
struct C(f64, f64);

impl C {
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C((self.0 * o.0 + self.1 * o.1) / d, (self.1 * o.0 - self.0 * o.1) / d)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn phasor(self) -> Phasor {
        Phasor { amplitude: libm::hypot(self.0, self.1), phase: libm::atan2(self.1, self.0) }
    }
}

impl QuarterCar<f64> {
    /// The undamped natural frequencies (rad/s, ascending) and mode shapes `[zs, zu]` with `zs = 1`:
    /// the roots of `det(K - w^2 M) = 0`, `K = [[ks, -ks], [-ks, ks + kt]]`, `M = diag(ms, mu)`.
    pub fn undamped_modes(&self) -> [(f64, [f64; 2]); 2] {
        let (ms, mu, ks, kt) = (self.ms, self.mu, self.ks, self.kt);
        let b = ks * mu + (ks + kt) * ms;
        let disc = libm::sqrt(b * b - 4.0 * ms * mu * ks * kt);
        let lambda = [(b - disc) / (2.0 * ms * mu), (b + disc) / (2.0 * ms * mu)];
        lambda.map(|l| (libm::sqrt(l), [1.0, (ks - l * ms) / ks]))
    }

    /// The exact free response `[zs, zu, zs', zu']` at `t` from `x0` on a flat road at 0, by modal
    /// superposition. Damping is ignored: it is the reference for `cs = ct = 0`.
    pub fn free_undamped_response(&self, t: f64, x0: [f64; 4]) -> [f64; 4] {
        let [(w1, [_, r1]), (w2, [_, r2])] = self.undamped_modes();
        // q = a1 phi1 + a2 phi2 with phi = [1, r]: solve [[1, 1], [r1, r2]] a = q.
        let solve = |zs: f64, zu: f64| {
            let det = r2 - r1;
            [(r2 * zs - zu) / det, (zu - r1 * zs) / det]
        };
        let [a1, a2] = solve(x0[0], x0[1]);
        let [b1, b2] = solve(x0[2], x0[3]);
        let (s1, c1) = libm::sincos(w1 * t);
        let (s2, c2) = libm::sincos(w2 * t);
        let m1 = a1 * c1 + b1 / w1 * s1;
        let m2 = a2 * c2 + b2 / w2 * s2;
        let d1 = -a1 * w1 * s1 + b1 * c1;
        let d2 = -a2 * w2 * s2 + b2 * c2;
        [m1 + m2, r1 * m1 + r2 * m2, d1 + d2, r1 * d1 + r2 * d2]
    }

    /// Steady harmonic response `[zs / zr, zu / zr]` to a road `zr = sin(omega t)`.
    pub fn frequency_response(&self, omega: f64) -> [Phasor; 2] {
        let w = omega;
        let a11 = C(self.ks - w * w * self.ms, w * self.cs);
        let a12 = C(-self.ks, -w * self.cs);
        let a22 = C(self.ks + self.kt - w * w * self.mu, w * (self.cs + self.ct));
        let rhs = C(self.kt, w * self.ct);
        let det = a11.mul(a22).sub(a12.mul(a12));
        let zs = C(0.0, 0.0).sub(a12).mul(rhs).div(det);
        let zu = a11.mul(rhs).div(det);
        [zs.phasor(), zu.phasor()]
    }

    /// The equilibrium `[zs, zu, zs', zu']` on a flat road at height `zr`: both masses at `zr`.
    pub fn steady_state(&self, zr: f64) -> [f64; 4] {
        [zr, zr, 0.0, 0.0]
    }

    /// The sprung-mass natural frequency (Hz) of the springs in series, `sqrt(k / ms) / 2 pi` with
    /// `k = ks kt / (ks + kt)`: the classic "ride frequency".
    pub fn ride_frequency(&self) -> f64 {
        let k = self.ks * self.kt / (self.ks + self.kt);
        libm::sqrt(k / self.ms) / (2.0 * PI)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_satisfy_the_eigenproblem() {
        let car = QuarterCar::<f64>::default();
        for (w, [zs, zu]) in car.undamped_modes() {
            let l = w * w;
            // (K - l M) phi = 0, relative to the size of K phi.
            let r0 = car.ks * (zs - zu) - l * car.ms * zs;
            let r1 = -car.ks * zs + (car.ks + car.kt) * zu - l * car.mu * zu;
            assert!(r0.abs() < 1e-9 * car.kt && r1.abs() < 1e-9 * car.kt, "{r0} {r1}");
        }
        let [(w1, _), (w2, _)] = car.undamped_modes();
        // Vieta: the product and sum of the squared frequencies are fixed by the coefficients.
        let (p, s) = (car.ks * car.kt / (car.ms * car.mu), car.ks / car.ms + (car.ks + car.kt) / car.mu);
        assert!(((w1 * w2).powi(2) / p - 1.0).abs() < 1e-12);
        assert!(((w1 * w1 + w2 * w2) / s - 1.0).abs() < 1e-12);
        // Body mode within 1% of the ride frequency (1.40 Hz), wheel hop within 1% of
        // sqrt((ks + kt) / mu) / 2 pi (14.44 Hz): the masses differ tenfold, so coupling is weak.
        assert!((w1 / (2.0 * PI) / car.ride_frequency() - 1.0).abs() < 0.01, "{}", w1 / (2.0 * PI));
        let hop = ((car.ks + car.kt) / car.mu).sqrt();
        assert!((w2 / hop - 1.0).abs() < 0.01 && w1 < w2, "{}", w2 / (2.0 * PI));
    }

    #[test]
    fn free_response_starts_at_the_initial_state_and_obeys_the_equations() {
        let car = QuarterCar { cs: 0.0, ..QuarterCar::<f64>::default() };
        let x0 = [0.01, -0.02, 0.3, 0.1];
        let x = car.free_undamped_response(0.0, x0);
        for i in 0..4 {
            assert!((x[i] - x0[i]).abs() < 1e-15);
        }
        // The velocities are the time derivatives of the positions, and the accelerations (central
        // second differences, error h^2/12 * w2^4 * |q| ~ 1e-5 relative) satisfy the model.
        let (t, h) = (0.37, 1e-5);
        let xp = car.free_undamped_response(t + h, x0);
        let xm = car.free_undamped_response(t - h, x0);
        let x = car.free_undamped_response(t, x0);
        let mut qdd = [0.0; 2];
        let _ = car.accelerations(t, &x[..2], &x[2..], &[0.0], &[0.0], &mut qdd);
        for i in 0..2 {
            assert!(((xp[i] - xm[i]) / (2.0 * h) - x[2 + i]).abs() < 1e-6);
            let fd = (xp[i] - 2.0 * x[i] + xm[i]) / (h * h);
            assert!((fd - qdd[i]).abs() < 1e-3 * qdd[i].abs().max(1.0), "{fd} vs {}", qdd[i]);
        }
    }

    #[test]
    fn frequency_response_limits() {
        let car = QuarterCar::<f64>::default();
        // At low frequency both masses follow the road; at high frequency the body is isolated.
        let [zs, zu] = car.frequency_response(1e-4);
        assert!((zs.amplitude - 1.0).abs() < 1e-6 && zs.phase.abs() < 1e-3);
        assert!((zu.amplitude - 1.0).abs() < 1e-6);
        let [zs, _] = car.frequency_response(2.0 * PI * 50.0);
        assert!(zs.amplitude < 0.01);
    }

    #[test]
    fn parameters_round_trip_and_bad_indices_are_harmless() {
        let mut car = QuarterCar::<f64>::default();
        for (i, p) in QUARTER_CAR_INFO.parameters.iter().enumerate() {
            assert_eq!(Model::<f64>::param(&car, i), p.default);
            car.set_param(i, 2.0 * p.default + 1.0);
            assert_eq!(car.param(i), 2.0 * p.default + 1.0);
        }
        assert!(car.param(6).is_nan());
        car.set_param(99, 1.0);
        assert_eq!(QUARTER_CAR_INFO.param_index("kt"), Some(4));
        assert_eq!(QUARTER_CAR_INFO.output_index("tyre_force"), Some(2));
        let mut qdd = [0.0; 2];
        let status = car.accelerations(0.0, &[0.0], &[0.0, 0.0], &[0.0], &[0.0], &mut qdd);
        assert_eq!(status, Status::NON_FINITE, "short slices are reported, not indexed");
    }
}
