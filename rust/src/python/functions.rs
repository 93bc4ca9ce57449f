//! The `#[pyfunction]`s: convert in, run the core detached from the interpreter, convert out.

use super::convert::{smatrix, stats_dict, svector, to_pyerr, vec1, PyAtol, PyParams};
use crate::error::CablersError;
use crate::model::Coefficients;
use crate::modes::{self, TuningFrequency};
use crate::moments::{self, Stochastic, DIM};
use crate::monte_carlo as mc;
use crate::multimode;
use crate::ode::{Dopri5, OdeState, OdeSystem, Options, Output, Progress, Solution};
use crate::{deterministic, filter};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// A 1-D and a 2-D array.
type VectorAndMatrix<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
);

/// Step attempts between checks for Ctrl-C (a few milliseconds of work).
const STEPS_PER_SIGNAL_CHECK: usize = 500;

/// Runs `f` with the GIL released; a panic becomes a `RuntimeError`, never an abort.
fn detached_raw<T: Send>(
    py: Python<'_>,
    f: impl Send + FnOnce() -> Result<T, CablersError>,
) -> PyResult<Result<T, CablersError>> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|_| {
            PyRuntimeError::new_err(
                "internal error in the cablers core (a Rust panic); please report it",
            )
        })
}

/// Runs `f` with the GIL released; a panic becomes a `RuntimeError`, never an abort.
fn detached<T: Send>(
    py: Python<'_>,
    f: impl Send + FnOnce() -> Result<T, CablersError>,
) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|_| {
            PyRuntimeError::new_err(
                "internal error in the cablers core (a Rust panic); please report it",
            )
        })?
        .map_err(to_pyerr)
}

fn params(p: PyParams) -> PyResult<crate::Params> {
    p.into_params().map_err(to_pyerr)
}

/// Integrates with the GIL released, checking for Ctrl-C every few hundred steps. Also returns
/// the wall time spent integrating with the GIL released [s] (the core's share of the call).
fn integrate_interruptible<S: OdeSystem + Sync>(
    py: Python<'_>,
    system: &S,
    y0: S::State,
    t_end: f64,
    output: Output,
    options: Options,
) -> PyResult<(Solution<S::State>, f64)> {
    let mut solver = Dopri5::new(system, 0.0, y0, t_end, output, options).map_err(to_pyerr)?;
    let mut core_s = 0.0;
    loop {
        let progress = detached(py, || {
            let start = std::time::Instant::now();
            let progress = solver.advance(STEPS_PER_SIGNAL_CHECK);
            Ok((progress, start.elapsed().as_secs_f64()))
        })?;
        core_s += progress.1;
        if progress.0 == Progress::Finished {
            return Ok((solver.into_solution(), core_s));
        }
        py.check_signals()?;
    }
}

/// Records the core's wall time [s] in a result dict's stats.
fn with_core_time<'py>(d: Bound<'py, PyDict>, core_s: f64) -> PyResult<Bound<'py, PyDict>> {
    if let Some(stats) = d.get_item("stats")? {
        stats.set_item("core_time_s", core_s)?;
    }
    Ok(d)
}

fn output(t_eval: Option<PyReadonlyArray1<'_, f64>>) -> Output {
    match t_eval {
        Some(t) => Output::Times(vec1(&t)),
        None => Output::Steps,
    }
}

fn options(
    rtol: f64,
    atol: PyAtol<'_>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
) -> Options {
    Options {
        rtol,
        atol: atol.into_atol(),
        max_steps,
        first_step,
        max_step,
        ..Options::default()
    }
}

fn failure_items(d: &Bound<'_, PyDict>, failure: &Option<crate::ode::Failure>) -> PyResult<()> {
    match failure {
        Some(f) => {
            d.set_item("failure", f.to_string())?;
            d.set_item("failure_time_s", f.t)?;
        }
        None => {
            d.set_item("failure", py_none(d.py()))?;
            d.set_item("failure_time_s", py_none(d.py()))?;
        }
    }
    Ok(())
}

fn py_none(py: Python<'_>) -> Bound<'_, PyAny> {
    py.None().into_bound(py)
}

/// U_n(L(t)) [–] of the kept modes at each time, (n, mode_count).
#[pyfunction]
fn mode_end_values<'py>(
    py: Python<'py>,
    params_: PyParams,
    t_s: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let p = params(params_)?;
    multimode::check_mode_count(&p).map_err(to_pyerr)?;
    let t = vec1(&t_s);
    for &time in &t {
        modes::check_length(&p, p.length_m(time)).map_err(to_pyerr)?;
    }
    Ok(end_values(&p, &t)?.into_pyarray(py))
}

/// Validates parameters (MODEL.md §1); with `stochastic`, also eq. 14.
#[pyfunction]
fn validate_params(params_: PyParams, stochastic: bool) -> PyResult<()> {
    let p = params(params_)?;
    if stochastic {
        p.validate_stochastic().map_err(to_pyerr)?;
    }
    Ok(())
}

/// λ_n [1/m] of the frequency equation at one length.
#[pyfunction]
fn eigenvalue(params_: PyParams, length_m: f64, n: usize) -> PyResult<f64> {
    let p = params(params_)?;
    modes::eigenvalue(&p, length_m, n).map_err(to_pyerr)
}

