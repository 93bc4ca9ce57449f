"""Monte Carlo simulation of the nonlinear SDE (internal; the public name is
:func:`cablers.monte_carlo`, docs/model §8)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers._api.common import moment_row as _moment_row
from cablers._api.common import raise_on_failure as _raise_on_failure
from cablers._api.common import run_fields as _run_fields
from cablers._api.common import threads_arg as _threads
from cablers._api.common import tidy_errors as _tidy_errors
from cablers._checks import check_output as _check_output
from cablers._checks import check_params as _check_params
from cablers._checks import integer as _int
from cablers._checks import real as _real
from cablers._checks import times as _times
from cablers.limits import MAX_PATHS, fmt
from cablers.params import Params
from cablers.results import FloatArray, MonteCarloResult, ReadOnlyMapping

if TYPE_CHECKING:
    from cablers._core import _MonteCarloRaw

__all__ = ["monte_carlo"]


@_tidy_errors
def monte_carlo(
    params: Params,
    n_paths: int,
    seed: int,
    t_eval_s: ArrayLike | None = None,
    step_s: float = 5e-3,
    *,
    threads: int | None = None,
    crossings: Mapping[str, Any] | None = None,
    store_crossing_paths: bool = False,
) -> MonteCarloResult:
    """Monte Carlo simulation of the nonlinear SDE (docs/model §8; §9.6 for N > 1).

    The filter (v₀, v̇₀, X) is sampled exactly on the half-step grid (matrix exponential and Van
    Loan covariance); the mechanical states are advanced by classical RK4 with step ``step_s``.
    Paths run in parallel in Rust with the GIL released; each path has its own random stream and
    the statistics are merged in a fixed order, so a given ``seed`` gives bitwise the same result
    for any ``threads``. Ctrl-C is checked every 50 ms.

    Parameters
    ----------
    params : Params
        The model parameters (as for :func:`solve_moments`).
    n_paths : int
        Number of sample paths, ≥ 2.
    seed : int
        Seed of the random streams, 0 ≤ seed < 2⁶⁴.
    t_eval_s : array_like of float, optional
        Output times [s], sorted, multiples of ``step_s`` in [0, ``duration_s``]; ``None``
        (default): every 0.1 s (the nearest multiple of ``step_s``).
    step_s : float, default 5e-3
        RK4 step h [s], in (0, ``duration_s``].
    threads : int, optional
        Number of worker threads, ≥ 1; ``None`` (default): all cores.
    crossings : mapping, optional
        Responses whose level crossings and first passages are counted on every step of every
        path, in Rust (docs/model §13): ``{key: levels_m}`` with ``key`` one of
        :func:`cablers.responses` and levels b ≥ 0 in its unit, or ``{key: {"levels_m": …,
        "response": …, "depth_m": …, "two_sided": …}}`` (``response`` defaults to ``key``;
        ``depth_m`` [m] is the depth for ``"rope"``, 0 < x ≤ L(t) over the run; ``two_sided``,
        default ``True``, counts |y| > b as :func:`cablers.exceedance` does). E.g.
        ``{"tmd_stroke": [0.3, 0.5], "rope_50": {"response": "rope", "depth_m": 50.0,
        "levels_m": [0.1]}}``. Memory: the rows h(t_k) and, per path and level, a count and a
        first-passage time.
    store_crossing_paths : bool, default False
        Also keep each counted response at the output times, per path
        (``CrossingCounts.paths``, n_paths × n values each; for checks on small runs).

    Returns
    -------
    MonteCarloResult
        ``t_s`` (n,) [s], the sample ``mean`` (n, d), ``cov`` (n, d, d, divisor n_paths − 1),
        ``mean_stderr`` (n, d) and ``std`` (n, d) in the units of the state, ``n_paths`` and
        ``labels``; ``crossings`` maps each key of ``crossings`` to its
        :class:`cablers.CrossingCounts`.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or an argument has the wrong type.
    ValueError
        An argument is out of range (e.g. a time that is not a multiple of ``step_s``, too many
        steps), or π S₀ ≤ ζ_f Ω₀³ A₀².
    IntegrationError
        A path became non-finite (the step is too large for the dynamics); ``.partial`` holds
        the statistics of the paths completed before it (or ``None``).
    KeyboardInterrupt
        Ctrl-C during the run.
    """
    _check_params(params)
    n = _int("n_paths", n_paths, 2, MAX_PATHS, "cablers.limits.MAX_PATHS")
    s = _int("seed", seed, 0)
    if s >= 2**64:
        raise ValueError(f"invalid `seed` = {fmt(s)}: must be < 2**64")
    h = _real("step_s", step_s)
    if not (math.isfinite(h) and 0.0 < h <= params.duration_s):
        raise ValueError(
            f"invalid `step_s` = {fmt(h)}: must be finite and in "
            f"(0, duration_s = {fmt(params.duration_s)}]"
        )
    n_steps = params.duration_s / h
    if n_steps > _core.MC_MAX_STEPS:
        raise ValueError(
            f"invalid `step_s` = {fmt(h)}: gives {n_steps:.3g} steps over duration_s; at most "
            f"{_core.MC_MAX_STEPS} are allowed"
        )
    if t_eval_s is None:
        stride = max(1, round(min(0.1 / h, n_steps)))
        count = math.floor(n_steps / stride + 1e-9)
        times = np.arange(count + 1, dtype=np.float64) * (stride * h)
    else:
        checked = _times(params, t_eval_s, _moment_row(params))
        assert checked is not None
        times = checked
    # Repeated output times are reported once by the core and copied here, as the other
    # solvers report them.
    unique, where = np.unique(times, return_inverse=True)
    if unique.size > _core.MC_MAX_OUTPUTS:
        raise ValueError(
            f"invalid `t_eval_s`: {unique.size} distinct output times; Monte Carlo reports at "
            f"most {_core.MC_MAX_OUTPUTS}"
        )
    _check_output(times, _moment_row(params))
    requests: list[Any] = []
    specs: list[tuple[FloatArray, FloatArray, bool]] = []
    depths: list[float | None] = []
    if not isinstance(store_crossing_paths, bool | np.bool_):
        raise TypeError(
            f"store_crossing_paths must be a bool, got {type(store_crossing_paths).__name__}"
        )
    if crossings is not None:
        from cablers.exceedance import montecarlo as mc_counts

        requests = mc_counts.crossing_requests(params, crossings)
        n_steps_run = round(float(unique[-1]) / h)
        all_rows, depths = mc_counts.crossing_rows(params, requests, n_steps_run, h)
        for req, rows in zip(requests, all_rows, strict=True):
            specs.append((rows, req.levels_m, req.two_sided))
    raw = _core.monte_carlo(
        params, n, s, unique, h, _threads(threads), specs, bool(store_crossing_paths)
    )
    if unique.size != times.size and raw["n_paths"] > 0:
        repeated = {key: raw[key][where] for key in ("t_s", "mean", "cov", "mean_stderr")}
        raw = cast("_MonteCarloRaw", {**raw, **repeated})
    result = None
    if raw["n_paths"] > 0:
        counted: dict[str, Any] = {}
        if requests:
            from cablers.exceedance import montecarlo as mc_counts

            for req, depth, tally in zip(requests, depths, raw["crossings"], strict=True):
                counted[req.key] = mc_counts.crossing_counts(req, depth, tally, times, where)
        cov = raw["cov"]
        std = np.sqrt(np.clip(np.diagonal(cov, axis1=1, axis2=2), 0.0, None))
        result = MonteCarloResult(
            t_s=raw["t_s"],
            mean=raw["mean"],
            cov=cov,
            mean_stderr=raw["mean_stderr"],
            std=std,
            n_paths=int(raw["n_paths"]),
            crossings=ReadOnlyMapping(counted),
            **_run_fields(raw, params),
        )
    _raise_on_failure(raw, result)
    assert result is not None
    return result
