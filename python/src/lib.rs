//! `neuroctl._neuroctl`: the compiled module behind the Python package
//! `neuroctl` (python/neuroctl/__init__.py). A thin binding over
//! neuroctl-core, neuroctl-sim and the systems (neuroctl-maglev,
//! neuroctl-xy, neuroctl-systems): the CLI's `list`, `show`, `run`,
//! `sweep`, `design` and `identify` as functions; the controllers, plants
//! and rigs as steppable objects. Conversions live in [`convert`], the one Rust error → Python
//! exception mapping in [`errors`]. Long calls (loading, runs, sweeps)
//! release the GIL; no panic reaches Python.
#![deny(missing_docs)]

use pyo3::prelude::*;

mod api;
mod control;
mod convert;
mod errors;
mod identify;
mod plants;
mod rigs;

/// The compiled module.
#[pymodule]
fn _neuroctl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(api::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(api::systems, m)?)?;
    m.add_function(wrap_pyfunction!(api::controllers, m)?)?;
    m.add_function(wrap_pyfunction!(api::show, m)?)?;
    m.add_function(wrap_pyfunction!(api::describe, m)?)?;
    m.add_function(wrap_pyfunction!(api::run, m)?)?;
    m.add_function(wrap_pyfunction!(api::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(identify::design, m)?)?;
    m.add_function(wrap_pyfunction!(api::gap_mm_from_volts, m)?)?;
    m.add_function(wrap_pyfunction!(api::volts_from_gap_mm, m)?)?;
    m.add_class::<control::PySelfTuningPid>()?;
    m.add_class::<control::PyRrnnSmc>()?;
    m.add_class::<plants::PyMaglevPlant>()?;
    m.add_class::<plants::PyXyTable>()?;
    m.add_class::<rigs::PyMaglevRig>()?;
    m.add_class::<rigs::PyXyRig>()?;
    m.add("RigFault", m.py().get_type::<errors::RigFault>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
