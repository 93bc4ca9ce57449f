"""Travel profiles: the cable length L(t) as one piecewise cubic (docs/model §11).

The car's motion enters the model through L(t), V(t) = L̇ and a(t) = L̈ (V > 0: the car goes
down and the cable lengthens). Every profile here is, and is evaluated as, **one piecewise cubic**:
:meth:`~cablers.travel.TravelProfile.pieces` returns

``breakpoints_s``
    (K + 1,) float64, t₀ < t₁ < … < t_K [s];
``coefficients``
    (K, 4) float64, (c₀, c₁, c₂, c₃) of each piece [m, m/s, m/s², m/s³],

with L(t) = c₀ + c₁ τ + c₂ τ² + c₃ τ³, τ = t − t_k on [t_k, t_{k+1}), the last piece holding up
to t_K. A profile is defined on [t₀, t_K]: t₀ = 0 (the start of the run) and t_K = ``inf`` (the
last piece extends to +∞) for every profile except :class:`Tabulated`, whose pieces span its
samples, t₀ the first and t_K the last sample time. Evaluating outside [t₀, t_K] is a
``ValueError`` (nothing is extrapolated); :meth:`~cablers.travel.TravelProfile.check_run` requires the run
[0, duration] inside. The jerk changes at the breakpoints, so a solver must step exactly
onto each finite breakpoint. ``length_m``, ``speed_m_per_s`` and ``acceleration_m_per_s2``
evaluate the same pieces with the same formula as the Rust core (c₀ + c₁τ + c₂ττ + c₃τττ).

Profiles
--------
:class:`ConstantSpeed`, :class:`ConstantAcceleration` (L₀ + V t + a t²/2, the paper's and the
scalar :class:`~cablers.Params` fields), :class:`Parked`, :class:`Trip` (the seven-phase
jerk-limited S-curve and its reduced forms), :class:`Journey` (trips and :class:`Dwell` s one
after the other) and :class:`Tabulated` (a C² not-a-knot cubic spline through samples).

Constructing a profile checks its own fields (``TypeError`` for a wrong type, ``ValueError``
naming the field, its value and the rule). What depends on the run — L(t) inside (0, Z₀), |a| < g,
the samples covering the run — is checked by :meth:`~cablers.travel.TravelProfile.check_run`, exactly (extremes of
the cubics from the roots of their derivatives, not sampled). Nothing is ever clipped.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, overload

import numpy as np
from numpy.typing import ArrayLike

from cablers._pieces import (
    FloatArray,
    PiecewiseCubic,
    ReadOnlyState,
    concatenate,
    float_array,
    non_negative,
    not_a_knot_spline,
    positive,
    real,
    same_length,
    strictly_increasing,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "ConstantAcceleration",
    "ConstantSpeed",
    "Dwell",
    "Journey",
    "Parked",
    "Tabulated",
    "TravelProfile",
    "Trip",
    "travel_from_dict",
]


class TravelProfile(ReadOnlyState, abc.ABC):
    """A cable length L(t) [m]: the common interface of every travel profile.

    Subclasses are frozen dataclasses; their piecewise cubic is built (and their fields checked)
    on construction.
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
        from matplotlib.figure import Figure

        name = type(self).__name__
        t_end = positive(name, "plot.t_end_s", t_end_s)
        lo, hi = self.domain_s
        t0, t1 = max(0.0, lo), min(t_end, hi)
        if t1 <= t0:
            raise ValueError(
                f"invalid `t_end_s` = {t_end}: {name} is defined on [{lo}, {hi}] s only"
            )
        marks = [b for b in self.breakpoints_s if t0 < b < t1]
        t = np.union1d(np.linspace(t0, t1, 2001), marks)
        if ax is not None:
            fig = ax.get_figure()
            if not isinstance(fig, Figure):
                raise TypeError("ax must belong to a matplotlib Figure")
            ax.plot(t, self.length_m(t), label=name)
            ax.set_xlabel("time $t$ [s]")
            ax.set_ylabel("cable length $L$ [m]")
            return fig
        fig = Figure(figsize=(7.0, 6.0), layout="constrained")
        axes = fig.subplots(3, 1, sharex=True)
        curves = (
            (self.length_m(t), "$L$ [m]"),
            (self.speed_m_per_s(t), "$V$ [m/s]"),
            (self.acceleration_m_per_s2(t), "$a$ [m/s²]"),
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


def _length(owner: str, name: str, value: Any) -> float:
    return positive(owner, name, value)


# ---------------------------------------------------------------------------------------------
# Simple profiles
# ---------------------------------------------------------------------------------------------


# The evaluation methods are called ``length_m``, ``speed_m_per_s`` and ``acceleration_m_per_s2``,
# so the simple profiles take those names as constructor arguments (as in Params and run files)
# but store them under other attribute names: ``ConstantSpeed(58.66, speed_m_per_s=2.5)`` has
# ``.constant_speed_m_per_s`` and ``.speed_m_per_s(t)``.


@dataclass(frozen=True, init=False, repr=False)
class ConstantAcceleration(TravelProfile):
    """L(t) = L₀ + V t + a t²/2: the profile of the scalar :class:`~cablers.Params` fields.

    One piece at t₀ = 0 with coefficients (L₀, V, a/2, 0), extending to +∞.

    Parameters
    ----------
    initial_length_m : float
        L(0) = L₀ [m] (> 0).
    speed_m_per_s : float
        V(0) [m/s] (> 0: down, < 0: up); stored as :attr:`initial_speed_m_per_s`.
    acceleration_m_per_s2 : float
        Constant a [m/s²]; stored as :attr:`constant_acceleration_m_per_s2`.
    """

    kind: ClassVar[str] = "constant_acceleration"
    _ALIASES: ClassVar[dict[str, str]] = {
        "initial_length_m": "initial_length_m",
        "speed_m_per_s": "initial_speed_m_per_s",
        "acceleration_m_per_s2": "constant_acceleration_m_per_s2",
    }

    #: L(0) = L₀ [m].
    initial_length_m: float
    #: V(0) [m/s] (the ``speed_m_per_s`` argument).
    initial_speed_m_per_s: float
    #: The constant a [m/s²] (the ``acceleration_m_per_s2`` argument).
    constant_acceleration_m_per_s2: float

    def __init__(
        self, initial_length_m: float, speed_m_per_s: float, acceleration_m_per_s2: float
    ) -> None:
        n = type(self).__name__
        object.__setattr__(
            self, "initial_length_m", _length(n, "initial_length_m", initial_length_m)
        )
        object.__setattr__(self, "initial_speed_m_per_s", real(n, "speed_m_per_s", speed_m_per_s))
        object.__setattr__(
            self,
            "constant_acceleration_m_per_s2",
            real(n, "acceleration_m_per_s2", acceleration_m_per_s2),
        )
        self.__post_init__()

    def _check_fields(self) -> None:
        pass  # checked in __init__

    def _build(self) -> tuple[FloatArray, FloatArray]:
        return np.array([0.0, math.inf]), np.array(
            [
                [
                    self.initial_length_m,
                    self.initial_speed_m_per_s,
                    0.5 * self.constant_acceleration_m_per_s2,
                    0.0,
                ]
            ]
        )

    def _acceleration_field(self, t_s: float) -> str:
        return "ConstantAcceleration.acceleration_m_per_s2"


@dataclass(frozen=True, init=False, repr=False)
class ConstantSpeed(TravelProfile):
    """L(t) = L₀ + V t (the paper's run): one piece (L₀, V, 0, 0) at t₀ = 0.

    Parameters
    ----------
    initial_length_m : float
        L(0) = L₀ [m] (> 0).
    speed_m_per_s : float
        Constant V [m/s] (> 0: down, < 0: up); stored as :attr:`constant_speed_m_per_s`.
    """

    kind: ClassVar[str] = "constant_speed"
    _ALIASES: ClassVar[dict[str, str]] = {
        "initial_length_m": "initial_length_m",
        "speed_m_per_s": "constant_speed_m_per_s",
    }

    #: L(0) = L₀ [m].
    initial_length_m: float
    #: The constant V [m/s] (the ``speed_m_per_s`` argument).
    constant_speed_m_per_s: float

    def __init__(self, initial_length_m: float, speed_m_per_s: float) -> None:
        n = type(self).__name__
        object.__setattr__(
            self, "initial_length_m", _length(n, "initial_length_m", initial_length_m)
        )
        object.__setattr__(self, "constant_speed_m_per_s", real(n, "speed_m_per_s", speed_m_per_s))
        self.__post_init__()

    def _check_fields(self) -> None:
        pass  # checked in __init__

    def _build(self) -> tuple[FloatArray, FloatArray]:
        return np.array([0.0, math.inf]), np.array(
            [[self.initial_length_m, self.constant_speed_m_per_s, 0.0, 0.0]]
        )


@dataclass(frozen=True, init=False, repr=False)
class Parked(TravelProfile):
    """The car standing still: L(t) = L for all t (V = a = 0).

    Parameters
    ----------
    length_m : float
        The cable length L [m] (> 0); stored as :attr:`parked_length_m`.
    """

    kind: ClassVar[str] = "parked"
    _ALIASES: ClassVar[dict[str, str]] = {"length_m": "parked_length_m"}

    #: The cable length L [m] (the ``length_m`` argument).
    parked_length_m: float

    def __init__(self, length_m: float) -> None:
        object.__setattr__(self, "parked_length_m", _length("Parked", "length_m", length_m))
        self.__post_init__()

    def _check_fields(self) -> None:
        pass  # checked in __init__

    def _build(self) -> tuple[FloatArray, FloatArray]:
        return np.array([0.0, math.inf]), np.array([[self.parked_length_m, 0.0, 0.0, 0.0]])


# ---------------------------------------------------------------------------------------------
# The jerk-limited trip
# ---------------------------------------------------------------------------------------------

#: A phase shorter than this fraction of its natural time scale is treated as absent (round-off
#: at the boundaries between the S-curve's forms would otherwise leave slivers of ~1e-16 s).
_SLIVER = 1e-12


def _s_curve(d: float, v: float, a: float, j: float) -> tuple[float, float, float]:
    """(T_j, T_a, T_v) of the jerk-limited rest-to-rest motion over a distance d > 0.

    T_j: each of the four jerk phases; T_a: each of the two constant-acceleration phases; T_v:
    the cruise. Four forms: full (T_a, T_v > 0); v_max reached without reaching a_max (T_a = 0);
    a_max reached without reaching v_max (T_v = 0); neither (T_a = T_v = 0).
    """
    # Acceleration from rest to a peak speed w: with a_max reached iff w ≥ a²/j.
    if v * j >= a * a:
        tj, ta = a / j, v / a - a / j
        if ta <= _SLIVER * (v / a):
            ta = 0.0
    else:
        tj, ta = math.sqrt(v / j), 0.0
    t_acc = 2.0 * tj + ta  # time to reach v from rest; distance v t_acc/2
    tv = d / v - t_acc
    if tv > _SLIVER * t_acc:
        return tj, ta, tv
    # v_max is not reached: peak speed w with w · t_acc(w) = d.
    if d >= 2.0 * a**3 / (j * j):
        # a_max reached: w² + w a²/j − a d = 0.
        w = 0.5 * (-a * a / j + math.sqrt((a * a / j) ** 2 + 4.0 * a * d))
        tj, ta = a / j, w / a - a / j
        if ta <= _SLIVER * (w / a):
            ta = 0.0
        return tj, ta, 0.0
    # Neither: d = 2 j T_j³.
    return (d / (2.0 * j)) ** (1.0 / 3.0), 0.0, 0.0


def _rest_to_rest_states(tj: float, ta: float, j: float) -> list[tuple[float, float, float]]:
    """(D, D', D'') of the acceleration half from rest at its phase boundaries 0, T_j, T_j + T_a,
    2T_j + T_a (positive direction, jerk +j, 0, −j)."""
    p0 = (0.0, 0.0, 0.0)
    acc = j * tj
    p1 = (j * tj**3 / 6.0, 0.5 * j * tj * tj, acc)
    p2 = (p1[0] + p1[1] * ta + 0.5 * acc * ta * ta, p1[1] + acc * ta, acc)
    p3 = (
        p2[0] + p2[1] * tj + 0.5 * acc * tj * tj - j * tj**3 / 6.0,
        p2[1] + acc * tj - 0.5 * j * tj * tj,
        0.0,
    )
    return [p0, p1, p2, p3]


def _trip_motion(trip: Trip, t_start: float) -> tuple[list[float], list[list[float]], float]:
    """The moving pieces of a trip starting at ``t_start``: (starts, coefficients, end time).

    The acceleration half is integrated forward from the start; the deceleration half is its
    mirror image taken from the end, L(T − τ) = L_end − s D(τ), so the trip ends exactly at
    ``end_length_m`` with V = a = 0 (the round-off of the two halves meets in the cruise).
    """
    tj, ta, tv = trip.phase_times_s
    j = trip.max_jerk_m_per_s3
    s = 1.0 if trip.end_length_m > trip.start_length_m else -1.0
    l0, l1 = trip.start_length_m, trip.end_length_m
    p = _rest_to_rest_states(tj, ta, j)
    total = 4.0 * tj + 2.0 * ta + tv
    t_end = t_start + total
    phases: list[tuple[float, float, tuple[float, float, float], float]] = [
        # (start time, duration, (L, V, a) at the start, jerk)
        (t_start, tj, (l0 + s * p[0][0], s * p[0][1], s * p[0][2]), s * j),
        (t_start + tj, ta, (l0 + s * p[1][0], s * p[1][1], s * p[1][2]), 0.0),
        (t_start + tj + ta, tj, (l0 + s * p[2][0], s * p[2][1], s * p[2][2]), -s * j),
        (t_start + 2 * tj + ta, tv, (l0 + s * p[3][0], s * p[3][1], s * p[3][2]), 0.0),
        # Mirror: at t = t_end − τ the state is (L_end − s D(τ), s D'(τ), −s D''(τ)).
        (t_end - (2 * tj + ta), tj, (l1 - s * p[3][0], s * p[3][1], -s * p[3][2]), -s * j),
        (t_end - (tj + ta), ta, (l1 - s * p[2][0], s * p[2][1], -s * p[2][2]), 0.0),
        (t_end - tj, tj, (l1 - s * p[1][0], s * p[1][1], -s * p[1][2]), s * j),
    ]
    starts: list[float] = []
    coefficients: list[list[float]] = []
    for t0, duration, (length, speed, acc), jerk in phases:
        if duration <= 0.0:
            continue
        if starts and t0 <= starts[-1]:  # a sliver below the resolution of t
            starts.pop()
            coefficients.pop()
        starts.append(t0)
        coefficients.append([length, speed, 0.5 * acc, jerk / 6.0])
    return starts, coefficients, t_end


@dataclass(frozen=True)
class Trip(TravelProfile):
    """A jerk-limited rest-to-rest trip from ``start_length_m`` to ``end_length_m``.

    The standard seven-phase S-curve: jerk +j for T_j, 0 for T_a (constant acceleration a_max),
    −j for T_j, cruise at v_max for T_v, then the mirror image (−j, 0, +j). When the distance
    d = |L_end − L_start| is too short the reduced forms are used: no cruise (the peak speed stays
    below v_max) and/or no constant-acceleration phase (the peak acceleration stays below a_max,
    also when v_max < a_max²/j_max). The trip time is

    - full form: T = d/v + v/a + a/j;
    - v_max reached, a_max not (v < a²/j): T = d/v + 2√(v/j);
    - a_max reached, v_max not (2a³/j² ≤ d < v(v/a + a/j)): T = a/j + √(a²/j² + 4d/a);
    - neither: T = 4 (d/(2j))^(1/3).

    The car is parked at ``start_length_m`` before ``start_time_s`` and at ``end_length_m``
    after the end. Down (L grows, V > 0) or up (L shrinks, V < 0).

    Parameters
    ----------
    start_length_m, end_length_m : float
        Cable lengths at the start and the end [m] (> 0, different).
    max_speed_m_per_s : float
        Speed limit v_max [m/s] (> 0).
    max_acceleration_m_per_s2 : float
        Acceleration limit a_max [m/s²] (> 0; the run requires a_max < g where it is reached).
    max_jerk_m_per_s3 : float
        Jerk limit j_max [m/s³] (> 0).
    start_time_s : float, default 0
        When the car starts moving [s] (≥ 0).

    Notes
    -----
    Phases shorter than 1e-12 of their time scale (round-off at the boundary between two forms)
    are dropped. Typical lift values: v_max 1–10 m/s, a_max 0.5–1.5 m/s², j_max 0.5–2 m/s³.
    """

    kind: ClassVar[str] = "trip"

    start_length_m: float
    end_length_m: float
    max_speed_m_per_s: float
    max_acceleration_m_per_s2: float
    max_jerk_m_per_s3: float
    start_time_s: float = 0.0

    def _check_fields(self) -> None:
        n = type(self).__name__
        for name in ("start_length_m", "end_length_m"):
            object.__setattr__(self, name, _length(n, name, getattr(self, name)))
        for name in ("max_speed_m_per_s", "max_acceleration_m_per_s2", "max_jerk_m_per_s3"):
            object.__setattr__(self, name, positive(n, name, getattr(self, name)))
        object.__setattr__(self, "start_time_s", non_negative(n, "start_time_s", self.start_time_s))
        if self.end_length_m == self.start_length_m:
            raise ValueError(
                f"invalid `Trip.end_length_m` = {self.end_length_m}: must differ from "
                f"start_length_m = {self.start_length_m} (a trip moves; use Parked or Dwell)"
            )

    @property
    def distance_m(self) -> float:
        """d = |L_end − L_start| [m]."""
        return abs(self.end_length_m - self.start_length_m)

    @property
    def direction(self) -> int:
        """+1 down (L grows), −1 up."""
        return 1 if self.end_length_m > self.start_length_m else -1

    @property
    def phase_times_s(self) -> tuple[float, float, float]:
        """(T_j, T_a, T_v) [s]: each jerk phase, each constant-acceleration phase, the cruise."""
        return _s_curve(
            self.distance_m,
            self.max_speed_m_per_s,
            self.max_acceleration_m_per_s2,
            self.max_jerk_m_per_s3,
        )

    @property
    def phase_durations_s(self) -> tuple[float, ...]:
        """The seven phase durations [s] (zeros for the phases a reduced form lacks)."""
        tj, ta, tv = self.phase_times_s
        return (tj, ta, tj, tv, tj, ta, tj)

    @property
    def duration_s(self) -> float:
        """The trip time T [s] (start to stop)."""
        tj, ta, tv = self.phase_times_s
        return 4.0 * tj + 2.0 * ta + tv

    @property
    def end_time_s(self) -> float:
        """start_time_s + T [s]: from here on the car is parked at ``end_length_m``."""
        return self.start_time_s + self.duration_s

    @property
    def peak_speed_m_per_s(self) -> float:
        """The largest |V| of the trip [m/s] (v_max unless the distance is short)."""
        tj, ta, _ = self.phase_times_s
        return _rest_to_rest_states(tj, ta, self.max_jerk_m_per_s3)[3][1]

    @property
    def peak_acceleration_m_per_s2(self) -> float:
        """The largest |a| of the trip [m/s²] (a_max unless a reduced form)."""
        return self.max_jerk_m_per_s3 * self.phase_times_s[0]

    def _build(self) -> tuple[FloatArray, FloatArray]:
        starts, coefficients, t_end = _trip_motion(self, self.start_time_s)
        if self.start_time_s > 0.0:
            starts.insert(0, 0.0)
            coefficients.insert(0, [self.start_length_m, 0.0, 0.0, 0.0])
        starts.append(t_end)
        coefficients.append([self.end_length_m, 0.0, 0.0, 0.0])
        return concatenate(starts, coefficients, math.inf)

    def _acceleration_field(self, t_s: float) -> str:
        return "Trip.max_acceleration_m_per_s2"


@dataclass(frozen=True)
class Dwell:
    """A stop inside a :class:`Journey`: the car stands for ``duration_s`` [s] (> 0)."""

    kind: ClassVar[str] = "dwell"

    duration_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "duration_s", positive("Dwell", "duration_s", self.duration_s))

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "dwell", "duration_s": …}``."""
        return {"kind": self.kind, "duration_s": self.duration_s}


#: Two consecutive trips of a journey must join within this distance [m].
JOIN_TOLERANCE_M: float = 1e-9


@dataclass(frozen=True)
class Journey(TravelProfile):
    """Trips and dwells one after the other: a round trip, a tour with stops.

    Time runs leg after leg from ``start_time_s``: each :class:`Trip` starts when the previous leg
    ends, each :class:`Dwell` holds the car where it is. The trips' own ``start_time_s`` must
    therefore be 0 (a wait is a :class:`Dwell`), and each trip must start where the previous one
    ended (``start_length_m`` equal to the previous ``end_length_m`` within 1e-9 m), so L, V and a
    are continuous. Before ``start_time_s`` and after the last leg the car is parked.

    Parameters
    ----------
    legs : sequence of Trip and Dwell
        At least one :class:`Trip`.
    start_time_s : float, default 0
        When the first leg begins [s] (≥ 0).

    Examples
    --------
    A round trip with a 20 s stop at the bottom::

        down = Trip(58.66, 250.0, 6.0, 1.0, 1.5)
        Journey([down, Dwell(20.0), Trip(250.0, 58.66, 6.0, 1.0, 1.5)])
    """

    kind: ClassVar[str] = "journey"

    legs: tuple[Trip | Dwell, ...]
    start_time_s: float = 0.0

    def _check_fields(self) -> None:
        if isinstance(self.legs, str | bytes) or not isinstance(self.legs, Sequence):
            raise TypeError(
                f"Journey.legs must be a sequence of Trip and Dwell, got {type(self.legs).__name__}"
            )
        legs = tuple(self.legs)
        object.__setattr__(self, "legs", legs)
        object.__setattr__(
            self, "start_time_s", non_negative("Journey", "start_time_s", self.start_time_s)
        )
        previous: Trip | None = None
        for i, leg in enumerate(legs):
            if not isinstance(leg, Trip | Dwell):
                raise TypeError(
                    f"Journey.legs[{i}] must be a Trip or a Dwell, got {type(leg).__name__}"
                )
            if isinstance(leg, Trip):
                if leg.start_time_s != 0.0:
                    raise ValueError(
                        f"invalid `Journey.legs[{i}].start_time_s` = {leg.start_time_s}: must be "
                        f"0 inside a journey (legs follow each other; wait with a Dwell)"
                    )
                if previous is not None and (
                    abs(leg.start_length_m - previous.end_length_m) > JOIN_TOLERANCE_M
                ):
                    raise ValueError(
                        f"invalid `Journey.legs[{i}].start_length_m` = {leg.start_length_m}: "
                        f"must equal the previous trip's end_length_m = {previous.end_length_m} "
                        f"(within {JOIN_TOLERANCE_M} m; the legs must join continuously)"
                    )
                previous = leg
        if previous is None:
            raise ValueError(f"invalid `Journey.legs` = {legs!r}: needs at least one Trip")

    @property
    def trips(self) -> tuple[Trip, ...]:
        """The journey's trips, in order."""
        return tuple(leg for leg in self.legs if isinstance(leg, Trip))

    @property
    def leg_start_times_s(self) -> tuple[float, ...]:
        """When each leg begins [s]."""
        t = self.start_time_s
        out = []
        for leg in self.legs:
            out.append(t)
            t += leg.duration_s
        return tuple(out)

    @property
    def end_time_s(self) -> float:
        """When the last leg ends [s]; the car is parked from then on."""
        return self.start_time_s + sum(leg.duration_s for leg in self.legs)

    def _build(self) -> tuple[FloatArray, FloatArray]:
        trips = self.trips
        length = trips[0].start_length_m
        starts: list[float] = []
        coefficients: list[list[float]] = []
        if self.start_time_s > 0.0:
            starts.append(0.0)
            coefficients.append([length, 0.0, 0.0, 0.0])
        t = self.start_time_s
        for leg in self.legs:
            if isinstance(leg, Dwell):
                starts.append(t)
                coefficients.append([length, 0.0, 0.0, 0.0])
                t += leg.duration_s
            else:
                s, c, t = _trip_motion(leg, t)
                starts += s
                coefficients += c
                length = leg.end_length_m
        starts.append(t)
        coefficients.append([length, 0.0, 0.0, 0.0])
        return concatenate(starts, coefficients, math.inf)

    def _acceleration_field(self, t_s: float) -> str:
        starts = self.leg_start_times_s
        i = max((k for k, t0 in enumerate(starts) if t0 <= t_s), default=0)
        return f"Journey.legs[{i}].max_acceleration_m_per_s2"

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "start_time_s": self.start_time_s,
            "legs": [leg.to_dict() for leg in self.legs],
        }


