"""The exceedance result and its entry point (docs/model §13)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablers._checks import check_params as _check_params
from cablers._checks import real as _real
from cablers.exceedance._common import (
    MIN_DESIGN_PROBABILITY,
    Clumping,
    Estimate,
    _check_levels,
)
from cablers.exceedance.bandwidth import _bandwidth
from cablers.exceedance.counts import CrossingCounts
from cablers.exceedance.responses import _check_response, linear_response
from cablers.exceedance.rice import _Curves, _curves, _Moments
from cablers.results import FloatArray, ReadOnlyArrays


@dataclass(frozen=True)
class ExceedanceResult(ReadOnlyArrays):
    """Crossing rates and first-passage probabilities of one response (docs/model §13).

    The estimates (docs/model §13), with P₀ = P(|y(0)| > b) (0 when starting from rest below b):

    - ``"poisson"``: P_f(t) = 1 − (1 − P₀) exp(−E[N(t)]).
    - ``"vanmarcke"`` (E. H. Vanmarcke, On the distribution of the first-passage time for
      normal stationary random processes, J. Appl. Mech. 42 (1975) 215–220, with his empirical
      δ_e = δ^1.2): P_f(t) = 1 − (1 − P₀) exp(−∫₀ᵗ α ds), with the hazard summed over the
      barriers α = Σ_± ν_± [1 − exp(−c δ_e r_±)] / [1 − exp(−r_±²/2)], where ν₊ is the
      up-crossing rate of b, ν₋ the down-crossing rate of −b, r_± = (b ∓ μ_y)/σ_y, and
      c = √(π/2) two-sided (Vanmarcke's double barrier) or c = √(2π) one-sided (ν₊ only).
      For a zero-mean stationary process this is exactly Vanmarcke's
      α = 2ν₀ e^{−r²/2} [1 − exp(−√(π/2) δ_e r)] / [1 − e^{−r²/2}], ν₀ = σ_ẏ/(2πσ_y).
      δ(t) = √(1 − λ₁²/(λ₀λ₂)), λ_i = ∫|ω|^i S_y(ω) dω, is the bandwidth of the stationary
      spectrum of y with the coefficients frozen at L(t) (the lateral, EA-free linear system;
      the λ_i in closed form from its poles and residues), while ν and r come from the actual,
      time-varying moments. The factor exceeds 1 for r ≲ 1 and grows as 2cδ_e/r when the mean
      reaches a barrier (r is floored at 1e-3); the upper bound then caps P_f. It is an
      estimate: the frozen spectrum is narrower than that of a transient, so it tends to
      over-correct (too low P_f) on a short passage through resonance.

    Quadrature: between output times, z = (b ∓ μ_y)/σ_y and ν/φ(z) are taken linear in t and
    φ(z) is integrated exactly (a product trapezoid), so a mean that sweeps through a level
    faster than σ_y per output step (a near-deterministic crossing) is still counted. Each
    interval's E[N] is floored at the rise of P(±y > b) over it, which E[N] must exceed
    (P(y(t₁) > b) ≤ P(y(t₀) > b) + E[N(t₀, t₁)]).

    Attributes
    ----------
    response, depth_m, two_sided, clumping, unit : what was computed (levels and y in ``unit``).
    t_s : (n,) times [s]; levels_m : (m,) levels b ≥ 0.
    crossing_rate_per_s : (n, m) Rice's mean rate ν of crossings (up-crossings of b, plus the
        down-crossings of −b if two-sided) [1/s].
    expected_crossings : (n, m) E[N(t)] = ∫₀ᵗ ν dt (see *Quadrature* above).
    exceedance_probability : (n, m) P(|y(t)| > b) (P(y(t) > b) if one-sided).
    first_passage_lower_bound : (n, m) max_{s≤t} P(|y(s)| > b) over the output times, a
        rigorous lower bound of P_f(t).
    first_passage_bound : (n, m) the upper bound P₀ + E[N(t)], P₀ = P(|y(0)| > b), clipped to
        ≤ 1, and raised to the lower bound where the quadrature would put it below (it never
        does by more than round-off, see above).
    first_passage_probability : (n, m) the estimate of P_f(t) chosen by ``clumping``, clipped
        into [lower bound, bound] (both are rigorous for a Gaussian y, so an estimate outside
        them is known to be wrong).
    mean_y, std_y, mean_ydot, std_ydot, correlation : (n,) the moments of (y, ẏ).
    bandwidth : (n,) Vanmarcke's δ(t) (``clumping="vanmarcke"``), else ``None``.
    monte_carlo : optional :class:`CrossingCounts` of the same response and levels.
    """

    response: str
    depth_m: float | None
    two_sided: bool
    clumping: str
    unit: str
    t_s: FloatArray
    levels_m: FloatArray
    crossing_rate_per_s: FloatArray
    expected_crossings: FloatArray
    exceedance_probability: FloatArray
    first_passage_lower_bound: FloatArray
    first_passage_bound: FloatArray
    first_passage_probability: FloatArray
    mean_y: FloatArray
    std_y: FloatArray
    mean_ydot: FloatArray
    std_ydot: FloatArray
    correlation: FloatArray
    bandwidth: FloatArray | None = None
    monte_carlo: CrossingCounts | None = None
    _moments: _Moments | None = field(default=None, repr=False, compare=False)

    def _curves(self, levels: FloatArray) -> _Curves:
        assert self._moments is not None
        return _curves(
            self._moments, self.t_s, levels, self.two_sided, self.clumping, self.bandwidth
        )

    def final_probability(
        self, levels_m: ArrayLike, estimate: Estimate = "probability"
    ) -> FloatArray:
        """P_f over the whole run (the estimate, or the upper ``"bound"``) at any levels."""
        levels = _check_levels(levels_m)
        curves = self._curves(levels)
        if estimate not in ("probability", "bound"):
            raise ValueError(f"invalid `estimate` = {estimate!r}: 'probability' or 'bound'")
        values = curves.probability if estimate == "probability" else curves.upper
        return np.asarray(values[-1])

    def design_level(self, probability: float, estimate: Estimate = "probability") -> float:
        """The level b whose first-passage probability over the run equals ``probability``.

        ``estimate="probability"`` uses :attr:`first_passage_probability`'s estimate,
        ``"bound"`` the upper bound (a conservative level). Found by a scan for the highest
        level where the curve falls through ``probability``, then ``scipy.optimize.brentq``.

        Raises ``ValueError`` if ``probability`` is not in (0, 1), is below
        ``MIN_DESIGN_PROBABILITY`` (the curves resolve tails to |b ∓ μ_y| < 20 σ_y only), or no
        level reaches it.
        """
        from scipy.optimize import brentq

        p = _real("probability", probability)
        if not (0.0 < p < 1.0):
            raise ValueError(f"invalid `probability` = {p}: must lie in (0, 1)")
        if p < MIN_DESIGN_PROBABILITY:
            raise ValueError(
                f"invalid `probability` = {p}: below {MIN_DESIGN_PROBABILITY:g} the Gaussian "
                "tails are not resolved (levels beyond 20 σ_y are not integrated)"
            )
        assert self._moments is not None
        mo = self._moments
        scale = float(np.max(np.abs(mo.mean_y) + np.sqrt(np.maximum(mo.var_y, 0.0))))
        if scale == 0.0:
            raise ValueError(
                f"the response {self.response!r} is identically 0: no level has "
                f"first-passage probability {p}"
            )
        top = float(np.max(np.abs(mo.mean_y) + 12.0 * np.sqrt(np.maximum(mo.var_y, 0.0))))
        grid = np.linspace(0.0, top, 49)
        values = self.final_probability(grid, estimate)
        while values[-1] >= p and top < 1e6 * scale:
            top *= 2.0
            grid = np.linspace(0.0, top, 49)
            values = self.final_probability(grid, estimate)
        if values[0] < p:
            raise ValueError(
                f"no level has first-passage probability {p}: the largest ({estimate}) is "
                f"{values[0]:.6g}, at b = 0"
            )
        above = np.flatnonzero(values >= p)
        i = int(above[-1])
        if i + 1 >= grid.size:
            raise ValueError(
                f"no level up to {top:.6g} {self.unit} has first-passage probability as low as {p}"
            )

        def f(b: float) -> float:
            return float(self.final_probability(np.array([b]), estimate)[0]) - p

        return float(brentq(f, grid[i], grid[i + 1], xtol=1e-12 * top, rtol=1e-12))

    def with_monte_carlo(self, counts: CrossingCounts) -> ExceedanceResult:
        """A copy holding Monte Carlo ``counts`` of the same response, levels and counting."""
        if counts.response and counts.response != self.response:
            raise ValueError(
                f"the counts are of {counts.response!r}, this result of {self.response!r}"
            )
        if counts.two_sided != self.two_sided:
            raise ValueError(
                f"the counts are {'two' if counts.two_sided else 'one'}-sided, this result "
                f"{'two' if self.two_sided else 'one'}-sided"
            )
        if counts.levels_m.shape != self.levels_m.shape or not np.allclose(
            counts.levels_m, self.levels_m, rtol=1e-12, atol=0.0
        ):
            raise ValueError("the counts are at other levels than this result")
        return dataclasses.replace(self, monte_carlo=counts)

    def to_xarray(self) -> Any:
        """An xarray Dataset over (t_s, level_m); units and settings in ``attrs``."""
        import xarray as xr

        both = ("t_s", "level_m")
        unit = self.unit
        data: dict[str, Any] = {
            "crossing_rate_per_s": (both, self.crossing_rate_per_s, {"units": "1/s"}),
            "expected_crossings": (both, self.expected_crossings, {"units": "-"}),
            "exceedance_probability": (both, self.exceedance_probability, {"units": "-"}),
            "first_passage_lower_bound": (both, self.first_passage_lower_bound, {"units": "-"}),
            "first_passage_bound": (both, self.first_passage_bound, {"units": "-"}),
            "first_passage_probability": (both, self.first_passage_probability, {"units": "-"}),
            "mean_y": ("t_s", self.mean_y, {"units": unit}),
            "std_y": ("t_s", self.std_y, {"units": unit}),
            "mean_ydot": ("t_s", self.mean_ydot, {"units": f"{unit}/s"}),
            "std_ydot": ("t_s", self.std_ydot, {"units": f"{unit}/s"}),
            "correlation": ("t_s", self.correlation, {"units": "-"}),
        }
        if self.bandwidth is not None:
            data["bandwidth"] = ("t_s", self.bandwidth, {"units": "-"})
        return xr.Dataset(
            data,
            coords={
                "t_s": ("t_s", self.t_s, {"units": "s"}),
                "level_m": ("level_m", self.levels_m, {"units": unit}),
            },
            attrs={
                "response": self.response,
                "depth_m": "" if self.depth_m is None else self.depth_m,
                "two_sided": int(self.two_sided),
                "clumping": self.clumping,
            },
        )

    def figure(self, counts: CrossingCounts | None = None) -> Any:
        """(a) P_f(t) (solid) with its bound (dashed) per level; (b) P_f over the run against
        the level, with the Monte Carlo fractions and their intervals if ``counts`` (or
        :attr:`monte_carlo`) is given. Returns a matplotlib ``Figure``."""
        from cablers.figures.exceedance import result_figure

        return result_figure(self, counts if counts is not None else self.monte_carlo)


def comparison_table(results: Sequence[ExceedanceResult], counts: CrossingCounts) -> str:
    """A Markdown table of the estimates over the run against Monte Carlo, per level: E[N]
    (Rice) and the Monte Carlo mean count ± its standard error, P_f from Monte Carlo with its
    interval, then P_f of each result (e.g. Poisson and Vanmarcke) and the bound."""
    if not results:
        raise ValueError("comparison_table needs at least one ExceedanceResult")
    for r in results:
        r.with_monte_carlo(counts)  # same response, levels and counting
    ref = results[0]
    unit = ref.unit
    pct = f"{100 * counts.confidence:g} %"
    head = [f"level [{unit}]", "E[N] Rice", "E[N] MC ± SE", f"P_f MC [{pct}]"]
    head += [f"P_f {r.clumping}" for r in results] + ["bound"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for j, b in enumerate(ref.levels_m):
        lo, hi = counts.first_passage_ci[j]
        cells = [
            f"{b:.4g}",
            f"{ref.expected_crossings[-1, j]:.4g}",
            f"{counts.mean_count[j]:.4g} ± {counts.mean_count_stderr[j]:.2g}",
            f"{counts.first_passage_probability[j]:.4g} [{lo:.3g}, {hi:.3g}]",
        ]
        cells += [f"{r.first_passage_probability[-1, j]:.4g}" for r in results]
        cells.append(f"{ref.first_passage_bound[-1, j]:.4g}")
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def exceedance(
    moment_solution: Any,
    response: str,
    levels_m: ArrayLike,
    *,
    depth_m: float | None = None,
    two_sided: bool = True,
    clumping: Clumping = "poisson",
) -> ExceedanceResult:
    """Crossing rates, expected crossings and first-passage probabilities (docs/model §13).

    The rates are integrated between the solution's output times (see
    :class:`ExceedanceResult`): pass a grid that resolves the response's oscillation and the
    growth of its variance (e.g. ``t_eval_s`` every 0.05 s). Needs SciPy.

    Parameters
    ----------
    moment_solution : a :class:`cablers.MomentSolution` (or any Gaussian result with ``t_s``,
        ``mean``, ``cov``, ``labels`` and ``params``, e.g. a MonteCarloResult's statistics).
    response : one of :func:`responses` (``moment_solution.params``).
    levels_m : levels b ≥ 0, in the response's unit.
    depth_m : depth x below the top [m] for ``"rope"``; 0 < x ≤ L(t) at every output time.
    two_sided : count |y| > b (up-crossings of b and down-crossings of −b); else y > b.
    clumping : ``"poisson"`` or ``"vanmarcke"`` (see :class:`ExceedanceResult`).

    Raises
    ------
    ValueError : unknown response (the valid ones are listed), ``depth_m`` outside (0, L(t)]
        at some output time (named), negative or non-finite levels, unknown ``clumping``, or a
        solution without the velocity components the response needs.
    TypeError : not a Gaussian solution.
    """
    for attr in ("t_s", "mean", "cov", "labels"):
        if not hasattr(moment_solution, attr):
            raise TypeError(
                "exceedance needs a Gaussian solution with t_s, mean, cov and labels (a "
                f"cablers.MomentSolution), got {type(moment_solution).__name__} without "
                f"`{attr}`"
            )
    params = getattr(moment_solution, "params", None)
    if params is None:
        raise ValueError("this solution was built without its params; the response is unknown")
    _check_params(params)
    if clumping not in ("poisson", "vanmarcke"):
        raise ValueError(f"invalid `clumping` = {clumping!r}: must be 'poisson' or 'vanmarcke'")
    if not isinstance(two_sided, bool | np.bool_):
        raise TypeError(f"two_sided must be a bool, got {type(two_sided).__name__}")
    name = _check_response(params, response)
    levels = _check_levels(levels_m)
    t_s = np.asarray(moment_solution.t_s, dtype=np.float64)
    mean = np.asarray(moment_solution.mean, dtype=np.float64)
    cov = np.asarray(moment_solution.cov, dtype=np.float64)
    lin = linear_response(params, name, t_s, depth_m=depth_m, labels=moment_solution.labels)
    h, g = lin.h, lin.velocity
    sh = np.einsum("tij,tj->ti", cov, h)
    sg = np.einsum("tij,tj->ti", cov, g)
    mo = _Moments(
        mean_y=np.einsum("ti,ti->t", h, mean),
        var_y=np.maximum(np.einsum("ti,ti->t", h, sh), 0.0),
        mean_v=np.einsum("ti,ti->t", g, mean),
        var_v=np.maximum(np.einsum("ti,ti->t", g, sg), 0.0),
        cov_yv=np.einsum("ti,ti->t", g, sh),
    )
    delta = _bandwidth(params, lin) if clumping == "vanmarcke" else None
    curves = _curves(mo, t_s, levels, bool(two_sided), clumping, delta)
    std_y, std_v = np.sqrt(mo.var_y), np.sqrt(mo.var_v)
    pos = (std_y > 0) & (std_v > 0)
    corr = np.clip(np.where(pos, mo.cov_yv, 0.0) / np.where(pos, std_y * std_v, 1.0), -1.0, 1.0)
    return ExceedanceResult(
        response=name,
        depth_m=lin.depth_m,
        two_sided=bool(two_sided),
        clumping=clumping,
        unit=lin.unit,
        t_s=t_s,
        levels_m=levels,
        crossing_rate_per_s=curves.rate,
        expected_crossings=curves.expected,
        exceedance_probability=curves.pointwise,
        first_passage_lower_bound=curves.lower,
        first_passage_bound=curves.upper,
        first_passage_probability=curves.probability,
        mean_y=mo.mean_y,
        std_y=std_y,
        mean_ydot=mo.mean_v,
        std_ydot=std_v,
        correlation=np.asarray(corr),
        bandwidth=delta,
        _moments=mo,
    )
