"""Design studies: sweeps (local, process pool, Dask), TMD optimisation, `cablers sweep/optimize`.

Run from outside the repository: ``cd /tmp && python -m pytest /work/main/tests/test_design.py -q``.
The sweeps use a short run that still crosses the resonance region: L from 100 m to 175 m in 30 s
(ω = Ω₀ at L = 149.2 m, t = 19.7 s; ω̃ = Ω₀ at L = 166.9 m, t = 26.7 s).
"""

from __future__ import annotations

import csv
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

import cablers
from cablers import design
from cablers.cli import main
from cablers.design import execution
from cablers.output import MANIFEST_NAME

SHORT = cablers.Params.paper(initial_length_m=100.0, duration_s=30.0)
GRID: dict[str, Any] = {
    "tmd_stiffness_n_per_m": np.linspace(100.0, 200.0, 4),
    "tmd_damping_n_s_per_m": [30.0, 60.0, 90.0],
}
K, C = "tmd_stiffness_n_per_m", "tmd_damping_n_s_per_m"


@pytest.fixture(scope="module")
def local() -> design.SweepResult:
    result: design.SweepResult = cablers.sweep(SHORT, GRID, as_xarray=False)
    return result


def _times(p: cablers.Params) -> np.ndarray:
    return np.linspace(0.0, p.duration_s, round(p.duration_s / design.DEFAULT_OUTPUT_STEP_S) + 1)


# --------------------------------------------------------------------------------------------
# sweep
# --------------------------------------------------------------------------------------------


def test_sweep_shape_coords_attrs(local: design.SweepResult) -> None:
    assert local.dims == (K, C)
    assert local.shape == (4, 3)
    np.testing.assert_array_equal(local.coords[K], GRID[K])
    np.testing.assert_array_equal(local.coords[C], GRID[C])
    assert np.all(np.isfinite(local.values)) and np.all(local.values > 0)
    a = local.attrs
    assert (a["quantity"], a["component"], a["model"], a["units"]) == (
        "peak_std",
        "q",
        "moments",
        "-",
    )
    assert a["n_configurations"] == 12 and a["n_failed"] == 0
    assert json.loads(a["params"]) == SHORT.to_dict()
    assert local.name == "peak_std_q"
    point = local.argmin()
    i, j = np.unravel_index(np.argmin(local.values), local.shape)
    assert point == {K: GRID[K][i], C: GRID[C][j]}
    assert not local.values.flags.writeable


def test_sweep_matches_direct_solves() -> None:
    grid = {K: [120.0, 180.0], C: [40.0, 80.0]}
    t = _times(SHORT)
    for quantity in design.MOMENT_QUANTITIES:
        for component in ("q", "z_d", "u_M"):
            res = cablers.sweep(SHORT, grid, quantity, component, as_xarray=False)
            for (a, k), (b, c) in [((0, 120.0), (1, 80.0)), ((1, 180.0), (0, 40.0))]:
                sol = cablers.solve_moments(
                    SHORT.replace(tmd_stiffness_n_per_m=k, tmd_damping_n_s_per_m=c), t
                )
                i = sol.labels.index(component)
                expected = {
                    "peak_std": sol.std[:, i].max(),
                    "peak_abs_mean": np.abs(sol.mean[:, i]).max(),
                    "peak_mean_square": (sol.mean[:, i] ** 2 + sol.cov[:, i, i]).max(),
                }[quantity]
                assert res.values[a, b] == pytest.approx(expected, rel=1e-12), (quantity, component)
    assert res.attrs["units"] == "m^2"


def test_sweep_deterministic_and_explicit_times() -> None:
    t = np.linspace(0.0, 30.0, 301)
    res = cablers.sweep(
        SHORT,
        {"speed_m_per_s": [2.0, 2.5]},
        component="z_d",
        model="deterministic",
        t_eval_s=t,
        as_xarray=False,
    )
    assert res.attrs["quantity"] == "peak_abs" and res.attrs["units"] == "m"
    for i, v in enumerate([2.0, 2.5]):
        det = cablers.solve_deterministic(SHORT.replace(speed_m_per_s=v), t)
        assert res.values[i] == pytest.approx(np.abs(det.z_d).max(), rel=1e-12)
    sq = cablers.sweep(
        SHORT,
        {"speed_m_per_s": [2.5]},
        "peak_mean_square",
        "v0",
        model="deterministic",
        as_xarray=False,
    )
    assert sq.values[0] == pytest.approx(SHORT.sway_amplitude_m**2, rel=1e-3)


