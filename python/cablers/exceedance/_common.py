"""Shared pieces of the exceedance package: types, constants, checks (docs/model §13)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cablers import _core
from cablers.results import FloatArray

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]
Clumping = Literal["poisson", "vanmarcke"]
Estimate = Literal["probability", "bound"]

#: The smallest probability :meth:`ExceedanceResult.design_level` accepts.
MIN_DESIGN_PROBABILITY: float = 1e-60

#: Vanmarcke's empirical exponent: the bandwidth enters as δ_e = δ^1.2 (Vanmarcke 1975; the
#: core's constant, rust/src/rice.rs).
VANMARCKE_EXPONENT: float = _core.RICE_VANMARCKE_EXPONENT

_FIXED_RESPONSES: tuple[str, ...] = ("v_bar_M", "car_lateral", "tmd_stroke", "u_M", "rope")
_SQRT_2PI = math.sqrt(2.0 * math.pi)
# |z| beyond which φ(z) < 1e-297 is taken as 0 (and Φ(z) as 0 or 1).
_Z_LIVE = 37.0


def _freeze(obj: Any) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            value.setflags(write=False)


def _check_levels(levels_m: ArrayLike) -> FloatArray:
    try:
        raw = np.atleast_1d(np.asarray(levels_m, dtype=np.float64))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"levels_m must be real numbers: {exc}") from None
    if raw.ndim != 1 or raw.size == 0:
        raise ValueError(
            f"invalid `levels_m` with shape {raw.shape}: must be a non-empty 1-D array"
        )
    bad = np.flatnonzero(~np.isfinite(raw) | (raw < 0.0))
    if bad.size:
        raise ValueError(
            f"invalid `levels_m` entry {raw[bad[0]]} (index {bad[0]}): levels must be finite and "
            "≥ 0 (two-sided levels are ±b)"
        )
    return np.ascontiguousarray(raw)
