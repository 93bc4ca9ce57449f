//! Python ↔ core conversions: parameters, arrays, errors.

use crate::error::CablersError;
use crate::excitation::{DeterministicSway, Filter};
use crate::ode::{Atol, Stats};
use crate::params::{Formulation, Params};
use crate::travel::Travel;
use nalgebra::{DMatrix, DVector};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The field names of `cablers.Params`, in order (checked against the dataclass by the tests).
pub const PARAMS_FIELDS: [&str; 25] = [
    "rope_count",
    "rope_mass_per_length_kg_per_m",
    "rope_axial_stiffness_n",
    "car_mass_kg",
    "speed_m_per_s",
    "acceleration_m_per_s2",
    "gravity_m_per_s2",
    "building_height_m",
    "initial_length_m",
    "guide_stiffness_n_per_m",
    "sway_frequency_hz",
    "sway_amplitude_m",
    "cable_damping_ratio",
    "tmd_mass_kg",
    "tmd_stiffness_n_per_m",
    "tmd_damping_n_s_per_m",
    "mode",
    "mode_count",
    "duration_s",
    "filter_damping_ratio",
    "noise_intensity_m2_per_s3",
    "formulation",
    "travel",
    "sway",
    "sway_filter",
];

/// Mirror of the Python dataclass, read attribute by attribute. The three models are read as
/// plain data from the dataclass's private properties `_core_travel`, `_core_sway` and
/// `_core_sway_filter` (see `cablers.params`), never by calling into the model objects.
#[derive(FromPyObject)]
pub struct PyParams<'py> {
    rope_count: i64,
    rope_mass_per_length_kg_per_m: f64,
    rope_axial_stiffness_n: f64,
    car_mass_kg: f64,
    speed_m_per_s: f64,
    acceleration_m_per_s2: f64,
    gravity_m_per_s2: f64,
    building_height_m: f64,
    initial_length_m: f64,
    guide_stiffness_n_per_m: f64,
    sway_frequency_hz: f64,
    sway_amplitude_m: f64,
    cable_damping_ratio: f64,
    tmd_mass_kg: f64,
    tmd_stiffness_n_per_m: f64,
    tmd_damping_n_s_per_m: f64,
    mode: i64,
    mode_count: i64,
    duration_s: f64,
    filter_damping_ratio: f64,
    noise_intensity_m2_per_s3: f64,
    formulation: String,
    /// `None` or (breakpoints_s (K + 1,), coefficients (K, 4)).
    #[pyo3(attribute("_core_travel"))]
    travel: Option<(PyReadonlyArray1<'py, f64>, PyReadonlyArray2<'py, f64>)>,
    #[pyo3(attribute("_core_sway"))]
    sway: Option<PySway<'py>>,
    #[pyo3(attribute("_core_sway_filter"))]
    sway_filter: Option<PyFilter<'py>>,
}

/// A deterministic sway as plain data (`Params._core_sway`).
#[derive(FromPyObject)]
pub enum PySway<'py> {
    /// (amplitudes_m, omegas_rad_per_s, phases_rad), each (K,).
    Harmonics(
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
    ),
    /// (breakpoints_s (K + 1,), coefficients (K, 4)).
    Spline(PyReadonlyArray1<'py, f64>, PyReadonlyArray2<'py, f64>),
}

/// A stochastic sway as plain data (`Params._core_sway_filter`).
#[derive(FromPyObject)]
pub enum PyFilter<'py> {
    /// The paper's filter: (damping_ratio, noise_intensity_m2_per_s3, amplitude_m, frequency_hz).
    Paper(f64, f64, f64, f64),
    /// Any filter: (a (F, F), b (F,), c0 (F,), initial_mean (F,), labels, units).
    General(
        PyReadonlyArray2<'py, f64>,
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
        Vec<String>,
        Vec<String>,
    ),
}

/// (K, 4) coefficients as rows.
fn pieces(name: &str, c: &PyReadonlyArray2<'_, f64>) -> Result<Vec<[f64; 4]>, CablersError> {
    let v = c.as_array();
    if v.ncols() != 4 {
        return Err(CablersError::invalid(
            name,
            format!("shape {:?}", v.shape()),
            "must have shape (K, 4)",
        ));
    }
    Ok(v.rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2], r[3]])
        .collect())
}

impl PySway<'_> {
    fn into_sway(self) -> Result<DeterministicSway, CablersError> {
        Ok(match self {
            PySway::Harmonics(a, w, phi) => DeterministicSway::Harmonics {
                amplitudes_m: vec1(&a),
                omegas_rad_per_s: vec1(&w),
                phases_rad: vec1(&phi),
            },
            PySway::Spline(breaks, c) => DeterministicSway::Spline {
                breaks: vec1(&breaks),
                coefficients: pieces("sway.coefficients", &c)?,
            },
        })
    }
}

