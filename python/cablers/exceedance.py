"""Exceedance, level crossings and first passage from the Gaussian moments (docs/model §13).

The equivalent linearization gives the state Y jointly Gaussian at each time. A response that is
linear in the state, y = hᵀ(t) Y, is then Gaussian too, and so is the pair (y, ẏ) with
ẏ = hᵀ Ẏ + ḣᵀ Y. From their means and covariance this module computes

- the mean rate of up-crossings of a level b by Rice's formula (exact for a Gaussian process),
- the expected number of crossings E[N(t)] over the run,
- the rigorous bracket P_f(t) ∈ [max_{s≤t} P(|y(s)| > b), P(|y(0)| > b) + E[N(t)]] of the
  first-passage probability,
- Poisson and Vanmarcke (1975) estimates of P_f(t), and the level with a given P_f over the run.

Responses (:func:`responses`), each a row h(t) over the state and a row g(t) with ẏ = g(t)ᵀ Y
(:func:`linear_response`):

- ``"q1"`` … ``"qN"``: the modal coordinates (dimensionless);
- ``"v_bar_M"``: v̄_M = Σ U_n(L) q_n, the car relative to the building at its height [m];
- ``"car_lateral"``: v_M = v̄_M + W_L v₀, the car's absolute lateral displacement [m];
- ``"tmd_stroke"``: z_d − v_M, the TMD's travel relative to the car [m]. z_d is absolute: the
  TMD's equation m_d z̈_d = −F_d + k_d W_L v₀ + c_d W_L v̇₀ with F_d = k_d(z_d − v̄_M) +
  c_d(ż_d − v̄̇_M) is m_d z̈_d = −k_d(z_d − v_M) − c_d(ż_d − v̇_M), so its spring stretches by
  z_d − v_M (the reaction U(L) F_d on the cable in the "paper" formulation uses z_d − v̄_M;
  the stroke follows the TMD's own equation, in both formulations);
- ``"u_M"``: the car's vertical displacement [m];
- ``"rope"`` with ``depth_m`` = x: the rope's deflection relative to the shaft wall at depth x
  below the top, Σ U_n(x) q_n + (1 + w x − W((Z₀ − x)/Z₀)) v₀ [m], which is v̄_M at x = L.

ẏ is built from the state's own velocity components (q̇_n, ż_d, u̇_M, v̇₀), which is exact and
needs no drift, plus the ḣ part where h depends on L(t): U_n(L) = sin(λ_n L) and U_n(x) through
λ_n(L) (λ_n′(L) by implicit differentiation of the frequency equation,
:func:`eigenvalue_derivative`), W_L and w through L, with L̇ = V.

SciPy is needed (special functions, and root finding for :meth:`ExceedanceResult.design_level`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablers import _core
from cablers._html import HtmlRepr
from cablers.api import _check_params, _float_array, _int, _real, modal_properties
from cablers.params import Params
from cablers.results import FloatArray, state_labels

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]
Clumping = Literal["poisson", "vanmarcke"]
Estimate = Literal["probability", "bound"]

#: The smallest probability :meth:`ExceedanceResult.design_level` accepts.
MIN_DESIGN_PROBABILITY: float = 1e-60

#: Vanmarcke's empirical exponent: the bandwidth enters as δ_e = δ^1.2 (Vanmarcke 1975).
VANMARCKE_EXPONENT: float = 1.2

_FIXED_RESPONSES: tuple[str, ...] = ("v_bar_M", "car_lateral", "tmd_stroke", "u_M", "rope")
_SQRT_2PI = math.sqrt(2.0 * math.pi)
# |z| beyond which φ(z) < 1e-297 is taken as 0 (and Φ(z) as 0 or 1).
_Z_LIVE = 37.0
# In the crossing curves, |z| = |b ∓ μ_y|/σ_y beyond this contributes < 1e-87 of a peak rate:
# intervals with both ends beyond it (on one side of the level) are skipped, and probabilities
# below Φ(−20) ≈ 3e-89 are 0.
_Z_ACTIVE = 20.0
# The smallest barrier distance r = (b ∓ μ_y)/σ_y used in Vanmarcke's factor.
_R_FLOOR = 1e-3


def _freeze(obj: Any) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            value.setflags(write=False)


# --------------------------------------------------------------------------------------------
# Responses: h(t) and g(t) over the state
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# Rice's formula and the Gaussian pieces
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Prepared:
    """Per-time pieces of Rice's formula, shaped (n, 1) to broadcast against levels (1, m)."""

    mean_y: FloatArray
    mean_v: FloatArray
    inv_sy: FloatArray  # 1/σ_y, 0 where σ_y = 0 (a deterministic y)
    slope: FloatArray  # ρ σ_ẏ = Cov(y, ẏ)/σ_y
    sc: FloatArray  # σ_c = σ_ẏ √(1 − ρ²)
    inv_sc: FloatArray  # 1/σ_c, 0 where σ_c is negligible
    sharp: BoolArray  # σ_c negligible: ẏ | y = b is deterministic (ρ = ±1 or σ_ẏ = 0)
    random: BoolArray  # σ_y > 0


def _prepare(
    mean_y: FloatArray, var_y: FloatArray, mean_v: FloatArray, var_v: FloatArray, cov: FloatArray
) -> _Prepared:
    sy = np.sqrt(np.maximum(var_y, 0.0))
    sv = np.sqrt(np.maximum(var_v, 0.0))
    random = sy > 1e-300
    inv_sy = np.divide(1.0, sy, out=np.zeros_like(sy), where=random)
    slope = cov * inv_sy
    sc = np.sqrt(np.maximum(var_v - slope * slope, 0.0))
    sharp = sc <= 1e-12 * (sv + np.abs(mean_v))
    inv_sc = np.divide(1.0, sc, out=np.zeros_like(sc), where=~sharp)
    return _Prepared(mean_y, mean_v, inv_sy, slope, sc, inv_sc, sharp, random)


def _phi_cdf(x: FloatArray) -> FloatArray:
    """Φ(x), evaluated only where it is not 1 to double precision (x < 8.3)."""
    from scipy.special import ndtr

    out = np.ones_like(x)
    low = x < 8.3
    out[low] = ndtr(x[low])
    return out


