//! The `#[pyfunction]`s: convert in, run the core detached from the interpreter (on a helper
//! thread while this one watches for Ctrl-C and cancels the core's token), convert out. No
//! physics and no branching on the mode count.

use super::convert::{square, stats_dict, vec1, PyAtol, PyParams};
use crate::error::CablersError;
use crate::layout::Layout;
use crate::modes::{self, TuningFrequency};
use crate::moments::Stochastic;
use crate::monte_carlo as mc;
use crate::ode::{Atol, Method, Options, Output, RowSolution};
use crate::problem::{Problem, StochasticProblem};
use crate::solve::Cancel;
use crate::{deterministic, filter, galerkin, moments, responses, rice};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// A 1-D and a 2-D array.
type VectorAndMatrix<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
);

const PANIC_MESSAGE: &str = "internal error in the cablers core (a Rust panic); please report it";

/// Runs `f` with the GIL released; a panic becomes a `RuntimeError`, never an abort.
fn detached<T: Send>(
    py: Python<'_>,
    f: impl Send + FnOnce() -> Result<T, CablersError>,
) -> PyResult<T> {
    Ok(py
        .detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|_| PyRuntimeError::new_err(PANIC_MESSAGE))??)
}

fn params(p: PyParams<'_>) -> PyResult<crate::Params> {
    Ok(p.into_params()?)
}

/// Runs `work(cancel)` on a helper thread, with the GIL released, while this thread checks for
/// Ctrl-C every 50 ms; on an interrupt it cancels the token, waits for `work` to return and
/// raises the `KeyboardInterrupt`. A panic in `work` becomes a `RuntimeError`.
fn run_interruptible<R: Send>(
    py: Python<'_>,
    work: impl FnOnce(&Cancel) -> R + Send,
) -> PyResult<R> {
    let cancel = Cancel::default();
    let outcome = std::thread::scope(|scope| {
        let (sender, receiver) = std::sync::mpsc::channel();
        let token = &cancel;
        scope.spawn(move || {
            // The receiver outlives this thread (the scope joins it first).
            let _ = sender.send(catch_unwind(AssertUnwindSafe(|| work(token))));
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
                        cancel.cancel();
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
    outcome.map_err(|_| PyRuntimeError::new_err(PANIC_MESSAGE))
}

/// Records the core's wall time [s] in a result dict's stats.
fn with_core_time<'py>(d: Bound<'py, PyDict>, core_s: f64) -> PyResult<Bound<'py, PyDict>> {
    if let Some(stats) = d.get_item("stats")? {
        stats.set_item("core_time_s", core_s)?;
    }
    Ok(d)
}

/// Runs a solve interruptibly and times it.
fn timed_solve<R: Send>(
    py: Python<'_>,
    solve: impl FnOnce(&Cancel) -> Result<R, CablersError> + Send,
) -> PyResult<(R, f64)> {
    let (result, core_s) = run_interruptible(py, |cancel| {
        let start = std::time::Instant::now();
        let r = solve(cancel);
        (r, start.elapsed().as_secs_f64())
    })?;
    Ok((result?, core_s))
}

fn output(t_eval: Option<PyReadonlyArray1<'_, f64>>) -> Output {
    match t_eval {
        Some(t) => Output::Times(vec1(&t)),
        None => Output::Steps,
    }
}

fn options(
    rtol: f64,
    atol: Atol,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
    method: Method,
) -> Options {
    Options {
        method,
        rtol,
        atol,
        max_steps,
        first_step,
        max_step,
        max_output_values: crate::solve::MAX_OUTPUT_VALUES,
        ..Options::default()
    }
}

/// A batch of `n` solves shares the output cap.
fn batch_share(mut opts: Options, n: usize) -> Options {
    opts.max_output_values /= n.max(1);
    opts
}

/// The moment solve's absolute tolerance: the caller's, or the core's default for `p`.
fn moment_atol(p: &crate::params::Params, atol: Option<&Atol>) -> PyResult<Atol> {
    Ok(match atol {
        Some(a) => a.clone(),
        None => moments::default_atol(p)?,
    })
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

fn array1(py: Python<'_>, v: Vec<f64>) -> Bound<'_, numpy::PyArray1<f64>> {
    Array1::from(v).into_pyarray(py)
}

fn array2(py: Python<'_>, v: Vec<f64>, d: usize) -> PyResult<Bound<'_, numpy::PyArray2<f64>>> {
    let rows = v.len().checked_div(d).unwrap_or(0);
    Ok(Array2::from_shape_vec((rows, d), v)
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
        .into_pyarray(py))
}

/// The state labels and units of these parameters (stochastic: with the filter's states).
#[pyfunction]
fn state_layout(params_: PyParams<'_>, stochastic: bool) -> PyResult<(Vec<String>, Vec<String>)> {
    let p = params(params_)?;
    if stochastic {
        let f = p.filter()?;
        let l = Layout::stochastic(p.mode_count, f.dim());
        Ok((l.labels(f.labels()), l.units(f.units())))
    } else {
        let l = Layout::deterministic(p.mode_count);
        Ok((l.labels(&[]), l.units(&[])))
    }
}

/// The instruction set the wide kernels run on in this process (`CABLERS_ISA` or detected).
#[pyfunction]
fn instruction_set() -> &'static str {
    crate::isa::Isa::detected().name()
}

/// The state labels for `mode_count` modes with the paper's filter (stochastic) or none.
#[pyfunction]
fn state_labels(mode_count: usize, stochastic: bool) -> PyResult<Vec<String>> {
    let p = crate::Params {
        mode_count,
        ..crate::Params::paper()
    };
    let f = crate::excitation::Filter::paper(&p)?;
    Ok(if stochastic {
        Layout::stochastic(mode_count, f.dim()).labels(f.labels())
    } else {
        Layout::deterministic(mode_count).labels(&[])
    })
}

/// U_n(L(t)) [–] of the kept modes at each time, (n, mode_count).
#[pyfunction]
fn mode_end_values<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    t_s: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let p = params(params_)?;
    let t = vec1(&t_s);
    let n = p.mode_count;
    let values = detached(py, || Problem::new(&p)?.end_values(&t))?;
    array2(py, values, n)
}

/// The rows h(t), ḣ(t) of a named response over `[q₁ … q_N, z_d, u_M, v₀]` at each time
/// (docs/model §13), (n, N + 3) each, and the columns it uses.
#[pyfunction]
#[pyo3(signature = (params_, response, t_s, depth_m=None))]
fn response_rows<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    response: &str,
    t_s: PyReadonlyArray1<'py, f64>,
    depth_m: Option<f64>,
) -> PyResult<ResponseRowsRaw<'py>> {
    let p = params(params_)?;
    let t = vec1(&t_s);
    let r = responses::Response::parse(response, depth_m, p.mode_count)?;
    let rows = detached(py, || responses::response_rows(&p, r, &t))?;
    let w = rows.width;
    Ok((
        array2(py, rows.h, w)?,
        array2(py, rows.h_dot, w)?,
        r.columns(p.mode_count),
    ))
}

/// The rows h(t_k) of the responses `responses` ((name, depth_m) each) over
/// `[mechanical states…, v₀]` at the Monte Carlo steps t_k = k `step_s`, k = 0..=`n_steps`,
/// ((n_steps + 1) × (2N + 5) each; docs/model §13): the `crossings` rows of `monte_carlo`, the
/// mode roots solved once per time for all of them.
#[pyfunction]
fn crossing_rows<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    responses: Vec<(String, Option<f64>)>,
    n_steps: usize,
    step_s: f64,
) -> PyResult<Vec<Bound<'py, numpy::PyArray2<f64>>>> {
    let p = params(params_)?;
    let list = responses
        .iter()
        .map(|(name, depth)| responses::Response::parse(name, *depth, p.mode_count))
        .collect::<Result<Vec<_>, _>>()?;
    let rows = detached(py, || responses::step_rows(&p, &list, n_steps, step_s))?;
    let width = 2 * p.mode_count + 5;
    rows.into_iter().map(|r| array2(py, r, width)).collect()
}

