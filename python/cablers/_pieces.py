"""Piecewise cubics, the one representation of L(t) and of a recorded v₀(t) (docs/model §11–§12).

Private helpers shared by :mod:`cablers.travel` and :mod:`cablers.excitation`: input checks that
name the field, the piecewise cubic itself (evaluation, exact extremes, first exit from an
interval) and the not-a-knot cubic spline through samples.

Convention (the contract with the Rust core): ``breaks`` has K + 1 entries t₀ < t₁ < … < t_K,
``coefficients`` is (K, 4); on [t_k, t_{k+1}) with τ = t − t_k

    y(t) = c₀ + c₁ τ + c₂ τ² + c₃ τ³,

the last piece holding up to t_K. The curve is defined on [t₀, t_K] and evaluating outside is an
error: t₀ = 0 and t_K = +∞ for an analytic profile (defined from the start of the run on), t₀ and
t_K the first and last sample for a spline through samples. (The Rust core may extend the first
piece before t₀ and the last after t_K; the run [0, t_end] is checked to lie in [t₀, t_K].)
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


# ---------------------------------------------------------------------------------------------
# Input checks
# ---------------------------------------------------------------------------------------------


#: 2π.
TWO_PI: float = 2.0 * math.pi


def angular_frequency(frequency_hz: float) -> float:
    """Ω = 2π f [rad/s] of a frequency f [Hz], as the Rust core computes it."""
    return 2.0 * math.pi * frequency_hz


def real(owner: str, name: str, value: Any) -> float:
    """``value`` as a finite float; ``TypeError`` if it is not a real number (bool included)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise TypeError(
            f"{owner}.{name} must be a real number, got {type(value).__name__} ({value!r})"
        )
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"invalid `{owner}.{name}` = {x}: must be finite")
    return x


def positive(owner: str, name: str, value: Any) -> float:
    """A finite float > 0."""
    x = real(owner, name, value)
    if x <= 0.0:
        raise ValueError(f"invalid `{owner}.{name}` = {x}: must be > 0")
    return x


def non_negative(owner: str, name: str, value: Any) -> float:
    """A finite float ≥ 0."""
    x = real(owner, name, value)
    if x < 0.0:
        raise ValueError(f"invalid `{owner}.{name}` = {x}: must be ≥ 0")
    return x


def real_array(label: str, value: Any) -> np.ndarray:
    """``np.asarray(value)``, an array of real numbers (``TypeError`` naming ``label`` for ragged
    nesting or another dtype)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise TypeError(f"{label} must be an array of real numbers: {exc}") from None
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{label} must be an array of real numbers, got dtype {raw.dtype}")
    return raw


def float_array(owner: str, name: str, value: Any, ndim: int) -> FloatArray:
    """A read-only, contiguous float64 copy of ``value`` with ``ndim`` dimensions, all finite.

    ``TypeError`` for non-numeric input; ``ValueError`` for a wrong dimension or a non-finite
    entry (naming its index).
    """
    if isinstance(value, str | bytes):
        raise TypeError(f"{owner}.{name} must be an array of real numbers, got a string")
    raw = real_array(f"{owner}.{name}", value)
    if raw.ndim != ndim:
        raise ValueError(
            f"invalid `{owner}.{name}` with shape {raw.shape}: must be {ndim}-dimensional"
        )
    arr = np.array(raw, dtype=np.float64, order="C", copy=True)
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        where = idx[0] if len(idx) == 1 else idx
        raise ValueError(f"invalid `{owner}.{name}[{where}]` = {arr[idx]}: must be finite")
    arr.setflags(write=False)
    return arr


def strictly_increasing(owner: str, name: str, times: FloatArray, minimum: int = 2) -> None:
    """``ValueError`` unless ``times`` has ≥ ``minimum`` entries, strictly increasing."""
    if times.size < minimum:
        raise ValueError(
            f"invalid `{owner}.{name}` with {times.size} samples: needs at least {minimum}"
        )
    steps = np.diff(times)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(
            f"invalid `{owner}.{name}[{i}]` = {times[i]}: times must be strictly increasing "
            f"(follows {name}[{i - 1}] = {times[i - 1]})"
        )


def times_array(t_s: ArrayLike) -> tuple[FloatArray, bool]:
    """(t as a float64 array, whether the input was a scalar); every t must be finite."""
    try:
        raw = np.asarray(t_s)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"t_s must be a real number or an array of them: {exc}") from None
    if raw.dtype.kind not in "iuf" or isinstance(t_s, bool):
        raise TypeError(f"t_s must be a real number or an array of them, got {raw.dtype}")
    t = raw.astype(np.float64, copy=False)
    if not np.all(np.isfinite(t)):
        raise ValueError("invalid `t_s`: every time must be finite")
    return t, t.ndim == 0


def same_length(owner: str, names: Sequence[str], arrays: Sequence[FloatArray]) -> None:
    """``ValueError`` unless the 1-D arrays have the same length."""
    sizes = [a.size for a in arrays]
    if len(set(sizes)) > 1:
        detail = ", ".join(f"{n} has {s}" for n, s in zip(names, sizes, strict=True))
        raise ValueError(f"invalid `{owner}`: {detail} entries; they must have the same length")


def frozen(a: FloatArray) -> FloatArray:
    """``a`` made read-only (in place) and returned."""
    a.setflags(write=False)
    return a


# ---------------------------------------------------------------------------------------------
# Polynomial helpers
# ---------------------------------------------------------------------------------------------


def quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of a x² + b x + c (numerically stable; degenerate cases handled)."""
    if a == 0.0:
        if b == 0.0:
            return []
        return [-c / b]
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return []
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:  # b = 0 and c = 0
        return [0.0]
    return [q / a, c / q]


