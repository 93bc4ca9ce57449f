//! The N-mode Galerkin model (MODEL.md §9): mode sets with their full integral matrices, the
//! N-mode equations of motion, their Gaussian linearization and a Monte Carlo integrator.
//!
//! The single-mode model of [`crate::model`] and [`crate::moments`] is the specialised fast path
//! for N = 1 (the solvers dispatch to it); this module is the general one and is tested to agree
//! with it to round-off at N = 1.
//!
//! State, blocked: deterministic [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, u_M, u̇_M] (2N + 4);
//! stochastic adds [v₀, v̇₀, X] (2N + 7).

// Index loops over small matrices read like the equations they implement.
#![allow(clippy::needless_range_loop)]

use crate::error::{CablersError, Result};
use crate::filter;
use crate::modes::{bending_at_car, eigenvalue_near, sinc};
use crate::ode::{self, FailureKind, OdeSystem, Options, Output, Solution};
use crate::params::{Formulation, Params};
use crate::rng::Xoshiro256pp;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rayon::prelude::*;
use std::f64::consts::PI;

/// ∫₀ᴸ cos(cx) dx = L sinc(cL).
fn f_c(c: f64, l: f64) -> f64 {
    l * sinc(c * l)
}
/// ∫₀ᴸ sin(cx) dx = (cL²/2) sinc²(cL/2).
fn f_s(c: f64, l: f64) -> f64 {
    let s = sinc(0.5 * c * l);
    0.5 * c * l * l * s * s
}
/// ∫₀ᴸ x cos(cx) dx = L²[sinc(cL) − sinc²(cL/2)/2].
fn f_xc(c: f64, l: f64) -> f64 {
    let s = sinc(0.5 * c * l);
    l * l * (sinc(c * l) - 0.5 * s * s)
}

/// The modes `p.mode .. p.mode + N − 1` at one length, with every integral of MODEL.md §9.3.
/// Matrices are indexed [r, n]: row r = test function, column n = trial function.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSet {
    /// Cable length L [m].
    pub length_m: f64,
    /// Mode numbers.
    pub modes: Vec<usize>,
    /// λ_n [1/m].
    pub eigenvalues_per_m: DVector<f64>,
    /// U_n(L) [–].
    pub end_values: DVector<f64>,
    /// U_n′(L) [1/m].
    pub end_slopes_per_m: DVector<f64>,
    /// I₁ = ∫U_n dx [m].
    pub i1_m: DVector<f64>,
    /// I₂ = ∫x U_n dx [m²].
    pub i2_m2: DVector<f64>,
    /// S_rn = ∫U_r U_n [m].
    pub s: DMatrix<f64>,
    /// κ_rn = ∫U_r′ U_n′ [1/m].
    pub kappa: DMatrix<f64>,
    /// W_rn = ∫U_n′ U_r [–].
    pub w: DMatrix<f64>,
    /// X_rn = ∫x U_r U_n [m²].
    pub x: DMatrix<f64>,
    /// H_rn = ∫x U_n″ U_r [–].
    pub h: DMatrix<f64>,
    /// Γ_rn = ∫U_n″ U_r [1/m].
    pub gamma: DMatrix<f64>,
    /// J_rn = ∫(L − x) U_n′ U_r′ = W + H − LΓ [–].
    pub j: DMatrix<f64>,
    /// C_rn = Γ_rn − U_n′(L) U_r(L) [1/m] (= −κ_rn).
    pub c: DMatrix<f64>,
    /// Geometric stiffness K_rn = m[g W_rn + (g − a)(H_rn − L Γ_rn)] [N/m].
    pub geometric_stiffness: DMatrix<f64>,
    /// Modal masses m_r = m S_rr + M U_r(L)² [kg].
    pub modal_mass_kg: DVector<f64>,
    /// ω_r = λ_r √(T/m) [rad/s].
    pub omega_rad_per_s: DVector<f64>,
    /// k_r = m_r ω_r² [N/m].
    pub modal_stiffness_n_per_m: DVector<f64>,
    /// ω̃_r = √((k_r + K_rr)/m_r) [rad/s].
    pub omega_tilde_rad_per_s: DVector<f64>,
    /// c̃_r = 2 m_r ζ_r ω̃_r [N s/m].
    pub modal_damping_n_s_per_m: DVector<f64>,
    /// Excitation (e⁰_r, e¹_r, e²_r) of the formulation (§9.4).
    pub excitation: [DVector<f64>; 3],
    /// Strain coefficients s_i of the q_i v₀ term (§9.5).
    pub strain_qv: DVector<f64>,
    /// W_L [–].
    pub bending_at_car: f64,
    /// w = (W_L − 1)/L [1/m].
    pub w_per_m: f64,
}

