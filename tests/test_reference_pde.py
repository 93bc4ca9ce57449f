"""Self-checks of the finite-element reference of the moving-boundary PDE (reference.pde).

The reference solves the PDE of docs/model §10.1 (EA = 0) with linear elements in ξ = x/L(t).
These tests check it on its own terms, without the Rust model:

- the ξ-integrals against adaptive quadrature, and the structure of the matrices;
- V = 0: the eigenfrequencies converge as O(h²) from above to a limit that lies below the
  single-mode Galerkin ω̃₁ of the closed forms (docs/model §3) by 1.1e-3, as docs/model §9.8
  states, and below the N-mode Galerkin values, which converge to it from above;
- V = 0, L = 161 m: the harmonic steady state at Ω₀ converges as O(h²), the time integration
  keeps it, and the N-mode frozen-consistent responses converge to it as docs/model §9.8 states;
- the energy identity dE/dt = −½V(T(0) − mV²)v_x(0)² of docs/model §10.1 (free, undamped, no
  TMD, v₀ ≡ 0): the residual falls as h² while E changes by several %, lengthening, shortening
  and accelerating;
- the paper's run: the peaks of docs/model §10.3, and the stored series of tests/data/pde
  reproduced by a coarse mesh pair plus Richardson extrapolation.

Slow tests (``-m slow``) check the mesh convergence of the paper's run itself.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

import reference
from reference import multimode, pde

# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def single_mode_galerkin_omega(length: float) -> float:
    """ω̃₁ = √((k₁ + K₁₁)/m₁) from the closed forms of docs/model §3 (V = a = 0), written here."""
    p = pde.CableParams()
    m, M, md, g, k = (
        p.mass_per_length,
        p.car_mass_kg,
        p.tmd_mass_kg,
        p.gravity_m_per_s2,
        p.guide_stiffness_n_per_m,
    )
    T = (M + md) * g
    L = length

    def F(lam: float) -> float:
        return (k - M / m * T * lam * lam) * math.sin(lam * L) + T * lam * math.cos(lam * L)

    lam = scipy.optimize.brentq(F, 1e-9 * math.pi / L, math.pi / L, xtol=1e-16, rtol=1e-15)
    z = lam * L
    S = L / 2 - math.sin(2 * z) / (4 * lam)
    Gamma = -(lam**2) * S
    Wrr = math.sin(z) ** 2 / 2
    H = -(lam**2) * (
        L**2 / 4 - L * math.sin(2 * z) / (4 * lam) - (math.cos(2 * z) - 1) / (8 * lam**2)
    )
    mr = m * S + M * math.sin(z) ** 2
    kr = mr * lam**2 * T / m
    Krr = m * (g * Wrr + g * (H - L * Gamma))
    return math.sqrt((kr + Krr) / mr)


def n_mode_galerkin_omegas(length: float, n_modes: int) -> np.ndarray:
    """Eigenfrequencies of the N-mode Galerkin model at rest (docs/model §9.4, V = a = 0)."""
    c = multimode.coefficients(reference.P(mode_count=n_modes, speed_m_per_s=0.0), length)
    return np.asarray(np.sqrt(scipy.linalg.eigh(c["Ktot"], np.diag(c["mr"]), eigvals_only=True)))


def n_mode_harmonic_response(length: float, n_modes: int) -> tuple[complex, complex]:
    """(v̄_M, z_d) complex amplitudes of the N-mode frozen-consistent model (docs/model §9.4)
    at fixed L, V = 0, ζ_r = 0, to v₀ = Re(A₀ e^{iΩ₀t})."""
    p = reference.P(
        mode_count=n_modes, formulation="frozen", speed_m_per_s=0.0, cable_damping_ratio=0.0
    )
    c = multimode.coefficients(p, length)
    w, A = reference.omega0(p), p.sway_amplitude_m
    U, kd, cd, md = c["U"], p.tmd_stiffness_n_per_m, p.tmd_damping_n_s_per_m, p.tmd_mass_kg
    e0, e1, e2 = c["e"]
    kc = kd + 1j * w * cd
    Z = np.zeros((n_modes + 1, n_modes + 1), complex)
    Z[:n_modes, :n_modes] = c["Ktot"] - w * w * np.diag(c["mr"]) + kc * np.outer(U, U)
    Z[:n_modes, n_modes] = Z[n_modes, :n_modes] = -kc * U
    Z[n_modes, n_modes] = kc - w * w * md
    F = np.zeros(n_modes + 1, complex)
    F[:n_modes] = A * (e0 + 1j * w * e1 - w * w * e2)
    F[n_modes] = A * kc * c["W_L"]
    Y = np.linalg.solve(Z, F)
    return complex(U @ Y[:n_modes]), complex(Y[n_modes])


def rich_complex(coarse: complex, fine: complex) -> complex:
    return complex(pde.richardson(coarse.real, fine.real), pde.richardson(coarse.imag, fine.imag))


# --------------------------------------------------------------------------------------------
# Matrices
# --------------------------------------------------------------------------------------------


def test_element_integrals_against_quadrature() -> None:
    """Every band of M₀, G₁, K₀, K₁, K₂ and F₁ on a graded mesh against adaptive quadrature."""
    rng = np.random.default_rng(3)
    xi = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, 5)), [1.0]])
    ints = pde.element_integrals(xi)

    def hat(i: int, x: float) -> tuple[float, float]:
        if i > 0 and xi[i - 1] <= x <= xi[i]:
            h = xi[i] - xi[i - 1]
            return (x - xi[i - 1]) / h, 1.0 / h
        if i < xi.size - 1 and xi[i] <= x <= xi[i + 1]:
            h = xi[i + 1] - xi[i]
            return (xi[i + 1] - x) / h, -1.0 / h
        return 0.0, 0.0

    def integral(i: int, j: int, kind: str) -> float:
        def f(x: float) -> float:
            (Ni, dNi), (Nj, dNj) = hat(i, x), hat(j, x)
            return {
                "M0": Nj * Ni,
                "G1": (1 - x) * dNj * Ni,
                "K0": dNj * dNi,
                "K1": (1 - x) * dNj * dNi,
                "K2": (1 - x) ** 2 * dNj * dNi,
            }[kind]

        lo, hi = xi[max(min(i, j) - 1, 0)], xi[min(max(i, j) + 1, xi.size - 1)]
        pts = [x for x in xi if lo < x < hi]
        return float(scipy.integrate.quad(f, lo, hi, points=pts, epsabs=1e-16, epsrel=1e-12)[0])

    for kind in ("M0", "G1", "K0", "K1", "K2"):
        b = ints[kind]
        scale = np.abs(b).max()
        for i in range(xi.size):
            assert b[1, i] == pytest.approx(integral(i, i, kind), abs=1e-13 * scale)
            if i < xi.size - 1:
                assert b[0, i] == pytest.approx(integral(i, i + 1, kind), abs=1e-13 * scale)
                assert b[2, i] == pytest.approx(integral(i + 1, i, kind), abs=1e-13 * scale)
    f1 = [
        scipy.integrate.quad(lambda x, i=i: hat(i, x)[0], 0, 1, points=list(xi[1:-1]))[0]
        for i in range(xi.size)
    ]
    np.testing.assert_allclose(ints["F1"], f1, rtol=1e-13)


def test_matrix_structure() -> None:
    """M(t) symmetric positive definite; K(t) symmetric at V = a = 0; G₁ + G₁ᵀ = M₀ on the cable
    dofs, i.e. the symmetric part of the gyroscopic matrix 2mV·G₁ is (mL)˙·M₀ (mass rate)."""
    fe = pde.CableFE(pde.paper_params(), n_elements=12)
    Mm, Cm, Km = (A.toarray() for A in fe.matrices(10.0))
    np.testing.assert_array_equal(Mm, Mm.T)
    assert np.linalg.eigvalsh(Mm).min() > 0
    n = fe.n_elements
    m, V = fe.p.mass_per_length, fe.p.speed_m_per_s
    gyro = Cm[:n, :n].copy()
    gyro[n - 1, n - 1] -= fe.p.tmd_damping_n_s_per_m
    mass_cable = Mm[:n, :n].copy()
    mass_cable[n - 1, n - 1] -= fe.p.car_mass_kg
    L = fe.travel.length(10.0)
    np.testing.assert_allclose(gyro + gyro.T, 2 * m * V / (m * L) * mass_cable, atol=1e-12 * m * V)
    parked = pde.CableFE(pde.paper_params(), n_elements=12, travel=pde.Travel.parked(161.0))
    Kp = parked.matrices(0.0)[2].toarray()
    np.testing.assert_allclose(Kp, Kp.T, rtol=0, atol=1e-12 * np.abs(Kp).max())
    # the bands and the sparse form are the same operator
    y = np.random.default_rng(0).normal(size=2 * fe.n_dof)
    x, u = y[: fe.n_dof], y[fe.n_dof :]
    acc = np.linalg.solve(Mm, fe.force(10.0) - Cm @ u - Km @ x)
    np.testing.assert_allclose(fe.acceleration(10.0, x, u), acc, rtol=1e-12, atol=1e-12)


def test_params_from_cablers_params() -> None:
    """The defaults here are the package's defaults; fields are read from a cablers.Params."""
    import cablers

    assert pde.CableParams.of(cablers.Params()) == pde.CableParams()
    q = pde.CableParams.of(cablers.Params(speed_m_per_s=-1.0, initial_length_m=200.0))
    assert (q.speed_m_per_s, q.initial_length_m) == (-1.0, 200.0)
    assert pde.CableParams.of(None, car_mass_kg=5000.0).car_mass_kg == 5000.0
    with pytest.raises(TypeError, match="unknown"):
        pde.CableParams.of(None, car_mass=1.0)


