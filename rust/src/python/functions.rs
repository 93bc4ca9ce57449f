//! The `#[pyfunction]`s: convert in, run the core detached from the interpreter, convert out.

use super::convert::{smatrix, stats_dict, svector, to_pyerr, vec1, PyAtol, PyParams};
use crate::error::CablersError;
use crate::model::Coefficients;
use crate::modes::{self, TuningFrequency};
use crate::moments::{self, Stochastic, DIM};
use crate::monte_carlo as mc;
use crate::ode::{Dopri5, OdeSystem, Options, Output, Progress, Solution};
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

/// Integrates with the GIL released, checking for Ctrl-C every few hundred steps.
fn integrate_interruptible<S: OdeSystem + Sync>(
    py: Python<'_>,
    system: &S,
    y0: S::State,
    t_end: f64,
    output: Output,
    options: Options,
) -> PyResult<Solution<S::State>> {
    let mut solver = Dopri5::new(system, 0.0, y0, t_end, output, options).map_err(to_pyerr)?;
    loop {
        let progress = detached(py, || Ok(solver.advance(STEPS_PER_SIGNAL_CHECK)))?;
        if progress == Progress::Finished {
            return Ok(solver.into_solution());
        }
        py.check_signals()?;
    }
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
    system.rhs(t_s, &y, &mut dy);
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
    let system = deterministic::Deterministic::new(&p).map_err(to_pyerr)?;
    let opts = options(rtol, atol, max_steps, first_step, max_step);
    let sol = integrate_interruptible(
        py,
        &system,
        deterministic::State::zeros(),
        p.duration_s,
        output(t_eval_s),
        opts,
    )?;
    deterministic_dict(py, &p, &sol)
}

fn deterministic_dict<'py>(
    py: Python<'py>,
    p: &crate::Params,
    sol: &Solution<deterministic::State>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = sol.t.len();
    let d = PyDict::new(py);
    let state = Array2::from_shape_fn((n, deterministic::DIM), |(k, i)| sol.y[k][i]);
    d.set_item("t_s", Array1::from(sol.t.clone()).into_pyarray(py))?;
    d.set_item("state", state.into_pyarray(py))?;
    let sway: Array1<f64> = sol
        .t
        .iter()
        .map(|&t| deterministic::harmonic_sway(p, t).v0)
        .collect();
    d.set_item("v0", sway.into_pyarray(py))?;
    let lengths: Array1<f64> = sol.t.iter().map(|&t| p.length_m(t)).collect();
    d.set_item("length_m", lengths.into_pyarray(py))?;
    d.set_item("stats", stats_dict(py, &sol.stats)?)?;
    failure_items(&d, &sol.failure)?;
    Ok(d)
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
    let model = stochastic(params_)?;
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
    let model = stochastic(params_)?;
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
    let sol = integrate_interruptible(
        py,
        &system,
        moments::pack(&mean0, &cov0),
        t_end,
        output(t_eval_s),
        opts,
    )?;
    moment_dict(py, &sol)
}

/// The absolute tolerance of the covariances (the PSD check's floor), checking the atol shape.
fn variance_floor(opts: &Options) -> Result<f64, CablersError> {
    match &opts.atol {
        crate::ode::Atol::Scalar(a) => Ok(*a),
        crate::ode::Atol::PerComponent(v) => {
            if v.len() != moments::MOMENT_DIM {
                return Err(CablersError::invalid(
                    "atol",
                    format!("array of length {}", v.len()),
                    format!(
                        "must be a scalar or have {} entries (9 means, 45 covariances)",
                        moments::MOMENT_DIM
                    ),
                ));
            }
            Ok(v[DIM..].iter().copied().fold(0.0, f64::max))
        }
    }
}

fn moment_dict<'py>(
    py: Python<'py>,
    sol: &Solution<moments::MomentState>,
) -> PyResult<Bound<'py, PyDict>> {
    let n = sol.t.len();
    let mut means: Vec<f64> = Vec::with_capacity(n * DIM);
    let mut covs: Vec<f64> = Vec::with_capacity(n * DIM * DIM);
    for y in &sol.y {
        let (mean, cov) = moments::unpack(y);
        means.extend(mean.iter());
        // nalgebra is column-major and Σ is symmetric, so its storage is also row-major.
        covs.extend(cov.iter());
    }
    let means = Array2::from_shape_vec((n, DIM), means).expect("n·9 values");
    let covs = Array3::from_shape_vec((n, DIM, DIM), covs).expect("n·81 values");
    let d = PyDict::new(py);
    d.set_item("t_s", Array1::from(sol.t.clone()).into_pyarray(py))?;
    d.set_item("mean", means.into_pyarray(py))?;
    d.set_item("cov", covs.into_pyarray(py))?;
    d.set_item("stats", stats_dict(py, &sol.stats)?)?;
    failure_items(&d, &sol.failure)?;
    Ok(d)
}

