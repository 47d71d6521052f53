//! A C program compiled with `cc` against the header that `mechgen build` writes calls the built
//! library: the model's description, parameters by name and index, accelerations, outputs, the fused
//! RK4 step, batches of rows, and the error codes of bad calls. Its numbers (printed with 17
//! significant digits, which round-trip) are compared bit for bit with the emitted solver compiled
//! into mechgen.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mechgen::models::mcpherson_paper::Params;
use mechgen::runtime::Model;

/// The cache shared by the tests that build solvers (the runtime compiles once per test run).
fn cache() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("mechgen-cache")
}

fn mechgen(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mechgen"))
        .env("MECHGEN_CACHE", cache())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

const PROGRAM: &str = r#"
#include <math.h>
#include <stdio.h>
#include "mcpherson_paper.h"

static void row(const char *key, const double *v, size_t n) {
    printf("%s", key);
    for (size_t i = 0; i < n; i++) printf(" %.17g", v[i]);
    printf("\n");
}

int main(void) {
    const mechgen_model_info_t *info = mechgen_model_info();
    printf("abi %u %u %u\n", mechgen_abi_version(), info->abi_version, MECHGEN_ABI_VERSION);
    printf("name %s\n", info->name);
    printf("counts %zu %zu %zu %zu\n", info->n_coordinates, info->n_inputs, info->n_outputs, info->n_parameters);
    printf("coordinates");
    for (size_t i = 0; i < info->n_coordinates; i++) printf(" %s:%s", info->coordinates[i], info->coordinate_units[i]);
    printf("\noutput_names");
    for (size_t i = 0; i < info->n_outputs; i++) printf(" %s:%s", info->outputs[i], info->output_units[i]);
    printf("\nparams");
    for (size_t i = 0; i < info->n_parameters; i++) {
        const mechgen_param_info_t *p = &info->parameters[i];
        printf(" %s:%s:%.17g:%d", p->name, p->unit, p->default_value, p->lo_open);
    }
    printf("\n");

    mechgen_instance *m = mechgen_instance_new();
    size_t ks = 99;
    int32_t rc = mechgen_param_index("ks", &ks);
    printf("ks_index %d %zu %d\n", rc, ks, MECHGEN_PARAM_ks);
    printf("set %d\n", mechgen_set_param(m, ks, 30000.0));
    double v = 0.0;
    rc = mechgen_get_param(m, ks, &v);
    printf("get %d %.17g\n", rc, v);

    double state[4] = {0.01, -0.02, 0.1, -0.3};
    double inputs[2] = {0.005, 0.2};
    double qdd[2], out[5];
    printf("rhs_status %d\n", mechgen_accelerations(m, 0.5, state, 4, inputs, 2, qdd, 2));
    row("rhs", qdd, 2);
    printf("outputs_status %d\n", mechgen_outputs(m, 0.5, state, 4, inputs, 2, out, 5));
    row("outputs", out, 5);
    double s[4] = {0.01, -0.02, 0.1, -0.3};
    double in3[6] = {0.005, 0.2, 0.0051, 0.2, 0.0052, 0.2};
    printf("step_status %d\n", mechgen_step_rk4(m, 0.5, 1e-3, s, 4, in3, 6));
    row("step", s, 4);

    printf("err_null_state %d\n", mechgen_accelerations(m, 0.5, NULL, 4, inputs, 2, qdd, 2));
    printf("err_null_instance %d\n", mechgen_accelerations(NULL, 0.5, state, 4, inputs, 2, qdd, 2));
    printf("err_null_out %d\n", mechgen_get_param(m, ks, NULL));
    printf("err_short_state %d\n", mechgen_accelerations(m, 0.5, state, 3, inputs, 2, qdd, 2));
    printf("err_short_step_inputs %d\n", mechgen_step_rk4(m, 0.5, 1e-3, s, 4, in3, 2));
    printf("err_index %d\n", mechgen_set_param(m, 99, 1.0));
    printf("err_range %d\n", mechgen_set_param(m, MECHGEN_PARAM_ms, -1.0));
    printf("err_nan %d\n", mechgen_set_param(m, MECHGEN_PARAM_ms, NAN));
    printf("err_name %d\n", mechgen_param_index("nope", &ks));
    printf("err_null_name %d\n", mechgen_param_index(NULL, &ks));
    printf("text_null %s\n", mechgen_status_text(MECHGEN_ERR_NULL));
    printf("text_unknown %s\n", mechgen_status_text(-1000));
    rc = mechgen_get_param(m, MECHGEN_PARAM_ms, &v);
    printf("get_after_refusals %d %.17g\n", rc, v);

    mechgen_batch *b = mechgen_batch_new(5);
    for (size_t r = 0; r < 5; r++) mechgen_batch_set_param(b, r, MECHGEN_PARAM_ks, 30000.0 + 1000.0 * (double)r);
    double states[20], ins[10], bq[10], ins3[30];
    int32_t st[5];
    for (size_t r = 0; r < 5; r++) {
        states[4 * r] = 0.01 * (double)r;
        states[4 * r + 1] = -0.02;
        states[4 * r + 2] = 0.1;
        states[4 * r + 3] = -0.3 + 0.05 * (double)r;
        ins[2 * r] = 0.005;
        ins[2 * r + 1] = 0.2;
        for (size_t k = 0; k < 3; k++) {
            ins3[6 * r + 2 * k] = 0.005 + 0.0001 * (double)k;
            ins3[6 * r + 2 * k + 1] = 0.2;
        }
    }
    printf("batch_status %d\n", mechgen_batch_accelerations(b, 0.5, states, 20, ins, 10, bq, 10, st, 5));
    row("batch_rhs", bq, 10);
    printf("batch_step_status %d\n", mechgen_batch_step_rk4(b, 0.5, 1e-3, states, 20, ins3, 30, st, 5));
    row("batch_step", states, 20);
    printf("err_batch_short %d\n", mechgen_batch_accelerations(b, 0.5, states, 19, ins, 10, bq, 10, st, 5));
    printf("err_batch_row %d\n", mechgen_batch_set_param(b, 5, 0, 1.0));
    printf("err_handle %d\n", mechgen_accelerations((const mechgen_instance *)b, 0.5, state, 4, inputs, 2, qdd, 2));
    printf("batch_zero_is_null %d\n", mechgen_batch_new(0) == NULL);
    mechgen_batch_free(b);
    mechgen_instance_free(m);
    mechgen_instance_free(NULL);
    printf("done\n");
    return 0;
}
"#;

/// Each line of the program's output, by its first word.
fn lines(text: &str) -> HashMap<String, Vec<String>> {
    text.lines()
        .filter_map(|l| {
            let mut words = l.split(' ').map(str::to_string);
            Some((words.next()?, words.collect()))
        })
        .collect()
}

fn numbers(out: &HashMap<String, Vec<String>>, key: &str) -> Vec<f64> {
    out[key].iter().map(|w| w.parse().unwrap_or_else(|_| panic!("{key}: `{w}` is not a number"))).collect()
}

fn code(out: &HashMap<String, Vec<String>>, key: &str) -> i32 {
    out[key][0].parse().unwrap()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_c_program_calls_the_built_library_and_its_numbers_are_the_emitted_solvers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = mechgen(d, &["build", "--model", "mcpherson-paper", "-o", "lib"]);
    assert!(o.status.success(), "build failed: {}", String::from_utf8_lossy(&o.stderr));
    let lib = d.join("lib");
    assert!(lib.join("libmcpherson_paper.so").is_file() && lib.join("mcpherson_paper.h").is_file());
    std::fs::write(d.join("prog.c"), PROGRAM).unwrap();
    let cc = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o", "prog", "prog.c", "-Ilib", "-Llib"])
        .args(["-lmcpherson_paper", "-Wl,-rpath,lib", "-lm"])
        .current_dir(d)
        .output()
        .expect("cc runs");
    assert!(cc.status.success(), "cc failed: {}", String::from_utf8_lossy(&cc.stderr));
    let run = Command::new(d.join("prog")).current_dir(d).output().expect("the program runs");
    assert!(run.status.success(), "the program failed: {}", String::from_utf8_lossy(&run.stderr));
    let text = String::from_utf8(run.stdout).unwrap();
    let out = lines(&text);
    assert!(out.contains_key("done"), "{text}");

    // The description.
    assert_eq!(out["abi"], ["1", "1", "1"]);
    assert_eq!(out["name"], ["mcpherson-paper"]);
    assert_eq!(out["counts"], ["2", "1", "5", "9"]);
    assert_eq!(out["coordinates"], ["zs:m", "zu:m"]);
    assert_eq!(out["output_names"], ["yc:m", "beta:rad", "theta:rad", "l:m", "ytl:m"]);
    assert_eq!(out["params"][0], "ms:kg:439.39999999999998:1");
    assert_eq!(out["params"][2], "ks:N/m:38404:1");
    assert_eq!(out["ks_index"], ["0", "2", "2"]);
    assert_eq!(out["set"], ["0"]);
    assert_eq!(out["get"], ["0", "30000"]);

    // The numbers, against the emitted solver with the same parameters.
    let mut p = Params::<f64>::default();
    p.set_ks(30000.0);
    let (q, qd, u, ud) = ([0.01, -0.02], [0.1, -0.3], [0.005], [0.2]);
    let mut a = [0.0; 2];
    assert!(p.accelerations(0.5, &q, &qd, &u, &ud, &mut a).is_ok());
    assert_eq!(code(&out, "rhs_status"), 0);
    assert_eq!(bits(&numbers(&out, "rhs")), bits(&a));
    let mut y = [0.0; 5];
    assert!(p.outputs(0.5, &q, &qd, &u, &ud, &mut y).is_ok());
    assert_eq!(code(&out, "outputs_status"), 0);
    assert_eq!(bits(&numbers(&out, "outputs")), bits(&y));
    let (mut sq, mut sqd) = (q, qd);
    let stage_u: [&[f64]; 3] = [&[0.005], &[0.0051], &[0.0052]];
    assert!(p.step_rk4(0.5, 1e-3, &mut sq, &mut sqd, stage_u, [&ud, &ud, &ud]).is_ok());
    assert_eq!(code(&out, "step_status"), 0);
    assert_eq!(bits(&numbers(&out, "step")), bits(&[sq[0], sq[1], sqd[0], sqd[1]]));

    // Bad calls are error codes, and a refused value leaves the parameter as it was.
    for (key, expected) in [
        ("err_null_state", -1),
        ("err_null_instance", -1),
        ("err_null_out", -1),
        ("err_short_state", -2),
        ("err_short_step_inputs", -2),
        ("err_index", -3),
        ("err_range", -4),
        ("err_nan", -4),
        ("err_name", -5),
        ("err_null_name", -1),
        ("err_batch_short", -2),
        ("err_batch_row", -3),
        ("err_handle", -6),
    ] {
        assert_eq!(code(&out, key), expected, "{key}");
    }
    assert_eq!(out["text_null"].join(" "), "NULL or misaligned pointer");
    assert_eq!(out["text_unknown"].join(" "), "unknown status code");
    assert_eq!(out["get_after_refusals"], ["0", "439.39999999999998"]);
    assert_eq!(out["batch_zero_is_null"], ["1"]);

    // The batch (five rows: one full vector of four and one padded), row by row against the scalar
    // solver with each row's parameters.
    assert_eq!(code(&out, "batch_status"), 0);
    assert_eq!(code(&out, "batch_step_status"), 0);
    let (rhs, step) = (numbers(&out, "batch_rhs"), numbers(&out, "batch_step"));
    for r in 0..5 {
        let rf = r as f64;
        let mut p = Params::<f64>::default();
        p.set_ks(30000.0 + 1000.0 * rf);
        let (mut q, mut qd) = ([0.01 * rf, -0.02], [0.1, -0.3 + 0.05 * rf]);
        let mut a = [0.0; 2];
        assert!(p.accelerations(0.5, &q, &qd, &[0.005], &[0.2], &mut a).is_ok());
        assert_eq!(bits(&rhs[2 * r..2 * r + 2]), bits(&a), "row {r}");
        // The stage inputs as the program computes them (not the decimal literals).
        let stage: Vec<[f64; 1]> = (0..3).map(|k| [0.005 + 0.0001 * k as f64]).collect();
        let stage_u: [&[f64]; 3] = [&stage[0], &stage[1], &stage[2]];
        assert!(p.step_rk4(0.5, 1e-3, &mut q, &mut qd, stage_u, [&[0.2], &[0.2], &[0.2]]).is_ok());
        assert_eq!(bits(&step[4 * r..4 * r + 4]), bits(&[q[0], q[1], qd[0], qd[1]]), "row {r}");
    }
}
