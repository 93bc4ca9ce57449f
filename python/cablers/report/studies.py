"""The runners of ``cablers sweep`` and ``cablers optimize``: a study file's computation and
its files (CSV, JSON summary, figure), written all at once into an output folder."""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cablers.api import tune_tmd
from cablers.design.grids import grid_points
from cablers.design.measures import TMD_FIELDS
from cablers.design.optimize import optimize_tmd
from cablers.design.study import OptimizeStudy, SweepStudy
from cablers.design.sweep import SweepResult, sweep
from cablers.figures.design import convergence_figure, sweep_figure
from cablers.output import OutputDir
from cablers.params import Params

__all__ = ["run_optimize_study", "run_sweep_study"]


def _write(
    out_dir: str | Path | OutputDir,
    command: str,
    study_path: str,
    files: Callable[[OutputDir], dict[str, Any]],
) -> dict[str, Any]:
    """``files(out)`` into the output folder, committed only when it returns."""
    if isinstance(out_dir, OutputDir):
        out = out_dir
    else:
        protect = [study_path] if Path(study_path).exists() else []
        out = OutputDir(out_dir, command, protect=protect)
    with out:
        summary = files(out)
        out.commit()
    return summary


def _tmd_markers(res: SweepResult, params: Params) -> dict[str, dict[str, float]]:
    """The params' own TMD (and the classic tuning) on a k_d × c_d sweep."""
    markers: dict[str, dict[str, float]] = {}
    if set(res.dims) <= set(TMD_FIELDS):
        markers["TMD of [params]"] = {d: float(getattr(params, d)) for d in res.dims}
        try:
            t = tune_tmd(params, 161.0)
        except ValueError:
            return markers
        values = {
            "tmd_stiffness_n_per_m": t.stiffness_n_per_m,
            "tmd_damping_n_s_per_m": t.damping_n_s_per_m,
            "tmd_mass_kg": t.mass_kg,
        }
        markers["classic tuning (161 m)"] = {d: values[d] for d in res.dims}
    return markers


def run_sweep_study(study: SweepStudy, out_dir: str | Path | OutputDir) -> dict[str, Any]:
    """``cablers sweep``: run the sweep, write ``sweep.csv``, ``sweep.png`` (1-D and 2-D sweeps)
    and ``sweep.json`` (the summary) into ``out_dir``; return the summary.

    ``out_dir`` is a folder (checked before the sweep starts, see
    :class:`cablers.output.OutputDir`; a folder holding files cablers did not write is refused)
    or an ``OutputDir``.
    Nothing is written if the sweep fails or is interrupted."""
    return _write(out_dir, "sweep", study.path, lambda out: _sweep_files(study, out))


def _sweep_files(study: SweepStudy, out: OutputDir) -> dict[str, Any]:
    res = sweep(
        study.params,
        study.grid,
        study.quantity,
        study.component,
        options=study.options,
        as_xarray=False,
    )
    fig = None
    if len(res.dims) <= 2 and "formulation" not in res.dims:
        fig = sweep_figure(res, markers=_tmd_markers(res, study.params))
    files = ["sweep.csv", "sweep.json"]
    with out.open("sweep.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*res.dims, res.name])
        for point, value in zip(
            grid_points(res.dims, res.coords), res.values.reshape(-1), strict=True
        ):
            w.writerow([*point.values(), repr(float(value))])
    if fig is not None:
        out.savefig(fig, "sweep.png", dpi=150)
        files.append("sweep.png")
    finite = bool(np.any(np.isfinite(res.values)))
    summary: dict[str, Any] = {
        "kind": "sweep",
        "source": study.path,
        "params": study.params.to_dict(),
        "quantity": res.attrs["quantity"],
        "component": res.attrs["component"],
        "model": res.attrs["model"],
        "units": res.attrs["units"],
        "dims": list(res.dims),
        "coords": {d: res.coords[d].tolist() for d in res.dims},
        "shape": list(res.shape),
        "n_configurations": res.attrs["n_configurations"],
        "n_failed": res.attrs["n_failed"],
        "minimum": (
            {"value": float(np.nanmin(res.values)), "at": res.argmin()} if finite else None
        ),
        "maximum": (
            {"value": float(np.nanmax(res.values)), "at": res.argmax()} if finite else None
        ),
        "elapsed_s": res.attrs["elapsed_s"],
        "files": sorted(files),
    }
    out.write_json("sweep.json", summary)
    return summary


def run_optimize_study(study: OptimizeStudy, out_dir: str | Path | OutputDir) -> dict[str, Any]:
    """``cablers optimize``: run :func:`optimize_tmd`, write ``optimize.json`` (the summary),
    ``optimize_history.csv`` and ``optimize.png`` (the convergence plot) into ``out_dir``, as
    :func:`run_sweep_study` does; return the summary."""
    return _write(out_dir, "optimize", study.path, lambda out: _optimize_files(study, out))


def _optimize_files(study: OptimizeStudy, out: OutputDir) -> dict[str, Any]:
    arguments = {f.name: getattr(study, f.name) for f in dataclasses.fields(study)}
    del arguments["path"]  # every other field is an argument of optimize_tmd
    res = optimize_tmd(**arguments)
    fig = convergence_figure(res)
    with out.open("optimize_history.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["evaluation", "run", *res.variables, f"{res.quantity}_{res.component}"])
        for k, (run, x, f) in enumerate(
            zip(res.history_run, res.history_x, res.history_objective, strict=True), start=1
        ):
            w.writerow([k, int(run), *(repr(float(v)) for v in x), repr(float(f))])
    out.savefig(fig, "optimize.png", dpi=150)
    summary = {"kind": "optimize", "source": study.path, **res.to_dict()}
    summary["files"] = sorted(["optimize.json", "optimize_history.csv", "optimize.png"])
    out.write_json("optimize.json", summary)
    return summary
