"""The paper's figures (Weber, Kaczmarczyk & Iwankiewicz 2020, Fig. 2–4), the modal figure and
the Monte Carlo comparison; public as :mod:`cablers.plot`.

The curves of the moment solutions are keyed by the filter damping ratio ζ_f. Each ζ_f keeps the
same colour and line style in every figure (largest ζ_f first).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cablers.api import modal_properties, resonance_length
from cablers.params import Params
from cablers.results import (
    DeterministicSolution,
    FloatArray,
    MomentSolution,
    MonteCarloResult,
)

#: Fig. 3 is drawn (and its maxima are taken) from this time on: in the first second the
#: deterministic q is of order 1e-10 and the relative difference is a start-up artefact.
FIG3_START_S: float = 1.0

#: Deterministic curve style.
_DET_STYLE: dict[str, Any] = {"color": "0.25", "linestyle": "-", "linewidth": 2.2}
#: Styles of the ζ_f curves, in order of decreasing ζ_f.
_ZETA_STYLES: tuple[dict[str, Any], ...] = (
    {"color": "#d62728", "linestyle": (0, (6, 2))},  # red, dashed
    {"color": "#ff7f0e", "linestyle": (0, (6, 2, 1.5, 2))},  # orange, dash-dot
    {"color": "#2ca02c", "linestyle": (0, (2.5, 1.5))},  # green, short dashes
    {"color": "#1f77b4", "linestyle": (0, (1, 1.2))},  # blue, dotted
    {"color": "#9467bd", "linestyle": (0, (6, 1.5, 1, 1.5, 1, 1.5))},
    {"color": "#8c564b", "linestyle": (0, (10, 3))},
    {"color": "#e377c2", "linestyle": "-"},
)

_TIME_LABEL = "time $t$ [s]"
_STATE_INDEX = {"q": 0, "z_d": 2, "u_M": 4, "v0": 6}
_FIG2_PANELS = (
    ("q", "(a) generalized coordinate", r"$q_r$ [–]"),
    ("z_d", "(b) horizontal displacement of the TMD mass", r"$z_d$ [m]"),
    ("u_M", "(c) vertical displacement of the main mass", r"$u_M$ [m]"),
)
_FIG4_PANELS = (
    ("q", "(a)", r"Var$[q_r]$ [–]"),
    ("z_d", "(b)", r"Var$[z_d]$ [m$^2$]"),
    ("v0", "(c)", r"Var$[v_0]$ [m$^2$]"),
)


def zeta_label(zeta: float) -> str:
    """Legend text of one ζ_f curve, e.g. ``"ζ_f = 0.05"`` (mathtext)."""
    return rf"$\zeta_f$ = {zeta:g}"


def _sorted_zetas(moments_by_zeta: Mapping[float, Any]) -> list[float]:
    return sorted(moments_by_zeta, reverse=True)


def _zeta_styles(zetas: Sequence[float]) -> dict[float, dict[str, Any]]:
    """One style per ζ_f: by rank among the ζ_f drawn, largest first."""
    return {
        z: {"linewidth": 1.3, **_ZETA_STYLES[i % len(_ZETA_STYLES)]} for i, z in enumerate(zetas)
    }


def _new_figure(nrows: int, ncols: int = 1, *, figsize: tuple[float, float]) -> tuple[Figure, Any]:
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    return fig, axes


def _finish_axis(ax: Axes, t_end: float, *, sci: bool = True) -> None:
    ax.set_xlim(0.0, t_end)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    if sci:
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3), useMathText=True)


def _figure_legend(fig: Figure, ax: Axes, ncols: int = 4) -> None:
    """One legend for the whole figure, below the panels (the curves are the same in each)."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="outside lower center",
        ncols=min(len(handles), ncols),
        fontsize="small",
        frameon=False,
    )


def _check_same_grid(t_ref: FloatArray, t: FloatArray, what: str) -> None:
    if t.shape != t_ref.shape or not np.allclose(t, t_ref, rtol=0.0, atol=1e-9):
        raise ValueError(
            f"{what} is on a different time grid than the deterministic solution: solve both "
            "with the same t_eval_s"
        )


