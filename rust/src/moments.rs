//! The Itô system of the cable under filtered-noise sway (docs/model §6, §9.6) and its
//! equivalent (Gaussian) linearization (§7), for any N and any linear sway filter.
//!
//! State Y = [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, u_M, u̇_M, x_f]; dY = c(Y, t) dt + b dW. With
//! Y ~ N(μ, Σ):
//!
//! ```text
//! μ̇ = E[c(Y)],   Σ̇ = BΣ + ΣBᵀ + b bᵀ,   B = E[∂c/∂Y]   (eq. 30)
//! ```
//!
//! The drift is a cubic polynomial, so E\[c\] and B are exact Gaussian moments (no sampling). The
//! only nonlinear terms are the stretching forces EA e (G z)_r and EA e (§9.5); everything else
//! is the linear part of [`crate::model::accelerations`], evaluated at μ in dual numbers over the
//! mechanical state and (v₀, v̇₀, v̈₀), which the filter's c₀, c₁, c₂ map onto its states.

// Index loops over small matrices read like the equations they implement.
#![allow(clippy::needless_range_loop)]

use crate::error::{CablersError, Result};
use crate::excitation::Sway;
use crate::isa::Isa;
use crate::layout::Layout;
use crate::model::{
    accelerations, mechanical_rhs_nonlinear, mode_count, CoefficientHistory, Coefficients,
};
use crate::ode::{Atol, FailureKind, OdeState, OdeSystem, Options, Output, RowSolution};
use crate::params::Params;
use crate::problem::StochasticProblem;
use crate::real::{Dual, Real};
use crate::solve::{check_state_len, integrate_rows, Cancel};
use nalgebra::{DMatrix, DVector, SVector};

/// Accepted steps between positive-semi-definiteness checks of Σ.
pub const PSD_CHECK_INTERVAL: usize = 8;
/// Relative slack of the PSD check on each variance (the variance floor adds the absolute part).
pub const PSD_TOLERANCE: f64 = 1e-6;
/// The PSD check allows each variance an error of `PSD_SLACK_FACTOR` × its absolute tolerance
/// (the global error of an adaptive solve is a modest multiple of the local tolerance).
pub const PSD_SLACK_FACTOR: f64 = 100.0;
/// Default relative tolerance of a moment solve.
pub const DEFAULT_RTOL: f64 = 1e-8;
/// Default absolute tolerance of a moment solve for the first mode and the other states
/// (resolves variances of ~1e-10 m²); higher modes get it scaled, see [`default_atol`].
pub const DEFAULT_ATOL: f64 = 1e-13;

/// The default absolute tolerance of a moment solve (docs/model §9.9): [`DEFAULT_ATOL`] for one
/// mode; for N > 1 one value per unknown, `DEFAULT_ATOL·wᵢ` on the mean of state i and
/// `DEFAULT_ATOL·wᵢwⱼ` on Σᵢⱼ, with w = (λ₁/λ_r)³ on q_r, (λ₁/λ_r)² on q̇_r (λ the roots at
/// L(0), modes `mode … mode + N − 1`) and 1 elsewhere: a mode's response to the sway falls off like its static response, so
/// one absolute tolerance for all would leave the high modes' variances unresolved (below it).
pub fn default_atol(p: &Params) -> Result<Atol> {
    let l = StochasticProblem::new(p)?.layout();
    if l.n_modes == 1 {
        return Ok(Atol::Scalar(DEFAULT_ATOL));
    }
    // The roots as the model has them at t = 0 (the same tension, so that equal problems
    // written differently get equal tolerances).
    let kin = crate::problem::Problem::new(p)?.kinematics(0.0);
    let tension = crate::galerkin::root_tension(p, kin);
    let root = |r: usize| {
        crate::modes::root_near_with_tension(p, kin.length_m, p.mode + r, None, tension)
            .map(|root| root.eigenvalue_per_m)
    };
    let first = root(0)?;
    let mut w = vec![1.0; l.dim()];
    for r in 0..l.n_modes {
        let ratio = first / root(r)?;
        w[l.q(r)] = ratio.powi(3);
        w[l.q_dot(r)] = ratio.powi(2);
    }
    let mut atol: Vec<f64> = w.iter().map(|wi| DEFAULT_ATOL * wi).collect();
    atol.extend(l.upper_triangle().map(|(i, j)| DEFAULT_ATOL * w[i] * w[j]));
    Ok(Atol::PerComponent(atol))
}

/// The stochastic model of a validated problem.
#[derive(Debug, Clone)]
pub struct Stochastic {
    problem: StochasticProblem,
    layout: Layout,
}

/// Scratch of one moment evaluation (sized once per integration; nothing allocates per call).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// Σ, full, row-major (d × d).
    sigma: Vec<f64>,
    /// Q = BΣ, row-major (d × d).
    q: Vec<f64>,
    /// The B rows of the accelerations (N + 2) × d.
    accel_rows: Vec<f64>,
    /// μ̇ (d).
    mean_dot: Vec<f64>,
    /// z-space (z = [q₁..q_N, v₀]) temporaries: μ_z, Sμ_z, Σ_zu (N + 1), Gμ_z, GΣ_zu (N).
    mz: Vec<f64>,
    s_mz: Vec<f64>,
    szu: Vec<f64>,
    g_mz: Vec<f64>,
    g_szu: Vec<f64>,
    /// Σ_zz (N + 1)², GΣ_zz and GΣ_zz S (N × (N + 1)).
    szz: Vec<f64>,
    gszz: Vec<f64>,
    gszzs: Vec<f64>,
}

impl Scratch {
    fn for_layout(l: Layout) -> Self {
        let (d, n) = (l.dim(), l.n_modes);
        let nz = n + 1;
        Scratch {
            sigma: vec![0.0; d * d],
            q: vec![0.0; d * d],
            accel_rows: vec![0.0; (n + 2) * d],
            mean_dot: vec![0.0; d],
            mz: vec![0.0; nz],
            s_mz: vec![0.0; nz],
            szu: vec![0.0; nz],
            g_mz: vec![0.0; n],
            g_szu: vec![0.0; n],
            szz: vec![0.0; nz * nz],
            gszz: vec![0.0; n * nz],
            gszzs: vec![0.0; n * nz],
        }
    }
}