# ---------------------------------------------------------------------------------------------
# Tabulated samples
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Tabulated(TravelProfile):
    """L(t) through samples (tᵢ, Lᵢ): the C² not-a-knot cubic spline.

    The spline passes through every sample with V and a continuous (the third derivative is also
    continuous at the second and the second-to-last sample, so a cubic L(t) is reproduced
    exactly from 4 samples on; 3 samples give the parabola through them, 2 the straight line).
    It is defined on [t₀, t_{n−1}] only: evaluating outside is a ``ValueError``, and
    :meth:`check_run` requires the run [0, duration] inside the samples (no extrapolation, no
    hold). Between samples the spline may overshoot; :meth:`check_run` finds its exact extremes.

    Parameters
    ----------
    times_s : (n,) array of float
        Sample times tᵢ [s], strictly increasing, n ≥ 2.
    lengths_m : (n,) array of float
        Cable lengths Lᵢ [m] at those times.
    """

    kind: ClassVar[str] = "tabulated"

    times_s: FloatArray
    lengths_m: FloatArray

    def _check_fields(self) -> None:
        t = float_array("Tabulated", "times_s", self.times_s, 1)
        length = float_array("Tabulated", "lengths_m", self.lengths_m, 1)
        same_length("Tabulated", ("times_s", "lengths_m"), (t, length))
        strictly_increasing("Tabulated", "times_s", t)
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "lengths_m", length)

    def _note(self) -> str:
        return ", the interval of its samples (no extrapolation)"

    def _build(self) -> tuple[FloatArray, FloatArray]:
        return self.times_s.copy(), not_a_knot_spline(self.times_s, self.lengths_m)

    def _acceleration_field(self, t_s: float) -> str:
        return "Tabulated.lengths_m"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Tabulated):
            return NotImplemented
        return bool(
            np.array_equal(self.times_s, other.times_s)
            and np.array_equal(self.lengths_m, other.lengths_m)
        )

    def __hash__(self) -> int:
        return hash((self.times_s.tobytes(), self.lengths_m.tobytes()))

    def __repr__(self) -> str:
        t = self.times_s
        return f"Tabulated(<{t.size} samples on [{t[0]}, {t[-1]}] s>)"


