"""Sway models in the solvers (issue 15, docs/model §12): ``Params(sway=..., sway_filter=...)``.

- the paper preset from the scalar fields is bitwise today's moments and Monte Carlo;
- a hand-written ``LinearFilter`` equal to a preset gives the same moments;
- Monte Carlo against the moments for every stochastic preset;
- a record sampled from a harmonic reproduces ``Harmonic`` in ``solve_deterministic``;
- harmonics, labels and units of the filter states, bad input per rule.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import cablers
from cablers.excitation import (
    CloughPenzienBuilding,
    Harmonic,
    Harmonics,
    KanaiTajimiBuilding,
    LinearFilter,
    PaperFilter,
    Recorded,
    StochasticSway,
    WindBuilding,
)

T_SHORT = np.linspace(0.0, 20.0, 41)

#: Every stochastic preset, scaled to the paper's mean square A₀²/2 = 0.005 m² where it has an
#: intensity of its own (so that the responses are comparable).
PRESETS: dict[str, StochasticSway] = {
    "paper": PaperFilter(0.01, 0.9, 0.1, 0.105),
    "kanai_tajimi": KanaiTajimiBuilding(15.6, 0.6, 1e-3, 0.105, 0.05).scaled_to_mean_square(0.005),
    "clough_penzien": CloughPenzienBuilding(
        15.6, 0.6, 1e-3, 1.5, 0.6, 0.105, 0.05
    ).scaled_to_mean_square(0.005),
    "wind": WindBuilding(0.105, 0.05, 0.5, 1e-3).scaled_to_mean_square(0.005),
}


def test_paper_preset_is_bitwise_the_scalar_fields() -> None:
    scalar = cablers.Params.paper(filter_damping_ratio=0.01, duration_s=20.0)
    preset = cablers.Params.paper(sway_filter=PaperFilter.from_params(scalar), duration_s=20.0)
    with pytest.raises(ValueError, match="filter_damping_ratio"):
        preset.replace(filter_damping_ratio=0.01)
    a, b = (cablers.solve_moments(p, t_eval_s=T_SHORT) for p in (scalar, preset))
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.cov, b.cov)
    assert a.labels == b.labels and a.units == b.units
    tm = np.arange(0.0, 20.0 + 1e-9, 0.5)
    c, d = (cablers.monte_carlo(p, 128, 7, t_eval_s=tm) for p in (scalar, preset))
    np.testing.assert_array_equal(c.mean, d.mean)
    np.testing.assert_array_equal(c.cov, d.cov)
    # The default (N = 2, consistent) too.
    e, f = (
        cablers.solve_moments(p, t_eval_s=T_SHORT)
        for p in (
            cablers.Params(duration_s=20.0),
            cablers.Params(sway_filter=PaperFilter.from_params(cablers.Params()), duration_s=20.0),
        )
    )
    np.testing.assert_array_equal(e.cov, f.cov)


@pytest.mark.parametrize("name", list(PRESETS))
def test_hand_written_linear_filter_gives_the_same_moments(name: str) -> None:
    preset = PRESETS[name]
    lf = preset.to_linear_filter()
    copy = LinearFilter(
        np.array(lf.a.tolist()),
        np.array(lf.b.tolist()),
        np.array(lf.c0.tolist()),
        tuple(lf.labels),
        tuple(lf.units),
        np.array(lf.mean0.tolist()),
    )
    a = cablers.solve_moments(cablers.Params(sway_filter=preset, duration_s=20.0), t_eval_s=T_SHORT)
    b = cablers.solve_moments(cablers.Params(sway_filter=copy, duration_s=20.0), t_eval_s=T_SHORT)
    assert a.labels == b.labels
    scale = np.sqrt(np.einsum("kii->ki", a.cov).max(axis=0))
    scale = np.where(scale > 0.0, scale, 1.0)
    np.testing.assert_allclose(a.mean / scale, b.mean / scale, rtol=0, atol=1e-7)
    np.testing.assert_allclose(
        a.cov / np.outer(scale, scale), b.cov / np.outer(scale, scale), rtol=0, atol=1e-7
    )


@pytest.mark.parametrize("name", list(PRESETS))
def test_labels_units_and_stationary_sway(name: str) -> None:
    preset = PRESETS[name]
    lf = preset.to_linear_filter()
    p = cablers.Params(sway_filter=preset, duration_s=20.0)
    mom = cablers.solve_moments(p, t_eval_s=T_SHORT)
    f = lf.dim
    assert mom.labels[-f:] == lf.labels and mom.units[-f:] == lf.units
    assert mom.mean.shape == (T_SHORT.size, 2 * 2 + 4 + f)
    assert mom.mode_count == 2
    # The filter's own block is its exact (linear) covariance: from rest it approaches the
    # stationary one.
    i = mom.labels.index("v0")
    assert 0.0 < mom.cov[-1, i, i] < 1.5 * preset.stationary_variance_m2
    df = mom.to_dataframe()
    assert df.attrs["units"][f"std_{lf.labels[-1]}"] == lf.units[-1]


def _mc_against_moments(name: str, n_paths: int, seed: int, tol_var: float) -> None:
    p = cablers.Params(sway_filter=PRESETS[name], duration_s=60.0)
    times = np.arange(10.0, 60.0 + 1e-9, 10.0)
    el = cablers.solve_moments(p, t_eval_s=times)
    mc = cablers.monte_carlo(p, n_paths=n_paths, seed=seed, t_eval_s=times)
    for label in ("q1", "q2", "z_d", "v0", "v0_dot"):
        i = el.labels.index(label)
        se = mc.mean_stderr[:, i]
        z = np.abs(el.mean[:, i] - mc.mean[:, i]) / np.where(se > 0, se, np.inf)
        assert np.all(z < 3.0), (name, label, z)
        ratio = el.cov[:, i, i] / mc.cov[:, i, i]
        assert np.all(np.abs(ratio - 1.0) < tol_var), (name, label, ratio)


@pytest.mark.parametrize("name", list(PRESETS))
def test_monte_carlo_against_the_moments_small(name: str) -> None:
    # 2000 paths: variance SE ≈ 3.2 %, bound 4 SE.
    _mc_against_moments(name, 2000, 31, 0.13)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PRESETS))
def test_monte_carlo_against_the_moments(name: str) -> None:
    # 20 000 paths (variance SE 1 %): means within 3 SE, variances within 5 %.
    _mc_against_moments(name, 20_000, 32, 0.05)


def test_recorded_harmonic_reproduces_harmonic() -> None:
    # A record sampled from A₀ sin Ω₀t every 0.02 s (≈ 480 samples per period) over the run:
    # the C² spline's error is O(h⁴), far below 1e-6 of the response's peak.
    p = cablers.Params.paper(duration_s=40.0)
    t_rec = np.arange(-1.0, 41.0 + 1e-9, 0.02)
    rec = Recorded(t_rec, 0.1 * np.sin(2.0 * math.pi * 0.105 * t_rec))
    t = np.linspace(0.0, 40.0, 401)
    a = cablers.solve_deterministic(p, t_eval_s=t, rtol=1e-10, atol=1e-12)
    b = cablers.solve_deterministic(p.replace(sway=rec), t_eval_s=t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(b.v0, a.v0, rtol=0, atol=1e-9)
    for i, label in enumerate(a.labels):
        peak = np.abs(a.state[:, i]).max()
        err = np.abs(b.state[:, i] - a.state[:, i]).max()
        assert err <= 1e-6 * peak, (label, err / peak)


def test_harmonic_and_harmonics_models() -> None:
    p = cablers.Params.paper(duration_s=20.0)
    t = np.linspace(0.0, 20.0, 81)
    base = cablers.solve_deterministic(p, t_eval_s=t)
    same = cablers.solve_deterministic(p.replace(sway=Harmonic(0.1, 0.105)), t_eval_s=t)
    np.testing.assert_array_equal(base.state, same.state)
    two = Harmonics([0.1, 0.03], [0.105, 0.31], [0.0, 1.0])
    sol = cablers.solve_deterministic(p.replace(sway=two), t_eval_s=t)
    np.testing.assert_allclose(sol.v0, two.v0(t), rtol=0, atol=1e-15)
    # Linear in the sway at EA = 0: the response to the sum is the sum of the responses.
    lin = p.replace(rope_axial_stiffness_n=0.0)
    parts = [
        cablers.solve_deterministic(lin.replace(sway=h), t_eval_s=t, rtol=1e-11, atol=1e-13)
        for h in (Harmonics([0.1], [0.105], [0.0]), Harmonics([0.03], [0.31], [1.0]))
    ]
    whole = cablers.solve_deterministic(lin.replace(sway=two), t_eval_s=t, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(
        whole.state[:, :4], parts[0].state[:, :4] + parts[1].state[:, :4], rtol=0, atol=1e-8
    )


def test_scalar_sway_fields_rule() -> None:
    # sway alone: A₀, f₀ still set the default paper filter, so they may differ;
    # sway and sway_filter together replace them.
    ok = cablers.Params(sway=Harmonic(0.2, 0.1), sway_amplitude_m=0.15)
    assert ok.stochastic_sway == PaperFilter(0.001, 0.9, 0.15, 0.105)
    with pytest.raises(ValueError, match=r"`sway_amplitude_m` = 0.15: must keep its default"):
        ok.replace(sway_filter=PRESETS["wind"])
    with pytest.raises(ValueError, match=r"`noise_intensity_m2_per_s3` = 2.*sway_filter"):
        cablers.Params(sway_filter=PRESETS["wind"], noise_intensity_m2_per_s3=2.0)


def test_bad_sway_input() -> None:
    # a record that does not cover the run: the field and the interval
    rec = Recorded(np.linspace(0.0, 10.0, 11), np.zeros(11))
    with pytest.raises(ValueError, match=r"sway\.times_s.*cover the run \[0, 80"):
        cablers.Params(sway=rec)
    # filter labels clashing with the cable's
    clash = LinearFilter(
        np.array([[0.0, 1.0, 0.0], [-1.0, -0.1, 1.0], [0.0, 0.0, -1.0]]),
        np.array([0.0, 0.0, 1.0]),
        np.array([1.0, 0.0, 0.0]),
        ("z_d", "b", "c"),
        ("m", "m/s", "m/s^2"),
    )
    with pytest.raises(ValueError, match=r"sway_filter\.labels.*z_d"):
        cablers.Params(sway_filter=clash)


def test_params_with_sway_models_round_trip() -> None:
    p = cablers.Params(sway=Harmonics([0.1, 0.02], [0.105, 0.3]), sway_filter=PRESETS["wind"])
    assert pickle.loads(pickle.dumps(p)) == p
    assert hash(p) == hash(pickle.loads(pickle.dumps(p)))
    assert cablers.Params.from_dict(p.to_dict()) == p
    q = pickle.loads(
        pickle.dumps(cablers.Params(sway=Recorded([0.0, 40.0, 81.0], [0.0, 0.1, 0.0])))
    )
    assert isinstance(q.sway, Recorded) and not q.sway.sway_m.flags.writeable
    lf = pickle.loads(pickle.dumps(PRESETS["kanai_tajimi"])).to_linear_filter()
    assert not lf.a.flags.writeable and not lf.b.flags.writeable
