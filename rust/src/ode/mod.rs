//! An adaptive Dormand–Prince 5(4) integrator with dense output, generic over the state.
//!
//! The method, error norm, initial step selection and step-size controller follow Hairer,
//! Nørsett & Wanner, *Solving ODEs I* (II.4, II.5), with the constants SciPy's `RK45` uses, so
//! that step counts are directly comparable with `scipy.integrate.solve_ivp(method="RK45")`.

mod dopri5;

pub use dopri5::{Dopri5, Progress};

use crate::error::{CablersError, Result};
use nalgebra::{DVector, SVector};

/// A state the integrator can advance: a flat vector of `f64`.
pub trait OdeState: Clone + Send {
    /// The components.
    fn as_slice(&self) -> &[f64];
    /// The components, mutably.
    fn as_mut_slice(&mut self) -> &mut [f64];
}

impl<const D: usize> OdeState for SVector<f64, D> {
    #[inline]
    fn as_slice(&self) -> &[f64] {
        nalgebra::Matrix::as_slice(self)
    }
    #[inline]
    fn as_mut_slice(&mut self) -> &mut [f64] {
        nalgebra::Matrix::as_mut_slice(self)
    }
}

impl OdeState for DVector<f64> {
    fn as_slice(&self) -> &[f64] {
        nalgebra::Matrix::as_slice(self)
    }
    fn as_mut_slice(&mut self) -> &mut [f64] {
        nalgebra::Matrix::as_mut_slice(self)
    }
}

/// An ODE y′ = f(t, y).
pub trait OdeSystem {
    /// The state type.
    type State: OdeState;
    /// Scratch state of one integration that the right-hand side may update (e.g. the history
    /// a root search starts from), owned by the integrator, so that the system itself is shared
    /// and needs no locks. `()` for none.
    type Workspace: Send;
    /// A fresh workspace for one integration.
    fn workspace(&self) -> Self::Workspace;
    /// Writes f(t, y) into `dy`.
    fn rhs(&self, ws: &mut Self::Workspace, t: f64, y: &Self::State, dy: &mut Self::State);
    /// Called after each accepted step; an error stops the integration there
    /// (e.g. a covariance that lost positive semi-definiteness).
    fn check(&self, _t: f64, _y: &Self::State) -> Result<(), FailureKind> {
        Ok(())
    }
}

/// Absolute tolerance: one value for all components or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Atol {
    /// The same for every component.
    Scalar(f64),
    /// One per component (length = state dimension).
    PerComponent(Vec<f64>),
}

impl Atol {
    #[inline]
    fn get(&self, i: usize) -> f64 {
        match self {
            Atol::Scalar(a) => *a,
            Atol::PerComponent(v) => v[i],
        }
    }
}

/// Options of the integrator; every default is stated and cited.
///
/// ```text
/// rtol        > 0, ≥ 100 ε                relative tolerance (default 1e-6)
/// atol        ≥ 0 (scalar or per comp.)   absolute tolerance (default 1e-9)
/// max_steps   ≥ 1                         accepted + rejected steps (default 100 000)
/// first_step  > 0 or None                 None: Hairer's starting-step algorithm (II.4)
/// max_step    > 0                         default ∞
/// safety      (0, 1)                      0.9   (SciPy RK45; dopri5.f uses 0.9)
/// min_factor  (0, 1)                      0.2   (SciPy RK45; dopri5.f 1/fac1 = 0.2)
/// max_factor  > 1                         10    (SciPy RK45; dopri5.f 1/fac2 = 10)
/// beta        [0, 0.2)                    0: elementary controller h ∝ err^(−1/5) (SciPy);
///                                         0.04: Gustafsson's PI controller of dopri5.f
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: Atol,
    /// Maximum number of step attempts.
    pub max_steps: usize,
    /// Initial step [same unit as t]; `None` selects it automatically.
    pub first_step: Option<f64>,
    /// Largest step allowed.
    pub max_step: f64,
    /// Safety factor of the controller.
    pub safety: f64,
    /// Smallest step-size factor after a step.
    pub min_factor: f64,
    /// Largest step-size factor after a step.
    pub max_factor: f64,
    /// PI-controller exponent on the previous error (0 = elementary controller).
    pub beta: f64,
    /// Largest number of values (times × state size) the output may hold; an output of every
    /// accepted step stops with [`FailureKind::OutputLimit`] before it grows past it.
    pub max_output_values: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-6,
            atol: Atol::Scalar(1e-9),
            max_steps: 100_000,
            first_step: None,
            max_step: f64::INFINITY,
            safety: 0.9,
            min_factor: 0.2,
            max_factor: 10.0,
            beta: 0.0,
            max_output_values: usize::MAX,
        }
    }
}

