"""Travel profiles in the solvers (issue 14, docs/model §11): ``Params(travel=...)``.

- ``ConstantAcceleration`` through the new path is bitwise the scalar fields' profile;
- every solver runs a trip up and down in every formulation, and the adaptive stepper lands
  exactly on the breakpoints (the jerk changes there);
- a round trip (down, dwell, up) in every solver, the linearization against Monte Carlo on it;
- results carry L, V, a on their grid, from the core's own travel;
- bad input names the field, the value and (for L) the time.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import cablers
from cablers.params import Formulation
from cablers.travel import ConstantAcceleration, Dwell, Journey, Parked, Tabulated, Trip

#: A short trip down through the first resonance region and its mirror up (fast tests).
DOWN = Trip(58.66, 160.0, 4.0, 0.8, 1.0)
UP = Trip(160.0, 58.66, 4.0, 0.8, 1.0)
#: Down, a dwell at the bottom, back up (about 64 s).
ROUND_TRIP = Journey([DOWN, Dwell(5.0), UP])


def _moment_params(**changes: object) -> cablers.Params:
    return cablers.Params(filter_damping_ratio=0.01, **changes)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# the new path reproduces the scalar fields
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", ["paper", "frozen", "consistent"])
def test_constant_acceleration_travel_is_bitwise_the_scalar_fields(
    formulation: Formulation,
) -> None:
    scalar = cablers.Params(
        formulation=formulation,
        acceleration_m_per_s2=0.03,
        duration_s=30.0,
        filter_damping_ratio=0.01,
    )
    profile = ConstantAcceleration(58.66, 2.5, 0.03)
    travelled = cablers.Params(
        formulation=formulation, travel=profile, duration_s=30.0, filter_damping_ratio=0.01
    )
    t = np.linspace(0.0, 30.0, 61)
    for solve in (cablers.solve_deterministic, cablers.solve_moments):
        a, b = solve(scalar, t_eval_s=t), solve(travelled, t_eval_s=t)
        for name in ("length_m", "speed_m_per_s", "acceleration_m_per_s2"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        if isinstance(a, cablers.DeterministicSolution):
            np.testing.assert_array_equal(a.state, b.state)  # type: ignore[union-attr]
        else:
            np.testing.assert_array_equal(a.mean, b.mean)  # type: ignore[union-attr]
            np.testing.assert_array_equal(a.cov, b.cov)  # type: ignore[union-attr]
        assert a.stats == b.stats
    tm = np.arange(0.0, 30.0 + 1e-9, 1.0)
    a_mc = cablers.monte_carlo(scalar, 64, 3, t_eval_s=tm, step_s=0.01)
    b_mc = cablers.monte_carlo(travelled, 64, 3, t_eval_s=tm, step_s=0.01)
    np.testing.assert_array_equal(a_mc.mean, b_mc.mean)
    np.testing.assert_array_equal(a_mc.cov, b_mc.cov)


def test_results_carry_the_kinematics_of_the_travel() -> None:
    p = cablers.Params.paper(travel=DOWN, duration_s=40.0, filter_damping_ratio=0.01)
    t = np.linspace(0.0, 40.0, 161)
    for result in (
        cablers.solve_deterministic(p, t_eval_s=t),
        cablers.solve_moments(p, t_eval_s=t),
        cablers.monte_carlo(p, 16, 1, t_eval_s=np.arange(0.0, 40.01, 0.25), step_s=0.01),
    ):
        ts = result.t_s
        np.testing.assert_allclose(result.length_m, DOWN.length_m(ts), rtol=0, atol=1e-12)
        np.testing.assert_allclose(result.speed_m_per_s, DOWN.speed_m_per_s(ts), atol=1e-12)
        np.testing.assert_allclose(
            result.acceleration_m_per_s2, DOWN.acceleration_m_per_s2(ts), atol=1e-12
        )
        assert not result.length_m.flags.writeable
        df_units = dict(zip(result.labels, result.units, strict=True))
        assert df_units["z_d"] == "m"


# ---------------------------------------------------------------------------------------------
# every solver, both directions, every formulation; the stepper lands on the breakpoints
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", ["paper", "frozen", "consistent"])
@pytest.mark.parametrize("trip", [DOWN, UP], ids=["down", "up"])
def test_every_solver_runs_a_trip(formulation: Formulation, trip: Trip) -> None:
    duration = trip.end_time_s + 5.0
    p = cablers.Params(
        formulation=formulation, travel=trip, duration_s=duration, filter_damping_ratio=0.01
    )
    breaks = [b for b in trip.breakpoints_s if 0.0 < b < duration]
    assert len(breaks) >= 4
    det = cablers.solve_deterministic(p)
    mom = cablers.solve_moments(p)
    for sol in (det, mom):
        # Output::Steps: every accepted step; the breakpoints are among them exactly.
        for b in breaks:
            assert b in sol.t_s, (b, formulation)
        assert sol.length_m[-1] == pytest.approx(trip.end_length_m, abs=1e-9)
        assert sol.speed_m_per_s[-1] == 0.0
    assert np.all(np.isfinite(mom.std))
    assert np.max(np.abs(det.v_bar_M)) > 1e-3
    mc = cablers.monte_carlo(p, 64, 5, step_s=0.01)
    assert np.all(np.isfinite(mc.mean))


def test_journey_round_trip_in_every_solver() -> None:
    p = _moment_params(travel=ROUND_TRIP, duration_s=ROUND_TRIP.end_time_s + 2.0)
    det = cablers.solve_deterministic(p)
    for b in ROUND_TRIP.breakpoints_s:
        if 0.0 < b < p.duration_s:
            assert b in det.t_s
    assert det.length_m[-1] == pytest.approx(58.66, abs=1e-9)
    i_dwell = np.searchsorted(det.t_s, DOWN.end_time_s + 2.5)
    assert det.speed_m_per_s[i_dwell] == 0.0 and det.length_m[i_dwell] == 160.0
    mom = cablers.solve_moments(p)
    assert np.all(np.isfinite(mom.cov))
    mc = cablers.monte_carlo(p, 64, 2, step_s=0.01)
    assert mc.length_m[-1] == pytest.approx(58.66, abs=1e-9)


def test_tabulated_samples_of_a_trip_reproduce_it() -> None:
    # The C² spline through the trip sampled every 0.25 s: the stepper lands on every sample,
    # and the response is the trip's to the spline's accuracy (its a(t) smooths the jerk steps).
    times = np.arange(0.0, 40.0 + 1e-9, 0.25)
    tab = Tabulated(times, DOWN.length_m(times))
    t = np.linspace(0.0, 40.0, 401)
    a = cablers.solve_deterministic(cablers.Params(travel=DOWN, duration_s=40.0), t_eval_s=t)
    b = cablers.solve_deterministic(cablers.Params(travel=tab, duration_s=40.0), t_eval_s=t)
    np.testing.assert_allclose(b.length_m, a.length_m, rtol=0, atol=1e-3)
    np.testing.assert_allclose(b.speed_m_per_s, a.speed_m_per_s, rtol=0, atol=1e-2)
    peak = np.abs(a.v_bar_M).max()
    assert np.abs(b.v_bar_M - a.v_bar_M).max() < 5e-3 * peak
    steps = cablers.solve_deterministic(cablers.Params(travel=tab, duration_s=40.0))
    assert np.all(np.isin(times[1:-1], steps.t_s))


def _el_against_mc(n_paths: int, seed: int, tol_var: float) -> None:
    p = _moment_params(travel=ROUND_TRIP, duration_s=60.0)
    times = np.arange(10.0, 60.0 + 1e-9, 10.0)
    el = cablers.solve_moments(p, t_eval_s=times)
    mc = cablers.monte_carlo(p, n_paths=n_paths, seed=seed, t_eval_s=times)
    assert el.labels == mc.labels
    for name in ("q1", "q2", "z_d", "v0"):
        i = el.labels.index(name)
        z = np.abs(el.mean[:, i] - mc.mean[:, i]) / mc.mean_stderr[:, i]
        assert np.all(z < 3.0), (name, z)
        ratio = el.cov[:, i, i] / mc.cov[:, i, i]
        assert np.all(np.abs(ratio - 1.0) < tol_var), (name, ratio)


def test_round_trip_linearization_against_monte_carlo_small() -> None:
    # 2000 paths: the variance's relative standard error is √(2/n) ≈ 3.2 %, so 4 SE = 13 %.
    _el_against_mc(2000, 21, 0.13)


@pytest.mark.slow
def test_round_trip_linearization_against_monte_carlo() -> None:
    # 20 000 paths (variance SE 1 %): means within 3 SE, variances within 5 %.
    _el_against_mc(20_000, 22, 0.05)


# ---------------------------------------------------------------------------------------------
# the model's own checks
# ---------------------------------------------------------------------------------------------


def test_params_with_models_are_frozen_hashable_picklable() -> None:
    p = cablers.Params(travel=ROUND_TRIP, duration_s=60.0)
    q = pickle.loads(pickle.dumps(p))
    assert q == p and hash(q) == hash(p)
    assert p.replace(duration_s=50.0).travel is ROUND_TRIP
    d = p.to_dict()
    assert d["travel"]["kind"] == "journey" and d["sway"] is None
    assert cablers.Params.from_dict(d) == p
    tab = cablers.Params(
        travel=Tabulated(np.linspace(0.0, 10.0, 11), np.linspace(60, 70, 11)), duration_s=10.0
    )
    assert hash(tab) != hash(tab.replace(duration_s=9.0))
    # The models' arrays stay read-only after pickle and deepcopy (like the results').
    import copy

    for again in (pickle.loads(pickle.dumps(tab)), copy.deepcopy(tab)):
        assert again == tab
        travel = again.travel
        assert isinstance(travel, Tabulated)
        assert not travel.times_s.flags.writeable
        assert not travel.pieces()[1].flags.writeable
        assert not travel._curve.coefficients.flags.writeable


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("initial_length_m", 100.0),
        ("speed_m_per_s", 1.0),
        ("acceleration_m_per_s2", 0.1),
    ],
)
def test_travel_with_non_default_scalar_kinematics_is_an_error(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=rf"`{field}` = .*must keep its default.*travel"):
        cablers.Params(travel=DOWN, **{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("travel", "duration", "fragments"),
    [
        # L(t) leaves (0, Z₀): the value and the time
        (Trip(58.66, 270.0, 6.0, 1.0, 1.5), 60.0, ["travel", "L = 261.86", "at t = 3"]),
        (ConstantAcceleration(58.66, -2.5, 0.0), 80.0, ["travel", "L = ", "at t = 23.46"]),
        (Parked(300.0), 10.0, ["travel", "L = 300", "building_height_m"]),
        # |a| ≥ g: the value and the time
        (Trip(58.66, 200.0, 6.0, 12.0, 100.0), 40.0, ["travel", "a = ", "at t = "]),
        # a tabulated profile shorter than the run
        (Tabulated([0.0, 5.0, 10.0], [60.0, 61.0, 63.0]), 20.0, ["travel", "cover the run"]),
    ],
)
def test_bad_travel_names_the_field_value_and_time(
    travel: object, duration: float, fragments: list[str]
) -> None:
    with pytest.raises(ValueError) as info:
        cablers.Params(travel=travel, duration_s=duration)  # type: ignore[arg-type]
    msg = str(info.value)
    for f in fragments:
        assert f in msg, (f, msg)


def test_wrong_model_types_are_type_errors() -> None:
    with pytest.raises(TypeError, match=r"Params\.travel"):
        cablers.Params(travel=(0.0, 1.0))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"Params\.sway"):
        cablers.Params(sway=cablers.PaperFilter())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"Params\.sway_filter"):
        cablers.Params(sway_filter=cablers.Harmonic())  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# the PDE reference with a jerk-limited trip (issue 14)
# ---------------------------------------------------------------------------------------------


def test_consistent_model_against_the_pde_on_a_jerk_limited_trip() -> None:
    # docs/model §10: the consistent model at N = 4, ζ_r = 0, EA = 0 against the finite-element
    # solution of the moving-boundary PDE, with L(t), V(t), a(t) of a jerk-limited trip; the
    # PDE on two coarse meshes, Richardson-extrapolated (as paper_run_extrapolated). Measured:
    # 5.2e-5 (v̄_M) and 3.5e-5 (z_d) of the peaks; the extrapolated PDE itself agrees with the
    # (32, 64) pair to 6e-6. The bar is 1e-3.
    from reference.pde import CableFE, Travel, extrapolate

    trip = Trip(58.66, 200.0, 4.0, 0.8, 1.0, start_time_s=2.0)
    duration = 60.0
    params = cablers.Params(
        travel=trip,
        duration_s=duration,
        mode_count=4,
        rope_axial_stiffness_n=0.0,
        cable_damping_ratio=0.0,
    )
    travel = Travel(trip.length_m, trip.speed_m_per_s, trip.acceleration_m_per_s2)
    t = np.linspace(0.0, duration, 601)
    runs = [
        CableFE(params, n_elements=n, travel=travel).solve(
            t,
            rtol=1e-8,
            atol=1e-10,
            breakpoints=trip.breakpoints_s,
            with_energy=False,
        )
        for n in (16, 32)
    ]
    ref = extrapolate(*runs)
    sol = cablers.solve_deterministic(params, t_eval_s=t, rtol=1e-10, atol=1e-12)
    z_d = sol.state[:, sol.labels.index("z_d")]
    e_v = float(np.max(np.abs(sol.v_bar_M - ref.vbar_M)) / ref.peak_vbar_M)
    e_z = float(np.max(np.abs(z_d - ref.z_d)) / ref.peak_z_d)
    assert e_v < 1e-3 and e_z < 1e-3, (e_v, e_z, ref.correction_vbar_M / ref.peak_vbar_M)
