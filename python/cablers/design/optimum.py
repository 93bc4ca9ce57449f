"""The results of :func:`~cablers.optimize_tmd`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cablers.params import Params
from cablers.results import FloatArray, ReadOnlyArrays, TmdTuning

__all__ = ["OptimizerRun", "TmdOptimum"]


@dataclass(frozen=True)
class OptimizerRun:
    """One local optimisation of :func:`optimize_tmd`.

    Attributes
    ----------
    start, optimum : the variables (field → value) at the start and at the end.
    start_objective, objective : the objective there.
    n_evaluations : objective evaluations (solves) of this run.
    success, message : SciPy's verdict.
    """

    start: dict[str, float]
    optimum: dict[str, float]
    start_objective: float
    objective: float
    n_evaluations: int
    success: bool
    message: str


@dataclass(frozen=True)
class TmdOptimum(ReadOnlyArrays):
    """The result of :func:`optimize_tmd`. Objective values are in ``units``.

    Attributes
    ----------
    params : the optimum (``params`` of the call with the optimised TMD fields).
    variables : the optimised fields (k_d, c_d and optionally m_d).
    optimum : their optimal values (field → value).
    objective : the objective at the optimum.
    quantity, component, units : the objective (a peak measure of :func:`sweep`).
    classic_tuning : :func:`~cablers.tune_tmd` at ``classic_length_m`` (docs/model §5.4).
    classic_params : ``params`` with the classic tuning's m_d, k_d, c_d.
    classic_objective : the objective of the classic tuning.
    printed_objective : the objective with the paper's printed TMD (the defaults 382.85 kg,
        150.20 N/m, 61.04 N s/m).
    given_objective : the objective of ``params`` as given.
    improvement_percent : 100 (classic − optimum)/classic.
    improvement_vs_printed_percent : 100 (printed − optimum)/printed.
    bounds : the bounds of each variable (field → (low, high)).
    at_bounds : the variables whose optimum lies on a bound, e.g. ``("tmd_stiffness_n_per_m
        (lower)",)``; empty for an interior optimum.
    runs : the local optimisations, one per start.
    history_x : (n, len(variables)) every evaluated point, in evaluation order.
    history_objective : (n,) the objective at each point (inf where the solve failed).
    history_run : (n,) the run of each evaluation (−1: the screening of the starts).
    n_evaluations : total objective evaluations (solves), including the reference designs.
    method : the SciPy method.
    elapsed_s : wall time [s].
    """

    params: Params
    variables: tuple[str, ...]
    optimum: dict[str, float]
    objective: float
    quantity: str
    component: str
    units: str
    classic_tuning: TmdTuning
    classic_params: Params
    classic_objective: float
    printed_objective: float
    given_objective: float
    improvement_percent: float
    improvement_vs_printed_percent: float
    bounds: dict[str, tuple[float, float]]
    at_bounds: tuple[str, ...]
    runs: tuple[OptimizerRun, ...]
    history_x: FloatArray
    history_objective: FloatArray
    history_run: NDArray[np.int64]
    n_evaluations: int
    method: str
    elapsed_s: float

    @property
    def stiffness_n_per_m(self) -> float:
        """Optimal k_d [N/m]."""
        return self.params.tmd_stiffness_n_per_m

    @property
    def damping_n_s_per_m(self) -> float:
        """Optimal c_d [N s/m]."""
        return self.params.tmd_damping_n_s_per_m

    @property
    def mass_kg(self) -> float:
        """m_d [kg] of the optimum (optimised or as given)."""
        return self.params.tmd_mass_kg

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (no history arrays)."""
        ct = self.classic_tuning
        return {
            "objective": {
                "quantity": self.quantity,
                "component": self.component,
                "units": self.units,
            },
            "method": self.method,
            "variables": list(self.variables),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "optimum": {
                "tmd_mass_kg": self.mass_kg,
                "tmd_stiffness_n_per_m": self.stiffness_n_per_m,
                "tmd_damping_n_s_per_m": self.damping_n_s_per_m,
                "objective": self.objective,
                "at_bounds": list(self.at_bounds),
            },
            "classic_tuning": {
                "length_m": ct.length_m,
                "mass_ratio": ct.mass_ratio,
                "tmd_mass_kg": ct.mass_kg,
                "tmd_stiffness_n_per_m": ct.stiffness_n_per_m,
                "tmd_damping_n_s_per_m": ct.damping_n_s_per_m,
                "objective": self.classic_objective,
            },
            "printed_objective": self.printed_objective,
            "given_objective": self.given_objective,
            "improvement_percent": self.improvement_percent,
            "improvement_vs_printed_percent": self.improvement_vs_printed_percent,
            "runs": [dataclasses.asdict(r) for r in self.runs],
            "n_evaluations": self.n_evaluations,
            "elapsed_s": self.elapsed_s,
            "params": self.params.to_dict(),
        }
