"""Sway models: the motion v₀(t) of the top of the cable (docs/model §6, §12).

The sway enters the cable's equations only through v₀, v̇₀ and v̈₀ at the top.

Deterministic models (``v0(t)``, ``v0_dot(t)``, ``v0_ddot(t)``, vectorised over t):

- :class:`Harmonic` — v₀ = A₀ sin(2π f₀ t), the paper's sway;
- :class:`Harmonics` — v₀ = Σ_k A_k sin(2π f_k t + φ_k);
- :class:`Recorded` — a C² not-a-knot cubic spline through samples (tᵢ, v₀ᵢ) (from arrays or
  :meth:`~cablers.excitation.Recorded.from_csv`), given as the same piecewise cubic as a travel profile
  (:meth:`~cablers.excitation.Recorded.pieces`); the run must lie inside the record.

Stochastic models, each one linear filter (:class:`LinearFilter`)

    ẋ = A x + B ξ(t),  E[ξ(t) ξ(s)] = δ(t − s) (unit white noise),  v₀ = c₀ᵀx,

whose v̇₀ = c₁ᵀx and v̈₀ = c₂ᵀx must be states too (c₀ᵀB = 0, c₀ᵀAB = 0, c₁ = Aᵀc₀,
c₂ = Aᵀc₁), since v̈₀ drives the cable:

- :class:`PaperFilter` — eq. 13–14 of the paper, matched to the harmonic's mean square A₀²/2;
- :class:`KanaiTajimiBuilding`, :class:`CloughPenzienBuilding` — a building mode on seismic
  ground motion;
- :class:`WindBuilding` — a building mode driven by first-order filtered wind noise;
- :class:`LinearFilter` — any filter, given by its matrices.

Each has :meth:`~cablers.excitation.StochasticSway.to_linear_filter`, :meth:`~cablers.excitation.StochasticSway.psd` (the two-sided
spectrum S(ω) = |c₀ᵀ(iω − A)⁻¹B|²/(2π) [m² s], so that Var[v₀] = ∫ S dω over −∞…∞),
:meth:`~cablers.excitation.StochasticSway.stationary_covariance` (the Lyapunov solution),
:attr:`~cablers.excitation.StochasticSway.stationary_variance_m2` and
:meth:`~cablers.excitation.StochasticSway.scaled_to_mean_square`. :func:`psd_figure` draws the spectra.

Noise convention (the paper's): a white noise w "of intensity S" is w = √(2πS) ξ, i.e.
E[w(t) w(t + τ)] = 2πS δ(τ), so its two-sided spectrum is S.

All constructors check their fields: ``TypeError`` for a wrong type, ``ValueError`` naming the
field, its value and the rule.
"""

from __future__ import annotations

import abc
import csv
import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, overload

import numpy as np
from numpy.typing import ArrayLike

