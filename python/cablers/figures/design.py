"""Figures of design studies: :func:`sweep_figure` (a heat map or a line of a sweep) and
:func:`convergence_figure` (the objective and the paths of a TMD optimisation). matplotlib
``Figure`` objects, no ``pyplot``."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from cablers.design.measures import QUANTITY_TEXT, TMD_FIELDS, field_label
from cablers.design.optimum import TmdOptimum
from cablers.design.sweep import as_sweep_result
from cablers.params import Params
from cablers.results import FloatArray

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["convergence_figure", "sweep_figure"]

_MARKERS: tuple[dict[str, Any], ...] = (
    {"marker": "*", "s": 220, "color": "white", "edgecolors": "black", "linewidths": 1.0},
    {"marker": "X", "s": 110, "color": "#d62728", "edgecolors": "white", "linewidths": 0.8},
    {"marker": "P", "s": 110, "color": "#1f77b4", "edgecolors": "white", "linewidths": 0.8},
    {"marker": "o", "s": 70, "color": "#2ca02c", "edgecolors": "white", "linewidths": 0.8},
    {"marker": "D", "s": 60, "color": "#9467bd", "edgecolors": "white", "linewidths": 0.8},
)


def _value_label(attrs: Mapping[str, Any]) -> str:
    text = str(attrs.get("long_name", "value"))
    units = attrs.get("units", "")
    return f"{text} [{units}]" if units else text


def _geometric(c: FloatArray) -> bool:
    """Whether grid values are log-spaced (and not also evenly spaced)."""
    if c.size < 3 or np.any(c <= 0) or np.any(np.diff(c) <= 0):
        return False
    steps = np.diff(np.log(c))
    linear = np.diff(c)
    return bool(np.allclose(steps, steps[0], rtol=1e-6) and not np.allclose(linear, linear[0]))


def _edges(c: FloatArray, log: bool) -> FloatArray:
    """Cell edges around sorted or unsorted grid values (midpoints; geometric for log)."""
    v = np.log(c) if log else np.asarray(c, dtype=np.float64)
    if v.size == 1:
        e = np.array([v[0] - 0.5, v[0] + 0.5]) if not log else np.array([v[0] - 0.1, v[0] + 0.1])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return np.exp(e) if log else e


def sweep_figure(
    result: Any,
    *,
    markers: Mapping[str, Mapping[str, float]] | None = None,
    log_color: bool | None = None,
    title: str | None = None,
    mark_minimum: bool = True,
    ax: Any = None,
) -> Figure:
    """A heat map (2-D sweep; the first grid field on the x axis) or a line plot (1-D sweep).

    Parameters
    ----------
    result : a :class:`SweepResult` or the ``DataArray`` of :func:`sweep`.
    markers : points to mark, ``{legend text: {field: value}}`` (e.g. an optimum, the classic
        tuning); points outside the grid's range are left out.
    log_color : logarithmic colour scale; default when the positive values span > 20×.
    title : the axes title (default: the measure and the formulation).
    mark_minimum : mark the grid minimum (first, with a star).
    ax : draw into these axes (of an existing Figure) instead of a new Figure.
    """
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure

    res = as_sweep_result(result)
    if len(res.dims) not in (1, 2):
        raise ValueError(f"can only draw 1-D and 2-D sweeps, this one has dims {res.dims}")
    if res.dims[0] == "formulation" or (len(res.dims) == 2 and res.dims[1] == "formulation"):
        raise ValueError("cannot draw a sweep over `formulation` (not a number)")
    if ax is None:
        fig = Figure(figsize=(7.5, 5.6) if len(res.dims) == 2 else (7.5, 4.5), layout="constrained")
        ax = fig.subplots()
    else:
        fig = ax.figure
    values = np.asarray(res.values, dtype=np.float64)
    finite = values[np.isfinite(values)]
    x = np.asarray(res.coords[res.dims[0]], dtype=np.float64)
    points: list[tuple[str, dict[str, Any]]] = []
    if finite.size and mark_minimum:
        vmin = float(finite.min())
        points.append((f"grid minimum {vmin:.4g}", res.argmin()))
    points += [(k, dict(v)) for k, v in (markers or {}).items()]
    if len(res.dims) == 2:
        y = np.asarray(res.coords[res.dims[1]], dtype=np.float64)
        positive = finite[finite > 0]
        if log_color is None:
            log_color = positive.size > 0 and float(positive.max()) > 20 * float(positive.min())
        norm: Any = (
            LogNorm(float(positive.min()), float(positive.max()))
            if log_color and positive.size
            else Normalize(float(finite.min()), float(finite.max()))
            if finite.size
            else None
        )
        log_x, log_y = _geometric(x), _geometric(y)
        mesh = ax.pcolormesh(
            _edges(x, log_x), _edges(y, log_y), values.T, shading="flat", cmap="viridis", norm=norm
        )
        if log_x:
            ax.set_xscale("log")
        if log_y:
            ax.set_yscale("log")
        if finite.size and x.size > 2 and y.size > 2 and float(finite.max()) > float(finite.min()):
            levels = (
                np.geomspace(float(positive.min()), float(positive.max()), 12)[1:-1]
                if log_color
                else np.linspace(float(finite.min()), float(finite.max()), 12)[1:-1]
            )
            ax.contour(x, y, values.T, levels=levels, colors="white", linewidths=0.5, alpha=0.6)
        fig.colorbar(mesh, ax=ax, label=_value_label(res.attrs))
        ax.set_ylabel(field_label(res.dims[1]))
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        for k, (label, point) in enumerate(points):
            px, py = point.get(res.dims[0]), point.get(res.dims[1])
            if px is None or py is None:
                continue
            inside = x0 - 1e-9 * abs(x0) <= px <= x1 + 1e-9 * abs(x1) and (
                y0 - 1e-9 * abs(y0) <= py <= y1 + 1e-9 * abs(y1)
            )
            if inside:
                style = _MARKERS[k % len(_MARKERS)]
                ax.scatter([px], [py], label=label, zorder=5, clip_on=False, **style)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small", framealpha=0.85)
    else:
        ax.plot(x, values, color="black", marker="o", markersize=3, linewidth=1.3)
        ax.set_ylabel(_value_label(res.attrs))
        ax.grid(True, linewidth=0.4, alpha=0.5)
        for k, (label, point) in enumerate(points):
            px = point.get(res.dims[0])
            if px is None or not (x.min() <= px <= x.max()):
                continue
            style = _MARKERS[k % len(_MARKERS)]
            py = float(np.interp(px, x, values)) if x.size > 1 else float(values[0])
            ax.scatter([px], [py], label=label, zorder=5, **style)
        ax.legend(loc="best", fontsize="small")
    ax.set_xlabel(field_label(res.dims[0]))
    if title is None:
        title = _value_label(res.attrs)
        try:
            formulation = json.loads(res.attrs["params"])["formulation"]
        except (KeyError, TypeError, ValueError):
            formulation = None
        if formulation is not None:
            title += f", formulation {formulation!r}"
    ax.set_title(title, fontsize="medium")
    return fig


def convergence_figure(result: TmdOptimum) -> Figure:
    """(a) the objective of every evaluation of each run and the best so far, with the classic
    tuning and the printed TMD; (b) the path of each run in the (k_d, c_d) plane."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.6), layout="constrained")
    ax_f, ax_p = fig.subplots(1, 2)
    f = np.asarray(result.history_objective)
    run = np.asarray(result.history_run)
    n = np.arange(1, f.size + 1)
    colors = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf")
    screen = run < 0
    if np.any(screen):
        ax_f.plot(n[screen], f[screen], "o", color="0.6", markersize=3, label="screening")
    for k in range(len(result.runs)):
        sel = run == k
        ax_f.plot(
            n[sel], f[sel], ".", color=colors[k % len(colors)], markersize=4, label=f"run {k + 1}"
        )
    best = np.minimum.accumulate(np.where(np.isfinite(f), f, np.inf)) if f.size else f
    ax_f.step(n, best, where="post", color="black", linewidth=1.4, label="best so far")
    for value, text, style in (
        (result.classic_objective, "classic tuning", "--"),
        (result.printed_objective, "printed TMD", ":"),
    ):
        if math.isfinite(value):
            ax_f.axhline(value, color="#d62728", linestyle=style, linewidth=1.1, label=text)
    finite = f[np.isfinite(f)]
    if finite.size and float(finite.max()) > 5 * float(finite.min()) > 0:
        ax_f.set_yscale("log")
    ax_f.set_xlabel("evaluation")
    units = f" [{result.units}]" if result.units else ""
    ax_f.set_ylabel(QUANTITY_TEXT[result.quantity].format(c=result.component) + units)
    ax_f.set_title(
        f"(a) objective ({result.method}), optimum {result.objective:.4g}, "
        f"{result.improvement_percent:+.2f} % vs classic",
        loc="left",
        fontsize="medium",
    )
    ax_f.grid(True, linewidth=0.4, alpha=0.5)
    ax_f.legend(loc="upper right", fontsize="small")
    kx, cx = TMD_FIELDS[0], TMD_FIELDS[1]
    hx = np.asarray(result.history_x)
    if np.any(screen):
        ax_p.plot(hx[screen, 0], hx[screen, 1], "o", color="0.6", markersize=3)
    for k, r in enumerate(result.runs):
        sel = run == k
        c = colors[k % len(colors)]
        ax_p.plot(hx[sel, 0], hx[sel, 1], "-", color=c, linewidth=0.7, alpha=0.7)
        ax_p.plot([r.start[kx]], [r.start[cx]], "o", mfc="none", mec=c, markersize=8)
        ax_p.plot([r.optimum[kx]], [r.optimum[cx]], "*", color=c, markersize=11)
    ct = result.classic_tuning
    printed = Params.paper()
    points: tuple[tuple[float, float, str, dict[str, Any], str], ...] = (
        (ct.stiffness_n_per_m, ct.damping_n_s_per_m, "X", {"color": "#d62728"}, "classic tuning"),
        (
            printed.tmd_stiffness_n_per_m,
            printed.tmd_damping_n_s_per_m,
            "P",
            {"color": "black"},
            "printed TMD",
        ),
        (
            result.stiffness_n_per_m,
            result.damping_n_s_per_m,
            "*",
            {"color": "white", "markeredgecolor": "black", "markersize": 15},
            "optimum",
        ),
    )
    for x, y, marker, look, label in points:
        ax_p.plot([x], [y], marker, label=label, linestyle="none", **{"markersize": 9, **look})
    (k0, k1), (c0, c1) = result.bounds[kx], result.bounds[cx]
    ax_p.plot(
        [k0, k1, k1, k0, k0],
        [c0, c0, c1, c1, c0],
        color="0.5",
        linewidth=0.8,
        linestyle="--",
        label="bounds",
    )
    ax_p.set_xscale("log")
    ax_p.set_yscale("log")
    ax_p.set_xlabel(field_label(kx))
    ax_p.set_ylabel(field_label(cx))
    ax_p.set_title("(b) paths (o start, * end)", loc="left", fontsize="medium")
    ax_p.grid(True, which="both", linewidth=0.4, alpha=0.4)
    ax_p.legend(loc="best", fontsize="small")
    return fig