/// dλ_n/dL [1/m²] at one length (docs/model §3, §13).
#[pyfunction]
fn eigenvalue_derivative(params_: PyParams<'_>, length_m: f64, n: usize) -> PyResult<f64> {
    let p = params(params_)?;
    Ok(responses::eigenvalue_derivative(&p, length_m, n)?)
}

/// The crossing curves of a Gaussian response (docs/model §13): (rate, expected, pointwise,
/// lower, upper, probability), each (n times, m levels).
#[pyfunction]
#[pyo3(signature = (t_s, mean_y, var_y, mean_ydot, var_ydot, cov_y_ydot, levels_m, two_sided, bandwidth=None))]
#[allow(clippy::too_many_arguments)]
fn exceedance_curves<'py>(
    py: Python<'py>,
    t_s: PyReadonlyArray1<'py, f64>,
    mean_y: PyReadonlyArray1<'py, f64>,
    var_y: PyReadonlyArray1<'py, f64>,
    mean_ydot: PyReadonlyArray1<'py, f64>,
    var_ydot: PyReadonlyArray1<'py, f64>,
    cov_y_ydot: PyReadonlyArray1<'py, f64>,
    levels_m: PyReadonlyArray1<'py, f64>,
    two_sided: bool,
    bandwidth: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let t = vec1(&t_s);
    let (my, vy, mv, vv, c) = (
        vec1(&mean_y),
        vec1(&var_y),
        vec1(&mean_ydot),
        vec1(&var_ydot),
        vec1(&cov_y_ydot),
    );
    let levels = vec1(&levels_m);
    let delta = bandwidth.as_ref().map(vec1);
    let m = levels.len();
    let curves = detached(py, || {
        let g = rice::Gaussian {
            mean_y: &my,
            var_y: &vy,
            mean_v: &mv,
            var_v: &vv,
            cov_yv: &c,
        };
        rice::curves(&t, &g, &levels, two_sided, delta.as_deref())
    })?;
    PyTuple::new(
        py,
        [
            array2(py, curves.rate, m)?,
            array2(py, curves.expected, m)?,
            array2(py, curves.pointwise, m)?,
            array2(py, curves.lower, m)?,
            array2(py, curves.upper, m)?,
            array2(py, curves.probability, m)?,
        ],
    )
}