impl PyFilter<'_> {
    fn into_filter(self) -> Result<Filter, CablersError> {
        match self {
            PyFilter::Paper(zeta, s0, a0, f0) => Filter::paper_matched(zeta, s0, a0, f0),
            PyFilter::General(a, b, c0, mean0, labels, units) => {
                let a = a.as_array();
                let (rows, cols) = (a.nrows(), a.ncols());
                Filter::general(
                    DMatrix::from_fn(rows, cols, |i, j| a[(i, j)]),
                    DVector::from_vec(vec1(&b)),
                    DVector::from_vec(vec1(&c0)),
                    DVector::from_vec(vec1(&mean0)),
                    labels,
                    units,
                )
            }
        }
    }
}

fn count(name: &str, value: i64) -> Result<usize, CablersError> {
    usize::try_from(value)
        .ok()
        .filter(|&v| v >= 1)
        .ok_or_else(|| CablersError::invalid(name, value, "must be an integer ≥ 1"))
}

impl PyParams<'_> {
    /// The core parameters (converted only; the core validates them once per call).
    pub fn into_params(self) -> Result<Params, CablersError> {
        let p = Params {
            rope_count: count("rope_count", self.rope_count)?,
            rope_mass_per_length_kg_per_m: self.rope_mass_per_length_kg_per_m,
            rope_axial_stiffness_n: self.rope_axial_stiffness_n,
            car_mass_kg: self.car_mass_kg,
            speed_m_per_s: self.speed_m_per_s,
            acceleration_m_per_s2: self.acceleration_m_per_s2,
            gravity_m_per_s2: self.gravity_m_per_s2,
            building_height_m: self.building_height_m,
            initial_length_m: self.initial_length_m,
            guide_stiffness_n_per_m: self.guide_stiffness_n_per_m,
            sway_frequency_hz: self.sway_frequency_hz,
            sway_amplitude_m: self.sway_amplitude_m,
            cable_damping_ratio: self.cable_damping_ratio,
            tmd_mass_kg: self.tmd_mass_kg,
            tmd_stiffness_n_per_m: self.tmd_stiffness_n_per_m,
            tmd_damping_n_s_per_m: self.tmd_damping_n_s_per_m,
            mode: count("mode", self.mode)?,
            mode_count: count("mode_count", self.mode_count)?,
            duration_s: self.duration_s,
            filter_damping_ratio: self.filter_damping_ratio,
            noise_intensity_m2_per_s3: self.noise_intensity_m2_per_s3,
            formulation: Formulation::parse(&self.formulation)?,
            travel: match self.travel {
                Some((breaks, c)) => Some(Travel::from_pieces(
                    vec1(&breaks),
                    pieces("travel.coefficients", &c)?,
                )?),
                None => None,
            },
            sway: self.sway.map(PySway::into_sway).transpose()?,
            sway_filter: self.sway_filter.map(PyFilter::into_filter).transpose()?,
        };
        Ok(p)
    }
}

/// Core errors become `ValueError` (bad input), `KeyboardInterrupt` (cancelled) or
/// `RuntimeError`.
impl From<CablersError> for PyErr {
    fn from(err: CablersError) -> PyErr {
        to_pyerr(err)
    }
}

/// See the `From` impl.
pub fn to_pyerr(err: CablersError) -> PyErr {
    match err {
        CablersError::InvalidParameter { .. } | CablersError::RootNotBracketed { .. } => {
            PyValueError::new_err(err.to_string())
        }
        CablersError::Cancelled => PyKeyboardInterrupt::new_err(err.to_string()),
        _ => PyRuntimeError::new_err(err.to_string()),
    }
}

/// An absolute tolerance: a float or a 1-D array of one per component.
#[derive(FromPyObject)]
pub enum PyAtol<'py> {
    Scalar(f64),
    Array(PyReadonlyArray1<'py, f64>),
}

impl PyAtol<'_> {
    pub fn into_atol(self) -> Atol {
        match self {
            PyAtol::Scalar(a) => Atol::Scalar(a),
            PyAtol::Array(a) => Atol::PerComponent(a.as_array().to_vec()),
        }
    }
}

/// A 1-D float array as a Vec.
pub fn vec1(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().to_vec()
}

/// A square 2-D array as a row-major Vec, checking that it is d × d.
pub fn square(
    a: &PyReadonlyArray2<'_, f64>,
    name: &str,
    d: usize,
) -> Result<Vec<f64>, CablersError> {
    let v = a.as_array();
    if v.shape() != [d, d] {
        return Err(CablersError::invalid(
            name,
            format!("shape {:?}", v.shape()),
            format!("must have shape ({d}, {d}) for these parameters"),
        ));
    }
    Ok(v.iter().copied().collect())
}

/// Solver counters as a dict.
pub fn stats_dict<'py>(py: Python<'py>, s: &Stats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_rhs_evals", s.n_rhs_evals)?;
    d.set_item("n_accepted", s.n_accepted)?;
    d.set_item("n_rejected", s.n_rejected)?;
    d.set_item("method", s.method.name())?;
    Ok(d)
}
