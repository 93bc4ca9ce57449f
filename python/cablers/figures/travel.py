"""The figure of a travel profile (docs/model §11): L(t), V(t) and a(t) with the breakpoints."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cablers._pieces import positive

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from cablers.travel import TravelProfile

__all__ = ["travel_figure"]


def travel_figure(profile: TravelProfile, t_end_s: float, ax: Axes | None = None) -> Figure:
    """:meth:`cablers.travel.TravelProfile.plot`: the profile from 0 to ``t_end_s`` [s].

    Parameters
    ----------
    profile : TravelProfile
        The profile.
    t_end_s : float
        End of the plotted interval [s] (> 0).
    ax : matplotlib Axes, optional
        Draw L(t) only, on this axes; without it a new figure with L, V and a.

    Returns
    -------
    matplotlib.figure.Figure
        The new figure, or the one holding ``ax``.
    """
    from matplotlib.figure import Figure

    name = type(profile).__name__
    t_end = positive(name, "plot.t_end_s", t_end_s)
    lo, hi = profile.domain_s
    t0, t1 = max(0.0, lo), min(t_end, hi)
    if t1 <= t0:
        raise ValueError(f"invalid `t_end_s` = {t_end}: {name} is defined on [{lo}, {hi}] s only")
    marks = [b for b in profile.breakpoints_s if t0 < b < t1]
    t = np.union1d(np.linspace(t0, t1, 2001), marks)
    if ax is not None:
        fig = ax.get_figure()
        if not isinstance(fig, Figure):
            raise TypeError("ax must belong to a matplotlib Figure")
        ax.plot(t, profile.length_m(t), label=name)
        ax.set_xlabel("time $t$ [s]")
        ax.set_ylabel("cable length $L$ [m]")
        return fig
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    curves = (
        (profile.length_m(t), "$L$ [m]"),
        (profile.speed_m_per_s(t), "$V$ [m/s]"),
        (profile.acceleration_m_per_s2(t), "$a$ [m/s²]"),
    )
    for axis, (y, label) in zip(axes, curves, strict=True):
        axis.plot(t, y, color="C0")
        for b in marks:
            axis.axvline(b, color="0.85", linewidth=0.8, zorder=0)
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time $t$ [s]")
    axes[-1].set_xlim(t0, t1)
    axes[0].set_title(f"travel profile: {name}")
    return fig
