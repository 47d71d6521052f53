//! The FMI state machine and the Co-Simulation step without an importer, on the paper model: the
//! order of calls FMI 2.0 allows, and a Co-Simulation step checked against the model's own RK4 step.

use mechgen_fmi::{Config, Instance, Kind, Kinds, Mode, types::Status};
use mechgen_generated::mcpherson_paper::Params;
use mechgen_runtime::Model;

const CONFIG: Config = Config { kinds: Kinds::Both, step: 1e-3 };
const ZR: u32 = 7;
const ZU: u32 = 2;

fn started(kind: Kind) -> Instance<Params<f64>> {
    let mut i = Instance::new(kind, CONFIG);
    i.setup_experiment(0.0).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i
}

#[test]
fn co_simulation_goes_through_the_fmi_states() {
    let mut i = Instance::<Params<f64>>::new(Kind::CoSimulation, CONFIG);
    assert_eq!(i.mode(), Mode::Instantiated);
    assert_eq!(i.do_step(0.0, 1e-3).unwrap_err().status, Status::Error);
    i.setup_experiment(2.0).unwrap();
    i.enter_initialization_mode().unwrap();
    assert_eq!(i.mode(), Mode::Initialization);
    assert!(i.setup_experiment(0.0).is_err());
    i.exit_initialization_mode().unwrap();
    assert_eq!(i.mode(), Mode::StepComplete);
    i.do_step(2.0, 1e-3).unwrap();
    assert_eq!(i.time(), 2.0 + 1e-3);
    assert!(i.enter_event_mode().is_err());
    i.terminate().unwrap();
    assert_eq!(i.mode(), Mode::Terminated);
    assert!(i.do_step(i.time(), 1e-3).is_err());
    i.reset();
    assert_eq!((i.mode(), i.time()), (Mode::Instantiated, 0.0));
}

#[test]
fn model_exchange_goes_through_the_fmi_states() {
    let mut i = started(Kind::ModelExchange);
    assert_eq!(i.mode(), Mode::Event);
    assert!(i.completed_integrator_step().is_err());
    i.new_discrete_states().unwrap();
    i.enter_continuous_time_mode().unwrap();
    i.set_time(0.5).unwrap();
    i.completed_integrator_step().unwrap();
    // Tunable parameters change only at events in Model Exchange.
    assert!(i.set_real(&[16], &[30000.0]).is_err());
    i.enter_event_mode().unwrap();
    i.set_real(&[16], &[30000.0]).unwrap();
    assert!(i.do_step(0.5, 1e-3).is_err());
}

#[test]
fn a_communication_step_is_the_models_rk4_sub_steps_along_the_input_derivative() {
    let slope = 0.3;
    let mut i = started(Kind::CoSimulation);
    i.set_real(&[ZR], &[0.0]).unwrap();
    i.set_real_input_derivatives(&[ZR], &[1], &[slope]).unwrap();
    i.do_step(0.0, 4e-3).unwrap();
    // Four RK4 steps of 1 ms of the model itself, the road rising at `slope`.
    let p = Params::<f64>::default();
    let (mut q, mut qd) = ([0.0; 2], [0.0; 2]);
    for k in 0..4 {
        let t = k as f64 * 1e-3;
        let u = [[slope * t], [slope * (t + 5e-4)], [slope * (t + 1e-3)]];
        let ud = [[slope]; 3];
        assert!(p.step_rk4(t, 1e-3, &mut q, &mut qd, [&u[0], &u[1], &u[2]], [&ud[0], &ud[1], &ud[2]]).is_ok());
    }
    let mut zu = [0.0];
    i.get_real(&[ZU], &mut zu).unwrap();
    assert!(zu[0] > 0.0);
    assert!((zu[0] - q[1]).abs() <= 1e-15, "{} vs {}", zu[0], q[1]);
    // The derivative held for that step only: the next one holds zr.
    i.do_step(4e-3, 1e-3).unwrap();
    let mut zr = [f64::NAN];
    i.get_real(&[ZR], &mut zr).unwrap();
    assert_eq!(zr[0], 0.0);
}

#[test]
fn refused_calls_change_nothing() {
    let mut i = started(Kind::CoSimulation);
    let before = i.snapshot();
    assert!(i.set_real(&[16, ZR], &[30000.0, f64::NAN]).is_err());
    assert!(i.set_real(&[9999], &[1.0]).is_err());
    assert!(i.set_real_input_derivatives(&[16], &[1], &[1.0]).is_err());
    assert_eq!(i.snapshot(), before);
    assert_eq!(i.model().param(2), 38404.0);
}
