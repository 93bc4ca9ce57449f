"""Model parameters (docs/model §1): one frozen dataclass, validated in the Rust core."""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from cablers import _core
from cablers._html import HtmlRepr
from cablers.excitation import (
    DeterministicSway,
    Harmonic,
    Harmonics,
    PaperFilter,
    Recorded,
    StochasticSway,
    sway_from_dict,
)
from cablers.limits import MAX_COUNT, MAX_MODES, fmt, tidy_message
from cablers.travel import TravelProfile, travel_from_dict

Formulation = Literal["paper", "frozen", "consistent"]

#: The integer fields of Params.
INT_FIELDS: frozenset[str] = frozenset({"rope_count", "mode", "mode_count"})

#: The fields that hold a model object (or ``None``); every other field is a scalar.
MODEL_FIELDS: tuple[str, ...] = ("travel", "sway", "sway_filter")

#: Model field → (the model classes it accepts, their description for errors).
_MODEL_TYPES: dict[str, tuple[type[Any], str]] = {
    "travel": (TravelProfile, "a travel profile of cablers.travel (Trip, Journey, …)"),
    "sway": (DeterministicSway, "a deterministic sway model (Harmonic, Harmonics, Recorded)"),
    "sway_filter": (
        StochasticSway,
        "a stochastic sway model (PaperFilter, LinearFilter, KanaiTajimiBuilding, …)",
    ),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class Params(HtmlRepr):
    """Parameters of the hoist cable, car, tuned mass damper, sway and run. SI units throughout.

    The cable, car, TMD, sway and run are those of the paper (Weber, Kaczmarczyk & Iwankiewicz,
    Meccanica 2020, §5); the equations default to the physical model, ``formulation =
    "consistent"`` with two modes (docs/model §10.4). :meth:`Params.paper` is the paper's case
    exactly (its printed equations, one mode).
    Constructing an instance validates it (docs/model §1) and raises ``ValueError`` naming the field,
    its value and the rule; the stochastic rule π S₀ > ζ_f Ω₀³ A₀² (eq. 14) is checked by the
    stochastic functions. The fields hold plain Python numbers: NumPy scalars (``np.float64``,
    ``np.float32``, ``np.int64``, ...) are converted, ``bool`` is rejected where a number is
    expected, and a number too large for a float (``10**400``) is a ``ValueError``. Counts are
    capped: ``rope_count`` and ``mode + mode_count − 1`` ≤ :data:`cablers.limits.MAX_COUNT`
    (10⁶), ``mode_count`` ≤ :data:`cablers.limits.MAX_MODES` (32).

    Attributes
    ----------
    rope_count : int
        Number of ropes n_r acting together (m = n_r m₁, EA = n_r EA₁).
    rope_mass_per_length_kg_per_m : float
        Mass per unit length of one rope m₁ [kg/m].
    rope_axial_stiffness_n : float
        Axial stiffness of one rope EA₁ [N]; 0 is the linear limit.
    car_mass_kg : float
        Car mass M [kg].
    speed_m_per_s : float
        Downward transport speed V [m/s] (L grows); negative is upward travel.
    acceleration_m_per_s2 : float
        Transport acceleration a [m/s²].
    gravity_m_per_s2 : float
        Gravitational acceleration g [m/s²].
    building_height_m : float
        Height of the host structure Z₀ [m].
    initial_length_m : float
        Cable length at t = 0, L₀ [m].
    guide_stiffness_n_per_m : float
        Lateral guide spring at the car k [N/m].
    sway_frequency_hz : float
        Sway frequency f₀ [Hz]; Ω₀ = 2π f₀.
    sway_amplitude_m : float
        Sway amplitude at the top of the building A₀ [m].
    cable_damping_ratio : float
        Structural damping ratio ζ_r of the cable mode [-].
    tmd_mass_kg, tmd_stiffness_n_per_m, tmd_damping_n_s_per_m : float
        TMD mass m_d [kg], stiffness k_d [N/m] and damping c_d [N s/m].
    mode : int
        The mode r kept (≥ 1).
    mode_count : int
        Number of modes N kept, ``mode`` … ``mode`` + N − 1 (docs/model §9), at most
        :data:`cablers.limits.MAX_MODES` (32); default 2 (the moving terms couple modes 1 and 2
        strongly, docs/model §10.3); 1 is the paper's model.
    duration_s : float
        End of the run t_end [s].
    filter_damping_ratio : float
        Damping ratio ζ_f of the sway filter [-] (eq. 13).
    noise_intensity_m2_per_s3 : float
        Intensity S₀ of the white noise driving the filter [m²/s³] (eq. 13).
    formulation : {"paper", "frozen", "consistent"}
        ``"consistent"`` (default): the consistent projection with every transport and
        slow-time term of the moving cable (docs/model §10); ``"frozen"``: the same with L frozen
        inside the time derivatives (docs/model §5, §9; 15–30 % off the moving-boundary PDE);
        ``"paper"``: the printed equations, which reproduce the paper's figures (docs/model §4).
    travel : TravelProfile, optional
        The car's travel L(t) (docs/model §11): any profile of :mod:`cablers.travel`
        (:class:`~cablers.travel.Trip`, :class:`~cablers.travel.Journey`, …). ``None``
        (default): L₀ + V t + a t²/2 from ``initial_length_m``, ``speed_m_per_s`` and
        ``acceleration_m_per_s2`` (so sweeps over those fields keep working).
    sway : DeterministicSway, optional
        The sway v₀(t) of :func:`~cablers.solve_deterministic` (docs/model §12):
        :class:`~cablers.Harmonic`, :class:`~cablers.Harmonics` or :class:`~cablers.Recorded`.
        ``None`` (default): A₀ sin Ω₀t from ``sway_amplitude_m`` and ``sway_frequency_hz``.
    sway_filter : StochasticSway, optional
        The stochastic sway of :func:`~cablers.solve_moments` and :func:`~cablers.monte_carlo`
        (docs/model §12): :class:`~cablers.PaperFilter`, :class:`~cablers.LinearFilter` or a
        preset (:class:`~cablers.KanaiTajimiBuilding`, …); its states are appended to the state
        with their own labels and units. ``None`` (default): the paper's filter of
        ``filter_damping_ratio``, ``noise_intensity_m2_per_s3``, ``sway_amplitude_m`` and
        ``sway_frequency_hz`` (``PaperFilter.from_params``).

    Notes
    -----
    No scalar field is silently ignored: a scalar whose every use a given model replaces must
    keep its default, else ``ValueError`` naming it. ``travel`` replaces ``initial_length_m``,
    ``speed_m_per_s`` and ``acceleration_m_per_s2``; ``sway_filter`` replaces
    ``filter_damping_ratio`` and ``noise_intensity_m2_per_s3``. ``sway_amplitude_m`` and
    ``sway_frequency_hz`` have two uses, the harmonic sway and the harmonic A₀ sin Ω₀t that the
    paper's filter is matched to (its α, eq. 14, and its initial mean): they may differ from
    their defaults with ``sway`` alone (they then set the default paper filter) and must keep
    them only when both ``sway`` and ``sway_filter`` are given. A ``sway_filter``'s state labels
    must differ from the cable's.

    The models reach the Rust core as plain data only: the private properties
    ``_core_travel`` (the pieces), ``_core_sway`` (the harmonics' arrays or the record's pieces)
    and ``_core_sway_filter`` (the paper filter's four numbers, or A, B, c₀, the initial mean,
    labels and units); the core validates them with the rest, once per call.
    """

    rope_count: int = 6
    rope_mass_per_length_kg_per_m: float = 2.18
    rope_axial_stiffness_n: float = 22.889e6
    car_mass_kg: float = 6768.0
    speed_m_per_s: float = 2.5
    acceleration_m_per_s2: float = 0.0
    gravity_m_per_s2: float = 9.81
    building_height_m: float = 261.86
    initial_length_m: float = 58.66
    guide_stiffness_n_per_m: float = 2800.0
    sway_frequency_hz: float = 0.105
    sway_amplitude_m: float = 0.1
    cable_damping_ratio: float = 0.01
    tmd_mass_kg: float = 382.85
    tmd_stiffness_n_per_m: float = 150.20
    tmd_damping_n_s_per_m: float = 61.04
    mode: int = 1
    mode_count: int = 2
    duration_s: float = 80.0
    filter_damping_ratio: float = 0.001
    noise_intensity_m2_per_s3: float = 0.9
    formulation: Formulation = "consistent"
    travel: TravelProfile | None = None
    sway: DeterministicSway | None = None
    sway_filter: StochasticSway | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in _MODEL_TYPES:
                _check_model(f.name, value)
            else:
                object.__setattr__(self, f.name, _plain(f.name, value))
        if self.mode + self.mode_count - 1 > MAX_COUNT:
            raise ValueError(
                f"invalid `mode` = {fmt(self.mode)}: with mode_count = {self.mode_count} the "
                f"highest mode number mode + mode_count − 1 must be ≤ {MAX_COUNT} "
                "(cablers.limits.MAX_COUNT)"
            )
        try:
            _core.validate_params(self, False)
        except ValueError as exc:
            raise ValueError(_params_message(str(exc), self.mode)) from None

    @classmethod
    def paper(cls, **changes: Any) -> Params:
        """The paper's case exactly: its values (docs/model §1), the printed equations
        (``formulation="paper"``) and one mode; ``changes`` override fields as in
        :meth:`replace`.

        Examples
        --------
        >>> from cablers import Params
        >>> p = Params.paper()
        >>> p.mode_count, p.formulation, p.car_mass_kg, p.sway_frequency_hz
        (1, 'paper', 6768.0, 0.105)
        >>> round(p.sway_omega_rad_per_s, 6)  # Ω₀ = 2π · 0.105 Hz
        0.659734
        >>> Params.paper(duration_s=20.0).duration_s
        20.0
        """
        fields: dict[str, Any] = {"formulation": "paper", "mode_count": 1}
        fields.update(changes)
        return cls(**fields)

    def replace(self, **changes: Any) -> Params:
        """A copy with some fields changed (validated like a new instance)."""
        return dataclasses.replace(self, **changes)

    def length_m(self, t_s: float) -> float:
        """Cable length L(t) [m]: ``travel.length_m(t)``, or L₀ + V t + a t²/2 from the scalar
        fields (docs/model §2, §11)."""
        if self.travel is not None:
            return float(self.travel.length_m(float(t_s)))
        return (
            self.initial_length_m
            + self.speed_m_per_s * t_s
            + 0.5 * self.acceleration_m_per_s2 * t_s * t_s
        )

    @property
    def travel_profile(self) -> TravelProfile:
        """The travel as a profile: ``travel``, or the
        :class:`~cablers.travel.ConstantAcceleration` of the scalar fields.

        Examples
        --------
        The default travel is L₀ + V t = 58.66 m + 2.5 m/s · t; a jerk-limited
        :class:`~cablers.travel.Trip` of d = 200 m that reaches v_max = 5 m/s and
        a_max = 1 m/s² (j_max = 1 m/s³) takes T = d/v + v/a + a/j = 46 s and cruises at v_max:

        >>> from cablers import Params
        >>> from cablers.travel import Trip
        >>> profile = Params().travel_profile
        >>> type(profile).__name__, profile.length_m(10.0)
        ('ConstantAcceleration', 83.66)
        >>> trip = Trip(50.0, 250.0, 5.0, 1.0, 1.0)
        >>> round(trip.duration_s, 9), trip.length_m(0.0), round(trip.length_m(46.0), 9)
        (46.0, 50.0, 250.0)
        >>> round(Params(travel=trip, duration_s=46.0).travel_profile.speed_m_per_s(23.0), 9)
        5.0
        """
        from cablers.travel import ConstantAcceleration

        if self.travel is not None:
            return self.travel
        return ConstantAcceleration(
            self.initial_length_m, self.speed_m_per_s, self.acceleration_m_per_s2
        )

    @property
    def deterministic_sway(self) -> DeterministicSway:
        """The deterministic sway: ``sway``, or the :class:`~cablers.Harmonic` of the scalar
        fields."""
        return Harmonic.from_params(self) if self.sway is None else self.sway

    @property
    def stochastic_sway(self) -> StochasticSway:
        """The stochastic sway: ``sway_filter``, or ``PaperFilter.from_params(self)``."""
        return PaperFilter.from_params(self) if self.sway_filter is None else self.sway_filter

    # -- plain data for the Rust core (see the class notes) ------------------------------------

    @property
    def _core_travel(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``None`` or (breakpoints_s (K + 1,), coefficients (K, 4)) of ``travel``."""
        if self.travel is None:
            return None
        return self.travel.pieces()

    @property
    def _core_sway(self) -> tuple[np.ndarray, ...] | None:
        """``None``, (amplitudes_m, omegas_rad_per_s, phases_rad) of harmonics, or
        (breakpoints_s, coefficients) of a record."""
        sway = self.sway
        if sway is None:
            return None
        if isinstance(sway, Recorded):
            return sway.pieces()
        h = sway.to_harmonics() if isinstance(sway, Harmonic) else sway
        assert isinstance(h, Harmonics)
        return (h.amplitudes_m, h.omegas_rad_per_s, h.phases)

    @property
    def _core_sway_filter(self) -> tuple[Any, ...] | None:
        """``None``, (ζ_f, S₀, A₀, f₀) of a :class:`~cablers.PaperFilter` (the core's own
        arithmetic, bitwise the scalar fields' filter), or (A, B, c₀, initial mean, labels,
        units) of any other filter."""
        f = self.sway_filter
        if f is None:
            return None
        if isinstance(f, PaperFilter):
            return (f.damping_ratio, f.noise_intensity_m2_per_s3, f.amplitude_m, f.frequency_hz)
        lf = f.to_linear_filter()
        return (lf.a, lf.b, lf.c0, lf.mean0, list(lf.labels), list(lf.units))

    @property
    def sway_omega_rad_per_s(self) -> float:
        """Ω₀ = 2π f₀ [rad/s]."""
        return 2.0 * math.pi * self.sway_frequency_hz

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict; the models as their own ``to_dict()`` (nested dicts with
        a ``kind``) or ``None``. Inverse: :meth:`from_dict`."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in MODEL_FIELDS:
                out[f.name] = None if value is None else value.to_dict()
            else:
                out[f.name] = value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Params:
        """Parameters from :meth:`to_dict`'s form (the models as dicts with a ``kind``, or
        ``None``; missing fields keep their defaults)."""
        kwargs = dict(data)
        for name in MODEL_FIELDS:
            value = kwargs.get(name)
            if isinstance(value, Mapping):
                kwargs[name] = (
                    travel_from_dict(value) if name == "travel" else sway_from_dict(value)
                )
        return cls(**kwargs)


_COUNT_CAPS: dict[str, tuple[int, str]] = {
    "rope_count": (MAX_COUNT, "cablers.limits.MAX_COUNT"),
    "mode": (MAX_COUNT, "cablers.limits.MAX_COUNT"),
    "mode_count": (MAX_MODES, "cablers.limits.MAX_MODES"),
}


def _plain(name: str, value: Any) -> Any:
    """The checked value of field ``name`` as a plain ``str``, ``int`` or ``float``."""
    if name == "formulation":
        if not isinstance(value, str):
            raise TypeError(f"Params.formulation must be a str, got {type(value).__name__}")
        return str(value)
    if name in INT_FIELDS:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
            raise TypeError(
                f"Params.{name} must be an int, got {type(value).__name__} ({fmt(value)})"
            )
        n = int(value)
        cap, where = _COUNT_CAPS[name]
        if not 1 <= n <= cap:
            raise ValueError(
                f"invalid `{name}` = {fmt(n)}: must be an integer ≥ 1 and ≤ {cap} ({where})"
            )
        return n
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise TypeError(
            f"Params.{name} must be a real number, got {type(value).__name__} ({fmt(value)})"
        )
    try:
        x = float(value)
    except OverflowError:  # an int beyond the float range
        raise ValueError(f"invalid `{name}` = {fmt(value)}: must be finite") from None
    if not math.isfinite(x):
        raise ValueError(f"invalid `{name}` = {fmt(x)}: must be finite")
    return x


_PARAMETERS = re.compile(r"^invalid `parameters` = (.*?): ")


def _params_message(message: str, mode: int) -> str:
    """The core's message with numbers in ``%g`` style, and its rule on the whole set of
    parameters (the mode must exist along the run) attributed to the field ``mode``."""
    message = _PARAMETERS.sub(
        lambda m: f"invalid `mode` = {mode} with the other parameters at {m.group(1)}: ", message
    )
    return tidy_message(message)


def _check_model(name: str, value: Any) -> None:
    """TypeError unless ``value`` is ``None`` or a model of the kind field ``name`` holds."""
    cls, what = _MODEL_TYPES[name]
    if value is not None and not isinstance(value, cls):
        raise TypeError(f"Params.{name} must be None or {what}, got {type(value).__name__}")
    if name == "sway" and not isinstance(value, Harmonic | Harmonics | Recorded | None):
        raise TypeError(
            f"Params.sway must be a Harmonic, Harmonics or Recorded, got {type(value).__name__}"
        )
