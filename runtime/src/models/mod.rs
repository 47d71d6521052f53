//! Hand-written models shipped with the runtime: the linear quarter car, which the `mechgen` tool
//! registers as `quarter-car-linear` beside the emitted solvers.

mod quarter_car;

pub use quarter_car::{Phasor, QUARTER_CAR_INFO, QuarterCar};
