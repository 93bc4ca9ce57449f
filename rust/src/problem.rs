//! Parameters validated once per call, with the travel and the sway as parts (docs/model §1,
//! §11, §12), and the one place where the run-time mode count becomes a compile-time constant.

use crate::error::Result;
use crate::excitation::{DeterministicSway, Filter};
use crate::layout::Layout;
use crate::params::Params;
use crate::travel::{Kinematics, Travel};

/// A validated deterministic problem: the parameters, L(t) and v₀(t).
#[derive(Debug, Clone)]
pub struct Problem {
    /// The parameters (validated).
    pub params: Params,
    /// L(t), V(t), a(t).
    pub travel: Travel,
    /// v₀(t), v̇₀(t), v̈₀(t).
    pub sway: DeterministicSway,
}

impl Problem {
    /// Validates `p` (every rule of docs/model §1, the travel and the sway) once.
    pub fn new(p: &Params) -> Result<Self> {
        p.validate()?;
        Ok(Problem {
            travel: p.travel_profile(),
            sway: p.deterministic_sway(),
            params: p.clone(),
        })
    }

    /// The state layout (mechanical part only).
    pub fn layout(&self) -> Layout {
        Layout::deterministic(self.params.mode_count)
    }

    /// L, V, a at t.
    #[inline(always)]
    pub fn kinematics(&self, t_s: f64) -> Kinematics {
        self.travel.at(t_s)
    }

    /// U_n(L(t)) of the kept modes at each time, row-major (times × N), the roots tracked from
    /// time to time.
    pub fn end_values(&self, t_s: &[f64]) -> Result<Vec<f64>> {
        let mut set = crate::galerkin::ModeSet::default();
        let mut out = Vec::with_capacity(t_s.len() * self.params.mode_count);
        let mut last: Option<Vec<f64>> = None;
        for &t in t_s {
            let kin = self.kinematics(t);
            set.update::<0>(&self.params, kin, |i| last.as_ref().map(|z| z[i]))?;
            out.extend(set.modal.iter().map(|m| m.end_value));
            last = Some(
                set.roots
                    .iter()
                    .map(|r| r.eigenvalue_per_m * kin.length_m)
                    .collect(),
            );
        }
        Ok(out)
    }

    /// The times inside (t0, t1) the stepper must step onto (the travel's and the sway's
    /// breakpoints).
    pub fn breakpoints_in(&self, t0: f64, t1: f64) -> Vec<f64> {
        let mut b = self.travel.breakpoints_in(t0, t1);
        b.extend(self.sway.breakpoints_in(t0, t1));
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }
}

/// A validated stochastic problem: the deterministic parts and the sway filter.
#[derive(Debug, Clone)]
pub struct StochasticProblem {
    /// Parameters, travel (the deterministic sway is unused).
    pub problem: Problem,
    /// The sway filter.
    pub filter: Filter,
}

impl StochasticProblem {
    /// Validates `p` once, including the stochastic rules (eq. 14 or the filter's own).
    pub fn new(p: &Params) -> Result<Self> {
        let problem = Problem::new(p)?;
        let filter = p.filter()?;
        Ok(StochasticProblem { problem, filter })
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.problem.params
    }

    /// The state layout.
    pub fn layout(&self) -> Layout {
        Layout::stochastic(self.problem.params.mode_count, self.filter.dim())
    }

    /// E[Y(0)]: mechanical state at rest, the filter's own initial mean.
    pub fn initial_mean(&self) -> Vec<f64> {
        let l = self.layout();
        let mut m = vec![0.0; l.dim()];
        m[l.filter(0)..].copy_from_slice(self.filter.initial_mean());
        m
    }

    /// The diffusion vector b (only the filter's noise column is nonzero).
    pub fn diffusion(&self) -> Vec<f64> {
        let l = self.layout();
        let mut b = vec![0.0; l.dim()];
        b[l.filter(0)..].copy_from_slice(self.filter.diffusion());
        b
    }
}

/// Runs `$body` with `$n` as a constant: `const $N: usize` is the mode count for 1..=8 and 0
/// (read at run time) above, `const $K: usize` (optional) the dual-number width 2N + 7 (the
/// mechanical state and v₀, v̇₀, v̈₀) or its maximum for run-time counts.
#[macro_export]
#[doc(hidden)]
macro_rules! with_mode_count {
    ($n:expr, |$N:ident| $body:expr) => {
        $crate::with_mode_count!($n, |$N, _K| $body)
    };
    ($n:expr, |$N:ident, $K:ident| $body:expr) => {{
        match $n {
            1 => {
                const $N: usize = 1;
                const $K: usize = 9;
                $body
            }
            2 => {
                const $N: usize = 2;
                const $K: usize = 11;
                $body
            }
            3 => {
                const $N: usize = 3;
                const $K: usize = 13;
                $body
            }
            4 => {
                const $N: usize = 4;
                const $K: usize = 15;
                $body
            }
            5 => {
                const $N: usize = 5;
                const $K: usize = 17;
                $body
            }
            6 => {
                const $N: usize = 6;
                const $K: usize = 19;
                $body
            }
            7 => {
                const $N: usize = 7;
                const $K: usize = 21;
                $body
            }
            8 => {
                const $N: usize = 8;
                const $K: usize = 23;
                $body
            }
            _ => {
                const $N: usize = 0;
                const $K: usize = 2 * $crate::layout::Layout::MAX_MODES + 7;
                $body
            }
        }
    }};
}
