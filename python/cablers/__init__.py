"""cablers: stochastic dynamics of moving hoist cables with a tuned mass damper.

A Rust core (mode shapes, equations of motion, Dormand–Prince RK45 stepper, equivalent
linearization, Monte Carlo) behind a typed Python API. SI units throughout. The model is that of
Weber, Kaczmarczyk & Iwankiewicz, Meccanica (2020); see ``docs/model.md``.
"""

from cablers import _core
from cablers.api import (
    DEFAULT_MOMENT_ATOL,
    DEFAULT_MOMENT_RTOL,
    PSD_TOLERANCE,
    deterministic_rhs,
    diffusion,
    drift,
    eigenvalue,
    filter_alpha,
    linearize,
    modal_matrices,
    modal_properties,
    moment_rhs,
    monte_carlo,
    resonance_length,
    solve_deterministic,
    solve_deterministic_batch,
    solve_moments,
    solve_moments_batch,
    stationary_v0_variance,
    tune_tmd,
)
from cablers.convergence import ConvergenceResult, convergence
from cablers.design import OptimizerRun, SweepResult, TmdOptimum, optimize_tmd, sweep
from cablers.errors import IntegrationError
from cablers.exceedance import (
    CrossingCounts,
    ExceedanceResult,
    LinearResponse,
    eigenvalue_derivative,
    exceedance,
    linear_response,
    responses,
    upcrossing_rate,
)
from cablers.params import Params
from cablers.results import (
    STATE_LABELS,
    DeterministicSolution,
    ModalMatrices,
    ModalProperties,
    MomentSolution,
    MonteCarloResult,
    SolverStats,
    TmdTuning,
    state_labels,
)

__version__: str = _core.__version__

__all__ = [
    "DEFAULT_MOMENT_ATOL",
    "DEFAULT_MOMENT_RTOL",
    "PSD_TOLERANCE",
    "STATE_LABELS",
    "ConvergenceResult",
    "CrossingCounts",
    "DeterministicSolution",
    "ExceedanceResult",
    "IntegrationError",
    "LinearResponse",
    "ModalMatrices",
    "ModalProperties",
    "MomentSolution",
    "MonteCarloResult",
    "OptimizerRun",
    "Params",
    "SolverStats",
    "SweepResult",
    "TmdOptimum",
    "TmdTuning",
    "__version__",
    "convergence",
    "deterministic_rhs",
    "diffusion",
    "drift",
    "eigenvalue",
    "eigenvalue_derivative",
    "exceedance",
    "filter_alpha",
    "linear_response",
    "linearize",
    "modal_matrices",
    "modal_properties",
    "moment_rhs",
    "monte_carlo",
    "optimize_tmd",
    "resonance_length",
    "responses",
    "solve_deterministic",
    "solve_deterministic_batch",
    "solve_moments",
    "solve_moments_batch",
    "state_labels",
    "stationary_v0_variance",
    "sweep",
    "tune_tmd",
    "upcrossing_rate",
]
