"""The ``cablers`` command (also ``python -m cablers``).

Subcommands:

- ``cablers paper [--out DIR] [--svg] [--quiet] [--mc-paths N] [--force]``: reproduce the paper's
  figures and numbers with the default parameters (see :func:`cablers.paper.run_paper`);
- ``cablers run CONFIG.toml [--out DIR] [--svg] [--quiet] [--force]``: the same for a run file
  (see :mod:`cablers.config`);
- ``cablers params``: print the defaults as a commented run file that ``cablers run`` accepts;
- ``cablers convergence [CONFIG.toml] [--max-modes N] [--out DIR] [--force]``: extremes and peak
  variances against the number of Galerkin modes (convergence.csv, convergence.png).
- ``cablers parking [CONFIG.toml] [--from L] [--to L] [--n N] [--out DIR] [--force]``: the
  parking map, the stationary response of the parked car against its length (parking.csv,
  parking.png; see :func:`cablers.parking_map`);
- ``cablers sweep CONFIG.toml [--out DIR] [--quiet] [--force]``: a parameter sweep of a study
  file (sweep.png, sweep.csv, sweep.json; see :func:`cablers.design.load_study`);
- ``cablers optimize CONFIG.toml [--out DIR] [--quiet] [--force]``: the TMD optimisation of a
  study file (optimize.png, optimize_history.csv, optimize.json).

Every command that writes files checks its output folder before computing, writes into a
temporary folder beside it and moves the files into place only when everything succeeded
(:mod:`cablers.output`): a failure or Ctrl-C leaves the folder as it was. A folder holding files
cablers did not write is refused unless ``--force``; the run file is never replaced; links are
never written through.

Exit status: 0 on success; 1 if a solve failed; 2 for a usage, run-file, output-folder or
resource error (one line on stderr, nothing written): an out-of-range value, a folder that cannot
be used, a full disk, an out-of-memory error, a broken pipe; 130 if interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import unicodedata
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from cablers.config import load, params_toml
from cablers.errors import IntegrationError
from cablers.limits import MAX_PATHS, fmt, short
from cablers.output import OutputDir

__all__ = ["format_summary", "main"]

_PROG = "cablers"


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid int value: {short(text)}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be ≥ 1, got {fmt(n)}")
    return n


def _positive_paths(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid int value: {short(text)}") from None
    if not 2 <= n <= MAX_PATHS:
        raise argparse.ArgumentTypeError(
            f"must be ≥ 2 and ≤ {MAX_PATHS:.0e} (cablers.limits.MAX_PATHS), got {fmt(n)}"
        )
    return n


def _parser() -> argparse.ArgumentParser:
    from cablers import __version__

    parser = argparse.ArgumentParser(
        prog=_PROG,
        description="Stochastic dynamics of a moving hoist cable with a tuned mass damper "
        "(Weber, Kaczmarczyk & Iwankiewicz, Meccanica 2020).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "paper",
        help="reproduce the paper's Fig. 2-4 and numbers",
        description="Reproduce Fig. 2-4 of the paper with the default parameters: figures (PNG), "
        "CSV data, summary.json and report.md in the output directory.",
    )
    p.add_argument(
        "--out",
        default="cablers-paper",
        metavar="DIR",
        help="output directory (default: %(default)s)",
    )
    p.add_argument("--svg", action="store_true", help="also write the figures as SVG")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    _force(p)
    p.add_argument(
        "--mc-paths",
        type=_positive_paths,
        default=2000,
        metavar="N",
        help="Monte Carlo paths (default: %(default)s)",
    )

    r = sub.add_parser(
        "run",
        help="run a TOML run file (see `cablers params`)",
        description="Run the parameters and computations of a TOML run file; writes the same "
        "kind of files as `cablers paper`.",
    )
    r.add_argument("config", metavar="CONFIG.toml", help="the run file")
    r.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output directory (default: the run file's name without .toml)",
    )
    r.add_argument("--svg", action="store_true", help="also write the figures as SVG")
    r.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    _force(r)

    sub.add_parser(
        "params",
        help="print the default run file (TOML)",
        description="Print the default parameters and run options as a commented TOML run file.",
    )

    c = sub.add_parser(
        "convergence",
        help="extremes and peak variances against the number of modes N",
        description="Solve the deterministic and moment equations for N = 1 … max-modes Galerkin "
        "modes (default parameters, or those of a run file) and tabulate the extremes of q1, z_d, "
        "u_M and the car's lateral displacement, and their peak variances; writes "
        "convergence.csv and convergence.png.",
    )
    c.add_argument("config", nargs="?", default=None, metavar="CONFIG.toml", help="a run file")
    c.add_argument(
        "--max-modes", type=_positive_int, default=6, metavar="N", help="default: %(default)s"
    )
    c.add_argument(
        "--out", default="cablers-convergence", metavar="DIR", help="default: %(default)s"
    )
    c.add_argument("--quiet", action="store_true", help="no table")
    _force(c)

    k = sub.add_parser(
        "parking",
        help="the parking map: stationary response of the parked car against its length",
        description="The stationary standard deviations of the car's deflection, the TMD "
        "displacement and the TMD stroke with the car parked (V = 0, EA = 0) under the "
        "stationary sway filter, over a range of cable lengths (default parameters, or those of "
        "a run file); writes parking.csv and parking.png.",
    )
    k.add_argument("config", nargs="?", default=None, metavar="CONFIG.toml", help="a run file")
    k.add_argument(
        "--from",
        dest="length_from",
        type=float,
        default=None,
        metavar="L",
        help="shortest length [m] (default: the shortest of the run's travel)",
    )
    k.add_argument(
        "--to",
        dest="length_to",
        type=float,
        default=None,
        metavar="L",
        help="longest length [m] (default: the longest of the run's travel)",
    )
    k.add_argument(
        "--n",
        type=_positive_int,
        default=200,
        metavar="N",
        help="number of lengths (default: %(default)s)",
    )
    k.add_argument("--out", default="cablers-parking", metavar="DIR", help="default: %(default)s")
    k.add_argument("--quiet", action="store_true", help="no summary")
    _force(k)

    from cablers import exceedance_run

    exceedance_run.add_parser(sub, _force)

    for name, help_text, description in (
        (
            "sweep",
            "sweep a response measure over a grid of parameters (study file)",
            (
                "Evaluate a peak response measure on the grid of the [sweep] table of a TOML "
                "study file ([params] as in `cablers run`); writes sweep.csv, sweep.png (1-D and "
                "2-D grids) and sweep.json."
            ),
        ),
        (
            "optimize",
            "optimise the TMD under the stochastic sway (study file)",
            (
                "Choose k_d, c_d (optionally m_d) minimising a peak response, as set by the "
                "[optimize] table of a TOML study file ([params] as in `cablers run`), against "
                "the classic tuning; writes optimize.json, optimize_history.csv and "
                "optimize.png."
            ),
        ),
    ):
        s = sub.add_parser(name, help=help_text, description=description)
        s.add_argument("config", metavar="CONFIG.toml", help="the study file")
        s.add_argument(
            "--out",
            default=None,
            metavar="DIR",
            help="output directory (default: the study file's name without .toml)",
        )
        s.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
        _force(s)
    return parser


def _force(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a folder that holds files cablers did not write (those with the name "
        "of an output file are replaced; the run file never is)",
    )


def _error(message: str, stream: TextIO) -> None:
    print(f"{_PROG}: error: {' '.join(message.split())}", file=stream)


def _out_dir(path: str | Path, command: str, args: argparse.Namespace, config: Any) -> OutputDir:
    """The checked output folder of a command (before any computing); raises OutputError."""
    protect = [config] if config is not None else []
    return OutputDir(path, command, force=args.force, protect=protect, label="--out").prepare()


def _default_out(config: str) -> Path:
    """The output folder of a run or study file: its name without ``.toml``."""
    out = Path(config).with_suffix("")
    return Path(f"{config}.out") if out == Path(config) else out


# --------------------------------------------------------------------------------------------
# the terminal table
# --------------------------------------------------------------------------------------------


def _ljust(text: str, width: int) -> str:
    """``str.ljust`` by displayed width (combining marks, as in ω̃, take no column)."""
    shown = sum(not unicodedata.combining(c) for c in text)
    return text + " " * max(0, width - shown)


def _n(x: Any, digits: int = 4) -> str:
    if x is None:
        return "-"
    if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def format_summary(s: dict[str, Any], out_dir: str | Path) -> str:
    """A concise plain-text table of a run's summary (what ``cablers paper`` prints)."""
    lines: list[str] = []
    add = lines.append
    total = s["timings_s"].get("total")
    add(
        f"cablers {s['kind']}: {len(s.get('files', []))} files in {out_dir}"
        + (f" ({total:.1f} s)" if total is not None else "")
    )
    if s.get("modal_table"):
        add("")
        rows = s["modal_table"]
        add(
            f"{'modal data':<16}"
            + "".join(f"{'L = ' + _n(r['length_m']) + ' m':>15}" for r in rows)
        )
        for key, label in (
            ("lambda_per_m", "λ [1/m]"),
            ("omega_rad_per_s", "ω [rad/s]"),
            ("omega_tilde_rad_per_s", "ω̃ [rad/s]"),
            ("modal_mass_kg", "m_r [kg]"),
            ("modal_stiffness_n_per_m", "k_r [N/m]"),
            ("K_rr_n_per_m", "K_rr [N/m]"),
            ("U_L", "U(L)"),
        ):
            add(f"  {label:<14}" + "".join(f"{_n(r[key], 7):>15}" for r in rows))
    if "extremes" in s:
        add("")
        add(f"{'deterministic':<14}{'min':>12}{'at t [s]':>10}{'max':>12}{'at t [s]':>10}")
        for key, e in s["extremes"].items():
            name = key if e["unit"] == "–" else f"{key} [{e['unit']}]"
            add(
                f"  {name:<12}{_n(e['min'], 5):>12}{_n(e['t_min_s']):>10}"
                f"{_n(e['max'], 5):>12}{_n(e['t_max_s']):>10}"
            )
    if "fig3_max_percent" in s:
        f3 = s["fig3_max_percent"]
        zs = list(f3["by_zeta"])
        add("")
        add(
            f"{'Fig. 3 max [%]':<16}"
            + "".join(f"{'ζ_f=' + z:>11}" for z in zs)
            + f"   (t ≥ {f3['from_t_s']:g} s)"
        )
        for key in ("q", "z_d", "u_M"):
            add(
                f"  {key:<14}" + "".join(f"{_n(f3['by_zeta'][z][key]['value'], 3):>11}" for z in zs)
            )
    if "fig4_max" in s:
        f4 = s["fig4_max"]
        zs = list(f4)
        add("")
        add(f"{'Fig. 4 max':<16}" + "".join(f"{'ζ_f=' + z:>11}" for z in zs))
        for key, name in (("q", "Var[q]"), ("z_d", "Var[z_d] m²"), ("v0", "Var[v0] m²")):
            add(f"  {name:<14}" + "".join(f"{_n(f4[z][key]['value'], 3):>11}" for z in zs))
    if "monte_carlo" in s:
        m = s["monte_carlo"]
        add("")
        add(
            f"Monte Carlo (ζ_f = {m['filter_damping_ratio']:g}, {m['n_paths']} paths, "
            f"variance SE ±{100 * m['variance_relative_standard_error']:.1f} %)"
        )
        add(
            "  max |ΔE|/SE   "
            + "  ".join(f"{k} {_n(c['max_abs_diff_over_stderr'], 3)}" for k, c in m["mean"].items())
        )
        add(
            "  ΔVar at peak  "
            + "  ".join(
                f"{k} {100 * c['relative_difference']:+.1f} %"
                for k, c in m["variance_at_peak"].items()
                if c["relative_difference"] is not None
            )
        )
    tun = s.get("tmd_tuning", {})
    if tun.get("length_m") is not None and "omega_tilde" in tun:
        add("")
        ref = "printed" if tun["compared_with"] == "printed" else "params"
        cur = tun["params"]
        add(f"TMD tuning at L = {tun['length_m']:g} m   m_d [kg]  k_d [N/m]  c_d [N s/m]")
        add(
            f"  {ref:<28}{cur['mass_kg']:>9.2f}{cur['stiffness_n_per_m']:>11.2f}"
            f"{cur['damping_n_s_per_m']:>13.2f}"
        )
        for freq, name in (("omega_tilde", "tuned to ω̃"), ("omega", "tuned to ω")):
            d = tun[freq]
            add(
                f"  {_ljust(name, 28)}{d['mass_kg']:>9.2f}{d['stiffness_n_per_m']:>11.2f}"
                f"{d['damping_n_s_per_m']:>13.2f}"
            )
    rl, rt = s["resonance_lengths_m"], s["resonance_times_s"]
    add("")
    add(
        f"Resonance: ω̃ = Ω₀ at L = {_n(rl['omega_tilde'], 5)} m (t = {_n(rt['omega_tilde'])} s), "
        f"ω = Ω₀ at L = {_n(rl['omega'], 5)} m"
    )
    add(
        "Run times [s]: "
        + ", ".join(f"{k} {v:.2f}" for k, v in s["timings_s"].items() if k != "total")
    )
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------------------------


