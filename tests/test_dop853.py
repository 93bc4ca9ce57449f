"""``method="DOP853"``: Hairer's 8th-order pair in the Rust core (issue 19).

Checked against SciPy's independent implementation (``solve_ivp(method="DOP853")``) on the
cablers deterministic right-hand side, against RK45 on the moment solve, and for its failures
and input checks; the tableau's order conditions are checked in the Rust unit tests.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.integrate

import cablers
from cablers._method import AUTO_DOP853_RTOL, resolve_method


def _paper(duration_s: float) -> cablers.Params:
    return cablers.Params.paper(duration_s=duration_s)


def test_agrees_with_scipy_dop853_on_the_deterministic_rhs() -> None:
    """Same solution and (nearly) the same accepted/rejected steps as SciPy's DOP853."""
    p = _paper(40.0)
    rtol, atol = 1e-10, 1e-12
    t = np.linspace(0.0, p.duration_s, 81)
    ours = cablers.solve_deterministic(p, t, rtol, atol, method="DOP853")
    assert ours.stats.method == "DOP853"

    def rhs(time: float, y: np.ndarray) -> np.ndarray:
        return cablers.deterministic_rhs(p, time, y)

    ref = scipy.integrate.solve_ivp(
        rhs, (0.0, p.duration_s), np.zeros(6), method="DOP853", rtol=rtol, atol=atol, t_eval=t
    )
    assert ref.success
    scale = np.abs(ref.y).max(axis=1)
    np.testing.assert_allclose(ours.state, ref.y.T, rtol=0.0, atol=1e-8 * scale.max())
    for i in range(6):
        assert np.abs(ours.state[:, i] - ref.y[i]).max() <= 1e-8 * scale[i] + 1e-13
    # Every accepted step (t_eval=None): SciPy's step sequence.
    ours = cablers.solve_deterministic(p, None, rtol, atol, method="DOP853")
    ref = scipy.integrate.solve_ivp(
        rhs, (0.0, p.duration_s), np.zeros(6), method="DOP853", rtol=rtol, atol=atol
    )
    n_ref = len(ref.t) - 1
    assert abs(ours.stats.n_accepted - n_ref) <= 2, (ours.stats, n_ref)
    # Without output times neither side evaluates dense-output stages: 2 to start, 12 per
    # attempt, so the evaluation counts give the rejected steps too.
    n_rejected_ref = (ref.nfev - 2) // 12 - n_ref
    assert (ref.nfev - 2) % 12 == 0
    assert abs(ours.stats.n_rejected - n_rejected_ref) <= 2, (ours.stats, n_rejected_ref)
    assert ours.stats.n_rhs_evals == 2 + 12 * (ours.stats.n_accepted + ours.stats.n_rejected)
    n = min(len(ref.t), len(ours.t_s))
    np.testing.assert_allclose(ours.t_s[:n], ref.t[:n], rtol=1e-6)


def test_deterministic_dop853_agrees_with_rk45_and_takes_fewer_evaluations() -> None:
    p = _paper(30.0)
    t = np.linspace(0.0, p.duration_s, 61)
    a = cablers.solve_deterministic(p, t, 1e-11, 1e-13)
    b = cablers.solve_deterministic(p, t, 1e-11, 1e-13, method="DOP853")
    assert a.stats.method == "RK45"
    scale = np.abs(a.state).max(axis=0)
    assert np.all(np.abs(a.state - b.state).max(axis=0) <= 1e-8 * scale)
    assert b.stats.n_rhs_evals < 0.5 * a.stats.n_rhs_evals, (a.stats, b.stats)


def test_moments_dop853_agrees_with_rk45_at_tight_tolerance() -> None:
    p = _paper(40.0)
    t = np.linspace(0.0, p.duration_s, 41)
    a = cablers.solve_moments(p, t, rtol=1e-10)
    b = cablers.solve_moments(p, t, rtol=1e-10, method="DOP853")
    assert (a.stats.method, b.stats.method) == ("RK45", "DOP853")
    np.testing.assert_allclose(b.std, a.std, rtol=1e-6, atol=1e-9 * np.abs(a.std).max())
    np.testing.assert_allclose(b.mean, a.mean, rtol=0.0, atol=1e-7 * np.abs(a.mean).max())
    assert b.stats.n_rhs_evals < a.stats.n_rhs_evals