from cablers._pieces import (
    FloatArray,
    PiecewiseCubic,
    ReadOnlyState,
    float_array,
    frozen,
    non_negative,
    not_a_knot_spline,
    positive,
    real,
    same_length,
    strictly_increasing,
    times_array,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from cablers.params import Params

__all__ = [
    "CloughPenzienBuilding",
    "DeterministicSway",
    "Harmonic",
    "Harmonics",
    "KanaiTajimiBuilding",
    "LinearFilter",
    "PaperFilter",
    "Recorded",
    "StochasticSway",
    "WindBuilding",
    "psd_figure",
    "sway_from_dict",
]

_TWO_PI = 2.0 * math.pi


def _omega(frequency_hz: float) -> float:
    """Ω = 2π f [rad/s], as the Rust core computes it."""
    return 2.0 * math.pi * frequency_hz


# =============================================================================================
# Deterministic sway
# =============================================================================================


class DeterministicSway(ReadOnlyState, abc.ABC):
    """v₀(t) given in time [m]: the common interface of the deterministic sway models."""

    kind: ClassVar[str]

    @abc.abstractmethod
    def _derivative(self, t_s: ArrayLike, order: int) -> float | FloatArray: ...

    @overload
    def v0(self, t_s: float) -> float: ...
    @overload
    def v0(self, t_s: FloatArray | Sequence[float]) -> FloatArray: ...
    def v0(self, t_s: ArrayLike) -> float | FloatArray:
        """Sway v₀(t) [m] at time(s) t [s] (a float for a scalar t, else an array)."""
        return self._derivative(t_s, 0)

    @overload
    def v0_dot(self, t_s: float) -> float: ...
    @overload
    def v0_dot(self, t_s: FloatArray | Sequence[float]) -> FloatArray: ...
    def v0_dot(self, t_s: ArrayLike) -> float | FloatArray:
        """Sway velocity v̇₀(t) [m/s]."""
        return self._derivative(t_s, 1)

    @overload
    def v0_ddot(self, t_s: float) -> float: ...
    @overload
    def v0_ddot(self, t_s: FloatArray | Sequence[float]) -> FloatArray: ...
    def v0_ddot(self, t_s: ArrayLike) -> float | FloatArray:
        """Sway acceleration v̈₀(t) [m/s²]."""
        return self._derivative(t_s, 2)

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        """Times where v̈₀'s slope may change [s] (none for harmonics; the samples of a record)."""
        return ()

    def check_run(self, duration_s: float) -> None:
        """Check that the sway is defined over the run [0, duration_s]; ``ValueError`` if not.

        Harmonic sways are defined for all t; a :class:`Recorded` one only inside its record.
        """
        positive(type(self).__name__, "check_run.duration_s", duration_s)

    def to_dict(self) -> dict[str, Any]:
        """The model as a plain dict with its ``kind`` (inverse: :func:`sway_from_dict`)."""
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            if f.init:
                value = getattr(self, f.name)
                out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


@dataclass(frozen=True)
class Harmonic(DeterministicSway):
    """The paper's sway v₀ = A₀ sin(Ω₀ t), Ω₀ = 2π f₀ (docs/model §4).

    Parameters
    ----------
    amplitude_m : float
        A₀ [m] (≥ 0).
    frequency_hz : float
        f₀ [Hz] (> 0).
    """

    kind: ClassVar[str] = "harmonic"

    amplitude_m: float = 0.1
    frequency_hz: float = 0.105

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "amplitude_m", non_negative("Harmonic", "amplitude_m", self.amplitude_m)
        )
        object.__setattr__(
            self, "frequency_hz", positive("Harmonic", "frequency_hz", self.frequency_hz)
        )

    @classmethod
    def from_params(cls, params: Params) -> Harmonic:
        """The harmonic of the scalar fields ``sway_amplitude_m``, ``sway_frequency_hz``."""
        return cls(params.sway_amplitude_m, params.sway_frequency_hz)

    @property
    def omega_rad_per_s(self) -> float:
        """Ω₀ = 2π f₀ [rad/s]."""
        return _omega(self.frequency_hz)

    def to_harmonics(self) -> Harmonics:
        """The same sway as a one-term :class:`Harmonics` (phase 0)."""
        return Harmonics(np.array([self.amplitude_m]), np.array([self.frequency_hz]), np.zeros(1))

    def _derivative(self, t_s: ArrayLike, order: int) -> float | FloatArray:
        t, scalar = times_array(t_s)
        w, a = self.omega_rad_per_s, self.amplitude_m
        if order == 0:
            y = a * np.sin(w * t)
        elif order == 1:
            y = a * w * np.cos(w * t)
        else:
            y = -a * w * w * np.sin(w * t)
        return float(y) if scalar else np.asarray(y, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Harmonics(DeterministicSway):
    """A sum of harmonics v₀ = Σ_k A_k sin(2π f_k t + φ_k).

    :class:`Harmonic` is the one-term case with φ = 0.

    Parameters
    ----------
    amplitudes_m : (K,) array of float
        A_k [m] (≥ 0), K ≥ 1.
    frequencies_hz : (K,) array of float
        f_k [Hz] (> 0).
    phases_rad : (K,) array of float, optional
        φ_k [rad] (finite); zeros if omitted.
    """

    kind: ClassVar[str] = "harmonics"

    amplitudes_m: FloatArray
    frequencies_hz: FloatArray
    phases_rad: FloatArray | None = None

    def __post_init__(self) -> None:
        n = "Harmonics"
        amp = float_array(n, "amplitudes_m", self.amplitudes_m, 1)
        freq = float_array(n, "frequencies_hz", self.frequencies_hz, 1)
        phase = (
            frozen(np.zeros(amp.size))
            if self.phases_rad is None
            else float_array(n, "phases_rad", self.phases_rad, 1)
        )
        same_length(n, ("amplitudes_m", "frequencies_hz", "phases_rad"), (amp, freq, phase))
        if amp.size == 0:
            raise ValueError("invalid `Harmonics.amplitudes_m`: needs at least one term")
        for name, arr, rule in (("amplitudes_m", amp, "≥ 0"), ("frequencies_hz", freq, "> 0")):
            bad = np.flatnonzero(arr < 0.0 if rule == "≥ 0" else arr <= 0.0)
            if bad.size:
                i = int(bad[0])
                raise ValueError(f"invalid `Harmonics.{name}[{i}]` = {arr[i]}: must be {rule}")
        object.__setattr__(self, "amplitudes_m", amp)
        object.__setattr__(self, "frequencies_hz", freq)
        object.__setattr__(self, "phases_rad", phase)

    @property
    def omegas_rad_per_s(self) -> FloatArray:
        """Ω_k = 2π f_k [rad/s] (what the Rust core consumes)."""
        return frozen(np.array([_omega(float(f)) for f in self.frequencies_hz]))

    @property
    def phases(self) -> FloatArray:
        """φ_k [rad] (never None after construction)."""
        assert self.phases_rad is not None
        return self.phases_rad

    def _derivative(self, t_s: ArrayLike, order: int) -> float | FloatArray:
        t, scalar = times_array(t_s)
        w = self.omegas_rad_per_s
        arg = np.multiply.outer(t, w) + self.phases
        a = self.amplitudes_m
        if order == 0:
            y = np.sin(arg) @ a
        elif order == 1:
            y = np.cos(arg) @ (a * w)
        else:
            y = np.sin(arg) @ (-a * w * w)
        return float(y) if scalar else np.asarray(y, dtype=np.float64)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Harmonics):
            return NotImplemented
        return all(
            np.array_equal(x, y)
            for x, y in (
                (self.amplitudes_m, other.amplitudes_m),
                (self.frequencies_hz, other.frequencies_hz),
                (self.phases, other.phases),
            )
        )

    def __hash__(self) -> int:
        return hash(
            (self.amplitudes_m.tobytes(), self.frequencies_hz.tobytes(), self.phases.tobytes())
        )


