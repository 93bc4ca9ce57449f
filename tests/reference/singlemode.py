"""Independent NumPy/SciPy reference implementation of the cablers model.

Written from ``docs/model`` (sections 1-8) only, to test the Rust implementation.
Everything is SI.  Every function takes ``p``: any object that has the attributes named in
:data:`DEFAULTS` (a :class:`types.SimpleNamespace` from :func:`P`, or the package's frozen
``Params`` dataclass).  Only the single-mode model (docs/model sections 3-8, ``mode_count`` = 1)
is implemented; the mode kept is ``p.mode``.

State orders (docs/model sections 4 and 6):

* deterministic: ``[q, qdot, z_d, z_d_dot, u_M, u_M_dot]``;
* stochastic: ``[q, qdot, z_d, z_d_dot, u_M, u_M_dot, v0, v0_dot, X]``.

Two independent routes to the drift are kept on purpose: :func:`drift` evaluates the
equations of docs/model section 6 directly, while :func:`expected_drift` and
:func:`expected_jacobian` expand the drift into monomials (:func:`drift_monomials`) and apply
the exact Gaussian moment formulas of docs/model section 7.  :func:`linear_system_matrix` builds
the linear part row by row, independently of both.
"""

from __future__ import annotations

import functools
import math
import types
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Parameter names and defaults, docs/model section 1 (in the table's order).
DEFAULTS: dict[str, float | int | str] = {
    "rope_count": 6,
    "rope_mass_per_length_kg_per_m": 2.18,
    "rope_axial_stiffness_n": 22.889e6,
    "car_mass_kg": 6768.0,
    "speed_m_per_s": 2.5,
    "acceleration_m_per_s2": 0.0,
    "gravity_m_per_s2": 9.81,
    "building_height_m": 261.86,
    "initial_length_m": 58.66,
    "guide_stiffness_n_per_m": 2800.0,
    "sway_frequency_hz": 0.105,
    "sway_amplitude_m": 0.1,
    "cable_damping_ratio": 0.01,
    "tmd_mass_kg": 382.85,
    "tmd_stiffness_n_per_m": 150.20,
    "tmd_damping_n_s_per_m": 61.04,
    "mode": 1,
    "mode_count": 1,
    "duration_s": 80.0,
    "filter_damping_ratio": 0.001,
    "noise_intensity_m2_per_s3": 0.9,
    "formulation": "paper",
}

#: Labels of the stochastic state, docs/model section 6 (eq. 16).
STATE_LABELS: tuple[str, ...] = (
    "q",
    "qdot",
    "z_d",
    "z_d_dot",
    "u_M",
    "u_M_dot",
    "v0",
    "v0_dot",
    "X",
)

# Indices into the stochastic state.
IQ, IQD, IZ, IZD, IU, IUD, IV, IVD, IX = range(9)
NSTATE = 9


# --------------------------------------------------------------------------------------------
# Parameters and derived quantities (docs/model sections 1-2)
# --------------------------------------------------------------------------------------------


def P(**overrides: Any) -> types.SimpleNamespace:
    """Parameter object from :data:`DEFAULTS` with ``overrides`` (docs/model section 1).

    Unknown names raise ``TypeError`` so that a misspelt override cannot pass silently.
    """
    unknown = set(overrides) - set(DEFAULTS)
    if unknown:
        raise TypeError(f"unknown parameter(s): {sorted(unknown)}")
    values = dict(DEFAULTS)
    values.update(overrides)
    return types.SimpleNamespace(**values)


def _key(p: Any) -> tuple[Any, ...]:
    """Hashable snapshot of the parameters (used for caching the modal coefficients)."""
    return tuple(getattr(p, name) for name in DEFAULTS)


def _from_key(key: tuple[Any, ...]) -> types.SimpleNamespace:
    return types.SimpleNamespace(**dict(zip(DEFAULTS, key, strict=True)))


def length(p: Any, t: ArrayLike) -> Any:
    """Free cable length L(t) = L0 + V t + a t^2/2 (docs/model section 2)."""
    t = np.asarray(t, dtype=float)
    out = (
        float(p.initial_length_m)
        + float(p.speed_m_per_s) * t
        + 0.5 * float(p.acceleration_m_per_s2) * t * t
    )
    return float(out) if out.ndim == 0 else out


def omega0(p: Any) -> float:
    """Sway circular frequency Omega0 = 2 pi f0 (docs/model section 1)."""
    return 2.0 * math.pi * float(p.sway_frequency_hz)


def tension(p: Any) -> float:
    """Bottom tension T_Md = (M + m_d)(g - a) (eq. 9, docs/model section 2)."""
    return (float(p.car_mass_kg) + float(p.tmd_mass_kg)) * (
        float(p.gravity_m_per_s2) - float(p.acceleration_m_per_s2)
    )


def mass_per_length(p: Any) -> float:
    """Mass per length of the rope set, m = n_r m1 (docs/model section 1)."""
    return float(p.rope_count) * float(p.rope_mass_per_length_kg_per_m)


def axial_stiffness(p: Any) -> float:
    """Axial stiffness of the rope set, EA = n_r EA1 (docs/model section 1)."""
    return float(p.rope_count) * float(p.rope_axial_stiffness_n)


def bending_at_car(p: Any, L: float) -> float:
    """W_L = W((Z0 - L)/Z0) with W(eta) = 3 eta^2 - 2 eta^3 (docs/model section 2)."""
    eta = (float(p.building_height_m) - L) / float(p.building_height_m)
    return 3.0 * eta**2 - 2.0 * eta**3


def w(p: Any, L: float) -> float:
    """Slope of the base shape, w = (W_L - 1)/L (docs/model section 2)."""
    return (bending_at_car(p, L) - 1.0) / L


# --------------------------------------------------------------------------------------------
# Modes (docs/model section 3)
# --------------------------------------------------------------------------------------------


def frequency_function(p: Any, L: float, lam: float) -> float:
    """F(lam) = (k - (M/m) T_Md lam^2) sin(lam L) + T_Md lam cos(lam L) (eq. 9, section 3)."""
    T = tension(p)
    m = mass_per_length(p)
    k = float(p.guide_stiffness_n_per_m)
    M = float(p.car_mass_kg)
    return (k - (M / m) * T * lam * lam) * math.sin(lam * L) + T * lam * math.cos(lam * L)


def eigenvalue(p: Any, L: float, n: int = 1) -> float:
    """n-th positive root lam_n of the frequency equation (docs/model section 3).

    The root is bracketed in ((n-1) pi/L, n pi/L), where F changes sign
    (F(n pi/L) = (-1)^n T_Md n pi/L).  For n = 1 the lower end is a root of F (F(0) = 0) but
    F(lam) ~ lam (k L + T_Md) > 0 just above it, so the bracket starts at 1e-9 pi/L.
    Refined by Brent's method with rtol = 4 eps and xtol = 1e-16.
    """
    if n < 1:
        raise ValueError("n must be >= 1")
    L = float(L)
    lo = (n - 1) * math.pi / L
    hi = n * math.pi / L
    if n == 1:
        lo = 1e-9 * math.pi / L
    flo = frequency_function(p, L, lo)
    fhi = frequency_function(p, L, hi)
    if not flo * fhi < 0.0:
        raise ValueError(f"no sign change of F on the bracket of root {n} at L = {L}")
    root = scipy.optimize.brentq(
        lambda lam: frequency_function(p, L, lam),
        lo,
        hi,
        xtol=1e-16,
        rtol=4.0 * np.finfo(float).eps,
        maxiter=500,
    )
    return float(root)


def modal_quadrature(
    p: Any, L: float, r: int | None = None, with_abs: bool = False
) -> dict[str, Any]:
    """Mode integrals from their definitions by adaptive quadrature (docs/model section 3).

    U = sin(lam x), x in [0, L].  Keys: S = int U^2, kappa = int U'^2, Gamma = int U'' U,
    W = int U' U, H = int x U'' U, I1 = int U, I2 = int x U (quad with epsabs = 0,
    epsrel = max(1e-14, 50.5 eps) ~ 1.12e-14 (QUADPACK's floor), limit = 200).  With ``with_abs`` the dict also holds ``abs`` (a dict of
    int |integrand| dx for each key), the scale for relative comparisons.
    """
    r = int(p.mode) if r is None else r
    lam = eigenvalue(p, L, r)

    def U(x: float) -> float:
        return math.sin(lam * x)

    def dU(x: float) -> float:
        return lam * math.cos(lam * x)

    def d2U(x: float) -> float:
        return -lam * lam * math.sin(lam * x)

    integrands: dict[str, Callable[[float], float]] = {
        "S": lambda x: U(x) * U(x),
        "kappa": lambda x: dU(x) * dU(x),
        "Gamma": lambda x: d2U(x) * U(x),
        "W": lambda x: dU(x) * U(x),
        "H": lambda x: x * d2U(x) * U(x),
        "I1": U,
        "I2": lambda x: x * U(x),
    }
    out: dict[str, Any] = {"lam": lam}
    absval: dict[str, float] = {}
    with warnings.catch_warnings():
        # At epsrel ~ 50 eps QUADPACK often reports that round-off prevents the requested
        # tolerance; the results are still accurate to ~1e-15 of int |f| (tested).
        warnings.simplefilter("ignore", scipy.integrate.IntegrationWarning)
        for name, f in integrands.items():
            val, _ = scipy.integrate.quad(f, 0.0, L, epsabs=0.0, epsrel=_QUAD_EPSREL, limit=200)
            out[name] = float(val)
            if with_abs:
                aval, _ = scipy.integrate.quad(
                    lambda x, f=f: abs(f(x)), 0.0, L, epsabs=0.0, epsrel=1e-12, limit=400
                )
                absval[name] = float(aval)
    if with_abs:
        out["abs"] = absval
    return out


# QUADPACK refuses epsrel < 50 eps when epsabs = 0, so 1e-14 is raised to just above 50 eps.
_QUAD_EPSREL = max(1e-14, 50.5 * float(np.finfo(float).eps))


@functools.lru_cache(maxsize=200_000)
def _modal_closed_cached(key: tuple[Any, ...], L: float, r: int) -> tuple[tuple[str, float], ...]:
    p = _from_key(key)
    lam = eigenvalue(p, L, r)
    z = lam * L
    s2z = math.sin(2.0 * z)
    c2z = math.cos(2.0 * z)
    sz, cz = math.sin(z), math.cos(z)
    m = mass_per_length(p)
    M = float(p.car_mass_kg)
    md = float(p.tmd_mass_kg)
    g = float(p.gravity_m_per_s2)
    a = float(p.acceleration_m_per_s2)
    V = float(p.speed_m_per_s)
    T = tension(p)
    kd = float(p.tmd_stiffness_n_per_m)
    cd = float(p.tmd_damping_n_s_per_m)

    S = L / 2.0 - s2z / (4.0 * lam)
    kappa = lam * lam * (L / 2.0 + s2z / (4.0 * lam))
    Gamma = -lam * lam * S
    Wrr = sz * sz / 2.0
    H = -lam * lam * (L * L / 4.0 - L * s2z / (4.0 * lam) - (c2z - 1.0) / (8.0 * lam * lam))
    I1 = (1.0 - cz) / lam
    I2 = sz / (lam * lam) - L * cz / lam
    UL = sz
    dUL = lam * cz
    C = Gamma - dUL * UL

    mr = m * S + M * UL * UL
    om = lam * math.sqrt(T / m)
    kr = mr * om * om
    K = m * (g * Wrr + (g - a) * (H - L * Gamma))
    kt = kr + K
    omt = math.sqrt(kt / mr)
    ct = 2.0 * mr * float(p.cable_damping_ratio) * omt

    WL = bending_at_car(p, L)
    wv = (WL - 1.0) / L
    sgn = (-1.0) ** r
    b0 = (2.0 * g / (r * math.pi)) * wv * (sgn - 1.0)
    b1 = (4.0 * V / (r * math.pi)) * wv * (sgn - 1.0)
    b2 = (2.0 / (r * math.pi)) * (sgn * WL - 1.0)

    formulation = str(p.formulation)
    if formulation == "paper":
        e0, e1, e2 = b0, b1, b2
        s_qv = wv * UL
    elif formulation == "frozen":
        e0 = -m * g * wv * I1 - T * wv * UL - kd * WL * UL
        e1 = -2.0 * m * V * wv * I1 - cd * WL * UL
        e2 = -m * (I1 + wv * I2) - M * WL * UL
        s_qv = wv * UL / L
    else:
        raise ValueError(
            f"formulation must be 'paper' or 'frozen' (the reference has no moving terms), got {formulation!r}"
        )

    out = {
        "lam": lam,
        "z": z,
        "S": S,
        "kappa": kappa,
        "Gamma": Gamma,
        "W": Wrr,
        "H": H,
        "I1": I1,
        "I2": I2,
        "U_L": UL,
        "dU_L": dUL,
        "C": C,
        "modal_mass": mr,
        "omega": om,
        "modal_stiffness": kr,
        "K": K,
        "k_tilde": kt,
        "omega_tilde": omt,
        "c_tilde": ct,
        "W_L": WL,
        "w": wv,
        "b0": b0,
        "b1": b1,
        "b2": b2,
        "e0": e0,
        "e1": e1,
        "e2": e2,
        "s_qq": kappa / L,
        "s_qv": s_qv,
        "s_vv": wv * wv,
        "T_Md": T,
        "EA": axial_stiffness(p),
        "M_total": M + md,
        "L": L,
    }
    return tuple(out.items())


def modal_closed(p: Any, L: float, r: int | None = None) -> dict[str, float]:
    """Mode integrals and modal coefficients from the closed forms (docs/model sections 3-5).

    ``r`` defaults to ``p.mode``.  Keys: lam, z = lam L, S, kappa, Gamma, W, H, I1, I2, U_L,
    dU_L, C = Gamma - U'(L) U(L), modal_mass m_r, omega w_r, modal_stiffness k_r, K (K_rr),
    k_tilde, omega_tilde, c_tilde, W_L, w, b0, b1, b2 (printed eq. 10), e0, e1, e2 (section 4
    for "paper", section 5 item 2 for "consistent"), s_qq, s_qv, s_vv (strain coefficients,
    section 4 and 5 item 1), and T_Md, EA, M_total = M + m_d, L for convenience.
    """
    r = int(p.mode) if r is None else int(r)
    return dict(_modal_closed_cached(_key(p), float(L), r))


# --------------------------------------------------------------------------------------------
# Deterministic model (docs/model sections 4-5)
# --------------------------------------------------------------------------------------------


def _mechanical_rhs(p: Any, c: dict[str, float], y: Any, v0: Any, v0d: Any, v0dd: Any) -> list[Any]:
    """Right side of the six mechanical equations (docs/model section 4), vectorisable.

    ``y`` has six rows [q, qdot, z_d, z_d_dot, u_M, u_M_dot] (scalars or arrays); the base
    motion enters through v0, v0_dot, v0_ddot.
    """
    q, qd, zd, zdd, u, ud = y[0], y[1], y[2], y[3], y[4], y[5]
    L = c["L"]
    UL = c["U_L"]
    kd = float(p.tmd_stiffness_n_per_m)
    cd = float(p.tmd_damping_n_s_per_m)
    md = float(p.tmd_mass_kg)
    EA = c["EA"]
    eps = u / L + 0.5 * (c["s_qq"] * q * q + 2.0 * c["s_qv"] * q * v0 + c["s_vv"] * v0 * v0)
    Fd = kd * (zd - UL * q) + cd * (zdd - UL * qd)
    Q = c["e0"] * v0 + c["e1"] * v0d + c["e2"] * v0dd
    qdd = (
        -c["c_tilde"] * qd
        - c["k_tilde"] * q
        + UL * Fd
        + EA * eps * (c["C"] * q - c["w"] * UL * v0)
        + Q
    ) / c["modal_mass"]
    zddd = (-Fd + kd * c["W_L"] * v0 + cd * c["W_L"] * v0d) / md
    udd = -EA * eps / c["M_total"]
    return [qd, qdd, zdd, zddd, ud, udd]


def deterministic_rhs(p: Any, t: float, y: ArrayLike) -> FloatArray:
    """Time derivative of [q, qdot, z_d, z_d_dot, u_M, u_M_dot] (docs/model sections 4-5).

    Harmonic sway v0 = A0 sin(Omega0 t); coefficients evaluated at L(t) (slow time).
    """
    y = np.asarray(y, dtype=float)
    c = modal_closed(p, length(p, t))
    Om = omega0(p)
    A0 = float(p.sway_amplitude_m)
    v0 = A0 * math.sin(Om * t)
    v0d = A0 * Om * math.cos(Om * t)
    v0dd = -Om * Om * v0
    return np.array(_mechanical_rhs(p, c, y, v0, v0d, v0dd), dtype=float)


def solve_deterministic_scipy(
    p: Any,
    t_eval: ArrayLike | None = None,
    method: str = "DOP853",
    rtol: float = 1e-12,
    atol: float = 1e-14,
    dense_output: bool = False,
) -> Any:
    """Solve the deterministic model from the zero state on [0, duration_s] (section 4)."""
    return scipy.integrate.solve_ivp(
        lambda t, y: deterministic_rhs(p, t, y),
        (0.0, float(p.duration_s)),
        np.zeros(6),
        method=method,
        t_eval=None if t_eval is None else np.asarray(t_eval, dtype=float),
        rtol=rtol,
        atol=atol,
        dense_output=dense_output,
    )


# --------------------------------------------------------------------------------------------
# Stochastic model (docs/model section 6)
# --------------------------------------------------------------------------------------------


def filter_alpha(p: Any) -> float:
    """Filter parameter alpha of eq. 14 (docs/model section 6).

    alpha = Omega0 (-zeta_f + sqrt(zeta_f^2 + zeta_f Omega0^3 A0^2 / (pi S0 - zeta_f Omega0^3 A0^2))).
    """
    Om = omega0(p)
    zf = float(p.filter_damping_ratio)
    A0 = float(p.sway_amplitude_m)
    S0 = float(p.noise_intensity_m2_per_s3)
    c = zf * Om**3 * A0**2
    den = math.pi * S0 - c
    if not den > 0.0:
        raise ValueError("eq. 14 needs pi S0 > zeta_f Omega0^3 A0^2")
    return Om * (-zf + math.sqrt(zf * zf + c / den))


def stationary_v0_variance(p: Any, alpha: float) -> float:
    """Stationary Var[v0] of the filter with parameter ``alpha`` (docs/model section 6).

    pi S0 alpha (alpha + 2 zeta_f Omega0) / (2 zeta_f Omega0^3 (Omega0^2 + 2 zeta_f Omega0 alpha
    + alpha^2)); it equals A0^2/2 when alpha = filter_alpha(p).
    """
    Om = omega0(p)
    zf = float(p.filter_damping_ratio)
    S0 = float(p.noise_intensity_m2_per_s3)
    return (
        math.pi
        * S0
        * alpha
        * (alpha + 2.0 * zf * Om)
        / (2.0 * zf * Om**3 * (Om * Om + 2.0 * zf * Om * alpha + alpha * alpha))
    )


def filter_matrices(p: Any) -> tuple[FloatArray, FloatArray]:
    """(F, g) of the linear filter d[v0, v0_dot, X] = F [v0, v0_dot, X] dt + g dW (section 6)."""
    Om = omega0(p)
    zf = float(p.filter_damping_ratio)
    alpha = filter_alpha(p)
    S0 = float(p.noise_intensity_m2_per_s3)
    F = np.array(
        [[0.0, 1.0, 0.0], [-Om * Om, -2.0 * zf * Om, 1.0], [0.0, 0.0, -alpha]], dtype=float
    )
    g = np.array([0.0, 0.0, alpha * math.sqrt(2.0 * math.pi * S0)])
    return F, g


def diffusion(p: Any) -> FloatArray:
    """Diffusion vector b = [0, ..., 0, alpha sqrt(2 pi S0)] (docs/model section 6)."""
    b = np.zeros(NSTATE)
    b[IX] = filter_alpha(p) * math.sqrt(2.0 * math.pi * float(p.noise_intensity_m2_per_s3))
    return b


def drift(p: Any, t: float, Y: ArrayLike) -> FloatArray:
    """Drift c(Y, t) of docs/model section 6 (eq. 17), evaluated directly from the equations.

    ``Y`` has shape (9,) or (9, n) (n samples); the result has the same shape.
    """
    Y = np.asarray(Y, dtype=float)
    c = modal_closed(p, length(p, t))
    Om = omega0(p)
    zf = float(p.filter_damping_ratio)
    alpha = filter_alpha(p)
    v0, v0d, X = Y[IV], Y[IVD], Y[IX]
    v0dd = X - 2.0 * zf * Om * v0d - Om * Om * v0
    mech = _mechanical_rhs(p, c, Y[:6], v0, v0d, v0dd)
    return np.array([*mech, v0d, v0dd, -alpha * X], dtype=float)


# --------------------------------------------------------------------------------------------
# Monomial expansion and Gaussian closure (docs/model section 7)
# --------------------------------------------------------------------------------------------

Poly = dict[tuple[int, ...], float]


def _padd(*terms: tuple[float, Poly]) -> Poly:
    """Linear combination sum(scale * poly)."""
    out: Poly = {}
    for scale, poly in terms:
        for mono, coef in poly.items():
            out[mono] = out.get(mono, 0.0) + scale * coef
    return out


def _pmul(a: Poly, b: Poly) -> Poly:
    """Product of two polynomials (monomials are sorted index tuples)."""
    out: Poly = {}
    for ma, ca in a.items():
        for mb, cb in b.items():
            mono = tuple(sorted(ma + mb))
            out[mono] = out.get(mono, 0.0) + ca * cb
    return out


def _var(i: int) -> Poly:
    return {(i,): 1.0}


def drift_monomials(p: Any, t: float) -> list[Poly]:
    """Drift of docs/model section 6 as 9 polynomials {sorted index tuple: coefficient}.

    Built symbolically from the equations of sections 4-6; every monomial has degree 1 to 3.
    """
    c = modal_closed(p, length(p, t))
    L = c["L"]
    UL = c["U_L"]
    EA = c["EA"]
    mr = c["modal_mass"]
    kd = float(p.tmd_stiffness_n_per_m)
    cd = float(p.tmd_damping_n_s_per_m)
    md = float(p.tmd_mass_kg)
    Om = omega0(p)
    zf = float(p.filter_damping_ratio)
    alpha = filter_alpha(p)

    q, qd, zd, zdd, u, ud = (_var(i) for i in range(6))
    v0, v0d, X = _var(IV), _var(IVD), _var(IX)
    v0dd = _padd((1.0, X), (-2.0 * zf * Om, v0d), (-Om * Om, v0))
    eps = _padd(
        (1.0 / L, u),
        (0.5 * c["s_qq"], _pmul(q, q)),
        (c["s_qv"], _pmul(q, v0)),
        (0.5 * c["s_vv"], _pmul(v0, v0)),
    )
    Fd = _padd((kd, zd), (-kd * UL, q), (cd, zdd), (-cd * UL, qd))
    G = _padd((c["C"], q), (-c["w"] * UL, v0))
    qdd = _padd(
        (-c["c_tilde"], qd),
        (-c["k_tilde"], q),
        (UL, Fd),
        (EA, _pmul(eps, G)),
        (c["e0"], v0),
        (c["e1"], v0d),
        (c["e2"], v0dd),
    )
    qdd = _padd((1.0 / mr, qdd))
    zddd = _padd((-1.0 / md, Fd), (kd * c["W_L"] / md, v0), (cd * c["W_L"] / md, v0d))
    udd = _padd((-EA / c["M_total"], eps))
    rows = [qd, qdd, zdd, zddd, ud, udd, v0d, v0dd, _padd((-alpha, X))]
    return [{mono: coef for mono, coef in row.items() if coef != 0.0} for row in rows]


def _gauss_moment(mono: Sequence[int], mean: FloatArray, cov: FloatArray) -> float:
    """E[prod Y_i] for jointly Gaussian Y, degree 0-3 (docs/model section 7)."""
    d = len(mono)
    if d == 0:
        return 1.0
    if d == 1:
        return float(mean[mono[0]])
    if d == 2:
        i, j = mono
        return float(mean[i] * mean[j] + cov[i, j])
    if d == 3:
        i, j, k = mono
        return float(
            mean[i] * mean[j] * mean[k]
            + mean[i] * cov[j, k]
            + mean[j] * cov[i, k]
            + mean[k] * cov[i, j]
        )
    raise ValueError("only monomials up to degree 3 are supported")


def expected_drift(p: Any, t: float, mean: ArrayLike, cov: ArrayLike) -> FloatArray:
    """E[c(Y)] for Y ~ N(mean, cov) via the monomial expansion (docs/model section 7)."""
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    out = np.zeros(NSTATE)
    for r, row in enumerate(drift_monomials(p, t)):
        out[r] = sum(coef * _gauss_moment(mono, mean, cov) for mono, coef in row.items())
    return out


def expected_jacobian(p: Any, t: float, mean: ArrayLike, cov: ArrayLike) -> FloatArray:
    """B = E[dc/dY] for Y ~ N(mean, cov) (docs/model section 7, eq. 30).

    Each monomial is differentiated symbolically (remove one occurrence of the variable, times
    its multiplicity) and the resulting monomial's Gaussian moment is taken.
    """
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    B = np.zeros((NSTATE, NSTATE))
    for r, row in enumerate(drift_monomials(p, t)):
        for mono, coef in row.items():
            for var in set(mono):
                mult = mono.count(var)
                rest = list(mono)
                rest.remove(var)
                B[r, var] += coef * mult * _gauss_moment(rest, mean, cov)
    return B


def moment_rhs(p: Any, t: float, mean: ArrayLike, cov: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Moment equations dmean = E[c], dcov = B cov + cov B^T + b b^T (docs/model section 7)."""
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    b = diffusion(p)
    B = expected_jacobian(p, t, mean, cov)
    dmean = expected_drift(p, t, mean, cov)
    dcov = B @ cov + cov @ B.T + np.outer(b, b)
    return dmean, dcov


def moment_initial_state(p: Any) -> tuple[FloatArray, FloatArray]:
    """mean0 = [0, 0, 0, 0, 0, 0, 0, A0 Omega0, 0] and cov0 = 0 (docs/model section 7)."""
    mean0 = np.zeros(NSTATE)
    mean0[IVD] = float(p.sway_amplitude_m) * omega0(p)
    return mean0, np.zeros((NSTATE, NSTATE))


_IU_ROWS, _IU_COLS = np.triu_indices(NSTATE)


def pack_moments(mean: FloatArray, cov: FloatArray) -> FloatArray:
    """[mean (9), upper triangle of cov row-major with i <= j (45)]."""
    return np.concatenate([mean, cov[_IU_ROWS, _IU_COLS]])


def unpack_moments(y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`pack_moments` for one packed vector (54,)."""
    mean = np.array(y[:NSTATE], dtype=float)
    cov = np.zeros((NSTATE, NSTATE))
    cov[_IU_ROWS, _IU_COLS] = y[NSTATE:]
    cov[_IU_COLS, _IU_ROWS] = y[NSTATE:]
    return mean, cov


def solve_moments_scipy(
    p: Any,
    t_eval: ArrayLike | None = None,
    method: str = "RK45",
    rtol: float = 1e-8,
    atol: float = 1e-12,
) -> tuple[Any, FloatArray, FloatArray]:
    """Integrate the EL moment equations on [0, duration_s] (docs/model section 7).

    Returns (solve_ivp result, mean (n, 9), cov (n, 9, 9)).
    """
    mean0, cov0 = moment_initial_state(p)

    def rhs(t: float, y: FloatArray) -> FloatArray:
        mean, cov = unpack_moments(y)
        dm, dc = moment_rhs(p, t, mean, cov)
        return pack_moments(dm, dc)

    res = scipy.integrate.solve_ivp(
        rhs,
        (0.0, float(p.duration_s)),
        pack_moments(mean0, cov0),
        method=method,
        t_eval=None if t_eval is None else np.asarray(t_eval, dtype=float),
        rtol=rtol,
        atol=atol,
    )
    n = res.y.shape[1]
    means = np.empty((n, NSTATE))
    covs = np.empty((n, NSTATE, NSTATE))
    for i in range(n):
        means[i], covs[i] = unpack_moments(res.y[:, i])
    return res, means, covs


def linear_system_matrix(p: Any, L: float) -> FloatArray:
    """Linear part A of the drift at length L, built row by row (docs/model sections 4, 6).

    c(Y) = A Y + (quadratic and cubic EA terms).  The only EA term in A is
    -EA u_M / (L (M + m_d)) in the u_M_ddot row; for EA = 0 the drift is exactly A Y.
    """
    c = modal_closed(p, L)
    UL = c["U_L"]
    mr = c["modal_mass"]
    kd = float(p.tmd_stiffness_n_per_m)
    cd = float(p.tmd_damping_n_s_per_m)
    md = float(p.tmd_mass_kg)
    Om = omega0(p)
    zf = float(p.filter_damping_ratio)
    alpha = filter_alpha(p)
    WL = c["W_L"]
    A = np.zeros((NSTATE, NSTATE))
    # q' = qdot
    A[IQ, IQD] = 1.0
    # m_r qdd = -ct qd - kt q + UL [kd (zd - UL q) + cd (zdd - UL qd)]
    #           + e0 v0 + e1 v0d + e2 (X - 2 zf Om v0d - Om^2 v0)
    A[IQD, IQ] = (-c["k_tilde"] - kd * UL * UL) / mr
    A[IQD, IQD] = (-c["c_tilde"] - cd * UL * UL) / mr
    A[IQD, IZ] = kd * UL / mr
    A[IQD, IZD] = cd * UL / mr
    A[IQD, IV] = (c["e0"] - c["e2"] * Om * Om) / mr
    A[IQD, IVD] = (c["e1"] - 2.0 * c["e2"] * zf * Om) / mr
    A[IQD, IX] = c["e2"] / mr
    # z_d' = z_d_dot
    A[IZ, IZD] = 1.0
    # m_d zdd = -kd (zd - UL q) - cd (zdd - UL qd) + kd WL v0 + cd WL v0d
    A[IZD, IQ] = kd * UL / md
    A[IZD, IQD] = cd * UL / md
    A[IZD, IZ] = -kd / md
    A[IZD, IZD] = -cd / md
    A[IZD, IV] = kd * WL / md
    A[IZD, IVD] = cd * WL / md
    # u_M' = u_M_dot ; (M + m_d) u_M'' = -EA u_M / L + nonlinear
    A[IU, IUD] = 1.0
    A[IUD, IU] = -c["EA"] / (L * c["M_total"])
    # filter
    A[IV, IVD] = 1.0
    A[IVD, IV] = -Om * Om
    A[IVD, IVD] = -2.0 * zf * Om
    A[IVD, IX] = 1.0
    A[IX, IX] = -alpha
    return A


# --------------------------------------------------------------------------------------------
# Monte Carlo (docs/model section 8)
# --------------------------------------------------------------------------------------------


def _psd_factor(Q: FloatArray) -> FloatArray:
    """A factor G with G G^T = Q for a symmetric PSD Q (Cholesky; eigen-decomposition if singular)."""
    Q = 0.5 * (Q + Q.T)
    if not np.any(Q):
        return np.zeros_like(Q)
    try:
        return np.asarray(np.linalg.cholesky(Q))
    except np.linalg.LinAlgError:
        vals, vecs = np.linalg.eigh(Q)
        return np.asarray(vecs * np.sqrt(np.clip(vals, 0.0, None)))


def filter_transition(p: Any, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact transition (Phi, Qd) of the filter over dt: Phi = expm(F dt), Qd by Van Loan."""
    F, g = filter_matrices(p)
    n = F.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -F
    M[:n, n:] = np.outer(g, g)
    M[n:, n:] = F.T
    E = scipy.linalg.expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)


def monte_carlo_numpy(
    p: Any,
    n_paths: int,
    seed: int,
    t_eval: ArrayLike,
    step_s: float = 5e-3,
) -> tuple[FloatArray, FloatArray]:
    """Monte Carlo of the nonlinear SDE (docs/model section 8), vectorised over paths.

    The filter (v0, v0_dot, X) is sampled exactly on the half-step grid (matrix exponential,
    Van Loan covariance); the six mechanical states are advanced by classical RK4 with step h
    using the filter at t, t + h/2, t + h.  Initial state: mean0 of section 7 for every path.
    Returns the sample mean (n, 9) and the sample covariance (n, 9, 9) (ddof = 1) at t_eval,
    which must lie on the step grid.
    """
    h = float(step_s)
    t_eval = np.atleast_1d(np.asarray(t_eval, dtype=float))
    idx = np.rint(t_eval / h).astype(np.int64)
    if not np.allclose(
        idx * h, t_eval, rtol=0.0, atol=1e-9 * max(1.0, float(np.max(np.abs(t_eval))))
    ):
        raise AssertionError("t_eval must lie on the step grid k * step_s")
    if np.any(idx < 0) or np.any(np.diff(idx) < 0):
        raise AssertionError("t_eval must be non-negative and non-decreasing")
    n_steps = int(idx.max()) if idx.size else 0

    rng = np.random.default_rng(seed)
    Phi, Qd = filter_transition(p, 0.5 * h)
    Gf = _psd_factor(Qd)
    Om = omega0(p)
    zf = float(p.filter_damping_ratio)

    mean0, _ = moment_initial_state(p)
    state = np.repeat(mean0[:, None], n_paths, axis=1)  # (9, n_paths)
    ddof = 1 if n_paths > 1 else 0

    means = np.empty((t_eval.size, NSTATE))
    covs = np.empty((t_eval.size, NSTATE, NSTATE))

    def record(k: int) -> None:
        for j in np.nonzero(idx == k)[0]:
            means[j] = state.mean(axis=1)
            covs[j] = np.atleast_2d(np.cov(state, ddof=ddof)) if n_paths > 1 else 0.0

    def mech(t: float, y: Any, f: FloatArray) -> FloatArray:
        c = modal_closed(p, length(p, t))
        v0, v0d, X = f[0], f[1], f[2]
        v0dd = X - 2.0 * zf * Om * v0d - Om * Om * v0
        return np.array(_mechanical_rhs(p, c, y, v0, v0d, v0dd))

    record(0)
    for k in range(n_steps):
        t = k * h
        f0 = state[6:]
        fm = Phi @ f0 + Gf @ rng.standard_normal((3, n_paths))
        f1 = Phi @ fm + Gf @ rng.standard_normal((3, n_paths))
        y = state[:6]
        k1 = mech(t, y, f0)
        k2 = mech(t + 0.5 * h, y + 0.5 * h * k1, fm)
        k3 = mech(t + 0.5 * h, y + 0.5 * h * k2, fm)
        k4 = mech(t + h, y + h * k3, f1)
        state = np.concatenate([y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4), f1])
        record(k + 1)
    return means, covs
