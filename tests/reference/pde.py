"""Finite-element solution of the moving-boundary cable PDE (docs/model §10.1), EA = 0.

An independent reference for the modal models: written from the PDE of docs/model §10.1 and its
fixed-domain weak form, not from the modal equations of docs/model §9–§10.2. It uses no mode
shape, no frequency equation and nothing from ``cablers`` except, optionally, a ``Params`` object
to read the parameter values from.

The problem (lateral motion only, x down from the top, the car at x = L(t)):

    m D²v/Dt² − (T_i v_x)_x = 0,  D/Dt = ∂_t + V ∂_x,  T_i = [M + m_d + m(L − x)](g − a),
    v(0, t) = v₀(t),  M v̈_M + T_i(L) v_x(L) + k(v_M − W_L v₀) − F_d = 0,  m_d z̈_d + F_d = 0,
    F_d = k_d(z_d − v_M) + c_d(ż_d − v̇_M),  v_M = v(L, t), v̇_M = Dv/Dt at x = L.

In the fixed domain ξ = x/L(t) ∈ [0, 1] with v = v₀ + φ(ξ, t), φ(0, t) = 0, the weak form of
docs/model §10.1 is, for every test function ψ with ψ(0) = 0 ((f, g) = ∫₀¹ f g dξ),

    mL(φ_tt, ψ) + 2mV((1−ξ)φ_ξt, ψ) + ((T_i − mV²(1−ξ)²)/L φ_ξ, ψ_ξ) + ma((1−ξ)φ_ξ, ψ)
      + ψ(1)[M(φ_tt(1) + v̈₀) + k(φ(1) + (1 − W_L)v₀) − F_d] = −mL v̈₀ (1, ψ),
    F_d = k_d(z_d − φ(1) − v₀) + c_d(ż_d − φ_t(1) − v̇₀).

Discretisation: continuous piecewise-linear elements on nodes 0 = ξ₀ < … < ξ_n = 1 (uniform by
default), consistent (not lumped) mass. The unknowns are φ at nodes 1…n (node n is the car) and
the absolute TMD displacement z_d, numbered last, so that every matrix is tridiagonal of size
n + 1. The ξ-integrals do not depend on time; they are computed once per element by 3-point
Gauss quadrature, which is exact here (the integrands are polynomials of degree ≤ 2 in ξ), and
the time-dependent matrices are scalar combinations of them:

    mass      M(t) = mL·M₀ + M e_car e_carᵀ + m_d e_d e_dᵀ
    damping   C(t) = 2mV·G₁ + c_d (TMD block)                       [+ optional Rayleigh part]
    stiffness K(t) = (g−a)(M+m_d)/L·K₀ + (g−a)m·K₁ − mV²/L·K₂ + ma·G₁ + k e_car e_carᵀ
                     + k_d (TMD block)
    force     f(t) = −mL v̈₀·F₁ − e_car[M v̈₀ + k(1 − W_L)v₀ + k_d v₀ + c_d v̇₀]
                     + e_d[k_d v₀ + c_d v̇₀]

with M₀ = (N_j, N_i), G₁ = ((1−ξ)N_j′, N_i), K₀ = (N_j′, N_i′), K₁ = ((1−ξ)N_j′, N_i′),
K₂ = ((1−ξ)²N_j′, N_i′), F₁ = (1, N_i) (row i: test function, column j: trial function). The
system M(t)ÿ + C(t)ẏ + K(t)y = f(t) is integrated in first-order form by SciPy's DOP853 with
tight tolerances; each right-hand side solves the tridiagonal mass matrix with LAPACK's gtsv
(banded storage throughout: the products with C and K are three vector operations each;
:meth:`CableFE.matrices` returns the same matrices as ``scipy.sparse`` for inspection).
Linear elements converge as O(h²) in the mesh size h, with an expansion in even powers of h on
uniform meshes, so :func:`richardson` of two meshes n and 2n removes the h² term.

Structural damping is off by default (ζ_r = 0 in the comparisons). ``rayleigh=(α, β)`` adds the
Rayleigh-type damping C_s = α·M_s(t) + β·K_s(t), M_s = mL·M₀ + M e_car e_carᵀ (cable and car),
K_s = (g−a)[(M+m_d)/L·K₀ + m·K₁] + k e_car e_carᵀ (the string and guide stiffness at V = 0); it
does not act on the TMD.

Initial state (:meth:`CableFE.initial_state`): ``"building"`` (default) is the state the modal
models start from, q = q̇ = 0: the cable on the building's linear base shape,
v = (1 + w x)v₀, i.e. φ(ξ) = ξ(W_L − 1)v₀ and φ_t = ξ d/dt[(W_L − 1)v₀] at t = 0 (exactly
representable by linear elements), TMD at rest (z_d = ż_d = 0). ``"rest"`` is φ = φ_t = 0.

Outputs (:class:`PdeSolution`): the car relative to the building at the car's height,
v̄_M = φ(1) + (1 − W_L)v₀ (the guide-spring deflection, v(L) − W_L v₀), the absolute car
displacement v_M = v₀ + φ(1), the absolute TMD displacement z_d, and the energy of
docs/model §10.1 evaluated on the finite-element field:

    E = ½∫₀ᴸ m p² dx + ½∫₀ᴸ T_i v_x² dx + ½M v̇_M² + ½k(v_M − W_L v₀)²,  p = v_t + V v_x,

(with v₀ ≡ 0 exactly the functional of the identity dE/dt = −½V(T(0) − mV²)v_x(0)²), and the TMD's
own energy ½m_d ż_d² + ½k_d(z_d − v_M)² separately.

The entry slope v_x(0, t) (:meth:`CableFE.entry_slope`) is computed from the discrete equations,
as the reaction at the fixed node 0: testing the PDE with the hat function ψ₀ of node 0 and
integrating by parts gives (T_i(0) − mV²) v_x(0) = −B(φ, ψ₀), where B(φ, ψ) is the left side of
the weak form minus its right side. This "consistent flux" converges as O(h²), like E, whereas
the slope of the first element, φ(ξ₁)/(ξ₁L) ≈ v_x(ξ₁L/2), is only O(h) (also returned, as
``entry_slope_naive``, for comparison). The identity holds for any constant a; if a varies
(a jerk-limited trip), ∂T_i/∂t gains −ȧ[M + m_d + m(L − x)] and dE/dt the extra term
−½ȧ∫₀ᴸ [M + m_d + m(L − x)] v_x² dx.

Accuracy (tests/test_reference_pde.py, tests/data/make_pde_reference.py): at V = 0 the
eigenfrequencies and the harmonic response converge as h² (observed orders 2.000); the N-mode
Galerkin frequencies and responses converge to the extrapolated limit as docs/model §9.8 says. For
the paper's run the series v̄_M(t), z_d(t) converge as h², and Richardson's remainder about as
h^2.5 (the initial state is not compatible with the PDE at the corner ξ = 0, t = 0 to second
order, so a weak discontinuity travels along the cable); :data:`CI_MESHES` with
:data:`CI_TOLERANCES` reproduce the whole series to 2.2e-5 (down) and 4.5e-5 (up) of the peaks.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.linalg.lapack
import scipy.sparse
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
Scalar = Callable[[float], float]

#: Where :func:`paper_run_reference` reads the stored series from (tests/data/pde).
DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "pde"

# 3-point Gauss–Legendre rule on [0, 1]: exact for polynomials of degree ≤ 5.
_GAUSS_X = 0.5 + 0.5 * np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GAUSS_W = np.array([5.0, 8.0, 5.0]) / 18.0


# --------------------------------------------------------------------------------------------
# Parameters, travel and sway
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CableParams:
    """The parameters the PDE needs (SI), defaults the paper's (docs/model §1).

    Build one from a ``cablers.Params`` (or any object with these attribute names) with
    :meth:`of`; fields not present on that object keep their defaults here.
    """

    rope_count: int = 6
    rope_mass_per_length_kg_per_m: float = 2.18
    car_mass_kg: float = 6768.0
    tmd_mass_kg: float = 382.85
    tmd_stiffness_n_per_m: float = 150.20
    tmd_damping_n_s_per_m: float = 61.04
    guide_stiffness_n_per_m: float = 2800.0
    gravity_m_per_s2: float = 9.81
    building_height_m: float = 261.86
    initial_length_m: float = 58.66
    speed_m_per_s: float = 2.5
    acceleration_m_per_s2: float = 0.0
    sway_amplitude_m: float = 0.1
    sway_frequency_hz: float = 0.105
    duration_s: float = 80.0

    @classmethod
    def of(cls, params: Any = None, **overrides: Any) -> CableParams:
        """From ``params`` (e.g. ``cablers.Params``; ``None``: the defaults) and overrides."""
        values: dict[str, Any] = {}
        names = [f.name for f in dataclasses.fields(cls)]
        if params is not None:
            for name in names:
                if hasattr(params, name):
                    values[name] = getattr(params, name)
        unknown = set(overrides) - set(names)
        if unknown:
            raise TypeError(f"unknown parameter(s): {sorted(unknown)}")
        values.update(overrides)
        return cls(**values)

    @property
    def mass_per_length(self) -> float:
        """m = n_r m₁ [kg/m]."""
        return float(self.rope_count) * float(self.rope_mass_per_length_kg_per_m)

    @property
    def omega0(self) -> float:
        """Ω₀ = 2π f₀ [rad/s]."""
        return 2.0 * math.pi * float(self.sway_frequency_hz)

    def bending_at_car(self, length: float) -> float:
        """W_L = W((Z₀ − L)/Z₀), W(η) = 3η² − 2η³ (docs/model §2)."""
        eta = (self.building_height_m - length) / self.building_height_m
        return 3.0 * eta**2 - 2.0 * eta**3

    def bending_at_car_slope(self, length: float) -> float:
        """dW_L/dL = −W′(η)/Z₀ = −6η(1 − η)/Z₀."""
        eta = (self.building_height_m - length) / self.building_height_m
        return -6.0 * eta * (1.0 - eta) / self.building_height_m


@dataclass(frozen=True)
class Travel:
    """The car's travel: L(t) [m], V(t) = L̇ [m/s], a(t) = L̈ [m/s²] as callables of t [s]."""

    length: Scalar
    speed: Scalar
    acceleration: Scalar

    @classmethod
    def constant_acceleration(
        cls, initial_length: float, speed: float, acceleration: float = 0.0
    ) -> Travel:
        """L = L₀ + V t + a t²/2 (docs/model §2)."""
        L0, V, a = float(initial_length), float(speed), float(acceleration)
        return cls(
            length=lambda t: L0 + V * t + 0.5 * a * t * t,
            speed=lambda t: V + a * t,
            acceleration=lambda t: a,
        )

    @classmethod
    def parked(cls, length: float) -> Travel:
        """V = a = 0 at L."""
        return cls.constant_acceleration(length, 0.0, 0.0)


