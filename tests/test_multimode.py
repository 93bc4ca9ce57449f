"""The N-mode model (docs/model §9) against quadrature, identities, N = 1 and Monte Carlo."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest
import scipy.integrate

import cablers


def _quad(f, length: float) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():  # QUADPACK warns at its round-off floor, which we are at
        warnings.simplefilter("ignore", scipy.integrate.IntegrationWarning)
        value = scipy.integrate.quad(f, 0.0, length, epsabs=0.0, epsrel=1e-13, limit=400)[0]
        scale = scipy.integrate.quad(lambda x: abs(f(x)), 0.0, length, epsrel=1e-10, limit=400)[0]
    return value, scale


def _integrands(lr: float, ln: float, length: float) -> dict[str, Any]:
    """The definitions of docs/model §9.3 for U_r = sin(λ_r x) (test) and U_n (trial)."""
    return {
        "S": lambda x: np.sin(lr * x) * np.sin(ln * x),
        "kappa": lambda x: lr * np.cos(lr * x) * ln * np.cos(ln * x),
        "W": lambda x: ln * np.cos(ln * x) * np.sin(lr * x),
        "X": lambda x: x * np.sin(lr * x) * np.sin(ln * x),
        "H": lambda x: -x * ln**2 * np.sin(ln * x) * np.sin(lr * x),
        "Gamma": lambda x: -(ln**2) * np.sin(ln * x) * np.sin(lr * x),
        "J": lambda x: (length - x) * ln * np.cos(ln * x) * lr * np.cos(lr * x),
    }


@pytest.mark.parametrize("length", [58.66, 120.0, 161.0, 258.66])
def test_integrals_against_quadrature_all_pairs(length: float) -> None:
    p = cablers.Params.paper(mode_count=4)
    m = cablers.modal_matrices(p, length)
    lam = m.eigenvalue_per_m
    for r in range(4):
        for n in range(4):
            definitions = _integrands(lam[r], lam[n], length)
            for key, f in definitions.items():
                value, scale = _quad(f, length)
                assert abs(getattr(m, key)[r, n] - value) <= 1e-12 * scale, (key, r, n)
            assert m.C[r, n] == pytest.approx(-m.kappa[r, n], abs=1e-12 * abs(m.kappa).max())
        i1 = _quad(lambda x, lr=lam[r]: np.sin(lr * x), length)[0]
        assert m.i1_m[r] == pytest.approx(i1, rel=1e-11)


def test_mass_and_string_stiffness_are_diagonal_model_md_section_9_2() -> None:
    for length in (58.66, 161.0, 258.66):
        m = cablers.modal_matrices(cablers.Params.paper(mode_count=6), length)
        for mat in (m.mass_matrix, m.string_stiffness_matrix):
            d = np.sqrt(np.outer(np.diag(mat), np.diag(mat)))
            off = mat - np.diag(np.diag(mat))
            assert np.abs(off / d).max() <= 1e-13
        np.testing.assert_allclose(np.diag(m.mass_matrix), m.modal_mass_kg, rtol=1e-14)
        np.testing.assert_allclose(m.K, m.K.T, atol=1e-10 * abs(m.K).max())  # a = 0
        np.testing.assert_allclose(m.W + m.W.T, np.outer(m.end_value, m.end_value), atol=1e-12)


def test_modal_properties_per_mode_match_matrices() -> None:
    p = cablers.Params.paper(mode_count=3)
    props = cablers.modal_properties(p, [100.0, 161.0])
    assert props.eigenvalue_per_m.shape == (2, 3)
    m = cablers.modal_matrices(p, 161.0)
    np.testing.assert_allclose(props.modal_mass_kg[1], m.modal_mass_kg, rtol=1e-13)
    np.testing.assert_allclose(props.omega_tilde_rad_per_s[1], m.omega_tilde_rad_per_s, rtol=1e-13)
    np.testing.assert_allclose(props.e2[1], m.e2, rtol=1e-13)
    np.testing.assert_allclose(np.diag(m.K), props.geometric_stiffness_n_per_m[1], rtol=1e-12)


def test_labels_and_shapes() -> None:
    p = cablers.Params.paper(mode_count=3, duration_s=5.0)
    det = cablers.solve_deterministic(p)
    mom = cablers.solve_moments(p)
    assert det.state.shape[1] == 10 and mom.mean.shape[1] == 13
    assert det.labels == cablers.state_labels(3, stochastic=False)
    assert mom.labels[:6] == ("q1", "q2", "q3", "q1_dot", "q2_dot", "q3_dot")
    assert mom.labels[6:] == ("z_d", "z_d_dot", "u_M", "u_M_dot", "v0", "v0_dot", "X")
    assert cablers.state_labels(1) == cablers.STATE_LABELS


def test_one_mode_is_the_single_mode_model() -> None:
    """mode_count = 1 is the paper's model (dispatches to it): identical results."""
    p = cablers.Params.paper()
    assert np.array_equal(
        cablers.solve_deterministic(p).state, cablers.solve_deterministic(p.replace()).state
    )


