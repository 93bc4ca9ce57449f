"""Robustness: hostile inputs, integrator failures, interrupts and threads (never a crash).

The property-based part runs the hypothesis profile chosen by HYPOTHESIS_PROFILE ("ci": 200
examples per property, the default; "long": 3000; "dev": 50).
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cablers

DOCUMENTED = (ValueError, TypeError, cablers.IntegrationError)
FLOAT_FIELDS = [
    f.name
    for f in dataclasses.fields(cablers.Params)
    if f.name not in {"rope_count", "mode", "mode_count", "formulation"}
]
HOSTILE_FLOATS = st.one_of(
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e300, math.inf, -math.inf, math.nan, 5e-324]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
)


def _short(**changes: Any) -> dict[str, Any]:
    """Keyword arguments of a short run (so each example is quick), with `changes` on top."""
    return {"duration_s": 2.0, **changes}


@st.composite
def hostile_params(draw: st.DrawFn) -> dict[str, Any]:
    changes: dict[str, Any] = {}
    for name in draw(st.lists(st.sampled_from(FLOAT_FIELDS), max_size=3, unique=True)):
        default = getattr(cablers.Params.paper(), name)
        changes[name] = draw(
            st.one_of(HOSTILE_FLOATS, st.floats(min_value=0.0, max_value=10 * default + 10))
        )
    if draw(st.booleans()):
        changes[draw(st.sampled_from(["rope_count", "mode", "mode_count"]))] = draw(
            st.one_of(st.integers(-3, 5), st.sampled_from([2**63, -(2**63), 2.5, "2", None]))
        )
    if draw(st.booleans()):
        changes["formulation"] = draw(st.sampled_from(["paper", "consistent", "PAPER", 1, None]))
    return changes


def _check_result_arrays(result: Any) -> None:
    for f in dataclasses.fields(result):
        value = getattr(result, f.name)
        if isinstance(value, np.ndarray):
            assert value.dtype == np.float64
            assert np.all(np.isfinite(value)), f.name
            assert not value.flags.writeable


def _call_everything(params: cablers.Params) -> None:
    """Every public solver on `params`; each either returns finite results or raises a
    documented exception."""
    calls = [
        lambda: cablers.modal_properties(params, [params.initial_length_m]),
        lambda: cablers.tune_tmd(params, params.initial_length_m),
        lambda: cablers.resonance_length(params),
        lambda: cablers.solve_deterministic(params, max_steps=20_000),
        lambda: cablers.solve_moments(params, max_steps=20_000),
        lambda: cablers.filter_alpha(params),
    ]
    if params.duration_s <= 2.0:
        calls.append(lambda: cablers.monte_carlo(params, 4, 0, step_s=params.duration_s / 40))
    for call in calls:
        try:
            result = call()
        except DOCUMENTED as exc:
            assert str(exc), "errors must say what is wrong"
            continue
        if dataclasses.is_dataclass(result) and not isinstance(result, type):
            _check_result_arrays(result)
        elif isinstance(result, float):
            assert math.isfinite(result)


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(hostile_params())
def test_hostile_parameters_give_results_or_documented_errors(changes: dict[str, Any]) -> None:
    start = time.perf_counter()
    try:
        params = cablers.Params.paper(**_short(**changes))
    except (ValueError, TypeError) as exc:
        assert str(exc)
        return
    _call_everything(params)
    assert time.perf_counter() - start < 20.0


@given(
    hnp.arrays(
        dtype=st.sampled_from([np.float64, np.float32, np.int64, np.complex128, np.bool_]),
        shape=hnp.array_shapes(min_dims=0, max_dims=3, max_side=5),
        elements=None,
    )
)
def test_hostile_time_grids(t: np.ndarray) -> None:
    params = cablers.Params.paper(duration_s=2.0)
    for call in (
        lambda: cablers.solve_deterministic(params, t_eval_s=t),
        lambda: cablers.solve_moments(params, t_eval_s=t),
        lambda: cablers.monte_carlo(params, 4, 0, t_eval_s=t),
    ):
        try:
            result = call()
        except (ValueError, TypeError):
            continue
        assert result.t_s.shape == (np.asarray(t).size,)
        _check_result_arrays(result)


@given(
    st.one_of(
        HOSTILE_FLOATS,
        hnp.arrays(np.float64, st.integers(0, 60), elements=HOSTILE_FLOATS),
        st.sampled_from(["1e-8", None, [1e-9] * 6]),
    ),
    st.one_of(HOSTILE_FLOATS, st.sampled_from(["x", None])),
)
def test_hostile_tolerances(atol: Any, rtol: Any) -> None:
    params = cablers.Params.paper(duration_s=1.0)
    for solver in (cablers.solve_deterministic, cablers.solve_moments):
        try:
            result = solver(params, rtol=rtol, atol=atol, max_steps=20_000)
        except DOCUMENTED:
            continue
        _check_result_arrays(result)


@given(
    hnp.arrays(np.float64, st.sampled_from([(9,), (8,), (9, 9)]), elements=HOSTILE_FLOATS),
    hnp.arrays(np.float64, st.sampled_from([(9, 9), (9,), (3, 3)]), elements=HOSTILE_FLOATS),
)
def test_hostile_initial_moments(mean0: np.ndarray, cov0: np.ndarray) -> None:
    params = cablers.Params.paper(duration_s=1.0)
    try:
        result = cablers.solve_moments(params, mean0=mean0, cov0=cov0, max_steps=20_000)
    except DOCUMENTED:
        return
    _check_result_arrays(result)


def test_lengths_reaching_the_top_are_rejected_with_the_time() -> None:
    with pytest.raises(ValueError, match=r"t = 40\.64"):
        cablers.Params.paper(speed_m_per_s=5.0)
    with pytest.raises(ValueError, match="length_m"):
        cablers.modal_properties(cablers.Params.paper(), [261.86])


def test_non_finite_state_raises_integration_error_with_partial() -> None:
    """A huge sway makes the strain blow up: the solve must stop, not hang or return NaN."""
    params = cablers.Params.paper(sway_amplitude_m=1e6, duration_s=5.0)
    try:
        sol = cablers.solve_deterministic(params, max_steps=20_000)
    except cablers.IntegrationError as exc:
        assert isinstance(exc.partial, cablers.DeterministicSolution)
        assert np.all(np.isfinite(exc.partial.state))
        assert exc.time_s is not None and 0.0 <= exc.time_s <= 5.0
    else:
        assert np.all(np.isfinite(sol.state))


LONG_MONTE_CARLO = textwrap.dedent(
    """
    import signal, sys, time, cablers
    # A process started in the background may inherit SIGINT as ignored: restore Python's handler.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    print("ready", flush=True)
    start = time.perf_counter()
    try:
        cablers.monte_carlo(cablers.Params.paper(), 10_000_000, 1)
    except KeyboardInterrupt:
        print(f"interrupted {time.perf_counter() - start:.3f}", flush=True)
        sys.exit(0)
    print("finished", flush=True)
    """
)

LONG_SOLVE = textwrap.dedent(
    """
    import signal, sys, time, cablers
    signal.signal(signal.SIGINT, signal.default_int_handler)
    print("ready", flush=True)
    try:
        p = cablers.Params.paper(speed_m_per_s=0.0, rope_axial_stiffness_n=0.0, duration_s=1e7)
        cablers.solve_moments(p, max_steps=10**9)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        sys.exit(0)
    print("finished", flush=True)
    """
)


LONG_BATCH = textwrap.dedent(
    """
    import signal, sys, time, cablers
    signal.signal(signal.SIGINT, signal.default_int_handler)
    print("ready", flush=True)
    try:
        cablers.solve_moments_batch([cablers.Params.paper()] * 5000)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        sys.exit(0)
    print("finished", flush=True)
    """
)


@pytest.mark.parametrize(
    "script",
    [LONG_MONTE_CARLO, LONG_SOLVE, LONG_BATCH],
    ids=["monte_carlo", "moments", "moments_batch"],
)
def test_ctrl_c_interrupts_a_long_run_promptly(script: str) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd="/"
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(1.5)  # well inside the run
        sent = time.perf_counter()
        os.kill(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        waited = time.perf_counter() - sent
    finally:
        proc.kill()  # never leave a long run behind, whatever happened
        proc.wait()
    assert out.startswith("interrupted"), out
    assert proc.returncode == 0
    assert waited < 2.0, waited  # ≈ 0.5 s of work between checks, plus interpreter exit


def test_concurrent_threads_match_serial_calls() -> None:
    params = [cablers.Params.paper(filter_damping_ratio=z) for z in (0.05, 0.01, 0.005, 0.001)]
    serial = [cablers.solve_moments(p).cov for p in params]
    results: dict[int, np.ndarray] = {}

    def work(i: int) -> None:
        results[i] = cablers.solve_moments(params[i]).cov

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(params))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i, expected in enumerate(serial):
        np.testing.assert_array_equal(results[i], expected)


def test_solvers_release_the_gil() -> None:
    """While one thread runs a long Monte Carlo in Rust, another keeps running Python."""
    done = threading.Event()

    def long_run() -> None:
        cablers.monte_carlo(cablers.Params.paper(duration_s=20.0), 2000, 1, threads=1)
        done.set()

    worker = threading.Thread(target=long_run)
    worker.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert ticks > 50


def test_partial_solution_of_moments_is_a_moment_solution() -> None:
    with pytest.raises(cablers.IntegrationError, match="max_steps") as info:
        cablers.solve_moments(cablers.Params.paper(), max_steps=100)
    partial = info.value.partial
    assert isinstance(partial, cablers.MomentSolution)
    assert partial.cov.shape == (len(partial.t_s), 9, 9)
    assert partial.t_s[-1] == pytest.approx(info.value.time_s)


def test_batch_solvers_match_single_solves() -> None:
    configs = [
        cablers.Params.paper(filter_damping_ratio=z, duration_s=30.0) for z in (0.05, 0.01, 0.001)
    ]
    t = np.linspace(0, 30, 61)
    for threads in (1, 2, None):
        moments = cablers.solve_moments_batch(configs, t_eval_s=t, threads=threads)
        dets = cablers.solve_deterministic_batch(configs, t_eval_s=t, threads=threads)
        for p, m, d in zip(configs, moments, dets, strict=True):
            np.testing.assert_array_equal(m.cov, cablers.solve_moments(p, t_eval_s=t).cov)
            np.testing.assert_array_equal(d.state, cablers.solve_deterministic(p, t_eval_s=t).state)
    assert cablers.solve_moments_batch([]) == []


def test_batch_errors() -> None:
    with pytest.raises(TypeError, match="params_list"):
        cablers.solve_moments_batch(cablers.Params.paper())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"params_list\[1\]"):
        cablers.solve_moments_batch([cablers.Params.paper(), 3])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="t_eval_s"):
        cablers.solve_deterministic_batch([cablers.Params.paper(duration_s=10.0)], t_eval_s=[20.0])
    with pytest.raises(cablers.IntegrationError, match="configuration 1") as info:
        cablers.solve_moments_batch(
            [cablers.Params.paper(duration_s=5.0), cablers.Params.paper(duration_s=80.0)],
            max_steps=3000,
        )
    assert len(info.value.partial) == 2


def _child_work(_: int) -> float:
    p = cablers.Params.paper(duration_s=2.0)
    batch = cablers.solve_moments_batch([p, p])
    mc = cablers.monte_carlo(p, 64, 1)
    return float(batch[0].cov[-1, 0, 0] + mc.cov[-1, 0, 0])


def test_parallel_solvers_work_in_forked_workers() -> None:
    """After the parent used the parallel solvers, a fork()ed worker must not deadlock."""
    import concurrent.futures
    import multiprocessing

    p = cablers.Params.paper(duration_s=2.0)
    cablers.monte_carlo(p, 64, 1)
    cablers.solve_moments_batch([p, p])
    ctx = multiprocessing.get_context("fork")
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=ctx) as pool:
        results = list(pool.map(_child_work, range(2), timeout=120))
    assert all(math.isfinite(r) for r in results)