@dataclass(frozen=True)
class Sway:
    """The building's sway at the top: v₀(t), v̇₀(t), v̈₀(t) as callables of t [s]."""

    displacement: Scalar
    velocity: Scalar
    acceleration: Scalar

    @classmethod
    def harmonic(cls, amplitude: float, omega: float) -> Sway:
        """v₀ = A₀ sin Ω₀t."""
        A, w = float(amplitude), float(omega)
        return cls(
            displacement=lambda t: A * math.sin(w * t),
            velocity=lambda t: A * w * math.cos(w * t),
            acceleration=lambda t: -A * w * w * math.sin(w * t),
        )

    @classmethod
    def none(cls) -> Sway:
        """v₀ ≡ 0."""
        return cls(lambda t: 0.0, lambda t: 0.0, lambda t: 0.0)


# --------------------------------------------------------------------------------------------
# Element integrals
# --------------------------------------------------------------------------------------------


def _uniform_nodes(n_elements: int) -> FloatArray:
    return np.linspace(0.0, 1.0, int(n_elements) + 1)


def element_integrals(nodes: ArrayLike) -> dict[str, FloatArray]:
    """The time-independent ξ-integrals over the hat functions of ``nodes`` (all n + 1 nodes).

    Returns the tridiagonal node matrices as bands ``(lower, main, upper)`` of shape (3, n + 1)
    (``lower[i] = A[i+1, i]``, ``upper[i] = A[i, i+1]``, the last entry of each off-band unused)
    for M₀ = (N_j, N_i), G₁ = ((1−ξ)N_j′, N_i), K₀ = (N_j′, N_i′), K₁ = ((1−ξ)N_j′, N_i′),
    K₂ = ((1−ξ)²N_j′, N_i′), and the vector F₁ = (1, N_i). Row i is the test function, column j
    the trial function. 3-point Gauss quadrature per element is exact for these integrands.
    """
    xi = np.asarray(nodes, dtype=float)
    if xi.ndim != 1 or xi.size < 2 or xi[0] != 0.0 or xi[-1] != 1.0 or np.any(np.diff(xi) <= 0):
        raise ValueError("nodes must increase strictly from 0 to 1")
    n_nodes = xi.size
    h = np.diff(xi)  # (n_el,)
    xq = xi[:-1, None] + h[:, None] * _GAUSS_X[None, :]  # (n_el, 3)
    wq = h[:, None] * _GAUSS_W[None, :]
    # Local shape functions at the Gauss points: a = left node, b = right node.
    Na = (xi[1:, None] - xq) / h[:, None]
    Nb = (xq - xi[:-1, None]) / h[:, None]
    dNa = -1.0 / h[:, None]
    dNb = 1.0 / h[:, None]
    shapes = (Na, Nb)
    slopes = (dNa * np.ones_like(xq), dNb * np.ones_like(xq))
    one_minus = 1.0 - xq

    def local(weight: FloatArray, test_kind: str, trial_kind: str) -> FloatArray:
        """Local 2 × 2 matrices ∫ weight · trial · test for every element, (n_el, 2, 2)."""
        test = shapes if test_kind == "N" else slopes
        trial = shapes if trial_kind == "N" else slopes
        out = np.empty((h.size, 2, 2))
        for i in range(2):
            for j in range(2):
                out[:, i, j] = np.sum(wq * weight * test[i] * trial[j], axis=1)
        if test_kind == trial_kind:
            out[:, 1, 0] = out[:, 0, 1]  # symmetric integrand: exactly symmetric in round-off
        return out

    def bands(loc: FloatArray) -> FloatArray:
        b = np.zeros((3, n_nodes))
        b[1, :-1] += loc[:, 0, 0]
        b[1, 1:] += loc[:, 1, 1]
        b[2, :-1] = loc[:, 1, 0]  # A[i+1, i]
        b[0, :-1] = loc[:, 0, 1]  # A[i, i+1]
        return b

    ones = np.ones_like(xq)
    out = {
        "M0": bands(local(ones, "N", "N")),
        "G1": bands(local(one_minus, "N", "dN")),
        "K0": bands(local(ones, "dN", "dN")),
        "K1": bands(local(one_minus, "dN", "dN")),
        "K2": bands(local(one_minus**2, "dN", "dN")),
    }
    F1 = np.zeros(n_nodes)
    F1[:-1] += np.sum(wq * Na, axis=1)
    F1[1:] += np.sum(wq * Nb, axis=1)
    out["F1"] = F1
    return out