/// F(λ) of eq. 9 [N/m].
#[pyfunction]
fn frequency_function(params_: PyParams, length_m: f64, lambda_per_m: f64) -> PyResult<f64> {
    let p = params(params_)?;
    Ok(modes::frequency_function(&p, length_m, lambda_per_m))
}

/// Modal properties of mode `params.mode` at each length; a dict of 1-D arrays.
#[pyfunction]
fn modal_properties<'py>(
    py: Python<'py>,
    params_: PyParams,
    length_m: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let lengths = vec1(&length_m);
    for &l in &lengths {
        modes::check_length(&p, l).map_err(to_pyerr)?;
    }
    let props = detached(py, || {
        lengths
            .iter()
            .map(|&l| modes::modal_properties(&p, l, p.mode))
            .collect::<Result<Vec<_>, _>>()
    })?;
    let d = PyDict::new(py);
    let column = |f: fn(&modes::ModalProperties) -> f64| -> Bound<'py, numpy::PyArray1<f64>> {
        props
            .iter()
            .map(f)
            .collect::<Array1<f64>>()
            .into_pyarray(py)
    };
    d.set_item("length_m", column(|m| m.length_m))?;
    d.set_item("eigenvalue_per_m", column(|m| m.eigenvalue_per_m))?;
    d.set_item("modal_mass_kg", column(|m| m.modal_mass_kg))?;
    d.set_item("omega_rad_per_s", column(|m| m.omega_rad_per_s))?;
    d.set_item("omega_tilde_rad_per_s", column(|m| m.omega_tilde_rad_per_s))?;
    d.set_item(
        "modal_stiffness_n_per_m",
        column(|m| m.modal_stiffness_n_per_m),
    )?;
    d.set_item(
        "geometric_stiffness_n_per_m",
        column(|m| m.geometric_stiffness_n_per_m),
    )?;
    d.set_item(
        "modal_damping_n_s_per_m",
        column(|m| m.modal_damping_n_s_per_m),
    )?;
    d.set_item("kappa_per_m", column(|m| m.kappa_per_m))?;
    d.set_item("c_per_m", column(|m| m.c_per_m))?;
    d.set_item("shape_integral_m", column(|m| m.shape_integral_m))?;
    d.set_item("gamma_per_m", column(|m| m.gamma_per_m))?;
    d.set_item("w_integral", column(|m| m.w_integral))?;
    d.set_item("h_integral", column(|m| m.h_integral))?;
    d.set_item("i1_m", column(|m| m.i1_m))?;
    d.set_item("i2_m2", column(|m| m.i2_m2))?;
    d.set_item("end_value", column(|m| m.end_value))?;
    d.set_item("end_slope_per_m", column(|m| m.end_slope_per_m))?;
    d.set_item("bending_at_car", column(|m| m.bending_at_car))?;
    d.set_item("w_per_m", column(|m| m.w_per_m))?;
    d.set_item("b0", column(|m| m.b0))?;
    d.set_item("b1", column(|m| m.b1))?;
    d.set_item("b2", column(|m| m.b2))?;
    d.set_item("e0", column(|m| m.excitation[0]))?;
    d.set_item("e1", column(|m| m.excitation[1]))?;
    d.set_item("e2", column(|m| m.excitation[2]))?;
    d.set_item("strain_qv", column(|m| m.strain_qv))?;
    Ok(d)
}

/// Classic TMD tuning (MODEL.md §5.4) as a dict.
#[pyfunction]
fn tune_tmd<'py>(
    py: Python<'py>,
    params_: PyParams,
    length_m: f64,
    mass_ratio: f64,
    frequency: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let f = TuningFrequency::parse(frequency).map_err(to_pyerr)?;
    let t = modes::tune_tmd(&p, length_m, mass_ratio, f).map_err(to_pyerr)?;
    let d = PyDict::new(py);
    d.set_item("length_m", t.length_m)?;
    d.set_item("mass_ratio", t.mass_ratio)?;
    d.set_item("target_omega_rad_per_s", t.target_omega_rad_per_s)?;
    d.set_item("mass_kg", t.mass_kg)?;
    d.set_item("stiffness_n_per_m", t.stiffness_n_per_m)?;
    d.set_item("damping_n_s_per_m", t.damping_n_s_per_m)?;
    d.set_item("damping_ratio", t.damping_ratio)?;
    Ok(d)
}

/// Shortest length at which the chosen modal frequency equals Ω₀ [m].
#[pyfunction]
fn resonance_length(py: Python<'_>, params_: PyParams, frequency: &str) -> PyResult<f64> {
    let p = params(params_)?;
    let f = TuningFrequency::parse(frequency).map_err(to_pyerr)?;
    detached(py, || modes::resonance_length(&p, f))
}

/// Right-hand side of the deterministic model (MODEL.md §4) at (t, y).
#[pyfunction]
fn deterministic_rhs<'py>(
    py: Python<'py>,
    params_: PyParams,
    t_s: f64,
    y: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let p = params(params_)?;
    let y: deterministic::State = svector(&y, "y").map_err(to_pyerr)?;
    let system = deterministic::Deterministic::new(&p).map_err(to_pyerr)?;
    let mut dy = y;
    system.rhs(&mut system.workspace(), t_s, &y, &mut dy);
    Ok(dy.iter().copied().collect::<Array1<f64>>().into_pyarray(py))
}

