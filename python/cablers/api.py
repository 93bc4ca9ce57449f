"""The public functions of cablers: typed, documented, thin wrappers of the Rust core."""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal, ParamSpec, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike

from cablers import _checks, _core
from cablers._method import resolve_method
from cablers.errors import IntegrationError
from cablers.limits import (
    MAX_BATCH_SIZE,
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
    ReadOnlyMapping,
    SolverStats,
    TmdTuning,
)

# The argument checks (cablers._checks) under the names used below.
_check_params = _checks.check_params
_real = _checks.real
_int = _checks.integer
_float_array = _checks.float_array
_times = _checks.times
_check_output = _checks.check_output

if TYPE_CHECKING:
    from cablers._core import _DeterministicRaw, _Failure, _MomentsRaw, _MonteCarloRaw, _Stats

Frequency = Literal["omega", "omega_tilde"]

#: Default relative tolerance of :func:`solve_moments`.
DEFAULT_MOMENT_RTOL: float = _core.DEFAULT_MOMENT_RTOL
#: Default absolute tolerance of :func:`solve_moments` (resolves covariances of order 1e-9).
DEFAULT_MOMENT_ATOL: float = _core.DEFAULT_MOMENT_ATOL
#: Default relative tolerance of :func:`solve_deterministic` and the deterministic runs.
DEFAULT_DETERMINISTIC_RTOL: float = 1e-8
#: Default absolute tolerance of :func:`solve_deterministic` and the deterministic runs.
DEFAULT_DETERMINISTIC_ATOL: float = 1e-10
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


def _deterministic_row(params: Params) -> int:
    """Values per output time of a deterministic solution: time, state, v₀ and L."""
    return 2 * params.mode_count + 7


def _moment_row(params: Params) -> int:
    return moment_row_values(2 * params.mode_count + 7)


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


def _stats(d: _Stats) -> SolverStats:
    return SolverStats(**d)


