//! `illume._illume`: the core library as a Python extension module. The
//! Python package (`python/illume/`) wraps it in the documented API; this
//! module keeps to what needs Rust: a scene document checked by the scene
//! file's own builder, meshes from numpy, rendering with the GIL released and
//! Ctrl-C honoured, explain, plots' data and the ambient fit.

mod document;
mod errors;
mod render;

use pyo3::prelude::*;

/// The illume version this module was built from.
const VERSION: &str = env!("CARGO_PKG_VERSION");

#[pymodule]
fn _illume(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", VERSION)?;
    m.add_class::<document::Document>()?;
    m.add_class::<render::RenderResult>()?;
    m.add_function(wrap_pyfunction!(render::fit_ambient_samples, m)?)?;
    m.add_function(wrap_pyfunction!(render::fit_ambient_csv, m)?)?;
    m.add_function(wrap_pyfunction!(render::choices, m)?)?;
    m.add_function(wrap_pyfunction!(render::simd, m)?)?;
    Ok(())
}