@dataclass(frozen=True, eq=False)
class Recorded(DeterministicSway):
    """A recorded sway: the C² not-a-knot cubic spline through samples (tᵢ, v₀ᵢ).

    v₀ passes through every sample with v̇₀ and v̈₀ continuous (v̈₀ is piecewise linear), the same
    spline as :class:`~cablers.travel.Tabulated`. It is defined on [t₀, t_{n−1}] only: evaluating
    outside is a ``ValueError`` and :meth:`check_run` requires the run inside the record.

    Parameters
    ----------
    times_s : (n,) array of float
        Sample times [s], strictly increasing, n ≥ 2.
    sway_m : (n,) array of float
        v₀ at those times [m].
    """

    kind: ClassVar[str] = "recorded"

    times_s: FloatArray
    sway_m: FloatArray
    _curve: PiecewiseCubic = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = float_array("Recorded", "times_s", self.times_s, 1)
        v = float_array("Recorded", "sway_m", self.sway_m, 1)
        same_length("Recorded", ("times_s", "sway_m"), (t, v))
        strictly_increasing("Recorded", "times_s", t)
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "sway_m", v)
        curve = PiecewiseCubic(
            t.copy(),
            not_a_knot_spline(t, v),
            owner="Recorded",
            note=", the interval of its samples (no extrapolation)",
        )
        object.__setattr__(self, "_curve", curve)

    def pieces(self) -> tuple[FloatArray, FloatArray]:
        """The spline v₀(t): (breakpoints_s (K + 1,), coefficients (K, 4)), K = n − 1.

        breakpoints_s are the sample times t₀ … t_K [s]; on [t_k, t_{k+1}),
        v₀ = c₀ + c₁τ + c₂τ² + c₃τ³ with τ = t − t_k [m, m/s, m/s², m/s³]. Defined on
        [t₀, t_K] only. Read-only copies.
        """
        return self._curve.pieces()

    @property
    def breakpoints_s(self) -> tuple[float, ...]:
        """The sample times [s] (where v̈₀'s slope changes)."""
        return self._curve.finite_breakpoints()

    def _derivative(self, t_s: ArrayLike, order: int) -> float | FloatArray:
        result: float | FloatArray = self._curve.evaluate(t_s, order)
        return result

    def check_run(self, duration_s: float) -> None:
        """``ValueError`` unless the record covers the run [0, duration_s] (no extrapolation)."""
        t_end = positive("Recorded", "check_run.duration_s", duration_s)
        t0, t1 = float(self.times_s[0]), float(self.times_s[-1])
        if t0 > 0.0 or t1 < t_end:
            raise ValueError(
                f"invalid `Recorded.times_s` covering [{t0}, {t1}] s: the record must cover the "
                f"run [0, duration_s = {t_end}] s (a record is not extrapolated)"
            )

    @classmethod
    def from_csv(
        cls,
        path: str | os.PathLike[str],
        time_column: int | str = 0,
        sway_column: int | str = 1,
        *,
        delimiter: str = ",",
    ) -> Recorded:
        """Read a record from a CSV file.

        Lines that are empty or start with ``#`` are skipped. The first remaining line is a
        header if one of its fields is not a number; columns are chosen by 0-based index or, with
        a header, by name.

        Parameters
        ----------
        path : str or path-like
            The file.
        time_column, sway_column : int or str
            The columns of t [s] and of v₀ [m] (index, or header name).
        delimiter : str, default ","
            The field separator.

        Raises
        ------
        OSError
            The file cannot be opened (the message names it).
        ValueError
            The contents cannot be read (``"<file>:<line>: …"``): not text, a missing column, a
            field that is not a number or not finite, times not strictly increasing, fewer than
            two samples.
        """
        for spec, role in ((time_column, "time_column"), (sway_column, "sway_column")):
            if isinstance(spec, bool) or not isinstance(spec, int | str):
                raise TypeError(f"{role} must be an int or a str, got {type(spec).__name__}")
            if isinstance(spec, int) and spec < 0:
                raise ValueError(f"invalid `{role}` = {spec}: must be ≥ 0")
        name = os.fspath(path)
        try:
            with open(name, encoding="utf-8", newline="") as handle:
                lines = handle.read().splitlines()
        except UnicodeDecodeError as exc:
            raise ValueError(f"{name}: not a UTF-8 text file ({exc.reason})") from None
        rows = [
            (number, line)
            for number, line in enumerate(lines, start=1)
            if line.strip() and not line.lstrip().startswith("#")
        ]
        if not rows:
            raise ValueError(f"{name}: no data (empty, or only comments)")
        parsed = [(number, next(csv.reader([line], delimiter=delimiter))) for number, line in rows]

        def is_number(text: str) -> bool:
            try:
                float(text)
            except ValueError:
                return False
            return True

        header_line, first = parsed[0]
        header = [f.strip() for f in first] if not all(is_number(f) for f in first) else None
        data = parsed[1:] if header is not None else parsed

        def column(spec: int | str, role: str) -> int:
            if isinstance(spec, str):
                if header is None:
                    raise ValueError(
                        f"{name}:{header_line}: {role} = {spec!r} names a column but the file "
                        "has no header line"
                    )
                if spec not in header:
                    raise ValueError(
                        f"{name}:{header_line}: no column {spec!r} for {role} in the header "
                        f"{header}"
                    )
                return header.index(spec)
            return spec

        it, iv = column(time_column, "time_column"), column(sway_column, "sway_column")
        times: list[float] = []
        sway: list[float] = []
        numbers: list[int] = []
        for number, fields in data:
            values = []
            for idx, role in ((it, "time"), (iv, "sway")):
                if idx >= len(fields):
                    raise ValueError(
                        f"{name}:{number}: has {len(fields)} field(s), no column {idx} for the "
                        f"{role}"
                    )
                text = fields[idx].strip()
                try:
                    x = float(text)
                except ValueError:
                    raise ValueError(
                        f"{name}:{number}: the {role} field {text!r} (column {idx}) is not a number"
                    ) from None
                if not math.isfinite(x):
                    raise ValueError(f"{name}:{number}: the {role} value {x} must be finite")
                values.append(x)
            if times and values[0] <= times[-1]:
                raise ValueError(
                    f"{name}:{number}: time {values[0]} s does not follow the previous "
                    f"{times[-1]} s (line {numbers[-1]}); times must be strictly increasing"
                )
            times.append(values[0])
            sway.append(values[1])
            numbers.append(number)
        if len(times) < 2:
            raise ValueError(f"{name}: {len(times)} sample(s); a record needs at least 2")
        return cls(np.array(times), np.array(sway))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Recorded):
            return NotImplemented
        return bool(
            np.array_equal(self.times_s, other.times_s)
            and np.array_equal(self.sway_m, other.sway_m)
        )

    def __hash__(self) -> int:
        return hash((self.times_s.tobytes(), self.sway_m.tobytes()))

    def __repr__(self) -> str:
        t = self.times_s
        return f"Recorded(<{t.size} samples on [{t[0]}, {t[-1]}] s>)"