/// Solves the deterministic model; a dict with t_s, state, v0, length_m, stats, failure.
#[pyfunction]
#[pyo3(signature = (params_, t_eval_s, rtol, atol, max_steps, first_step, max_step))]
fn solve_deterministic<'py>(
    py: Python<'py>,
    params_: PyParams,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: PyAtol<'py>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let opts = options(rtol, atol, max_steps, first_step, max_step);
    if p.mode_count > 1 {
        let system = multimode::MultiDeterministic::new(&p).map_err(to_pyerr)?;
        let y0 = nalgebra::DVector::zeros(2 * p.mode_count + 4);
        let (sol, core_s) =
            integrate_interruptible(py, &system, y0, p.duration_s, output(t_eval_s), opts)?;
        return with_core_time(DeterministicArrays::new(&p, sol).into_dict(py)?, core_s);
    }
    let system = deterministic::Deterministic::new(&p).map_err(to_pyerr)?;
    let (sol, core_s) = integrate_interruptible(
        py,
        &system,
        deterministic::State::zeros(),
        p.duration_s,
        output(t_eval_s),
        opts,
    )?;
    with_core_time(DeterministicArrays::new(&p, sol).into_dict(py)?, core_s)
}

/// U_n(L(t)) at each output time, (n, N): the mode shapes at the car, for v̄_M = Σ U_n q_n.
fn end_values(p: &crate::Params, t: &[f64]) -> PyResult<Array2<f64>> {
    let n_modes = p.mode_count;
    let mut out = Array2::zeros((t.len(), n_modes));
    let mut roots: Vec<Option<f64>> = vec![None; n_modes];
    for (k, &time) in t.iter().enumerate() {
        let l = p.length_m(time);
        for (r, root) in roots.iter_mut().enumerate() {
            let lam = modes::eigenvalue_near(p, l, p.mode + r, *root).map_err(to_pyerr)?;
            *root = Some(lam * l);
            out[[k, r]] = (lam * l).sin();
        }
    }
    Ok(out)
}

/// A deterministic solution laid out as the Python result's arrays: t_s (n,), state (n, d),
/// the sway v₀ (n,) and the length L (n,) at the output times. Built without the GIL (in a
/// batch, on the worker threads).
struct DeterministicArrays {
    t: Vec<f64>,
    state: Array2<f64>,
    v0: Vec<f64>,
    length_m: Vec<f64>,
    stats: crate::ode::Stats,
    failure: Option<crate::ode::Failure>,
}

impl DeterministicArrays {
    fn new<S: OdeState>(p: &crate::Params, sol: Solution<S>) -> Self {
        let dim = 2 * p.mode_count + 4;
        let mut state = Vec::with_capacity(sol.t.len() * dim);
        for y in &sol.y {
            state.extend_from_slice(&y.as_slice()[..dim]);
        }
        DeterministicArrays {
            state: Array2::from_shape_vec((sol.t.len(), dim), state).expect("n·dim values"),
            v0: sol
                .t
                .iter()
                .map(|&t| deterministic::harmonic_sway(p, t).v0)
                .collect(),
            length_m: sol.t.iter().map(|&t| p.length_m(t)).collect(),
            t: sol.t,
            stats: sol.stats,
            failure: sol.failure,
        }
    }

    /// The result dict (the arrays move into NumPy without copies).
    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("t_s", Array1::from(self.t).into_pyarray(py))?;
        d.set_item("state", self.state.into_pyarray(py))?;
        d.set_item("v0", Array1::from(self.v0).into_pyarray(py))?;
        d.set_item("length_m", Array1::from(self.length_m).into_pyarray(py))?;
        d.set_item("stats", stats_dict(py, &self.stats)?)?;
        failure_items(&d, &self.failure)?;
        Ok(d)
    }
}

/// α of eq. 14 [1/s].
#[pyfunction]
fn filter_alpha(params_: PyParams) -> PyResult<f64> {
    let p = params(params_)?;
    filter::alpha(&p).map_err(to_pyerr)
}

/// Stationary Var[v₀] of the filter [m²] for a given α.
#[pyfunction]
fn stationary_v0_variance(params_: PyParams, alpha: f64) -> PyResult<f64> {
    let p = params(params_)?;
    Ok(filter::stationary_v0_variance(&p, alpha))
}

fn stochastic(p: PyParams) -> PyResult<Stochastic> {
    Stochastic::new(&params(p)?).map_err(to_pyerr)
}

/// The drift c(Y, t) of eq. 17.
#[pyfunction]
fn drift<'py>(
    py: Python<'py>,
    params_: PyParams,
    t_s: f64,
    y: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let model = stochastic(params_)?;
    let y: moments::State = svector(&y, "y").map_err(to_pyerr)?;
    let c = model.drift(t_s, &y).map_err(to_pyerr)?;
    Ok(c.iter().copied().collect::<Array1<f64>>().into_pyarray(py))
}

