"""Exceptions of cablers."""

from __future__ import annotations

from typing import Any


class IntegrationError(RuntimeError):
    """An integration stopped early: step-size underflow, ``max_steps`` exceeded, a non-finite
    state, or a covariance that lost positive semi-definiteness beyond ``PSD_TOLERANCE``.

    Attributes
    ----------
    partial :
        The solution computed up to the failure, in the same result type as a successful call.
    time_s : float
        The time reached [s].
    """

    def __init__(self, message: str, *, partial: Any = None, time_s: float | None = None) -> None:
        super().__init__(message)
        self.partial = partial
        self.time_s = time_s
