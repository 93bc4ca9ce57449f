"""Travel profiles (docs/model §11): kinematics, the one piecewise-cubic representation, checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.figure import Figure

import cablers
from cablers.travel import (
    ConstantAcceleration,
    ConstantSpeed,
    Dwell,
    Journey,
    Parked,
    Tabulated,
    TravelProfile,
    Trip,
    travel_from_dict,
)

Z0 = 261.86
G = 9.81
EXAMPLE = Trip(58.66, 250.0, 6.0, 1.0, 1.5)  # the lift trip through the resonance


def closed_form_trip_time(d: float, v: float, a: float, j: float) -> float:
    """The S-curve's rest-to-rest time, written independently of the implementation.

    With a_max reachable (v j ≥ a²), reaching v takes v/a + a/j and covers v(v/a + a/j)/2;
    otherwise it takes 2√(v/j). Without a cruise the peak speed w < v solves
    w(w/a + a/j) = d (a_max reached, d ≥ 2a³/j²) or d = 2 j T³ with T = √(w/j) (not reached).
    """
    if v * j >= a * a:
        if d >= v * (v / a + a / j):
            return d / v + v / a + a / j
    elif d >= 2.0 * v * math.sqrt(v / j):
        return d / v + 2.0 * math.sqrt(v / j)
    if d >= 2.0 * a**3 / j**2:
        return a / j + math.sqrt(a * a / (j * j) + 4.0 * d / a)
    return float(4.0 * (d / (2.0 * j)) ** (1.0 / 3.0))


def piece_values(profile: TravelProfile) -> list[tuple[float, float, np.ndarray]]:
    """(t_k, width, coefficients) of each piece with a finite width."""
    b, c = profile.pieces()
    return [(b[k], b[k + 1] - b[k], c[k]) for k in range(c.shape[0]) if math.isfinite(b[k + 1])]


def assert_continuous(profile: TravelProfile, rtol: float = 1e-12) -> None:
    """L, V and a continuous at every interior breakpoint: the left piece's polynomial at its end
    against the right piece's start."""
    b, c = profile.pieces()
    scale = [max(1.0, float(np.abs(c[:, 0]).max())), 1.0 + float(np.abs(c[:, 1]).max()), 1.0]
    scale[2] += 2.0 * float(np.abs(c[:, 2]).max())
    for k in range(1, c.shape[0]):
        h = b[k] - b[k - 1]
        c0, c1, c2, c3 = c[k - 1]
        left = (
            c0 + c1 * h + c2 * h * h + c3 * h**3,
            c1 + 2 * c2 * h + 3 * c3 * h * h,
            2 * c2 + 6 * c3 * h,
        )
        right = (c[k, 0], c[k, 1], 2 * c[k, 2])
        for i, name in enumerate(("L", "V", "a")):
            assert abs(left[i] - right[i]) <= rtol * scale[i], (name, b[k], left[i], right[i])


def assert_within_limits(trip: Trip, rtol: float = 1e-12) -> None:
    """|V| ≤ v_max, |a| ≤ a_max, |jerk| ≤ j_max on every piece, exactly (from its polynomial)."""
    v, a, j = trip.max_speed_m_per_s, trip.max_acceleration_m_per_s2, trip.max_jerk_m_per_s3
    for t0, h, c in piece_values(trip):
        (vmin, _), (vmax, _) = trip.extremes(t0, t0 + h, 1)
        (amin, _), (amax, _) = trip.extremes(t0, t0 + h, 2)
        assert max(abs(vmin), abs(vmax)) <= v * (1 + rtol)
        assert max(abs(amin), abs(amax)) <= a * (1 + rtol)
        assert abs(6.0 * c[3]) <= j * (1 + rtol)
        # the exact extremes bound the polynomial on a dense grid of the piece
        tau = np.linspace(0.0, h, 101)
        speed = c[1] + 2 * c[2] * tau + 3 * c[3] * tau**2
        assert speed.min() >= vmin - 1e-12 * v and speed.max() <= vmax + 1e-12 * v


# ---------------------------------------------------------------------------------------------
# Trip kinematics
# ---------------------------------------------------------------------------------------------


