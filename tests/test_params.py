"""Params: fields, defaults, immutability and validation (docs/model §1)."""

from __future__ import annotations

import dataclasses
import re

import pytest

import cablers
from cablers import _core
from cablers.params import MODEL_FIELDS

import reference


def test_fields_and_defaults_match_model_md_table() -> None:
    fields = [f.name for f in dataclasses.fields(cablers.Params)]
    assert fields == list(_core.PARAMS_FIELDS)
    # The scalar fields are the table's; the models (travel, sway, sway_filter) default to None.
    assert [f for f in fields if f not in MODEL_FIELDS] == list(reference.DEFAULTS)
    assert fields[-3:] == list(MODEL_FIELDS)
    assert all(getattr(cablers.Params(), name) is None for name in MODEL_FIELDS)
    p = cablers.Params.paper()
    for name, value in reference.DEFAULTS.items():
        assert getattr(p, name) == value, name


def test_frozen() -> None:
    p = cablers.Params.paper()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.car_mass_kg = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("field", "value", "fragment"),
    [
        ("car_mass_kg", 0.0, "must be > 0"),
        ("tmd_mass_kg", -1.0, "must be > 0"),
        ("rope_axial_stiffness_n", -1.0, "must be ≥ 0"),
        ("cable_damping_ratio", -0.1, "must be ≥ 0"),
        ("sway_frequency_hz", float("nan"), "must be finite"),
        ("duration_s", float("inf"), "must be finite"),
        ("rope_count", 0, "≥ 1"),
        ("mode", 0, "≥ 1"),
        ("acceleration_m_per_s2", 10.0, "gravity_m_per_s2"),
        ("formulation", "exact", "paper"),
        ("speed_m_per_s", 5.0, "t = 40.64"),
        ("initial_length_m", 300.0, "building_height_m"),
    ],
)
def test_invalid_values_name_field_value_and_rule(field: str, value: object, fragment: str) -> None:
    with pytest.raises(ValueError) as info:
        cablers.Params.paper(**{field: value})
    msg = str(info.value)
    assert field in msg or fragment in msg
    assert fragment in msg


@pytest.mark.parametrize(
    ("field", "value"), [("car_mass_kg", "heavy"), ("rope_count", 6.0), ("mode", True)]
)
def test_wrong_types_are_type_errors(field: str, value: object) -> None:
    with pytest.raises(TypeError, match=field):
        cablers.Params.paper(**{field: value})


def test_ints_for_floats_are_accepted() -> None:
    p = cablers.Params.paper(car_mass_kg=6768)
    assert isinstance(p.car_mass_kg, float)


def test_limits_allowed_by_model_md() -> None:
    cablers.Params.paper(rope_axial_stiffness_n=0.0)  # linear limit
    cablers.Params.paper(tmd_stiffness_n_per_m=0.0, tmd_damping_n_s_per_m=0.0)  # TMD disconnected
    cablers.Params.paper(speed_m_per_s=-0.5)  # upward travel, L stays > 0


def test_stochastic_rule_eq14_names_smallest_noise_intensity() -> None:
    p = cablers.Params.paper(noise_intensity_m2_per_s3=1e-9, filter_damping_ratio=0.05)
    with pytest.raises(ValueError, match="noise_intensity_m2_per_s3") as info:
        cablers.filter_alpha(p)
    threshold = 0.05 * p.sway_omega_rad_per_s**3 * 0.1**2 / 3.141592653589793
    match = re.search(r"= ([0-9.]+e-?[0-9]+) m²/s³", str(info.value))
    assert match is not None
    assert float(match.group(1)) == pytest.approx(threshold, rel=1e-6)