impl ModeSet {
    /// The N = `p.mode_count` modes at length L [m]; `guesses` are λ_n L to start Newton from.
    pub fn new(p: &Params, length_m: f64, guesses: Option<&[f64]>) -> Result<Self> {
        let n = p.mode_count;
        let l = length_m;
        let modes: Vec<usize> = (p.mode..p.mode + n).collect();
        let mut lam = DVector::zeros(n);
        for (i, &r) in modes.iter().enumerate() {
            lam[i] = eigenvalue_near(p, l, r, guesses.map(|g| g[i]))?;
        }
        let m = p.mass_per_length_kg_per_m();
        let tension = p.bottom_tension_n();
        let g = p.gravity_m_per_s2;
        let a = p.acceleration_m_per_s2;
        let end_values = lam.map(|x| (x * l).sin());
        let end_slopes = lam.map(|x| x * (x * l).cos());
        let i1 = lam.map(|x| (1.0 - (x * l).cos()) / x);
        let i2 = lam.map(|x| (x * l).sin() / (x * x) - l * (x * l).cos() / x);
        let mut s = DMatrix::zeros(n, n);
        let mut kappa = DMatrix::zeros(n, n);
        let mut w = DMatrix::zeros(n, n);
        let mut xm = DMatrix::zeros(n, n);
        for r in 0..n {
            for c in 0..n {
                let (lr, ln) = (lam[r], lam[c]);
                let (d, sum) = (lr - ln, lr + ln);
                s[(r, c)] = 0.5 * (f_c(d, l) - f_c(sum, l));
                kappa[(r, c)] = 0.5 * lr * ln * (f_c(d, l) + f_c(sum, l));
                w[(r, c)] = 0.5 * ln * (f_s(sum, l) + f_s(d, l));
                xm[(r, c)] = 0.5 * (f_xc(d, l) - f_xc(sum, l));
            }
        }
        let col_scale =
            |mat: &DMatrix<f64>| DMatrix::from_fn(n, n, |r, c| -lam[c] * lam[c] * mat[(r, c)]);
        let gamma = col_scale(&s);
        let h = col_scale(&xm);
        let j = &w + &h - &gamma * l;
        let c_mat = DMatrix::from_fn(n, n, |r, c| gamma[(r, c)] - end_slopes[c] * end_values[r]);
        let geometric = (&w * g + (&h - &gamma * l) * (g - a)) * m;
        let modal_mass = DVector::from_fn(n, |r, _| {
            m * s[(r, r)] + p.car_mass_kg * end_values[r].powi(2)
        });
        let omega = lam.map(|x| x * (tension / m).sqrt());
        let modal_stiffness = DVector::from_fn(n, |r, _| modal_mass[r] * omega[r].powi(2));
        let omega_tilde = DVector::from_fn(n, |r, _| {
            ((modal_stiffness[r] + geometric[(r, r)]) / modal_mass[r]).sqrt()
        });
        let damping = DVector::from_fn(n, |r, _| {
            2.0 * modal_mass[r] * p.cable_damping_ratio * omega_tilde[r]
        });
        let bending = bending_at_car(p, l);
        let wl = (bending - 1.0) / l;
        let (excitation, strain_qv) = match p.formulation {
            Formulation::Paper => {
                let b = |f: &dyn Fn(f64, f64) -> f64| {
                    DVector::from_fn(n, |i, _| {
                        let r = modes[i] as f64;
                        let parity = if modes[i].is_multiple_of(2) {
                            1.0
                        } else {
                            -1.0
                        };
                        f(r * PI, parity)
                    })
                };
                (
                    [
                        b(&|rpi, par| 2.0 * g / rpi * wl * (par - 1.0)),
                        b(&|rpi, par| 4.0 * p.speed_m_per_s / rpi * wl * (par - 1.0)),
                        b(&|rpi, par| 2.0 / rpi * (par * bending - 1.0)),
                    ],
                    end_values.map(|u| wl * u),
                )
            }
            Formulation::Consistent => (
                [
                    DVector::from_fn(n, |r, _| {
                        -m * g * wl * i1[r]
                            - tension * wl * end_values[r]
                            - p.tmd_stiffness_n_per_m * bending * end_values[r]
                    }),
                    DVector::from_fn(n, |r, _| {
                        -2.0 * m * p.speed_m_per_s * wl * i1[r]
                            - p.tmd_damping_n_s_per_m * bending * end_values[r]
                    }),
                    DVector::from_fn(n, |r, _| {
                        -m * (i1[r] + wl * i2[r]) - p.car_mass_kg * bending * end_values[r]
                    }),
                ],
                end_values.map(|u| wl * u / l),
            ),
        };
        Ok(ModeSet {
            length_m: l,
            modes,
            eigenvalues_per_m: lam,
            end_values,
            end_slopes_per_m: end_slopes,
            i1_m: i1,
            i2_m2: i2,
            s,
            kappa,
            w,
            x: xm,
            h,
            gamma,
            j,
            c: c_mat,
            geometric_stiffness: geometric,
            modal_mass_kg: modal_mass,
            omega_rad_per_s: omega,
            modal_stiffness_n_per_m: modal_stiffness,
            omega_tilde_rad_per_s: omega_tilde,
            modal_damping_n_s_per_m: damping,
            excitation,
            strain_qv,
            bending_at_car: bending,
            w_per_m: wl,
        })
    }

    /// The Galerkin mass matrix m S + M U Uᵀ [kg] (diagonal for exact roots, §9.2).
    pub fn mass_matrix(&self, p: &Params) -> DMatrix<f64> {
        &self.s * p.mass_per_length_kg_per_m()
            + &self.end_values * self.end_values.transpose() * p.car_mass_kg
    }

    /// The string stiffness matrix T κ + k U Uᵀ [N/m] (diagonal for exact roots, §9.2).
    pub fn string_stiffness_matrix(&self, p: &Params) -> DMatrix<f64> {
        &self.kappa * p.bottom_tension_n()
            + &self.end_values * self.end_values.transpose() * p.guide_stiffness_n_per_m
    }
}

/// What the N-mode equations need at one length, flattened for the hot path.
#[derive(Debug, Clone)]
pub struct MultiCoefficients {
    n: usize,
    length_m: f64,
    /// k_r δ_rn + K_rn, row-major [N/m].
    stiffness: Vec<f64>,
    /// C_rn, row-major [1/m].
    c: Vec<f64>,
    /// κ_rn / L, row-major [1/m²].
    kappa_over_l: Vec<f64>,
    end_values: Vec<f64>,
    strain_qv: Vec<f64>,
    damping: Vec<f64>,
    inv_modal_mass: Vec<f64>,
    excitation: [Vec<f64>; 3],
    w_per_m: f64,
    bending_at_car: f64,
    axial_stiffness_n: f64,
    tmd_stiffness: f64,
    tmd_damping: f64,
    inv_tmd_mass: f64,
    inv_suspended_mass: f64,
    roots: Vec<f64>,
}