/// The diffusion vector b.
#[pyfunction]
fn diffusion<'py>(
    py: Python<'py>,
    params_: PyParams,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let model = stochastic(params_)?;
    Ok(model
        .diffusion()
        .iter()
        .copied()
        .collect::<Array1<f64>>()
        .into_pyarray(py))
}

/// (E[c], B) for Y ~ N(mean, cov) at time t.
#[pyfunction]
fn linearize<'py>(
    py: Python<'py>,
    params_: PyParams,
    t_s: f64,
    mean: PyReadonlyArray1<'py, f64>,
    cov: PyReadonlyArray2<'py, f64>,
) -> PyResult<VectorAndMatrix<'py>> {
    let model = stochastic(params_)?;
    let mean: moments::State = svector(&mean, "mean").map_err(to_pyerr)?;
    let cov: moments::Matrix = smatrix(&cov, "cov").map_err(to_pyerr)?;
    let lin = model.linearize(t_s, &mean, &cov).map_err(to_pyerr)?;
    let e = lin
        .expected_drift
        .iter()
        .copied()
        .collect::<Array1<f64>>()
        .into_pyarray(py);
    let b = Array2::from_shape_fn((DIM, DIM), |(i, j)| lin.jacobian[(i, j)]).into_pyarray(py);
    Ok((e, b))
}

/// (μ̇, Σ̇) of the moment equations at time t.
#[pyfunction]
fn moment_rhs<'py>(
    py: Python<'py>,
    params_: PyParams,
    t_s: f64,
    mean: PyReadonlyArray1<'py, f64>,
    cov: PyReadonlyArray2<'py, f64>,
) -> PyResult<VectorAndMatrix<'py>> {
    let p = params(params_)?;
    if p.mode_count > 1 {
        let model = multimode::MultiStochastic::new(&p).map_err(to_pyerr)?;
        let d = model.dim();
        let (m, c) = (mean.as_array(), cov.as_array());
        if m.len() != d || c.shape() != [d, d] {
            return Err(to_pyerr(CablersError::invalid(
                "mean",
                format!("shapes {:?} and {:?}", m.shape(), c.shape()),
                format!(
                    "must be ({d},) and ({d}, {d}) for mode_count = {}",
                    p.mode_count
                ),
            )));
        }
        let mean = nalgebra::DVector::from_fn(d, |i, _| m[i]);
        let cov = nalgebra::DMatrix::from_fn(d, d, |i, j| c[[i, j]]);
        let (e, b) = model.linearize(t_s, &mean, &cov).map_err(to_pyerr)?;
        let bs = &b * &cov;
        let noise = model.diffusion();
        let dc = &bs + bs.transpose() + &noise * noise.transpose();
        let e = e.iter().copied().collect::<Array1<f64>>().into_pyarray(py);
        return Ok((
            e,
            Array2::from_shape_fn((d, d), |(i, j)| dc[(i, j)]).into_pyarray(py),
        ));
    }
    let model = Stochastic::new(&p).map_err(to_pyerr)?;
    let mean: moments::State = svector(&mean, "mean").map_err(to_pyerr)?;
    let cov: moments::Matrix = smatrix(&cov, "cov").map_err(to_pyerr)?;
    let (dm, dc) = model.moment_rhs(t_s, &mean, &cov).map_err(to_pyerr)?;
    let e = dm.iter().copied().collect::<Array1<f64>>().into_pyarray(py);
    let b = Array2::from_shape_fn((DIM, DIM), |(i, j)| dc[(i, j)]).into_pyarray(py);
    Ok((e, b))
}

/// Length-dependent coefficients at one length (for tests and inspection).
#[pyfunction]
fn coefficients<'py>(
    py: Python<'py>,
    params_: PyParams,
    length_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    modes::check_length(&p, length_m).map_err(to_pyerr)?;
    let c = Coefficients::at(&p, length_m).map_err(to_pyerr)?;
    let d = PyDict::new(py);
    d.set_item("modal_mass_kg", c.modal_mass_kg)?;
    d.set_item("damping_n_s_per_m", c.damping_n_s_per_m)?;
    d.set_item("stiffness_n_per_m", c.stiffness_n_per_m)?;
    d.set_item("strain", c.strain.to_vec())?;
    d.set_item("excitation", c.excitation.to_vec())?;
    Ok(d)
}

