"""The runs of the ``cablers`` commands and what they write (internal; the command line is
:mod:`cablers.cli`).

- ``compute``: the computations of ``cablers paper`` / ``cablers run``;
- ``summary``: the numbers of a run (extremes, maxima, the Monte Carlo comparison, tuning);
- ``writers``: the CSV tables, the figures and ``summary.json``;
- ``markdown``: ``report.md``;
- ``paper``: the runners of ``cablers paper`` and ``cablers run`` (also :mod:`cablers.paper`);
- ``studies``: the runners of ``cablers sweep`` and ``cablers optimize``;
- ``commands``: the runners of ``cablers convergence`` and ``cablers parking``;
- ``terminal``: the plain-text tables the commands print.
"""