impl MultiCoefficients {
    /// The coefficients at length L [m] (Newton started from `guesses` = λL if given).
    pub fn at(p: &Params, length_m: f64, guesses: Option<&[f64]>) -> Result<Self> {
        let ms = ModeSet::new(p, length_m, guesses)?;
        let n = ms.modes.len();
        let flat =
            |m: &DMatrix<f64>| -> Vec<f64> { (0..n * n).map(|k| m[(k / n, k % n)]).collect() };
        let mut stiffness = flat(&ms.geometric_stiffness);
        for r in 0..n {
            stiffness[r * n + r] += ms.modal_stiffness_n_per_m[r];
        }
        Ok(MultiCoefficients {
            n,
            length_m,
            stiffness,
            c: flat(&ms.c),
            kappa_over_l: flat(&(&ms.kappa / length_m)),
            end_values: ms.end_values.iter().copied().collect(),
            strain_qv: ms.strain_qv.iter().copied().collect(),
            damping: ms.modal_damping_n_s_per_m.iter().copied().collect(),
            inv_modal_mass: ms.modal_mass_kg.iter().map(|m| 1.0 / m).collect(),
            excitation: ms.excitation.map(|e| e.iter().copied().collect()),
            w_per_m: ms.w_per_m,
            bending_at_car: ms.bending_at_car,
            axial_stiffness_n: p.axial_stiffness_n(),
            tmd_stiffness: p.tmd_stiffness_n_per_m,
            tmd_damping: p.tmd_damping_n_s_per_m,
            inv_tmd_mass: 1.0 / p.tmd_mass_kg,
            inv_suspended_mass: 1.0 / p.suspended_mass_kg(),
            roots: ms.eigenvalues_per_m.iter().map(|x| x * length_m).collect(),
        })
    }

    /// Number of modes.
    pub fn n_modes(&self) -> usize {
        self.n
    }

    /// The strain e = u_M/L + ½[qᵀ(κ/L)q + 2 v₀ sᵀq + w² v₀²] (§9.5).
    pub fn strain(&self, q: &[f64], u_m: f64, v0: f64) -> f64 {
        let n = self.n;
        let mut quad = 0.0;
        for i in 0..n {
            let mut row = 0.0;
            for j in 0..n {
                row += self.kappa_over_l[i * n + j] * q[j];
            }
            quad += q[i] * row + 2.0 * v0 * self.strain_qv[i] * q[i];
        }
        u_m / self.length_m + 0.5 * (quad + self.w_per_m * self.w_per_m * v0 * v0)
    }

    /// (G z)_r = Σ_n C_rn q_n − w U_r v₀.
    fn projection(&self, q: &[f64], v0: f64, r: usize) -> f64 {
        let n = self.n;
        let mut acc = -self.w_per_m * self.end_values[r] * v0;
        for j in 0..n {
            acc += self.c[r * n + j] * q[j];
        }
        acc
    }

    /// Mechanical derivative (2N + 4) for a state `x` = [q, q̇, z_d, ż_d, u_M, u̇_M], the sway, and
    /// the stretching forces (modal_n: N values, axial_n) (§9.4).
    pub fn mechanical_rhs(
        &self,
        x: &[f64],
        sway: crate::model::Sway,
        modal_n: &[f64],
        axial_n: f64,
        dx: &mut [f64],
    ) {
        let n = self.n;
        let (q, rest) = x.split_at(n);
        let (qd, rest) = rest.split_at(n);
        let (z_d, z_d_dot) = (rest[0], rest[1]);
        let u_m_dot = rest[3];
        let mut v_bar = 0.0;
        let mut v_bar_dot = 0.0;
        for i in 0..n {
            v_bar += self.end_values[i] * q[i];
            v_bar_dot += self.end_values[i] * qd[i];
        }
        let tmd_force =
            self.tmd_stiffness * (z_d - v_bar) + self.tmd_damping * (z_d_dot - v_bar_dot);
        let [e0, e1, e2] = &self.excitation;
        for r in 0..n {
            let mut force = -self.damping[r] * qd[r]
                + self.end_values[r] * tmd_force
                + modal_n[r]
                + e0[r] * sway.v0
                + e1[r] * sway.v0_dot
                + e2[r] * sway.v0_ddot;
            for j in 0..n {
                force -= self.stiffness[r * n + j] * q[j];
            }
            dx[r] = qd[r];
            dx[n + r] = force * self.inv_modal_mass[r];
        }
        dx[2 * n] = z_d_dot;
        dx[2 * n + 1] = (-tmd_force
            + self.tmd_stiffness * self.bending_at_car * sway.v0
            + self.tmd_damping * self.bending_at_car * sway.v0_dot)
            * self.inv_tmd_mass;
        dx[2 * n + 2] = u_m_dot;
        dx[2 * n + 3] = -axial_n * self.inv_suspended_mass;
    }

    /// [`MultiCoefficients::mechanical_rhs`] with the stretching forces of the state itself.
    pub fn mechanical_rhs_nonlinear(&self, x: &[f64], sway: crate::model::Sway, dx: &mut [f64]) {
        let n = self.n;
        let q = &x[..n];
        let axial = self.axial_stiffness_n * self.strain(q, x[2 * n + 2], sway.v0);
        let mut modal = [0.0; MAX_MODES];
        for (r, m) in modal.iter_mut().enumerate().take(n) {
            *m = axial * self.projection(q, sway.v0, r);
        }
        self.mechanical_rhs(x, sway, &modal[..n], axial, dx);
    }
}

/// Largest number of modes the general path supports.
pub const MAX_MODES: usize = 32;

/// Checks `p.mode_count` against [`MAX_MODES`].
pub fn check_mode_count(p: &Params) -> Result<()> {
    if p.mode_count > MAX_MODES {
        return Err(CablersError::invalid(
            "mode_count",
            p.mode_count,
            format!("must be ≤ {MAX_MODES}"),
        ));
    }
    Ok(())
}