def _side(pr: _Prepared, level: FloatArray, sign: float) -> tuple[FloatArray, FloatArray]:
    """Up-crossing rate of ``level`` by sign·y, and P(sign·y > level); (n, 1) per-time pieces
    against (1, m) or (n, 1) levels."""
    with np.errstate(over="ignore"):
        z = (level - sign * pr.mean_y) * pr.inv_sy
    shape = z.shape
    # Outside |z| < 37 the density is < 1e-297/σ_y: the rate is 0 and the tail 0 or 1 there,
    # and nothing is evaluated (the underflowing branches of exp and Φ are slow).
    live = (np.abs(z) < _Z_LIVE) & pr.random
    flat = np.flatnonzero(live)
    rate = np.zeros(shape)
    tail = np.where(pr.random, z < 0.0, sign * pr.mean_y > level).astype(np.float64)
    if flat.size == 0:
        return rate, tail
    rows = flat // shape[1]
    zl = z.ravel()[flat]

    def per(name: str) -> FloatArray:
        return np.asarray(np.broadcast_to(getattr(pr, name), (shape[0], 1))[:, 0][rows])

    density = np.exp(-0.5 * zl * zl) * (per("inv_sy") / _SQRT_2PI)
    mc = sign * per("mean_v") + per("slope") * zl
    u = np.clip(mc * per("inv_sc"), -_Z_LIVE, _Z_LIVE)
    # σ_c [φ(u) + u Φ(u)] = σ_c φ(u) + m_c Φ(u) ≥ 0 (clip the round-off for u ≪ 0); the
    # clip of u at ±37 changes φ and Φ by < 1e-297.
    bracket = per("sc") * np.exp(-0.5 * u * u) / _SQRT_2PI + mc * _phi_cdf(u)
    bracket = np.where(per("sharp"), mc, bracket)
    rate.ravel()[flat] = density * np.maximum(bracket, 0.0)
    tail.ravel()[flat] = _phi_cdf(-zl)
    return rate, tail


def upcrossing_rate(
    level: ArrayLike,
    mean_y: ArrayLike,
    var_y: ArrayLike,
    mean_ydot: ArrayLike,
    var_ydot: ArrayLike,
    cov_y_ydot: ArrayLike,
) -> FloatArray:
    """Rice's mean rate [1/s] of up-crossings of ``level`` by a Gaussian process (docs/model §13).

    ν⁺(b) = f_y(b) [σ_c φ(m_c/σ_c) + m_c Φ(m_c/σ_c)], with f_y the density of y at b,
    m_c = μ_ẏ + ρ σ_ẏ (b − μ_y)/σ_y and σ_c = σ_ẏ √(1 − ρ²) the conditional mean and deviation
    of ẏ given y = b. All arguments broadcast against each other.

    Degenerate cases, without NaN or warnings: σ_y = 0 (a deterministic y, e.g. at t = 0 from
    rest) gives 0; σ_c² = σ_ẏ² − Cov²/σ_y² is clipped at 0, and σ_c ≤ 1e-12 (σ_ẏ + |μ_ẏ|)
    (ρ = ±1, or σ_ẏ = 0) uses the limit f_y(b) max(m_c, 0).
    """
    arrays = np.broadcast_arrays(
        *(
            np.asarray(x, dtype=np.float64)
            for x in (level, mean_y, var_y, mean_ydot, var_ydot, cov_y_ydot)
        )
    )
    shape = arrays[0].shape
    b, my, vy, mv, vv, cyv = (np.ravel(a)[:, None] for a in arrays)
    rate, _ = _side(_prepare(my, vy, mv, vv, cyv), b, 1.0)
    return np.asarray(rate.reshape(shape))


# --------------------------------------------------------------------------------------------
# Vanmarcke's bandwidth from the frozen-coefficient spectrum
# --------------------------------------------------------------------------------------------