# --------------------------------------------------------------------------------------------
# V = 0: frequencies and harmonic response (docs/model §9.8)
# --------------------------------------------------------------------------------------------


def test_galerkin_closed_form_matches_the_table() -> None:
    """The test's own single-mode ω̃₁ reproduces docs/model §3's reference values."""
    assert single_mode_galerkin_omega(58.66) == pytest.approx(0.7603295426, abs=1e-10)
    assert single_mode_galerkin_omega(161.0) == pytest.approx(0.6626775306, abs=1e-10)


@pytest.mark.parametrize("length", [58.66, 161.0, 258.66])
def test_fixed_length_frequencies_converge_below_galerkin(length: float) -> None:
    """ω₁…ω₄ of K x = ω² M x (TMD detached) fall monotonically with refinement at the rate h²;
    the extrapolated ω₁ lies below the single-mode Galerkin ω̃₁, by 1.06e-3 at 161 m (docs/model
    §9.8: 1.1e-3 at N = 1), and the N-mode Galerkin ω₁ converge to it from above (8.4e-7 at N = 4)."""
    meshes = (32, 64, 128, 256)
    om = np.array([pde.CableFE(n_elements=n).eigenfrequencies(length, 4) for n in meshes])
    assert np.all(np.diff(om, axis=0) < 0)  # nested conforming meshes: upper bounds, decreasing
    for j in range(4):
        for i in range(len(meshes) - 2):
            assert pde.observed_order(*om[i : i + 3, j]) == pytest.approx(2.0, abs=0.02)
    w1 = pde.richardson(om[-2, 0], om[-1, 0])
    w1_prev = pde.richardson(om[-3, 0], om[-2, 0])
    assert abs(w1 - w1_prev) < 1e-9 * w1  # the extrapolated value has settled
    gal = single_mode_galerkin_omega(length)
    assert gal > w1
    if length == 161.0:
        assert (gal - w1) / w1 == pytest.approx(1.06e-3, rel=0.03)
    errors = [(n_mode_galerkin_omegas(length, n)[0] - w1) / w1 for n in (1, 2, 4, 8)]
    assert errors[0] == pytest.approx((gal - w1) / w1, rel=1e-9)
    assert all(e > 0 for e in errors)
    assert errors == sorted(errors, reverse=True)
    if length == 161.0:
        assert errors[2] == pytest.approx(8.4e-7, rel=0.05)


