"""The paper's single-mode model as numba kernels, for the peer baselines (issue 19).

Ported from the independent NumPy reference ``tests/reference/singlemode.py`` (written from
docs/model §1-§8), not from cablers' Rust code: the modal coefficients of docs/model §3-§4 at
L(t) (closed forms, eigenvalue by a warm-started safeguarded Newton iteration on the scaled
frequency function), the deterministic right-hand side of §4 under the harmonic sway, and the
Gaussian-linearized moment equations of §7 (E[c] and B = E[∂c/∂Y] in closed form by Stein's
lemma, Σ̇ = BΣ + ΣBᵀ + bbᵀ on the 45 distinct entries). Printed ("paper") formulation, one mode.

Everything is SI. The parameters travel as one float64 array (:func:`param_vector`, indices
``P_*``) so that the same kernels serve the numba stepper, numbalsoda's cfuncs and the ``prange``
batches; the root of the frequency equation is warm-started from ``guess[0]`` (z = λL of the last
call), which the caller owns.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

# Indices into the parameter vector.
(
    P_L0,
    P_V,
    P_ACC,
    P_M_LEN,
    P_EA,
    P_MCAR,
    P_MD,
    P_G,
    P_KD,
    P_CD,
    P_KG,
    P_Z0,
    P_ZETA,
    P_A0,
    P_OM,
    P_ZF,
    P_S0,
    P_ALPHA,
    P_T,
    P_MODE,
) = range(20)
N_PARAMS = 20

#: Deterministic state [q, qdot, z_d, z_d_dot, u_M, u_M_dot]; stochastic adds [v0, v0_dot, X].
N_DET = 6
N_STOCH = 9
#: Packed moment state: 9 means then the upper triangle of Σ row-major (i ≤ j): 54.
N_MOM = N_STOCH + N_STOCH * (N_STOCH + 1) // 2


def filter_alpha(p: Any) -> float:
    """Filter parameter α of eq. 14 (docs/model §6)."""
    om = 2.0 * math.pi * float(p.sway_frequency_hz)
    zf = float(p.filter_damping_ratio)
    a0 = float(p.sway_amplitude_m)
    s0 = float(p.noise_intensity_m2_per_s3)
    c = zf * om**3 * a0**2
    return om * (-zf + math.sqrt(zf * zf + c / (math.pi * s0 - c)))


def param_vector(p: Any) -> np.ndarray:
    """The float64 parameter vector of the kernels from a ``cablers.Params`` (docs/model §1).

    Only the paper's case is ported: one mode, the printed equations, the scalar travel
    L0 + V t + a t²/2 and the harmonic sway (or the paper's filter for the stochastic model).
    """
    if getattr(p, "mode_count", 1) != 1 or getattr(p, "formulation", "paper") != "paper":
        raise ValueError("the peers port only the paper's case: mode_count = 1, 'paper'")
    v = np.zeros(N_PARAMS)
    n_r = float(p.rope_count)
    v[P_L0] = p.initial_length_m
    v[P_V] = p.speed_m_per_s
    v[P_ACC] = p.acceleration_m_per_s2
    v[P_M_LEN] = n_r * p.rope_mass_per_length_kg_per_m
    v[P_EA] = n_r * p.rope_axial_stiffness_n
    v[P_MCAR] = p.car_mass_kg
    v[P_MD] = p.tmd_mass_kg
    v[P_G] = p.gravity_m_per_s2
    v[P_KD] = p.tmd_stiffness_n_per_m
    v[P_CD] = p.tmd_damping_n_s_per_m
    v[P_KG] = p.guide_stiffness_n_per_m
    v[P_Z0] = p.building_height_m
    v[P_ZETA] = p.cable_damping_ratio
    v[P_A0] = p.sway_amplitude_m
    v[P_OM] = 2.0 * math.pi * p.sway_frequency_hz
    v[P_ZF] = p.filter_damping_ratio
    v[P_S0] = p.noise_intensity_m2_per_s3
    v[P_ALPHA] = filter_alpha(p)
    v[P_T] = (p.car_mass_kg + p.tmd_mass_kg) * (p.gravity_m_per_s2 - p.acceleration_m_per_s2)
    v[P_MODE] = p.mode
    return v


# Indices into the coefficient vector of :func:`coefficients`.
C_L, C_UL, C_MR, C_KT, C_CT, C_C, C_W, C_WL, C_SQQ, C_SQV, C_SVV, C_E0, C_E1, C_E2 = range(14)
N_COEF = 14


@nb.njit(cache=True, fastmath=False)
def root_z(a: float, beta: float, n: int, guess: float) -> float:
    """z = λL, the n-th root of g(z) = (a − βz²) sinc z + cos z in ((n−1)π, nπ) (docs/model §3).

    Newton's method from ``guess`` (the previous root; the bracket's middle if outside it),
    safeguarded by bisection on the bracket. Stopped after a Newton step below 1e-8 z (the error
    after it is O(step²), below round-off) or a step or bracket below 2 ε z.
    """
    lo = (n - 1) * math.pi
    hi = n * math.pi
    sign_lo = 1.0 if n % 2 == 1 else -1.0
    if n == 1:
        lo = 1e-9
    z = guess
    if not (z > lo and z < hi):
        z = 0.5 * (lo + hi)
    for _ in range(100):
        s = math.sin(z)
        c = math.cos(z)
        amp = a - beta * z * z
        sc = s / z
        dsc = (c - sc) / z
        g = amp * sc + c
        dg = -2.0 * beta * z * sc + amp * dsc - s
        # Shrink the bracket with the sign of g.
        if g * sign_lo > 0.0:
            lo = z
        else:
            hi = z
        if g == 0.0:
            break
        zn = z - g / dg
        newton = zn > lo and zn < hi
        if not newton:
            zn = 0.5 * (lo + hi)
        step = abs(zn - z)
        z = zn
        if (newton and step < 1e-8 * z) or step <= 4.4e-16 * z or hi - lo <= 4.4e-16 * hi:
            break
    return z


@nb.njit(cache=True)
def coefficients(p: np.ndarray, t: float, guess: np.ndarray, out: np.ndarray) -> None:
    """Modal coefficients at L(t) into ``out`` (indices ``C_*``), docs/model §2-§4 (closed forms).

    ``guess[0]`` holds the last root z = λL and is updated.
    """
    L = p[P_L0] + p[P_V] * t + 0.5 * p[P_ACC] * t * t
    m = p[P_M_LEN]
    M = p[P_MCAR]
    g = p[P_G]
    acc = p[P_ACC]
    T = p[P_T]
    r = int(p[P_MODE])
    z = root_z(p[P_KG] * L / T, M / (m * L), r, guess[0])
    guess[0] = z
    lam = z / L
    sz = math.sin(z)
    cz = math.cos(z)
    s2z = 2.0 * sz * cz
    c2z = 1.0 - 2.0 * sz * sz
    S = L / 2.0 - s2z / (4.0 * lam)
    kappa = lam * lam * (L / 2.0 + s2z / (4.0 * lam))
    gamma = -lam * lam * S
    wrr = sz * sz / 2.0
    H = -lam * lam * (L * L / 4.0 - L * s2z / (4.0 * lam) - (c2z - 1.0) / (8.0 * lam * lam))
    UL = sz
    dUL = lam * cz
    mr = m * S + M * UL * UL
    om2 = lam * lam * T / m
    kt = mr * om2 + m * (g * wrr + (g - acc) * (H - L * gamma))
    ct = 2.0 * mr * p[P_ZETA] * math.sqrt(kt / mr)
    eta = (p[P_Z0] - L) / p[P_Z0]
    WL = 3.0 * eta * eta - 2.0 * eta * eta * eta
    wv = (WL - 1.0) / L
    sgn = 1.0 if r % 2 == 0 else -1.0
    rpi = r * math.pi
    out[C_L] = L
    out[C_UL] = UL
    out[C_MR] = mr
    out[C_KT] = kt
    out[C_CT] = ct
    out[C_C] = gamma - dUL * UL
    out[C_W] = wv
    out[C_WL] = WL
    out[C_SQQ] = kappa / L
    out[C_SQV] = wv * UL
    out[C_SVV] = wv * wv
    out[C_E0] = (2.0 * g / rpi) * wv * (sgn - 1.0)
    out[C_E1] = (4.0 * p[P_V] / rpi) * wv * (sgn - 1.0)
    out[C_E2] = (2.0 / rpi) * (sgn * WL - 1.0)


@nb.njit(cache=True, inline="always")
def mechanical_tuple(
    p: np.ndarray,
    c: np.ndarray,
    q: float,
    qd: float,
    zd: float,
    zdd: float,
    u: float,
    ud: float,
    v0: float,
    v0d: float,
    v0dd: float,
) -> tuple[float, float, float, float, float, float]:
    """The six mechanical equations of docs/model §4 (sway v0, v0', v0''), as a tuple."""
    L = c[C_L]
    UL = c[C_UL]
    kd = p[P_KD]
    cd = p[P_CD]
    EA = p[P_EA]
    eps = u / L + 0.5 * (c[C_SQQ] * q * q + 2.0 * c[C_SQV] * q * v0 + c[C_SVV] * v0 * v0)
    fd = kd * (zd - UL * q) + cd * (zdd - UL * qd)
    force = c[C_E0] * v0 + c[C_E1] * v0d + c[C_E2] * v0dd
    qdd = (
        -c[C_CT] * qd - c[C_KT] * q + UL * fd + EA * eps * (c[C_C] * q - c[C_W] * UL * v0) + force
    ) / c[C_MR]
    zddd = (-fd + kd * c[C_WL] * v0 + cd * c[C_WL] * v0d) / p[P_MD]
    udd = -EA * eps / (p[P_MCAR] + p[P_MD])
    return qd, qdd, zdd, zddd, ud, udd


@nb.njit(cache=True)
def det_rhs(
    t: float,
    y: np.ndarray,
    dy: np.ndarray,
    p: np.ndarray,
    guess: np.ndarray,
    c: np.ndarray,
    sig: np.ndarray,
    B: np.ndarray,
) -> None:
    """Deterministic right-hand side (docs/model §4) under v0 = A0 sin(Ω0 t).

    ``c`` is scratch; ``sig`` and ``B`` are unused (the signature is :func:`moment_rhs`'s).
    """
    coefficients(p, t, guess, c)
    om = p[P_OM]
    v0 = p[P_A0] * math.sin(om * t)
    v0d = p[P_A0] * om * math.cos(om * t)
    r = mechanical_tuple(p, c, y[0], y[1], y[2], y[3], y[4], y[5], v0, v0d, -om * om * v0)
    for i in range(6):
        dy[i] = r[i]


@nb.njit(cache=True)
def moment_rhs(
    t: float,
    y: np.ndarray,
    dy: np.ndarray,
    p: np.ndarray,
    guess: np.ndarray,
    c: np.ndarray,
    sig: np.ndarray,
    B: np.ndarray,
) -> None:
    """Moment equations of docs/model §7 on the packed state (54): means then Σ's upper triangle.

    E[c] and B = E[∂c/∂Y] are exact Gaussian moments of the cubic drift: with the strain
    e = u/L + s_qq q²/2 + s_qv q v0 + s_vv v0²/2 and G = C q − w U_L v0 (the only nonlinear
    terms are EA e G in the q'' row and −EA e in the u'' row), E[eG] = E[e]E[G] + gᵀΣE[∇e] and
    E[∂(eG)/∂Y_k] = E[G ∂e/∂Y_k] + g_k E[e] (Stein's lemma). ``sig`` (9 × 9) and ``B`` (9 × 9)
    are scratch.
    """
    coefficients(p, t, guess, c)
    n = 9
    k = n
    for i in range(n):
        for j in range(i, n):
            sig[i, j] = y[k]
            sig[j, i] = y[k]
            k += 1
    L = c[C_L]
    UL = c[C_UL]
    mr = c[C_MR]
    kd = p[P_KD]
    cd = p[P_CD]
    md = p[P_MD]
    EA = p[P_EA]
    mt = p[P_MCAR] + md
    om = p[P_OM]
    zf = p[P_ZF]
    WL = c[C_WL]
    e0 = c[C_E0]
    e1 = c[C_E1]
    e2 = c[C_E2]
    sqq = c[C_SQQ]
    sqv = c[C_SQV]
    svv = c[C_SVV]
    gq = c[C_C]
    gv = -c[C_W] * UL
    # Linear part (docs/model §4, §6), without the EA terms.
    B[:, :] = 0.0
    B[0, 1] = 1.0
    B[1, 0] = (-c[C_KT] - kd * UL * UL) / mr
    B[1, 1] = (-c[C_CT] - cd * UL * UL) / mr
    B[1, 2] = kd * UL / mr
    B[1, 3] = cd * UL / mr
    B[1, 6] = (e0 - e2 * om * om) / mr
    B[1, 7] = (e1 - 2.0 * e2 * zf * om) / mr
    B[1, 8] = e2 / mr
    B[2, 3] = 1.0
    B[3, 0] = kd * UL / md
    B[3, 1] = cd * UL / md
    B[3, 2] = -kd / md
    B[3, 3] = -cd / md
    B[3, 6] = kd * WL / md
    B[3, 7] = cd * WL / md
    B[4, 5] = 1.0
    B[6, 7] = 1.0
    B[7, 6] = -om * om
    B[7, 7] = -2.0 * zf * om
    B[7, 8] = 1.0
    B[8, 8] = -p[P_ALPHA]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += B[i, j] * y[j]
        dy[i] = s
    # Nonlinear EA terms, exact Gaussian moments.
    mq = y[0]
    mu = y[4]
    mv = y[6]
    pqq = sig[0, 0]
    pqv = sig[0, 6]
    pvv = sig[6, 6]
    pqu = sig[0, 4]
    pvu = sig[6, 4]
    ee = mu / L + 0.5 * sqq * (mq * mq + pqq) + sqv * (mq * mv + pqv) + 0.5 * svv * (mv * mv + pvv)
    eg = gq * mq + gv * mv
    deq = sqq * mq + sqv * mv
    dev = sqv * mq + svv * mv
    deu = 1.0 / L
    cov_ge = gq * (pqq * deq + pqv * dev + pqu * deu) + gv * (pqv * deq + pvv * dev + pvu * deu)
    dy[1] += EA / mr * (ee * eg + cov_ge)
    dy[5] = -EA / mt * ee
    a1 = EA / mr
    B[1, 4] += a1 * eg / L
    B[1, 0] += a1 * (
        eg * deq + gq * (pqq * sqq + pqv * sqv) + gv * (pqv * sqq + pvv * sqv) + gq * ee
    )
    B[1, 6] += a1 * (
        eg * dev + gq * (pqq * sqv + pqv * svv) + gv * (pqv * sqv + pvv * svv) + gv * ee
    )
    a5 = -EA / mt
    B[5, 4] += a5 / L
    B[5, 0] += a5 * deq
    B[5, 6] += a5 * dev
    # Σ' = BΣ + ΣBᵀ + bbᵀ, upper triangle.
    bx = p[P_ALPHA] * math.sqrt(2.0 * math.pi * p[P_S0])
    k = n
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for m in range(n):
                s += B[i, m] * sig[m, j] + B[j, m] * sig[m, i]
            if i == 8 and j == 8:
                s += bx * bx
            dy[k] = s
            k += 1


def moment_initial_state(p: Any) -> np.ndarray:
    """Packed mean0 = [0, …, A0 Ω0 (v0'), 0], Σ0 = 0 (docs/model §7)."""
    y0 = np.zeros(N_MOM)
    y0[7] = p.sway_amplitude_m * 2.0 * math.pi * p.sway_frequency_hz
    return y0


def unpack_cov(y: np.ndarray) -> np.ndarray:
    """Σ (…, 9, 9) from packed states (…, 54)."""
    iu = np.triu_indices(N_STOCH)
    cov = np.zeros((*y.shape[:-1], N_STOCH, N_STOCH))
    cov[..., iu[0], iu[1]] = y[..., N_STOCH:]
    cov[..., iu[1], iu[0]] = y[..., N_STOCH:]
    return cov
