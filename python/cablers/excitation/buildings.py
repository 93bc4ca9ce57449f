"""Building presets of the stochastic sway (docs/model §12): a building mode on seismic ground
motion (Kanai–Tajimi, Clough–Penzien) or on filtered wind noise."""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from cablers._pieces import (
    FloatArray,
    angular_frequency,
    frozen,
    positive,
)
from cablers.excitation.stochastic import LinearFilter, Preset


def _scaled_intensity(model: Preset, field_name: str, value_m2: float) -> Any:
    """A copy of a preset (a dataclass) with the intensity ``field_name`` scaled to give the
    stationary Var[v₀] = ``value_m2``: Var is proportional to the intensity."""
    target = positive(type(model).__name__, "scaled_to_mean_square.value_m2", value_m2)
    factor = target / model.stationary_variance_m2
    instance: Any = model
    return dataclasses.replace(instance, **{field_name: getattr(model, field_name) * factor})


class _SeismicBuilding(Preset):
    """What the Kanai–Tajimi and Clough–Penzien presets share: the building mode on a_g."""

    ground_frequency_rad_per_s: float
    ground_damping_ratio: float
    ground_intensity_m2_per_s3: float
    building_frequency_hz: float
    building_damping_ratio: float
    participation: float

    _RULES: ClassVar[dict[str, str]] = {
        "ground_frequency_rad_per_s": "> 0",
        "ground_damping_ratio": "> 0",
        "ground_intensity_m2_per_s3": "> 0",
        "building_frequency_hz": "> 0",
        "building_damping_ratio": "> 0",
        "participation": "≠ 0",
    }

    def _check_fields(self) -> None:
        self._normalise(self._RULES)

    @property
    def building_omega_rad_per_s(self) -> float:
        """ω_b = 2π f_b [rad/s]."""
        return angular_frequency(self.building_frequency_hz)

    @abc.abstractmethod
    def _ground(self) -> tuple[FloatArray, FloatArray, tuple[str, ...], tuple[str, ...]]:
        """(A of the ground states, a_g as a row over them, their labels, their units)."""

    def _build(self) -> LinearFilter:
        ground, ground_output, labels, units = self._ground()
        wb, zb = self.building_omega_rad_per_s, self.building_damping_ratio
        m = ground.shape[0]
        a = np.zeros((2 + m, 2 + m))
        a[0, 1] = 1.0
        a[1, 0], a[1, 1] = -wb * wb, -2.0 * zb * wb
        a[1, 2:] = -self.participation * ground_output  # ü = … − Γ a_g
        a[2:, 2:] = ground
        b = np.zeros(2 + m)
        b[3] = -math.sqrt(2.0 * math.pi * self.ground_intensity_m2_per_s3)  # ẍ_g = … − w
        c0 = np.zeros(2 + m)
        c0[0] = 1.0
        return LinearFilter(a, b, c0, ("v0", "v0_dot", *labels), ("m", "m/s", *units))

    def ground_acceleration_output(self) -> FloatArray:
        """The vector c_a with a_g = c_aᵀx (the ground-surface acceleration [m/s²])."""
        c = np.zeros(self.to_linear_filter().dim)
        c[2:] = self._ground()[1]
        return frozen(c)

    def ground_acceleration_psd(self, omega_rad_per_s: ArrayLike) -> FloatArray:
        """Two-sided spectrum of the ground acceleration a_g [m²/s³], from the filter."""
        return self.to_linear_filter().output_psd(
            self.ground_acceleration_output(), omega_rad_per_s
        )

    def scaled_to_mean_square(self, value_m2: float) -> Any:
        """A copy with S_g scaled so that the stationary Var[v₀] is ``value_m2`` [m²] (> 0)."""
        return _scaled_intensity(self, "ground_intensity_m2_per_s3", value_m2)


def _kanai_tajimi_rows(wg: float, zg: float) -> tuple[FloatArray, FloatArray]:
    """ẍ_g = −ω_g² x_g − 2ζ_gω_g ẋ_g (− w), and a_KT = ẍ_g + w = −ω_g² x_g − 2ζ_gω_g ẋ_g."""
    rows = np.array([[0.0, 1.0], [-wg * wg, -2.0 * zg * wg]])
    return rows, np.array([-wg * wg, -2.0 * zg * wg])


