"""Design studies: parameter sweeps and TMD optimisation under the stochastic sway.

- :func:`sweep` evaluates a peak response measure (the largest standard deviation, mean absolute
  value or mean square of a state component over the run) on the Cartesian product of values of
  any :class:`~cablers.Params` fields. The configurations are solved in chunks through the batch
  API (:func:`~cablers.solve_moments_batch`, parallel in Rust); an ``executor=`` (any
  :class:`concurrent.futures.Executor`, e.g. a ``ProcessPoolExecutor`` or a Dask
  ``client.get_executor()``) runs the chunks elsewhere. The result is an xarray ``DataArray``
  (or a :class:`SweepResult` with NumPy arrays).
- :func:`optimize_tmd` chooses k_d, c_d (and optionally m_d under a mass budget) that minimise such
  a measure, with SciPy's optimisers in log coordinates and several starts, and compares the
  optimum with the classic tuning of docs/model §5.4 (:func:`~cablers.tune_tmd`) and with the
  paper's printed TMD.
- :func:`sweep_figure` and :func:`convergence_figure` draw the results (matplotlib ``Figure``
  objects, no ``pyplot``); :func:`load_study`, :func:`run_sweep_study` and
  :func:`run_optimize_study` are the ``cablers sweep`` / ``cablers optimize`` commands.

A note on the printed model (``formulation="paper"``): there the sway reaches the cable almost
only through the TMD's base term (docs/model §4), so a weaker TMD excites the cable less and the
optimum of k_d, c_d lies on the lower bounds. :attr:`TmdOptimum.at_bounds` reports this. With
``formulation="frozen"`` or ``"consistent"`` the optimum is an interior point near the classic
tuning.
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import difflib
import itertools
import json
import math
import re
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablers.api import (
    DEFAULT_MOMENT_ATOL,
    DEFAULT_MOMENT_RTOL,
    _times,
    filter_alpha,
    solve_deterministic,
    solve_deterministic_batch,
    solve_moments,
    solve_moments_batch,
    tune_tmd,
)
from cablers.config import PARAM_DOCS, ConfigError, parse_toml, read_text
from cablers.errors import IntegrationError
from cablers.limits import (
    MAX_SWEEP_POINTS,
    check_atol,
    check_output_size,
    check_rtol,
    check_threads,
    fmt,
    moment_row_values,
    short,
)
from cablers.output import OutputDir
from cablers.params import _INT_FIELDS, Params
from cablers.results import (
    STATE_LABELS,
    STATE_UNITS,
    DeterministicSolution,
    FloatArray,
    MomentSolution,
    ReadOnlyArrays,
    TmdTuning,
    component_index,
    state_labels,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "DEFAULT_OUTPUT_STEP_S",
    "DETERMINISTIC_QUANTITIES",
    "MOMENT_QUANTITIES",
    "OptimizeStudy",
    "OptimizerRun",
    "SweepResult",
    "SweepStudy",
    "TmdOptimum",
    "convergence_figure",
    "load_study",
    "optimize_tmd",
    "run_optimize_study",
    "run_sweep_study",
    "sweep",
    "sweep_figure",
]

Model = Literal["moments", "deterministic"]
OnFailure = Literal["raise", "nan"]
Method = Literal["Nelder-Mead", "Powell", "L-BFGS-B"]

#: Measures of the moment solution: the peak over the run of σ[x], of |E[x]| and of E[x²].
MOMENT_QUANTITIES: tuple[str, ...] = ("peak_std", "peak_abs_mean", "peak_mean_square")
#: Measures of the deterministic solution: the peak of |x| (``"peak_abs_mean"`` is the same, as
#: E[x] = x) and of x².
DETERMINISTIC_QUANTITIES: tuple[str, ...] = ("peak_abs", "peak_abs_mean", "peak_mean_square")
#: Output step [s] of the uniform time grid on which the peaks are taken (``t_eval_s=None``).
DEFAULT_OUTPUT_STEP_S: float = 0.05

_DEFAULT_QUANTITY: dict[str, str] = {"moments": "peak_std", "deterministic": "peak_abs"}
_FIELDS: dict[str, dataclasses.Field[Any]] = {f.name: f for f in dataclasses.fields(Params)}
_TMD_FIELDS: tuple[str, str, str] = (
    "tmd_stiffness_n_per_m",
    "tmd_damping_n_s_per_m",
    "tmd_mass_kg",
)
_TMD_ALIASES: dict[str, str] = {
    "k_d": "tmd_stiffness_n_per_m",
    "c_d": "tmd_damping_n_s_per_m",
    "m_d": "tmd_mass_kg",
}
_SQUARED_UNITS: dict[str, str] = {
    "-": "-",
    "1/s": "1/s^2",
    "m": "m^2",
    "m/s": "m^2/s^2",
    "m/s^2": "m^2/s^4",
}
_QUANTITY_TEXT: dict[str, str] = {
    "peak_std": "max σ[{c}]",
    "peak_abs_mean": "max |E[{c}]|",
    "peak_mean_square": "max E[{c}²]",
    "peak_abs": "max |{c}|",
}


def _field_unit(name: str) -> str:
    """The unit of a Params field, from its one-line description in :data:`PARAM_DOCS`."""
    m = re.search(r"\[([^\]]+)\]", PARAM_DOCS.get(name, ""))
    return m.group(1) if m else ""


def _field_label(name: str) -> str:
    unit = _field_unit(name)
    return f"{name} [{unit}]" if unit else name


def _unknown_field(name: str, what: str) -> ValueError:
    hint = difflib.get_close_matches(name, list(_FIELDS), n=1)
    return ValueError(
        f"unknown Params field `{name}` in {what}"
        + (f" (did you mean `{hint[0]}`?)" if hint else "")
    )


# --------------------------------------------------------------------------------------------
# measures
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Measure:
    model: str
    quantity: str
    component: str

    @property
    def units(self) -> str:
        base = dict(zip(STATE_LABELS, STATE_UNITS, strict=True))
        c = self.component
        unit = base.get(c, "1/s" if c.endswith("_dot") else "-")
        return _SQUARED_UNITS.get(unit, unit) if self.quantity == "peak_mean_square" else unit

    @property
    def name(self) -> str:
        return f"{self.quantity}_{self.component}"

    @property
    def text(self) -> str:
        return _QUANTITY_TEXT[self.quantity].format(c=self.component)


def _labels(model: str, mode_count: int) -> tuple[str, ...]:
    labels = state_labels(mode_count, stochastic=model == "moments")
    return labels if model == "moments" else (*labels, "v0")


def _component_index(labels: Sequence[str], component: str) -> int | None:
    return component_index(list(labels), component)


def _measure(
    model: Any, quantity: Any, component: Any, mode_counts: Iterable[int] = (1,)
) -> _Measure:
    if model not in _DEFAULT_QUANTITY:
        raise ValueError(f"invalid `model` = {short(model)}: must be 'moments' or 'deterministic'")
    if quantity is None:
        quantity = _DEFAULT_QUANTITY[model]
    allowed = MOMENT_QUANTITIES if model == "moments" else DETERMINISTIC_QUANTITIES
    if quantity not in allowed:
        extra = (
            " (the deterministic model has no standard deviation)" if quantity == "peak_std" else ""
        )
        raise ValueError(
            f"invalid `quantity` = {short(quantity)} for model {short(model)}: must be one of "
            f"{', '.join(allowed)}{extra}"
        )
    for n in sorted(set(mode_counts)):
        labels = _labels(model, n)
        if not isinstance(component, str) or _component_index(labels, component) is None:
            modes = f", mode_count = {n}" if n != 1 else ""
            raise ValueError(
                f"invalid `component` = {short(component)} for model {short(model)}{modes}: must be one "
                f"of {', '.join(labels)}"
            )
    return _Measure(model=model, quantity=quantity, component=component)


def _reduce(sol: MomentSolution | DeterministicSolution, m: _Measure) -> float:
    """The measure ``m`` of one solution: a peak over its output times."""
    labels = tuple(sol.labels) if isinstance(sol, MomentSolution) else (*sol.labels, "v0")
    i = _component_index(labels, m.component)
    if i is None:
        raise ValueError(f"the solution has no component {m.component!r} (it has {labels})")
    if isinstance(sol, MomentSolution):
        if m.quantity == "peak_std":
            x = sol.std[:, i]
        elif m.quantity == "peak_abs_mean":
            x = np.abs(sol.mean[:, i])
        else:
            x = sol.mean[:, i] ** 2 + sol.cov[:, i, i]
    else:
        y = sol.v0 if m.component == "v0" else sol.state[:, i]
        x = y**2 if m.quantity == "peak_mean_square" else np.abs(y)
    return float(np.max(x)) if x.size else math.nan


def _uniform_times(duration_s: float, step_s: float) -> FloatArray:
    n = max(1, round(duration_s / step_s))
    return np.linspace(0.0, duration_s, n + 1)


# --------------------------------------------------------------------------------------------
# chunks: the unit of work (top-level and picklable, so any executor can run them)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Solver:
    """How to solve: measure, output times, tolerances, threads of the batch API."""

    measure: _Measure
    t_eval_s: FloatArray | None
    output_step_s: float
    rtol: float
    atol: float | FloatArray | None
    threads: int | None

    def times(self, p: Params) -> FloatArray:
        if self.t_eval_s is not None:
            return self.t_eval_s
        return _uniform_times(p.duration_s, self.output_step_s)

    def batch(self, items: list[Params], times: FloatArray) -> list[float]:
        if self.measure.model == "moments":
            sols: Sequence[MomentSolution | DeterministicSolution] = solve_moments_batch(
                items, times, self.rtol, self.atol, threads=self.threads
            )
        else:
            sols = solve_deterministic_batch(
                items,
                times,
                self.rtol,
                1e-10 if self.atol is None else self.atol,
                threads=self.threads,
            )
        return [_reduce(s, self.measure) for s in sols]

    def single(self, p: Params, times: FloatArray) -> float:
        if self.measure.model == "moments":
            sol: MomentSolution | DeterministicSolution = solve_moments(
                p, times, self.rtol, self.atol
            )
        else:
            sol = solve_deterministic(
                p, times, self.rtol, 1e-10 if self.atol is None else self.atol
            )
        return _reduce(sol, self.measure)


@dataclass(frozen=True)
class _Chunk:
    params: tuple[Params, ...]
    solver: _Solver
    stop_on_failure: bool


@dataclass(frozen=True)
class _ChunkResult:
    values: FloatArray
    failures: tuple[tuple[int, str, float | None], ...]
    """(index in the chunk, message, time reached) of each failed configuration."""


def _solve_chunk(chunk: _Chunk) -> _ChunkResult:
    """Solve one chunk through the batch API; failures are reported, not raised (an exception
    with a large ``partial`` would travel badly between processes)."""
    n = len(chunk.params)
    values = np.full(n, math.nan)
    failures: list[tuple[int, str, float | None]] = []
    groups: dict[float, list[int]] = {}
    for i, p in enumerate(chunk.params):  # one output grid per duration
        groups.setdefault(p.duration_s, []).append(i)
    for idx in groups.values():
        times = chunk.solver.times(chunk.params[idx[0]])
        try:
            values[idx] = chunk.solver.batch([chunk.params[i] for i in idx], times)
            continue
        except IntegrationError:
            pass
        for i in idx:  # find the failed configurations one by one
            try:
                values[i] = chunk.solver.single(chunk.params[i], times)
            except IntegrationError as exc:
                failures.append((i, str(exc), exc.time_s))
                if chunk.stop_on_failure:
                    return _ChunkResult(values, tuple(failures))
    return _ChunkResult(values, tuple(failures))


def _isatty() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class _Bar:
    """A tqdm progress bar over the configurations, or nothing."""

    def __init__(self, enabled: bool, total: int, desc: str) -> None:
        self._bar: Any = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit="config", file=sys.stderr, leave=False)

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _run_chunks(
    chunks: list[_Chunk],
    executor: concurrent.futures.Executor | None,
    bar: _Bar,
) -> list[_ChunkResult]:
    results: list[_ChunkResult | None] = [None] * len(chunks)
    if executor is None:
        for k, chunk in enumerate(chunks):
            res = _solve_chunk(chunk)
            results[k] = res
            bar.update(len(chunk.params))
            if chunk.stop_on_failure and res.failures:
                break
    else:
        futures = [executor.submit(_solve_chunk, chunk) for chunk in chunks]
        where = {f: k for k, f in enumerate(futures)}
        try:
            for f in concurrent.futures.as_completed(futures):
                k = where[f]
                res = f.result()
                results[k] = res
                bar.update(len(chunks[k].params))
                if chunks[k].stop_on_failure and res.failures:
                    break
        finally:
            for f in futures:
                f.cancel()
    return [r if r is not None else _ChunkResult(np.full(0, math.nan), ()) for r in results]


# --------------------------------------------------------------------------------------------
# grids
# --------------------------------------------------------------------------------------------


def _field_values(name: str, values: Any) -> NDArray[Any]:
    """Validate and convert the values of one grid field."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"invalid grid values for `{name}`: {exc}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(
            f"invalid grid values for `{name}`: must be a non-empty 1-D sequence, got shape "
            f"{arr.shape}"
        )
    _check_grid_size({name: arr.size})
    if name == "formulation":
        if arr.dtype.kind not in "UO" or not all(isinstance(v, str) for v in arr.tolist()):
            raise ValueError("invalid grid values for `formulation`: must be strings")
        return arr.astype(str)
    if arr.dtype.kind not in "iuf":
        raise ValueError(
            f"invalid grid values for `{name}`: must be numbers, got dtype {arr.dtype}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"invalid grid values for `{name}`: all entries must be finite")
    if name in _INT_FIELDS:
        if np.any(arr != np.round(arr)):
            raise ValueError(f"invalid grid values for `{name}`: must be integers")
        if np.any(np.abs(arr) > 2**53):
            raise ValueError(f"invalid grid values for `{name}`: must be integers below 2**53")
        return arr.astype(np.int64)
    return arr.astype(np.float64)


def _check_grid_size(sizes: Mapping[str, int]) -> None:
    total = math.prod(sizes.values())
    if total > MAX_SWEEP_POINTS:
        shape = " × ".join(f"{fmt(n)} ({k})" for k, n in sizes.items())
        raise ValueError(
            f"invalid `grid` of {shape} = {total:.3g} points: a sweep has at most "
            f"{MAX_SWEEP_POINTS:.3g} (cablers.limits.MAX_SWEEP_POINTS)"
        )


def _normalize_grid(grid: Any) -> tuple[tuple[str, ...], dict[str, NDArray[Any]]]:
    if not isinstance(grid, Mapping) or not grid:
        raise ValueError("`grid` must be a non-empty dict {Params field name: 1-D values}")
    dims: list[str] = []
    coords: dict[str, NDArray[Any]] = {}
    for name, values in grid.items():
        if not isinstance(name, str):
            raise TypeError(f"grid keys must be Params field names (str), got {name!r}")
        if name not in _FIELDS:
            raise _unknown_field(name, "grid")
        dims.append(name)
        coords[name] = _field_values(name, values)
    _check_grid_size({d: coords[d].size for d in dims})
    return tuple(dims), coords


def _python_value(name: str, value: Any) -> Any:
    if name == "formulation":
        return str(value)
    if name in _INT_FIELDS:
        return int(value)
    return float(value)


def _describe_point(point: Mapping[str, Any]) -> str:
    return ", ".join(
        f"{k} = {v:g}" if isinstance(v, int | float) else f"{k} = {short(v)}"
        for k, v in point.items()
    )


def _grid_points(dims: tuple[str, ...], coords: Mapping[str, NDArray[Any]]) -> list[dict[str, Any]]:
    """The grid points in C order (last dimension fastest), as dicts of Python values."""
    axes = [[_python_value(d, v) for v in coords[d].tolist()] for d in dims]
    return [dict(zip(dims, combo, strict=True)) for combo in itertools.product(*axes)]


def _grid_params(base: Params, points: list[dict[str, Any]], *, stochastic: bool) -> list[Params]:
    out: list[Params] = []
    checked: set[tuple[float, ...]] = set()
    for point in points:
        try:
            p = base.replace(**point)
            if stochastic:
                key = (
                    p.filter_damping_ratio,
                    p.noise_intensity_m2_per_s3,
                    p.sway_frequency_hz,
                    p.sway_amplitude_m,
                )
                if key not in checked:
                    filter_alpha(p)  # eq. 14
                    checked.add(key)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"grid point {_describe_point(point)}: {exc}") from None
        out.append(p)
    return out


