//! The 9-state Itô system (MODEL.md §6) and its equivalent (Gaussian) linearization (§7).
//!
//! State Y = [q, q̇, z_d, ż_d, u_M, u̇_M, v₀, v̇₀, X]; dY = c(Y, t) dt + b dW. With Y ~ N(μ, Σ):
//!
//! ```text
//! μ̇ = E[c(Y)],   Σ̇ = BΣ + ΣBᵀ + b bᵀ,   B = E[∂c/∂Y]   (eq. 30)
//! ```
//!
//! The drift is a cubic polynomial, so E[c] and B are exact Gaussian moments (no sampling). The
//! only nonlinear terms are the stretching forces EA ε (C q − w U v₀) and EA ε; everything else is
//! the linear part of [`crate::model::accelerations`], evaluated at μ.

use crate::error::{CablersError, Result};
use crate::filter;
use crate::model::{mechanical_rhs, CoefficientHistory, Coefficients, StretchForces, Sway};
use crate::ode::{self, FailureKind, OdeSystem, Options, Output, Solution};
use crate::params::Params;
use crate::real::{Dual, Real};
use nalgebra::{SMatrix, SVector};

/// Dimension of the stochastic state.
pub const DIM: usize = 9;
/// The stochastic state Y.
pub type State = SVector<f64, DIM>;
/// A 9 × 9 matrix (covariance, Jacobian).
pub type Matrix = SMatrix<f64, DIM, DIM>;
/// Number of distinct covariance entries (upper triangle).
pub const COV_PACKED: usize = DIM * (DIM + 1) / 2;
/// Dimension of the moment state: 9 means and the 45 distinct covariances.
pub const MOMENT_DIM: usize = DIM + COV_PACKED;
/// The moment state [μ, Σ₀₀, Σ₀₁, …, Σ₀₈, Σ₁₁, …, Σ₈₈] (upper triangle, row by row).
pub type MomentState = SVector<f64, MOMENT_DIM>;

/// Names of the state components in MODEL.md §6 order.
pub const STATE_LABELS: [&str; DIM] = [
    "q", "q_dot", "z_d", "z_d_dot", "u_M", "u_M_dot", "v0", "v0_dot", "X",
];

/// Indices into Y.
pub mod idx {
    /// Modal coordinate q.
    pub const Q: usize = 0;
    /// TMD displacement z_d.
    pub const Z_D: usize = 2;
    /// Car's vertical displacement u_M.
    pub const U_M: usize = 4;
    /// Sway at the top v₀.
    pub const V0: usize = 6;
    /// Sway velocity v̇₀.
    pub const V0_DOT: usize = 7;
    /// Filter input X.
    pub const X: usize = 8;
}

/// The stochastic model: validated parameters and the filter constants.
#[derive(Debug)]
pub struct Stochastic {
    params: Params,
    omega0: f64,
    alpha: f64,
    noise: f64,
}

/// E[c] and B = E[∂c/∂Y] at one (t, μ, Σ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearization {
    /// E[c(Y)].
    pub expected_drift: State,
    /// B = E[∂c/∂Y].
    pub jacobian: Matrix,
}

