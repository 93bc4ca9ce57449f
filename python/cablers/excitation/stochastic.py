"""Stochastic sway models (docs/model §6, §12): linear filters driven by white noise, the
Lyapunov covariance, and the paper's filter (eq. 13–14)."""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from cablers._html import HtmlRepr
from cablers._pieces import (
    TWO_PI,
    FloatArray,
    ReadOnlyState,
    angular_frequency,
    float_array,
    frozen,
    model_dict,
    non_negative,
    positive,
    real,
    times_array,
)

if TYPE_CHECKING:
    from cablers.params import Params


def lyapunov(a: FloatArray, q: FloatArray) -> FloatArray:
    """P with A P + P Aᵀ + Q = 0 (A stable), symmetrised.

    SciPy's Bartels–Stewart solver when SciPy is installed, else the Kronecker form
    (I ⊗ A + A ⊗ I) vec P = −vec Q (exact for the small filters here).
    """
    try:
        from scipy.linalg import solve_continuous_lyapunov
    except ImportError:  # pragma: no cover - exercised through _lyapunov_kron in the tests
        p = lyapunov_kron(a, q)
    else:
        p = np.asarray(solve_continuous_lyapunov(a, -q), dtype=np.float64)
    return 0.5 * (p + p.T)


def lyapunov_kron(a: FloatArray, q: FloatArray) -> FloatArray:
    n = a.shape[0]
    eye = np.eye(n)
    op = np.kron(a, eye) + np.kron(eye, a)
    p = np.linalg.solve(op, -q.reshape(-1)).reshape(n, n)
    return np.asarray(0.5 * (p + p.T), dtype=np.float64)


class StochasticSway(ReadOnlyState, HtmlRepr, abc.ABC):
    """A stationary Gaussian sway given as a linear filter: the common interface."""

    kind: ClassVar[str]

    @abc.abstractmethod
    def to_linear_filter(self) -> LinearFilter:
        """The model as ẋ = A x + B ξ, v₀ = c₀ᵀx (:class:`LinearFilter`)."""

    @abc.abstractmethod
    def scaled_to_mean_square(self, value_m2: float) -> StochasticSway:
        """A copy whose stationary Var[v₀] is ``value_m2`` [m²] (the intensity scaled)."""

    def psd(self, omega_rad_per_s: ArrayLike) -> FloatArray:
        """Two-sided spectral density of v₀, S(ω) = |c₀ᵀ(iω − A)⁻¹B|²/(2π) [m² s].

        Var[v₀] = ∫_{−∞}^{∞} S(ω) dω. ``omega_rad_per_s`` is any array of ω [rad/s]; the result
        has its shape.
        """
        lf = self.to_linear_filter()
        return lf.output_psd(lf.c0, omega_rad_per_s)

    def stationary_covariance(self) -> FloatArray:
        """The stationary covariance P of the filter state (F × F): A P + P Aᵀ + B Bᵀ = 0."""
        lf = self.to_linear_filter()
        return lf.stationary_covariance()

    @property
    def stationary_variance_m2(self) -> float:
        """Stationary Var[v₀] = c₀ᵀ P c₀ [m²]."""
        lf = self.to_linear_filter()
        p = lf.stationary_covariance()
        return float(lf.c0 @ p @ lf.c0)

    def to_dict(self) -> dict[str, Any]:
        """The model as a plain dict with its ``kind`` (inverse: :func:`sway_from_dict`)."""
        return model_dict(self)


def rtol_zero(value: float, scale: float) -> bool:
    return abs(value) <= 1e-12 * scale