def test_harmonic_response_at_161_m() -> None:
    """The steady state at Ω₀ with the TMD (V = 0, L = 161 m, ζ_r = 0): O(h²) convergence of
    |v̄_M| and |z_d|, and the N-mode frozen-consistent amplitudes converge to it with the
    relative errors of docs/model §9.8 (2e-2, 1.5e-4, 2.2e-5, 2.9e-6 at N = 1, 2, 4, 8)."""
    meshes = (16, 32, 64, 128)
    res = [pde.CableFE(n_elements=n).harmonic_response(161.0) for n in meshes]
    for attr in ("vbar_M", "z_d"):
        amps = [abs(getattr(r, attr)) for r in res]
        for i in range(len(meshes) - 2):
            assert pde.observed_order(*amps[i : i + 3]) == pytest.approx(2.0, abs=0.01)
    vb = rich_complex(res[-2].vbar_M, res[-1].vbar_M)
    zd = rich_complex(res[-2].z_d, res[-1].z_d)
    vb_prev = rich_complex(res[-3].vbar_M, res[-2].vbar_M)
    assert abs(vb - vb_prev) < 1e-8 * abs(vb)
    assert abs(vb) == pytest.approx(0.2664986, abs=1e-7)
    assert abs(zd) == pytest.approx(0.9648234, abs=1e-7)
    expected = {1: 2.06e-2, 2: 1.52e-4, 4: 2.22e-5, 8: 2.89e-6}
    for n_modes, err in expected.items():
        vb_n, zd_n = n_mode_harmonic_response(161.0, n_modes)
        assert abs(vb_n - vb) / abs(vb) == pytest.approx(err, rel=0.05)
        assert abs(zd_n - zd) / abs(zd) == pytest.approx(err, rel=0.05)


