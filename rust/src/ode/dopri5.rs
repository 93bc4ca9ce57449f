//! The Dormand–Prince 5(4) stepper: FSAL, embedded error estimate, free 4th-order dense output.

use super::common::{
    accept_factor, check_underflow, combine_on, min_step, nonzero_terms, pass_on, reject_factor,
    reserve_step_output, scaled_sum_of_squares, stage_isa, start, step_end, usable_stops, Start,
};
use super::{
    Failure, FailureKind, Method, OdeState, OdeSystem, Options, Output, Progress, Solution, Stats,
};
use crate::error::Result;
use crate::isa::Isa;

// Butcher tableau of Dormand & Prince (1980), exact rationals (Hairer I, Table II.5.2).
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    // Row 7 = the 5th-order weights B (FSAL: stage 7 is f(t + h, y_new)).
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Error weights E = B(5th) − B̂(4th), as in SciPy's RK45.
const E: [f64; 7] = [
    -71.0 / 57600.0,
    0.0,
    71.0 / 16695.0,
    -71.0 / 1920.0,
    17253.0 / 339200.0,
    -22.0 / 525.0,
    1.0 / 40.0,
];
/// Coefficients of the free 4th-order interpolant (Shampine 1986, as in SciPy's RK45):
/// y(t + θh) = y + h Σ_j k_j Σ_c P[j][c] θ^(c+1).
const P: [[f64; 4]; 7] = [
    [
        1.0,
        -8048581381.0 / 2820520608.0,
        8663915743.0 / 2820520608.0,
        -12715105075.0 / 11282082432.0,
    ],
    [0.0, 0.0, 0.0, 0.0],
    [
        0.0,
        131558114200.0 / 32700410799.0,
        -68118460800.0 / 10900136933.0,
        87487479700.0 / 32700410799.0,
    ],
    [
        0.0,
        -1754552775.0 / 470086768.0,
        14199869525.0 / 1410260304.0,
        -10690763975.0 / 1880347072.0,
    ],
    [
        0.0,
        127303824393.0 / 49829197408.0,
        -318862633887.0 / 49829197408.0,
        701980252875.0 / 199316789632.0,
    ],
    [
        0.0,
        -282668133.0 / 205662961.0,
        2019193451.0 / 616988883.0,
        -1453857185.0 / 822651844.0,
    ],
    [
        0.0,
        40617522.0 / 29380423.0,
        -110615467.0 / 29380423.0,
        69997945.0 / 29380423.0,
    ],
];
/// Order of the error estimator; the controller exponent is 1/(ORDER + 1).
const ERROR_ORDER: f64 = 4.0;

/// A resumable Dormand–Prince 5(4) integration (so callers can pause it, e.g. to check for
/// interrupts, and resume it).
pub struct Dopri5<'a, S: OdeSystem> {
    system: &'a S,
    /// The instruction set of the stage sums ([`stage_isa`]).
    isa: Isa,
    workspace: S::Workspace,
    t: f64,
    y: S::State,
    t_end: f64,
    h_abs: f64,
    previous_error: f64,
    options: Options,
    /// Stage derivatives; k[0] is f(t, y) (FSAL).
    k: [S::State; 7],
    y_new: S::State,
    stage: S::State,
    output: Output,
    next_output: usize,
    solution: Solution<S::State>,
    finished: bool,
    last_rejected: bool,
    /// Times inside (t0, t_end) every step must land on (sorted), and the next one ahead.
    stops: Vec<f64>,
    next_stop: usize,
}

impl<'a, S: OdeSystem> Dopri5<'a, S> {
    /// Sets up the integration of `system` from (t0, y0) to t_end ≥ t0.
    pub fn new(
        system: &'a S,
        t0: f64,
        y0: S::State,
        t_end: f64,
        output: Output,
        options: Options,
    ) -> Result<Self> {
        let Start {
            workspace,
            f0,
            solution,
            next_output,
            h_abs,
        } = start(
            system,
            t0,
            &y0,
            t_end,
            &output,
            &options,
            Method::Rk45,
            ERROR_ORDER,
        )?;
        let k = std::array::from_fn(|_| f0.clone());
        Ok(Dopri5 {
            system,
            isa: stage_isa(y0.as_slice().len()),
            workspace,
            t: t0,
            y_new: y0.clone(),
            stage: y0.clone(),
            y: y0,
            t_end,
            h_abs,
            previous_error: 1e-4,
            options,
            k,
            output,
            next_output,
            solution,
            finished: t_end == t0,
            last_rejected: false,
            stops: Vec::new(),
            next_stop: 0,
        })
    }