/// h, ḣ and the used columns of [`response_rows`].
type ResponseRowsRaw<'py> = (
    Bound<'py, numpy::PyArray2<f64>>,
    Bound<'py, numpy::PyArray2<f64>>,
    Vec<usize>,
);

/// Validates parameters (docs/model §1); with `stochastic`, also the filter's rules.
#[pyfunction]
fn validate_params(params_: PyParams<'_>, stochastic: bool) -> PyResult<()> {
    let p = params(params_)?;
    if stochastic {
        StochasticProblem::new(&p)?;
    } else {
        Problem::new(&p)?;
    }
    Ok(())
}

/// λ_n [1/m] of the frequency equation at one length.
#[pyfunction]
fn eigenvalue(params_: PyParams<'_>, length_m: f64, n: usize) -> PyResult<f64> {
    let p = params(params_)?;
    Ok(modes::eigenvalue(&p, length_m, n)?)
}

/// F(λ) of eq. 9 [N/m].
#[pyfunction]
fn frequency_function(params_: PyParams<'_>, length_m: f64, lambda_per_m: f64) -> PyResult<f64> {
    let p = params(params_)?;
    Ok(modes::frequency_function(&p, length_m, lambda_per_m))
}

/// Modal properties of mode `params.mode` at each length; a dict of 1-D arrays.
#[pyfunction]
fn modal_properties<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    length_m: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let lengths = vec1(&length_m);
    let props = detached(py, || {
        lengths
            .iter()
            .map(|&l| {
                modes::check_length(&p, l)?;
                modes::modal_properties(&p, l, p.mode)
            })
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

/// Classic TMD tuning (docs/model §5.4) as a dict.
#[pyfunction]
fn tune_tmd<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    length_m: f64,
    mass_ratio: f64,
    frequency: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let f = TuningFrequency::parse(frequency)?;
    let t = modes::tune_tmd(&p, length_m, mass_ratio, f)?;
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
fn resonance_length(py: Python<'_>, params_: PyParams<'_>, frequency: &str) -> PyResult<f64> {
    let p = params(params_)?;
    let f = TuningFrequency::parse(frequency)?;
    detached(py, || modes::resonance_length(&p, f))
}

/// Right-hand side of the deterministic model (docs/model §4, §9.4) at (t, y).
#[pyfunction]
fn deterministic_rhs<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    t_s: f64,
    y: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let p = params(params_)?;
    let y = vec1(&y);
    let dy = detached(py, || deterministic::rhs(&Problem::new(&p)?, t_s, &y))?;
    Ok(array1(py, dy))
}

/// Solves the deterministic model; a dict with t_s, state, v0, length_m, stats, failure.
#[pyfunction]
#[pyo3(signature = (params_, t_eval_s, rtol, atol, max_steps, first_step, max_step, method = "RK45"))]
#[allow(clippy::too_many_arguments)]
fn solve_deterministic<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: PyAtol<'py>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
    method: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let method = Method::from_name(method)?;
    let opts = options(
        rtol,
        atol.into_atol(),
        max_steps,
        first_step,
        max_step,
        method,
    );
    let out = output(t_eval_s);
    let (arrays, core_s) = timed_solve(py, |cancel| {
        let sol = deterministic::solve(&p, out, &opts, cancel)?;
        DeterministicArrays::new(&p, sol)
    })?;
    with_core_time(arrays.into_dict(py)?, core_s)
}

/// A deterministic solution laid out as the Python result's arrays: t_s (n,), state (n, d),
/// the sway v₀ (n,) and the length L (n,) at the output times. Built without the GIL (in a
/// batch, on the worker threads).
struct DeterministicArrays {
    labels: Vec<String>,
    units: Vec<String>,
    t: Vec<f64>,
    state: Array2<f64>,
    v0: Vec<f64>,
    /// L, V, a on the output grid.
    kinematics: [Vec<f64>; 3],
    stats: crate::ode::Stats,
    failure: Option<crate::ode::Failure>,
}

/// Sets `length_m`, `speed_m_per_s`, `acceleration_m_per_s2` of a result dict.
fn kinematics_items(d: &Bound<'_, PyDict>, kinematics: [Vec<f64>; 3]) -> PyResult<()> {
    let py = d.py();
    let [l, v, a] = kinematics;
    d.set_item("length_m", array1(py, l))?;
    d.set_item("speed_m_per_s", array1(py, v))?;
    d.set_item("acceleration_m_per_s2", array1(py, a))?;
    Ok(())
}

