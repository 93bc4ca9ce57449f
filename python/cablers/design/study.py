"""Study files: the ``[sweep]`` and ``[optimize]`` tables read by ``cablers sweep`` and
``cablers optimize``, through the same TOML reader as run files (:mod:`cablers.files`)."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from numpy.typing import NDArray

from cablers.api import DEFAULT_DETERMINISTIC_RTOL
from cablers.design.execution import DEFAULT_CHUNK_SIZE, Solver, check_chunk_output
from cablers.design.grids import (
    check_field,
    check_grid_size,
    grid_entry,
    grid_params,
    grid_points,
    is_number,
    to_float,
)
from cablers.design.measures import DEFAULT_OUTPUT_STEP_S, Method, make_measure
from cablers.design.optimize import optimize_setup
from cablers.design.sweep import SweepOptions
from cablers.files.params import load_models, load_params
from cablers.files.toml import ConfigError, TomlFile, parse_toml, read_text
from cablers.limits import check_atol, check_rtol, check_threads, fmt, short
from cablers.params import MODEL_FIELDS, Params

__all__ = ["OptimizeStudy", "SweepStudy", "load_study"]


@dataclass(frozen=True)
class SweepStudy:
    """A loaded ``[sweep]`` study file."""

    params: Params
    grid: dict[str, NDArray[Any]]
    quantity: str | None
    component: str
    options: SweepOptions
    path: str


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
    name = str(path)
    text = read_text(path, "study file")
    data = parse_toml(text, name)
    ctx = TomlFile(text, name)
    known_tables = ("params", *MODEL_FIELDS, "sweep", "optimize")
    for key, value in data.items():
        if key in known_tables:
            if not isinstance(value, dict):
                raise ctx.error(key, None, f"`{key}` must be a table [{key}]")
        elif isinstance(value, dict):
            raise ctx.error(
                key, None, f"unknown table [{key}] (expected [params], [sweep] or [optimize])"
            )
        else:
            raise ctx.unknown("", key, known_tables)
    params = load_params(ctx, data.get("params", {}), load_models(ctx, data))
    if kind == "sweep":
        return _load_sweep(ctx, params, data, name)
    return _load_optimize(ctx, params, data, name)


def _opt_real(
    ctx: TomlFile,
    table: str,
    data: Mapping[str, Any],
    key: str,
    default: float | None,
) -> float | None:
    if key not in data:
        return default
    v = data[key]
    if not is_number(v):
        raise ctx.error(table, key, f"invalid `{key}` = {fmt(v)}: must be a number finite and > 0")
    try:
        x = float(v)
    except OverflowError:
        x = math.inf
    if not (math.isfinite(x) and x > 0):
        raise ctx.error(table, key, f"invalid `{key}` = {fmt(v)}: must be a number finite and > 0")
    return x


def _opt_checked(
    ctx: TomlFile,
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
    ok = (isinstance(v, int) and not isinstance(v, bool)) if integer else is_number(v)
    if not ok:
        kind = "an integer" if integer else "a number"
        raise ctx.error(table, key, f"invalid `{key}` = {fmt(v)}: must be {kind}")
    try:
        return check(key, v)
    except (ValueError, TypeError) as exc:
        raise ctx.error(table, key, str(exc)) from None


def _opt_int(
    ctx: TomlFile,
    table: str,
    data: Mapping[str, Any],
    key: str,
    default: int | None,
) -> int | None:
    if key not in data:
        return default
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ctx.error(table, key, f"invalid `{key}` = {fmt(v)}: must be an integer ≥ 1")
    return int(v)


def _load_sweep(
    ctx: TomlFile,
    params: Params,
    data: Mapping[str, Any],
    path: str,
) -> SweepStudy:
    if "sweep" not in data:
        raise ConfigError("no [sweep] table", path=path, line=None, key="sweep")
    table = data["sweep"]
    ctx.check_keys("sweep", table, _SWEEP_KEYS)
    if "grid" not in table:
        raise ctx.error(
            "sweep", None, "[sweep] needs `grid = { field = [start, stop, count], ... }`"
        )
    raw = table["grid"]
    if not isinstance(raw, dict) or not raw:
        raise ctx.error(
            "sweep", "grid", "`grid` must be a non-empty table {field = [start, stop, count]}"
        )
    grid: dict[str, NDArray[Any]] = {}
    for field_name, spec in raw.items():
        key = f"grid.{field_name}"
        try:
            integer = check_field(params, field_name, "[sweep] grid")
            grid[field_name] = grid_entry(field_name, spec, integer)
        except (ValueError, TypeError) as exc:
            raise ConfigError(
                str(exc),
                path=path,
                line=ctx.nearest_line("sweep", "grid", field_name),
                key=f"sweep.{key}",
            ) from None
    model = table.get("model", "moments")
    quantity = table.get("quantity")
    component = table.get("component", "q")
    for key, value in (("model", model), ("quantity", quantity), ("component", component)):
        if value is not None and not isinstance(value, str):
            raise ctx.error("sweep", key, f"`{key}` must be a string, got {short(value)}")
    try:
        make_measure(
            model, quantity, component, () if "mode_count" in grid else [params.mode_count]
        )
    except ValueError as exc:
        bad = next((k for k in ("model", "quantity", "component") if f"`{k}`" in str(exc)), None)
        raise ctx.error("sweep", bad, str(exc)) from None
    try:
        check_grid_size({k: v.size for k, v in grid.items()})
        points = grid_points(tuple(grid), grid)
        items = grid_params(params, points, stochastic=model == "moments")
        measure = make_measure(model, quantity, component, {p.mode_count for p in items})
    except ValueError as exc:
        raise ctx.error("sweep", "grid", str(exc)) from None
    step = _opt_real(ctx, "sweep", table, "output_step_s", DEFAULT_OUTPUT_STEP_S)
    assert step is not None
    options = SweepOptions(
        model=model,
        output_step_s=step,
        rtol=_opt_checked(ctx, "sweep", table, "rtol", check_rtol),
        atol=_opt_checked(ctx, "sweep", table, "atol", check_atol),
        threads=_opt_checked(ctx, "sweep", table, "threads", check_threads, integer=True),
        chunk_size=_opt_int(ctx, "sweep", table, "chunk_size", None),
    )
    study = SweepStudy(
        params=params,
        grid=grid,
        quantity=quantity,
        component=component,
        options=options,
        path=path,
    )
    try:
        solver = Solver(measure, None, step, DEFAULT_DETERMINISTIC_RTOL, None, None)
        size = options.chunk_size if options.chunk_size is not None else DEFAULT_CHUNK_SIZE
        check_chunk_output(solver, items, min(size, len(items)), False)
    except ValueError as exc:
        bad = "chunk_size" if "chunk_size" in table and "output_step_s" not in table else None
        raise ctx.error("sweep", bad or "output_step_s", str(exc)) from None
    return study


def _load_optimize(
    ctx: TomlFile,
    params: Params,
    data: Mapping[str, Any],
    path: str,
) -> OptimizeStudy:
    table = data.get("optimize", {})
    ctx.check_keys("optimize", table, _OPTIMIZE_KEYS)
    obj = table.get("objective", ["peak_std", "q"])
    if isinstance(obj, str):
        objective = (obj, table.get("component", "q"))
    elif isinstance(obj, list) and len(obj) == 2 and all(isinstance(s, str) for s in obj):
        if "component" in table:
            raise ctx.error(
                "optimize", "component", "give the component in `objective` or here, not both"
            )
        objective = (obj[0], obj[1])
    else:
        raise ctx.error(
            "optimize",
            "objective",
            f'`objective` must be "quantity" or [quantity, component], got {short(obj)}',
        )
    if not isinstance(objective[1], str):
        raise ctx.error(
            "optimize", "component", f"`component` must be a string, got {short(objective[1])}"
        )
    bounds: dict[str, tuple[float, float]] | None = None
    if "bounds" in table:
        raw = table["bounds"]
        if not isinstance(raw, dict):
            raise ctx.error(
                "optimize", "bounds", "`bounds` must be a table { field = [low, high] }"
            )
        bounds = {}
        for k, v in raw.items():
            if not (isinstance(v, list) and len(v) == 2 and all(is_number(x) for x in v)):
                raise ctx.error(
                    "optimize", "bounds", f"`bounds.{k}` must be [low, high], got {short(v)}"
                )
            bounds[k] = (to_float(v[0]), to_float(v[1]))
    optimize_mass = table.get("optimize_mass", False)
    if not isinstance(optimize_mass, bool):
        raise ctx.error("optimize", "optimize_mass", "`optimize_mass` must be true or false")
    starts: tuple[tuple[float, ...], ...] | None = None
    if "starts" in table:
        raw = table["starts"]
        if not (
            isinstance(raw, list)
            and raw
            and all(isinstance(s, list) and all(is_number(x) for x in s) for s in raw)
        ):
            raise ctx.error(
                "optimize", "starts", "`starts` must be an array of [k_d, c_d(, m_d)] arrays"
            )
        starts = tuple(tuple(to_float(x) for x in s) for s in raw)
    method = table.get("method", "Nelder-Mead")
    if not isinstance(method, str):
        raise ctx.error("optimize", "method", f"`method` must be a string, got {short(method)}")
    budget = _opt_real(ctx, "optimize", table, "mass_budget_kg", None)
    n_starts = _opt_int(ctx, "optimize", table, "n_starts", 3)
    length = _opt_real(ctx, "optimize", table, "classic_length_m", 161.0)
    ratio = _opt_real(ctx, "optimize", table, "classic_mass_ratio", 0.05)
    step = _opt_real(ctx, "optimize", table, "output_step_s", DEFAULT_OUTPUT_STEP_S)
    max_ev = _opt_int(ctx, "optimize", table, "max_evaluations", 300)
    assert n_starts is not None and length is not None and ratio is not None
    assert step is not None and max_ev is not None
    try:
        optimize_setup(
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
        raise ctx.error("optimize", bad, msg) from None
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
        threads=_opt_checked(ctx, "optimize", table, "threads", check_threads, integer=True),
        max_evaluations=max_ev,
        path=path,
    )