def test_trip_ends_at_rest_at_its_end_length() -> None:
    trip = EXAMPLE
    t_end = trip.end_time_s
    assert trip.length_m(0.0) == trip.start_length_m
    assert trip.length_m(t_end) == trip.end_length_m
    after = np.linspace(t_end, t_end + 1e4, 50)
    assert np.all(trip.length_m(after) == trip.end_length_m)
    assert np.all(trip.speed_m_per_s(after) == 0.0)
    assert np.all(trip.acceleration_m_per_s2(after) == 0.0)
    # the left limit at the end matches too (the deceleration half is built from the end)
    _t0, h, c = piece_values(trip)[-1]
    assert c[0] + c[1] * h + c[2] * h * h + c[3] * h**3 == pytest.approx(250.0, abs=1e-12)
    assert c[1] + 2 * c[2] * h + 3 * c[3] * h * h == pytest.approx(0.0, abs=1e-13)
    assert 2 * c[2] + 6 * c[3] * h == pytest.approx(0.0, abs=1e-13)


def test_trip_limits_on_dense_samples_and_per_piece() -> None:
    trip = EXAMPLE
    t = np.linspace(0.0, trip.end_time_s + 5.0, 200_001)
    assert np.abs(trip.speed_m_per_s(t)).max() <= 6.0 * (1 + 1e-12)
    assert np.abs(trip.acceleration_m_per_s2(t)).max() <= 1.0 * (1 + 1e-12)
    assert np.abs(trip.jerk_m_per_s3(t)).max() <= 1.5 * (1 + 1e-12)
    # the full form reaches every limit
    assert np.abs(trip.speed_m_per_s(t)).max() == pytest.approx(6.0, rel=1e-12)
    assert np.abs(trip.acceleration_m_per_s2(t)).max() == pytest.approx(1.0, rel=1e-12)
    assert trip.peak_speed_m_per_s == pytest.approx(6.0, rel=1e-14)
    assert trip.peak_acceleration_m_per_s2 == pytest.approx(1.0, rel=1e-14)
    assert_within_limits(trip)
    # finite differences of the samples agree with the analytic derivatives
    dt = t[1] - t[0]
    fd = np.gradient(trip.length_m(t), dt)
    assert np.abs(fd - trip.speed_m_per_s(t))[1:-1].max() < 1e-6


def test_trip_continuity_and_seven_phases() -> None:
    trip = EXAMPLE
    assert_continuous(trip)
    b, c = trip.pieces()
    assert len(b) == 9  # 7 phases + parked after, K + 1 = 9 breakpoints
    assert np.allclose(6 * c[:-1, 3], [1.5, 0, -1.5, 0, -1.5, 0, 1.5])
    tj, ta, tv = trip.phase_times_s
    assert tj == pytest.approx(1.0 / 1.5)
    assert ta == pytest.approx(6.0 / 1.0 - 1.0 / 1.5)
    assert tv == pytest.approx(191.34 / 6.0 - (6.0 / 1.0 + 1.0 / 1.5))
    assert np.diff(b)[:-1] == pytest.approx(trip.phase_durations_s)


def test_trip_time_against_the_closed_form_full_case() -> None:
    d, v, a, j = 191.34, 6.0, 1.0, 1.5
    assert EXAMPLE.duration_s == pytest.approx(d / v + v / a + a / j, rel=1e-14)
    assert EXAMPLE.breakpoints_s[-1] == pytest.approx(d / v + v / a + a / j, rel=1e-14)