impl DeterministicArrays {
    fn new(p: &crate::Params, sol: RowSolution) -> Result<Self, CablersError> {
        let problem = Problem::new(p)?;
        let dim = problem.layout().dim();
        Ok(DeterministicArrays {
            labels: problem.layout().labels(&[]),
            units: problem.layout().units(&[]),
            state: Array2::from_shape_vec((sol.t.len(), dim), sol.y).expect("n·dim values"),
            v0: sol.t.iter().map(|&t| problem.sway.at(t).v0).collect(),
            kinematics: problem.travel.sample(&sol.t),
            t: sol.t,
            stats: sol.stats,
            failure: sol.failure,
        })
    }

    /// The result dict (the arrays move into NumPy without copies).
    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("labels", self.labels)?;
        d.set_item("units", self.units)?;
        d.set_item("t_s", array1(py, self.t))?;
        d.set_item("state", self.state.into_pyarray(py))?;
        d.set_item("v0", array1(py, self.v0))?;
        kinematics_items(&d, self.kinematics)?;
        d.set_item("stats", stats_dict(py, &self.stats)?)?;
        failure_items(&d, &self.failure)?;
        Ok(d)
    }
}

/// α of eq. 14 [1/s].
#[pyfunction]
fn filter_alpha(params_: PyParams<'_>) -> PyResult<f64> {
    let p = params(params_)?;
    Ok(filter::alpha(&p)?)
}

/// Stationary Var[v₀] of the filter [m²] for a given α.
#[pyfunction]
fn stationary_v0_variance(params_: PyParams<'_>, alpha: f64) -> PyResult<f64> {
    let p = params(params_)?;
    Ok(filter::stationary_v0_variance(&p, alpha))
}

fn stochastic(p: PyParams<'_>) -> PyResult<Stochastic> {
    Ok(Stochastic::new(&params(p)?)?)
}

/// The drift c(Y, t) (eq. 17, docs/model §9.6).
#[pyfunction]
fn drift<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    t_s: f64,
    y: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let model = stochastic(params_)?;
    let y = vec1(&y);
    Ok(array1(py, detached(py, || model.drift(t_s, &y))?))
}

/// The diffusion vector b.
#[pyfunction]
fn diffusion<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    Ok(array1(py, stochastic(params_)?.diffusion()))
}

/// (E[c], B) for Y ~ N(mean, cov) at time t.
#[pyfunction]
fn linearize<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    t_s: f64,
    mean: PyReadonlyArray1<'py, f64>,
    cov: PyReadonlyArray2<'py, f64>,
) -> PyResult<VectorAndMatrix<'py>> {
    let model = stochastic(params_)?;
    let d = model.layout().dim();
    let (mean, cov) = (vec1(&mean), square(&cov, "cov", d)?);
    let (e, b) = detached(py, || model.linearize(t_s, &mean, &cov))?;
    Ok((array1(py, e), array2(py, b, d)?))
}

/// (μ̇, Σ̇) of the moment equations at time t.
#[pyfunction]
fn moment_rhs<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    t_s: f64,
    mean: PyReadonlyArray1<'py, f64>,
    cov: PyReadonlyArray2<'py, f64>,
) -> PyResult<VectorAndMatrix<'py>> {
    let model = stochastic(params_)?;
    let d = model.layout().dim();
    let (mean, cov) = (vec1(&mean), square(&cov, "cov", d)?);
    let (dm, dc) = detached(py, || model.moment_rhs(t_s, &mean, &cov))?;
    Ok((array1(py, dm), array2(py, dc, d)?))
}

/// The coefficients at one length (for tests and inspection), at the parameters' V and a.
#[pyfunction]
fn coefficients<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    length_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    modes::check_length(&p, length_m)?;
    let kin = crate::travel::Kinematics {
        length_m,
        speed_m_per_s: p.speed_m_per_s,
        acceleration_m_per_s2: p.acceleration_m_per_s2,
    };
    let c = crate::model::Coefficients::at(&p, kin)?;
    let d = PyDict::new(py);
    let ms = &c.modes;
    d.set_item("modal_mass_kg", ms.per_mode(|m| m.modal_mass_kg))?;
    d.set_item(
        "damping_n_s_per_m",
        ms.per_mode(|m| m.modal_damping_n_s_per_m),
    )?;
    d.set_item("stiffness_n_per_m", c.packed().stiffness().to_vec())?;
    d.set_item("strain_qv", ms.per_mode(|m| m.strain_qv))?;
    d.set_item(
        "excitation",
        [0, 1, 2].map(|k| ms.per_mode(|m| m.excitation[k])).to_vec(),
    )?;
    Ok(d)
}

