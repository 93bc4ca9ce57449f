"""Figures: the paper's (Weber, Kaczmarczyk & Iwankiewicz 2020, Fig. 2–4), the modal data, the
Monte Carlo comparison, the spectra of the sway models and the design studies.

Every function returns a :class:`matplotlib.figure.Figure` built directly (no ``pyplot``, no global
state), so the module is safe in scripts, notebooks, threads and headless (Agg) runs. Save with
``fig.savefig("fig2.png", dpi=150)``; show in a notebook by leaving the figure as the last
expression.

The curves of the moment solutions are keyed by the filter damping ratio ζ_f. Each ζ_f keeps the
same colour and line style in every figure (largest ζ_f first).

The functions live in ``cablers.figures``; this module is their public namespace.
"""

from cablers.figures.design import convergence_figure, sweep_figure
from cablers.figures.paper import (
    FIG3_START_S,
    fig2,
    fig3,
    fig4,
    mc_figure,
    modal_figure,
    percentage_difference,
    zeta_label,
)
from cablers.figures.sway import psd_figure as psd

__all__ = [
    "FIG3_START_S",
    "convergence_figure",
    "fig2",
    "fig3",
    "fig4",
    "mc_figure",
    "modal_figure",
    "percentage_difference",
    "psd",
    "sweep_figure",
    "zeta_label",
]