impl Stochastic {
    /// The model for parameters that pass the stochastic validation.
    pub fn new(p: &Params) -> Result<Self> {
        let problem = StochasticProblem::new(p)?;
        let layout = problem.layout();
        Ok(Stochastic { problem, layout })
    }

    /// The validated problem.
    pub fn problem(&self) -> &StochasticProblem {
        &self.problem
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        self.problem.params()
    }

    /// The state layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The diffusion vector b.
    pub fn diffusion(&self) -> Vec<f64> {
        self.problem.diffusion()
    }

    /// E[Y(0)].
    pub fn initial_mean(&self) -> Vec<f64> {
        self.problem.initial_mean()
    }

    fn coefficients(&self, t_s: f64) -> Result<Coefficients> {
        Coefficients::at(self.params(), self.problem.problem.kinematics(t_s))
    }

    /// The nonlinear drift c(Y, t) (eq. 17, §9.6).
    pub fn drift(&self, t_s: f64, y: &[f64]) -> Result<Vec<f64>> {
        let l = self.layout;
        check_state_len("y", y.len(), l.dim())?;
        let c = self.coefficients(t_s)?;
        let mut out = vec![0.0; l.dim()];
        let filter = &self.problem.filter;
        let xf = &y[l.filter(0)..];
        let sway = filter.outputs(xf);
        crate::with_mode_count!(l.n_modes, |N| {
            mechanical_rhs_nonlinear::<f64, N>(
                c.packed(),
                &y[..l.mechanical_dim()],
                sway,
                &mut out[..l.mechanical_dim()],
            );
        });
        filter.drift(xf, &sway, &mut out[l.filter(0)..]);
        Ok(out)
    }

    /// E\[c\] and B = E[∂c/∂Y] (row-major d × d) for Y ~ N(μ, Σ) at time t (§7, §9.6).
    pub fn linearize(&self, t_s: f64, mean: &[f64], cov: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let l = self.layout;
        let d = l.dim();
        check_state_len("mean", mean.len(), d)?;
        check_state_len("cov", cov.len(), d * d)?;
        let c = self.coefficients(t_s)?;
        let mut s = Scratch::for_layout(l);
        s.sigma.copy_from_slice(cov);
        crate::with_mode_count!(l.n_modes, |N, K| self
            .linearized_once::<N, K>(&c, mean, &mut s));
        let mut b = vec![0.0; d * d];
        self.structural_rows(&mut b);
        let n = l.n_modes;
        for (k, row) in [
            (0..n).map(|r| l.q_dot(r)).collect::<Vec<_>>(),
            vec![l.z_d_dot(), l.u_m_dot()],
        ]
        .concat()
        .into_iter()
        .enumerate()
        {
            b[row * d..(row + 1) * d].copy_from_slice(&s.accel_rows[k * d..(k + 1) * d]);
        }
        Ok((s.mean_dot, b))
    }

    /// μ̇ and Σ̇ (row-major) at (t, μ, Σ): the solver's own kernel.
    pub fn moment_rhs(&self, t_s: f64, mean: &[f64], cov: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
        let l = self.layout;
        let d = l.dim();
        check_state_len("mean", mean.len(), d)?;
        check_state_len("cov", cov.len(), d * d)?;
        let c = self.coefficients(t_s)?;
        let y = pack(l, mean, cov);
        let mut dy = vec![0.0; y.len()];
        let mut s = Scratch::for_layout(l);
        crate::with_mode_count!(l.n_modes, |N, K| self
            .moment_derivative_once::<N, K>(&c, &y, &mut dy, &mut s));
        Ok(unpack(l, &dy))
    }

    // The kernels of `linearize` and `moment_rhs` (which are always inlined, for the solvers'
    // instruction-set copies), one function per mode count: inlined into their callers all nine
    // made two functions of 200 kB each, slow to compile.

    #[inline(never)]
    fn linearized_once<const N: usize, const K: usize>(
        &self,
        c: &Coefficients,
        mean: &[f64],
        s: &mut Scratch,
    ) {
        self.linearized::<N, K, 0>(c, mean, s);
    }

    #[inline(never)]
    fn moment_derivative_once<const N: usize, const K: usize>(
        &self,
        c: &Coefficients,
        y: &[f64],
        dy: &mut [f64],
        s: &mut Scratch,
    ) {
        self.moment_derivative::<N, K, 0>(c, y, dy, s);
    }

    /// The rows of B that do not depend on the state: dq/dt = q̇ etc. and the filter's A.
    fn structural_rows(&self, b: &mut [f64]) {
        let l = self.layout;
        let d = l.dim();
        for r in 0..l.n_modes {
            b[l.q(r) * d + l.q_dot(r)] = 1.0;
        }
        b[l.z_d() * d + l.z_d_dot()] = 1.0;
        b[l.u_m() * d + l.u_m_dot()] = 1.0;
        let f = l.filter_dim;
        let a = self.problem.filter.drift_matrix();
        for i in 0..f {
            for k in 0..f {
                b[l.filter(i) * d + l.filter(k)] = a[i * f + k];
            }
        }
    }

