"""`mechgen fmu --mech`: a declaration written here, exported, validated and run, gives the run of the
shipped model it copies, bit for bit."""

import os
import subprocess

import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from conftest import fmu_path, input_table, paper_samples

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_a_declaration_exports_like_the_shipped_model(mechgen, fmu_dir, tmp_path):
    with open(os.path.join(REPO, "generated", "models", "mcpherson_paper.mech")) as f:
        text = f.read()
    assert 'model mcpherson_paper "mcpherson-paper";' in text
    mech = tmp_path / "my_car.mech"
    mech.write_text(text.replace('model mcpherson_paper "mcpherson-paper";', 'model my_car "my-car";'))
    out = tmp_path / "my-car.fmu"
    subprocess.run([mechgen, "fmu", "--mech", str(mech), "-o", str(out)], check=True,
                   stderr=subprocess.DEVNULL)
    assert validate_fmu(str(out)) == []
    t, z = paper_samples(16.0)
    runs = [simulate_fmu(path, fmi_type="CoSimulation", stop_time=16.0, output_interval=1e-3,
                         input=input_table(t, z, with_rate=False), set_input_derivatives=True,
                         output=["zs", "zu", "beta"])
            for path in (str(out), fmu_path(fmu_dir, "mcpherson-paper"))]
    assert np.max(np.abs(runs[0]["zs"])) > 0.02
    for name in ("zs", "zu", "beta"):
        assert np.array_equal(runs[0][name], runs[1][name]), name


def test_bad_arguments_exit_2_with_one_line_and_write_nothing(mechgen, tmp_path):
    out = tmp_path / "x.fmu"
    for args in (["--model", "no-such-model"], ["--model", "mcpherson-paper", "--step", "0"],
                 ["--mech", str(tmp_path / "missing.mech")]):
        r = subprocess.run([mechgen, "fmu", *args, "-o", str(out)], capture_output=True, text=True)
        assert r.returncode == 2, args
        assert r.stderr.count("\n") == 1 and r.stderr.startswith("error: "), r.stderr
        assert not out.exists()


def test_the_same_model_and_options_give_the_same_bytes(mechgen, fmu_dir, tmp_path):
    out = tmp_path / "again.fmu"
    r = subprocess.run([mechgen, "fmu", "--model", "mcpherson-paper", "-o", str(out)], check=True,
                       capture_output=True, text=True)
    assert r.stdout.startswith("mcpherson_paper: FMI 2.0 FMU (Co-Simulation and Model Exchange")
    with open(out, "rb") as a, open(fmu_path(fmu_dir, "mcpherson-paper"), "rb") as b:
        assert a.read() == b.read()