def test_time_integration_keeps_the_harmonic_steady_state() -> None:
    """V = 0, L = 161 m: started on the frequency-domain steady state, the time-domain solver
    stays on it (same matrices, force and TMD coupling by two routes)."""
    fe = pde.CableFE(n_elements=16, travel=pde.Travel.parked(161.0))
    w = fe.p.omega0
    r = fe.harmonic_response(161.0)
    # v₀ = A₀ sin Ω₀t = Im(A₀ e^{iΩ₀t}): the response is Im(Y e^{iΩ₀t}).
    Y = np.concatenate([r.phi[1:], [r.z_d]])
    y0 = np.concatenate([Y.imag, (1j * w * Y).imag])
    t = np.linspace(0.0, 20.0, 201)
    sol = fe.solve(t, y0=y0, rtol=1e-10, atol=1e-13, with_energy=False)
    exact_vb = np.imag(r.vbar_M * np.exp(1j * w * t))
    exact_zd = np.imag(r.z_d * np.exp(1j * w * t))
    np.testing.assert_allclose(sol.vbar_M, exact_vb, rtol=0, atol=1e-8 * abs(r.vbar_M))
    np.testing.assert_allclose(sol.z_d, exact_zd, rtol=0, atol=1e-8 * abs(r.z_d))


# --------------------------------------------------------------------------------------------
# The energy identity (docs/model §10.1)
# --------------------------------------------------------------------------------------------

ENERGY_CASES = {
    # name: (V(0) [m/s], a [m/s²], L₀ [m], duration [s])
    "lengthening": (2.5, 0.0, 100.0, 20.0),
    "shortening": (-2.5, 0.0, 200.0, 20.0),
    "accelerating": (0.0, 0.5, 100.0, 12.0),
}


