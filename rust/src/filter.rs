//! The sway as filtered white noise (docs/model §6, eq. 13–14):
//!
//! ```text
//! v̈₀ + 2ζ_fΩ₀v̇₀ + Ω₀²v₀ = X,   Ẋ + αX = α√(2πS₀) ξ(t),   E[ξ(t)ξ(s)] = δ(t − s).
//! ```

use crate::error::{CablersError, Result};
use crate::params::Params;
use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector3};
use std::f64::consts::PI;

/// α [1/s] of eq. 14, which makes the stationary Var\[v₀\] equal A₀²/2 (the harmonic sway's mean
/// square). Requires π S₀ > ζ_f Ω₀³ A₀² ([`Params::validate_stochastic`]).
pub fn alpha(p: &Params) -> Result<f64> {
    p.validate_stochastic()?;
    let a = alpha_unchecked(p);
    let noise = noise_amplitude(p, a);
    if !(a.is_finite() && noise.is_finite()) {
        return Err(CablersError::invalid(
            "filter_damping_ratio",
            p.filter_damping_ratio,
            format!(
                "with noise_intensity_m2_per_s3 = {} gives a non-finite filter pole α = {a} or \
                 noise amplitude α√(2πS₀) = {noise}",
                p.noise_intensity_m2_per_s3
            ),
        ));
    }
    Ok(a)
}

/// eq. 14 without validation, in the cancellation-free form
/// α = Ω₀ r / (ζ_f + √(ζ_f² + r)), r = ζ_fΩ₀³A₀² / (πS₀ − ζ_fΩ₀³A₀²)
/// (algebraically equal to Ω₀(−ζ_f + √(ζ_f² + r))).
pub fn alpha_unchecked(p: &Params) -> f64 {
    let omega = p.sway_omega_rad_per_s();
    let zeta = p.filter_damping_ratio;
    let x = zeta * omega.powi(3) * p.sway_amplitude_m.powi(2);
    let r = x / (PI * p.noise_intensity_m2_per_s3 - x);
    if r == 0.0 {
        return 0.0;
    }
    omega * r / (zeta + (zeta * zeta + r).sqrt())
}

/// Noise amplitude b₉ = α√(2πS₀) [m/s^(5/2)].
pub fn noise_amplitude(p: &Params, alpha: f64) -> f64 {
    alpha * (2.0 * PI * p.noise_intensity_m2_per_s3).sqrt()
}

/// Stationary Var\[v₀\] = πS₀α(α + 2ζ_fΩ₀) / (2ζ_fΩ₀³(Ω₀² + 2ζ_fΩ₀α + α²)) \[m²\] (§6).
pub fn stationary_v0_variance(p: &Params, alpha: f64) -> f64 {
    let omega = p.sway_omega_rad_per_s();
    let zeta = p.filter_damping_ratio;
    PI * p.noise_intensity_m2_per_s3 * alpha * (alpha + 2.0 * zeta * omega)
        / (2.0
            * zeta
            * omega.powi(3)
            * (omega * omega + 2.0 * zeta * omega * alpha + alpha * alpha))
}

/// Drift matrix F of the filter state [v₀, v̇₀, X]: d[v₀, v̇₀, X] = F [v₀, v̇₀, X] dt + g dW.
pub fn drift_matrix(p: &Params, alpha: f64) -> Matrix3<f64> {
    let omega = p.sway_omega_rad_per_s();
    let zeta = p.filter_damping_ratio;
    Matrix3::new(
        0.0,
        1.0,
        0.0,
        -omega * omega,
        -2.0 * zeta * omega,
        1.0,
        0.0,
        0.0,
        -alpha,
    )
}

/// Exact discretisation of the filter over a step τ: F_{k+1} = Φ F_k + L ζ_k, ζ_k ~ N(0, I₃),
/// with Φ = e^{Fτ} and L Lᵀ = ∫₀^τ e^{Fs} g gᵀ e^{Fᵀs} ds (Van Loan 1978).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactStep {
    /// Transition matrix Φ.
    pub transition: Matrix3<f64>,
    /// A square root L of the step's noise covariance (L Lᵀ = Q; zero where Q is singular).
    pub noise_factor: Matrix3<f64>,
    /// The noise covariance Q itself.
    pub noise_covariance: Matrix3<f64>,
}

impl ExactStep {
    /// The discretisation over τ \[s\].
    pub fn new(p: &Params, alpha: f64, tau_s: f64) -> Self {
        let f = drift_matrix(p, alpha);
        let g = Vector3::new(0.0, 0.0, noise_amplitude(p, alpha));
        Self::from_drift(f, g, tau_s)
    }

    /// The exact step over τ \[s\] of ẋ = F x + g ξ (Van Loan).
    pub fn from_drift(f: Matrix3<f64>, g: Vector3<f64>, tau_s: f64) -> Self {
        let mut van_loan = Matrix6::zeros();
        van_loan
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(-f * tau_s));
        van_loan
            .fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(g * g.transpose() * tau_s));
        van_loan
            .fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(f.transpose() * tau_s));
        let e = van_loan.exp();
        let phi_t: Matrix3<f64> = e.fixed_view::<3, 3>(3, 3).into_owned();
        let transition = phi_t.transpose();
        let q = transition * e.fixed_view::<3, 3>(0, 3).into_owned();
        let q = 0.5 * (q + q.transpose());
        let eig = SymmetricEigen::new(q);
        let mut noise_factor = eig.eigenvectors;
        for (j, lam) in eig.eigenvalues.iter().enumerate() {
            let s = lam.max(0.0).sqrt();
            for i in 0..3 {
                noise_factor[(i, j)] *= s;
            }
        }
        ExactStep {
            transition,
            noise_factor,
            noise_covariance: q,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_gives_the_harmonic_mean_square() {
        for zeta in [0.05, 0.01, 0.005, 0.001] {
            let p = Params {
                filter_damping_ratio: zeta,
                ..Params::paper()
            };
            let a = alpha(&p).unwrap();
            let var = stationary_v0_variance(&p, a);
            assert!(
                (var / (0.5 * p.sway_amplitude_m.powi(2)) - 1.0).abs() < 1e-12,
                "{zeta}: {var}"
            );
        }
    }

    #[test]
    fn exact_step_matches_fine_integration() {
        // Q(τ) by summing e^{Fs} g gᵀ e^{Fᵀs} with a fine midpoint rule.
        let p = Params {
            filter_damping_ratio: 0.05,
            ..Params::paper()
        };
        let a = alpha(&p).unwrap();
        let tau = 0.3;
        let step = ExactStep::new(&p, a, tau);
        let f = drift_matrix(&p, a);
        let g = Vector3::new(0.0, 0.0, noise_amplitude(&p, a));
        let n = 4000;
        let ds = tau / n as f64;
        let mut q = Matrix3::zeros();
        for k in 0..n {
            let e = (f * ((k as f64 + 0.5) * ds)).exp() * g;
            q += e * e.transpose() * ds;
        }
        assert!((step.noise_covariance - q).norm() < 1e-6 * q.norm());
        assert!((step.noise_factor * step.noise_factor.transpose() - q).norm() < 1e-6 * q.norm());
        assert!((step.transition - (f * tau).exp()).norm() < 1e-13);
    }
}