impl Stochastic {
    /// The model for parameters that pass [`Params::validate_stochastic`].
    pub fn new(p: &Params) -> Result<Self> {
        let alpha = filter::alpha(p)?;
        Ok(Stochastic {
            params: p.clone(),
            omega0: p.sway_omega_rad_per_s(),
            alpha,
            noise: filter::noise_amplitude(p, alpha),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// α of eq. 14 [1/s].
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// The coefficients at time t.
    pub fn coefficients(&self, t_s: f64) -> Result<Coefficients> {
        Coefficients::at(&self.params, self.params.length_m(t_s))
    }

    /// The diffusion vector b = [0, …, 0, α√(2πS₀)].
    pub fn diffusion(&self) -> State {
        let mut b = State::zeros();
        b[idx::X] = self.noise;
        b
    }

    /// The drift c(Y) with the stretching forces supplied (eq. 17): the linear part at `y`
    /// plus `stretch`.
    #[inline]
    pub fn drift_with(&self, c: &Coefficients, y: &State, stretch: StretchForces) -> State {
        State::from(self.drift_generic(c, &std::array::from_fn(|i| y[i]), stretch))
    }

    /// The drift of eq. 17 in any [`Real`] arithmetic (f64 for values; [`Dual`] for the value and
    /// the Jacobian in one pass).
    #[inline(always)]
    fn drift_generic<T: Real>(
        &self,
        c: &Coefficients,
        y: &[T; DIM],
        stretch: StretchForces<T>,
    ) -> [T; DIM] {
        let zeta = self.params.filter_damping_ratio;
        let w = self.omega0;
        let v0_ddot = y[idx::X] - y[idx::V0_DOT] * (2.0 * zeta * w) - y[idx::V0] * (w * w);
        let sway = Sway {
            v0: y[idx::V0],
            v0_dot: y[idx::V0_DOT],
            v0_ddot,
        };
        let x = [y[0], y[1], y[2], y[3], y[4], y[5]];
        let m = mechanical_rhs(c, &x, sway, stretch);
        [
            m[0],
            m[1],
            m[2],
            m[3],
            m[4],
            m[5],
            sway.v0_dot,
            v0_ddot,
            y[idx::X] * (-self.alpha),
        ]
    }

    /// The nonlinear drift c(Y, t) of eq. 17.
    pub fn drift(&self, t_s: f64, y: &State) -> Result<State> {
        let c = self.coefficients(t_s)?;
        Ok(self.drift_with(&c, y, c.stretch_forces(y[idx::Q], y[idx::U_M], y[idx::V0])))
    }

    /// E[c] and B for Y ~ N(μ, Σ) at time t (§7).
    pub fn linearize(&self, t_s: f64, mean: &State, cov: &Matrix) -> Result<Linearization> {
        Ok(self.linearize_with(&self.coefficients(t_s)?, mean, cov))
    }

    /// E[c] (values) and the rows of B (gradients) as the duals of one drift evaluation.
    ///
    /// With z = (q, v₀), S = [[s_qq, s_qv], [s_qv, s_vv]], G = (C, −wU), ε = u/L + ½ zᵀSz
    /// (MODEL.md §9.6 for N = 1):
    /// E[ε] = μ_u/L + ½(μ_zᵀSμ_z + tr SΣ_zz),  E[ε Gz] = E[ε] Gμ_z + G Σ_zu/L + G Σ_zz S μ_z,
    /// ∂E[ε Gz]/∂μ_z = Gμ_z (Sμ_z)ᵀ + E[ε] G + G Σ_zz S,  ∂E[ε Gz]/∂μ_u = Gμ_z/L,
    /// ∂E[ε]/∂μ_z = Sμ_z,  ∂E[ε]/∂μ_u = 1/L.
    #[inline(always)]
    fn linearized_rows(
        &self,
        c: &Coefficients,
        mean: &State,
        sigma: &[[f64; DIM]; DIM],
    ) -> [Dual<DIM>; DIM] {
        use idx::{Q, U_M, V0};
        let [sqq, sqv, svv] = c.strain;
        let l = c.length_m;
        let ea = c.axial_stiffness_n;
        let g = [c.c_per_m, -c.w_per_m * c.end_value];
        let mz = [mean[Q], mean[V0]];
        let s_mz = [sqq * mz[0] + sqv * mz[1], sqv * mz[0] + svv * mz[1]];
        // Σ by columns: Σ_ij = sigma[j][i].
        let (szz_qq, szz_qv, szz_vv) = (sigma[Q][Q], sigma[V0][Q], sigma[V0][V0]);
        let tr_s_szz = sqq * szz_qq + 2.0 * sqv * szz_qv + svv * szz_vv;
        let e_strain = mean[U_M] / l + 0.5 * (mz[0] * s_mz[0] + mz[1] * s_mz[1] + tr_s_szz);
        let g_mz = g[0] * mz[0] + g[1] * mz[1];
        // G Σ_zz (row vector) and G Σ_zz S μ_z, G Σ_zz S.
        let g_szz = [g[0] * szz_qq + g[1] * szz_qv, g[0] * szz_qv + g[1] * szz_vv];
        let g_szz_s = [
            g_szz[0] * sqq + g_szz[1] * sqv,
            g_szz[0] * sqv + g_szz[1] * svv,
        ];
        let g_szu = g[0] * sigma[U_M][Q] + g[1] * sigma[U_M][V0];
        let e_modal = e_strain * g_mz + g_szu / l + g_szz_s[0] * mz[0] + g_szz_s[1] * mz[1];
        // The expected stretching forces as duals: value and gradient in (q, v₀, u_M).
        let d_modal_dz = [
            g_mz * s_mz[0] + e_strain * g[0] + g_szz_s[0],
            g_mz * s_mz[1] + e_strain * g[1] + g_szz_s[1],
        ];
        let mut modal = Dual::<DIM>::splat(ea * e_modal);
        modal.d[Q] = ea * d_modal_dz[0];
        modal.d[V0] = ea * d_modal_dz[1];
        modal.d[U_M] = ea * g_mz / l;
        let mut axial = Dual::<DIM>::splat(ea * e_strain);
        axial.d[Q] = ea * s_mz[0];
        axial.d[V0] = ea * s_mz[1];
        axial.d[U_M] = ea / l;
        // One pass of the drift in dual numbers gives E[c] (values) and B (gradients): the
        // Jacobian of the linear part from the equations themselves plus the gradients of the
        // expected stretching forces.
        let y: [Dual<DIM>; DIM] = std::array::from_fn(|j| Dual::variable(mean[j], j));
        self.drift_generic(
            c,
            &y,
            StretchForces {
                modal_n: modal,
                axial_n: axial,
            },
        )
    }

    /// [`Stochastic::linearize`] with the coefficients supplied.
    #[inline]
    pub fn linearize_with(&self, c: &Coefficients, mean: &State, cov: &Matrix) -> Linearization {
        let sigma = std::array::from_fn(|j| std::array::from_fn(|i| cov[(i, j)]));
        let rows = self.linearized_rows(c, mean, &sigma);
        Linearization {
            expected_drift: State::from_fn(|i, _| rows[i].v),
            jacobian: Matrix::from_fn(|i, j| rows[i].d[j]),
        }
    }

    /// The moment right-hand side (μ̇, Σ̇) at time t (eq. 30; the same kernel as the solver's).
    pub fn moment_rhs(&self, t_s: f64, mean: &State, cov: &Matrix) -> Result<(State, Matrix)> {
        let c = self.coefficients(t_s)?;
        let mut dy = MomentState::zeros();
        self.moment_derivative(&c, &pack(mean, cov), &mut dy);
        Ok(unpack(&dy))
    }

    /// The moment right-hand side on the packed state: μ̇ = E[c], Σ̇ = BΣ + ΣBᵀ + b bᵀ (eq. 30).
    ///
    /// With Q = ΣBᵀ, Σ̇ = Q + Qᵀ + b bᵀ and column i of Q is Σ_k B_ik Σ_:,k (Σ symmetric). The
    /// kinematic rows of B (i = 0, 2, 4, 6: ẋ = velocity) make column i of Q the column i + 1 of
    /// Σ, the filter row (8) makes it B₈₈ Σ_:,8; only the acceleration rows 1, 3, 5, 7 are general
    /// (20 of their 36 entries are nonzero; the zeros are skipped), each a sum of 9-wide axpys
    /// over contiguous columns of Σ. About 180 multiply-adds and 45 additions, against 1458 for
    /// the dense BΣ + ΣBᵀ (the structure is tested against the dense product).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // (i, j) and (j, i) index the same pair
    pub fn moment_derivative(&self, c: &Coefficients, y: &MomentState, dy: &mut MomentState) {
        let mut mean = State::zeros();
        mean.copy_from(&y.fixed_rows::<DIM>(0));
        // Σ as columns (= rows, Σ symmetric).
        let mut sigma = [[0.0; DIM]; DIM];
        let mut k = DIM;
        for i in 0..DIM {
            for j in i..DIM {
                sigma[i][j] = y[k];
                sigma[j][i] = y[k];
                k += 1;
            }
        }
        let rows = self.linearized_rows(c, &mean, &sigma);
        for i in 0..DIM {
            dy[i] = rows[i].v;
        }
        let mut accel = [[0.0; DIM]; 4];
        for (col, row) in accel.iter_mut().zip([1, 3, 5, 7]) {
            for (k, &b) in rows[row].d.iter().enumerate() {
                if b != 0.0 {
                    for (x, s) in col.iter_mut().zip(&sigma[k]) {
                        *x += b * s;
                    }
                }
            }
        }
        let filter = sigma[idx::X].map(|s| rows[idx::X].d[idx::X] * s);
        let q: [&[f64; DIM]; DIM] = [
            &sigma[1], &accel[0], &sigma[3], &accel[1], &sigma[5], &accel[2], &sigma[7], &accel[3],
            &filter,
        ];
        let mut k = DIM;
        for i in 0..DIM {
            for j in i..DIM {
                dy[k] = q[j][i] + q[i][j];
                k += 1;
            }
        }
        dy[MOMENT_DIM - 1] += self.noise * self.noise;
    }

    /// The harmonic sway's initial state (§7): μ(0) = [0, …, 0, v̇₀ = A₀Ω₀, 0], Σ(0) = 0.
    pub fn initial_mean(&self) -> State {
        let mut m = State::zeros();
        m[idx::V0_DOT] = self.params.sway_amplitude_m * self.omega0;
        m
    }
}

/// The packed layout of a symmetric d × d matrix: its upper triangle (i ≤ j) row by row; the
/// k-th pair is stored at offset d + k of a moment state (after the d means). `pack`, `unpack`
/// and the kernels (here and in `multimode`) write it as plain nested loops, which the compiler
/// unrolls (this iterator in the moment kernel cost a third more instructions per solve); the
/// conversion to NumPy uses this. Equal to [`pack`]'s order (tested).
pub fn upper_triangle(d: usize) -> impl Iterator<Item = (usize, usize)> {
    (0..d).flat_map(move |i| (i..d).map(move |j| (i, j)))
}

/// Packs (μ, Σ) into the moment state (upper triangle of Σ, row by row).
pub fn pack(mean: &State, cov: &Matrix) -> MomentState {
    let mut y = MomentState::zeros();
    y.fixed_rows_mut::<DIM>(0).copy_from(mean);
    let mut k = DIM;
    for i in 0..DIM {
        for j in i..DIM {
            y[k] = cov[(i, j)];
            k += 1;
        }
    }
    y
}

/// Unpacks the moment state into (μ, Σ); Σ is exactly symmetric.
pub fn unpack(y: &MomentState) -> (State, Matrix) {
    let mean: State = y.fixed_rows::<DIM>(0).into_owned();
    let mut cov = Matrix::zeros();
    let mut k = DIM;
    for i in 0..DIM {
        for j in i..DIM {
            cov[(i, j)] = y[k];
            cov[(j, i)] = y[k];
            k += 1;
        }
    }
    (mean, cov)
}

/// The moment equations as an ODE on the packed state, with a positive-semi-definiteness check
/// after every accepted step.
pub struct MomentSystem {
    model: Stochastic,
    /// Variances below this are treated as zero by the PSD check [unit²].
    variance_floor: f64,
    /// Allowed negative eigenvalue of the correlation matrix.
    psd_tolerance: f64,
    /// Accepted steps so far (for the check interval).
    accepted: std::sync::atomic::AtomicUsize,
}

/// The covariance is checked for positive semi-definiteness every this many accepted steps.
pub const PSD_CHECK_INTERVAL: usize = 8;

/// Relative slack of the positive-semi-definiteness check (see [`psd_check`]).
pub const PSD_TOLERANCE: f64 = 1e-6;

impl MomentSystem {
    /// The model.
    pub fn model(&self) -> &Stochastic {
        &self.model
    }

    /// The moment ODE for the model; `variance_floor` is the absolute tolerance of the variances.
    pub fn new(model: Stochastic, variance_floor: f64) -> Self {
        MomentSystem {
            model,
            variance_floor,
            psd_tolerance: PSD_TOLERANCE,
            accepted: std::sync::atomic::AtomicUsize::new(0),
        }
    }
}

impl OdeSystem for MomentSystem {
    type State = MomentState;
    type Workspace = CoefficientHistory;

    fn workspace(&self) -> CoefficientHistory {
        CoefficientHistory::default()
    }

    #[inline]
    fn rhs(&self, history: &mut CoefficientHistory, t: f64, y: &MomentState, dy: &mut MomentState) {
        let model = &self.model;
        let length = model.params.length_m(t);
        if history
            .with(&model.params, length, |c| model.moment_derivative(c, y, dy))
            .is_err()
        {
            dy.fill(f64::NAN);
        }
    }

    fn check(&self, _t: f64, y: &MomentState) -> Result<(), FailureKind> {
        // Every PSD_CHECK_INTERVAL-th accepted step (a loss of definiteness grows, it does not
        // come and go within a few steps); the Cholesky factorisation would otherwise cost a
        // tenth of the solve.
        let n = self
            .accepted
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if !n.is_multiple_of(PSD_CHECK_INTERVAL) {
            return Ok(());
        }
        let (_, cov) = unpack(y);
        psd_check(&cov, self.variance_floor, self.psd_tolerance)
    }
}

/// Checks that Σ is positive semi-definite within its integration tolerance: Σ + diag(τ) must
/// have a Cholesky factor, with τᵢ = 10·floor + tolerance·Σᵢᵢ (+ the smallest normal f64, so an
/// exactly zero Σ passes; `floor` is the absolute tolerance
/// of the covariances). Near-singular covariances (the state starts deterministic and the noise
/// enters one component) are PSD only to within the integration error, which this slack admits;
/// a genuine loss of definiteness is far larger. The error reports the smallest eigenvalue of
/// D^(−1/2) Σ D^(−1/2), D = diag(Σᵢᵢ + 10·floor).
pub fn psd_check(cov: &Matrix, floor: f64, tolerance: f64) -> Result<(), FailureKind> {
    let mut work = [0.0; DIM * DIM];
    psd_check_slice(cov.as_slice(), DIM, floor, tolerance, &mut work)
}

/// [`psd_check`] for a covariance of any dimension.
pub fn psd_check_dyn(
    cov: &nalgebra::DMatrix<f64>,
    floor: f64,
    tolerance: f64,
) -> Result<(), FailureKind> {
    let d = cov.nrows();
    let mut work = vec![0.0; d * d];
    psd_check_slice(cov.as_slice(), d, floor, tolerance, &mut work)
}

/// The check on a symmetric d × d matrix stored in `cov` (either order); `work` holds d² values.
fn psd_check_slice(
    cov: &[f64],
    d: usize,
    floor: f64,
    tolerance: f64,
    work: &mut [f64],
) -> Result<(), FailureKind> {
    if cov.iter().any(|x| !x.is_finite()) {
        return Err(FailureKind::NonFinite);
    }
    let slack = |i: usize| 10.0 * floor + tolerance * cov[i * d + i].abs() + f64::MIN_POSITIVE;
    // In-place Cholesky of Σ + diag(τ) (lower triangle, row-major); fails on a non-positive pivot.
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
        .map(|i| 1.0 / (cov[i * d + i].max(0.0) + 10.0 * floor).sqrt())
        .collect();
    let normalised = nalgebra::DMatrix::from_fn(d, d, |i, j| cov[i * d + j] * scale[i] * scale[j]);
    let min_eigenvalue = nalgebra::SymmetricEigen::new(normalised).eigenvalues.min();
    Err(FailureKind::NotPositiveSemidefinite {
        min_eigenvalue,
        tolerance,
    })
}

/// Default relative tolerance of [`solve`].
pub const DEFAULT_RTOL: f64 = 1e-8;
/// Default absolute tolerance of [`solve`]: resolves covariances of order 1e-9 to ~1e-4.
pub const DEFAULT_ATOL: f64 = 1e-13;

/// Integrates the moment equations on [0, duration_s] from (mean0, cov0); `None` means §7's
/// initial state.
pub fn solve(
    p: &Params,
    mean0: Option<State>,
    cov0: Option<Matrix>,
    output: Output,
    options: &Options,
) -> Result<Solution<MomentState>> {
    let model = Stochastic::new(p)?;
    let mean0 = mean0.unwrap_or_else(|| model.initial_mean());
    let cov0 = cov0.unwrap_or_else(Matrix::zeros);
    check_initial(&mean0, &cov0)?;
    let floor = match &options.atol {
        ode::Atol::Scalar(a) => *a,
        ode::Atol::PerComponent(v) => v[DIM..].iter().copied().fold(0.0, f64::max),
    };
    let system = MomentSystem::new(model, floor);
    ode::integrate(
        &system,
        0.0,
        pack(&mean0, &cov0),
        p.duration_s,
        output,
        options,
    )
}

/// Checks an initial mean and covariance: finite, Σ symmetric and positive semi-definite.
pub fn check_initial(mean0: &State, cov0: &Matrix) -> Result<()> {
    check_initial_dyn(
        &nalgebra::DVector::from_fn(DIM, |i, _| mean0[i]),
        &nalgebra::DMatrix::from_fn(DIM, DIM, |i, j| cov0[(i, j)]),
    )
}

/// [`check_initial`] for any dimension.
pub fn check_initial_dyn(
    mean0: &nalgebra::DVector<f64>,
    cov0: &nalgebra::DMatrix<f64>,
) -> Result<()> {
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
    let asym = (cov0 - cov0.transpose()).abs().max();
    if asym > 1e-12 * cov0.abs().max() {
        return Err(CablersError::invalid(
            "cov0",
            format!("asymmetry {asym:e}"),
            "must be symmetric",
        ));
    }
    if cov0.abs().max() > 0.0 {
        let min = nalgebra::SymmetricEigen::new(cov0.clone())
            .eigenvalues
            .min();
        if min < -1e-12 * cov0.abs().max() {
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

    fn random_gaussian(seed: u64) -> (State, Matrix) {
        let mut rng = crate::rng::Xoshiro256pp::seed_from(seed, 0);
        let mean = State::from_fn(|i, _| 0.01 * rng.normal() * (1.0 + i as f64));
        let a = Matrix::from_fn(|_, _| 0.01 * rng.normal());
        (mean, a * a.transpose())
    }

    #[test]
    fn jacobian_is_the_derivative_of_the_expected_drift() {
        let p = Params {
            sway_amplitude_m: 0.5,
            ..Params::default()
        };
        let model = Stochastic::new(&p).unwrap();
        for seed in 0..5 {
            let (mean, cov) = random_gaussian(seed);
            let lin = model.linearize(30.0, &mean, &cov).unwrap();
            for j in 0..DIM {
                let h = 1e-6;
                let mut up = mean;
                up[j] += h;
                let mut down = mean;
                down[j] -= h;
                let fd = (model.linearize(30.0, &up, &cov).unwrap().expected_drift
                    - model.linearize(30.0, &down, &cov).unwrap().expected_drift)
                    / (2.0 * h);
                for i in 0..DIM {
                    let scale = lin.jacobian[(i, j)].abs().max(1e-6);
                    assert!(
                        (fd[i] - lin.jacobian[(i, j)]).abs() < 1e-6 * scale,
                        "B[{i},{j}] = {} vs fd {}",
                        lin.jacobian[(i, j)],
                        fd[i]
                    );
                }
            }
        }
    }

    #[test]
    fn zero_covariance_gives_the_drift() {
        let model = Stochastic::new(&Params::default()).unwrap();
        let (mean, _) = random_gaussian(9);
        let lin = model.linearize(10.0, &mean, &Matrix::zeros()).unwrap();
        let c = model.drift(10.0, &mean).unwrap();
        assert!((lin.expected_drift - c).norm() <= 1e-14 * c.norm());
    }

    #[test]
    fn structured_kernel_equals_the_dense_moment_equations() {
        // μ̇ = E[c], Σ̇ = BΣ + ΣBᵀ + bbᵀ with the dense 9 × 9 products, for both formulations,
        // before, at and after the resonance.
        for formulation in [Formulation::Paper, Formulation::Consistent] {
            let p = Params {
                formulation,
                ..Params::default()
            };
            let model = Stochastic::new(&p).unwrap();
            let b = model.diffusion();
            for (seed, t) in [(0, 5.0), (1, 20.0), (2, 40.0), (3, 70.0)] {
                let (mean, cov) = random_gaussian(seed);
                let lin = model.linearize(t, &mean, &cov).unwrap();
                let dense = lin.jacobian * cov + cov * lin.jacobian.transpose() + b * b.transpose();
                let (dm, dc) = model.moment_rhs(t, &mean, &cov).unwrap();
                // The drift is the one of `linearize`, to round-off.
                let drift_scale = lin.expected_drift.abs().max();
                assert!((dm - lin.expected_drift).abs().max() <= 1e-14 * drift_scale);
                let scale = dense.abs().max();
                assert!((dense - dc).abs().max() <= 1e-14 * scale, "t = {t}");
                assert_eq!(dc, dc.transpose());
            }
        }
    }

    #[test]
    fn packed_layout_is_the_upper_triangle_row_by_row() {
        let (mean, cov) = random_gaussian(5);
        let y = pack(&mean, &cov);
        for (k, (i, j)) in upper_triangle(DIM).enumerate() {
            assert_eq!(y[DIM + k], cov[(i, j)]);
        }
        assert_eq!(upper_triangle(DIM).count(), COV_PACKED);
    }

    #[test]
    fn pack_round_trip() {
        let (mean, cov) = random_gaussian(3);
        let (m2, c2) = unpack(&pack(&mean, &cov));
        assert_eq!(mean, m2);
        assert_eq!(cov, c2);
    }

    #[test]
    fn psd_check_flags_an_indefinite_matrix() {
        let (_, mut cov) = random_gaussian(4);
        assert!(psd_check(&cov, 1e-15, PSD_TOLERANCE).is_ok());
        assert!(psd_check(&Matrix::zeros(), 0.0, PSD_TOLERANCE).is_ok());
        cov[(0, 1)] = 2.0 * (cov[(0, 0)] * cov[(1, 1)]).sqrt();
        cov[(1, 0)] = cov[(0, 1)];
        assert!(psd_check(&cov, 1e-15, PSD_TOLERANCE).is_err());
    }
}