def test_batches_take_the_method() -> None:
    ps = [_paper(10.0), _paper(12.0)]
    t = np.linspace(0.0, 10.0, 11)
    det = cablers.solve_deterministic_batch(ps, t, 1e-10, 1e-12, method="DOP853", threads=1)
    single = cablers.solve_deterministic(ps[1], t, 1e-10, 1e-12, method="DOP853")
    assert [s.stats.method for s in det] == ["DOP853", "DOP853"]
    np.testing.assert_array_equal(det[1].state, single.state)
    mom = cablers.solve_moments_batch(ps, t, 1e-9, method="auto", threads=1)
    single_m = cablers.solve_moments(ps[0], t, 1e-9, method="DOP853")
    assert [s.stats.method for s in mom] == ["DOP853", "DOP853"]
    np.testing.assert_array_equal(mom[0].cov, single_m.cov)


def test_default_is_rk45_bitwise() -> None:
    p = _paper(10.0)
    t = np.linspace(0.0, 10.0, 21)
    a = cablers.solve_moments(p, t)
    b = cablers.solve_moments(p, t, method="RK45")
    assert a.stats == b.stats and a.stats.method == "RK45"
    np.testing.assert_array_equal(a.cov, b.cov)


def test_auto_picks_by_tolerance() -> None:
    assert resolve_method("auto", AUTO_DOP853_RTOL) == "DOP853"
    assert resolve_method("auto", AUTO_DOP853_RTOL * 1.01) == "RK45"
    assert resolve_method("RK45", 1e-12) == "RK45"
    assert resolve_method("DOP853", 1e-3) == "DOP853"
    p = _paper(5.0)
    assert cablers.solve_deterministic(p, rtol=1e-4, method="auto").stats.method == "RK45"
    assert cablers.solve_deterministic(p, rtol=1e-9, method="auto").stats.method == "DOP853"


def test_max_steps_fails_with_a_partial_solution_as_for_rk45() -> None:
    p = _paper(20.0)
    for method in ("RK45", "DOP853"):
        with pytest.raises(cablers.IntegrationError, match="max_steps") as info:
            cablers.solve_moments(p, None, rtol=1e-10, max_steps=7, method=method)
        partial = info.value.partial
        assert partial.stats.method == method
        assert partial.stats.n_accepted + partial.stats.n_rejected == 7
        assert len(partial.t_s) == partial.stats.n_accepted + 1
        time_s = info.value.time_s
        assert time_s is not None and 0.0 < time_s < 20.0


SOLVERS: list[tuple[Any, Any]] = [
    (cablers.solve_deterministic, lambda: _paper(1.0)),
    (cablers.solve_moments, lambda: _paper(1.0)),
    (cablers.solve_deterministic_batch, lambda: [_paper(1.0)]),
    (cablers.solve_moments_batch, lambda: [_paper(1.0)]),
]


@pytest.mark.parametrize(("solve", "params"), SOLVERS)
@pytest.mark.parametrize("bad", ["rk45", "DOP54", "", "Radau"])
def test_bad_method_names_field_value_and_choices(solve: Any, params: Any, bad: str) -> None:
    with pytest.raises(ValueError, match="method") as info:
        solve(params(), method=bad)
    msg = str(info.value)
    assert repr(bad) in msg and "'RK45'" in msg and "'DOP853'" in msg and "'auto'" in msg


@pytest.mark.parametrize(("solve", "params"), SOLVERS)
def test_method_of_the_wrong_type(solve: Any, params: Any) -> None:
    with pytest.raises(TypeError, match="method"):
        solve(params(), method=8)


def test_run_file_method() -> None:
    from cablers import config

    text = config.params_toml(run=config.RunOptions(method="DOP853"))
    assert 'method = "DOP853"' in text
    assert config.loads(text).run.method == "DOP853"
    with pytest.raises(config.ConfigError, match="method"):
        config.loads(text.replace('method = "DOP853"', 'method = "RK4"'))
    with pytest.raises(config.ConfigError, match="method"):
        config.loads(text.replace('method = "DOP853"', "method = 3"))
