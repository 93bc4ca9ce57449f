"""Named linear responses y = hᵀ(t) Y and their velocities (docs/model §13)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers._checks import check_params as _check_params
from cablers._checks import float_array as _float_array
from cablers._checks import integer as _int
from cablers._checks import real as _real
from cablers.api import modal_properties
from cablers.exceedance._common import (
    _FIXED_RESPONSES,
    _freeze,
)
from cablers.params import Params
from cablers.results import FloatArray, state_labels


def responses(params: Params) -> tuple[str, ...]:
    """Names of the linear responses of a model with ``params.mode_count`` = N modes.

    ``("q1", …, "qN", "v_bar_M", "car_lateral", "tmd_stroke", "u_M", "rope")``; ``"rope"``
    needs a ``depth_m``. ``"qi"`` is the i-th modal coordinate of the state (mode number
    ``params.mode + i − 1``). See the module docstring and docs/model §13 for their definitions.

    Examples
    --------
    >>> import cablers
    >>> cablers.responses(cablers.Params(mode_count=2))
    ('q1', 'q2', 'v_bar_M', 'car_lateral', 'tmd_stroke', 'u_M', 'rope')
    """
    _check_params(params)
    return tuple(f"q{i}" for i in range(1, params.mode_count + 1)) + _FIXED_RESPONSES


def _check_response(params: Params, response: Any) -> str:
    valid = responses(params)
    if not isinstance(response, str) or response not in valid:
        raise ValueError(
            f"unknown response {response!r}: valid responses for mode_count = "
            f"{params.mode_count} are {', '.join(valid)}"
        )
    return response


def _bending(eta: FloatArray) -> FloatArray:
    """W(η) = 3η² − 2η³ (docs/model §2)."""
    return np.asarray(eta * eta * (3.0 - 2.0 * eta))


def _bending_slope(eta: FloatArray) -> FloatArray:
    """W′(η) = 6η(1 − η)."""
    return np.asarray(6.0 * eta * (1.0 - eta))


def _kinematics(params: Params, t_s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """L(t) and V(t) = L̇ of the travel profile: ``params.travel`` (docs/model §11), or
    L₀ + V t + a t²/2 of the scalar fields (docs/model §2)."""
    if params.travel is not None:
        t = np.asarray(t_s, dtype=np.float64)
        return (
            np.asarray(params.travel.length_m(t), dtype=np.float64),
            np.asarray(params.travel.speed_m_per_s(t), dtype=np.float64),
        )
    v, a = params.speed_m_per_s, params.acceleration_m_per_s2
    length = params.initial_length_m + v * t_s + 0.5 * a * t_s * t_s
    return np.asarray(length), np.asarray(v + a * t_s)


def _tension(params: Params) -> float:
    """T_Md = (M + m_d)(g − a) [N] (eq. 9)."""
    return (params.car_mass_kg + params.tmd_mass_kg) * (
        params.gravity_m_per_s2 - params.acceleration_m_per_s2
    )


def _eigen_derivative(params: Params, lam: FloatArray, length: FloatArray) -> FloatArray:
    """dλ/dL = −F_L/F_λ on the roots λ of F(λ, L) = (k − (M/m)Tλ²) sin λL + Tλ cos λL = 0."""
    k = params.guide_stiffness_n_per_m
    tension = _tension(params)
    mass_ratio = params.car_mass_kg / (params.rope_count * params.rope_mass_per_length_kg_per_m)
    z = lam * length
    s, c = np.sin(z), np.cos(z)
    a = k - mass_ratio * tension * lam * lam
    f_length = a * lam * c - tension * lam * lam * s
    f_lambda = (
        -2.0 * mass_ratio * tension * lam * s + a * length * c + tension * c - tension * z * s
    )
    return np.asarray(-f_length / f_lambda)


def eigenvalue_derivative(params: Params, length_m: float, n: int = 1) -> float:
    """dλ_n/dL [1/m²] at length L [m], by implicit differentiation of the frequency equation
    (eq. 9) F(λ, L) = (k − (M/m) T_Md λ²) sin(λL) + T_Md λ cos(λL) = 0:
    λ′ = −(∂F/∂L)/(∂F/∂λ) at λ = λ_n(L) (docs/model §3, §13)."""
    _check_params(params)
    length = _real("length_m", length_m)
    lam = float(_core.eigenvalue(params, length, _int("n", n, 1)))
    return float(_eigen_derivative(params, np.array([lam]), np.array([length]))[0])


def _modal_columns(params: Params, length: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """λ_n(L), U_n(L) for the kept modes (n_t, N), and W_L (n_t,), from the core."""
    props = modal_properties(params, length)
    lam = np.asarray(props.eigenvalue_per_m, dtype=np.float64).reshape(length.size, -1)
    end = np.asarray(props.end_value, dtype=np.float64).reshape(length.size, -1)
    w_l = np.asarray(props.bending_at_car, dtype=np.float64).reshape(length.size, -1)[:, 0]
    return lam, end, w_l


def _velocity_label(label: str) -> str:
    return f"{label}_dot"


def _mode_labels(labels: Sequence[str], mode_count: int) -> list[str]:
    if mode_count == 1 and "q" in labels:
        return ["q"]
    return [f"q{i}" for i in range(1, mode_count + 1)]


@dataclass(frozen=True)
class LinearResponse:
    """A response y = hᵀ(t) Y that is linear in the state, and its velocity ẏ = gᵀ(t) Y.

    g = Σ_i h_i e_vel(i) + ḣ maps each displacement component i to its velocity component and
    adds the part from the time dependence of h through L(t) (docs/model §13).

    Attributes
    ----------
    name : the response name; ``depth_m`` [m] for ``"rope"`` (else ``None``).
    labels : the state components (columns of ``h``, ``h_dot``, ``velocity``).
    t_s : (n,) times [s]; ``length_m`` (n,) L(t) [m].
    h : (n, D) the response row; ``h_dot`` (n, D) its time derivative dh/dt.
    velocity : (n, D) g, with ẏ = g · Y.
    unit : unit of y ("m", or "-" for modal coordinates).
    """

    name: str
    depth_m: float | None
    labels: tuple[str, ...]
    t_s: FloatArray
    length_m: FloatArray
    h: FloatArray
    h_dot: FloatArray
    velocity: FloatArray
    unit: str

    def __post_init__(self) -> None:
        _freeze(self)


def _check_depth(name: str, depth_m: Any, t_s: FloatArray, length: FloatArray) -> float | None:
    if name != "rope":
        if depth_m is not None:
            raise ValueError(f"`depth_m` applies only to the response 'rope', not {name!r}")
        return None
    if depth_m is None:
        raise ValueError("the response 'rope' needs `depth_m`, the depth below the top [m]")
    x = _real("depth_m", depth_m)
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"invalid `depth_m` = {x}: must be finite and > 0")
    bad = np.flatnonzero(length < x)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"invalid `depth_m` = {x}: must lie in (0, L(t)] at every time, but "
            f"L(t) = {length[i]:.6g} m < {x} m at t = {t_s[i]:.6g} s "
            f"({bad.size} of {t_s.size} output times, t in [{t_s[bad[0]]:.6g}, "
            f"{t_s[bad[-1]]:.6g}] s)"
        )
    return x


def linear_response(
    params: Params,
    response: str,
    t_s: ArrayLike,
    *,
    depth_m: float | None = None,
    labels: Sequence[str] | None = None,
) -> LinearResponse:
    """The rows h(t), ḣ(t) and g(t) of a named response over the state (docs/model §13).

    Parameters
    ----------
    params : the model parameters.
    response : one of :func:`responses` (``params``).
    t_s : times [s] at which to evaluate (L(t) must lie in (0, Z₀)).
    depth_m : depth x below the top [m], for ``"rope"`` only; 0 < x ≤ L(t) at every time.
    labels : the state components (default :func:`cablers.state_labels` of ``params``).

    Raises
    ------
    ValueError : unknown response, bad depth, or ``labels`` without a component (or its
        velocity, ``<name>_dot``) the response needs.
    """
    _check_params(params)
    name = _check_response(params, response)
    t = _float_array("t_s", np.atleast_1d(np.asarray(t_s, dtype=np.float64)), 1)
    labs = tuple(state_labels(params.mode_count) if labels is None else labels)
    length, speed = _kinematics(params, t)
    depth = _check_depth(name, depth_m, t, length)
    n_modes = params.mode_count
    modes = _mode_labels(labs, n_modes)

    # Coefficients c_i(t) and their derivatives ċ_i(t) of y = Σ c_i Y_i over displacements.
    coef: dict[str, tuple[FloatArray, FloatArray]] = {}
    zero = np.zeros_like(t)
    if name.startswith("q") and name[1:].isdigit():
        coef[modes[int(name[1:]) - 1]] = (np.ones_like(t), zero)
    elif name == "u_M":
        coef["u_M"] = (np.ones_like(t), zero)
    else:
        lam, end, w_l = _modal_columns(params, length)
        dlam = _eigen_derivative(params, lam, length[:, None])
        z0 = params.building_height_m
        dw_l = _bending_slope((z0 - length) / z0) * (-speed / z0)
        if name == "rope":
            assert depth is not None
            w = (w_l - 1.0) / length
            dw = dw_l / length - (w_l - 1.0) * speed / (length * length)
            modal = np.sin(lam * depth)
            dmodal = depth * np.cos(lam * depth) * dlam * speed[:, None]
            base = 1.0 + w * depth - float(_bending(np.array((z0 - depth) / z0)))
            dbase = dw * depth
            for i, m in enumerate(modes):
                coef[m] = (modal[:, i], dmodal[:, i])
            coef["v0"] = (base, dbase)
        else:
            # a_n = U_n(L) = sin(λ_n L): ȧ_n = cos(λ_n L)(λ_n′ L + λ_n) V.
            dend = np.cos(lam * length[:, None]) * (dlam * length[:, None] + lam) * speed[:, None]
            sign = -1.0 if name == "tmd_stroke" else 1.0
            for i, m in enumerate(modes):
                coef[m] = (sign * end[:, i], sign * dend[:, i])
            if name in ("car_lateral", "tmd_stroke"):
                coef["v0"] = (sign * w_l, sign * dw_l)
            if name == "tmd_stroke":
                coef["z_d"] = (np.ones_like(t), zero)

    index = {lab: i for i, lab in enumerate(labs)}
    h = np.zeros((t.size, len(labs)))
    h_dot = np.zeros_like(h)
    vel = np.zeros_like(h)
    for lab, (c, dc) in coef.items():
        if lab not in index:
            raise ValueError(
                f"the state has no component {lab!r}, which the response {name!r} needs "
                f"(state components: {', '.join(labs)})"
            )
        vlab = _velocity_label(lab)
        if vlab not in index:
            raise ValueError(
                f"the velocity of the response {name!r} is not available: the state has no "
                f"component {vlab!r} (the velocity of {lab!r}); ẏ must come from velocity "
                f"states, not from white-noise-driven drift (state components: {', '.join(labs)})"
            )
        h[:, index[lab]] = c
        h_dot[:, index[lab]] = dc
        vel[:, index[vlab]] += c
        vel[:, index[lab]] += dc
    return LinearResponse(
        name=name,
        depth_m=depth,
        labels=labs,
        t_s=t,
        length_m=length,
        h=h,
        h_dot=h_dot,
        velocity=vel,
        unit="-" if name.startswith("q") else "m",
    )