@pytest.mark.parametrize(
    ("d", "v", "a", "j", "phases"),
    [
        (20.0, 6.0, 1.0, 1.5, "no cruise"),  # 2a³/j² ≤ d < v(v/a + a/j)
        (0.5, 6.0, 1.0, 1.5, "jerk only"),  # d < 2a³/j²
        (100.0, 0.5, 1.0, 1.5, "no constant acceleration"),  # v j < a², long distance
        (0.4, 0.5, 1.0, 1.5, "jerk only"),  # v j < a², short distance
        (40.0, 6.0, 1.0, 1.5, "full or boundary"),  # d = v(v/a + a/j): the boundary
        (0.8888888888888888, 6.0, 1.0, 1.5, "boundary"),  # d = 2a³/j²
        (50.0, 1.0, 1.0, 1.0, "boundary"),  # v j = a²
        (0.432, 0.36, 0.6, 1.0, "boundary"),  # v j = a² and d = v(v/a + a/j), up to round-off
        (0.432000000001, 0.36, 0.6, 1.0, "near boundary"),  # a real 3e-12 s cruise
        (0.431999999999, 0.36, 0.6, 1.0, "near boundary"),
    ],
)
def test_short_distance_forms(d: float, v: float, a: float, j: float, phases: str) -> None:
    for start, end in ((60.0, 60.0 + d), (60.0 + d, 60.0)):  # down and up
        trip = Trip(start, end, v, a, j)
        _tj, ta, tv = trip.phase_times_s
        if phases == "no cruise":
            assert tv == 0.0 and ta > 0.0
            assert trip.peak_speed_m_per_s < v
            assert trip.peak_acceleration_m_per_s2 == pytest.approx(a, rel=1e-14)
        elif phases == "jerk only":
            assert tv == 0.0 and ta == 0.0
            assert trip.peak_speed_m_per_s < v
            assert trip.peak_acceleration_m_per_s2 < a
        elif phases == "no constant acceleration":
            assert ta == 0.0 and tv > 0.0
            assert trip.peak_speed_m_per_s == pytest.approx(v, rel=1e-14)
            assert trip.peak_acceleration_m_per_s2 < a
        b, c = trip.pieces()
        assert np.all(np.diff(b) > 0.0)
        if phases == "boundary":
            assert np.diff(b).min() > 1e-9  # no slivers left by round-off at a boundary
        # the number of pieces: the phases present, plus the parked piece
        present = sum(x > 0.0 for x in trip.phase_durations_s)
        assert c.shape[0] == present + 1
        assert trip.duration_s == pytest.approx(closed_form_trip_time(d, v, a, j), rel=1e-12)
        assert trip.length_m(trip.end_time_s) == end
        assert_within_limits(trip)
        assert_continuous(trip)


def test_up_is_the_mirror_of_down() -> None:
    down = Trip(58.66, 250.0, 6.0, 1.0, 1.5)
    up = Trip(250.0, 58.66, 6.0, 1.0, 1.5)
    assert up.duration_s == down.duration_s
    t = np.linspace(0.0, 50.0, 5001)
    assert np.allclose(up.length_m(t), 58.66 + 250.0 - down.length_m(t), rtol=0, atol=1e-12)
    assert np.allclose(up.speed_m_per_s(t), -down.speed_m_per_s(t), rtol=0, atol=1e-13)
    assert np.allclose(up.acceleration_m_per_s2(t), -down.acceleration_m_per_s2(t), atol=1e-13)
    assert up.speed_m_per_s(20.0) == pytest.approx(-6.0)
    assert up.direction == -1 and down.direction == 1


def test_trip_start_time_parks_before() -> None:
    trip = Trip(100.0, 50.0, 2.0, 0.8, 1.0, start_time_s=12.5)
    t = np.linspace(0.0, 12.5, 100)
    assert np.all(trip.length_m(t) == 100.0) and np.all(trip.speed_m_per_s(t) == 0.0)
    assert trip.breakpoints_s[:2] == (0.0, 12.5)
    assert trip.end_time_s == pytest.approx(12.5 + closed_form_trip_time(50.0, 2.0, 0.8, 1.0))
    with pytest.raises(ValueError, match=r"t_s` = -3.0: Trip is defined on \[0.0, inf\] s"):
        trip.length_m(-3.0)  # profiles start with the run
    assert trip.length_m(trip.end_time_s + 1.0) == 50.0
    assert_continuous(trip)


@given(
    start=st.floats(1.0, 250.0),
    distance=st.floats(1e-3, 240.0),
    down=st.booleans(),
    v=st.floats(0.2, 12.0),
    a=st.floats(0.2, 2.0),
    j=st.floats(0.2, 3.0),
    start_time=st.floats(0.0, 30.0),
)
def test_any_trip(
    start: float, distance: float, down: bool, v: float, a: float, j: float, start_time: float
) -> None:
    end = start + distance if down else max(start - distance, 0.5)
    if end == start:
        return
    trip = Trip(start, end, v, a, j, start_time)
    d = abs(end - start)
    assert trip.duration_s == pytest.approx(closed_form_trip_time(d, v, a, j), rel=1e-10)
    assert trip.length_m(trip.end_time_s) == end
    assert trip.length_m(start_time) == start
    assert_within_limits(trip, rtol=1e-10)
    assert_continuous(trip, rtol=1e-10)
    # L is monotone: between start and end everywhere
    (lmin, _), (lmax, _) = trip.extremes(0.0, trip.end_time_s + 1.0)
    assert min(start, end) - 1e-9 <= lmin and lmax <= max(start, end) + 1e-9


# ---------------------------------------------------------------------------------------------
# Journey
# ---------------------------------------------------------------------------------------------