def percentage_difference(
    det: DeterministicSolution, moments: MomentSolution, label: str
) -> FloatArray:
    """``100·|E[x](t) − x_det(t)| / max_{s≤t}|x_det(s)|`` [%] for x = ``label`` (docs/model §7).

    The running maximum of the deterministic response is the scale (a pointwise ratio diverges at
    the zero crossings); where it is still zero the result is NaN. Both solutions must be on the
    same time grid.
    """
    _check_same_grid(det.t_s, moments.t_s, "the moment solution")
    i = _STATE_INDEX[label]
    x_det = det.state[:, i]
    scale = np.maximum.accumulate(np.abs(x_det))
    diff = np.abs(moments.mean[:, i] - x_det)
    with np.errstate(divide="ignore", invalid="ignore"):
        pct = np.where(scale > 0.0, 100.0 * diff / scale, np.nan)
    return np.asarray(pct, dtype=np.float64)


def fig2(
    det: DeterministicSolution,
    moments_by_zeta: Mapping[float, MomentSolution] | None = None,
) -> Figure:
    """Fig. 2: (a) q_r, (b) z_d [m], (c) u_M [m] against time.

    The deterministic response to the harmonic sway, and, if ``moments_by_zeta`` is given, the
    expected values of the equivalent linearization for each ζ_f (as in the paper).
    """
    moments_by_zeta = moments_by_zeta or {}
    zetas = _sorted_zetas(moments_by_zeta)
    styles = _zeta_styles(zetas)
    fig, axes = _new_figure(3, figsize=(7.5, 8.0))
    t_end = float(det.t_s[-1])
    for ax, (name, title, ylabel) in zip(axes[:, 0], _FIG2_PANELS, strict=True):
        i = _STATE_INDEX[name]
        ax.plot(det.t_s, det.state[:, i], label="deterministic", **_DET_STYLE)
        for z in zetas:
            m = moments_by_zeta[z]
            ax.plot(m.t_s, m.mean[:, i], label=f"expected value, {zeta_label(z)}", **styles[z])
        ax.set_title(title, loc="left", fontsize="medium")
        ax.set_ylabel(ylabel)
        _finish_axis(ax, t_end)
    axes[-1, 0].set_xlabel(_TIME_LABEL)
    _figure_legend(fig, axes[0, 0], ncols=3)
    if zetas:
        fig.suptitle("Deterministic response and expected values (equivalent linearization)")
    else:
        fig.suptitle("Deterministic response to the harmonic sway")
    return fig


def fig3(
    det: DeterministicSolution,
    moments_by_zeta: Mapping[float, MomentSolution],
    *,
    start_s: float = FIG3_START_S,
    log: bool = False,
) -> Figure:
    """Fig. 3: percentage difference between E[x] and x_det for (a) q, (b) z_d, (c) u_M.

    ``100·|E[x](t) − x_det(t)| / max_{s≤t}|x_det(s)|``, one curve per ζ_f, drawn from ``start_s``
    on (see :data:`FIG3_START_S`). The moment solutions must be on the deterministic time grid.
    ``log`` draws the percentages on a logarithmic axis.
    """
    if not moments_by_zeta:
        raise ValueError("fig3 needs at least one moment solution")
    zetas = _sorted_zetas(moments_by_zeta)
    styles = _zeta_styles(zetas)
    fig, axes = _new_figure(3, figsize=(7.5, 8.0))
    t = det.t_s
    shown = t >= start_s
    t_end = float(t[-1])
    for ax, (name, title, ylabel) in zip(axes[:, 0], _FIG2_PANELS, strict=True):
        for z in zetas:
            pct = percentage_difference(det, moments_by_zeta[z], name)
            ax.plot(t[shown], pct[shown], label=zeta_label(z), **styles[z])
        ax.set_title(f"{title} {ylabel.split(' ')[0]}", loc="left", fontsize="medium")
        ax.set_ylabel("difference [%]")
        if log:
            ax.set_yscale("log")
        else:
            ax.set_ylim(bottom=0.0)
        _finish_axis(ax, t_end, sci=False)
    axes[-1, 0].set_xlabel(_TIME_LABEL)
    _figure_legend(fig, axes[0, 0])
    fig.suptitle(
        r"100·|E[x](t) − $x_{det}$(t)| / max$_{s≤t}$|$x_{det}$(s)|"
        + (f"  (from t = {start_s:g} s)" if start_s > t[0] else "")
    )
    return fig


