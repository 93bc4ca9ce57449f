"""Parameter sweeps: a peak response measure on the Cartesian product of values of
:class:`~cablers.Params` fields (and of fields of its travel and sway models)."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import difflib
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablers.design.execution import (
    DEFAULT_CHUNK_SIZE,
    Chunk,
    ProgressBar,
    Solver,
    check_chunk_output,
    check_times,
    run_chunks,
    stderr_is_terminal,
    tolerances,
)
from cablers.design.grids import describe_point, grid_params, grid_points, normalize_grid
from cablers.design.measures import (
    DEFAULT_OUTPUT_STEP_S,
    Model,
    OnFailure,
    field_unit,
    make_measure,
)
from cablers.errors import IntegrationError
from cablers.limits import check_threads, fmt, short
from cablers.params import Params
from cablers.results import FloatArray, ReadOnlyArrays

__all__ = ["SweepOptions", "SweepResult", "as_sweep_result", "sweep"]


@dataclass(frozen=True, kw_only=True)
class SweepOptions:
    """How :func:`sweep` solves: every keyword argument of :func:`sweep` but the measure.

    ``sweep(p, grid, options=SweepOptions(model="deterministic", chunk_size=16))`` is
    ``sweep(p, grid, model="deterministic", chunk_size=16)``; study files hold one too.

    Attributes
    ----------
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
    rtol, atol : solver tolerances; default those of the model's solver
        (:data:`~cablers.DEFAULT_MOMENT_RTOL` and the moment solve's own atol, docs/model §9.9;
        :data:`~cablers.DEFAULT_DETERMINISTIC_RTOL`, :data:`~cablers.DEFAULT_DETERMINISTIC_ATOL`).
    on_failure : ``"raise"`` an :class:`~cablers.IntegrationError` naming the grid point, or
        ``"nan"``: record NaN and carry on (``attrs["n_failed"]`` counts them).
    """

    model: Model = "moments"
    executor: concurrent.futures.Executor | None = None
    chunk_size: int | None = None
    progress: bool | None = None
    threads: int | None = None
    t_eval_s: ArrayLike | None = None
    output_step_s: float = DEFAULT_OUTPUT_STEP_S
    rtol: float | None = None
    atol: float | ArrayLike | None = None
    on_failure: OnFailure = "raise"


_OPTION_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(SweepOptions))


def _options(options: SweepOptions | None, keywords: Mapping[str, Any]) -> SweepOptions:
    """``options`` (default ``SweepOptions()``) with the keyword arguments of :func:`sweep`."""
    if options is not None and not isinstance(options, SweepOptions):
        raise TypeError(f"options must be a SweepOptions, got {type(options).__name__}")
    for key in keywords:
        if key not in _OPTION_NAMES:
            hint = difflib.get_close_matches(key, _OPTION_NAMES, n=1)
            raise TypeError(
                f"sweep() got an unexpected keyword argument {key!r}"
                + (f" (did you mean {hint[0]!r}?)" if hint else "")
            )
    return dataclasses.replace(options or SweepOptions(), **keywords)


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
            coords={d: (d, np.array(self.coords[d]), {"units": field_unit(d)}) for d in self.dims},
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


def as_sweep_result(result: Any) -> SweepResult:
    """``result`` (a SweepResult or the ``DataArray`` of :func:`sweep`) as a SweepResult."""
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


def sweep(
    params: Params,
    grid: Mapping[str, ArrayLike],
    quantity: str | None = None,
    component: str = "q",
    *,
    options: SweepOptions | None = None,
    as_xarray: bool | None = None,
    **keywords: Any,
) -> Any:
    """A peak response measure on the Cartesian product of values of ``Params`` fields.

    Parameters
    ----------
    params : the base parameters; each grid point replaces the grid fields.
    grid : ``{field name: 1-D values}`` for any fields of :class:`~cablers.Params` (e.g.
        ``tmd_stiffness_n_per_m``, ``speed_m_per_s``, ``filter_damping_ratio``, ``formulation``)
        or number fields of its models, written ``model.field``: ``"travel.<field>"``,
        ``"sway.<field>"``, ``"sway_filter.<field>"`` (e.g. ``"sway_filter.ground_damping_ratio"``
        of a :class:`~cablers.KanaiTajimiBuilding`, ``"sway.amplitude_m"`` of the default
        :class:`~cablers.Harmonic`). A model field changes the model of ``params`` (the one
        derived from the scalar fields when ``params.sway`` etc. is ``None``) with
        ``dataclasses.replace``. The result has one axis per field, in this order.
    quantity : the measure, a peak over the output times of the run:
        ``"peak_std"`` (σ[x], the default for the moments), ``"peak_abs_mean"`` (|E[x]|),
        ``"peak_mean_square"`` (E[x²] = E[x]² + Var[x]); for ``model="deterministic"``:
        ``"peak_abs"`` (|x|, the default; ``"peak_abs_mean"`` is the same) and
        ``"peak_mean_square"`` (x²).
    component : the state component x, a label of the solution (``"q"``, ``"z_d"``, ``"u_M"``,
        ...; with ``mode_count`` N > 1 ``"q1"`` … ``"qN"``, and ``"q"`` means ``"q1"``); for the
        deterministic model one of its states or ``"v0"``.
    options : SweepOptions, optional
        How to solve (model, executor, chunk size, progress bar, threads, output times,
        tolerances, failures); default :class:`SweepOptions` ().
    **keywords
        Any field of :class:`SweepOptions` (``model=``, ``executor=``, ``chunk_size=``,
        ``progress=``, ``threads=``, ``t_eval_s=``, ``output_step_s=``, ``rtol=``, ``atol=``,
        ``on_failure=``), overriding that field of ``options``.
    as_xarray : return an xarray ``DataArray`` (``True``), a :class:`SweepResult` (``False``);
        default: xarray when it is installed.

    Returns
    -------
    DataArray or SweepResult with dims = the grid fields, coordinates = their values (with
    ``units``), and attrs ``quantity``, ``component``, ``model``, ``units``, ``long_name``,
    ``params``, ``elapsed_s``, ``n_configurations``, ``n_failed``.

    Raises
    ------
    ValueError : an unknown field (for a model field: naming the model's number fields), bad
        values, or a grid point that is not a valid ``Params`` or model.
    TypeError : an unknown keyword argument.
    IntegrationError : a solve failed (with ``on_failure="raise"``).
    """
    t_start = time.perf_counter()
    if not isinstance(params, Params):
        raise TypeError(f"params must be a cablers.Params, got {type(params).__name__}")
    opts = _options(options, keywords)
    model = opts.model
    measure = make_measure(model, quantity, component, ())  # the component: once the grid is known
    if opts.on_failure not in ("raise", "nan"):
        raise ValueError(
            f"invalid `on_failure` = {short(opts.on_failure)}: must be 'raise' or 'nan'"
        )
    step = opts.output_step_s
    if not (isinstance(step, int | float) and 0.0 < step < math.inf):
        raise ValueError(f"invalid `output_step_s` = {fmt(step)}: must be > 0")
    executor = opts.executor
    if executor is not None and not isinstance(executor, concurrent.futures.Executor):
        raise TypeError(
            f"executor must be a concurrent.futures.Executor, got {type(executor).__name__}"
        )
    threads = check_threads("threads", opts.threads)
    dims, coords = normalize_grid(grid, params)
    points = grid_points(dims, coords)
    items = grid_params(params, points, stochastic=model == "moments")
    measure = make_measure(model, quantity, component, {p.mode_count for p in items})
    r, a = tolerances(model, opts.rtol, opts.atol)
    if threads is None and executor is not None:
        # The executor provides the parallelism. A dedicated pool also keeps the batch API
        # working in fork()ed workers (ProcessPoolExecutor's default on Linux): there the
        # global rayon pool inherited from a parent that used it deadlocks.
        threads = 1
    solver = Solver(measure, check_times(items, opts.t_eval_s), float(step), r, a, threads)
    n = len(items)
    chunk_size = opts.chunk_size
    if chunk_size is None:
        size = (
            DEFAULT_CHUNK_SIZE
            if executor is None
            else min(DEFAULT_CHUNK_SIZE, max(1, math.ceil(n / DEFAULT_CHUNK_SIZE)))
        )
    elif isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ValueError(f"invalid `chunk_size` = {short(chunk_size)}: must be an int ≥ 1")
    else:
        size = chunk_size
    check_chunk_output(solver, items, min(size, n), opts.t_eval_s is not None)
    stop = opts.on_failure == "raise"
    chunks = [Chunk(tuple(items[k : k + size]), solver, stop) for k in range(0, n, size)]
    progress = opts.progress
    show = stderr_is_terminal() and len(chunks) > 3 if progress is None else progress
    bar = ProgressBar(show, n, "cablers sweep")
    try:
        results = run_chunks(chunks, executor, bar)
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
        raise IntegrationError(
            f"grid point {describe_point(points[i])}: {msg}",
            time_s=t,
            failures=tuple(failures),
        )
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
            f"uniform, step {step:g} s"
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