def _spectral_moments(
    a: FloatArray, b: FloatArray, h: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
    """λ₀, λ₁, λ₂ of the stationary spectrum of y = hᵀY for dY = A Y dt + b dW, per time.

    a (n, d, d), b (d,), h (n, d) with hᵀb = 0. With A = V diag(μ) V⁻¹ and residues
    r_k = (hᵀV)_k (V⁻¹b)_k of H(s) = hᵀ(s − A)⁻¹ b = Σ r_k/(s − μ_k):
    λ₀ = Σ_kl r_k r̄_l/(−μ_k − μ̄_l), λ₂ = Σ_kl r_k μ_k r̄_l μ̄_l/(−μ_k − μ̄_l), and, from the
    correlation R(τ) = Σ c_k e^{μ_k τ} (c_k = r_k Σ_l r̄_l/(−μ_k − μ̄_l)) and the Hilbert
    transform, λ₁ = ∫|ω| S dω = −(2/π) ∫₀^∞ R′(τ)/τ dτ = (2/π) Re Σ_k c_k μ_k log(−μ_k)
    (Frullani; Σ c_k μ_k = R′(0) = 0). Times where a mode that reaches y has Re μ ≥ 0 (no
    stationary spectrum: an undamped mode, a line spectrum) are flagged in the 4th output.
    """
    mu_raw, vec_raw = np.linalg.eig(a)
    mu = np.asarray(mu_raw, dtype=np.complex128)
    vec = np.asarray(vec_raw, dtype=np.complex128)
    bt = np.linalg.solve(vec, np.broadcast_to(b.astype(np.complex128), mu.shape)[..., None])[..., 0]
    r = np.einsum("ti,tik->tk", h.astype(np.complex128), vec) * bt
    weight = np.abs(r)
    sig = weight > 1e-12 * np.max(weight, axis=1, keepdims=True)
    undamped = np.any(sig & (mu.real >= 0.0), axis=1)
    r = np.where(sig & ~undamped[:, None], r, 0.0)
    den = -(mu[:, :, None] + np.conj(mu)[:, None, :])
    den = np.where(np.abs(den) > 0.0, den, 1.0)
    rr = r[:, :, None] * np.conj(r)[:, None, :] / den
    lam0 = rr.sum(axis=(1, 2)).real
    rm = r * mu
    lam2 = (rm[:, :, None] * np.conj(rm)[:, None, :] / den).sum(axis=(1, 2)).real
    c = rr.sum(axis=2)
    neg = np.where(r != 0.0, -mu, 1.0)
    lam1 = (2.0 / math.pi) * (c * mu * np.log(neg)).sum(axis=1).real
    return lam0, lam1, lam2, undamped


def _diffusion(params: Params, d: int) -> FloatArray:
    """b = [0, …, 0, α√(2πS₀)] for a state of dimension d (the noise drives X only)."""
    b = np.zeros(d)
    b[-1] = float(np.asarray(_core.diffusion(params))[-1])
    return b


def _linear_drift_matrix(linear: Params, t_s: float, d: int) -> FloatArray:
    """A(t) of the drift c = A Y of the EA-free (linear) model, (d, d).

    One ``linearize`` for N = 1. For N > 1 the core has no Jacobian export; A is read off the
    moment equations, which are exact for a linear drift: with mean e_j and covariance E_kk
    (a single unit variance), μ̇ = A e_j is column j and Σ̇ − b bᵀ = A E_kk + E_kk Aᵀ has
    column k of A off the diagonal and 2 A_kk on it, so each call gives two columns.
    """
    if d == 9:
        _, jac = _core.linearize(linear, t_s, np.zeros(d), np.zeros((d, d)))
        return np.asarray(jac)
    bb = _diffusion(linear, d)
    noise = np.outer(bb, bb)
    a = np.empty((d, d))
    for j in range(0, d, 2):
        mean = np.zeros(d)
        mean[j] = 1.0
        cov = np.zeros((d, d))
        k = j + 1 if j + 1 < d else None
        if k is not None:
            cov[k, k] = 1.0
        dm, dc = _core.moment_rhs(linear, t_s, mean, cov)
        a[:, j] = dm
        if k is not None:
            col = np.asarray(dc)[:, k] - noise[:, k]
            col[k] *= 0.5
            a[:, k] = col
    return a


#: At most this many times at which Vanmarcke's δ(t) is computed (linear in t between them).
BANDWIDTH_NODES: int = 101


def _bandwidth(params: Params, lin: LinearResponse) -> FloatArray:
    """Vanmarcke's δ(t) = √(1 − λ₁²/(λ₀λ₂)) of the frozen-coefficient stationary spectrum.

    The frozen system is the lateral, EA-free linear one (u_M, u̇_M removed) at L(t), V(t):
    ``cablers.linearize`` of ``params`` with EA = 0. δ is computed at ≤ BANDWIDTH_NODES times
    evenly spread over the output times (one when the car is parked) and interpolated
    linearly in t; it varies with L(t) only slowly.
    """
    labs = lin.labels
    axial = [i for i, lab in enumerate(labs) if lab in ("u_M", "u_M_dot")]
    if np.any(lin.h[:, axial] != 0.0):
        raise ValueError(
            f"clumping='vanmarcke' needs the spectrum of the response {lin.name!r}, but u_M is "
            "driven only through the stretching nonlinearity and its axial mode is undamped "
            "(no stationary spectrum); use clumping='poisson'"
        )
    keep = [i for i in range(len(labs)) if i not in axial]
    linear = params.replace(rope_axial_stiffness_n=0.0)
    n = lin.t_s.size
    if params.travel is None:
        parked = params.speed_m_per_s == 0.0 and params.acceleration_m_per_s2 == 0.0
    else:
        (v_lo, _), (v_hi, _) = params.travel.extremes(0.0, params.duration_s, 1)
        parked = v_lo == 0.0 and v_hi == 0.0
    count = 1 if parked else min(n, BANDWIDTH_NODES)
    nodes = np.unique(np.round(np.linspace(0, n - 1, count)).astype(np.intp))
    a = np.empty((nodes.size, len(keep), len(keep)))
    for k, i in enumerate(nodes):
        a[k] = _linear_drift_matrix(linear, float(lin.t_s[i]), len(labs))[np.ix_(keep, keep)]
    b = _diffusion(params, len(labs))[keep]
    h = lin.h[nodes][:, keep]
    lam0, lam1, lam2, undamped = _spectral_moments(a, b, h)
    good = (lam0 > 0.0) & (lam2 > 0.0) & ~undamped
    ratio = np.where(good, lam1 * lam1, 0.0) / np.where(good, lam0 * lam2, 1.0)
    delta = np.where(good, np.sqrt(np.clip(1.0 - ratio, 0.0, 1.0)), 0.0)
    if nodes.size == 1:
        return np.full(n, float(delta[0]))
    return np.asarray(np.interp(lin.t_s, lin.t_s[nodes], delta))


# --------------------------------------------------------------------------------------------
# Monte Carlo counts (the container the Rust counts will fill; a NumPy reference counter)
# --------------------------------------------------------------------------------------------


def _clopper_pearson(k: FloatArray, n: int, confidence: float) -> FloatArray:
    from scipy.stats import beta

    alpha = 1.0 - confidence
    lo = np.where(k > 0, beta.ppf(alpha / 2, np.maximum(k, 1), n - k + 1), 0.0)
    hi = np.where(k < n, beta.ppf(1 - alpha / 2, k + 1, np.maximum(n - k, 1)), 1.0)
    return np.stack([lo, hi], axis=-1)


@dataclass(frozen=True)
class CrossingCounts(HtmlRepr):
    """Crossing counts and first passages of one response over Monte Carlo paths.

    Counting rule (the same as :func:`exceedance`): a step (t_k, t_{k+1}] holds an up-crossing of
    b if y_k ≤ b < y_{k+1}; ``two_sided`` also counts the down-crossings of −b
    (y_k ≥ −b > y_{k+1}). A path's first passage is the first time with y > b (|y| > b if
    two-sided), t = 0 included, interpolated linearly inside the step.

    Attributes
    ----------
    response, depth_m, two_sided : what was counted.
    levels_m : (m,) levels b.
    n_paths : number of paths.
    mean_count : (m,) mean number of crossings over the run; ``mean_count_stderr`` its standard
        error (sample std / √n_paths).
    first_passage_probability : (m,) fraction of paths that exceeded b at some time.
    first_passage_ci : (m, 2) its Clopper–Pearson (binomial) interval at ``confidence``.
    first_passage_times_s : (n_paths, m) time of the first passage, NaN if none.
    t_s, mean_cumulative_count : optional (n,) times and (n, m) mean number of crossings up to
        each time.
    """

    response: str
    depth_m: float | None
    two_sided: bool
    levels_m: FloatArray
    n_paths: int
    mean_count: FloatArray
    mean_count_stderr: FloatArray
    first_passage_probability: FloatArray
    first_passage_ci: FloatArray
    first_passage_times_s: FloatArray
    confidence: float = 0.95
    t_s: FloatArray | None = None
    mean_cumulative_count: FloatArray | None = None

    def __post_init__(self) -> None:
        _freeze(self)

    @classmethod
    def from_paths(
        cls,
        t_s: ArrayLike,
        paths: ArrayLike,
        levels_m: ArrayLike,
        *,
        two_sided: bool = True,
        response: str = "",
        depth_m: float | None = None,
        confidence: float = 0.95,
    ) -> CrossingCounts:
        """Count the crossings of sampled paths ``paths`` (n_paths, n) on the times ``t_s`` (n,)."""
        t = _float_array("t_s", t_s, 1)
        y = _float_array("paths", paths, 2)
        levels = _check_levels(levels_m)
        if y.shape[1] != t.size:
            raise ValueError(f"`paths` has {y.shape[1]} columns for {t.size} times")
        n = y.shape[0]
        counts = np.empty((n, levels.size))
        cumulative = np.zeros((t.size, levels.size))
        first = np.full((n, levels.size), np.nan)
        for j, b in enumerate(levels):
            steps = (y[:, :-1] <= b) & (y[:, 1:] > b)
            if two_sided:
                steps = steps | ((y[:, :-1] >= -b) & (y[:, 1:] < -b))
            counts[:, j] = steps.sum(axis=1)
            cumulative[1:, j] = np.cumsum(steps.mean(axis=0))
            above = (np.abs(y) > b) if two_sided else (y > b)
            hit = above.any(axis=1)
            k = np.argmax(above, axis=1)
            times = np.where(hit, t[k], np.nan)
            inner = hit & (k > 0)
            rows = np.flatnonzero(inner)
            kk = k[rows]
            y0, y1 = y[rows, kk - 1], y[rows, kk]
            barrier = np.where(y1 > b, b, -b)
            frac = np.clip((barrier - y0) / np.where(y1 != y0, y1 - y0, 1.0), 0.0, 1.0)
            times[rows] = t[kk - 1] + frac * (t[kk] - t[kk - 1])
            first[:, j] = times
        hits = np.sum(np.isfinite(first), axis=0).astype(np.float64)
        stderr = (
            counts.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(levels.size, np.nan)
        )
        return cls(
            response=response,
            depth_m=depth_m,
            two_sided=bool(two_sided),
            levels_m=levels,
            n_paths=n,
            mean_count=counts.mean(axis=0),
            mean_count_stderr=stderr,
            first_passage_probability=hits / n,
            first_passage_ci=_clopper_pearson(hits, n, confidence),
            first_passage_times_s=first,
            confidence=confidence,
            t_s=t,
            mean_cumulative_count=cumulative,
        )


# --------------------------------------------------------------------------------------------
# The result and the entry point
# --------------------------------------------------------------------------------------------


def _check_levels(levels_m: ArrayLike) -> FloatArray:
    try:
        raw = np.atleast_1d(np.asarray(levels_m, dtype=np.float64))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"levels_m must be real numbers: {exc}") from None
    if raw.ndim != 1 or raw.size == 0:
        raise ValueError(
            f"invalid `levels_m` with shape {raw.shape}: must be a non-empty 1-D array"
        )
    bad = np.flatnonzero(~np.isfinite(raw) | (raw < 0.0))
    if bad.size:
        raise ValueError(
            f"invalid `levels_m` entry {raw[bad[0]]} (index {bad[0]}): levels must be finite and "
            "≥ 0 (two-sided levels are ±b)"
        )
    return np.ascontiguousarray(raw)