@dataclass(frozen=True, eq=False)
class LinearFilter(StochasticSway):
    """Any linear sway filter: ẋ = A x + B ξ(t) (unit white noise), v₀ = c₀ᵀx.

    The contract with the solvers: ``a`` (F, F), ``b`` (F,), ``c0``, ``c1 = Aᵀc₀``,
    ``c2 = Aᵀc₁`` (F,) so that v₀ = c₀ᵀx, v̇₀ = c₁ᵀx, v̈₀ = c₂ᵀx; ``labels`` and ``units`` name
    the F filter states (they are appended to the cable's state); ``initial_mean`` is E[x(0)]
    (the covariance starts at 0).

    Parameters
    ----------
    a : (F, F) array of float
        The drift matrix A [1/s]; stable (every eigenvalue with a negative real part).
    b : (F,) or (F, 1) array of float
        The noise column B (units of the states per √s).
    c0 : (F,) array of float
        The output vector of v₀ [m per unit state], not zero.
    labels : sequence of str
        F distinct, non-empty state names.
    units : sequence of str
        F unit strings (e.g. ``"m"``, ``"m/s"``).
    initial_mean : (F,) array of float, optional
        E[x(0)]; zeros if omitted.

    Raises
    ------
    ValueError
        Shapes that do not match (naming both); a non-finite entry; an eigenvalue of A with
        non-negative real part (giving it); c₀ᵀB ≠ 0 (white noise would reach v₀ directly, so v̇₀
        would not exist) or c₀ᵀAB ≠ 0 (white noise would reach v̇₀ directly, so v̈₀, which drives
        the cable, would not exist). "≠ 0" means larger than 1e-12 of max|A|·max|B|·max|c₀|
        (times max(1, max|A|) for c₀ᵀAB), as in the Rust core.
    """

    kind: ClassVar[str] = "linear_filter"

    a: FloatArray
    b: FloatArray
    c0: FloatArray
    labels: tuple[str, ...]
    units: tuple[str, ...]
    initial_mean: FloatArray | None = None

    if TYPE_CHECKING:  # the constructor converts what it is given (the fields hold the result)

        def __init__(
            self,
            a: ArrayLike,
            b: ArrayLike,
            c0: ArrayLike,
            labels: Sequence[str],
            units: Sequence[str],
            initial_mean: ArrayLike | None = None,
        ) -> None: ...

    def __post_init__(self) -> None:
        n = "LinearFilter"
        a = float_array(n, "a", self.a, 2)
        f = a.shape[0]
        if f == 0 or a.shape != (f, f):
            raise ValueError(f"invalid `LinearFilter.a` with shape {a.shape}: must be square")
        b_raw: Any = self.b
        if isinstance(b_raw, np.ndarray | list | tuple):
            try:
                arr = np.asarray(b_raw)
            except (TypeError, ValueError):
                arr = None
            if arr is not None and arr.ndim == 2 and arr.shape[1] == 1:
                b_raw = arr[:, 0]  # a column (F, 1)
        b = float_array(n, "b", b_raw, 1)
        c0 = float_array(n, "c0", self.c0, 1)
        mean = (
            frozen(np.zeros(f))
            if self.initial_mean is None
            else float_array(n, "initial_mean", self.initial_mean, 1)
        )
        labels = self._strings("labels", self.labels)
        units = self._strings("units", self.units)
        for name, size in (
            ("b", b.size),
            ("c0", c0.size),
            ("initial_mean", mean.size),
            ("labels", len(labels)),
            ("units", len(units)),
        ):
            if size != f:
                raise ValueError(
                    f"invalid `LinearFilter.{name}` with {size} entries: must have one per filter "
                    f"state (a is {f} × {f})"
                )
        for i, label in enumerate(labels):
            if not label:
                raise ValueError(f"invalid `LinearFilter.labels[{i}]` = '': must not be empty")
        if len(set(labels)) != len(labels):
            dup = next(x for x in labels if labels.count(x) > 1)
            raise ValueError(f"invalid `LinearFilter.labels`: {dup!r} appears twice")
        if not np.any(c0):
            raise ValueError("invalid `LinearFilter.c0`: all zero (v₀ would be 0)")
        if not np.any(b):
            raise ValueError("invalid `LinearFilter.b`: all zero (the filter would not be driven)")
        eig = np.linalg.eigvals(a)
        worst = eig[int(np.argmax(eig.real))]
        if not worst.real < 0.0:
            raise ValueError(
                f"invalid `LinearFilter.a`: eigenvalue {worst.real:.6g} {worst.imag:+.6g}i has a "
                "non-negative real part; A must be stable (every eigenvalue with a negative real "
                "part) for the sway to be stationary"
            )
        amax = float(np.abs(a).max())
        scale = amax * float(np.abs(b).max()) * float(np.abs(c0).max()) + np.finfo(float).tiny
        c1 = a.T @ c0
        d0, d1 = float(c0 @ b), float(c1 @ b)
        if not rtol_zero(d0, scale):
            raise ValueError(
                f"invalid `LinearFilter.c0`: c0ᵀb = {d0:.6g} must be 0 — white noise would "
                "reach v₀ directly, so v̇₀ would not exist (v₀ must have relative degree ≥ 3 "
                "with respect to the noise: c0ᵀb = 0 and c0ᵀAb = 0)"
            )
        if not rtol_zero(d1, scale * max(amax, 1.0)):
            raise ValueError(
                f"invalid `LinearFilter.c0`: c0ᵀAb = {d1:.6g} must be 0 — white noise would "
                "reach v̇₀ directly, so v̈₀ (which drives the cable) would not exist (v₀ must "
                "have relative degree ≥ 3 with respect to the noise: c0ᵀb = 0 and c0ᵀAb = 0)"
            )
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "c0", c0)
        object.__setattr__(self, "initial_mean", mean)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "units", units)

    @staticmethod
    def _strings(name: str, value: Any) -> tuple[str, ...]:
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise TypeError(
                f"LinearFilter.{name} must be a sequence of str, got {type(value).__name__}"
            )
        for i, x in enumerate(value):
            if not isinstance(x, str):
                raise TypeError(
                    f"LinearFilter.{name}[{i}] must be a str, got {type(x).__name__} ({x!r})"
                )
        return tuple(value)

    @property
    def dim(self) -> int:
        """Number of filter states F."""
        return int(self.a.shape[0])

    @property
    def c1(self) -> FloatArray:
        """c₁ = Aᵀc₀: v̇₀ = c₁ᵀx."""
        return frozen(self.a.T @ self.c0)

    @property
    def c2(self) -> FloatArray:
        """c₂ = Aᵀc₁: v̈₀ = c₂ᵀx."""
        return frozen(self.a.T @ self.c1)

    @property
    def mean0(self) -> FloatArray:
        """E[x(0)] (F,) (``initial_mean``, never None after construction)."""
        assert self.initial_mean is not None
        return self.initial_mean

    def to_linear_filter(self) -> LinearFilter:
        return self

    def output_psd(self, c: ArrayLike, omega_rad_per_s: ArrayLike) -> FloatArray:
        """Two-sided spectrum of the output y = cᵀx: |cᵀ(iω − A)⁻¹B|²/(2π) [unit(y)² s]."""
        cv = np.asarray(c, dtype=np.float64).reshape(-1)
        if cv.size != self.dim:
            raise ValueError(f"invalid `c` with {cv.size} entries: must have {self.dim}")
        w, _ = times_array(omega_rad_per_s)
        flat = w.reshape(-1)
        m = 1j * flat[:, None, None] * np.eye(self.dim) - self.a
        x = np.linalg.solve(
            m, np.broadcast_to(self.b.astype(complex), (flat.size, self.dim))[..., None]
        )
        h = x[..., 0] @ cv
        s = (h.real * h.real + h.imag * h.imag) / TWO_PI
        return np.asarray(s.reshape(w.shape), dtype=np.float64)

    def stationary_covariance(self) -> FloatArray:
        p = lyapunov(self.a, np.outer(self.b, self.b))
        return frozen(p)

    def scaled_to_mean_square(self, value_m2: float) -> LinearFilter:
        """A copy with B scaled so that the stationary Var[v₀] is ``value_m2`` [m²] (> 0)."""
        target = positive("LinearFilter", "scaled_to_mean_square.value_m2", value_m2)
        factor = math.sqrt(target / self.stationary_variance_m2)
        return dataclasses.replace(self, b=self.b * factor)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LinearFilter):
            return NotImplemented
        return (
            self.labels == other.labels
            and self.units == other.units
            and all(
                np.array_equal(x, y)
                for x, y in (
                    (self.a, other.a),
                    (self.b, other.b),
                    (self.c0, other.c0),
                    (self.mean0, other.mean0),
                )
            )
        )

    def __hash__(self) -> int:
        return hash(
            (
                self.a.tobytes(),
                self.b.tobytes(),
                self.c0.tobytes(),
                self.mean0.tobytes(),
                self.labels,
                self.units,
            )
        )


