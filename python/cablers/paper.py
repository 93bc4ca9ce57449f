"""Reproduce the paper (and run a user's cable the same way): :func:`run_paper` is
``cablers paper``, :func:`run` is ``cablers run``.

This module is :mod:`cablers.report.paper` under its historical name: ``import cablers.paper``
gives that very module (so ``cablers.paper.compute`` is the function :func:`run` calls, and
patching it patches the run). The computation, the summary, the files and the Markdown report
are in :mod:`cablers.report`.
"""

import sys

from cablers.report import paper as _paper
from cablers.report.paper import *
from cablers.report.paper import __all__  # noqa: F401

sys.modules[__name__] = _paper