def fig4(moments_by_zeta: Mapping[float, MomentSolution]) -> Figure:
    """Fig. 4: variances (a) ``Var[q_r]``, (b) ``Var[z_d]`` [m²], (c) ``Var[v₀]`` [m²], one curve per
    ζ_f."""
    if not moments_by_zeta:
        raise ValueError("fig4 needs at least one moment solution")
    zetas = _sorted_zetas(moments_by_zeta)
    styles = _zeta_styles(zetas)
    fig, axes = _new_figure(3, figsize=(7.5, 8.0))
    t_end = max(float(m.t_s[-1]) for m in moments_by_zeta.values())
    for ax, (name, title, ylabel) in zip(axes[:, 0], _FIG4_PANELS, strict=True):
        i = _STATE_INDEX[name]
        for z in zetas:
            m = moments_by_zeta[z]
            ax.plot(m.t_s, m.cov[:, i, i], label=zeta_label(z), **styles[z])
        ax.set_title(f"{title} {ylabel.split(' [')[0]}", loc="left", fontsize="medium")
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0.0)
        _finish_axis(ax, t_end)
    axes[-1, 0].set_xlabel(_TIME_LABEL)
    _figure_legend(fig, axes[0, 0])
    fig.suptitle("Variances by equivalent linearization")
    return fig


def modal_figure(
    params: Params,
    lengths_m: FloatArray | None = None,
    *,
    tuning_length_m: float | None = None,
) -> Figure:
    """(a) λ_r and (b) ω_r, ω̃_r against the cable length L, with the sway frequency Ω₀.

    ``lengths_m`` defaults to the lengths L(t) of the run (0 ≤ t ≤ duration_s). The lengths where
    ω̃_r = Ω₀ and ω_r = Ω₀ are marked; ``tuning_length_m`` (the TMD's design length) is drawn as a
    dotted vertical line. With constant speed the top axis gives the time at which L is reached.
    """
    if lengths_m is None:
        t = np.linspace(0.0, params.duration_s, 401)
        lengths_m = np.asarray([params.length_m(float(s)) for s in t])
        lengths_m = np.linspace(float(lengths_m.min()), float(lengths_m.max()), 401)
    lengths = np.asarray(lengths_m, dtype=np.float64)
    mp = modal_properties(params, lengths)
    omega0 = params.sway_omega_rad_per_s
    fig, axes = _new_figure(2, figsize=(7.5, 6.0))
    ax_l, ax_w = axes[0, 0], axes[1, 0]
    r = params.mode
    ax_l.plot(lengths, mp.eigenvalue_per_m, color="black", linestyle="-", label=rf"$\lambda_{r}$")
    ax_l.set_ylabel(rf"$\lambda_{r}$ [1/m]")
    ax_l.set_title("(a) eigenvalue of the frequency equation", loc="left", fontsize="medium")
    ax_w.plot(
        lengths,
        mp.omega_tilde_rad_per_s,
        color="#1f77b4",
        linestyle="-",
        label=rf"$\tilde\omega_{r}$ (with $K_{{{r}{r}}}$)",
    )
    ax_w.plot(lengths, mp.omega_rad_per_s, color="#2ca02c", linestyle="--", label=rf"$\omega_{r}$")
    ax_w.axhline(
        omega0,
        color="#d62728",
        linestyle="-.",
        linewidth=1.2,
        label=rf"$\Omega_0$ = {omega0:.4f} rad/s",
    )
    for freq, marker, color in (("omega_tilde", "o", "#1f77b4"), ("omega", "s", "#2ca02c")):
        try:
            lr = resonance_length(params, freq)  # type: ignore[arg-type]
        except ValueError:
            continue
        if lengths[0] <= lr <= lengths[-1]:
            ax_w.plot([lr], [omega0], marker=marker, color=color, linestyle="none")
            ax_w.annotate(
                f"L = {lr:.2f} m",
                (lr, omega0),
                textcoords="offset points",
                xytext=(6, 8) if freq == "omega_tilde" else (-6, -14),
                fontsize="small",
                color=color,
                ha="left" if freq == "omega_tilde" else "right",
            )
            for ax in (ax_l, ax_w):
                ax.axvline(lr, color=color, linestyle=":", linewidth=0.8)
    if tuning_length_m is not None and lengths[0] <= tuning_length_m <= lengths[-1]:
        for ax in (ax_l, ax_w):
            ax.axvline(
                tuning_length_m,
                color="0.4",
                linestyle=(0, (1, 3)),
                linewidth=1.0,
                label=f"TMD tuned at L = {tuning_length_m:g} m" if ax is ax_w else None,
            )
    ax_w.set_ylabel("circular frequency [rad/s]")
    ax_w.set_title("(b) natural frequencies and the sway frequency", loc="left", fontsize="medium")
    ax_w.set_xlabel("cable length $L$ [m]")
    ax_w.legend(loc="upper right", fontsize="small")
    for ax in (ax_l, ax_w):
        ax.set_xlim(float(lengths[0]), float(lengths[-1]))
        ax.grid(True, linewidth=0.4, alpha=0.5)
    v, a, l0 = params.speed_m_per_s, params.acceleration_m_per_s2, params.initial_length_m
    if a == 0.0 and v != 0.0:
        top = ax_l.secondary_xaxis("top", functions=(lambda x: (x - l0) / v, lambda s: l0 + v * s))
        top.set_xlabel("time $t$ [s]")
    return fig