def test_round_trip_journey() -> None:
    down = Trip(58.66, 250.0, 6.0, 1.0, 1.5)
    up = Trip(250.0, 58.66, 6.0, 1.0, 1.5)
    journey = Journey([down, Dwell(20.0), up], start_time_s=5.0)
    assert journey.legs == (down, Dwell(20.0), up)
    assert journey.trips == (down, up)
    assert journey.leg_start_times_s == pytest.approx(
        (5.0, 5.0 + down.duration_s, 25.0 + down.duration_s)
    )
    assert journey.end_time_s == pytest.approx(25.0 + 2 * down.duration_s)
    t = np.linspace(0.0, journey.end_time_s + 10.0, 20001)
    t_down, t_up = 5.0, 25.0 + down.duration_s
    expected = np.where(
        t < t_down + down.duration_s,
        down.length_m(np.clip(t - t_down, 0.0, None)),
        np.where(t < t_up, 250.0, up.length_m(np.clip(t - t_up, 0.0, None))),
    )
    assert journey.length_m(t) == pytest.approx(expected, rel=0, abs=1e-9)
    assert journey.length_m(journey.end_time_s + 1.0) == 58.66
    assert_continuous(journey)
    # the dwell is one constant piece; the final parking too
    _b, c = journey.pieces()
    assert c.shape[0] == 1 + 7 + 1 + 7 + 1


def test_journey_bad_legs() -> None:
    down = Trip(58.66, 250.0, 6.0, 1.0, 1.5)
    with pytest.raises(ValueError, match=r"legs\[1\].start_length_m.*must equal.*250"):
        Journey([down, Trip(200.0, 58.66, 6.0, 1.0, 1.5)])
    with pytest.raises(ValueError, match=r"legs\[2\].start_time_s.*Dwell"):
        Journey([down, Dwell(3.0), Trip(250.0, 58.66, 6.0, 1.0, 1.5, start_time_s=4.0)])
    with pytest.raises(ValueError, match="at least one Trip"):
        Journey([Dwell(3.0)])
    with pytest.raises(TypeError, match=r"legs\[1\] must be a Trip or a Dwell"):
        Journey([down, Parked(250.0)])  # type: ignore[list-item]
    with pytest.raises(TypeError, match="sequence"):
        Journey(down)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"Dwell.duration_s.*> 0"):
        Dwell(0.0)
    # a join within 1e-9 m is accepted
    Journey([down, Trip(250.0 + 1e-10, 58.66, 6.0, 1.0, 1.5)])


# ---------------------------------------------------------------------------------------------
# Simple profiles
# ---------------------------------------------------------------------------------------------


def test_constant_acceleration_is_l0_vt_at2() -> None:
    profile = ConstantAcceleration(58.66, 2.5, 0.03)
    t = np.linspace(0.0, 80.0, 1001)
    assert np.array_equal(profile.length_m(t), 58.66 + 2.5 * t + 0.5 * 0.03 * t * t)
    assert np.array_equal(profile.speed_m_per_s(t), 2.5 + 2.0 * (0.5 * 0.03) * t)
    assert np.all(profile.acceleration_m_per_s2(t) == 0.03)
    # bitwise the scalar Params profile
    p = cablers.Params.paper(acceleration_m_per_s2=0.03, duration_s=50.0)
    assert all(profile.length_m(float(x)) == p.length_m(float(x)) for x in t)
    b, c = profile.pieces()
    assert b.tolist() == [0.0, math.inf] and c.tolist() == [[58.66, 2.5, 0.015, 0.0]]
    assert profile.initial_speed_m_per_s == 2.5
    assert profile.constant_acceleration_m_per_s2 == 0.03


def test_constant_speed_and_parked() -> None:
    cs = ConstantSpeed(58.66, 2.5)
    assert cs.length_m(80.0) == pytest.approx(258.66)
    assert cs.speed_m_per_s(np.array([0.0, 40.0])).tolist() == [2.5, 2.5]
    assert cs.constant_speed_m_per_s == 2.5
    cs.check_run(80.0, Z0, G)
    parked = Parked(161.0)
    assert parked.parked_length_m == 161.0
    assert parked.length_m(1e6) == 161.0 and parked.speed_m_per_s(3.0) == 0.0
    assert parked.breakpoints_s == (0.0,)
    assert Parked(length_m=161) == parked and hash(Parked(161.0)) == hash(parked)