/// Solves the moment equations; a dict with t_s, mean (n, 9), cov (n, 9, 9), stats, failure.
#[pyfunction]
#[pyo3(signature = (params_, t_eval_s, rtol, atol, mean0, cov0, max_steps, first_step, max_step))]
#[allow(clippy::too_many_arguments)]
fn solve_moments<'py>(
    py: Python<'py>,
    params_: PyParams,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: PyAtol<'py>,
    mean0: Option<PyReadonlyArray1<'py, f64>>,
    cov0: Option<PyReadonlyArray2<'py, f64>>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    if p.mode_count > 1 {
        let opts = options(rtol, atol, max_steps, first_step, max_step);
        let floor = variance_floor_dim(&opts, 2 * p.mode_count + 7).map_err(to_pyerr)?;
        let model = multimode::MultiStochastic::new(&p).map_err(to_pyerr)?;
        let dim = model.dim();
        let mean0 = match mean0 {
            Some(m) => {
                let v = vec1(&m);
                if v.len() != dim {
                    return Err(to_pyerr(CablersError::invalid(
                        "mean0",
                        format!("shape ({},)", v.len()),
                        format!("must have shape ({dim},) for mode_count = {}", p.mode_count),
                    )));
                }
                nalgebra::DVector::from_vec(v)
            }
            None => model.initial_mean(),
        };
        let cov0 = match cov0 {
            Some(c) => {
                let a = c.as_array();
                if a.shape() != [dim, dim] {
                    return Err(to_pyerr(CablersError::invalid(
                        "cov0",
                        format!("shape {:?}", a.shape()),
                        format!(
                            "must have shape ({dim}, {dim}) for mode_count = {}",
                            p.mode_count
                        ),
                    )));
                }
                nalgebra::DMatrix::from_fn(dim, dim, |i, j| a[[i, j]])
            }
            None => nalgebra::DMatrix::zeros(dim, dim),
        };
        moments::check_initial_dyn(&mean0, &cov0).map_err(to_pyerr)?;
        let system = multimode::MultiMomentSystem::new(model, floor);
        let y0 = multimode::pack(&mean0, &cov0);
        let (sol, core_s) =
            integrate_interruptible(py, &system, y0, p.duration_s, output(t_eval_s), opts)?;
        return with_core_time(MomentArrays::new(sol, dim).into_dict(py)?, core_s);
    }
    let model = Stochastic::new(&p).map_err(to_pyerr)?;
    let mean0 = match mean0 {
        Some(m) => svector(&m, "mean0").map_err(to_pyerr)?,
        None => model.initial_mean(),
    };
    let cov0 = match cov0 {
        Some(c) => smatrix(&c, "cov0").map_err(to_pyerr)?,
        None => moments::Matrix::zeros(),
    };
    moments::check_initial(&mean0, &cov0).map_err(to_pyerr)?;
    let opts = options(rtol, atol, max_steps, first_step, max_step);
    let floor = variance_floor(&opts).map_err(to_pyerr)?;
    let t_end = model.params().duration_s;
    let system = moments::MomentSystem::new(model, floor);
    let (sol, core_s) = integrate_interruptible(
        py,
        &system,
        moments::pack(&mean0, &cov0),
        t_end,
        output(t_eval_s),
        opts,
    )?;
    with_core_time(MomentArrays::new(sol, DIM).into_dict(py)?, core_s)
}

/// The absolute tolerance of the covariances (the PSD check's floor), checking the atol shape.
fn variance_floor(opts: &Options) -> Result<f64, CablersError> {
    variance_floor_dim(opts, DIM)
}

/// [`variance_floor`] for a stochastic state of dimension `dim`.
fn variance_floor_dim(opts: &Options, dim: usize) -> Result<f64, CablersError> {
    let packed = dim + dim * (dim + 1) / 2;
    match &opts.atol {
        crate::ode::Atol::Scalar(a) => Ok(*a),
        crate::ode::Atol::PerComponent(v) => {
            if v.len() != packed {
                return Err(CablersError::invalid(
                    "atol",
                    format!("array of length {}", v.len()),
                    format!(
                        "must be a scalar or have {packed} entries ({dim} means, then the upper \
                         triangle of the covariance)"
                    ),
                ));
            }
            Ok(v[dim..].iter().copied().fold(0.0, f64::max))
        }
    }
}

/// The matrices of MODEL.md §9.3 for the modes `mode .. mode + mode_count − 1` at one length.
#[pyfunction]
fn modal_matrices<'py>(
    py: Python<'py>,
    params_: PyParams,
    length_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    modes::check_length(&p, length_m).map_err(to_pyerr)?;
    multimode::check_mode_count(&p).map_err(to_pyerr)?;
    let ms = multimode::ModeSet::new(&p, length_m, None).map_err(to_pyerr)?;
    let n = ms.modes.len();
    let d = PyDict::new(py);
    let mat = |m: &nalgebra::DMatrix<f64>| {
        Array2::from_shape_fn((n, n), |(i, j)| m[(i, j)]).into_pyarray(py)
    };
    let vec =
        |v: &nalgebra::DVector<f64>| v.iter().copied().collect::<Array1<f64>>().into_pyarray(py);
    d.set_item("modes", ms.modes.clone())?;
    d.set_item("S", mat(&ms.s))?;
    d.set_item("kappa", mat(&ms.kappa))?;
    d.set_item("W", mat(&ms.w))?;
    d.set_item("X", mat(&ms.x))?;
    d.set_item("H", mat(&ms.h))?;
    d.set_item("Gamma", mat(&ms.gamma))?;
    d.set_item("J", mat(&ms.j))?;
    d.set_item("C", mat(&ms.c))?;
    d.set_item("K", mat(&ms.geometric_stiffness))?;
    d.set_item("mass_matrix", mat(&ms.mass_matrix(&p)))?;
    d.set_item(
        "string_stiffness_matrix",
        mat(&ms.string_stiffness_matrix(&p)),
    )?;
    d.set_item("eigenvalue_per_m", vec(&ms.eigenvalues_per_m))?;
    d.set_item("end_value", vec(&ms.end_values))?;
    d.set_item("end_slope_per_m", vec(&ms.end_slopes_per_m))?;
    d.set_item("i1_m", vec(&ms.i1_m))?;
    d.set_item("i2_m2", vec(&ms.i2_m2))?;
    d.set_item("modal_mass_kg", vec(&ms.modal_mass_kg))?;
    d.set_item("modal_stiffness_n_per_m", vec(&ms.modal_stiffness_n_per_m))?;
    d.set_item("omega_rad_per_s", vec(&ms.omega_rad_per_s))?;
    d.set_item("omega_tilde_rad_per_s", vec(&ms.omega_tilde_rad_per_s))?;
    d.set_item("modal_damping_n_s_per_m", vec(&ms.modal_damping_n_s_per_m))?;
    d.set_item("e0", vec(&ms.excitation[0]))?;
    d.set_item("e1", vec(&ms.excitation[1]))?;
    d.set_item("e2", vec(&ms.excitation[2]))?;
    d.set_item("strain_qv", vec(&ms.strain_qv))?;
    d.set_item("bending_at_car", ms.bending_at_car)?;
    d.set_item("w_per_m", ms.w_per_m)?;
    Ok(d)
}