def mc_figure(
    moments: MomentSolution, mc: MonteCarloResult, *, zeta: float | None = None
) -> Figure:
    """Equivalent linearization against Monte Carlo: means of q, z_d, u_M (left, with the Monte
    Carlo mean ± 2 standard errors) and variances of q, z_d, v₀ (right)."""
    fig, axes = _new_figure(3, 2, figsize=(10.0, 8.0))
    t_end = float(max(moments.t_s[-1], mc.t_s[-1]))
    el_style = {"color": "black", "linestyle": "-", "linewidth": 1.3}
    mc_style = {"color": "#d62728", "linestyle": (0, (3, 1.5)), "linewidth": 1.2}
    mean_panels = (("q", r"E$[q_r]$ [–]"), ("z_d", r"E$[z_d]$ [m]"), ("u_M", r"E$[u_M]$ [m]"))
    for row, (name, ylabel) in enumerate(mean_panels):
        ax = axes[row, 0]
        i = _STATE_INDEX[name]
        ax.plot(moments.t_s, moments.mean[:, i], label="equivalent linearization", **el_style)
        ax.plot(mc.t_s, mc.mean[:, i], label=f"Monte Carlo ({mc.n_paths} paths)", **mc_style)
        se = mc.mean_stderr[:, i]
        ax.fill_between(
            mc.t_s,
            mc.mean[:, i] - 2 * se,
            mc.mean[:, i] + 2 * se,
            color="#d62728",
            alpha=0.2,
            linewidth=0,
            label="Monte Carlo ± 2 SE",
        )
        ax.set_ylabel(ylabel)
        ax.set_title(f"({'abc'[row]}) mean", loc="left", fontsize="medium")
        _finish_axis(ax, t_end)
    for row, (name, _title, ylabel) in enumerate(_FIG4_PANELS):
        ax = axes[row, 1]
        i = _STATE_INDEX[name]
        ax.plot(moments.t_s, moments.cov[:, i, i], label="equivalent linearization", **el_style)
        ax.plot(mc.t_s, mc.cov[:, i, i], label="Monte Carlo", **mc_style)
        ax.set_ylabel(ylabel)
        ax.set_title(f"({'def'[row]}) variance", loc="left", fontsize="medium")
        ax.set_ylim(bottom=0.0)
        _finish_axis(ax, t_end)
    for ax in axes[-1, :]:
        ax.set_xlabel(_TIME_LABEL)
    axes[0, 0].legend(loc="upper left", fontsize="small")
    axes[0, 1].legend(loc="upper left", fontsize="small")
    fig.suptitle(
        "Equivalent linearization against Monte Carlo"
        + (f" ({zeta_label(zeta)})" if zeta is not None else "")
    )
    return fig
