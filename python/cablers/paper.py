"""Reproduce the paper (and run a user's cable the same way): :func:`run_paper` is
``cablers paper``, :func:`run` is ``cablers run``.

This module is :mod:`cablers.report.paper` under its historical name: ``import cablers.paper``
gives that very module (so ``cablers.paper.compute`` is the function :func:`run` calls, and
patching it patches the run). The computation, the summary, the files and the Markdown report
are in :mod:`cablers.report`.
"""

import sys

from cablers.report import paper as _paper
from cablers.report.paper import (
    PRINTED_TMD,
    REFERENCE_FIG3,
    REFERENCE_MODAL,
    RunResults,
    build_figures,
    compute,
    mc_grid,
    output_grid,
    report_markdown,
    run,
    run_paper,
    summarize,
    write,
)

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

sys.modules[__name__] = _paper
