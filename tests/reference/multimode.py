"""A plain NumPy N-mode moment right-hand side (docs/model §9.3–§9.6), for tests and the SciPy
baseline of `benches/compare_scipy.py`. Written from docs/model; the roots come from
`reference.singlemode.eigenvalue` (brentq), the integrals from the sinc forms of §9.3, the Gaussian
expectations from the compact forms of §9.6."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.integrate
from numpy.typing import NDArray

from . import singlemode as reference

FloatArray = NDArray[np.float64]


def _fc(c: FloatArray, length: float) -> FloatArray:
    return length * np.sinc(c * length / np.pi)


def _fs(c: FloatArray, length: float) -> FloatArray:
    s = np.sinc(0.5 * c * length / np.pi)
    return 0.5 * c * length**2 * s**2


def _fxc(c: FloatArray, length: float) -> FloatArray:
    s = np.sinc(0.5 * c * length / np.pi)
    return length**2 * (np.sinc(c * length / np.pi) - 0.5 * s**2)


def coefficients(p: Any, length: float) -> dict[str, Any]:
    """Matrices and vectors of the N-mode equations at length L (§9.3–§9.5)."""
    n = int(p.mode_count)
    modes = np.arange(p.mode, p.mode + n)
    lam = np.array([reference.eigenvalue(p, length, int(r)) for r in modes])
    m = reference.mass_per_length(p)
    tension = reference.tension(p)
    g, a = p.gravity_m_per_s2, p.acceleration_m_per_s2
    d = lam[:, None] - lam[None, :]
    s = lam[:, None] + lam[None, :]
    S = 0.5 * (_fc(d, length) - _fc(s, length))
    kappa = 0.5 * lam[:, None] * lam[None, :] * (_fc(d, length) + _fc(s, length))
    W = 0.5 * lam[None, :] * (_fs(s, length) + _fs(d, length))
    X = 0.5 * (_fxc(d, length) - _fxc(s, length))
    Gamma = -(lam[None, :] ** 2) * S
    H = -(lam[None, :] ** 2) * X
    z = lam * length
    U = np.sin(z)
    C = Gamma - (lam * np.cos(z))[None, :] * U[:, None]
    K = m * (g * W + (g - a) * (H - length * Gamma))
    mr = m * np.diag(S) + p.car_mass_kg * U**2
    kr = mr * lam**2 * tension / m
    omega_t = np.sqrt((kr + np.diag(K)) / mr)
    W_L = reference.bending_at_car(p, length)
    w = (W_L - 1.0) / length
    i1 = (1 - np.cos(z)) / lam
    i2 = np.sin(z) / lam**2 - length * np.cos(z) / lam
    if p.formulation == "paper":
        parity = (-1.0) ** modes
        e0 = 2 * g / (modes * np.pi) * w * (parity - 1)
        e1 = 4 * p.speed_m_per_s / (modes * np.pi) * w * (parity - 1)
        e2 = 2 / (modes * np.pi) * (parity * W_L - 1)
        sq = w * U
    elif p.formulation == "frozen":
        e0 = -m * g * w * i1 - tension * w * U - p.tmd_stiffness_n_per_m * W_L * U
        e1 = -2 * m * p.speed_m_per_s * w * i1 - p.tmd_damping_n_s_per_m * W_L * U
        e2 = -m * (i1 + w * i2) - p.car_mass_kg * W_L * U
        sq = w * U / length
    else:
        raise ValueError(f"the reference has no moving terms: formulation {p.formulation!r}")
    return {
        "n": n,
        "L": length,
        "Ktot": np.diag(kr) + K,
        "C": C,
        "kappa": kappa,
        "U": U,
        "mr": mr,
        "c": 2 * mr * p.cable_damping_ratio * omega_t,
        "e": (e0, e1, e2),
        "s": sq,
        "w": w,
        "W_L": W_L,
    }


def _linear_matrix(p: Any, c: dict[str, Any], alpha: float) -> FloatArray:
    """The drift's linear part A (dimension 2N + 7), row by row (§9.4, §9.6)."""
    n = c["n"]
    dim = 2 * n + 7
    iz, iu, iv = 2 * n, 2 * n + 2, 2 * n + 4
    w0 = reference.omega0(p)
    zf = p.filter_damping_ratio
    kd, cd, md = p.tmd_stiffness_n_per_m, p.tmd_damping_n_s_per_m, p.tmd_mass_kg
    A = np.zeros((dim, dim))
    A[:n, n : 2 * n] = np.eye(n)
    U = c["U"]
    e0, e1, e2 = c["e"]
    # v̈₀ = X − 2ζΩ v̇₀ − Ω² v₀ as a row over (v₀, v̇₀, X).
    vdd = np.array([-(w0**2), -2 * zf * w0, 1.0])
    for r in range(n):
        row = np.zeros(dim)
        row[:n] = -c["Ktot"][r] - U[r] * kd * U  # stiffness and TMD spring
        row[n : 2 * n] = -U[r] * cd * U
        row[n + r] -= c["c"][r]
        row[iz] += U[r] * kd
        row[iz + 1] += U[r] * cd
        row[iu] += -c["axial"] * 0.0
        row[iv : iv + 3] += e2[r] * vdd
        row[iv] += e0[r]
        row[iv + 1] += e1[r]
        A[n + r] = row / c["mr"][r]
    A[iz, iz + 1] = 1.0
    A[iz + 1, :n] = kd * U / md
    A[iz + 1, n : 2 * n] = cd * U / md
    A[iz + 1, iz] = -kd / md
    A[iz + 1, iz + 1] = -cd / md
    A[iz + 1, iv] = kd * c["W_L"] / md
    A[iz + 1, iv + 1] = cd * c["W_L"] / md
    A[iu, iu + 1] = 1.0
    A[iu + 1, iu] = -c["EA"] / (c["L"] * c["Mtot"])
    A[iv, iv + 1] = 1.0
    A[iv + 1, iv : iv + 3] = vdd
    A[iv + 2, iv + 2] = -alpha
    return A


