"""The grids of design studies: the values of each swept field (a :class:`~cablers.Params`
field, or a field of its travel or sway model as ``"sway_filter.ground_damping_ratio"``), the
grid points in C order, and one :class:`~cablers.Params` per point."""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cablers.api import filter_alpha
from cablers.design.measures import FIELDS, unknown_field
from cablers.limits import MAX_SWEEP_POINTS, fmt, short
from cablers.params import INT_FIELDS, MODEL_FIELDS, Params


def model_of(params: Params, model: str) -> Any:
    """The model object a nested grid field ``model.field`` changes: the travel profile, the
    deterministic sway or the stochastic sway of ``params`` (the ones derived from the scalar
    fields when the model field is ``None``)."""
    if model == "travel":
        return params.travel_profile
    if model == "sway":
        return params.deterministic_sway
    return params.stochastic_sway


def _number_fields(obj: Any) -> dict[str, bool]:
    """The fields of a model holding a real number: name → whether it is an integer."""
    out: dict[str, bool] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, int | float) and not isinstance(value, bool):
            out[f.name] = isinstance(value, int)
    return out


def check_field(params: Params, name: str, what: str = "grid") -> bool:
    """Check a grid field name: a field of :class:`~cablers.Params`, or ``model.field`` with
    ``model`` one of ``travel``, ``sway``, ``sway_filter`` and ``field`` a number field of that
    model of ``params``. Returns whether the field holds integers; ``ValueError`` otherwise."""
    if "." not in name:
        if name not in FIELDS:
            raise unknown_field(name, what)
        return name in INT_FIELDS
    model, _, attr = name.partition(".")
    if model not in MODEL_FIELDS:
        raise ValueError(
            f"unknown model `{model}` of the field `{name}` in {what}: a field of a model is "
            f"written {', '.join(m + '.<field>' for m in MODEL_FIELDS)}"
        )
    obj = model_of(params, model)
    numbers = _number_fields(obj)
    if attr not in numbers:
        hint = difflib.get_close_matches(attr, list(numbers), n=1)
        raise ValueError(
            f"unknown field `{attr}` of `{model}` ({type(obj).__name__}) in {what}"
            + (f" (did you mean `{hint[0]}`?)" if hint else "")
            + f": its number fields are {', '.join(numbers) or 'none'}"
        )
    return numbers[attr]


def field_values(name: str, values: Any, integer: bool | None = None) -> NDArray[Any]:
    """Validate and convert the values of one grid field (``integer``: whether the field holds
    integers; default: whether it is an integer field of :class:`~cablers.Params`)."""
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"invalid grid values for `{name}`: {exc}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(
            f"invalid grid values for `{name}`: must be a non-empty 1-D sequence, got shape "
            f"{arr.shape}"
        )
    check_grid_size({name: arr.size})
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
    if name in INT_FIELDS if integer is None else integer:
        if np.any(arr != np.round(arr)):
            raise ValueError(f"invalid grid values for `{name}`: must be integers")
        if np.any(np.abs(arr) > 2**53):
            raise ValueError(f"invalid grid values for `{name}`: must be integers below 2**53")
        return arr.astype(np.int64)
    return arr.astype(np.float64)


def check_grid_size(sizes: Mapping[str, int]) -> None:
    total = math.prod(sizes.values())
    if total > MAX_SWEEP_POINTS:
        shape = " × ".join(f"{fmt(n)} ({k})" for k, n in sizes.items())
        raise ValueError(
            f"invalid `grid` of {shape} = {total:.3g} points: a sweep has at most "
            f"{MAX_SWEEP_POINTS:.3g} (cablers.limits.MAX_SWEEP_POINTS)"
        )