# =============================================================================================
# Stochastic sway: linear filters
# =============================================================================================


def _lyapunov(a: FloatArray, q: FloatArray) -> FloatArray:
    """P with A P + P Aᵀ + Q = 0 (A stable), symmetrised.

    SciPy's Bartels–Stewart solver when SciPy is installed, else the Kronecker form
    (I ⊗ A + A ⊗ I) vec P = −vec Q (exact for the small filters here).
    """
    try:
        from scipy.linalg import solve_continuous_lyapunov
    except ImportError:  # pragma: no cover - exercised through _lyapunov_kron in the tests
        p = _lyapunov_kron(a, q)
    else:
        p = np.asarray(solve_continuous_lyapunov(a, -q), dtype=np.float64)
    return 0.5 * (p + p.T)


def _lyapunov_kron(a: FloatArray, q: FloatArray) -> FloatArray:
    n = a.shape[0]
    eye = np.eye(n)
    op = np.kron(a, eye) + np.kron(eye, a)
    p = np.linalg.solve(op, -q.reshape(-1)).reshape(n, n)
    return np.asarray(0.5 * (p + p.T), dtype=np.float64)


class StochasticSway(ReadOnlyState, abc.ABC):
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
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            if f.init:
                value = getattr(self, f.name)
                out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


