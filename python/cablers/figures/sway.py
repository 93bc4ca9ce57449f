"""The spectra of the stochastic sway models (docs/model §12): :func:`psd_figure`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from cablers._pieces import FloatArray, float_array
from cablers.excitation.stochastic import StochasticSway
from cablers.figures.common import figure_and_axes

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["default_omegas", "psd_figure"]


def default_omegas(models: Sequence[StochasticSway]) -> FloatArray:
    """A log grid over the models' poles, refined around each lightly damped one."""
    eig = np.concatenate([np.linalg.eigvals(m.to_linear_filter().a) for m in models])
    mags = np.abs(eig)
    lo, hi = float(mags.min()) / 30.0, float(mags.max()) * 30.0
    grid = [np.geomspace(lo, hi, 2000)]
    for e in eig:
        if e.imag > 0.0:
            width = max(-e.real, 1e-12)
            grid.append(e.imag + width * np.linspace(-20.0, 20.0, 401))
    w = np.unique(np.concatenate(grid))
    return np.asarray(w[w > 0.0], dtype=np.float64)


def psd_figure(
    models: StochasticSway | Mapping[str, StochasticSway],
    omega_rad_per_s: ArrayLike | None = None,
    ax: Axes | None = None,
) -> Figure:
    """A log–log figure of the two-sided spectra S_v₀(ω) [m² s] of one or more sway models.

    Parameters
    ----------
    models : StochasticSway or mapping of label to StochasticSway
        The model(s); a mapping gives the legend labels.
    omega_rad_per_s : array of float, optional
        ω [rad/s] (> 0); by default a grid spanning the poles, refined around sharp peaks.
    ax : matplotlib Axes, optional
        Draw on it; otherwise a new Figure (no ``pyplot``, no global state).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if isinstance(models, StochasticSway):
        named: dict[str, StochasticSway] = {type(models).__name__: models}
    elif isinstance(models, Mapping):
        named = dict(models)
        for label, m in named.items():
            if not isinstance(m, StochasticSway):
                raise TypeError(f"models[{label!r}] must be a stochastic sway model")
    else:
        raise TypeError(
            f"models must be a stochastic sway model or a mapping of them, got "
            f"{type(models).__name__}"
        )
    if not named:
        raise ValueError("invalid `models`: empty")
    if omega_rad_per_s is None:
        w = default_omegas(list(named.values()))
    else:
        w = float_array("psd_figure", "omega_rad_per_s", omega_rad_per_s, 1)
        if np.any(w <= 0.0):
            raise ValueError("invalid `omega_rad_per_s`: every ω must be > 0 (log axis)")
    fig, axis = figure_and_axes(ax, (7.0, 4.5))
    for label, m in named.items():
        var = m.stationary_variance_m2
        axis.loglog(w, m.psd(w), label=f"{label} (σ = {math.sqrt(var):.3g} m)")
    axis.set_xlabel("circular frequency $\\omega$ [rad/s]")
    axis.set_ylabel("$S_{v_0}(\\omega)$ [m² s] (two-sided)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend()
    return fig
