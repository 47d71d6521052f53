//! The bridge from a [`Model`] and its road inputs to the integrators: a [`SecondOrderSystem`] with
//! state `x = [q, q_dot]`, inputs `u` the road heights and `ud` their derivatives at `t`.

use core::marker::PhantomData;

use crate::integrate::SecondOrderSystem;
use crate::model::{Model, Status};
use crate::road::Road;
use crate::scalar::Scalar;

/// Most inputs a model may have in a [`ModelSystem`] (their values live on the stack).
pub const MAX_INPUTS: usize = 16;

/// Why a model and its roads do not fit together.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SystemError {
    /// The number of roads is not the number of model inputs.
    #[error("the model has {expected} input(s) but {found} road(s) were given")]
    InputCount {
        /// Model inputs.
        expected: usize,
        /// Roads given.
        found: usize,
    },
    /// The model has more than [`MAX_INPUTS`] inputs.
    #[error("the model has {inputs} inputs; at most {MAX_INPUTS} are supported")]
    TooManyInputs {
        /// Model inputs.
        inputs: usize,
    },
}

/// A model driven by one road per input.
pub struct ModelSystem<'a, S, M, R> {
    model: &'a M,
    roads: &'a [R],
    _scalar: PhantomData<S>,
}

impl<S, M, R> Clone for ModelSystem<'_, S, M, R> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<S, M, R> Copy for ModelSystem<'_, S, M, R> {}

impl<'a, S: Scalar, M: Model<S>, R: Road> ModelSystem<'a, S, M, R> {
    /// `roads[i]` drives input `i` of the model (`M::INFO.inputs[i]`).
    pub fn new(model: &'a M, roads: &'a [R]) -> Result<Self, SystemError> {
        let inputs = model.info().inputs.len();
        if inputs > MAX_INPUTS {
            return Err(SystemError::TooManyInputs { inputs });
        }
        if roads.len() != inputs {
            return Err(SystemError::InputCount { expected: inputs, found: roads.len() });
        }
        Ok(Self { model, roads, _scalar: PhantomData })
    }

    /// The model.
    pub fn model(&self) -> &'a M {
        self.model
    }

    /// The roads.
    pub fn roads(&self) -> &'a [R] {
        self.roads
    }

    /// Writes the road heights to `u` and their derivatives to `ud` (at least one entry per input).
    pub fn inputs(&self, t: f64, u: &mut [f64], ud: &mut [f64]) {
        for ((road, u), ud) in self.roads.iter().zip(u.iter_mut()).zip(ud.iter_mut()) {
            (*u, *ud) = road.eval(t);
        }
    }

    /// Calls `f` with the inputs at `t` as scalars.
    fn with_inputs<T>(&self, t: f64, f: impl FnOnce(&[S], &[S]) -> T) -> T {
        let m = self.roads.len();
        let mut u = [S::splat(0.0); MAX_INPUTS];
        let mut ud = [S::splat(0.0); MAX_INPUTS];
        for (i, road) in self.roads.iter().enumerate() {
            let (h, d) = road.eval(t);
            u[i] = S::splat(h);
            ud[i] = S::splat(d);
        }
        f(&u[..m], &ud[..m])
    }

    /// The model's outputs at `(t, x)`, `x = [q, q_dot]`.
    pub fn outputs(&self, t: f64, x: &[S], out: &mut [S]) -> Status {
        let n = self.model.info().coordinates.len();
        if x.len() != 2 * n || out.len() != self.model.info().outputs.len() {
            return Status::NON_FINITE;
        }
        let (q, qd) = x.split_at(n);
        self.with_inputs(t, |u, ud| self.model.outputs(S::splat(t), q, qd, u, ud, out))
    }
}

impl<S: Scalar, M: Model<S>, R: Road> SecondOrderSystem<S> for ModelSystem<'_, S, M, R> {
    fn coordinates(&self) -> usize {
        self.model.info().coordinates.len()
    }

    fn accelerations(&self, t: f64, q: &[S], qd: &[S], qdd: &mut [S]) -> Status {
        let n = self.model.info().coordinates.len();
        if q.len() != n || qd.len() != n || qdd.len() != n {
            return Status::NON_FINITE;
        }
        self.with_inputs(t, |u, ud| self.model.accelerations(S::splat(t), q, qd, u, ud, qdd))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::OdeSystem;
    use crate::models::QuarterCar;
    use crate::road::{Constant, Sine};

    #[test]
    fn the_state_is_positions_then_velocities_and_the_road_is_the_input() {
        let car = QuarterCar::<f64>::default();
        let road = [Constant { height: 0.01 }];
        let sys = ModelSystem::new(&car, &road).unwrap();
        assert_eq!(OdeSystem::<f64>::dim(&sys), 4);
        let x = [0.0, 0.0, 0.1, -0.2];
        let mut dx = [0.0; 4];
        assert!(sys.rhs(0.0, &x, &mut dx).is_ok());
        assert_eq!(&dx[..2], &[0.1, -0.2]);
        let mut qdd = [0.0; 2];
        let status = car.accelerations(0.0, &x[..2], &x[2..], &[0.01], &[0.0], &mut qdd);
        assert!(status.is_ok());
        assert_eq!(&dx[2..], &qdd);
        let mut u = [0.0];
        let mut ud = [0.0];
        sys.inputs(3.0, &mut u, &mut ud);
        assert_eq!((u[0], ud[0]), (0.01, 0.0));
    }

    #[test]
    fn the_road_derivative_reaches_the_model() {
        // With tyre damping, zu'' depends on zr': compare against the model called by hand.
        let car = QuarterCar::<f64> { ct: 3100.0, ..QuarterCar::default() };
        let road = [Sine::new(0.01, 2.0, 0.0).unwrap()];
        let sys = ModelSystem::new(&car, &road).unwrap();
        let mut qdd = [0.0; 2];
        assert!(sys.accelerations(0.0, &[0.0, 0.0], &[0.0, 0.0], &mut qdd).is_ok());
        let (zr, zr_dot) = road[0].eval(0.0);
        let mut expected = [0.0; 2];
        let _ = car.accelerations(0.0, &[0.0, 0.0], &[0.0, 0.0], &[zr], &[zr_dot], &mut expected);
        assert_eq!(qdd, expected);
        assert!(qdd[1] > 0.0, "a rising road pushes the wheel up through the tyre damper");
    }

    #[test]
    fn input_count_must_match() {
        let car = QuarterCar::<f64>::default();
        let none: [Constant; 0] = [];
        assert_eq!(ModelSystem::new(&car, &none).err(), Some(SystemError::InputCount { expected: 1, found: 0 }));
        let two = [Constant { height: 0.0 }, Constant { height: 0.0 }];
        assert_eq!(
            ModelSystem::new(&car, &two).err().map(|e| e.to_string()),
            Some("the model has 1 input(s) but 2 road(s) were given".into())
        );
        assert_eq!(
            SystemError::TooManyInputs { inputs: 17 }.to_string(),
            "the model has 17 inputs; at most 16 are supported"
        );
    }
}