/// The last roots λ_n L of an integration, so that the next stage's root searches start close
/// (the N-mode systems' workspace).
#[derive(Debug, Default, Clone)]
pub struct RootHistory(Option<Vec<f64>>);

impl RootHistory {
    fn coefficients(&mut self, p: &Params, l: f64) -> Result<MultiCoefficients> {
        let c = MultiCoefficients::at(p, l, self.0.as_deref())?;
        self.0 = Some(c.roots.clone());
        Ok(c)
    }
}

/// Deterministic N-mode model (harmonic sway), state dimension 2N + 4.
pub struct MultiDeterministic {
    params: Params,
}

impl MultiDeterministic {
    /// The system for validated parameters.
    pub fn new(p: &Params) -> Result<Self> {
        p.validate()?;
        check_mode_count(p)?;
        Ok(MultiDeterministic { params: p.clone() })
    }
}

impl OdeSystem for MultiDeterministic {
    type State = DVector<f64>;
    type Workspace = RootHistory;
    fn workspace(&self) -> RootHistory {
        RootHistory::default()
    }
    fn rhs(&self, roots: &mut RootHistory, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        let p = &self.params;
        match roots.coefficients(p, p.length_m(t)) {
            Ok(c) => c.mechanical_rhs_nonlinear(
                y.as_slice(),
                crate::deterministic::harmonic_sway(p, t),
                dy.as_mut_slice(),
            ),
            Err(_) => dy.fill(f64::NAN),
        }
    }
}

/// Solves the N-mode deterministic model from rest on [0, duration_s].
pub fn solve_deterministic(
    p: &Params,
    output: Output,
    options: &Options,
) -> Result<Solution<DVector<f64>>> {
    let system = MultiDeterministic::new(p)?;
    let dim = 2 * p.mode_count + 4;
    ode::integrate(
        &system,
        0.0,
        DVector::zeros(dim),
        p.duration_s,
        output,
        options,
    )
}

/// The stochastic N-mode model (state 2N + 7) and its Gaussian linearization (§9.6).
pub struct MultiStochastic {
    params: Params,
    omega0: f64,
    alpha: f64,
    noise: f64,
}

impl MultiStochastic {
    /// The model for parameters that pass the stochastic validation.
    pub fn new(p: &Params) -> Result<Self> {
        check_mode_count(p)?;
        let alpha = filter::alpha(p)?;
        Ok(MultiStochastic {
            params: p.clone(),
            omega0: p.sway_omega_rad_per_s(),
            alpha,
            noise: filter::noise_amplitude(p, alpha),
        })
    }

    /// State dimension 2N + 7.
    pub fn dim(&self) -> usize {
        2 * self.params.mode_count + 7
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// μ(0): the harmonic sway's initial state (v̇₀ = A₀Ω₀), everything else 0.
    pub fn initial_mean(&self) -> DVector<f64> {
        let mut m = DVector::zeros(self.dim());
        m[self.dim() - 2] = self.params.sway_amplitude_m * self.omega0;
        m
    }

    /// The diffusion vector b.
    pub fn diffusion(&self) -> DVector<f64> {
        let mut b = DVector::zeros(self.dim());
        b[self.dim() - 1] = self.noise;
        b
    }

    /// c(Y) with the stretching forces supplied.
    fn drift_with(
        &self,
        c: &MultiCoefficients,
        y: &[f64],
        modal: &[f64],
        axial: f64,
        out: &mut [f64],
    ) {
        let n = c.n;
        let (v0, v0_dot, x) = (y[2 * n + 4], y[2 * n + 5], y[2 * n + 6]);
        let zeta = self.params.filter_damping_ratio;
        let w = self.omega0;
        let v0_ddot = x - 2.0 * zeta * w * v0_dot - w * w * v0;
        let sway = crate::model::Sway {
            v0,
            v0_dot,
            v0_ddot,
        };
        c.mechanical_rhs(&y[..2 * n + 4], sway, modal, axial, &mut out[..2 * n + 4]);
        out[2 * n + 4] = v0_dot;
        out[2 * n + 5] = v0_ddot;
        out[2 * n + 6] = -self.alpha * x;
    }

    /// The nonlinear drift c(Y, t).
    pub fn drift(&self, t: f64, y: &DVector<f64>) -> Result<DVector<f64>> {
        let c = MultiCoefficients::at(&self.params, self.params.length_m(t), None)?;
        let n = c.n;
        let q = &y.as_slice()[..n];
        let v0 = y[2 * n + 4];
        let axial = c.axial_stiffness_n * c.strain(q, y[2 * n + 2], v0);
        let modal: Vec<f64> = (0..n).map(|r| axial * c.projection(q, v0, r)).collect();
        let mut out = DVector::zeros(self.dim());
        self.drift_with(&c, y.as_slice(), &modal, axial, out.as_mut_slice());
        Ok(out)
    }

    /// E[c] and B = E[∂c/∂Y] for Y ~ N(μ, Σ) at time t (§9.6).
    pub fn linearize(
        &self,
        t: f64,
        mean: &DVector<f64>,
        cov: &DMatrix<f64>,
    ) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let c = MultiCoefficients::at(&self.params, self.params.length_m(t), None)?;
        Ok(self.linearize_with(&c, mean, cov))
    }