def _tolerances(
    model: str, rtol: float | None, atol: float | ArrayLike | None
) -> tuple[float, float | FloatArray | None]:
    r = (DEFAULT_MOMENT_RTOL if model == "moments" else 1e-8) if rtol is None else rtol
    a: float | FloatArray | None
    if atol is None:
        a = DEFAULT_MOMENT_ATOL if model == "moments" else 1e-10
    elif isinstance(atol, int | float | np.integer | np.floating):
        a = check_atol("atol", atol)
    else:
        a = np.asarray(atol, dtype=np.float64)
    return check_rtol("rtol", r), a


def _check_chunk_output(
    solver: _Solver, items: list[Params], size: int, t_eval_given: bool
) -> None:
    """The output of one batch call (``size`` configurations like ``items``), against
    :data:`cablers.limits.MAX_OUTPUT_VALUES`, naming the argument that sets it."""
    state = 2 * max(p.mode_count for p in items) + 7
    row = moment_row_values(state) if solver.measure.model == "moments" else state
    if solver.t_eval_s is not None:
        n_t = int(solver.t_eval_s.size)
    else:  # the size of _uniform_times, without building it
        longest = max((p.duration_s for p in items), default=0.0)
        n_t = max(1, round(longest / solver.output_step_s)) + 1 if items else 0
    what = "`t_eval_s`" if t_eval_given else f"`output_step_s` = {solver.output_step_s:g} s"
    check_output_size(
        f"{what}: {n_t} output times × {row} values × {size} configurations per batch "
        "(`chunk_size`)",
        float(n_t) * row * size,
    )


def _check_times(items: list[Params], t_eval_s: ArrayLike | None) -> FloatArray | None:
    if t_eval_s is None:
        return None
    t: FloatArray | None = None
    for duration in sorted({p.duration_s for p in items}):
        p = next(q for q in items if q.duration_s == duration)
        t = _times(p, t_eval_s)
    return t


# --------------------------------------------------------------------------------------------
# sweep
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult(ReadOnlyArrays):
    """A sweep's values on its grid, without xarray.

    Attributes
    ----------
    values : array with one axis per grid field, in the order of ``dims``.
    coords : the grid values of each field.
    dims : the grid field names.
    attrs : ``quantity``, ``component``, ``model``, ``units``, ``long_name``, ``params`` (the
        base parameters as JSON), ``elapsed_s``, ``n_configurations``, ``n_failed``, ...
    name : the name of the measure, e.g. ``"peak_std_q"``.
    """

    values: FloatArray
    coords: dict[str, NDArray[Any]]
    dims: tuple[str, ...]
    attrs: dict[str, Any]
    name: str = "value"

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.values.shape)

    def argmin(self) -> dict[str, Any]:
        """The grid point (field → value) of the smallest value (NaN ignored)."""
        return self._point(int(np.nanargmin(self.values)))

    def argmax(self) -> dict[str, Any]:
        """The grid point (field → value) of the largest value (NaN ignored)."""
        return self._point(int(np.nanargmax(self.values)))

    def _point(self, flat: int) -> dict[str, Any]:
        idx = np.unravel_index(flat, self.values.shape)
        return {d: self.coords[d][i].item() for d, i in zip(self.dims, idx, strict=True)}

    def to_xarray(self) -> Any:
        """An xarray ``DataArray`` with the same data (needs xarray)."""
        import xarray as xr

        return xr.DataArray(
            np.array(self.values),
            coords={d: (d, np.array(self.coords[d]), {"units": _field_unit(d)}) for d in self.dims},
            dims=self.dims,
            name=self.name,
            attrs=dict(self.attrs),
        )

    @classmethod
    def from_xarray(cls, da: Any) -> SweepResult:
        """The :class:`SweepResult` of a ``DataArray`` returned by :func:`sweep`."""
        dims = tuple(str(d) for d in da.dims)
        return cls(
            values=np.array(da.values, dtype=np.float64),
            coords={d: np.array(da.coords[d].values) for d in dims},
            dims=dims,
            attrs=dict(da.attrs),
            name=str(da.name) if da.name is not None else "value",
        )


def _as_sweep_result(result: Any) -> SweepResult:
    if isinstance(result, SweepResult):
        return result
    if hasattr(result, "dims") and hasattr(result, "coords") and hasattr(result, "values"):
        return SweepResult.from_xarray(result)
    raise TypeError(f"expected a SweepResult or an xarray DataArray, got {type(result).__name__}")


def _want_xarray(as_xarray: bool | None) -> bool:
    if as_xarray is not None:
        return bool(as_xarray)
    try:
        import xarray  # noqa: F401
    except ImportError:
        return False
    return True