impl Options {
    /// Checks every range in the table above for a state of dimension `dim`.
    pub fn validate(&self, dim: usize) -> Result<()> {
        if !(self.rtol.is_finite() && self.rtol >= 100.0 * f64::EPSILON) {
            return Err(CablersError::invalid(
                "rtol",
                self.rtol,
                format!("must be finite and ≥ 100 ε = {:.3e}", 100.0 * f64::EPSILON),
            ));
        }
        match &self.atol {
            Atol::Scalar(a) => {
                if !(a.is_finite() && *a >= 0.0) {
                    return Err(CablersError::invalid("atol", a, "must be finite and ≥ 0"));
                }
            }
            Atol::PerComponent(v) => {
                if v.len() != dim {
                    return Err(CablersError::invalid(
                        "atol",
                        format!("array of length {}", v.len()),
                        format!("must be a scalar or have one entry per state component ({dim})"),
                    ));
                }
                if let Some(a) = v.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
                    return Err(CablersError::invalid(
                        "atol",
                        a,
                        "entries must be finite and ≥ 0",
                    ));
                }
            }
        }
        if self.max_steps == 0 {
            return Err(CablersError::invalid("max_steps", 0, "must be ≥ 1"));
        }
        if let Some(h) = self.first_step {
            if !(h.is_finite() && h > 0.0) {
                return Err(CablersError::invalid(
                    "first_step",
                    h,
                    "must be finite and > 0",
                ));
            }
        }
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return Err(CablersError::invalid(
                "max_step",
                self.max_step,
                "must be > 0",
            ));
        }
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return Err(CablersError::invalid(
                "safety",
                self.safety,
                "must lie in (0, 1)",
            ));
        }
        if !(self.min_factor > 0.0 && self.min_factor < 1.0) {
            return Err(CablersError::invalid(
                "min_factor",
                self.min_factor,
                "must lie in (0, 1)",
            ));
        }
        if !(self.max_factor > 1.0 && self.max_factor.is_finite()) {
            return Err(CablersError::invalid(
                "max_factor",
                self.max_factor,
                "must be finite and > 1",
            ));
        }
        if !(self.beta >= 0.0 && self.beta < 0.2) {
            return Err(CablersError::invalid(
                "beta",
                self.beta,
                "must lie in [0, 0.2)",
            ));
        }
        Ok(())
    }
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub n_rhs_evals: usize,
    /// Accepted steps.
    pub n_accepted: usize,
    /// Rejected steps.
    pub n_rejected: usize,
}

/// Why an integration stopped early.
#[derive(Debug, Clone, PartialEq)]
pub enum FailureKind {
    /// The step size fell below 10 ulp of t.
    StepSizeUnderflow {
        /// Step size at failure.
        h: f64,
    },
    /// More than `max_steps` step attempts.
    MaxStepsExceeded {
        /// The limit.
        max_steps: usize,
    },
    /// The state or its error estimate became NaN or infinite.
    NonFinite,
    /// The output of every accepted step would grow past `max_output_values`, or memory for it
    /// could not be had.
    OutputLimit {
        /// The limit (values).
        max_values: usize,
    },
    /// A covariance lost positive semi-definiteness beyond the stated tolerance.
    NotPositiveSemidefinite {
        /// Smallest eigenvalue of the correlation matrix.
        min_eigenvalue: f64,
        /// The tolerance it broke.
        tolerance: f64,
    },
}

/// An integration failure at time `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// The cause.
    pub kind: FailureKind,
    /// Time reached \[s\].
    pub t: f64,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.kind {
            FailureKind::StepSizeUnderflow { h } => {
                write!(f, "step size underflow at t = {} s (h = {h:e} s)", self.t)
            }
            FailureKind::MaxStepsExceeded { max_steps } => {
                write!(
                    f,
                    "more than max_steps = {max_steps} steps; stopped at t = {} s",
                    self.t
                )
            }
            FailureKind::NonFinite => write!(f, "non-finite state at t = {} s", self.t),
            FailureKind::OutputLimit { max_values } => write!(
                f,
                "the output of every accepted step would exceed {max_values:e} values (or the \
                 memory for it ran out) at t = {} s; pass output times (t_eval_s) instead",
                self.t
            ),
            FailureKind::NotPositiveSemidefinite {
                min_eigenvalue,
                tolerance,
            } => write!(
                f,
                "covariance is not positive semi-definite at t = {} s beyond the integration \
                 tolerance (relative slack {tolerance:e}); smallest eigenvalue of the normalised \
                 covariance {min_eigenvalue:e}",
                self.t
            ),
        }
    }
}

/// The output of an integration: values at the output times and the counters; `failure` says
/// why it stopped early (then the values are those computed up to that point).
#[derive(Debug, Clone)]
pub struct Solution<S> {
    /// Output times.
    pub t: Vec<f64>,
    /// States at the output times.
    pub y: Vec<S>,
    /// Counters.
    pub stats: Stats,
    /// `None` if the integration reached its end.
    pub failure: Option<Failure>,
}

/// Where the solution is reported.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// At t0 and after every accepted step.
    Steps,
    /// At these times (sorted, inside [t0, t_end]), by the dense-output interpolant.
    Times(Vec<f64>),
}

/// Integrates `system` from (t0, y0) to t_end and reports at `output`, in one go.
pub fn integrate<S: OdeSystem>(
    system: &S,
    t0: f64,
    y0: S::State,
    t_end: f64,
    output: Output,
    options: &Options,
) -> Result<Solution<S::State>> {
    let mut solver = Dopri5::new(system, t0, y0, t_end, output, options.clone())?;
    while let Progress::Paused = solver.advance(usize::MAX) {}
    Ok(solver.into_solution())
}
