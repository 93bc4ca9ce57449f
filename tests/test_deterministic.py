"""Deterministic response (docs/model §4, §5) against a NumPy transcription and SciPy."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

import cablers

import reference

FORMULATIONS = ["paper", "frozen"]


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_rhs_matches_numpy_transcription(formulation: str) -> None:
    rng = np.random.default_rng(1)
    p = cablers.Params.paper(formulation=formulation, sway_amplitude_m=0.3)
    scale = np.array([0.06, 0.05, 0.2, 0.2, 4e-3, 0.05])
    for _ in range(50):
        t = rng.uniform(0.0, p.duration_s)
        y = rng.normal(size=6) * scale
        ours = cablers.deterministic_rhs(p, t, y)
        ref = reference.deterministic_rhs(p, t, y)
        np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_trajectory_matches_dop853(formulation: str) -> None:
    p = cablers.Params.paper(formulation=formulation)
    t = np.linspace(0.0, p.duration_s, 801)
    ours = cablers.solve_deterministic(p, t_eval_s=t, rtol=1e-11, atol=1e-13)
    ref = reference.solve_deterministic_scipy(p, t, method="DOP853", rtol=1e-12, atol=1e-14)
    assert ref.success
    for i in (0, 2, 4):
        amplitude = np.abs(ref.y[i]).max()
        err = np.abs(ours.state[:, i] - ref.y[i]).max()
        assert err < 1e-7 * amplitude, (formulation, i, err / amplitude)


def test_paper_ranges_model_md_section_4() -> None:
    sol = cablers.solve_deterministic(cablers.Params.paper())
    assert 0.05 < sol.q.max() < 0.07 and -0.07 < sol.q.min() < -0.05
    assert 0.19 < sol.z_d.max() < 0.23 and -0.23 < sol.z_d.min() < -0.19
    assert sol.u_M.min() == pytest.approx(-3.5995e-3, rel=1e-3)  # docs/model §9.8, N = 1
    assert 0.0 < sol.u_M.max() < 0.5e-3
    # Builds up towards resonance (~L = 150-167 m, t ≈ 36-43 s) and decays after it.
    early = np.abs(sol.q[sol.t_s < 10]).max()
    middle = np.abs(sol.q[(sol.t_s > 25) & (sol.t_s < 45)]).max()
    late = np.abs(sol.q[sol.t_s > 70]).max()
    assert early < 0.5 * middle and late < 0.6 * middle


def test_consistent_formulation_is_much_larger_model_md_section_9_8() -> None:
    sol = cablers.solve_deterministic(cablers.Params.paper(formulation="frozen"))
    assert np.abs(sol.q).max() == pytest.approx(0.47, abs=0.02)
    assert np.abs(sol.z_d).max() == pytest.approx(1.5, abs=0.05)


def test_no_tmd_limit() -> None:
    """With k_d = c_d = 0 the printed model barely responds (docs/model §4), and z_d stays 0."""
    p = cablers.Params.paper(tmd_stiffness_n_per_m=0.0, tmd_damping_n_s_per_m=0.0)
    sol = cablers.solve_deterministic(p)
    assert np.abs(sol.q).max() < 1e-3
    assert np.abs(sol.z_d).max() == 0.0
    ref = reference.solve_deterministic_scipy(p, sol.t_s, method="DOP853", rtol=1e-12)
    np.testing.assert_allclose(sol.q, ref.y[0], atol=1e-6 * np.abs(ref.y[0]).max())


def test_linear_limit_ea_zero_against_linear_ode() -> None:
    """EA = 0: u_M stays 0 and q, z_d solve a linear ODE, built here from the modal table."""
    p = cablers.Params.paper(rope_axial_stiffness_n=0.0)
    t = np.linspace(0.0, p.duration_s, 401)
    sol = cablers.solve_deterministic(p, t_eval_s=t, rtol=1e-11, atol=1e-13)
    assert np.abs(sol.u_M).max() == 0.0
    w0, amp, zeta = p.sway_omega_rad_per_s, p.sway_amplitude_m, p.filter_damping_ratio

    def rhs(time: float, y: np.ndarray) -> np.ndarray:
        # The linear drift matrix with the harmonic sway in the filter slots: X is chosen so that
        # v̈₀ = X − 2ζ_fΩ₀v̇₀ − Ω₀²v₀ equals −Ω₀²v₀.
        v, vd = amp * np.sin(w0 * time), amp * w0 * np.cos(w0 * time)
        x = np.array([*y, v, vd, 2.0 * zeta * w0 * vd])
        return np.asarray(reference.linear_system_matrix(p, p.length_m(time)) @ x)[:6]

    ref = scipy.integrate.solve_ivp(
        rhs, (0, p.duration_s), np.zeros(6), t_eval=t, rtol=1e-11, atol=1e-13
    )
    for i in (0, 2):
        np.testing.assert_allclose(sol.state[:, i], ref.y[i], atol=1e-7 * np.abs(ref.y[i]).max())


def test_step_counts_match_scipy_rk45() -> None:
    p = cablers.Params.paper(duration_s=30.0)
    for rtol, atol in [(1e-6, 1e-9), (1e-8, 1e-10)]:
        ours = cablers.solve_deterministic(p, rtol=rtol, atol=atol)
        ref = reference.solve_deterministic_scipy(p, None, method="RK45", rtol=rtol, atol=atol)
        n_ref = len(ref.t) - 1
        assert abs(ours.stats.n_accepted - n_ref) <= max(2, 0.02 * n_ref), (
            ours.stats,
            n_ref,
            ref.nfev,
        )
        # SciPy evaluates f(t0) and one trial for the initial step, then 6 per attempt.
        assert abs(ours.stats.n_rhs_evals - ref.nfev) <= max(12, 0.02 * ref.nfev)


def test_result_contract() -> None:
    p = cablers.Params.paper(duration_s=5.0)
    t = np.linspace(0.0, 5.0, 11)
    sol = cablers.solve_deterministic(p, t_eval_s=t)
    np.testing.assert_array_equal(sol.t_s, t)
    assert sol.state.shape == (11, 6) and sol.state.dtype == np.float64
    np.testing.assert_allclose(sol.v0, 0.1 * np.sin(p.sway_omega_rad_per_s * t), rtol=1e-15)
    np.testing.assert_allclose(sol.length_m, 58.66 + 2.5 * t, rtol=1e-15)
    for arr in (sol.t_s, sol.state, sol.v0, sol.length_m):
        assert not arr.flags.writeable
    assert sol.stats.n_accepted > 0


def test_integration_error_carries_partial_solution() -> None:
    with pytest.raises(cablers.IntegrationError, match="max_steps") as info:
        cablers.solve_deterministic(cablers.Params.paper(), max_steps=50)
    partial = info.value.partial
    assert isinstance(partial, cablers.DeterministicSolution)
    assert 0 < partial.t_s[-1] < 80.0 and len(partial.t_s) == partial.stats.n_accepted + 1
    assert isinstance(info.value, RuntimeError)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"t_eval_s": [0.0, 90.0]}, "t_eval_s"),
        ({"t_eval_s": [2.0, 1.0]}, "sorted"),
        ({"t_eval_s": [[0.0]]}, "t_eval_s"),
        ({"rtol": 0.0}, "rtol"),
        ({"atol": -1.0}, "atol"),
        ({"atol": np.ones(3)}, "atol"),
        ({"max_steps": 0}, "max_steps"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], fragment: str) -> None:
    with pytest.raises(ValueError, match=fragment):
        cablers.solve_deterministic(cablers.Params.paper(), **kwargs)  # type: ignore[arg-type]
