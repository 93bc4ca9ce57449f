//! What every solver shares: the cancel token, the integration loop that honours it and steps
//! onto the breakpoints, and argument checks.

use crate::error::{CablersError, Result};
use crate::ode::{
    Integrator, OdeState, OdeSystem, Options, Output, Progress, RowSolution, Solution,
};
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest number of float64 values one call may return (10⁸ values = 800 MB), summed over a
/// batch: the cap of an output of every accepted step (`Options::max_output_values`) and of the
/// output sizes Python checks before calling.
pub const MAX_OUTPUT_VALUES: usize = 100_000_000;

/// Step attempts between checks of the cancel token (well under a millisecond of work).
pub const STEPS_PER_CANCEL_CHECK: usize = 64;

/// A cancel token: set from any thread (e.g. on Ctrl-C), checked inside every solve, batch and
/// Monte Carlo run, which then stop with [`CablersError::Cancelled`].
#[derive(Debug, Default)]
pub struct Cancel(AtomicBool);

impl Cancel {
    /// Asks every run holding this token to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`Cancel::cancel`] was called.
    #[inline]
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// The flag itself (for [`crate::parallel::for_each_ordered`]).
    pub fn flag(&self) -> &AtomicBool {
        &self.0
    }
}

/// [`integrate`] with the states as rows of one array, moved into it after every
/// [`STEPS_PER_CANCEL_CHECK`] step attempts (so that an output of every step is held once, not
/// as a list of states and then again as rows: for the fixed-size states of the solvers, whose
/// list would be a second buffer of the output's size).
// (Never inlined, as `integrate`.)
#[inline(never)]
pub fn integrate_rows<S: OdeSystem>(
    system: &S,
    y0: S::State,
    t_end: f64,
    (output, options, stops, cancel): (Output, &Options, &[f64], &Cancel),
) -> Result<RowSolution> {
    let dim = y0.as_slice().len();
    let mut rows = Vec::new();
    let sol = integrate_then(system, y0, t_end, (output, options, stops, cancel), |s| {
        s.drain_states_into(&mut rows);
    })?;
    Ok(RowSolution {
        t: sol.t,
        y: rows,
        dim,
        stats: sol.stats,
        failure: sol.failure,
    })
}

/// Integrates `system` from (0, y0) to t_end with the pair `options.method` names, landing on every time of `stops`, checking
/// `cancel` every [`STEPS_PER_CANCEL_CHECK`] step attempts. The solution carries its own
/// failure (if any); cancelling returns [`CablersError::Cancelled`].
// (Never inlined: the solvers call it in a `match` over the mode counts, and nine inlined
// steppers made one function of 270 kB, slow to compile.)
#[inline(never)]
pub fn integrate<S: OdeSystem>(
    system: &S,
    y0: S::State,
    t_end: f64,
    output: Output,
    options: &Options,
    stops: &[f64],
    cancel: &Cancel,
) -> Result<Solution<S::State>> {
    integrate_then(system, y0, t_end, (output, options, stops, cancel), |_| {})
}

/// The loop of [`integrate`] and [`integrate_rows`]: `after` sees the integrator after every
/// [`STEPS_PER_CANCEL_CHECK`] step attempts (and after the last), before `cancel` is checked.
#[inline(always)]
fn integrate_then<'a, S: OdeSystem>(
    system: &'a S,
    y0: S::State,
    t_end: f64,
    (output, options, stops, cancel): (Output, &Options, &[f64], &Cancel),
    mut after: impl FnMut(&mut Integrator<'a, S>),
) -> Result<Solution<S::State>> {
    let mut solver = Integrator::new(system, 0.0, y0, t_end, output, options.clone())?
        .with_stops(stops.to_vec());
    loop {
        let progress = solver.advance(STEPS_PER_CANCEL_CHECK);
        after(&mut solver);
        if let Progress::Finished = progress {
            return Ok(solver.into_solution());
        }
        if cancel.is_cancelled() {
            return Err(CablersError::Cancelled);
        }
    }
}

/// Checks that a state argument has the layout's length.
pub fn check_state_len(name: &str, len: usize, dim: usize) -> Result<()> {
    if len != dim {
        return Err(CablersError::invalid(
            name,
            format!("length {len}"),
            format!("must have one entry per state component ({dim} for these parameters)"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::{Atol, Method};
    use nalgebra::SVector;

    /// y″ = −y.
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

    /// Tight tolerances with `method`.
    fn tight(method: Method) -> Options {
        Options {
            method,
            rtol: 1e-12,
            atol: Atol::Scalar(1e-14),
            ..Options::default()
        }
    }

    #[test]
    fn both_methods_honour_cancel_and_stops() {
        for method in [Method::Rk45, Method::Dop853] {
            let opts = tight(method);
            let y0 = SVector::from([0.0, 1.0]);
            let cancel = Cancel::default();
            cancel.cancel();
            let r = integrate(&Oscillator, y0, 1000.0, Output::Steps, &opts, &[], &cancel);
            assert!(matches!(r, Err(CablersError::Cancelled)), "{method:?}");
            let sol = integrate(
                &Oscillator,
                y0,
                10.0,
                Output::Steps,
                &opts,
                &[std::f64::consts::PI, 7.5],
                &Cancel::default(),
            )
            .unwrap();
            assert_eq!(sol.stats.method, method);
            assert!(sol.t.contains(&std::f64::consts::PI) && sol.t.contains(&7.5));
            assert!((sol.y.last().unwrap()[0] - 10f64.sin()).abs() < 1e-9);
        }
    }

    #[test]
    fn rows_are_the_states_of_integrate() {
        // Every step (hundreds, so the rows are moved in many batches of STEPS_PER_CANCEL_CHECK)
        // and output times, both methods, with stops: the rows are the states, in order, bit
        // for bit, with the same times and counters; cancelling is honoured.
        for method in [Method::Rk45, Method::Dop853] {
            let opts = tight(method);
            let y0 = SVector::from([0.0, 1.0]);
            let stops = [std::f64::consts::PI, 7.5];
            let times: Vec<f64> = (0..=1000).map(|i| f64::from(i) * 0.1).collect();
            for output in [Output::Steps, Output::Times(times)] {
                let run = (output.clone(), &opts, &stops[..], &Cancel::default());
                let rows = integrate_rows(&Oscillator, y0, 100.0, run).unwrap();
                let states = integrate(
                    &Oscillator,
                    y0,
                    100.0,
                    output,
                    &opts,
                    &stops,
                    &Cancel::default(),
                )
                .unwrap();
                assert!(states.t.len() > 3 * STEPS_PER_CANCEL_CHECK, "{method:?}");
                assert_eq!(rows.dim, 2);
                assert_eq!(rows.t, states.t);
                assert_eq!(rows.stats, states.stats);
                assert!(rows.failure.is_none());
                let flat: Vec<f64> = states.y.iter().flat_map(|y| y.iter().copied()).collect();
                assert_eq!(rows.y, flat, "{method:?}");
            }
            let cancel = Cancel::default();
            cancel.cancel();
            let run = (Output::Steps, &opts, &[][..], &cancel);
            let r = integrate_rows(&Oscillator, y0, 1000.0, run);
            assert!(matches!(r, Err(CablersError::Cancelled)), "{method:?}");
        }
    }
}
