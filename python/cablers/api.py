"""The public functions of cablers: typed, documented, thin wrappers of the Rust core."""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any, Literal, ParamSpec, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers.errors import IntegrationError
from cablers.limits import (
    MAX_BATCH_SIZE,
    MAX_OUTPUT_VALUES,
    MAX_PATHS,
    MAX_STEPS,
    check_atol,
    check_output_size,
    check_rtol,
    check_threads,
    fmt,
    moment_row_values,
    tidy_message,
)
from cablers.params import Params
from cablers.results import (
    DeterministicSolution,
    FloatArray,
    ModalMatrices,
    ModalProperties,
    MomentSolution,
    MonteCarloResult,
    SolverStats,
    TmdTuning,
    state_labels,
)

Frequency = Literal["omega", "omega_tilde"]

#: Default relative tolerance of :func:`solve_moments`.
DEFAULT_MOMENT_RTOL: float = _core.DEFAULT_MOMENT_RTOL
#: Default absolute tolerance of :func:`solve_moments` (resolves covariances of order 1e-9).
DEFAULT_MOMENT_ATOL: float = _core.DEFAULT_MOMENT_ATOL
#: Allowed negative eigenvalue of the correlation matrix before a solve fails as not PSD.
PSD_TOLERANCE: float = _core.PSD_TOLERANCE

#: Lengths per call of the core in :func:`modal_properties` (Ctrl-C is seen between calls).
_MODAL_CHUNK = 1 << 16
#: Arrays of a :class:`ModalProperties` per length and mode.
_MODAL_FIELDS = 27

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _tidy_errors(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """Rewrite overlong numbers in the messages of the errors ``fn`` raises (``%g`` style; the
    Rust core prints floats in full positional form). The exception keeps its type and
    attributes."""

    @functools.wraps(fn)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return fn(*args, **kwargs)
        except (ValueError, TypeError, RuntimeError) as exc:
            if exc.args and isinstance(exc.args[0], str):
                exc.args = (tidy_message(exc.args[0]), *exc.args[1:])
            raise

    return wrapper


def _check_params(params: Any) -> Params:
    if not isinstance(params, Params):
        raise TypeError(f"params must be a cablers.Params, got {type(params).__name__}")
    return params


def _real(name: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.floating | np.integer
    ):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    try:
        return float(value)
    except OverflowError:  # an int beyond the float range
        raise ValueError(f"invalid `{name}` = {fmt(value)}: must be finite") from None


def _int(name: str, value: Any, minimum: int, maximum: int | None = None, cap: str = "") -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    n = int(value)
    if n < minimum:
        raise ValueError(f"invalid `{name}` = {fmt(n)}: must be ≥ {minimum}")
    if maximum is not None and n > maximum:
        raise ValueError(f"invalid `{name}` = {fmt(n)}: must be ≤ {maximum:.3g} ({cap})")
    return n


def _float_array(name: str, value: ArrayLike, ndim: int) -> FloatArray:
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"{name} must be an array of real numbers: {exc}") from None
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {raw.dtype}")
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


def _times(
    params: Params, t_eval_s: ArrayLike | None, row: int | None = None, n_configs: int = 1
) -> FloatArray | None:
    """The checked output times; with ``row`` (values per output time), the size of the
    output too, before the times are copied (a huge broadcast array costs nothing until then)."""
    if t_eval_s is None:
        return None
    if row is not None and isinstance(t_eval_s, np.ndarray):
        _check_output(t_eval_s, row, n_configs)
    t = _float_array("t_eval_s", t_eval_s, 1)
    if row is not None:
        _check_output(t, row, n_configs)
    if t.size and (t[0] < 0.0 or t[-1] > params.duration_s):
        bad = t[0] if t[0] < 0.0 else t[-1]
        raise ValueError(
            f"invalid `t_eval_s` entry {fmt(bad)}: every time must lie in "
            f"[0, duration_s = {fmt(params.duration_s)}]"
        )
    if np.any(np.diff(t) < 0):
        raise ValueError("invalid `t_eval_s`: must be sorted ascending")
    return t


def _deterministic_row(params: Params) -> int:
    """Values per output time of a deterministic solution: time, state, v₀ and L."""
    return 2 * params.mode_count + 7


def _moment_row(params: Params) -> int:
    return moment_row_values(2 * params.mode_count + 7)


def _check_output(t: Any, row: int, n_configs: int = 1) -> None:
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