def _print(text: str) -> None:
    try:
        print(text)
    except UnicodeEncodeError:  # a terminal that cannot show ζ, ω̃, ²
        print(text.encode("ascii", "replace").decode("ascii"))


def _print_summary(summary: dict[str, Any], out: Path, quiet: bool) -> None:
    if not quiet:
        _print(format_summary(summary, out))


def _convergence(args: argparse.Namespace) -> int:
    from cablers.convergence import convergence
    from cablers.params import Params

    params = Params() if args.config is None else load(args.config).params
    with _out_dir(args.out, "convergence", args, args.config) as out:
        result = convergence(params, args.max_modes)
        out.write_text("convergence.csv", result.to_csv())
        out.savefig(result.figure(), "convergence.png", dpi=110)
        out.commit()
    if not args.quiet:
        _print(f"cablers convergence: N = 1 … {args.max_modes}, files in {args.out}\n")
        _print(result.table())
    return 0


def _parking(args: argparse.Namespace) -> int:
    import numpy as np

    from cablers.params import Params
    from cablers.parking import parking_map

    params = Params() if args.config is None else load(args.config).params
    (lo, _), (hi, _) = params.travel_profile.extremes(0.0, params.duration_s)
    start = lo if args.length_from is None else args.length_from
    stop = hi if args.length_to is None else args.length_to
    if not (math.isfinite(start) and math.isfinite(stop) and 0.0 < start < stop):
        raise ValueError(
            f"--from {start:g} --to {stop:g}: the lengths must be finite with 0 < from < to"
        )
    with _out_dir(args.out, "parking", args, args.config) as out:
        result = parking_map(params, np.linspace(start, stop, args.n))
        out.write_text("parking.csv", result.to_csv())
        out.savefig(result.plot(), "parking.png", dpi=110)
        out.commit()
    if not args.quiet:
        lines = [
            f"cablers parking: {args.n} lengths from {start:g} to {stop:g} m, files in {args.out}",
            f"  sway σ[v0] = {result.v0_std_m:.4g} m (stationary)",
        ]
        for name, attr in (
            ("σ[v̄_M]", "v_bar_M_std_m"),
            ("σ[z_d]", "z_d_std_m"),
            ("σ[z_d − v_M]", "tmd_stroke_std_m"),
        ):
            values = getattr(result, attr)
            i, j = int(np.argmin(values)), int(np.argmax(values))
            lines.append(
                f"  {_ljust(name, 14)} min {values[i]:.4g} m at L = {result.length_m[i]:.2f} m, "
                f"max {values[j]:.4g} m at L = {result.length_m[j]:.2f} m"
            )
        lines.append(
            f"  best length {result.best_length_m:.2f} m, worst {result.worst_length_m:.2f} m "
            "(by σ[v̄_M])"
        )
        _print("\n".join(lines))
    return 0


