"""The simple travel profiles (docs/model §2, §11): constant speed, constant acceleration, parked."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from cablers._pieces import (
    FloatArray,
    real,
)
from cablers.travel.profile import TravelProfile, checked_length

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
            self, "initial_length_m", checked_length(n, "initial_length_m", initial_length_m)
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
            self, "initial_length_m", checked_length(n, "initial_length_m", initial_length_m)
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
        object.__setattr__(self, "parked_length_m", checked_length("Parked", "length_m", length_m))
        self.__post_init__()

    def _check_fields(self) -> None:
        pass  # checked in __init__

    def _build(self) -> tuple[FloatArray, FloatArray]:
        return np.array([0.0, math.inf]), np.array([[self.parked_length_m, 0.0, 0.0, 0.0]])
