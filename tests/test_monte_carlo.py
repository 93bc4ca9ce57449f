"""Monte Carlo of the nonlinear SDE (docs/model §8) and the linearization checked against it."""

from __future__ import annotations

import numpy as np
import pytest

import cablers

TIMES = np.arange(0.0, 80.01, 4.0)


def _compare(p: cablers.Params, n_paths: int, seed: int) -> tuple[np.ndarray, dict[str, float]]:
    mc = cablers.monte_carlo(p, n_paths, seed, t_eval_s=TIMES)
    el = cablers.solve_moments(p, t_eval_s=TIMES)
    later = slice(1, None)  # at t = 0 both are exact and the standard error is 0
    z = np.abs(el.mean[later] - mc.mean[later]) / mc.mean_stderr[later]
    rel = {
        label: float(np.abs(el.variance(label)[later] / mc.variance(label)[later] - 1).max())
        for label in ("q", "z_d", "v0", "u_M")
    }
    return z.max(axis=0), rel


@pytest.mark.slow
@pytest.mark.parametrize("amplitude", [0.1, 0.3])
def test_linearization_agrees_with_monte_carlo(amplitude: float) -> None:
    """Means within 3 standard errors; Var of q, z_d, v₀ within 5 % (20 000 paths, 0–80 s).

    A₀ = 0.3 m triples the sway: the stretching nonlinearity is ~9× stronger, and the closure
    error in Var[u_M] grows (it is reported, not bounded: docs/model §8).
    """
    z, rel = _compare(cablers.Params.paper(sway_amplitude_m=amplitude), 20_000, 11)
    assert z.max() < 3.0, z
    for label in ("q", "z_d", "v0"):
        assert rel[label] < 0.05, (label, rel)
    print(f"A0 = {amplitude}: max |Δmean|/SE = {z.max():.2f}; max rel. Δvar = {rel}")


def test_thread_count_gives_bitwise_identical_results() -> None:
    p = cablers.Params.paper(duration_s=5.0)
    t = np.arange(0, 5.01, 0.5)
    one = cablers.monte_carlo(p, 300, 5, t_eval_s=t, threads=1)
    two = cablers.monte_carlo(p, 300, 5, t_eval_s=t, threads=2)
    np.testing.assert_array_equal(one.mean, two.mean)
    np.testing.assert_array_equal(one.cov, two.cov)
    again = cablers.monte_carlo(p, 300, 5, t_eval_s=t)
    np.testing.assert_array_equal(one.cov, again.cov)
    other = cablers.monte_carlo(p, 300, 6, t_eval_s=t)
    assert not np.array_equal(one.cov, other.cov)


def test_noise_free_limit_matches_solve_deterministic() -> None:
    """ζ_f = 0 ⇒ α = 0: the filter is the exact harmonic sway and RK4 (h = 5 ms) must match."""
    p = cablers.Params.paper(filter_damping_ratio=0.0)
    t = np.arange(0, 80.01, 0.5)
    mc = cablers.monte_carlo(p, 2, 1, t_eval_s=t)
    det = cablers.solve_deterministic(p, t_eval_s=t, rtol=1e-11, atol=1e-13)
    for i in (0, 2, 4):
        amplitude = np.abs(det.state[:, i]).max()
        np.testing.assert_allclose(mc.mean[:, i], det.state[:, i], atol=1e-6 * amplitude)
    np.testing.assert_allclose(mc.mean[:, 6], det.v0, atol=1e-12)
    assert np.abs(mc.cov).max() < 1e-25


def test_result_contract() -> None:
    p = cablers.Params.paper(duration_s=2.0)
    mc = cablers.monte_carlo(p, 100, 1)
    assert mc.t_s[0] == 0.0 and mc.t_s[-1] == pytest.approx(2.0)
    assert mc.mean.shape == (len(mc.t_s), 9) and mc.cov.shape == (len(mc.t_s), 9, 9)
    np.testing.assert_allclose(mc.mean_stderr, np.sqrt(np.diagonal(mc.cov, 0, 1, 2) / 100))
    assert mc.n_paths == 100
    assert not mc.cov.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"n_paths": 1, "seed": 0}, "n_paths"),
        ({"n_paths": 10, "seed": -1}, "seed"),
        ({"n_paths": 10, "seed": 0, "step_s": 0.0}, "step_s"),
        ({"n_paths": 10, "seed": 0, "t_eval_s": [0.0, 0.0123]}, "multiple of step_s"),
        ({"n_paths": 10, "seed": 0, "t_eval_s": [1.0, 0.5]}, "sorted"),
        ({"n_paths": 10, "seed": 0, "threads": 0}, "threads"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], fragment: str) -> None:
    with pytest.raises(ValueError, match=fragment):
        cablers.monte_carlo(cablers.Params.paper(duration_s=1.0), **kwargs)  # type: ignore[arg-type]
