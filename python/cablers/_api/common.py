"""What the public functions of :mod:`cablers.api` share (internal): the default tolerances,
the checks of the solver arguments, the tidying of the messages and the raising of a failed
solve."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Literal, ParamSpec, TypeVar

import numpy as np

from cablers import _checks, _core
from cablers.errors import IntegrationError
from cablers.limits import (
    MAX_STEPS,
    check_atol,
    check_rtol,
    check_threads,
    moment_row_values,
    tidy_message,
)
from cablers.params import Params
from cablers.results import FloatArray, SolverStats

if TYPE_CHECKING:
    from cablers._core import _Failure, _Stats

Frequency = Literal["omega", "omega_tilde"]

#: Default relative tolerance of :func:`solve_moments`.
DEFAULT_MOMENT_RTOL: float = _core.DEFAULT_MOMENT_RTOL
#: Default absolute tolerance of :func:`solve_moments` (resolves covariances of order 1e-9).
DEFAULT_MOMENT_ATOL: float = _core.DEFAULT_MOMENT_ATOL
#: Default relative tolerance of :func:`solve_deterministic` and the deterministic runs.
DEFAULT_DETERMINISTIC_RTOL: float = 1e-8
#: Default absolute tolerance of :func:`solve_deterministic` and the deterministic runs.
DEFAULT_DETERMINISTIC_ATOL: float = 1e-10
#: Allowed negative eigenvalue of the correlation matrix before a solve fails as not PSD.
PSD_TOLERANCE: float = _core.PSD_TOLERANCE

_P = ParamSpec("_P")
_R = TypeVar("_R")


def tidy_errors(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """Rewrite overlong numbers in the messages of the errors ``fn`` raises (``%g`` style; the
    Rust core prints floats in full positional form). The exception keeps its type and
    attributes."""

    @functools.wraps(fn)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return fn(*args, **kwargs)
        except (ValueError, TypeError, RuntimeError) as exc:
            if exc.args and isinstance(exc.args[0], str):
                exc.args = (tidy_message(exc.args[0]), *exc.args[1:])
            raise

    return wrapper


def deterministic_row(params: Params) -> int:
    """Values per output time of a deterministic solution: time, state, v₀ and L."""
    return 2 * params.mode_count + 7


def moment_row(params: Params) -> int:
    return moment_row_values(2 * params.mode_count + 7)


def rtol_arg(value: Any) -> float:
    return check_rtol("rtol", value)


def atol_arg(value: Any) -> float | FloatArray:
    if isinstance(value, int | float | np.floating | np.integer) and not isinstance(
        value, bool | np.bool_
    ):
        return check_atol("atol", value)
    return _checks.float_array("atol", value, 1)


def threads_arg(value: Any) -> int | None:
    return check_threads("threads", value)


def step_limits(max_steps: Any, first_step: Any, max_step: Any) -> tuple[int, float | None, float]:
    """The checked (max_steps, first_step, max_step) every solver passes to the core."""
    return (
        _checks.integer("max_steps", max_steps, 1, MAX_STEPS, "cablers.limits.MAX_STEPS"),
        None if first_step is None else _checks.real("first_step", first_step),
        _checks.real("max_step", max_step),
    )


def solver_stats(d: _Stats) -> SolverStats:
    return SolverStats(**d)


def run_fields(raw: Mapping[str, Any], params: Params) -> dict[str, Any]:
    """The fields every solution takes alike from the core's result: the state names and units,
    the kinematics L, V, a on the output grid, and the parameters solved for."""
    return {
        "labels": tuple(raw["labels"]),
        "units": tuple(raw["units"]),
        "length_m": raw["length_m"],
        "speed_m_per_s": raw["speed_m_per_s"],
        "acceleration_m_per_s2": raw["acceleration_m_per_s2"],
        "params": params,
    }


def raise_on_failure(raw: _Failure, partial: Any) -> None:
    if raw["failure"] is not None:
        raise IntegrationError(raw["failure"], partial=partial, time_s=raw["failure_time_s"])
