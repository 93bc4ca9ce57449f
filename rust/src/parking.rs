//! The parking map (docs/model §11): the lateral linear system of the car standing still.
//!
//! With V = a = 0 and EA = 0 the stochastic model is linear, dY = A Y dt + b dW, with A the exact
//! Jacobian of the drift (the moment equations' B, state independent) and b the filter's noise
//! column. Its stationary covariance P solves A P + P Aᵀ + b bᵀ = 0 (a Lyapunov equation, solved
//! by the caller). u_M and u̇_M are left out: with EA = 0 the car's vertical motion decouples and
//! is undamped (ü_M = 0), so it has no stationary distribution. The kept state is
//!
//! ```text
//! x = [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, x_f]     (2N + 2 + F)
//! ```
//!
//! with the outputs (rows c with y = cᵀx): the car's deflection relative to the building at its
//! height, v̄_M = Σ U_n(L) q_n, and the TMD stroke z_d − v_M, where z_d is absolute and
//! v_M = v̄_M + W_L v₀ is the car's absolute lateral displacement (docs/model §10.1).

use crate::error::{CablersError, Result};
use crate::model::Coefficients;
use crate::moments::Stochastic;
use crate::params::Params;
use crate::problem::StochasticProblem;
use crate::travel::{Kinematics, Travel};

/// The lateral linear system at rest at one length.
#[derive(Debug, Clone, PartialEq)]
pub struct RestSystem {
    /// Cable length L \[m\].
    pub length_m: f64,
    /// Labels of the kept states (u_M, u̇_M removed).
    pub labels: Vec<String>,
    /// Units of the kept states.
    pub units: Vec<String>,
    /// A, row-major (d × d), d = 2N + 2 + F.
    pub drift: Vec<f64>,
    /// b (d): the noise column.
    pub diffusion: Vec<f64>,
    /// c with v̄_M = cᵀx [m per unit state].
    pub v_bar_m: Vec<f64>,
    /// c with z_d − v_M = z_d − v̄_M − W_L v₀ = cᵀx.
    pub tmd_stroke: Vec<f64>,
    /// c with v₀ = cᵀx (the filter's c₀).
    pub v0: Vec<f64>,
    /// U_n(L) of the kept modes [–].
    pub end_values: Vec<f64>,
    /// W_L [–].
    pub bending_at_car: f64,
}

/// The rest system of `p` (validated with its stochastic rules) at each length of `lengths_m`
/// (each in (0, Z₀)): the parameters' formulation, modes, TMD and sway filter with EA = 0,
/// V = a = 0 and L fixed.
pub fn rest_systems(p: &Params, lengths_m: &[f64]) -> Result<Vec<RestSystem>> {
    StochasticProblem::new(p)?;
    lengths_m.iter().map(|&l| rest_system(p, l)).collect()
}