def test_sweep_xarray(local: design.SweepResult) -> None:
    xr = pytest.importorskip("xarray")
    da = cablers.sweep(SHORT, GRID, chunk_size=5)
    assert isinstance(da, xr.DataArray)
    assert da.dims == (K, C) and da.name == "peak_std_q"
    assert da.coords[K].attrs["units"] == "N/m" and da.coords[C].attrs["units"] == "N s/m"
    np.testing.assert_array_equal(da.values, local.values)  # chunking does not matter
    assert da.attrs["long_name"] == "max σ[q]"
    back = design.SweepResult.from_xarray(da)
    np.testing.assert_array_equal(back.values, local.values)
    assert back.argmin() == local.argmin()
    assert float(da.sel({K: 200.0, C: 30.0})) == local.values[-1, 0]


def test_sweep_in_fork_process_pool(local: design.SweepResult) -> None:
    # the default start method on Linux is fork; this process has used the batch API already
    with ProcessPoolExecutor(max_workers=2) as ex:
        res = cablers.sweep(SHORT, GRID, executor=ex, chunk_size=5, as_xarray=False)
    np.testing.assert_array_equal(res.values, local.values)


def test_sweep_on_dask_local_cluster(local: design.SweepResult) -> None:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        res = cablers.sweep(
            SHORT, GRID, executor=client.get_executor(), chunk_size=2, as_xarray=False
        )
        pids = set(client.run(lambda: __import__("os").getpid()).values())
    assert len(pids) == 2
    np.testing.assert_array_equal(res.values, local.values)  # identical, not just close
    assert res.dims == local.dims
    for d in res.dims:
        np.testing.assert_array_equal(res.coords[d], local.coords[d])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"grid": {"tmd_stifness_n_per_m": [1.0]}}, "tmd_stifness_n_per_m.*did you mean"),
        ({"grid": {K: [100.0], "bogus": [1.0]}}, "`bogus`"),
        ({"grid": {}}, "non-empty"),
        ({"grid": {K: [[1.0, 2.0]]}}, "1-D"),
        ({"grid": {K: []}}, "1-D"),
        ({"grid": {K: [1.0, math.nan]}}, "finite"),
        ({"grid": {"rope_count": [4, 5.5]}}, "integers"),
        ({"grid": {"duration_s": [30.0, 200.0]}}, r"grid point duration_s = 200"),
        ({"grid": {K: [-1.0]}}, "tmd_stiffness_n_per_m"),
        ({"grid": {"noise_intensity_m2_per_s3": [1e-9]}}, "noise_intensity"),
        ({"grid": {K: [100.0]}, "quantity": "peak_var"}, "quantity"),
        ({"grid": {K: [100.0]}, "component": "qq"}, "component"),
        ({"grid": {K: [100.0]}, "model": "deterministic", "quantity": "peak_std"}, "deterministic"),
        ({"grid": {K: [100.0]}, "model": "exact"}, "model"),
        ({"grid": {K: [100.0]}, "on_failure": "skip"}, "on_failure"),
        ({"grid": {K: [100.0]}, "chunk_size": 0}, "chunk_size"),
        ({"grid": {K: [100.0]}, "t_eval_s": [0.0, 40.0]}, "t_eval_s"),
    ],
)
def test_sweep_bad_arguments(kwargs: dict[str, Any], match: str) -> None:
    kwargs = dict(kwargs)
    grid = kwargs.pop("grid")
    with pytest.raises(ValueError, match=match):
        cablers.sweep(SHORT, grid, **kwargs)


