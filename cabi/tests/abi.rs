//! The exported functions called from Rust, on the linear quarter car of the runtime: the description
//! read back through the C structures, bad pointers and lengths as error codes, batches bit for bit
//! the scalar results (a padded last vector included), and the header's text.
// The exported functions are `unsafe extern "C"`: calling them is what this test is for.
#![allow(unsafe_code)]

use core::ffi::{CStr, c_void};

use mechgen_cabi::{Description, codes};
use mechgen_runtime::Model;
use mechgen_runtime::models::QuarterCar;

mechgen_cabi::export_c_abi!(QuarterCar);

use mechgen_c_abi::*;

const STATE: [f64; 4] = [0.01, -0.02, 0.3, -0.1];
const INPUTS: [f64; 2] = [0.004, 0.25];

fn rhs(inst: *const c_void, state: &[f64], inputs: &[f64], qdd: &mut [f64]) -> i32 {
    // SAFETY: the slices are valid for their lengths.
    unsafe {
        mechgen_accelerations(
            inst,
            0.0,
            state.as_ptr(),
            state.len(),
            inputs.as_ptr(),
            inputs.len(),
            qdd.as_mut_ptr(),
            qdd.len(),
        )
    }
}

#[test]
fn the_description_reads_back_as_the_models_info() {
    // SAFETY: the pointer is this library's own description.
    let d = unsafe { mechgen_cabi::ffi::describe(mechgen_model_info()) }.unwrap();
    assert_eq!(d, Description::of(<QuarterCar<f64> as Model<f64>>::INFO));
    assert_eq!(d.name, "quarter-car-linear");
    assert_eq!(d.coordinates[0], ("zs".to_string(), "m".to_string()));
    assert_eq!(mechgen_abi_version(), mechgen_cabi::ABI_VERSION);
    let leaked = d.leak();
    assert_eq!(leaked, <QuarterCar<f64> as Model<f64>>::INFO);
}

#[test]
fn scalar_calls_compute_the_model_and_bad_calls_are_codes() {
    let inst = mechgen_instance_new();
    let mut index = 99;
    // SAFETY: a NUL-terminated name and a writable index.
    assert_eq!(unsafe { mechgen_param_index(c"ks".as_ptr(), &mut index) }, codes::OK);
    // SAFETY: a live instance.
    assert_eq!(unsafe { mechgen_set_param(inst, index, 30000.0) }, codes::OK);
    let car = QuarterCar::<f64> { ks: 30000.0, ..QuarterCar::default() };
    let mut expected = [0.0; 2];
    assert!(car.accelerations(0.0, &STATE[..2], &STATE[2..], &INPUTS[..1], &INPUTS[1..], &mut expected).is_ok());
    let mut qdd = [0.0; 2];
    assert_eq!(rhs(inst, &STATE, &INPUTS, &mut qdd), codes::OK);
    assert_eq!(qdd.map(f64::to_bits), expected.map(f64::to_bits));

    assert_eq!(rhs(inst, &STATE[..3], &INPUTS, &mut qdd), codes::ERR_LENGTH);
    assert_eq!(rhs(inst, &STATE, &INPUTS[..1], &mut qdd), codes::ERR_LENGTH);
    assert_eq!(rhs(inst, &STATE, &INPUTS, &mut qdd[..1]), codes::ERR_LENGTH);
    assert_eq!(rhs(core::ptr::null(), &STATE, &INPUTS, &mut qdd), codes::ERR_NULL);
    // SAFETY: NULL arrays with lengths, which the function checks.
    let null_state =
        unsafe { mechgen_accelerations(inst, 0.0, core::ptr::null(), 4, INPUTS.as_ptr(), 2, qdd.as_mut_ptr(), 2) };
    assert_eq!(null_state, codes::ERR_NULL);
    // SAFETY: a pointer one byte into an array: misaligned, which the function checks before reading.
    let misaligned = unsafe {
        let p = STATE.as_ptr().cast::<u8>().add(1).cast::<f64>();
        mechgen_accelerations(inst, 0.0, p, 3, INPUTS.as_ptr(), 2, qdd.as_mut_ptr(), 2)
    };
    assert_eq!(misaligned, codes::ERR_NULL);
    // SAFETY: a live instance; out-of-range values are refused.
    unsafe {
        assert_eq!(mechgen_set_param(inst, 99, 1.0), codes::ERR_INDEX);
        assert_eq!(mechgen_set_param(inst, 0, -1.0), codes::ERR_RANGE);
        assert_eq!(mechgen_set_param(inst, 0, f64::INFINITY), codes::ERR_RANGE);
        assert_eq!(mechgen_param_index(c"nope".as_ptr(), &mut index), codes::ERR_NAME);
        assert_eq!(mechgen_param_index(c"ks".as_ptr(), core::ptr::null_mut()), codes::ERR_NULL);
    }
    let batch = mechgen_batch_new(3);
    assert_eq!(rhs(batch, &STATE, &INPUTS, &mut qdd), codes::ERR_HANDLE, "a batch is not an instance");
    // SAFETY: live handles, freed once; the free functions refuse the other kind and NULL.
    unsafe {
        mechgen_instance_free(batch);
        mechgen_batch_free(batch);
        mechgen_instance_free(inst);
        mechgen_instance_free(core::ptr::null_mut());
    }
    assert!(mechgen_batch_new(0).is_null());
}

