"""Deterministic sway models (docs/model §12): v₀(t) given in time."""

from __future__ import annotations

import abc
import csv
import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, overload

import numpy as np
from numpy.typing import ArrayLike

from cablers._html import HtmlRepr
from cablers._pieces import (
    FloatArray,
    PiecewiseCubic,
    ReadOnlyState,
    Samples,
    angular_frequency,
    float_array,
    frozen,
    model_dict,
    non_negative,
    not_a_knot_spline,
    positive,
    same_length,
    times_array,
)

if TYPE_CHECKING:
    from cablers.params import Params


class DeterministicSway(ReadOnlyState, HtmlRepr, abc.ABC):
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
        return model_dict(self)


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
        return angular_frequency(self.frequency_hz)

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

    if TYPE_CHECKING:  # the constructor converts what it is given (the fields hold the result)

        def __init__(
            self,
            amplitudes_m: ArrayLike,
            frequencies_hz: ArrayLike,
            phases_rad: ArrayLike | None = None,
        ) -> None: ...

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
        return frozen(np.array([angular_frequency(float(f)) for f in self.frequencies_hz]))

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


@dataclass(frozen=True, eq=False, repr=False)
class Recorded(Samples, DeterministicSway):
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
    SAMPLE_FIELDS: ClassVar[tuple[str, str]] = ("times_s", "sway_m")

    times_s: FloatArray
    sway_m: FloatArray
    _curve: PiecewiseCubic = dataclasses.field(init=False, repr=False, compare=False)

    if TYPE_CHECKING:  # the constructor converts what it is given (the fields hold the result)

        def __init__(self, times_s: ArrayLike, sway_m: ArrayLike) -> None: ...

    def __post_init__(self) -> None:
        t, v = self._check_samples()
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
