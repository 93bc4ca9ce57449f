"""The ``crossings=`` option of :func:`cablers.monte_carlo`: which responses to count, their
rows on the Monte Carlo step grid for the Rust core, and the :class:`CrossingCounts` built from
what it counted (docs/model §13).

The core counts on every RK4 step t_k = k h of every path, on the SIMD lanes, with the rule of
:meth:`CrossingCounts.from_paths`; y = h(t_k)ᵀ [mechanical states, v₀] with v₀ the sway filter's
output (so any filter works), the rows h those of :func:`linear_response` on the step grid
(computed in the core, rust/src/responses.rs, the mode roots once per step for all the
responses: a few ms for the 16 001 steps of the paper's trip).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cablers import _core
from cablers.exceedance._common import _check_levels
from cablers.exceedance.counts import CrossingCounts, _clopper_pearson
from cablers.exceedance.responses import _check_depth, _check_response, _kinematics
from cablers.params import Params
from cablers.results import FloatArray

#: The keys a mapping value of ``crossings`` may hold.
CROSSING_OPTIONS: tuple[str, ...] = ("levels_m", "response", "depth_m", "two_sided")


@dataclass(frozen=True)
class CrossingRequest:
    """One entry of ``crossings``: the result key, the response, its levels and rule."""

    key: str
    response: str
    levels_m: FloatArray
    depth_m: float | None
    two_sided: bool


def _prefixed(key: str, exc: ValueError) -> ValueError:
    return ValueError(f"crossings[{key!r}]: {exc}")


def crossing_requests(params: Params, crossings: Any) -> list[CrossingRequest]:
    """Checks ``crossings`` = {key: levels or {"levels_m": …, "response": …, "depth_m": …,
    "two_sided": …}} (the response defaults to the key, two_sided to True)."""
    if not isinstance(crossings, Mapping):
        raise TypeError(
            "crossings must be a mapping {response: levels_m or options}, got "
            f"{type(crossings).__name__}"
        )
    out: list[CrossingRequest] = []
    for key, value in crossings.items():
        if not isinstance(key, str):
            raise TypeError(f"crossings keys must be str, got {type(key).__name__}")
        if isinstance(value, Mapping):
            unknown = sorted(set(map(str, value)) - set(CROSSING_OPTIONS))
            if unknown:
                raise ValueError(
                    f"crossings[{key!r}]: unknown option {unknown[0]!r}; the options are "
                    f"{', '.join(CROSSING_OPTIONS)}"
                )
            if "levels_m" not in value:
                raise ValueError(f"crossings[{key!r}]: needs `levels_m`")
            levels_raw = value["levels_m"]
            response = value.get("response", key)
            depth = value.get("depth_m")
            two_sided = value.get("two_sided", True)
        elif isinstance(value, str | bytes) or not isinstance(
            value, Sequence | np.ndarray | float | int
        ):
            raise TypeError(
                f"crossings[{key!r}] must be levels [m] or a mapping of options, got "
                f"{type(value).__name__}"
            )
        else:
            levels_raw, response, depth, two_sided = value, key, None, True
        if not isinstance(two_sided, bool | np.bool_):
            raise TypeError(
                f"crossings[{key!r}].two_sided must be a bool, got {type(two_sided).__name__}"
            )
        try:
            name = _check_response(params, response)
            levels = _check_levels(levels_raw)
        except ValueError as exc:
            raise _prefixed(key, exc) from None
        out.append(CrossingRequest(key, name, levels, depth, bool(two_sided)))
    return out


def crossing_rows(
    params: Params, requests: Sequence[CrossingRequest], n_steps: int, step_s: float
) -> tuple[list[FloatArray], list[float | None]]:
    """The rows h(t_k) of every request over [mechanical states, v₀] at the steps
    k = 0..n_steps, (n_steps + 1, 2N + 5) each (the h of :func:`linear_response` there,
    computed in the core with the mode roots solved once per step for all the requests), and
    the checked depths."""
    t = np.arange(n_steps + 1, dtype=np.float64) * step_s
    length: FloatArray | None = None
    depths: list[float | None] = []
    for req in requests:
        if req.depth_m is not None or req.response == "rope":
            if length is None:
                length, _ = _kinematics(params, t)
            try:
                depths.append(_check_depth(req.response, req.depth_m, t, length))
            except ValueError as exc:
                raise _prefixed(req.key, exc) from None
        else:
            depths.append(None)
    rows = _core.crossing_rows(
        params,
        [(req.response, d) for req, d in zip(requests, depths, strict=True)],
        n_steps,
        step_s,
    )
    return rows, depths


def crossing_counts(
    request: CrossingRequest,
    depth_m: float | None,
    raw: Mapping[str, Any],
    t_s: FloatArray,
    where: Any,
    confidence: float = 0.95,
) -> CrossingCounts:
    """:class:`CrossingCounts` from the core's tally of one response (``where`` maps the
    reported output times onto the requested ones, repeated times included)."""
    counts = np.asarray(raw["counts"], dtype=np.float64)
    n = counts.shape[0]
    first = np.asarray(raw["first_passage_s"], dtype=np.float64)
    first = np.where(np.isinf(first), np.nan, first)
    hits = np.sum(np.isfinite(first), axis=0).astype(np.float64)
    cumulative = np.asarray(raw["cumulative"], dtype=np.float64)[where] / n
    paths = raw.get("paths")
    return CrossingCounts(
        response=request.response,
        depth_m=depth_m,
        two_sided=request.two_sided,
        levels_m=request.levels_m,
        n_paths=n,
        mean_count=counts.mean(axis=0),
        mean_count_stderr=counts.std(axis=0, ddof=1) / math.sqrt(n),
        first_passage_probability=hits / n,
        first_passage_ci=_clopper_pearson(hits, n, confidence),
        first_passage_times_s=first,
        confidence=confidence,
        t_s=np.array(t_s, dtype=np.float64),
        mean_cumulative_count=cumulative,
        paths=None if paths is None else np.asarray(paths, dtype=np.float64)[:, where],
    )
