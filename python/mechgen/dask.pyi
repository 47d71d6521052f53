# Type stubs of `mechgen.dask` (python/mechgen/dask.py).
from typing import Any, Dict, Optional

def run_shard(args: tuple, index: int, count: int) -> str: ...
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
) -> Dict[str, Any]: ...