fn rest_system(p: &Params, length_m: f64) -> Result<RestSystem> {
    if !length_m.is_finite() || length_m <= 0.0 || length_m >= p.building_height_m {
        return Err(CablersError::invalid(
            "lengths_m",
            length_m,
            format!(
                "every length must lie in (0, building_height_m = {})",
                p.building_height_m
            ),
        ));
    }
    let defaults = Params::default();
    let at_rest = Params {
        rope_axial_stiffness_n: 0.0,
        initial_length_m: defaults.initial_length_m,
        speed_m_per_s: defaults.speed_m_per_s,
        acceleration_m_per_s2: defaults.acceleration_m_per_s2,
        travel: Some(Travel::constant_acceleration(length_m, 0.0, 0.0)),
        sway: None,
        ..p.clone()
    };
    let model = Stochastic::new(&at_rest)?;
    let full = model.layout();
    let d = full.dim();
    let (_, jacobian) = model.linearize(0.0, &vec![0.0; d], &vec![0.0; d * d])?;
    let b = model.diffusion();
    let kept: Vec<usize> = (0..d)
        .filter(|&i| i != full.u_m() && i != full.u_m_dot())
        .collect();
    let k = kept.len();
    let mut drift = Vec::with_capacity(k * k);
    for &i in &kept {
        for &j in &kept {
            drift.push(jacobian[i * d + j]);
        }
    }
    let kin = Kinematics {
        length_m,
        speed_m_per_s: 0.0,
        acceleration_m_per_s2: 0.0,
    };
    let c = Coefficients::at(&at_rest, kin)?;
    let filter = &model.problem().filter;
    let labels_full = full.labels(filter.labels());
    let units_full = full.units(filter.units());
    let n = full.n_modes;
    let end_values = c.modes.per_mode(|m| m.end_value);
    let bending = c.modes.bending_at_car;
    let mut v_bar_full = vec![0.0; d];
    for r in 0..n {
        v_bar_full[full.q(r)] = end_values[r];
    }
    let mut stroke_full: Vec<f64> = v_bar_full.iter().map(|x| -x).collect();
    stroke_full[full.z_d()] = 1.0;
    let mut v0_full = vec![0.0; d];
    for (j, c0) in filter.outputs_matrix()[0].iter().enumerate() {
        stroke_full[full.filter(j)] -= bending * c0;
        v0_full[full.filter(j)] = *c0;
    }
    let pick = |v: &[f64]| kept.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    Ok(RestSystem {
        length_m,
        labels: kept.iter().map(|&i| labels_full[i].clone()).collect(),
        units: kept.iter().map(|&i| units_full[i].clone()).collect(),
        drift,
        diffusion: pick(&b),
        v_bar_m: pick(&v_bar_full),
        tmd_stroke: pick(&stroke_full),
        v0: pick(&v0_full),
        end_values,
        bending_at_car: bending,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_system_is_the_linear_drift_without_u_m() {
        let p = Params {
            filter_damping_ratio: 0.01,
            ..Params::default()
        };
        let sys = &rest_systems(&p, &[150.0]).unwrap()[0];
        let n = p.mode_count;
        let d = 2 * n + 2 + 3;
        assert_eq!(sys.labels.len(), d);
        assert!(!sys.labels.iter().any(|l| l.starts_with("u_M")));
        assert_eq!(sys.drift.len(), d * d);
        // Kinematic rows: dq/dt = q̇, dz_d/dt = ż_d.
        assert_eq!(sys.drift[n], 1.0);
        assert_eq!(sys.drift[2 * n * d + 2 * n + 1], 1.0);
        // The drift is the Jacobian of the (linear at EA = 0) drift of the full model at rest.
        let at_rest = Params {
            rope_axial_stiffness_n: 0.0,
            travel: Some(Travel::constant_acceleration(150.0, 0.0, 0.0)),
            ..p.clone()
        };
        let model = Stochastic::new(&at_rest).unwrap();
        let full = model.layout();
        let mut y = vec![0.0; full.dim()];
        y[0] = 0.01;
        y[full.z_d()] = 0.2;
        y[full.filter(1)] = 0.05;
        let c = model.drift(0.0, &y).unwrap();
        let kept: Vec<usize> = (0..full.dim())
            .filter(|&i| i != full.u_m() && i != full.u_m_dot())
            .collect();
        for (a, &i) in kept.iter().enumerate() {
            let ax: f64 = kept
                .iter()
                .enumerate()
                .map(|(b, &j)| sys.drift[a * d + b] * y[j])
                .sum();
            assert!(
                (ax - c[i]).abs() <= 1e-12 * c[i].abs().max(1.0),
                "{i}: {ax} {}",
                c[i]
            );
        }
        // The stroke row: z_d − Σ U q − W_L v₀.
        assert_eq!(sys.tmd_stroke[2 * n], 1.0);
        assert_eq!(sys.tmd_stroke[0], -sys.end_values[0]);
        assert_eq!(sys.tmd_stroke[2 * n + 2], -sys.bending_at_car);
        assert!(rest_systems(&p, &[300.0]).is_err());
    }
}
