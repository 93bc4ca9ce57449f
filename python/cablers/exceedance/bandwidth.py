"""Vanmarcke's bandwidth from the frozen-coefficient spectrum (docs/model §13)."""

from __future__ import annotations

import math

import numpy as np

from cablers import _core
from cablers.exceedance._common import (
    BoolArray,
)
from cablers.exceedance.responses import LinearResponse
from cablers.params import Params
from cablers.results import FloatArray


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
