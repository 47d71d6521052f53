"""Monte-Carlo studies from Python: the CLI's options, shards and merges, refusals."""

import json
import warnings

import pytest

import mechgen
from conftest import STUDY, without_run


def test_shards_merged_are_the_single_run(tmp_path):
    single = mechgen.montecarlo("quarter-car-linear", **STUDY, threads=2, csv=tmp_path / "single.csv")
    assert single["samples"] == 157 and single["failures"] == 0
    assert set(single["metrics"]) == {"body_accel_rms", "body_accel_wk_rms", "tyre_load_rms", "suspension_travel_max"}
    parts = []
    for i in range(3):
        path = tmp_path / f"p{i}.json"
        part = mechgen.montecarlo("quarter-car-linear", **STUDY, shard=(i, 3), threads=1, lanes=8, output=path)
        assert part["shard"]["index"] == i and part["study"]["seed"] == 5
        parts.append(path)
    merged = mechgen.merge(reversed(parts), csv=tmp_path / "merged.csv", output=tmp_path / "merged.json")
    assert without_run(merged) == without_run(single)
    assert merged["lanes"] == 8 and merged["threads"] == 1
    assert (tmp_path / "single.csv").read_bytes() == (tmp_path / "merged.csv").read_bytes()
    assert json.loads((tmp_path / "merged.json").read_text()) == merged


def test_a_model_brings_its_settings_and_refusals_are_exceptions(tmp_path):
    m = mechgen.Model("quarter-car-linear").set(ct=150.0)
    study = {k: v for k, v in STUDY.items() if k != "params"}
    a = mechgen.montecarlo(m, **study)
    b = mechgen.montecarlo("quarter-car-linear", **STUDY)
    assert a["metrics"] == b["metrics"] and a["parameters"]["ct"] == 150.0
    with pytest.raises(mechgen.MechgenError, match="--vary `kk=normal"):
        mechgen.montecarlo("quarter-car-linear", 10, vary={"kk": "normal(1, 2)"})
    with pytest.raises(mechgen.MechgenError, match="is not a shard I/N"):
        mechgen.montecarlo("quarter-car-linear", 10, shard=(2, 2))
    mechgen.montecarlo("quarter-car-linear", **STUDY, shard=(0, 2), output=tmp_path / "a.json")
    with pytest.raises(mechgen.MechgenError, match="shard 1/2 of the study is missing"):
        mechgen.merge([tmp_path / "a.json"])


def test_failed_samples_are_a_warning_and_listed():
    # A sprung mass drawn below zero is outside its range: those samples fail and are listed.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = mechgen.montecarlo("quarter-car-linear", 40, vary={"ms": "normal(50, 60)"}, t_end=0.5)
    assert s["failures"] > 0 and s["failed_samples"][0]["status"] == "parameter outside its range"
    assert any(issubclass(w.category, mechgen.SampleFailureWarning) for w in caught)
