"""The solvers of cablers (internal; the public names are :mod:`cablers.api`'s): the
deterministic solve (docs/model §4, §5), the moment equations (§7, §9.6) and their batches,
solved in parallel in Rust."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers._api.common import (
    DEFAULT_DETERMINISTIC_ATOL,
    DEFAULT_DETERMINISTIC_RTOL,
    DEFAULT_MOMENT_RTOL,
)
from cablers._api.common import atol_arg as _atol
from cablers._api.common import deterministic_row as _deterministic_row
from cablers._api.common import moment_row as _moment_row
from cablers._api.common import raise_on_failure as _raise_on_failure
from cablers._api.common import rtol_arg as _rtol
from cablers._api.common import run_fields as _run_fields
from cablers._api.common import solver_stats as _stats
from cablers._api.common import step_limits as _step_limits
from cablers._api.common import threads_arg as _threads
from cablers._api.common import tidy_errors as _tidy_errors
from cablers._checks import check_output as _check_output
from cablers._checks import check_params as _check_params
from cablers._checks import float_array as _float_array
from cablers._checks import times as _times
from cablers._method import resolve_method
from cablers.errors import IntegrationError
from cablers.limits import MAX_BATCH_SIZE
from cablers.params import Params
from cablers.results import (
    DeterministicSolution,
    FloatArray,
    MomentSolution,
)

if TYPE_CHECKING:
    from cablers._core import _DeterministicRaw, _Failure, _MomentsRaw

__all__ = [
    "solve_deterministic",
    "solve_deterministic_batch",
    "solve_moments",
    "solve_moments_batch",
]


@_tidy_errors
def solve_deterministic(
    params: Params,
    t_eval_s: ArrayLike | None = None,
    rtol: float = DEFAULT_DETERMINISTIC_RTOL,
    atol: float | ArrayLike = DEFAULT_DETERMINISTIC_ATOL,
    *,
    max_steps: int = 1_000_000,
    first_step: float | None = None,
    max_step: float = math.inf,
    method: str = "RK45",
) -> DeterministicSolution:
    """Deterministic nonlinear response to the sway v₀(t) (docs/model §4, §5, §12).

    The sway is ``params.sway`` (:class:`~cablers.Harmonic`, :class:`~cablers.Harmonics`,
    :class:`~cablers.Recorded`), by default A₀ sin(Ω₀t) of the scalar fields; the travel L(t) is
    ``params.travel`` (docs/model §11), by default L₀ + V t + a t²/2. Integrated from the zero
    state over [0, ``params.duration_s``] by the Rust Dormand–Prince 5(4) stepper (SciPy's
    ``RK45`` controller constants), landing exactly on every breakpoint of the travel and the
    record; the GIL is released and Ctrl-C works. ``params.formulation`` chooses the printed (§4)
    or the consistent (§5, §10) equations, ``params.mode_count`` the number of modes N (§9).

    Parameters
    ----------
    params : Params
        The model parameters.
    t_eval_s : array_like of float, optional
        Output times [s], sorted, in [0, ``duration_s``]; ``None`` (default) reports every
        accepted step.
    rtol : float, default 1e-8
        Relative tolerance [-].
    atol : float or array_like of float, default 1e-10
        Absolute tolerance, a scalar or one value per state component (2N + 4), in the units of
        the components.
    max_steps : int, default 1_000_000
        Limit on the number of step attempts, ≥ 1.
    first_step : float, optional
        Initial step [s]; ``None`` (default) chooses it automatically.
    max_step : float, default inf
        Largest step [s].
    method : {"RK45", "DOP853", "auto"}, default "RK45"
        The Runge–Kutta pair: Dormand–Prince 5(4), Hairer's 8th-order DOP853 (fewer steps at
        tight tolerances), or ``"auto"``: DOP853 when ``rtol`` ≤ 1e-6
        (``cablers._method.AUTO_DOP853_RTOL``), else RK45. ``stats.method`` says which ran.

    Returns
    -------
    DeterministicSolution
        ``t_s`` (n,) [s]; ``state`` (n, 2N + 4) = [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, u_M, u̇_M] in [-],
        [1/s], [m], [m/s], [m], [m/s] (for N = 1 [q, q̇, z_d, ż_d, u_M, u̇_M]); ``v0`` (n,) [m];
        ``length_m`` (n,) [m]; ``labels``; ``stats``.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or an argument has the wrong type.
    ValueError
        An argument is out of range (the message names it).
    IntegrationError
        The solve stopped early (step-size underflow, ``max_steps``, a non-finite state);
        ``.partial`` holds the solution up to ``.time_s``.
    KeyboardInterrupt
        Ctrl-C during the solve.
    """
    _check_params(params)
    t = _times(params, t_eval_s, _deterministic_row(params))
    raw = _core.solve_deterministic(
        params,
        t,
        _rtol(rtol),
        _atol(atol),
        *_step_limits(max_steps, first_step, max_step),
        method=resolve_method(method, _rtol(rtol)),
    )
    sol = _deterministic(raw, params)
    _raise_on_failure(raw, sol)
    return sol


@_tidy_errors
def solve_moments(
    params: Params,
    t_eval_s: ArrayLike | None = None,
    rtol: float = DEFAULT_MOMENT_RTOL,
    atol: float | ArrayLike | None = None,
    mean0: ArrayLike | None = None,
    cov0: ArrayLike | None = None,
    *,
    max_steps: int = 1_000_000,
    first_step: float | None = None,
    max_step: float = math.inf,
    method: str = "RK45",
) -> MomentSolution:
    """Mean and covariance of the response by equivalent (Gaussian) linearization (docs/model §7).

    Integrates μ̇ = E[c(Y)], Σ̇ = BΣ + ΣBᵀ + bbᵀ (the means and the distinct covariances, so Σ
    stays exactly symmetric) by the Rust Dormand–Prince 5(4) stepper, under the stochastic sway
    ``params.sway_filter`` (default the paper's filter of ζ_f and S₀, docs/model §6, §12) and
    along ``params.travel`` (landing on its breakpoints); ``mode_count`` N > 1 solves the
    N-mode system of §9.6. With an F-state filter the state has d = 2N + 4 + F components
    (2N + 7 for the paper's filter), the filter's own last. Σ is checked for positive
    semi-definiteness along the solve. The GIL is released and Ctrl-C works.

    Parameters
    ----------
    params : Params
        The model parameters; the paper's filter (no ``sway_filter``) must satisfy
        π S₀ > ζ_f Ω₀³ A₀² (eq. 14).
    t_eval_s : array_like of float, optional
        Output times [s], sorted, in [0, ``duration_s``]; ``None`` (default) reports every
        accepted step.
    rtol : float, default DEFAULT_MOMENT_RTOL
        Relative tolerance [-] (1e-8).
    atol : float or array_like of float, optional
        Absolute tolerance, a scalar or one value per unknown: the d = 2N + 7 means, then the upper
        triangle of Σ row by row (d(d + 3)/2 values, 54 for N = 1); ``None`` (default):
        :data:`DEFAULT_MOMENT_ATOL` (1e-13), which resolves covariances of order 1e-9 to about
        1e-4 relative, for one mode; for N > 1 it is scaled per mode as the modes' static
        response falls off, 1e-13·wᵢwⱼ on Σᵢⱼ with w = (λ₁/λ_r)³ on q_r and (λ₁/λ_r)² on q̇_r
        (docs/model §9.9), so the small variances of high modes are resolved too.
    mean0 : array_like of float, shape (d,), optional
        Initial mean; ``None`` (default): the mechanical state at rest and the filter's own
        initial mean (the paper's filter: v₀ = 0, v̇₀ = A₀Ω₀, X = 0, §7).
    cov0 : array_like of float, shape (d, d), optional
        Initial covariance; ``None`` (default): Σ(0) = 0.
    max_steps : int, default 1_000_000
        Limit on the number of step attempts, ≥ 1.
    first_step : float, optional
        Initial step [s]; ``None`` (default): automatic.
    max_step : float, default inf
        Largest step [s].
    method : {"RK45", "DOP853", "auto"}, default "RK45"
        The Runge–Kutta pair: Dormand–Prince 5(4), Hairer's 8th-order DOP853 (fewer steps at
        tight tolerances), or ``"auto"``: DOP853 when ``rtol`` ≤ 1e-6
        (``cablers._method.AUTO_DOP853_RTOL``), else RK45. ``stats.method`` says which ran.

    Returns
    -------
    MomentSolution
        ``t_s`` (n,) [s], ``mean`` (n, d), ``cov`` (n, d, d), ``std`` (n, d) in the units of the
        state (order and names in ``labels``: [q, q̇, z_d, ż_d, u_M, u̇_M, v₀, v̇₀, X] for N = 1),
        and ``stats``.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or an argument has the wrong type.
    ValueError
        An argument is out of range, or π S₀ ≤ ζ_f Ω₀³ A₀² (the message gives the smallest
        admissible S₀).
    IntegrationError
        The solve stopped early (step-size underflow, ``max_steps``, a non-finite state, or a
        covariance no longer positive semi-definite within :data:`PSD_TOLERANCE`); ``.partial``
        holds the solution up to ``.time_s``.
    KeyboardInterrupt
        Ctrl-C during the solve.
    """
    _check_params(params)
    t = _times(params, t_eval_s, _moment_row(params))
    raw = _core.solve_moments(
        params,
        t,
        _rtol(rtol),
        None if atol is None else _atol(atol),
        None if mean0 is None else _float_array("mean0", mean0, 1),
        None if cov0 is None else _float_array("cov0", cov0, 2),
        *_step_limits(max_steps, first_step, max_step),
        method=resolve_method(method, _rtol(rtol)),
    )
    sol = _moments(raw, params)
    _raise_on_failure(raw, sol)
    return sol


def _deterministic(raw: _DeterministicRaw, params: Params) -> DeterministicSolution:
    return DeterministicSolution(
        t_s=raw["t_s"],
        state=raw["state"],
        v0=raw["v0"],
        stats=_stats(raw["stats"]),
        **_run_fields(raw, params),
    )


def _moments(raw: _MomentsRaw, params: Params) -> MomentSolution:
    return MomentSolution(
        t_s=raw["t_s"],
        mean=raw["mean"],
        cov=raw["cov"],
        std=raw["std"],
        stats=_stats(raw["stats"]),
        **_run_fields(raw, params),
    )


def _params_list(params_list: Any) -> list[Params]:
    if isinstance(params_list, Params) or not hasattr(params_list, "__iter__"):
        raise TypeError("params_list must be a sequence of cablers.Params")
    if hasattr(params_list, "__len__") and len(params_list) > MAX_BATCH_SIZE:
        raise ValueError(
            f"invalid `params_list` with {len(params_list)} configurations: a batch holds at "
            f"most {MAX_BATCH_SIZE} (cablers.limits.MAX_BATCH_SIZE)"
        )
    items = list(itertools.islice(params_list, MAX_BATCH_SIZE + 1))
    if len(items) > MAX_BATCH_SIZE:
        raise ValueError(
            f"invalid `params_list` with more than {MAX_BATCH_SIZE} configurations: a batch "
            f"holds at most {MAX_BATCH_SIZE} (cablers.limits.MAX_BATCH_SIZE)"
        )
    for i, p in enumerate(items):
        if not isinstance(p, Params):
            raise TypeError(f"params_list[{i}] must be a cablers.Params, got {type(p).__name__}")
    return items


def _batch_times(items: list[Params], t_eval_s: ArrayLike | None, row: int) -> FloatArray | None:
    """The output times, checked against every configuration's run, and the size of the
    output (``row`` values per time and configuration)."""
    if t_eval_s is None:
        return None
    if isinstance(t_eval_s, np.ndarray):
        _check_output(t_eval_s, row, len(items))
    t_eval = _float_array("t_eval_s", t_eval_s, 1)
    _check_output(t_eval, row, len(items))
    for p in items:
        _times(p, t_eval)
    return t_eval


def _raise_on_batch_failure(raws: Sequence[_Failure], results: list[Any]) -> None:
    """One IntegrationError for the whole batch: the message names the first failed
    configuration, ``failures`` lists every one as (index, message, time_s)."""
    failures = tuple(
        (i, str(raw["failure"]), raw["failure_time_s"])
        for i, raw in enumerate(raws)
        if raw["failure"] is not None
    )
    if failures:
        i, message, time_s = failures[0]
        raise IntegrationError(
            f"configuration {i}: {message}",
            partial=results,
            time_s=time_s,
            failures=failures,
        )


@_tidy_errors
def solve_deterministic_batch(
    params_list: Sequence[Params],
    t_eval_s: ArrayLike | None = None,
    rtol: float = DEFAULT_DETERMINISTIC_RTOL,
    atol: float | ArrayLike = DEFAULT_DETERMINISTIC_ATOL,
    *,
    max_steps: int = 1_000_000,
    first_step: float | None = None,
    max_step: float = math.inf,
    threads: int | None = None,
    method: str = "RK45",
) -> list[DeterministicSolution]:
    """:func:`solve_deterministic` for many configurations, solved in parallel in Rust.

    ``threads`` workers share the configurations dynamically; the GIL is released and Ctrl-C is
    checked every 50 ms.

    Parameters
    ----------
    params_list : sequence of Params
        The configurations; they may differ in any field, ``mode_count`` included.
    t_eval_s : array_like of float, optional
        Output times [s], sorted, in [0, ``duration_s``] of every configuration; ``None``
        (default) reports every accepted step of each solve.
    rtol : float, default 1e-8
        Relative tolerance [-].
    atol : float or array_like of float, default 1e-10
        Absolute tolerance, a scalar or one value per state component.
    max_steps : int, default 1_000_000
        Limit on the step attempts of each solve, ≥ 1.
    first_step : float, optional
        Initial step [s]; ``None`` (default): automatic.
    max_step : float, default inf
        Largest step [s].
    threads : int, optional
        Number of worker threads, ≥ 1; ``None`` (default): all cores.
    method : {"RK45", "DOP853", "auto"}, default "RK45"
        The Runge–Kutta pair: Dormand–Prince 5(4), Hairer's 8th-order DOP853 (fewer steps at
        tight tolerances), or ``"auto"``: DOP853 when ``rtol`` ≤ 1e-6
        (``cablers._method.AUTO_DOP853_RTOL``), else RK45. ``stats.method`` says which ran.

    Returns
    -------
    list of DeterministicSolution
        The solutions, in the order of ``params_list``.

    Raises
    ------
    TypeError
        ``params_list`` is not a sequence of :class:`~cablers.Params`, or an argument has the
        wrong type.
    ValueError
        An argument is out of range for some configuration.
    IntegrationError
        A solve failed; the message names the first failed configuration, ``.failures`` lists
        every failed one as ``(index, message, time_s)``, and ``.partial`` is the list of all
        solutions (the failed ones up to their failure).
    KeyboardInterrupt
        Ctrl-C during the batch.
    """
    items = _params_list(params_list)
    t_eval = _batch_times(items, t_eval_s, max((_deterministic_row(p) for p in items), default=0))
    raws = _core.solve_deterministic_batch(
        items,
        t_eval,
        _rtol(rtol),
        _atol(atol),
        *_step_limits(max_steps, first_step, max_step),
        _threads(threads),
        method=resolve_method(method, _rtol(rtol)),
    )
    results = [_deterministic(raw, p) for raw, p in zip(raws, items, strict=True)]
    _raise_on_batch_failure(raws, results)
    return results


@_tidy_errors
def solve_moments_batch(
    params_list: Sequence[Params],
    t_eval_s: ArrayLike | None = None,
    rtol: float = DEFAULT_MOMENT_RTOL,
    atol: float | ArrayLike | None = None,
    *,
    max_steps: int = 1_000_000,
    first_step: float | None = None,
    max_step: float = math.inf,
    threads: int | None = None,
    method: str = "RK45",
) -> list[MomentSolution]:
    """:func:`solve_moments` for many configurations, solved in parallel in Rust.

    Each solve starts from the initial state of docs/model §7 (§9.6 for N > 1). Threads, Ctrl-C
    and errors as in :func:`solve_deterministic_batch`.

    Parameters
    ----------
    params_list : sequence of Params
        The configurations; each must satisfy π S₀ > ζ_f Ω₀³ A₀² (eq. 14).
    t_eval_s : array_like of float, optional
        Output times [s], sorted, in [0, ``duration_s``] of every configuration; ``None``
        (default) reports every accepted step of each solve.
    rtol : float, default DEFAULT_MOMENT_RTOL
        Relative tolerance [-] (1e-8).
    atol : float or array_like of float, optional
        Absolute tolerance, a scalar or one value per unknown (means, then the upper triangle of
        Σ row by row); ``None`` (default): as in :func:`solve_moments`, for each configuration.
    max_steps : int, default 1_000_000
        Limit on the step attempts of each solve, ≥ 1.
    first_step : float, optional
        Initial step [s]; ``None`` (default): automatic.
    max_step : float, default inf
        Largest step [s].
    threads : int, optional
        Number of worker threads, ≥ 1; ``None`` (default): all cores.
    method : {"RK45", "DOP853", "auto"}, default "RK45"
        The Runge–Kutta pair: Dormand–Prince 5(4), Hairer's 8th-order DOP853 (fewer steps at
        tight tolerances), or ``"auto"``: DOP853 when ``rtol`` ≤ 1e-6
        (``cablers._method.AUTO_DOP853_RTOL``), else RK45. ``stats.method`` says which ran.

    Returns
    -------
    list of MomentSolution
        The solutions, in the order of ``params_list``.

    Raises
    ------
    TypeError
        ``params_list`` is not a sequence of :class:`~cablers.Params`, or an argument has the
        wrong type.
    ValueError
        An argument is out of range, or a configuration violates eq. 14.
    IntegrationError
        A solve failed (including a covariance that lost positive semi-definiteness); the
        message names the first failed configuration, ``.failures`` lists every failed one as
        ``(index, message, time_s)``, and ``.partial`` is the list of all solutions.
    KeyboardInterrupt
        Ctrl-C during the batch.
    """
    items = _params_list(params_list)
    t_eval = _batch_times(items, t_eval_s, max((_moment_row(p) for p in items), default=0))
    raws = _core.solve_moments_batch(
        items,
        t_eval,
        _rtol(rtol),
        None if atol is None else _atol(atol),
        *_step_limits(max_steps, first_step, max_step),
        _threads(threads),
        method=resolve_method(method, _rtol(rtol)),
    )
    results = [_moments(raw, p) for raw, p in zip(raws, items, strict=True)]
    _raise_on_batch_failure(raws, results)
    return results