@dataclass(frozen=True)
class _Moments:
    """Means and (co)variances of (y, ẏ) over time."""

    mean_y: FloatArray
    var_y: FloatArray
    mean_v: FloatArray
    var_v: FloatArray
    cov_yv: FloatArray

    def __post_init__(self) -> None:
        _freeze(self)


def _vanmarcke_factor(r: FloatArray, delta_e: FloatArray, c: float) -> FloatArray:
    """[1 − exp(−c δ_e r)] / [1 − exp(−r²/2)], with r floored at _R_FLOOR."""
    rf = np.maximum(np.nan_to_num(r, nan=_R_FLOOR, posinf=1e150, neginf=_R_FLOOR), _R_FLOOR)
    return np.asarray(-np.expm1(-c * delta_e * rf) / -np.expm1(-0.5 * rf * rf))


@dataclass(frozen=True)
class _Curves:
    rate: FloatArray
    expected: FloatArray
    pointwise: FloatArray
    lower: FloatArray
    upper: FloatArray
    probability: FloatArray


@dataclass(frozen=True)
class _SideNodes:
    """One barrier (up-crossings of b by sign·y) at the output times, (n, m) each."""

    z: FloatArray  # (b − sign·μ_y)/σ_y; ±inf where σ_y = 0
    phi: FloatArray  # φ(z), 0 where |z| ≥ 37
    smooth: FloatArray  # ν/φ(z) = max(B, 0)/σ_y (on the nodes of active intervals, else 0)
    mc: FloatArray  # m_c, the conditional mean of sign·ẏ given y = b (dz/dt = −m_c/σ_y)
    sy: FloatArray  # σ_y, (n, 1)
    sc: FloatArray  # σ_c, (n, 1)
    cdf: FloatArray  # Φ(z)
    ccdf: FloatArray  # Φ(−z) = P(sign·y > b)
    active: BoolArray  # (n − 1, m) intervals where the rate is not negligible


def _side_nodes(pr: _Prepared, mo: _Moments, levels: FloatArray, sign: float) -> _SideNodes:
    n, m = mo.mean_y.size, levels.size
    dist = levels[None, :] - sign * mo.mean_y[:, None]
    with np.errstate(over="ignore", invalid="ignore"):
        z = dist * pr.inv_sy
    random = np.broadcast_to(pr.random, (n, m))
    if float(np.max(np.abs(dist), initial=0.0)) * float(np.max(pr.inv_sy, initial=0.0)) > 1e300:
        random = random & np.isfinite(z)  # overflow of z (σ_y tiny against |b − μ_y|)
    # σ_y = 0 (usually only t = 0): z = ±inf on the side of the level the mean is.
    fixed = np.flatnonzero(~pr.random[:, 0])
    if fixed.size or not random.all():
        z = np.where(random, z, np.where(dist >= 0.0, np.inf, -np.inf))
    above = z > 0.0
    live = np.abs(z) < _Z_ACTIVE
    active = live[:-1] | live[1:] | (above[:-1] != above[1:])
    at_node = np.zeros((n, m), dtype=bool)
    at_node[:-1] = active
    at_node[1:] |= active
    flat = np.flatnonzero(at_node & random)
    rows = flat // m
    cdf = above.astype(np.float64)
    ccdf = 1.0 - cdf
    phi = np.zeros((n, m))
    smooth = np.zeros((n, m))
    mcs = np.zeros((n, m))
    if flat.size:
        zl = z.ravel()[flat]

        def per(name: str) -> FloatArray:
            return np.asarray(np.broadcast_to(getattr(pr, name), (n, 1))[:, 0][rows])

        mc = sign * per("mean_v") + per("slope") * zl
        u = np.clip(mc * per("inv_sc"), -_Z_LIVE, _Z_LIVE)
        bracket = per("sc") * np.exp(-0.5 * u * u) / _SQRT_2PI + mc * _phi_cdf(u)
        sharp = per("sharp")
        if sharp.any():
            bracket = np.where(sharp, mc, bracket)
        smooth.ravel()[flat] = np.maximum(bracket, 0.0) * per("inv_sy")
        mcs.ravel()[flat] = mc
        # φ(z), set to 0 beyond |z| = 20 (the clip keeps exp away from its slow underflow).
        zlive = np.clip(zl, -_Z_ACTIVE, _Z_ACTIVE)
        phi.ravel()[flat] = np.exp(-0.5 * zlive * zlive) * (np.abs(zl) < _Z_ACTIVE) / _SQRT_2PI
        # The smaller of Φ(z), Φ(−z), accurate in the tail; the other is 1 − it.
        small = _phi_cdf(-np.abs(zl))
        neg = zl < 0.0
        flip = 1.0 - 2.0 * small
        cdf.ravel()[flat] = small + ~neg * flip
        ccdf.ravel()[flat] = small + neg * flip
    sy = np.sqrt(np.maximum(mo.var_y, 0.0))[:, None]
    sc = np.ascontiguousarray(np.broadcast_to(pr.sc, (n, 1)))
    return _SideNodes(z, phi, smooth, mcs, sy, sc, cdf, ccdf, active)


@dataclass(frozen=True)
class _Quadrature:
    """The interval integrals ∫ φ(z) w F(z) dt of one barrier, w = ν/φ(z) and F an optional
    factor of z (Vanmarcke's), on the active intervals ``index`` (flat in (n − 1, m); node
    (k, j) has the same flat index in (n, m), node (k + 1, j) that + m): c₀ w₀F₀ + c₁ w₁F₁,
    plus ``value`` F(z*) on the intervals ``centroid`` (positions in ``index``)."""

    index: IntArray
    c0: FloatArray
    c1: FloatArray
    centroid: IntArray
    rows: IntArray  # the output interval of each centroid entry
    value: FloatArray
    zstar: FloatArray
    shape: tuple[int, int]

    def integrate(
        self, sn: _SideNodes, delta_e: FloatArray | None = None, c: float = 0.0
    ) -> FloatArray:
        """With ``delta_e`` (n, 1) the integrand carries Vanmarcke's factor F(r = z; δ_e, c)."""
        if delta_e is None:
            weight, extra = sn.smooth, self.value
        else:
            weight = sn.smooth * _vanmarcke_factor(sn.z, delta_e, c)
            de = delta_e[self.rows, 0]
            extra = self.value * _vanmarcke_factor(self.zstar, de, c)
        flat = weight.ravel()
        i = self.index
        vals = self.c0 * flat[i] + self.c1 * flat[i + self.shape[1]]
        vals[self.centroid] += extra
        out = np.zeros(self.shape)
        out.ravel()[i] = np.maximum(vals, 0.0)
        return out