def _tri_matvec(b: FloatArray, x: FloatArray) -> FloatArray:
    """(lower, main, upper) bands of shape (3, N) times x."""
    y: FloatArray = b[1] * x
    y[:-1] += b[0, :-1] * x[1:]
    y[1:] += b[2, :-1] * x[:-1]
    return y


def _tri_to_sparse(b: FloatArray) -> scipy.sparse.csr_matrix:
    N = b.shape[1]
    return scipy.sparse.diags([b[2, :-1], b[1], b[0, :-1]], [-1, 0, 1], shape=(N, N), format="csr")


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Peak:
    """max over the run of |x(t)|, refined by a parabola through the largest sample."""

    value: float
    time_s: float


@dataclass(frozen=True)
class PdeSolution:
    """A finite-element solution on the output grid ``t`` (all arrays of shape (len(t),)).

    ``vbar_M`` = v̄_M = φ(1) + (1 − W_L)v₀ [m] (car relative to the building at its height),
    ``v_M`` = v₀ + φ(1) [m] (absolute), ``z_d`` [m] (absolute), ``length`` L(t) [m],
    ``energy`` E of docs/model §10.1 [J] and ``energy_tmd`` [J] (NaN when not requested),
    ``entry_slope`` v_x(0, t) from the reaction at node 0 and ``entry_slope_naive`` the first
    element's slope. ``flux_integral`` / ``flux_integral_naive`` are ∫₀ᵗ −½V(T(0) − mV²)v_x(0)² dt
    integrated along with the ODE from the two slopes (NaN unless ``track_flux``). ``peak_vbar_M``
    and ``peak_z_d`` are the peaks of |v̄_M| and |z_d| over the run, found on a fine internal grid
    (``peak_dt``) and refined by a parabola. ``nodes`` and the final nodal state are kept.
    """

    t: FloatArray
    vbar_M: FloatArray
    v_M: FloatArray
    z_d: FloatArray
    length: FloatArray
    energy: FloatArray
    energy_tmd: FloatArray
    entry_slope: FloatArray
    entry_slope_naive: FloatArray
    flux_integral: FloatArray
    flux_integral_naive: FloatArray
    peak_vbar_M: Peak
    peak_z_d: Peak
    n_elements: int
    nodes: FloatArray
    final_state: FloatArray
    nfev: int
    n_steps: int
    wall_s: float


@dataclass(frozen=True)
class HarmonicResponse:
    """Complex amplitudes of the steady state to v₀ = Re(A₀ e^{iΩt}) at fixed L (V = a = 0).

    ``phi`` holds φ at nodes 0…n (φ(0) = 0); ``vbar_M`` = φ(1) + (1 − W_L)A₀, ``v_M`` =
    A₀ + φ(1), ``z_d`` (absolute); take ``abs()`` for the amplitudes.
    """

    omega: float
    length: float
    phi: NDArray[np.complex128]
    vbar_M: complex
    v_M: complex
    z_d: complex


# --------------------------------------------------------------------------------------------
# The finite-element system
# --------------------------------------------------------------------------------------------