# ---------------------------------------------------------------------------------------------
# Run-file round trip
# ---------------------------------------------------------------------------------------------

_KINDS: dict[str, type[Any]] = {
    cls.kind: cls for cls in (ConstantSpeed, ConstantAcceleration, Parked, Trip, Journey, Tabulated)
}


def travel_from_dict(data: Mapping[str, Any]) -> TravelProfile:
    """A profile from its :meth:`~cablers.travel.TravelProfile.to_dict` form (a ``[travel]`` table).

    ``kind`` is one of ``constant_speed``, ``constant_acceleration``, ``parked``, ``trip``,
    ``journey`` (with ``legs``: trips and ``{kind = "dwell", duration_s = …}``) or
    ``tabulated``; the other keys are the class's fields. ``ValueError`` for an unknown kind or
    unknown keys, naming them.
    """
    if not isinstance(data, Mapping):
        raise TypeError(f"travel must be a table (mapping), got {type(data).__name__}")
    rest = dict(data)
    kind = rest.pop("kind", None)
    if kind not in _KINDS:
        raise ValueError(
            f"invalid `travel.kind` = {kind!r}: must be one of {', '.join(sorted(_KINDS))}"
        )
    cls = _KINDS[kind]
    allowed = set(cls._arguments())
    unknown = sorted(set(rest) - allowed)
    if unknown:
        raise ValueError(
            f"invalid `travel`: unknown key(s) {', '.join(unknown)} for kind {kind!r} "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    if cls is Journey:
        legs_raw = rest.get("legs", [])
        if isinstance(legs_raw, str | bytes) or not isinstance(legs_raw, Sequence):
            raise TypeError("travel.legs must be a list of tables")
        legs: list[Trip | Dwell] = []
        for i, leg in enumerate(legs_raw):
            if not isinstance(leg, Mapping):
                raise TypeError(f"travel.legs[{i}] must be a table, got {type(leg).__name__}")
            if leg.get("kind") == "dwell":
                extra = sorted(set(leg) - {"kind", "duration_s"})
                if extra:
                    raise ValueError(f"invalid `travel.legs[{i}]`: unknown key(s) {extra}")
                legs.append(Dwell(leg.get("duration_s")))  # type: ignore[arg-type]
            else:
                trip = travel_from_dict({**leg, "kind": leg.get("kind", "trip")})
                if not isinstance(trip, Trip):
                    raise ValueError(
                        f"invalid `travel.legs[{i}].kind` = {leg.get('kind')!r}: must be "
                        "'trip' or 'dwell'"
                    )
                legs.append(trip)
        rest["legs"] = legs
    profile: TravelProfile = cls(**rest)
    return profile
