//! Adaptive explicit Runge–Kutta integrators with dense output, generic over the state: the
//! Dormand–Prince 5(4) pair ([`Dopri5`], `Method::Rk45`) and Hairer's 8(5,3) pair
//! ([`Dop853`], `Method::Dop853`), picked by [`Options::method`] through [`Integrator`].
//!
//! The methods, error norms, initial step selection and step-size controller follow Hairer,
//! Nørsett & Wanner, *Solving ODEs I* (II.4, II.5, II.10), with the constants SciPy's `RK45` and
//! `DOP853` use, so that step counts are directly comparable with
//! `scipy.integrate.solve_ivp(method="RK45" | "DOP853")`.

mod common;
mod dop853;
mod dopri5;

pub use dop853::Dop853;
pub use dopri5::Dopri5;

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
    pub(crate) fn get(&self, i: usize) -> f64 {
        match self {
            Atol::Scalar(a) => *a,
            Atol::PerComponent(v) => v[i],
        }
    }
}

/// The Runge–Kutta pair.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Method {
    /// Dormand–Prince 5(4), SciPy's `RK45` (the default; every pinned result uses it).
    #[default]
    Rk45,
    /// Hairer's DOP853: order 8, 5th/3rd-order error estimator, 7th-order dense output.
    Dop853,
}

impl Method {
    /// The names the Python API uses, in the order of the variants.
    pub const NAMES: [&'static str; 2] = ["RK45", "DOP853"];

    /// The name the Python API uses ("RK45", "DOP853").
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk45 => Self::NAMES[0],
            Method::Dop853 => Self::NAMES[1],
        }
    }

    /// The method of a name ("RK45" or "DOP853", exactly).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "RK45" => Ok(Method::Rk45),
            "DOP853" => Ok(Method::Dop853),
            _ => Err(CablersError::invalid(
                "method",
                format!("{name:?}"),
                "must be 'RK45' or 'DOP853'",
            )),
        }
    }
}

/// Options of the integrator; every default is stated and cited.
///
/// ```text
/// method      Rk45 | Dop853               the pair (default Rk45)
/// rtol        > 0, ≥ 100 ε                relative tolerance (default 1e-6)
/// atol        ≥ 0 (scalar or per comp.)   absolute tolerance (default 1e-9)
/// max_steps   ≥ 1                         accepted + rejected steps (default 100 000)
/// first_step  > 0 or None                 None: Hairer's starting-step algorithm (II.4)
/// max_step    > 0                         default ∞
/// safety      (0, 1)                      0.9   (SciPy RK45 and DOP853; dopri5.f 0.9)
/// min_factor  (0, 1)                      0.2   (SciPy; dopri5.f 1/fac1 = 0.2, dop853.f 0.333)
/// max_factor  > 1                         10    (SciPy; dopri5.f 1/fac2 = 10, dop853.f 6)
/// beta        [0, 0.2)                    0: elementary controller h ∝ err^(−1/5) (RK45) or
///                                         err^(−1/8) (DOP853), as SciPy; 0.04: Gustafsson's
///                                         PI controller of dopri5.f
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The Runge–Kutta pair.
    pub method: Method,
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
            method: Method::Rk45,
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
    /// The pair that ran.
    pub method: Method,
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

/// A [`Solution`] with its states in one row-major array (output times × components), whatever
/// the state type the stepper ran with.
#[derive(Debug, Clone)]
pub struct RowSolution {
    /// Output times.
    pub t: Vec<f64>,
    /// The states at the output times, row k at `t[k]` (`t.len() × dim` values).
    pub y: Vec<f64>,
    /// Components per state.
    pub dim: usize,
    /// Counters.
    pub stats: Stats,
    /// `None` if the integration reached its end.
    pub failure: Option<Failure>,
}

impl RowSolution {
    /// The state at `t[k]`.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.y[k * self.dim..(k + 1) * self.dim]
    }

    /// The states in time order.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[f64]> {
        (0..self.t.len()).map(|k| self.row(k))
    }
}

impl<S: OdeState> Solution<S> {
    /// Moves the states reported so far onto the end of `rows`, one row each (the times stay;
    /// the emptied state list keeps its room for the next ones).
    pub fn drain_states_into(&mut self, rows: &mut Vec<f64>) {
        for y in self.y.drain(..) {
            rows.extend_from_slice(y.as_slice());
        }
    }
}

impl<S: OdeState> From<Solution<S>> for RowSolution {
    fn from(mut sol: Solution<S>) -> Self {
        let dim = sol.y.first().map_or(0, |y| y.as_slice().len());
        let mut y = Vec::with_capacity(sol.y.len() * dim);
        sol.drain_states_into(&mut y);
        RowSolution {
            t: sol.t,
            y,
            dim,
            stats: sol.stats,
            failure: sol.failure,
        }
    }
}

/// Where the solution is reported.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// At t0 and after every accepted step.
    Steps,
    /// At these times (sorted, inside [t0, t_end]), by the dense-output interpolant.
    Times(Vec<f64>),
}

/// Whether [`Integrator::advance`] stopped because it finished or because its step budget ran
/// out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// More steps remain; call `advance` again.
    Paused,
    /// Reached t_end or failed (see the solution's `failure`).
    Finished,
}