class CableFE:
    """Linear finite elements for the moving-boundary cable PDE of docs/model §10.1 (EA = 0).

    Parameters
    ----------
    params:
        A ``cablers.Params``, a :class:`CableParams` or ``None`` (the paper's defaults);
        keyword ``overrides`` replace single fields (same names as ``cablers.Params``).
    n_elements:
        Number of uniform elements in ξ (ignored when ``nodes`` is given).
    nodes:
        Optional node coordinates 0 = ξ₀ < … < ξ_n = 1 (a graded mesh).
    travel:
        :class:`Travel` (callables L(t), V(t), a(t)); default L₀ + V t + a t²/2 from ``params``.
    sway:
        :class:`Sway` (callables v₀, v̇₀, v̈₀); default A₀ sin Ω₀t from ``params``.
    rayleigh:
        Optional (α, β) of the Rayleigh-type structural damping described in the module's
        docstring; ``None`` (default): no structural damping (ζ_r = 0).
    """

    def __init__(
        self,
        params: Any = None,
        *,
        n_elements: int = 64,
        nodes: ArrayLike | None = None,
        travel: Travel | None = None,
        sway: Sway | None = None,
        rayleigh: tuple[float, float] | None = None,
        **overrides: Any,
    ) -> None:
        p = (
            params
            if isinstance(params, CableParams) and not overrides
            else CableParams.of(params, **overrides)
        )
        self.p = p
        self.travel = travel or Travel.constant_acceleration(
            p.initial_length_m, p.speed_m_per_s, p.acceleration_m_per_s2
        )
        self.sway = sway or Sway.harmonic(p.sway_amplitude_m, p.omega0)
        self.rayleigh = None if rayleigh is None else (float(rayleigh[0]), float(rayleigh[1]))
        xi = _uniform_nodes(n_elements) if nodes is None else np.asarray(nodes, dtype=float)
        self.nodes = xi
        self.n_elements = xi.size - 1
        n = self.n_elements
        self.n_dof = n + 1  # φ at nodes 1..n, then z_d
        self.i_car = n - 1
        self.i_tmd = n
        ints = element_integrals(xi)
        self._ints = ints

        def dof_bands(b: FloatArray) -> FloatArray:
            """Node bands (3, n+1) → dof bands (3, n+1): drop node 0, append the z_d dof."""
            out = np.zeros((3, self.n_dof))
            out[:, :n] = b[:, 1:]
            out[0, n - 1] = 0.0  # no cable coupling between the car node and z_d
            out[2, n - 1] = 0.0
            return out

        self._M0 = dof_bands(ints["M0"])
        self._G1 = dof_bands(ints["G1"])
        self._K0 = dof_bands(ints["K0"])
        self._K1 = dof_bands(ints["K1"])
        self._K2 = dof_bands(ints["K2"])
        self._F1 = np.zeros(self.n_dof)
        self._F1[:n] = ints["F1"][1:]
        # Row of node 0 (its coupling with node 1) for the reaction, and F₁ at node 0.
        self._row0 = {k: float(ints[k][0, 0]) for k in ("M0", "G1", "K0", "K1", "K2")}
        self._F1_0 = float(ints["F1"][0])
        # Constant parts: car mass, guide spring, the TMD.
        M, md = p.car_mass_kg, p.tmd_mass_kg
        kd, cd, k = p.tmd_stiffness_n_per_m, p.tmd_damping_n_s_per_m, p.guide_stiffness_n_per_m
        ic, it = self.i_car, self.i_tmd
        self._Mc = np.zeros((3, self.n_dof))
        self._Mc[1, ic] = M
        self._Mc[1, it] = md
        self._Kc = np.zeros((3, self.n_dof))
        self._Kc[1, ic] = k + kd
        self._Kc[1, it] = kd
        self._Kc[0, ic] = self._Kc[2, ic] = -kd
        self._Cc = np.zeros((3, self.n_dof))
        self._Cc[1, ic] = cd
        self._Cc[1, it] = cd
        self._Cc[0, ic] = self._Cc[2, ic] = -cd
        self._Ecar = np.zeros((3, self.n_dof))
        self._Ecar[1, ic] = 1.0
        # Stacked bands for one BLAS call per combination: [M0, G1, K0, K1, K2, Ecar, Mc, Kc, Cc].
        self._stack = np.stack(
            [
                self._M0,
                self._G1,
                self._K0,
                self._K1,
                self._K2,
                self._Ecar,
                self._Mc,
                self._Kc,
                self._Cc,
            ]
        ).reshape(9, -1)
        # Quadrature data for the energy: Gauss points and shape values per element.
        h = np.diff(xi)
        self._h = h
        self._xq = xi[:-1, None] + h[:, None] * _GAUSS_X[None, :]
        self._wq = h[:, None] * _GAUSS_W[None, :]
        self._Na = (xi[1:, None] - self._xq) / h[:, None]
        self._Nb = 1.0 - self._Na

    # ---- coefficients ---------------------------------------------------------------------

    def scalars(self, t: float) -> dict[str, float]:
        """L, V, a, W_L, v₀, v̇₀, v̈₀ at t."""
        L = float(self.travel.length(t))
        return {
            "L": L,
            "V": float(self.travel.speed(t)),
            "a": float(self.travel.acceleration(t)),
            "W_L": self.p.bending_at_car(L),
            "v0": float(self.sway.displacement(t)),
            "v0d": float(self.sway.velocity(t)),
            "v0dd": float(self.sway.acceleration(t)),
        }

    def _weights(self, s: dict[str, float]) -> FloatArray:
        """(3, 9) coefficients of the stacked bands [M₀, G₁, K₀, K₁, K₂, e_car, mass, stiffness,
        damping constants] in the mass, damping and stiffness matrices (rows in that order)."""
        p = self.p
        m, M, md = p.mass_per_length, p.car_mass_kg, p.tmd_mass_kg
        L, V, a = s["L"], s["V"], s["a"]
        ga = p.gravity_m_per_s2 - a
        mL, kT0, kT1 = m * L, ga * (M + md) / L, ga * m
        W = np.array(
            [
                [mL, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
                [0.0, 2.0 * m * V, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                [0.0, m * a, kT0, kT1, -m * V * V / L, 0.0, 0.0, 1.0, 0.0],
            ]
        )
        if self.rayleigh is not None:
            alpha, beta = self.rayleigh
            k = p.guide_stiffness_n_per_m
            W[1, 0] += alpha * mL
            W[1, 5] += alpha * M + beta * k
            W[1, 2] += beta * kT0
            W[1, 3] += beta * kT1
        return W

    def _bands(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray, dict[str, float]]:
        """Bands of M(t), C(t), K(t) (each (3, n + 1)) and the scalars at t."""
        s = self.scalars(t)
        B = (self._weights(s) @ self._stack).reshape(3, 3, self.n_dof)
        return B[0], B[1], B[2], s

    def force(self, t: float, s: dict[str, float] | None = None) -> FloatArray:
        """f(t), the right side of M ÿ + C ẏ + K y = f."""
        s = s or self.scalars(t)
        p = self.p
        m, M = p.mass_per_length, p.car_mass_kg
        kd, cd, k = p.tmd_stiffness_n_per_m, p.tmd_damping_n_s_per_m, p.guide_stiffness_n_per_m
        f = (-m * s["L"] * s["v0dd"]) * self._F1
        f[self.i_car] -= (
            M * s["v0dd"] + k * (1.0 - s["W_L"]) * s["v0"] + kd * s["v0"] + cd * s["v0d"]
        )
        f[self.i_tmd] += kd * s["v0"] + cd * s["v0d"]
        return f

    def matrices(
        self, t: float
    ) -> tuple[scipy.sparse.csr_matrix, scipy.sparse.csr_matrix, scipy.sparse.csr_matrix]:
        """(M(t), C(t), K(t)) as ``scipy.sparse`` CSR matrices of size n + 1."""
        bm, bc, bk, _ = self._bands(t)
        return _tri_to_sparse(bm), _tri_to_sparse(bc), _tri_to_sparse(bk)

    def acceleration(self, t: float, x: FloatArray, u: FloatArray) -> FloatArray:
        """ÿ = M⁻¹(f − C ẏ − K y) at t for the displacements x and velocities u."""
        bm, bc, bk, s = self._bands(t)
        r = self.force(t, s) - _tri_matvec(bc, u) - _tri_matvec(bk, x)
        _, _, _, acc, info = scipy.linalg.lapack.dgtsv(bm[2, :-1], bm[1], bm[0, :-1], r)
        if info != 0:  # pragma: no cover
            raise np.linalg.LinAlgError(f"gtsv failed (info = {info})")
        return np.asarray(acc, dtype=float)

    def rhs(self, t: float, y: FloatArray) -> FloatArray:
        """First-order right side for y = [x, ẋ]."""
        N = self.n_dof
        x, u = y[:N], y[N:]
        return np.concatenate([u, self.acceleration(t, x, u)])

    # ---- derived quantities ---------------------------------------------------------------

    def entry_slope(self, t: float, x: FloatArray, u: FloatArray, acc: FloatArray) -> float:
        """v_x(0, t) from the reaction at node 0: (T_i(0) − mV²) v_x(0) = −B(φ, ψ₀).

        ``acc`` is ÿ (from :meth:`acceleration`); see the module's docstring.
        """
        s = self.scalars(t)
        p = self.p
        m, M, md, g = p.mass_per_length, p.car_mass_kg, p.tmd_mass_kg, p.gravity_m_per_s2
        L, V, a = s["L"], s["V"], s["a"]
        r0 = self._row0
        stiff = (
            (g - a) * ((M + md) / L * r0["K0"] + m * r0["K1"])
            - m * V * V / L * r0["K2"]
            + m * a * r0["G1"]
        )
        B = m * L * r0["M0"] * acc[0] + 2 * m * V * r0["G1"] * u[0] + stiff * x[0]
        B += m * L * s["v0dd"] * self._F1_0
        if self.rayleigh is not None:
            alpha, beta = self.rayleigh
            B += alpha * m * L * r0["M0"] * u[0]
            B += beta * (g - a) * ((M + md) / L * r0["K0"] + m * r0["K1"]) * u[0]
        T0 = (M + md + m * L) * (g - a)
        return float(-B / (T0 - m * V * V))

    def entry_slope_naive(self, t: float, x: FloatArray) -> float:
        """The first element's slope φ(ξ₁)/(ξ₁ L): an O(h) approximation of v_x(0)."""
        return float(x[0] / (self.nodes[1] * self.travel.length(t)))

    def entry_flux(self, t: float, slope: float) -> float:
        """−½V(T(0) − mV²) slope², the energy rate through the entry point (docs/model §10.1),
        T(0) = (M + m_d + mL)(g − a); see the module's docstring for a varying a."""
        s = self.scalars(t)
        p = self.p
        m = p.mass_per_length
        T0 = (p.car_mass_kg + p.tmd_mass_kg + m * s["L"]) * (p.gravity_m_per_s2 - s["a"])
        return -0.5 * s["V"] * (T0 - m * s["V"] ** 2) * slope * slope

    def energy(self, t: float, x: FloatArray, u: FloatArray) -> tuple[float, float]:
        """(E, E_tmd): E of docs/model §10.1 on the finite-element field, and the TMD's energy.

        E = ½∫m p² dx + ½∫T_i v_x² dx + ½M v̇_M² + ½k(v_M − W_L v₀)², p = v_t + V v_x =
        v̇₀ + φ_t + (1−ξ)(V/L)φ_ξ, v_x = φ_ξ/L, integrated exactly per element (Gauss 3-point);
        E_tmd = ½m_d ż_d² + ½k_d(z_d − v_M)².
        """
        s = self.scalars(t)
        p = self.p
        m, M, md, g = p.mass_per_length, p.car_mass_kg, p.tmd_mass_kg, p.gravity_m_per_s2
        L, V, a = s["L"], s["V"], s["a"]
        n = self.n_elements
        phi = np.concatenate([[0.0], x[:n]])
        dphi = np.concatenate([[0.0], u[:n]])
        slope = np.diff(phi) / self._h  # φ_ξ per element
        phit = dphi[:-1, None] * self._Na + dphi[1:, None] * self._Nb
        pq = s["v0d"] + phit + (1.0 - self._xq) * (V / L) * slope[:, None]
        Tq_over_L = (g - a) * ((M + md) / L + m * (1.0 - self._xq))
        E = 0.5 * np.sum(self._wq * (m * L * pq**2 + Tq_over_L * slope[:, None] ** 2))
        vM, vMd = s["v0"] + x[self.i_car], s["v0d"] + u[self.i_car]
        E += 0.5 * M * vMd**2 + 0.5 * p.guide_stiffness_n_per_m * (vM - s["W_L"] * s["v0"]) ** 2
        zd, zdd = x[self.i_tmd], u[self.i_tmd]
        E_tmd = 0.5 * md * zdd**2 + 0.5 * p.tmd_stiffness_n_per_m * (zd - vM) ** 2
        return float(E), float(E_tmd)

    def initial_state(
        self, kind: Literal["building", "rest"] = "building", t0: float = 0.0
    ) -> FloatArray:
        """y(t0) = [x, ẋ]: ``"building"``: φ = ξ(W_L − 1)v₀ and its ξ-frame time derivative
        ξ[(W_L − 1)v̇₀ + V W_L′ v₀] (the modal models' q = q̇ = 0), z_d = ż_d = 0; ``"rest"``:
        everything zero."""
        N = self.n_dof
        y = np.zeros(2 * N)
        if kind == "rest":
            return y
        if kind != "building":
            raise ValueError(f"initial state must be 'building' or 'rest', not {kind!r}")
        s = self.scalars(t0)
        dW = self.p.bending_at_car_slope(s["L"])
        xi = self.nodes[1:]
        y[: N - 1] = xi * (s["W_L"] - 1.0) * s["v0"]
        y[N : 2 * N - 1] = xi * ((s["W_L"] - 1.0) * s["v0d"] + s["V"] * dW * s["v0"])
        return y

    # ---- time integration -----------------------------------------------------------------

    def solve(
        self,
        t_eval: ArrayLike | None = None,
        *,
        t_end: float | None = None,
        y0: FloatArray | None = None,
        initial: Literal["building", "rest"] = "building",
        rtol: float = 1e-10,
        atol: float = 1e-12,
        method: str = "DOP853",
        peak_dt: float = 0.01,
        breakpoints: Sequence[float] = (),
        with_energy: bool = True,
        track_flux: bool = False,
    ) -> PdeSolution:
        """Integrate from ``t_eval[0]`` to ``t_end`` (default ``t_eval[-1]``).

        ``t_eval``: output grid (default: 0 to ``t_end`` or ``duration_s`` in 0.05 s steps).
        ``y0``: initial [x, ẋ] (default :meth:`initial_state` of kind ``initial``). DOP853 with
        ``rtol``/``atol`` (SciPy's ``OdeSolver`` classes, stepped here so that only the outputs
        are kept; any of DOP853, RK45, Radau, BDF). ``breakpoints``: times where the travel
        or sway are not smooth (e.g. the phases of a jerk-limited trip); the integration is
        restarted there instead of stepping across. ``track_flux`` integrates the entry flux
        (both slopes) as two extra ODE states. Peaks are taken on a ``peak_dt`` grid.
        """
        if t_eval is None:
            t_end = float(self.p.duration_s if t_end is None else t_end)
            t_out = np.linspace(0.0, t_end, round(t_end / 0.05) + 1)
        else:
            t_out = np.asarray(t_eval, dtype=float)
            t_end = float(t_out[-1] if t_end is None else t_end)
        t0 = float(t_out[0])
        N = self.n_dof
        y = self.initial_state(initial, t0) if y0 is None else np.asarray(y0, float).copy()
        if track_flux:
            y = np.concatenate([y, [0.0, 0.0]])

        def fun(t: float, yy: FloatArray) -> FloatArray:
            x, u = yy[:N], yy[N : 2 * N]
            acc = self.acceleration(t, x, u)
            if not track_flux:
                return np.concatenate([u, acc])
            f1 = self.entry_flux(t, self.entry_slope(t, x, u, acc))
            f2 = self.entry_flux(t, self.entry_slope_naive(t, x))
            return np.concatenate([u, acc, [f1, f2]])

        n_peak = max(2, math.ceil((t_end - t0) / peak_dt) + 1)
        t_peak = np.linspace(t0, t_end, n_peak)
        ys_out = np.empty((t_out.size, y.size))
        pk = np.empty((t_peak.size, 2))
        stops = sorted({t0, t_end, *[float(b) for b in breakpoints if t0 < b < t_end]})
        io = ip = 0
        nfev = n_steps = 0
        start = time.perf_counter()

        def record(t_upto: float, interp: Callable[[float], FloatArray]) -> None:
            """Evaluate the outputs at every grid time ≤ t_upto not yet evaluated."""
            nonlocal io, ip
            while io < t_out.size and t_out[io] <= t_upto + 1e-12:
                ys_out[io] = interp(t_out[io])
                io += 1
            while ip < t_peak.size and t_peak[ip] <= t_upto + 1e-12:
                yp = interp(t_peak[ip])
                s = self.scalars(t_peak[ip])
                pk[ip, 0] = yp[self.i_car] + (1.0 - s["W_L"]) * s["v0"]
                pk[ip, 1] = yp[self.i_tmd]
                ip += 1

        for seg0, seg1 in itertools.pairwise(stops):
            solver = _METHODS[method](fun, seg0, y, seg1, rtol=rtol, atol=atol)
            record(seg0, functools.partial(_constant, y.copy()))  # grid times = seg0 only
            while solver.status == "running":
                msg = solver.step()
                if solver.status == "failed":
                    raise RuntimeError(f"integration failed at t = {solver.t}: {msg}")
                n_steps += 1
                record(solver.t, solver.dense_output())
            nfev += solver.nfev
            y = solver.y.copy()
        wall = time.perf_counter() - start
        if io < t_out.size or ip < t_peak.size:  # pragma: no cover
            raise RuntimeError("output grid not covered")

        sc = [self.scalars(float(t)) for t in t_out]
        W_L = np.array([s["W_L"] for s in sc])
        v0 = np.array([s["v0"] for s in sc])
        phiL = ys_out[:, self.i_car]
        energy = np.full(t_out.size, np.nan)
        energy_tmd = np.full(t_out.size, np.nan)
        slope = np.full(t_out.size, np.nan)
        slope_naive = np.full(t_out.size, np.nan)
        if with_energy:
            for i, t in enumerate(t_out):
                x, u = ys_out[i, :N], ys_out[i, N : 2 * N]
                energy[i], energy_tmd[i] = self.energy(float(t), x, u)
                acc = self.acceleration(float(t), x, u)
                slope[i] = self.entry_slope(float(t), x, u, acc)
                slope_naive[i] = self.entry_slope_naive(float(t), x)
        nan = np.full(t_out.size, np.nan)
        return PdeSolution(
            t=t_out,
            vbar_M=phiL + (1.0 - W_L) * v0,
            v_M=v0 + phiL,
            z_d=ys_out[:, self.i_tmd].copy(),
            length=np.array([s["L"] for s in sc]),
            energy=energy,
            energy_tmd=energy_tmd,
            entry_slope=slope,
            entry_slope_naive=slope_naive,
            flux_integral=ys_out[:, 2 * N] if track_flux else nan,
            flux_integral_naive=ys_out[:, 2 * N + 1] if track_flux else nan,
            peak_vbar_M=peak_of(t_peak, pk[:, 0]),
            peak_z_d=peak_of(t_peak, pk[:, 1]),
            n_elements=self.n_elements,
            nodes=self.nodes,
            final_state=y[: 2 * N].copy(),
            nfev=nfev,
            n_steps=n_steps,
            wall_s=wall,
        )

    # ---- fixed length ---------------------------------------------------------------------

    def _fixed_length_matrices(self, length: float, with_tmd: bool) -> tuple[Any, Any, Any]:
        """(M, C, K) at L = ``length``, V = a = 0; without the TMD (k_d = c_d = 0, its dof
        removed) unless ``with_tmd``."""
        p = self.p
        if not with_tmd:
            p = dataclasses.replace(p, tmd_stiffness_n_per_m=0.0, tmd_damping_n_s_per_m=0.0)
        fixed = CableFE(
            p,
            nodes=self.nodes,
            travel=Travel.parked(length),
            sway=self.sway,
            rayleigh=self.rayleigh,
        )
        Mm, Cm, Km = fixed.matrices(0.0)
        if not with_tmd:
            n = self.n_elements
            Mm, Cm, Km = (A[:n, :n] for A in (Mm, Cm, Km))
        return Mm, Cm, Km

    def eigenfrequencies(self, length: float, count: int = 3, with_tmd: bool = False) -> FloatArray:
        """The ``count`` lowest ω [rad/s] of K x = ω² M x at fixed L (V = a = 0).

        ``with_tmd=False`` detaches the TMD (k_d = c_d = 0, its dof removed); m_d still hangs on
        the car and so stays in the tension T_i. Damping is ignored.
        """
        Mm, _, Km = self._fixed_length_matrices(length, with_tmd)
        Md, Kd = Mm.toarray(), Km.toarray()
        vals = scipy.linalg.eigh(Kd, Md, eigvals_only=True, subset_by_index=(0, count - 1))
        omegas: FloatArray = np.sqrt(np.asarray(vals, dtype=float))
        return omegas

    def harmonic_response(
        self, length: float, omega: float | None = None, amplitude: float | None = None
    ) -> HarmonicResponse:
        """Steady state at fixed L (V = a = 0) to v₀ = Re(A₀ e^{iΩt}), by one sparse solve of
        (K − Ω²M + iΩC) Y = F̂ (defaults Ω₀, A₀ of the parameters)."""
        w = self.p.omega0 if omega is None else float(omega)
        A = self.p.sway_amplitude_m if amplitude is None else float(amplitude)
        Mm, Cm, Km = self._fixed_length_matrices(length, with_tmd=True)
        fixed = CableFE(self.p, nodes=self.nodes, travel=Travel.parked(length), sway=self.sway)
        s = fixed.scalars(0.0)

        def f_of(v0: float, v0d: float, v0dd: float) -> FloatArray:
            return fixed.force(0.0, {**s, "v0": v0, "v0d": v0d, "v0dd": v0dd})

        # f is linear in (v₀, v̇₀, v̈₀): F̂ = A(f₀ + iΩ f₁ − Ω² f₂).
        F = A * (f_of(1, 0, 0) + 1j * w * f_of(0, 1, 0) - w * w * f_of(0, 0, 1))
        Z = (Km - w * w * Mm + 1j * w * Cm).tocsc()
        Y = scipy.sparse.linalg.spsolve(Z, F.astype(complex))
        phi = np.concatenate([[0.0], Y[: self.n_elements]])
        W_L = self.p.bending_at_car(length)
        return HarmonicResponse(
            omega=w,
            length=float(length),
            phi=phi,
            vbar_M=complex(phi[-1] + (1.0 - W_L) * A),
            v_M=complex(A + phi[-1]),
            z_d=complex(Y[self.i_tmd]),
        )


def _constant(y: FloatArray, t: float) -> FloatArray:
    return y


_METHODS: dict[str, Any] = {
    "DOP853": scipy.integrate.DOP853,
    "RK45": scipy.integrate.RK45,
    "Radau": scipy.integrate.Radau,
    "BDF": scipy.integrate.BDF,
}


def peak_of(t: FloatArray, x: FloatArray) -> Peak:
    """max |x| on the grid, refined by the parabola through the largest sample and neighbours."""
    ax = np.abs(x)
    i = int(np.argmax(ax))
    if 0 < i < x.size - 1:
        y0, y1, y2 = ax[i - 1], ax[i], ax[i + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            d = 0.5 * (y0 - y2) / den
            dt = t[i + 1] - t[i]
            return Peak(float(y1 - 0.25 * (y0 - y2) * d), float(t[i] + d * dt))
    return Peak(float(ax[i]), float(t[i]))


# --------------------------------------------------------------------------------------------
# Extrapolation, the paper's run and the stored reference
# --------------------------------------------------------------------------------------------


def richardson(coarse: ArrayLike, fine: ArrayLike, ratio: float = 2.0, order: float = 2.0) -> Any:
    """Richardson extrapolation of an O(h^order) quantity from meshes h and h/ratio."""
    c, f = np.asarray(coarse, float), np.asarray(fine, float)
    r = ratio**order
    out = (r * f - c) / (r - 1.0)
    return float(out) if out.ndim == 0 else out


def observed_order(coarse: float, medium: float, fine: float, ratio: float = 2.0) -> float:
    """log_ratio |(coarse − medium)/(medium − fine)| of three meshes h, h/r, h/r²."""
    return math.log(abs((coarse - medium) / (medium - fine))) / math.log(ratio)


def paper_params(direction: str = "down", **overrides: Any) -> CableParams:
    """The paper's run (docs/model §10.3): V = +2.5 m/s from L₀ = 58.66 m ("down"), or its
    mirror V = −2.5 m/s from L₀ = 258.66 m ("up"); 0–80 s, A₀ = 0.1 m, f₀ = 0.105 Hz."""
    if direction == "down":
        base = CableParams()
    elif direction == "up":
        base = CableParams(initial_length_m=258.66, speed_m_per_s=-2.5)
    else:
        raise ValueError(f"direction must be 'down' or 'up', not {direction!r}")
    return dataclasses.replace(base, **overrides)


def paper_run(direction: str = "down", n_elements: int = 64, **solve_kw: Any) -> PdeSolution:
    """One finite-element solution of the paper's run (no structural damping, EA = 0)."""
    return CableFE(paper_params(direction), n_elements=n_elements).solve(**solve_kw)


#: The cheapest uniform mesh pairs whose Richardson extrapolation reproduces the whole series
#: v̄_M(t), z_d(t) of the paper's run to ≤ 1e-4 of the peaks (measured: 2.2e-5 down, 4.5e-5 up;
#: tests/data/make_pde_reference.py records the exact figures in the stored data).
CI_MESHES: dict[str, tuple[int, int]] = {"down": (8, 16), "up": (16, 32)}

#: Time-integration tolerances for the coarse meshes: the time error is then ~1e-10 of the peaks.
CI_TOLERANCES: dict[str, float] = {"rtol": 1e-8, "atol": 1e-10}


@dataclass(frozen=True)
class Extrapolated:
    """Richardson extrapolation (h² term removed) of two uniform meshes n₁ < n₂.

    ``correction_*``: max over t of |extrapolated − finer mesh| (the size of the removed h² term
    on the finer mesh, an error estimate for that mesh, not for the extrapolated series).
    """

    meshes: tuple[int, int]
    t: FloatArray
    vbar_M: FloatArray
    z_d: FloatArray
    peak_vbar_M: float
    peak_z_d: float
    correction_vbar_M: float
    correction_z_d: float
    wall_s: float


def extrapolate(coarse: PdeSolution, fine: PdeSolution) -> Extrapolated:
    """:func:`richardson` of two solutions on the same output grid (series and peaks)."""
    if coarse.t.shape != fine.t.shape or not np.array_equal(coarse.t, fine.t):
        raise ValueError("the two solutions must share their output grid")
    r = fine.n_elements / coarse.n_elements
    vb = richardson(coarse.vbar_M, fine.vbar_M, ratio=r)
    zd = richardson(coarse.z_d, fine.z_d, ratio=r)
    return Extrapolated(
        meshes=(coarse.n_elements, fine.n_elements),
        t=fine.t,
        vbar_M=vb,
        z_d=zd,
        peak_vbar_M=richardson(coarse.peak_vbar_M.value, fine.peak_vbar_M.value, ratio=r),
        peak_z_d=richardson(coarse.peak_z_d.value, fine.peak_z_d.value, ratio=r),
        correction_vbar_M=float(np.abs(vb - fine.vbar_M).max()),
        correction_z_d=float(np.abs(zd - fine.z_d).max()),
        wall_s=coarse.wall_s + fine.wall_s,
    )


def paper_run_extrapolated(
    direction: str = "down",
    meshes: tuple[int, int] | None = None,
    **solve_kw: Any,
) -> Extrapolated:
    """The paper's run on two uniform meshes (default :data:`CI_MESHES`, with
    :data:`CI_TOLERANCES` unless given), Richardson-extrapolated; energy not computed."""
    n1, n2 = CI_MESHES[direction] if meshes is None else meshes
    kw = {**CI_TOLERANCES, "with_energy": False, **solve_kw}
    return extrapolate(paper_run(direction, n1, **kw), paper_run(direction, n2, **kw))


@dataclass(frozen=True)
class StoredReference:
    """A stored high-accuracy series (tests/data/pde): v̄_M and z_d [m] on ``t`` [s], their
    peaks [m], ``accuracy_*``: the estimated max over t of |error| relative to each peak, and
    ``coarse_error_*``: max |:func:`paper_run_extrapolated` − stored| / peak for
    ``coarse_meshes``, as measured when the data were made. ``meta`` holds the settings."""

    direction: str
    t: FloatArray
    vbar_M: FloatArray
    z_d: FloatArray
    peak_vbar_M: float
    peak_z_d: float
    accuracy_vbar_M: float
    accuracy_z_d: float
    coarse_meshes: tuple[int, int]
    coarse_error_vbar_M: float
    coarse_error_z_d: float
    meta: dict[str, Any]


def paper_run_reference(direction: str = "down") -> StoredReference:
    """Load the stored PDE reference of the paper's run (made by tests/data/make_pde_reference.py)."""
    if direction not in ("down", "up"):
        raise ValueError(f"direction must be 'down' or 'up', not {direction!r}")
    with np.load(DATA_DIR / f"paper_{direction}.npz", allow_pickle=False) as z:
        meta = {
            k: z[k].item() if z[k].ndim == 0 else z[k] for k in z.files if k.startswith("meta_")
        }
        return StoredReference(
            direction=direction,
            t=z["t"],
            vbar_M=z["vbar_M"],
            z_d=z["z_d"],
            peak_vbar_M=float(z["peak_vbar_M"]),
            peak_z_d=float(z["peak_z_d"]),
            accuracy_vbar_M=float(z["accuracy_vbar_M"]),
            accuracy_z_d=float(z["accuracy_z_d"]),
            coarse_meshes=(int(z["coarse_meshes"][0]), int(z["coarse_meshes"][1])),
            coarse_error_vbar_M=float(z["coarse_error_vbar_M"]),
            coarse_error_z_d=float(z["coarse_error_z_d"]),
            meta={k.removeprefix("meta_"): v for k, v in meta.items()},
        )