#: Intervals where z = (b ∓ μ_y)/σ_y moves by at least this, monotonically, are integrated in z.
Z_FORM_MIN_DZ: float = 0.3
#: A move of z by at least this within one output step is a sweep through the level.
SWEEP_DZ: float = 2.0


def _quadrature(sn: _SideNodes, pr: _Prepared, sign: float, t_s: FloatArray) -> _Quadrature:
    """∫ ν dt = ∫ φ(z) w dt over each output interval, w = ν/φ(z) = max(B, 0)/σ_y. Each rule
    integrates φ exactly, with z linear in t inside the interval and
    A₀ = ∫₀¹ φ(z₀ + θΔz) dθ = (Φ(z₁) − Φ(z₀))/Δz,
    A₁ = ∫₀¹ θ φ(z₀ + θΔz) dθ = [φ(z₀) − φ(z₁) − z₀ (Φ(z₁) − Φ(z₀))]/Δz²:

    - z-form, where z moves by ≥ 0.3, in the direction both end velocities give, and
      |m_c| ≥ σ_c at both ends (a mean, or a growing σ_y, sweeping z through the level):
      since dz/dt = −m_c/σ_y exactly, ν dt = φ(z) G |dz| with G = w σ_y/|m_c| (→ 1 in the
      crossing direction as σ_c → 0); G linear in z gives I = |Δz| [G₀ A₀ + (G₁ − G₀) A₁];
    - centroid rule elsewhere: I = Δt A₀ w(θ*) at the φ-centroid θ* = A₁/A₀, with w built
      from μ_ẏ, Cov(y, ẏ)/σ_y, σ_c and σ_y interpolated linearly in t and z(θ*) (for w linear
      in θ this is the product trapezoid Δt [w₀ A₀ + (w₁ − w₀) A₁]; interpolating the
      ingredients keeps the velocity's sign right where the mean turns inside the step; in a
      sweep, |Δz| ≥ 2, whose θ* velocity contradicts the direction of z, the mean turned inside
      the step and the interval keeps only the caller's floor, the rise of P(±y > b));
    - the ordinary trapezoid where |Δz|(1 + |z̄|) < 1e-2 or an end has σ_y = 0.
    """
    n, m = sn.z.shape
    i0 = np.flatnonzero(sn.active)
    i1 = i0 + m
    k = i0 // m
    dt = (t_s[1:] - t_s[:-1])[k]
    z, phi = sn.z.ravel(), sn.phi.ravel()
    z0, z1, p0, p1 = z[i0], z[i1], phi[i0], phi[i1]
    c0, c1 = 0.5 * dt * p0, 0.5 * dt * p1
    centroid = rows = np.zeros(0, dtype=np.intp)
    value = zstar = np.zeros(0)
    with np.errstate(invalid="ignore"):
        dz = z1 - z0  # NaN/inf where an end has σ_y = 0 (those stay trapezoids)
        zbar = z0 + 0.5 * dz
        sel = np.flatnonzero(np.abs(dz) * (1.0 + np.abs(zbar)) >= 1e-2)
    if sel.size:
        j0, j1, ks = i0[sel], i1[sel], k[sel]
        d, zb, z0s = dz[sel], zbar[sel], z0[sel]
        # Φ(z₁) − Φ(z₀) from the tail that does not cancel.
        cdf, ccdf = sn.cdf.ravel(), sn.ccdf.ravel()
        diff = np.where(zb > 0.0, ccdf[j0] - ccdf[j1], cdf[j1] - cdf[j0])
        a0 = diff / d
        a1 = (p0[sel] - p1[sel] - z0s * diff) / (d * d)
        mc = sn.mc.ravel()
        mc0, mc1 = mc[j0], mc[j1]
        m0, m1 = np.abs(mc0), np.abs(mc1)
        sy, sc = sn.sy[:, 0], sn.sc[:, 0]
        sy0, sy1, sc0, sc1 = sy[ks], sy[ks + 1], sc[ks], sc[ks + 1]
        # m_c > 0 moves z down (dz/dt = −m_c/σ_y): the ends agree with each other and with Δz,
        # and the velocity part dominates (|m_c| ≥ σ_c), so G is nearly constant.
        zform = (
            (mc0 * mc1 > 0.0)
            & (mc0 * d < 0.0)
            & (m0 >= sc0)
            & (m1 >= sc1)
            & (np.abs(d) >= Z_FORM_MIN_DZ)
        )
        zf = np.flatnonzero(zform)
        pos = sel[zf]
        c0[pos] = np.abs(d[zf]) * sy0[zf] / m0[zf] * (a0[zf] - a1[zf])
        c1[pos] = np.abs(d[zf]) * sy1[zf] / m1[zf] * a1[zf]
        ce = np.flatnonzero(~zform)
        if ce.size:
            kc = ks[ce]
            theta = np.clip(a1[ce] / np.where(a0[ce] > 0.0, a0[ce], 1.0), 0.0, 1.0)

            def lerp(col: FloatArray) -> FloatArray:
                c = np.broadcast_to(col, (n, 1))[:, 0]
                return np.asarray(c[kc] + theta * (c[kc + 1] - c[kc]))

            zs = z0s[ce] + theta * d[ce]
            mcs = sign * lerp(pr.mean_v) + lerp(pr.slope) * zs
            scs, sys_ = lerp(sn.sc), lerp(sn.sy)
            sharp = scs <= 1e-12 * (np.abs(mcs) + sc0[ce] + sc1[ce])
            u = np.clip(mcs / np.where(sharp, 1.0, scs), -_Z_LIVE, _Z_LIVE)
            bracket = np.where(
                sharp,
                mcs,
                scs * np.exp(-0.5 * u * u) / _SQRT_2PI + mcs * _phi_cdf(u),
            )
            # In a sweep (|Δz| ≥ 2) the velocity at θ* must move z the way it went (m_c Δz < 0);
            # otherwise the mean turned inside the step and z(t) is not monotone: no linear
            # picture places the crossing, and only the floor (the rise of P) is kept.
            turned = (np.abs(d[ce]) >= SWEEP_DZ) & (mcs * d[ce] >= 0.0)
            bracket = np.where(turned, 0.0, bracket)
            centroid = sel[ce]
            c0[centroid] = 0.0
            c1[centroid] = 0.0
            value = dt[centroid] * a0[ce] * np.maximum(bracket, 0.0) / sys_
            zstar = zs
            rows = kc
    return _Quadrature(i0, c0, c1, centroid, rows, value, zstar, (n - 1, m))


