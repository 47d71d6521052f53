"""mechgen from Python: the shipped suspension models, their evaluation at many states, simulations,
kinematic sweeps and Monte-Carlo studies, split into shards and merged.

Everything runs the same Rust code as the ``mechgen`` command line: a result is the command's, bit for
bit, and an error is a :class:`MechgenError` (a ``ValueError``) whose message is the line the command
prints.

>>> import mechgen, numpy as np
>>> m = mechgen.Model("quarter-car-linear")
>>> m.set(ks=30000.0)
>>> m.accelerations(np.zeros((3, len(m.state_columns)))).shape
(3, 2)
"""

from __future__ import annotations

import json
import os
import warnings
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _mechgen
from ._mechgen import MechgenError, NumericalError, __version__

__all__ = [
    "Model",
    "MechgenError",
    "NumericalError",
    "SampleFailureWarning",
    "models",
    "describe",
    "montecarlo",
    "merge",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]


class SampleFailureWarning(UserWarning):
    """Some samples of a study failed (the command's exit status 1); the summary lists them."""


def models() -> List[str]:
    """The names of the registered models, in the order ``mechgen models`` lists them."""
    return _mechgen.models()


def describe(name: str) -> str:
    """The one-line description of a registered model."""
    return _mechgen.describe(name)


def _path(p: Optional[PathLike]) -> Optional[str]:
    return None if p is None else os.fspath(p)


class Model:
    """A model and its parameter values.

    ``Model(name)`` is a registered model (see :func:`models`), compiled into the package: its
    ``accelerations`` and ``outputs`` run four states at a time in the SIMD lanes of the generated
    solver on every core with the GIL released, and it simulates, sweeps and runs Monte-Carlo studies.

    ``Model.from_mech(path)`` reads a user's ``.mech`` declaration and evaluates it through the
    interpreter (no compilation; see the method for its speed).
    """

    __slots__ = ("_m",)

    def __init__(self, name: str) -> None:
        self._m = _mechgen.Model(name)

    @classmethod
    def from_mech(cls, path: PathLike) -> "Model":
        """A ``.mech`` declaration, derived at run time and evaluated by the interpreter.

        Measured on the project machine (``python/benches/bench_python.py``, benches/README.md): the
        derivation of the exact McPherson model takes about 0.25 s; the interpreter then walks the
        derived expressions for every state, about 8.5 microseconds per state, some 100 times the
        compiled solver's 87 nanoseconds per state on one core (SIMD lanes). Use it to try a
        declaration on some thousands of states; for speed, generate and
        compile the solver (``mechgen generate``). An interpreted model has ``parameters``, ``set``,
        ``accelerations`` and ``outputs`` (one state after the other, without the GIL); it does not
        simulate.
        """
        self = cls.__new__(cls)
        self._m = _mechgen.Model.from_mech(os.fspath(path))
        return self

    @property
    def name(self) -> str:
        """The model's name."""
        return self._m.name

    @property
    def interpreted(self) -> bool:
        """True for a model read by :meth:`from_mech`."""
        return self._m.interpreted

    @property
    def coordinates(self) -> List[str]:
        """The generalized coordinates ``q``."""
        return self._m.coordinates

    @property
    def inputs(self) -> List[str]:
        """The inputs ``u`` (roads)."""
        return self._m.inputs

    @property
    def output_names(self) -> List[str]:
        """The declared outputs, the columns of :meth:`outputs`."""
        return self._m.output_names

    @property
    def state_columns(self) -> List[str]:
        """The columns of a row of states: ``q``, ``q_dot``, ``u``, ``u_dot``."""
        return self._m.state_columns

    @property
    def parameters(self) -> List[Dict[str, Any]]:
        """Every parameter: ``name``, ``unit``, ``default``, current ``value``, ``min`` and ``max``."""
        return self._m.parameters

    def get(self, name: str) -> float:
        """The current value of parameter ``name``."""
        return self._m.get(name)

    def set(self, **values: float) -> "Model":
        """Sets parameters by name (``m.set(ks=30000, cs=2500)``); all or none are set. A name the model
        does not have, or a value outside the parameter's range, raises :class:`MechgenError`. Returns
        the model."""
        self._m.set(**{k: float(v) for k, v in values.items()})
        return self

    def accelerations(self, states: "np.ndarray", threads: int = 0) -> "np.ndarray":
        """The accelerations ``q_ddot`` at every row of ``states`` (an ``(N, k)`` float64 array of rows
        ``[q, q_dot, u, u_dot]``, see :attr:`state_columns`), at ``t = 0``: an ``(N, n)`` array.

        A compiled model evaluates four rows at a time in the SIMD lanes of its solver, blocks of rows
        on every core (``threads=0``; 1 runs on the calling thread), with the GIL released; each row's
        result is that of a scalar evaluation bit for bit. A row where the model fails (a singular
        pose, a state outside its domain) is NaN.
        """
        return self._m.accelerations(np.asarray(states, dtype=np.float64), threads)

    def outputs(self, states: "np.ndarray", threads: int = 0) -> "np.ndarray":
        """The declared outputs (:attr:`output_names`) at every row of ``states``, as
        :meth:`accelerations` evaluates them: an ``(N, len(output_names))`` array."""
        return self._m.outputs(np.asarray(states, dtype=np.float64), threads)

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
        csv: Optional[PathLike] = None,
        plot: Optional[PathLike] = None,
        summary: Optional[PathLike] = None,
    ) -> Dict[str, "np.ndarray"]:
        """Simulates from rest, as ``mechgen simulate`` does, and returns the run's columns (``t``, the
        coordinates, their ``_dot`` and ``_ddot``, the inputs, the outputs) as a dict of float64 arrays.

        ``road`` is a road spec (``"paper"``, ``"iso8608:C,speed=20"``, ``"sine:amp=0.01,freq=1.5"``;
        one per input). ``dt`` selects fixed-step RK4 (or ``integrator="euler"``); without it the run is
        adaptive Dormand-Prince with ``rtol``/``atol``. ``csv``, ``plot`` and ``summary`` also write the
        command's files. Use ``pandas.DataFrame(m.simulate(...))`` for a frame.
        """
        roads = [road] if isinstance(road, str) else list(road)
        return self._m.simulate(
            roads, t0, t_end, dt, integrator, rtol, atol, output_interval, _path(csv), _path(plot), _path(summary)
        )

    def sweep(
        self,
        zu: Tuple[float, float] = (-0.1, 0.1),
        n: int = 201,
        *,
        csv: Optional[PathLike] = None,
        plot: Optional[PathLike] = None,
    ) -> Dict[str, "np.ndarray"]:
        """The kinematic sweep of ``mechgen sweep``: every output against the wheel travel ``zu`` over
        ``n`` points of the range (chassis at ``zs = 0``, at rest), as a dict of float64 arrays."""
        return self._m.sweep((float(zu[0]), float(zu[1])), int(n), _path(csv), _path(plot))

    def __repr__(self) -> str:
        return repr(self._m)


