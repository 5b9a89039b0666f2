//! `quadctl._native`: the Rust half of the `quadctl` Python package (`python/quadctl`).
//!
//! The Python modules give the public API (`quadctl.run`, `quadctl.campaign`, the laws per
//! tick, the RotorPy adapter); this module does the work: it loads scenarios with the CLI's
//! rules, runs them with the GIL released, hands the recorded columns over as numpy arrays
//! (moved, not copied) and steps the control laws of `quadctl-core` one tick at a time.
//! Errors are raised as the exception classes of `quadctl.errors`.

mod convert;
mod laws;
mod sim;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    sim::register(m)?;
    laws::register(m)?;
    Ok(())
}
