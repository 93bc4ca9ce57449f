"""Monte Carlo crossing counts and first passages (docs/model §13)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablers._checks import float_array as _float_array
from cablers.exceedance._common import (
    _check_levels,
)
from cablers.results import FloatArray, ReadOnlyArrays


def _clopper_pearson(k: FloatArray, n: int, confidence: float) -> FloatArray:
    from scipy.stats import beta

    alpha = 1.0 - confidence
    lo = np.where(k > 0, beta.ppf(alpha / 2, np.maximum(k, 1), n - k + 1), 0.0)
    hi = np.where(k < n, beta.ppf(1 - alpha / 2, k + 1, np.maximum(n - k, 1)), 1.0)
    return np.stack([lo, hi], axis=-1)


@dataclass(frozen=True)
class CrossingCounts(ReadOnlyArrays):
    """Crossing counts and first passages of one response over Monte Carlo paths.

    Counting rule (the same as :func:`exceedance`): a step (t_k, t_{k+1}] holds an up-crossing of
    b if y_k ≤ b < y_{k+1}; ``two_sided`` also counts the down-crossings of −b
    (y_k ≥ −b > y_{k+1}). A path's first passage is the first time with y > b (|y| > b if
    two-sided), t = 0 included, interpolated linearly inside the step.

    Attributes
    ----------
    response, depth_m, two_sided : what was counted.
    levels_m : (m,) levels b.
    n_paths : number of paths.
    mean_count : (m,) mean number of crossings over the run; ``mean_count_stderr`` its standard
        error (sample std / √n_paths).
    first_passage_probability : (m,) fraction of paths that exceeded b at some time.
    first_passage_ci : (m, 2) its Clopper–Pearson (binomial) interval at ``confidence``.
    first_passage_times_s : (n_paths, m) time of the first passage, NaN if none.
    t_s, mean_cumulative_count : optional (n,) times [s] and (n, m) mean number of crossings up
        to each time.
    paths : optional (n_paths, n) the response at ``t_s`` per path (from
        :func:`cablers.monte_carlo` with ``store_crossing_paths=True``).

    From :func:`cablers.monte_carlo` (``crossings=``) the crossings are counted on every RK4
    step, in Rust; ``t_s`` are then the output times and ``mean_cumulative_count`` the mean
    count up to each of them.
    """

    response: str
    depth_m: float | None
    two_sided: bool
    levels_m: FloatArray
    n_paths: int
    mean_count: FloatArray
    mean_count_stderr: FloatArray
    first_passage_probability: FloatArray
    first_passage_ci: FloatArray
    first_passage_times_s: FloatArray
    confidence: float = 0.95
    t_s: FloatArray | None = None
    mean_cumulative_count: FloatArray | None = None
    paths: FloatArray | None = None

    def errorbar(self, ax: Any) -> None:
        """Draw the first-passage fractions with their interval at the levels on the matplotlib
        axes ``ax`` (the Monte Carlo points of the P_f panels)."""
        p, ci = self.first_passage_probability, self.first_passage_ci
        ax.errorbar(
            self.levels_m,
            p,
            yerr=[p - ci[:, 0], ci[:, 1] - p],
            fmt="o",
            color="#d62728",
            label=f"Monte Carlo ({self.n_paths} paths)",
        )

    @classmethod
    def from_paths(
        cls,
        t_s: ArrayLike,
        paths: ArrayLike,
        levels_m: ArrayLike,
        *,
        two_sided: bool = True,
        response: str = "",
        depth_m: float | None = None,
        confidence: float = 0.95,
    ) -> CrossingCounts:
        """Count the crossings of sampled paths ``paths`` (n_paths, n) on the times ``t_s`` (n,)."""
        t = _float_array("t_s", t_s, 1)
        y = _float_array("paths", paths, 2)
        levels = _check_levels(levels_m)
        if y.shape[1] != t.size:
            raise ValueError(f"`paths` has {y.shape[1]} columns for {t.size} times")
        n = y.shape[0]
        counts = np.empty((n, levels.size))
        cumulative = np.zeros((t.size, levels.size))
        first = np.full((n, levels.size), np.nan)
        for j, b in enumerate(levels):
            steps = (y[:, :-1] <= b) & (y[:, 1:] > b)
            if two_sided:
                steps = steps | ((y[:, :-1] >= -b) & (y[:, 1:] < -b))
            counts[:, j] = steps.sum(axis=1)
            cumulative[1:, j] = np.cumsum(steps.mean(axis=0))
            above = (np.abs(y) > b) if two_sided else (y > b)
            hit = above.any(axis=1)
            k = np.argmax(above, axis=1)
            times = np.where(hit, t[k], np.nan)
            inner = hit & (k > 0)
            rows = np.flatnonzero(inner)
            kk = k[rows]
            y0, y1 = y[rows, kk - 1], y[rows, kk]
            barrier = np.where(y1 > b, b, -b)
            frac = np.clip((barrier - y0) / np.where(y1 != y0, y1 - y0, 1.0), 0.0, 1.0)
            times[rows] = t[kk - 1] + frac * (t[kk] - t[kk - 1])
            first[:, j] = times
        hits = np.sum(np.isfinite(first), axis=0).astype(np.float64)
        stderr = (
            counts.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(levels.size, np.nan)
        )
        return cls(
            response=response,
            depth_m=depth_m,
            two_sided=bool(two_sided),
            levels_m=levels,
            n_paths=n,
            mean_count=counts.mean(axis=0),
            mean_count_stderr=stderr,
            first_passage_probability=hits / n,
            first_passage_ci=_clopper_pearson(hits, n, confidence),
            first_passage_times_s=first,
            confidence=confidence,
            t_s=t,
            mean_cumulative_count=cumulative,
        )
