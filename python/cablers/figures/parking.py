"""The figure of a parking map (docs/model §11): the stationary response against the length."""

from __future__ import annotations

from typing import TYPE_CHECKING

from cablers.figures.common import figure_and_axes

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from cablers.parking import ParkingMap

__all__ = ["parking_figure"]


def parking_figure(result: ParkingMap, ax: Axes | None = None) -> Figure:
    """:meth:`cablers.ParkingMap.plot`: σ[v̄_M], σ[z_d] and σ[z_d − v_M] against L, the best and
    worst lengths marked.

    Parameters
    ----------
    result : ParkingMap
        The map.
    ax : matplotlib Axes, optional
        Draw on it; otherwise a new Figure (no ``pyplot``, no global state).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axis = figure_and_axes(ax, (7.5, 4.5))
    L = result.length_m
    axis.plot(L, result.v_bar_M_std_m, label=r"$\sigma[\bar v_M]$ (car, relative)")
    axis.plot(L, result.z_d_std_m, label=r"$\sigma[z_d]$ (TMD, absolute)")
    axis.plot(L, result.tmd_stroke_std_m, label=r"$\sigma[z_d - v_M]$ (TMD stroke)")
    for x, style, name in (
        (result.best_length_m, ":", "best"),
        (result.worst_length_m, "--", "worst"),
    ):
        axis.axvline(x, color="0.4", linestyle=style, linewidth=1.0)
        axis.annotate(
            f"{name} {x:.1f} m",
            (x, 1.0),
            xycoords=("data", "axes fraction"),
            rotation=90,
            va="top",
            ha="right",
            fontsize=8,
        )
    axis.set_xlabel("cable length $L$ [m] (car parked)")
    axis.set_ylabel("stationary standard deviation [m]")
    axis.set_title(
        f"parking map ({result.params.formulation}, N = {result.mode_count}, "
        f"σ[v₀] = {result.v0_std_m:.3g} m)"
    )
    axis.grid(True, alpha=0.3)
    axis.legend()
    return fig
