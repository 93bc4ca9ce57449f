"""Crossing rates, first passage and design levels (docs/model §13) against independent
computations: quadrature of Rice's integral, the stationary closed form, finite differences of
the response rows and of eq. 9's roots, and Monte Carlo crossing counts of exactly sampled
Gaussian paths of the linear (EA = 0) system."""

from __future__ import annotations

import itertools
import math
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Literal

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.stats
from hypothesis import given
from hypothesis import strategies as st

import cablers
import cablers.exceedance
from cablers.exceedance import comparison_table

exc = sys.modules["cablers.exceedance"]

FORMULATIONS = ["paper", "frozen"]


@contextmanager
def strict() -> Iterator[None]:
    """Any warning, and any invalid/overflow/divide floating-point event, is an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(invalid="raise", over="raise", divide="raise"):
            yield


# --------------------------------------------------------------------------------------------
# Rice's formula
# --------------------------------------------------------------------------------------------


def rice_by_quadrature(b: float, my: float, vy: float, mv: float, vv: float, c: float) -> float:
    """∫₀^∞ ẏ f(b, ẏ) dẏ for the bivariate Gaussian (y, ẏ)."""
    det = vy * vv - c * c
    inv = np.array([[vv, -c], [-c, vy]]) / det
    norm = 1.0 / (2.0 * math.pi * math.sqrt(det))

    def integrand(v: float) -> float:
        d = np.array([b - my, v - mv])
        return float(v * norm * math.exp(-0.5 * d @ inv @ d))

    # Split at the conditional mean so quad sees the bulk of the integrand.
    sc = math.sqrt(det / vy)
    mc = mv + c * (b - my) / vy
    points = sorted({0.0, max(mc, 0.0), max(mc + 8 * sc, 0.0)})
    total = 0.0
    for lo, hi in itertools.pairwise(points):
        total += scipy.integrate.quad(integrand, lo, hi, epsabs=0, epsrel=1e-13, limit=200)[0]
    total += scipy.integrate.quad(integrand, points[-1], np.inf, epsabs=0, epsrel=1e-13)[0]
    return float(total)


RICE_CASES = [
    # b, μ_y, σ_y², μ_ẏ, σ_ẏ², Cov(y, ẏ)
    (1.0, 0.0, 1.0, 0.0, 4.0, 0.0),
    (2.5, 0.0, 1.0, 0.0, 0.5, 0.0),
    (0.3, 0.1, 0.04, 0.2, 0.09, 0.036),  # nonzero means, ρ = 0.6
    (0.5, -0.2, 0.09, -0.3, 0.25, -0.12),  # ρ = −0.8
    (1.2, 0.4, 0.25, 0.05, 1.0, 0.45),  # ρ = 0.9
    (0.05, 0.06, 1e-4, -0.02, 4e-4, -1.9e-4),  # mean above the level, ρ = −0.95
    (3.0, 1.0, 2.0, 2.0, 0.3, 0.2),  # strongly rising mean
    (3.0, 1.0, 2.0, -2.0, 0.3, -0.2),  # strongly falling mean: conditional mean ≪ 0
]


@pytest.mark.parametrize("case", RICE_CASES)
def test_rice_rate_matches_quadrature(case: tuple[float, ...]) -> None:
    with strict():
        rate = float(cablers.upcrossing_rate(*case))
    ref = rice_by_quadrature(*case)
    assert ref > 0
    assert rate == pytest.approx(ref, rel=1e-8, abs=0)


def test_rice_rate_broadcasts_and_degenerates_cleanly() -> None:
    levels = np.linspace(0.0, 3.0, 7)
    with strict():
        rates = cablers.upcrossing_rate(levels[:, None], 0.2, 1.0, 0.1, 2.0, [0.0, 0.5, 1.0])
        assert rates.shape == (7, 3)
        # σ_y = 0: a deterministic y has no crossing rate.
        assert np.all(cablers.upcrossing_rate(levels, 0.1, 0.0, 1.0, 1.0, 0.0) == 0.0)
        # ρ = ±1 (Cov² = σ_y² σ_ẏ²): ẏ given y = b is deterministic, ν = f_y(b) max(m_c, 0).
        for rho in (1.0, -1.0):
            got = cablers.upcrossing_rate(levels, 0.2, 1.0, 0.1, 2.0, rho * math.sqrt(2.0))
            mc = 0.1 + rho * math.sqrt(2.0) * (levels - 0.2)
            f = np.exp(-0.5 * (levels - 0.2) ** 2) / math.sqrt(2 * math.pi)
            np.testing.assert_allclose(got, f * np.maximum(mc, 0.0), rtol=1e-12, atol=1e-300)
        # σ_ẏ = 0 with a drifting mean: ν = f_y(b) max(μ_ẏ, 0).
        got = cablers.upcrossing_rate(1.0, 0.0, 1.0, 0.5, 0.0, 0.0)
        assert float(got) == pytest.approx(0.5 * math.exp(-0.5) / math.sqrt(2 * math.pi))
        # Far tails underflow to 0, never NaN.
        far = cablers.upcrossing_rate(1e6, 0.0, 1e-300, 0.0, 1.0, 0.0)
        assert float(far) == 0.0
    # Near-unit correlation approaches the ρ = 1 limit continuously.
    near = cablers.upcrossing_rate(1.5, 0.2, 1.0, 0.1, 2.0, math.sqrt(2.0) * (1 - 1e-13))
    exact = cablers.upcrossing_rate(1.5, 0.2, 1.0, 0.1, 2.0, math.sqrt(2.0))
    assert float(near) == pytest.approx(float(exact), rel=1e-6)


@given(
    b=st.floats(0, 10),
    my=st.floats(-5, 5),
    sy=st.floats(0, 3),
    mv=st.floats(-5, 5),
    sv=st.floats(0, 3),
    rho=st.floats(-1, 1),
)
def test_rice_rate_is_finite_and_nonnegative(
    b: float, my: float, sy: float, mv: float, sv: float, rho: float
) -> None:
    with strict():
        r = float(cablers.upcrossing_rate(b, my, sy * sy, mv, sv * sv, rho * sy * sv))
    assert math.isfinite(r) and r >= 0.0


# --------------------------------------------------------------------------------------------
# Responses: h, ḣ, λ′
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 5])
@pytest.mark.parametrize("length", [58.66, 120.0, 161.0, 250.0])
def test_eigenvalue_derivative_matches_finite_differences(n: int, length: float) -> None:
    p = cablers.Params.paper()
    eps = 1e-3
    fd = (cablers.eigenvalue(p, length + eps, n) - cablers.eigenvalue(p, length - eps, n)) / (
        2 * eps
    )
    assert cablers.eigenvalue_derivative(p, length, n) == pytest.approx(fd, rel=1e-7)


def test_responses_list() -> None:
    assert cablers.responses(cablers.Params.paper()) == (
        "q1",
        "v_bar_M",
        "car_lateral",
        "tmd_stroke",
        "u_M",
        "rope",
    )
    assert cablers.responses(cablers.Params.paper(mode_count=3))[:4] == (
        "q1",
        "q2",
        "q3",
        "v_bar_M",
    )


RESPONSE_CASES = [
    ("q2", None),
    ("v_bar_M", None),
    ("car_lateral", None),
    ("tmd_stroke", None),
    ("u_M", None),
    ("rope", 40.0),
]


@pytest.mark.parametrize(("name", "depth"), RESPONSE_CASES)
def test_h_dot_matches_finite_differences_along_the_run(name: str, depth: float | None) -> None:
    p = cablers.Params.paper(mode_count=3, acceleration_m_per_s2=-0.005)
    t = np.array([3.0, 25.0, 41.0, 70.0])
    eps = 1e-4
    lin = cablers.linear_response(p, name, t, depth_m=depth)
    hp = cablers.linear_response(p, name, t + eps, depth_m=depth).h
    hm = cablers.linear_response(p, name, t - eps, depth_m=depth).h
    fd = (hp - hm) / (2 * eps)
    np.testing.assert_allclose(lin.h_dot, fd, rtol=1e-6, atol=1e-9 * np.abs(lin.h_dot).max())
    # g = h on the velocity components + ḣ on the displacements.
    labels = lin.labels
    for i, lab in enumerate(labels):
        vel = f"{lab}_dot"
        if vel in labels:
            j = labels.index(vel)
            np.testing.assert_array_equal(lin.velocity[:, j], lin.h[:, i])
            np.testing.assert_array_equal(lin.velocity[:, i], lin.h_dot[:, i])
    if name not in ("q2", "u_M"):
        assert np.abs(lin.h_dot).max() > 0  # the L(t) dependence is really there


def test_response_rows_use_the_core_mode_shapes() -> None:
    p = cablers.Params.paper(mode_count=2)
    t = np.array([0.0, 40.0, 80.0])
    length = p.initial_length_m + p.speed_m_per_s * t
    props = cablers.modal_properties(p, length)
    labels = cablers.state_labels(2)
    iv = labels.index("v0")
    car = cablers.linear_response(p, "car_lateral", t)
    np.testing.assert_allclose(car.h[:, :2], props.end_value, rtol=1e-14)
    np.testing.assert_allclose(car.h[:, iv], props.bending_at_car[:, 0], rtol=1e-14)
    stroke = cablers.linear_response(p, "tmd_stroke", t)
    np.testing.assert_allclose(stroke.h, -car.h + np.eye(len(labels))[labels.index("z_d")])
    x = 30.0
    rope = cablers.linear_response(p, "rope", t, depth_m=x)
    lam = props.eigenvalue_per_m
    np.testing.assert_allclose(rope.h[:, :2], np.sin(lam * x), rtol=1e-14)
    eta = (p.building_height_m - x) / p.building_height_m
    base = 1 + props.w_per_m[:, 0] * x - (3 * eta**2 - 2 * eta**3)
    np.testing.assert_allclose(rope.h[:, iv], base, rtol=1e-12)


def test_rope_at_the_car_is_v_bar_M() -> None:
    p = cablers.Params.paper(mode_count=3)
    for t in (0.0, 33.3, 80.0):
        depth = p.length_m(t)
        rope = cablers.linear_response(p, "rope", [t], depth_m=depth)
        car = cablers.linear_response(p, "v_bar_M", [t])
        np.testing.assert_allclose(rope.h, car.h, rtol=1e-13, atol=1e-15)
    # Parked: the whole exceedance result is the same.
    parked = cablers.Params.paper(speed_m_per_s=0.0, initial_length_m=161.0, duration_s=20.0)
    sol = cablers.solve_moments(parked, np.linspace(0, 20, 201))
    levels = [0.01, 0.05, 0.1]
    a = cablers.exceedance(sol, "rope", levels, depth_m=161.0)
    b = cablers.exceedance(sol, "v_bar_M", levels)
    np.testing.assert_allclose(a.mean_y, b.mean_y, rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(a.std_y, b.std_y, rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(
        a.crossing_rate_per_s, b.crossing_rate_per_s, rtol=1e-10, atol=1e-200
    )


def test_v_bar_M_moments_match_the_solution_properties() -> None:
    p = cablers.Params.paper(mode_count=2, filter_damping_ratio=0.01)
    sol = cablers.solve_moments(p, np.linspace(0, 80, 401))
    r = cablers.exceedance(sol, "v_bar_M", [0.05])
    np.testing.assert_allclose(r.mean_y, sol.v_bar_M_mean, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(r.std_y**2, sol.v_bar_M_variance, rtol=1e-12, atol=1e-20)


# --------------------------------------------------------------------------------------------
# The stationary linear case
# --------------------------------------------------------------------------------------------


def lateral_indices(labels: tuple[str, ...]) -> list[int]:
    return [i for i, lab in enumerate(labels) if lab not in ("u_M", "u_M_dot")]


@pytest.fixture(scope="module")
def stationary() -> tuple[cablers.Params, cablers.MomentSolution, np.ndarray]:
    """Parked at L = 161 m, EA = 0, started in the stationary (Lyapunov) covariance."""
    p = cablers.Params.paper(
        speed_m_per_s=0.0,
        rope_axial_stiffness_n=0.0,
        initial_length_m=161.0,
        duration_s=20.0,
        filter_damping_ratio=0.05,
        formulation="frozen",
    )
    d = 9
    _, a = cablers.linearize(p, 0.0, np.zeros(d), np.zeros((d, d)))
    keep = lateral_indices(cablers.STATE_LABELS)
    b = cablers.diffusion(p)[keep]
    a_lat = a[np.ix_(keep, keep)]
    cov = np.zeros((d, d))
    cov[np.ix_(keep, keep)] = scipy.linalg.solve_continuous_lyapunov(a_lat, -np.outer(b, b))
    cov = 0.5 * (cov + cov.T)
    sol = cablers.solve_moments(
        p, np.linspace(0.0, 20.0, 401), mean0=np.zeros(d), cov0=cov, rtol=1e-10
    )
    return p, sol, cov


@pytest.mark.parametrize("name", ["q1", "v_bar_M", "car_lateral", "tmd_stroke"])
def test_stationary_rate_is_rices_closed_form(stationary, name: str) -> None:  # type: ignore[no-untyped-def]
    p, sol, cov = stationary
    lin = cablers.linear_response(p, name, [0.0])
    h, g = lin.h[0], lin.velocity[0]
    sy, sv = math.sqrt(h @ cov @ h), math.sqrt(g @ cov @ g)
    assert abs(h @ cov @ g) < 1e-9 * sy * sv  # stationary: y and ẏ uncorrelated
    levels = np.array([0.5, 1.0, 2.0, 3.0]) * sy
    with strict():
        one = cablers.exceedance(sol, name, levels, two_sided=False)
        two = cablers.exceedance(sol, name, levels)
    nu = (sv / sy) / (2 * math.pi) * np.exp(-(levels**2) / (2 * sy * sy))
    np.testing.assert_allclose(one.crossing_rate_per_s, np.broadcast_to(nu, (401, 4)), rtol=1e-6)
    np.testing.assert_allclose(two.crossing_rate_per_s, 2 * one.crossing_rate_per_s, rtol=1e-6)
    np.testing.assert_allclose(two.expected_crossings[-1], 2 * nu * 20.0, rtol=1e-6)
    np.testing.assert_allclose(one.std_y, sy, rtol=1e-6)
    np.testing.assert_allclose(one.std_ydot, sv, rtol=1e-6)


def spectral_moments_by_quadrature(a: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
    """λ_i = 2∫₀^∞ ω^i S(ω) dω, S = |hᵀ(iω − A)⁻¹b|²/(2π), on a grid refined at the poles."""
    poles = np.linalg.eigvals(a)
    peaks = sorted({abs(p.imag) for p in poles if abs(p.imag) > 0})
    grid = [np.geomspace(1e-8, 1e3, 40001)]
    for w0 in peaks:
        grid.append(np.linspace(max(w0 - 0.2, 1e-8), w0 + 0.2, 40001))
    w = np.unique(np.concatenate(grid))
    eye = np.eye(a.shape[0])
    rhs = np.broadcast_to(b.astype(complex)[:, None], (w.size, b.size, 1))
    resp = np.linalg.solve(1j * w[:, None, None] * eye - a, rhs)[..., 0]
    s = np.abs(resp @ h) ** 2 / (2 * math.pi)
    return np.array([2 * scipy.integrate.trapezoid(s * w**i, w) for i in range(3)])


@pytest.mark.parametrize("name", ["q1", "tmd_stroke", "car_lateral"])
def test_frozen_spectral_moments_match_quadrature(stationary, name: str) -> None:  # type: ignore[no-untyped-def]
    p, _, cov = stationary
    d = 9
    _, a = cablers.linearize(p, 0.0, np.zeros(d), np.zeros((d, d)))
    keep = lateral_indices(cablers.STATE_LABELS)
    a = a[np.ix_(keep, keep)]
    b = cablers.diffusion(p)[keep]
    h = cablers.linear_response(p, name, [0.0]).h[0][keep]
    lam0, lam1, lam2, undamped = exc._spectral_moments(a[None], b, h[None])
    assert not undamped[0]
    ref = spectral_moments_by_quadrature(a, b, h)
    np.testing.assert_allclose([lam0[0], lam1[0], lam2[0]], ref, rtol=2e-4)
    # λ₀ and λ₂ are the stationary variances of y and ẏ.
    full = cablers.linear_response(p, name, [0.0])
    assert lam0[0] == pytest.approx(full.h[0] @ cov @ full.h[0], rel=1e-9)
    assert lam2[0] == pytest.approx(full.velocity[0] @ cov @ full.velocity[0], rel=1e-9)


def test_stationary_vanmarcke_is_vanmarckes_double_barrier(stationary) -> None:  # type: ignore[no-untyped-def]
    """Zero mean, stationary: α = 2ν₀ e^{−r²/2} [1 − exp(−√(π/2) δ^1.2 r)] / [1 − e^{−r²/2}]."""
    _, sol, _ = stationary
    name = "tmd_stroke"
    with strict():
        res = cablers.exceedance(sol, name, [0.0], clumping="vanmarcke")
    assert res.bandwidth is not None
    delta = float(res.bandwidth[0])
    np.testing.assert_allclose(res.bandwidth, delta, rtol=0)  # parked: one value
    assert 0.0 < delta < 0.5  # the stroke is narrow-band
    sy, sv = float(res.std_y[0]), float(res.std_ydot[0])
    r = np.array([1.5, 2.5, 3.5])
    with strict():
        van = cablers.exceedance(sol, name, r * sy, clumping="vanmarcke")
        poi = cablers.exceedance(sol, name, r * sy)
    nu0 = sv / sy / (2 * math.pi)
    alpha = (
        2
        * nu0
        * np.exp(-(r**2) / 2)
        * (1 - np.exp(-math.sqrt(math.pi / 2) * delta**1.2 * r))
        / (1 - np.exp(-(r**2) / 2))
    )
    p0 = 2 * scipy.stats.norm.sf(r)
    t = van.t_s[:, None]
    expected = 1 - (1 - p0) * np.exp(-alpha * t)
    expected = np.clip(expected, van.first_passage_lower_bound, van.first_passage_bound)
    np.testing.assert_allclose(van.first_passage_probability, expected, rtol=1e-6, atol=1e-12)
    assert np.all(van.first_passage_probability[-1] < poi.first_passage_probability[-1])
    np.testing.assert_allclose(van.first_passage_lower_bound[0], p0, rtol=1e-6)


# --------------------------------------------------------------------------------------------
# The moving run: consistency of the result
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def moving() -> cablers.MomentSolution:
    p = cablers.Params.paper(filter_damping_ratio=0.01)
    return cablers.solve_moments(p, np.linspace(0.0, 80.0, 1601))


@pytest.mark.parametrize("clumping", ["poisson", "vanmarcke"])
@pytest.mark.parametrize("two_sided", [True, False])
def test_result_is_consistent(
    moving: cablers.MomentSolution, clumping: Literal["poisson", "vanmarcke"], two_sided: bool
) -> None:
    levels = np.linspace(0.0, 0.4, 9)
    with strict():
        r = cablers.exceedance(moving, "tmd_stroke", levels, two_sided=two_sided, clumping=clumping)
    n = moving.t_s.size
    for arr in (
        r.crossing_rate_per_s,
        r.expected_crossings,
        r.first_passage_probability,
        r.first_passage_bound,
        r.first_passage_lower_bound,
        r.exceedance_probability,
    ):
        assert arr.shape == (n, 9)
        assert np.all(np.isfinite(arr))
        assert not arr.flags.writeable
    assert np.all(r.crossing_rate_per_s >= 0)
    assert np.all(r.crossing_rate_per_s[0] == 0)  # Σ(0) = 0
    assert np.all(np.diff(r.expected_crossings, axis=0) >= 0)
    assert np.all(r.first_passage_lower_bound <= r.first_passage_probability)
    assert np.all(r.first_passage_probability <= r.first_passage_bound)
    assert np.all(np.diff(r.first_passage_probability, axis=0) >= -1e-15)
    assert np.all(r.first_passage_bound <= 1.0)
    np.testing.assert_array_equal(r.first_passage_probability[0], 0.0)  # from rest, |μ| < b
    if clumping == "poisson":
        # From rest (P₀ = 0) the estimate is 1 − exp(−E[N]) unless the bracket is active.
        est = -np.expm1(-r.expected_crossings)
        inside = (est >= r.first_passage_lower_bound) & (est <= r.first_passage_bound)
        np.testing.assert_allclose(r.first_passage_probability[inside], est[inside], rtol=1e-14)
    # Two-sided crossings are those of y plus those of −y.
    if two_sided:
        up = cablers.exceedance(moving, "tmd_stroke", levels, two_sided=False)
        rate_neg = r.crossing_rate_per_s - up.crossing_rate_per_s
        assert np.all(rate_neg >= -1e-15 * r.crossing_rate_per_s.max())


@pytest.mark.parametrize("two_sided", [True, False])
def test_curve_rates_are_rices_formula_at_the_nodes(moving, two_sided: bool) -> None:  # type: ignore[no-untyped-def]
    """The core's node rates (rust/src/rice.rs) against :func:`upcrossing_rate` (NumPy, tested
    against quadrature above) of y and of −y, on the moving run and on a sinusoidal mean."""
    cases: list[tuple[object, str, np.ndarray]] = [
        (moving, "tmd_stroke", np.linspace(0.0, 0.4, 9)),
        (
            Prescribed(np.linspace(0.0, 5.0, 501), 1.0, 2 * math.pi, 0.05),
            "q1",
            np.array([0.0, 0.5, 1.2]),
        ),
    ]
    for sol, name, levels in cases:
        r = cablers.exceedance(sol, name, levels, two_sided=two_sided)
        b = np.asarray(levels)[None, :]
        var_y, var_v = (r.std_y**2)[:, None], (r.std_ydot**2)[:, None]
        cov = (r.correlation * r.std_y * r.std_ydot)[:, None]
        my, mv = r.mean_y[:, None], r.mean_ydot[:, None]
        expected = cablers.upcrossing_rate(b, my, var_y, mv, var_v, cov)
        if two_sided:
            expected = expected + cablers.upcrossing_rate(b, -my, var_y, -mv, var_v, cov)
        # Nodes more than 20 σ from the level on both sides of them count 0 (< 1e-87 of a peak);
        # in the tail the two differ by ~1e-12 relative (the covariance is rebuilt from the
        # correlation here, and φ(z) amplifies the round-off of z by z²).
        np.testing.assert_allclose(
            r.crossing_rate_per_s, expected, rtol=1e-9, atol=1e-20 * expected.max()
        )
        assert expected.max() > 0


def test_design_level_inverts_the_probability(moving) -> None:  # type: ignore[no-untyped-def]
    for clumping in ("poisson", "vanmarcke"):
        r = cablers.exceedance(moving, "tmd_stroke", [0.2], clumping=clumping)
        for p in (0.5, 0.1, 0.01, 1e-4):
            b = r.design_level(p)
            assert float(r.final_probability([b])[0]) == pytest.approx(p, rel=1e-8)
            bound_level = r.design_level(p, "bound")
            assert bound_level >= b - 1e-12
            assert float(r.final_probability([bound_level], "bound")[0]) == pytest.approx(
                p, rel=1e-8
            )
        assert r.design_level(1e-3) > r.design_level(1e-2) > r.design_level(1e-1)


def test_u_M_without_stretching_is_identically_zero_and_clean() -> None:
    p = cablers.Params.paper(rope_axial_stiffness_n=0.0)
    sol = cablers.solve_moments(p, np.linspace(0, 80, 201))
    with strict():
        r = cablers.exceedance(sol, "u_M", [0.0, 1e-3])
    assert np.all(r.crossing_rate_per_s == 0.0)
    assert np.all(r.first_passage_probability == 0.0)
    with pytest.raises(ValueError, match="identically 0"):
        r.design_level(0.01)


def test_mode_count_and_monte_carlo_statistics_are_accepted() -> None:
    p = cablers.Params.paper(mode_count=2)
    sol = cablers.solve_moments(p, np.linspace(0, 80, 401))
    r = cablers.exceedance(sol, "q2", [1e-3], clumping="vanmarcke")
    assert r.unit == "-"
    assert np.all(np.isfinite(r.first_passage_probability))
    mc = cablers.monte_carlo(
        cablers.Params.paper(), n_paths=64, seed=3, t_eval_s=np.linspace(0, 80, 81)
    )
    r = cablers.exceedance(mc, "v_bar_M", [0.05])
    assert r.first_passage_probability.shape == (81, 1)


def test_exports(moving) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("xarray")
    r = cablers.exceedance(moving, "rope", [0.01, 0.02], depth_m=50.0, clumping="vanmarcke")
    ds = r.to_xarray()
    assert ds["first_passage_probability"].dims == ("t_s", "level_m")
    assert ds.attrs["response"] == "rope" and ds.attrs["depth_m"] == 50.0
    assert ds["level_m"].attrs["units"] == "m"
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    assert isinstance(r.figure(), Figure)


class Prescribed:
    """A Gaussian "solution" with q = A sin ωt + ε, ε stationary narrow-band with deviation s:
    E[q] = A sin ωt, E[q̇] = Aω cos ωt, Var q = s², Var q̇ = s²ω², Cov = 0."""

    def __init__(self, t_s: np.ndarray, amplitude: float, omega: float, s: float) -> None:
        self.params = cablers.Params.paper(speed_m_per_s=0.0, duration_s=float(t_s[-1]))
        self.labels = cablers.STATE_LABELS
        self.t_s = t_s
        self.mean = np.zeros((t_s.size, 9))
        self.mean[:, 0] = amplitude * np.sin(omega * t_s)
        self.mean[:, 1] = amplitude * omega * np.cos(omega * t_s)
        self.cov = np.zeros((t_s.size, 9, 9))
        self.cov[:, 0, 0] = s * s
        self.cov[:, 1, 1] = (s * omega) ** 2


@pytest.mark.parametrize("step", [0.1, 0.25, 0.3, 0.05])
@pytest.mark.parametrize("s", [1e-4, 1e-2])
def test_near_deterministic_crossings_are_counted_on_a_coarse_grid(step: float, s: float) -> None:
    """A mean sweeping through the level within one output step (|Δz| up to 1e4) still counts
    one crossing per pass: 10 up-crossings of 0.5 by sin 2πt over 10 s, 20 of |y| > 0.5."""
    t = np.arange(0.0, 10.0 + 1e-9, step)
    t[-1] = 10.0
    sol = Prescribed(t, 1.0, 2 * math.pi, s)
    with strict():
        one = cablers.exceedance(sol, "q1", [0.5], two_sided=False)
        two = cablers.exceedance(sol, "q1", [0.5])
    tol = 2e-3 if s < 1e-3 else 2e-2
    assert one.expected_crossings[-1, 0] == pytest.approx(10.0, abs=tol)
    assert two.expected_crossings[-1, 0] == pytest.approx(20.0, abs=2 * tol)
    assert one.first_passage_probability[-1, 0] == pytest.approx(1.0, abs=1e-9)


def test_expected_crossings_converge_with_the_output_grid() -> None:
    """E[N] on the 0.05 s grid against a 0.00625 s grid of the same solve (the paper's run)."""
    p = cablers.Params.paper(filter_damping_ratio=0.01)
    coarse = cablers.solve_moments(p, np.linspace(0, 80, 1601))
    fine = cablers.solve_moments(p, np.linspace(0, 80, 12801))
    for name in ("car_lateral", "tmd_stroke"):
        top = float(np.max(np.abs(coarse.mean[:, 2]) + 5 * coarse.std[:, 2]))
        levels = np.linspace(0.002, top if name == "tmd_stroke" else top / 2, 40)
        a = cablers.exceedance(coarse, name, levels).expected_crossings[-1]
        b = cablers.exceedance(fine, name, levels).expected_crossings[-1]
        big = b > 1e-2
        np.testing.assert_allclose(a[big], b[big], rtol=1.5e-2)
        assert np.median(np.abs(a[big] / b[big] - 1)) < 1e-3


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------


def test_bad_inputs(moving) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=r"unknown response 'car'.*q1, v_bar_M, car_lateral"):
        cablers.exceedance(moving, "car", [0.1])
    with pytest.raises(ValueError, match="unknown response 'q2'"):
        cablers.exceedance(moving, "q2", [0.1])
    with pytest.raises(ValueError, match=r"depth_m.*L\(t\) = 58.66 m < 100.0 m at t = 0 s"):
        cablers.exceedance(moving, "rope", [0.1], depth_m=100.0)
    for depth in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="depth_m"):
            cablers.exceedance(moving, "rope", [0.1], depth_m=depth)
    with pytest.raises(ValueError, match="needs `depth_m`"):
        cablers.exceedance(moving, "rope", [0.1])
    with pytest.raises(ValueError, match="applies only to the response 'rope'"):
        cablers.exceedance(moving, "v_bar_M", [0.1], depth_m=10.0)
    for levels in ([-0.1], [0.1, math.nan], [math.inf], []):
        with pytest.raises(ValueError, match="levels_m"):
            cablers.exceedance(moving, "v_bar_M", levels)
    with pytest.raises(ValueError, match="clumping"):
        cablers.exceedance(moving, "v_bar_M", [0.1], clumping="gumbel")  # type: ignore[arg-type]
    r = cablers.exceedance(moving, "v_bar_M", [0.1])
    for p in (0.0, 1.0, -0.5, 1.5, math.nan):
        with pytest.raises(ValueError, match="probability"):
            r.design_level(p)
    with pytest.raises(ValueError, match="u_M"):
        cablers.exceedance(moving, "u_M", [0.1], clumping="vanmarcke")
    with pytest.raises(TypeError, match="Gaussian solution"):
        cablers.exceedance(cablers.solve_deterministic(cablers.Params.paper()), "v_bar_M", [0.1])


