# Type stubs of the extension module `mechgen._mechgen` (python/src/lib.rs); the documented API is the
# package `mechgen` (python/mechgen/__init__.py), which wraps it.
from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class MechgenError(ValueError): ...
class NumericalError(MechgenError): ...

_Path = Union[str, PathLike[str]]

class Model:
    def __init__(self, name: str) -> None: ...
    @staticmethod
    def from_mech(path: _Path) -> Model: ...
    @property
    def name(self) -> str: ...
    @property
    def interpreted(self) -> bool: ...
    @property
    def coordinates(self) -> List[str]: ...
    @property
    def inputs(self) -> List[str]: ...
    @property
    def output_names(self) -> List[str]: ...
    @property
    def state_columns(self) -> List[str]: ...
    @property
    def parameters(self) -> List[Dict[str, Any]]: ...
    @property
    def param_settings(self) -> List[str]: ...
    def get(self, name: str) -> float: ...
    def set(self, **values: float) -> None: ...
    def accelerations(self, states: npt.NDArray[np.float64], threads: int = 0) -> npt.NDArray[np.float64]: ...
    def outputs(self, states: npt.NDArray[np.float64], threads: int = 0) -> npt.NDArray[np.float64]: ...
    def simulate(
        self,
        roads: List[str],
        t0: float,
        t_end: Optional[float],
        dt: Optional[float],
        integrator: Optional[str],
        rtol: Optional[float],
        atol: Optional[float],
        output_interval: float,
        csv: Optional[_Path],
        plot: Optional[_Path],
        summary: Optional[_Path],
    ) -> Dict[str, npt.NDArray[np.float64]]: ...
    def sweep(
        self, zu: Tuple[float, float], n: int, csv: Optional[_Path], plot: Optional[_Path]
    ) -> Dict[str, npt.NDArray[np.float64]]: ...

def models() -> List[str]: ...
def describe(name: str) -> str: ...
def montecarlo(
    model: str,
    samples: int,
    seed: int,
    vary: List[str],
    params: List[str],
    road: str,
    speed: Optional[float],
    t_end: float,
    dt: float,
    warmup: float,
    metrics: List[str],
    threads: int,
    lanes: int,
    output: Optional[_Path],
    csv: Optional[_Path],
    plot: Optional[_Path],
    shard: Optional[Tuple[int, int]],
) -> Tuple[str, Optional[str]]: ...
def merge(
    parts: List[_Path], output: Optional[_Path], csv: Optional[_Path], plot: Optional[_Path]
) -> Tuple[str, Optional[str]]: ...
def _rust_rows_seconds(model: Model, states: npt.NDArray[np.float64], repeats: int, threads: int = 0) -> float: ...
