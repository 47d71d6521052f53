"""Benchmarks of the Python package against the Rust it calls, each pair in the same run.

1. ``Model.accelerations`` on 1e6 states from Python (numpy in, numpy out, the GIL released) against
   the Rust row evaluation on a Rust copy of the same states, timed in Rust
   (``mechgen._mechgen._rust_rows_seconds``): the fastest of ``--repeats`` calls of each.
2. A Monte-Carlo study of 10,000 samples on a local Dask cluster (2 worker processes, 1 thread each,
   on 127.0.0.1; cluster start-up not counted) against the single-process ``mechgen montecarlo``
   command (``--mechgen`` is the binary, built with ``cargo build --release``) on all cores.

    python python/benches/bench_python.py --mechgen target/release/mechgen

Prints one JSON object with the times and the ratios (Python / Rust, Dask / CLI).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import mechgen
import mechgen.dask
from mechgen import _mechgen


def accelerations(model: str, rows: int, repeats: int) -> dict:
    m = mechgen.Model(model)
    rng = np.random.default_rng(1)
    states = rng.uniform(-0.03, 0.03, size=(rows, len(m.state_columns)))
    m.accelerations(states[:1000])  # warm the thread pool
    # Alternated, so that a change of the machine's load falls on both alike; the fastest of each.
    python, rust = float("inf"), float("inf")
    for _ in range(repeats):
        python = min(python, _timed(lambda: m.accelerations(states)))
        rust = min(rust, _mechgen._rust_rows_seconds(m._m, states, 1))
    return {
        "model": model,
        "rows": rows,
        "python_s": python,
        "rust_s": rust,
        "ratio": python / rust,
        "ns_per_row_python": python / rows * 1e9,
    }


def interpreter(rows: int) -> dict:
    mech = os.path.join(os.path.dirname(__file__), "..", "..", "generated", "models", "mcpherson_exact.mech")
    started = time.perf_counter()
    m = mechgen.Model.from_mech(mech)
    derive_s = time.perf_counter() - started
    states = np.random.default_rng(2).uniform(-0.03, 0.03, size=(rows, len(m.state_columns)))
    eval_s = _timed(lambda: m.accelerations(states))
    compiled = mechgen.Model("mcpherson-exact")
    many = np.random.default_rng(3).uniform(-0.03, 0.03, size=(200_000, len(m.state_columns)))
    one_core = min(_timed(lambda: compiled.accelerations(many, threads=1)) for _ in range(5)) / len(many)
    return {"rows": rows, "derive_s": derive_s, "us_per_row": eval_s / rows * 1e6,
            "compiled_one_core_ns_per_row": one_core * 1e9, "slowdown": eval_s / rows / one_core}


def dask_study(mechgen_bin: str, samples: int, shards: int) -> dict:
    from distributed import Client, LocalCluster

    study = dict(samples=samples, seed=3, vary={"ks": "normal(38404, 5%)", "ms": "uniform(400, 480)"},
                 t_end=2.0, warmup=0.5)
    cli = [mechgen_bin, "montecarlo", "--model", "mcpherson-exact", "--samples", str(samples), "--seed", "3",
           "--vary", "ks=normal(38404, 5%)", "ms=uniform(400, 480)", "--t-end", "2", "--warmup", "0.5"]
    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        subprocess.run(cli + ["-o", os.path.join(tmp, "cli.json")], check=True, capture_output=True)
        cli_s = time.perf_counter() - started
        started = time.perf_counter()
        mechgen.montecarlo("mcpherson-exact", **study)
        in_process_s = time.perf_counter() - started
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None) as cluster, Client(cluster) as client:
            client.run(lambda: __import__("mechgen"))  # import the package on the workers first
            started = time.perf_counter()
            merged = mechgen.dask.montecarlo(client, "mcpherson-exact", **study, shards=shards,
                                             output=os.path.join(tmp, "dask.json"))
            dask_s = time.perf_counter() - started
        with open(os.path.join(tmp, "cli.json")) as f:
            single = json.load(f)
    same = single["metrics"] == merged["metrics"]
    return {"samples": samples, "shards": shards, "cli_s": cli_s, "python_single_s": in_process_s, "dask_s": dask_s,
            "ratio": dask_s / cli_s, "same_metrics": same}


def _timed(f) -> float:
    started = time.perf_counter()
    f()
    return time.perf_counter() - started


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--mechgen", default="target/release/mechgen", help="the mechgen binary (release)")
    p.add_argument("--rows", type=int, default=1_000_000)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--samples", type=int, default=10_000)
    p.add_argument("--shards", type=int, default=8)
    p.add_argument("--skip-dask", action="store_true")
    a = p.parse_args()
    out = {"accelerations": [accelerations(m, a.rows, a.repeats) for m in ("mcpherson-exact", "quarter-car-linear")]}
    out["interpreter"] = interpreter(2000)
    if not a.skip_dask:
        out["dask"] = dask_study(a.mechgen, a.samples, a.shards)
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