#[test]
fn batch_rows_are_the_scalar_results_bit_for_bit() {
    const ROWS: usize = 7;
    let batch = mechgen_batch_new(ROWS);
    let mut states = Vec::new();
    let mut inputs = Vec::new();
    let mut stage_inputs = Vec::new();
    for r in 0..ROWS {
        let x = r as f64;
        // SAFETY: a live batch.
        assert_eq!(unsafe { mechgen_batch_set_param(batch, r, 2, 20000.0 + 2500.0 * x) }, codes::OK);
        states.extend([0.01 * x, -0.02, 0.3 - 0.1 * x, -0.1]);
        inputs.extend([0.004 * x, 0.25]);
        for k in 0..3 {
            stage_inputs.extend([0.004 * x + 0.001 * k as f64, 0.25]);
        }
    }
    let mut qdd = vec![0.0; 2 * ROWS];
    let mut status = vec![99; ROWS];
    let mut stepped = states.clone();
    // SAFETY: every array holds the lengths given.
    unsafe {
        let code = mechgen_batch_accelerations(
            batch,
            0.0,
            states.as_ptr(),
            states.len(),
            inputs.as_ptr(),
            inputs.len(),
            qdd.as_mut_ptr(),
            qdd.len(),
            status.as_mut_ptr(),
            status.len(),
        );
        assert_eq!(code, codes::OK);
        let code = mechgen_batch_step_rk4(
            batch,
            0.0,
            1e-3,
            stepped.as_mut_ptr(),
            stepped.len(),
            stage_inputs.as_ptr(),
            stage_inputs.len(),
            status.as_mut_ptr(),
            status.len(),
        );
        assert_eq!(code, codes::OK);
        let short = mechgen_batch_accelerations(
            batch,
            0.0,
            states.as_ptr(),
            states.len() - 1,
            inputs.as_ptr(),
            inputs.len(),
            qdd.as_mut_ptr(),
            qdd.len(),
            status.as_mut_ptr(),
            status.len(),
        );
        assert_eq!(short, codes::ERR_LENGTH);
        let mut value = 0.0;
        assert_eq!(mechgen_batch_get_param(batch, 6, 2, &mut value), codes::OK);
        assert_eq!(value, 35000.0);
        assert_eq!(mechgen_batch_get_param(batch, 7, 2, &mut value), codes::ERR_INDEX);
    }
    assert_eq!(status, vec![0; ROWS]);
    for r in 0..ROWS {
        let car = QuarterCar::<f64> { ks: 20000.0 + 2500.0 * r as f64, ..QuarterCar::default() };
        let s = &states[4 * r..4 * r + 4];
        let u = &inputs[2 * r..2 * r + 2];
        let mut a = [0.0; 2];
        assert!(car.accelerations(0.0, &s[..2], &s[2..], &u[..1], &u[1..], &mut a).is_ok());
        assert_eq!(qdd[2 * r..2 * r + 2].iter().map(|v| v.to_bits()).collect::<Vec<_>>(), a.map(f64::to_bits));
        let (mut q, mut qd) = ([s[0], s[1]], [s[2], s[3]]);
        let i = &stage_inputs[6 * r..6 * r + 6];
        assert!(
            car.step_rk4(0.0, 1e-3, &mut q, &mut qd, [&i[0..1], &i[2..3], &i[4..5]], [&i[1..2], &i[3..4], &i[5..6]])
                .is_ok()
        );
        let got: Vec<u64> = stepped[4 * r..4 * r + 4].iter().map(|v| v.to_bits()).collect();
        assert_eq!(got, [q[0], q[1], qd[0], qd[1]].map(f64::to_bits), "row {r}");
    }
    // SAFETY: a live batch, freed once.
    unsafe { mechgen_batch_free(batch) };
}

#[test]
fn every_code_has_a_text_and_the_header_is_deterministic() {
    for (code, name, text) in mechgen_cabi::CODES {
        // SAFETY: the returned text is static and NUL-terminated.
        let got = unsafe { CStr::from_ptr(mechgen_status_text(*code)) };
        assert_eq!(got, *text, "{name}");
    }
    assert_eq!(
        mechgen_cabi::status_text(3).to_str().unwrap(),
        "several model failures (singular, non-finite, outside the domain)"
    );
    assert_eq!(mechgen_cabi::status_text(-77).to_str().unwrap(), "unknown status code");
    let d = Description::of(<QuarterCar<f64> as Model<f64>>::INFO);
    let h = mechgen_cabi::header(&d, "quarter_car");
    assert_eq!(h, mechgen_cabi::header(&d, "quarter_car"));
    assert!(h.contains("#ifndef QUARTER_CAR_H\n#define QUARTER_CAR_H\n"));
    assert!(h.contains("#define MECHGEN_N_COORDINATES 2\n#define MECHGEN_N_INPUTS 1\n"));
    assert!(h.contains("#define MECHGEN_PARAM_ks 2\n"));
    assert!(h.contains("#define MECHGEN_ERR_LENGTH (-2) /* array shorter than the model needs */\n"));
    assert!(h.contains(" *      0 ms [kg] = "));
    assert!(h.ends_with("#endif /* QUARTER_CAR_H */\n"));
}
