"""Exceptions of cablers."""

from __future__ import annotations

from typing import Any


class IntegrationError(RuntimeError):
    """An integration stopped early: step-size underflow, ``max_steps`` exceeded, a non-finite
    state, or a covariance that lost positive semi-definiteness beyond ``PSD_TOLERANCE``.

    Attributes
    ----------
    partial :
        The solution computed up to the failure, in the same result type as a successful call
        (for the batch solvers, the list of all solutions).
    time_s : float
        The time reached [s] (for the batch solvers, by the first failed configuration).
    failures : tuple of (int, str, float or None)
        For the batch solvers (:func:`~cablers.solve_deterministic_batch`,
        :func:`~cablers.solve_moments_batch`): ``(index, message, time_s)`` of every failed
        configuration, in the order of ``params_list``; the others succeeded. Empty for a
        single solve.
    """

    def __init__(
        self,
        message: str,
        *,
        partial: Any = None,
        time_s: float | None = None,
        failures: tuple[tuple[int, str, float | None], ...] = (),
    ) -> None:
        super().__init__(message)
        self.partial = partial
        self.time_s = time_s
        self.failures = tuple(failures)