def free_run(case: str, n: int) -> pde.PdeSolution:
    V, a, L0, duration = ENERGY_CASES[case]
    p = pde.CableParams(
        speed_m_per_s=V,
        acceleration_m_per_s2=a,
        initial_length_m=L0,
        tmd_stiffness_n_per_m=0.0,
        tmd_damping_n_s_per_m=0.0,
    )
    fe = pde.CableFE(p, n_elements=n, sway=pde.Sway.none())
    lam = reference.eigenvalue(reference.P(initial_length_m=L0), L0, 1)
    y0 = np.zeros(2 * fe.n_dof)
    y0[:n] = 0.1 * np.sin(lam * L0 * fe.nodes[1:])  # the first mode's shape at L₀, at rest
    t = np.linspace(0.0, duration, 241)
    return fe.solve(t, y0=y0, track_flux=True, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("case", list(ENERGY_CASES))
def test_energy_identity(case: str) -> None:
    """E(t) − E(0) − ∫₀ᵗ −½V(T(0) − mV²)v_x(0)² dt, max over the run relative to E(0), falls as h²
    (ratio 4 per halving) while E changes by 3–6 %: down when the cable lengthens, up when it
    shortens. v_x(0) is the consistent flux from the reaction at node 0; the first element's
    slope instead gives only O(h) (ratio 2), which is why it is not used."""
    meshes = (8, 16, 32)
    runs = [free_run(case, n) for n in meshes]
    change = [(r.energy[-1] - r.energy[0]) / r.energy[0] for r in runs]
    res = [np.abs(r.energy - r.energy[0] - r.flux_integral).max() / r.energy[0] for r in runs]
    naive = [
        np.abs(r.energy - r.energy[0] - r.flux_integral_naive).max() / r.energy[0] for r in runs
    ]
    assert 0.03 < abs(change[-1]) < 0.08
    assert np.sign(change[-1]) == (1 if case == "shortening" else -1)
    assert res[-1] < 1e-5  # measured 2.8e-6, 7.1e-6, 1.6e-6 at n = 32
    for coarse, fine in itertools.pairwise(res):
        assert 3.7 < coarse / fine < 4.3
    for coarse, fine in itertools.pairwise(naive):
        assert 1.6 < coarse / fine < 2.1
    assert naive[-1] > 30 * res[-1]


def test_energy_identity_with_jerk() -> None:
    """With a varying a (jerk j: a = j t) the identity of docs/model §10.1 misses a term: ∂T_i/∂t
    gains −ȧ[M + m_d + m(L − x)], so dE/dt = −½V(T(0) − mV²)v_x(0)² − ½ȧ∫[M + m_d + m(L − x)]v_x²dx.
    Without that term the residual is 2 % of E(0) at every mesh; with it, it falls as h²."""
    j, V0, L0 = 0.2, 1.0, 100.0
    travel = pde.Travel(
        lambda t: L0 + V0 * t + j * t**3 / 6, lambda t: V0 + j * t**2 / 2, lambda t: j * t
    )
    p = pde.CableParams(tmd_stiffness_n_per_m=0.0, tmd_damping_n_s_per_m=0.0)
    lam = reference.eigenvalue(reference.P(initial_length_m=L0), L0, 1)
    t = np.linspace(0.0, 10.0, 1001)
    res, res_without = [], []
    for n in (8, 16):
        fe = pde.CableFE(p, n_elements=n, travel=travel, sway=pde.Sway.none())
        y0 = np.zeros(2 * fe.n_dof)
        y0[:n] = 0.1 * np.sin(lam * L0 * fe.nodes[1:])
        sol = scipy.integrate.solve_ivp(
            fe.rhs, (0.0, 10.0), y0, t_eval=t, method="DOP853", rtol=1e-10, atol=1e-13
        )
        h, mid = np.diff(fe.nodes), 0.5 * (fe.nodes[1:] + fe.nodes[:-1])
        E, flux, extra = [], [], []
        for i, ti in enumerate(t):
            x, u = sol.y[: fe.n_dof, i], sol.y[fe.n_dof :, i]
            E.append(fe.energy(ti, x, u)[0])
            acc = fe.acceleration(ti, x, u)
            flux.append(fe.entry_flux(ti, fe.entry_slope(ti, x, u, acc)))
            L = travel.length(ti)
            slope = np.diff(np.concatenate([[0.0], x[:n]])) / h  # φ_ξ; v_x = φ_ξ/L
            weight = p.car_mass_kg + p.tmd_mass_kg + p.mass_per_length * L * (1.0 - mid)
            extra.append(-0.5 * j * np.sum(h * weight * slope**2) / L)  # exact: linear weight
        energy = np.array(E)
        Q = scipy.integrate.cumulative_simpson(np.array(flux), x=t, initial=0.0)
        Qx = scipy.integrate.cumulative_simpson(np.array(extra), x=t, initial=0.0)
        res.append(np.abs(energy - energy[0] - Q - Qx).max() / energy[0])
        res_without.append(np.abs(energy - energy[0] - Q).max() / energy[0])
    assert min(res_without) > 0.015
    assert res[-1] < 3e-5
    assert 3.6 < res[0] / res[1] < 4.4


def test_energy_is_conserved_at_rest_and_decays_with_rayleigh_damping() -> None:
    """V = a = 0, no TMD, v₀ ≡ 0: E is constant (the time integration's error only); with the
    Rayleigh option it decreases monotonically."""
    p = pde.CableParams(tmd_stiffness_n_per_m=0.0, tmd_damping_n_s_per_m=0.0)
    travel = pde.Travel.parked(120.0)
    t = np.linspace(0.0, 15.0, 151)
    for rayleigh in (None, (0.02, 0.002)):
        fe = pde.CableFE(p, n_elements=8, travel=travel, sway=pde.Sway.none(), rayleigh=rayleigh)
        y0 = np.zeros(2 * fe.n_dof)
        y0[: fe.n_elements] = 0.1 * np.sin(0.5 * np.pi * fe.nodes[1:])
        E = fe.solve(t, y0=y0, rtol=1e-11, atol=1e-13).energy
        if rayleigh is None:
            assert np.abs(E - E[0]).max() < 1e-9 * E[0]
        else:
            assert np.all(np.diff(E) < 0) and E[-1] < 0.9 * E[0]


# --------------------------------------------------------------------------------------------
# The paper's run (docs/model §10.3) and the stored reference
# --------------------------------------------------------------------------------------------


def test_paper_run_peaks() -> None:
    """Two coarse meshes plus Richardson give the peaks of docs/model §10.3 (0.3816 m, 1.3959 m;
    the extrapolated values are 0.381584 and 1.395896)."""
    ex = pde.paper_run_extrapolated("down")
    assert ex.peak_vbar_M == pytest.approx(0.3816, abs=5e-5)
    assert ex.peak_z_d == pytest.approx(1.3959, abs=5e-5)
    assert ex.peak_vbar_M == pytest.approx(0.381584, abs=2e-6)
    assert ex.peak_z_d == pytest.approx(1.395896, abs=2e-6)


@pytest.mark.parametrize("direction", ["down", "up"])
def test_stored_reference_reproduced_by_coarse_richardson(direction: str) -> None:
    """The coarse pair of CI_MESHES plus Richardson reproduces the stored series to ≤ 1e-4 of
    the peaks and to the deviation recorded when the data were made (+25 %): a change of the
    solver that moves the results shows up here, and the data must then be regenerated."""
    ref = pde.paper_run_reference(direction)
    assert ref.t.shape == (1601,) and np.allclose(np.diff(ref.t), 0.05)
    assert max(ref.accuracy_vbar_M, ref.accuracy_z_d) < 1e-6
    # the stored peaks come from a 0.01 s grid; the 0.05 s series with a parabola agrees
    assert ref.peak_vbar_M == pytest.approx(pde.peak_of(ref.t, ref.vbar_M).value, rel=1e-5)
    assert ref.peak_z_d == pytest.approx(pde.peak_of(ref.t, ref.z_d).value, rel=1e-5)
    ex = pde.paper_run_extrapolated(direction)
    assert ex.meshes == ref.coarse_meshes
    err_v = np.abs(ex.vbar_M - ref.vbar_M).max() / ref.peak_vbar_M
    err_z = np.abs(ex.z_d - ref.z_d).max() / ref.peak_z_d
    assert err_v <= 1e-4 and err_z <= 1e-4
    assert err_v <= 1.25 * ref.coarse_error_vbar_M + ref.accuracy_vbar_M
    assert err_z <= 1.25 * ref.coarse_error_z_d + ref.accuracy_z_d
    assert abs(ex.peak_vbar_M - ref.peak_vbar_M) <= 1e-4 * ref.peak_vbar_M
    assert abs(ex.peak_z_d - ref.peak_z_d) <= 1e-4 * ref.peak_z_d


def test_paper_run_reference_rejects_unknown_direction() -> None:
    with pytest.raises(ValueError, match="direction"):
        pde.paper_run_reference("sideways")


def test_breakpoints_and_callable_travel() -> None:
    """Restarting at breakpoints, and a travel given as plain callables, change nothing."""
    p = pde.paper_params()
    t = np.linspace(0.0, 30.0, 601)
    base = pde.CableFE(p, n_elements=8).solve(t, rtol=1e-10, atol=1e-12, with_energy=False)
    travel = pde.Travel(lambda s: 58.66 + 2.5 * s, lambda s: 2.5, lambda s: 0.0)
    split = pde.CableFE(p, n_elements=8, travel=travel).solve(
        t, rtol=1e-10, atol=1e-12, breakpoints=(10.0, 20.0), with_energy=False
    )
    scale = np.abs(base.vbar_M).max()
    np.testing.assert_allclose(split.vbar_M, base.vbar_M, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(split.z_d, base.z_d, rtol=0, atol=1e-8 * np.abs(base.z_d).max())


def test_initial_state_building_is_the_modal_models_start() -> None:
    """initial="building" puts the cable on (1 + w x)v₀: v̄_M(0) = 0 and ∂_t v̄_M(0) = 0
    (q = q̇ = 0 of the modal models); "rest" (φ = φ_t = 0) starts with v̄_M moving."""
    fe = pde.CableFE(pde.paper_params(), n_elements=8)
    y = fe.initial_state("building")
    s = fe.scalars(0.0)
    N = fe.n_dof
    assert y[fe.i_car] + (1 - s["W_L"]) * s["v0"] == 0.0
    # ∂_t v̄_M = φ_t(1) + d/dt[(1 − W_L)v₀] = 0
    dW = fe.p.bending_at_car_slope(s["L"])
    rate = y[N + fe.i_car] + (1 - s["W_L"]) * s["v0d"] - s["V"] * dW * s["v0"]
    assert abs(rate) < 1e-15
    assert not np.any(fe.initial_state("rest"))
    with pytest.raises(ValueError, match="initial state"):
        fe.initial_state("moving")  # type: ignore[arg-type]  # a bad name on purpose


# --------------------------------------------------------------------------------------------
# Slow: mesh convergence of the paper's run itself
# --------------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["down", "up"])
def test_paper_run_mesh_convergence(direction: str) -> None:
    """Meshes 16, 32, 64: the max over t of the change of v̄_M and z_d falls by 4 per halving
    (O(h²)); Richardson R(32, 64) is within 2e-5 of the stored series."""
    runs = [
        pde.paper_run(direction, n, with_energy=False, **pde.CI_TOLERANCES) for n in (16, 32, 64)
    ]
    ref = pde.paper_run_reference(direction)
    for attr, peak in (("vbar_M", ref.peak_vbar_M), ("z_d", ref.peak_z_d)):
        d1 = np.abs(getattr(runs[0], attr) - getattr(runs[1], attr)).max()
        d2 = np.abs(getattr(runs[1], attr) - getattr(runs[2], attr)).max()
        assert 3.6 < d1 / d2 < 4.4
        rich = pde.richardson(getattr(runs[1], attr), getattr(runs[2], attr))
        assert np.abs(rich - getattr(ref, attr)).max() < 2e-5 * peak


@pytest.mark.slow
def test_rest_initial_state_changes_the_peaks() -> None:
    """Starting from φ = φ_t = 0 instead gives 0.3782 m and 1.3904 m: the 0.9 % difference is why
    the initial state must match the modal models' (docs/model §10.3's values are "building")."""
    ex = pde.paper_run_extrapolated("down", initial="rest")
    assert ex.peak_vbar_M == pytest.approx(0.37822, abs=5e-5)
    assert ex.peak_z_d == pytest.approx(1.39036, abs=5e-5)


def test_paper_params_rejects_unknown_direction() -> None:
    with pytest.raises(ValueError, match="direction"):
        pde.paper_params("sideways")
    assert dataclasses.replace(pde.paper_params("up")).speed_m_per_s == -2.5
