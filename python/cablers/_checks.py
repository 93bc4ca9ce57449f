"""Argument checks shared by the public functions (internal): each raises ``TypeError`` for a
wrong type and ``ValueError`` naming the argument, its value and the rule."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablers._pieces import real_array
from cablers.limits import MAX_OUTPUT_VALUES, as_real, check_output_size, fmt
from cablers.params import Params
from cablers.results import FloatArray

__all__ = ["check_output", "check_params", "float_array", "integer", "real", "times"]

#: A real number argument: ``float(value)``; ``TypeError`` for another type, ``ValueError`` for an
#: int beyond the float range.
real = as_real


def check_params(params: Any) -> Params:
    if not isinstance(params, Params):
        raise TypeError(f"params must be a cablers.Params, got {type(params).__name__}")
    return params


def integer(name: str, value: Any, minimum: int, maximum: int | None = None, cap: str = "") -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    n = int(value)
    if n < minimum:
        raise ValueError(f"invalid `{name}` = {fmt(n)}: must be ≥ {minimum}")
    if maximum is not None and n > maximum:
        raise ValueError(f"invalid `{name}` = {fmt(n)}: must be ≤ {maximum:.3g} ({cap})")
    return n


def float_array(name: str, value: ArrayLike, ndim: int) -> FloatArray:
    raw = real_array(name, value)
    if raw.size > MAX_OUTPUT_VALUES:  # its float64 copy alone would pass the cap
        raise ValueError(
            f"invalid `{name}` with {raw.size:.3g} entries: an array argument holds at most "
            f"{MAX_OUTPUT_VALUES:.3g} values (cablers.limits.MAX_OUTPUT_VALUES)"
        )
    arr = raw.astype(np.float64, copy=False)
    if arr.ndim != ndim:
        raise ValueError(f"invalid `{name}` with shape {arr.shape}: must be {ndim}-dimensional")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"invalid `{name}`: all entries must be finite")
    return np.ascontiguousarray(arr)


def times(
    params: Params, t_eval_s: ArrayLike | None, row: int | None = None, n_configs: int = 1
) -> FloatArray | None:
    """The checked output times; with ``row`` (values per output time), the size of the
    output too, before the times are copied (a huge broadcast array costs nothing until then)."""
    if t_eval_s is None:
        return None
    if row is not None and isinstance(t_eval_s, np.ndarray):
        check_output(t_eval_s, row, n_configs)
    t = float_array("t_eval_s", t_eval_s, 1)
    if row is not None:
        check_output(t, row, n_configs)
    if t.size and (t[0] < 0.0 or t[-1] > params.duration_s):
        bad = t[0] if t[0] < 0.0 else t[-1]
        raise ValueError(
            f"invalid `t_eval_s` entry {fmt(bad)}: every time must lie in "
            f"[0, duration_s = {fmt(params.duration_s)}]"
        )
    if np.any(np.diff(t) < 0):
        raise ValueError("invalid `t_eval_s`: must be sorted ascending")
    return t


def check_output(t: Any, row: int, n_configs: int = 1) -> None:
    """The size check of a solve's output at the times ``t`` (an array; ``None``: every
    accepted step, not known in advance, bounded by ``max_steps``)."""
    if t is None:
        return
    size = int(t.size)
    if n_configs == 1:
        what = f"`t_eval_s`: {size} output times × {row} values"
    else:
        what = (
            f"output of {n_configs} configurations (`params_list`) × {size} output times "
            f"(`t_eval_s`) × {row} values"
        )
    check_output_size(what, float(size) * row * n_configs)
