"""Rice's formula and the crossing curves E[N(t)], P_f(t) (docs/model §13)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cablers import _core
from cablers.exceedance._common import (
    _SQRT_2PI,
    _Z_LIVE,
    BoolArray,
    _freeze,
)
from cablers.results import FloatArray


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
    """Φ(x) (SciPy's ``ndtr``)."""
    from scipy.special import ndtr

    return np.asarray(ndtr(x))


def _bracket(sc: FloatArray, mc: FloatArray, u: FloatArray) -> FloatArray:
    """σ_c φ(u) + m_c Φ(u) with u = m_c/σ_c clipped at ±37 (Rice's bracket, docs/model §13);
    the clip changes φ and Φ by < 1e-297."""
    return np.asarray(sc * np.exp(-0.5 * u * u) / _SQRT_2PI + mc * _phi_cdf(u))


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
    bracket = _bracket(per("sc"), mc, u)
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


@dataclass(frozen=True)
class _Curves:
    rate: FloatArray
    expected: FloatArray
    pointwise: FloatArray
    lower: FloatArray
    upper: FloatArray
    probability: FloatArray


#: Intervals where z = (b ∓ μ_y)/σ_y moves by at least this, monotonically, are integrated in z
#: (the core's constant, rust/src/rice.rs).
Z_FORM_MIN_DZ: float = _core.RICE_Z_FORM_MIN_DZ
#: A move of z by at least this within one output step is a sweep through the level.
SWEEP_DZ: float = _core.RICE_SWEEP_DZ


def _curves(
    mo: _Moments,
    t_s: FloatArray,
    levels: FloatArray,
    two_sided: bool,
    clumping: str,
    delta: FloatArray | None,
) -> _Curves:
    """The crossing curves at the times ``t_s`` for the ``levels``, from the core
    (rust/src/rice.rs, the levels in parallel with the GIL released).

    Per level and barrier (up-crossings of b by y, and two-sided by −y), with
    z = (b ∓ μ_y)/σ_y and w = ν/φ(z) = max(B, 0)/σ_y, ∫ν dt = ∫φ(z) w dt over each output
    interval by a rule that integrates φ exactly, with z linear in t inside the interval and
    A₀ = ∫₀¹ φ(z₀ + θΔz) dθ = (Φ(z₁) − Φ(z₀))/Δz,
    A₁ = ∫₀¹ θ φ(z₀ + θΔz) dθ = [φ(z₀) − φ(z₁) − z₀ (Φ(z₁) − Φ(z₀))]/Δz²:

    - z-form, where z moves by ≥ ``Z_FORM_MIN_DZ``, in the direction both end velocities give,
      and |m_c| ≥ σ_c at both ends (a mean, or a growing σ_y, sweeping z through the level):
      since dz/dt = −m_c/σ_y exactly, ν dt = φ(z) G |dz| with G = w σ_y/|m_c| (→ 1 in the
      crossing direction as σ_c → 0); G linear in z gives I = |Δz| [G₀ A₀ + (G₁ − G₀) A₁];
    - centroid rule elsewhere: I = Δt A₀ w(θ*) at the φ-centroid θ* = A₁/A₀, with w built
      from μ_ẏ, Cov(y, ẏ)/σ_y, σ_c and σ_y interpolated linearly in t and z(θ*) (for w linear
      in θ this is the product trapezoid Δt [w₀ A₀ + (w₁ − w₀) A₁]; interpolating the
      ingredients keeps the velocity's sign right where the mean turns inside the step; in a
      sweep, |Δz| ≥ ``SWEEP_DZ``, whose θ* velocity contradicts the direction of z, the mean
      turned inside the step and the interval keeps only the floor below);
    - the ordinary trapezoid where |Δz|(1 + |z̄|) < 1e-2 or an end has σ_y = 0.

    Intervals with both ends beyond |z| = 20 on one side of the level are skipped. E[N] over
    an interval is at least the rise of P(±y > b) over it (P(y(t₁) > b) ≤ P(y(t₀) > b) +
    E[N(t₀, t₁)]); the integral is floored there. Then E[N(t)] is the cumulative sum, P_f(t)
    is bracketed by [max_{s≤t} P(|y(s)| > b), P(|y(0)| > b) + E[N(t)]], and the Poisson or
    Vanmarcke estimate (the hazard with Vanmarcke's factor [1 − exp(−c δ_e r)]/[1 − exp(−r²/2)],
    δ_e = δ^1.2, r = z floored at 1e-3) is clipped into the bracket.
    """
    bandwidth = None
    if clumping != "poisson":
        bandwidth = np.zeros_like(t_s) if delta is None else np.asarray(delta, dtype=np.float64)

    def arr(x: ArrayLike) -> FloatArray:
        return np.ascontiguousarray(x, dtype=np.float64)

    raw = _core.exceedance_curves(
        arr(t_s),
        arr(mo.mean_y),
        arr(mo.var_y),
        arr(mo.mean_v),
        arr(mo.var_v),
        arr(mo.cov_yv),
        arr(levels),
        bool(two_sided),
        None if bandwidth is None else arr(bandwidth),
    )
    return _Curves(*raw)