def _curves(
    mo: _Moments,
    t_s: FloatArray,
    levels: FloatArray,
    two_sided: bool,
    clumping: str,
    delta: FloatArray | None,
) -> _Curves:
    pr = _prepare(*(x[:, None] for x in (mo.mean_y, mo.var_y, mo.mean_v, mo.var_v, mo.cov_yv)))
    n, m = t_s.size, levels.size
    rate = np.zeros((n, m))
    pointwise = np.zeros((n, m))
    crossings = np.zeros((max(n - 1, 0), m))
    hazard = np.zeros_like(crossings)
    delta_e = None if delta is None else (delta**VANMARCKE_EXPONENT)[:, None]
    c = math.sqrt(math.pi / 2.0) if two_sided else math.sqrt(2.0 * math.pi)
    for sign in (1.0, -1.0) if two_sided else (1.0,):
        sn = _side_nodes(pr, mo, levels, sign)
        rate += sn.phi * sn.smooth
        pointwise += sn.ccdf
        if n < 2:
            continue
        # E[N] over an interval is at least the rise of P(sign·y > b) over it (the bound
        # P(y(t₁) > b) ≤ P(y(t₀) > b) + E[N(t₀, t₁)]); the floor keeps the quadrature above it.
        rise = np.maximum(sn.ccdf[1:] - sn.ccdf[:-1], 0.0)
        quad = _quadrature(sn, pr, sign, t_s)
        crossings += np.maximum(quad.integrate(sn), rise)
        if delta_e is not None:
            hazard += quad.integrate(sn, delta_e, c)
    pointwise = np.minimum(pointwise, 1.0)
    expected = np.zeros((n, m))
    if n > 1:
        np.cumsum(crossings, axis=0, out=expected[1:])
    p0 = pointwise[0]
    lower = np.maximum.accumulate(pointwise, axis=0)
    upper = np.maximum(np.minimum(p0[None, :] + expected, 1.0), lower)
    if clumping == "poisson":
        exponent = expected
    else:
        exponent = np.zeros((n, m))
        if n > 1:
            np.cumsum(hazard, axis=0, out=exponent[1:])
    estimate = p0[None, :] + (1.0 - p0[None, :]) * -np.expm1(-exponent)
    probability = np.clip(estimate, lower, upper)
    return _Curves(rate, expected, pointwise, lower, upper, probability)