    /// Makes the steps land exactly on each of `stops` (e.g. where the right-hand side's
    /// derivatives jump), as `tstops` do in DifferentialEquations.jl; times outside (t0, t_end)
    /// are ignored.
    pub fn with_stops(mut self, stops: Vec<f64>) -> Self {
        self.stops = usable_stops(stops, self.t, self.t_end);
        self.next_stop = 0;
        self
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.solution.stats
    }

    /// Takes at most `max_attempts` step attempts; returns whether it finished.
    pub fn advance(&mut self, max_attempts: usize) -> Progress {
        let mut attempts = 0;
        while !self.finished {
            if attempts >= max_attempts {
                return Progress::Paused;
            }
            attempts += 1;
            if let Err(kind) = self.attempt_step() {
                self.solution.failure = Some(Failure { kind, t: self.t });
                self.finished = true;
            }
        }
        Progress::Finished
    }

    /// The solution so far (complete once `advance` returned `Finished`).
    pub fn into_solution(self) -> Solution<S::State> {
        self.solution
    }

    /// Moves the states reported so far onto the end of `rows`, one row each (their times stay
    /// in the solution; the emptied state list keeps its room for the next ones).
    pub fn drain_states_into(&mut self, rows: &mut Vec<f64>) {
        self.solution.drain_states_into(rows);
    }

    /// One step attempt: accepted (and reported) or rejected (and the step shrunk).
    fn attempt_step(&mut self) -> Result<(), FailureKind> {
        let stats = &mut self.solution.stats;
        if stats.n_accepted + stats.n_rejected >= self.options.max_steps {
            return Err(FailureKind::MaxStepsExceeded {
                max_steps: self.options.max_steps,
            });
        }
        let h_abs = self.h_abs.min(self.options.max_step).max(min_step(self.t));
        let t_new = step_end(self.t, h_abs, self.t_end, &self.stops, &mut self.next_stop);
        let h = t_new - self.t;
        self.rk_stages(h, t_new);
        self.solution.stats.n_rhs_evals += 6;
        let error = self.error_norm(h);
        let exponent = 1.0 / (ERROR_ORDER + 1.0);
        let opts = &self.options;
        let stats = &mut self.solution.stats;
        if error < 1.0 {
            let alpha = exponent - 0.75 * opts.beta;
            let factor = accept_factor(error, alpha, self.previous_error, self.last_rejected, opts);
            self.previous_error = error.max(1e-4);
            if matches!(self.output, Output::Steps) {
                let dim = self.y.as_slice().len();
                reserve_step_output(&mut self.solution, dim, self.options.max_output_values)?;
            }
            self.solution.stats.n_accepted += 1;
            self.accept(t_new, h);
            self.h_abs = h.abs() * factor;
            self.system.check(self.t, &self.y)?;
            if self.t >= self.t_end {
                self.finished = true;
            }
            self.last_rejected = false;
            Ok(())
        } else {
            stats.n_rejected += 1;
            self.h_abs = h.abs() * reject_factor(error, exponent, opts);
            self.last_rejected = true;
            check_underflow(self.t, self.h_abs, error)
        }
    }

    /// Stages 2..7 of a step of size h from (t, y); k[0] must hold f(t, y). Stage 7 is
    /// evaluated at y_new, which stage 6's combination writes directly. One call per stage with
    /// its count M of nonzero tableau weights as a constant (row 7 has a zero), so that each
    /// stage sum is one fixed-length pass.
    fn rk_stages(&mut self, h: f64, t_new: f64) {
        self.rk_stage::<1, 1>(h, t_new);
        self.rk_stage::<2, 2>(h, t_new);
        self.rk_stage::<3, 3>(h, t_new);
        self.rk_stage::<4, 4>(h, t_new);
        self.rk_stage::<5, 5>(h, t_new);
        self.rk_stage::<6, 5>(h, t_new);
    }