@_tidy_errors
def modal_properties(params: Params, length_m: ArrayLike) -> ModalProperties:
    """Modal properties of the kept modes at one or many cable lengths (docs/model §3).

    Parameters
    ----------
    params : Params
        The model parameters; ``mode`` and ``mode_count`` choose the modes
        r = mode … mode + mode_count − 1.
    length_m : float or array_like of float
        Cable length(s) L [m], each in (0, ``building_height_m``); any shape.

    Returns
    -------
    ModalProperties
        Every attribute (λ_r [1/m], m_r [kg], ω_r and ω̃_r [rad/s], k_r and K_rr [N/m], c̃_r
        [N s/m], the integrals of docs/model §3, U_r(L), W_L, w, b⁰..b², e₀..e₂, s_qv) has the
        shape of ``length_m`` (a float for a scalar length) for one mode, and that shape plus a
        last axis of length ``mode_count`` for several; ``length_m`` keeps the input's shape.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or ``length_m`` is not real.
    ValueError
        A length is not finite or not in (0, ``building_height_m``).

    Examples
    --------
    One mode at two lengths, against ω_r = λ_r √(T_Md/m) (docs/model §3) computed here; with
    ``mode_count = 2`` each attribute gains a last axis over the modes:

    >>> import numpy as np
    >>> import cablers
    >>> p = cablers.Params.paper()
    >>> props = cablers.modal_properties(p, [100.0, 150.0])
    >>> props.omega_rad_per_s.shape
    (2,)
    >>> m = p.rope_count * p.rope_mass_per_length_kg_per_m
    >>> t_md = (p.car_mass_kg + p.tmd_mass_kg) * p.gravity_m_per_s2
    >>> omega = props.eigenvalue_per_m * np.sqrt(t_md / m)
    >>> bool(np.allclose(props.omega_rad_per_s, omega, rtol=1e-12, atol=0.0))
    True
    >>> cablers.modal_properties(p.replace(mode_count=2), [100.0, 150.0]).omega_rad_per_s.shape
    (2, 2)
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

    def columns(p: Params, lengths_m: FloatArray) -> dict[str, FloatArray]:
        # The columns taken alike below (each a 1-D array over the lengths).
        return cast("dict[str, FloatArray]", _core.modal_properties(p, lengths_m))

    def one_mode(p: Params) -> dict[str, Any]:
        # Chunks of lengths, so that Ctrl-C is seen between calls of the core.
        if flat.size <= _MODAL_CHUNK:
            return columns(p, flat)
        parts = [columns(p, flat[k : k + _MODAL_CHUNK]) for k in range(0, flat.size, _MODAL_CHUNK)]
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
    """The N-mode Galerkin matrices at one cable length (docs/model §9.2, §9.3).

    Parameters
    ----------
    params : Params
        The model parameters; the modes are ``mode`` … ``mode + mode_count − 1``.
    length_m : float
        Cable length L [m], in (0, ``building_height_m``).

    Returns
    -------
    ModalMatrices
        The N × N integral matrices S, κ, W, X, H, Γ, J, C and the geometric stiffness K (row r =
        test function, column n = trial function), the mass matrix m S + M U Uᵀ [kg] and the
        string-stiffness matrix T_Md κ + k U Uᵀ [N/m] (both diagonal), and the per-mode vectors
        (λ_r, U_r(L), U_r′(L), I₁, I₂, m_r, k_r, ω_r, ω̃_r, c̃_r, e⁰..e², s_r).

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or ``length_m`` is not a real number.
    ValueError
        ``length_m`` is not finite or not in (0, ``building_height_m``).
    """
    _check_params(params)
    raw = _core.modal_matrices(params, _real("length_m", length_m))
    return ModalMatrices(length_m=float(length_m), **raw)


@_tidy_errors
def eigenvalue(params: Params, length_m: float, n: int = 1) -> float:
    """λ_n, the n-th positive root of the frequency equation (eq. 9, docs/model §3).

    The root is bracketed in ((n − 1)π/L, nπ/L) and refined to round-off.

    Parameters
    ----------
    params : Params
        The model parameters (M, m, k and the tension T_Md enter the frequency equation).
    length_m : float
        Cable length L [m], > 0.
    n : int, default 1
        The root's number, ≥ 1 (the mode number).

    Returns
    -------
    float
        λ_n [1/m]; the mode shape is U_n(x) = sin(λ_n x).

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, ``length_m`` is not a real number or ``n``
        not an int.
    ValueError
        ``n`` < 1, or ``length_m`` is not finite and positive.

    Examples
    --------
    The root satisfies the frequency equation written out here (T_Md = (M + m_d)(g − a),
    docs/model §2) and lies in (0, π/L):

    >>> import math
    >>> import cablers
    >>> p = cablers.Params.paper()
    >>> length = 100.0
    >>> lam = cablers.eigenvalue(p, length)
    >>> m = p.rope_count * p.rope_mass_per_length_kg_per_m  # cable mass per length [kg/m]
    >>> t_md = (p.car_mass_kg + p.tmd_mass_kg) * (p.gravity_m_per_s2 - p.acceleration_m_per_s2)
    >>> k, car = p.guide_stiffness_n_per_m, p.car_mass_kg
    >>> f = (k - car / m * t_md * lam**2) * math.sin(lam * length) + t_md * lam * math.cos(
    ...     lam * length
    ... )
    >>> abs(f) < 1e-9 * t_md * lam, 0.0 < lam < math.pi / length
    (True, True)
    """
    _check_params(params)
    return float(_core.eigenvalue(params, _real("length_m", length_m), _int("n", n, 1)))


@_tidy_errors
def tune_tmd(
    params: Params,
    length_m: float,
    mass_ratio: float = 0.05,
    frequency: Frequency = "omega_tilde",
) -> TmdTuning:
    """Classic TMD tuning to mode ``params.mode`` at cable length L (docs/model §5.4).

    μ = m_d U(L)²/m_r, ζ_d = √(3μ/(8(1+μ)³)), m_d = μ m_r/U(L)², k_d = m_d (ω/(1+μ))²,
    c_d = 2 m_d ζ_d ω/(1+μ), with ω = ω̃_r (``"omega_tilde"``) or ω_r (``"omega"``). The modal
    properties are those of ``params`` as given (no iteration on m_d inside T_Md).

    Parameters
    ----------
    params : Params
        The model parameters (the TMD fields only enter through T_Md).
    length_m : float
        Cable length L [m] the TMD is tuned at, in (0, ``building_height_m``).
    mass_ratio : float, default 0.05
        Modal mass ratio μ [-], > 0.
    frequency : {"omega_tilde", "omega"}, default "omega_tilde"
        Tune to ω̃_r (with the geometric stiffness) or to ω_r.

    Returns
    -------
    TmdTuning
        ``mass_kg`` [kg], ``stiffness_n_per_m`` [N/m], ``damping_n_s_per_m`` [N s/m],
        ``damping_ratio`` ζ_d [-], ``target_omega_rad_per_s`` [rad/s], ``length_m`` and
        ``mass_ratio``.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or a number is not real.
    ValueError
        ``length_m`` or ``mass_ratio`` is out of range, or ``frequency`` is not one of the two
        names.
    """
    _check_params(params)
    raw = _core.tune_tmd(
        params, _real("length_m", length_m), _real("mass_ratio", mass_ratio), frequency
    )
    return TmdTuning(**raw)


@_tidy_errors
def resonance_length(params: Params, frequency: Frequency = "omega_tilde") -> float:
    """The shortest cable length at which ω̃_r (or ω_r) equals the sway frequency Ω₀ (docs/model §3).

    Parameters
    ----------
    params : Params
        The model parameters; the mode is ``params.mode``, Ω₀ = 2π ``sway_frequency_hz``.
    frequency : {"omega_tilde", "omega"}, default "omega_tilde"
        Compare Ω₀ with ω̃_r (with the geometric stiffness) or with ω_r.

    Returns
    -------
    float
        The resonance length L [m] in (0, ``building_height_m``).

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`.
    ValueError
        No length in (0, ``building_height_m``) puts the mode in resonance, or ``frequency`` is
        not one of the two names.

    Examples
    --------
    The paper's case passes through resonance at L = 166.87 m (docs/model §3), where ω̃₁ equals
    Ω₀ = 2π · 0.105 Hz:

    >>> import math
    >>> import cablers
    >>> p = cablers.Params.paper()
    >>> length = cablers.resonance_length(p)
    >>> round(length, 2)
    166.87
    >>> omega_tilde = cablers.modal_properties(p, length).omega_tilde_rad_per_s
    >>> abs(omega_tilde - 2.0 * math.pi * 0.105) < 1e-9
    True
    """
    _check_params(params)
    return float(_core.resonance_length(params, frequency))


def _raise_on_failure(raw: _Failure, partial: Any) -> None:
    if raw["failure"] is not None:
        raise IntegrationError(raw["failure"], partial=partial, time_s=raw["failure_time_s"])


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


def _deterministic(raw: _DeterministicRaw, params: Params) -> DeterministicSolution:
    return DeterministicSolution(
        t_s=raw["t_s"],
        state=raw["state"],
        v0=raw["v0"],
        length_m=raw["length_m"],
        speed_m_per_s=raw["speed_m_per_s"],
        acceleration_m_per_s2=raw["acceleration_m_per_s2"],
        stats=_stats(raw["stats"]),
        labels=tuple(raw["labels"]),
        units=tuple(raw["units"]),
        params=params,
    )


def _moments(raw: _MomentsRaw, params: Params) -> MomentSolution:
    return MomentSolution(
        t_s=raw["t_s"],
        mean=raw["mean"],
        cov=raw["cov"],
        std=raw["std"],
        stats=_stats(raw["stats"]),
        labels=tuple(raw["labels"]),
        units=tuple(raw["units"]),
        length_m=raw["length_m"],
        speed_m_per_s=raw["speed_m_per_s"],
        acceleration_m_per_s2=raw["acceleration_m_per_s2"],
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


@_tidy_errors
def deterministic_rhs(params: Params, t_s: float, y: ArrayLike) -> FloatArray:
    """The right-hand side of the single-mode deterministic equations (docs/model §4, §5).

    Evaluated for mode ``params.mode`` with the coefficients at L(t); ``mode_count`` is not used.

    Parameters
    ----------
    params : Params
        The model parameters.
    t_s : float
        Time t [s]; the harmonic sway and L(t) are taken at it.
    y : array_like of float, shape (6,)
        The state [q, q̇, z_d, ż_d, u_M, u̇_M] in [-], [1/s], [m], [m/s], [m], [m/s].

    Returns
    -------
    ndarray, shape (6,)
        dy/dt, in the units of ``y`` per second.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or ``t_s`` or ``y`` is not real.
    ValueError
        ``y`` does not have shape (6,) or is not finite.
    """
    _check_params(params)
    return np.asarray(_core.deterministic_rhs(params, _real("t_s", t_s), _float_array("y", y, 1)))


@_tidy_errors
def filter_alpha(params: Params) -> float:
    """The filter pole α of eq. 14 (docs/model §6).

    α makes the stationary variance of the filtered-noise sway v₀ equal A₀²/2, the mean square
    of the harmonic sway.

    Parameters
    ----------
    params : Params
        The model parameters (Ω₀, ζ_f, A₀ and S₀ enter).

    Returns
    -------
    float
        α [1/s], > 0.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`.
    ValueError
        π S₀ ≤ ζ_f Ω₀³ A₀²; the message gives the smallest admissible S₀.
    """
    _check_params(params)
    return float(_core.filter_alpha(params))


@_tidy_errors
def stationary_v0_variance(params: Params, alpha: float | None = None) -> float:
    """The stationary variance of the filtered-noise sway v₀ for a filter pole α (docs/model §6).

    Parameters
    ----------
    params : Params
        The model parameters (Ω₀, ζ_f and S₀ enter).
    alpha : float, optional
        The pole α [1/s]; ``None`` (default) uses :func:`filter_alpha`, for which the result is
        A₀²/2.

    Returns
    -------
    float
        The stationary variance of v₀ [m²].

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or ``alpha`` is not a real number.
    ValueError
        ``alpha`` is ``None`` and π S₀ ≤ ζ_f Ω₀³ A₀² (see :func:`filter_alpha`).
    """
    _check_params(params)
    a = filter_alpha(params) if alpha is None else _real("alpha", alpha)
    return float(_core.stationary_v0_variance(params, a))


@_tidy_errors
def drift(params: Params, t_s: float, y: ArrayLike) -> FloatArray:
    """The drift c(Y, t) of the single-mode 9-state Itô system (eq. 17, docs/model §6).

    Evaluated for mode ``params.mode``; ``mode_count`` is not used.

    Parameters
    ----------
    params : Params
        The model parameters.
    t_s : float
        Time t [s]; L(t) is taken at it.
    y : array_like of float, shape (9,)
        The state Y = [q, q̇, z_d, ż_d, u_M, u̇_M, v₀, v̇₀, X] in [-], [1/s], [m], [m/s], [m],
        [m/s], [m], [m/s], [m/s²].

    Returns
    -------
    ndarray, shape (9,)
        c(Y, t), in the units of ``y`` per second.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or ``t_s`` or ``y`` is not real.
    ValueError
        ``y`` does not have shape (9,) or is not finite, or π S₀ ≤ ζ_f Ω₀³ A₀² (eq. 14).
    """
    _check_params(params)
    return np.asarray(_core.drift(params, _real("t_s", t_s), _float_array("y", y, 1)))


@_tidy_errors
def diffusion(params: Params) -> FloatArray:
    """The diffusion vector b = (0, …, 0, α√(2πS₀)) of the single-mode Itô system (docs/model §6).

    Parameters
    ----------
    params : Params
        The model parameters.

    Returns
    -------
    ndarray, shape (9,)
        b; its only nonzero entry, in the X row, has the unit m/s^2.5 (X [m/s²] per √s of
        the Wiener process).

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`.
    ValueError
        π S₀ ≤ ζ_f Ω₀³ A₀² (eq. 14).
    """
    _check_params(params)
    return np.asarray(_core.diffusion(params))


@_tidy_errors
def linearize(
    params: Params, t_s: float, mean: ArrayLike, cov: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The expected drift E[c(Y)] and B = E[∂c/∂Y] for a Gaussian state (docs/model §7).

    Exact Gaussian moments of the single-mode drift (mode ``params.mode``; ``mode_count`` is not
    used), for Y ~ N(``mean``, ``cov``) at time t.

    Parameters
    ----------
    params : Params
        The model parameters.
    t_s : float
        Time t [s]; L(t) is taken at it.
    mean : array_like of float, shape (9,)
        The mean μ of Y = [q, q̇, z_d, ż_d, u_M, u̇_M, v₀, v̇₀, X], in the units of the state.
    cov : array_like of float, shape (9, 9)
        The covariance Σ of Y, in the products of those units.

    Returns
    -------
    expected_drift : ndarray, shape (9,)
        E[c(Y)], in the units of the state per second.
    jacobian : ndarray, shape (9, 9)
        B = E[∂c/∂Y]; entry (i, j) has the unit of Y_i per second over the unit of Y_j.

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or an argument is not real.
    ValueError
        ``mean`` or ``cov`` has the wrong shape or is not finite, or π S₀ ≤ ζ_f Ω₀³ A₀² (eq. 14).
    """
    _check_params(params)
    e, b = _core.linearize(
        params, _real("t_s", t_s), _float_array("mean", mean, 1), _float_array("cov", cov, 2)
    )
    return np.asarray(e), np.asarray(b)


@_tidy_errors
def moment_rhs(
    params: Params, t_s: float, mean: ArrayLike, cov: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The right-hand side of the moment equations, (μ̇, Σ̇) = (E[c], BΣ + ΣBᵀ + bbᵀ) (eq. 30).

    For any ``mode_count`` N (docs/model §7; §9.6 for N > 1), at time t.

    Parameters
    ----------
    params : Params
        The model parameters.
    t_s : float
        Time t [s]; L(t) is taken at it.
    mean : array_like of float, shape (2N + 7,)
        The mean μ of the stochastic state (order of :func:`state_labels`).
    cov : array_like of float, shape (2N + 7, 2N + 7)
        The covariance Σ of the state.

    Returns
    -------
    mean_rate : ndarray, shape (2N + 7,)
        μ̇, in the units of the state per second.
    cov_rate : ndarray, shape (2N + 7, 2N + 7)
        Σ̇, in the units of Σ per second (symmetric).

    Raises
    ------
    TypeError
        ``params`` is not a :class:`~cablers.Params`, or an argument is not real.
    ValueError
        ``mean`` or ``cov`` has the wrong shape or is not finite, or π S₀ ≤ ζ_f Ω₀³ A₀² (eq. 14).
    """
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
        for req in requests:
            rows, depth = mc_counts.crossing_rows(params, req, n_steps_run, h)
            specs.append((rows, req.levels_m, req.two_sided))
            depths.append(depth)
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
            labels=tuple(raw["labels"]),
            units=tuple(raw["units"]),
            length_m=raw["length_m"],
            speed_m_per_s=raw["speed_m_per_s"],
            acceleration_m_per_s2=raw["acceleration_m_per_s2"],
            params=params,
            crossings=ReadOnlyMapping(counted),
        )
    _raise_on_failure(raw, result)
    assert result is not None
    return result