@dataclass(frozen=True)
class ExceedanceResult(HtmlRepr):
    """Crossing rates and first-passage probabilities of one response (docs/model §13).

    Attributes
    ----------
    response, depth_m, two_sided, clumping, unit : what was computed (levels and y in ``unit``).
    t_s : (n,) times [s]; levels_m : (m,) levels b ≥ 0.
    crossing_rate_per_s : (n, m) Rice's mean rate ν of crossings (up-crossings of b, plus the
        down-crossings of −b if two-sided) [1/s].
    expected_crossings : (n, m) E[N(t)] = ∫₀ᵗ ν dt (see *Quadrature* below).
    exceedance_probability : (n, m) P(|y(t)| > b) (P(y(t) > b) if one-sided).
    first_passage_lower_bound : (n, m) max_{s≤t} P(|y(s)| > b) over the output times, a
        rigorous lower bound of P_f(t).
    first_passage_bound : (n, m) the upper bound P₀ + E[N(t)], P₀ = P(|y(0)| > b), clipped to
        ≤ 1, and raised to the lower bound where the quadrature would put it below (it never
        does by more than round-off, see below).
    first_passage_probability : (n, m) the estimate of P_f(t) chosen by ``clumping``, clipped
        into [lower bound, bound] (both are rigorous for a Gaussian y, so an estimate outside
        them is known to be wrong).
    mean_y, std_y, mean_ydot, std_ydot, correlation : (n,) the moments of (y, ẏ).
    bandwidth : (n,) Vanmarcke's δ(t) (``clumping="vanmarcke"``), else ``None``.
    monte_carlo : optional :class:`CrossingCounts` of the same response and levels.

    The estimates (docs/model §13), with P₀ = P(|y(0)| > b) (0 when starting from rest below b):

    - ``"poisson"``: P_f(t) = 1 − (1 − P₀) exp(−E[N(t)]).
    - ``"vanmarcke"`` (E. H. Vanmarcke, On the distribution of the first-passage time for
      normal stationary random processes, J. Appl. Mech. 42 (1975) 215–220, with his empirical
      δ_e = δ^1.2): P_f(t) = 1 − (1 − P₀) exp(−∫₀ᵗ α ds), with the hazard summed over the
      barriers α = Σ_± ν_± [1 − exp(−c δ_e r_±)] / [1 − exp(−r_±²/2)], where ν₊ is the
      up-crossing rate of b, ν₋ the down-crossing rate of −b, r_± = (b ∓ μ_y)/σ_y, and
      c = √(π/2) two-sided (Vanmarcke's double barrier) or c = √(2π) one-sided (ν₊ only).
      For a zero-mean stationary process this is exactly Vanmarcke's
      α = 2ν₀ e^{−r²/2} [1 − exp(−√(π/2) δ_e r)] / [1 − e^{−r²/2}], ν₀ = σ_ẏ/(2πσ_y).
      δ(t) = √(1 − λ₁²/(λ₀λ₂)), λ_i = ∫|ω|^i S_y(ω) dω, is the bandwidth of the stationary
      spectrum of y with the coefficients frozen at L(t) (the lateral, EA-free linear system;
      the λ_i in closed form from its poles and residues), while ν and r come from the actual,
      time-varying moments. The factor exceeds 1 for r ≲ 1 and grows as 2cδ_e/r when the mean
      reaches a barrier (r is floored at 1e-3); the upper bound then caps P_f. It is an
      estimate: the frozen spectrum is narrower than that of a transient, so it tends to
      over-correct (too low P_f) on a short passage through resonance.

    Quadrature: between output times, z = (b ∓ μ_y)/σ_y and ν/φ(z) are taken linear in t and
    φ(z) is integrated exactly (a product trapezoid), so a mean that sweeps through a level
    faster than σ_y per output step (a near-deterministic crossing) is still counted. Each
    interval's E[N] is floored at the rise of P(±y > b) over it, which E[N] must exceed
    (P(y(t₁) > b) ≤ P(y(t₀) > b) + E[N(t₀, t₁)]).
    """

    response: str
    depth_m: float | None
    two_sided: bool
    clumping: str
    unit: str
    t_s: FloatArray
    levels_m: FloatArray
    crossing_rate_per_s: FloatArray
    expected_crossings: FloatArray
    exceedance_probability: FloatArray
    first_passage_lower_bound: FloatArray
    first_passage_bound: FloatArray
    first_passage_probability: FloatArray
    mean_y: FloatArray
    std_y: FloatArray
    mean_ydot: FloatArray
    std_ydot: FloatArray
    correlation: FloatArray
    bandwidth: FloatArray | None = None
    monte_carlo: CrossingCounts | None = None
    _moments: _Moments | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        _freeze(self)

    def _curves(self, levels: FloatArray) -> _Curves:
        assert self._moments is not None
        return _curves(
            self._moments, self.t_s, levels, self.two_sided, self.clumping, self.bandwidth
        )

    def final_probability(
        self, levels_m: ArrayLike, estimate: Estimate = "probability"
    ) -> FloatArray:
        """P_f over the whole run (the estimate, or the upper ``"bound"``) at any levels."""
        levels = _check_levels(levels_m)
        curves = self._curves(levels)
        if estimate not in ("probability", "bound"):
            raise ValueError(f"invalid `estimate` = {estimate!r}: 'probability' or 'bound'")
        values = curves.probability if estimate == "probability" else curves.upper
        return np.asarray(values[-1])

    def design_level(self, probability: float, estimate: Estimate = "probability") -> float:
        """The level b whose first-passage probability over the run equals ``probability``.

        ``estimate="probability"`` uses :attr:`first_passage_probability`'s estimate,
        ``"bound"`` the upper bound (a conservative level). Found by a scan for the highest
        level where the curve falls through ``probability``, then ``scipy.optimize.brentq``.

        Raises ``ValueError`` if ``probability`` is not in (0, 1), is below
        ``MIN_DESIGN_PROBABILITY`` (the curves resolve tails to |b ∓ μ_y| < 20 σ_y only), or no
        level reaches it.
        """
        from scipy.optimize import brentq

        p = _real("probability", probability)
        if not (0.0 < p < 1.0):
            raise ValueError(f"invalid `probability` = {p}: must lie in (0, 1)")
        if p < MIN_DESIGN_PROBABILITY:
            raise ValueError(
                f"invalid `probability` = {p}: below {MIN_DESIGN_PROBABILITY:g} the Gaussian "
                "tails are not resolved (levels beyond 20 σ_y are not integrated)"
            )
        assert self._moments is not None
        mo = self._moments
        scale = float(np.max(np.abs(mo.mean_y) + np.sqrt(np.maximum(mo.var_y, 0.0))))
        if scale == 0.0:
            raise ValueError(
                f"the response {self.response!r} is identically 0: no level has "
                f"first-passage probability {p}"
            )
        top = float(np.max(np.abs(mo.mean_y) + 12.0 * np.sqrt(np.maximum(mo.var_y, 0.0))))
        grid = np.linspace(0.0, top, 49)
        values = self.final_probability(grid, estimate)
        while values[-1] >= p and top < 1e6 * scale:
            top *= 2.0
            grid = np.linspace(0.0, top, 49)
            values = self.final_probability(grid, estimate)
        if values[0] < p:
            raise ValueError(
                f"no level has first-passage probability {p}: the largest ({estimate}) is "
                f"{values[0]:.6g}, at b = 0"
            )
        above = np.flatnonzero(values >= p)
        i = int(above[-1])
        if i + 1 >= grid.size:
            raise ValueError(
                f"no level up to {top:.6g} {self.unit} has first-passage probability as low as {p}"
            )

        def f(b: float) -> float:
            return float(self.final_probability(np.array([b]), estimate)[0]) - p

        return float(brentq(f, grid[i], grid[i + 1], xtol=1e-12 * top, rtol=1e-12))

    def with_monte_carlo(self, counts: CrossingCounts) -> ExceedanceResult:
        """A copy holding Monte Carlo ``counts`` of the same response, levels and counting."""
        if counts.response and counts.response != self.response:
            raise ValueError(
                f"the counts are of {counts.response!r}, this result of {self.response!r}"
            )
        if counts.two_sided != self.two_sided:
            raise ValueError(
                f"the counts are {'two' if counts.two_sided else 'one'}-sided, this result "
                f"{'two' if self.two_sided else 'one'}-sided"
            )
        if counts.levels_m.shape != self.levels_m.shape or not np.allclose(
            counts.levels_m, self.levels_m, rtol=1e-12, atol=0.0
        ):
            raise ValueError("the counts are at other levels than this result")
        return dataclasses.replace(self, monte_carlo=counts)

    def to_xarray(self) -> Any:
        """An xarray Dataset over (t_s, level_m); units and settings in ``attrs``."""
        import xarray as xr

        both = ("t_s", "level_m")
        unit = self.unit
        data: dict[str, Any] = {
            "crossing_rate_per_s": (both, self.crossing_rate_per_s, {"units": "1/s"}),
            "expected_crossings": (both, self.expected_crossings, {"units": "-"}),
            "exceedance_probability": (both, self.exceedance_probability, {"units": "-"}),
            "first_passage_lower_bound": (both, self.first_passage_lower_bound, {"units": "-"}),
            "first_passage_bound": (both, self.first_passage_bound, {"units": "-"}),
            "first_passage_probability": (both, self.first_passage_probability, {"units": "-"}),
            "mean_y": ("t_s", self.mean_y, {"units": unit}),
            "std_y": ("t_s", self.std_y, {"units": unit}),
            "mean_ydot": ("t_s", self.mean_ydot, {"units": f"{unit}/s"}),
            "std_ydot": ("t_s", self.std_ydot, {"units": f"{unit}/s"}),
            "correlation": ("t_s", self.correlation, {"units": "-"}),
        }
        if self.bandwidth is not None:
            data["bandwidth"] = ("t_s", self.bandwidth, {"units": "-"})
        return xr.Dataset(
            data,
            coords={
                "t_s": ("t_s", self.t_s, {"units": "s"}),
                "level_m": ("level_m", self.levels_m, {"units": unit}),
            },
            attrs={
                "response": self.response,
                "depth_m": "" if self.depth_m is None else self.depth_m,
                "two_sided": int(self.two_sided),
                "clumping": self.clumping,
            },
        )

    def figure(self, counts: CrossingCounts | None = None) -> Any:
        """(a) P_f(t) (solid) with its bound (dashed) per level; (b) P_f over the run against
        the level, with the Monte Carlo fractions and their intervals if ``counts`` (or
        :attr:`monte_carlo`) is given. Returns a matplotlib ``Figure``."""
        from matplotlib.figure import Figure

        counts = counts if counts is not None else self.monte_carlo
        fig = Figure(figsize=(10.0, 4.2), layout="constrained")
        ax_t, ax_b = fig.subplots(1, 2)
        colors = [f"C{i % 10}" for i in range(self.levels_m.size)]
        for j, b in enumerate(self.levels_m):
            ax_t.plot(
                self.t_s,
                self.first_passage_probability[:, j],
                color=colors[j],
                label=f"b = {b:.4g} {self.unit}",
            )
            ax_t.plot(
                self.t_s,
                self.first_passage_bound[:, j],
                color=colors[j],
                linestyle="--",
                linewidth=0.9,
            )
        ax_t.set_xlabel("time $t$ [s]")
        ax_t.set_ylabel("first-passage probability")
        ax_t.set_title(
            f"(a) P_f(t), {self.clumping} (dashed: bound)", loc="left", fontsize="medium"
        )
        ax_t.set_ylim(0.0, 1.02)
        ax_t.legend(fontsize="small")
        assert self._moments is not None
        top = max(
            float(np.max(self.levels_m)), float(np.max(np.abs(self.mean_y) + 5.0 * self.std_y))
        )
        grid = np.linspace(0.0, top if top > 0 else 1.0, 200)
        ax_b.semilogy(
            grid,
            np.maximum(self.final_probability(grid), 1e-12),
            color="black",
            label=f"estimate ({self.clumping})",
        )
        ax_b.semilogy(
            grid,
            np.maximum(self.final_probability(grid, "bound"), 1e-12),
            color="black",
            linestyle="--",
            label="upper bound",
        )
        if counts is not None:
            p = counts.first_passage_probability
            ci = counts.first_passage_ci
            ax_b.errorbar(
                counts.levels_m,
                p,
                yerr=[p - ci[:, 0], ci[:, 1] - p],
                fmt="o",
                color="#d62728",
                label=f"Monte Carlo ({counts.n_paths} paths)",
            )
        ax_b.set_xlabel(f"level $b$ [{self.unit}]")
        ax_b.set_ylabel("P_f over the run")
        ax_b.set_ylim(1e-6, 1.5)
        ax_b.set_title(f"(b) {self.response}", loc="left", fontsize="medium")
        ax_b.legend(fontsize="small")
        for ax in (ax_t, ax_b):
            ax.grid(True, linewidth=0.4, alpha=0.5)
        return fig


