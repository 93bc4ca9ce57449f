//! The PyO3 layer: the private extension module `cablers._core`. It converts inputs, runs the
//! core with the GIL released (checking for Ctrl-C between chunks of work) and converts outputs;
//! nothing else. The public, documented API is the Python package `cablers`.
#![allow(missing_docs)]

mod convert;
mod functions;

use pyo3::prelude::*;

#[pymodule(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    functions::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The paper's single-mode stochastic state (the default layout); other layouts come from
    // `state_layout(params, stochastic)`.
    m.add(
        "STATE_LABELS",
        crate::layout::Layout::stochastic(1, 3).labels(&["v0".into(), "v0_dot".into(), "X".into()]),
    )?;
    m.add("MAX_MODES", crate::layout::Layout::MAX_MODES)?;
    m.add("MAX_OUTPUT_VALUES", crate::solve::MAX_OUTPUT_VALUES)?;
    m.add("PARAMS_FIELDS", convert::PARAMS_FIELDS.to_vec())?;
    m.add("DEFAULT_MOMENT_RTOL", crate::moments::DEFAULT_RTOL)?;
    m.add("DEFAULT_MOMENT_ATOL", crate::moments::DEFAULT_ATOL)?;
    m.add("PSD_TOLERANCE", crate::moments::PSD_TOLERANCE)?;
    m.add("MC_CHUNK_PATHS", crate::monte_carlo::CHUNK_PATHS)?;
    m.add("MC_MAX_STEPS", crate::monte_carlo::MAX_STEPS)?;
    m.add("MC_MAX_OUTPUTS", crate::monte_carlo::MAX_OUTPUTS)?;
    Ok(())
}
