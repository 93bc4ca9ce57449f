"""The common interface of travel profiles (docs/model §11): one piecewise cubic L(t)."""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import fields
from typing import TYPE_CHECKING, Any, ClassVar, overload

import numpy as np
from numpy.typing import ArrayLike

from cablers._html import HtmlRepr
from cablers._pieces import (
    FloatArray,
    PiecewiseCubic,
    ReadOnlyState,
    positive,
    real,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


class TravelProfile(ReadOnlyState, HtmlRepr, abc.ABC):
    """A cable length L(t) [m]: the common interface of every travel profile.

    Subclasses are frozen dataclasses; their piecewise cubic is built (and their fields checked)
    on construction. In Jupyter a profile shows as a table of its fields with their units
    (``_repr_html_``).
    """

    #: The profile's name in run files (``[travel] kind = "..."``).
    kind: ClassVar[str]
    #: Constructor argument → attribute, where they differ (empty: the dataclass fields).
    _ALIASES: ClassVar[dict[str, str]] = {}
    _curve: PiecewiseCubic

    # -- construction -----------------------------------------------------------------------

    def __post_init__(self) -> None:
        self._check_fields()
        breaks, coefficients = self._build()
        curve = PiecewiseCubic(breaks, coefficients, owner=type(self).__name__, note=self._note())
        object.__setattr__(self, "_curve", curve)

    @abc.abstractmethod
    def _check_fields(self) -> None:
        """Check (and normalise to float) the fields; raise TypeError/ValueError."""

    @abc.abstractmethod
    def _build(self) -> tuple[FloatArray, FloatArray]:
        """(breaks (K + 1,), coefficients (K, 4))."""

    def _note(self) -> str:
        return " (from the start of the run on)"

    # -- the representation -----------------------------------------------------------------

    def pieces(self) -> tuple[FloatArray, FloatArray]:
        """The piecewise cubic L(t): (breakpoints_s (K + 1,), coefficients (K, 4)).

        Returns
        -------
        breakpoints_s : (K + 1,) float64 array [s]
            Strictly increasing; t₀ = 0 and t_K = ``inf`` except for :class:`Tabulated` (its
            first and last sample times).
        coefficients : (K, 4) float64 array
            (c₀ [m], c₁ [m/s], c₂ [m/s²], c₃ [m/s³]) of each piece: on [t_k, t_{k+1}),
            L(t) = c₀ + c₁τ + c₂τ² + c₃τ³ with τ = t − t_k.

        Both arrays are read-only copies.
        """
        return self._curve.pieces()

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        """The finite breakpoints t₀, t₁, … [s] (where the jerk may change)."""
        return self._curve.finite_breakpoints()

    @property
    def domain_s(self) -> tuple[float, float]:
        """[t₀, t_K], the interval on which L(t) is defined [s]: (0, inf) except for
        :class:`Tabulated` (its samples' interval)."""
        return self._curve.domain

    # -- evaluation -------------------------------------------------------------------------

    @overload
    def length_m(self, t_s: float) -> float: ...
    @overload
    def length_m(self, t_s: FloatArray | Sequence[float]) -> FloatArray: ...
    def length_m(self, t_s: ArrayLike) -> float | FloatArray:
        """Cable length L(t) [m] at time(s) t [s] (a float for a scalar t, else an array)."""
        result: float | FloatArray = self._curve.evaluate(t_s, 0)
        return result

    @overload
    def speed_m_per_s(self, t_s: float) -> float: ...
    @overload
    def speed_m_per_s(self, t_s: FloatArray | Sequence[float]) -> FloatArray: ...
    def speed_m_per_s(self, t_s: ArrayLike) -> float | FloatArray:
        """Travel speed V(t) = dL/dt [m/s] (> 0: the car goes down)."""
        result: float | FloatArray = self._curve.evaluate(t_s, 1)
        return result

    @overload
    def acceleration_m_per_s2(self, t_s: float) -> float: ...
    @overload
    def acceleration_m_per_s2(self, t_s: FloatArray | Sequence[float]) -> FloatArray: ...
    def acceleration_m_per_s2(self, t_s: ArrayLike) -> float | FloatArray:
        """Travel acceleration a(t) = d²L/dt² [m/s²]."""
        result: float | FloatArray = self._curve.evaluate(t_s, 2)
        return result

    @overload
    def jerk_m_per_s3(self, t_s: float) -> float: ...
    @overload
    def jerk_m_per_s3(self, t_s: FloatArray | Sequence[float]) -> FloatArray: ...
    def jerk_m_per_s3(self, t_s: ArrayLike) -> float | FloatArray:
        """Jerk d³L/dt³ [m/s³] (piecewise constant; at a breakpoint, the next piece's value)."""
        result: float | FloatArray = self._curve.evaluate(t_s, 3)
        return result

    def extremes(
        self, t0_s: float, t1_s: float, derivative: int = 0
    ) -> tuple[tuple[float, float], tuple[float, float]]:
        """((min, t_min), (max, t_max)) of L (``derivative`` 0), V (1), a (2) or the jerk (3)
        over t0 ≤ t ≤ t1 (in s), exactly: each cubic at its ends and at the roots of its derivative."""
        a = real(type(self).__name__, "extremes.t0_s", t0_s)
        b = real(type(self).__name__, "extremes.t1_s", t1_s)
        if b < a:
            raise ValueError(f"invalid `t1_s` = {b}: must be ≥ t0_s = {a}")
        if derivative not in (0, 1, 2, 3):
            raise ValueError(f"invalid `derivative` = {derivative}: must be 0, 1, 2 or 3")
        lo, hi = self._curve.extremes(a, b, derivative)
        return lo, hi

    # -- validation against a run -----------------------------------------------------------

    def check_run(
        self, duration_s: float, building_height_m: float, gravity_m_per_s2: float
    ) -> None:
        """Check the profile over a run [0, duration_s]; ``ValueError`` if it does not fit.

        Parameters
        ----------
        duration_s : float
            End of the run t_end [s] (> 0).
        building_height_m : float
            Height of the host structure Z₀ [m]: 0 < L(t) < Z₀ is required on [0, t_end].
        gravity_m_per_s2 : float
            Gravitational acceleration g [m/s²]: |a(t)| < g is required on [0, t_end].

        Raises
        ------
        ValueError
            The samples of a :class:`Tabulated` profile do not cover [0, t_end]; L(t) leaves
            (0, Z₀) (the message gives the first time it does and the length there); |a(t)| ≥ g
            (with the time). The extremes are exact (the cubics' critical points), not sampled.
        """
        name = type(self).__name__
        t_end = positive(name, "check_run.duration_s", duration_s)
        z0 = positive(name, "check_run.building_height_m", building_height_m)
        g = positive(name, "check_run.gravity_m_per_s2", gravity_m_per_s2)
        lo, hi = self.domain_s
        if lo > 0.0 or hi < t_end:
            raise ValueError(
                f"invalid `{name}.times_s` covering [{lo}, {hi}] s: the samples must cover the "
                f"run [0, duration_s = {t_end}] s (a tabulated profile is not extrapolated)"
            )
        exit_ = self._curve.first_exit(0.0, t_end, 0.0, z0)
        if exit_ is not None:
            t, length = exit_
            raise ValueError(
                f"invalid `travel` ({self!r}): the cable length L = {length:.9g} m at "
                f"t = {t:.9g} s leaves (0, building_height_m = {z0}) m; the run is "
                f"[0, duration_s = {t_end}] s"
            )
        (a_min, t_min), (a_max, t_max) = self._curve.extremes(0.0, t_end, 2)
        a_abs, t_a = (a_max, t_max) if abs(a_max) >= abs(a_min) else (a_min, t_min)
        if abs(a_abs) >= g:
            raise ValueError(
                f"invalid `{self._acceleration_field(t_a)}`: the travel acceleration "
                f"a = {a_abs:.9g} m/s² at t = {t_a:.9g} s must satisfy |a| < "
                f"gravity_m_per_s2 = {g} m/s² ({self!r})"
            )

    def _acceleration_field(self, t_s: float) -> str:
        """The field responsible for the acceleration at t (for error messages)."""
        return "travel"

    # -- plotting and serialisation ---------------------------------------------------------

    def plot(self, t_end_s: float, ax: Axes | None = None) -> Figure:
        """A figure of the profile from 0 to ``t_end_s`` [s].

        Parameters
        ----------
        t_end_s : float
            End of the plotted interval [s] (> 0).
        ax : matplotlib Axes, optional
            Draw L(t) only, on this axes. Without it a new figure (no ``pyplot``, no global
            state) gets three panels: L [m], V [m/s] and a [m/s²], the breakpoints marked.

        Returns
        -------
        matplotlib.figure.Figure
            The new figure, or the one holding ``ax``.
        """
        from cablers.figures.travel import travel_figure

        return travel_figure(self, t_end_s, ax)

    @classmethod
    def _arguments(cls) -> dict[str, str]:
        """Constructor argument → attribute."""
        if cls._ALIASES:
            return dict(cls._ALIASES)
        return {f.name: f.name for f in fields(cls) if f.init}  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        """The profile as a plain dict of its constructor arguments and ``kind`` (for run
        files; inverse: :func:`travel_from_dict`)."""
        out: dict[str, Any] = {"kind": self.kind}
        for argument, attribute in self._arguments().items():
            value = getattr(self, attribute)
            out[argument] = value.tolist() if isinstance(value, np.ndarray) else value
        return out

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={getattr(self, a)!r}" for k, a in self._arguments().items())
        return f"{type(self).__name__}({args})"


def checked_length(owner: str, name: str, value: Any) -> float:
    """A cable length [m] of a profile: finite and > 0."""
    return positive(owner, name, value)
