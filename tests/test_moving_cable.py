"""The moving cable (docs/model §10): the modal models against an independent finite-element
solution of the moving-boundary PDE (tests/reference/pde.py), at the paper's run.

The PDE reference has EA = 0 and no structural damping, so the models are run with
``rope_axial_stiffness_n = 0`` and ``cable_damping_ratio = 0``; the error is the largest
|model − PDE| over 0–80 s of the car deflection v̄_M and of the TMD displacement z_d, relative to
the PDE's peak (docs/model §10.3). Both start from q = q̇ = 0, i.e. the cable on the building's
linear shape (the PDE's ``initial="building"``).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

import cablers
from cablers.params import Formulation

from reference.pde import paper_run_reference


def _params(direction: str, formulation: Formulation, n: int) -> cablers.Params:
    start = {"down": (58.66, 2.5), "up": (258.66, -2.5)}[direction]
    return cablers.Params(
        formulation=formulation,
        mode_count=n,
        initial_length_m=start[0],
        speed_m_per_s=start[1],
        rope_axial_stiffness_n=0.0,
        cable_damping_ratio=0.0,
    )


@cache
def _errors(direction: str, formulation: Formulation, n: int) -> tuple[float, float]:
    ref = paper_run_reference(direction)
    sol = cablers.solve_deterministic(
        _params(direction, formulation, n), t_eval_s=ref.t, rtol=1e-10, atol=1e-12
    )
    z_d = sol.state[:, sol.labels.index("z_d")]
    e_v = float(np.max(np.abs(sol.v_bar_M - ref.vbar_M)) / ref.peak_vbar_M)
    e_z = float(np.max(np.abs(z_d - ref.z_d)) / ref.peak_z_d)
    return e_v, e_z


@pytest.mark.parametrize("direction", ["down", "up"])
def test_consistent_four_modes_is_the_pde(direction: str) -> None:
    # docs/model §10.3: ≤ 1e-4 at N = 4; the bar is 5e-4 of the peak.
    e_v, e_z = _errors(direction, "consistent", 4)
    assert e_v < 5e-4 and e_z < 5e-4, (e_v, e_z)


@pytest.mark.parametrize("direction", ["down", "up"])
def test_consistent_converges_in_the_mode_count(direction: str) -> None:
    errors = [max(_errors(direction, "consistent", n)) for n in (1, 2, 4, 8)]
    # A truncation: falling with N, to the PDE's own accuracy (docs/model §10.3: about 3–4e-2 at
    # N = 1, ≤ 2e-3 at 2, ≤ 1e-4 at 4, ≤ 1e-5 at 8).
    assert errors[0] < 0.1
    assert errors[1] < 5e-3
    assert errors[3] < 5e-5
    assert errors[0] > errors[1] > errors[2] > errors[3], errors


def test_frozen_is_a_model_error_not_truncation() -> None:
    # Going down, L frozen inside the time derivatives over-estimates the peaks by 15–30 % for
    # every N (docs/model §10), and more modes do not help.
    ref = paper_run_reference("down")
    for n in (1, 4):
        sol = cablers.solve_deterministic(
            _params("down", "frozen", n), t_eval_s=ref.t, rtol=1e-10, atol=1e-12
        )
        peak_v = float(np.max(np.abs(sol.v_bar_M)))
        peak_z = float(np.max(np.abs(sol.state[:, sol.labels.index("z_d")])))
        assert 1.15 < peak_v / ref.peak_vbar_M < 1.30, peak_v
        assert 1.15 < peak_z / ref.peak_z_d < 1.30, peak_z


def test_frozen_under_estimates_going_up() -> None:
    ref = paper_run_reference("up")
    sol = cablers.solve_deterministic(
        _params("up", "frozen", 4), t_eval_s=ref.t, rtol=1e-10, atol=1e-12
    )
    assert float(np.max(np.abs(sol.v_bar_M))) < ref.peak_vbar_M


def test_pde_peaks_of_the_paper_run() -> None:
    # The numbers docs/model §10.3 quotes, from the stored reference.
    ref = paper_run_reference("down")
    assert ref.peak_vbar_M == pytest.approx(0.3816, abs=5e-5)
    assert ref.peak_z_d == pytest.approx(1.3959, abs=5e-5)


def test_unknown_formulation_lists_the_three() -> None:
    with pytest.raises(ValueError, match=r"paper.*frozen.*consistent"):
        cablers.Params(formulation="moving")  # type: ignore[arg-type]


def test_defaults_are_the_physical_model_and_paper_is_the_paper() -> None:
    p = cablers.Params()
    assert (p.formulation, p.mode_count) == ("consistent", 2)
    q = cablers.Params.paper()
    assert (q.formulation, q.mode_count) == ("paper", 1)
    assert {k: v for k, v in p.to_dict().items() if k not in ("formulation", "mode_count")} == {
        k: v for k, v in q.to_dict().items() if k not in ("formulation", "mode_count")
    }


@pytest.mark.slow
def test_linearization_of_the_consistent_model_against_monte_carlo() -> None:
    # The new terms are linear, so E[c] and B gain them exactly; the EL moments must agree with
    # Monte Carlo of the nonlinear SDE as the paper model's do: means within 3 standard errors,
    # variances within 5 % at 20 000 paths (q₁, q₂, z_d, v₀; u_M's variance has the known closure
    # error near its troughs, docs/model §8).
    p = cablers.Params(filter_damping_ratio=0.01)
    times = np.arange(10.0, 80.0 + 1e-9, 10.0)
    el = cablers.solve_moments(p, t_eval_s=times)
    mc = cablers.monte_carlo(p, n_paths=20_000, seed=11, t_eval_s=times)
    assert el.labels == mc.labels
    for name in ("q1", "q2", "z_d", "v0"):
        i = el.labels.index(name)
        z = np.abs(el.mean[:, i] - mc.mean[:, i]) / mc.mean_stderr[:, i]
        assert np.all(z < 3.0), (name, z)
        ratio = el.cov[:, i, i] / mc.cov[:, i, i]
        assert np.all(np.abs(ratio - 1.0) < 0.05), (name, ratio)