def test_sweep_other_fields_and_formulation() -> None:
    res = cablers.sweep(
        SHORT,
        {"formulation": ["paper", "frozen"], "filter_damping_ratio": [0.001, 0.05]},
        as_xarray=False,
    )
    assert res.coords["formulation"].tolist() == ["paper", "frozen"]
    assert res.values[1, 0] > 3 * res.values[0, 0]  # the consistent model responds more
    ints = cablers.sweep(SHORT, {"rope_count": [5, 6]}, as_xarray=False)
    assert ints.coords["rope_count"].dtype == np.int64


def test_sweep_over_mode_count() -> None:
    # the labels depend on N (q1, q2, ... for N > 1); "q" is the first modal coordinate
    t = _times(SHORT)
    for component in ("q", "z_d"):
        res = cablers.sweep(SHORT, {"mode_count": [1, 2]}, component=component, as_xarray=False)
        for k, n in enumerate((1, 2)):
            sol = cablers.solve_moments(SHORT.replace(mode_count=n), t)
            i = sol.labels.index(component if component != "q" or n == 1 else "q1")
            assert res.values[k] == pytest.approx(sol.std[:, i].max(), rel=1e-12)
    two = SHORT.replace(mode_count=2)
    q2 = cablers.sweep(two, {K: [150.0]}, component="q2", as_xarray=False)
    assert q2.values[0] > 0
    with pytest.raises(ValueError, match="mode_count = 2"):
        cablers.sweep(SHORT, {"mode_count": [2]}, component="q3", model="deterministic")
    with pytest.raises(ValueError, match="q2"):
        cablers.sweep(SHORT, {K: [150.0]}, component="q2")


def test_sweep_failures(monkeypatch: pytest.MonkeyPatch) -> None:
    bad = 150.0
    solved: list[float] = []

    def fake_batch(items: list[cablers.Params], *args: Any, **kwargs: Any) -> Any:
        solved.extend(p.tmd_stiffness_n_per_m for p in items)
        sols = real_batch(items, *args, **kwargs)
        failed = tuple(
            (i, "lost PSD", 12.5) for i, p in enumerate(items) if p.tmd_stiffness_n_per_m == bad
        )
        if failed:
            raise cablers.IntegrationError(
                f"configuration {failed[0][0]}: lost PSD",
                partial=sols,
                time_s=12.5,
                failures=failed,
            )
        return sols

    real_batch = execution.solve_moments_batch  # type: ignore[attr-defined]
    monkeypatch.setattr(execution, "solve_moments_batch", fake_batch)
    grid = {K: [100.0, 150.0, 200.0], C: [60.0]}
    res = cablers.sweep(SHORT, grid, on_failure="nan", chunk_size=2, as_xarray=False)
    assert np.isnan(res.values[1, 0]) and np.all(np.isfinite(res.values[[0, 2], 0]))
    assert res.attrs["n_failed"] == 1
    assert sorted(solved) == [100.0, 150.0, 200.0]  # each configuration solved once
    with pytest.raises(cablers.IntegrationError, match="tmd_stiffness_n_per_m = 150") as info:
        cablers.sweep(SHORT, grid, as_xarray=False)
    assert info.value.time_s == 12.5
    assert info.value.failures == ((1, "lost PSD", 12.5),)


def test_progress_bar(capsys: pytest.CaptureFixture[str]) -> None:
    cablers.sweep(SHORT, {K: [100.0, 150.0]}, chunk_size=1, progress=True, as_xarray=False)
    assert "cablers sweep" in capsys.readouterr().err
    cablers.sweep(SHORT, {K: [100.0, 150.0]}, chunk_size=1, as_xarray=False)
    assert capsys.readouterr().err == ""  # not a terminal


def test_sweep_figures(local: design.SweepResult) -> None:
    fig = design.sweep_figure(
        local, markers={"printed": {K: 150.2, C: 61.04}, "far": {K: 1e4, C: 1}}
    )
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_xlabel() == f"{K} [N/m]" and ax.get_ylabel() == f"{C} [N s/m]"
    labels = ax.get_legend_handles_labels()[1]
    assert labels[0].startswith("grid minimum") and "printed" in labels and "far" not in labels
    assert len(fig.axes) == 2  # the colour bar
    line = design.sweep_figure(cablers.sweep(SHORT, {K: [100.0, 150.0]}, as_xarray=False))
    assert len(line.axes[0].get_lines()) == 1
    with pytest.raises(ValueError, match="1-D and 2-D"):
        design.sweep_figure(
            cablers.sweep(SHORT, {K: [100.0], C: [60.0], "speed_m_per_s": [2.5]}, as_xarray=False)
        )


