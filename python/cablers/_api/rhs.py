"""The building blocks of the models (internal; the public names are :mod:`cablers.api`'s): the
right-hand sides (docs/model §4, §5, §6), the linearization (§7) and the sway filter (§6)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers._api.common import tidy_errors as _tidy_errors
from cablers._checks import check_params as _check_params
from cablers._checks import float_array as _float_array
from cablers._checks import real as _real
from cablers.params import Params
from cablers.results import FloatArray

__all__ = [
    "deterministic_rhs",
    "diffusion",
    "drift",
    "filter_alpha",
    "linearize",
    "moment_rhs",
    "stationary_v0_variance",
]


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


def _gaussian_call(
    core: Callable[[Params, float, FloatArray, FloatArray], tuple[Any, Any]],
    params: Params,
    t_s: float,
    mean: ArrayLike,
    cov: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """``core(params, t, μ, Σ)`` on the checked arguments: a function of a Gaussian state at time
    t that returns a vector and a matrix (:func:`linearize`, :func:`moment_rhs`)."""
    _check_params(params)
    vector, matrix = core(
        params, _real("t_s", t_s), _float_array("mean", mean, 1), _float_array("cov", cov, 2)
    )
    return np.asarray(vector), np.asarray(matrix)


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
        ``mean`` is not of shape (9,) or ``cov`` not of shape (9, 9), an entry is not finite, or
        π S₀ ≤ ζ_f Ω₀³ A₀² (eq. 14).
    """
    return _gaussian_call(_core.linearize, params, t_s, mean, cov)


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
        ``mean`` or ``cov`` does not have one entry (row and column) per state component, an
        entry is not finite, or π S₀ ≤ ζ_f Ω₀³ A₀² (eq. 14).
    """
    return _gaussian_call(_core.moment_rhs, params, t_s, mean, cov)