    /// E[c] into `s.mean_dot` and the acceleration rows of B into `s.accel_rows`, for the mean
    /// `mean` and Σ in `s.sigma` (full, row-major).
    ///
    /// With z = [q₁..q_N, v₀], S_z = [[κ/L, s], [sᵀ, w²]], G = [C | −wU] (docs/model §9.6):
    /// E[e] = μ_u/L + ½(μ_zᵀS_zμ_z + tr S_zΣ_zz),
    /// E[e Gz] = E[e] Gμ_z + GΣ_zu/L + GΣ_zzS_zμ_z,
    /// ∂E[e Gz]/∂μ_z = Gμ_z (S_zμ_z)ᵀ + E[e] G + GΣ_zzS_z, ∂E[e Gz]/∂μ_u = Gμ_z/L,
    /// ∂E[e]/∂μ_z = S_zμ_z, ∂E[e]/∂μ_u = 1/L.
    #[inline(always)]
    fn linearized<const N: usize, const K: usize, const D: usize>(
        &self,
        c: &Coefficients,
        mean: &[f64],
        s: &mut Scratch,
    ) {
        let l = self.layout.fixed::<N, D>();
        let n = mode_count::<N>(c);
        let nz = n + 1;
        let d = state_dim::<D>(l);
        let mech = 2 * n + 4;
        let filter = &self.problem.filter;
        let fdim = d - mech;
        let f0 = l.filter(0);
        let u = l.u_m();
        // The scratch as slices of their exact lengths (with constant N and D the index checks
        // fold away).
        let sigma = &s.sigma[..d * d];
        let mz = &mut s.mz[..nz];
        let s_mz = &mut s.s_mz[..nz];
        let szu = &mut s.szu[..nz];
        let g_mz = &mut s.g_mz[..n];
        let g_szu = &mut s.g_szu[..n];
        let szz = &mut s.szz[..nz * nz];
        let gszz = &mut s.gszz[..n * nz];
        let gszzs = &mut s.gszzs[..n * nz];
        let mean_dot = &mut s.mean_dot[..d];
        let accel_rows = &mut s.accel_rows[..(n + 2) * d];
        let ms = &c.modes;
        let ea = c.packed().axial_stiffness_n();
        let length = ms.kinematics.length_m;
        // The mean and the covariances of z = [q, v₀] and u_M (v₀ = c₀ᵀx_f).
        let sway_mean = filter.outputs(&mean[f0..]);
        mz[..n].copy_from_slice(&mean[..n]);
        mz[n] = sway_mean.v0;
        for i in 0..nz {
            let row_i = if i < n { i } else { usize::MAX };
            for j in 0..=i {
                let v = match (row_i, j < n) {
                    (ri, true) if ri != usize::MAX => sigma[ri * d + j],
                    (usize::MAX, true) => filter.v0(&sigma[j * d + f0..j * d + f0 + fdim]),
                    _ => {
                        // Var[v₀] = c₀ᵀ Σ_ff c₀.
                        let mut acc = 0.0;
                        for k in 0..fdim {
                            let ck = filter.outputs_matrix()[0][k];
                            if ck != 0.0 {
                                acc += ck
                                    * filter
                                        .v0(&sigma[(f0 + k) * d + f0..(f0 + k) * d + f0 + fdim]);
                            }
                        }
                        acc
                    }
                };
                szz[i * nz + j] = v;
                szz[j * nz + i] = v;
            }
            szu[i] = if i < n {
                sigma[i * d + u]
            } else {
                filter.v0(&sigma[u * d + f0..u * d + f0 + fdim])
            };
        }
        let (kappa_over_l, w_squared) = (c.packed().kappa_over_l(), c.packed().w_squared());
        let sz = |i: usize, j: usize| -> f64 {
            match (i < n, j < n) {
                (true, true) => kappa_over_l[i * n + j],
                (true, false) => ms.modal[i].strain_qv,
                (false, true) => ms.modal[j].strain_qv,
                (false, false) => w_squared,
            }
        };
        let g = |r: usize, j: usize| -> f64 {
            if j < n {
                ms.c[r * n + j]
            } else {
                -ms.w_per_m * ms.modal[r].end_value
            }
        };
        let mut quad = 0.0;
        let mut trace = 0.0;
        for i in 0..nz {
            let mut acc = 0.0;
            for j in 0..nz {
                acc += sz(i, j) * mz[j];
                trace += sz(i, j) * szz[j * nz + i];
            }
            s_mz[i] = acc;
            quad += mz[i] * acc;
        }
        let e_strain = mean[u] / length + 0.5 * (quad + trace);
        for r in 0..n {
            let (mut gm, mut gu) = (0.0, 0.0);
            for j in 0..nz {
                gm += g(r, j) * mz[j];
                gu += g(r, j) * szu[j];
            }
            g_mz[r] = gm;
            g_szu[r] = gu;
            for j in 0..nz {
                let mut acc = 0.0;
                for k in 0..nz {
                    acc += g(r, k) * szz[k * nz + j];
                }
                gszz[r * nz + j] = acc;
            }
            for j in 0..nz {
                let mut acc = 0.0;
                for k in 0..nz {
                    acc += gszz[r * nz + k] * sz(k, j);
                }
                gszzs[r * nz + j] = acc;
            }
        }
        // The expected stretching forces as duals over [mechanical state, v₀, v̇₀, v̈₀].
        let (v0_var, v0_dot_var, v0_ddot_var) = (mech, mech + 1, mech + 2);
        let zero = Dual::<K>::splat(0.0);
        let mut modal = [zero; K];
        for r in 0..n {
            let mut e_modal = e_strain * g_mz[r] + g_szu[r] / length;
            for j in 0..nz {
                e_modal += gszzs[r * nz + j] * mz[j];
            }
            let m = &mut modal[r];
            m.v = ea * e_modal;
            for j in 0..nz {
                let dz = g_mz[r] * s_mz[j] + e_strain * g(r, j) + gszzs[r * nz + j];
                m.d[if j < n { j } else { v0_var }] = ea * dz;
            }
            m.d[u] = ea * g_mz[r] / length;
        }
        let mut axial = Dual::<K>::splat(ea * e_strain);
        for j in 0..nz {
            axial.d[if j < n { j } else { v0_var }] = ea * s_mz[j];
        }
        axial.d[u] = ea / length;
        let mut x = [zero; K];
        for i in 0..mech {
            x[i] = Dual::variable(mean[i], i);
        }
        let sway = Sway {
            v0: Dual::variable(sway_mean.v0, v0_var),
            v0_dot: Dual::variable(sway_mean.v0_dot, v0_dot_var),
            v0_ddot: Dual::variable(sway_mean.v0_ddot, v0_ddot_var),
        };
        let mut acc = [zero; K];
        accelerations::<Dual<K>, N>(
            c.packed(),
            &x[..mech],
            sway,
            |r| modal[r],
            axial,
            |i, v| acc[i] = v,
        );
        // E[c].
        for r in 0..n {
            mean_dot[l.q(r)] = mean[l.q_dot(r)];
            mean_dot[l.q_dot(r)] = acc[r].v;
        }
        mean_dot[l.z_d()] = mean[l.z_d_dot()];
        mean_dot[l.z_d_dot()] = acc[n].v;
        mean_dot[l.u_m()] = mean[l.u_m_dot()];
        mean_dot[l.u_m_dot()] = acc[n + 1].v;
        filter.drift(&mean[f0..], &sway_mean, &mut mean_dot[f0..]);
        // The acceleration rows of B; the filter columns by the chain rule through c₀, c₁, c₂.
        let [c0, c1, c2] = filter.outputs_matrix();
        let (c0, c1, c2) = (&c0[..fdim], &c1[..fdim], &c2[..fdim]);
        for (k, a) in acc[..n + 2].iter().enumerate() {
            let row = &mut accel_rows[k * d..(k + 1) * d];
            row[..mech].copy_from_slice(&a.d[..mech]);
            let (dv, dvd, dvdd) = (a.d[v0_var], a.d[v0_dot_var], a.d[v0_ddot_var]);
            for j in 0..fdim {
                row[f0 + j] = dv * c0[j] + dvd * c1[j] + dvdd * c2[j];
            }
        }
    }