def _rtol_zero(value: float, scale: float) -> bool:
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
        if not _rtol_zero(d0, scale):
            raise ValueError(
                f"invalid `LinearFilter.c0`: c0ᵀb = {d0:.6g} must be 0 — white noise would "
                "reach v₀ directly, so v̇₀ would not exist (v₀ must have relative degree ≥ 3 "
                "with respect to the noise: c0ᵀb = 0 and c0ᵀAb = 0)"
            )
        if not _rtol_zero(d1, scale * max(amax, 1.0)):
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
        s = (h.real * h.real + h.imag * h.imag) / _TWO_PI
        return np.asarray(s.reshape(w.shape), dtype=np.float64)

    def stationary_covariance(self) -> FloatArray:
        p = _lyapunov(self.a, np.outer(self.b, self.b))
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


class _Preset(StochasticSway):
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


# ---------------------------------------------------------------------------------------------
# The paper's filter
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PaperFilter(_Preset):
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
        omega = _omega(self.frequency_hz)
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
        return _omega(self.frequency_hz)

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


# ---------------------------------------------------------------------------------------------
# Building presets
# ---------------------------------------------------------------------------------------------


def _scaled_intensity(model: _Preset, field_name: str, value_m2: float) -> Any:
    """A copy of a preset (a dataclass) with the intensity ``field_name`` scaled to give the
    stationary Var[v₀] = ``value_m2``: Var is proportional to the intensity."""
    target = positive(type(model).__name__, "scaled_to_mean_square.value_m2", value_m2)
    factor = target / model.stationary_variance_m2
    instance: Any = model
    return dataclasses.replace(instance, **{field_name: getattr(model, field_name) * factor})


class _SeismicBuilding(_Preset):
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
        return _omega(self.building_frequency_hz)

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
class WindBuilding(_Preset):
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
        wb, zb = _omega(self.building_frequency_hz), self.building_damping_ratio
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


# =============================================================================================
# Figures and run files
# =============================================================================================