def test_vectorised_evaluation_keeps_shapes() -> None:
    t = np.linspace(0.0, 10.0, 12).reshape(3, 4)
    for profile in (EXAMPLE, ConstantSpeed(60.0, 1.0), Tabulated([0.0, 5.0, 10.0], [1, 2, 4])):
        for method in (profile.length_m, profile.speed_m_per_s, profile.acceleration_m_per_s2):
            out = method(t)
            assert isinstance(out, np.ndarray) and out.shape == (3, 4)
            assert isinstance(method(3.0), float)
            assert out[1, 2] == method(float(t[1, 2]))
        assert profile.length_m([1.0, 2.0]).shape == (2,)


def test_pieces_contract() -> None:
    for profile in (
        EXAMPLE,
        Journey([EXAMPLE, Dwell(1.0), Trip(250.0, 100.0, 3.0, 0.5, 0.5)]),
        ConstantSpeed(1.0, 1.0),
        Tabulated(np.linspace(-1, 9, 11), np.linspace(60, 80, 11) ** 1.1),
    ):
        b, c = profile.pieces()
        assert b.dtype == np.float64 and c.dtype == np.float64
        assert b.shape == (c.shape[0] + 1,) and c.shape[1] == 4
        assert np.all(np.diff(b) > 0.0)
        assert not b.flags.writeable and not c.flags.writeable
        assert profile.breakpoints_s == tuple(x for x in b.tolist() if math.isfinite(x))
        # Python evaluates through the same pieces: L = c₀ + c₁τ + c₂τ² + c₃τ³
        lo, hi = profile.domain_s
        t = np.linspace(max(lo, 0.0), min(hi, 60.0), 777)
        k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, c.shape[0] - 1)
        tau = t - b[k]
        manual = c[k, 0] + c[k, 1] * tau + c[k, 2] * tau * tau + c[k, 3] * tau * tau * tau
        assert np.array_equal(profile.length_m(t), manual)
    assert EXAMPLE.pieces()[0][-1] == math.inf


# ---------------------------------------------------------------------------------------------
# Tabulated
# ---------------------------------------------------------------------------------------------


def test_tabulated_reproduces_a_cubic_exactly() -> None:
    rng = np.random.default_rng(7)
    times = np.sort(rng.uniform(0.0, 100.0, 9))
    times[0], times[-1] = 0.0, 100.0

    def cubic(t: np.ndarray) -> np.ndarray:
        return 60.0 + 1.5 * t + 0.02 * t**2 - 1e-4 * t**3

    profile = Tabulated(times, cubic(times))
    t = np.linspace(0.0, 100.0, 3001)
    assert profile.length_m(t) == pytest.approx(cubic(t), rel=0, abs=1e-10)
    assert profile.speed_m_per_s(t) == pytest.approx(1.5 + 0.04 * t - 3e-4 * t**2, abs=1e-11)
    assert profile.acceleration_m_per_s2(t) == pytest.approx(0.04 - 6e-4 * t, abs=1e-12)
    assert np.allclose(profile.jerk_m_per_s3(t), -6e-4, rtol=1e-8)
    # with 4 samples too (one cubic), and 3 give the parabola, 2 the line
    four = Tabulated([0.0, 1.0, 3.0, 7.0], cubic(np.array([0.0, 1.0, 3.0, 7.0])))
    assert four.length_m(t / 20) == pytest.approx(cubic(t / 20), abs=1e-11)
    parabola = Tabulated([0.0, 1.0, 3.0], [1.0, 2.0, 10.0])  # 1 + 0 t + 1 t²... check exactly
    x = np.linspace(0, 3, 31)
    coeff = np.polyfit([0.0, 1.0, 3.0], [1.0, 2.0, 10.0], 2)
    assert parabola.length_m(x) == pytest.approx(np.polyval(coeff, x), abs=1e-12)
    line = Tabulated([0.0, 2.0], [10.0, 14.0])
    assert line.length_m(1.5) == 13.0 and line.speed_m_per_s(0.2) == 2.0