    /// The moment equations on the packed state: μ̇ = E\[c\], Σ̇ = Q + Qᵀ + bbᵀ with Q = BΣ, where
    /// the kinematic rows of B pick rows of Σ, the acceleration rows are combined over their
    /// nonzero entries and the filter rows over A's (no dense d × d product).
    #[inline(always)]
    pub fn moment_derivative<const N: usize, const K: usize, const D: usize>(
        &self,
        c: &Coefficients,
        y: &[f64],
        dy: &mut [f64],
        s: &mut Scratch,
    ) {
        let l = self.layout.fixed::<N, D>();
        let n = mode_count::<N>(c);
        let d = state_dim::<D>(l);
        let fdim = d - (2 * n + 4);
        let f0 = l.filter(0);
        // Unpack Σ (the upper triangle, row by row). Slices of their exact lengths, so that with
        // a constant D the index checks fold away.
        {
            let sigma = &mut s.sigma[..d * d];
            let packed = &y[d..d + d * (d + 1) / 2];
            let mut k = 0;
            for i in 0..d {
                for j in i..d {
                    sigma[i * d + j] = packed[k];
                    sigma[j * d + i] = packed[k];
                    k += 1;
                }
            }
        }
        self.linearized::<N, K, D>(c, &y[..d], s);
        dy[..d].copy_from_slice(&s.mean_dot[..d]);
        // Q = BΣ row by row.
        let (sigma, q) = (&s.sigma[..d * d], &mut s.q[..d * d]);
        let accel_rows = &s.accel_rows[..(n + 2) * d];
        let copy_row = |q: &mut [f64], dst: usize, src: usize| {
            q[dst * d..(dst + 1) * d].copy_from_slice(&sigma[src * d..(src + 1) * d]);
        };
        for r in 0..n {
            copy_row(q, l.q(r), l.q_dot(r));
        }
        copy_row(q, l.z_d(), l.z_d_dot());
        copy_row(q, l.u_m(), l.u_m_dot());
        let accel_targets = |k: usize| {
            if k < n {
                l.q_dot(k)
            } else if k == n {
                l.z_d_dot()
            } else {
                l.u_m_dot()
            }
        };
        for k in 0..n + 2 {
            let dst = accel_targets(k);
            combine_rows::<D>(
                d,
                accel_rows[k * d..(k + 1) * d]
                    .iter()
                    .enumerate()
                    .map(|(m, &b)| (b, &sigma[m * d..(m + 1) * d])),
                &mut q[dst * d..(dst + 1) * d],
            );
        }
        let a = &self.problem.filter.drift_matrix()[..fdim * fdim];
        for i in 0..fdim {
            combine_rows::<D>(
                d,
                (0..fdim).map(|m| (a[i * fdim + m], &sigma[(f0 + m) * d..(f0 + m + 1) * d])),
                &mut q[(f0 + i) * d..(f0 + i + 1) * d],
            );
        }
        let q: &[f64] = q;
        let out = &mut dy[d..d + d * (d + 1) / 2];
        let mut k = 0;
        for i in 0..d {
            for j in i..d {
                out[k] = q[j * d + i] + q[i * d + j];
                k += 1;
            }
        }
        let b = &self.problem.filter.diffusion()[..fdim];
        for i in 0..fdim {
            if b[i] != 0.0 {
                for j in i..fdim {
                    dy[l.packed_index(f0 + i, f0 + j)] += b[i] * b[j];
                }
            }
        }
    }
}

/// `out` = Σ_m b_m row_m over the `terms` (b_m, row_m) with b_m ≠ 0, rows of length `d` (the
/// constant `D` when it is not 0). With a constant width the sum is kept in registers (`out` may
/// alias nothing the loop reads, but the compiler cannot know that of slices of one scratch);
/// the additions are the same, in the same order, either way.
#[inline(always)]
fn combine_rows<'s, const D: usize>(
    d: usize,
    terms: impl Iterator<Item = (f64, &'s [f64])>,
    out: &mut [f64],
) {
    if D > 0 {
        let mut acc = [0.0; D];
        for (b, row) in terms {
            if b != 0.0 {
                for (x, sv) in acc.iter_mut().zip(&row[..D]) {
                    *x += b * sv;
                }
            }
        }
        out[..D].copy_from_slice(&acc);
    } else {
        let out = &mut out[..d];
        out.fill(0.0);
        for (b, row) in terms {
            if b != 0.0 {
                for (x, sv) in out.iter_mut().zip(&row[..d]) {
                    *x += b * sv;
                }
            }
        }
    }
}

/// The state dimension a kernel runs with: the constant `D`, or the layout's for `D = 0`.
#[inline(always)]
fn state_dim<const D: usize>(l: Layout) -> usize {
    if D > 0 {
        D
    } else {
        l.dim()
    }
}

/// Packs (μ, Σ) (Σ full row-major; its upper triangle row by row) into one vector.
pub fn pack(l: Layout, mean: &[f64], cov: &[f64]) -> Vec<f64> {
    let d = l.dim();
    let mut y = Vec::with_capacity(l.moment_dim());
    y.extend_from_slice(mean);
    for (i, j) in l.upper_triangle() {
        y.push(cov[i * d + j]);
    }
    y
}

/// Unpacks [`pack`]: (μ, Σ full row-major).
pub fn unpack(l: Layout, y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let d = l.dim();
    let mut cov = vec![0.0; d * d];
    unpack_covariance(l, y, &mut cov);
    (y[..d].to_vec(), cov)
}

/// Σ (full, row-major d × d) of a packed moment state into `cov`.
fn unpack_covariance(l: Layout, y: &[f64], cov: &mut [f64]) {
    let d = l.dim();
    for (k, (i, j)) in l.upper_triangle().enumerate() {
        cov[i * d + j] = y[d + k];
        cov[j * d + i] = y[d + k];
    }
}

