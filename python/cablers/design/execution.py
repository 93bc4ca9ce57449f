"""Chunked execution of design studies: the configurations are solved in chunks through the
batch API (parallel in Rust), here or by any :class:`concurrent.futures.Executor`.

A chunk is top-level and picklable, so any executor can run it. A failed configuration is
reported by the batch call itself (:attr:`cablers.IntegrationError.failures`): nothing is solved
twice.
"""

from __future__ import annotations

import concurrent.futures
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from cablers._checks import times as checked_times
from cablers.api import (
    DEFAULT_DETERMINISTIC_ATOL,
    DEFAULT_DETERMINISTIC_RTOL,
    DEFAULT_MOMENT_RTOL,
    solve_deterministic_batch,
    solve_moments_batch,
)
from cablers.design.measures import Measure, reduce_solution, uniform_times
from cablers.errors import IntegrationError
from cablers.limits import check_atol, check_output_size, check_rtol, moment_row_values
from cablers.params import Params
from cablers.results import DeterministicSolution, FloatArray, MomentSolution

#: Configurations per batch call of a study run here (with an executor: about n/64, 1 to 64).
DEFAULT_CHUNK_SIZE: int = 64


@dataclass(frozen=True)
class Solver:
    """How to solve: measure, output times, tolerances, threads of the batch API."""

    measure: Measure
    t_eval_s: FloatArray | None
    output_step_s: float
    rtol: float
    atol: float | FloatArray | None
    threads: int | None

    def times(self, p: Params) -> FloatArray:
        """The output times of ``p``: ``t_eval_s``, or the uniform grid over its run."""
        if self.t_eval_s is not None:
            return self.t_eval_s
        return uniform_times(p.duration_s, self.output_step_s)

    def batch(
        self, items: list[Params], times: FloatArray
    ) -> tuple[list[float], list[tuple[int, str, float | None]]]:
        """The measure of each configuration (NaN where its solve failed) and the failures as
        (index in ``items``, message, time reached), from one batch call: the batch reports
        every failed configuration (:attr:`~cablers.IntegrationError.failures`) and returns the
        others, so nothing is solved again."""
        try:
            if self.measure.model == "moments":
                sols: Sequence[MomentSolution | DeterministicSolution] = solve_moments_batch(
                    items, times, self.rtol, self.atol, threads=self.threads
                )
            else:
                atol = DEFAULT_DETERMINISTIC_ATOL if self.atol is None else self.atol
                sols = solve_deterministic_batch(
                    items, times, self.rtol, atol, threads=self.threads
                )
        except IntegrationError as exc:
            failures = list(exc.failures)
            if not failures or not isinstance(exc.partial, list):
                # not a batch report: the whole call failed
                return [math.nan] * len(items), [
                    (i, str(exc), exc.time_s) for i in range(len(items))
                ]
            failed = {i for i, _, _ in failures}
            values = [
                math.nan if i in failed else reduce_solution(s, self.measure)
                for i, s in enumerate(exc.partial)
            ]
            return values, failures
        return [reduce_solution(s, self.measure) for s in sols], []


@dataclass(frozen=True)
class Chunk:
    params: tuple[Params, ...]
    solver: Solver
    stop_on_failure: bool


@dataclass(frozen=True)
class ChunkResult:
    values: FloatArray
    failures: tuple[tuple[int, str, float | None], ...]
    """(index in the chunk, message, time reached) of each failed configuration."""


def solve_chunk(chunk: Chunk) -> ChunkResult:
    """Solve one chunk through the batch API; failures are reported, not raised (an exception
    with a large ``partial`` would travel badly between processes)."""
    n = len(chunk.params)
    values = np.full(n, math.nan)
    failures: list[tuple[int, str, float | None]] = []
    groups: dict[float, list[int]] = {}
    for i, p in enumerate(chunk.params):  # one output grid per duration
        groups.setdefault(p.duration_s, []).append(i)
    for idx in groups.values():
        times = chunk.solver.times(chunk.params[idx[0]])
        group, failed = chunk.solver.batch([chunk.params[i] for i in idx], times)
        values[idx] = group
        failures += [(idx[j], msg, t) for j, msg, t in failed]
        if failed and chunk.stop_on_failure:
            break
    failures.sort()
    return ChunkResult(values, tuple(failures))


def stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (for the default of a progress bar)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class ProgressBar:
    """A tqdm progress bar over the configurations, or nothing."""

    def __init__(self, enabled: bool, total: int, desc: str) -> None:
        self._bar: Any = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit="config", file=sys.stderr, leave=False)

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_chunks(
    chunks: list[Chunk],
    executor: concurrent.futures.Executor | None,
    bar: ProgressBar,
) -> list[ChunkResult]:
    results: list[ChunkResult | None] = [None] * len(chunks)
    if executor is None:
        for k, chunk in enumerate(chunks):
            res = solve_chunk(chunk)
            results[k] = res
            bar.update(len(chunk.params))
            if chunk.stop_on_failure and res.failures:
                break
    else:
        futures = [executor.submit(solve_chunk, chunk) for chunk in chunks]
        where = {f: k for k, f in enumerate(futures)}
        try:
            for f in concurrent.futures.as_completed(futures):
                k = where[f]
                res = f.result()
                results[k] = res
                bar.update(len(chunks[k].params))
                if chunks[k].stop_on_failure and res.failures:
                    break
        finally:
            for f in futures:
                f.cancel()
    return [r if r is not None else ChunkResult(np.full(0, math.nan), ()) for r in results]


def tolerances(
    model: str, rtol: float | None, atol: float | ArrayLike | None
) -> tuple[float, float | FloatArray | None]:
    """The checked (rtol, atol) of a study's solver; ``None``: the defaults of ``model``."""
    if rtol is None:
        rtol = DEFAULT_MOMENT_RTOL if model == "moments" else DEFAULT_DETERMINISTIC_RTOL
    a: float | FloatArray | None
    if atol is None:
        # moments: None, the solver's own default (scaled per mode, docs/model §9.9).
        a = None if model == "moments" else DEFAULT_DETERMINISTIC_ATOL
    elif isinstance(atol, int | float | np.integer | np.floating):
        a = check_atol("atol", atol)
    else:
        a = np.asarray(atol, dtype=np.float64)
    return check_rtol("rtol", rtol), a


def check_chunk_output(solver: Solver, items: list[Params], size: int, t_eval_given: bool) -> None:
    """The output of one batch call (``size`` configurations like ``items``), against
    :data:`cablers.limits.MAX_OUTPUT_VALUES`, naming the argument that sets it."""
    state = 2 * max(p.mode_count for p in items) + 7
    row = moment_row_values(state) if solver.measure.model == "moments" else state
    if solver.t_eval_s is not None:
        n_t = int(solver.t_eval_s.size)
    else:  # the size of uniform_times, without building it
        longest = max((p.duration_s for p in items), default=0.0)
        n_t = max(1, round(longest / solver.output_step_s)) + 1 if items else 0
    what = "`t_eval_s`" if t_eval_given else f"`output_step_s` = {solver.output_step_s:g} s"
    check_output_size(
        f"{what}: {n_t} output times × {row} values × {size} configurations per batch "
        "(`chunk_size`)",
        float(n_t) * row * size,
    )


def check_times(items: list[Params], t_eval_s: ArrayLike | None) -> FloatArray | None:
    """The checked output times, which must lie in every configuration's run."""
    if t_eval_s is None:
        return None
    t: FloatArray | None = None
    for duration in sorted({p.duration_s for p in items}):
        p = next(q for q in items if q.duration_s == duration)
        t = checked_times(p, t_eval_s)
    return t