def test_tabulated_smooth_function_to_spline_accuracy() -> None:
    from scipy.interpolate import CubicSpline

    def f(t: np.ndarray) -> np.ndarray:
        return 150.0 + 80.0 * np.sin(0.1 * t)

    t_fine = np.linspace(0.0, 80.0, 4001)
    errors = []
    for n in (41, 81, 161):
        times = np.linspace(0.0, 80.0, n)
        profile = Tabulated(times, f(times))
        err = np.abs(profile.length_m(t_fine) - f(t_fine))
        h = times[1] - times[0]
        m4 = 80.0 * 0.1**4  # max|f⁗|
        # away from the ends, the interpolating cubic spline's (5/384) h⁴ max|f⁗|; the
        # not-a-knot end conditions make it a few times larger near the ends
        interior = (t_fine > 0.25 * 80.0) & (t_fine < 0.75 * 80.0)
        assert err[interior].max() <= 5.0 / 384.0 * h**4 * m4
        assert err.max() <= h**4 * m4 / 24.0
        errors.append(err.max())
        # the same spline as SciPy's not-a-knot CubicSpline
        ref = CubicSpline(times, f(times), bc_type="not-a-knot")
        assert profile.length_m(t_fine) == pytest.approx(ref(t_fine), rel=0, abs=1e-11)
        assert profile.acceleration_m_per_s2(t_fine) == pytest.approx(ref(t_fine, 2), abs=1e-11)
        assert_continuous(profile, rtol=1e-11)
    assert errors[0] / errors[2] > 12.0  # fourth order: 16 per halving, twice


def test_tabulated_domain_is_the_samples() -> None:
    profile = Tabulated([-2.0, 0.0, 4.0, 10.0], [60.0, 61.0, 65.0, 70.0])
    assert profile.domain_s == (-2.0, 10.0)
    assert profile.pieces()[0].tolist() == [-2.0, 0.0, 4.0, 10.0]
    with pytest.raises(ValueError, match=r"t_s.*= 10.5.*\[-2.0, 10.0\]"):
        profile.length_m(10.5)
    with pytest.raises(ValueError, match="t_s"):
        profile.speed_m_per_s(np.array([0.0, -3.0]))
    profile.check_run(10.0, Z0, G)
    with pytest.raises(ValueError, match=r"Tabulated.times_s.*cover the run \[0, duration_s = 12"):
        profile.check_run(12.0, Z0, G)
    late = Tabulated([1.0, 5.0], [60.0, 61.0])
    with pytest.raises(ValueError, match=r"Tabulated\.times_s"):
        late.check_run(4.0, Z0, G)
    assert Tabulated([0, 1], [2, 3]) == Tabulated(np.array([0.0, 1.0]), [2.0, 3.0])
    assert hash(Tabulated([0, 1], [2, 3])) == hash(Tabulated([0.0, 1.0], [2.0, 3.0]))
    assert "2 samples" in repr(Tabulated([0, 1], [2, 3]))


# ---------------------------------------------------------------------------------------------
# check_run: exact extremes, times in the messages
# ---------------------------------------------------------------------------------------------


def test_check_run_names_the_time_the_length_leaves() -> None:
    with pytest.raises(
        ValueError, match=r"L = 261.86 m at t = 81.28 s leaves \(0, building_height"
    ):
        ConstantSpeed(58.66, 2.5).check_run(100.0, Z0, G)
    ConstantSpeed(58.66, 2.5).check_run(81.27, Z0, G)
    with pytest.raises(ValueError, match=r"L = 0 m at t = 29.33 s"):
        ConstantSpeed(58.66, -2.0).check_run(100.0, Z0, G)
    # a trip beyond the building: the first time it reaches Z₀, exactly
    trip = Trip(58.66, 300.0, 6.0, 1.0, 1.5)
    grid = np.linspace(0.0, trip.end_time_s, 2_000_001)
    t_hit = float(grid[np.argmax(trip.length_m(grid) >= Z0)])
    with pytest.raises(ValueError, match=r"L = 261.86") as info:
        trip.check_run(80.0, Z0, G)
    t_msg = float(str(info.value).split(" at t = ")[1].split(" s")[0])
    assert t_msg == pytest.approx(t_hit, abs=2e-5)
    # a run that ends before the trip reaches the top is fine
    trip.check_run(t_hit - 0.01, Z0, G)
    # touching Z₀ at an interior maximum (a double root) is leaving too
    with pytest.raises(ValueError, match=r"L = 232 m at t = 32 s"):
        ConstantAcceleration(200.0, 2.0, -0.0625).check_run(60.0, 232.0, G)
    ConstantAcceleration(200.0, 2.0, -0.0625).check_run(60.0, 232.0 + 1e-9, G)
    # a profile already outside at t = 0
    with pytest.raises(ValueError, match=r"at t = 0 s"):
        Parked(300.0).check_run(10.0, Z0, G)