/// Solves the moment equations; a dict with t_s, mean (n, d), cov (n, d, d), std, stats,
/// failure.
#[pyfunction]
#[pyo3(signature = (params_, t_eval_s, rtol, atol, mean0, cov0, max_steps, first_step, max_step, method = "RK45"))]
#[allow(clippy::too_many_arguments)]
fn solve_moments<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: Option<PyAtol<'py>>,
    mean0: Option<PyReadonlyArray1<'py, f64>>,
    cov0: Option<PyReadonlyArray2<'py, f64>>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
    method: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let opts = options(
        rtol,
        moment_atol(&p, atol.map(PyAtol::into_atol).as_ref())?,
        max_steps,
        first_step,
        max_step,
        Method::from_name(method)?,
    );
    let out = output(t_eval_s);
    let mean0 = mean0.map(|m| vec1(&m));
    let cov0 = match cov0 {
        Some(c) => {
            let d = StochasticProblem::new(&p)?.layout().dim();
            Some(square(&c, "cov0", d)?)
        }
        None => None,
    };
    let (arrays, core_s) = timed_solve(py, |cancel| {
        let sol = moments::solve(&p, mean0.as_deref(), cov0.as_deref(), out, &opts, cancel)?;
        MomentArrays::new(&p, sol)
    })?;
    with_core_time(arrays.into_dict(py)?, core_s)
}

/// The matrices of docs/model §9.3 for the modes `mode .. mode + mode_count − 1` at one length.
#[pyfunction]
fn modal_matrices<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    length_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    modes::check_length(&p, length_m)?;
    if p.mode_count > Layout::MAX_MODES {
        return Err(CablersError::invalid(
            "mode_count",
            p.mode_count,
            format!("must be ≤ {}", Layout::MAX_MODES),
        )
        .into());
    }
    let kin = crate::travel::Kinematics {
        length_m,
        speed_m_per_s: p.speed_m_per_s,
        acceleration_m_per_s2: p.acceleration_m_per_s2,
    };
    let ms = galerkin::ModeSet::new(&p, kin)?;
    let n = ms.n;
    let d = PyDict::new(py);
    let mat = |m: &[f64]| array2(py, m.to_vec(), n);
    let column = |f: fn(&crate::modes::ModalProperties) -> f64| array1(py, ms.per_mode(f));
    d.set_item("modes", PyTuple::new(py, ms.modes.iter().copied())?)?;
    d.set_item("S", mat(&ms.s)?)?;
    d.set_item("kappa", mat(&ms.kappa)?)?;
    d.set_item("W", mat(&ms.w)?)?;
    d.set_item("X", mat(&ms.x)?)?;
    d.set_item("H", mat(&ms.h)?)?;
    d.set_item("Gamma", mat(&ms.gamma)?)?;
    d.set_item("J", mat(&ms.j)?)?;
    d.set_item("C", mat(&ms.c)?)?;
    d.set_item("K", mat(&ms.geometric_stiffness)?)?;
    d.set_item("mass_matrix", mat(&ms.mass_matrix(&p))?)?;
    d.set_item(
        "string_stiffness_matrix",
        mat(&ms.string_stiffness_matrix(&p))?,
    )?;
    d.set_item("eigenvalue_per_m", column(|m| m.eigenvalue_per_m))?;
    d.set_item("end_value", column(|m| m.end_value))?;
    d.set_item("end_slope_per_m", column(|m| m.end_slope_per_m))?;
    d.set_item("i1_m", column(|m| m.i1_m))?;
    d.set_item("i2_m2", column(|m| m.i2_m2))?;
    d.set_item("modal_mass_kg", column(|m| m.modal_mass_kg))?;
    d.set_item(
        "modal_stiffness_n_per_m",
        column(|m| m.modal_stiffness_n_per_m),
    )?;
    d.set_item("omega_rad_per_s", column(|m| m.omega_rad_per_s))?;
    d.set_item("omega_tilde_rad_per_s", column(|m| m.omega_tilde_rad_per_s))?;
    d.set_item(
        "modal_damping_n_s_per_m",
        column(|m| m.modal_damping_n_s_per_m),
    )?;
    d.set_item("e0", column(|m| m.excitation[0]))?;
    d.set_item("e1", column(|m| m.excitation[1]))?;
    d.set_item("e2", column(|m| m.excitation[2]))?;
    d.set_item("strain_qv", column(|m| m.strain_qv))?;
    d.set_item("bending_at_car", ms.bending_at_car)?;
    d.set_item("w_per_m", ms.w_per_m)?;
    Ok(d)
}

/// A moment solution laid out as the Python result's arrays: t_s (n,), mean (n, d),
/// cov (n, d, d) and std (n, d) (√max(Σᵢᵢ, 0)), from the packed states [μ, upper triangle of Σ
/// row by row]. Built without the GIL (in a batch, on the worker threads).
struct MomentArrays {
    labels: Vec<String>,
    units: Vec<String>,
    kinematics: [Vec<f64>; 3],
    t: Vec<f64>,
    mean: Array2<f64>,
    cov: Array3<f64>,
    std: Array2<f64>,
    stats: crate::ode::Stats,
    failure: Option<crate::ode::Failure>,
}

