"""Shared helpers of the FMU tests: the FMUs and the mechgen binary that `.ci/fmu-tests` built, the
paper road sampled every millisecond, and `mechgen simulate` runs read back.

`.ci/fmu-tests` sets MECHGEN_BIN (the CLI) and MECHGEN_FMU_DIR (where it wrote
`<model>.fmu`, `<model>-cs.fmu` and `<model>-me.fmu`)."""

import csv
import os
import subprocess

import numpy as np
import pytest

MODELS = ["mcpherson-paper", "mcpherson-exact", "mcpherson-variant"]


def _size_input_derivative_buffers():
    """fmpy 0.3.32 gives `simulate_fmu(..., set_input_derivatives=True)` a buffer of 9 derivatives
    whatever the number of continuous inputs, and fails ("Can only assign sequence of same size")
    unless an FMU has exactly 9. This resizes the buffer to one entry per input after fmpy builds its
    input helper; nothing else of fmpy changes."""
    import fmpy.simulation as sim

    original = sim.Input.__init__
    if getattr(original, "_sized", False):
        return

    def init(self, fmu, modelDescription, signals, set_input_derivatives=False):
        original(self, fmu, modelDescription, signals, set_input_derivatives)
        if signals is not None:
            self.continuous = [
                c._replace(derivatives=(c.derivatives._type_ * len(c.vrs))()) for c in self.continuous
            ]

    init._sized = True
    sim.Input.__init__ = init


_size_input_derivative_buffers()


def _env(name):
    value = os.environ.get(name)
    if not value:
        pytest.exit(f"{name} is not set: run the FMU tests through .ci/fmu-tests", returncode=2)
    return value


@pytest.fixture(scope="session")
def mechgen():
    return _env("MECHGEN_BIN")


@pytest.fixture(scope="session")
def fmu_dir():
    return _env("MECHGEN_FMU_DIR")


def fmu_path(fmu_dir, model, kind="both"):
    suffix = "" if kind == "both" else f"-{kind}"
    path = os.path.join(fmu_dir, f"{model}{suffix}.fmu")
    assert os.path.isfile(path), f"{path} was not built"
    return path


def paper_height(t):
    """The paper's road, eq. (41): STEP(t, 15, 0, 15.01, 0.05) + STEP(t, 35, 0, 35.01, -0.05) with the
    cubic STEP h0 + (h1 - h0) s^2 (3 - 2 s), s clamped to [0, 1]."""

    def step(x, x0, h0, x1, h1):
        s = min(max((x - x0) / (x1 - x0), 0.0), 1.0)
        return h0 + (h1 - h0) * s * s * (3.0 - 2.0 * s)

    return step(t, 15.0, 0.0, 15.01, 0.05) + step(t, 35.0, 0.0, 35.01, -0.05)


def grid(k):
    """Time k ms as `mechgen simulate --dt 0.001` and fmpy compute it: k * 0.001 in floating point.
    Samples at these times are breakpoints that the fixed-step run lands on exactly (k / 1000 can
    differ from k * 0.001 by one unit in the last place, which would put a step's last stage on the
    far side of a breakpoint)."""
    return k * 0.001


def paper_samples(t_end, every_ms=1):
    """The paper road's heights every `every_ms` milliseconds, up to t_end."""
    n = int(round(t_end * 1000)) // every_ms
    t = [grid(i * every_ms) for i in range(n + 1)]
    return t, [paper_height(x) for x in t]


def write_road_csv(path, t, z):
    with open(path, "w", newline="") as f:
        f.write("t,zr\n")
        for a, b in zip(t, z):
            f.write(f"{a!r},{b!r}\n")


def slopes(t, z):
    """The slope of each interval between samples."""
    return [(z[i + 1] - z[i]) / (t[i + 1] - t[i]) for i in range(len(t) - 1)]


def input_table(t, z, with_rate):
    """The samples as an fmpy input table, linear between samples. Where the slope changes at a sample
    (a breakpoint of the piecewise-linear road), the sample appears twice, which fmpy reads as a time
    event: after it, the right-hand slope applies. With `with_rate`, a `zr_dot` column holds the slope
    (the left one on the first row of a breakpoint, the right one on the second)."""
    s = slopes(t, z)
    rows = []
    for i in range(len(t)):
        left = s[i - 1] if i > 0 else 0.0
        right = s[i] if i < len(s) else 0.0
        if with_rate:
            rows.append((t[i], z[i], left))
            if right != left:
                rows.append((t[i], z[i], right))
        else:
            rows.append((t[i], z[i]))
            if right != left:
                rows.append((t[i], z[i]))
    names = [("time", np.float64), ("zr", np.float64)] + ([("zr_dot", np.float64)] if with_rate else [])
    return np.array(rows, dtype=names)


def simulate(mechgen, tmp_path, model, road_csv, t_end, extra):
    """Runs `mechgen simulate` and returns its columns by name (units stripped)."""
    out = tmp_path / f"{model}-run.csv"
    cmd = [mechgen, "simulate", "--model", model, "--road", f"csv:{road_csv}", "--t-end", repr(t_end),
           "-o", str(out)] + extra
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.split(" [")[0] for h in rows[0]]
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


def on_common_times(reference, result, names):
    """The reference's and fmpy's columns at the times both recorded (1 ms grids)."""
    t_ref = np.round(reference["t"] * 1000).astype(np.int64)
    t_fmu = np.round(result["time"] * 1000).astype(np.int64)
    common, i_ref, i_fmu = np.intersect1d(t_ref, t_fmu, return_indices=True)
    assert len(common) > 0.99 * len(t_ref), "the runs do not share their recording times"
    return {n: (reference[n][i_ref], result[n][i_fmu]) for n in names}