/// A moment solution laid out as the Python result's arrays: t_s (n,), mean (n, d),
/// cov (n, d, d) and std (n, d) (√max(Σᵢᵢ, 0)), from the packed states [μ, upper triangle of Σ
/// row by row]. Built without the GIL (in a batch, on the worker threads).
struct MomentArrays {
    t: Vec<f64>,
    mean: Array2<f64>,
    cov: Array3<f64>,
    std: Array2<f64>,
    stats: crate::ode::Stats,
    failure: Option<crate::ode::Failure>,
}

impl MomentArrays {
    fn new<S: OdeState>(sol: Solution<S>, dim: usize) -> Self {
        let n = sol.t.len();
        // Position of Σ_ij in the packed state, row-major over (i, j).
        let mut packed = vec![0; dim * dim];
        for (k, (i, j)) in moments::upper_triangle(dim).enumerate() {
            packed[i * dim + j] = dim + k;
            packed[j * dim + i] = dim + k;
        }
        let diagonal: Vec<usize> = (0..dim).map(|i| packed[i * dim + i]).collect();
        let mut means = Vec::with_capacity(n * dim);
        let mut covs = Vec::with_capacity(n * dim * dim);
        let mut stds = Vec::with_capacity(n * dim);
        for y in &sol.y {
            let y = y.as_slice();
            means.extend_from_slice(&y[..dim]);
            covs.extend(packed.iter().map(|&k| y[k]));
            stds.extend(diagonal.iter().map(|&k| y[k].max(0.0).sqrt()));
        }
        MomentArrays {
            mean: Array2::from_shape_vec((n, dim), means).expect("n·dim values"),
            cov: Array3::from_shape_vec((n, dim, dim), covs).expect("n·dim² values"),
            std: Array2::from_shape_vec((n, dim), stds).expect("n·dim values"),
            t: sol.t,
            stats: sol.stats,
            failure: sol.failure,
        }
    }

    /// The result dict (the arrays move into NumPy without copies).
    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("t_s", Array1::from(self.t).into_pyarray(py))?;
        d.set_item("mean", self.mean.into_pyarray(py))?;
        d.set_item("cov", self.cov.into_pyarray(py))?;
        d.set_item("std", self.std.into_pyarray(py))?;
        d.set_item("stats", stats_dict(py, &self.stats)?)?;
        failure_items(&d, &self.failure)?;
        Ok(d)
    }
}

/// A rayon pool of `threads` workers (`None`: one per core), built for this call. A pool per call
/// (rather than rayon's global pool) keeps the solvers usable in a process forked after an
/// earlier call (e.g. a `ProcessPoolExecutor` worker): a global pool's threads do not survive
/// `fork`, and using it there deadlocks. Building one costs ~0.1 ms.
fn pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    let n = match threads {
        Some(0) => {
            return Err(to_pyerr(CablersError::invalid(
                "threads",
                0,
                "must be ≥ 1 or None",
            )))
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Runs `work` on a helper thread, with the GIL released, while this thread checks for Ctrl-C
/// every 50 ms; on an interrupt it calls `cancel`, waits for `work` to return and raises the
/// `KeyboardInterrupt`. A panic in `work` becomes a `RuntimeError`.
fn run_interruptible<R: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> R + Send,
    cancel: impl Fn(),
) -> PyResult<R> {
    let outcome = std::thread::scope(|scope| {
        let (sender, receiver) = std::sync::mpsc::channel();
        scope.spawn(move || {
            // The receiver outlives this thread (the scope joins it first).
            let _ = sender.send(catch_unwind(AssertUnwindSafe(work)));
        });
        // (The receiver is not Sync: it moves into each detached closure and back.)
        let mut receiver = receiver;
        loop {
            let (back, poll) = py.detach(move || {
                let poll = receiver.recv_timeout(std::time::Duration::from_millis(50));
                (receiver, poll)
            });
            receiver = back;
            match poll {
                Ok(result) => return Ok(result),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(interrupt) = py.check_signals() {
                        cancel();
                        let _ = py.detach(move || receiver.recv());
                        return Err(interrupt);
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Ok(Err(Box::new("the worker thread ended") as _));
                }
            }
        }
    })?;
    outcome.map_err(|_| {
        PyRuntimeError::new_err(
            "internal error in the cablers core (a Rust panic); please report it",
        )
    })
}

/// Runs `job(i)` for i in 0..n on `threads` threads, each taking the next index as soon as it is
/// free (configurations of unequal cost balance), with Ctrl-C checked meanwhile (between jobs);
/// results in index order. An error stops the batch; the error of the lowest failing index is
/// returned.
fn run_batch<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    n: usize,
    job: impl Fn(usize) -> Result<T, CablersError> + Sync,
) -> PyResult<Vec<T>> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let pool = pool(threads)?;
    let cancelled = AtomicBool::new(false);
    let mut out = Vec::with_capacity(n);
    let work = || {
        pool.install(|| crate::parallel::for_each_ordered(0..n, &cancelled, &job, |v| out.push(v)))
    };
    run_interruptible(py, work, || cancelled.store(true, Ordering::Relaxed))?.map_err(to_pyerr)?;
    Ok(out)
}

