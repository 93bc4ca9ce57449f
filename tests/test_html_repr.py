"""``_repr_html_`` of Params and the result objects (for Jupyter): a well-formed table of the
fields with their values and units, every text escaped."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pytest

import cablers
from cablers._html import unit_of


def rows(obj: Any) -> dict[str, tuple[str, str]]:
    """The table's rows, {field: (value, unit)}, parsed as XML (so it must be well formed)."""
    html = obj._repr_html_()
    table = ET.fromstring(html)
    assert table.tag == "table"
    caption = table.find("caption")
    assert caption is not None and caption.text == type(obj).__name__
    out: dict[str, tuple[str, str]] = {}
    for tr in table.iterfind("tbody/tr"):
        name_cell, value_cell, unit_cell = tr.findall("td")
        name = "".join(name_cell.itertext())
        out[name] = ("".join(value_cell.itertext()), "".join(unit_cell.itertext()))
    return out


@pytest.fixture(scope="module")
def params() -> cablers.Params:
    return cablers.Params.paper(duration_s=5.0)


def test_params_table_has_every_field_with_its_unit(params: cablers.Params) -> None:
    table = rows(params)
    assert list(table) == [f.name for f in dataclasses.fields(cablers.Params)]
    assert table["car_mass_kg"] == ("6768", "kg")
    assert table["tmd_damping_n_s_per_m"] == ("61.04", "N s/m")
    assert table["rope_mass_per_length_kg_per_m"] == ("2.18", "kg/m")
    assert table["noise_intensity_m2_per_s3"][1] == "m²/s³"
    assert table["acceleration_m_per_s2"][1] == "m/s²"
    assert table["sway_frequency_hz"] == ("0.105", "Hz")
    assert table["rope_axial_stiffness_n"] == ("2.2889e+07", "N")
    assert table["mode_count"] == ("1", "-")
    assert table["formulation"] == ("paper", "")
    assert table["travel"] == ("None", "")


def test_units_from_the_name_suffixes() -> None:
    assert unit_of("length_m") == "m"
    assert unit_of("speed_m_per_s") == "m/s"
    assert unit_of("crossing_rate_per_s") == "1/s"
    assert unit_of("i2_m2") == "m²"
    assert unit_of("omega_rad_per_s") == "rad/s"
    assert unit_of("guide_stiffness_n_per_m") == "N/m"
    assert unit_of("eigenvalue_per_m") == "1/m"
    assert unit_of("n_paths") == ""
    assert unit_of("m") == ""  # a bare suffix is no name


def test_deterministic_solution(params: cablers.Params) -> None:
    sol = cablers.solve_deterministic(params, t_eval_s=np.linspace(0.0, 5.0, 11))
    table = rows(sol)
    assert table["t_s"] == ("float64 (11), 0 … 5", "s")
    assert table["state"][0].startswith("float64 (11×6)")
    assert table["state"][1] == "per component"
    assert table["length_m"][1] == "m"
    assert table["speed_m_per_s"][1] == "m/s"
    assert "n_accepted=" in table["stats"][0]
    assert "params" not in table  # not in the repr either
    assert table["state components"][0].startswith("q [-], q_dot [1/s], z_d [m]")


def test_moment_and_monte_carlo_results(params: cablers.Params) -> None:
    t = np.linspace(0.0, 5.0, 6)
    mom = rows(cablers.solve_moments(params, t_eval_s=t))
    assert mom["cov"][0].startswith("float64 (6×9×9)")
    assert "X [" in mom["state components"][0]
    mc = rows(cablers.monte_carlo(params, n_paths=50, t_eval_s=t, seed=1))
    assert mc["n_paths"] == ("50", "-")
    assert mc["mean_stderr"][1] == "per component"
    assert mc["acceleration_m_per_s2"][1] == "m/s²"


def test_exceedance_and_crossing_counts(params: cablers.Params) -> None:
    sol = cablers.solve_moments(params, t_eval_s=np.linspace(0.0, 5.0, 51))
    result = cablers.exceedance(sol, "v_bar_M", [0.01, 0.02])
    table = rows(result)
    assert table["unit"] == ("m", "")
    assert table["levels_m"] == ("float64 (2), 0.01 … 0.02", "m")
    assert table["crossing_rate_per_s"][1] == "1/s"
    assert table["mean_ydot"][1] == "m/s"
    assert "_moments" not in table
    counts = cablers.CrossingCounts(
        response="v_bar_M",
        depth_m=None,
        two_sided=True,
        levels_m=np.array([0.01]),
        n_paths=4,
        mean_count=np.array([0.5]),
        mean_count_stderr=np.array([0.25]),
        first_passage_probability=np.array([0.5]),
        first_passage_ci=np.array([[0.1, 0.9]]),
        first_passage_times_s=np.array([[1.0], [np.nan], [2.0], [np.nan]]),
    )
    counts_table = rows(counts)
    assert counts_table["first_passage_times_s"] == ("float64 (4×1), 1 … 2", "s")
    assert counts_table["depth_m"] == ("None", "m")


