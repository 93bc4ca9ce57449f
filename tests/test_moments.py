"""Equivalent linearization (docs/model §6–§7) against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import cablers

import reference

FORMULATIONS = ["paper", "frozen"]


def random_gaussian(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    scale = np.array([0.05, 0.05, 0.2, 0.2, 3e-3, 0.05, 0.1, 0.07, 0.05])
    mean = rng.normal(size=9) * scale
    a = rng.normal(size=(9, 9)) * scale[:, None] * 0.5
    return mean, a @ a.T


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_drift_matches_numpy_transcription(formulation: str) -> None:
    rng = np.random.default_rng(2)
    p = cablers.Params.paper(formulation=formulation)
    for _ in range(30):
        t = rng.uniform(0, 80)
        y, _ = random_gaussian(rng)
        ref = reference.drift(p, t, y)
        np.testing.assert_allclose(
            cablers.drift(p, t, y), ref, rtol=1e-12, atol=1e-13 * abs(ref).max()
        )
    b = cablers.diffusion(p)
    np.testing.assert_allclose(b, reference.diffusion(p), rtol=1e-14)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_expectations_match_monomial_expansion(formulation: str) -> None:
    """E[c] and B against an independent monomial expansion with Isserlis' formulas."""
    rng = np.random.default_rng(3)
    p = cablers.Params.paper(formulation=formulation, sway_amplitude_m=0.5)
    for _ in range(20):
        t = rng.uniform(0, 80)
        mean, cov = random_gaussian(rng)
        e, b = cablers.linearize(p, t, mean, cov)
        e_ref = reference.expected_drift(p, t, mean, cov)
        b_ref = reference.expected_jacobian(p, t, mean, cov)
        np.testing.assert_allclose(e, e_ref, rtol=1e-11, atol=1e-12 * abs(e_ref).max())
        np.testing.assert_allclose(b, b_ref, rtol=1e-11, atol=1e-12 * abs(b_ref).max())
        dm, dc = cablers.moment_rhs(p, t, mean, cov)
        dm_ref, dc_ref = reference.moment_rhs(p, t, mean, cov)
        np.testing.assert_allclose(dm, dm_ref, rtol=1e-11, atol=1e-12 * abs(dm_ref).max())
        np.testing.assert_allclose(dc, dc_ref, rtol=1e-10, atol=1e-11 * abs(dc_ref).max())
        np.testing.assert_array_equal(dc, dc.T)


def test_expected_drift_against_sampling() -> None:
    rng = np.random.default_rng(4)
    p = cablers.Params.paper(sway_amplitude_m=0.5)
    mean, cov = random_gaussian(rng)
    n = 1_000_000
    samples = rng.multivariate_normal(mean, cov, size=n).T
    c = reference.drift(p, 40.0, samples)
    sample_mean = c.mean(axis=1)
    stderr = c.std(axis=1) / np.sqrt(n)
    e, _ = cablers.linearize(p, 40.0, mean, cov)
    assert np.all(np.abs(e - sample_mean) < 5 * stderr + 1e-15)


def test_jacobian_is_derivative_of_expected_drift() -> None:
    """B = ∂E[c]/∂μ (Price's theorem), by central differences."""
    rng = np.random.default_rng(5)
    p = cablers.Params.paper(sway_amplitude_m=0.5, formulation="frozen")
    mean, cov = random_gaussian(rng)
    _, b = cablers.linearize(p, 50.0, mean, cov)
    fd = np.empty((9, 9))
    for j in range(9):
        h = 1e-6 * max(1e-3, abs(mean[j]))
        up, down = mean.copy(), mean.copy()
        up[j] += h
        down[j] -= h
        fd[:, j] = (
            cablers.linearize(p, 50.0, up, cov)[0] - cablers.linearize(p, 50.0, down, cov)[0]
        ) / (2 * h)
    np.testing.assert_allclose(b, fd, rtol=1e-6, atol=1e-8 * abs(b).max())


@pytest.mark.parametrize("zeta", [0.05, 0.01, 0.005, 0.001])
def test_eq14_stationary_variance_via_lyapunov(zeta: float) -> None:
    p = cablers.Params.paper(filter_damping_ratio=zeta)
    alpha = cablers.filter_alpha(p)
    assert alpha == pytest.approx(reference.filter_alpha(p), rel=1e-13)
    w = p.sway_omega_rad_per_s
    f = np.array([[0, 1, 0], [-(w**2), -2 * zeta * w, 1], [0, 0, -alpha]])
    g = np.array([0, 0, alpha * np.sqrt(2 * np.pi * p.noise_intensity_m2_per_s3)])
    sigma = scipy.linalg.solve_continuous_lyapunov(f, -np.outer(g, g))
    assert sigma[0, 0] == pytest.approx(p.sway_amplitude_m**2 / 2, rel=1e-10)
    assert cablers.stationary_v0_variance(p, alpha) == pytest.approx(sigma[0, 0], rel=1e-10)


