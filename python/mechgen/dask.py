"""Monte-Carlo studies on a Dask cluster: one task per shard, merged on the client.

Each task runs one shard of the study (:func:`mechgen.montecarlo` with ``shard=(i, n)``) on a worker
and returns the text of its part; the client writes the parts to a temporary directory and merges them
(:func:`mechgen.merge`). A shard's samples draw their parameters and roads from the study seed and
their own indices, so a task that Dask runs again (its worker died) returns the same part bit for bit,
and the merged summary, CSV and plot are those of the single-process run of the same study.
"""

from __future__ import annotations

import os
import tempfile
import uuid
from typing import Any, Dict, Optional

from . import _mechgen, _finish, _path, _study_args

__all__ = ["montecarlo", "run_shard"]


def run_shard(args: tuple, index: int, count: int) -> str:
    """Runs shard ``index`` of ``count`` of the study ``args`` (as :func:`mechgen.montecarlo` takes
    them) and returns the text of its part. Sample failures are in the part, never an exception, so a
    shard is not retried for them."""
    text, _failed = _mechgen.montecarlo(*args, None, None, None, (index, count))
    return text


def montecarlo(
    client: Any,
    model: Any,
    samples: int,
    *,
    shards: int,
    seed: int = 1,
    vary: Any = None,
    params: Any = None,
    road: str = "iso8608:C",
    speed: Optional[float] = None,
    t_end: float = 10.0,
    dt: float = 1e-3,
    warmup: float = 0.0,
    metrics: Any = None,
    threads: int = 1,
    lanes: int = 4,
    output: Optional[Any] = None,
    csv: Optional[Any] = None,
    plot: Optional[Any] = None,
    parts_dir: Optional[Any] = None,
    retries: int = 3,
) -> Dict[str, Any]:
    """Runs a study of ``samples`` samples as ``shards`` Dask tasks on ``client`` (a
    ``dask.distributed.Client``) and merges them: returns the summary dict of :func:`mechgen.montecarlo`
    and writes ``output``, ``csv`` and ``plot`` when given, the same bytes as the single run.

    The study options are :func:`mechgen.montecarlo`'s. ``threads`` is each task's (default 1: a
    worker thread per core is Dask's way to fill the cores; give ``threads=0`` to workers with one
    thread each). ``parts_dir`` keeps the part files there (default: a temporary directory, removed
    afterwards). ``retries`` is how often Dask reruns a shard whose task failed for a reason other
    than a lost worker (a lost worker's tasks are rerun by the scheduler anyway).
    """
    if not isinstance(shards, int) or shards < 1:
        raise _mechgen.MechgenError(f"shards must be a positive integer, got {shards!r}")
    args = _study_args(model, samples, seed, vary, params, road, speed, t_end, dt, warmup, metrics, threads, lanes)
    # A fresh key per call: Dask would otherwise hand back the parts of an earlier call of the same study.
    token = uuid.uuid4().hex[:16]
    futures = [
        client.submit(run_shard, args, i, shards, key=f"mechgen-shard-{i}-of-{shards}-{token}", retries=retries)
        for i in range(shards)
    ]
    texts = client.gather(futures)
    with tempfile.TemporaryDirectory(prefix="mechgen-parts-") as tmp:
        where = os.fspath(parts_dir) if parts_dir is not None else tmp
        os.makedirs(where, exist_ok=True)
        paths = []
        for i, text in enumerate(texts):
            path = os.path.join(where, f"part-{i}-of-{shards}.json")
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
            paths.append(path)
        out, failed = _mechgen.merge(paths, _path(output), _path(csv), _path(plot))
    return _finish(out, failed)
