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
:func:`eigenvalue_derivative`), W_L and w through L, with L̇ = V. The rows are computed in the
core (rust/src/responses.rs) on the state's own modes: the roots of eq. 9 at the tension the
equations of motion use, (M + m_d)g in the "consistent" formulation and (M + m_d)(g − a(t))
otherwise, so ḣ also holds the tension's rate where a travel profile's acceleration changes.

Monte Carlo counts the same crossings on its paths, in Rust, between integration steps
(``cablers.monte_carlo(..., crossings=...)`` gives :class:`CrossingCounts`).

The crossing curves are computed in the core (rust/src/rice.rs). SciPy is needed by
:func:`upcrossing_rate`, the Clopper–Pearson intervals of :class:`CrossingCounts` and the root
finding of :meth:`ExceedanceResult.design_level`.

The package's modules: ``responses`` (the rows h, g), ``rice`` (Rice's formula and the crossing
curves), ``bandwidth`` (Vanmarcke's δ), ``counts`` (Monte Carlo counts), ``result``
(:class:`ExceedanceResult` and :func:`exceedance`); every name is importable from
``cablers.exceedance`` as before.
"""

from cablers.exceedance._common import (
    MIN_DESIGN_PROBABILITY,
    VANMARCKE_EXPONENT,
    BoolArray,
    Clumping,
    Estimate,
    IntArray,
    _check_levels,
    _freeze,
)
from cablers.exceedance.bandwidth import (
    BANDWIDTH_NODES,
    _bandwidth,
    _diffusion,
    _linear_drift_matrix,
    _spectral_moments,
)
from cablers.exceedance.counts import CrossingCounts, _clopper_pearson
from cablers.exceedance.responses import (
    LinearResponse,
    _check_response,
    eigenvalue_derivative,
    linear_response,
    responses,
)
from cablers.exceedance.result import ExceedanceResult, comparison_table, exceedance
from cablers.exceedance.rice import SWEEP_DZ, Z_FORM_MIN_DZ, _curves, upcrossing_rate

__all__ = [
    "BANDWIDTH_NODES",
    "MIN_DESIGN_PROBABILITY",
    "SWEEP_DZ",
    "VANMARCKE_EXPONENT",
    "Z_FORM_MIN_DZ",
    "BoolArray",
    "Clumping",
    "CrossingCounts",
    "Estimate",
    "ExceedanceResult",
    "IntArray",
    "LinearResponse",
    "comparison_table",
    "eigenvalue_derivative",
    "exceedance",
    "linear_response",
    "responses",
    "upcrossing_rate",
]

# Private helpers the tests reach through the module (kept importable as before the split).
_PRIVATE = (
    _bandwidth,
    _check_levels,
    _check_response,
    _clopper_pearson,
    _curves,
    _diffusion,
    _freeze,
    _linear_drift_matrix,
    _spectral_moments,
)
