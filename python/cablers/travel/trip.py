"""The jerk-limited trip and journeys of trips and dwells (docs/model §11)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from cablers._html import HtmlRepr
from cablers._pieces import (
    FloatArray,
    concatenate,
    non_negative,
    positive,
)
from cablers.travel.profile import TravelProfile, checked_length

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
            object.__setattr__(self, name, checked_length(n, name, getattr(self, name)))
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
class Dwell(HtmlRepr):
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

    if TYPE_CHECKING:  # the constructor converts what it is given (the fields hold the result)

        def __init__(self, legs: Sequence[Trip | Dwell], start_time_s: float = 0.0) -> None: ...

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
