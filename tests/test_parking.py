"""The parking map (docs/model §11), the model tables of run files and ``cablers parking``."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

import cablers
from cablers import config
from cablers.cli import main
from cablers.excitation import Harmonics, KanaiTajimiBuilding, LinearFilter, Recorded
from cablers.travel import Dwell, Journey, Parked, Tabulated, Trip

P = cablers.Params(filter_damping_ratio=0.01)


def test_long_moment_solve_converges_to_the_parking_map() -> None:
    # The car parked at L with EA = 0: the moment equations are linear and their covariance
    # tends to the Lyapunov solution, the error decaying as e^{-2λt} with λ the slowest rate
    # (the paper filter's α ≈ 3.3e-4 1/s at ζ_f = 0.05): 10/λ ≈ 30 000 s of run, ~0.5 s of
    # solve; tight tolerances for the 1e-6 comparison (measured: 1.2e-8).
    length = 150.0
    p = cablers.Params(
        filter_damping_ratio=0.05,
        cable_damping_ratio=0.05,
        rope_axial_stiffness_n=0.0,
        travel=Parked(length),
    )
    park = cablers.parking_map(p, [length])
    raw = cablers._core.rest_systems(p, np.array([length]))
    slowest = -np.linalg.eigvals(raw["drift"][0]).real.max()
    duration = 10.0 / slowest
    mom = cablers.solve_moments(
        p.replace(duration_s=duration),
        t_eval_s=[duration],
        rtol=1e-11,
        atol=1e-16,
        max_steps=10**7,
    )
    keep = [mom.labels.index(label) for label in park.labels]
    cov = mom.cov[-1][np.ix_(keep, keep)]
    ref = park.cov[0]
    scale = np.sqrt(np.outer(np.diag(ref), np.diag(ref)))
    err = np.abs(cov - ref) / scale
    assert err.max() <= 1e-6, (duration, err.max())
    np.testing.assert_allclose(np.diag(cov), np.diag(ref), rtol=1e-6)


def test_parking_map_outputs_and_sign_conventions() -> None:
    lengths = np.linspace(60.0, 250.0, 40)
    park = cablers.parking_map(P, lengths)
    n = P.mode_count
    assert park.labels == (
        "q1",
        "q2",
        "q1_dot",
        "q2_dot",
        "z_d",
        "z_d_dot",
        "v0",
        "v0_dot",
        "X",
    )
    assert "u_M" not in park.labels and park.units[park.labels.index("z_d")] == "m"
    assert park.cov.shape == (40, 9, 9) and park.q_std.shape == (40, n)
    for arr in (park.cov, park.length_m, park.v_bar_M_std_m, park.tmd_stroke_std_m, park.q_std):
        assert not arr.flags.writeable
    np.testing.assert_array_equal(park.cov, np.swapaxes(park.cov, 1, 2))
    again = pickle.loads(pickle.dumps(park))
    assert not again.cov.flags.writeable and again.best_length_m == park.best_length_m
    # The stationary sway is the filter's: Var[v₀] = A₀²/2 (eq. 14).
    assert park.v0_std_m == pytest.approx(0.1 / math.sqrt(2.0), rel=1e-9)
    # v̄_M = Σ U_n(L) q_n (relative to the building), stroke = z_d − v̄_M − W_L v₀ (z_d and v_M
    # absolute), by hand from the covariance and the mode shapes at each length.
    for k in (0, 17, 39):
        m = cablers.modal_matrices(P, float(lengths[k]))
        c_v = np.zeros(9)
        c_v[:n] = m.end_value
        c_s = -c_v.copy()
        c_s[park.labels.index("z_d")] = 1.0
        c_s[park.labels.index("v0")] = -m.bending_at_car
        cov = park.cov[k]
        assert park.v_bar_M_std_m[k] == pytest.approx(math.sqrt(c_v @ cov @ c_v), rel=1e-12)
        assert park.tmd_stroke_std_m[k] == pytest.approx(math.sqrt(c_s @ cov @ c_s), rel=1e-12)
        assert park.z_d_std_m[k] == pytest.approx(math.sqrt(cov[4, 4]), rel=1e-12)
    # Best and worst by σ[v̄_M] (documented), or by another response.
    assert park.worst_length_m == lengths[np.argmax(park.v_bar_M_std_m)]
    assert park.best_length_m == lengths[np.argmin(park.v_bar_M_std_m)]
    assert park.worst("tmd_stroke") == lengths[np.argmax(park.tmd_stroke_std_m)]
    with pytest.raises(ValueError, match="by"):
        park.best("q")  # type: ignore[arg-type]
    # With the TMD tuned (at 161 m) the resonance is suppressed; without it (k_d, c_d ≈ 0) the
    # worst length is near the resonance ω̃₁ = Ω₀ of the parked car.
    loose = P.replace(tmd_stiffness_n_per_m=1.0, tmd_damping_n_s_per_m=1.0)
    untuned = cablers.parking_map(loose, np.linspace(60.0, 250.0, 191))
    assert abs(untuned.worst_length_m - cablers.resonance_length(loose)) < 10.0
    assert untuned.v_bar_M_std_m.max() > 3.0 * park.v_bar_M_std_m.max()
    assert isinstance(park.plot(), Figure)
    text = park.to_csv().splitlines()
    assert text[0] == (
        "length_m,v_bar_M_std_m,z_d_std_m,tmd_stroke_std_m,std_q1,std_q2,std_q1_dot_per_s,"
        "std_q2_dot_per_s,std_z_d_m,std_z_d_dot_m_per_s,std_v0_m,std_v0_dot_m_per_s,std_X_m_per_s2"
    )
    assert len(text) == 1 + 40
    assert float(text[1].split(",")[3]) == park.tmd_stroke_std_m[0]


def test_parking_map_to_xarray() -> None:
    pytest.importorskip("xarray")
    park = cablers.parking_map(P, np.linspace(80.0, 200.0, 5))
    ds = park.to_xarray()
    assert ds["cov"].dims == ("length_m", "state", "state_2")
    assert list(ds["state"].values) == list(park.labels)
    assert ds["tmd_stroke_std_m"].attrs["units"] == "m"
    assert ds.attrs["best_length_m"] == park.best_length_m


def test_parking_map_with_a_general_filter_and_other_formulations() -> None:
    quake = KanaiTajimiBuilding(15.6, 0.6, 1e-3, 0.105, 0.05)
    park = cablers.parking_map(cablers.Params(sway_filter=quake), [100.0, 160.0])
    assert park.labels[-4:] == ("v0", "v0_dot", "x_g", "x_g_dot")
    assert park.v0_std_m == pytest.approx(math.sqrt(quake.stationary_variance_m2), rel=1e-9)
    # At rest the frozen and the consistent projections coincide (the moving terms vanish).
    a = cablers.parking_map(P.replace(formulation="frozen"), [100.0, 160.0])
    b = cablers.parking_map(P, [100.0, 160.0])
    np.testing.assert_allclose(a.cov, b.cov, rtol=1e-12, atol=0)
    c = cablers.parking_map(cablers.Params.paper(filter_damping_ratio=0.01), [100.0])
    assert c.labels[:2] == ("q", "q_dot")


def test_parking_map_bad_input() -> None:
    with pytest.raises(ValueError, match=r"lengths_m.*= 300.*building_height_m"):
        cablers.parking_map(P, [100.0, 300.0])
    with pytest.raises(ValueError, match="lengths_m"):
        cablers.parking_map(P, [])
    with pytest.raises(TypeError, match="lengths_m"):
        cablers.parking_map(P, ["a"])
    with pytest.raises(TypeError, match="Params"):
        cablers.parking_map({}, [100.0])  # type: ignore[arg-type]
    undamped = P.replace(
        cable_damping_ratio=0.0, tmd_damping_n_s_per_m=0.0, tmd_stiffness_n_per_m=0.0
    )
    with pytest.raises(ValueError, match="not asymptotically stable"):
        cablers.parking_map(undamped, [100.0])
    with pytest.raises(ValueError, match="noise_intensity_m2_per_s3"):
        cablers.parking_map(P.replace(noise_intensity_m2_per_s3=1e-9), [100.0])


# ---------------------------------------------------------------------------------------------
# run files
# ---------------------------------------------------------------------------------------------


def _models() -> list[cablers.Params]:
    down = Trip(58.66, 200.0, 4.0, 0.8, 1.0)
    up = Trip(200.0, 58.66, 4.0, 0.8, 1.0)
    f = LinearFilter(
        np.array([[0.0, 1.0, 0.0], [-0.4, -0.06, 1.0], [0.0, 0.0, -0.5]]),
        np.array([0.0, 0.0, 0.3]),
        np.array([1.0, 0.0, 0.0]),
        ("s0", "s1", "s2"),
        ("m", "m/s", "m/s^2"),
    )
    return [
        cablers.Params(travel=Journey([down, Dwell(10.0), up]), duration_s=90.0),
        cablers.Params(travel=Tabulated([0.0, 40.0, 80.0], [60.0, 100.0, 120.0])),
        cablers.Params(sway=Harmonics([0.1, 0.02], [0.105, 0.3], [0.0, 0.5])),
        cablers.Params(sway_filter=KanaiTajimiBuilding(15.6, 0.6, 1e-3, 0.105, 0.05)),
        cablers.Params(sway_filter=f, travel=Parked(150.0), sway=Harmonics([0.1], [0.1])),
    ]


@pytest.mark.parametrize("index", range(5))
def test_run_file_round_trip_with_models(index: int) -> None:
    p = _models()[index]
    text = config.params_toml(p)
    cfg = config.loads(text)
    assert cfg.params == p
    assert cfg.to_toml() == text


def test_run_file_model_errors_name_file_line_and_key(tmp_path: Path) -> None:
    text = (
        '[params]\nduration_s = 60.0\n\n[travel]\nkind = "trip"\nstart_length_m = 58.66\n'
        "end_length_m = 200.0\nmax_speed_m_per_s = -4.0\nmax_acceleration_m_per_s2 = 0.8\n"
        "max_jerk_m_per_s3 = 1.0\n"
    )
    with pytest.raises(config.ConfigError) as info:
        config.loads(text, "trip.toml")
    err = info.value
    assert err.line == 8 and err.key == "travel.max_speed_m_per_s", str(err)
    assert "trip.toml:8" in str(err) and "-4" in str(err)
    # L(t) leaving the building over the run: at the [travel] table, with the time.
    bad = text.replace("end_length_m = 200.0", "end_length_m = 270.0").replace("-4.0", "4.0")
    with pytest.raises(config.ConfigError, match=r"trip\.toml:4: \[travel\].*L = .*at t = "):
        config.loads(bad, "trip.toml")
    with pytest.raises(config.ConfigError, match=r"\[sway\] kind = 'paper' does not fit"):
        config.loads('[sway]\nkind = "paper"\n')
    with pytest.raises(config.ConfigError, match=r"unknown key.*bogus"):
        config.loads('[sway_filter]\nkind = "wind"\nbogus = 1\n')
    with pytest.raises(config.ConfigError, match="is a table of its own"):
        config.loads("[params]\ntravel = 1.0\n")
    with pytest.raises(config.ConfigError, match="must keep its default"):
        config.loads('[params]\nspeed_m_per_s = 1.0\n[travel]\nkind = "parked"\nlength_m = 99.0\n')


def test_recorded_sway_from_a_csv_named_in_the_run_file(tmp_path: Path) -> None:
    t = np.linspace(0.0, 80.0, 161)
    data = "time_s,sway_m\n" + "".join(f"{a},{0.05 * math.sin(0.3 * a)}\n" for a in t)
    (tmp_path / "sway.csv").write_text(data)
    run = tmp_path / "run.toml"
    run.write_text('[sway]\nkind = "recorded"\ncsv = "sway.csv"\n')
    p = config.load(run).params
    assert isinstance(p.sway, Recorded) and p.sway.times_s.size == 161


# ---------------------------------------------------------------------------------------------
# the command
# ---------------------------------------------------------------------------------------------


def test_parking_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "trip.toml"
    run.write_text(
        config.params_toml(
            cablers.Params(travel=Trip(60.0, 220.0, 6.0, 1.0, 1.5), filter_damping_ratio=0.01)
        )
    )
    out = tmp_path / "park"
    assert main(["parking", str(run), "--n", "30", "--out", str(out)]) == 0
    assert (out / "parking.csv").is_file() and (out / "parking.png").is_file()
    lines = (out / "parking.csv").read_text().splitlines()
    assert len(lines) == 31
    # The default range is the travel's: 60 → 220 m.
    assert float(lines[1].split(",")[0]) == pytest.approx(60.0)
    assert float(lines[-1].split(",")[0]) == pytest.approx(220.0)
    printed = capsys.readouterr().out
    assert "best length" in printed and "files in" in printed
    assert main(["parking", "--from", "80", "--to", "70", "--out", str(tmp_path / "x")]) == 2
    assert "from < to" in capsys.readouterr().err