    fn linearize_with(
        &self,
        c: &MultiCoefficients,
        mean: &DVector<f64>,
        cov: &DMatrix<f64>,
    ) -> (DVector<f64>, DMatrix<f64>) {
        let n = c.n;
        let dim = self.dim();
        let nz = n + 1;
        let u_idx = 2 * n + 2;
        // z = [q₁..q_N, v₀] and its indices in Y.
        let z_idx: Vec<usize> = (0..n).chain(std::iter::once(2 * n + 4)).collect();
        let l = c.length_m;
        let ea = c.axial_stiffness_n;
        let sz = DMatrix::from_fn(nz, nz, |i, j| match (i < n, j < n) {
            (true, true) => c.kappa_over_l[i * n + j],
            (true, false) => c.strain_qv[i],
            (false, true) => c.strain_qv[j],
            (false, false) => c.w_per_m * c.w_per_m,
        });
        let g = DMatrix::from_fn(n, nz, |r, j| {
            if j < n {
                c.c[r * n + j]
            } else {
                -c.w_per_m * c.end_values[r]
            }
        });
        let mz = DVector::from_fn(nz, |i, _| mean[z_idx[i]]);
        let szz = DMatrix::from_fn(nz, nz, |i, j| cov[(z_idx[i], z_idx[j])]);
        let szu = DVector::from_fn(nz, |i, _| cov[(z_idx[i], u_idx)]);
        let s_mz = &sz * &mz;
        let e_strain = mean[u_idx] / l + 0.5 * (mz.dot(&s_mz) + (&sz * &szz).trace());
        let g_mz = &g * &mz;
        let g_szz_s = &g * &szz * &sz;
        let e_modal = &g_mz * e_strain + &g * &szu / l + &g_szz_s * &mz;
        let modal: Vec<f64> = e_modal.iter().map(|v| ea * v).collect();
        let mut expected = DVector::zeros(dim);
        self.drift_with(
            c,
            mean.as_slice(),
            &modal,
            ea * e_strain,
            expected.as_mut_slice(),
        );
        // B = A + the gradients of the expected stretching forces.
        let mut b = DMatrix::zeros(dim, dim);
        let zeros = vec![0.0; n];
        let mut unit = vec![0.0; dim];
        let mut column = vec![0.0; dim];
        for j in 0..dim {
            unit.fill(0.0);
            unit[j] = 1.0;
            self.drift_with(c, &unit, &zeros, 0.0, &mut column);
            for i in 0..dim {
                b[(i, j)] = column[i];
            }
        }
        let d_modal_dz = &g_mz * s_mz.transpose() + &g_szz_s + &g * e_strain;
        for r in 0..n {
            let row = n + r;
            let scale = ea * c.inv_modal_mass[r];
            for (k, &zi) in z_idx.iter().enumerate() {
                b[(row, zi)] += scale * d_modal_dz[(r, k)];
            }
            b[(row, u_idx)] += scale * g_mz[r] / l;
        }
        let axial_row = 2 * n + 3;
        for (k, &zi) in z_idx.iter().enumerate() {
            b[(axial_row, zi)] -= ea * s_mz[k] * c.inv_suspended_mass;
        }
        b[(axial_row, u_idx)] -= ea / l * c.inv_suspended_mass;
        (expected, b)
    }
}

/// Packs (μ, Σ) (upper triangle row by row) into one vector.
pub fn pack(mean: &DVector<f64>, cov: &DMatrix<f64>) -> DVector<f64> {
    let d = mean.len();
    let mut y = Vec::with_capacity(d + d * (d + 1) / 2);
    y.extend(mean.iter());
    for i in 0..d {
        for j in i..d {
            y.push(cov[(i, j)]);
        }
    }
    DVector::from_vec(y)
}

/// Unpacks [`pack`] for dimension d.
pub fn unpack(y: &DVector<f64>, d: usize) -> (DVector<f64>, DMatrix<f64>) {
    let mean = DVector::from_fn(d, |i, _| y[i]);
    let mut cov = DMatrix::zeros(d, d);
    let mut k = d;
    for i in 0..d {
        for j in i..d {
            cov[(i, j)] = y[k];
            cov[(j, i)] = y[k];
            k += 1;
        }
    }
    (mean, cov)
}

/// The N-mode moment equations as an ODE on the packed state.
pub struct MultiMomentSystem {
    model: MultiStochastic,
    noise_outer: DMatrix<f64>,
    variance_floor: f64,
}

impl MultiMomentSystem {
    /// The moment ODE; `variance_floor` is the absolute tolerance of the covariances.
    pub fn new(model: MultiStochastic, variance_floor: f64) -> Self {
        let b = model.diffusion();
        MultiMomentSystem {
            noise_outer: &b * b.transpose(),
            model,
            variance_floor,
        }
    }

    /// The model.
    pub fn model(&self) -> &MultiStochastic {
        &self.model
    }
}

impl OdeSystem for MultiMomentSystem {
    type State = DVector<f64>;
    type Workspace = RootHistory;
    fn workspace(&self) -> RootHistory {
        RootHistory::default()
    }
    fn rhs(&self, roots: &mut RootHistory, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        let p = &self.model.params;
        let Ok(c) = roots.coefficients(p, p.length_m(t)) else {
            dy.fill(f64::NAN);
            return;
        };
        let d = self.model.dim();
        let (mean, cov) = unpack(y, d);
        let (e, b) = self.model.linearize_with(&c, &mean, &cov);
        let bs = &b * &cov;
        for i in 0..d {
            dy[i] = e[i];
        }
        let mut k = d;
        for i in 0..d {
            for j in i..d {
                dy[k] = bs[(i, j)] + bs[(j, i)] + self.noise_outer[(i, j)];
                k += 1;
            }
        }
    }

    fn check(&self, _t: f64, y: &DVector<f64>) -> Result<(), FailureKind> {
        let (_, cov) = unpack(y, self.model.dim());
        crate::moments::psd_check_dyn(&cov, self.variance_floor, crate::moments::PSD_TOLERANCE)
    }
}