    /// Stage I + 1 of [`Dopri5::rk_stages`]: y + h Σ_j A[I][j] k_j over the M nonzero weights,
    /// in order (the same sum [`combine_on`] forms), then f there.
    #[inline(always)]
    fn rk_stage<const I: usize, const M: usize>(&mut self, h: f64, t_new: f64) {
        let (done, rest) = self.k.split_at_mut(I);
        let out = if I == 6 {
            &mut self.y_new
        } else {
            &mut self.stage
        };
        let (weights, ks) = nonzero_terms::<_, M>(&A[I][..I], done, h);
        pass_on::<M>(
            self.isa,
            out.as_mut_slice(),
            Some(self.y.as_slice()),
            &weights,
            &ks,
        );
        let t_stage = if I == 6 { t_new } else { self.t + C[I] * h };
        self.system
            .rhs(&mut self.workspace, t_stage, out, &mut rest[0]);
    }

    /// RMS norm of the embedded error estimate h Σ_j E_j k_j scaled by
    /// atol + rtol max(|y|, |y_new|).
    fn error_norm(&mut self, h: f64) -> f64 {
        let n = self.y.as_slice().len();
        if n == 0 {
            return 0.0;
        }
        // err = Σ_j E_j k_j, into the stage buffer (free until the next step).
        let err = self.stage.as_mut_slice();
        combine_on(
            self.isa,
            err,
            None,
            E.iter()
                .zip(self.k.iter())
                .filter(|(e, _)| **e != 0.0)
                .map(|(e, k)| (*e, k.as_slice())),
        );
        let sum = scaled_sum_of_squares(
            h,
            &err[..n],
            self.y.as_slice(),
            self.y_new.as_slice(),
            self.options.rtol,
            &self.options.atol,
        );
        (sum / n as f64).sqrt()
    }

    /// Reports the accepted step (t, y) → (t_new, y_new) and moves to t_new.
    fn accept(&mut self, t_new: f64, h: f64) {
        match &self.output {
            Output::Steps => {
                self.solution.t.push(t_new);
                self.solution.y.push(self.y_new.clone());
            }
            Output::Times(ts) => {
                while self.next_output < ts.len() && ts[self.next_output] <= t_new {
                    let t_out = ts[self.next_output];
                    let value = if t_out == t_new {
                        self.y_new.clone()
                    } else {
                        self.interpolate((t_out - self.t) / h, h)
                    };
                    self.solution.t.push(t_out);
                    self.solution.y.push(value);
                    self.next_output += 1;
                }
            }
        }
        self.t = t_new;
        std::mem::swap(&mut self.y, &mut self.y_new);
        // FSAL: the last stage is f(t_new, y_new).
        self.k.swap(0, 6);
    }

    /// The free 4th-order interpolant at θ ∈ [0, 1] of the current step of size h.
    fn interpolate(&self, theta: f64, h: f64) -> S::State {
        let mut out = self.y.clone();
        let powers = [
            theta,
            theta * theta,
            theta * theta * theta,
            theta * theta * theta * theta,
        ];
        let mut weights = [0.0; 7];
        for (w, p) in weights.iter_mut().zip(P.iter()) {
            *w = h * (p[0] * powers[0] + p[1] * powers[1] + p[2] * powers[2] + p[3] * powers[3]);
        }
        let o = out.as_mut_slice();
        for (j, w) in weights.iter().enumerate() {
            if *w != 0.0 {
                for (x, d) in o.iter_mut().zip(self.k[j].as_slice()) {
                    *x += w * d;
                }
            }
        }
        out
    }

    /// One fixed step of size h without error control (for order-of-convergence tests).
    pub fn fixed_step(&mut self, h: f64) {
        let t_new = self.t + h;
        self.rk_stages(h, t_new);
        self.solution.stats.n_rhs_evals += 6;
        self.solution.stats.n_accepted += 1;
        self.t = t_new;
        std::mem::swap(&mut self.y, &mut self.y_new);
        self.k.swap(0, 6);
    }

