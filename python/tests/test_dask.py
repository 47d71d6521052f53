"""Studies on a local Dask cluster of two worker processes on the loopback interface: the merged result
is the single-process run's bit for bit, also when a worker is killed in the middle of the study."""

import os
import signal
import threading
import time

import pytest

distributed = pytest.importorskip("distributed")

import mechgen
import mechgen.dask
from conftest import STUDY, without_run


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_the_dask_run_is_the_single_run(client, tmp_path):
    single = mechgen.montecarlo("quarter-car-linear", **STUDY, output=tmp_path / "s.json", csv=tmp_path / "s.csv")
    merged = mechgen.dask.montecarlo(
        client, "quarter-car-linear", **STUDY, shards=5, output=tmp_path / "d.json", csv=tmp_path / "d.csv"
    )
    assert without_run(merged) == without_run(single)
    assert (tmp_path / "s.csv").read_bytes() == (tmp_path / "d.csv").read_bytes()
    with pytest.raises(mechgen.MechgenError, match="model `nope`|unknown model"):
        mechgen.dask.montecarlo(client, "nope", 10, shards=2, retries=0)


def test_a_worker_killed_in_the_middle_of_a_study_changes_nothing(client, tmp_path):
    # A study of several seconds per shard, so that the kill lands while shards are running.
    study = dict(samples=1800, seed=9, vary={"ks": "normal(38404, 5%)"}, t_end=4.0, warmup=1.0)
    single = mechgen.montecarlo("mcpherson-exact", **study, csv=tmp_path / "s.csv")
    result = {}

    def run():
        result["summary"] = mechgen.dask.montecarlo(
            client, "mcpherson-exact", **study, shards=6, csv=tmp_path / "d.csv"
        )

    runner = threading.Thread(target=run)
    runner.start()
    # Wait until a worker is busy with a shard, then kill that worker's process outright.
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline:
        busy = [w for w, tasks in client.processing().items() if tasks]
        if busy:
            victim = busy[0]
        else:
            time.sleep(0.05)
    assert victim is not None, "no shard started"
    time.sleep(0.5)
    pids = client.run(os.getpid, workers=[victim])
    running = client.processing(workers=[victim])[victim]
    os.kill(pids[victim], signal.SIGKILL)
    # The worker died with a shard in hand: that shard has to run again elsewhere.
    assert any(str(key).startswith("mechgen-shard-") for key in running), running
    runner.join(timeout=600)
    assert not runner.is_alive(), "the study did not finish"
    # The killed worker is gone (the nanny starts a new one under another address).
    assert victim not in client.scheduler_info()["workers"]
    assert without_run(result["summary"]) == without_run(single)
    assert (tmp_path / "s.csv").read_bytes() == (tmp_path / "d.csv").read_bytes()
