"""Convergence of the response in the number of Galerkin modes N (docs/model §9.8)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from cablers.api import solve_deterministic_batch, solve_moments_batch
from cablers.limits import MAX_COUNT, MAX_MODES, fmt
from cablers.params import Params
from cablers.results import ReadOnlyArrays

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = NDArray[np.float64]

#: The quantities tracked, with units.
QUANTITIES: tuple[tuple[str, str], ...] = (
    ("q1", "-"),
    ("z_d", "m"),
    ("u_M", "m"),
    ("v_bar_M", "m"),
)


@dataclass(frozen=True)
class ConvergenceResult(ReadOnlyArrays):
    """Extremes of the deterministic response and peak variances of the linearized stochastic
    response against the number of modes N = 1 … max_modes.

    Attributes
    ----------
    mode_counts : (k,) the N values.
    minimum, maximum : dict quantity → (k,) deterministic extremes over the run.
    peak_variance : dict quantity → (k,) max over the run of the variance (moments).
    units : dict quantity → unit of the quantity (variances: its square).
    """

    mode_counts: NDArray[np.int64]
    minimum: dict[str, FloatArray]
    maximum: dict[str, FloatArray]
    peak_variance: dict[str, FloatArray]
    units: dict[str, str]

    def relative_change(self) -> dict[str, FloatArray]:
        """|extreme(N) − extreme(N_max)| / amplitude(N_max) for each quantity (largest of min/max)."""
        out = {}
        for key in self.minimum:
            amp = max(abs(self.minimum[key][-1]), abs(self.maximum[key][-1]))
            change = np.maximum(
                abs(self.minimum[key] - self.minimum[key][-1]),
                abs(self.maximum[key] - self.maximum[key][-1]),
            )
            out[key] = change / amp
        return out

    def table(self) -> str:
        """A plain-text table of the extremes, their relative change and the peak variances."""
        lines = [
            "  N" + "".join(f"{'max |' + k + '| (Δ rel. to N_max)':>32}" for k, _ in QUANTITIES)
        ]
        change = self.relative_change()
        for i, n in enumerate(self.mode_counts):
            cells = "".join(
                f"{max(abs(self.minimum[k][i]), abs(self.maximum[k][i])):>22.6g}"
                f" ({change[k][i]:7.1e})"
                for k, _ in QUANTITIES
            )
            lines.append(f"{n:>3}{cells}")
        lines.append("")
        lines.append("  N" + "".join(f"{'peak Var[' + k + ']':>30}" for k, _ in QUANTITIES))
        for i, n in enumerate(self.mode_counts):
            lines.append(
                f"{n:>3}" + "".join(f"{self.peak_variance[k][i]:>30.6g}" for k, _ in QUANTITIES)
            )
        return "\n".join(lines)

    def to_csv(self) -> str:
        """The table as CSV with a header naming columns and units."""
        header = ["mode_count"]
        for k, u in QUANTITIES:
            header += [f"min_{k}_{u}", f"max_{k}_{u}", f"peak_var_{k}_{u}^2"]
        rows = [",".join(header)]
        for i, n in enumerate(self.mode_counts):
            cells = [str(int(n))]
            for k, _ in QUANTITIES:
                cells += [
                    repr(float(self.minimum[k][i])),
                    repr(float(self.maximum[k][i])),
                    repr(float(self.peak_variance[k][i])),
                ]
            rows.append(",".join(cells))
        return "\n".join(rows) + "\n"

    def figure(self) -> Figure:
        """Extremes (top) and peak variances (bottom) against N, one panel per quantity
        (``cablers.figures.modes.mode_convergence_figure``)."""
        from cablers.figures.modes import mode_convergence_figure

        return mode_convergence_figure(self)


def convergence(params: Params, max_modes: int = 6, **solver_options: Any) -> ConvergenceResult:
    """Solve the deterministic and the moment equations for N = 1 … ``max_modes`` modes (in
    parallel, through the batch API) and collect the extremes of q₁, z_d, u_M and
    v̄_M = Σ U_n(L) q_n and their peak variances (docs/model §9.8)."""
    if isinstance(max_modes, bool) or not isinstance(max_modes, int) or max_modes < 1:
        raise ValueError(f"invalid `max_modes` = {fmt(max_modes)}: must be an int ≥ 1")
    if params.mode + max_modes - 1 > MAX_COUNT or max_modes > MAX_MODES:
        raise ValueError(
            f"invalid `max_modes` = {fmt(max_modes)}: must be ≤ {MAX_MODES} "
            "(cablers.limits.MAX_MODES)"
        )
    configs = [dataclasses.replace(params, mode_count=n) for n in range(1, max_modes + 1)]
    dets = solve_deterministic_batch(configs, **solver_options)
    moms = solve_moments_batch(configs)
    minimum: dict[str, list[float]] = {k: [] for k, _ in QUANTITIES}
    maximum: dict[str, list[float]] = {k: [] for k, _ in QUANTITIES}
    peak: dict[str, list[float]] = {k: [] for k, _ in QUANTITIES}
    for det, mom in zip(dets, moms, strict=True):
        series = {"q1": det.q, "z_d": det.z_d, "u_M": det.u_M, "v_bar_M": det.v_bar_M}
        n = det.mode_count
        variances = {
            "q1": mom.cov[:, 0, 0],
            "z_d": mom.cov[:, 2 * n, 2 * n],
            "u_M": mom.cov[:, 2 * n + 2, 2 * n + 2],
            "v_bar_M": mom.v_bar_M_variance,
        }
        for k, _ in QUANTITIES:
            minimum[k].append(float(series[k].min()))
            maximum[k].append(float(series[k].max()))
            peak[k].append(float(variances[k].max()))
    return ConvergenceResult(
        mode_counts=np.arange(1, max_modes + 1),
        minimum={k: np.array(v) for k, v in minimum.items()},
        maximum={k: np.array(v) for k, v in maximum.items()},
        peak_variance={k: np.array(v) for k, v in peak.items()},
        units=dict(QUANTITIES),
    )