def comparison_table(results: Sequence[ExceedanceResult], counts: CrossingCounts) -> str:
    """A Markdown table of the estimates over the run against Monte Carlo, per level: E[N]
    (Rice) and the Monte Carlo mean count ± its standard error, P_f from Monte Carlo with its
    interval, then P_f of each result (e.g. Poisson and Vanmarcke) and the bound."""
    if not results:
        raise ValueError("comparison_table needs at least one ExceedanceResult")
    for r in results:
        r.with_monte_carlo(counts)  # same response, levels and counting
    ref = results[0]
    unit = ref.unit
    pct = f"{100 * counts.confidence:g} %"
    head = [f"level [{unit}]", "E[N] Rice", "E[N] MC ± SE", f"P_f MC [{pct}]"]
    head += [f"P_f {r.clumping}" for r in results] + ["bound"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for j, b in enumerate(ref.levels_m):
        lo, hi = counts.first_passage_ci[j]
        cells = [
            f"{b:.4g}",
            f"{ref.expected_crossings[-1, j]:.4g}",
            f"{counts.mean_count[j]:.4g} ± {counts.mean_count_stderr[j]:.2g}",
            f"{counts.first_passage_probability[j]:.4g} [{lo:.3g}, {hi:.3g}]",
        ]
        cells += [f"{r.first_passage_probability[-1, j]:.4g}" for r in results]
        cells.append(f"{ref.first_passage_bound[-1, j]:.4g}")
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def exceedance(
    moment_solution: Any,
    response: str,
    levels_m: ArrayLike,
    *,
    depth_m: float | None = None,
    two_sided: bool = True,
    clumping: Clumping = "poisson",
) -> ExceedanceResult:
    """Crossing rates, expected crossings and first-passage probabilities (docs/model §13).

    Parameters
    ----------
    moment_solution : a :class:`cablers.MomentSolution` (or any Gaussian result with ``t_s``,
        ``mean``, ``cov``, ``labels`` and ``params``, e.g. a MonteCarloResult's statistics).
    response : one of :func:`responses` (``moment_solution.params``).
    levels_m : levels b ≥ 0, in the response's unit.
    depth_m : depth x below the top [m] for ``"rope"``; 0 < x ≤ L(t) at every output time.
    two_sided : count |y| > b (up-crossings of b and down-crossings of −b); else y > b.
    clumping : ``"poisson"`` or ``"vanmarcke"`` (see :class:`ExceedanceResult`).

    The rates are integrated between the solution's output times (see
    :class:`ExceedanceResult`): pass a grid that resolves the response's oscillation and the
    growth of its variance (e.g. ``t_eval_s`` every 0.05 s). Needs SciPy.

    Raises
    ------
    ValueError : unknown response (the valid ones are listed), ``depth_m`` outside (0, L(t)]
        at some output time (named), negative or non-finite levels, unknown ``clumping``, or a
        solution without the velocity components the response needs.
    TypeError : not a Gaussian solution.
    """
    for attr in ("t_s", "mean", "cov", "labels"):
        if not hasattr(moment_solution, attr):
            raise TypeError(
                "exceedance needs a Gaussian solution with t_s, mean, cov and labels (a "
                f"cablers.MomentSolution), got {type(moment_solution).__name__} without "
                f"`{attr}`"
            )
    params = getattr(moment_solution, "params", None)
    if params is None:
        raise ValueError("this solution was built without its params; the response is unknown")
    _check_params(params)
    if clumping not in ("poisson", "vanmarcke"):
        raise ValueError(f"invalid `clumping` = {clumping!r}: must be 'poisson' or 'vanmarcke'")
    if not isinstance(two_sided, bool | np.bool_):
        raise TypeError(f"two_sided must be a bool, got {type(two_sided).__name__}")
    name = _check_response(params, response)
    levels = _check_levels(levels_m)
    t_s = np.asarray(moment_solution.t_s, dtype=np.float64)
    mean = np.asarray(moment_solution.mean, dtype=np.float64)
    cov = np.asarray(moment_solution.cov, dtype=np.float64)
    lin = linear_response(params, name, t_s, depth_m=depth_m, labels=moment_solution.labels)
    h, g = lin.h, lin.velocity
    sh = np.einsum("tij,tj->ti", cov, h)
    sg = np.einsum("tij,tj->ti", cov, g)
    mo = _Moments(
        mean_y=np.einsum("ti,ti->t", h, mean),
        var_y=np.maximum(np.einsum("ti,ti->t", h, sh), 0.0),
        mean_v=np.einsum("ti,ti->t", g, mean),
        var_v=np.maximum(np.einsum("ti,ti->t", g, sg), 0.0),
        cov_yv=np.einsum("ti,ti->t", g, sh),
    )
    delta = _bandwidth(params, lin) if clumping == "vanmarcke" else None
    curves = _curves(mo, t_s, levels, bool(two_sided), clumping, delta)
    std_y, std_v = np.sqrt(mo.var_y), np.sqrt(mo.var_v)
    pos = (std_y > 0) & (std_v > 0)
    corr = np.clip(np.where(pos, mo.cov_yv, 0.0) / np.where(pos, std_y * std_v, 1.0), -1.0, 1.0)
    return ExceedanceResult(
        response=name,
        depth_m=lin.depth_m,
        two_sided=bool(two_sided),
        clumping=clumping,
        unit=lin.unit,
        t_s=t_s,
        levels_m=levels,
        crossing_rate_per_s=curves.rate,
        expected_crossings=curves.expected,
        exceedance_probability=curves.pointwise,
        first_passage_lower_bound=curves.lower,
        first_passage_bound=curves.upper,
        first_passage_probability=curves.probability,
        mean_y=mo.mean_y,
        std_y=std_y,
        mean_ydot=mo.mean_v,
        std_ydot=std_v,
        correlation=np.asarray(corr),
        bandwidth=delta,
        _moments=mo,
    )
