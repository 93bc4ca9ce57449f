"""Helpers shared by the figure modules (internal)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["figure_and_axes"]


def figure_and_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Any]:
    """A new Figure of ``figsize`` [in] with one axes, or the Figure holding ``ax`` and ``ax``
    (``TypeError`` if ``ax`` belongs to no Figure)."""
    from matplotlib.figure import Figure

    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.subplots()
    parent = ax.get_figure()
    if not isinstance(parent, Figure):
        raise TypeError("ax must belong to a matplotlib Figure")
    return parent, ax