def _poly_value(c: Sequence[float], tau: float, order: int) -> float:
    c0, c1, c2, c3 = c
    if order == 0:
        return c0 + c1 * tau + c2 * tau * tau + c3 * tau * tau * tau
    if order == 1:
        return c1 + 2.0 * c2 * tau + 3.0 * c3 * tau * tau
    if order == 2:
        return 2.0 * c2 + 6.0 * c3 * tau
    return 6.0 * c3


def _cubic_roots_in(c: Sequence[float], lo: float, hi: float) -> list[float]:
    """Real roots τ of c₀ + c₁τ + c₂τ² + c₃τ³ in [lo, hi], polished by Newton steps."""
    c0, c1, c2, c3 = c
    poly = [c3, c2, c1, c0]
    while poly and poly[0] == 0.0:
        poly.pop(0)
    if len(poly) <= 1:
        return []
    roots = np.roots(poly)
    found = []
    scale = max(1.0, abs(lo), abs(hi))
    for r in roots:
        if abs(r.imag) > 1e-7 * max(1.0, abs(r)):
            continue
        x = float(r.real)
        for _ in range(3):
            d = _poly_value(c, x, 1)
            if d == 0.0:
                break
            x -= _poly_value(c, x, 0) / d
        if lo - 1e-12 * scale <= x <= hi + 1e-12 * scale:
            found.append(min(max(x, lo), hi))
    return sorted(found)


# ---------------------------------------------------------------------------------------------
# The piecewise cubic
# ---------------------------------------------------------------------------------------------


class ReadOnlyState:
    """Mixin of the model classes: the arrays they hold are read-only when built, and again
    after ``pickle`` and ``copy.deepcopy`` (which rebuild arrays as writeable ones)."""

    __slots__ = ()

    def __setstate__(self, state: Any) -> None:
        items: dict[str, Any] = {}
        if isinstance(state, tuple):  # (dict, slots) of the default protocol
            items.update(state[0] or {})
            items.update(state[1] or {})
        else:
            items.update(state or {})
        for key, value in items.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, key, value)