/// The moment equations as an ODE system (N a constant, or 0 for a run-time count; K the dual
/// width, see [`crate::with_mode_count`]; D the state dimension as a constant, or 0), with the
/// PSD check every [`PSD_CHECK_INTERVAL`] accepted steps. `S` is the packed moment state (a
/// `SVector` of the constant length D + D(D + 1)/2, so that the stepper's loops have fixed
/// lengths and its states need no heap, or a `DVector`).
pub struct MomentSystem<'a, const N: usize, const K: usize, const D: usize, S = DVector<f64>> {
    model: &'a Stochastic,
    variance_floor: Vec<f64>,
    psd_tolerance: f64,
    accepted: std::sync::atomic::AtomicUsize,
    isa: Isa,
    /// Σ and the Cholesky factor of the PSD check (allocated once).
    psd_scratch: std::sync::Mutex<(Vec<f64>, Vec<f64>)>,
    state: std::marker::PhantomData<S>,
}

impl<'a, const N: usize, const K: usize, const D: usize, S: OdeState> MomentSystem<'a, N, K, D, S> {
    /// The PSD check's relative slack for a solve at relative tolerance `rtol`:
    /// max(`PSD_TOLERANCE`, 100 rtol), since the integrated covariance carries errors of that
    /// order (the default rtol 1e-8 keeps `PSD_TOLERANCE`).
    pub fn with_rtol(mut self, rtol: f64) -> Self {
        self.psd_tolerance = PSD_TOLERANCE.max(100.0 * rtol);
        self
    }

    /// The system of `model`, its PSD check with the absolute tolerance `variance_floor` of each
    /// variance [state units²] (see [`variance_floor`]).
    pub fn new(model: &'a Stochastic, variance_floor: Vec<f64>) -> Self {
        MomentSystem {
            model,
            variance_floor,
            psd_tolerance: PSD_TOLERANCE,
            accepted: std::sync::atomic::AtomicUsize::new(0),
            isa: Isa::detected(),
            psd_scratch: std::sync::Mutex::default(),
            state: std::marker::PhantomData,
        }
    }

    /// Runs the kernel with `isa` instead (if this machine supports it; for tests and benches).
    /// Every instruction set gives bitwise the same derivative: the wider ones only do the same
    /// operations on more entries at once (no fused multiply-add, no reordering).
    pub fn with_isa(mut self, isa: Isa) -> Self {
        if isa.is_supported() {
            self.isa = isa;
        }
        self
    }