@dataclass(frozen=True)
class KanaiTajimiBuilding(_SeismicBuilding):
    """A building mode shaken by Kanai–Tajimi ground motion; v₀ is its top displacement relative
    to the ground.

    The bedrock acceleration is white noise w = √(2πS_g) ξ, E[w(t) w(t + τ)] = 2πS_g δ(τ). The
    soil layer, a filter of frequency ω_g and damping ζ_g, moves relative to the bedrock by x_g:

        ẍ_g + 2ζ_g ω_g ẋ_g + ω_g² x_g = −w,

    and the ground-surface (absolute) acceleration is the Kanai–Tajimi process

        a_g = ẍ_g + w = −(2ζ_g ω_g ẋ_g + ω_g² x_g),

    whose spectrum is the textbook S_g (ω_g⁴ + 4ζ_g²ω_g²ω²)/((ω_g² − ω²)² + 4ζ_g²ω_g²ω²)
    (K. Kanai 1957; H. Tajimi 1960). The building mode (ω_b = 2π f_b, ζ_b; Γ the participation
    factor times the mode shape at the top) responds as

        ü + 2ζ_b ω_b u̇ + ω_b² u = −Γ a_g,   v₀ = u.

    States x = (v₀, v̇₀, x_g, ẋ_g) [m, m/s, m, m/s], starting at rest (mean and covariance 0).

    Relative degree: the noise cancels in a_g (ẍ_g contains −w), so a_g is a combination of
    states, ü has no white-noise term, and v₀ = u has relative degree exactly 3 (c₀ᵀB = 0,
    c₀ᵀAB = 0, c₀ᵀA²B = −2Γζ_gω_g√(2πS_g) ≠ 0): v̇₀ and v̈₀ are states, as the cable model
    needs.

    Parameters
    ----------
    ground_frequency_rad_per_s : float
        ω_g [rad/s] (> 0), e.g. 15.6 for firm soil.
    ground_damping_ratio : float
        ζ_g [-] (> 0), e.g. 0.6.
    ground_intensity_m2_per_s3 : float
        S_g [m²/s³] (> 0): the two-sided spectrum of the bedrock white noise.
    building_frequency_hz : float
        f_b [Hz] (> 0), ω_b = 2π f_b.
    building_damping_ratio : float
        ζ_b [-] (> 0).
    participation : float, default 1
        Γ [-] (≠ 0).
    """

    kind: ClassVar[str] = "kanai_tajimi"

    ground_frequency_rad_per_s: float
    ground_damping_ratio: float
    ground_intensity_m2_per_s3: float
    building_frequency_hz: float
    building_damping_ratio: float
    participation: float = 1.0

    def _ground(self) -> tuple[FloatArray, FloatArray, tuple[str, ...], tuple[str, ...]]:
        rows, out = _kanai_tajimi_rows(self.ground_frequency_rad_per_s, self.ground_damping_ratio)
        return rows, out, ("x_g", "x_g_dot"), ("m", "m/s")

    def scaled_to_mean_square(self, value_m2: float) -> KanaiTajimiBuilding:
        """A copy with S_g scaled so that the stationary Var[v₀] is ``value_m2`` [m²] (> 0)."""
        out: KanaiTajimiBuilding = _scaled_intensity(self, "ground_intensity_m2_per_s3", value_m2)
        return out


@dataclass(frozen=True)
class CloughPenzienBuilding(_SeismicBuilding):
    """A building mode on Clough–Penzien ground motion: Kanai–Tajimi through a high-pass filter.

    The Kanai–Tajimi acceleration a_KT = −(2ζ_g ω_g ẋ_g + ω_g² x_g) (see
    :class:`KanaiTajimiBuilding`) drives a second filter (ω_f, ζ_f), whose acceleration is the
    ground acceleration:

        ẍ_f + 2ζ_f ω_f ẋ_f + ω_f² x_f = a_KT,   a_g = ẍ_f = a_KT − 2ζ_f ω_f ẋ_f − ω_f² x_f.

    This removes the low frequencies that make the Kanai–Tajimi ground velocity and displacement
    variances infinite:

        S_ag(ω) = S_g (ω_g⁴ + 4ζ_g²ω_g²ω²)/((ω_g² − ω²)² + 4ζ_g²ω_g²ω²)
                  · ω⁴/((ω_f² − ω²)² + 4ζ_f²ω_f²ω²)

    (R. W. Clough and J. Penzien, *Dynamics of Structures*, McGraw-Hill 1975, 2nd ed. 1993,
    the chapter on stochastic earthquake ground motion). The building mode is as in
    :class:`KanaiTajimiBuilding`: ü + 2ζ_bω_bu̇ + ω_b²u = −Γ a_g, v₀ = u.

    States x = (v₀, v̇₀, x_g, ẋ_g, x_f, ẋ_f) [m, m/s, m, m/s, m, m/s], starting at rest. a_g is a
    combination of states, so v₀ has relative degree 3 as in the Kanai–Tajimi case.

    Parameters
    ----------
    ground_frequency_rad_per_s, ground_damping_ratio, ground_intensity_m2_per_s3 : float
        ω_g [rad/s], ζ_g [-], S_g [m²/s³] of the Kanai–Tajimi filter (> 0).
    highpass_frequency_rad_per_s : float
        ω_f [rad/s] (> 0), typically about 0.1 ω_g.
    highpass_damping_ratio : float
        ζ_f [-] (> 0), typically about ζ_g.
    building_frequency_hz, building_damping_ratio : float
        f_b [Hz], ζ_b [-] of the building mode (> 0).
    participation : float, default 1
        Γ [-] (≠ 0).
    """

    kind: ClassVar[str] = "clough_penzien"

    ground_frequency_rad_per_s: float
    ground_damping_ratio: float
    ground_intensity_m2_per_s3: float
    highpass_frequency_rad_per_s: float
    highpass_damping_ratio: float
    building_frequency_hz: float
    building_damping_ratio: float
    participation: float = 1.0

    _RULES: ClassVar[dict[str, str]] = {
        **_SeismicBuilding._RULES,
        "highpass_frequency_rad_per_s": "> 0",
        "highpass_damping_ratio": "> 0",
    }

    def _ground(self) -> tuple[FloatArray, FloatArray, tuple[str, ...], tuple[str, ...]]:
        kt, a_kt = _kanai_tajimi_rows(self.ground_frequency_rad_per_s, self.ground_damping_ratio)
        wf, zf = self.highpass_frequency_rad_per_s, self.highpass_damping_ratio
        a_g = np.concatenate([a_kt, [-wf * wf, -2.0 * zf * wf]])
        ground = np.zeros((4, 4))
        ground[:2, :2] = kt
        ground[2, 3] = 1.0
        ground[3, :] = a_g  # ẍ_f = a_KT − ω_f² x_f − 2ζ_fω_f ẋ_f = a_g
        return ground, a_g, ("x_g", "x_g_dot", "x_f", "x_f_dot"), ("m", "m/s", "m", "m/s")

    def scaled_to_mean_square(self, value_m2: float) -> CloughPenzienBuilding:
        """A copy with S_g scaled so that the stationary Var[v₀] is ``value_m2`` [m²] (> 0)."""
        out: CloughPenzienBuilding = _scaled_intensity(self, "ground_intensity_m2_per_s3", value_m2)
        return out