/// Deterministic solves of many configurations in parallel; a list of dicts.
#[pyfunction]
#[pyo3(signature = (params_list, t_eval_s, rtol, atol, max_steps, first_step, max_step, threads))]
#[allow(clippy::too_many_arguments)]
fn solve_deterministic_batch<'py>(
    py: Python<'py>,
    params_list: Vec<PyParams>,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: PyAtol<'py>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
    threads: Option<usize>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let ps = params_list
        .into_iter()
        .map(params)
        .collect::<PyResult<Vec<_>>>()?;
    for p in &ps {
        multimode::check_mode_count(p).map_err(to_pyerr)?;
    }
    let opts = options(rtol, atol, max_steps, first_step, max_step);
    let out = output(t_eval_s);
    let sols = run_batch(py, threads, ps.len(), |i| {
        let p = &ps[i];
        if p.mode_count > 1 {
            let system = multimode::MultiDeterministic::new(p)?;
            let y0 = nalgebra::DVector::zeros(2 * p.mode_count + 4);
            let sol = crate::ode::integrate(&system, 0.0, y0, p.duration_s, out.clone(), &opts)?;
            Ok(DeterministicArrays::new(p, sol))
        } else {
            let system = deterministic::Deterministic::new(p)?;
            let y0 = deterministic::State::zeros();
            let sol = crate::ode::integrate(&system, 0.0, y0, p.duration_s, out.clone(), &opts)?;
            Ok(DeterministicArrays::new(p, sol))
        }
    })?;
    sols.into_iter()
        .map(|arrays| arrays.into_dict(py))
        .collect()
}

/// Moment solves of many configurations in parallel (§7 initial state); a list of dicts.
#[pyfunction]
#[pyo3(signature = (params_list, t_eval_s, rtol, atol, max_steps, first_step, max_step, threads))]
#[allow(clippy::too_many_arguments)]
fn solve_moments_batch<'py>(
    py: Python<'py>,
    params_list: Vec<PyParams>,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: PyAtol<'py>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
    threads: Option<usize>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let opts = options(rtol, atol, max_steps, first_step, max_step);
    let ps = params_list
        .into_iter()
        .map(params)
        .collect::<PyResult<Vec<_>>>()?;
    let mut floors = Vec::with_capacity(ps.len());
    for p in &ps {
        multimode::check_mode_count(p).map_err(to_pyerr)?;
        p.validate_stochastic().map_err(to_pyerr)?;
        floors.push(variance_floor_dim(&opts, 2 * p.mode_count + 7).map_err(to_pyerr)?);
    }
    let out = output(t_eval_s);
    let sols = run_batch(py, threads, ps.len(), |i| {
        let p = &ps[i];
        if p.mode_count > 1 {
            let model = multimode::MultiStochastic::new(p)?;
            let system = multimode::MultiMomentSystem::new(model, floors[i]);
            let d = system.model().dim();
            let zero = nalgebra::DMatrix::zeros(d, d);
            let y0 = multimode::pack(&system.model().initial_mean(), &zero);
            let sol = crate::ode::integrate(&system, 0.0, y0, p.duration_s, out.clone(), &opts)?;
            Ok(MomentArrays::new(sol, d))
        } else {
            let system = moments::MomentSystem::new(Stochastic::new(p)?, floors[i]);
            let mean0 = system.model().initial_mean();
            let y0 = moments::pack(&mean0, &moments::Matrix::zeros());
            let sol = crate::ode::integrate(&system, 0.0, y0, p.duration_s, out.clone(), &opts)?;
            Ok(MomentArrays::new(sol, DIM))
        }
    })?;
    sols.into_iter()
        .map(|arrays| arrays.into_dict(py))
        .collect()
}