/// Solves the N-mode moment equations from (mean0, cov0) (default §9.6's initial state).
pub fn solve_moments(
    p: &Params,
    mean0: Option<DVector<f64>>,
    cov0: Option<DMatrix<f64>>,
    output: Output,
    options: &Options,
) -> Result<Solution<DVector<f64>>> {
    let model = MultiStochastic::new(p)?;
    let d = model.dim();
    let mean0 = mean0.unwrap_or_else(|| model.initial_mean());
    let cov0 = cov0.unwrap_or_else(|| DMatrix::zeros(d, d));
    if mean0.len() != d || cov0.shape() != (d, d) {
        return Err(CablersError::invalid(
            "mean0",
            format!("shapes {} and {:?}", mean0.len(), cov0.shape()),
            format!(
                "must be ({d},) and ({d}, {d}) for mode_count = {}",
                p.mode_count
            ),
        ));
    }
    let floor = match &options.atol {
        ode::Atol::Scalar(a) => *a,
        ode::Atol::PerComponent(v) => v[d..].iter().copied().fold(0.0, f64::max),
    };
    let system = MultiMomentSystem::new(model, floor);
    ode::integrate(
        &system,
        0.0,
        pack(&mean0, &cov0),
        p.duration_s,
        output,
        options,
    )
}

/// (path count, means, centred second moments) of one chunk of paths.
type ChunkMoments = (usize, Vec<DVector<f64>>, Vec<DMatrix<f64>>);

/// (output times, sample means, sample covariances) of an N-mode Monte Carlo run.
pub type MultiMcResult = (Vec<f64>, Vec<DVector<f64>>, Vec<DMatrix<f64>>);

