"""The public functions of cablers: typed, documented, thin wrappers of the Rust core.

This module defines the modal functions (docs/model §3, §5.4, §9.2–§9.3: the modal properties
and matrices, the eigenvalues, the resonance length and the TMD tuning) and gathers the rest,
which the private package ``cablers._api`` implements along its seams: the solvers and their
batches (``solvers``), the right-hand sides, the linearization and the sway filter (``rhs``),
Monte Carlo (``montecarlo``) and what they share (``common``: the default tolerances, the
argument checks of the solvers). Every name is importable from here and from :mod:`cablers`.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers._api.common import (
    DEFAULT_DETERMINISTIC_ATOL,
    DEFAULT_DETERMINISTIC_RTOL,
    DEFAULT_MOMENT_ATOL,
    DEFAULT_MOMENT_RTOL,
    PSD_TOLERANCE,
    Frequency,
)
from cablers._api.common import tidy_errors as _tidy_errors
from cablers._api.montecarlo import monte_carlo
from cablers._api.rhs import (
    deterministic_rhs,
    diffusion,
    drift,
    filter_alpha,
    linearize,
    moment_rhs,
    stationary_v0_variance,
)
from cablers._api.solvers import (
    solve_deterministic,
    solve_deterministic_batch,
    solve_moments,
    solve_moments_batch,
)
from cablers._checks import check_params as _check_params
from cablers._checks import float_array as _float_array
from cablers._checks import integer as _int
from cablers._checks import real as _real
from cablers._pieces import real_array
from cablers.limits import check_output_size
from cablers.params import Params
from cablers.results import FloatArray, ModalMatrices, ModalProperties, TmdTuning

__all__ = [
    "DEFAULT_DETERMINISTIC_ATOL",
    "DEFAULT_DETERMINISTIC_RTOL",
    "DEFAULT_MOMENT_ATOL",
    "DEFAULT_MOMENT_RTOL",
    "PSD_TOLERANCE",
    "Frequency",
    "deterministic_rhs",
    "diffusion",
    "drift",
    "eigenvalue",
    "filter_alpha",
    "instruction_set",
    "linearize",
    "modal_matrices",
    "modal_properties",
    "moment_rhs",
    "monte_carlo",
    "resonance_length",
    "solve_deterministic",
    "solve_deterministic_batch",
    "solve_moments",
    "solve_moments_batch",
    "stationary_v0_variance",
    "tune_tmd",
]


#: Lengths per call of the core in :func:`modal_properties` (Ctrl-C is seen between calls).
_MODAL_CHUNK = 1 << 16
#: Arrays of a :class:`ModalProperties` per length and mode.
_MODAL_FIELDS = 27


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
    raw_lengths = real_array("length_m", length_m)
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


def instruction_set() -> str:
    """The instruction set cablers' wide kernels run on in this process: ``"avx512"``,
    ``"avx2"`` or ``"baseline"`` (SSE2 on x86-64; the only one elsewhere).

    Monte Carlo, the moment right-hand side and the steppers' stage sums are compiled for each
    and the widest this machine supports is chosen once per process, unless the environment
    variable ``CABLERS_ISA`` names another one it supports (set it before the first solve; an
    unknown or unsupported name keeps the detected one). Every instruction set gives bitwise
    the same results: the wider ones do the same operations in the same order on more entries
    at once. For benchmarks and for reports of performance.

    Returns
    -------
    str
        ``"avx512"``, ``"avx2"`` or ``"baseline"`` (chosen once per process, when this is first
        called or the first kernel runs; it raises nothing).
    """
    return str(_core.instruction_set())