def _default_omegas(models: Sequence[StochasticSway]) -> FloatArray:
    """A log grid over the models' poles, refined around each lightly damped one."""
    eig = np.concatenate([np.linalg.eigvals(m.to_linear_filter().a) for m in models])
    mags = np.abs(eig)
    lo, hi = float(mags.min()) / 30.0, float(mags.max()) * 30.0
    grid = [np.geomspace(lo, hi, 2000)]
    for e in eig:
        if e.imag > 0.0:
            width = max(-e.real, 1e-12)
            grid.append(e.imag + width * np.linspace(-20.0, 20.0, 401))
    w = np.unique(np.concatenate(grid))
    return np.asarray(w[w > 0.0], dtype=np.float64)


def psd_figure(
    models: StochasticSway | Mapping[str, StochasticSway],
    omega_rad_per_s: ArrayLike | None = None,
    ax: Axes | None = None,
) -> Figure:
    """A log–log figure of the two-sided spectra S_v₀(ω) [m² s] of one or more sway models.

    Parameters
    ----------
    models : StochasticSway or mapping of label to StochasticSway
        The model(s); a mapping gives the legend labels.
    omega_rad_per_s : array of float, optional
        ω [rad/s] (> 0); by default a grid spanning the poles, refined around sharp peaks.
    ax : matplotlib Axes, optional
        Draw on it; otherwise a new Figure (no ``pyplot``, no global state).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    if isinstance(models, StochasticSway):
        named: dict[str, StochasticSway] = {type(models).__name__: models}
    elif isinstance(models, Mapping):
        named = dict(models)
        for label, m in named.items():
            if not isinstance(m, StochasticSway):
                raise TypeError(f"models[{label!r}] must be a stochastic sway model")
    else:
        raise TypeError(
            f"models must be a stochastic sway model or a mapping of them, got "
            f"{type(models).__name__}"
        )
    if not named:
        raise ValueError("invalid `models`: empty")
    if omega_rad_per_s is None:
        w = _default_omegas(list(named.values()))
    else:
        w = float_array("psd_figure", "omega_rad_per_s", omega_rad_per_s, 1)
        if np.any(w <= 0.0):
            raise ValueError("invalid `omega_rad_per_s`: every ω must be > 0 (log axis)")
    if ax is None:
        fig = Figure(figsize=(7.0, 4.5), layout="constrained")
        axis = fig.subplots()
    else:
        parent = ax.get_figure()
        if not isinstance(parent, Figure):
            raise TypeError("ax must belong to a matplotlib Figure")
        fig, axis = parent, ax
    for label, m in named.items():
        var = m.stationary_variance_m2
        axis.loglog(w, m.psd(w), label=f"{label} (σ = {math.sqrt(var):.3g} m)")
    axis.set_xlabel("circular frequency $\\omega$ [rad/s]")
    axis.set_ylabel("$S_{v_0}(\\omega)$ [m² s] (two-sided)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend()
    return fig


_STOCHASTIC_KINDS: dict[str, type[Any]] = {
    cls.kind: cls
    for cls in (PaperFilter, KanaiTajimiBuilding, CloughPenzienBuilding, WindBuilding, LinearFilter)
}
_DETERMINISTIC_KINDS: dict[str, type[Any]] = {
    cls.kind: cls for cls in (Harmonic, Harmonics, Recorded)
}


def sway_from_dict(data: Mapping[str, Any]) -> DeterministicSway | StochasticSway:
    """A sway model from its ``to_dict`` form (a ``[sway]`` or ``[sway_filter]`` table).

    ``kind``: ``harmonic``, ``harmonics``, ``recorded`` (deterministic) or ``paper``,
    ``kanai_tajimi``, ``clough_penzien``, ``wind``, ``linear_filter`` (stochastic); the other
    keys are the class's fields. ``ValueError`` for an unknown kind or key.
    """
    if not isinstance(data, Mapping):
        raise TypeError(f"sway must be a table (mapping), got {type(data).__name__}")
    rest = dict(data)
    kind = rest.pop("kind", None)
    kinds = {**_DETERMINISTIC_KINDS, **_STOCHASTIC_KINDS}
    if kind not in kinds:
        raise ValueError(
            f"invalid `sway.kind` = {kind!r}: must be one of {', '.join(sorted(kinds))}"
        )
    cls = kinds[kind]
    allowed = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(rest) - allowed)
    if unknown:
        raise ValueError(
            f"invalid `sway`: unknown key(s) {', '.join(unknown)} for kind {kind!r} "
            f"(allowed: {', '.join(sorted(allowed))})"
        )
    model: DeterministicSway | StochasticSway = cls(**rest)
    return model
