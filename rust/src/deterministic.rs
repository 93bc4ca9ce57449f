//! The deterministic response to a sway given in time (docs/model §4, §5, §9.4), for any N.
//!
//! State [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, u_M, u̇_M] (2N + 4), from rest.

use crate::error::Result;
use crate::model::{mechanical_rhs_nonlinear, CoefficientHistory};
use crate::ode::OdeState;
use crate::ode::{OdeSystem, Options, Output, RowSolution};
use crate::params::Params;
use crate::problem::Problem;
use crate::solve::{integrate_rows, Cancel};
use nalgebra::{DVector, SVector};
use std::marker::PhantomData;

/// The deterministic N-mode system (N a constant, or 0 for a run-time count), its state held
/// in an `S` (a fixed-size vector of 2N + 4 components for a constant N, so that the stepper's
/// loops over the components have fixed lengths; a `DVector` otherwise).
pub struct Deterministic<'a, const N: usize, S = DVector<f64>> {
    problem: &'a Problem,
    state: PhantomData<S>,
}

impl<'a, const N: usize, S> Deterministic<'a, N, S> {
    /// The system of a validated problem.
    pub fn new(problem: &'a Problem) -> Self {
        Deterministic {
            problem,
            state: PhantomData,
        }
    }
}

impl<const N: usize, S: OdeState> OdeSystem for Deterministic<'_, N, S> {
    type State = S;
    type Workspace = CoefficientHistory;
    fn workspace(&self) -> CoefficientHistory {
        CoefficientHistory::default()
    }
    #[inline]
    fn rhs(&self, history: &mut CoefficientHistory, t: f64, y: &S, dy: &mut S) {
        let pr = self.problem;
        let sway = pr.sway.at(t);
        let done = history.with::<N, _>(&pr.params, pr.kinematics(t), |c| {
            mechanical_rhs_nonlinear::<f64, N>(c.packed(), y.as_slice(), sway, dy.as_mut_slice())
        });
        if done.is_err() {
            // Only reachable for validated parameters if the root finder fails; a NaN
            // derivative makes the integrator stop with a non-finite-state failure.
            dy.as_mut_slice().fill(f64::NAN);
        }
    }
}

/// The right-hand side at one (t, y) (y of length 2N + 4).
pub fn rhs(problem: &Problem, t_s: f64, y: &[f64]) -> Result<Vec<f64>> {
    crate::solve::check_state_len("y", y.len(), problem.layout().dim())?;
    let y = DVector::from_column_slice(y);
    let mut dy = y.clone();
    crate::with_mode_count!(problem.params.mode_count, |N| {
        let system = Deterministic::<N>::new(problem);
        system.rhs(&mut system.workspace(), t_s, &y, &mut dy);
    });
    Ok(dy.iter().copied().collect())
}

/// Solves the deterministic model from rest on [0, duration_s].
pub fn solve(
    p: &Params,
    output: Output,
    options: &Options,
    cancel: &Cancel,
) -> Result<RowSolution> {
    let problem = Problem::new(p)?;
    let dim = problem.layout().dim();
    let stops = problem.breakpoints_in(0.0, p.duration_s);
    // A fixed-size state for the compiled counts (the stepper's loops unroll).
    crate::with_mode_count!(p.mode_count, |N| {
        if N != 0 {
            const DIM: usize = 2 * N + 4;
            integrate_rows(
                &Deterministic::<N, SVector<f64, DIM>>::new(&problem),
                SVector::zeros(),
                p.duration_s,
                (output, options, &stops, cancel),
            )
        } else {
            integrate_rows(
                &Deterministic::<0>::new(&problem),
                DVector::zeros(dim),
                p.duration_s,
                (output, options, &stops, cancel),
            )
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::Atol;

    #[test]
    fn paper_ranges_docs_model_section_4() {
        let opts = Options {
            rtol: 1e-8,
            atol: Atol::Scalar(1e-10),
            ..Options::default()
        };
        let sol = solve(&Params::paper(), Output::Steps, &opts, &Cancel::default()).unwrap();
        assert!(sol.failure.is_none());
        let ext = |i: usize| {
            sol.rows()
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
        // docs/model §9.8: the u_M extreme at N = 1 is −3.5995e-3 m.
        assert!((ulo + 3.5995e-3).abs() < 5e-6, "u_M {ulo} {uhi}");
        assert!(uhi > 0.0 && uhi < 0.6e-3);
        // The accepted/rejected step counts of the paper's case at these tolerances, pinned
        // (they equal SciPy's RK45 on the same equations, README).
        assert_eq!(
            (sol.stats.n_accepted, sol.stats.n_rejected),
            (2676, 62),
            "step counts"
        );
    }

    #[test]
    fn fixed_and_run_time_mode_counts_agree() {
        // The same N through the compiled kernel (with the fixed-size state `solve` runs it
        // with, and with a `DVector`) and through the run-time one: the same bits.
        let p = Params {
            mode_count: 3,
            duration_s: 20.0,
            ..Params::paper()
        };
        let problem = Problem::new(&p).unwrap();
        let (opts, cancel) = (Options::default(), Cancel::default());
        let args = || (Output::Times(vec![5.0, 20.0]), &opts, &[][..], &cancel);
        let fixed = integrate_rows(
            &Deterministic::<3, SVector<f64, 10>>::new(&problem),
            SVector::zeros(),
            20.0,
            args(),
        )
        .unwrap();
        let compiled = integrate_rows(
            &Deterministic::<3>::new(&problem),
            DVector::zeros(10),
            20.0,
            args(),
        )
        .unwrap();
        let run_time = integrate_rows(
            &Deterministic::<0>::new(&problem),
            DVector::zeros(10),
            20.0,
            args(),
        )
        .unwrap();
        assert_eq!((fixed.dim, fixed.t.len()), (10, 2));
        for other in [&compiled, &run_time] {
            assert_eq!(fixed.y, other.y);
            assert_eq!(fixed.stats, other.stats);
        }
        // `solve` (no breakpoints in these 20 s) gives those rows.
        let sol = solve(&p, Output::Times(vec![5.0, 20.0]), &opts, &cancel).unwrap();
        assert_eq!(sol.y, fixed.y);
    }

    #[test]
    fn pinned_step_counts_of_the_old_build() {
        // The accepted/rejected steps at rtol 1e-8, atol 1e-10 over the default 80 s run, as
        // recorded from the old build in tests/data/pins/deterministic.npz ("<case>.steps", made
        // by tests/data/make_pins.py; they were made when "consistent" meant today's "frozen"); the
        // paper's N = 1 case is pinned above.
        let opts = Options {
            rtol: 1e-8,
            atol: Atol::Scalar(1e-10),
            ..Options::default()
        };
        for (n, formulation, pinned) in [
            (1, crate::params::Formulation::Frozen, (1876, 33)),
            (2, crate::params::Formulation::Paper, (2602, 64)),
            (2, crate::params::Formulation::Frozen, (1820, 14)),
        ] {
            let p = Params {
                mode_count: n,
                formulation,
                ..Params::paper()
            };
            let sol = solve(&p, Output::Steps, &opts, &Cancel::default()).unwrap();
            assert!(sol.failure.is_none());
            assert_eq!(
                (sol.stats.n_accepted, sol.stats.n_rejected),
                pinned,
                "step counts, N = {n}, {formulation:?}"
            );
        }
    }
}
