"""Monte Carlo crossing counts in Rust (``monte_carlo(..., crossings=...)``, docs/model §13):
the same counts as :meth:`CrossingCounts.from_paths` on the same paths, the response evaluated
as hᵀY, Rice's E[N] within 3 SE of the counted mean, P_f never above the bound, independence
of the thread count, bad input; and the ``[exceedance]`` table of run files with
``cablers exceedance``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import cablers
from cablers import cli
from cablers.config import ConfigError, loads
from cablers.excitation import KanaiTajimiBuilding
from cablers.report import exceedance as exceedance_run
from cablers.travel import Trip


def short(**changes: object) -> cablers.Params:
    return cablers.Params.paper(duration_s=6.0, **changes)


def _levels(params: cablers.Params, name: str, t: np.ndarray, **kw: object) -> list[float]:
    sol = cablers.solve_moments(params, t)
    r = cablers.exceedance(sol, name, [0.0], **kw)  # type: ignore[arg-type]
    scale = float(np.max(np.abs(r.mean_y) + r.std_y))
    return [0.0, 0.3 * scale, 0.7 * scale, 1.2 * scale]


CASES = [
    pytest.param(short(), id="paper-N1"),
    pytest.param(short(mode_count=2, formulation="consistent"), id="consistent-N2"),
    pytest.param(
        cablers.Params(
            duration_s=6.0,
            travel=Trip(
                start_length_m=58.66,
                end_length_m=90.0,
                max_speed_m_per_s=6.0,
                max_acceleration_m_per_s2=1.0,
                max_jerk_m_per_s3=1.5,
            ),
        ),
        id="trip-consistent-N2",
    ),
]


@pytest.mark.parametrize("params", CASES)
def test_rust_counts_equal_from_paths_on_the_same_paths(params: cablers.Params) -> None:
    h = 5e-3
    t = np.arange(0, 1201) * h  # every step: the stored paths are the counted ones
    crossings = {
        "v_bar_M": _levels(params, "v_bar_M", t),
        "tmd_stroke": _levels(params, "tmd_stroke", t),
        "rope_one_sided": {
            "response": "rope",
            "depth_m": 40.0,
            "levels_m": _levels(params, "rope", t, depth_m=40.0),
            "two_sided": False,
        },
    }
    mc = cablers.monte_carlo(
        params, 37, 11, t, h, crossings=crossings, store_crossing_paths=True, threads=1
    )
    assert list(mc.crossings) == list(crossings)
    for c in mc.crossings.values():
        assert c.paths is not None and c.paths.shape == (37, t.size)
        ref = cablers.CrossingCounts.from_paths(
            t, c.paths, c.levels_m, two_sided=c.two_sided, response=c.response
        )
        # Counts are integers: equal exactly; the first-passage times are interpolated in the
        # same step from the same values (t_k = k h in Rust, the output times here).
        np.testing.assert_array_equal(c.mean_count, ref.mean_count)
        np.testing.assert_array_equal(c.mean_count_stderr, ref.mean_count_stderr)
        np.testing.assert_array_equal(c.first_passage_probability, ref.first_passage_probability)
        np.testing.assert_array_equal(c.first_passage_ci, ref.first_passage_ci)
        np.testing.assert_allclose(
            c.first_passage_times_s, ref.first_passage_times_s, rtol=0, atol=1e-12
        )
        assert c.mean_cumulative_count is not None and ref.mean_cumulative_count is not None
        np.testing.assert_allclose(c.mean_cumulative_count, ref.mean_cumulative_count, atol=1e-12)
        # Something was counted, and not everything: the comparison can fail.
        assert c.mean_count[0] > 0 and c.first_passage_probability[-1] < 1.0
        # The response is hᵀY: the mean of the stored paths is h · (sample mean of the state).
        lin = cablers.linear_response(params, c.response, t, depth_m=c.depth_m, labels=mc.labels)
        want = np.einsum("ti,ti->t", lin.h, mc.mean)
        scale = float(np.max(np.abs(c.paths)))
        np.testing.assert_allclose(c.paths.mean(axis=0), want, rtol=0, atol=1e-12 * scale)
    assert mc.crossings["rope_one_sided"].depth_m == 40.0
    assert not mc.crossings["rope_one_sided"].two_sided
    assert not mc.crossings["v_bar_M"].first_passage_times_s.flags.writeable


def test_counting_works_with_a_general_sway_filter_and_a_trip() -> None:
    params = cablers.Params.paper(
        duration_s=5.0,
        sway_filter=KanaiTajimiBuilding(15.6, 0.6, 0.02, 0.105, 0.02, participation=1.3),
    )
    t = np.arange(0, 1001) * 5e-3
    mc = cablers.monte_carlo(
        params, 20, 3, t, 5e-3, crossings={"car_lateral": [0.0, 0.05]}, store_crossing_paths=True
    )
    c = mc.crossings["car_lateral"]
    assert c.paths is not None
    ref = cablers.CrossingCounts.from_paths(t, c.paths, c.levels_m)
    np.testing.assert_array_equal(c.mean_count, ref.mean_count)
    assert c.mean_count[0] > 0


def test_thread_count_and_output_grid_do_not_change_the_counts() -> None:
    params = short()
    runs = [
        cablers.monte_carlo(
            params, 150, 5, t, 5e-3, threads=threads, crossings={"tmd_stroke": [0.01, 0.05]}
        ).crossings["tmd_stroke"]
        for threads, t in ((1, [0.0, 3.0, 6.0]), (2, np.arange(0, 61) * 0.1))
    ]
    a, b = runs
    np.testing.assert_array_equal(a.mean_count, b.mean_count)
    np.testing.assert_array_equal(a.first_passage_times_s, b.first_passage_times_s)
    assert a.mean_cumulative_count is not None and b.mean_cumulative_count is not None
    np.testing.assert_array_equal(a.mean_cumulative_count[-1], b.mean_cumulative_count[-1])
    # Counting does not change the moments.
    plain = cablers.monte_carlo(params, 150, 5, [0.0, 3.0, 6.0], 5e-3, threads=1)
    counted = cablers.monte_carlo(
        params, 150, 5, [0.0, 3.0, 6.0], 5e-3, threads=1, crossings={"v_bar_M": [0.1]}
    )
    np.testing.assert_array_equal(plain.cov, counted.cov)
    assert plain.crossings == {}


def _rice_against_mc(formulation: str, n_paths: int) -> None:
    """Rice's E[N] within 3 SE of the Monte Carlo mean count at three levels, the peak mean
    + 0, 1, 2 σ of the peak (E[N] ≈ 1, 0.2, 0.01: the mean of these responses is a large
    deterministic oscillation, so k σ alone would be crossed on every period), EA = 0 so that
    the Gaussian moments are exact; P_f from Monte Carlo never above the bound beyond its
    interval. 4000 paths resolve E[N] = 0.006 to about 20 %."""
    p = cablers.Params.paper(
        rope_axial_stiffness_n=0.0,
        formulation=formulation,
        filter_damping_ratio=0.01,
    )
    t = np.arange(0, 1601) * 0.05
    sol = cablers.solve_moments(p, t)
    crossings = {}
    rice = {}
    for name in ("v_bar_M", "tmd_stroke"):
        base = cablers.exceedance(sol, name, [0.0])
        peak, sigma = float(np.max(np.abs(base.mean_y))), float(np.max(base.std_y))
        levels = peak + sigma * np.array([0.0, 1.0, 2.0])
        crossings[name] = levels
        rice[name] = cablers.exceedance(sol, name, levels)
    mc = cablers.monte_carlo(p, n_paths, 20261215, t, 5e-3, crossings=crossings)
    for name, r in rice.items():
        c = mc.crossings[name]
        expected = r.expected_crossings[-1]
        assert np.all(c.mean_count > 0), (name, c.mean_count)
        z = (c.mean_count - expected) / c.mean_count_stderr
        assert np.all(np.abs(z) < 3.0), (name, expected, c.mean_count, z)
        assert np.all(c.first_passage_ci[:, 0] <= r.first_passage_bound[-1]), name
        assert np.all(c.first_passage_ci[:, 1] >= r.first_passage_lower_bound[-1]), name


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["paper", "consistent"])
def test_rice_expected_crossings_match_rust_monte_carlo(formulation: str) -> None:
    _rice_against_mc(formulation, 4000)


def test_bad_crossings_input() -> None:
    params = short()
    t = [0.0, 6.0]

    def run(crossings: object, **kw: object) -> None:
        cablers.monte_carlo(params, 4, 1, t, 5e-3, crossings=crossings, **kw)  # type: ignore[arg-type]

    with pytest.raises(ValueError, match=r"unknown response .stroke.*tmd_stroke.*rope"):
        run({"stroke": [0.1]})
    with pytest.raises(ValueError, match=r"crossings\['v_bar_M'\].*levels_m.*-0.1"):
        run({"v_bar_M": [0.1, -0.1]})
    with pytest.raises(ValueError, match=r"levels_m.*nan"):
        run({"v_bar_M": [math.nan]})
    with pytest.raises(ValueError, match=r"levels_m.*inf"):
        run({"v_bar_M": [math.inf]})
    with pytest.raises(ValueError, match="needs `depth_m`"):
        run({"rope": [0.1]})
    with pytest.raises(ValueError, match=r"depth_m.*L\(t\) = .* at t = 0 s"):
        run({"rope": {"levels_m": [0.1], "depth_m": 70.0}})
    with pytest.raises(ValueError, match="depth_m"):
        run({"rope": {"levels_m": [0.1], "depth_m": 0.0}})
    with pytest.raises(ValueError, match="depth_m"):
        run({"rope": {"levels_m": [0.1], "depth_m": -3.0}})
    with pytest.raises(ValueError, match="applies only to the response 'rope'"):
        run({"u_M": {"levels_m": [0.1], "depth_m": 3.0}})
    with pytest.raises(ValueError, match="unknown option 'level'"):
        run({"u_M": {"level": [0.1]}})
    with pytest.raises(ValueError, match="needs `levels_m`"):
        run({"u_M": {}})
    with pytest.raises(ValueError, match="non-empty"):
        run({"u_M": []})
    with pytest.raises(TypeError, match="mapping"):
        run([("u_M", [0.1])])
    with pytest.raises(TypeError, match="levels"):
        run({"u_M": "0.1"})
    with pytest.raises(TypeError, match="two_sided"):
        run({"u_M": {"levels_m": [0.1], "two_sided": "yes"}})
    with pytest.raises(TypeError, match="store_crossing_paths"):
        run({"u_M": [0.1]}, store_crossing_paths=1)


# --------------------------------------------------------------------------------------------
# run files and the CLI
# --------------------------------------------------------------------------------------------

RUN = """
[params]
duration_s = 8.0