def normalize_grid(grid: Any, params: Params) -> tuple[tuple[str, ...], dict[str, NDArray[Any]]]:
    """The checked grid of :func:`~cablers.sweep` over ``params``: (dims, values of each)."""
    if not isinstance(grid, Mapping) or not grid:
        raise ValueError("`grid` must be a non-empty dict {Params field name: 1-D values}")
    dims: list[str] = []
    coords: dict[str, NDArray[Any]] = {}
    for name, values in grid.items():
        if not isinstance(name, str):
            raise TypeError(f"grid keys must be Params field names (str), got {name!r}")
        integer = check_field(params, name)
        dims.append(name)
        coords[name] = field_values(name, values, integer)
    check_grid_size({d: coords[d].size for d in dims})
    return tuple(dims), coords


def describe_point(point: Mapping[str, Any]) -> str:
    return ", ".join(
        f"{k} = {v:g}" if isinstance(v, int | float) else f"{k} = {short(v)}"
        for k, v in point.items()
    )


def grid_points(dims: tuple[str, ...], coords: Mapping[str, NDArray[Any]]) -> list[dict[str, Any]]:
    """The grid points in C order (last dimension fastest), as dicts of Python values."""
    axes = [coords[d].tolist() for d in dims]
    return [dict(zip(dims, combo, strict=True)) for combo in itertools.product(*axes)]


def apply_point(base: Params, point: Mapping[str, Any]) -> Params:
    """``base`` with the values of one grid point: Params fields replaced, and each model with
    nested fields (``"sway_filter.ground_damping_ratio"``) rebuilt with ``dataclasses.replace``
    from the model of ``base`` with the point's Params fields."""
    top = {k: v for k, v in point.items() if "." not in k}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in point.items():
        if "." in key:
            model, _, attr = key.partition(".")
            nested.setdefault(model, {})[attr] = value
    p = base.replace(**top)
    if not nested:
        return p
    models = {m: dataclasses.replace(model_of(p, m), **changes) for m, changes in nested.items()}
    return p.replace(**models)


def grid_params(base: Params, points: list[dict[str, Any]], *, stochastic: bool) -> list[Params]:
    out: list[Params] = []
    checked: set[tuple[float, ...]] = set()
    for point in points:
        try:
            p = apply_point(base, point)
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
            raise ValueError(f"grid point {describe_point(point)}: {exc}") from None
        out.append(p)
    return out


def is_number(v: Any) -> bool:
    """Whether ``v`` is an int or a float (not a bool)."""
    return isinstance(v, int | float) and not isinstance(v, bool)


def to_float(v: Any) -> float:
    """``float(v)``, with an integer beyond the float range as ±inf (rejected as not finite)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def grid_entry(name: str, spec: Any, integer: bool | None = None) -> NDArray[Any]:
    """The values of a study file's grid entry ``name``: ``[start, stop, count]``,
    ``{start, stop, count, log}`` or ``{values = [...]}`` (``integer`` as for
    :func:`field_values`)."""
    if isinstance(spec, list):
        if len(spec) != 3 or not all(is_number(v) for v in spec):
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
        return field_values(name, spec["values"], integer)
    extra = set(spec) - {"start", "stop", "count", "log"}
    if extra or not {"start", "stop", "count"} <= set(spec):
        raise ValueError(
            f"`{name}` must have start, stop, count (and optionally log), got keys {sorted(spec)}"
        )
    start, stop, count, log = spec["start"], spec["stop"], spec["count"], spec.get("log", False)
    if not (is_number(start) and is_number(stop)):
        raise ValueError(f"`{name}`: start and stop must be numbers")
    try:
        start, stop = float(start), float(stop)
    except OverflowError:
        raise ValueError(f"`{name}`: start and stop must be finite") from None
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ValueError(f"`{name}`: count must be an integer ≥ 1, got {fmt(count)}")
    check_grid_size({name: count})
    if not isinstance(log, bool):
        raise TypeError(f"`{name}`: log must be true or false")
    if log and not (start > 0 and stop > 0):
        raise ValueError(f"`{name}`: a log grid needs start, stop > 0")
    values = np.geomspace(start, stop, count) if log else np.linspace(start, stop, count)
    return field_values(name, values, integer)