def test_solution_without_velocities_is_a_clear_error(moving) -> None:  # type: ignore[no-untyped-def]
    class Displacements:
        """A Gaussian result that carries no TMD velocity."""

        params = moving.params
        t_s = moving.t_s
        labels = tuple("z_d_rate" if lab == "z_d_dot" else lab for lab in moving.labels)
        mean = moving.mean
        cov = moving.cov

    with pytest.raises(ValueError, match=r"velocity of the response 'tmd_stroke'.*'z_d_dot'"):
        cablers.exceedance(Displacements(), "tmd_stroke", [0.1])
    # Responses that do not involve z_d still work.
    cablers.exceedance(Displacements(), "v_bar_M", [0.1])


# --------------------------------------------------------------------------------------------
# Monte Carlo counts of exactly sampled Gaussian paths (no Rust counting involved)
# --------------------------------------------------------------------------------------------


def _expm(a: np.ndarray) -> np.ndarray:
    """Scaling and squaring with a 16-term Taylor series (‖a‖ ≤ 1/4 after scaling)."""
    norm = float(np.abs(a).sum(axis=1).max())
    n = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0 else 0
    a = a / 2.0**n
    term = np.eye(a.shape[0])
    out = term.copy()
    for k in range(1, 17):
        term = term @ a / k
        out = out + term
    for _ in range(n):
        out = out @ out
    return out