def _rtol(value: Any) -> float:
    return check_rtol("rtol", value)


def _atol(value: Any) -> float | FloatArray:
    if isinstance(value, int | float | np.floating | np.integer) and not isinstance(
        value, bool | np.bool_
    ):
        return check_atol("atol", value)
    return _float_array("atol", value, 1)


def _threads(value: Any) -> int | None:
    return check_threads("threads", value)


def _step_limits(max_steps: Any, first_step: Any, max_step: Any) -> tuple[int, float | None, float]:
    """The checked (max_steps, first_step, max_step) every solver passes to the core."""
    return (
        _int("max_steps", max_steps, 1, MAX_STEPS, "cablers.limits.MAX_STEPS"),
        None if first_step is None else _real("first_step", first_step),
        _real("max_step", max_step),
    )


def _stats(d: dict[str, Any]) -> SolverStats:
    return SolverStats(**d)


@_tidy_errors
def modal_properties(params: Params, length_m: ArrayLike) -> ModalProperties:
    """Modal properties of mode ``params.mode`` at one or many cable lengths (MODEL.md §3).

    Parameters
    ----------
    params : the model parameters.
    length_m : cable length(s) L [m], each in (0, building_height_m).

    Returns
    -------
    ModalProperties whose attributes have the shape of ``length_m`` (floats for a scalar).
    """
    _check_params(params)
    try:
        raw_lengths = np.asarray(length_m)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"length_m must be an array of real numbers: {exc}") from None
    if raw_lengths.dtype.kind not in "iuf":
        raise TypeError(f"length_m must be an array of real numbers, got dtype {raw_lengths.dtype}")
    n_modes = params.mode_count
    check_output_size(
        f"`length_m`: {raw_lengths.size} lengths × {n_modes} modes × {_MODAL_FIELDS} values",
        float(raw_lengths.size) * n_modes * _MODAL_FIELDS,
    )
    lengths = raw_lengths.astype(np.float64)
    flat = _float_array("length_m", lengths.reshape(-1), 1)

    def one_mode(p: Params) -> dict[str, Any]:
        # Chunks of lengths, so that Ctrl-C is seen between calls of the core.
        if flat.size <= _MODAL_CHUNK:
            return _core.modal_properties(p, flat)
        parts = [
            _core.modal_properties(p, flat[k : k + _MODAL_CHUNK])
            for k in range(0, flat.size, _MODAL_CHUNK)
        ]
        return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}

    if n_modes == 1:
        raw = one_mode(params)
        shape: tuple[int, ...] = lengths.shape
    else:
        # One column per mode r = mode .. mode + N − 1 (the diagonal quantities of §9.3).
        per_mode = [
            one_mode(params.replace(mode=params.mode + i, mode_count=1)) for i in range(n_modes)
        ]
        raw = {key: np.stack([m[key] for m in per_mode], axis=-1) for key in per_mode[0]}
        raw["length_m"] = per_mode[0]["length_m"]
        shape = (*lengths.shape, n_modes)
    shaped: dict[str, Any] = {}
    for key, value in raw.items():
        target = lengths.shape if key == "length_m" else shape
        arr = np.asarray(value).reshape(target)
        shaped[key] = float(arr) if arr.ndim == 0 else arr
    return ModalProperties(**shaped)


@_tidy_errors
def modal_matrices(params: Params, length_m: float) -> ModalMatrices:
    """The N-mode Galerkin matrices of MODEL.md §9.3 (S, κ, W, X, H, Γ, J, C, K) and the mass and
    string-stiffness matrices at length L [m], for modes ``mode .. mode + mode_count − 1``."""
    _check_params(params)
    raw = _core.modal_matrices(params, _real("length_m", length_m))
    raw["modes"] = tuple(raw["modes"])
    return ModalMatrices(length_m=float(length_m), **raw)


@_tidy_errors
def eigenvalue(params: Params, length_m: float, n: int = 1) -> float:
    """λ_n [1/m], the n-th positive root of the frequency equation (eq. 9) at length L [m]."""
    _check_params(params)
    return float(_core.eigenvalue(params, _real("length_m", length_m), _int("n", n, 1)))


