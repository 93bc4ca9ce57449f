"""Default tolerances of the moment solve and the PSD check's slack (docs/model §9.9)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import cablers
from cablers import cli


def _variance_error(sol: cablers.MomentSolution, ref: cablers.MomentSolution) -> np.ndarray:
    v = np.diagonal(sol.cov, axis1=1, axis2=2)
    r = np.diagonal(ref.cov, axis1=1, axis2=2)
    return np.asarray(np.abs(v - r).max(axis=0) / np.abs(r).max(axis=0))


def test_one_mode_default_atol_is_the_scalar() -> None:
    p = cablers.Params.paper(duration_s=20.0)
    t = np.linspace(0.0, 20.0, 81)
    default = cablers.solve_moments(p, t_eval_s=t)
    scalar = cablers.solve_moments(p, t_eval_s=t, atol=cablers.DEFAULT_MOMENT_ATOL)
    np.testing.assert_array_equal(default.cov, scalar.cov)
    assert default.stats.n_accepted == scalar.stats.n_accepted


def test_loose_tolerances_on_the_paper_run_finish_and_stay_close() -> None:
    """At rtol 1e-6 / atol 1e-11 the nearly singular Σ of the paper's run is within the
    tolerance-scaled slack of the PSD check (it failed at t = 71.3 s with a slack of 10 atol)."""
    p = cablers.Params.paper()
    t = np.linspace(0.0, 80.0, 161)
    loose = cablers.solve_moments(p, t_eval_s=t, rtol=1e-6, atol=1e-11)
    tight = cablers.solve_moments(p, t_eval_s=t, rtol=1e-11, atol=1e-17)
    assert _variance_error(loose, tight).max() < 1e-2


@pytest.mark.slow
def test_sixteen_modes_at_the_default_tolerances_resolve_every_variance() -> None:
    """With one atol of 1e-13 the paper formulation at N = 16 failed the PSD check and its q₁₆
    variance was off by 3e2 of its peak; the mode-scaled default resolves every variance."""
    p = cablers.Params(mode_count=16, formulation="paper")
    t = np.linspace(0.0, 80.0, 161)
    sol = cablers.solve_moments(p, t_eval_s=t)
    ref = cablers.solve_moments(p, t_eval_s=t, rtol=1e-11, atol=1e-22)
    err = _variance_error(sol, ref)
    assert err.max() < 1e-3, sol.labels[int(np.argmax(err))]
    with pytest.raises(cablers.IntegrationError, match="positive semi-definite"):
        cablers.solve_moments(p, t_eval_s=t, atol=1e-13)


@pytest.mark.slow
def test_convergence_to_sixteen_modes_writes_its_table(tmp_path: Path) -> None:
    """`cablers convergence --max-modes 16` wrote nothing while the 16-mode moment solve failed
    its PSD check; now every row is there and the peak variances settle."""
    out = tmp_path / "conv"
    assert cli.main(["convergence", "--max-modes", "16", "--out", str(out), "--quiet"]) == 0
    with (out / "convergence.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["mode_count"]) for r in rows] == list(range(1, 17))
    peak = np.array([float(r["peak_var_q1_-^2"]) for r in rows])
    assert np.all(np.isfinite(peak)) and np.all(peak > 0)
    assert abs(peak[-1] - peak[-2]) < 1e-4 * peak[-1]
