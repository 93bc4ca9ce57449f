"""Sweeps over the fields of a preset (issue 15), the options of `sweep`, the default
tolerances, and failed configurations reported by the batch solvers (``IntegrationError.failures``)
without solving anything twice."""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

import numpy as np
import pytest

import cablers
from cablers import design
from cablers.config import RunOptions
from cablers.design import execution
from cablers.excitation import KanaiTajimiBuilding

SHORT = cablers.Params.paper(initial_length_m=100.0, duration_s=30.0)
K = "tmd_stiffness_n_per_m"


def _times(p: cablers.Params) -> np.ndarray:
    return np.linspace(0.0, p.duration_s, round(p.duration_s / design.DEFAULT_OUTPUT_STEP_S) + 1)


def test_sweep_over_a_field_of_the_deterministic_sway() -> None:
    amplitudes = [0.05, 0.1, 0.2]
    res = cablers.sweep(
        SHORT, {"sway.amplitude_m": amplitudes}, model="deterministic", as_xarray=False
    )
    assert res.dims == ("sway.amplitude_m",)
    expected = []
    for a in amplitudes:  # by hand: the default Harmonic of the scalar fields, replaced
        sway = cablers.Harmonic(amplitude_m=a, frequency_hz=SHORT.sway_frequency_hz)
        sol = cablers.solve_deterministic(SHORT.replace(sway=sway), _times(SHORT))
        expected.append(np.max(np.abs(sol.q)))
    np.testing.assert_allclose(res.values, expected, rtol=1e-12, atol=0.0)
    # the response is linear in the sway amplitude in the printed model: a real dependence
    assert res.values[2] > 1.5 * res.values[1] > 2.0 * res.values[0]


def test_sweep_over_a_field_of_the_sway_filter() -> None:
    kt = KanaiTajimiBuilding(15.6, 0.6, 0.02, 0.105, 0.02)
    base = SHORT.replace(sway_filter=kt)
    ratios = [0.3, 0.6]
    grid = {"sway_filter.ground_damping_ratio": ratios, K: [120.0, 180.0]}
    res = cablers.sweep(base, grid, as_xarray=False)
    assert res.shape == (2, 2)
    for i, zg in enumerate(ratios):
        for j, k in enumerate(grid[K]):
            p = base.replace(
                sway_filter=dataclasses.replace(kt, ground_damping_ratio=zg),
                tmd_stiffness_n_per_m=k,
            )
            sol = cablers.solve_moments(p, _times(p))
            assert res.values[i, j] == pytest.approx(float(np.max(sol.std[:, 0])), rel=1e-12)
    assert res.values[0, 0] != res.values[1, 0]


def test_unknown_fields_of_a_model_name_the_valid_ones() -> None:
    base = SHORT.replace(sway_filter=KanaiTajimiBuilding(15.6, 0.6, 0.02, 0.105, 0.02))
    with pytest.raises(ValueError, match="ground_damping_ratio") as info:
        cablers.sweep(base, {"sway_filter.ground_damping": [0.5]})
    assert "KanaiTajimiBuilding" in str(info.value)
    assert "building_frequency_hz" in str(info.value)
    with pytest.raises(ValueError, match="amplitude_m"):
        cablers.sweep(SHORT, {"sway.amplitud_m": [0.1]}, model="deterministic")
    with pytest.raises(ValueError, match="sway_filter"):
        cablers.sweep(SHORT, {"car.mass_kg": [1.0]})
    with pytest.raises(ValueError, match="ground_damping_ratio"):  # the model's own rule
        cablers.sweep(base, {"sway_filter.ground_damping_ratio": [-0.5]})


def test_study_file_grid_over_a_model_field(tmp_path: Any) -> None:
    path = tmp_path / "study.toml"
    path.write_text(
        '[params]\ninitial_length_m = 100.0\nduration_s = 30.0\nformulation = "paper"\n'
        "mode_count = 1\n\n"
        '[sweep]\nmodel = "deterministic"\n'
        'grid = { "sway.amplitude_m" = { values = [0.05, 0.1] } }\n',
        encoding="utf-8",
    )
    study = design.load_study(path, "sweep")
    assert isinstance(study, design.SweepStudy)
    assert list(study.grid) == ["sway.amplitude_m"]
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\ngrid = { "sway.amplitud_m" = [0.05, 0.1, 2] }\n', encoding="utf-8")
    with pytest.raises(cablers.config.ConfigError, match=r"bad.toml:2: .*amplitude_m"):
        design.load_study(bad, "sweep")