def moment_rhs(
    p: Any, t: float, mean: FloatArray, cov: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(μ̇, Σ̇) of §9.6 for Y ~ N(mean, cov)."""
    c = coefficients(p, float(reference.length(p, t)))
    n = c["n"]
    c["EA"] = reference.axial_stiffness(p)
    c["axial"] = c["EA"]
    c["Mtot"] = p.car_mass_kg + p.tmd_mass_kg
    alpha = reference.filter_alpha(p)
    A = _linear_matrix(p, c, alpha)
    iu, iv = 2 * n + 2, 2 * n + 4
    zi = np.r_[np.arange(n), iv]
    Sz = np.zeros((n + 1, n + 1))
    Sz[:n, :n] = c["kappa"] / c["L"]
    Sz[:n, n] = Sz[n, :n] = c["s"]
    Sz[n, n] = c["w"] ** 2
    G = np.hstack([c["C"], (-c["w"] * c["U"])[:, None]])
    mz, Szz, Szu = mean[zi], cov[np.ix_(zi, zi)], cov[zi, iu]
    L, EA = c["L"], c["EA"]
    Ee = mean[iu] / L + 0.5 * (mz @ Sz @ mz + np.trace(Sz @ Szz))
    EeGz = Ee * (G @ mz) + G @ (Szu / L + Szz @ Sz @ mz)
    dmean = A @ mean
    dmean[n : 2 * n] += EA * EeGz / c["mr"]
    dmean[iu + 1] -= EA * (Ee - mean[iu] / L) / c["Mtot"]  # A holds the u_M/L part
    B = A.copy()
    Gm = G @ mz
    dz = np.outer(Gm, Sz @ mz) + G @ Szz @ Sz + Ee * G
    B[np.ix_(np.arange(n, 2 * n), zi)] += EA * dz / c["mr"][:, None]
    B[n : 2 * n, iu] += EA * Gm / (L * c["mr"])
    B[iu + 1, zi] -= EA * (Sz @ mz) / c["Mtot"]
    b = np.zeros(2 * n + 7)
    b[-1] = alpha * np.sqrt(2 * np.pi * p.noise_intensity_m2_per_s3)
    BS = B @ cov
    return dmean, BS + BS.T + np.outer(b, b)


def solve_moments_scipy(
    p: Any, method: str = "RK45", rtol: float = 1e-8, atol: float = 1e-13
) -> Any:
    """The N-mode moment equations from §9.6's initial state by `solve_ivp` (upper triangle)."""
    n = int(p.mode_count)
    dim = 2 * n + 7
    iu = np.triu_indices(dim)
    mean0 = np.zeros(dim)
    mean0[2 * n + 5] = p.sway_amplitude_m * reference.omega0(p)

    def rhs(t: float, y: FloatArray) -> FloatArray:
        mean = y[:dim]
        cov = np.zeros((dim, dim))
        cov[iu] = y[dim:]
        cov = cov + cov.T - np.diag(np.diag(cov))
        dm, dc = moment_rhs(p, t, mean, cov)
        return np.concatenate([dm, dc[iu]])

    y0 = np.concatenate([mean0, np.zeros(len(iu[0]))])
    return scipy.integrate.solve_ivp(
        rhs, (0.0, float(p.duration_s)), y0, method=method, rtol=rtol, atol=atol
    )