impl MomentArrays {
    fn new(p: &crate::Params, sol: RowSolution) -> Result<Self, CablersError> {
        let filter = p.filter()?;
        let layout = Layout::stochastic(p.mode_count, filter.dim());
        let dim = layout.dim();
        let n = sol.t.len();
        // Position of Σ_ij in the packed state, row-major over (i, j).
        let packed: Vec<usize> = (0..dim * dim)
            .map(|k| layout.packed_index(k / dim, k % dim))
            .collect();
        let diagonal: Vec<usize> = (0..dim).map(|i| packed[i * dim + i]).collect();
        let mut means = Vec::with_capacity(n * dim);
        let mut covs = Vec::with_capacity(n * dim * dim);
        let mut stds = Vec::with_capacity(n * dim);
        for y in sol.rows() {
            means.extend_from_slice(&y[..dim]);
            covs.extend(packed.iter().map(|&k| y[k]));
            stds.extend(diagonal.iter().map(|&k| y[k].max(0.0).sqrt()));
        }
        Ok(MomentArrays {
            labels: layout.labels(filter.labels()),
            units: layout.units(filter.units()),
            kinematics: p.travel_profile().sample(&sol.t),
            mean: Array2::from_shape_vec((n, dim), means).expect("n·dim values"),
            cov: Array3::from_shape_vec((n, dim, dim), covs).expect("n·dim² values"),
            std: Array2::from_shape_vec((n, dim), stds).expect("n·dim values"),
            t: sol.t,
            stats: sol.stats,
            failure: sol.failure,
        })
    }

    /// The result dict (the arrays move into NumPy without copies).
    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("labels", self.labels)?;
        d.set_item("units", self.units)?;
        kinematics_items(&d, self.kinematics)?;
        d.set_item("t_s", array1(py, self.t))?;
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
        Some(0) => return Err(CablersError::invalid("threads", 0, "must be ≥ 1 or None").into()),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Runs `job(i, cancel)` for i in 0..n on `threads` threads, each taking the next index as soon
/// as it is free (configurations of unequal cost balance), with Ctrl-C checked meanwhile (the
/// token reaches inside each solve); results in index order. Each result carries its own
/// failure; an error (bad input) stops the batch with the lowest failing index's error.
fn run_batch<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    n: usize,
    job: impl Fn(usize, &Cancel) -> Result<T, CablersError> + Sync,
) -> PyResult<Vec<T>> {
    let pool = pool(threads)?;
    let mut out = Vec::with_capacity(n);
    run_interruptible(py, |cancel| {
        pool.install(|| {
            crate::parallel::for_each_ordered(
                0..n,
                cancel.flag(),
                |i| job(i, cancel),
                |v| out.push(v),
            )
        })
    })??;
    Ok(out)
}

/// Deterministic solves of many configurations in parallel; a list of dicts.
#[pyfunction]
#[pyo3(signature = (params_list, t_eval_s, rtol, atol, max_steps, first_step, max_step, threads, method = "RK45"))]
#[allow(clippy::too_many_arguments)]
fn solve_deterministic_batch<'py>(
    py: Python<'py>,
    params_list: Vec<PyParams<'py>>,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: PyAtol<'py>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
    threads: Option<usize>,
    method: &str,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let ps = params_list
        .into_iter()
        .map(params)
        .collect::<PyResult<Vec<_>>>()?;
    let opts = batch_share(
        options(
            rtol,
            atol.into_atol(),
            max_steps,
            first_step,
            max_step,
            Method::from_name(method)?,
        ),
        ps.len(),
    );
    let out = output(t_eval_s);
    let sols = run_batch(py, threads, ps.len(), |i, cancel| {
        let sol = deterministic::solve(&ps[i], out.clone(), &opts, cancel)?;
        DeterministicArrays::new(&ps[i], sol)
    })?;
    sols.into_iter()
        .map(|arrays| arrays.into_dict(py))
        .collect()
}

