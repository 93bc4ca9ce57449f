"""The documented caps of cablers, and the checks that enforce them before the Rust core allocates.

Every cap is a module constant (the README's Errors section lists them). A value past a cap is a
``ValueError`` that names the field or argument and the size; the checks run in Python, before
any work, so an impossible request fails at once instead of exhausting memory or threads.

- :data:`MAX_MODES`: ``Params.mode_count`` (the Rust solvers stop at 32 modes).
- :data:`MAX_COUNT`: ``Params.rope_count`` and the highest mode number ``mode + mode_count − 1``.
- :data:`MAX_THREADS`: the ``threads`` of every solver, ``mc_threads`` and a study's ``threads``.
- :data:`MAX_OUTPUT_VALUES`: the float64 values one call returns (output times × state size,
  summed over a batch; Monte Carlo and modal properties alike).
- :data:`MAX_BATCH_SIZE`: configurations in one batch call.
- :data:`MAX_STEPS`, :data:`MAX_PATHS`: ``max_steps`` and Monte Carlo ``n_paths``.
- :data:`MAX_SWEEP_POINTS`: grid points of one sweep.
- :data:`MAX_RUN_FILE_BYTES`: the size of a run or study file.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from cablers import _core

__all__ = [
    "MAX_BATCH_SIZE",
    "MAX_COUNT",
    "MAX_MODES",
    "MAX_OUTPUT_VALUES",
    "MAX_PATHS",
    "MAX_RUN_FILE_BYTES",
    "MAX_STEPS",
    "MAX_SWEEP_POINTS",
    "MAX_THREADS",
    "MIN_RTOL",
    "check_atol",
    "check_output_size",
    "check_rtol",
    "check_threads",
    "fmt",
    "moment_row_values",
    "short",
    "tidy_message",
]

#: Largest ``Params.mode_count`` N (the Rust core's multi-mode solvers hold at most 32 modes).
MAX_MODES: int = int(_core.MAX_MODES)
#: Largest ``Params.rope_count`` and largest mode number ``mode + mode_count − 1``.
MAX_COUNT: int = 1_000_000
#: Largest number of worker threads of one call.
MAX_THREADS: int = 256
#: Largest number of float64 values one call may return (10⁸ values = 800 MB).
MAX_OUTPUT_VALUES: int = int(_core.MAX_OUTPUT_VALUES)
#: Largest number of configurations of one batch call.
MAX_BATCH_SIZE: int = 10_000
#: Largest ``max_steps`` of a solve.
MAX_STEPS: int = 10**12
#: Largest Monte Carlo ``n_paths``.
MAX_PATHS: int = 10**12
#: Largest number of grid points of one sweep.
MAX_SWEEP_POINTS: int = 1_000_000
#: Largest run or study file [bytes] (1 MiB).
MAX_RUN_FILE_BYTES: int = 1 << 20
#: Smallest relative tolerance, 100 machine epsilons (the Rust stepper's rule).
MIN_RTOL: float = 100.0 * float(np.finfo(np.float64).eps)


def fmt(value: Any) -> str:
    """A number for a message, ``%g`` style: never hundreds of digits, whatever its size or type.

    Integers up to 15 digits and floats whose shortest form has at most 20 characters are shown
    exactly; larger ones with ``%g``; an integer too large for a float as ``~10**k``.
    """
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        v = int(value)
        if abs(v) < 10**15:
            return str(v)
        try:
            return f"{float(v):g}"
        except OverflowError:
            digits = int(v.bit_length() * math.log10(2.0))
            return f"{'-' if v < 0 else ''}~10**{digits}"
    if isinstance(value, float | np.floating):
        text = repr(float(value))  # shortest round trip: 1e+300, 80.00000000000001
        return text if len(text) <= 20 else f"{float(value):g}"
    text = repr(value)
    return text if len(text) <= 40 else text[:39] + "…"


def short(value: Any, depth: int = 0) -> str:
    """A short form of a user's value for a message: numbers by :func:`fmt`, at most 3 items of
    a sequence, tables as ``{…}``, at most 40 characters."""
    if isinstance(value, dict):
        text = "{…}"
    elif isinstance(value, list | tuple):
        if depth > 2:
            text = "[…]"
        else:
            items = [short(v, depth + 1) for v in value[:3]]
            text = "[" + ", ".join(items) + (", …]" if len(value) > 3 else "]")
    elif isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    ):
        text = fmt(value)
    else:
        text = repr(value)
    return text if len(text) <= 40 else text[:39] + "…"


_LONG_NUMBER = re.compile(r"-?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _tidy_number(m: re.Match[str]) -> str:
    text = m.group(0)
    if len(text) <= 20:  # 17 significant digits and an exponent still fit: keep them
        return text
    try:
        return f"{float(text):g}"
    except (OverflowError, ValueError):  # pragma: no cover - the pattern is a number
        return text


def tidy_message(message: str) -> str:
    """``message`` with every overlong number (more than 20 characters, as Rust prints 1e300 in
    full positional form) rewritten in ``%g`` style."""
    return _LONG_NUMBER.sub(_tidy_number, message)


def _size(values: float) -> str:
    nbytes = 8.0 * values
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes / 1e3:.3g} kB"


def check_output_size(what: str, values: float) -> None:
    """Raise ``ValueError`` if an output of ``values`` float64 values exceeds
    :data:`MAX_OUTPUT_VALUES`; ``what`` names the arguments and the factors, e.g.
    "`t_eval_s`: 25000000 output times × 99 values"."""
    if values > MAX_OUTPUT_VALUES:
        raise ValueError(
            f"invalid {what} = {values:.3g} values ({_size(values)}): the output of one call is "
            f"limited to {MAX_OUTPUT_VALUES:.3g} values ({_size(MAX_OUTPUT_VALUES)}, "
            "cablers.limits.MAX_OUTPUT_VALUES)"
        )


def moment_row_values(state_size: int) -> int:
    """Values per output time of a moment or Monte Carlo result: time, mean, std (or the mean's
    standard error) and the full covariance."""
    n = state_size
    return 1 + 3 * n + n * n


def _as_int(name: str, value: Any) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    return int(value)


def check_threads(name: str, value: Any) -> int | None:
    """``None`` (all cores) or an int in [1, :data:`MAX_THREADS`]."""
    if value is None:
        return None
    n = _as_int(name, value)
    if not 1 <= n <= MAX_THREADS:
        raise ValueError(
            f"invalid `{name}` = {fmt(n)}: must be in [1, {MAX_THREADS}] "
            "(cablers.limits.MAX_THREADS)"
        )
    return n


def _as_real(name: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"invalid `{name}` = {fmt(value)}: must be finite") from None


def check_rtol(name: str, value: Any) -> float:
    """The relative tolerance rule shared by the API, run files and study files: finite and in
    [:data:`MIN_RTOL`, 1)."""
    r = _as_real(name, value)
    if not (math.isfinite(r) and MIN_RTOL <= r < 1.0):
        raise ValueError(
            f"invalid `{name}` = {fmt(r)}: must be finite and in [{MIN_RTOL:.3g}, 1) "
            "(100 machine epsilons up to 1)"
        )
    return r


def check_atol(name: str, value: Any) -> float:
    """The scalar absolute tolerance rule shared by the API, run files and study files: finite
    and ≥ 0."""
    a = _as_real(name, value)
    if not (math.isfinite(a) and a >= 0.0):
        raise ValueError(f"invalid `{name}` = {fmt(a)}: must be finite and ≥ 0")
    return a
