//! The PyO3 module `railcorr._core` (feature `python`): thin hand-offs to the pure-Rust kernel.
//!
//! * [`errors`]: `KernelError` → `railcorr.errors.ConfigError` / `ConvergenceError`;
//! * [`arrays`]: numpy arrays in (borrowed zero-copy where contiguous) and out;
//! * [`contact`]: the contact kernel, the transient stepper, their results, Archard wear;
//! * [`track`]: the cyclic track's time-domain operator.
//!
//! The Python contract is `python/railcorr/_core.pyi` (checked against this module by
//! `mypy.stubtest` in `make lint`).
use pyo3::prelude::*;

mod arrays;
mod contact;
mod errors;
mod interaction;
mod track;

/// The compiled core of railcorr (private: use `railcorr.contact` and `railcorr.track`).
#[pymodule(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<contact::ContactKernel>()?;
    m.add_class::<contact::NormalSolution>()?;
    m.add_class::<contact::TangentialSolution>()?;
    m.add_class::<contact::TransientStepper>()?;
    m.add_function(wrap_pyfunction!(contact::archard_wear, m)?)?;
    m.add_class::<track::TrackOperator>()?;
    m.add_class::<interaction::PassageLoop>()?;
    m.add_class::<interaction::TrackStepper>()?;
    Ok(())
}