def _linear_moments(p: cablers.Params, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact linear moment equations μ̇ = Aμ, Σ̇ = AΣ + ΣAᵀ + bbᵀ with A from NumPy."""
    b = reference.diffusion(p)
    mean0, cov0 = reference.moment_initial_state(p)

    def rhs(time: float, y: np.ndarray) -> np.ndarray:
        a = reference.linear_system_matrix(p, p.length_m(time))
        mean, cov = y[:9], y[9:].reshape(9, 9)
        return np.concatenate([a @ mean, (a @ cov + cov @ a.T + np.outer(b, b)).ravel()])

    sol = scipy.integrate.solve_ivp(
        rhs,
        (0, p.duration_s),
        np.concatenate([mean0, cov0.ravel()]),
        method="DOP853",
        t_eval=t,
        rtol=1e-11,
        atol=1e-16,
    )
    return sol.y[:9].T, sol.y[9:].T.reshape(-1, 9, 9)


@pytest.mark.parametrize("zeta", [0.05, 0.001])
def test_linear_limit_against_exact_linear_moment_equations(zeta: float) -> None:
    p = cablers.Params.paper(rope_axial_stiffness_n=0.0, filter_damping_ratio=zeta)
    t = np.linspace(0, p.duration_s, 161)
    sol = cablers.solve_moments(p, t_eval_s=t, rtol=1e-10, atol=1e-15)
    mean, cov = _linear_moments(p, t)
    for i in (0, 2, 6):
        np.testing.assert_allclose(sol.mean[:, i], mean[:, i], atol=1e-6 * abs(mean[:, i]).max())
        np.testing.assert_allclose(sol.cov[:, i, i], cov[:, i, i], atol=1e-6 * cov[:, i, i].max())


def _fixed_length_lyapunov(p: cablers.Params) -> tuple[np.ndarray, np.ndarray]:
    a = reference.linear_system_matrix(p, p.initial_length_m)
    b = reference.diffusion(p)
    keep = [0, 1, 2, 3, 6, 7, 8]  # u_M, u̇_M excluded: undamped and unforced when EA = 0
    sub = scipy.linalg.solve_continuous_lyapunov(a[np.ix_(keep, keep)], -np.outer(b[keep], b[keep]))
    return sub, np.array(keep)


def test_lyapunov_solution_is_a_fixed_point() -> None:
    p = cablers.Params.paper(
        speed_m_per_s=0.0, rope_axial_stiffness_n=0.0, filter_damping_ratio=0.05
    )
    sub, keep = _fixed_length_lyapunov(p)
    cov = np.zeros((9, 9))
    cov[np.ix_(keep, keep)] = sub
    _, dcov = cablers.moment_rhs(p, 0.0, np.zeros(9), cov)
    assert abs(dcov).max() < 1e-9 * abs(sub).max()


def test_fixed_length_covariance_converges_to_lyapunov() -> None:
    # πS₀ = 2 ζ_fΩ₀³A₀² makes α ≈ Ω₀ (a fast filter), so every time constant is < 30 s.
    zeta = 0.05
    w = 2 * np.pi * 0.105
    p = cablers.Params.paper(
        speed_m_per_s=0.0,
        rope_axial_stiffness_n=0.0,
        filter_damping_ratio=zeta,
        noise_intensity_m2_per_s3=2 * zeta * w**3 * 0.1**2 / np.pi,
        cable_damping_ratio=0.05,
        duration_s=800.0,
    )
    assert cablers.filter_alpha(p) > 0.5
    sub, keep = _fixed_length_lyapunov(p)
    sol = cablers.solve_moments(p, t_eval_s=[800.0], rtol=1e-9, atol=1e-14)
    final = sol.cov[-1][np.ix_(keep, keep)]
    np.testing.assert_allclose(final, sub, atol=1e-4 * abs(sub).max())
    assert abs(sol.mean[-1]).max() < 1e-6


def test_noise_free_limit_reproduces_deterministic() -> None:
    """ζ_f = 0 gives α = 0 (no noise, exact harmonic sway): means = deterministic, Σ = 0."""
    p = cablers.Params.paper(filter_damping_ratio=0.0, noise_intensity_m2_per_s3=1e-12)
    t = np.linspace(0, p.duration_s, 401)
    mom = cablers.solve_moments(p, t_eval_s=t, rtol=1e-10, atol=1e-13)
    det = cablers.solve_deterministic(p, t_eval_s=t, rtol=1e-10, atol=1e-13)
    for i in (0, 2, 4):
        amplitude = abs(det.state[:, i]).max()
        np.testing.assert_allclose(mom.mean[:, i], det.state[:, i], atol=1e-6 * amplitude)
    assert abs(mom.cov).max() == 0.0
    np.testing.assert_allclose(mom.mean[:, 6], det.v0, atol=1e-8)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_solution_matches_scipy_on_the_reference_rhs(formulation: str) -> None:
    p = cablers.Params.paper(formulation=formulation, duration_s=20.0)
    t = np.linspace(0, 20, 41)
    ours = cablers.solve_moments(p, t_eval_s=t, rtol=1e-10, atol=1e-15)
    _, mean, cov = reference.solve_moments_scipy(p, t, method="DOP853", rtol=1e-11, atol=1e-16)
    for i in (0, 2, 4, 6):
        np.testing.assert_allclose(ours.mean[:, i], mean[:, i], atol=1e-6 * abs(mean[:, i]).max())
        np.testing.assert_allclose(ours.cov[:, i, i], cov[:, i, i], atol=1e-6 * cov[:, i, i].max())


def test_covariance_symmetric_and_psd_throughout() -> None:
    sol = cablers.solve_moments(cablers.Params.paper(filter_damping_ratio=0.05))
    np.testing.assert_array_equal(sol.cov, np.transpose(sol.cov, (0, 2, 1)))
    # PSD to within the integration tolerance (the covariance starts at 0 and stays nearly
    # singular for a while, so round-off and truncation give eigenvalues of order ±atol).
    worst = min(np.linalg.eigvalsh(cov).min() for cov in sol.cov)
    assert worst > -10 * cablers.DEFAULT_MOMENT_ATOL


def test_paper_case_magnitudes_model_md_section_6() -> None:
    """Var[v₀] ≈ 2.6–3.3e-4 m² at 80 s; Var[q], Var[z_d] peak ≈ 5e-6 and 1e-4 (S₀ = 0.9)."""
    sol = cablers.solve_moments(cablers.Params.paper())
    assert 2.4e-4 < sol.variance("v0")[-1] < 3.4e-4
    assert sol.variance("q").max() == pytest.approx(5.6e-6, rel=0.1)
    assert sol.variance("z_d").max() == pytest.approx(1.06e-4, rel=0.1)
    assert sol.labels == ("q", "q_dot", "z_d", "z_d_dot", "u_M", "u_M_dot", "v0", "v0_dot", "X")
    np.testing.assert_allclose(sol.std**2, np.diagonal(sol.cov, axis1=1, axis2=2), rtol=1e-12)


def test_fig3_differences_model_md_section_7() -> None:
    """Max percentage difference of the mean from the deterministic response (t ≥ 1 s)."""
    expected = {0.001: (1.4, 1.1, 4.7), 0.05: (44.0, 39.0, 90.0)}
    t = np.linspace(0, 80, 1601)
    det = cablers.solve_deterministic(cablers.Params.paper(), t_eval_s=t)
    for zeta, maxima in expected.items():
        mom = cablers.solve_moments(cablers.Params.paper(filter_damping_ratio=zeta), t_eval_s=t)
        for i, expect in zip((0, 2, 4), maxima, strict=True):
            running = np.maximum.accumulate(np.abs(det.state[:, i]))
            keep = t >= 1.0
            pct = 100 * np.abs(mom.mean[keep, i] - det.state[keep, i]) / running[keep]
            assert pct.max() == pytest.approx(expect, rel=0.1), (zeta, i, pct.max())


def test_integration_error_partial_and_bad_inputs() -> None:
    p = cablers.Params.paper()
    with pytest.raises(cablers.IntegrationError) as info:
        cablers.solve_moments(p, max_steps=20)
    assert isinstance(info.value.partial, cablers.MomentSolution)
    assert info.value.partial.mean.shape[1] == 9
    with pytest.raises(ValueError, match="cov0"):
        cablers.solve_moments(p, cov0=-np.eye(9))
    with pytest.raises(ValueError, match="mean0"):
        cablers.solve_moments(p, mean0=np.zeros(8))
    with pytest.raises(ValueError, match="atol"):
        cablers.solve_moments(p, atol=np.ones(9))


def test_core_time_is_reported_and_not_compared() -> None:
    import math
    import time

    p = cablers.Params.paper(duration_s=10.0)
    start = time.perf_counter()
    sol = cablers.solve_moments(p)
    wall = time.perf_counter() - start
    det = cablers.solve_deterministic(p)
    assert 0.0 < sol.stats.core_time_s <= wall
    assert det.stats.core_time_s > 0.0
    # The counters define equality; the timing does not.
    again = cablers.solve_moments(p)
    assert again.stats == sol.stats
    batch = cablers.solve_moments_batch([p], threads=1)[0]
    assert math.isnan(batch.stats.core_time_s)
    assert batch.stats == sol.stats