/// A rayon pool of `threads` workers (`None`: the global pool).
fn pool(threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    match threads {
        Some(0) => Err(to_pyerr(CablersError::invalid(
            "threads",
            0,
            "must be ≥ 1 or None",
        ))),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(Some)
            .map_err(|e| PyRuntimeError::new_err(e.to_string())),
        None => Ok(None),
    }
}

/// Runs `job(i)` for i in 0..n in parallel with the GIL released, in blocks (checking for
/// Ctrl-C between blocks); results in index order.
fn run_batch<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    n: usize,
    job: impl Fn(usize) -> Result<T, CablersError> + Sync,
) -> PyResult<Vec<T>> {
    use rayon::prelude::*;
    let pool = pool(threads)?;
    let workers = pool
        .as_ref()
        .map_or_else(rayon::current_num_threads, |p| p.current_num_threads());
    let block = 2 * workers.max(1);
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    while start < n {
        let end = (start + block).min(n);
        let run = || {
            (start..end)
                .into_par_iter()
                .map(&job)
                .collect::<Result<Vec<T>, _>>()
        };
        let part = detached(py, || match &pool {
            Some(pool) => pool.install(run),
            None => run(),
        })?;
        out.extend(part);
        start = end;
        py.check_signals()?;
    }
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
    let systems = ps
        .iter()
        .map(deterministic::Deterministic::new)
        .collect::<Result<Vec<_>, _>>()
        .map_err(to_pyerr)?;
    let opts = options(rtol, atol, max_steps, first_step, max_step);
    let out = output(t_eval_s);
    let sols = run_batch(py, threads, systems.len(), |i| {
        crate::ode::integrate(
            &systems[i],
            0.0,
            deterministic::State::zeros(),
            ps[i].duration_s,
            out.clone(),
            &opts,
        )
    })?;
    sols.iter()
        .zip(&ps)
        .map(|(sol, p)| deterministic_dict(py, p, sol))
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
    let floor = variance_floor(&opts).map_err(to_pyerr)?;
    let systems = params_list
        .into_iter()
        .map(|p| Ok(moments::MomentSystem::new(stochastic(p)?, floor)))
        .collect::<PyResult<Vec<_>>>()?;
    let out = output(t_eval_s);
    let sols = run_batch(py, threads, systems.len(), |i| {
        let system = &systems[i];
        let mean0 = system.model().initial_mean();
        let y0 = moments::pack(&mean0, &moments::Matrix::zeros());
        let t_end = system.model().params().duration_s;
        crate::ode::integrate(system, 0.0, y0, t_end, out.clone(), &opts)
    })?;
    sols.iter().map(|sol| moment_dict(py, sol)).collect()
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
    let in_pool = |f: &(dyn Fn() -> Result<mc::Moments, CablersError> + Sync)| match &pool {
        Some(pool) => pool.install(f),
        None => f(),
    };
    let plan = detached(py, || mc::Plan::new(&p, n_paths, seed, &t_eval, step_s))?;
    // Chunks in batches, so that Ctrl-C is noticed between batches.
    let batch = 2 * rayon::current_num_threads()
        .max(threads.unwrap_or(1))
        .max(1);
    let mut total: Option<mc::Moments> = None;
    let mut failure: Option<(String, f64)> = None;
    let mut start = 0;
    while start < plan.n_chunks() {
        let end = (start + batch).min(plan.n_chunks());
        match detached_raw(py, || in_pool(&|| plan.run_chunks(start..end)))? {
            Ok(part) => match &mut total {
                Some(t) => t.merge(&part),
                None => total = Some(part),
            },
            Err(err @ CablersError::PathDiverged { t_s, .. }) => {
                failure = Some((err.to_string(), t_s));
                break;
            }
            Err(err) => return Err(to_pyerr(err)),
        }
        start = end;
        py.check_signals()?;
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
    let Some(total) = total.filter(|t| t.count >= 2) else {
        d.set_item("n_paths", 0)?;
        return Ok(d);
    };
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
    Ok(())
}