def test_check_run_finds_overshoot_between_samples_exactly() -> None:
    # every sample is inside (0, Z₀) but the spline overshoots Z₀ between them
    times = np.arange(6) * 10.0
    lengths = np.array([200.0, 255.0, 261.8, 261.8, 255.0, 200.0])
    profile = Tabulated(times, lengths)
    (_, _), (lmax, _tmax) = profile.extremes(0.0, 50.0)
    assert lmax > Z0 > lengths.max()
    dense = profile.length_m(np.linspace(0.0, 50.0, 500_001))
    assert dense.max() <= lmax and dense.max() == pytest.approx(lmax, abs=1e-9)
    with pytest.raises(ValueError, match=r"L = 261.86 m at t = 1[0-9.]+ s leaves"):
        profile.check_run(50.0, Z0, G)
    profile.check_run(50.0, lmax + 1e-6, G)


def test_check_run_acceleration_below_gravity() -> None:
    with pytest.raises(ValueError, match=r"ConstantAcceleration.acceleration_m_per_s2.*\|a\| <"):
        ConstantAcceleration(100.0, 0.0, -9.81).check_run(1.0, Z0, G)
    ConstantAcceleration(100.0, 0.0, -9.8).check_run(1.0, Z0, G)
    # a trip whose a_max ≥ g is reached
    with pytest.raises(ValueError, match=r"Trip.max_acceleration_m_per_s2.*a = 10"):
        Trip(58.66, 250.0, 8.0, 10.0, 100.0).check_run(80.0, Z0, G)
    # in a journey, the leg is named
    fast = Trip(250.0, 58.66, 8.0, 10.0, 100.0)
    with pytest.raises(ValueError, match=r"Journey.legs\[2\].max_acceleration_m_per_s2"):
        Journey([EXAMPLE, Dwell(5.0), fast]).check_run(120.0, Z0, G)
    # ... and one whose a_max ≥ g is never reached (v_max < a_max²/j_max): accepted
    Trip(58.66, 250.0, 6.0, 10.0, 1.5).check_run(80.0, Z0, G)


def test_check_run_arguments() -> None:
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="duration_s"):
            EXAMPLE.check_run(bad, Z0, G)
        with pytest.raises(ValueError, match="building_height_m"):
            EXAMPLE.check_run(10.0, bad, G)
        with pytest.raises(ValueError, match="gravity_m_per_s2"):
            EXAMPLE.check_run(10.0, Z0, bad)
    with pytest.raises(TypeError, match="duration_s"):
        EXAMPLE.check_run("80", Z0, G)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("factory", "error", "pattern"),
    [
        (lambda: Trip(58.66, 250.0, 0.0, 1.0, 1.5), ValueError, r"max_speed_m_per_s` = 0.0: .*> 0"),
        (lambda: Trip(58.66, 250.0, 6.0, -1.0, 1.5), ValueError, r"max_acceleration_m_per_s2"),
        (lambda: Trip(58.66, 250.0, 6.0, 1.0, 0.0), ValueError, r"max_jerk_m_per_s3"),
        (lambda: Trip(58.66, 250.0, math.nan, 1.0, 1.5), ValueError, r"max_speed.*finite"),
        (lambda: Trip(58.66, math.inf, 6.0, 1.0, 1.5), ValueError, r"end_length_m.*finite"),
        (lambda: Trip(0.0, 250.0, 6.0, 1.0, 1.5), ValueError, r"start_length_m` = 0.0"),
        (lambda: Trip(58.66, 58.66, 6.0, 1.0, 1.5), ValueError, r"end_length_m.*must differ"),
        (lambda: Trip(58.66, 250.0, 6.0, 1.0, 1.5, -1.0), ValueError, r"start_time_s.*≥ 0"),
        (lambda: Trip("58", 250.0, 6.0, 1.0, 1.5), TypeError, r"start_length_m must be a real"),  # type: ignore[arg-type]
        (lambda: Trip(58.66, 250.0, True, 1.0, 1.5), TypeError, r"max_speed_m_per_s"),
        (lambda: ConstantSpeed(math.nan, 1.0), ValueError, r"initial_length_m.*finite"),
        (lambda: ConstantSpeed(10.0, math.inf), ValueError, r"speed_m_per_s.*finite"),
        (lambda: ConstantAcceleration(10.0, 1.0, math.nan), ValueError, r"acceleration_m_per_s2"),
        (lambda: Parked(math.nan), ValueError, r"Parked.length_m.*finite"),
        (lambda: Parked(None), TypeError, r"Parked.length_m"),  # type: ignore[arg-type]
        (lambda: Tabulated([0.0], [1.0]), ValueError, r"times_s.*1 samples.*at least 2"),
        (lambda: Tabulated([0.0, 1.0, 1.0], [1, 2, 3]), ValueError, r"times_s\[2\].*strictly"),
        (lambda: Tabulated([0.0, 2.0, 1.0], [1, 2, 3]), ValueError, r"times_s\[2\]` = 1.0"),
        (lambda: Tabulated([0.0, 1.0], [1.0, math.nan]), ValueError, r"lengths_m\[1\]` = nan"),
        (lambda: Tabulated([0.0, math.nan], [1.0, 2.0]), ValueError, r"times_s\[1\]` = nan"),
        (lambda: Tabulated([0.0, 1.0, 2.0], [1.0, 2.0]), ValueError, r"times_s has 3.*lengths_m"),
        (lambda: Tabulated([[0.0, 1.0]], [[1.0, 2.0]]), ValueError, r"1-dimensional"),
        (lambda: Tabulated(["a", "b"], [1.0, 2.0]), TypeError, r"times_s must be an array"),
    ],
)
def test_bad_input(factory, error, pattern) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error, match=pattern):
        factory()