def _run(args: argparse.Namespace) -> int:
    from cablers import paper

    if args.command == "paper":
        with _out_dir(args.out, "paper", args, None) as out:
            summary = paper.run_paper(out, svg=args.svg, quiet=args.quiet, mc_paths=args.mc_paths)
        _print_summary(summary, out.target, args.quiet)
        return 0
    cfg = load(args.config)
    target = Path(args.out) if args.out is not None else _default_out(args.config)
    with _out_dir(target, "run", args, args.config) as out:
        options = dataclasses.replace(cfg.run, svg=cfg.run.svg or args.svg)
        summary = paper.run(
            cfg.params, options, out, quiet=args.quiet, source=cfg.path, exceedance=cfg.exceedance
        )
    _print_summary(summary, target, args.quiet)
    return 0


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == "params":
        sys.stdout.write(params_toml())
        return 0
    if args.command in ("sweep", "optimize"):
        return _study(args)
    if args.command == "convergence":
        return _convergence(args)
    if args.command == "parking":
        return _parking(args)
    if args.command == "exceedance":
        from cablers import exceedance_run

        return exceedance_run.command(args, _out_dir, _default_out, _print)
    return _run(args)


def _silence_stdout() -> None:
    """After a broken pipe: send what is left of stdout to /dev/null (no second error at exit)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``cablers`` command with ``argv`` (default ``sys.argv[1:]``); returns the exit
    status (see the module docstring). Every error is one line on stderr."""
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage errors (status 2) and --help/--version (status 0)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    try:
        status = _dispatch(args)
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        _silence_stdout()
        _error("the output stream was closed (broken pipe)", sys.stderr)
        return 2
    except KeyboardInterrupt:
        _error("interrupted; nothing was written", sys.stderr)
        return 130
    except IntegrationError as exc:
        at = "?" if exc.time_s is None else f"{exc.time_s:g}"
        _error(f"the solve failed at t = {at} s: {exc}", sys.stderr)
        return 1
    except (ValueError, TypeError, ImportError) as exc:  # ConfigError and OutputError included
        _error(str(exc), sys.stderr)
        return 2
    except MemoryError:
        _error("out of memory; nothing was written (ask for fewer outputs)", sys.stderr)
        return 2
    except RecursionError:
        _error("input nested too deeply; nothing was written", sys.stderr)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        _error(f"{where}{exc.strerror or exc}; nothing was written", sys.stderr)
        return 2