@_tidy_errors
def tune_tmd(
    params: Params,
    length_m: float,
    mass_ratio: float = 0.05,
    frequency: Frequency = "omega_tilde",
) -> TmdTuning:
    """Classic TMD tuning (MODEL.md §5.4) to mode ``params.mode`` at length L [m].

    μ = m_d U(L)²/m_r, ζ_d = √(3μ/(8(1+μ)³)), m_d = μ m_r/U(L)², k_d = m_d (ω/(1+μ))²,
    c_d = 2 m_d ζ_d ω/(1+μ), with ω = ω̃_r (``"omega_tilde"``) or ω_r (``"omega"``). The modal
    properties are those of ``params`` as given (no iteration on m_d inside T_Md).
    """
    _check_params(params)
    raw = _core.tune_tmd(
        params, _real("length_m", length_m), _real("mass_ratio", mass_ratio), frequency
    )
    return TmdTuning(**raw)


@_tidy_errors
def resonance_length(params: Params, frequency: Frequency = "omega_tilde") -> float:
    """The shortest cable length L [m] at which ω̃_r (or ω_r) equals the sway frequency Ω₀."""
    _check_params(params)
    return float(_core.resonance_length(params, frequency))


def _raise_on_failure(raw: dict[str, Any], partial: Any) -> None:
    if raw["failure"] is not None:
        raise IntegrationError(raw["failure"], partial=partial, time_s=raw["failure_time_s"])


@_tidy_errors
def solve_deterministic(
    params: Params,
    t_eval_s: ArrayLike | None = None,
    rtol: float = 1e-8,
    atol: float | ArrayLike = 1e-10,
    *,
    max_steps: int = 1_000_000,
    first_step: float | None = None,
    max_step: float = math.inf,
) -> DeterministicSolution:
    """Deterministic nonlinear response to harmonic sway v₀ = A₀ sin(Ω₀t) (MODEL.md §4, §5).

    Integrated from the zero state over [0, ``params.duration_s``] by the Rust Dormand–Prince
    5(4) stepper (SciPy's ``RK45`` controller constants); the GIL is released and Ctrl-C works.

    Parameters
    ----------
    params : the model parameters (``formulation`` chooses §4 or §5).
    t_eval_s : output times [s], sorted, in [0, duration_s]; ``None`` reports every accepted step.
    rtol, atol : relative tolerance in [``cablers.limits.MIN_RTOL``, 1) and absolute tolerance
        ≥ 0 (a scalar or one value per state component, 2N + 4), the rule of run files too.
    max_steps : limit on step attempts.
    first_step, max_step : initial step (``None``: automatic) and largest step [s].

    Returns
    -------
    DeterministicSolution with ``t_s`` (k,), ``state`` (k, 2N + 4) = [q, q̇, z_d, ż_d, u_M, u̇_M],
    ``v0`` (n,), ``length_m`` (n,) and ``stats``.

    Raises
    ------
    ValueError : invalid parameters or arguments.
    IntegrationError : the solve stopped early; ``.partial`` holds the solution so far.
    """
    _check_params(params)
    t = _times(params, t_eval_s, _deterministic_row(params))
    raw = _core.solve_deterministic(
        params,
        t,
        _rtol(rtol),
        _atol(atol),
        *_step_limits(max_steps, first_step, max_step),
    )
    sol = _deterministic(raw, params)
    _raise_on_failure(raw, sol)
    return sol


def _deterministic(raw: dict[str, Any], params: Params) -> DeterministicSolution:
    return DeterministicSolution(
        t_s=raw["t_s"],
        state=raw["state"],
        v0=raw["v0"],
        length_m=raw["length_m"],
        stats=_stats(raw["stats"]),
        labels=state_labels(params.mode_count, stochastic=False),
        params=params,
    )