def test_bad_evaluation_times() -> None:
    with pytest.raises(ValueError, match="finite"):
        EXAMPLE.length_m(math.nan)
    with pytest.raises(ValueError, match="finite"):
        EXAMPLE.speed_m_per_s(np.array([0.0, math.inf]))
    with pytest.raises(TypeError, match="t_s"):
        EXAMPLE.length_m("3")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="t1_s"):
        EXAMPLE.extremes(3.0, 1.0)
    with pytest.raises(ValueError, match="derivative"):
        EXAMPLE.extremes(0.0, 1.0, 4)


def test_profiles_are_frozen() -> None:
    with pytest.raises(AttributeError):
        EXAMPLE.max_speed_m_per_s = 3.0  # type: ignore[misc]
    with pytest.raises(AttributeError):
        Parked(10.0).parked_length_m = 3.0  # type: ignore[misc]


# ---------------------------------------------------------------------------------------------
# Plot and run-file round trip
# ---------------------------------------------------------------------------------------------


def test_plot_returns_a_figure() -> None:
    fig = EXAMPLE.plot(45.0)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert fig.axes[0].get_xlim() == (0.0, 45.0)
    one = Figure()
    ax = one.subplots()
    assert Tabulated([0.0, 5.0, 9.0], [1.0, 3.0, 2.0]).plot(20.0, ax=ax) is one
    assert len(ax.lines) == 1
    with pytest.raises(ValueError, match="t_end_s"):
        EXAMPLE.plot(0.0)


@pytest.mark.parametrize(
    "profile",
    [
        ConstantSpeed(58.66, 2.5),
        ConstantAcceleration(58.66, 2.5, 0.01),
        Parked(120.0),
        EXAMPLE,
        Trip(100.0, 80.0, 2.0, 0.5, 1.0, start_time_s=3.0),
        Journey([EXAMPLE, Dwell(10.0), Trip(250.0, 58.66, 6.0, 1.0, 1.5)], start_time_s=2.0),
        Tabulated([0.0, 1.0, 2.5], [60.0, 61.0, 63.0]),
    ],
)
def test_to_dict_round_trip(profile: TravelProfile) -> None:
    data = profile.to_dict()
    assert data["kind"] == profile.kind
    again = travel_from_dict(data)
    assert again == profile
    assert np.array_equal(again.pieces()[1], profile.pieces()[1])
    if isinstance(profile, ConstantSpeed):
        assert data == {"kind": "constant_speed", "initial_length_m": 58.66, "speed_m_per_s": 2.5}
        assert repr(profile) == "ConstantSpeed(initial_length_m=58.66, speed_m_per_s=2.5)"


def test_from_dict_errors() -> None:
    with pytest.raises(ValueError, match=r"travel.kind` = 'bus'"):
        travel_from_dict({"kind": "bus"})
    with pytest.raises(ValueError, match=r"unknown key\(s\) speed"):
        travel_from_dict({"kind": "parked", "length_m": 3.0, "speed": 1.0})
    with pytest.raises(ValueError, match=r"legs\[0\].kind"):
        travel_from_dict({"kind": "journey", "legs": [{"kind": "parked", "length_m": 3.0}]})
    with pytest.raises(TypeError):
        travel_from_dict([("kind", "parked")])  # type: ignore[arg-type]
