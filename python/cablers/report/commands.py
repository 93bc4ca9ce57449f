"""The runners of the ``cablers`` commands: each checks its output folder before computing,
computes, writes all its files at once (:class:`~cablers.output.OutputDir`) and prints what the
command prints. :mod:`cablers.cli` only parses the arguments and calls these."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from cablers.config import load, params_toml
from cablers.output import OutputDir
from cablers.params import Params
from cablers.report.terminal import format_summary, ljust, study_lines

__all__ = [
    "default_out",
    "echo",
    "prepare_output",
    "run_convergence",
    "run_paper_command",
    "run_params",
    "run_parking",
    "run_run",
    "run_study",
]


def echo(text: str) -> None:
    """Print ``text`` (as ASCII with replacements on a terminal that cannot show ζ, ω̃, ²)."""
    try:
        print(text)
    except UnicodeEncodeError:  # a terminal that cannot show ζ, ω̃, ²
        print(text.encode("ascii", "replace").decode("ascii"))


def prepare_output(path: str | Path, command: str, *, force: bool, config: str | None) -> OutputDir:
    """The checked output folder of a command (before any computing); raises OutputError."""
    protect = [config] if config is not None else []
    return OutputDir(path, command, force=force, protect=protect, label="--out").prepare()


def default_out(config: str) -> Path:
    """The output folder of a run or study file: its name without ``.toml``."""
    out = Path(config).with_suffix("")
    return Path(f"{config}.out") if out == Path(config) else out


def _params(config: str | None) -> Params:
    return Params() if config is None else load(config).params


def run_params() -> int:
    """``cablers params``: the defaults as a commented run file on stdout."""
    sys.stdout.write(params_toml())
    return 0


def run_paper_command(out_dir: str, *, svg: bool, quiet: bool, mc_paths: int, force: bool) -> int:
    """``cablers paper``."""
    from cablers import paper

    with prepare_output(out_dir, "paper", force=force, config=None) as out:
        summary = paper.run_paper(out, svg=svg, quiet=quiet, mc_paths=mc_paths)
    if not quiet:
        echo(format_summary(summary, out.target))
    return 0


def run_run(config: str, out_dir: str | None, *, svg: bool, quiet: bool, force: bool) -> int:
    """``cablers run CONFIG.toml``."""
    from cablers import paper

    cfg = load(config)
    target = Path(out_dir) if out_dir is not None else default_out(config)
    with prepare_output(target, "run", force=force, config=config) as out:
        options = dataclasses.replace(cfg.run, svg=cfg.run.svg or svg)
        summary = paper.run(
            cfg.params, options, out, quiet=quiet, source=cfg.path, exceedance=cfg.exceedance
        )
    if not quiet:
        echo(format_summary(summary, target))
    return 0


def run_convergence(
    config: str | None, out_dir: str, *, max_modes: int, quiet: bool, force: bool
) -> int:
    """``cablers convergence``: convergence.csv and convergence.png."""
    from cablers.convergence import convergence

    params = _params(config)
    with prepare_output(out_dir, "convergence", force=force, config=config) as out:
        result = convergence(params, max_modes)
        out.write_text("convergence.csv", result.to_csv())
        out.savefig(result.figure(), "convergence.png", dpi=110)
        out.commit()
    if not quiet:
        echo(f"cablers convergence: N = 1 … {max_modes}, files in {out_dir}\n")
        echo(result.table())
    return 0


def run_parking(
    config: str | None,
    out_dir: str,
    *,
    length_from: float | None,
    length_to: float | None,
    n: int,
    quiet: bool,
    force: bool,
) -> int:
    """``cablers parking``: parking.csv and parking.png."""
    from cablers.parking import parking_map

    params = _params(config)
    (lo, _), (hi, _) = params.travel_profile.extremes(0.0, params.duration_s)
    start = lo if length_from is None else length_from
    stop = hi if length_to is None else length_to
    if not (math.isfinite(start) and math.isfinite(stop) and 0.0 < start < stop):
        raise ValueError(
            f"--from {start:g} --to {stop:g}: the lengths must be finite with 0 < from < to"
        )
    with prepare_output(out_dir, "parking", force=force, config=config) as out:
        result = parking_map(params, np.linspace(start, stop, n))
        out.write_text("parking.csv", result.to_csv())
        out.savefig(result.plot(), "parking.png", dpi=110)
        out.commit()
    if not quiet:
        lines = [
            f"cablers parking: {n} lengths from {start:g} to {stop:g} m, files in {out_dir}",
            f"  sway σ[v0] = {result.v0_std_m:.4g} m (stationary)",
        ]
        for name, attr in (
            ("σ[v̄_M]", "v_bar_M_std_m"),
            ("σ[z_d]", "z_d_std_m"),
            ("σ[z_d − v_M]", "tmd_stroke_std_m"),
        ):
            values: Any = getattr(result, attr)
            i, j = int(np.argmin(values)), int(np.argmax(values))
            lines.append(
                f"  {ljust(name, 14)} min {values[i]:.4g} m at L = {result.length_m[i]:.2f} m, "
                f"max {values[j]:.4g} m at L = {result.length_m[j]:.2f} m"
            )
        lines.append(
            f"  best length {result.best_length_m:.2f} m, worst {result.worst_length_m:.2f} m "
            "(by σ[v̄_M])"
        )
        echo("\n".join(lines))
    return 0


def run_study(kind: str, config: str, out_dir: str | None, *, quiet: bool, force: bool) -> int:
    """``cablers sweep`` / ``cablers optimize``."""
    from cablers import design

    study = design.load_study(config, "sweep" if kind == "sweep" else "optimize")
    target = Path(out_dir) if out_dir is not None else default_out(config)
    with prepare_output(target, kind, force=force, config=config) as out:
        if isinstance(study, design.SweepStudy):
            options = dataclasses.replace(study.options, progress=False if quiet else None)
            summary = design.run_sweep_study(dataclasses.replace(study, options=options), out)
        else:
            summary = design.run_optimize_study(study, out)
    if not quiet:
        echo("\n".join(study_lines(summary, target)))
    return 0
