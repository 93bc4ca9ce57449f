"""Mode shapes and Galerkin integrals (docs/model §3) against quadrature, scans and references."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cablers

import reference

LENGTHS = np.linspace(50.0, 260.0, 20)


def test_reference_values_model_md_section_3(defaults: cablers.Params) -> None:
    table = {
        58.66: {
            "eigenvalue_per_m": 0.010294671102,
            "omega_rad_per_s": 0.7539142323,
            "omega_tilde_rad_per_s": 0.7603295426,
            "modal_mass_kg": 2269.025415,
            "modal_stiffness_n_per_m": 1289.683799,
            "geometric_stiffness_n_per_m": 22.04209253,
            "kappa_per_m": 5.514334258e-3,
            "end_value": 0.5678449680,
            "bending_at_car": 0.8719374654,
            "b0": 0.02726836888,
            "b1": 0.01389825121,
            "b2": -1.191712403,
        },
        161.0: {
            "eigenvalue_per_m": 0.008915552147,
            "omega_rad_per_s": 0.6529165998,
            "omega_tilde_rad_per_s": 0.6626775306,
            "modal_mass_kg": 7599.523495,
            "modal_stiffness_n_per_m": 3239.677522,
            "geometric_stiffness_n_per_m": 97.58869741,
            "kappa_per_m": 6.994909459e-3,
            "end_value": 0.9908484375,
            "bending_at_car": 0.3307799369,
            "b0": 0.05191850789,
            "b1": 0.02646203256,
            "b2": -0.8472008205,
        },
    }
    for length, expected in table.items():
        m = cablers.modal_properties(defaults, length)
        for key, value in expected.items():
            assert getattr(m, key) == pytest.approx(value, rel=1e-9), (length, key)
        assert m.c_per_m == pytest.approx(-expected["kappa_per_m"], rel=1e-9)


@pytest.mark.parametrize("formulation", ["paper", "frozen"])
def test_closed_forms_against_quadrature(formulation: str) -> None:
    p = cablers.Params.paper(formulation=formulation)
    m = cablers.modal_properties(p, LENGTHS)
    names = {
        "S": "shape_integral_m",
        "kappa": "kappa_per_m",
        "Gamma": "gamma_per_m",
        "W": "w_integral",
        "H": "h_integral",
        "I1": "i1_m",
        "I2": "i2_m2",
    }
    for i, length in enumerate(LENGTHS):
        quad = reference.modal_quadrature(p, length, with_abs=True)
        for key, attr in names.items():
            value, scale = quad[key], quad["abs"][key]
            assert abs(getattr(m, attr)[i] - value) <= 1e-12 * scale, (length, key)
        assert abs(m.c_per_m[i] + m.kappa_per_m[i]) <= 1e-12 * m.kappa_per_m[i]


def test_derived_quantities_against_numpy_closed_forms() -> None:
    for formulation in ("paper", "frozen"):
        p = cablers.Params.paper(formulation=formulation)
        m = cablers.modal_properties(p, LENGTHS)
        for i, length in enumerate(LENGTHS):
            ref = reference.modal_closed(p, length)
            pairs = {
                "eigenvalue_per_m": "lam",
                "modal_mass_kg": "modal_mass",
                "omega_rad_per_s": "omega",
                "omega_tilde_rad_per_s": "omega_tilde",
                "modal_stiffness_n_per_m": "modal_stiffness",
                "geometric_stiffness_n_per_m": "K",
                "modal_damping_n_s_per_m": "c_tilde",
                "end_value": "U_L",
                "bending_at_car": "W_L",
                "b0": "b0",
                "b1": "b1",
                "b2": "b2",
                "e0": "e0",
                "e1": "e1",
                "e2": "e2",
                "strain_qv": "s_qv",
            }
            for attr, key in pairs.items():
                assert getattr(m, attr)[i] == pytest.approx(ref[key], rel=1e-11, abs=1e-15), (
                    formulation,
                    length,
                    attr,
                )


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_one_root_per_bracket_by_fine_scan(n: int) -> None:
    """A fine scan of F over ((n−1)π/L, nπ/L) finds exactly one sign change: the root."""
    p = cablers.Params.paper()
    for length in np.linspace(50.0, 261.0, 12):
        lo, hi = (n - 1) * math.pi / length, n * math.pi / length
        lam = np.linspace(lo, hi, 20001)[1:-1]
        f = np.array([reference.frequency_function(p, length, x) for x in lam[::20]])
        changes = np.flatnonzero(np.sign(f[1:]) != np.sign(f[:-1]))
        assert len(changes) == 1, (n, length)
        root = cablers.eigenvalue(p, length, n)
        a, b = lam[::20][changes[0]], lam[::20][changes[0] + 1]
        assert a <= root <= b
        assert root == pytest.approx(reference.eigenvalue(p, length, n), rel=1e-13)


def test_vectorised_shapes() -> None:
    p = cablers.Params.paper()
    m = cablers.modal_properties(p, np.full((2, 3), 100.0))
    assert m.eigenvalue_per_m.shape == (2, 3)
    assert isinstance(cablers.modal_properties(p, 100.0).eigenvalue_per_m, float)
    with pytest.raises(ValueError, match="length_m"):
        cablers.modal_properties(p, [100.0, 300.0])


def test_tmd_tuning_model_md_section_5() -> None:
    p = cablers.Params.paper()
    t = cablers.tune_tmd(p, 161.0, mass_ratio=0.05, frequency="omega_tilde")
    assert (t.mass_kg, t.stiffness_n_per_m, t.damping_n_s_per_m) == pytest.approx(
        (387.03, 154.16, 62.17), abs=0.006
    )
    assert t.damping_ratio == pytest.approx(math.sqrt(3 * 0.05 / (8 * 1.05**3)), rel=1e-14)
    t = cablers.tune_tmd(p, 161.0, frequency="omega")
    assert (t.mass_kg, t.stiffness_n_per_m, t.damping_n_s_per_m) == pytest.approx(
        (387.03, 149.65, 61.26), abs=0.006
    )
    with pytest.raises(ValueError, match="frequency"):
        cablers.tune_tmd(p, 161.0, frequency="omega_hat")  # type: ignore[arg-type]


def test_resonance_lengths_model_md_section_5() -> None:
    p = cablers.Params.paper()
    lt = cablers.resonance_length(p, frequency="omega_tilde")
    lo = cablers.resonance_length(p, frequency="omega")
    assert lt == pytest.approx(166.87, abs=0.005)
    assert lo == pytest.approx(149.20, abs=0.005)
    m = cablers.modal_properties(p, lt)
    assert m.omega_tilde_rad_per_s == pytest.approx(p.sway_omega_rad_per_s, rel=1e-12)