class Samples:
    """Mixin of the models given by samples (``Recorded``, ``Tabulated``; their dataclasses have
    ``eq=False, repr=False``): equality and hash by the sample arrays named in ``SAMPLE_FIELDS`` (times
    first), and a short repr."""

    __slots__ = ()

    SAMPLE_FIELDS: ClassVar[tuple[str, str]]

    def _check_samples(self) -> tuple[FloatArray, FloatArray]:
        """Check and freeze the sample arrays (1-D, finite, the same length, the times
        strictly increasing); returns (times, values)."""
        owner = type(self).__name__
        times_name, values_name = self.SAMPLE_FIELDS
        t = float_array(owner, times_name, getattr(self, times_name), 1)
        v = float_array(owner, values_name, getattr(self, values_name), 1)
        same_length(owner, self.SAMPLE_FIELDS, (t, v))
        strictly_increasing(owner, times_name, t)
        object.__setattr__(self, times_name, t)
        object.__setattr__(self, values_name, v)
        return t, v

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, type(self)):
            return NotImplemented
        return all(np.array_equal(getattr(self, f), getattr(other, f)) for f in self.SAMPLE_FIELDS)

    def __hash__(self) -> int:
        return hash(tuple(getattr(self, f).tobytes() for f in self.SAMPLE_FIELDS))

    def __repr__(self) -> str:
        t = getattr(self, self.SAMPLE_FIELDS[0])
        return f"{type(self).__name__}(<{t.size} samples on [{t[0]}, {t[-1]}] s>)"


def model_dict(model: Any) -> dict[str, Any]:
    """A model (a dataclass with a ``kind``) as a plain dict of ``kind`` and its constructor
    fields, arrays as lists (the form of a run file's model table)."""
    out: dict[str, Any] = {"kind": model.kind}
    for f in dataclasses.fields(model):
        if f.init:
            value = getattr(model, f.name)
            out[f.name] = value.tolist() if isinstance(value, np.ndarray) else value
    return out


