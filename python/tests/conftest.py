"""Shared fixtures: the repository's paths and a small Monte-Carlo study."""

import os
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]

#: A study small enough for a test: the linear quarter car, class C roads, two varied parameters.
STUDY = dict(
    samples=157,
    seed=5,
    vary={"ks": "normal(30000, 8%)", "ms": "uniform(380, 440)"},
    params={"ct": 150.0},
    t_end=1.5,
    warmup=0.5,
)


def without_run(summary: dict) -> dict:
    """The summary less what records how the study ran (threads, lanes, time and throughput)."""
    s = dict(summary)
    for key in ("threads", "threads_used", "lanes", "wall_time_s", "throughput"):
        s.pop(key)
    return s


@pytest.fixture
def mech_file():
    return REPO / "generated" / "models" / "mcpherson_exact.mech"


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    yield
    os.chdir(REPO)