def _moments(raw: dict[str, Any], params: Params) -> MomentSolution:
    return MomentSolution(
        t_s=raw["t_s"],
        mean=raw["mean"],
        cov=raw["cov"],
        std=raw["std"],
        stats=_stats(raw["stats"]),
        labels=state_labels(params.mode_count),
        params=params,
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


def _raise_on_batch_failure(raws: list[dict[str, Any]], results: list[Any]) -> None:
    for i, raw in enumerate(raws):
        if raw["failure"] is not None:
            raise IntegrationError(
                f"configuration {i}: {raw['failure']}",
                partial=results,
                time_s=raw["failure_time_s"],
            )


@_tidy_errors
def solve_deterministic_batch(
    params_list: Sequence[Params],
    t_eval_s: ArrayLike | None = None,
    rtol: float = 1e-8,
    atol: float | ArrayLike = 1e-10,
    *,
    max_steps: int = 1_000_000,
    first_step: float | None = None,
    max_step: float = math.inf,
    threads: int | None = None,
) -> list[DeterministicSolution]:
    """:func:`solve_deterministic` for many configurations, solved in parallel in Rust.

    ``threads`` workers (default: all cores; at most ``cablers.limits.MAX_THREADS``) share the
    configurations (at most ``cablers.limits.MAX_BATCH_SIZE``); the GIL is released and Ctrl-C
    is checked between blocks. Returns the solutions in the order of ``params_list``.
    Raises ``IntegrationError`` naming the first failed configuration; its ``partial`` is the
    list of all solutions (the failed ones up to their failure).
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
) -> list[MomentSolution]:
    """:func:`solve_moments` for many configurations (each from MODEL.md §7's initial state),
    solved in parallel in Rust; see :func:`solve_deterministic_batch` for threads and errors.
    """
    items = _params_list(params_list)
    t_eval = _batch_times(items, t_eval_s, max((_moment_row(p) for p in items), default=0))
    raws = _core.solve_moments_batch(
        items,
        t_eval,
        _rtol(rtol),
        DEFAULT_MOMENT_ATOL if atol is None else _atol(atol),
        *_step_limits(max_steps, first_step, max_step),
        _threads(threads),
    )
    results = [_moments(raw, p) for raw, p in zip(raws, items, strict=True)]
    _raise_on_batch_failure(raws, results)
    return results


@_tidy_errors
def deterministic_rhs(params: Params, t_s: float, y: ArrayLike) -> FloatArray:
    """The right-hand side of MODEL.md §4 at time t [s] and state y (6,)."""
    _check_params(params)
    return np.asarray(_core.deterministic_rhs(params, _real("t_s", t_s), _float_array("y", y, 1)))


@_tidy_errors
def filter_alpha(params: Params) -> float:
    """α [1/s] of eq. 14: the filter pole that makes the stationary Var[v₀] equal A₀²/2.

    Raises ``ValueError`` if π S₀ ≤ ζ_f Ω₀³ A₀², naming the smallest admissible S₀.
    """
    _check_params(params)
    return float(_core.filter_alpha(params))


@_tidy_errors
def stationary_v0_variance(params: Params, alpha: float | None = None) -> float:
    """Stationary Var[v₀] [m²] of the filtered-noise sway for α (default: eq. 14's)."""
    _check_params(params)
    a = filter_alpha(params) if alpha is None else _real("alpha", alpha)
    return float(_core.stationary_v0_variance(params, a))


@_tidy_errors
def drift(params: Params, t_s: float, y: ArrayLike) -> FloatArray:
    """The drift c(Y, t) of the 9-state Itô system (eq. 17)."""
    _check_params(params)
    return np.asarray(_core.drift(params, _real("t_s", t_s), _float_array("y", y, 1)))


@_tidy_errors
def diffusion(params: Params) -> FloatArray:
    """The diffusion vector b = [0, …, 0, α√(2πS₀)] of the Itô system."""
    _check_params(params)
    return np.asarray(_core.diffusion(params))


@_tidy_errors
def linearize(
    params: Params, t_s: float, mean: ArrayLike, cov: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """E[c(Y)] (n,) and B = E[∂c/∂Y] (n, n) for Y ~ N(mean, cov) at time t (MODEL.md §7), with
    n = 2N + 7 state components (9 for the paper's single mode)."""
    _check_params(params)
    e, b = _core.linearize(
        params, _real("t_s", t_s), _float_array("mean", mean, 1), _float_array("cov", cov, 2)
    )
    return np.asarray(e), np.asarray(b)


@_tidy_errors
def moment_rhs(
    params: Params, t_s: float, mean: ArrayLike, cov: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """(μ̇, Σ̇) = (E[c], BΣ + ΣBᵀ + bbᵀ) at time t (eq. 30; §9.6 for mode_count N > 1, with
    mean (2N + 7,) and cov (2N + 7, 2N + 7))."""
    _check_params(params)
    dm, dc = _core.moment_rhs(
        params, _real("t_s", t_s), _float_array("mean", mean, 1), _float_array("cov", cov, 2)
    )
    return np.asarray(dm), np.asarray(dc)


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
) -> MomentSolution:
    """Mean and covariance of the response by equivalent (Gaussian) linearization (MODEL.md §7).

    Integrates μ̇ = E[c(Y)], Σ̇ = BΣ + ΣBᵀ + bbᵀ (n = 2N + 7 means, n(n + 1)/2 distinct
    covariances: 9 and 45 for one mode, so Σ stays
    exactly symmetric) by the Rust Dormand–Prince 5(4) stepper, with ζ_f and S₀ from ``params``.
    After each accepted step Σ is checked for positive semi-definiteness.

    Parameters
    ----------
    params : the model parameters; must satisfy π S₀ > ζ_f Ω₀³ A₀² (eq. 14).
    t_eval_s : output times [s], sorted, in [0, duration_s]; ``None`` reports every accepted step.
    rtol : relative tolerance in [``cablers.limits.MIN_RTOL``, 1), default 1e-8.
    atol : absolute tolerance ≥ 0, a scalar or n + n(n + 1)/2 values (the n means, then the upper
        triangle of Σ row by row; 54 for one mode); default 1e-13, which resolves covariances of
        order 1e-9 to about 1e-4 relative.
    mean0, cov0 : initial mean (n,) and covariance (n, n); default MODEL.md §7:
        μ(0) = [0, 0, 0, 0, 0, 0, 0, A₀Ω₀, 0], Σ(0) = 0.

    Returns
    -------
    MomentSolution with ``t_s``, ``mean`` (k, n), ``cov`` (k, n, n), ``std`` (k, n), ``labels``
    and ``stats``.

    Raises
    ------
    ValueError : invalid parameters or arguments.
    IntegrationError : the solve stopped early (``.partial`` holds the solution so far).
    """
    _check_params(params)
    t = _times(params, t_eval_s, _moment_row(params))
    raw = _core.solve_moments(
        params,
        t,
        _rtol(rtol),
        DEFAULT_MOMENT_ATOL if atol is None else _atol(atol),
        None if mean0 is None else _float_array("mean0", mean0, 1),
        None if cov0 is None else _float_array("cov0", cov0, 2),
        *_step_limits(max_steps, first_step, max_step),
    )
    sol = _moments(raw, params)
    _raise_on_failure(raw, sol)
    return sol


@_tidy_errors
def monte_carlo(
    params: Params,
    n_paths: int,
    seed: int,
    t_eval_s: ArrayLike | None = None,
    step_s: float = 5e-3,
    *,
    threads: int | None = None,
) -> MonteCarloResult:
    """Monte Carlo simulation of the nonlinear SDE (MODEL.md §8).

    The filter (v₀, v̇₀, X) is sampled exactly on the half-step grid (matrix exponential and Van
    Loan covariance); the mechanical states are advanced by classical RK4 with step ``step_s``.
    Paths run in parallel in Rust with the GIL released; each path has its own random stream and
    the statistics are merged in a fixed order, so a given ``seed`` gives bitwise the same result
    for any ``threads``.

    Parameters
    ----------
    params : the model parameters (as for :func:`solve_moments`).
    n_paths : number of sample paths (≥ 2).
    seed : seed of the random streams (0 ≤ seed < 2⁶⁴).
    t_eval_s : output times [s], sorted, multiples of ``step_s`` in [0, duration_s] (a repeated
        time is reported twice, as by the other solvers); default every 0.1 s.
    step_s : RK4 step h [s].
    threads : number of worker threads (default: all cores; at most
        ``cablers.limits.MAX_THREADS``).

    Returns
    -------
    MonteCarloResult with ``mean``, ``cov`` (divisor n_paths − 1), ``mean_stderr`` (k, n), ``std``,
    ``n_paths``.

    Raises
    ------
    ValueError : invalid parameters or arguments.
    IntegrationError : a path became non-finite (the step is too large for the dynamics);
        ``.partial`` holds the statistics of the paths completed before it (or ``None``).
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
    raw = _core.monte_carlo(params, n, s, unique, h, _threads(threads))
    if unique.size != times.size and raw["n_paths"] > 0:
        raw = {**raw, **{key: raw[key][where] for key in ("t_s", "mean", "cov", "mean_stderr")}}
    result = None
    if raw["n_paths"] > 0:
        cov = raw["cov"]
        std = np.sqrt(np.clip(np.diagonal(cov, axis1=1, axis2=2), 0.0, None))
        result = MonteCarloResult(
            t_s=raw["t_s"],
            mean=raw["mean"],
            cov=cov,
            mean_stderr=raw["mean_stderr"],
            std=std,
            n_paths=int(raw["n_paths"]),
            labels=state_labels(params.mode_count),
            params=params,
        )
    _raise_on_failure(raw, result)
    assert result is not None
    return result