/// Monte Carlo of the N-mode SDE (MODEL.md §9.6: exact filter sampling on the half-step grid and
/// RK4 for the 2N + 4 mechanical states), path by path, reproducible for any thread count.
/// Returns (t, mean, cov) with covariances of divisor n − 1.
pub fn monte_carlo(
    p: &Params,
    n_paths: usize,
    seed: u64,
    t_eval: &[f64],
    step_s: f64,
) -> Result<MultiMcResult> {
    check_mode_count(p)?;
    // The single-mode plan validates the grid and builds the filter step; reuse its checks.
    let plan = crate::monte_carlo::Plan::new(
        &Params {
            mode_count: 1,
            duration_s: p.duration_s,
            ..p.clone()
        },
        n_paths,
        seed,
        t_eval,
        step_s,
    )?;
    let output_steps = plan.output_steps().to_vec();
    let n_steps = *output_steps.last().unwrap_or(&0);
    let coefficients = (0..=2 * n_steps)
        .into_par_iter()
        .map(|k| MultiCoefficients::at(p, p.length_m(0.5 * step_s * k as f64), None))
        .collect::<Result<Vec<_>>>()?;
    let alpha = filter::alpha(p)?;
    let step = filter::ExactStep::new(p, alpha, 0.5 * step_s);
    let n = p.mode_count;
    let mech = 2 * n + 4;
    let dim = 2 * n + 7;
    let omega0 = p.sway_omega_rad_per_s();
    let zeta = p.filter_damping_ratio;
    let sway = |f: &Vector3<f64>| crate::model::Sway {
        v0: f[0],
        v0_dot: f[1],
        v0_ddot: f[2] - 2.0 * zeta * omega0 * f[1] - omega0 * omega0 * f[0],
    };
    let n_out = t_eval.len();
    let chunk = crate::monte_carlo::CHUNK_PATHS;
    let simulate_chunk = |ci: usize| -> Result<ChunkMoments> {
        let first = ci * chunk;
        let last = (first + chunk).min(n_paths);
        let mut sum = vec![DVector::<f64>::zeros(dim); n_out];
        let mut paths: Vec<Vec<DVector<f64>>> = Vec::with_capacity(last - first);
        for path in first..last {
            let mut rng = Xoshiro256pp::seed_from(seed, path as u64);
            let phi: &Matrix3<f64> = &step.transition;
            let lq: &Matrix3<f64> = &step.noise_factor;
            let mut x = vec![0.0; mech];
            let mut f = Vector3::new(0.0, p.sway_amplitude_m * omega0, 0.0);
            let mut out = vec![DVector::zeros(dim); n_out];
            let record = |x: &[f64], f: &Vector3<f64>| {
                DVector::from_iterator(dim, x.iter().copied().chain(f.iter().copied()))
            };
            let mut next = 0;
            while next < n_out && output_steps[next] == 0 {
                out[next] = record(&x, &f);
                next += 1;
            }
            let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
                vec![0.0; mech],
                vec![0.0; mech],
                vec![0.0; mech],
                vec![0.0; mech],
                vec![0.0; mech],
            );
            let h = step_s;
            for s in 0..n_steps {
                let xi1 = Vector3::new(rng.normal(), rng.normal(), rng.normal());
                let xi2 = Vector3::new(rng.normal(), rng.normal(), rng.normal());
                let f_half = phi * f + lq * xi1;
                let f_next = phi * f_half + lq * xi2;
                let (c0, ch, c1) = (
                    &coefficients[2 * s],
                    &coefficients[2 * s + 1],
                    &coefficients[2 * s + 2],
                );
                c0.mechanical_rhs_nonlinear(&x, sway(&f), &mut k1);
                for i in 0..mech {
                    tmp[i] = x[i] + 0.5 * h * k1[i];
                }
                ch.mechanical_rhs_nonlinear(&tmp, sway(&f_half), &mut k2);
                for i in 0..mech {
                    tmp[i] = x[i] + 0.5 * h * k2[i];
                }
                ch.mechanical_rhs_nonlinear(&tmp, sway(&f_half), &mut k3);
                for i in 0..mech {
                    tmp[i] = x[i] + h * k3[i];
                }
                c1.mechanical_rhs_nonlinear(&tmp, sway(&f_next), &mut k4);
                for i in 0..mech {
                    x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
                }
                f = f_next;
                if !x.iter().all(|v| v.is_finite()) {
                    return Err(CablersError::PathDiverged {
                        path,
                        t_s: (s + 1) as f64 * h,
                    });
                }
                while next < n_out && output_steps[next] == s + 1 {
                    out[next] = record(&x, &f);
                    next += 1;
                }
            }
            for (acc, y) in sum.iter_mut().zip(&out) {
                *acc += y;
            }
            paths.push(out);
        }
        let count = last - first;
        let means: Vec<DVector<f64>> = sum.iter().map(|s| s / count as f64).collect();
        let m2: Vec<DMatrix<f64>> = (0..n_out)
            .map(|k| {
                let mut acc = DMatrix::zeros(dim, dim);
                for path in &paths {
                    let d = &path[k] - &means[k];
                    acc += &d * d.transpose();
                }
                acc
            })
            .collect();
        Ok((count, means, m2))
    };
    let parts = (0..n_paths.div_ceil(chunk))
        .into_par_iter()
        .map(simulate_chunk)
        .collect::<Result<Vec<_>>>()?;
    // Chan et al.'s pairwise merge, in chunk order.
    let mut count = 0usize;
    let mut mean = vec![DVector::zeros(dim); n_out];
    let mut m2 = vec![DMatrix::zeros(dim, dim); n_out];
    for (nb, mb, m2b) in parts {
        let (na, nbf) = (count as f64, nb as f64);
        let tot = na + nbf;
        for k in 0..n_out {
            let delta = &mb[k] - &mean[k];
            mean[k] += &delta * (nbf / tot);
            m2[k] += &m2b[k] + &delta * delta.transpose() * (na * nbf / tot);
        }
        count += nb;
    }
    let cov = m2.iter().map(|m| m / (count as f64 - 1.0)).collect();
    Ok((t_eval.to_vec(), mean, cov))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::Atol;

    fn p4() -> Params {
        Params {
            mode_count: 4,
            ..Params::default()
        }
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    #[allow(clippy::type_complexity, clippy::approx_constant)]
    fn reference_values_model_md_section_9_3() {
        let p = p4();
        let table: [(f64, [f64; 4], [f64; 4], [f64; 4], [f64; 4]); 3] = [
            (
                58.66,
                [0.603885, 3.178209, 6.301296, 9.436827],
                [2269.025, 388.291, 384.754, 384.129],
                [0.76033, 4.07162, 8.07446, 12.09281],
                [0.567845, -0.036608, 0.018109, -0.012048],
            ),
            (
                161.0,
                [1.435404, 3.258689, 6.334833, 9.458414],
                [7599.523, 1107.825, 1062.408, 1056.853],
                [0.66268, 1.58272, 3.08461, 4.60710],
                [0.990848, -0.116829, 0.051624, -0.033630],
            ),
            (
                258.66,
                [2.123003, 3.401016, 6.372806, 9.480659],
                [6953.137, 2013.675, 1722.188, 1702.799],
                [0.62083, 1.05476, 2.00304, 2.98302],
                [0.851369, -0.256523, 0.089500, -0.055852],
            ),
        ];
        for (l, z, mass, omega, u) in table {
            let ms = ModeSet::new(&p, l, None).unwrap();
            for r in 0..4 {
                assert!(
                    (ms.eigenvalues_per_m[r] * l - z[r]).abs() < 1e-6,
                    "{l} z{r}"
                );
                assert!((ms.modal_mass_kg[r] - mass[r]).abs() <= 5.01e-4, "{l} m{r}");
                assert!(
                    (ms.omega_tilde_rad_per_s[r] - omega[r]).abs() < 1e-5,
                    "{l} w{r}"
                );
                assert!((ms.end_values[r] - u[r]).abs() < 1e-6, "{l} u{r}");
            }
        }
        let ms = ModeSet::new(&p, 161.0, None).unwrap();
        let k = [
            [97.589, 126.69, 28.638, 23.894],
            [126.69, 341.08, 308.20, 0.318],
            [28.638, 308.20, 1287.4, 818.70],
            [23.894, 0.318, 818.70, 2869.8],
        ];
        for r in 0..4 {
            for n in 0..4 {
                let got = ms.geometric_stiffness[(r, n)];
                assert!(
                    (got - k[r][n]).abs() <= 5e-4 * k[r][n].abs().max(1.0),
                    "K{r}{n} {got}"
                );
            }
        }
        assert!(close(ms.kappa[(0, 1)], 4.620e-3, 1e-3));
        assert!(close(ms.s[(0, 1)], 59.898, 1e-4));
        assert!(close(ms.w[(0, 1)], -0.76342, 1e-4));
        assert!(close(ms.w[(1, 0)], 0.64766, 1e-4));
        assert!(close(ms.h[(0, 1)], -2.19988, 1e-4));
        let pc = Params {
            formulation: Formulation::Consistent,
            ..p4()
        };
        let mc = ModeSet::new(&pc, 161.0, None).unwrap();
        let e = [
            [291.44, 24.261, 12.506, 10.017],
            [6.3694, 29.129, -1.0331, 9.9310],
            [-2942.09, -612.49, -336.37, -221.49],
        ];
        for (k, row) in e.iter().enumerate() {
            for r in 0..4 {
                assert!(
                    close(mc.excitation[k][r], row[r], 2e-4),
                    "e{k}_{r} {}",
                    mc.excitation[k][r]
                );
            }
        }
    }

    #[test]
    fn orthogonality_and_identities_model_md_section_9_7() {
        for &l in &[20.0, 58.66, 100.0, 161.0, 230.0, 258.66] {
            for acc in [0.0, 0.5] {
                let p = Params {
                    mode_count: 6,
                    acceleration_m_per_s2: acc,
                    ..Params::default()
                };
                let ms = ModeSet::new(&p, l, None).unwrap();
                let mass = ms.mass_matrix(&p);
                let stiff = ms.string_stiffness_matrix(&p);
                for r in 0..6 {
                    // Diagonals are the single-mode forms.
                    let single = crate::modes::modal_properties(
                        &Params {
                            mode: r + 1,
                            ..p.clone()
                        },
                        l,
                        r + 1,
                    )
                    .unwrap();
                    assert!(close(ms.modal_mass_kg[r], single.modal_mass_kg, 1e-13));
                    assert!(close(ms.kappa[(r, r)], single.kappa_per_m, 1e-13));
                    assert!(close(ms.w[(r, r)], single.w_integral, 1e-12));
                    assert!(close(ms.h[(r, r)], single.h_integral, 1e-12));
                    assert!(close(
                        ms.geometric_stiffness[(r, r)],
                        single.geometric_stiffness_n_per_m,
                        1e-12
                    ));
                    assert!(close(mass[(r, r)], ms.modal_mass_kg[r], 1e-13));
                    assert!(close(stiff[(r, r)], ms.modal_stiffness_n_per_m[r], 1e-12));
                    for n in 0..6 {
                        let scale_m = (mass[(r, r)] * mass[(n, n)]).sqrt();
                        let scale_k = (stiff[(r, r)] * stiff[(n, n)]).sqrt();
                        if r != n {
                            assert!(mass[(r, n)].abs() <= 1e-13 * scale_m, "M{r}{n} at {l}");
                            assert!(stiff[(r, n)].abs() <= 1e-12 * scale_k, "K{r}{n} at {l}");
                        }
                        let kap = ms.kappa[(r, n)].abs().max(ms.kappa[(r, r)].abs());
                        assert!((ms.c[(r, n)] + ms.kappa[(r, n)]).abs() <= 1e-12 * kap);
                        let uu = ms.end_values[r] * ms.end_values[n];
                        assert!((ms.w[(r, n)] + ms.w[(n, r)] - uu).abs() <= 1e-12);
                        let jscale = ms.j[(r, r)].abs().max(ms.j[(n, n)].abs());
                        assert!((ms.j[(r, n)] - ms.j[(n, r)]).abs() <= 1e-11 * jscale);
                        let k_rn = ms.geometric_stiffness[(r, n)];
                        let k_nr = ms.geometric_stiffness[(n, r)];
                        let expect =
                            p.mass_per_length_kg_per_m() * acc * (ms.w[(r, n)] - ms.w[(n, r)]);
                        let kscale = ms.geometric_stiffness[(r, r)].abs();
                        assert!((k_rn - k_nr - expect).abs() <= 1e-11 * kscale);
                    }
                }
            }
        }
    }

    #[test]
    fn one_mode_equals_the_single_mode_model() {
        for formulation in [Formulation::Paper, Formulation::Consistent] {
            let p = Params {
                formulation,
                ..Params::default()
            };
            let opts = Options {
                rtol: 1e-10,
                atol: Atol::Scalar(1e-12),
                ..Options::default()
            };
            let ts: Vec<f64> = (0..=80).map(|i| i as f64).collect();
            let a = crate::deterministic::solve(&p, Output::Times(ts.clone()), &opts).unwrap();
            let b = solve_deterministic(&p, Output::Times(ts.clone()), &opts).unwrap();
            for (ya, yb) in a.y.iter().zip(&b.y) {
                for i in 0..6 {
                    assert!((ya[i] - yb[i]).abs() <= 1e-9 * [0.06, 0.1, 0.2, 0.2, 4e-3, 0.05][i]);
                }
            }
            // Moment right-hand sides at a random Gaussian state.
            let single = crate::moments::Stochastic::new(&p).unwrap();
            let multi = MultiStochastic::new(&p).unwrap();
            let mut rng = Xoshiro256pp::seed_from(5, 5);
            let mean = crate::moments::State::from_fn(|_, _| 0.05 * rng.normal());
            let a = crate::moments::Matrix::from_fn(|_, _| 0.05 * rng.normal());
            let cov = a * a.transpose();
            let lin = single.linearize(33.0, &mean, &cov).unwrap();
            let dmean = DVector::from_fn(9, |i, _| mean[i]);
            let dcov = DMatrix::from_fn(9, 9, |i, j| cov[(i, j)]);
            let (e, b) = multi.linearize(33.0, &dmean, &dcov).unwrap();
            for i in 0..9 {
                assert!(
                    (e[i] - lin.expected_drift[i]).abs() <= 1e-12 * lin.expected_drift.abs().max()
                );
                for j in 0..9 {
                    assert!(
                        (b[(i, j)] - lin.jacobian[(i, j)]).abs()
                            <= 1e-12 * lin.jacobian.abs().max()
                    );
                }
            }
        }
    }

    #[test]
    fn jacobian_is_the_derivative_of_the_expected_drift_n2() {
        let p = Params {
            mode_count: 2,
            sway_amplitude_m: 0.5,
            ..Params::default()
        };
        let model = MultiStochastic::new(&p).unwrap();
        let d = model.dim();
        let mut rng = Xoshiro256pp::seed_from(8, 1);
        let mean = DVector::from_fn(d, |_, _| 0.02 * rng.normal());
        let a = DMatrix::from_fn(d, d, |_, _| 0.02 * rng.normal());
        let cov = &a * a.transpose();
        let (_, b) = model.linearize(40.0, &mean, &cov).unwrap();
        for j in 0..d {
            let h = 1e-6;
            let mut up = mean.clone();
            up[j] += h;
            let mut down = mean.clone();
            down[j] -= h;
            let fd = (model.linearize(40.0, &up, &cov).unwrap().0
                - model.linearize(40.0, &down, &cov).unwrap().0)
                / (2.0 * h);
            for i in 0..d {
                // Central differences carry round-off ~ ε|c|/h: entries far below their row's
                // largest are checked against 1e-4 of it.
                let row_max = b.row(i).abs().max();
                let scale = b[(i, j)].abs().max(1e-4 * row_max).max(1e-6);
                assert!(
                    (fd[i] - b[(i, j)]).abs() < 1e-6 * scale,
                    "B[{i},{j}] {} vs {}",
                    b[(i, j)],
                    fd[i]
                );
            }
        }
    }
}
