"""The ``method`` argument of the solvers: the Runge–Kutta pair of the Rust core.

- ``"RK45"``: Dormand–Prince 5(4) (SciPy's ``RK45`` constants), the default.
- ``"DOP853"``: Hairer's 8th-order DOP853 (SciPy's ``DOP853`` constants): far fewer right-hand
  side evaluations at tight tolerances.
- ``"auto"``: ``"DOP853"`` when ``rtol`` ≤ :data:`AUTO_DOP853_RTOL`, else ``"RK45"``.
"""

from __future__ import annotations

from typing import Any, Literal

__all__ = ["AUTO_DOP853_RTOL", "METHODS", "check_method", "resolve_method"]

#: The accepted values of ``method``.
METHODS: tuple[str, ...] = ("RK45", "DOP853", "auto")

#: ``method="auto"`` picks DOP853 at this relative tolerance and below. Measured on the paper's
#: moment solve (benches/peers/RESULTS.md, "DOP853"): DOP853 needs fewer right-hand-side
#: evaluations than RK45 from rtol ≈ 1e-5 down, and its wall time is lower from 1e-6 down.
AUTO_DOP853_RTOL: float = 1e-6


def check_method(name: str, value: Any) -> str:
    """``value`` if it is one of :data:`METHODS` (``TypeError`` for a non-string,
    ``ValueError`` naming ``name`` and the valid values otherwise)."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a str, got {type(value).__name__}")
    if value not in METHODS:
        valid = ", ".join(repr(m) for m in METHODS)
        raise ValueError(f"invalid `{name}` = {value[:40]!r}: must be one of {valid}")
    return value


def resolve_method(value: Any, rtol: float, name: str = "method") -> Literal["RK45", "DOP853"]:
    """The pair the core runs for ``method = value`` at relative tolerance ``rtol``."""
    m = check_method(name, value)
    if m == "auto":
        return "DOP853" if rtol <= AUTO_DOP853_RTOL else "RK45"
    return "DOP853" if m == "DOP853" else "RK45"
