# Type stubs of the package `mechgen` (python/mechgen/__init__.py).
from os import PathLike
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._mechgen import MechgenError as MechgenError, NumericalError as NumericalError

__version__: str
_Path = Union[str, PathLike[str]]
_Vary = Union[None, Mapping[str, str], Iterable[str]]
_Params = Union[None, Mapping[str, float], Iterable[str]]
_Array = npt.NDArray[np.float64]

class SampleFailureWarning(UserWarning): ...

def models() -> List[str]: ...
def describe(name: str) -> str: ...

class Model:
    def __init__(self, name: str) -> None: ...
    @classmethod
    def from_mech(cls, path: _Path) -> Model: ...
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
    def get(self, name: str) -> float: ...
    def set(self, **values: float) -> Model: ...
    def accelerations(self, states: npt.ArrayLike, threads: int = 0) -> _Array: ...
    def outputs(self, states: npt.ArrayLike, threads: int = 0) -> _Array: ...
    def simulate(
        self,
        road: Union[str, Sequence[str]] = "paper",
        *,
        t0: float = 0.0,
        t_end: Optional[float] = None,
        dt: Optional[float] = None,
        integrator: Optional[str] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        output_interval: float = 1e-3,
        csv: Optional[_Path] = None,
        plot: Optional[_Path] = None,
        summary: Optional[_Path] = None,
    ) -> Dict[str, _Array]: ...
    def sweep(
        self,
        zu: Tuple[float, float] = (-0.1, 0.1),
        n: int = 201,
        *,
        csv: Optional[_Path] = None,
        plot: Optional[_Path] = None,
    ) -> Dict[str, _Array]: ...

def montecarlo(
    model: Union[str, Model],
    samples: int,
    *,
    seed: int = 1,
    vary: _Vary = None,
    params: _Params = None,
    road: str = "iso8608:C",
    speed: Optional[float] = None,
    t_end: float = 10.0,
    dt: float = 1e-3,
    warmup: float = 0.0,
    metrics: Optional[Union[str, Sequence[str]]] = None,
    threads: int = 0,
    lanes: int = 4,
    output: Optional[_Path] = None,
    csv: Optional[_Path] = None,
    plot: Optional[_Path] = None,
    shard: Optional[Tuple[int, int]] = None,
) -> Dict[str, Any]: ...
def merge(
    parts: Iterable[_Path],
    *,
    output: Optional[_Path] = None,
    csv: Optional[_Path] = None,
    plot: Optional[_Path] = None,
) -> Dict[str, Any]: ...
