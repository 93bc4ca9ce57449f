"""The peer baselines of benches/peers (issue 19) solve the same equations as the reference.

Skipped unless numba is installed (the optional ``bench`` extra); slow because numba compiles.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import cablers

import reference

pytest.importorskip("numba")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benches" / "peers"))

import dopri5  # type: ignore[import-not-found]
import model  # type: ignore[import-not-found]

pytestmark = pytest.mark.slow


def _scratch() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return (
        np.zeros(1),
        np.zeros(model.N_COEF),
        np.zeros((model.N_STOCH, model.N_STOCH)),
        np.zeros((model.N_STOCH, model.N_STOCH)),
    )


@pytest.mark.parametrize("t", [0.0, 13.7, 55.0, 79.9])
def test_right_hand_sides_equal_the_reference(t: float) -> None:
    """det_rhs and moment_rhs against reference.deterministic_rhs / moment_rhs (monomial route)."""
    p = reference.P()
    pv = model.param_vector(p)
    rng = np.random.default_rng(int(t * 10))
    y = rng.normal(size=6) * np.array([0.1, 0.3, 0.1, 0.3, 1e-3, 1e-2])
    dy = np.zeros(6)
    model.det_rhs(t, y, dy, pv, *_scratch())
    ref = reference.deterministic_rhs(p, t, y)
    np.testing.assert_allclose(dy, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))
    mean = rng.normal(size=9) * 0.1
    a = rng.normal(size=(9, 9)) * 0.1
    cov = a @ a.T
    dm = np.zeros(model.N_MOM)
    model.moment_rhs(t, reference.pack_moments(mean, cov), dm, pv, *_scratch())
    ref = reference.pack_moments(*reference.moment_rhs(p, t, mean, cov))
    np.testing.assert_allclose(dm, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))


def test_numba_port_takes_cablers_steps() -> None:
    """The port of the stepper: the same accepted/rejected steps and the same answer as cablers."""
    p = cablers.Params.paper(duration_s=20.0)
    pv = model.param_vector(p)
    grid = np.linspace(0.0, 20.0, 21)
    ys, stats = dopri5.solve(model.det_rhs, pv, np.zeros(6), 0.0, 20.0, 1e-8, 1e-10, grid)
    sol = cablers.solve_deterministic(p, grid, 1e-8, 1e-10)
    assert (stats[0], stats[1]) == (sol.stats.n_accepted, sol.stats.n_rejected)
    scale = np.max(np.abs(sol.state), axis=0)
    assert np.all(np.max(np.abs(ys - sol.state), axis=0) <= 1e-10 * scale)