def sample_linear_paths(
    params: cablers.Params, t_s: np.ndarray, n_paths: int, seed: int
) -> np.ndarray:
    """Paths (n, n_paths, D) of the EA = 0 system dY = B(t) Y dt + b dW from §7's initial state:
    each step's transition is sampled exactly (matrix exponential and Van Loan covariance) with
    B frozen at the step's midpoint. The moment equations of this linear system are exact, so
    the paths and :func:`cablers.solve_moments` describe the same Gaussian process."""
    lin = params.replace(rope_axial_stiffness_n=0.0)
    d = 2 * params.mode_count + 7
    zeros, zz = np.zeros(d), np.zeros((d, d))
    b = cablers.diffusion(lin)
    y0 = np.zeros(d)
    y0[-2] = params.sway_amplitude_m * params.sway_omega_rad_per_s
    rng = np.random.default_rng(seed)
    y = np.tile(y0, (n_paths, 1))
    out = np.empty((t_s.size, n_paths, d))
    out[0] = y
    m = np.zeros((2 * d, 2 * d))
    m[:d, d:] = np.outer(b, b)
    for k in range(t_s.size - 1):
        dt = t_s[k + 1] - t_s[k]
        _, jac = cablers.linearize(lin, 0.5 * (t_s[k] + t_s[k + 1]), zeros, zz)
        m[:d, :d] = -jac
        m[d:, d:] = jac.T
        e = _expm(m * dt)
        phi = e[d:, d:].T
        q = phi @ e[:d, d:]
        w, v = np.linalg.eigh(0.5 * (q + q.T))
        root = v * np.sqrt(np.clip(w, 0.0, None))
        y = y @ phi.T + rng.standard_normal((n_paths, d)) @ root.T
        out[k + 1] = y
    return out