/// Moment solves of many configurations in parallel (docs/model §7 initial state); a list of
/// dicts.
#[pyfunction]
#[pyo3(signature = (params_list, t_eval_s, rtol, atol, max_steps, first_step, max_step, threads, method = "RK45"))]
#[allow(clippy::too_many_arguments)]
fn solve_moments_batch<'py>(
    py: Python<'py>,
    params_list: Vec<PyParams<'py>>,
    t_eval_s: Option<PyReadonlyArray1<'py, f64>>,
    rtol: f64,
    atol: Option<PyAtol<'py>>,
    max_steps: usize,
    first_step: Option<f64>,
    max_step: f64,
    threads: Option<usize>,
    method: &str,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let atol = atol.map(PyAtol::into_atol);
    let method = Method::from_name(method)?;
    let ps = params_list
        .into_iter()
        .map(params)
        .collect::<PyResult<Vec<_>>>()?;
    let opts = ps
        .iter()
        .map(|p| {
            Ok(batch_share(
                options(
                    rtol,
                    moment_atol(p, atol.as_ref())?,
                    max_steps,
                    first_step,
                    max_step,
                    method,
                ),
                ps.len(),
            ))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let out = output(t_eval_s);
    let sols = run_batch(py, threads, ps.len(), |i, cancel| {
        let sol = moments::solve(&ps[i], None, None, out.clone(), &opts[i], cancel)?;
        MomentArrays::new(&ps[i], sol)
    })?;
    sols.into_iter()
        .map(|arrays| arrays.into_dict(py))
        .collect()
}

/// One response to count: its rows (n_steps + 1, 2N + 5), levels, two-sided.
type PyCrossing<'py> = (PyReadonlyArray2<'py, f64>, PyReadonlyArray1<'py, f64>, bool);

/// Monte Carlo of the nonlinear SDE; a dict with t_s, mean, cov, mean_stderr, n_paths, and
/// the crossing counts of each response in `crossings` (counts, first_passage_s with inf for
/// none, cumulative, paths or None).
#[pyfunction]
#[pyo3(signature = (params_, n_paths, seed, t_eval_s, step_s, threads, crossings=None, store_paths=false))]
#[allow(clippy::too_many_arguments)]
fn monte_carlo<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    n_paths: usize,
    seed: u64,
    t_eval_s: PyReadonlyArray1<'py, f64>,
    step_s: f64,
    threads: Option<usize>,
    crossings: Option<Vec<PyCrossing<'py>>>,
    store_paths: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let t_eval = vec1(&t_eval_s);
    let crossings: Vec<crate::crossings::Crossing> = crossings
        .unwrap_or_default()
        .iter()
        .map(|(rows, levels, two_sided)| crate::crossings::Crossing {
            rows: rows.as_array().iter().copied().collect(),
            levels: vec1(levels),
            two_sided: *two_sided,
        })
        .collect();
    let pool = pool(threads)?;
    let plan = run_interruptible(py, |cancel| {
        pool.install(|| {
            mc::Plan::new_cancellable(&p, n_paths, seed, &t_eval, step_s, cancel)?
                .with_crossings(&crossings, store_paths)
        })
    })??;
    // The run goes on a helper thread; this one checks for Ctrl-C meanwhile and cancels it
    // (the plan's own token reaches inside the chunks).
    let mut total = plan.empty_moments();
    let outcome = {
        let (plan, pool, total) = (&plan, &pool, &mut total);
        run_interruptible(py, move |cancel| {
            pool.install(|| plan.run_chunks(0..plan.n_chunks(), total, cancel))
        })?
    };
    let d = PyDict::new(py);
    match outcome {
        Ok(()) => {
            d.set_item("failure", py_none(py))?;
            d.set_item("failure_time_s", py_none(py))?;
        }
        Err(err @ CablersError::PathDiverged { t_s, .. }) => {
            d.set_item("failure", err.to_string())?;
            d.set_item("failure_time_s", t_s)?;
        }
        Err(err) => return Err(err.into()),
    }
    // The paths finished before a divergence are the partial result (none if n < 2).
    if total.count < 2 {
        d.set_item("n_paths", 0)?;
        return Ok(d);
    }
    let dim = plan.layout().dim();
    d.set_item("labels", plan.labels())?;
    d.set_item("units", plan.units())?;
    let result = plan.finish(total);
    kinematics_items(&d, plan.travel().sample(&result.t))?;
    let flat = |v: Vec<Vec<f64>>| v.into_iter().flatten().collect::<Vec<f64>>();
    let n = result.t.len();
    d.set_item("t_s", array1(py, result.t))?;
    d.set_item("mean", array2(py, flat(result.mean), dim)?)?;
    let cov = Array3::from_shape_vec((n, dim, dim), flat(result.cov))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    d.set_item("cov", cov.into_pyarray(py))?;
    d.set_item("mean_stderr", array2(py, flat(result.mean_stderr), dim)?)?;
    d.set_item("n_paths", result.n_paths)?;
    let tallies = result
        .crossings
        .into_iter()
        .map(|t| {
            let e = PyDict::new(py);
            let m = t.n_levels;
            let counts = t.counts.iter().map(|&c| f64::from(c)).collect();
            e.set_item("counts", array2(py, counts, m)?)?;
            e.set_item("first_passage_s", array2(py, t.first_passage_s, m)?)?;
            e.set_item("cumulative", array2(py, t.cumulative, m)?)?;
            if store_paths {
                e.set_item("paths", array2(py, t.paths, n)?)?;
            } else {
                e.set_item("paths", py_none(py))?;
            }
            Ok(e)
        })
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("crossings", tallies)?;
    Ok(d)
}

/// The lateral linear systems at rest (docs/model §11) at each length: a dict with labels,
/// units, drift (n, d, d), diffusion (n, d), output rows v_bar_M, tmd_stroke, v0 (n, d),
/// end_values (n, N), bending_at_car (n,).
#[pyfunction]
fn rest_systems<'py>(
    py: Python<'py>,
    params_: PyParams<'_>,
    lengths_m: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params(params_)?;
    let lengths = vec1(&lengths_m);
    let systems = detached(py, || crate::parking::rest_systems(&p, &lengths))?;
    let n = systems.len();
    let d = PyDict::new(py);
    let (labels, units) = match systems.first() {
        Some(s) => (s.labels.clone(), s.units.clone()),
        None => (Vec::new(), Vec::new()),
    };
    let dim = labels.len();
    d.set_item("labels", labels)?;
    d.set_item("units", units)?;
    let stack = |f: fn(&crate::parking::RestSystem) -> &Vec<f64>| -> Vec<f64> {
        systems.iter().flat_map(|s| f(s).iter().copied()).collect()
    };
    let drift = Array3::from_shape_vec((n, dim, dim), stack(|s| &s.drift))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    d.set_item("drift", drift.into_pyarray(py))?;
    d.set_item("diffusion", array2(py, stack(|s| &s.diffusion), dim)?)?;
    d.set_item("v_bar_M", array2(py, stack(|s| &s.v_bar_m), dim)?)?;
    d.set_item("tmd_stroke", array2(py, stack(|s| &s.tmd_stroke), dim)?)?;
    d.set_item("v0", array2(py, stack(|s| &s.v0), dim)?)?;
    d.set_item(
        "end_values",
        array2(py, stack(|s| &s.end_values), p.mode_count)?,
    )?;
    d.set_item(
        "bending_at_car",
        array1(py, systems.iter().map(|s| s.bending_at_car).collect()),
    )?;
    Ok(d)
}

