//! The deterministic response to harmonic sway v₀ = A₀ sin(Ω₀ t) (MODEL.md §4, §5).

use crate::error::Result;
use crate::model::{mechanical_rhs_nonlinear, CoefficientHistory, Sway};
use crate::ode::{self, OdeSystem, Options, Output, Solution};
use crate::params::Params;
use nalgebra::SVector;

/// Dimension of the deterministic state [q, q̇, z_d, ż_d, u_M, u̇_M].
pub const DIM: usize = 6;
/// The deterministic state.
pub type State = SVector<f64, DIM>;

/// The harmonic sway at the top at time t [s] (§4).
#[inline]
pub fn harmonic_sway(p: &Params, t_s: f64) -> Sway {
    let omega = p.sway_omega_rad_per_s();
    let (s, c) = (omega * t_s).sin_cos();
    let a = p.sway_amplitude_m;
    Sway {
        v0: a * s,
        v0_dot: a * omega * c,
        v0_ddot: -a * omega * omega * s,
    }
}

/// The ODE of §4 with coefficients evaluated at L(t) on every stage.
pub struct Deterministic {
    params: Params,
}

impl Deterministic {
    /// The system for validated parameters.
    pub fn new(params: &Params) -> Result<Self> {
        params.validate()?;
        Ok(Deterministic {
            params: params.clone(),
        })
    }
}

impl OdeSystem for Deterministic {
    type State = State;
    type Workspace = CoefficientHistory;
    fn workspace(&self) -> CoefficientHistory {
        CoefficientHistory::default()
    }
    #[inline]
    fn rhs(&self, history: &mut CoefficientHistory, t: f64, y: &State, dy: &mut State) {
        let p = &self.params;
        let x = [y[0], y[1], y[2], y[3], y[4], y[5]];
        let sway = harmonic_sway(p, t);
        match history.with(p, p.length_m(t), |c| mechanical_rhs_nonlinear(c, &x, sway)) {
            Ok(d) => *dy = State::from(d),
            // Only reachable for parameters that passed validation if the root finder fails;
            // a NaN derivative makes the integrator stop with a non-finite-state failure.
            Err(_) => dy.fill(f64::NAN),
        }
    }
}

/// Solves §4 from the zero state on [0, duration_s].
pub fn solve(p: &Params, output: Output, options: &Options) -> Result<Solution<State>> {
    let system = Deterministic::new(p)?;
    ode::integrate(&system, 0.0, State::zeros(), p.duration_s, output, options)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::Atol;

    #[test]
    fn paper_ranges_model_md_section_4() {
        let opts = Options {
            rtol: 1e-8,
            atol: Atol::Scalar(1e-10),
            ..Options::default()
        };
        let sol = solve(&Params::default(), Output::Steps, &opts).unwrap();
        assert!(sol.failure.is_none());
        let ext = |i: usize| {
            sol.y
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                    (lo.min(y[i]), hi.max(y[i]))
                })
        };
        let (qlo, qhi) = ext(0);
        let (zlo, zhi) = ext(2);
        let (ulo, uhi) = ext(4);
        assert!(
            qhi > 0.045 && qhi < 0.07 && qlo < -0.045 && qlo > -0.07,
            "q {qlo} {qhi}"
        );
        assert!(zhi > 0.17 && zhi < 0.25 && zlo < -0.17, "z_d {zlo} {zhi}");
        // MODEL.md §9.8: the u_M extreme at N = 1 is −3.5995e-3 m.
        assert!((ulo + 3.5995e-3).abs() < 5e-6, "u_M {ulo} {uhi}");
        assert!(uhi > 0.0 && uhi < 0.6e-3);
    }
}