def test_crossing_counts_of_known_paths() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    paths = np.stack([np.sin(2 * math.pi * t), 0.5 * np.sin(2 * math.pi * t), 2.0 + 0 * t])
    c = cablers.CrossingCounts.from_paths(t, paths, [0.7], response="test")
    # 10 periods: 10 up-crossings of 0.7 and 10 down-crossings of −0.7 by the first path.
    assert c.mean_count[0] == pytest.approx(20 / 3)
    first = c.first_passage_times_s[:, 0]
    assert first[0] == pytest.approx(math.asin(0.7) / (2 * math.pi), abs=1e-4)
    assert math.isnan(first[1]) and first[2] == 0.0  # never; above at t = 0
    assert c.first_passage_probability[0] == pytest.approx(2 / 3)
    lo, hi = c.first_passage_ci[0]
    assert lo < 2 / 3 < hi
    one = cablers.CrossingCounts.from_paths(t, paths, [0.7], two_sided=False)
    assert one.mean_count[0] == pytest.approx(10 / 3)
    assert c.mean_cumulative_count is not None
    assert c.mean_cumulative_count[-1, 0] == pytest.approx(c.mean_count[0])
    assert not c.levels_m.flags.writeable


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_rice_expected_crossings_match_monte_carlo(formulation: str) -> None:
    """E[N] from Rice within 3 SE of the counts of 2000 exact Gaussian paths, at levels of the
    peak mean + 0, 1, 2 σ of the peak; P_f(MC) never above the bound (beyond its interval)."""
    p = cablers.Params.paper(
        rope_axial_stiffness_n=0.0,
        formulation=formulation,
        filter_damping_ratio=0.01,
    )
    t = np.linspace(0.0, 80.0, 1601)
    paths = sample_linear_paths(p, t, 2000, seed=20260 + len(formulation))
    sol = cablers.solve_moments(p, t)
    for name in ("v_bar_M", "tmd_stroke"):
        y = np.einsum("tpi,ti->pt", paths, cablers.linear_response(p, name, t).h)
        base = cablers.exceedance(sol, name, [0.0])
        peak, sigma = float(np.max(np.abs(base.mean_y))), float(np.max(base.std_y))
        levels = peak + sigma * np.array([0.0, 1.0, 2.0])
        rice = cablers.exceedance(sol, name, levels)
        counts = cablers.CrossingCounts.from_paths(t, y, levels, response=name)
        expected = rice.expected_crossings[-1]
        assert np.all(expected > 0.003)
        z = (counts.mean_count - expected) / counts.mean_count_stderr
        assert np.all(np.abs(z) < 3.0), (name, expected, counts.mean_count, z)
        assert np.all(counts.first_passage_ci[:, 0] <= rice.first_passage_bound[-1])
        assert np.all(counts.first_passage_ci[:, 1] >= rice.first_passage_lower_bound[-1])
        van = cablers.exceedance(sol, name, levels, clumping="vanmarcke")
        table = comparison_table([rice, van], counts)
        assert table.count("\n") == 2 + levels.size - 1
        assert "P_f poisson" in table and "P_f vanmarcke" in table
        assert rice.with_monte_carlo(counts).monte_carlo is counts


