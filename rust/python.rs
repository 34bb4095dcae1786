//! Thin PyO3 wrappers around the pure-Rust kernel (enabled by the `python` feature).
use pyo3::prelude::*;

/// The compiled core of railcorr (private: use `railcorr.contact`).
#[pymodule(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