/// A resumable integration by the pair [`Options::method`] names: what every driver uses, so
/// that none depends on the method.
pub enum Integrator<'a, S: OdeSystem> {
    /// Dormand–Prince 5(4).
    Rk45(Dopri5<'a, S>),
    /// DOP853.
    Dop853(Dop853<'a, S>),
}

impl<'a, S: OdeSystem> Integrator<'a, S> {
    /// Sets up the integration of `system` from (t0, y0) to t_end ≥ t0 with `options.method`.
    pub fn new(
        system: &'a S,
        t0: f64,
        y0: S::State,
        t_end: f64,
        output: Output,
        options: Options,
    ) -> Result<Self> {
        Ok(match options.method {
            Method::Rk45 => Integrator::Rk45(Dopri5::new(system, t0, y0, t_end, output, options)?),
            Method::Dop853 => {
                Integrator::Dop853(Dop853::new(system, t0, y0, t_end, output, options)?)
            }
        })
    }

    /// Makes the steps land exactly on each of `stops` (see [`Dopri5::with_stops`]).
    pub fn with_stops(self, stops: Vec<f64>) -> Self {
        match self {
            Integrator::Rk45(s) => Integrator::Rk45(s.with_stops(stops)),
            Integrator::Dop853(s) => Integrator::Dop853(s.with_stops(stops)),
        }
    }

    /// Takes at most `max_attempts` step attempts; returns whether it finished.
    pub fn advance(&mut self, max_attempts: usize) -> Progress {
        match self {
            Integrator::Rk45(s) => s.advance(max_attempts),
            Integrator::Dop853(s) => s.advance(max_attempts),
        }
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        match self {
            Integrator::Rk45(s) => s.t(),
            Integrator::Dop853(s) => s.t(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        match self {
            Integrator::Rk45(s) => s.stats(),
            Integrator::Dop853(s) => s.stats(),
        }
    }

    /// The solution so far (complete once `advance` returned `Finished`).
    pub fn into_solution(self) -> Solution<S::State> {
        match self {
            Integrator::Rk45(s) => s.into_solution(),
            Integrator::Dop853(s) => s.into_solution(),
        }
    }

    /// Moves the states reported so far onto the end of `rows`, one row each (see
    /// [`Dopri5::drain_states_into`]).
    pub fn drain_states_into(&mut self, rows: &mut Vec<f64>) {
        match self {
            Integrator::Rk45(s) => s.drain_states_into(rows),
            Integrator::Dop853(s) => s.drain_states_into(rows),
        }
    }
}

/// Integrates `system` from (t0, y0) to t_end and reports at `output`, in one go, with the
/// pair `options.method` names.
pub fn integrate<S: OdeSystem>(
    system: &S,
    t0: f64,
    y0: S::State,
    t_end: f64,
    output: Output,
    options: &Options,
) -> Result<Solution<S::State>> {
    let mut solver = Integrator::new(system, t0, y0, t_end, output, options.clone())?;
    while let Progress::Paused = solver.advance(usize::MAX) {}
    Ok(solver.into_solution())
}

#[cfg(test)]
mod properties {
    use super::*;
    use nalgebra::SMatrix;
    use proptest::prelude::*;

    /// y′ = A y for a 3 × 3 A.
    struct Linear(SMatrix<f64, 3, 3>);
    impl OdeSystem for Linear {
        type State = SVector<f64, 3>;
        type Workspace = ();
        fn workspace(&self) {}
        fn rhs(&self, _: &mut (), _t: f64, y: &Self::State, dy: &mut Self::State) {
            *dy = self.0 * y;
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(400)
        ))]

        /// For both pairs: step control always terminates (success or a reported failure, never
        /// a panic or a hang) and, when it succeeds on a stable system, meets its tolerance
        /// loosely at the end and in the dense output, against the exact e^{At} y₀.
        #[test]
        fn step_control_terminates(
            entries in proptest::array::uniform9(-50.0f64..50.0),
            y0 in proptest::array::uniform3(-10.0f64..10.0),
            log_rtol in -12.0f64..-2.0,
            log_atol in -14.0f64..-2.0,
            t_end in 0.0f64..20.0,
        ) {
            let a = SMatrix::<f64, 3, 3>::from_row_slice(&entries);
            let y0 = SVector::<f64, 3>::from(y0);
            let stable = a.complex_eigenvalues().iter().all(|l| l.re < 0.0);
            for method in [Method::Rk45, Method::Dop853] {
                let opts = Options {
                    method,
                    rtol: 10f64.powf(log_rtol),
                    atol: Atol::Scalar(10f64.powf(log_atol)),
                    max_steps: 20_000,
                    ..Options::default()
                };
                let sol = integrate(&Linear(a), 0.0, y0, t_end, Output::Steps, &opts).unwrap();
                prop_assert!(sol.stats.n_accepted + sol.stats.n_rejected <= 20_000);
                prop_assert_eq!(sol.t.len(), sol.stats.n_accepted + 1);
                prop_assert!(sol.t.windows(2).all(|w| w[1] > w[0]));
                if sol.failure.is_some() {
                    continue;
                }
                prop_assert_eq!(*sol.t.last().unwrap(), t_end);
                if !stable {
                    continue;
                }
                let tol = |t: f64, y: &SVector<f64, 3>| {
                    let exact = (a * t).exp() * y0;
                    let size = exact.norm() + y0.norm();
                    (size.is_finite(), (y - exact).norm(),
                     1e4 * (opts.rtol * size + 10f64.powf(log_atol)) + 1e-12 * size)
                };
                let (ok, err, bound) = tol(t_end, sol.y.last().unwrap());
                prop_assert!(!ok || err <= bound, "{:?}: err {} bound {}", method, err, bound);
                let ts: Vec<f64> =
                    (0..=7).map(|i| (t_end * f64::from(i) / 7.0).min(t_end)).collect();
                let dense =
                    integrate(&Linear(a), 0.0, y0, t_end, Output::Times(ts), &opts).unwrap();
                for (t, y) in dense.t.iter().zip(&dense.y) {
                    let (ok, err, bound) = tol(*t, y);
                    prop_assert!(!ok || err <= bound, "{:?}: t {} err {} bound {}", method, t, err, bound);
                }
            }
        }
    }
}
