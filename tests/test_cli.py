"""The `cablers` command, the run files, the figures and the files of `cablers paper`.

Run from outside the repository: ``cd /tmp && python -m pytest /work/main/tests/test_cli.py -q``.
The paper run uses 200 Monte Carlo paths to keep the file under a minute.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure

import cablers
from cablers import config, paper, plot
from cablers.cli import format_summary, main
from cablers.output import MANIFEST_NAME
from cablers.params import MODEL_FIELDS

MC_PATHS = 200
ZETAS = ("0.05", "0.01", "0.005", "0.001")
T = np.linspace(0.0, 80.0, 1601)

EXPECTED_FILES = {
    "fig2.png",
    "fig3.png",
    "fig4.png",
    "modal.png",
    "mc.png",
    "fig2.csv",
    "fig3.csv",
    "fig4.csv",
    "modal.csv",
    "mc.csv",
    "summary.json",
    "report.md",
    "params.toml",
}


def _zcols(names: list[str]) -> list[str]:
    return [f"{n}_zf{z}" for z in ZETAS for n in names]


EXPECTED_HEADERS = {
    "fig2.csv": [
        "t_s",
        "L_m",
        "v0_m",
        "q",
        "z_d_m",
        "u_M_m",
        *_zcols(["mean_q", "mean_z_d_m", "mean_u_M_m"]),
    ],
    "fig3.csv": ["t_s", *_zcols(["q_diff_pct", "z_d_diff_pct", "u_M_diff_pct"])],
    "fig4.csv": ["t_s", *_zcols(["var_q", "var_z_d_m2", "var_v0_m2"])],
    "modal.csv": [
        "L_m",
        "lambda_per_m",
        "omega_rad_per_s",
        "omega_tilde_rad_per_s",
        "modal_mass_kg",
        "modal_stiffness_n_per_m",
        "K_rr_n_per_m",
        "kappa_per_m",
        "U_L",
        "W_L",
        "b0",
        "b1",
        "b2",
        "e0",
        "e1",
        "e2",
        "modal_damping_n_s_per_m",
    ],
    "mc.csv": [
        "t_s",
        "mean_q_el",
        "mean_q_mc",
        "stderr_q_mc",
        "mean_z_d_m_el",
        "mean_z_d_m_mc",
        "stderr_z_d_m_mc",
        "mean_u_M_m_el",
        "mean_u_M_m_mc",
        "stderr_u_M_m_mc",
        "var_q_el",
        "var_q_mc",
        "var_z_d_m2_el",
        "var_z_d_m2_mc",
        "var_v0_m2_el",
        "var_v0_m2_mc",
    ],
}
EXPECTED_ROWS = {"fig2.csv": 1601, "fig3.csv": 1601, "fig4.csv": 1601, "mc.csv": 161}

SUMMARY_KEYS = {
    "cablers_version",
    "kind",
    "source",
    "params",
    "run",
    "grid",
    "sway_omega_rad_per_s",
    "length_range_m",
    "resonance_lengths_m",
    "resonance_times_s",
    "modal_table",
    "tmd_tuning",
    "filter_damping_ratios",
    "extremes",
    "deterministic_stats",
    "fig3_max_percent",
    "fig4_max",
    "monte_carlo",
    "formulations",
    "timings_s",
    "files",
}


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as fh:
        header = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, data


# --------------------------------------------------------------------------------------------
# fixtures: one paper run through main(), one in-memory run for the Figure objects
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper") / "out"
    status = main(["paper", "--quiet", "--out", str(out), "--mc-paths", str(MC_PATHS)])
    assert status == 0
    return out


@pytest.fixture(scope="module")
def summary(paper_dir: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((paper_dir / "summary.json").read_text(encoding="utf-8"))
    return data


@pytest.fixture(scope="module")
def figures() -> dict[str, Figure]:
    options = dataclasses.replace(config.PAPER_RUN, mc_paths=MC_PATHS)
    res = paper.compute(cablers.Params.paper(), options, paper=True)
    return paper.build_figures(res)


# --------------------------------------------------------------------------------------------
# cablers paper: files, CSV, summary
# --------------------------------------------------------------------------------------------


def test_paper_writes_every_file(paper_dir: Path, summary: dict[str, Any]) -> None:
    found = {p.name for p in paper_dir.iterdir()}
    assert found == EXPECTED_FILES | {MANIFEST_NAME}
    assert set(summary["files"]) == EXPECTED_FILES
    for name in EXPECTED_FILES:
        assert (paper_dir / name).stat().st_size > 0, name
    manifest = json.loads((paper_dir / MANIFEST_NAME).read_text(encoding="utf-8"))
    assert set(manifest["files"]) == EXPECTED_FILES
    assert {e["command"] for e in manifest["files"].values()} == {"paper"}
    for name in found:
        if name.endswith(".png"):
            assert (paper_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_csv_headers_and_columns(paper_dir: Path) -> None:
    for name, expected in EXPECTED_HEADERS.items():
        header, data = _read_csv(paper_dir / name)
        assert header == expected, name
        assert data.shape[1] == len(expected), name
        if name in EXPECTED_ROWS:
            assert data.shape[0] == EXPECTED_ROWS[name], name
    _, fig2 = _read_csv(paper_dir / "fig2.csv")
    np.testing.assert_allclose(fig2[:, 0], T, atol=1e-12)
    np.testing.assert_allclose(fig2[:, 1], 58.66 + 2.5 * T, rtol=1e-9)
    np.testing.assert_allclose(fig2[:, 2], 0.1 * np.sin(2 * np.pi * 0.105 * T), atol=1e-10)
    _, fig3 = _read_csv(paper_dir / "fig3.csv")
    assert np.isnan(fig3[0, 1:]).all()  # no scale yet at t = 0
    assert np.all(fig3[1:, 1:] >= 0.0)
    _, fig4 = _read_csv(paper_dir / "fig4.csv")
    assert np.all(fig4[:, 1:] >= -1e-15)
    _, mc = _read_csv(paper_dir / "mc.csv")
    np.testing.assert_allclose(mc[:, 0], np.arange(161) * 0.5, atol=1e-12)
    _, modal = _read_csv(paper_dir / "modal.csv")
    np.testing.assert_allclose(modal[[0, -1], 0], [58.66, 258.66], rtol=1e-12)


def test_csv_agrees_with_summary(paper_dir: Path, summary: dict[str, Any]) -> None:
    header, fig2 = _read_csv(paper_dir / "fig2.csv")
    for key, col in (("q", "q"), ("z_d", "z_d_m"), ("u_M", "u_M_m")):
        x = fig2[:, header.index(col)]
        ext = summary["extremes"][key]
        assert x.min() == pytest.approx(ext["min"], rel=1e-8)
        assert x.max() == pytest.approx(ext["max"], rel=1e-8)
        assert T[np.argmin(x)] == pytest.approx(ext["t_min_s"])
    header, fig4 = _read_csv(paper_dir / "fig4.csv")
    for z in ZETAS:
        v = fig4[:, header.index(f"var_q_zf{z}")]
        assert v.max() == pytest.approx(summary["fig4_max"][z]["q"]["value"], rel=1e-8)


def test_summary_keys_and_numbers(summary: dict[str, Any]) -> None:
    assert set(summary) == SUMMARY_KEYS
    # docs/model §10.5: against the PDE's peaks, "frozen" is 15–30 % high and "consistent" (4
    # modes) within 1e-3 at the paper's run (EA = 0, ζ_r = 0).
    fc = summary["formulations"]
    for key in ("v_bar_M_m", "z_d_m"):
        assert abs(fc["peaks"]["consistent"][key] / fc["pde"][key] - 1) < 1e-3
        assert 1.15 < fc["peaks"]["frozen"][key] / fc["pde"][key] < 1.30
    assert summary["kind"] == "paper"
    assert summary["params"] == cablers.Params.paper().to_dict()
    assert summary["grid"] == {"t_start_s": 0.0, "t_end_s": 80.0, "n": 1601, "step_s": 0.05}
    # paper Fig. 2: q within ±0.06, z_d within ±0.21 m, u_M in about [-3.6e-3, 0.4e-3] m
    ext = summary["extremes"]
    assert 0.055 < -ext["q"]["min"] < 0.062 and 0.055 < ext["q"]["max"] < 0.062
    assert 0.19 < -ext["z_d"]["min"] < 0.22
    assert -3.7e-3 < ext["u_M"]["min"] < -3.5e-3 and 0.3e-3 < ext["u_M"]["max"] < 0.45e-3
    # Fig. 3 maxima over t >= 1 s (docs/model §7: about 1.4, 1.1, 4.7 % and 44, 39, 90 %)
    f3 = summary["fig3_max_percent"]
    assert f3["from_t_s"] == plot.FIG3_START_S
    assert set(f3["by_zeta"]) == set(ZETAS)
    for zeta, ref in paper.REFERENCE_FIG3.items():
        for key, value in ref.items():
            assert f3["by_zeta"][f"{zeta:g}"][key]["value"] == pytest.approx(value, rel=0.1)
    for key in ("q", "z_d", "u_M"):  # the difference shrinks with ζ_f
        vals = [f3["by_zeta"][z][key]["value"] for z in ZETAS]
        assert vals == sorted(vals, reverse=True)
    # Fig. 4 maxima: the order of magnitude of the paper's panels
    f4 = summary["fig4_max"]
    assert set(f4) == set(ZETAS)
    for z in ZETAS:
        assert 2e-6 < f4[z]["q"]["value"] < 1e-5
        assert 5e-5 < f4[z]["z_d"]["value"] < 2e-4
        assert 2e-4 < f4[z]["v0"]["value"] < 4e-4
    # modal table against docs/model §3; resonance; TMD tuning (docs/model §5.4)
    rows = summary["modal_table"]
    assert [r["length_m"] for r in rows] == [58.66, 161.0]
    assert all(r["reference_max_relative_difference"] < 1e-8 for r in rows)
    assert summary["resonance_lengths_m"]["omega_tilde"] == pytest.approx(166.87, abs=0.01)
    assert summary["resonance_lengths_m"]["omega"] == pytest.approx(149.20, abs=0.01)
    tun = summary["tmd_tuning"]
    assert tun["length_m"] == 161.0 and tun["compared_with"] == "printed"
    assert tun["params"] == paper.PRINTED_TMD
    w = tun["omega_tilde"]
    assert (w["mass_kg"], w["stiffness_n_per_m"], w["damping_n_s_per_m"]) == pytest.approx(
        (387.03, 154.16, 62.17), abs=0.01
    )
    assert w["relative_difference_percent"]["stiffness_n_per_m"] == pytest.approx(2.64, abs=0.01)
    w = tun["omega"]
    assert (w["stiffness_n_per_m"], w["damping_n_s_per_m"]) == pytest.approx(
        (149.65, 61.26), abs=0.01
    )
    # the Monte Carlo check
    mc = summary["monte_carlo"]
    assert mc["n_paths"] == MC_PATHS and mc["seed"] == 20200101
    assert mc["filter_damping_ratio"] == 0.001 and mc["n_times"] == 161
    for key in ("q", "z_d", "u_M"):
        assert 0.0 < mc["mean"][key]["max_abs_diff_over_stderr"] < 5.0
    for key in ("q", "z_d", "v0"):
        assert abs(mc["variance_at_peak"][key]["relative_difference"]) < 0.35
    # run times of every stage
    assert set(summary["timings_s"]) == {
        "deterministic",
        *(f"moments ζ_f={z}" for z in ZETAS),
        "Monte Carlo",
        "modal data",
        "figures",
        "files",
        "total",
    }
    assert summary["timings_s"]["total"] < 60.0


def test_report_and_table(paper_dir: Path, summary: dict[str, Any]) -> None:
    report = (paper_dir / "report.md").read_text(encoding="utf-8")
    for text in (
        "## Modal data",
        "## TMD tuning",
        "Fig. 2",
        "Fig. 3",
        "Fig. 4",
        "Monte Carlo",
        "## Run times",
        "t ≥ 1 s",
        "![Fig. 2](fig2.png)",
    ):
        assert text in report
    table = format_summary(summary, paper_dir)
    assert "Fig. 3 max [%]" in table and "Monte Carlo" in table and "382.85" in table
    assert all(f"ζ_f={z}" in table for z in ZETAS)


def test_svg_option(tmp_path: Path) -> None:
    out = tmp_path / "svg"
    options = dataclasses.replace(
        config.PAPER_RUN, moments=False, monte_carlo=False, svg=True, output_step_s=0.5
    )
    s = paper.run(cablers.Params.paper(), options, out, quiet=True)
    assert {"fig2.svg", "modal.svg", "fig2.png"} <= set(s["files"])
    assert (out / "fig2.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
    assert "fig3.png" not in s["files"] and "fig4_max" not in s


# --------------------------------------------------------------------------------------------
# the Figure objects
# --------------------------------------------------------------------------------------------


def _curves(ax: Any) -> list[Any]:
    return [line for line in ax.get_lines() if not line.get_label().startswith("_")]


def _styles_distinct(lines: list[Any]) -> bool:
    styles = {(str(line.get_color()), str(line.get_linestyle())) for line in lines}
    return len(styles) == len(lines)


def test_figure_set(figures: dict[str, Figure]) -> None:
    assert set(figures) == {"fig2", "fig3", "fig4", "modal", "mc"}
    assert all(isinstance(f, Figure) for f in figures.values())


def test_fig2_axes_labels_lines(figures: dict[str, Figure]) -> None:
    fig = figures["fig2"]
    assert len(fig.axes) == 3
    for ax, sym in zip(fig.axes, ("q_r", "z_d", "u_M"), strict=True):
        assert sym in ax.get_ylabel()
        lines = _curves(ax)
        assert len(lines) == 5  # deterministic + 4 expected values
        assert lines[0].get_label() == "deterministic"
        assert _styles_distinct(lines)
        assert ax.get_xlim() == (0.0, 80.0)
    assert "[m]" in fig.axes[1].get_ylabel() and "[m]" in fig.axes[2].get_ylabel()
    assert "time" in fig.axes[2].get_xlabel() and "[s]" in fig.axes[2].get_xlabel()
    assert [
        t.startswith(p)
        for t, p in zip(
            (a.get_title(loc="left") for a in fig.axes), ("(a)", "(b)", "(c)"), strict=True
        )
    ] == [True] * 3
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[0] == "deterministic"
    assert [s.split("= ")[-1] for s in legend[1:]] == list(ZETAS)


def test_fig3_axes_labels_lines(figures: dict[str, Figure]) -> None:
    fig = figures["fig3"]
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert "[%]" in ax.get_ylabel()
        lines = _curves(ax)
        assert len(lines) == 4
        assert _styles_distinct(lines)
        assert min(line.get_xdata()[0] for line in lines) >= plot.FIG3_START_S
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == [plot.zeta_label(float(z)) for z in ZETAS]
    assert all(r"\zeta_f" in s for s in legend)


def test_fig4_axes_labels_lines(figures: dict[str, Figure]) -> None:
    fig = figures["fig4"]
    assert len(fig.axes) == 3
    for ax, sym in zip(fig.axes, ("q_r", "z_d", "v_0"), strict=True):
        assert "Var" in ax.get_ylabel() and sym in ax.get_ylabel()
        assert len(_curves(ax)) == 4
        assert ax.get_ylim()[0] == 0.0
    assert "m$^2$" in fig.axes[1].get_ylabel() and "m$^2$" in fig.axes[2].get_ylabel()


def test_modal_and_mc_figures(figures: dict[str, Figure]) -> None:
    fig = figures["modal"]
    assert len(fig.axes) == 2
    assert "lambda" in fig.axes[0].get_ylabel() and "[1/m]" in fig.axes[0].get_ylabel()
    assert "[rad/s]" in fig.axes[1].get_ylabel() and "[m]" in fig.axes[1].get_xlabel()
    labels = [line.get_label() for line in _curves(fig.axes[1])]
    assert any("tilde" in s for s in labels) and any("Omega_0" in s for s in labels)
    fig = figures["mc"]
    assert len(fig.axes) == 6
    assert all(len(_curves(ax)) == 2 for ax in fig.axes)


def test_fig3_needs_the_same_grid() -> None:
    p = cablers.Params.paper()
    det = cablers.solve_deterministic(p, T)
    mom = cablers.solve_moments(p, T[::2])
    with pytest.raises(ValueError, match="same t_eval_s"):
        plot.fig3(det, {0.001: mom})


# --------------------------------------------------------------------------------------------
# run files
# --------------------------------------------------------------------------------------------


def test_params_subprocess_round_trip() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "cablers", "params"],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    text = proc.stdout
    cfg = config.loads(text)
    assert cfg.params == cablers.Params()
    assert cfg.run == config.PAPER_RUN
    lines = text.splitlines()
    for f in dataclasses.fields(cablers.Params):
        if f.name in MODEL_FIELDS:  # tables of their own ([travel], ...), absent by default
            assert f"[{f.name}]" not in lines
            continue
        k = next(i for i, line in enumerate(lines) if line.startswith(f"{f.name} = "))
        assert lines[k - 1].startswith("# "), f.name  # one comment line per field


def test_params_toml_round_trip_non_default() -> None:
    p = cablers.Params.paper(
        car_mass_kg=5000.0,
        speed_m_per_s=-1.5,
        initial_length_m=200.0,
        rope_count=4,
        formulation="frozen",
        noise_intensity_m2_per_s3=1.25e-3,
        duration_s=60.0,
    )
    run = config.RunOptions(filter_damping_ratios=(0.02,), monte_carlo=True, mc_threads=1)
    cfg = config.loads(config.params_toml(p, run))
    assert cfg.params == p and cfg.run == run
    empty = config.loads("")
    # A run file without `formulation` gets the physical model (the default Params()).
    assert empty.params == cablers.Params() and empty.run == config.RunOptions()


def test_run_reproduces_paper(tmp_path: Path, paper_dir: Path, summary: dict[str, Any]) -> None:
    text = config.params_toml(cablers.Params.paper()).replace(
        "monte_carlo = false", "monte_carlo = true"
    )
    text = text.replace("mc_paths = 2000", f"mc_paths = {MC_PATHS}")
    path = tmp_path / "p.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "run"
    assert main(["run", str(path), "--quiet", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["kind"] == "run" and s["source"] == str(path)
    for key in (
        "params",
        "run",
        "grid",
        "extremes",
        "fig3_max_percent",
        "fig4_max",
        "monte_carlo",
        "resonance_lengths_m",
        "files",
    ):
        assert s[key] == summary[key], key
    for name in ("fig2.csv", "fig3.csv", "fig4.csv", "mc.csv", "modal.csv", "params.toml"):
        assert (out / name).read_bytes() == (paper_dir / name).read_bytes(), name
    # the written params.toml runs again
    cfg = config.load(out / "params.toml")
    assert cfg.params == cablers.Params.paper() and cfg.run.mc_paths == MC_PATHS


def test_run_default_out_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    Path("mine.toml").write_text(
        "[params]\nduration_s = 20.0\n[run]\nmoments = false\noutput_step_s = 0.5\n",
        encoding="utf-8",
    )
    assert main(["run", "mine.toml", "--quiet"]) == 0
    assert (tmp_path / "mine" / "fig2.png").exists()
    assert not (tmp_path / "mine" / "fig4.png").exists()


BAD_FILES = {
    "malformed": ("[params]\ncar_mass_kg = 6768.0\nspeed_m_per_s = = 2\n", 3, "malformed TOML"),
    "unknown key": ("[params]\n\ncar_mass = 6768.0\n", 3, "car_mass"),
    "wrong type": ('[params]\nmode = 1\ncar_mass_kg = "heavy"\n', 3, "car_mass_kg"),
    "wrong int type": ("[params]\nrope_count = 6.0\n", 2, "rope_count"),
    "out of range": ("# comment\n[params]\ntmd_mass_kg = -1.0\n", 3, "tmd_mass_kg"),
    "bad formulation": ('[params]\nformulation = "exact"\n', 2, "formulation"),
    "unknown table": ("[parameters]\ncar_mass_kg = 1.0\n", 1, "parameters"),
    "run unknown key": ("[run]\nmoment = true\n", 2, "moment"),
    "run wrong type": ("[run]\nmc_paths = 2.5\n", 2, "mc_paths"),
    "run out of range": (
        "[run]\n\nfilter_damping_ratios = [0.01, -0.5]\n",
        3,
        "filter_damping_ratios",
    ),
    "eq. 14": ("[params]\nnoise_intensity_m2_per_s3 = 1e-9\n", 2, "noise_intensity_m2_per_s3"),
    "length rule": ("[params]\nmode = 1\nduration_s = 200.0\n", 3, "duration_s"),
    "array of tables": ("[[params]]\ncar_mass_kg = 1.0\n", 1, "params"),
    "huge float": ("[params]\ncar_mass_kg = 1" + "0" * 400 + "\n", 2, "car_mass_kg"),
    "huge count": ("[params]\n\nrope_count = " + "9" * 25 + "\n", 3, "rope_count"),
    "mc paths": ("[run]\nmc_paths = " + "9" * 25 + "\n", 2, "mc_paths"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_run_files(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text, line, key = BAD_FILES[case]
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err
    assert err.endswith("\n") and err.count("\n") == 1, err  # one line
    assert err.startswith(f"cablers: error: {path}:{line}: "), err
    assert key in err
    assert not out.exists()  # nothing written
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_config_error_attributes() -> None:
    with pytest.raises(config.ConfigError) as info:
        config.loads("[params]\ncar_mas_kg = 1.0\n", "x.toml")
    err = info.value
    assert (err.path, err.line, err.key) == ("x.toml", 2, "params.car_mas_kg")
    assert "did you mean `car_mass_kg`" in str(err)


def test_missing_file_and_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope.toml" in err
    assert main(["paper", "--mc-paths", "1", "--out", str(tmp_path / "o")]) == 2
    assert main(["frobnicate"]) == 2
    assert main([]) == 2
    capsys.readouterr()
    assert not (tmp_path / "o").exists()
    assert main(["--version"]) == 0
    assert cablers.__version__ in capsys.readouterr().out


def test_params_command_in_process(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params"]) == 0
    assert config.loads(capsys.readouterr().out).params == cablers.Params()
