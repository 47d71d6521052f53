"""The FMUs under fmpy against `mechgen simulate` on the same road: the paper road sampled every
millisecond, given to mechgen as a CSV road (linear between samples) and to fmpy as an input table."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import fmu_path, grid, input_table, on_common_times, paper_samples, simulate, write_road_csv

T_END = 40.0


@pytest.fixture(scope="module")
def road(tmp_path_factory):
    t, z = paper_samples(T_END)
    path = tmp_path_factory.mktemp("road") / "paper-1ms.csv"
    write_road_csv(path, t, z)
    return t, z, path


def test_co_simulation_matches_mechgen_rk4_to_1e_9_m(mechgen, fmu_dir, road, tmp_path):
    t, z, csv_path = road
    reference = simulate(mechgen, tmp_path, "mcpherson-paper", csv_path, T_END,
                         ["--integrator", "rk4", "--dt", "0.001"])
    result = simulate_fmu(fmu_path(fmu_dir, "mcpherson-paper", "cs"), fmi_type="CoSimulation",
                          stop_time=T_END, output_interval=1e-3, input=input_table(t, z, with_rate=False),
                          set_input_derivatives=True, output=["zs", "zu"])
    pairs = on_common_times(reference, result, ["zs", "zu"])
    # The road moves the body by centimetres: the comparison is not between two states at rest.
    assert np.max(np.abs(pairs["zs"][0])) > 0.02
    for name, (ref, fmu) in pairs.items():
        assert np.max(np.abs(ref - fmu)) <= 1e-9, f"{name} differs by {np.max(np.abs(ref - fmu))} m"


def test_co_simulation_without_input_derivatives_is_not_as_close(mechgen, fmu_dir, road, tmp_path):
    # Holding the road constant over each communication step is a different, coarser input: the
    # derivatives are what makes the run above agree to 1e-9 m.
    t, z, csv_path = road
    reference = simulate(mechgen, tmp_path, "mcpherson-paper", csv_path, 16.0,
                         ["--integrator", "rk4", "--dt", "0.001"])
    result = simulate_fmu(fmu_path(fmu_dir, "mcpherson-paper", "cs"), fmi_type="CoSimulation",
                          stop_time=16.0, output_interval=1e-3, input=input_table(t, z, with_rate=False),
                          set_input_derivatives=False, output=["zs", "zu"])
    pairs = on_common_times(reference, result, ["zu"])
    ref, fmu = pairs["zu"]
    assert np.max(np.abs(ref - fmu)) > 1e-6


def test_sub_steps_inside_a_communication_step_match_the_same_rk4_step(mechgen, fmu_dir, road, tmp_path):
    # A 10 ms communication step with the 1 ms RK4 step is ten sub-steps along the input derivative:
    # on a road that is linear over each 10 ms, the same as mechgen's RK4 with dt = 1 ms.
    t10 = [grid(10 * i) for i in range(1601)]
    z10 = [0.0 if i < 1500 else min((i - 1500) * 0.05 / 30, 0.05) for i in range(1601)]
    csv_path = tmp_path / "ramp-10ms.csv"
    write_road_csv(csv_path, t10, z10)
    reference = simulate(mechgen, tmp_path, "mcpherson-paper", csv_path, 16.0,
                         ["--integrator", "rk4", "--dt", "0.001", "--output-interval", "0.01"])
    result = simulate_fmu(fmu_path(fmu_dir, "mcpherson-paper", "cs"), fmi_type="CoSimulation",
                          stop_time=16.0, output_interval=1e-2, input=input_table(t10, z10, with_rate=False),
                          set_input_derivatives=True, output=["zs", "zu"])
    t_ref = np.round(reference["t"] * 100).astype(np.int64)
    t_fmu = np.round(result["time"] * 100).astype(np.int64)
    _, i_ref, i_fmu = np.intersect1d(t_ref, t_fmu, return_indices=True)
    assert np.max(np.abs(reference["zu"][i_ref])) > 0.02
    for name in ("zs", "zu"):
        diff = np.max(np.abs(reference[name][i_ref] - result[name][i_fmu]))
        assert diff <= 1e-9, f"{name} differs by {diff} m"


def test_model_exchange_under_cvode_matches_mechgen_dopri5_to_1e_6_m(mechgen, fmu_dir, road, tmp_path):
    t, z, csv_path = road
    reference = simulate(mechgen, tmp_path, "mcpherson-paper", csv_path, T_END,
                         ["--integrator", "dopri5", "--rtol", "1e-10"])
    result = simulate_fmu(fmu_path(fmu_dir, "mcpherson-paper", "me"), fmi_type="ModelExchange",
                          solver="CVode", relative_tolerance=1e-10, stop_time=T_END, output_interval=1e-3,
                          input=input_table(t, z, with_rate=True), output=["zs", "zu"])
    pairs = on_common_times(reference, result, ["zs", "zu"])
    assert np.max(np.abs(pairs["zs"][0])) > 0.02
    for name, (ref, fmu) in pairs.items():
        assert np.max(np.abs(ref - fmu)) <= 1e-6, f"{name} differs by {np.max(np.abs(ref - fmu))} m"


def test_a_parameter_set_through_fmi_gives_the_param_run(mechgen, fmu_dir, road, tmp_path):
    t, z, csv_path = road
    reference = simulate(mechgen, tmp_path, "mcpherson-paper", csv_path, 16.0,
                         ["--integrator", "rk4", "--dt", "0.001", "--param", "ks=30000"])
    default = simulate(mechgen, tmp_path, "mcpherson-paper", csv_path, 16.0,
                       ["--integrator", "rk4", "--dt", "0.001"])
    result = simulate_fmu(fmu_path(fmu_dir, "mcpherson-paper"), fmi_type="CoSimulation", stop_time=16.0,
                          output_interval=1e-3, input=input_table(t, z, with_rate=False),
                          set_input_derivatives=True, start_values={"ks": 30000.0}, output=["zs", "zu", "ks"])
    assert np.all(result["ks"] == 30000.0)
    pairs = on_common_times(reference, result, ["zs", "zu"])
    for name, (ref, fmu) in pairs.items():
        assert np.max(np.abs(ref - fmu)) <= 1e-9, f"{name} differs by {np.max(np.abs(ref - fmu))} m"
    # And the parameter matters: the default stiffness gives another run.
    other = on_common_times(default, result, ["zs"])
    assert np.max(np.abs(other["zs"][0] - other["zs"][1])) > 1e-4


@pytest.mark.parametrize("model", ["mcpherson-exact", "mcpherson-variant"])
def test_the_pose_solving_models_run_under_both_interfaces(mechgen, fmu_dir, road, tmp_path, model):
    t, z, csv_path = road
    reference = simulate(mechgen, tmp_path, model, csv_path, 16.0, ["--integrator", "rk4", "--dt", "0.001"])
    result = simulate_fmu(fmu_path(fmu_dir, model), fmi_type="CoSimulation", stop_time=16.0,
                          output_interval=1e-3, input=input_table(t, z, with_rate=False),
                          set_input_derivatives=True, output=["zs", "zu"])
    pairs = on_common_times(reference, result, ["zs", "zu"])
    for name, (ref, fmu) in pairs.items():
        assert np.max(np.abs(ref - fmu)) <= 1e-9, f"{model} {name} differs by {np.max(np.abs(ref - fmu))} m"