    /// Current state.
    pub fn y(&self) -> &S::State {
        &self.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::{integrate, Atol, Options, Output};
    use nalgebra::SVector;

    /// y″ = −y, y(0) = 0, y′(0) = 1: y = sin t.
    struct Oscillator;
    impl OdeSystem for Oscillator {
        type State = SVector<f64, 2>;
        type Workspace = ();
        fn workspace(&self) {}
        fn rhs(&self, _: &mut (), _t: f64, y: &Self::State, dy: &mut Self::State) {
            dy[0] = y[1];
            dy[1] = -y[0];
        }
    }

    #[test]
    fn fifth_order_convergence() {
        // Global error at t = 5 with fixed steps h: slope log(err)/log(h) ≈ 5.
        let mut errors = Vec::new();
        let hs: [f64; 4] = [0.2, 0.1, 0.05, 0.025];
        for &h in &hs {
            let mut s = Dopri5::new(
                &Oscillator,
                0.0,
                SVector::from([0.0, 1.0]),
                5.0,
                Output::Steps,
                Options::default(),
            )
            .unwrap();
            let n = (5.0 / h).round() as usize;
            for _ in 0..n {
                s.fixed_step(h);
            }
            errors.push((s.y()[0] - 5.0f64.sin()).abs());
        }
        for i in 1..hs.len() {
            let slope = (errors[i - 1] / errors[i]).ln() / (hs[i - 1] / hs[i]).ln();
            assert!(
                (slope - 5.0).abs() < 0.3,
                "slope {slope}, errors {errors:?}"
            );
        }
    }

    #[test]
    fn dense_output_is_fourth_order_and_tolerances_are_met() {
        let ts: Vec<f64> = (0..=200).map(|i| i as f64 * 0.05).collect();
        let opts = Options {
            rtol: 1e-10,
            atol: Atol::Scalar(1e-12),
            ..Options::default()
        };
        let sol = integrate(
            &Oscillator,
            0.0,
            SVector::from([0.0, 1.0]),
            10.0,
            Output::Times(ts.clone()),
            &opts,
        )
        .unwrap();
        assert!(sol.failure.is_none());
        assert_eq!(sol.t, ts);
        let worst = sol
            .t
            .iter()
            .zip(&sol.y)
            .map(|(t, y)| (y[0] - t.sin()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-8, "{worst}");
        assert_eq!(
            sol.stats.n_rhs_evals,
            2 + 6 * (sol.stats.n_accepted + sol.stats.n_rejected)
        );
    }

    #[test]
    fn max_steps_is_reported_with_partial_solution() {
        let opts = Options {
            rtol: 1e-12,
            atol: Atol::Scalar(1e-14),
            max_steps: 10,
            ..Options::default()
        };
        let sol = integrate(
            &Oscillator,
            0.0,
            SVector::from([0.0, 1.0]),
            100.0,
            Output::Steps,
            &opts,
        )
        .unwrap();
        let failure = sol.failure.unwrap();
        assert!(matches!(
            failure.kind,
            FailureKind::MaxStepsExceeded { max_steps: 10 }
        ));
        assert_eq!(sol.t.len(), sol.stats.n_accepted + 1);
        assert!(failure.t > 0.0 && failure.t < 100.0);
    }

    #[test]
    fn output_of_every_step_stops_at_its_value_limit() {
        let opts = Options {
            rtol: 1e-12,
            atol: Atol::Scalar(1e-14),
            max_output_values: 2 * 25,
            ..Options::default()
        };
        let run = |output| {
            integrate(
                &Oscillator,
                0.0,
                SVector::from([0.0, 1.0]),
                100.0,
                output,
                &opts,
            )
        };
        let sol = run(Output::Steps).unwrap();
        let failure = sol.failure.unwrap();
        assert!(matches!(
            failure.kind,
            FailureKind::OutputLimit { max_values: 50 }
        ));
        assert_eq!(sol.t.len(), 25);
        assert!(failure.to_string().contains("t_eval_s"));
        // Output times are bounded by their own count, not by the steps.
        let sol = run(Output::Times(vec![0.0, 50.0, 100.0])).unwrap();
        assert!(sol.failure.is_none() && sol.stats.n_accepted > 25);
    }

    /// y′ = 1/(1 − t): blows up at t = 1.
    struct BlowUp;
    impl OdeSystem for BlowUp {
        type State = SVector<f64, 1>;
        type Workspace = ();
        fn workspace(&self) {}
        fn rhs(&self, _: &mut (), _t: f64, y: &Self::State, dy: &mut Self::State) {
            dy[0] = y[0] * y[0];
        }
    }

    #[test]
    fn blow_up_stops_with_a_failure_not_a_hang() {
        let sol = integrate(
            &BlowUp,
            0.0,
            SVector::from([1.0]),
            2.0,
            Output::Steps,
            &Options::default(),
        )
        .unwrap();
        let f = sol.failure.unwrap();
        assert!(f.t < 1.0 + 1e-6 && f.t > 0.99, "{f:?}");
    }
}
