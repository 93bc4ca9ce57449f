"""Reproduce the paper (and run a user's cable the same way): solves, figures, CSV, JSON, report.

:func:`run_paper` is ``cablers paper``: the default :class:`~cablers.Params`, the deterministic
response, the moment solutions for ζ_f ∈ {0.05, 0.01, 0.005, 0.001}, a Monte Carlo check at
ζ_f = 0.001, the modal data along the run and the TMD tuning against the printed values.
:func:`run` does the same for any parameters and :class:`~cablers.config.RunOptions`
(``cablers run``). Both check the output folder first, compute everything, write the files into
a temporary folder beside it and move them into place only when everything succeeded
(:class:`cablers.output.OutputDir`): a failure or Ctrl-C leaves the folder as it was.

Files written to the output directory (those that the run's options make relevant):

- ``fig2.png``, ``fig3.png``, ``fig4.png``, ``modal.png``, ``mc.png`` (and ``.svg``);
- ``fig2.csv`` … ``mc.csv``: the data behind every figure, header row with units;
- ``summary.json``: every number of the report; ``report.md``: the short report;
- ``params.toml``: the run file that reproduces the run (``cablers run params.toml``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from cablers.config import PAPER_RUN, RunOptions
from cablers.output import OutputDir
from cablers.params import Params
from cablers.report import exceedance as exceedance_table
from cablers.report.compute import (
    PRINTED_TMD,
    REFERENCE_FIG3,
    REFERENCE_MODAL,
    Progress,
    RunResults,
    compute,
    mc_grid,
    n_stages,
    output_grid,
    progress_enabled,
    timed,
)
from cablers.report.markdown import report_markdown
from cablers.report.summary import summarize
from cablers.report.writers import build_figures, write

__all__ = [
    "PRINTED_TMD",
    "REFERENCE_FIG3",
    "REFERENCE_MODAL",
    "RunResults",
    "build_figures",
    "compute",
    "mc_grid",
    "output_grid",
    "report_markdown",
    "run",
    "run_paper",
    "summarize",
    "write",
]


def run(
    params: Params,
    options: RunOptions,
    out_dir: str | Path | OutputDir,
    *,
    quiet: bool = False,
    paper: bool = False,
    source: str | None = None,
    on_figures: Callable[[dict[str, Figure]], None] | None = None,
    force: bool = False,
    exceedance: Any = None,
) -> dict[str, Any]:
    """Compute, plot and write one run; returns the summary (also ``summary.json``).

    The output folder is checked before anything is computed (:class:`cablers.output.
    OutputDir`: a folder holding files cablers did not write is refused unless ``force``; the
    run file ``source`` is never replaced). Nothing is written if a solve fails or Ctrl-C
    interrupts. ``on_figures`` (if given) receives the Figure objects before they are saved
    (tests inspect them).
    """
    if isinstance(out_dir, OutputDir):
        out = out_dir
    else:
        protect = [source] if source is not None and Path(source).exists() else []
        out = OutputDir(out_dir, "paper" if paper else "run", force=force, protect=protect)
    t_start = time.perf_counter()
    with out:
        progress = Progress(n_stages(options, params), progress_enabled(quiet))
        try:
            res = compute(params, options, paper=paper, progress=progress)
            res.source = source
            with timed(res.timings_s, "figures", progress):
                figures = build_figures(res)
            if on_figures is not None:
                on_figures(figures)
            summary = summarize(res)
            with timed(res.timings_s, "files", progress):
                write(res, out, figures, summary, svg=options.svg)
            if exceedance is not None:  # the [exceedance] table (cablers.report.exceedance)
                t_ex = time.perf_counter()
                exceedance_table.add_to_run(params, exceedance, out, summary)
                res.timings_s["exceedance"] = time.perf_counter() - t_ex
            res.timings_s["total"] = time.perf_counter() - t_start
            summary["timings_s"] = dict(res.timings_s)
            # rewrite the two files that carry the run times, now complete
            out.write_text("report.md", report_markdown(summary, figures))
            out.write_json("summary.json", summary)
        finally:
            progress.close()
        out.commit()
    return summary


def run_paper(
    out_dir: str | Path | OutputDir,
    *,
    svg: bool = False,
    quiet: bool = False,
    mc_paths: int = 2000,
    on_figures: Callable[[dict[str, Figure]], None] | None = None,
    force: bool = False,
) -> dict[str, Any]:
    """``cablers paper``: reproduce Fig. 2–4 of the paper and its numbers into ``out_dir``.

    Default :class:`~cablers.Params`; deterministic solve and moment solutions for
    ζ_f ∈ {0.05, 0.01, 0.005, 0.001} on ``np.linspace(0, 80, 1601)``; a Monte Carlo check
    (ζ_f = 0.001, ``mc_paths`` paths, seed 20200101, every 0.5 s); modal data at L₀ and 161 m;
    the TMD tuning at 161 m against the printed m_d, k_d, c_d; resonance lengths; extremes;
    Fig. 3 and Fig. 4 maxima; run times. Returns the summary dict (``summary.json``).
    """
    options = dataclasses.replace(PAPER_RUN, mc_paths=mc_paths, svg=svg)
    return run(
        Params.paper(),
        options,
        out_dir,
        quiet=quiet,
        paper=True,
        on_figures=on_figures,
        force=force,
    )