# --------------------------------------------------------------------------------------------
# design studies
# --------------------------------------------------------------------------------------------


def _study_lines(summary: dict[str, Any], out: Path) -> list[str]:
    lines = [f"cablers {summary['kind']}: {len(summary['files'])} files in {out}"]
    if summary["kind"] == "sweep":
        units = f" {summary['units']}" if summary["units"] not in ("", "-") else ""
        shape = " x ".join(str(n) for n in summary["shape"])
        lines.append(
            f"  {summary['quantity']}({summary['component']}) over {shape} = "
            f"{summary['n_configurations']} configurations in {summary['elapsed_s']:.1f} s"
        )
        for key in ("minimum", "maximum"):
            m = summary[key]
            if m is not None:
                at = ", ".join(f"{k} = {v:g}" for k, v in m["at"].items())
                lines.append(f"  {key} {_n(m['value'], 5)}{units} at {at}")
        if summary["n_failed"]:
            lines.append(f"  {summary['n_failed']} configurations failed (NaN)")
    else:
        o, c = summary["optimum"], summary["classic_tuning"]
        obj = summary["objective"]
        lines.append(
            f"  objective {obj['quantity']}({obj['component']}), {summary['method']}, "
            f"{summary['n_evaluations']} evaluations in {summary['elapsed_s']:.1f} s"
        )
        lines.append(
            f"  {'':<22}{'m_d [kg]':>10}{'k_d [N/m]':>11}{'c_d [N s/m]':>13}{'objective':>12}"
        )
        lines.append(
            f"  {'optimum':<22}{o['tmd_mass_kg']:>10.2f}{o['tmd_stiffness_n_per_m']:>11.2f}"
            f"{o['tmd_damping_n_s_per_m']:>13.2f}{_n(o['objective'], 5):>12}"
        )
        lines.append(
            f"  {'classic tuning':<22}{c['tmd_mass_kg']:>10.2f}{c['tmd_stiffness_n_per_m']:>11.2f}"
            f"{c['tmd_damping_n_s_per_m']:>13.2f}{_n(c['objective'], 5):>12}"
        )
        lines.append(f"  {'printed TMD':<22}{'':>34}{_n(summary['printed_objective'], 5):>12}")
        lines.append(
            f"  improvement {summary['improvement_percent']:+.2f} % vs the classic tuning, "
            f"{summary['improvement_vs_printed_percent']:+.2f} % vs the printed TMD"
        )
        if o["at_bounds"]:
            lines.append(f"  on the bounds: {', '.join(o['at_bounds'])}")
    return lines


def _study(args: argparse.Namespace) -> int:
    from cablers import design

    study = design.load_study(args.config, args.command)
    target = Path(args.out) if args.out is not None else _default_out(args.config)
    with _out_dir(target, args.command, args, args.config) as out:
        if isinstance(study, design.SweepStudy):
            study = dataclasses.replace(study, progress=False if args.quiet else None)
            summary = design.run_sweep_study(study, out)
        else:
            summary = design.run_optimize_study(study, out)
    if not args.quiet:
        _print("\n".join(_study_lines(summary, target)))
    return 0
