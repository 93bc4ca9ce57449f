"""The documented caps (cablers.limits), plain Params values, read-only results, one rule for the
tolerances, messages in %g style, and small API promises (issue 18)."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
import re
import time
import tomllib
from typing import Any

import numpy as np
import pytest

import cablers
from cablers import config, limits

#: A number of more than 20 characters in a message is the "370-character float" of issue 18.
LONG_NUMBER = re.compile(r"\d[\d.]{20,}")


# --------------------------------------------------------------------------------------------
# Params holds plain numbers; counts are capped; huge numbers are ValueErrors naming the field
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "kind"),
    [
        ("car_mass_kg", np.float64(5000.0), float),
        ("car_mass_kg", np.float32(5000.0), float),
        ("car_mass_kg", np.int64(5000), float),
        ("car_mass_kg", 5000, float),
        ("rope_count", np.int64(4), int),
        ("rope_count", np.int32(4), int),
        ("mode_count", np.uint8(2), int),
        ("formulation", np.str_("consistent"), str),
    ],
)
def test_params_store_plain_python_values(field: str, value: Any, kind: type) -> None:
    p = cablers.Params(**{field: value})
    assert type(getattr(p, field)) is kind
    assert getattr(p, field) == value
    text = config.params_toml(p)
    assert "np." not in text
    tomllib.loads(text)  # valid TOML
    assert config.loads(text).params == p


@pytest.mark.parametrize(
    ("field", "value", "error"),
    [
        ("car_mass_kg", True, TypeError),
        ("car_mass_kg", np.bool_(True), TypeError),
        ("rope_count", True, TypeError),
        ("rope_count", np.bool_(True), TypeError),
        ("rope_count", 6.0, TypeError),
        ("rope_count", np.float64(6.0), TypeError),
        ("car_mass_kg", 10**400, ValueError),
        ("car_mass_kg", -(10**400), ValueError),
        ("rope_count", 2**63, ValueError),
        ("rope_count", 2**64 + 1, ValueError),
        ("mode", 2**63, ValueError),
        ("mode_count", 2**63, ValueError),
        ("mode_count", limits.MAX_MODES + 1, ValueError),
        ("rope_count", limits.MAX_COUNT + 1, ValueError),
        ("mode", limits.MAX_COUNT + 1, ValueError),
    ],
)
def test_params_reject_bools_and_huge_numbers_naming_the_field(
    field: str, value: Any, error: type[Exception]
) -> None:
    with pytest.raises(error, match=field) as info:
        cablers.Params(**{field: value})
    assert len(str(info.value)) < 200 and not LONG_NUMBER.search(str(info.value))


def test_mode_count_cap_is_checked_when_params_are_built() -> None:
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"mode_count.*32.*MAX_MODES"):
        cablers.Params(mode_count=10**6)
    with pytest.raises(ValueError, match="mode"):
        cablers.Params(mode=limits.MAX_COUNT, mode_count=2)
    assert time.perf_counter() - start < 1.0
    assert cablers.Params(mode_count=limits.MAX_MODES).mode_count == 32


def test_invalid_parameters_name_a_field() -> None:
    # the core's rule on the whole set of parameters (the mode must exist and be stable along
    # the run) is attributed to the field `mode`, and run files point at its line
    msg = cablers.params._params_message(
        "invalid `parameters` = L = 58.66 m: frequency equation: no root", 7
    )
    assert msg.startswith("invalid `mode` = 7 with the other parameters at L = 58.66 m:")


def test_messages_use_g_style_numbers() -> None:
    cases: tuple[dict[str, Any], ...] = (
        {"initial_length_m": 1e300},
        {"car_mass_kg": 1e300},
        {"building_height_m": 1e-300},
        {"guide_stiffness_n_per_m": 1e300},
        {"speed_m_per_s": 3.1234567890123456789},
        {"initial_length_m": -1e-310},
    )
    for kwargs in cases:
        with pytest.raises(ValueError) as info:
            cablers.Params(**kwargs)
        assert not LONG_NUMBER.search(str(info.value)), str(info.value)
        assert len(str(info.value)) < 400
    with pytest.raises(ValueError) as info:
        cablers.solve_moments(cablers.Params(duration_s=1.0), rtol=1e-300)
    assert not LONG_NUMBER.search(str(info.value))
    assert limits.tidy_message("x = 1000000000000000000000000000000.5 m") == "x = 1e+30 m"
    assert limits.tidy_message("at t = 71.3 s, fig2.png, seed 20200101, a = 9.810000000000001") == (
        "at t = 71.3 s, fig2.png, seed 20200101, a = 9.810000000000001"
    )
    assert limits.fmt(10**400) == "~10**400" and limits.fmt(2**63) == "9.22337e+18"


# --------------------------------------------------------------------------------------------
# caps checked before the Rust core allocates
# --------------------------------------------------------------------------------------------

P = cablers.Params(duration_s=1.0)
HUGE = np.broadcast_to(np.float64(0.5), (10**9,))  # 8 GB if it were copied


@pytest.mark.parametrize(
    ("call", "names"),
    [
        (lambda: cablers.solve_deterministic(P, HUGE), ["t_eval_s", "1000000000"]),
        (lambda: cablers.solve_moments(P, HUGE), ["t_eval_s", "1000000000"]),
        (lambda: cablers.monte_carlo(P, 4, 0, t_eval_s=HUGE), ["t_eval_s"]),
        (lambda: cablers.solve_moments_batch([P] * 64, HUGE[:100_000]), ["params_list", "64"]),
        (lambda: cablers.solve_deterministic_batch([P] * 2, HUGE), ["t_eval_s"]),
        (
            lambda: cablers.solve_moments_batch([P] * (limits.MAX_BATCH_SIZE + 1)),
            ["params_list", "MAX_BATCH_SIZE"],
        ),
        (lambda: cablers.modal_properties(P, HUGE), ["length_m"]),
        (lambda: cablers.solve_moments(P.replace(mode_count=32), HUGE[:20_000]), ["t_eval_s"]),
        (lambda: cablers.monte_carlo(P, 4, 0, threads=10_000), ["threads", "256"]),
        (lambda: cablers.monte_carlo(P, 4, 0, threads=2**40), ["threads"]),
        (lambda: cablers.solve_moments_batch([P], threads=257), ["threads"]),
        (lambda: cablers.solve_deterministic_batch([P], threads=2**64), ["threads"]),
        (lambda: cablers.sweep(P, {"car_mass_kg": [1e3, 2e3]}, threads=1000), ["threads"]),
        (lambda: cablers.monte_carlo(P, 2**64, 0), ["n_paths"]),
        (lambda: cablers.solve_moments(P, max_steps=2**64), ["max_steps"]),
        (lambda: cablers.solve_deterministic(P, max_steps=2**63), ["max_steps"]),
        (lambda: cablers.eigenvalue(P, 10**400), ["length_m"]),
        (lambda: cablers.tune_tmd(P, 100.0, mass_ratio=10**400), ["mass_ratio"]),
        (
            lambda: cablers.sweep(P, {"car_mass_kg": np.ones(2000), "tmd_mass_kg": np.ones(600)}),
            ["grid", "MAX_SWEEP_POINTS"],
        ),
        (
            lambda: cablers.sweep(P, {"car_mass_kg": [1e3, 2e3]}, output_step_s=1e-8),
            ["output_step_s"],
        ),
        (lambda: cablers.convergence(P, max_modes=33), ["max_modes"]),
    ],
)
def test_caps_are_value_errors_naming_the_argument(call: Any, names: list[str]) -> None:
    start = time.perf_counter()
    with pytest.raises(ValueError) as info:
        call()
    assert time.perf_counter() - start < 2.0  # refused before any work
    msg = str(info.value)
    for name in names:
        assert name in msg, msg
    assert not LONG_NUMBER.search(msg), msg


def test_values_at_the_caps_still_work() -> None:
    assert len(cablers.solve_moments_batch([P, P], threads=limits.MAX_THREADS)) == 2
    cablers.monte_carlo(P, 4, 0, threads=limits.MAX_THREADS)
    assert cablers.modal_properties(P, np.linspace(60, 70, 70_000)).length_m.shape == (70_000,)


# --------------------------------------------------------------------------------------------
# one tolerance rule for the API, run files and study files
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "rtol", [1e-8, limits.MIN_RTOL, 0.5, 0.999, 1.0, 2.0, 1e-20, 0.0, -1e-3, math.inf, 10**400]
)
def test_rtol_rule_is_the_same_everywhere(rtol: float) -> None:
    def api() -> bool:
        try:
            cablers.solve_deterministic(cablers.Params(duration_s=0.2), rtol=rtol)
        except ValueError as exc:
            assert "rtol" in str(exc)
            return False
        return True

    def run_file() -> bool:
        value = "inf" if rtol == math.inf else repr(rtol)
        try:
            config.loads(f"[run]\nrtol = {value}\nmoment_rtol = {value}\n")
        except config.ConfigError as exc:
            assert "rtol" in str(exc)
            return False
        return True

    expected = isinstance(rtol, float) and limits.MIN_RTOL <= rtol < 1.0
    assert api() == run_file() == expected


@pytest.mark.parametrize("atol", [1e-10, 0.0, -1e-12, math.inf, 1.0])
def test_atol_rule_is_the_same_everywhere(atol: float) -> None:
    expected = math.isfinite(atol) and atol >= 0.0
    value = "inf" if atol == math.inf else repr(atol)
    try:
        config.loads(f"[run]\natol = {value}\n")
        file_ok = True
    except config.ConfigError:
        file_ok = False
    try:
        cablers.solve_deterministic(cablers.Params(duration_s=0.2), atol=atol)
        api_ok = True
    except ValueError:
        api_ok = False
    assert file_ok == api_ok == expected


# --------------------------------------------------------------------------------------------
# read-only arrays, also after pickle and deepcopy
# --------------------------------------------------------------------------------------------


def _results() -> dict[str, Any]:
    p = cablers.Params(duration_s=2.0, mode_count=2)
    det = cablers.solve_deterministic(p)
    mom = cablers.solve_moments(p)
    return {
        "deterministic": det,
        "moments": mom,
        "monte_carlo": cablers.monte_carlo(p, 8, 1),
        "modal_properties": cablers.modal_properties(p, [60.0, 70.0]),
        "modal_matrices": cablers.modal_matrices(p, 60.0),
        "sweep": cablers.sweep(
            cablers.Params(duration_s=2.0), {"car_mass_kg": [6000.0, 7000.0]}, as_xarray=False
        ),
        "convergence": cablers.convergence(cablers.Params(duration_s=2.0), max_modes=2),
        "batch": cablers.solve_moments_batch([p])[0],
        "exceedance": cablers.exceedance(mom, "v_bar_M", [0.01, 0.02]),
        "crossing_counts": cablers.monte_carlo(
            p, 8, 1, crossings={"tmd_stroke": [0.01, 0.1]}
        ).crossings["tmd_stroke"],
    }


def _arrays(obj: Any, seen: set[int] | None = None) -> list[tuple[str, np.ndarray]]:
    out: list[tuple[str, np.ndarray]] = []
    items = vars(obj).items() if hasattr(obj, "__dict__") else ()
    for key, value in items:
        if isinstance(value, np.ndarray):
            out.append((key, value))
        elif isinstance(value, dict):
            out += [(f"{key}[{k}]", v) for k, v in value.items() if isinstance(v, np.ndarray)]
    for name in ("v_bar_M", "v_bar_M_mean", "v_bar_M_variance", "end_values", "q", "q_modes"):
        try:
            value = getattr(obj, name)
        except (AttributeError, ValueError):
            continue
        if isinstance(value, np.ndarray):
            out.append((name, value))
    return out


@pytest.fixture(scope="module")
def results() -> dict[str, Any]:
    return _results()


@pytest.mark.parametrize("how", ["as built", "pickle", "deepcopy", "copy"])
def test_every_array_of_every_result_is_read_only(results: dict[str, Any], how: str) -> None:
    for kind, result in results.items():
        obj = {
            "as built": lambda r: r,
            "pickle": lambda r: pickle.loads(pickle.dumps(r)),
            "deepcopy": copy.deepcopy,
            "copy": copy.copy,
        }[how](result)
        arrays = _arrays(obj)
        assert arrays, kind
        for name, arr in arrays:
            assert not arr.flags.writeable, f"{kind}.{name} ({how})"
            with pytest.raises(ValueError, match="read-only"):
                arr[...] = 0.0


def test_pickled_results_keep_their_values(results: dict[str, Any]) -> None:
    mom = results["moments"]
    back = pickle.loads(pickle.dumps(mom))
    np.testing.assert_array_equal(back.cov, mom.cov)
    np.testing.assert_array_equal(back.v_bar_M_variance, mom.v_bar_M_variance)
    assert back.params == mom.params and back.labels == mom.labels


# --------------------------------------------------------------------------------------------
# small promises
# --------------------------------------------------------------------------------------------


def test_variance_accepts_q_for_q1_and_lists_the_labels(results: dict[str, Any]) -> None:
    for kind in ("moments", "monte_carlo"):
        r = results[kind]
        np.testing.assert_array_equal(r.variance("q"), r.variance("q1"))
        np.testing.assert_array_equal(r.variance("q_dot"), r.variance("q1_dot"))
        with pytest.raises(ValueError, match=r"q1, q2, q1_dot") as info:
            r.variance("w")
        assert "tuple.index" not in str(info.value)
    single = cablers.solve_moments(cablers.Params(duration_s=1.0))
    np.testing.assert_array_equal(single.variance("q1"), single.variance("q"))


def test_repeated_output_times_agree_across_solvers() -> None:
    p = cablers.Params(duration_s=1.0)
    t = [0.0, 0.5, 0.5, 1.0, 1.0]
    det = cablers.solve_deterministic(p, t)
    mom = cablers.solve_moments(p, t)
    mc = cablers.monte_carlo(p, 8, 3, t_eval_s=t)
    for r in (det, mom, mc):
        np.testing.assert_array_equal(r.t_s, t)
    np.testing.assert_array_equal(mc.mean[1], mc.mean[2])
    np.testing.assert_array_equal(mc.cov[3], mc.cov[4])
    plain = cablers.monte_carlo(p, 8, 3, t_eval_s=[0.0, 0.5, 1.0])
    np.testing.assert_array_equal(mc.mean[[0, 1, 3]], plain.mean)
    with pytest.raises(ValueError, match="sorted"):
        cablers.monte_carlo(p, 8, 3, t_eval_s=[0.5, 0.0])


def test_stale_docstrings_are_gone() -> None:
    fields = {f.name for f in dataclasses.fields(cablers.Params)}
    assert "mode_count" in fields
    assert "implement N = 1" not in (cablers.Params.__doc__ or "")
