//! `hyperfix._core`: PyO3 bindings of the pure-Rust `hyperfix` crate.
//!
//! Bindings only: convert and validate numpy arrays (in `arrays`), release the GIL around the
//! work, map core errors to exceptions (in `errors`). No algorithms live here.
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod arrays;
mod audio;
mod calibrate;
mod crb;
mod csv;
mod errors;
mod locate;
mod robust;

use pyo3::prelude::*;

/// mimalloc for every Rust allocation of the extension: the batch functions allocate small
/// per-frame buffers from several threads, where glibc's arenas kept returning pages to the OS
/// (a third of the time went to page faults) and scaled worse across cores.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Speed of sound in dry air at `celsius` degrees (m/s).
#[pyfunction]
fn speed_of_sound(celsius: f64) -> PyResult<f64> {
    hyperfix::SpeedOfSound::from_temperature(celsius)
        .map(|c| c.value())
        .map_err(errors::to_pyerr)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("InputError", m.py().get_type::<errors::InputError>())?;
    m.add(
        "STATUS_NAMES",
        hyperfix::Status::ALL
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>(),
    )?;
    m.add("METHODS", hyperfix::Method::NAMES.to_vec())?;
    m.add("LOSSES", hyperfix::Loss::NAMES.to_vec())?;
    m.add(
        "SPEED_OF_SOUND_DEFAULT",
        hyperfix::model::SPEED_OF_SOUND_DEFAULT,
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(locate::locate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(locate::average_tdoa, m)?)?;
    m.add_function(wrap_pyfunction!(locate::minimal_reference, m)?)?;
    m.add_function(wrap_pyfunction!(crb::crb, m)?)?;
    m.add_function(wrap_pyfunction!(robust::smooth, m)?)?;
    m.add_function(wrap_pyfunction!(robust::simulate_pool, m)?)?;
    m.add_function(wrap_pyfunction!(speed_of_sound, m)?)?;
    m.add_function(wrap_pyfunction!(csv::pool_csv, m)?)?;
    m.add_class::<audio::GccStream>()?;
    m.add_function(wrap_pyfunction!(audio::geometric_lag_bounds_py, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::fit_ellipse_batch, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::fit_ellipsoid, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::ellipse_network, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::farfield_calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::refine_nearfield, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::classical_mds, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::smacof, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::procrustes, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::fit_clock, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::detect_onsets, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::match_onsets, m)?)?;
    Ok(())
}