def test_sweep_options_object_and_keywords_agree() -> None:
    grid = {K: [120.0, 180.0]}
    options = design.SweepOptions(model="deterministic", chunk_size=1)
    a = cablers.sweep(SHORT, grid, options=options, as_xarray=False)
    b = cablers.sweep(SHORT, grid, model="deterministic", chunk_size=1, as_xarray=False)
    np.testing.assert_array_equal(a.values, b.values)
    c = cablers.sweep(SHORT, grid, options=options, model="moments", as_xarray=False)
    assert c.attrs["model"] == "moments"  # a keyword overrides the field
    with pytest.raises(TypeError, match="chunk_size"):
        cablers.sweep(SHORT, grid, chunksize=2)


def test_default_tolerances_are_the_documented_ones() -> None:
    assert cablers.DEFAULT_DETERMINISTIC_RTOL == 1e-8
    assert cablers.DEFAULT_DETERMINISTIC_ATOL == 1e-10
    for fn in (cablers.solve_deterministic, cablers.solve_deterministic_batch):
        sig = inspect.signature(fn)
        assert sig.parameters["rtol"].default == cablers.DEFAULT_DETERMINISTIC_RTOL
        assert sig.parameters["atol"].default == cablers.DEFAULT_DETERMINISTIC_ATOL
    assert RunOptions().rtol == cablers.DEFAULT_DETERMINISTIC_RTOL
    assert RunOptions().atol == cablers.DEFAULT_DETERMINISTIC_ATOL


# A stiff TMD (ω_d ≈ 51 rad/s) needs many more steps than the paper's: with a step budget
# between the two, exactly the stiff configuration fails.
STIFF = 1.0e6


def _budget() -> int:
    t = _times(SHORT)
    easy = cablers.solve_deterministic(SHORT.replace(tmd_stiffness_n_per_m=150.0), t)
    hard = cablers.solve_deterministic(SHORT.replace(tmd_stiffness_n_per_m=STIFF), t)
    n_easy = easy.stats.n_accepted + easy.stats.n_rejected
    n_hard = hard.stats.n_accepted + hard.stats.n_rejected
    assert n_hard > 2 * n_easy
    return (n_easy + n_hard) // 2


def test_batch_failures_name_exactly_the_failed_configuration() -> None:
    budget = _budget()
    t = _times(SHORT)
    items = [SHORT.replace(tmd_stiffness_n_per_m=k) for k in (150.0, STIFF, 120.0)]
    with pytest.raises(cablers.IntegrationError) as info:
        cablers.solve_deterministic_batch(items, t, max_steps=budget)
    failures = info.value.failures
    assert [i for i, _, _ in failures] == [1]
    # the same failure as the configuration's own solve
    with pytest.raises(cablers.IntegrationError) as single:
        cablers.solve_deterministic(items[1], t, max_steps=budget)
    assert failures[0][1] == str(single.value)
    assert failures[0][2] == single.value.time_s == info.value.time_s
    assert failures[0][2] is not None and 0.0 < failures[0][2] < SHORT.duration_s
    # the others are complete in .partial
    ok = info.value.partial[0]
    np.testing.assert_array_equal(ok.q, cablers.solve_deterministic(items[0], t).q)


def test_sweep_reports_a_failed_configuration_without_solving_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    budget = _budget()
    calls: list[int] = []
    real = execution.solve_deterministic_batch  # type: ignore[attr-defined]

    def limited(items: list[cablers.Params], *args: Any, **kwargs: Any) -> Any:
        calls.append(len(items))
        return real(items, *args, max_steps=budget, **kwargs)

    monkeypatch.setattr(execution, "solve_deterministic_batch", limited)
    grid = {K: [150.0, STIFF, 120.0]}
    res = cablers.sweep(SHORT, grid, model="deterministic", on_failure="nan", as_xarray=False)
    assert calls == [3]  # one batch call, nothing solved again
    assert res.attrs["n_failed"] == 1
    assert np.isnan(res.values[1]) and np.all(np.isfinite(res.values[[0, 2]]))
    t = _times(SHORT)
    for i in (0, 2):
        sol = cablers.solve_deterministic(SHORT.replace(tmd_stiffness_n_per_m=grid[K][i]), t)
        assert res.values[i] == pytest.approx(float(np.max(np.abs(sol.q))), rel=1e-12)
    calls.clear()
    with pytest.raises(cablers.IntegrationError, match="tmd_stiffness_n_per_m = 1e\\+06") as info:
        cablers.sweep(SHORT, grid, model="deterministic", as_xarray=False)
    assert calls == [3]
    assert [i for i, _, _ in info.value.failures] == [1]
