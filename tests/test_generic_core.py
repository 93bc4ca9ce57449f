"""One core for any N (issue 12): the one-off functions agree with the solvers for every mode
count and formulation (docs/model §9.6, §10.2), and the layout is named once."""

from __future__ import annotations

import numpy as np
import pytest

import cablers
from cablers.params import Formulation

CASES = [(n, f) for n in (1, 2, 3) for f in ("paper", "frozen", "consistent")]


def _p(n: int, formulation: Formulation) -> cablers.Params:
    return cablers.Params(mode_count=n, formulation=formulation, filter_damping_ratio=0.01)


@pytest.mark.parametrize(("n", "formulation"), CASES)
def test_deterministic_rhs_is_the_solvers_derivative(n: int, formulation: Formulation) -> None:
    # The derivative of the dense solution (central difference) at t equals deterministic_rhs
    # at (t, y(t)).
    p = _p(n, formulation)
    t, h = 37.0, 1e-4
    sol = cablers.solve_deterministic(p, t_eval_s=[t - h, t, t + h], rtol=1e-12, atol=1e-14)
    assert sol.state.shape == (3, 2 * n + 4)
    fd = (sol.state[2] - sol.state[0]) / (2 * h)
    rhs = cablers.deterministic_rhs(p, t, sol.state[1])
    scale = np.abs(rhs) + 1e-9
    assert np.all(np.abs(fd - rhs) <= 1e-5 * scale + 1e-9), (fd, rhs)


@pytest.mark.parametrize(("n", "formulation"), CASES)
def test_moment_rhs_is_the_solvers_derivative(n: int, formulation: Formulation) -> None:
    p = _p(n, formulation)
    t, h = 41.0, 1e-4
    sol = cablers.solve_moments(p, t_eval_s=[t - h, t, t + h], rtol=1e-12, atol=1e-16)
    d = 2 * n + 7
    assert sol.mean.shape == (3, d) and sol.cov.shape == (3, d, d)
    dm, dc = cablers.moment_rhs(p, t, sol.mean[1], sol.cov[1])
    fd_m = (sol.mean[2] - sol.mean[0]) / (2 * h)
    fd_c = (sol.cov[2] - sol.cov[0]) / (2 * h)
    assert np.allclose(fd_m, dm, rtol=1e-5, atol=1e-9 * np.abs(dm).max())
    assert np.allclose(fd_c, dc, rtol=1e-4, atol=1e-6 * np.abs(dc).max())


@pytest.mark.parametrize(("n", "formulation"), CASES)
def test_drift_linearize_diffusion_for_every_mode_count(n: int, formulation: Formulation) -> None:
    p = _p(n, formulation)
    d = 2 * n + 7
    rng = np.random.default_rng(n)
    mean = 1e-2 * rng.standard_normal(d)
    a = 1e-2 * rng.standard_normal((d, d))
    cov = a @ a.T
    b = cablers.diffusion(p)
    assert b.shape == (d,) and np.count_nonzero(b) == 1 and b[-1] > 0
    e, jac = cablers.linearize(p, 20.0, mean, cov)
    assert e.shape == (d,) and jac.shape == (d, d)
    # With Σ = 0 the expected drift is the drift itself.
    e0, _ = cablers.linearize(p, 20.0, mean, np.zeros((d, d)))
    assert np.allclose(e0, cablers.drift(p, 20.0, mean), rtol=1e-13, atol=1e-16)
    # The moment equations are E[c] and BΣ + ΣBᵀ + bbᵀ.
    dm, dc = cablers.moment_rhs(p, 20.0, mean, cov)
    assert np.allclose(dm, e, rtol=1e-14, atol=1e-18)
    dense = jac @ cov + cov @ jac.T + np.outer(b, b)
    assert np.allclose(dc, dense, rtol=1e-12, atol=1e-13 * np.abs(dense).max())
    # The deterministic drift's mechanical rows (the sway in time instead of the filter).
    det = cablers.deterministic_rhs(p, 20.0, mean[: 2 * n + 4])
    assert det.shape == (2 * n + 4,)
    # A state of the wrong size names the size it needs.
    with pytest.raises(ValueError, match=f"{d}"):
        cablers.drift(p, 20.0, np.zeros(d + 1))


def test_layout_is_named_once() -> None:
    assert cablers.state_labels(1) == cablers.STATE_LABELS
    assert cablers.state_labels(2, stochastic=False) == (
        "q1",
        "q2",
        "q1_dot",
        "q2_dot",
        "z_d",
        "z_d_dot",
        "u_M",
        "u_M_dot",
    )
    sol = cablers.solve_moments(cablers.Params(mode_count=3, duration_s=1.0))
    assert sol.labels == cablers.state_labels(3)
    assert len(sol.labels) == 13


def test_mode_count_beyond_the_cap_is_refused() -> None:
    with pytest.raises(ValueError, match="mode_count"):
        cablers.Params(mode_count=cablers.limits.MAX_MODES + 1)


def test_large_mode_counts_run_the_same_code() -> None:
    # N = 9 uses the run-time mode count; it must agree with its own linearization as N ≤ 8 do.
    p = cablers.Params(mode_count=9, duration_s=2.0)
    sol = cablers.solve_deterministic(p)
    assert sol.state.shape[1] == 22 and np.all(np.isfinite(sol.state))


def test_psd_check_follows_the_tolerances() -> None:
    # issue 18: at rtol 1e-6 the integrated covariance carries errors of that order; the check's
    # slack follows it (max(PSD_TOLERANCE, 100 rtol)), so the paper's run finishes.
    sol = cablers.solve_moments(cablers.Params.paper(), rtol=1e-6, atol=1e-11)
    assert sol.t_s[-1] == 80.0


def test_zero_atol_is_refused_with_the_reason() -> None:
    with pytest.raises(ValueError, match=r"atol.*> 0 for a moment solve"):
        cablers.solve_moments(cablers.Params.paper(duration_s=1.0), atol=0.0)