class PiecewiseCubic(ReadOnlyState):
    """y(t) on [t₀, t_K] from (K + 1,) breakpoints and (K, 4) coefficients (module docstring).

    ``owner`` names the profile in error messages; ``note`` is appended to the message for a
    time outside [t₀, t_K].
    """

    __slots__ = ("breaks", "coefficients", "note", "owner")

    def __init__(
        self, breaks: FloatArray, coefficients: FloatArray, *, owner: str, note: str = ""
    ) -> None:
        breaks = np.array(breaks, dtype=np.float64)
        coefficients = np.array(coefficients, dtype=np.float64).reshape(-1, 4)
        if breaks.shape != (coefficients.shape[0] + 1,):
            raise AssertionError(
                f"{owner}: {breaks.shape} breakpoints for {coefficients.shape[0]} pieces"
            )
        if not np.all(np.diff(breaks) > 0.0) or not np.all(np.isfinite(breaks[:-1])):
            raise AssertionError(f"{owner}: breakpoints not strictly increasing: {breaks}")
        if not np.all(np.isfinite(coefficients)):
            raise AssertionError(f"{owner}: non-finite coefficients")
        self.breaks = frozen(breaks)
        self.coefficients = frozen(coefficients)
        self.owner = owner
        self.note = note

    @property
    def domain(self) -> tuple[float, float]:
        """[t₀, t_K]: the times at which y may be evaluated [s]."""
        return float(self.breaks[0]), float(self.breaks[-1])

    def pieces(self) -> tuple[FloatArray, FloatArray]:
        """(breakpoints (K + 1,), coefficients (K, 4)), read-only copies."""
        return frozen(self.breaks.copy()), frozen(self.coefficients.copy())

    def finite_breakpoints(self) -> tuple[float, ...]:
        """The finite breakpoints [s]."""
        return tuple(float(t) for t in self.breaks if math.isfinite(t))

    def _locate(self, t: FloatArray) -> NDArray[np.intp]:
        lo, hi = self.domain
        outside = (t < lo) | (t > hi)
        if np.any(outside):
            bad = float(t[outside].flat[0])
            raise ValueError(
                f"invalid `t_s` = {bad}: {self.owner} is defined on [{lo}, {hi}] s{self.note}"
            )
        k = np.searchsorted(self.breaks, t, side="right") - 1
        return np.clip(k, 0, self.coefficients.shape[0] - 1)

    def evaluate(self, t_s: ArrayLike, order: int) -> Any:
        """The ``order``-th derivative (0–3) at t (a float for a scalar t, else an array)."""
        t, scalar = times_array(t_s)
        k = self._locate(t)
        tau = t - self.breaks[k]
        c = self.coefficients[k]
        c0, c1, c2, c3 = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
        if order == 0:
            y = c0 + c1 * tau + c2 * tau * tau + c3 * tau * tau * tau
        elif order == 1:
            y = c1 + 2.0 * c2 * tau + 3.0 * c3 * tau * tau
        elif order == 2:
            y = 2.0 * c2 + 6.0 * c3 * tau
        else:
            y = 6.0 * c3 + 0.0 * tau
        if scalar:
            return float(y)
        return np.asarray(y, dtype=np.float64)

    def _spans(self, t0: float, t1: float) -> list[tuple[int, float, float]]:
        """(piece, τ_start, τ_end) of the pieces covering [t0, t1], in order."""
        out = []
        k_count = self.coefficients.shape[0]
        for k in range(k_count):
            start, end = float(self.breaks[k]), float(self.breaks[k + 1])
            a, b = max(start, t0), min(end, t1)
            if a > b or (a == b == end and k < k_count - 1):
                continue  # empty, or the single point the next piece starts at
            out.append((k, a - float(self.breaks[k]), b - float(self.breaks[k])))
        return out

    def extremes(self, t0: float, t1: float, order: int) -> tuple[tuple[float, float], ...]:
        """((min, t_min), (max, t_max)) of the ``order``-th derivative over [t0, t1], exactly.

        Each piece is evaluated on its closed sub-interval (its own polynomial at both ends) and
        at the real roots of its next derivative inside; nothing is sampled.
        """
        lo: tuple[float, float] = (math.inf, t0)
        hi: tuple[float, float] = (-math.inf, t0)
        for k, ta, tb in self._spans(t0, t1):
            c = self.coefficients[k].tolist()
            tk = float(self.breaks[k])
            cand = [ta, tb]
            if order == 0:
                cand += [x for x in quadratic_roots(3.0 * c[3], 2.0 * c[2], c[1]) if ta < x < tb]
            elif order == 1 and c[3] != 0.0:
                x = -c[2] / (3.0 * c[3])
                if ta < x < tb:
                    cand.append(x)
            for tau in cand:
                y = _poly_value(c, tau, order)
                if y < lo[0]:
                    lo = (y, tk + tau)
                if y > hi[0]:
                    hi = (y, tk + tau)
        return lo, hi

    def first_exit(
        self, t0: float, t1: float, low: float, high: float
    ) -> tuple[float, float] | None:
        """The first (t, y) in [t0, t1] with y ≤ low or y ≥ high, or None if y stays inside."""
        for k, ta, tb in self._spans(t0, t1):
            c = self.coefficients[k].tolist()
            tk = float(self.breaks[k])
            y0 = _poly_value(c, ta, 0)
            if y0 <= low or y0 >= high:
                return tk + ta, y0
            (ymin, tmin), (ymax, tmax) = self.extremes(tk + ta, tk + tb, 0)
            if ymin > low and ymax < high:
                continue
            hits = []
            for bound in (low, high):
                shifted = (c[0] - bound, c[1], c[2], c[3])
                hits += _cubic_roots_in(shifted, ta, tb)
            if hits:
                tau = min(hits)
                return tk + tau, _poly_value(c, tau, 0)
            # a touching (double) root the root finder missed: the violating extreme itself
            return (tmin, ymin) if ymin <= low else (tmax, ymax)
        return None