def test_small_results_and_modal_data(params: cablers.Params) -> None:
    tuning = rows(cablers.tune_tmd(params, 161.0, 0.05))
    assert tuning["mass_kg"][1] == "kg"
    assert tuning["damping_ratio"][1] == "-"
    props = rows(cablers.modal_properties(params, [100.0, 150.0]))
    assert props["omega_tilde_rad_per_s"][0].startswith("float64 (2)")
    assert props["omega_tilde_rad_per_s"][1] == "rad/s"
    matrices = rows(cablers.modal_matrices(params.replace(mode_count=2), 100.0))
    assert matrices["modes"] == ("(1, 2)", "")
    assert matrices["kappa"][0].startswith("float64 (2×2)")


def test_every_text_is_escaped(params: cablers.Params) -> None:
    sol = cablers.solve_deterministic(params, t_eval_s=np.linspace(0.0, 1.0, 3))
    evil = ("<q>", "q&dot", *sol.labels[2:])
    html = dataclasses.replace(sol, labels=evil, units=('"-"', "1/s", *sol.units[2:]))
    text = html._repr_html_()
    assert "<q>" not in text and "&lt;q&gt;" in text
    assert "q&amp;dot" in text
    assert "&quot;-&quot;" in text
    table = rows(html)  # still well formed, and the parsed text is the original
    assert table["labels"][0].startswith("<q>, q&dot")
    assert table["state components"][0].startswith('<q> ["-"], q&dot [1/s]')


def test_travel_profiles() -> None:
    speed = rows(cablers.ConstantSpeed(58.66, speed_m_per_s=2.5))
    assert speed == {"initial_length_m": ("58.66", "m"), "constant_speed_m_per_s": ("2.5", "m/s")}
    accel = rows(cablers.ConstantAcceleration(58.66, 2.5, -0.25))
    assert accel["constant_acceleration_m_per_s2"] == ("-0.25", "m/s²")
    assert rows(cablers.Parked(120.0)) == {"parked_length_m": ("120", "m")}
    down = cablers.Trip(58.66, 250.0, 6.0, 1.0, 1.5)
    trip = rows(down)
    assert list(trip) == [f.name for f in dataclasses.fields(cablers.Trip)]
    assert trip["max_speed_m_per_s"] == ("6", "m/s")
    assert trip["max_acceleration_m_per_s2"] == ("1", "m/s²")
    assert trip["max_jerk_m_per_s3"] == ("1.5", "m/s³")
    assert trip["start_time_s"] == ("0", "s")
    assert rows(cablers.Dwell(20.0)) == {"duration_s": ("20", "s")}
    journey = rows(cablers.Journey([down, cablers.Dwell(20.0)], start_time_s=5.0))
    assert journey["legs"][0].startswith("(Trip(start_length_m=58.66")
    assert journey["start_time_s"] == ("5", "s")
    tab = rows(cablers.Tabulated([0.0, 10.0, 20.0], [60.0, 80.0, 100.0]))
    assert tab["times_s"] == ("float64 (3), 0 … 20", "s")
    assert tab["lengths_m"] == ("float64 (3), 60 … 100", "m")


def test_sway_models() -> None:
    assert rows(cablers.Harmonic(0.2, 0.15)) == {
        "amplitude_m": ("0.2", "m"),
        "frequency_hz": ("0.15", "Hz"),
    }
    harmonics = rows(cablers.Harmonics([0.1, 0.05], [0.1, 0.3], [0.0, 1.5]))
    assert harmonics["amplitudes_m"] == ("float64 (2), 0.05 … 0.1", "m")
    assert harmonics["frequencies_hz"][1] == "Hz"
    assert harmonics["phases_rad"] == ("float64 (2), 0 … 1.5", "rad")
    recorded = rows(cablers.Recorded([0.0, 1.0, 2.0], [0.0, 0.1, -0.1]))
    assert recorded["sway_m"] == ("float64 (3), -0.1 … 0.1", "m")
    paper = rows(cablers.PaperFilter(0.001, 0.9, 0.1, 0.105))
    assert paper["damping_ratio"] == ("0.001", "-")
    assert paper["noise_intensity_m2_per_s3"] == ("0.9", "m²/s³")
    kt = rows(cablers.KanaiTajimiBuilding(15.6, 0.6, 0.1, 0.105, 0.02))
    assert kt["ground_frequency_rad_per_s"] == ("15.6", "rad/s")
    assert kt["participation"] == ("1", "-")
    assert "_filter" not in kt
    # v₀ behind a chain of three states (relative degree 3), s³ + 2s² + 2s + 1 stable.
    chain = cablers.LinearFilter(
        [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -2.0, -2.0]],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        ["v", "w", "x"],
        ["m", "m/s", "m/s²"],
    )
    f = rows(chain)
    assert f["a"][0].startswith("float64 (3×3), -2 … 1")
    assert f["state components"] == ("v [m], w [m/s], x [m/s²]", "")