def test_frozen_multimode_system_is_the_model_linearization() -> None:
    """N = 2, EA = 0: the drift matrix read off the moment equations gives a stationary
    covariance (Lyapunov, u_M excluded) that the moment equations leave unchanged."""
    p = cablers.Params.paper(
        mode_count=2, rope_axial_stiffness_n=0.0, speed_m_per_s=0.0, initial_length_m=150.0
    )
    labels = cablers.state_labels(2)
    d = len(labels)
    a = exc._linear_drift_matrix(p, 0.0, d)
    b = exc._diffusion(p, d)
    keep = lateral_indices(labels)
    cov = np.zeros((d, d))
    cov[np.ix_(keep, keep)] = scipy.linalg.solve_continuous_lyapunov(
        a[np.ix_(keep, keep)], -np.outer(b[keep], b[keep])
    )
    cov = 0.5 * (cov + cov.T)
    dm, dc = cablers.moment_rhs(p, 0.0, np.zeros(d), cov)
    assert np.abs(dc).max() < 1e-9 * np.abs(cov).max()
    assert np.abs(dm).max() == 0.0


def test_monte_carlo_container_checks_and_plots(moving) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(5)
    t = moving.t_s
    lin = cablers.linear_response(moving.params, "tmd_stroke", t)
    # Paths drawn independently at each time from the moment solution's marginals (not a
    # process, but enough for the container and the figure).
    mu = np.einsum("ti,ti->t", lin.h, moving.mean)
    sd = np.sqrt(np.einsum("ti,tij,tj->t", lin.h, moving.cov, lin.h))
    paths = mu + sd * rng.standard_normal((50, t.size))
    levels = [0.1, 0.2]
    counts = cablers.CrossingCounts.from_paths(t, paths, levels, response="tmd_stroke")
    r = cablers.exceedance(moving, "tmd_stroke", levels)
    withmc = r.with_monte_carlo(counts)
    assert withmc.monte_carlo is counts and r.monte_carlo is None
    with pytest.raises(ValueError, match="other levels"):
        r.with_monte_carlo(cablers.CrossingCounts.from_paths(t, paths, [0.1, 0.3]))
    with pytest.raises(ValueError, match="one-sided"):
        r.with_monte_carlo(cablers.CrossingCounts.from_paths(t, paths, levels, two_sided=False))
    with pytest.raises(ValueError, match="'v_bar_M'"):
        r.with_monte_carlo(cablers.CrossingCounts.from_paths(t, paths, levels, response="v_bar_M"))
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    assert isinstance(withmc.figure(), Figure)


def test_single_output_time_is_handled() -> None:
    sol = cablers.solve_moments(cablers.Params.paper(), [0.0])
    with strict():
        r = cablers.exceedance(sol, "v_bar_M", [0.0, 0.1], clumping="vanmarcke")
    assert r.expected_crossings.shape == (1, 2)
    assert np.all(r.expected_crossings == 0.0)