class Preset(StochasticSway):
    """A preset: its filter is built (and so checked) on construction."""

    _filter: LinearFilter

    def __post_init__(self) -> None:
        self._check_fields()
        object.__setattr__(self, "_filter", self._build())

    @abc.abstractmethod
    def _check_fields(self) -> None: ...

    @abc.abstractmethod
    def _build(self) -> LinearFilter: ...

    def to_linear_filter(self) -> LinearFilter:
        return self._filter

    def _normalise(self, rules: Mapping[str, str]) -> None:
        """Fields to float with their rule: "> 0", "≥ 0", "≠ 0" or "real"."""
        owner = type(self).__name__
        for name, rule in rules.items():
            value = getattr(self, name)
            if rule == "> 0":
                x = positive(owner, name, value)
            elif rule == "≥ 0":
                x = non_negative(owner, name, value)
            else:
                x = real(owner, name, value)
                if rule == "≠ 0" and x == 0.0:
                    raise ValueError(f"invalid `{owner}.{name}` = {x}: must be ≠ 0")
            object.__setattr__(self, name, x)


@dataclass(frozen=True)
class PaperFilter(Preset):
    """The paper's narrow-band sway (eq. 13–14; docs/model §6).

    States x = (v₀, v̇₀, X):

        v̈₀ + 2ζ_f Ω₀ v̇₀ + Ω₀² v₀ = X,   Ẋ + α X = α √(2π S₀) ξ(t),

    with α (eq. 14) chosen so that the stationary Var[v₀] equals the harmonic sway's mean square
    A₀²/2. α depends on A₀ and Ω₀, so the filter carries the harmonic it is matched to
    (``amplitude_m``, ``frequency_hz``; :meth:`from_params` takes them, with ζ_f and S₀, from the
    scalar :class:`~cablers.Params` fields). α and the noise amplitude α√(2πS₀) are computed with
    the same arithmetic as the Rust core (:func:`cablers.filter_alpha`), so the filter matrices
    are bitwise those of the 9-state model. The initial mean is the harmonic's state at t = 0,
    (0, A₀Ω₀, 0), as in the original model (docs/model §7).

    Parameters
    ----------
    damping_ratio : float
        ζ_f [-] (> 0).
    noise_intensity_m2_per_s3 : float
        S₀ [m²/s³]; must exceed ζ_f Ω₀³ A₀²/π (eq. 14).
    amplitude_m : float
        A₀ [m] of the harmonic matched (> 0).
    frequency_hz : float
        f₀ [Hz], Ω₀ = 2π f₀ (> 0).
    """

    kind: ClassVar[str] = "paper"

    damping_ratio: float = 0.001
    noise_intensity_m2_per_s3: float = 0.9
    amplitude_m: float = 0.1
    frequency_hz: float = 0.105

    def _check_fields(self) -> None:
        self._normalise(
            {
                "damping_ratio": "> 0",
                "noise_intensity_m2_per_s3": "> 0",
                "amplitude_m": "> 0",
                "frequency_hz": "> 0",
            }
        )
        omega = angular_frequency(self.frequency_hz)
        threshold = (
            self.damping_ratio * (omega * omega * omega) * (self.amplitude_m * self.amplitude_m)
        ) / math.pi
        if self.noise_intensity_m2_per_s3 <= threshold:
            raise ValueError(
                f"invalid `PaperFilter.noise_intensity_m2_per_s3` = "
                f"{self.noise_intensity_m2_per_s3}: must exceed ζ_f Ω₀³ A₀² / π = "
                f"{threshold:.6e} m²/s³ (eq. 14: the filtered noise must be able to carry the "
                "harmonic sway's mean square A₀²/2)"
            )

    @classmethod
    def from_params(cls, params: Params) -> PaperFilter:
        """The filter of the scalar fields ``filter_damping_ratio``,
        ``noise_intensity_m2_per_s3``, ``sway_amplitude_m`` and ``sway_frequency_hz``."""
        return cls(
            params.filter_damping_ratio,
            params.noise_intensity_m2_per_s3,
            params.sway_amplitude_m,
            params.sway_frequency_hz,
        )

    @property
    def omega_rad_per_s(self) -> float:
        """Ω₀ = 2π f₀ [rad/s]."""
        return angular_frequency(self.frequency_hz)

    @property
    def alpha_per_s(self) -> float:
        """α [1/s] of eq. 14, in the cancellation-free form α = Ω₀ r/(ζ_f + √(ζ_f² + r)),
        r = ζ_fΩ₀³A₀²/(πS₀ − ζ_fΩ₀³A₀²) (the Rust core's arithmetic)."""
        omega = self.omega_rad_per_s
        zeta = self.damping_ratio
        x = zeta * (omega * omega * omega) * (self.amplitude_m * self.amplitude_m)
        r = x / (math.pi * self.noise_intensity_m2_per_s3 - x)
        if r == 0.0:
            return 0.0
        return omega * r / (zeta + math.sqrt(zeta * zeta + r))

    @property
    def noise_amplitude(self) -> float:
        """α √(2π S₀) [m/s^(5/2)], the noise entry of B."""
        return self.alpha_per_s * math.sqrt(2.0 * math.pi * self.noise_intensity_m2_per_s3)

    def _build(self) -> LinearFilter:
        omega = self.omega_rad_per_s
        zeta = self.damping_ratio
        alpha = self.alpha_per_s
        noise = self.noise_amplitude
        if not (math.isfinite(alpha) and math.isfinite(noise) and alpha > 0.0):
            raise ValueError(
                f"invalid `PaperFilter.damping_ratio` = {zeta}: with noise_intensity_m2_per_s3 = "
                f"{self.noise_intensity_m2_per_s3} gives the filter pole α = {alpha} and noise "
                f"amplitude α√(2πS₀) = {noise}; both must be finite and α > 0"
            )
        a = np.array(
            [[0.0, 1.0, 0.0], [-omega * omega, -2.0 * zeta * omega, 1.0], [0.0, 0.0, -alpha]]
        )
        return LinearFilter(
            a,
            np.array([0.0, 0.0, noise]),
            np.array([1.0, 0.0, 0.0]),
            ("v0", "v0_dot", "X"),
            ("m", "m/s", "m/s^2"),
            np.array([0.0, self.amplitude_m * omega, 0.0]),
        )

    @property
    def stationary_variance_closed_form_m2(self) -> float:
        """πS₀α(α + 2ζ_fΩ₀)/(2ζ_fΩ₀³(Ω₀² + 2ζ_fΩ₀α + α²)) [m²] (docs/model §6; = A₀²/2)."""
        omega, zeta, alpha = self.omega_rad_per_s, self.damping_ratio, self.alpha_per_s
        s0 = self.noise_intensity_m2_per_s3
        return (
            math.pi
            * s0
            * alpha
            * (alpha + 2.0 * zeta * omega)
            / (2.0 * zeta * omega**3 * (omega * omega + 2.0 * zeta * omega * alpha + alpha * alpha))
        )

    def scaled_to_mean_square(self, value_m2: float) -> PaperFilter:
        """The paper's filter matched to the mean square ``value_m2`` [m²] (> 0).

        In this preset Var[v₀] = A₀²/2 by construction (eq. 14 picks α for it), so the match is
        eq. 14 itself with A₀ = √(2 value): α is recomputed, S₀ and ζ_f are kept. (The noise
        intensity cannot be scaled alone: α would follow it and the variance would not change.)
        """
        target = positive("PaperFilter", "scaled_to_mean_square.value_m2", value_m2)
        return dataclasses.replace(self, amplitude_m=math.sqrt(2.0 * target))
