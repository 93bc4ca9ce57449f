"""Sway models (docs/model §6, §12): deterministic sways, linear filters and their presets."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.figure import Figure
from scipy import integrate, linalg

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
    psd_figure,
    sway_from_dict,
)
from cablers.excitation.stochastic import lyapunov_kron

#: The issue's seismic example: firm ground through a building mode at the paper's 0.105 Hz.
KT = KanaiTajimiBuilding(15.6, 0.6, 0.02, 0.105, 0.02, participation=1.3)
CP = CloughPenzienBuilding(15.6, 0.6, 0.02, 1.5, 0.6, 0.105, 0.02, participation=1.3)
WIND = WindBuilding(0.105, 0.015, 0.4, 0.01)
PAPER = PaperFilter.from_params(cablers.Params.paper())
PRESETS: dict[str, StochasticSway] = {
    "paper ζ=0.001": PAPER,
    "paper ζ=0.05": PaperFilter(0.05, 0.9, 0.1, 0.105),
    "kanai-tajimi": KT,
    "clough-penzien": CP,
    "wind": WIND,
    "kanai-tajimi stiff building": KanaiTajimiBuilding(25.0, 0.3, 0.05, 2.0, 0.05),
}


def integrated_psd(model: StochasticSway) -> float:
    """∫_{−∞}^{∞} S(ω) dω by adaptive quadrature, the half-line split around every pole.

    S is even, so this is 2∫_0^∞. Each complex pole −σ ± iω_d gives a peak of half-width σ at
    ω_d, each real pole −σ a corner at σ; the segments are cut at those scales so that even
    the ζ = 0.001 peak (width 7e-4 rad/s) is resolved.
    """
    eig = np.linalg.eigvals(model.to_linear_filter().a)
    points = {0.0}
    for e in eig:
        sigma, wd = -e.real, abs(e.imag)
        for k in (0.0, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 1000.0):
            points.add(max(wd - k * sigma, 0.0))
            points.add(wd + k * sigma)
    cuts = sorted(points)

    def f(w: float) -> float:
        return float(model.psd(w))

    total = 0.0
    for a, b in itertools.pairwise(cuts):
        if b > a:
            total += integrate.quad(f, a, b, epsabs=0.0, epsrel=1e-11, limit=200)[0]
    total += integrate.quad(f, cuts[-1], np.inf, epsabs=0.0, epsrel=1e-11, limit=200)[0]
    return float(2.0 * total)


# ---------------------------------------------------------------------------------------------
# Spectra against variances and closed forms
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(PRESETS))
def test_integrated_psd_equals_the_lyapunov_variance(name: str) -> None:
    model = PRESETS[name]
    var = model.stationary_variance_m2
    assert integrated_psd(model) == pytest.approx(var, rel=1e-6)
    # the covariance: symmetric, positive definite, solves the Lyapunov equation
    lf = model.to_linear_filter()
    p = model.stationary_covariance()
    assert np.array_equal(p, p.T)
    assert np.linalg.eigvalsh(p).min() > 0.0
    residual = lf.a @ p + p @ lf.a.T + np.outer(lf.b, lf.b)
    assert np.abs(residual).max() <= 1e-12 * np.abs(np.outer(lf.b, lf.b)).max() * lf.dim
    # both solvers agree (SciPy's Bartels–Stewart and the Kronecker fallback)
    kron = lyapunov_kron(lf.a, np.outer(lf.b, lf.b))
    assert kron == pytest.approx(p, rel=1e-8, abs=1e-10 * np.abs(p).max())
    assert var == pytest.approx(float(lf.c0 @ p @ lf.c0), rel=1e-15)


def test_integrated_psd_for_a_hand_written_filter() -> None:
    # a fourth-order filter with two lightly damped modes (relative degree 3)
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-1.0, -0.01, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, -9.0, -0.3],
        ]
    )
    lf = LinearFilter(a, [0.0, 0.0, 0.0, 2.0], [1.0, 0.0, 0.0, 0.0], tuple("abcd"), ["m"] * 4)
    assert integrated_psd(lf) == pytest.approx(lf.stationary_variance_m2, rel=1e-6)


def test_paper_filter_spectrum_and_variance_closed_forms() -> None:
    pf = PAPER
    w0, z, alpha, s0 = pf.omega_rad_per_s, pf.damping_ratio, pf.alpha_per_s, 0.9
    omega = np.concatenate([np.geomspace(1e-6, 100.0, 2001), w0 + np.linspace(-0.01, 0.01, 201)])
    closed = (
        alpha**2
        * s0
        / ((alpha**2 + omega**2) * ((w0**2 - omega**2) ** 2 + (2 * z * w0 * omega) ** 2))
    )
    assert pf.psd(omega) == pytest.approx(closed, rel=1e-9)
    # eq. 14: the stationary mean square is the harmonic's A₀²/2
    assert pf.stationary_variance_m2 == pytest.approx(0.1**2 / 2, rel=1e-12)
    assert pf.stationary_variance_closed_form_m2 == pytest.approx(0.005, rel=1e-12)
    assert pf.stationary_variance_m2 == pytest.approx(
        cablers.stationary_v0_variance(cablers.Params.paper()), rel=1e-12
    )


def test_paper_filter_alpha_is_the_cores() -> None:
    p = cablers.Params.paper()
    assert PAPER.alpha_per_s == cablers.filter_alpha(p)  # bitwise
    assert PAPER.noise_amplitude == cablers.diffusion(p)[-1]  # bitwise
    lf = PAPER.to_linear_filter()
    assert lf.b[-1] == cablers.diffusion(p)[-1]
    assert lf.labels == cablers.STATE_LABELS[-3:] == ("v0", "v0_dot", "X")
    assert lf.units == ("m", "m/s", "m/s^2")
    assert lf.mean0.tolist() == [0.0, 0.1 * p.sway_omega_rad_per_s, 0.0]  # the harmonic's state


@given(
    zeta=st.sampled_from([0.05, 0.01, 0.005, 0.001, 0.3]),
    s0=st.floats(0.05, 50.0),
    a0=st.floats(0.01, 0.5),
    f0=st.floats(0.02, 2.0),
)
def test_paper_filter_alpha_matches_the_core_everywhere(
    zeta: float, s0: float, a0: float, f0: float
) -> None:
    try:
        p = cablers.Params.paper(
            filter_damping_ratio=zeta,
            noise_intensity_m2_per_s3=s0,
            sway_amplitude_m=a0,
            sway_frequency_hz=f0,
        )
        expected = cablers.filter_alpha(p)
    except ValueError:
        with pytest.raises(ValueError, match="noise_intensity_m2_per_s3"):
            PaperFilter(zeta, s0, a0, f0)
        return
    pf = PaperFilter.from_params(p)
    assert pf.alpha_per_s == expected
    assert pf.stationary_variance_m2 == pytest.approx(a0 * a0 / 2, rel=1e-8)


def test_kanai_tajimi_ground_spectrum_is_the_textbook_form() -> None:
    wg, zg, sg = 15.6, 0.6, 0.02
    omega = np.geomspace(1e-3, 1e3, 3001)
    textbook = (
        sg
        * (wg**4 + 4 * zg**2 * wg**2 * omega**2)
        / ((wg**2 - omega**2) ** 2 + 4 * zg**2 * wg**2 * omega**2)
    )
    assert KT.ground_acceleration_psd(omega) == pytest.approx(textbook, rel=1e-10)
    assert KT.ground_acceleration_psd(0.0) == pytest.approx(sg, rel=1e-12)  # S_g at ω = 0
    # Clough–Penzien: the same times the high-pass ω⁴/((ω_f² − ω²)² + 4ζ_f²ω_f²ω²)
    wf, zf = 1.5, 0.6
    high_pass = omega**4 / ((wf**2 - omega**2) ** 2 + 4 * zf**2 * wf**2 * omega**2)
    assert CP.ground_acceleration_psd(omega) == pytest.approx(textbook * high_pass, rel=1e-9)
    # the building: S_v₀ = Γ² S_ag / |ω_b² − ω² + 2iζ_bω_bω|²
    wb, zb = 2 * math.pi * 0.105, 0.02
    mode = 1.3**2 / ((wb**2 - omega**2) ** 2 + (2 * zb * wb * omega) ** 2)
    assert KT.psd(omega) == pytest.approx(textbook * mode, rel=1e-9)
    assert CP.psd(omega) == pytest.approx(textbook * high_pass * mode, rel=1e-8)


def test_wind_spectra_closed_forms() -> None:
    omega = np.geomspace(1e-3, 1e2, 1001)
    ww, sw, wb, zb = 0.4, 0.01, 2 * math.pi * 0.105, 0.015
    force = sw * ww**2 / (ww**2 + omega**2)
    assert WIND.wind_force_psd(omega) == pytest.approx(force, rel=1e-12)
    mode = 1.0 / ((wb**2 - omega**2) ** 2 + (2 * zb * wb * omega) ** 2)
    assert WIND.psd(omega) == pytest.approx(force * mode, rel=1e-9)


def test_psd_shapes() -> None:
    w = np.linspace(0.1, 1.0, 12).reshape(3, 4)
    assert KT.psd(w).shape == (3, 4)
    assert KT.psd([0.5, 0.6]).shape == (2,)
    assert KT.psd(0.5).shape == ()
    assert np.all(KT.psd(-w) == KT.psd(w))  # even
    with pytest.raises(ValueError, match="finite"):
        KT.psd([0.1, math.nan])


# ---------------------------------------------------------------------------------------------
# Relative degree of the presets
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_have_relative_degree_three(name: str) -> None:
    lf = PRESETS[name].to_linear_filter()
    assert lf.c0 @ lf.b == 0.0  # v̇₀ = c₁ᵀx has no noise term
    assert lf.c1 @ lf.b == 0.0  # v̈₀ = c₂ᵀx has no noise term
    assert lf.c2 @ lf.b != 0.0  # the noise first appears in the third derivative
    assert lf.c1.tolist() == [0.0, 1.0] + [0.0] * (lf.dim - 2)  # v̇₀ is the second state
    assert lf.labels[:2] == ("v0", "v0_dot") and lf.units[:2] == ("m", "m/s")


def test_kanai_tajimi_noise_cancels_in_the_ground_acceleration() -> None:
    # a_g = ẍ_g + w: ẍ_g's row of (A, B) has the noise −√(2πS_g), a_g's output has none
    lf = KT.to_linear_filter()
    ag = KT.ground_acceleration_output()
    x_g_ddot_row = lf.a[3]
    assert lf.b[3] == -math.sqrt(2 * math.pi * 0.02)
    assert np.array_equal(ag, x_g_ddot_row)  # a_g = ẍ_g − (−w) = the drift part of ẍ_g
    # Driving the building with the *relative* soil acceleration ẍ_g instead (a_g without + w)
    # puts white noise into ü: v₀ would have relative degree 2 and is rejected.
    a = lf.a.copy()
    b = lf.b.copy()
    b[1] = -1.3 * b[3]  # ü = … − Γ ẍ_g  ⇒  noise −Γ·(−w) in the ü row
    with pytest.raises(ValueError, match=r"c0ᵀAb = .* must be 0 — white noise would reach v̇₀"):
        LinearFilter(a, b, lf.c0, lf.labels, lf.units)


# ---------------------------------------------------------------------------------------------
# Hand-written filters equal the presets
# ---------------------------------------------------------------------------------------------


def test_hand_written_kanai_tajimi_equals_the_preset() -> None:
    wg, zg, sg, wb, zb, gamma = 15.6, 0.6, 0.02, 2 * math.pi * 0.105, 0.02, 1.3
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-wb * wb, -2.0 * zb * wb, gamma * wg * wg, 2.0 * zg * wg * gamma],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, -wg * wg, -2.0 * zg * wg],
        ]
    )
    b = np.array([0.0, 0.0, 0.0, -math.sqrt(2 * math.pi * sg)])
    hand = LinearFilter(
        a, b, [1.0, 0.0, 0.0, 0.0], ("v0", "v0_dot", "x_g", "x_g_dot"), ("m", "m/s", "m", "m/s")
    )
    assert hand == KT.to_linear_filter()
    assert hash(hand) == hash(KT.to_linear_filter())
    omega = np.geomspace(0.01, 100.0, 500)
    assert np.array_equal(hand.psd(omega), KT.psd(omega))
    assert np.array_equal(hand.stationary_covariance(), KT.stationary_covariance())
    assert hand.stationary_variance_m2 == KT.stationary_variance_m2


def test_hand_written_paper_filter_equals_the_preset() -> None:
    p = cablers.Params.paper()
    w, z = p.sway_omega_rad_per_s, p.filter_damping_ratio
    alpha = cablers.filter_alpha(p)
    a = [[0.0, 1.0, 0.0], [-w * w, -2.0 * z * w, 1.0], [0.0, 0.0, -alpha]]
    b = [[0.0], [0.0], [alpha * math.sqrt(2 * math.pi * 0.9)]]  # a column is accepted
    hand = LinearFilter(
        a, b, [1, 0, 0], ["v0", "v0_dot", "X"], ["m", "m/s", "m/s^2"], [0.0, 0.1 * w, 0.0]
    )
    assert hand == PAPER.to_linear_filter()
    assert hand.c2.tolist() == [-w * w, -2.0 * z * w, 1.0]


def test_hand_written_wind_equals_the_preset() -> None:
    wb, zb, ww, sw = 2 * math.pi * 0.105, 0.015, 0.4, 0.01
    a = [[0.0, 1.0, 0.0], [-wb * wb, -2.0 * zb * wb, 1.0], [0.0, 0.0, -ww]]
    hand = LinearFilter(
        a,
        [0.0, 0.0, ww * math.sqrt(2 * math.pi * sw)],
        [1.0, 0.0, 0.0],
        ("v0", "v0_dot", "F_w"),
        ("m", "m/s", "m/s^2"),
    )
    assert hand == WIND.to_linear_filter()


def test_linear_filter_is_its_own_filter_and_scales() -> None:
    lf = KT.to_linear_filter()
    assert lf.to_linear_filter() is lf
    assert not lf.a.flags.writeable and not lf.b.flags.writeable
    scaled = lf.scaled_to_mean_square(0.01)
    assert scaled.stationary_variance_m2 == pytest.approx(0.01, rel=1e-12)
    assert np.array_equal(scaled.a, lf.a)
    assert scaled.psd(0.6) / lf.psd(0.6) == pytest.approx(0.01 / lf.stationary_variance_m2)


# ---------------------------------------------------------------------------------------------
# Scaling to a mean square
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(PRESETS))
def test_scaled_to_mean_square(name: str) -> None:
    model = PRESETS[name]
    scaled = model.scaled_to_mean_square(2.5e-3)
    assert type(scaled) is type(model)
    assert scaled.stationary_variance_m2 == pytest.approx(2.5e-3, rel=1e-10)
    if isinstance(model, PaperFilter):
        # eq. 14 itself: A₀ = √(2·value), S₀ and ζ_f kept, α re-matched
        assert isinstance(scaled, PaperFilter)
        assert scaled.amplitude_m == pytest.approx(math.sqrt(5e-3))
        assert scaled.noise_intensity_m2_per_s3 == model.noise_intensity_m2_per_s3
    else:
        # the intensity is scaled, the spectrum's shape kept
        w = np.geomspace(0.05, 50.0, 50)
        ratio = scaled.psd(w) / model.psd(w)
        assert ratio == pytest.approx(np.full(50, 2.5e-3 / model.stationary_variance_m2))
    with pytest.raises(ValueError, match="value_m2"):
        model.scaled_to_mean_square(0.0)


# ---------------------------------------------------------------------------------------------
# Deterministic sways
# ---------------------------------------------------------------------------------------------


def test_harmonic_and_harmonics() -> None:
    h = Harmonic(0.1, 0.105)
    w = 2 * math.pi * 0.105
    t = np.linspace(0.0, 80.0, 801)
    assert np.array_equal(h.v0(t), 0.1 * np.sin(w * t))
    assert h.v0_dot(2.0) == pytest.approx(0.1 * w * math.cos(2 * w))
    assert h.v0_ddot(t) == pytest.approx(-0.1 * w * w * np.sin(w * t), abs=1e-15)
    assert Harmonic.from_params(cablers.Params.paper()) == Harmonic()
    one = h.to_harmonics()
    assert one.v0(t) == pytest.approx(h.v0(t), abs=1e-16)
    assert one.omegas_rad_per_s.tolist() == [w]
    many = Harmonics([0.1, 0.02], [0.105, 0.3], [0.0, 1.0])
    v = 0.1 * np.sin(w * t) + 0.02 * np.sin(2 * math.pi * 0.3 * t + 1.0)
    assert many.v0(t) == pytest.approx(v, abs=1e-15)
    w2 = 2 * math.pi * 0.3
    assert many.v0_dot(t) == pytest.approx(
        0.1 * w * np.cos(w * t) + 0.02 * w2 * np.cos(w2 * t + 1.0), abs=1e-15
    )
    assert many.v0_ddot(t) == pytest.approx(
        -0.1 * w * w * np.sin(w * t) - 0.02 * w2 * w2 * np.sin(w2 * t + 1.0), abs=1e-15
    )
    assert many.v0(t.reshape(3, 267)).shape == (3, 267)
    assert isinstance(many.v0(1.0), float)
    assert Harmonics([0.1], [0.105]).phases.tolist() == [0.0]
    h.check_run(1e6)
    many.check_run(1e6)
    assert h.breakpoints_s == () == many.breakpoints_s


def test_recorded_reproduces_a_harmonic() -> None:
    h = Harmonic(0.1, 0.105)
    times = np.linspace(0.0, 100.0, 20001)  # 5 ms samples
    rec = Recorded(times, h.v0(times))
    t = np.linspace(0.0, 100.0, 100_003)
    w = h.omega_rad_per_s
    assert np.abs(rec.v0(t) - h.v0(t)).max() <= 1e-6 * 0.1
    assert np.abs(rec.v0_dot(t) - h.v0_dot(t)).max() <= 1e-6 * 0.1 * w
    assert np.abs(rec.v0_ddot(t) - h.v0_ddot(t)).max() <= 1e-6 * 0.1 * w * w
    # v̇₀ and v̈₀ are continuous at the samples
    b, c = rec.pieces()
    hk = np.diff(b)
    left_v = c[:-1, 1] + 2 * c[:-1, 2] * hk[:-1] + 3 * c[:-1, 3] * hk[:-1] ** 2
    left_a = 2 * c[:-1, 2] + 6 * c[:-1, 3] * hk[:-1]
    assert np.abs(left_v - c[1:, 1]).max() < 1e-14
    assert np.abs(left_a - 2 * c[1:, 2]).max() < 1e-13
    assert b.shape == (20001,) and c.shape == (20000, 4)
    assert rec.breakpoints_s[0] == 0.0 and rec.breakpoints_s[-1] == 100.0
    rec.check_run(100.0)
    with pytest.raises(ValueError, match=r"Recorded.times_s.*cover the run \[0, duration_s = 101"):
        rec.check_run(101.0)
    with pytest.raises(ValueError, match=r"t_s` = 100.5.*no extrapolation"):
        rec.v0(100.5)


def test_recorded_from_csv(tmp_path: Path) -> None:
    h = Harmonic(0.1, 0.105)
    times = np.linspace(0.0, 10.0, 101)
    path = tmp_path / "sway.csv"
    lines = ["# measured at the top", "t_s,wind_m_per_s,sway_m"]
    lines += [f"{float(t)!r},3.0,{h.v0(float(t))!r}" for t in times]
    path.write_text("\n".join(lines) + "\n\n", encoding="utf-8")
    by_name = Recorded.from_csv(path, time_column="t_s", sway_column="sway_m")
    assert by_name == Recorded(times, h.v0(times))
    by_index = Recorded.from_csv(str(path), time_column=0, sway_column=2)
    assert by_index == by_name
    bare = tmp_path / "bare.csv"
    bare.write_text("0;1\n1;2\n2;4\n", encoding="utf-8")
    assert Recorded.from_csv(bare, delimiter=";").sway_m.tolist() == [1.0, 2.0, 4.0]


@pytest.mark.parametrize(
    ("content", "kwargs", "pattern"),
    [
        ("t,v\n0,1\n1,x\n", {}, r"bad\.csv:3: the sway field 'x' \(column 1\) is not a number"),
        ("t,v\n0,1\n1\n", {}, r"bad\.csv:3: has 1 field\(s\), no column 1"),
        ("t,v\n0,1\n1,2\n", {"sway_column": "w"}, r"bad\.csv:1: no column 'w'"),
        ("0,1\n1,2\n", {"sway_column": "v"}, r"bad\.csv:1: .*no header"),
        ("t,v\n0,1\n2,2\n1,3\n", {}, r"bad\.csv:4: time 1.0 s does not follow .* \(line 3\)"),
        ("t,v\n0,1\n1,nan\n", {}, r"bad\.csv:3: the sway value nan must be finite"),
        ("# nothing\n\n", {}, r"bad\.csv: no data"),
        ("t,v\n0,1\n", {}, r"bad\.csv: 1 sample\(s\)"),
    ],
)
def test_recorded_from_csv_errors(
    tmp_path: Path, content: str, kwargs: dict[str, object], pattern: str
) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(ValueError, match=pattern):
        Recorded.from_csv(path, **kwargs)  # type: ignore[arg-type]


def test_recorded_from_csv_unreadable(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"missing\.csv"):
        Recorded.from_csv(tmp_path / "missing.csv")
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(ValueError, match=r"binary\.csv: not a UTF-8 text file"):
        Recorded.from_csv(binary)
    with pytest.raises(TypeError, match="time_column"):
        Recorded.from_csv(binary, time_column=1.5)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Bad input, every rule
# ---------------------------------------------------------------------------------------------

A3 = [[0.0, 1.0, 0.0], [-1.0, -0.1, 1.0], [0.0, 0.0, -1.0]]
B3 = [0.0, 0.0, 1.0]
C3 = [1.0, 0.0, 0.0]
L3 = ("v0", "v0_dot", "X")
U3 = ("m", "m/s", "m/s^2")


@pytest.mark.parametrize(
    ("kwargs", "error", "pattern"),
    [
        ({"a": [[0.0, 1.0, 0.0]]}, ValueError, r"LinearFilter.a` with shape \(1, 3\): must be square"),
        ({"a": [0.0, 1.0]}, ValueError, r"LinearFilter.a` with shape \(2,\): must be 2-dim"),
        ({"a": [[0.0, 1.0], [-1.0, -1.0]]}, ValueError, r"LinearFilter.b` with 3 entries.*a is 2 × 2"),
        ({"b": [0.0, 1.0]}, ValueError, r"LinearFilter.b` with 2 entries: must have one per"),
        ({"b": [[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]}, ValueError, r"LinearFilter.b`.*1-dimensional"),
        ({"c0": [1.0, 0.0]}, ValueError, r"LinearFilter.c0` with 2 entries"),
        ({"labels": ("v0", "v0_dot")}, ValueError, r"LinearFilter.labels` with 2 entries"),
        ({"units": ("m",)}, ValueError, r"LinearFilter.units` with 1 entries"),
        ({"initial_mean": [0.0]}, ValueError, r"LinearFilter.initial_mean` with 1 entries"),
        ({"labels": ("v0", "v0", "X")}, ValueError, r"'v0' appears twice"),
        ({"labels": ("v0", "", "X")}, ValueError, r"labels\[1\]` = '': must not be empty"),
        ({"labels": "abc"}, TypeError, r"LinearFilter.labels must be a sequence of str"),
        ({"units": ("m", 1, "m")}, TypeError, r"LinearFilter.units\[1\] must be a str"),
        ({"a": [[0.0, 1.0, 0.0], [-1.0, math.nan, 1.0], [0.0, 0.0, -1.0]]}, ValueError, r"a\[\(1, 1\)\]` = nan"),
        ({"b": [0.0, 0.0, math.inf]}, ValueError, r"LinearFilter.b\[2\]` = inf: must be finite"),
        ({"a": [["x"] * 3] * 3}, TypeError, r"LinearFilter.a must be an array of real numbers"),
        ({"a": [[0.0, 1.0, 0.0], [-1.0, 0.0, 1.0], [0.0, 0.0, -1.0]]}, ValueError, r"eigenvalue 0 \+1i has a non-negative real part"),
        ({"a": [[0.0, 1.0, 0.0], [-1.0, -0.1, 1.0], [0.0, 0.0, 0.5]]}, ValueError, r"eigenvalue 0.5 \+0i"),
        ({"b": [1.0, 0.0, 1.0]}, ValueError, r"c0ᵀb = 1 must be 0 — white noise would reach v₀ directly, so v̇₀ would not exist"),
        ({"b": [0.0, 1.0, 1.0]}, ValueError, r"c0ᵀAb = 1 must be 0 — white noise would reach v̇₀ directly, so v̈₀ \(which drives the cable\) would not exist"),
        ({"c0": [0.0, 0.0, 0.0]}, ValueError, r"LinearFilter.c0`: all zero"),
        ({"b": [0.0, 0.0, 0.0]}, ValueError, r"LinearFilter.b`: all zero"),
    ],
)  # fmt: skip
def test_linear_filter_bad_input(kwargs: dict[str, object], error: type, pattern: str) -> None:
    args: dict[str, object] = {"a": A3, "b": B3, "c0": C3, "labels": L3, "units": U3}
    args.update(kwargs)
    with pytest.raises(error, match=pattern):
        LinearFilter(**args)  # type: ignore[arg-type]


def test_linear_filter_tolerance_of_the_relative_degree_conditions() -> None:
    # a similarity transform leaves c0ᵀb, c0ᵀAb zero up to round-off: accepted
    rng = np.random.default_rng(3)
    t = rng.normal(size=(3, 3)) + 3 * np.eye(3)
    ti = np.linalg.inv(t)
    a, b, c0 = np.array(A3), np.array(B3), np.array(C3)
    lf = LinearFilter(t @ a @ ti, t @ b, ti.T @ c0, ("p", "q", "r"), ("-", "-", "-"))
    ref = LinearFilter(a, b, c0, L3, U3)
    assert lf.stationary_variance_m2 == pytest.approx(ref.stationary_variance_m2, rel=1e-10)
    assert lf.psd(0.7) == pytest.approx(ref.psd(0.7), rel=1e-10)


@pytest.mark.parametrize(
    ("factory", "error", "pattern"),
    [
        (lambda: PaperFilter(0.0), ValueError, r"PaperFilter.damping_ratio` = 0.0: must be > 0"),
        (lambda: PaperFilter(0.001, -1.0), ValueError, r"noise_intensity_m2_per_s3` = -1.0"),
        (lambda: PaperFilter(0.001, 0.9, 0.0), ValueError, r"PaperFilter.amplitude_m` = 0.0"),
        (lambda: PaperFilter(0.001, 0.9, 0.1, math.nan), ValueError, r"frequency_hz` = nan"),
        (lambda: PaperFilter(0.5, 1e-4), ValueError, r"must exceed ζ_f Ω₀³ A₀² / π = 4.57"),
        (lambda: PaperFilter("0.001"), TypeError, r"PaperFilter.damping_ratio must be a real"),  # type: ignore[arg-type]
        (lambda: KanaiTajimiBuilding(0.0, 0.6, 0.1, 0.1, 0.02), ValueError, r"ground_frequency"),
        (lambda: KanaiTajimiBuilding(15.0, 0.0, 0.1, 0.1, 0.02), ValueError, r"ground_damping"),
        (lambda: KanaiTajimiBuilding(15.0, 0.6, 0.0, 0.1, 0.02), ValueError, r"ground_intensity"),
        (lambda: KanaiTajimiBuilding(15.0, 0.6, 0.1, -0.1, 0.02), ValueError, r"building_freq"),
        (lambda: KanaiTajimiBuilding(15.0, 0.6, 0.1, 0.1, 0.0), ValueError, r"building_damping"),
        (lambda: KanaiTajimiBuilding(15.0, 0.6, 0.1, 0.1, 0.02, 0.0), ValueError, r"≠ 0"),
        (lambda: KanaiTajimiBuilding(15.0, 0.6, 0.1, 0.1, True), TypeError, r"building_damping"),
        (lambda: CloughPenzienBuilding(15.0, 0.6, 0.1, 0.0, 0.6, 0.1, 0.02), ValueError, r"highpass_freq"),
        (lambda: CloughPenzienBuilding(15.0, 0.6, 0.1, 1.5, -1.0, 0.1, 0.02), ValueError, r"highpass_damp"),
        (lambda: CloughPenzienBuilding(15.0, 0.6, 0.1, 1.5, 0.6, 0.1, math.inf), ValueError, r"building_damping_ratio` = inf"),
        (lambda: WindBuilding(0.1, 0.02, 0.0, 0.01), ValueError, r"wind_corner_frequency"),
        (lambda: WindBuilding(0.1, 0.02, 0.4, -0.01), ValueError, r"wind_intensity"),
        (lambda: WindBuilding(0.0, 0.02, 0.4, 0.01), ValueError, r"WindBuilding.building_frequency"),
        (lambda: Harmonic(-0.1), ValueError, r"Harmonic.amplitude_m` = -0.1: must be ≥ 0"),
        (lambda: Harmonic(0.1, 0.0), ValueError, r"Harmonic.frequency_hz` = 0.0: must be > 0"),
        (lambda: Harmonic(math.nan), ValueError, r"Harmonic.amplitude_m` = nan"),
        (lambda: Harmonics([0.1, 0.2], [0.1]), ValueError, r"amplitudes_m has 2.*frequencies_hz has 1"),
        (lambda: Harmonics([], []), ValueError, r"at least one term"),
        (lambda: Harmonics([0.1, -0.2], [0.1, 0.2]), ValueError, r"amplitudes_m\[1\]` = -0.2"),
        (lambda: Harmonics([0.1, 0.2], [0.1, 0.0]), ValueError, r"frequencies_hz\[1\]` = 0.0"),
        (lambda: Harmonics([0.1], [0.1], [math.nan]), ValueError, r"phases_rad\[0\]` = nan"),
        (lambda: Recorded([0.0], [0.0]), ValueError, r"Recorded.times_s` with 1 samples"),
        (lambda: Recorded([0.0, 1.0, 0.5], [0.0, 1.0, 2.0]), ValueError, r"times_s\[2\]` = 0.5: .*strictly increasing"),
        (lambda: Recorded([0.0, 1.0], [0.0, math.nan]), ValueError, r"Recorded.sway_m\[1\]` = nan"),
        (lambda: Recorded([0.0, 1.0], [0.0, 1.0, 2.0]), ValueError, r"times_s has 2.*sway_m has 3"),
    ],
)  # fmt: skip
def test_bad_input(factory, error, pattern) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(error, match=pattern):
        factory()


def test_models_are_frozen_and_comparable() -> None:
    with pytest.raises(AttributeError):
        KT.ground_damping_ratio = 0.5  # type: ignore[misc]
    assert KT == KanaiTajimiBuilding(15.6, 0.6, 0.02, 0.105, 0.02, 1.3)
    assert KT != CP  # type: ignore[comparison-overlap]  # two presets are never equal
    assert hash(KT) == hash(KanaiTajimiBuilding(15.6, 0.6, 0.02, 0.105, 0.02, 1.3))
    assert PaperFilter() == PAPER


# ---------------------------------------------------------------------------------------------
# Figures and run files
# ---------------------------------------------------------------------------------------------


def test_psd_figure() -> None:
    fig = psd_figure(KT)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    fig = psd_figure({"KT": KT, "CP": CP, "paper": PAPER})
    assert len(fig.axes[0].lines) == 3
    own = Figure()
    ax = own.subplots()
    assert psd_figure(WIND, np.geomspace(0.01, 10.0, 100), ax=ax) is own
    from cablers import plot

    assert isinstance(plot.psd({"KT": KT}), Figure)
    with pytest.raises(TypeError):
        psd_figure(Harmonic())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="omega_rad_per_s"):
        psd_figure(KT, [0.0, 1.0])


@pytest.mark.parametrize(
    "model",
    [
        Harmonic(0.2, 0.3),
        Harmonics([0.1, 0.2], [0.1, 0.3], [0.0, 1.0]),
        Recorded([0.0, 1.0, 2.0], [0.0, 0.1, 0.0]),
        PAPER,
        KT,
        CP,
        WIND,
        KT.to_linear_filter(),
    ],
)
def test_to_dict_round_trip(model: object) -> None:
    data = model.to_dict()  # type: ignore[attr-defined]
    again = sway_from_dict(data)
    assert again == model


def test_sway_from_dict_errors() -> None:
    with pytest.raises(ValueError, match=r"sway.kind` = 'gust'"):
        sway_from_dict({"kind": "gust"})
    with pytest.raises(ValueError, match=r"unknown key\(s\) zeta"):
        sway_from_dict({"kind": "paper", "zeta": 0.1})


def test_lyapunov_against_scipy_directly() -> None:
    lf = CP.to_linear_filter()
    q = np.outer(lf.b, lf.b)
    ref = linalg.solve_continuous_lyapunov(lf.a, -q)
    assert lf.stationary_covariance() == pytest.approx(0.5 * (ref + ref.T), rel=1e-12, abs=0)