def concatenate(
    starts: Sequence[float], coefficients: Sequence[Sequence[float]], end: float
) -> tuple[FloatArray, FloatArray]:
    """(breaks, coefficients) from piece starts and coefficients, merging equal neighbours.

    Consecutive pieces whose polynomials are identical constants are merged (a dwell followed by
    parking is one piece).
    """
    out_t: list[float] = []
    out_c: list[list[float]] = []
    for t, c in zip(starts, coefficients, strict=True):
        cc = [float(x) for x in c]
        if out_c and cc[1:] == [0.0, 0.0, 0.0] and out_c[-1] == cc:
            continue
        out_t.append(float(t))
        out_c.append(cc)
    return np.array([*out_t, end], dtype=np.float64), np.array(out_c, dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# The not-a-knot cubic spline
# ---------------------------------------------------------------------------------------------


def not_a_knot_spline(x: FloatArray, y: FloatArray) -> FloatArray:
    """Coefficients (n − 1, 4) of the C² not-a-knot cubic spline through (xᵢ, yᵢ), n ≥ 2.

    The third derivative is continuous at x₁ and x_{n−2} too, so a cubic is reproduced exactly
    (n ≥ 4). For n = 3 the spline is the parabola through the three points, for n = 2 the line
    (SciPy's ``CubicSpline(bc_type="not-a-knot")`` conventions). Solved for the second
    derivatives Mᵢ with the end conditions eliminated, which leaves a diagonally dominant
    tridiagonal system (Thomas algorithm, no pivoting needed).
    """
    n = x.size
    h = np.diff(x)
    delta = np.diff(y) / h
    if n == 2:
        return np.array([[y[0], delta[0], 0.0, 0.0]])
    m = np.zeros(n)
    if n == 3:
        # The parabola through three points: constant second derivative.
        curv = 2.0 * (delta[1] - delta[0]) / (h[0] + h[1])
        m[:] = curv
    else:
        # Interior equations i = 1..n−2:
        #   h[i−1] M[i−1] + 2(h[i−1] + h[i]) M[i] + h[i] M[i+1] = 6(δ[i] − δ[i−1]),
        # with M[0] and M[n−1] eliminated by the not-a-knot conditions
        #   M[0] = ((h0 + h1) M1 − h0 M2)/h1,  M[n−1] = ((h[n−3] + h[n−2]) M[n−2] − h[n−2] M[n−3])/h[n−3].
        size = n - 2
        # Unknown j is M[j + 1]; row r is equation i = r + 1.
        sub = h[1:size].copy()  # coefficient of unknown r − 1 in row r (r = 1..size−1)
        diag = 2.0 * (h[:-1] + h[1:])
        sup = h[1:size].copy()  # coefficient of unknown r + 1 in row r (r = 0..size−2)
        rhs = 6.0 * (delta[1:] - delta[:-1])
        h0, h1 = h[0], h[1]
        diag[0] += h0 * (h0 + h1) / h1
        if size > 1:
            sup[0] -= h0 * h0 / h1
        ha, hb = h[-2], h[-1]  # h[n−3], h[n−2]
        diag[-1] += hb * (ha + hb) / ha
        if size > 1:
            sub[-1] -= hb * hb / ha
        # Thomas algorithm on rows 0..size−1 (unknowns M[1..n−2]).
        d = diag.astype(np.float64).tolist()
        r = rhs.astype(np.float64).tolist()
        lo = sub.tolist()
        up = sup.tolist()
        for i in range(1, size):
            w = lo[i - 1] / d[i - 1]
            d[i] -= w * up[i - 1]
            r[i] -= w * r[i - 1]
        sol = [0.0] * size
        sol[-1] = r[-1] / d[-1]
        for i in range(size - 2, -1, -1):
            sol[i] = (r[i] - up[i] * sol[i + 1]) / d[i]
        m[1:-1] = sol
        m[0] = ((h0 + h1) * m[1] - h0 * m[2]) / h1
        m[-1] = ((ha + hb) * m[-2] - hb * m[-3]) / ha
    coeffs = np.empty((n - 1, 4))
    coeffs[:, 0] = y[:-1]
    coeffs[:, 1] = delta - h * (2.0 * m[:-1] + m[1:]) / 6.0
    coeffs[:, 2] = 0.5 * m[:-1]
    coeffs[:, 3] = (m[1:] - m[:-1]) / (6.0 * h)
    return coeffs
