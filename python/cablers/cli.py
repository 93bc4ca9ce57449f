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
import os
import sys
from collections.abc import Sequence
from typing import TextIO

from cablers.errors import IntegrationError
from cablers.limits import MAX_PATHS, fmt, short
from cablers.report import commands, exceedance
from cablers.report.terminal import format_summary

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
    _file_and_out(r, "run file")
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

    e = sub.add_parser(
        "exceedance",
        help="first-passage probabilities and design levels of a run file's [exceedance] table",
        description="Crossing rates, first-passage probabilities and design levels of the "
        "responses of the [exceedance] table of a TOML run file (docs/model §13), optionally "
        "checked by Monte Carlo; writes exceedance.csv, exceedance.json, exceedance.png and "
        "exceedance.md.",
    )
    _file_and_out(e, "run file")
    e.add_argument(
        "--mc-paths",
        type=int,
        default=None,
        metavar="N",
        help="Monte Carlo paths (overrides monte_carlo_paths of the table)",
    )
    e.add_argument("--quiet", action="store_true", help="no summary")
    _force(e)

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
        _file_and_out(s, "study file")
        s.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
        _force(s)
    return parser


def _file_and_out(p: argparse.ArgumentParser, what: str) -> None:
    """The input file ``what`` (a run or study file) and ``--out``, by default its name."""
    p.add_argument("config", metavar="CONFIG.toml", help=f"the {what}")
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help=f"output directory (default: the {what}'s name without .toml)",
    )


def _force(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a folder that holds files cablers did not write (those with the name "
        "of an output file are replaced; the run file never is)",
    )


def _error(message: str, stream: TextIO) -> None:
    print(f"{_PROG}: error: {' '.join(message.split())}", file=stream)


def _dispatch(args: argparse.Namespace) -> int:
    command = args.command
    if command == "params":
        return commands.run_params()
    if command in ("sweep", "optimize"):
        return commands.run_study(
            command, args.config, args.out, quiet=args.quiet, force=args.force
        )
    if command == "convergence":
        return commands.run_convergence(
            args.config, args.out, max_modes=args.max_modes, quiet=args.quiet, force=args.force
        )
    if command == "parking":
        return commands.run_parking(
            args.config,
            args.out,
            length_from=args.length_from,
            length_to=args.length_to,
            n=args.n,
            quiet=args.quiet,
            force=args.force,
        )
    if command == "exceedance":
        return exceedance.command(
            args.config, args.out, mc_paths=args.mc_paths, quiet=args.quiet, force=args.force
        )
    if command == "paper":
        return commands.run_paper_command(
            args.out, svg=args.svg, quiet=args.quiet, mc_paths=args.mc_paths, force=args.force
        )
    return commands.run_run(args.config, args.out, svg=args.svg, quiet=args.quiet, force=args.force)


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