@dataclass(frozen=True)
class WindBuilding(Preset):
    """A building mode driven by first-order filtered wind noise; v₀ is the top displacement.

    The modal wind force per unit modal mass F [m/s²] is white noise through a first-order
    low-pass filter of corner frequency ω_w:

        Ḟ + ω_w F = ω_w √(2π S_w) ξ(t),   S_F(ω) = S_w ω_w²/(ω_w² + ω²),

    and the building mode (ω_b = 2π f_b, ζ_b) responds as ü + 2ζ_b ω_b u̇ + ω_b² u = F, v₀ = u.
    This is the paper's filter (eq. 13) with its own corner ω_w in place of α and no matching to
    a harmonic. States x = (v₀, v̇₀, F) [m, m/s, m/s²], starting at rest; v₀ has relative degree 3.

    Parameters
    ----------
    building_frequency_hz : float
        f_b [Hz] (> 0).
    building_damping_ratio : float
        ζ_b [-] (> 0).
    wind_corner_frequency_rad_per_s : float
        ω_w [rad/s] (> 0): the wind force's bandwidth (≈ mean speed / gust length scale).
    wind_intensity_m2_per_s3 : float
        S_w [m²/s³] (> 0): the two-sided spectrum of F at low frequencies.
    """

    kind: ClassVar[str] = "wind"

    building_frequency_hz: float
    building_damping_ratio: float
    wind_corner_frequency_rad_per_s: float
    wind_intensity_m2_per_s3: float

    def _check_fields(self) -> None:
        self._normalise(
            {
                "building_frequency_hz": "> 0",
                "building_damping_ratio": "> 0",
                "wind_corner_frequency_rad_per_s": "> 0",
                "wind_intensity_m2_per_s3": "> 0",
            }
        )

    def _build(self) -> LinearFilter:
        wb, zb = angular_frequency(self.building_frequency_hz), self.building_damping_ratio
        ww = self.wind_corner_frequency_rad_per_s
        a = np.array([[0.0, 1.0, 0.0], [-wb * wb, -2.0 * zb * wb, 1.0], [0.0, 0.0, -ww]])
        noise = ww * math.sqrt(2.0 * math.pi * self.wind_intensity_m2_per_s3)
        return LinearFilter(
            a,
            np.array([0.0, 0.0, noise]),
            np.array([1.0, 0.0, 0.0]),
            ("v0", "v0_dot", "F_w"),
            ("m", "m/s", "m/s^2"),
        )

    def wind_force_psd(self, omega_rad_per_s: ArrayLike) -> FloatArray:
        """Two-sided spectrum of F [m²/s³] (from the filter)."""
        return self.to_linear_filter().output_psd([0.0, 0.0, 1.0], omega_rad_per_s)

    def scaled_to_mean_square(self, value_m2: float) -> WindBuilding:
        """A copy with S_w scaled so that the stationary Var[v₀] is ``value_m2`` [m²]."""
        out: WindBuilding = _scaled_intensity(self, "wind_intensity_m2_per_s3", value_m2)
        return out
