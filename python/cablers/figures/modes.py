"""The figure of the convergence in the number of Galerkin modes (docs/model §9.8)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cablers.convergence import QUANTITIES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from cablers.convergence import ConvergenceResult

__all__ = ["mode_convergence_figure"]


def mode_convergence_figure(result: ConvergenceResult) -> Figure:
    """Extremes (top, their change relative to the largest N) and peak variances (bottom)
    against N, one panel per quantity.

    Parameters
    ----------
    result : ConvergenceResult
        The result of :func:`cablers.convergence`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5.5), layout="constrained")
    axes = fig.subplots(2, len(QUANTITIES), sharex=True)
    change = result.relative_change()
    for j, (k, u) in enumerate(QUANTITIES):
        top, bottom = axes[0, j], axes[1, j]
        n, c = result.mode_counts[:-1], change[k][:-1]
        if n.size:
            top.semilogy(n, np.maximum(c, 1e-12), "o-", label="extremes vs N_max")
        else:  # a single N: nothing to compare yet
            top.set_yscale("log")
            top.set_ylim(1e-6, 1.0)
            top.autoscale(enable=False, axis="y")
        top.axhline(0.01, color="0.5", ls=":", lw=1, label="1 %")
        top.set_title(k.replace("v_bar_M", "v̄_M"))
        top.set_ylabel("relative change of extreme [-]")
        top.grid(alpha=0.3, which="both")
        bottom.plot(result.mode_counts, result.peak_variance[k], "o-", color="C2")
        bottom.set_ylabel(f"peak variance [{u}²]" if u != "-" else "peak variance [-]")
        bottom.set_xlabel("number of modes N")
        bottom.grid(alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    fig.suptitle("Convergence in the number of Galerkin modes (docs/model §9.8)")
    return fig
