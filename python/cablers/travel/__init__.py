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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from numpy.typing import ArrayLike

from cablers._pieces import (
    FloatArray,
    Samples,
    not_a_knot_spline,
)
from cablers.travel.profile import TravelProfile
from cablers.travel.simple import ConstantAcceleration, ConstantSpeed, Parked
from cablers.travel.trip import Dwell, Journey, Trip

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


@dataclass(frozen=True, eq=False, repr=False)
class Tabulated(Samples, TravelProfile):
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
    SAMPLE_FIELDS: ClassVar[tuple[str, str]] = ("times_s", "lengths_m")

    times_s: FloatArray
    lengths_m: FloatArray

    if TYPE_CHECKING:  # the constructor converts what it is given (the fields hold the result)

        def __init__(self, times_s: ArrayLike, lengths_m: ArrayLike) -> None: ...

    def _check_fields(self) -> None:
        self._check_samples()

    def _note(self) -> str:
        return ", the interval of its samples (no extrapolation)"

    def _build(self) -> tuple[FloatArray, FloatArray]:
        return self.times_s.copy(), not_a_knot_spline(self.times_s, self.lengths_m)

    def _acceleration_field(self, t_s: float) -> str:
        return "Tabulated.lengths_m"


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
