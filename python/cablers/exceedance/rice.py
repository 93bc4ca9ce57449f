"""Rice's formula and the crossing curves E[N(t)], P_f(t) (docs/model §13)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from cablers.exceedance._common import (
    _R_FLOOR,
    _SQRT_2PI,
    _Z_ACTIVE,
    _Z_LIVE,
    VANMARCKE_EXPONENT,
    BoolArray,
    IntArray,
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