@overload
def sweep(
    params: Params,
    grid: Mapping[str, ArrayLike],
    quantity: str | None = ...,
    component: str = ...,
    *,
    model: Model = ...,
    executor: concurrent.futures.Executor | None = ...,
    chunk_size: int | None = ...,
    progress: bool | None = ...,
    threads: int | None = ...,
    t_eval_s: ArrayLike | None = ...,
    output_step_s: float = ...,
    rtol: float | None = ...,
    atol: float | ArrayLike | None = ...,
    on_failure: OnFailure = ...,
    as_xarray: Literal[False],
) -> SweepResult: ...


@overload
def sweep(
    params: Params,
    grid: Mapping[str, ArrayLike],
    quantity: str | None = ...,
    component: str = ...,
    *,
    model: Model = ...,
    executor: concurrent.futures.Executor | None = ...,
    chunk_size: int | None = ...,
    progress: bool | None = ...,
    threads: int | None = ...,
    t_eval_s: ArrayLike | None = ...,
    output_step_s: float = ...,
    rtol: float | None = ...,
    atol: float | ArrayLike | None = ...,
    on_failure: OnFailure = ...,
    as_xarray: bool | None = ...,
) -> Any: ...


def sweep(
    params: Params,
    grid: Mapping[str, ArrayLike],
    quantity: str | None = None,
    component: str = "q",
    *,
    model: Model = "moments",
    executor: concurrent.futures.Executor | None = None,
    chunk_size: int | None = None,
    progress: bool | None = None,
    threads: int | None = None,
    t_eval_s: ArrayLike | None = None,
    output_step_s: float = DEFAULT_OUTPUT_STEP_S,
    rtol: float | None = None,
    atol: float | ArrayLike | None = None,
    on_failure: OnFailure = "raise",
    as_xarray: bool | None = None,
) -> Any:
    """A peak response measure on the Cartesian product of values of ``Params`` fields.

    Parameters
    ----------
    params : the base parameters; each grid point replaces the grid fields.
    grid : ``{field name: 1-D values}`` for any fields of :class:`~cablers.Params` (e.g.
        ``tmd_stiffness_n_per_m``, ``speed_m_per_s``, ``filter_damping_ratio``, ``formulation``).
        The result has one axis per field, in this order.
    quantity : the measure, a peak over the output times of the run:
        ``"peak_std"`` (σ[x], the default for the moments), ``"peak_abs_mean"`` (|E[x]|),
        ``"peak_mean_square"`` (E[x²] = E[x]² + Var[x]); for ``model="deterministic"``:
        ``"peak_abs"`` (|x|, the default; ``"peak_abs_mean"`` is the same) and
        ``"peak_mean_square"`` (x²).
    component : the state component x, a label of the solution (``"q"``, ``"z_d"``, ``"u_M"``,
        ...; with ``mode_count`` N > 1 ``"q1"`` … ``"qN"``, and ``"q"`` means ``"q1"``); for the
        deterministic model one of its states or ``"v0"``.
    model : ``"moments"`` (:func:`~cablers.solve_moments`, equivalent linearization under the
        stochastic sway) or ``"deterministic"`` (:func:`~cablers.solve_deterministic`, harmonic
        sway).
    executor : ``None`` solves the chunks here, each in parallel in Rust (``threads``). Any
        :class:`concurrent.futures.Executor` (``ProcessPoolExecutor``, a Dask distributed
        ``client.get_executor()``) runs the chunks instead; results are gathered in order and are
        identical to the local ones.
    chunk_size : configurations per batch call; default 64 locally, about n/64 (1 to 64) with an
        executor.
    progress : show a tqdm bar on stderr; ``None``: when stderr is a terminal and there are more
        than 3 chunks.
    threads : Rust worker threads of each batch call; default all cores locally and 1 with an
        executor (its workers provide the parallelism; ``threads=None`` would also hang in
        ``fork()``-ed workers once the parent process has used the batch API).
    t_eval_s : output times [s] on which the peaks are taken (must lie in every configuration's
        [0, duration_s]); default a uniform grid of step ``output_step_s`` over each run.
    rtol, atol : solver tolerances; default those of the model's solver.
    on_failure : ``"raise"`` an :class:`~cablers.IntegrationError` naming the grid point, or
        ``"nan"``: record NaN and carry on (``attrs["n_failed"]`` counts them).
    as_xarray : return an xarray ``DataArray`` (``True``), a :class:`SweepResult` (``False``);
        default: xarray when it is installed.

    Returns
    -------
    DataArray or SweepResult with dims = the grid fields, coordinates = their values (with
    ``units``), and attrs ``quantity``, ``component``, ``model``, ``units``, ``long_name``,
    ``params``, ``elapsed_s``, ``n_configurations``, ``n_failed``.

    Raises
    ------
    ValueError : an unknown field, bad values, or a grid point that is not a valid ``Params``.
    IntegrationError : a solve failed (with ``on_failure="raise"``).
    """
    t_start = time.perf_counter()
    if not isinstance(params, Params):
        raise TypeError(f"params must be a cablers.Params, got {type(params).__name__}")
    measure = _measure(model, quantity, component, ())  # the component: once the grid is known
    if on_failure not in ("raise", "nan"):
        raise ValueError(f"invalid `on_failure` = {short(on_failure)}: must be 'raise' or 'nan'")
    if not (isinstance(output_step_s, int | float) and 0.0 < output_step_s < math.inf):
        raise ValueError(f"invalid `output_step_s` = {fmt(output_step_s)}: must be > 0")
    if executor is not None and not isinstance(executor, concurrent.futures.Executor):
        raise TypeError(
            f"executor must be a concurrent.futures.Executor, got {type(executor).__name__}"
        )
    threads = check_threads("threads", threads)
    dims, coords = _normalize_grid(grid)
    points = _grid_points(dims, coords)
    items = _grid_params(params, points, stochastic=model == "moments")
    measure = _measure(model, quantity, component, {p.mode_count for p in items})
    r, a = _tolerances(model, rtol, atol)
    if threads is None and executor is not None:
        # The executor provides the parallelism. A dedicated pool also keeps the batch API
        # working in fork()ed workers (ProcessPoolExecutor's default on Linux): there the
        # global rayon pool inherited from a parent that used it deadlocks.
        threads = 1
    solver = _Solver(measure, _check_times(items, t_eval_s), float(output_step_s), r, a, threads)
    n = len(items)
    if chunk_size is None:
        size = 64 if executor is None else min(64, max(1, math.ceil(n / 64)))
    elif isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ValueError(f"invalid `chunk_size` = {short(chunk_size)}: must be an int ≥ 1")
    else:
        size = chunk_size
    _check_chunk_output(solver, items, min(size, n), t_eval_s is not None)
    stop = on_failure == "raise"
    chunks = [_Chunk(tuple(items[k : k + size]), solver, stop) for k in range(0, n, size)]
    bar = _Bar(_isatty() and len(chunks) > 3 if progress is None else progress, n, "cablers sweep")
    try:
        results = _run_chunks(chunks, executor, bar)
    finally:
        bar.close()
    values = np.full(n, math.nan)
    failures: list[tuple[int, str, float | None]] = []
    for k, res in enumerate(results):
        start = k * size
        values[start : start + res.values.size] = res.values
        failures += [(start + i, msg, t) for i, msg, t in res.failures]
    if failures and stop:
        i, msg, t = failures[0]
        raise IntegrationError(f"grid point {_describe_point(points[i])}: {msg}", time_s=t)
    shape = tuple(coords[d].size for d in dims)
    attrs: dict[str, Any] = {
        "quantity": measure.quantity,
        "component": measure.component,
        "model": model,
        "units": measure.units,
        "long_name": measure.text,
        "params": json.dumps(params.to_dict()),
        "n_configurations": n,
        "n_failed": len(failures),
        "output_times": (
            f"uniform, step {output_step_s:g} s"
            if solver.t_eval_s is None
            else f"{solver.t_eval_s.size} given times"
        ),
        "elapsed_s": time.perf_counter() - t_start,
    }
    result = SweepResult(
        values=values.reshape(shape),
        coords=coords,
        dims=dims,
        attrs=attrs,
        name=measure.name,
    )
    return result.to_xarray() if _want_xarray(as_xarray) else result


# --------------------------------------------------------------------------------------------
# TMD optimisation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class OptimizerRun:
    """One local optimisation of :func:`optimize_tmd`.

    Attributes
    ----------
    start, optimum : the variables (field → value) at the start and at the end.
    start_objective, objective : the objective there.
    n_evaluations : objective evaluations (solves) of this run.
    success, message : SciPy's verdict.
    """

    start: dict[str, float]
    optimum: dict[str, float]
    start_objective: float
    objective: float
    n_evaluations: int
    success: bool
    message: str


