"""Self-checks of the independent reference (tests/reference/singlemode.py) against docs/model.

Run from outside the repository so that no other conftest is picked up:
``/work/venv/bin/python -m pytest /work/main/tests/test_reference_selfcheck.py -q``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

import reference as ref

# --------------------------------------------------------------------------------------------
# docs/model section 3: reference table (first mode, defaults)
# --------------------------------------------------------------------------------------------

TABLE: dict[float, dict[str, float]] = {
    58.66: {
        "lam": 0.010294671102,
        "omega": 0.7539142323,
        "omega_tilde": 0.7603295426,
        "modal_mass": 2269.025415,
        "modal_stiffness": 1289.683799,
        "K": 22.04209253,
        "kappa": 5.514334258e-3,
        "U_L": 0.5678449680,
        "W_L": 0.8719374654,
        "b0": 0.02726836888,
        "b1": 0.01389825121,
        "b2": -1.191712403,
    },
    161.0: {
        "lam": 0.008915552147,
        "omega": 0.6529165998,
        "omega_tilde": 0.6626775306,
        "modal_mass": 7599.523495,
        "modal_stiffness": 3239.677522,
        "K": 97.58869741,
        "kappa": 6.994909459e-3,
        "U_L": 0.9908484375,
        "W_L": 0.3307799369,
        "b0": 0.05191850789,
        "b1": 0.02646203256,
        "b2": -0.8472008205,
    },
}

INTEGRALS = ("S", "kappa", "Gamma", "W", "H", "I1", "I2")


@pytest.mark.parametrize("L", sorted(TABLE))
def test_section3_reference_table(L: float) -> None:
    c = ref.modal_closed(ref.P(), L)
    for name, expected in TABLE[L].items():
        assert c[name] == pytest.approx(expected, rel=1e-9), name
    assert -c["C"] == pytest.approx(TABLE[L]["kappa"], rel=1e-9)


def _F_vec(p: Any, L: float, lam: np.ndarray) -> np.ndarray:
    T = ref.tension(p)
    m = ref.mass_per_length(p)
    k = float(p.guide_stiffness_n_per_m)
    M = float(p.car_mass_kg)
    return np.asarray((k - (M / m) * T * lam**2) * np.sin(lam * L) + T * lam * np.cos(lam * L))


@pytest.mark.parametrize("n", [1, 2, 3])
def test_one_root_per_bracket_fine_scan(n: int) -> None:
    """docs/model section 3: the bracket ((n-1) pi/L, n pi/L) holds exactly one root."""
    p = ref.P()
    for L in np.linspace(50.0, 262.0, 15):
        lo, hi = (n - 1) * math.pi / L, n * math.pi / L
        lam = np.linspace(lo, hi, 20001)[1:-1]
        f = _F_vec(p, L, lam)
        assert np.all(f != 0.0)
        changes = int(np.count_nonzero(np.sign(f[1:]) != np.sign(f[:-1])))
        assert changes == 1, (n, L, changes)
        root = ref.eigenvalue(p, L, n)
        assert lo < root < hi
        assert abs(ref.frequency_function(p, L, root)) <= 1e-9 * ref.tension(p) * root


@pytest.mark.parametrize("r", [1, 2])
def test_closed_forms_against_quadrature(r: int) -> None:
    """docs/model section 3 closed forms vs quad of the definitions, 20 lengths in [50, 260]."""
    p = ref.P()
    for L in np.linspace(50.0, 260.0, 20):
        c = ref.modal_closed(p, L, r)
        q = ref.modal_quadrature(p, L, r, with_abs=True)
        assert q["lam"] == c["lam"]
        for name in INTEGRALS:
            scale = max(q["abs"][name], abs(c[name]))
            assert abs(c[name] - q[name]) <= 1e-12 * scale, (L, name, c[name], q[name])
            if abs(c[name]) > 0.1 * scale:  # no cancellation: plain relative error too
                assert c[name] == pytest.approx(q[name], rel=1e-12), (L, name)


def test_C_equals_minus_kappa() -> None:
    for formulation in ("paper", "frozen"):
        p = ref.P(formulation=formulation)
        for L in np.linspace(50.0, 260.0, 20):
            for r in (1, 2, 3):
                c = ref.modal_closed(p, L, r)
                assert c["C"] == pytest.approx(-c["kappa"], rel=1e-13, abs=1e-16)
                # C from its definition, with Gamma and U'(L) U(L) computed separately
                assert c["Gamma"] - c["dU_L"] * c["U_L"] == pytest.approx(-c["kappa"], rel=1e-12)


# --------------------------------------------------------------------------------------------
# docs/model section 5.4: TMD tuning recipe and resonance lengths
# --------------------------------------------------------------------------------------------


def _tuning(omega: float, mr: float, UL: float) -> tuple[float, float, float]:
    mu = 0.05
    zeta_d = math.sqrt(3.0 * mu / (8.0 * (1.0 + mu) ** 3))
    assert zeta_d == pytest.approx(0.12727, abs=5e-6)
    md = mu * mr / UL**2
    kd = md * (omega / (1.0 + mu)) ** 2
    cd = 2.0 * md * zeta_d * omega / (1.0 + mu)
    return md, kd, cd


def test_tmd_tuning_recipe_at_161m() -> None:
    c = ref.modal_closed(ref.P(), 161.0)
    md, kd, cd = _tuning(c["omega_tilde"], c["modal_mass"], c["U_L"])
    assert (md, kd, cd) == pytest.approx((387.03, 154.16, 62.17), abs=0.0051)
    md, kd, cd = _tuning(c["omega"], c["modal_mass"], c["U_L"])
    assert (md, kd, cd) == pytest.approx((387.03, 149.65, 61.26), abs=0.0051)
    # printed percentages relative to the defaults (omega_tilde variant)
    md, kd, cd = _tuning(c["omega_tilde"], c["modal_mass"], c["U_L"])
    p = ref.P()
    pct = [
        100.0 * (md / p.tmd_mass_kg - 1.0),
        100.0 * (kd / p.tmd_stiffness_n_per_m - 1.0),
        100.0 * (cd / p.tmd_damping_n_s_per_m - 1.0),
    ]
    assert pct == pytest.approx([1.1, 2.6, 1.9], abs=0.051)


def test_resonance_lengths() -> None:
    p = ref.P()
    Om = ref.omega0(p)
    assert Om == pytest.approx(0.659734, abs=5e-7)
    L_tilde = scipy.optimize.brentq(
        lambda L: ref.modal_closed(p, L)["omega_tilde"] - Om, 100.0, 250.0, xtol=1e-10
    )
    L_plain = scipy.optimize.brentq(
        lambda L: ref.modal_closed(p, L)["omega"] - Om, 100.0, 250.0, xtol=1e-10
    )
    assert L_tilde == pytest.approx(166.87, abs=0.0051)
    assert L_plain == pytest.approx(149.20, abs=0.0051)


def test_consistent_excitation_at_161m() -> None:
    """docs/model section 9.4 (mode 1) / section 5.2."""
    c = ref.modal_closed(ref.P(formulation="frozen"), 161.0)
    assert c["e0"] == pytest.approx(291.44, abs=0.0051)
    assert c["e1"] == pytest.approx(6.3694, abs=0.000051)
    assert c["e2"] == pytest.approx(-2942.09, abs=0.0051)
    assert c["s_qv"] == pytest.approx(c["w"] * c["U_L"] / 161.0, rel=1e-15)
    cp = ref.modal_closed(ref.P(), 161.0)
    assert (cp["e0"], cp["e1"], cp["e2"]) == (cp["b0"], cp["b1"], cp["b2"])
    assert cp["s_qv"] == pytest.approx(cp["w"] * cp["U_L"], rel=1e-15)


# --------------------------------------------------------------------------------------------
# docs/model section 6: filter
# --------------------------------------------------------------------------------------------


def _filter_F(p: Any, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    Om = ref.omega0(p)
    zf = float(p.filter_damping_ratio)
    F = np.array([[0.0, 1.0, 0.0], [-Om * Om, -2.0 * zf * Om, 1.0], [0.0, 0.0, -alpha]])
    g = np.array([0.0, 0.0, alpha * math.sqrt(2.0 * math.pi * p.noise_intensity_m2_per_s3)])
    return F, g


@pytest.mark.parametrize("zeta_f", [0.05, 0.01, 0.005, 0.001])
def test_stationary_variance_lyapunov(zeta_f: float) -> None:
    p = ref.P(filter_damping_ratio=zeta_f)
    alpha = ref.filter_alpha(p)
    assert ref.stationary_v0_variance(p, alpha) == pytest.approx(
        p.sway_amplitude_m**2 / 2, rel=1e-12
    )
    for a in (alpha, 0.1, 1.0, 3.0):
        F, g = _filter_F(p, a)
        Pst = scipy.linalg.solve_continuous_lyapunov(F, -np.outer(g, g))
        assert Pst[0, 0] == pytest.approx(ref.stationary_v0_variance(p, a), rel=1e-9)
    F, g = _filter_F(p, alpha)
    Pst = scipy.linalg.solve_continuous_lyapunov(F, -np.outer(g, g))
    assert Pst[0, 0] == pytest.approx(p.sway_amplitude_m**2 / 2, rel=1e-9)


def test_filter_transition_van_loan() -> None:
    """Discrete noise covariance Q = P - Phi P Phi^T with the stationary P (independent check)."""
    p = ref.P(filter_damping_ratio=0.05, sway_amplitude_m=1.0)
    F, g = ref.filter_matrices(p)
    Pst = scipy.linalg.solve_continuous_lyapunov(F, -np.outer(g, g))
    for dt in (2.5e-3, 0.1, 1.0):
        Phi, Qd = ref.filter_transition(p, dt)
        assert np.allclose(Phi, scipy.linalg.expm(F * dt), rtol=1e-13, atol=1e-15)
        Qs = Pst - Phi @ Pst @ Phi.T
        assert np.allclose(Qd, Qs, rtol=1e-6, atol=1e-9 * np.abs(Qd).max())
        fac = ref._psd_factor(Qd)
        assert np.allclose(fac @ fac.T, Qd, rtol=1e-10, atol=1e-14 * np.abs(Qd).max())
    # alpha = 0 (zeta_f = 0): no noise at all
    p0 = ref.P(filter_damping_ratio=0.0)
    assert ref.filter_alpha(p0) == 0.0
    _, Qd = ref.filter_transition(p0, 2.5e-3)
    assert not np.any(ref._psd_factor(Qd))


# --------------------------------------------------------------------------------------------
# docs/model section 7: monomial expansion, Gaussian closure
# --------------------------------------------------------------------------------------------

SCALES = np.array([0.5, 0.3, 1.0, 0.5, 0.02, 0.1, 0.3, 0.2, 0.05])


def _random_moments(seed: int, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    mean = rng.normal(size=9) * SCALES * scale
    A = rng.normal(size=(9, 9)) * (SCALES * scale)[:, None] * 0.5
    return mean, A @ A.T


@pytest.mark.parametrize("formulation", ["paper", "frozen"])
def test_expected_drift_with_zero_cov_is_drift(formulation: str) -> None:
    p = ref.P(formulation=formulation)
    for seed, t in ((0, 3.0), (1, 40.0), (2, 77.0)):
        mean, _ = _random_moments(seed)
        Ec = ref.expected_drift(p, t, mean, np.zeros((9, 9)))
        c = ref.drift(p, t, mean)
        assert np.allclose(Ec, c, rtol=1e-12, atol=1e-13 * np.abs(c).max())
        # Jacobian at cov = 0 against central differences of the direct drift
        B = ref.expected_jacobian(p, t, mean, np.zeros((9, 9)))
        J = np.empty((9, 9))
        for j in range(9):
            h = 1e-5 * SCALES[j]
            e = np.zeros(9)
            e[j] = h
            J[:, j] = (ref.drift(p, t, mean + e) - ref.drift(p, t, mean - e)) / (2 * h)
        assert np.allclose(B, J, rtol=1e-6, atol=1e-7 * np.abs(B).max(axis=1, keepdims=True))


@pytest.mark.parametrize("formulation", ["paper", "frozen"])
def test_expected_jacobian_is_derivative_of_expected_drift(formulation: str) -> None:
    p = ref.P(formulation=formulation)
    for seed, t in ((3, 5.0), (4, 45.0)):
        mean, cov = _random_moments(seed)
        B = ref.expected_jacobian(p, t, mean, cov)
        J = np.empty((9, 9))
        for j in range(9):
            h = 1e-5 * SCALES[j]
            e = np.zeros(9)
            e[j] = h
            J[:, j] = (
                ref.expected_drift(p, t, mean + e, cov) - ref.expected_drift(p, t, mean - e, cov)
            ) / (2 * h)
        assert np.allclose(B, J, rtol=1e-6, atol=1e-7 * np.abs(B).max(axis=1, keepdims=True))
        # the closure terms are really exercised: B depends on cov
        B0 = ref.expected_jacobian(p, t, mean, np.zeros((9, 9)))
        assert np.abs(B - B0).max() > 1e-6 * np.abs(B).max()


@pytest.mark.parametrize("formulation", ["paper", "frozen"])
def test_expected_drift_against_gaussian_samples(formulation: str) -> None:
    """E[c] by the monomial/Gaussian formulas vs averages over 2e6 Gaussian samples.

    Control variate: c(Y) - A (Y - mean) has the same expectation (A = linear part) and a much
    smaller variance, so the nonlinear closure terms are resolved.  Tolerance: 5 standard
    errors.
    """
    p = ref.P(formulation=formulation)
    t = 40.0
    L = ref.length(p, t)
    A = ref.linear_system_matrix(p, L)
    mean, cov = _random_moments(7, scale=2.0)
    chol = np.linalg.cholesky(cov)
    rng = np.random.default_rng(12345)
    n_total, chunk = 2_000_000, 250_000
    s1 = np.zeros(9)
    s2 = np.zeros(9)
    for _ in range(n_total // chunk):
        Y = mean[:, None] + chol @ rng.standard_normal((9, chunk))
        val = ref.drift(p, t, Y) - A @ (Y - mean[:, None])
        s1 += val.sum(axis=1)
        s2 += (val * val).sum(axis=1)
    avg = s1 / n_total
    se = np.sqrt(np.maximum(s2 / n_total - avg**2, 0.0) / n_total)
    Ec = ref.expected_drift(p, t, mean, cov)
    assert np.all(np.abs(avg - Ec) <= 5.0 * se + 1e-12 * np.abs(Ec).max()), (avg, Ec, se)
    # the test has teeth: the closure correction E[c] - c(mean) is many SE in the EA rows
    corr = Ec - ref.drift(p, t, mean)
    for row in (ref.IQD, ref.IUD):
        assert abs(corr[row]) > 10.0 * se[row]


def test_ea0_moment_equations_are_exact_linear() -> None:
    p = ref.P(rope_axial_stiffness_n=0.0, filter_damping_ratio=0.05)
    b = ref.diffusion(p)
    for seed, t in ((11, 0.0), (12, 33.0), (13, 80.0)):
        mean, cov = _random_moments(seed)
        A = ref.linear_system_matrix(p, ref.length(p, t))
        dm, dc = ref.moment_rhs(p, t, mean, cov)
        assert np.allclose(dm, A @ mean, rtol=1e-12, atol=1e-14)
        assert np.allclose(dc, A @ cov + cov @ A.T + np.outer(b, b), rtol=1e-12, atol=1e-14)
        assert np.allclose(ref.expected_jacobian(p, t, mean, cov), A, rtol=1e-13, atol=0.0)
    # with EA the linear part is the Jacobian at the origin with cov = 0
    p = ref.P()
    A = ref.linear_system_matrix(p, ref.length(p, 10.0))
    B = ref.expected_jacobian(p, 10.0, np.zeros(9), np.zeros((9, 9)))
    assert np.allclose(A, B, rtol=1e-13, atol=0.0)


def test_lyapunov_fixed_point_fixed_length() -> None:
    p = ref.P(rope_axial_stiffness_n=0.0, speed_m_per_s=0.0, filter_damping_ratio=0.05)
    L = p.initial_length_m
    A = ref.linear_system_matrix(p, L)
    b = ref.diffusion(p)
    keep = [i for i in range(9) if i not in (ref.IU, ref.IUD)]  # u_M is undamped: excluded
    assert np.all(A[np.ix_(keep, [ref.IU, ref.IUD])] == 0.0)
    Ak = A[np.ix_(keep, keep)]
    assert np.all(np.linalg.eigvals(Ak).real < 0.0)
    Sk = scipy.linalg.solve_continuous_lyapunov(Ak, -np.outer(b[keep], b[keep]))
    cov = np.zeros((9, 9))
    cov[np.ix_(keep, keep)] = Sk
    _, dc = ref.moment_rhs(p, 20.0, np.zeros(9), cov)
    assert np.abs(dc).max() <= 1e-10 * np.abs(np.outer(b, b)).max()
    assert cov[ref.IV, ref.IV] == pytest.approx(p.sway_amplitude_m**2 / 2, rel=1e-8)


def test_pack_unpack_roundtrip() -> None:
    mean, cov = _random_moments(21)
    y = ref.pack_moments(mean, cov)
    assert y.shape == (54,)
    assert y[9] == cov[0, 0] and y[10] == cov[0, 1] and y[18] == cov[1, 1]
    m2, c2 = ref.unpack_moments(y)
    assert np.array_equal(m2, mean) and np.array_equal(c2, cov)


def test_drift_matches_deterministic_rhs_on_harmonic_sway() -> None:
    for formulation in ("paper", "frozen"):
        p = ref.P(formulation=formulation, filter_damping_ratio=0.0)
        Om = ref.omega0(p)
        A0 = p.sway_amplitude_m
        rng = np.random.default_rng(5)
        for t in (0.0, 12.3, 61.0):
            y = rng.normal(size=6) * SCALES[:6]
            Y = np.concatenate([y, [A0 * math.sin(Om * t), A0 * Om * math.cos(Om * t), 0.0]])
            d = ref.drift(p, t, Y)
            assert np.allclose(d[:6], ref.deterministic_rhs(p, t, y), rtol=1e-14, atol=1e-16)


# --------------------------------------------------------------------------------------------
# docs/model section 4 (and 9.8): deterministic response
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def det_paper() -> Any:
    return ref.solve_deterministic_scipy(ref.P(), dense_output=True)


def _extremes(sol: Any, duration: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, duration, 160_001)
    y = sol.sol(t)
    return y.min(axis=1), y.max(axis=1)


def test_deterministic_paper_ranges(det_paper: Any) -> None:
    assert det_paper.status == 0
    lo, hi = _extremes(det_paper, 80.0)
    assert 0.05 < max(-lo[0], hi[0]) < 0.07  # q within about +-0.06
    assert 0.18 < max(-lo[2], hi[2]) < 0.24  # z_d within about +-0.21 m
    assert lo[4] == pytest.approx(-3.5995e-3, rel=1e-3)  # docs/model §9.8, N = 1
    assert lo[4] == pytest.approx(-3.6e-3, rel=0.03)
    assert hi[4] == pytest.approx(0.4e-3, rel=0.2)


def test_deterministic_paper_without_tmd_barely_responds() -> None:
    p = ref.P(tmd_stiffness_n_per_m=0.0, tmd_damping_n_s_per_m=0.0)
    sol = ref.solve_deterministic_scipy(p, dense_output=True, rtol=1e-10, atol=1e-13)
    lo, hi = _extremes(sol, 80.0)
    assert max(-lo[0], hi[0]) < 1e-3


def test_deterministic_consistent_is_larger() -> None:
    """docs/model §9.8: consistent, N = 1: |q1| ~ 0.47, |z_d| ~ 1.5 m over 0-80 s."""
    p = ref.P(formulation="frozen")
    sol = ref.solve_deterministic_scipy(p, dense_output=True, rtol=1e-10, atol=1e-13)
    lo, hi = _extremes(sol, 80.0)
    assert max(-lo[0], hi[0]) == pytest.approx(0.47, rel=0.1)
    assert max(-lo[2], hi[2]) == pytest.approx(1.5, rel=0.1)


# --------------------------------------------------------------------------------------------
# Sections 7-8: noise-free EL and Monte Carlo against the deterministic model; MC vs EL
# --------------------------------------------------------------------------------------------


def test_noise_free_el_and_mc_equal_deterministic() -> None:
    p = ref.P(filter_damping_ratio=0.0, duration_s=10.0)  # zeta_f = 0 -> alpha = 0, b = 0
    assert ref.filter_alpha(p) == 0.0
    t_eval = np.linspace(0.0, 10.0, 201)
    det = ref.solve_deterministic_scipy(p, t_eval=t_eval)
    _, mean, cov = ref.solve_moments_scipy(p, t_eval=t_eval, rtol=1e-10, atol=1e-14)
    Om = ref.omega0(p)
    scale = np.abs(det.y).max(axis=1)
    assert np.all(np.abs(mean[:, :6] - det.y.T) <= 1e-6 * scale)
    assert np.allclose(mean[:, ref.IV], p.sway_amplitude_m * np.sin(Om * t_eval), atol=1e-9)
    assert not np.any(cov)
    mc_mean, mc_cov = ref.monte_carlo_numpy(p, n_paths=3, seed=1, t_eval=t_eval, step_s=5e-3)
    assert np.all(np.abs(mc_mean[:, :6] - det.y.T) <= 1e-5 * scale)
    assert np.abs(mc_cov).max() <= 1e-25  # identical paths: round-off only


def test_mc_rejects_off_grid_times() -> None:
    with pytest.raises(AssertionError):
        ref.monte_carlo_numpy(ref.P(), 2, 0, [0.0, 0.0123], step_s=5e-3)


@pytest.mark.slow
@pytest.mark.parametrize(("EA1", "A0"), [(0.0, 1.0), (22.889e6, 0.1)])
def test_mc_against_el(EA1: float, A0: float) -> None:
    """Short run (10 s) with zeta_f = 0.05, MC (8000 paths) against EL.

    EA = 0: EL is exact (linear system).  Default EA with the default A0 = 0.1: the
    nonlinearity is weak and EL agrees within the MC error (docs/model section 8).  (With
    A0 = 1 and the default EA, Var[q] of EL is ~15 % below MC at 10 s: a real closure error.)
    """
    p = ref.P(
        rope_axial_stiffness_n=EA1,
        filter_damping_ratio=0.05,
        sway_amplitude_m=A0,
        duration_s=10.0,
    )
    t_eval = np.array([2.5, 5.0, 7.5, 10.0])
    n_paths = 8000
    mc_mean, mc_cov = ref.monte_carlo_numpy(p, n_paths=n_paths, seed=2024, t_eval=t_eval)
    _, el_mean, el_cov = ref.solve_moments_scipy(p, t_eval=t_eval, rtol=1e-9, atol=1e-14)
    for i in (ref.IQ, ref.IZ, ref.IV, ref.IVD, ref.IX):
        var = el_cov[:, i, i]
        se = np.sqrt(var / n_paths)
        assert np.all(np.abs(mc_mean[:, i] - el_mean[:, i]) <= 5.0 * se + 1e-12), i
        # variance: relative SE sqrt(2/n) = 1.6 %; 5 SE
        assert np.all(np.abs(mc_cov[:, i, i] / var - 1.0) <= 5.0 * math.sqrt(2.0 / n_paths)), i
    for k in range(t_eval.size):
        assert np.allclose(el_cov[k], el_cov[k].T)
        assert np.linalg.eigvalsh(el_cov[k]).min() >= -1e-12 * np.abs(el_cov[k]).max()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("zeta_f", "expected"), [(0.001, (1.4, 1.1, 4.7)), (0.05, (44.0, 39.0, 90.0))]
)
def test_fig3_percentage_difference(
    det_paper: Any, zeta_f: float, expected: tuple[float, ...]
) -> None:
    """docs/model section 7: max of 100 |E[x] - x_det| / max_{s<=t} |x_det(s)| over 0-80 s.

    For q the measure is dominated by the first instants (E[v0_ddot](0) = -2 zeta_f Omega0^2 A0
    while the harmonic v0_ddot(0) = 0, and max|q_det| is still ~1e-10 m), so t < 1 s is left
    out; z_d and u_M are not affected.
    """
    t = np.linspace(0.0, 80.0, 8001)
    det = det_paper.sol(t)
    _, mean, _ = ref.solve_moments_scipy(ref.P(filter_damping_ratio=zeta_f), t_eval=t)
    sel = t >= 1.0
    got = []
    for i in (ref.IQ, ref.IZ, ref.IU):
        runmax = np.maximum.accumulate(np.abs(det[i]))
        got.append(float((100.0 * np.abs(mean[sel, i] - det[i, sel]) / runmax[sel]).max()))
    assert got == pytest.approx(list(expected), rel=0.03)


def test_accepts_frozen_dataclass() -> None:
    """Functions take any object with the docs/model section 1 attributes."""
    import dataclasses

    Params = dataclasses.make_dataclass(
        "Params",
        [(k, type(v), dataclasses.field(default=v)) for k, v in ref.DEFAULTS.items()],
        frozen=True,
    )
    pd = Params()
    pn = ref.P()
    assert ref.modal_closed(pd, 161.0) == ref.modal_closed(pn, 161.0)
    y = np.arange(6.0) * 1e-3
    assert np.array_equal(ref.deterministic_rhs(pd, 3.0, y), ref.deterministic_rhs(pn, 3.0, y))
    with pytest.raises(TypeError):
        ref.P(no_such_field=1.0)