# --------------------------------------------------------------------------------------------
# optimize_tmd
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def consistent_optimum() -> cablers.TmdOptimum:
    # the consistent model: the TMD damps the cable and the optimum is an interior point
    p = cablers.Params.paper(formulation="frozen")
    return cablers.optimize_tmd(p, starts=[(80.0, 150.0), (300.0, 20.0), (150.2, 61.04)])


def test_optimum_same_from_every_start(consistent_optimum: cablers.TmdOptimum) -> None:
    res = consistent_optimum
    assert len(res.runs) == 3 and all(r.success for r in res.runs)
    assert res.at_bounds == ()
    for r in res.runs:
        assert r.optimum[K] == pytest.approx(res.optimum[K], rel=0.01)
        assert r.optimum[C] == pytest.approx(res.optimum[C], rel=0.02)
        assert r.objective == pytest.approx(res.objective, rel=1e-4)
        assert r.objective <= r.start_objective
    assert res.objective == min(r.objective for r in res.runs)


def test_optimum_beats_classic_tuning(consistent_optimum: cablers.TmdOptimum) -> None:
    res = consistent_optimum
    p = cablers.Params.paper(formulation="frozen")
    tuning = cablers.tune_tmd(p, 161.0)
    assert res.classic_tuning == tuning
    assert res.classic_params.tmd_mass_kg == tuning.mass_kg
    assert res.objective <= res.classic_objective
    assert res.improvement_percent > 0
    assert res.improvement_percent == pytest.approx(
        100 * (res.classic_objective - res.objective) / res.classic_objective
    )
    t = _times(p)
    direct = cablers.solve_moments(res.classic_params, t).std[:, 0].max()
    assert res.classic_objective == pytest.approx(direct, rel=1e-12)
    printed = cablers.solve_moments(p, t).std[:, 0].max()  # p has the printed TMD
    assert res.printed_objective == pytest.approx(printed, rel=1e-12) == res.given_objective
    at_opt = cablers.solve_moments(res.params, t).std[:, 0].max()
    assert res.objective == pytest.approx(at_opt, rel=1e-12)
    assert res.params.tmd_mass_kg == p.tmd_mass_kg  # not optimised
    assert (res.stiffness_n_per_m, res.damping_n_s_per_m) == (res.optimum[K], res.optimum[C])


def test_optimum_history(consistent_optimum: cablers.TmdOptimum) -> None:
    res = consistent_optimum
    n = res.history_objective.size
    assert res.history_x.shape == (n, 2) and res.history_run.shape == (n,)
    assert res.n_evaluations == n + 3  # + classic, printed, given
    assert set(res.history_run.tolist()) == {-1, 0, 1, 2}
    assert np.sum(res.history_run == -1) == 3  # the three starts, screened in one batch
    assert res.history_objective.min() == res.objective
    for lo_hi, col in zip(res.bounds.values(), res.history_x.T, strict=True):
        assert np.all(col >= lo_hi[0] * (1 - 1e-12)) and np.all(col <= lo_hi[1] * (1 + 1e-12))
    summary = res.to_dict()
    json.dumps(summary)
    assert summary["optimum"]["objective"] == res.objective
    fig = design.convergence_figure(res)
    assert isinstance(fig, Figure) and len(fig.axes) == 2


def test_optimum_paper_formulation_lies_on_the_bound() -> None:
    # in the printed model the sway reaches the cable through the TMD: a softer TMD is better
    p = cablers.Params.paper(initial_length_m=100.0, duration_s=40.0)
    res = cablers.optimize_tmd(p, bounds={"k_d": (50.0, 400.0), "c_d": (10.0, 200.0)}, n_starts=1)
    assert res.optimum[K] == pytest.approx(50.0, rel=1e-3)
    assert "tmd_stiffness_n_per_m (lower)" in res.at_bounds
    assert res.objective < res.classic_objective