def _vary_specs(vary: Union[None, Mapping[str, str], Iterable[str]]) -> List[str]:
    if vary is None:
        return []
    if isinstance(vary, Mapping):
        return [f"{k}={v}" for k, v in vary.items()]
    if isinstance(vary, str):
        return [vary]
    return list(vary)


def _param_specs(params: Union[None, Mapping[str, float], Iterable[str]]) -> List[str]:
    if params is None:
        return []
    if isinstance(params, Mapping):
        return [f"{k}={float(v)!r}" for k, v in params.items()]
    if isinstance(params, str):
        return [params]
    return list(params)


def _finish(text: str, failed: Optional[str]) -> Dict[str, Any]:
    if failed is not None:
        warnings.warn(failed, SampleFailureWarning, stacklevel=3)
    return json.loads(text)


def _study_args(
    model: Union[str, Model],
    samples: int,
    seed: int,
    vary: Any,
    params: Any,
    road: str,
    speed: Optional[float],
    t_end: float,
    dt: float,
    warmup: float,
    metrics: Optional[Union[str, Sequence[str]]],
    threads: int,
    lanes: int,
) -> Tuple[Any, ...]:
    fixed = _param_specs(params)
    if isinstance(model, Model):
        if model.interpreted:
            raise MechgenError(f"model `{model.name}` comes from a .mech file; studies need a compiled model")
        fixed = list(model._m.param_settings) + fixed
        model = model.name
    if isinstance(metrics, str):
        metrics = [m.strip() for m in metrics.split(",") if m.strip()]
    return (
        str(model),
        int(samples),
        int(seed),
        _vary_specs(vary),
        fixed,
        str(road),
        None if speed is None else float(speed),
        float(t_end),
        float(dt),
        float(warmup),
        list(metrics or []),
        int(threads),
        int(lanes),
    )


def montecarlo(
    model: Union[str, Model],
    samples: int,
    *,
    seed: int = 1,
    vary: Union[None, Mapping[str, str], Iterable[str]] = None,
    params: Union[None, Mapping[str, float], Iterable[str]] = None,
    road: str = "iso8608:C",
    speed: Optional[float] = None,
    t_end: float = 10.0,
    dt: float = 1e-3,
    warmup: float = 0.0,
    metrics: Optional[Union[str, Sequence[str]]] = None,
    threads: int = 0,
    lanes: int = 4,
    output: Optional[PathLike] = None,
    csv: Optional[PathLike] = None,
    plot: Optional[PathLike] = None,
    shard: Optional[Tuple[int, int]] = None,
) -> Dict[str, Any]:
    """A Monte-Carlo study, as ``mechgen montecarlo`` runs it, with the same options: returns the
    summary (the JSON the command writes to ``-o``) as a dict, and writes ``output``, ``csv`` (one row
    per sample) and ``plot`` (histograms) when given.

    ``vary`` maps parameter names to distributions (``{"ks": "normal(38404, 5%)", "ms":
    "uniform(400, 480)"}``); ``params`` fixes parameters (``{"bs": 3000}``; a :class:`Model` given as
    ``model`` brings its own settings too). ``shard=(i, n)`` runs only shard ``i`` of ``n`` (the
    contiguous block of samples ``i*samples//n .. (i+1)*samples//n``) and returns its part (written to
    ``output`` when given), for :func:`merge`. Sample failures are a :class:`SampleFailureWarning` and
    are listed in the summary; bad input raises :class:`MechgenError`.
    """
    args = _study_args(model, samples, seed, vary, params, road, speed, t_end, dt, warmup, metrics, threads, lanes)
    text, failed = _mechgen.montecarlo(*args, _path(output), _path(csv), _path(plot), shard)
    return _finish(text, failed)


def merge(
    parts: Iterable[PathLike],
    *,
    output: Optional[PathLike] = None,
    csv: Optional[PathLike] = None,
    plot: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """Merges the part files of every shard of one study (``mechgen merge``): returns the summary of the
    whole study, the single run's bit for bit, and writes ``output``, ``csv`` and ``plot`` when given.
    Parts of different studies, a missing or repeated shard, a truncated or malformed part raise
    :class:`MechgenError`."""
    text, failed = _mechgen.merge([os.fspath(p) for p in parts], _path(output), _path(csv), _path(plot))
    return _finish(text, failed)
