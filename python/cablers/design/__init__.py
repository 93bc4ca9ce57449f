"""Design studies: parameter sweeps and TMD optimisation under the stochastic sway.

- :func:`sweep` evaluates a peak response measure (the largest standard deviation, mean absolute
  value or mean square of a state component over the run) on the Cartesian product of values of
  any :class:`~cablers.Params` fields. The configurations are solved in chunks through the batch
  API (:func:`~cablers.solve_moments_batch`, parallel in Rust); an ``executor=`` (any
  :class:`concurrent.futures.Executor`, e.g. a ``ProcessPoolExecutor`` or a Dask
  ``client.get_executor()``) runs the chunks elsewhere. The result is an xarray ``DataArray``
  (or a :class:`SweepResult` with NumPy arrays).
- :func:`optimize_tmd` chooses k_d, c_d (and optionally m_d under a mass budget) that minimise such
  a measure, with SciPy's optimisers in log coordinates and several starts, and compares the
  optimum with the classic tuning of docs/model §5.4 (:func:`~cablers.tune_tmd`) and with the
  paper's printed TMD.
- :func:`sweep_figure` and :func:`convergence_figure` draw the results (matplotlib ``Figure``
  objects, no ``pyplot``; also in :mod:`cablers.plot`); :func:`load_study`,
  :func:`run_sweep_study` and :func:`run_optimize_study` are the ``cablers sweep`` /
  ``cablers optimize`` commands.

The package's modules: ``measures`` (the peak measures), ``execution`` (chunked execution through
the batch API), ``grids`` (grid fields and points), ``sweep``, ``optimize`` (and ``optimum``, its
results) and ``study`` (study files); the figures are in :mod:`cablers.figures.design` and the
runners of the commands in :mod:`cablers.report.studies`.

A note on the printed model (``formulation="paper"``): there the sway reaches the cable almost
only through the TMD's base term (docs/model §4), so a weaker TMD excites the cable less and the
optimum of k_d, c_d lies on the lower bounds. :attr:`TmdOptimum.at_bounds` reports this. With
``formulation="frozen"`` or ``"consistent"`` the optimum is an interior point near the classic
tuning.
"""

from cablers.design.measures import (
    DEFAULT_OUTPUT_STEP_S,
    DETERMINISTIC_QUANTITIES,
    MOMENT_QUANTITIES,
)
from cablers.design.optimize import optimize_tmd
from cablers.design.optimum import OptimizerRun, TmdOptimum
from cablers.design.study import OptimizeStudy, SweepStudy, load_study
from cablers.design.sweep import SweepOptions, SweepResult, sweep
from cablers.figures.design import convergence_figure, sweep_figure
from cablers.report.studies import run_optimize_study, run_sweep_study

__all__ = [
    "DEFAULT_OUTPUT_STEP_S",
    "DETERMINISTIC_QUANTITIES",
    "MOMENT_QUANTITIES",
    "OptimizeStudy",
    "OptimizerRun",
    "SweepOptions",
    "SweepResult",
    "SweepStudy",
    "TmdOptimum",
    "convergence_figure",
    "load_study",
    "optimize_tmd",
    "run_optimize_study",
    "run_sweep_study",
    "sweep",
    "sweep_figure",
]
