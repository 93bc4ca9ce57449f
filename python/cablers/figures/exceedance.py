"""The figures of the first-passage probabilities (docs/model §13): one
:class:`~cablers.ExceedanceResult` (:meth:`~cablers.ExceedanceResult.figure`) and the responses of
a run file's ``[exceedance]`` table (``cablers exceedance``, the run report)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from cablers.exceedance import CrossingCounts, ExceedanceResult

__all__ = ["levels_panel", "result_figure", "results_figure", "time_panel"]


def time_panel(ax: Any, result: ExceedanceResult, title: str) -> None:
    """P_f(t) of each level of ``result`` on ``ax``: the estimate solid, the bound dashed."""
    for j, b in enumerate(result.levels_m):
        color = f"C{j % 10}"
        ax.plot(
            result.t_s,
            result.first_passage_probability[:, j],
            color=color,
            label=f"b = {b:.4g} {result.unit}",
        )
        ax.plot(
            result.t_s,
            result.first_passage_bound[:, j],
            color=color,
            linestyle="--",
            linewidth=0.9,
        )
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel("first-passage probability")
    ax.set_title(f"{title}, {result.clumping} (dashed: bound)", loc="left", fontsize="medium")
    ax.set_ylim(0.0, 1.02)
    ax.legend(fontsize="small")


def levels_panel(
    ax: Any,
    estimates: Mapping[str, ExceedanceResult],
    counts: CrossingCounts | None,
    title: str | None = None,
    color: str | None = None,
) -> None:
    """P_f over the run against the level b on ``ax`` (log scale): each of ``estimates`` (label
    → result of one response; in ``color``, or the colour cycle), the upper bound of the first
    one dashed, and the Monte Carlo fractions with their intervals if ``counts``."""
    first = next(iter(estimates.values()))
    top = max(
        float(np.max(first.levels_m)), float(np.max(np.abs(first.mean_y) + 5.0 * first.std_y))
    )
    grid = np.linspace(0.0, top if top > 0 else 1.0, 200)
    style = {} if color is None else {"color": color}
    for label, r in estimates.items():
        ax.semilogy(grid, np.maximum(r.final_probability(grid), 1e-12), label=label, **style)
    ax.semilogy(
        grid,
        np.maximum(first.final_probability(grid, "bound"), 1e-12),
        color="black",
        linestyle="--",
        label="upper bound",
    )
    if counts is not None:
        counts.errorbar(ax)
    ax.set_xlabel(f"level $b$ [{first.unit}]")
    ax.set_ylabel("P_f over the run")
    ax.set_ylim(1e-6, 1.5)
    if title is not None:
        ax.set_title(title, loc="left", fontsize="medium")
    ax.legend(fontsize="small")


def _grid_lines(axes: Any) -> None:
    for ax in axes:
        ax.grid(True, linewidth=0.4, alpha=0.5)


def result_figure(result: ExceedanceResult, counts: CrossingCounts | None) -> Figure:
    """:meth:`cablers.ExceedanceResult.figure`: (a) P_f(t) (solid) with its bound (dashed) per
    level; (b) P_f over the run against the level, with the Monte Carlo fractions and their
    intervals if ``counts`` is given."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax_t, ax_b = fig.subplots(1, 2)
    time_panel(ax_t, result, "(a) P_f(t)")
    estimate = {f"estimate ({result.clumping})": result}
    levels_panel(ax_b, estimate, counts, f"(b) {result.response}", color="black")
    _grid_lines((ax_t, ax_b))
    return fig


def results_figure(
    results: Mapping[str, Mapping[str, ExceedanceResult]],
    counts: Mapping[str, CrossingCounts | None],
) -> Figure:
    """One row per response key of ``results`` (clumping → result): (left) P_f(t) of each level
    of the first clumping, estimate solid and bound dashed; (right) P_f over the run against the
    level for every clumping, with the Monte Carlo fractions and their intervals of ``counts``."""
    from matplotlib.figure import Figure

    keys = list(results)
    fig = Figure(figsize=(10.0, 3.6 * len(keys)), layout="constrained")
    axes = fig.subplots(len(keys), 2, squeeze=False)
    for row, key in enumerate(keys):
        by = results[key]
        ax_t, ax_b = axes[row]
        time_panel(ax_t, next(iter(by.values())), f"{key}: P_f(t)")
        levels_panel(ax_b, by, counts.get(key))
        _grid_lines((ax_t, ax_b))
    return fig