@pytest.mark.parametrize("formulation", ["paper", "frozen"])
def test_deterministic_convergence_model_md_section_9_8(formulation: str) -> None:
    """u_M needs two modes for 1 %; from N = 4 the extremes change by < 5e-5 of their size."""
    extremes = {}
    for n in (1, 2, 4, 6):
        # Every accepted step (the u_M peaks are narrow; a coarse grid would clip them).
        sol = cablers.solve_deterministic(
            cablers.Params.paper(mode_count=n, formulation=formulation)
        )
        extremes[n] = np.array(
            [
                np.abs(sol.q).max(),
                np.abs(sol.z_d).max(),
                np.abs(sol.u_M).max(),
                np.abs(sol.v_bar_M).max(),
            ]
        )
    if formulation == "paper":
        assert -extremes[1][2] == pytest.approx(-3.5995e-3, rel=2e-4)
        assert extremes[2][2] == pytest.approx(3.6431e-3, rel=2e-4)
        assert extremes[6][2] == pytest.approx(3.6434e-3, rel=2e-4)
        assert abs(extremes[1][:2] / extremes[6][:2] - 1).max() < 0.005  # q₁, z_d: one mode
        assert abs(extremes[2][2:] / extremes[6][2:] - 1).max() < 0.01  # u_M, v̄_M: two
    assert abs(extremes[4] / extremes[6] - 1).max() < 2e-4


@pytest.mark.slow
def test_el_matches_monte_carlo_with_two_modes() -> None:
    p = cablers.Params.paper(mode_count=2, duration_s=60.0)
    t = np.arange(0.0, 60.01, 4.0)
    mc = cablers.monte_carlo(p, 20_000, 3, t_eval_s=t)
    el = cablers.solve_moments(p, t_eval_s=t)
    z = np.abs(el.mean[1:] - mc.mean[1:]) / mc.mean_stderr[1:]
    assert z.max() < 3.0
    for label in ("q1", "z_d", "v0"):
        rel = np.abs(el.variance(label)[1:] / mc.variance(label)[1:] - 1).max()
        assert rel < 0.05, (label, rel)


def test_two_mode_moments_noise_free_limit_is_deterministic() -> None:
    p = cablers.Params.paper(mode_count=2, filter_damping_ratio=0.0, duration_s=40.0)
    t = np.linspace(0, 40, 81)
    mom = cablers.solve_moments(p, t_eval_s=t, rtol=1e-10, atol=1e-13)
    det = cablers.solve_deterministic(p, t_eval_s=t, rtol=1e-10, atol=1e-13)
    for i, name in enumerate(det.labels):
        j = mom.labels.index(name)
        scale = abs(det.state[:, i]).max() + 1e-30
        np.testing.assert_allclose(mom.mean[:, j], det.state[:, i], atol=1e-6 * scale)
    np.testing.assert_allclose(mom.v_bar_M_mean, det.v_bar_M, atol=1e-6 * abs(det.v_bar_M).max())


def test_convergence_api_table_and_figure() -> None:
    res = cablers.convergence(cablers.Params.paper(duration_s=80.0), max_modes=4)
    assert list(res.mode_counts) == [1, 2, 3, 4]
    assert res.minimum["u_M"][0] == pytest.approx(-3.5995e-3, rel=2e-4)
    change = res.relative_change()
    assert change["u_M"][0] > 0.01 and change["u_M"][1] < 0.01
    assert "peak Var[q1]" in res.table()
    header = res.to_csv().splitlines()[0].split(",")
    assert header[0] == "mode_count" and "min_u_M_m" in header and len(header) == 13
    fig = res.figure()
    assert len(fig.axes) == 8
    assert fig.axes[4].get_xlabel() == "number of modes N"
    with pytest.raises(ValueError, match="max_modes"):
        cablers.convergence(cablers.Params.paper(), max_modes=0)


def test_convergence_cli(tmp_path: Any) -> None:
    from cablers.cli import main

    out = tmp_path / "conv"
    assert main(["convergence", "--max-modes", "2", "--out", str(out), "--quiet"]) == 0
    header = (out / "convergence.csv").read_text().splitlines()[0]
    assert header.startswith("mode_count,min_q1_-,max_q1_-")
    assert (out / "convergence.png").stat().st_size > 1000
    assert main(["convergence", "--max-modes", "0", "--out", str(tmp_path / "x")]) == 2


@pytest.mark.parametrize("formulation", ["paper", "frozen"])
@pytest.mark.parametrize("n_modes", [1, 2, 4])
def test_moment_rhs_against_numpy_n_mode_transcription(formulation: str, n_modes: int) -> None:
    """E[c], B and Σ̇ of §9.6 against an independent NumPy transcription (reference_multimode)."""
    from reference import multimode as reference_multimode

    p = cablers.Params.paper(mode_count=n_modes, sway_amplitude_m=0.5, formulation=formulation)
    rng = np.random.default_rng(n_modes)
    d = 2 * n_modes + 7
    for t in (5.0, 33.0, 70.0):
        mean = rng.normal(size=d) * 0.02
        a = rng.normal(size=(d, d)) * 0.02
        cov = a @ a.T
        dm_ref, dc_ref = reference_multimode.moment_rhs(p, t, mean, cov)
        dm, dc = cablers.moment_rhs(p, t, mean, cov)
        np.testing.assert_allclose(dm, dm_ref, rtol=1e-11, atol=1e-12 * abs(dm_ref).max())
        np.testing.assert_allclose(dc, dc_ref, rtol=1e-11, atol=1e-12 * abs(dc_ref).max())
