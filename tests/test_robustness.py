"""Robustness: hostile inputs, integrator failures, interrupts and threads (never a crash).

The property-based part runs the hypothesis profile chosen by HYPOTHESIS_PROFILE ("ci": 200
examples per property, the default; "long": 3000, about 27 000 cases over the API, the run and
study files and the CLI; "dev": 50). The CLI property runs a 25th of that (each case writes
files).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cablers
from cablers import config, design, limits
from cablers.cli import main
from cablers.output import MANIFEST_NAME
from cablers.params import MODEL_FIELDS

DOCUMENTED = (ValueError, TypeError, cablers.IntegrationError)
#: No message may carry a number of more than 20 characters (issue 18: %g style).
LONG_NUMBER = re.compile(r"\d[\d.]{20,}")
#: Numbers of every spelling: NumPy scalars, huge integers, bools.
HOSTILE_NUMBERS = st.one_of(
    st.sampled_from(
        [10**400, -(10**400), 2**63, 2**64, -(2**63), 10**30, True, False, np.bool_(True)]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(np.float64),
    st.floats(width=32, allow_nan=False).map(np.float32),
    st.integers(-(2**63), 2**63 - 1).map(np.int64),
)


def _check_message(exc: BaseException) -> None:
    msg = str(exc)
    assert msg, "errors must say what is wrong"
    assert len(msg) < 600 and "\n" not in msg, msg
    assert not LONG_NUMBER.search(msg), msg


FLOAT_FIELDS = [
    f.name
    for f in dataclasses.fields(cablers.Params)
    if f.name not in {"rope_count", "mode", "mode_count", "formulation", *MODEL_FIELDS}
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
            st.one_of(
                HOSTILE_FLOATS,
                st.floats(min_value=0.0, max_value=10 * default + 10),
                HOSTILE_NUMBERS,
            )
        )
    if draw(st.booleans()):
        changes[draw(st.sampled_from(["rope_count", "mode", "mode_count"]))] = draw(
            st.one_of(
                st.integers(-3, 5),
                st.integers(-3, 5).map(np.int64),
                st.sampled_from([2**63, -(2**63), 2.5, "2", None, 33, 10**6, 10**7]),
                HOSTILE_NUMBERS,
            )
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
    calls: list[Callable[[], object]] = [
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
            _check_message(exc)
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
        _check_message(exc)
        return
    for f in dataclasses.fields(params):  # plain Python values, whatever was given
        if f.name not in MODEL_FIELDS:
            assert type(getattr(params, f.name)) in (int, float, str), f.name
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


# N > 1 Monte Carlo (the same core, on the SIMD lanes), one thread, chunks of 64 paths that take
# about 2 s each at this step (4.3 s for the two): the token is checked inside the chunks, not
# only between them.
LONG_MONTE_CARLO_MODES = LONG_MONTE_CARLO.replace(
    "cablers.monte_carlo(cablers.Params.paper(), 10_000_000, 1)",
    "cablers.monte_carlo(cablers.Params(mode_count=3, duration_s=40.0), 128, 1, step_s=1e-4, "
    "threads=1)",
)


@pytest.mark.parametrize(
    "script",
    [LONG_MONTE_CARLO, LONG_MONTE_CARLO_MODES, LONG_SOLVE, LONG_BATCH],
    ids=["monte_carlo", "monte_carlo_3_modes_fine_step", "moments", "moments_batch"],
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


# --------------------------------------------------------------------------------------------
# issue 18: arguments past the caps, run and study files, the CLI
# --------------------------------------------------------------------------------------------

#: Counts of every spelling: small valid ones, the caps and beyond, huge, negative, wrong types.
HOSTILE_COUNTS = st.one_of(
    st.integers(1, 4),
    st.sampled_from([0, -1, 16, limits.MAX_THREADS + 1, 10_000, 2**40, 2**63, 2**64, 10**30]),
    st.integers(1, 4).map(np.int64),
    st.sampled_from([True, 2.0, "2", np.float64(2.0)]),
)
#: Output sizes: small, around the caps, far beyond (as zero-cost broadcast arrays).
OUTPUT_SIZES = st.one_of(st.integers(0, 50), st.sampled_from([2 * 10**7, 10**9, 10**12]))


@given(
    threads=st.one_of(st.none(), HOSTILE_COUNTS),
    max_steps=st.one_of(st.sampled_from([1, 10, 20_000]), HOSTILE_COUNTS),
    n_times=OUTPUT_SIZES,
    n_configs=st.sampled_from([0, 1, 2, limits.MAX_BATCH_SIZE + 1]),
    mode_count=st.sampled_from([1, 1, 1, 2, 8]),
)
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_hostile_batch_arguments(
    threads: Any, max_steps: Any, n_times: int, n_configs: int, mode_count: int
) -> None:
    """Threads, step limits, output sizes and batch sizes past the caps are refused at once."""
    assume(n_configs > 0 or n_times != 2 * 10**7)  # a valid but slow copy of 20 million times
    p = cablers.Params(duration_s=0.2, mode_count=mode_count)
    t = np.broadcast_to(np.float64(0.1), (n_times,))
    for solver in (cablers.solve_moments_batch, cablers.solve_deterministic_batch):
        start = time.perf_counter()
        try:
            result = solver([p] * n_configs, t, threads=threads, max_steps=max_steps)
        except DOCUMENTED as exc:
            _check_message(exc)
            assert time.perf_counter() - start < 10.0
            continue
        assert len(result) == n_configs
        assert isinstance(threads, int | np.integer | None) and not isinstance(threads, bool)
        assert threads is None or 1 <= threads <= limits.MAX_THREADS
        assert n_configs * n_times * (2 * mode_count + 7) ** 2 <= 4 * limits.MAX_OUTPUT_VALUES


@given(
    n_paths=st.one_of(st.integers(2, 8), HOSTILE_COUNTS, st.sampled_from([2**64, 10**13])),
    seed=st.one_of(st.integers(0, 5), st.sampled_from([-1, 2**64, 2**64 - 1, True, 1.5])),
    threads=st.one_of(st.none(), HOSTILE_COUNTS),
    t_eval=st.one_of(
        st.none(),
        OUTPUT_SIZES.map(lambda n: np.broadcast_to(np.float64(0.25), (n,))),
        st.lists(st.sampled_from([0.0, 0.25, 0.5]), max_size=6).map(sorted),
    ),
)
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_hostile_monte_carlo_arguments(n_paths: Any, seed: Any, threads: Any, t_eval: Any) -> None:
    p = cablers.Params(duration_s=0.5)
    small = isinstance(n_paths, int) and not isinstance(n_paths, bool) and n_paths <= 8
    if not small and isinstance(n_paths, int | np.integer) and 2 <= n_paths <= limits.MAX_PATHS:
        n_paths = 8  # a valid huge run would take hours: keep the valid ones small
    try:
        mc = cablers.monte_carlo(p, n_paths, seed, t_eval_s=t_eval, step_s=0.05, threads=threads)
    except DOCUMENTED as exc:
        _check_message(exc)
        return
    if t_eval is not None:
        np.testing.assert_array_equal(mc.t_s, np.asarray(t_eval, dtype=np.float64))
    _check_result_arrays(mc)


@given(st.one_of(HOSTILE_FLOATS, HOSTILE_NUMBERS, st.floats(1e-16, 2.0)))
def test_tolerance_rules_agree_between_api_and_run_files(value: Any) -> None:
    def toml(v: Any) -> str:
        x = float(v) if not isinstance(v, bool | np.bool_) else v
        if isinstance(x, bool | np.bool_):
            return "true" if x else "false"
        if isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_):
            return str(int(v))
        return (
            "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)
        )

    for key in ("rtol", "atol"):
        try:
            cablers.solve_deterministic(cablers.Params(duration_s=0.1), **{key: value})
            api_ok = True
        except (ValueError, TypeError) as exc:
            _check_message(exc)
            api_ok = False
        except cablers.IntegrationError:
            api_ok = True
        try:
            text = toml(value)
        except OverflowError:
            text = str(int(value))
        try:
            config.loads(f"[run]\n{key} = {text}\n")
            file_ok = True
        except config.ConfigError as exc:
            _check_message(exc)
            file_ok = False
        assert api_ok == file_ok, (key, value)


# TOML documents: tables of the run and study files with hostile keys and values

_KEYS = [f.name for f in dataclasses.fields(cablers.Params)] + [
    f.name for f in dataclasses.fields(config.RunOptions)
]
TOML_SCALARS = st.one_of(
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.sampled_from([10**400, 0, 1, 2, 33, 2**63, 10**6 + 1]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(0.0, 100.0),
    st.text(alphabet="abcdefgxyz_ ", max_size=8),
)
TOML_VALUES = st.recursive(
    TOML_SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.dictionaries(
            st.sampled_from(["a", "values", "start", "stop", "count"]), inner, max_size=3
        ),
    ),
    max_leaves=6,
)


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"


@st.composite
def toml_documents(draw: st.DrawFn, tables: tuple[str, ...] = ("params", "run")) -> str:
    doc: list[str] = []
    for table in draw(st.lists(st.sampled_from([*tables, "junk"]), max_size=3, unique=True)):
        doc.append(f"[{table}]")
        keys = draw(st.lists(st.sampled_from([*_KEYS, "grid", "x"]), max_size=4, unique=True))
        for key in keys:
            doc.append(f"{key} = {_toml(draw(TOML_VALUES))}")
    if draw(st.booleans()):
        depth = draw(st.sampled_from([50, 200, 3000]))
        doc.append("deep = " + "[" * depth + "]" * depth)
    return "\n".join(doc) + "\n"


def _check_config_error(exc: config.ConfigError, path: str) -> None:
    _check_message(exc)
    assert str(exc).startswith(path)


@given(toml_documents())
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_hostile_run_files(text: str) -> None:
    try:
        cfg = config.loads(text, "f.toml")
    except config.ConfigError as exc:
        _check_config_error(exc, "f.toml")
        return
    again = config.loads(config.params_toml(cfg.params, cfg.run))
    assert again.params == cfg.params and again.run == cfg.run
    for f in dataclasses.fields(cfg.params):
        if f.name not in MODEL_FIELDS:
            assert type(getattr(cfg.params, f.name)) in (int, float, str)


GRID_SPECS = st.one_of(
    TOML_VALUES,
    st.tuples(st.floats(0.0, 500.0), st.floats(0.0, 500.0), st.integers(1, 4)).map(list),
    st.sampled_from([[1, 2, 10**9], [1, 2, 2**70], {"values": [1, 10**400]}, [1, 10**400, 2]]),
)


@given(
    toml_documents(("params",)),
    st.dictionaries(
        st.sampled_from(["tmd_stiffness_n_per_m", "mode_count", "car_mass", "duration_s"]),
        GRID_SPECS,
        max_size=2,
    ),
    st.dictionaries(
        st.sampled_from(["rtol", "atol", "threads", "output_step_s", "chunk_size", "component"]),
        TOML_SCALARS,
        max_size=2,
    ),
)
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_hostile_study_files(params: str, grid: dict[str, Any], options: dict[str, Any]) -> None:
    lines = ["[sweep]", f"grid = {_toml(grid)}"] + [f"{k} = {_toml(v)}" for k, v in options.items()]
    text = params + "\n".join(lines) + "\n"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.toml"
        path.write_text(text, encoding="utf-8")
        start = time.perf_counter()
        try:
            study = design.load_study(path, "sweep")
        except config.ConfigError as exc:
            _check_config_error(exc, str(path))
            return
        finally:
            assert time.perf_counter() - start < 10.0
    assert isinstance(study, design.SweepStudy)


@st.composite
def small_run_files(draw: st.DrawFn) -> str:
    """Mostly valid, quick run files with a hostile change or two."""
    params: dict[str, Any] = {"duration_s": 2.0}
    run: dict[str, Any] = {"moments": draw(st.booleans()), "output_step_s": 0.5}
    for _ in range(draw(st.integers(0, 2))):
        table = draw(st.sampled_from([params, run]))
        table[draw(st.sampled_from(_KEYS))] = draw(TOML_VALUES)
    return (
        "[params]\n"
        + "".join(f"{k} = {_toml(v)}\n" for k, v in params.items())
        + "[run]\n"
        + "".join(f"{k} = {_toml(v)}\n" for k, v in run.items())
    )


_PROFILE = settings.default  # the profile conftest.py loaded
assert _PROFILE is not None


@given(small_run_files(), st.sampled_from(["new", "ours", "foreign"]))
@settings(
    max_examples=max(5, _PROFILE.max_examples // 25),
    suppress_health_check=[HealthCheck.too_slow],
)
def test_hostile_cli_runs(text: str, target: str) -> None:
    """Exit 0, 1 or 2; an error is one line and leaves the output folder as it was; success
    leaves exactly the files of the manifest."""
    tmp = Path(tempfile.mkdtemp())
    try:
        path = tmp / "r.toml"
        path.write_text(text, encoding="utf-8")
        out = tmp / "out"
        if target != "new":
            out.mkdir()
            (out / ("fig2.png" if target == "foreign" else MANIFEST_NAME)).write_text(
                "x" if target == "foreign" else json.dumps({"cablers_manifest": 1, "files": {}}),
                encoding="utf-8",
            )
        before = sorted((p.name, p.read_bytes()) for p in out.iterdir()) if out.exists() else None
        err, std = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
            status = main(["run", str(path), "--out", str(out), "--quiet"])
        assert status in (0, 1, 2), err.getvalue()
        leftovers = [p for p in tmp.iterdir() if ".cablers-" in p.name]
        assert not leftovers
        if status == 0:
            assert target != "foreign"
            manifest = json.loads((out / MANIFEST_NAME).read_text(encoding="utf-8"))
            assert {p.name for p in out.iterdir()} == set(manifest["files"]) | {MANIFEST_NAME}
        else:
            message = err.getvalue()
            assert message.startswith("cablers: error: ") and message.count("\n") == 1, message
            assert not LONG_NUMBER.search(message), message
            after = (
                sorted((p.name, p.read_bytes()) for p in out.iterdir()) if out.exists() else None
            )
            assert after == before
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