def test_optimize_mass_under_budget() -> None:
    p = cablers.Params.paper(formulation="frozen", initial_length_m=100.0, duration_s=40.0)
    res = cablers.optimize_tmd(
        p,
        optimize_mass=True,
        mass_budget_kg=450.0,
        n_starts=1,
        max_evaluations=60,
        method="L-BFGS-B",
    )
    assert res.variables == (K, C, "tmd_mass_kg")
    assert res.bounds["tmd_mass_kg"] == pytest.approx((45.0, 450.0))
    assert res.mass_kg <= 450.0 * (1 + 1e-12)
    assert res.objective <= res.classic_objective
    assert res.history_x.shape[1] == 3


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mass_budget_kg": 400.0}, "optimize_mass"),
        ({"optimize_mass": True}, "mass_budget_kg"),
        ({"bounds": {"k_d": (10.0, 5.0)}}, "low < high"),
        ({"bounds": {"speed_m_per_s": (1.0, 2.0)}}, "speed_m_per_s"),
        ({"bounds": {"m_d": (100.0, 200.0)}}, "optimize_mass"),
        ({"starts": [(1e5, 60.0)]}, "outside the bounds"),
        ({"starts": [(100.0,)]}, "2 values"),
        ({"method": "BFGS"}, "method"),
        ({"objective": ("peak_abs", "q")}, "quantity"),
        ({"objective": ("peak_std", "zd")}, "component"),
        (
            {"optimize_mass": True, "mass_budget_kg": 300.0, "bounds": {"m_d": (100.0, 400.0)}},
            "exceeds",
        ),
    ],
)
def test_optimize_bad_arguments(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        cablers.optimize_tmd(SHORT, **kwargs)


# --------------------------------------------------------------------------------------------
# the CLI
# --------------------------------------------------------------------------------------------

STUDY = """\
[params]
initial_length_m = 100.0
duration_s = 30.0
formulation = "paper"
mode_count = 1

[sweep]
grid = { tmd_stiffness_n_per_m = [100, 200, 4], tmd_damping_n_s_per_m = { values = [30, 60, 90] } }
quantity = "peak_std"
component = "q"

[optimize]
objective = ["peak_std", "q"]
bounds = { tmd_stiffness_n_per_m = [50, 400], tmd_damping_n_s_per_m = [10, 200] }
n_starts = 1
max_evaluations = 30
"""


def test_cli_sweep(
    tmp_path: Path, local: design.SweepResult, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "study.toml"
    path.write_text(STUDY, encoding="utf-8")
    assert main(["sweep", str(path)]) == 0
    out = tmp_path / "study"
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST_NAME,
        "sweep.csv",
        "sweep.json",
        "sweep.png",
    ]
    assert "peak_std(q) over 4 x 3 = 12 configurations" in capsys.readouterr().out
    s = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    assert s["kind"] == "sweep" and s["dims"] == [K, C] and s["shape"] == [4, 3]
    assert s["minimum"]["value"] == float(local.values.min())
    with (out / "sweep.csv").open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == [K, C, "peak_std_q"] and len(rows) == 13
    np.testing.assert_array_equal(
        np.array([float(r[2]) for r in rows[1:]]).reshape(4, 3), local.values
    )
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_sweep_1d_log_grid(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        "[params]\nduration_s = 30.0\ninitial_length_m = 100.0\n[sweep]\n"
        "grid = { filter_damping_ratio = { start = 0.001, stop = 0.05, count = 3, log = true } }\n"
        'quantity = "peak_mean_square"\ncomponent = "z_d"\n',
        encoding="utf-8",
    )
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    s = json.loads((tmp_path / "o" / "sweep.json").read_text(encoding="utf-8"))
    assert s["coords"]["filter_damping_ratio"] == pytest.approx([0.001, math.sqrt(5e-5), 0.05])
    assert s["units"] == "m^2" and "sweep.png" in s["files"]


def test_cli_optimize(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "study.toml"
    path.write_text(STUDY, encoding="utf-8")
    out = tmp_path / "opt"
    assert main(["optimize", str(path), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        MANIFEST_NAME,
        "optimize.json",
        "optimize.png",
        "optimize_history.csv",
    ]
    text = capsys.readouterr().out
    assert "classic tuning" in text and "improvement" in text
    s = json.loads((out / "optimize.json").read_text(encoding="utf-8"))
    assert s["kind"] == "optimize"
    assert s["optimum"]["objective"] <= s["classic_tuning"]["objective"]
    assert s["bounds"][K] == [50.0, 400.0]
    with (out / "optimize_history.csv").open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["evaluation", "run", K, C, "peak_std_q"]
    assert len(rows) - 1 == s["n_evaluations"] - 3


BAD_STUDIES = {
    "unknown grid field": ("[sweep]\ngrid = { tmd_stifness = [1, 2, 3] }\n", 2, "tmd_stifness"),
    "bad count": ("[sweep]\n\ngrid = { tmd_stiffness_n_per_m = [1, 2, 2.5] }\n", 3, "count"),
    "bad triple": ("[sweep]\ngrid = { tmd_stiffness_n_per_m = [1, 2] }\n", 2, "start, stop"),
    "unknown key": ("[sweep]\ngrid = { speed_m_per_s = [1, 2, 2] }\nquantit = 'x'\n", 3, "quantit"),
    "bad quantity": (
        "[sweep]\ngrid = { speed_m_per_s = [1, 2, 2] }\nquantity = 'x'\n",
        3,
        "quantity",
    ),
    "bad point": ("[sweep]\ngrid = { duration_s = [30, 300, 2] }\n", 2, "duration_s = 300"),
    "no sweep": ("[params]\nduration_s = 30.0\n", None, "[sweep]"),
    "bad params": (
        "[params]\ncar_mass = 1.0\n[sweep]\ngrid = { speed_m_per_s = [1, 2, 2] }\n",
        2,
        "car_mass",
    ),
    "unknown table": ("[run]\nmoments = true\n", 1, "[run]"),
    "malformed": ("[sweep]\ngrid = {\n", 2, "malformed"),
    "array of tables": ("[[sweep.grid]]\ntmd_mass_kg = [1, 2, 2]\n", 1, "grid"),
    "huge count": ("[sweep]\ngrid = { tmd_mass_kg = [1, 2, 1000000000] }\n", 2, "MAX_SWEEP"),
    "tiny step": (
        "[sweep]\ngrid = { tmd_mass_kg = [1, 2, 2] }\noutput_step_s = 1e-7\n",
        3,
        "output_step_s",
    ),
    "threads": ("[sweep]\ngrid = { tmd_mass_kg = [1, 2, 2] }\nthreads = 1000\n", 3, "threads"),
    "rtol": ("[sweep]\ngrid = { tmd_mass_kg = [1, 2, 2] }\n\nrtol = 1.5\n", 4, "rtol"),
}


@pytest.mark.parametrize("case", list(BAD_STUDIES))
def test_cli_sweep_errors(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text, line, key = BAD_STUDIES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert err.startswith(f"cablers: error: {where}"), err
    assert key in err
    assert not out.exists()


BAD_OPTIMIZE = {
    "unknown key": ("[optimize]\nmethd = 'Powell'\n", 2, "methd"),
    "bad method": ("[optimize]\n\nmethod = 'BFGS'\n", 3, "method"),
    "bad bound": ("[optimize]\nbounds = { k_d = [10, 5] }\n", 2, "low < high"),
    "bad budget": ("[optimize]\nmass_budget_kg = 100.0\n", 2, "optimize_mass"),
    "bad objective": ("[optimize]\nobjective = ['peak_std', 'w']\n", 2, "component"),
}


@pytest.mark.parametrize("case", list(BAD_OPTIMIZE))
def test_cli_optimize_errors(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text, line, key = BAD_OPTIMIZE[case]
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["optimize", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"cablers: error: {path}:{line}: "), err
    assert key in err
    assert not (tmp_path / "out").exists()


def test_cli_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", str(tmp_path / "nope.toml")]) == 2
    assert main(["optimize", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "nope.toml" in err