/// Monte Carlo of the nonlinear SDE; a dict with t_s, mean, cov, mean_stderr, n_paths.
#[pyfunction]
#[pyo3(signature = (params_, n_paths, seed, t_eval_s, step_s, threads))]
fn monte_carlo<'py>(
    py: Python<'py>,
    params_: PyParams,
    n_paths: usize,
    seed: u64,
    t_eval_s: PyReadonlyArray1<'py, f64>,
    step_s: f64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let t_eval = vec1(&t_eval_s);
    let pool = pool(threads)?;
    if p.mode_count > 1 {
        // The general N-mode path: one detached run (no Ctrl-C checks inside).
        let run = || multimode::monte_carlo(&p, n_paths, seed, &t_eval, step_s);
        let result = detached_raw(py, || pool.install(run))?;
        let (t, mean, cov) = match result {
            Ok(r) => r,
            Err(err @ CablersError::PathDiverged { t_s, .. }) => {
                let d = PyDict::new(py);
                d.set_item("failure", err.to_string())?;
                d.set_item("failure_time_s", t_s)?;
                d.set_item("n_paths", 0)?;
                return Ok(d);
            }
            Err(err) => return Err(to_pyerr(err)),
        };
        let dim = 2 * p.mode_count + 7;
        let n = t.len();
        let se = Array2::from_shape_fn((n, dim), |(k, i)| {
            (cov[k][(i, i)].max(0.0) / n_paths as f64).sqrt()
        });
        let d = PyDict::new(py);
        d.set_item("t_s", Array1::from(t).into_pyarray(py))?;
        d.set_item(
            "mean",
            Array2::from_shape_fn((n, dim), |(k, i)| mean[k][i]).into_pyarray(py),
        )?;
        let cov_array = Array3::from_shape_fn((n, dim, dim), |(k, i, j)| cov[k][(i, j)]);
        d.set_item("cov", cov_array.into_pyarray(py))?;
        d.set_item("mean_stderr", se.into_pyarray(py))?;
        d.set_item("n_paths", n_paths)?;
        d.set_item("failure", py_none(py))?;
        d.set_item("failure_time_s", py_none(py))?;
        return Ok(d);
    }
    let plan = detached(py, || {
        pool.install(|| mc::Plan::new(&p, n_paths, seed, &t_eval, step_s))
    })?;
    // The run goes on a helper thread; this one checks for Ctrl-C meanwhile and cancels it.
    let mut total = plan.empty_moments();
    let outcome = {
        let (plan, pool, total) = (&plan, &pool, &mut total);
        run_interruptible(
            py,
            move || pool.install(|| plan.run_chunks(0..plan.n_chunks(), total)),
            || plan.cancel(),
        )?
    };
    let mut failure: Option<(String, f64)> = None;
    match outcome {
        Ok(()) => {}
        Err(err @ CablersError::PathDiverged { t_s, .. }) => {
            failure = Some((err.to_string(), t_s));
        }
        Err(err) => return Err(to_pyerr(err)),
    }
    let d = PyDict::new(py);
    match &failure {
        Some((message, t_s)) => {
            d.set_item("failure", message)?;
            d.set_item("failure_time_s", t_s)?;
        }
        None => {
            d.set_item("failure", py_none(py))?;
            d.set_item("failure_time_s", py_none(py))?;
        }
    }
    // The paths finished before a divergence are the partial result (none if n < 2).
    if total.count < 2 {
        d.set_item("n_paths", 0)?;
        return Ok(d);
    }
    let result = plan.finish(total);
    let n = result.t.len();
    d.set_item("t_s", Array1::from(result.t.clone()).into_pyarray(py))?;
    d.set_item(
        "mean",
        Array2::from_shape_fn((n, DIM), |(k, i)| result.mean[k][i]).into_pyarray(py),
    )?;
    d.set_item(
        "cov",
        Array3::from_shape_fn((n, DIM, DIM), |(k, i, j)| result.cov[k][(i, j)]).into_pyarray(py),
    )?;
    d.set_item(
        "mean_stderr",
        Array2::from_shape_fn((n, DIM), |(k, i)| result.mean_stderr[k][i]).into_pyarray(py),
    )?;
    d.set_item("n_paths", result.n_paths)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(validate_params, m)?)?;
    m.add_function(wrap_pyfunction!(eigenvalue, m)?)?;
    m.add_function(wrap_pyfunction!(frequency_function, m)?)?;
    m.add_function(wrap_pyfunction!(modal_properties, m)?)?;
    m.add_function(wrap_pyfunction!(tune_tmd, m)?)?;
    m.add_function(wrap_pyfunction!(resonance_length, m)?)?;
    m.add_function(wrap_pyfunction!(deterministic_rhs, m)?)?;
    m.add_function(wrap_pyfunction!(solve_deterministic, m)?)?;
    m.add_function(wrap_pyfunction!(filter_alpha, m)?)?;
    m.add_function(wrap_pyfunction!(stationary_v0_variance, m)?)?;
    m.add_function(wrap_pyfunction!(drift, m)?)?;
    m.add_function(wrap_pyfunction!(diffusion, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(moment_rhs, m)?)?;
    m.add_function(wrap_pyfunction!(coefficients, m)?)?;
    m.add_function(wrap_pyfunction!(solve_moments, m)?)?;
    m.add_function(wrap_pyfunction!(monte_carlo, m)?)?;
    m.add_function(wrap_pyfunction!(solve_deterministic_batch, m)?)?;
    m.add_function(wrap_pyfunction!(solve_moments_batch, m)?)?;
    m.add_function(wrap_pyfunction!(modal_matrices, m)?)?;
    m.add_function(wrap_pyfunction!(mode_end_values, m)?)?;
    Ok(())
}