@dataclass(frozen=True)
class TmdOptimum(ReadOnlyArrays):
    """The result of :func:`optimize_tmd`. Objective values are in ``units``.

    Attributes
    ----------
    params : the optimum (``params`` of the call with the optimised TMD fields).
    variables : the optimised fields (k_d, c_d and optionally m_d).
    optimum : their optimal values (field → value).
    objective : the objective at the optimum.
    quantity, component, units : the objective (a peak measure of :func:`sweep`).
    classic_tuning : :func:`~cablers.tune_tmd` at ``classic_length_m`` (docs/model §5.4).
    classic_params : ``params`` with the classic tuning's m_d, k_d, c_d.
    classic_objective : the objective of the classic tuning.
    printed_objective : the objective with the paper's printed TMD (the defaults 382.85 kg,
        150.20 N/m, 61.04 N s/m).
    given_objective : the objective of ``params`` as given.
    improvement_percent : 100 (classic − optimum)/classic.
    improvement_vs_printed_percent : 100 (printed − optimum)/printed.
    bounds : the bounds of each variable (field → (low, high)).
    at_bounds : the variables whose optimum lies on a bound, e.g. ``("tmd_stiffness_n_per_m
        (lower)",)``; empty for an interior optimum.
    runs : the local optimisations, one per start.
    history_x : (n, len(variables)) every evaluated point, in evaluation order.
    history_objective : (n,) the objective at each point (inf where the solve failed).
    history_run : (n,) the run of each evaluation (−1: the screening of the starts).
    n_evaluations : total objective evaluations (solves), including the reference designs.
    method : the SciPy method.
    elapsed_s : wall time [s].
    """

    params: Params
    variables: tuple[str, ...]
    optimum: dict[str, float]
    objective: float
    quantity: str
    component: str
    units: str
    classic_tuning: TmdTuning
    classic_params: Params
    classic_objective: float
    printed_objective: float
    given_objective: float
    improvement_percent: float
    improvement_vs_printed_percent: float
    bounds: dict[str, tuple[float, float]]
    at_bounds: tuple[str, ...]
    runs: tuple[OptimizerRun, ...]
    history_x: FloatArray
    history_objective: FloatArray
    history_run: NDArray[np.int64]
    n_evaluations: int
    method: str
    elapsed_s: float

    @property
    def stiffness_n_per_m(self) -> float:
        """Optimal k_d [N/m]."""
        return self.params.tmd_stiffness_n_per_m

    @property
    def damping_n_s_per_m(self) -> float:
        """Optimal c_d [N s/m]."""
        return self.params.tmd_damping_n_s_per_m

    @property
    def mass_kg(self) -> float:
        """m_d [kg] of the optimum (optimised or as given)."""
        return self.params.tmd_mass_kg

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (no history arrays)."""
        ct = self.classic_tuning
        return {
            "objective": {
                "quantity": self.quantity,
                "component": self.component,
                "units": self.units,
            },
            "method": self.method,
            "variables": list(self.variables),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "optimum": {
                "tmd_mass_kg": self.mass_kg,
                "tmd_stiffness_n_per_m": self.stiffness_n_per_m,
                "tmd_damping_n_s_per_m": self.damping_n_s_per_m,
                "objective": self.objective,
                "at_bounds": list(self.at_bounds),
            },
            "classic_tuning": {
                "length_m": ct.length_m,
                "mass_ratio": ct.mass_ratio,
                "tmd_mass_kg": ct.mass_kg,
                "tmd_stiffness_n_per_m": ct.stiffness_n_per_m,
                "tmd_damping_n_s_per_m": ct.damping_n_s_per_m,
                "objective": self.classic_objective,
            },
            "printed_objective": self.printed_objective,
            "given_objective": self.given_objective,
            "improvement_percent": self.improvement_percent,
            "improvement_vs_printed_percent": self.improvement_vs_printed_percent,
            "runs": [dataclasses.asdict(r) for r in self.runs],
            "n_evaluations": self.n_evaluations,
            "elapsed_s": self.elapsed_s,
            "params": self.params.to_dict(),
        }


@dataclass(frozen=True)
class _OptimizeSetup:
    variables: tuple[str, ...]
    lo: FloatArray  # log bounds
    hi: FloatArray
    starts: FloatArray | None  # log start points
    n_starts: int
    measure: _Measure
    method: str
    classic: TmdTuning
    classic_params: Params
    printed_params: Params
    bounds: dict[str, tuple[float, float]]


def _objective_spec(objective: Any) -> tuple[Any, Any]:
    if isinstance(objective, str):
        return objective, "q"
    if isinstance(objective, Sequence) and len(objective) == 2:
        return objective[0], objective[1]
    raise ValueError(
        f"invalid `objective` = {short(objective)}: must be a quantity or (quantity, component), "
        "e.g. ('peak_std', 'q')"
    )


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.floating | np.integer
    ):
        raise TypeError(f"invalid `{name}` = {fmt(value)}: must be a number")
    x = _to_float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"invalid `{name}` = {fmt(value)}: must be finite and > 0")
    return x


def _setup(
    params: Params,
    objective: Any,
    bounds: Mapping[str, Sequence[float]] | None,
    optimize_mass: bool,
    mass_budget_kg: float | None,
    starts: Any,
    n_starts: int,
    method: str,
    classic_length_m: float,
    classic_mass_ratio: float,
) -> _OptimizeSetup:
    if not isinstance(params, Params):
        raise TypeError(f"params must be a cablers.Params, got {type(params).__name__}")
    quantity, component = _objective_spec(objective)
    measure = _measure("moments", quantity, component, [params.mode_count])
    filter_alpha(params)  # eq. 14
    if method not in ("Nelder-Mead", "Powell", "L-BFGS-B"):
        raise ValueError(
            f"invalid `method` = {short(method)}: must be 'Nelder-Mead', 'Powell' or 'L-BFGS-B'"
        )
    if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
        raise ValueError(f"invalid `n_starts` = {short(n_starts)}: must be an int ≥ 1")
    variables = _TMD_FIELDS if optimize_mass else _TMD_FIELDS[:2]
    if mass_budget_kg is not None:
        if not optimize_mass:
            raise ValueError("`mass_budget_kg` needs optimize_mass=True")
        mass_budget_kg = _positive("mass_budget_kg", mass_budget_kg)
    classic = tune_tmd(
        params,
        _positive("classic_length_m", classic_length_m),
        _positive("classic_mass_ratio", classic_mass_ratio),
    )
    classic_params = params.replace(
        tmd_mass_kg=classic.mass_kg,
        tmd_stiffness_n_per_m=classic.stiffness_n_per_m,
        tmd_damping_n_s_per_m=classic.damping_n_s_per_m,
    )
    printed = Params.paper()
    printed_params = params.replace(
        tmd_mass_kg=printed.tmd_mass_kg,
        tmd_stiffness_n_per_m=printed.tmd_stiffness_n_per_m,
        tmd_damping_n_s_per_m=printed.tmd_damping_n_s_per_m,
    )
    given: dict[str, tuple[float, float]] = {}
    for key, pair in (bounds or {}).items():
        name = _TMD_ALIASES.get(key, key)
        if name not in variables:
            if name == "tmd_mass_kg":
                raise ValueError("a bound on `tmd_mass_kg` needs optimize_mass=True")
            raise ValueError(
                f"invalid bound `{key}`: the variables are {', '.join(variables)} "
                "(or k_d, c_d, m_d)"
            )
        if isinstance(pair, str) or not isinstance(pair, Sequence) or len(pair) != 2:
            raise ValueError(f"invalid bound `{key}` = {short(pair)}: must be (low, high)")
        low, high = _positive(f"{key} low", pair[0]), _positive(f"{key} high", pair[1])
        if not low < high:
            raise ValueError(f"invalid bound `{key}` = {short(pair)}: must have low < high")
        given[name] = (low, high)
    ref = {
        "tmd_stiffness_n_per_m": classic.stiffness_n_per_m,
        "tmd_damping_n_s_per_m": classic.damping_n_s_per_m,
    }
    box: dict[str, tuple[float, float]] = {}
    for name in variables:
        if name in given:
            box[name] = given[name]
        elif name == "tmd_mass_kg":
            if mass_budget_kg is None:
                raise ValueError(
                    "optimize_mass=True needs `mass_budget_kg` or a bound on `tmd_mass_kg`"
                )
            box[name] = (mass_budget_kg / 10.0, mass_budget_kg)
        else:
            if ref[name] <= 0.0:
                raise ValueError(f"the classic tuning gives {name} = {ref[name]}: give `bounds`")
            box[name] = (ref[name] / 10.0, ref[name] * 10.0)
    if mass_budget_kg is not None and box["tmd_mass_kg"][1] > mass_budget_kg * (1 + 1e-12):
        raise ValueError(
            f"the bound on `tmd_mass_kg` ({box['tmd_mass_kg'][1]:g} kg) exceeds "
            f"`mass_budget_kg` = {mass_budget_kg:g} kg"
        )
    lo = np.log([box[v][0] for v in variables])
    hi = np.log([box[v][1] for v in variables])
    start_arr: FloatArray | None = None
    if starts is not None:
        rows: list[list[float]] = []
        for j, s in enumerate(starts):
            if isinstance(s, Mapping):
                unknown = {str(_TMD_ALIASES.get(k, k)) for k in s} - set(variables)
                if unknown:
                    raise ValueError(f"starts[{j}]: unknown variable(s) {sorted(unknown)}")
                named = {_TMD_ALIASES.get(k, k): v for k, v in s.items()}
                if set(named) != set(variables):
                    raise ValueError(f"starts[{j}] must give {', '.join(variables)}")
                row = [_positive(f"starts[{j}].{v}", named[v]) for v in variables]
            else:
                vals = list(s)
                if len(vals) != len(variables):
                    raise ValueError(
                        f"starts[{j}] must have {len(variables)} values ({', '.join(variables)})"
                    )
                row = [_positive(f"starts[{j}]", v) for v in vals]
            z = np.log(row)
            if np.any(z < lo - 1e-12) or np.any(z > hi + 1e-12):
                raise ValueError(f"starts[{j}] = {row} lies outside the bounds {box}")
            rows.append(list(np.clip(z, lo, hi)))
        if not rows:
            raise ValueError("`starts` must not be empty")
        start_arr = np.asarray(rows, dtype=np.float64)
    return _OptimizeSetup(
        variables=variables,
        lo=lo,
        hi=hi,
        starts=start_arr,
        n_starts=n_starts,
        measure=measure,
        method=method,
        classic=classic,
        classic_params=classic_params,
        printed_params=printed_params,
        bounds=box,
    )


class _Evaluator:
    """The objective in log coordinates, evaluated through the batch API, with a cache and a
    record of every evaluation."""

    def __init__(self, base: Params, setup: _OptimizeSetup, solver: _Solver) -> None:
        self.base = base
        self.variables = setup.variables
        self.low = np.asarray([setup.bounds[v][0] for v in self.variables])
        self.high = np.asarray([setup.bounds[v][1] for v in self.variables])
        self.solver = solver
        self.times = solver.times(base)
        self.cache: dict[bytes, float] = {}
        self.history: list[tuple[int, FloatArray, float]] = []
        self.run = -1
        self.n_solves = 0

    def physical(self, z: FloatArray) -> FloatArray:
        """The variables at log coordinates ``z``, exactly within the bounds."""
        return np.clip(np.exp(z), self.low, self.high)

    def params_at(self, z: FloatArray) -> Params:
        x = self.physical(z)
        return self.base.replace(**{v: float(a) for v, a in zip(self.variables, x, strict=True)})

    def solve(self, items: list[Params]) -> list[float]:
        self.n_solves += len(items)
        try:
            return self.solver.batch(items, self.times)
        except IntegrationError:
            out = []
            for p in items:
                try:
                    out.append(self.solver.single(p, self.times))
                except IntegrationError:
                    out.append(math.inf)
            return out

    def many(self, zs: Sequence[FloatArray]) -> list[float]:
        keys = [np.asarray(z, dtype=np.float64).tobytes() for z in zs]
        todo = [k for k in dict.fromkeys(keys) if k not in self.cache]
        if todo:
            items = [self.params_at(np.frombuffer(k)) for k in todo]
            for k, f in zip(todo, self.solve(items), strict=True):
                self.cache[k] = f if math.isfinite(f) else math.inf
                self.history.append((self.run, self.physical(np.frombuffer(k)), self.cache[k]))
        return [self.cache[k] for k in keys]

    def one(self, z: FloatArray) -> float:
        return self.many([z])[0]


def _screening_points(lo: FloatArray, hi: FloatArray) -> list[FloatArray]:
    levels = np.array([0.125, 0.375, 0.625, 0.875])
    axes = [a + levels * (b - a) for a, b in zip(lo, hi, strict=True)]
    return [np.asarray(c, dtype=np.float64) for c in itertools.product(*axes)]


def _pick_starts(zs: list[FloatArray], fs: list[float], span: FloatArray, n: int) -> list[int]:
    """The ``n`` best points, skipping points within 10 % of the box of a better one."""
    order = sorted(range(len(zs)), key=lambda i: fs[i])
    chosen: list[int] = []
    for i in order:
        if all(np.max(np.abs(zs[i] - zs[j]) / span) > 0.1 for j in chosen):
            chosen.append(i)
        if len(chosen) == n:
            break
    return chosen


def _local_run(
    ev: _Evaluator,
    z0: FloatArray,
    setup: _OptimizeSetup,
    scale: float,
    max_evaluations: int,
    xtol: float,
    ftol: float,
) -> tuple[FloatArray, float, bool, str]:
    from scipy.optimize import minimize

    lo, hi = setup.lo, setup.hi
    bounds = list(zip(lo, hi, strict=True))
    d = len(z0)

    def fun(z: FloatArray) -> float:
        return ev.one(np.clip(np.asarray(z, dtype=np.float64), lo, hi)) / scale

    if setup.method == "Nelder-Mead":
        step = np.minimum(0.15, 0.25 * (hi - lo))
        simplex = [z0.copy()]
        for i in range(d):
            z = z0.copy()
            z[i] = z0[i] + step[i] if z0[i] + step[i] <= hi[i] else z0[i] - step[i]
            simplex.append(z)
        res = minimize(
            fun,
            z0,
            method="Nelder-Mead",
            bounds=bounds,
            options={
                "initial_simplex": np.asarray(simplex),
                "xatol": xtol,
                "fatol": ftol,
                "maxfev": max_evaluations,
            },
        )
    elif setup.method == "Powell":
        res = minimize(
            fun,
            z0,
            method="Powell",
            bounds=bounds,
            options={"xtol": xtol, "ftol": ftol, "maxfev": max_evaluations},
        )
    else:
        h = 1e-4

        def fun_grad(z: FloatArray) -> tuple[float, FloatArray]:
            z = np.clip(np.asarray(z, dtype=np.float64), lo, hi)
            pts = [z]
            steps = np.empty(d)
            for i in range(d):
                steps[i] = h if z[i] + h <= hi[i] else -h
                e = z.copy()
                e[i] += steps[i]
                pts.append(e)
            fs = np.asarray(ev.many(pts)) / scale  # one batch call: parallel in Rust
            return float(fs[0]), (fs[1:] - fs[0]) / steps

        res = minimize(
            fun_grad,
            z0,
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"ftol": ftol, "maxfun": max_evaluations, "gtol": 1e-8},
        )
    z = np.clip(np.asarray(res.x, dtype=np.float64), lo, hi)
    return z, ev.one(z), bool(res.success), str(res.message)


def optimize_tmd(
    params: Params,
    objective: str | tuple[str, str] = ("peak_std", "q"),
    bounds: Mapping[str, Sequence[float]] | None = None,
    *,
    optimize_mass: bool = False,
    mass_budget_kg: float | None = None,
    starts: Sequence[Sequence[float] | Mapping[str, float]] | None = None,
    n_starts: int = 3,
    method: Method = "Nelder-Mead",
    classic_length_m: float = 161.0,
    classic_mass_ratio: float = 0.05,
    t_eval_s: ArrayLike | None = None,
    output_step_s: float = DEFAULT_OUTPUT_STEP_S,
    rtol: float | None = None,
    atol: float | ArrayLike | None = None,
    threads: int | None = None,
    max_evaluations: int = 300,
    xtol: float = 1e-3,
    ftol: float = 1e-6,
) -> TmdOptimum:
    """Choose the TMD's k_d and c_d (and optionally m_d) that minimise a peak response under the
    stochastic sway (equivalent linearization, :func:`~cablers.solve_moments`).

    The variables are optimised in log coordinates within ``bounds``. The start points (given, or
    the classic tuning, ``params``' own TMD and a 4ᵈ log-grid over the bounds, evaluated in one
    batch call) are screened and a local SciPy optimisation runs from the ``n_starts`` best distinct
    ones. ``L-BFGS-B`` gets forward-difference gradients evaluated in one batch call each.

    Parameters
    ----------
    params : the model (its TMD fields are the "given" design; m_d is kept unless optimised).
    objective : ``(quantity, component)`` or a quantity (component ``"q"``), as in :func:`sweep`
        for the moments: ``"peak_std"``, ``"peak_abs_mean"`` or ``"peak_mean_square"``.
    bounds : ``{field: (low, high)}`` for ``tmd_stiffness_n_per_m``, ``tmd_damping_n_s_per_m``,
        ``tmd_mass_kg`` (or ``k_d``, ``c_d``, ``m_d``); default: the classic tuning's
        k_d and c_d (1/10 to 10 times), and m_d from ``mass_budget_kg``/10 to ``mass_budget_kg``.
    optimize_mass : also optimise m_d (needs ``mass_budget_kg`` or a bound on m_d).
    mass_budget_kg : the largest admissible m_d [kg].
    starts : explicit start points (sequences in the order k_d, c_d[, m_d], or dicts); then every
        start is run and ``n_starts`` is ignored.
    n_starts : number of local optimisations from the screened points.
    method : ``"Nelder-Mead"`` (default), ``"Powell"`` or ``"L-BFGS-B"``, all with bounds.
    classic_length_m, classic_mass_ratio : the classic tuning of docs/model §5.4 compared with
        (:func:`~cablers.tune_tmd`; the paper's 161 m and μ = 0.05).
    t_eval_s, output_step_s, rtol, atol, threads : as for :func:`sweep`.
    max_evaluations : limit on the evaluations of each local optimisation.
    xtol, ftol : convergence tolerances in log coordinates (≈ relative) and on the objective
        relative to the classic tuning's.

    Returns
    -------
    TmdOptimum with the optimum, its objective, the classic tuning's and the printed TMD's
    objective, the improvement in %, the runs and the history of the evaluations.
    """
    t_start = time.perf_counter()
    setup = _setup(
        params,
        objective,
        bounds,
        optimize_mass,
        mass_budget_kg,
        starts,
        n_starts,
        method,
        classic_length_m,
        classic_mass_ratio,
    )
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int):
        raise TypeError(f"invalid `max_evaluations` = {short(max_evaluations)}: must be an int")
    r, a = _tolerances("moments", rtol, atol)
    if not (isinstance(output_step_s, int | float) and 0.0 < output_step_s < math.inf):
        raise ValueError(f"invalid `output_step_s` = {fmt(output_step_s)}: must be > 0")
    solver = _Solver(
        setup.measure,
        _check_times([params], t_eval_s),
        float(output_step_s),
        r,
        a,
        check_threads("threads", threads),
    )
    _check_chunk_output(solver, [params], 4 ** len(setup.variables) + 2, t_eval_s is not None)
    ev = _Evaluator(params, setup, solver)
    # the reference designs, and the screening of the starts: one batch call
    references = [setup.classic_params, setup.printed_params, params]
    lo, hi = setup.lo, setup.hi
    if setup.starts is not None:
        candidates = list(setup.starts)
    else:
        own = [
            np.log([getattr(p, v) for v in setup.variables]) for p in (setup.classic_params, params)
        ]
        candidates = [np.clip(z, lo, hi) for z in own] + _screening_points(lo, hi)
    ref_f = ev.solve(references)
    classic_f, printed_f, given_f = ref_f
    scale = classic_f if math.isfinite(classic_f) and classic_f > 0.0 else 1.0
    cand_f = ev.many(candidates)
    if setup.starts is not None:
        chosen = list(range(len(candidates)))
    else:
        chosen = _pick_starts(candidates, cand_f, np.maximum(hi - lo, 1e-12), setup.n_starts)
    runs: list[OptimizerRun] = []
    best: tuple[float, FloatArray] | None = None
    for k, i in enumerate(chosen):
        ev.run = k
        before = ev.n_solves
        z, f, ok, msg = _local_run(ev, candidates[i], setup, scale, max_evaluations, xtol, ftol)
        runs.append(
            OptimizerRun(
                start=dict(zip(setup.variables, ev.physical(candidates[i]).tolist(), strict=True)),
                optimum=dict(zip(setup.variables, ev.physical(z).tolist(), strict=True)),
                start_objective=cand_f[i],
                objective=f,
                n_evaluations=ev.n_solves - before,
                success=ok,
                message=msg,
            )
        )
        if best is None or f < best[0]:
            best = (f, z)
    assert best is not None
    f_opt, z_opt = best
    at_bounds = []
    for v, z, a_, b_ in zip(setup.variables, z_opt, lo, hi, strict=True):
        if z - a_ < 10 * xtol:
            at_bounds.append(f"{v} (lower)")
        elif b_ - z < 10 * xtol:
            at_bounds.append(f"{v} (upper)")
    hist = ev.history
    return TmdOptimum(
        params=ev.params_at(z_opt),
        variables=setup.variables,
        optimum=dict(zip(setup.variables, ev.physical(z_opt).tolist(), strict=True)),
        objective=f_opt,
        quantity=setup.measure.quantity,
        component=setup.measure.component,
        units=setup.measure.units,
        classic_tuning=setup.classic,
        classic_params=setup.classic_params,
        classic_objective=classic_f,
        printed_objective=printed_f,
        given_objective=given_f,
        improvement_percent=100.0 * (classic_f - f_opt) / classic_f,
        improvement_vs_printed_percent=100.0 * (printed_f - f_opt) / printed_f,
        bounds=setup.bounds,
        at_bounds=tuple(at_bounds),
        runs=tuple(runs),
        history_x=np.asarray([x for _, x, _ in hist], dtype=np.float64).reshape(
            len(hist), len(setup.variables)
        ),
        history_objective=np.asarray([f for _, _, f in hist], dtype=np.float64),
        history_run=np.asarray([k for k, _, _ in hist], dtype=np.int64),
        n_evaluations=ev.n_solves,
        method=setup.method,
        elapsed_s=time.perf_counter() - t_start,
    )


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------

_MARKERS: tuple[dict[str, Any], ...] = (
    {"marker": "*", "s": 220, "color": "white", "edgecolors": "black", "linewidths": 1.0},
    {"marker": "X", "s": 110, "color": "#d62728", "edgecolors": "white", "linewidths": 0.8},
    {"marker": "P", "s": 110, "color": "#1f77b4", "edgecolors": "white", "linewidths": 0.8},
    {"marker": "o", "s": 70, "color": "#2ca02c", "edgecolors": "white", "linewidths": 0.8},
    {"marker": "D", "s": 60, "color": "#9467bd", "edgecolors": "white", "linewidths": 0.8},
)


def _value_label(attrs: Mapping[str, Any]) -> str:
    text = str(attrs.get("long_name", "value"))
    units = attrs.get("units", "")
    return f"{text} [{units}]" if units else text


def _geometric(c: FloatArray) -> bool:
    """Whether grid values are log-spaced (and not also evenly spaced)."""
    if c.size < 3 or np.any(c <= 0) or np.any(np.diff(c) <= 0):
        return False
    steps = np.diff(np.log(c))
    linear = np.diff(c)
    return bool(np.allclose(steps, steps[0], rtol=1e-6) and not np.allclose(linear, linear[0]))


def _edges(c: FloatArray, log: bool) -> FloatArray:
    """Cell edges around sorted or unsorted grid values (midpoints; geometric for log)."""
    v = np.log(c) if log else np.asarray(c, dtype=np.float64)
    if v.size == 1:
        e = np.array([v[0] - 0.5, v[0] + 0.5]) if not log else np.array([v[0] - 0.1, v[0] + 0.1])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return np.exp(e) if log else e


def sweep_figure(
    result: Any,
    *,
    markers: Mapping[str, Mapping[str, float]] | None = None,
    log_color: bool | None = None,
    title: str | None = None,
    mark_minimum: bool = True,
    ax: Any = None,
) -> Figure:
    """A heat map (2-D sweep; the first grid field on the x axis) or a line plot (1-D sweep).

    Parameters
    ----------
    result : a :class:`SweepResult` or the ``DataArray`` of :func:`sweep`.
    markers : points to mark, ``{legend text: {field: value}}`` (e.g. an optimum, the classic
        tuning); points outside the grid's range are left out.
    log_color : logarithmic colour scale; default when the positive values span > 20×.
    title : the axes title (default: the measure and the formulation).
    mark_minimum : mark the grid minimum (first, with a star).
    ax : draw into these axes (of an existing Figure) instead of a new Figure.
    """
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure

    res = _as_sweep_result(result)
    if len(res.dims) not in (1, 2):
        raise ValueError(f"can only draw 1-D and 2-D sweeps, this one has dims {res.dims}")
    if res.dims[0] == "formulation" or (len(res.dims) == 2 and res.dims[1] == "formulation"):
        raise ValueError("cannot draw a sweep over `formulation` (not a number)")
    if ax is None:
        fig = Figure(figsize=(7.5, 5.6) if len(res.dims) == 2 else (7.5, 4.5), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    values = np.asarray(res.values, dtype=np.float64)
    finite = values[np.isfinite(values)]
    x = np.asarray(res.coords[res.dims[0]], dtype=np.float64)
    points: list[tuple[str, dict[str, Any]]] = []
    if finite.size and mark_minimum:
        vmin = float(finite.min())
        points.append((f"grid minimum {vmin:.4g}", res.argmin()))
    points += [(k, dict(v)) for k, v in (markers or {}).items()]
    if len(res.dims) == 2:
        y = np.asarray(res.coords[res.dims[1]], dtype=np.float64)
        positive = finite[finite > 0]
        if log_color is None:
            log_color = positive.size > 0 and float(positive.max()) > 20 * float(positive.min())
        norm: Any = (
            LogNorm(float(positive.min()), float(positive.max()))
            if log_color and positive.size
            else Normalize(float(finite.min()), float(finite.max()))
            if finite.size
            else None
        )
        log_x, log_y = _geometric(x), _geometric(y)
        mesh = ax.pcolormesh(
            _edges(x, log_x), _edges(y, log_y), values.T, shading="flat", cmap="viridis", norm=norm
        )
        if log_x:
            ax.set_xscale("log")
        if log_y:
            ax.set_yscale("log")
        if finite.size and x.size > 2 and y.size > 2 and float(finite.max()) > float(finite.min()):
            levels = (
                np.geomspace(float(positive.min()), float(positive.max()), 12)[1:-1]
                if log_color
                else np.linspace(float(finite.min()), float(finite.max()), 12)[1:-1]
            )
            ax.contour(x, y, values.T, levels=levels, colors="white", linewidths=0.5, alpha=0.6)
        fig.colorbar(mesh, ax=ax, label=_value_label(res.attrs))
        ax.set_ylabel(_field_label(res.dims[1]))
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        for k, (label, point) in enumerate(points):
            px, py = point.get(res.dims[0]), point.get(res.dims[1])
            if px is None or py is None:
                continue
            inside = x0 - 1e-9 * abs(x0) <= px <= x1 + 1e-9 * abs(x1) and (
                y0 - 1e-9 * abs(y0) <= py <= y1 + 1e-9 * abs(y1)
            )
            if inside:
                style = _MARKERS[k % len(_MARKERS)]
                ax.scatter([px], [py], label=label, zorder=5, clip_on=False, **style)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small", framealpha=0.85)
    else:
        ax.plot(x, values, color="black", marker="o", markersize=3, linewidth=1.3)
        ax.set_ylabel(_value_label(res.attrs))
        ax.grid(True, linewidth=0.4, alpha=0.5)
        for k, (label, point) in enumerate(points):
            px = point.get(res.dims[0])
            if px is None or not (x.min() <= px <= x.max()):
                continue
            style = _MARKERS[k % len(_MARKERS)]
            py = float(np.interp(px, x, values)) if x.size > 1 else float(values[0])
            ax.scatter([px], [py], label=label, zorder=5, **style)
        ax.legend(loc="best", fontsize="small")
    ax.set_xlabel(_field_label(res.dims[0]))
    if title is None:
        title = _value_label(res.attrs)
        try:
            formulation = json.loads(res.attrs["params"])["formulation"]
        except (KeyError, TypeError, ValueError):
            formulation = None
        if formulation is not None:
            title += f", formulation {formulation!r}"
    ax.set_title(title, fontsize="medium")
    return fig


def convergence_figure(result: TmdOptimum) -> Figure:
    """(a) the objective of every evaluation of each run and the best so far, with the classic
    tuning and the printed TMD; (b) the path of each run in the (k_d, c_d) plane."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.6), layout="constrained")
    ax_f, ax_p = fig.subplots(1, 2)
    f = np.asarray(result.history_objective)
    run = np.asarray(result.history_run)
    n = np.arange(1, f.size + 1)
    colors = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf")
    screen = run < 0
    if np.any(screen):
        ax_f.plot(n[screen], f[screen], "o", color="0.6", markersize=3, label="screening")
    for k in range(len(result.runs)):
        sel = run == k
        ax_f.plot(
            n[sel], f[sel], ".", color=colors[k % len(colors)], markersize=4, label=f"run {k + 1}"
        )
    best = np.minimum.accumulate(np.where(np.isfinite(f), f, np.inf)) if f.size else f
    ax_f.step(n, best, where="post", color="black", linewidth=1.4, label="best so far")
    for value, text, style in (
        (result.classic_objective, "classic tuning", "--"),
        (result.printed_objective, "printed TMD", ":"),
    ):
        if math.isfinite(value):
            ax_f.axhline(value, color="#d62728", linestyle=style, linewidth=1.1, label=text)
    finite = f[np.isfinite(f)]
    if finite.size and float(finite.max()) > 5 * float(finite.min()) > 0:
        ax_f.set_yscale("log")
    ax_f.set_xlabel("evaluation")
    units = f" [{result.units}]" if result.units else ""
    ax_f.set_ylabel(_QUANTITY_TEXT[result.quantity].format(c=result.component) + units)
    ax_f.set_title(
        f"(a) objective ({result.method}), optimum {result.objective:.4g}, "
        f"{result.improvement_percent:+.2f} % vs classic",
        loc="left",
        fontsize="medium",
    )
    ax_f.grid(True, linewidth=0.4, alpha=0.5)
    ax_f.legend(loc="upper right", fontsize="small")
    kx, cx = _TMD_FIELDS[0], _TMD_FIELDS[1]
    hx = np.asarray(result.history_x)
    if np.any(screen):
        ax_p.plot(hx[screen, 0], hx[screen, 1], "o", color="0.6", markersize=3)
    for k, r in enumerate(result.runs):
        sel = run == k
        c = colors[k % len(colors)]
        ax_p.plot(hx[sel, 0], hx[sel, 1], "-", color=c, linewidth=0.7, alpha=0.7)
        ax_p.plot([r.start[kx]], [r.start[cx]], "o", mfc="none", mec=c, markersize=8)
        ax_p.plot([r.optimum[kx]], [r.optimum[cx]], "*", color=c, markersize=11)
    ct = result.classic_tuning
    ax_p.plot(
        [ct.stiffness_n_per_m],
        [ct.damping_n_s_per_m],
        "X",
        color="#d62728",
        markersize=9,
        label="classic tuning",
        linestyle="none",
    )
    printed = Params.paper()
    ax_p.plot(
        [printed.tmd_stiffness_n_per_m],
        [printed.tmd_damping_n_s_per_m],
        "P",
        color="black",
        markersize=9,
        label="printed TMD",
        linestyle="none",
    )
    ax_p.plot(
        [result.stiffness_n_per_m],
        [result.damping_n_s_per_m],
        "*",
        color="white",
        markeredgecolor="black",
        markersize=15,
        label="optimum",
        linestyle="none",
    )
    (k0, k1), (c0, c1) = result.bounds[kx], result.bounds[cx]
    ax_p.plot(
        [k0, k1, k1, k0, k0],
        [c0, c0, c1, c1, c0],
        color="0.5",
        linewidth=0.8,
        linestyle="--",
        label="bounds",
    )
    ax_p.set_xscale("log")
    ax_p.set_yscale("log")
    ax_p.set_xlabel(_field_label(kx))
    ax_p.set_ylabel(_field_label(cx))
    ax_p.set_title("(b) paths (o start, * end)", loc="left", fontsize="medium")
    ax_p.grid(True, which="both", linewidth=0.4, alpha=0.4)
    ax_p.legend(loc="best", fontsize="small")
    return fig


# --------------------------------------------------------------------------------------------
# study files (the `cablers sweep` and `cablers optimize` commands)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepStudy:
    """A loaded ``[sweep]`` study file."""

    params: Params
    grid: dict[str, NDArray[Any]]
    quantity: str | None
    component: str
    model: Model
    output_step_s: float
    rtol: float | None
    atol: float | None
    threads: int | None
    chunk_size: int | None
    path: str
    progress: bool | None = None


@dataclass(frozen=True)
class OptimizeStudy:
    """A loaded ``[optimize]`` study file."""

    params: Params
    objective: tuple[str, str]
    bounds: dict[str, tuple[float, float]] | None
    optimize_mass: bool
    mass_budget_kg: float | None
    starts: tuple[tuple[float, ...], ...] | None
    n_starts: int
    method: Method
    classic_length_m: float
    classic_mass_ratio: float
    output_step_s: float
    threads: int | None
    max_evaluations: int
    path: str


_SWEEP_KEYS = (
    "grid",
    "quantity",
    "component",
    "model",
    "output_step_s",
    "rtol",
    "atol",
    "threads",
    "chunk_size",
)
_OPTIMIZE_KEYS = (
    "objective",
    "component",
    "bounds",
    "optimize_mass",
    "mass_budget_kg",
    "starts",
    "n_starts",
    "method",
    "classic_length_m",
    "classic_mass_ratio",
    "output_step_s",
    "threads",
    "max_evaluations",
)


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _to_float(v: Any) -> float:
    """``float(v)``, with an integer beyond the float range as ±inf (rejected as not finite)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def _grid_entry(name: str, spec: Any) -> NDArray[Any]:
    """``[start, stop, count]``, ``{start, stop, count, log}`` or ``{values = [...]}``."""
    if isinstance(spec, list):
        if len(spec) != 3 or not all(_is_num(v) for v in spec):
            raise ValueError(
                f"`{name}` must be [start, stop, count] (or {{ values = [...] }}), got {short(spec)}"
            )
        spec = {"start": spec[0], "stop": spec[1], "count": spec[2]}
    if not isinstance(spec, dict):
        raise TypeError(f"`{name}` must be [start, stop, count] or a table, got {short(spec)}")
    if "values" in spec:
        if set(spec) != {"values"}:
            raise ValueError(f"`{name}`: `values` cannot be combined with other keys")
        if not isinstance(spec["values"], list):
            raise ValueError(f"`{name}.values` must be an array")
        return _field_values(name, spec["values"])
    extra = set(spec) - {"start", "stop", "count", "log"}
    if extra or not {"start", "stop", "count"} <= set(spec):
        raise ValueError(
            f"`{name}` must have start, stop, count (and optionally log), got keys {sorted(spec)}"
        )
    start, stop, count, log = spec["start"], spec["stop"], spec["count"], spec.get("log", False)
    if not (_is_num(start) and _is_num(stop)):
        raise ValueError(f"`{name}`: start and stop must be numbers")
    try:
        start, stop = float(start), float(stop)
    except OverflowError:
        raise ValueError(f"`{name}`: start and stop must be finite") from None
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"`{name}`: count must be an integer ≥ 1, got {fmt(count)}")
    _check_grid_size({name: count})
    if not isinstance(log, bool):
        raise TypeError(f"`{name}`: log must be true or false")
    if log and not (start > 0 and stop > 0):
        raise ValueError(f"`{name}`: a log grid needs start, stop > 0")
    values = np.geomspace(start, stop, count) if log else np.linspace(start, stop, count)
    return _field_values(name, values)


def _study_text(path: str | Path) -> tuple[str, dict[str, Any]]:
    name = str(path)
    text = read_text(path, "study file")
    return text, parse_toml(text, name)


def load_study(path: str | Path, kind: Literal["sweep", "optimize"]) -> SweepStudy | OptimizeStudy:
    """Read and validate a study file for ``cablers sweep`` or ``cablers optimize``.

    The file has a ``[params]`` table as in ``cablers run`` (missing fields keep their defaults)
    and a ``[sweep]`` or ``[optimize]`` table (both may be present)::

        [params]
        duration_s = 80.0

        [sweep]
        grid = { tmd_stiffness_n_per_m = [50, 400, 11], tmd_damping_n_s_per_m = [10, 200, 9] }
        quantity = "peak_std"        # peak_abs_mean, peak_mean_square (deterministic: peak_abs)
        component = "q"              # z_d, u_M, ...
        # model = "moments"          # or "deterministic"; output_step_s, rtol, atol, threads,
        #                              chunk_size
        # a grid entry: [start, stop, count], { start = 1, stop = 100, count = 5, log = true }
        # or { values = [0.001, 0.01] }

        [optimize]
        objective = ["peak_std", "q"]
        bounds = { tmd_stiffness_n_per_m = [30, 800], tmd_damping_n_s_per_m = [10, 300] }
        # optimize_mass = false, mass_budget_kg, starts = [[150, 60], ...], n_starts = 3,
        # method = "Nelder-Mead" (or "Powell", "L-BFGS-B"), classic_length_m = 161.0,
        # classic_mass_ratio = 0.05, output_step_s, threads, max_evaluations

    Raises
    ------
    ConfigError : one line ``file:line: message`` naming the key.
    """
    from cablers.config import _Ctx, _load_models, _load_params
    from cablers.params import MODEL_FIELDS

    name = str(path)
    text, data = _study_text(path)
    ctx = _Ctx(text, name)

    def err(table: str, key: str | None, message: str) -> ConfigError:
        return ctx.error(table, key, message)

    known_tables = ("params", *MODEL_FIELDS, "sweep", "optimize")
    for key, value in data.items():
        if key in known_tables:
            if not isinstance(value, dict):
                raise err(key, None, f"`{key}` must be a table [{key}]")
        elif isinstance(value, dict):
            raise err(
                key, None, f"unknown table [{key}] (expected [params], [sweep] or [optimize])"
            )
        else:
            raise err("", key, f"unknown key `{key}` at the top level")
    params = _load_params(ctx, data.get("params", {}), _load_models(ctx, data))
    if kind == "sweep":
        return _load_sweep(ctx, err, params, data, name)
    return _load_optimize(ctx, err, params, data, name)


def _line(ctx: Any, *key: str) -> int | None:
    """The line of the longest prefix of ``key`` found in the file."""
    lines: dict[tuple[str, ...], int] = ctx.lines
    for n in range(len(key), 0, -1):
        if key[:n] in lines:
            return lines[key[:n]]
    return None


def _check_keys(
    err: Callable[[str, str | None, str], ConfigError],
    table: str,
    data: Mapping[str, Any],
    known: Sequence[str],
) -> None:
    for key in data:
        if key not in known:
            hint = difflib.get_close_matches(key, list(known), n=1)
            raise err(
                table,
                key,
                f"unknown key `{key}` in [{table}]"
                + (f" (did you mean `{hint[0]}`?)" if hint else ""),
            )


def _opt_real(
    err: Callable[[str, str | None, str], ConfigError],
    table: str,
    data: Mapping[str, Any],
    key: str,
    default: float | None,
) -> float | None:
    if key not in data:
        return default
    v = data[key]
    if not _is_num(v):
        raise err(table, key, f"invalid `{key}` = {fmt(v)}: must be a number finite and > 0")
    try:
        x = float(v)
    except OverflowError:
        x = math.inf
    if not (math.isfinite(x) and x > 0):
        raise err(table, key, f"invalid `{key}` = {fmt(v)}: must be a number finite and > 0")
    return x


def _opt_checked(
    err: Callable[[str, str | None, str], ConfigError],
    table: str,
    data: Mapping[str, Any],
    key: str,
    check: Callable[[str, Any], Any],
    *,
    integer: bool = False,
) -> Any:
    """``check(key, value)`` (a rule of :mod:`cablers.limits`, as the API applies it), or
    ``None`` if the key is absent; its error as a ConfigError."""
    if key not in data:
        return None
    v = data[key]
    ok = (isinstance(v, int) and not isinstance(v, bool)) if integer else _is_num(v)
    if not ok:
        kind = "an integer" if integer else "a number"
        raise err(table, key, f"invalid `{key}` = {fmt(v)}: must be {kind}")
    try:
        return check(key, v)
    except (ValueError, TypeError) as exc:
        raise err(table, key, str(exc)) from None


def _opt_int(
    err: Callable[[str, str | None, str], ConfigError],
    table: str,
    data: Mapping[str, Any],
    key: str,
    default: int | None,
) -> int | None:
    if key not in data:
        return default
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise err(table, key, f"invalid `{key}` = {fmt(v)}: must be an integer ≥ 1")
    return int(v)


def _load_sweep(
    ctx: Any,
    err: Callable[[str, str | None, str], ConfigError],
    params: Params,
    data: Mapping[str, Any],
    path: str,
) -> SweepStudy:
    if "sweep" not in data:
        raise ConfigError("no [sweep] table", path=path, line=None, key="sweep")
    table = data["sweep"]
    _check_keys(err, "sweep", table, _SWEEP_KEYS)
    if "grid" not in table:
        raise err("sweep", None, "[sweep] needs `grid = { field = [start, stop, count], ... }`")
    raw = table["grid"]
    if not isinstance(raw, dict) or not raw:
        raise err(
            "sweep", "grid", "`grid` must be a non-empty table {field = [start, stop, count]}"
        )
    grid: dict[str, NDArray[Any]] = {}
    for field_name, spec in raw.items():
        key = f"grid.{field_name}"
        if field_name not in _FIELDS:
            raise ConfigError(
                str(_unknown_field(field_name, "[sweep] grid")),
                path=path,
                line=_line(ctx, "sweep", "grid", field_name),
                key=f"sweep.{key}",
            )
        try:
            grid[field_name] = _grid_entry(field_name, spec)
        except (ValueError, TypeError) as exc:
            raise ConfigError(
                str(exc),
                path=path,
                line=_line(ctx, "sweep", "grid", field_name),
                key=f"sweep.{key}",
            ) from None
    model = table.get("model", "moments")
    quantity = table.get("quantity")
    component = table.get("component", "q")
    for key, value in (("model", model), ("quantity", quantity), ("component", component)):
        if value is not None and not isinstance(value, str):
            raise err("sweep", key, f"`{key}` must be a string, got {short(value)}")
    try:
        _measure(model, quantity, component, () if "mode_count" in grid else [params.mode_count])
    except ValueError as exc:
        bad = next((k for k in ("model", "quantity", "component") if f"`{k}`" in str(exc)), None)
        raise err("sweep", bad, str(exc)) from None
    try:
        _check_grid_size({k: v.size for k, v in grid.items()})
        points = _grid_points(tuple(grid), grid)
        items = _grid_params(params, points, stochastic=model == "moments")
        measure = _measure(model, quantity, component, {p.mode_count for p in items})
    except ValueError as exc:
        raise err("sweep", "grid", str(exc)) from None
    step = _opt_real(err, "sweep", table, "output_step_s", DEFAULT_OUTPUT_STEP_S)
    assert step is not None
    study = SweepStudy(
        params=params,
        grid=grid,
        quantity=quantity,
        component=component,
        model=model,
        output_step_s=step,
        rtol=_opt_checked(err, "sweep", table, "rtol", check_rtol),
        atol=_opt_checked(err, "sweep", table, "atol", check_atol),
        threads=_opt_checked(err, "sweep", table, "threads", check_threads, integer=True),
        chunk_size=_opt_int(err, "sweep", table, "chunk_size", None),
        path=path,
    )
    try:
        solver = _Solver(measure, None, step, 1e-8, None, None)
        size = study.chunk_size if study.chunk_size is not None else 64
        _check_chunk_output(solver, items, min(size, len(items)), False)
    except ValueError as exc:
        bad = "chunk_size" if "chunk_size" in table and "output_step_s" not in table else None
        raise err("sweep", bad or "output_step_s", str(exc)) from None
    return study


def _load_optimize(
    ctx: Any,
    err: Callable[[str, str | None, str], ConfigError],
    params: Params,
    data: Mapping[str, Any],
    path: str,
) -> OptimizeStudy:
    table = data.get("optimize", {})
    _check_keys(err, "optimize", table, _OPTIMIZE_KEYS)
    obj = table.get("objective", ["peak_std", "q"])
    if isinstance(obj, str):
        objective = (obj, table.get("component", "q"))
    elif isinstance(obj, list) and len(obj) == 2 and all(isinstance(s, str) for s in obj):
        if "component" in table:
            raise err(
                "optimize", "component", "give the component in `objective` or here, not both"
            )
        objective = (obj[0], obj[1])
    else:
        raise err(
            "optimize",
            "objective",
            f'`objective` must be "quantity" or [quantity, component], got {short(obj)}',
        )
    if not isinstance(objective[1], str):
        raise err(
            "optimize", "component", f"`component` must be a string, got {short(objective[1])}"
        )
    bounds: dict[str, tuple[float, float]] | None = None
    if "bounds" in table:
        raw = table["bounds"]
        if not isinstance(raw, dict):
            raise err("optimize", "bounds", "`bounds` must be a table { field = [low, high] }")
        bounds = {}
        for k, v in raw.items():
            if not (isinstance(v, list) and len(v) == 2 and all(_is_num(x) for x in v)):
                raise err("optimize", "bounds", f"`bounds.{k}` must be [low, high], got {short(v)}")
            bounds[k] = (_to_float(v[0]), _to_float(v[1]))
    optimize_mass = table.get("optimize_mass", False)
    if not isinstance(optimize_mass, bool):
        raise err("optimize", "optimize_mass", "`optimize_mass` must be true or false")
    starts: tuple[tuple[float, ...], ...] | None = None
    if "starts" in table:
        raw = table["starts"]
        if not (
            isinstance(raw, list)
            and raw
            and all(isinstance(s, list) and all(_is_num(x) for x in s) for s in raw)
        ):
            raise err("optimize", "starts", "`starts` must be an array of [k_d, c_d(, m_d)] arrays")
        starts = tuple(tuple(_to_float(x) for x in s) for s in raw)
    method = table.get("method", "Nelder-Mead")
    if not isinstance(method, str):
        raise err("optimize", "method", f"`method` must be a string, got {short(method)}")
    budget = _opt_real(err, "optimize", table, "mass_budget_kg", None)
    n_starts = _opt_int(err, "optimize", table, "n_starts", 3)
    length = _opt_real(err, "optimize", table, "classic_length_m", 161.0)
    ratio = _opt_real(err, "optimize", table, "classic_mass_ratio", 0.05)
    step = _opt_real(err, "optimize", table, "output_step_s", DEFAULT_OUTPUT_STEP_S)
    max_ev = _opt_int(err, "optimize", table, "max_evaluations", 300)
    assert n_starts is not None and length is not None and ratio is not None
    assert step is not None and max_ev is not None
    try:
        _setup(
            params,
            objective,
            bounds,
            optimize_mass,
            budget,
            starts,
            n_starts,
            method,
            length,
            ratio,
        )
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        bad = next(
            (k for k in _OPTIMIZE_KEYS if k in table and re.search(rf"\b{k}\b", msg)),
            None,
        )
        if bad is None and ("bound" in msg and "bounds" in table):
            bad = "bounds"
        if bad is None and "starts" in msg and "starts" in table:
            bad = "starts"
        if bad is None and any(q in msg for q in ("quantity", "component")):
            bad = "objective"
        raise err("optimize", bad, msg) from None
    return OptimizeStudy(
        params=params,
        objective=objective,
        bounds=bounds,
        optimize_mass=optimize_mass,
        mass_budget_kg=budget,
        starts=starts,
        n_starts=n_starts,
        method=method,  # type: ignore[arg-type]
        classic_length_m=length,
        classic_mass_ratio=ratio,
        output_step_s=step,
        threads=_opt_checked(err, "optimize", table, "threads", check_threads, integer=True),
        max_evaluations=max_ev,
        path=path,
    )


def _json_text(data: Mapping[str, Any]) -> str:
    return json.dumps(data, indent=2, ensure_ascii=False) + "\n"


def _output(out_dir: str | Path | OutputDir, command: str, study_path: str) -> OutputDir:
    if isinstance(out_dir, OutputDir):
        return out_dir
    return OutputDir(out_dir, command, protect=[study_path] if Path(study_path).exists() else [])


def _tmd_markers(res: SweepResult, params: Params) -> dict[str, dict[str, float]]:
    """The params' own TMD (and the classic tuning) on a k_d × c_d sweep."""
    markers: dict[str, dict[str, float]] = {}
    if set(res.dims) <= set(_TMD_FIELDS):
        markers["TMD of [params]"] = {d: float(getattr(params, d)) for d in res.dims}
        try:
            t = tune_tmd(params, 161.0)
        except ValueError:
            return markers
        values = {
            "tmd_stiffness_n_per_m": t.stiffness_n_per_m,
            "tmd_damping_n_s_per_m": t.damping_n_s_per_m,
            "tmd_mass_kg": t.mass_kg,
        }
        markers["classic tuning (161 m)"] = {d: values[d] for d in res.dims}
    return markers


def run_sweep_study(study: SweepStudy, out_dir: str | Path | OutputDir) -> dict[str, Any]:
    """``cablers sweep``: run the sweep, write ``sweep.csv``, ``sweep.png`` (1-D and 2-D sweeps)
    and ``sweep.json`` (the summary) into ``out_dir``; return the summary.

    ``out_dir`` is a folder (checked before the sweep starts, see :class:`cablers.output.
    OutputDir`; a folder holding files cablers did not write is refused) or an ``OutputDir``.
    Nothing is written if the sweep fails or is interrupted."""
    with _output(out_dir, "sweep", study.path) as out:
        summary = _sweep_files(study, out)
        out.commit()
    return summary


def _sweep_files(study: SweepStudy, out: OutputDir) -> dict[str, Any]:
    res = sweep(
        study.params,
        study.grid,
        study.quantity,
        study.component,
        model=study.model,
        output_step_s=study.output_step_s,
        rtol=study.rtol,
        atol=study.atol,
        threads=study.threads,
        chunk_size=study.chunk_size,
        progress=study.progress,
        as_xarray=False,
    )
    fig = None
    if len(res.dims) <= 2 and "formulation" not in res.dims:
        fig = sweep_figure(res, markers=_tmd_markers(res, study.params))
    files = ["sweep.csv", "sweep.json"]
    with out.open("sweep.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*res.dims, res.name])
        for point, value in zip(
            _grid_points(res.dims, res.coords), res.values.reshape(-1), strict=True
        ):
            w.writerow([*point.values(), repr(float(value))])
    if fig is not None:
        out.savefig(fig, "sweep.png", dpi=150)
        files.append("sweep.png")
    finite = bool(np.any(np.isfinite(res.values)))
    summary: dict[str, Any] = {
        "kind": "sweep",
        "source": study.path,
        "params": study.params.to_dict(),
        "quantity": res.attrs["quantity"],
        "component": res.attrs["component"],
        "model": res.attrs["model"],
        "units": res.attrs["units"],
        "dims": list(res.dims),
        "coords": {d: res.coords[d].tolist() for d in res.dims},
        "shape": list(res.shape),
        "n_configurations": res.attrs["n_configurations"],
        "n_failed": res.attrs["n_failed"],
        "minimum": (
            {"value": float(np.nanmin(res.values)), "at": res.argmin()} if finite else None
        ),
        "maximum": (
            {"value": float(np.nanmax(res.values)), "at": res.argmax()} if finite else None
        ),
        "elapsed_s": res.attrs["elapsed_s"],
        "files": sorted(files),
    }
    out.write_text("sweep.json", _json_text(summary))
    return summary


def run_optimize_study(study: OptimizeStudy, out_dir: str | Path | OutputDir) -> dict[str, Any]:
    """``cablers optimize``: run :func:`optimize_tmd`, write ``optimize.json`` (the summary),
    ``optimize_history.csv`` and ``optimize.png`` (the convergence plot) into ``out_dir``, as
    :func:`run_sweep_study` does; return the summary."""
    with _output(out_dir, "optimize", study.path) as out:
        summary = _optimize_files(study, out)
        out.commit()
    return summary


def _optimize_files(study: OptimizeStudy, out: OutputDir) -> dict[str, Any]:
    res = optimize_tmd(
        study.params,
        study.objective,
        study.bounds,
        optimize_mass=study.optimize_mass,
        mass_budget_kg=study.mass_budget_kg,
        starts=study.starts,
        n_starts=study.n_starts,
        method=study.method,
        classic_length_m=study.classic_length_m,
        classic_mass_ratio=study.classic_mass_ratio,
        output_step_s=study.output_step_s,
        threads=study.threads,
        max_evaluations=study.max_evaluations,
    )
    fig = convergence_figure(res)
    with out.open("optimize_history.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["evaluation", "run", *res.variables, f"{res.quantity}_{res.component}"])
        for k, (run, x, f) in enumerate(
            zip(res.history_run, res.history_x, res.history_objective, strict=True), start=1
        ):
            w.writerow([k, int(run), *(repr(float(v)) for v in x), repr(float(f))])
    out.savefig(fig, "optimize.png", dpi=150)
    summary = {"kind": "optimize", "source": study.path, **res.to_dict()}
    summary["files"] = sorted(["optimize.json", "optimize_history.csv", "optimize.png"])
    out.write_text("optimize.json", _json_text(summary))
    return summary