/// The default field values of `Params` in the core (`Params::default()`, or `Params::paper()`
/// with `paper`), as a dict keyed like `PARAMS_FIELDS`; the three models are `None` (the scalar
/// fields' constant-acceleration travel, harmonic sway and paper filter). For the test that the
/// Python dataclass's defaults agree with the core's.
#[pyfunction]
#[pyo3(signature = (paper = false))]
fn default_params<'py>(py: Python<'py>, paper: bool) -> PyResult<Bound<'py, PyDict>> {
    let p = if paper {
        crate::Params::paper()
    } else {
        crate::Params::default()
    };
    let d = PyDict::new(py);
    d.set_item("rope_count", p.rope_count)?;
    d.set_item(
        "rope_mass_per_length_kg_per_m",
        p.rope_mass_per_length_kg_per_m,
    )?;
    d.set_item("rope_axial_stiffness_n", p.rope_axial_stiffness_n)?;
    d.set_item("car_mass_kg", p.car_mass_kg)?;
    d.set_item("speed_m_per_s", p.speed_m_per_s)?;
    d.set_item("acceleration_m_per_s2", p.acceleration_m_per_s2)?;
    d.set_item("gravity_m_per_s2", p.gravity_m_per_s2)?;
    d.set_item("building_height_m", p.building_height_m)?;
    d.set_item("initial_length_m", p.initial_length_m)?;
    d.set_item("guide_stiffness_n_per_m", p.guide_stiffness_n_per_m)?;
    d.set_item("sway_frequency_hz", p.sway_frequency_hz)?;
    d.set_item("sway_amplitude_m", p.sway_amplitude_m)?;
    d.set_item("cable_damping_ratio", p.cable_damping_ratio)?;
    d.set_item("tmd_mass_kg", p.tmd_mass_kg)?;
    d.set_item("tmd_stiffness_n_per_m", p.tmd_stiffness_n_per_m)?;
    d.set_item("tmd_damping_n_s_per_m", p.tmd_damping_n_s_per_m)?;
    d.set_item("mode", p.mode)?;
    d.set_item("mode_count", p.mode_count)?;
    d.set_item("duration_s", p.duration_s)?;
    d.set_item("filter_damping_ratio", p.filter_damping_ratio)?;
    d.set_item("noise_intensity_m2_per_s3", p.noise_intensity_m2_per_s3)?;
    d.set_item("formulation", p.formulation.name())?;
    let none = |model_is_set: bool| -> PyResult<Bound<'py, PyAny>> {
        if model_is_set {
            Err(PyRuntimeError::new_err(
                "a default model is set in the core; default_params converts only None",
            ))
        } else {
            Ok(py_none(py))
        }
    };
    d.set_item("travel", none(p.travel.is_some())?)?;
    d.set_item("sway", none(p.sway.is_some())?)?;
    d.set_item("sway_filter", none(p.sway_filter.is_some())?)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rest_systems, m)?)?;
    m.add_function(wrap_pyfunction!(default_params, m)?)?;
    m.add_function(wrap_pyfunction!(validate_params, m)?)?;
    m.add_function(wrap_pyfunction!(state_layout, m)?)?;
    m.add_function(wrap_pyfunction!(state_labels, m)?)?;
    m.add_function(wrap_pyfunction!(instruction_set, m)?)?;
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
    m.add_function(wrap_pyfunction!(response_rows, m)?)?;
    m.add_function(wrap_pyfunction!(crossing_rows, m)?)?;
    m.add_function(wrap_pyfunction!(eigenvalue_derivative, m)?)?;
    m.add_function(wrap_pyfunction!(exceedance_curves, m)?)?;
    m.add("RICE_Z_FORM_MIN_DZ", rice::Z_FORM_MIN_DZ)?;
    m.add("RICE_SWEEP_DZ", rice::SWEEP_DZ)?;
    m.add("RICE_VANMARCKE_EXPONENT", rice::VANMARCKE_EXPONENT)?;
    m.add("MC_MAX_COEFFICIENT_BYTES", mc::MAX_COEFFICIENT_BYTES)?;
    Ok(())
}
