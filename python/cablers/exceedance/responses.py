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


def eigenvalue_derivative(params: Params, length_m: float, n: int = 1) -> float:
    """dλ_n/dL [1/m²] at length L [m], by implicit differentiation of the frequency equation
    (eq. 9) F(λ, L) = (k − (M/m) T_Md λ²) sin(λL) + T_Md λ cos(λL) = 0:
    λ′ = −(∂F/∂L)/(∂F/∂λ) at λ = λ_n(L) (docs/model §3, §13)."""
    _check_params(params)
    length = _real("length_m", length_m)
    return float(_core.eigenvalue_derivative(params, length, _int("n", n, 1)))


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
    length, _ = _kinematics(params, t)
    depth = _check_depth(name, depth_m, t, length)
    n_modes = params.mode_count
    modes = _mode_labels(labs, n_modes)

    # Coefficients c_i(t) and their derivatives ċ_i(t) of y = Σ c_i Y_i over the displacements
    # [q₁ … q_N, z_d, u_M, v₀], from the core (rust/src/responses.rs, the one place the
    # formulas of docs/model §13 are written).
    rows, rows_dot, used = _core.response_rows(params, name, t, depth)
    components = [*modes, "z_d", "u_M", "v0"]
    coef: dict[str, tuple[FloatArray, FloatArray]] = {
        components[j]: (rows[:, j], rows_dot[:, j]) for j in used
    }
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