[run]
deterministic = false
moments = true
output_step_s = 0.1

[exceedance]
responses = ["tmd_stroke", {response = "rope", depth_m = 30.0, levels_m = [0.05]}]
levels_m = [0.02, 0.05]
clumping = ["poisson", "vanmarcke"]
probability = [0.01, 0.1]
monte_carlo_paths = 64
output_step_s = 0.05
"""


def test_exceedance_table_round_trips_and_checks() -> None:
    cfg = loads(RUN)
    opts = cfg.exceedance
    assert isinstance(opts, exceedance_run.ExceedanceOptions)
    assert [s.key for s in opts.responses] == ["tmd_stroke", "rope@30"]
    assert opts.responses[1].levels_m == (0.05,) and opts.responses[0].levels_m == (0.02, 0.05)
    again = loads(cfg.to_toml())
    assert again.exceedance == opts
    for bad, match in (
        ('responses = ["stroke"]\nlevels_m = [0.1]', "unknown response 'stroke'.*tmd_stroke"),
        ('responses = ["u_M"]\nlevels_m = [-0.1]', "levels must be finite and ≥ 0"),
        ('responses = ["u_M"]', "no `levels_m`"),
        ('responses = ["rope"]\nlevels_m = [0.1]', "depth_m"),
        ('responses = ["u_M"]\nlevels_m = [0.1]\nprobability = [1.5]', r"must lie in \(0, 1\)"),
        ('responses = ["u_M"]\nlevels_m = [0.1]\nclumping = "rice"', "clumping"),
        ('responses = ["u_M"]\nlevels_m = [0.1]\npaths = 3', "unknown key `paths`"),
    ):
        with pytest.raises(ConfigError, match=match) as info:
            loads(f"[exceedance]\n{bad}\n", "bad.toml")
        assert str(info.value).startswith("bad.toml:")


def test_cablers_exceedance_command(tmp_path: Path) -> None:
    run_file = tmp_path / "trip.toml"
    run_file.write_text(RUN)
    out = tmp_path / "out"
    assert cli.main(["exceedance", str(run_file), "--out", str(out), "--quiet"]) == 0
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert names == ["exceedance.csv", "exceedance.json", "exceedance.md", "exceedance.png"]
    summary = json.loads((out / "exceedance.json").read_text())
    stroke = summary["responses"][0]
    assert stroke["key"] == "tmd_stroke" and len(stroke["levels"]) == 2
    for row in stroke["levels"]:
        assert 0.0 <= row["first_passage_poisson"] <= row["first_passage_bound"] <= 1.0
        assert "mc_first_passage" in row
    # The design level at 1 % is above the one at 10 %.
    lv = [d["level"] for d in stroke["design_levels"]]
    assert lv[0] > lv[1] > 0
    text = (out / "exceedance.md").read_text()
    assert "Probability that the TMD stroke exceeds 0.05 m during the trip" in text
    assert "| level [m] |" in text  # the Monte Carlo comparison table
    csv_lines = (out / "exceedance.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + 3 and csv_lines[0].startswith("key,response,depth_m,level")
    # Without the table: a one-line error, nothing written.
    plain = tmp_path / "plain.toml"
    plain.write_text("[params]\nduration_s = 8.0\n")
    assert cli.main(["exceedance", str(plain), "--out", str(tmp_path / "none")]) == 2
    assert not (tmp_path / "none").exists()


def test_run_report_has_the_exceedance_section(tmp_path: Path) -> None:
    run_file = tmp_path / "trip.toml"
    run_file.write_text(RUN.replace("monte_carlo_paths = 64\n", ""))
    out = tmp_path / "run"
    assert cli.main(["run", str(run_file), "--out", str(out), "--quiet"]) == 0
    report = (out / "report.md").read_text()
    assert "## Exceedance during the run" in report
    assert "Probability that the TMD stroke exceeds 0.02 m during the trip" in report
    assert (out / "exceed.csv").exists() and (out / "exceed.png").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert "exceed.csv" in summary["files"]
    assert summary["exceedance"]["responses"][1]["key"] == "rope@30"