    /// The instruction set chosen for the kernel (only the constant-dimension kernels have a
    /// wide copy, AVX2, which AVX-512 machines run too: see `rhs`).
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// The right-hand side: the coefficients at t (from the history when L, V, a are
    /// unchanged), then the kernel. Inlined into each instruction set's copy.
    #[inline(always)]
    fn rhs_inline(&self, ws: &mut (CoefficientHistory, Scratch), t: f64, y: &S, dy: &mut S) {
        let model = self.model;
        let (history, scratch) = ws;
        let kin = model.problem.problem.kinematics(t);
        // (No closure here: it would be compiled on its own, for the baseline.)
        match history.at::<N>(model.params(), kin) {
            Ok(c) => {
                model.moment_derivative::<N, K, D>(c, y.as_slice(), dy.as_mut_slice(), scratch)
            }
            Err(_) => dy.as_mut_slice().fill(f64::NAN),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn rhs_avx2(&self, ws: &mut (CoefficientHistory, Scratch), t: f64, y: &S, dy: &mut S) {
        self.rhs_inline(ws, t, y, dy);
    }
}

impl<const N: usize, const K: usize, const D: usize, S: OdeState> OdeSystem
    for MomentSystem<'_, N, K, D, S>
{
    type State = S;
    type Workspace = (CoefficientHistory, Scratch);

    fn workspace(&self) -> Self::Workspace {
        (
            CoefficientHistory::default(),
            Scratch::for_layout(self.model.layout),
        )
    }

    #[inline]
    fn rhs(&self, ws: &mut Self::Workspace, t: f64, y: &S, dy: &mut S) {
        // The wide copy only for the constant-dimension kernels (the 3-state filter, N ≤ 8),
        // and AVX2 also on AVX-512 machines: a state of at most 21 entries gains little from
        // eight lanes over four, and each copy is a whole kernel more to compile.
        if const { D == 0 } {
            return self.rhs_inline(ws, t, y, dy);
        }
        crate::isa::dispatch!(self.isa,
            baseline: self.rhs_inline(ws, t, y, dy),
            avx2: self.rhs_avx2(ws, t, y, dy),
            avx512: self.rhs_avx2(ws, t, y, dy),
        )
    }

    fn check(&self, _t: f64, y: &S) -> Result<(), FailureKind> {
        let n = self
            .accepted
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if !n.is_multiple_of(PSD_CHECK_INTERVAL) {
            return Ok(());
        }
        let l = self.model.layout;
        let d = l.dim();
        let mut scratch = self
            .psd_scratch
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (cov, work) = &mut *scratch;
        cov.resize(d * d, 0.0);
        work.resize(d * d, 0.0);
        unpack_covariance(l, y.as_slice(), cov);
        psd_check_slice(cov, d, &self.variance_floor, self.psd_tolerance, work)
    }
}

/// Whether Σ + slack is positive definite (Cholesky), slack =
/// [`PSD_SLACK_FACTOR`]·floorᵢ + tolerance·|Σᵢᵢ| on the diagonal, floorᵢ the absolute tolerance
/// of the variance Σᵢᵢ; else the smallest eigenvalue of the normalised Σ.
pub fn psd_check_slice(
    cov: &[f64],
    d: usize,
    floor: &[f64],
    tolerance: f64,
    work: &mut [f64],
) -> Result<(), FailureKind> {
    if cov.iter().any(|x| !x.is_finite()) {
        return Err(FailureKind::NonFinite);
    }
    let slack = |i: usize| {
        PSD_SLACK_FACTOR * floor[i] + tolerance * cov[i * d + i].abs() + f64::MIN_POSITIVE
    };
    work.copy_from_slice(cov);
    for i in 0..d {
        work[i * d + i] += slack(i);
    }
    let mut definite = true;
    'outer: for j in 0..d {
        let mut diag = work[j * d + j];
        for k in 0..j {
            diag -= work[j * d + k] * work[j * d + k];
        }
        if diag <= 0.0 || !diag.is_finite() {
            definite = false;
            break 'outer;
        }
        let root = diag.sqrt();
        work[j * d + j] = root;
        for i in j + 1..d {
            let mut v = work[i * d + j];
            for k in 0..j {
                v -= work[i * d + k] * work[j * d + k];
            }
            work[i * d + j] = v / root;
        }
    }
    if definite {
        return Ok(());
    }
    let scale: Vec<f64> = (0..d)
        .map(|i| 1.0 / (cov[i * d + i].max(0.0) + PSD_SLACK_FACTOR * floor[i]).sqrt())
        .collect();
    let normalised = DMatrix::from_fn(d, d, |i, j| cov[i * d + j] * scale[i] * scale[j]);
    let min_eigenvalue = nalgebra::SymmetricEigen::new(normalised).eigenvalues.min();
    Err(FailureKind::NotPositiveSemidefinite {
        min_eigenvalue,
        tolerance,
    })
}

/// The absolute tolerance of each variance Σᵢᵢ (the PSD check's absolute slack follows it).
pub fn variance_floor(options: &Options, layout: Layout) -> Result<Vec<f64>> {
    let d = layout.dim();
    Ok(match &options.atol {
        Atol::Scalar(a) => vec![*a; d],
        Atol::PerComponent(v) => {
            check_state_len("atol", v.len(), layout.moment_dim())?;
            (0..d).map(|i| v[layout.packed_index(i, i)]).collect()
        }
    })
}

/// Solves the moment equations on [0, duration_s] from (μ₀, Σ₀) (default: E[Y(0)] and 0).
pub fn solve(
    p: &Params,
    mean0: Option<&[f64]>,
    cov0: Option<&[f64]>,
    output: Output,
    options: &Options,
    cancel: &Cancel,
) -> Result<RowSolution> {
    let model = Stochastic::new(p)?;
    let l = model.layout;
    let d = l.dim();
    let mean0 = match mean0 {
        Some(m) => {
            check_state_len("mean0", m.len(), d)?;
            m.to_vec()
        }
        None => model.initial_mean(),
    };
    let cov0 = match cov0 {
        Some(c) => {
            check_state_len("cov0", c.len(), d * d)?;
            c.to_vec()
        }
        None => vec![0.0; d * d],
    };
    check_initial(&mean0, &cov0, d)?;
    let floor = variance_floor(options, l)?;
    let zero_atol = match &options.atol {
        Atol::Scalar(a) => *a == 0.0,
        Atol::PerComponent(v) => v.contains(&0.0),
    };
    if zero_atol {
        return Err(CablersError::invalid(
            "atol",
            0,
            "must be > 0 for a moment solve: the covariance starts at exactly 0, where a \
             relative tolerance alone cannot measure the error",
        ));
    }
    let y0 = pack(l, &mean0, &cov0);
    let stops = model.problem.problem.breakpoints_in(0.0, p.duration_s);
    let run = (output, options, &stops[..], cancel);
    // A three-state filter (the paper's, or any) with a compiled mode count makes the whole
    // state dimension a constant, D = 2N + 7 = K; up to FIXED_STATE_MAX_MODES modes the packed
    // moment state is then a `SVector` of D + D(D + 1)/2 entries (at most 135: a DOP853 step
    // holds 27 of them on the stack), above a `DVector`. (N = 0, a run-time mode count, has no
    // constant dimension.)
    let three_states = l.filter_dim == 3 && l.n_modes <= crate::model::MAX_FIXED_MODES;
    crate::with_mode_count!(l.n_modes, |N, K| {
        // (`const`: no constant-dimension kernel is compiled for N = 0, and no fixed-size state
        // above FIXED_STATE_MAX_MODES.)
        if three_states && const { fixed_state(N) } {
            const PACKED: usize = K + K * (K + 1) / 2;
            integrate_rows(
                &MomentSystem::<N, K, K, SVector<f64, PACKED>>::new(&model, floor)
                    .with_rtol(options.rtol),
                SVector::from_column_slice(&y0),
                p.duration_s,
                run,
            )
        } else if three_states && const { N != 0 } {
            integrate_rows(
                &MomentSystem::<N, K, K>::new(&model, floor).with_rtol(options.rtol),
                DVector::from_vec(y0),
                p.duration_s,
                run,
            )
        } else {
            integrate_rows(
                &MomentSystem::<N, K, 0>::new(&model, floor).with_rtol(options.rtol),
                DVector::from_vec(y0),
                p.duration_s,
                run,
            )
        }
    })
}

/// The largest mode count whose moment solve keeps its packed state in a fixed-size vector.
const FIXED_STATE_MAX_MODES: usize = 4;

/// Whether the compiled mode count `n` (0: read at run time) has a fixed-size moment state.
const fn fixed_state(n: usize) -> bool {
    n != 0 && n <= FIXED_STATE_MAX_MODES
}

/// Checks an initial (μ₀, Σ₀): finite, Σ₀ symmetric and positive semi-definite.
pub fn check_initial(mean0: &[f64], cov0: &[f64], d: usize) -> Result<()> {
    if mean0.iter().any(|x| !x.is_finite()) {
        return Err(CablersError::invalid(
            "mean0",
            "non-finite entry",
            "must be finite",
        ));
    }
    if cov0.iter().any(|x| !x.is_finite()) {
        return Err(CablersError::invalid(
            "cov0",
            "non-finite entry",
            "must be finite",
        ));
    }
    let cov = DMatrix::from_row_slice(d, d, cov0);
    let max = cov.abs().max();
    let asym = (&cov - cov.transpose()).abs().max();
    if asym > 1e-12 * max {
        return Err(CablersError::invalid(
            "cov0",
            format!("asymmetry {asym:e}"),
            "must be symmetric",
        ));
    }
    if max > 0.0 {
        let min = nalgebra::SymmetricEigen::new(cov).eigenvalues.min();
        if min < -1e-12 * max {
            return Err(CablersError::invalid(
                "cov0",
                format!("smallest eigenvalue {min:e}"),
                "must be positive semi-definite",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Formulation;

    fn random_gaussian(d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = crate::rng::Xoshiro256pp::seed_from(seed, 0);
        let mean: Vec<f64> = (0..d)
            .map(|i| 0.01 * rng.normal() * (1.0 + i as f64))
            .collect();
        let a = DMatrix::from_fn(d, d, |_, _| 0.01 * rng.normal());
        let cov = &a * a.transpose();
        (mean, (0..d * d).map(|k| cov[(k / d, k % d)]).collect())
    }

    fn params(n: usize, formulation: Formulation) -> Params {
        Params {
            mode_count: n,
            sway_amplitude_m: 0.5,
            formulation,
            ..Params::paper()
        }
    }

    #[test]
    fn jacobian_is_the_derivative_of_the_expected_drift() {
        for (n, formulation) in [
            (1, Formulation::Paper),
            (2, Formulation::Frozen),
            (3, Formulation::Paper),
            (9, Formulation::Frozen),
        ] {
            let model = Stochastic::new(&params(n, formulation)).unwrap();
            let d = model.layout().dim();
            for seed in 0..2 {
                let (mean, cov) = random_gaussian(d, seed);
                let (_, b) = model.linearize(30.0, &mean, &cov).unwrap();
                for j in 0..d {
                    let h = 1e-6;
                    let mut up = mean.clone();
                    up[j] += h;
                    let mut down = mean.clone();
                    down[j] -= h;
                    let e_up = model.linearize(30.0, &up, &cov).unwrap().0;
                    let e_down = model.linearize(30.0, &down, &cov).unwrap().0;
                    for i in 0..d {
                        let fd = (e_up[i] - e_down[i]) / (2.0 * h);
                        let row_max = (0..d).map(|k| b[i * d + k].abs()).fold(0.0, f64::max);
                        let scale = b[i * d + j].abs().max(1e-4 * row_max).max(1e-6);
                        assert!(
                            (fd - b[i * d + j]).abs() < 1e-6 * scale,
                            "N = {n}: B[{i},{j}] = {} vs fd {fd}",
                            b[i * d + j]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn zero_covariance_gives_the_drift() {
        for n in [1, 2, 4] {
            let model = Stochastic::new(&params(n, Formulation::Paper)).unwrap();
            let d = model.layout().dim();
            let (mean, _) = random_gaussian(d, 9);
            let (e, _) = model.linearize(10.0, &mean, &vec![0.0; d * d]).unwrap();
            let c = model.drift(10.0, &mean).unwrap();
            let scale = c.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            for i in 0..d {
                assert!(
                    (e[i] - c[i]).abs() <= 1e-14 * scale,
                    "{i}: {} vs {}",
                    e[i],
                    c[i]
                );
            }
        }
    }

    #[test]
    fn structured_kernel_equals_the_dense_moment_equations() {
        // μ̇ = E[c], Σ̇ = BΣ + ΣBᵀ + bbᵀ with dense products, both formulations, several N,
        // before, at and after the resonance.
        for formulation in [Formulation::Paper, Formulation::Frozen] {
            for n in [1, 2, 5] {
                let model = Stochastic::new(&params(n, formulation)).unwrap();
                let d = model.layout().dim();
                let b = DVector::from_vec(model.diffusion());
                for (seed, t) in [(0, 5.0), (1, 20.0), (2, 40.0), (3, 70.0)] {
                    let (mean, cov) = random_gaussian(d, seed);
                    let (e, bm) = model.linearize(t, &mean, &cov).unwrap();
                    let bm = DMatrix::from_row_slice(d, d, &bm);
                    let cm = DMatrix::from_row_slice(d, d, &cov);
                    let dense = &bm * &cm + &cm * bm.transpose() + &b * b.transpose();
                    let (dm, dc) = model.moment_rhs(t, &mean, &cov).unwrap();
                    let drift_scale = e.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
                    for i in 0..d {
                        assert!((dm[i] - e[i]).abs() <= 1e-14 * drift_scale);
                    }
                    let scale = dense.abs().max();
                    let dc = DMatrix::from_row_slice(d, d, &dc);
                    assert!(
                        (&dense - &dc).abs().max() <= 1e-13 * scale,
                        "N = {n}, t = {t}"
                    );
                    assert_eq!(dc, dc.transpose());
                }
            }
        }
    }

    #[test]
    fn pack_round_trip_and_layout() {
        let l = Layout::stochastic(2, 3);
        let d = l.dim();
        let (mean, cov) = random_gaussian(d, 3);
        let y = pack(l, &mean, &cov);
        for (k, (i, j)) in l.upper_triangle().enumerate() {
            assert_eq!(y[d + k], cov[i * d + j]);
        }
        let (m2, c2) = unpack(l, &y);
        assert_eq!(mean, m2);
        for (a, b) in cov.iter().zip(&c2) {
            assert!((a - b).abs() <= 1e-18);
        }
    }

    #[test]
    fn psd_check_flags_an_indefinite_matrix() {
        let (_, mut cov) = random_gaussian(9, 4);
        let mut work = vec![0.0; 81];
        assert!(psd_check_slice(&cov, 9, &[1e-15; 9], PSD_TOLERANCE, &mut work).is_ok());
        assert!(psd_check_slice(&[0.0; 81], 9, &[0.0; 9], PSD_TOLERANCE, &mut work).is_ok());
        cov[1] = 2.0 * (cov[0] * cov[10]).sqrt();
        cov[9] = cov[1];
        assert!(psd_check_slice(&cov, 9, &[1e-15; 9], PSD_TOLERANCE, &mut work).is_err());
    }

    #[test]
    fn psd_slack_follows_each_variances_tolerance() {
        // Two perfectly correlated variances of 1e-8 whose correlation is off by δ: the smallest
        // eigenvalue is −δ·1e-8. Allowed when δ·1e-8 is within 100·atol of the variance, refused
        // when it is far beyond; a loose atol on one of the two variances covers it (the error
        // may sit in that variance), and a relative slack of 1e-4 does not cover δ = 1e-2.
        let d = 2;
        let cov = |delta: f64| vec![1e-8, 1e-8 * (1.0 + delta), 1e-8 * (1.0 + delta), 1e-8];
        let mut work = vec![0.0; 4];
        assert!(psd_check_slice(&cov(1e-5), d, &[1e-13; 2], PSD_TOLERANCE, &mut work).is_ok());
        assert!(psd_check_slice(&cov(1e-2), d, &[1e-13; 2], PSD_TOLERANCE, &mut work).is_err());
        assert!(psd_check_slice(&cov(1e-3), d, &[1e-13, 1e-6], PSD_TOLERANCE, &mut work).is_ok());
        assert!(psd_check_slice(&cov(1e-2), d, &[1e-13, 1e-13], 1e-4, &mut work).is_err());
    }

    /// The bits of the moment right-hand side at t = 3.7 s with the kernel `MomentSystem<N, K, D>`.
    #[inline(never)]
    fn rhs_bits<const N: usize, const K: usize, const D: usize>(
        (model, floor, isa, y): (&Stochastic, &Vec<f64>, Isa, &DVector<f64>),
    ) -> Vec<u64> {
        let system = MomentSystem::<N, K, D>::new(model, floor.clone()).with_isa(isa);
        let mut dy = y.clone();
        system.rhs(&mut system.workspace(), 3.7, y, &mut dy);
        assert!(dy.iter().all(|v| v.is_finite()));
        dy.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn fixed_size_and_heap_moment_states_agree() {
        // N = 2 through the constant-dimension kernel with the fixed-size state `solve` runs it
        // with and with a `DVector`, and through the run-time kernel, with both steppers: the
        // same bits and step counts.
        let p = Params {
            mode_count: 2,
            duration_s: 20.0,
            ..Params::paper()
        };
        let model = Stochastic::new(&p).unwrap();
        let l = model.layout();
        let y0 = pack(l, &model.initial_mean(), &vec![0.0; l.dim() * l.dim()]);
        assert_eq!(y0.len(), 77);
        let cancel = Cancel::default();
        for method in [crate::ode::Method::Rk45, crate::ode::Method::Dop853] {
            let opts = Options {
                method,
                rtol: 1e-8,
                atol: Atol::Scalar(DEFAULT_ATOL),
                ..Options::default()
            };
            let floor = variance_floor(&opts, l).unwrap();
            let args = || (Output::Times(vec![5.0, 20.0]), &opts, &[][..], &cancel);
            let fixed = integrate_rows(
                &MomentSystem::<2, 11, 11, SVector<f64, 77>>::new(&model, floor.clone()),
                SVector::from_column_slice(&y0),
                20.0,
                args(),
            )
            .unwrap();
            let heap = integrate_rows(
                &MomentSystem::<2, 11, 11>::new(&model, floor.clone()),
                DVector::from_column_slice(&y0),
                20.0,
                args(),
            )
            .unwrap();
            let run_time = integrate_rows(
                &MomentSystem::<0, { 2 * Layout::MAX_MODES + 7 }, 0>::new(&model, floor),
                DVector::from_column_slice(&y0),
                20.0,
                args(),
            )
            .unwrap();
            assert_eq!((fixed.dim, fixed.t.len()), (77, 2));
            assert!(fixed.stats.n_accepted > 50, "{:?}", fixed.stats);
            for other in [&heap, &run_time] {
                assert_eq!(fixed.y, other.y, "{method:?}");
                assert_eq!(fixed.stats, other.stats, "{method:?}");
            }
            // `solve` (no breakpoints in these 20 s) gives those rows.
            let sol = solve(
                &p,
                None,
                None,
                Output::Times(vec![5.0, 20.0]),
                &opts,
                &cancel,
            );
            assert_eq!(sol.unwrap().y, fixed.y, "{method:?}");
        }
    }

    #[test]
    fn the_moment_kernel_is_bitwise_the_same_on_every_instruction_set() {
        // Every instruction set the right-hand side can be asked for gives the baseline's bits
        // (the constant-dimension kernels have an AVX2 copy, which AVX-512 also runs; the
        // run-time-dimension ones run the baseline); 10 modes run with a run-time N.
        for (n, formulation) in [
            (1, Formulation::Paper),
            (2, Formulation::Consistent),
            (3, Formulation::Frozen),
            (10, Formulation::Consistent),
        ] {
            let p = params(n, formulation);
            let model = Stochastic::new(&p).unwrap();
            let l = model.layout();
            let (mean, cov) = random_gaussian(l.dim(), 11 + n as u64);
            let y = DVector::from_vec(pack(l, &mean, &cov));
            let floor = vec![DEFAULT_ATOL; l.dim()];
            // (The mode counts tested only, each in a function of its own: a `with_mode_count`
            // over all nine made the test a 360 kB function, slow to compile.)
            let bits = |isa: Isa, fixed_dim: bool| -> Vec<u64> {
                let f = (&model, &floor, isa, &y);
                match (n, fixed_dim) {
                    (1, true) => rhs_bits::<1, 9, 9>(f),
                    (1, false) => rhs_bits::<1, 9, 0>(f),
                    (2, true) => rhs_bits::<2, 11, 11>(f),
                    (2, false) => rhs_bits::<2, 11, 0>(f),
                    (3, true) => rhs_bits::<3, 13, 13>(f),
                    (3, false) => rhs_bits::<3, 13, 0>(f),
                    _ => rhs_bits::<0, { 2 * Layout::MAX_MODES + 7 }, 0>(f),
                }
            };
            let reference = bits(Isa::Baseline, false);
            for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512] {
                if isa.is_supported() {
                    for fixed_dim in [false, true] {
                        assert_eq!(bits(isa, fixed_dim), reference, "N = {n}, {isa:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn paper_case_step_counts_are_pinned() {
        // The accepted/rejected steps of the adaptive moment solve at the default tolerances
        // (rtol 1e-8, atol 1e-13) over the default 80 s run, with filter_damping_ratio = 0.01:
        // the counts of the old build recorded in tests/data/pins/moments.npz ("<case>.steps",
        // made by tests/data/make_pins.py, when "consistent" meant today's "frozen"). Dense
        // output: the counts do not depend on the output times.
        let opts = Options {
            rtol: DEFAULT_RTOL,
            atol: Atol::Scalar(DEFAULT_ATOL),
            ..Options::default()
        };
        for (n, formulation, pinned) in [
            (1, Formulation::Paper, (3711, 67)),
            (1, Formulation::Frozen, (3592, 39)),
            (2, Formulation::Paper, (3580, 66)),
            (2, Formulation::Frozen, (3611, 20)),
        ] {
            let p = Params {
                mode_count: n,
                formulation,
                filter_damping_ratio: 0.01,
                ..Params::paper()
            };
            let sol = solve(&p, None, None, Output::Steps, &opts, &Cancel::default()).unwrap();
            assert!(sol.failure.is_none());
            assert_eq!(
                (sol.stats.n_accepted, sol.stats.n_rejected),
                pinned,
                "step counts, N = {n}, {formulation:?}"
            );
        }
    }
}
