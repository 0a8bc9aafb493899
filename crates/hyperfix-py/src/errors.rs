//! Exceptions and the single mapping from core errors to Python.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

create_exception!(
    hyperfix,
    InputError,
    PyValueError,
    "Malformed input: the message names what is wrong and where."
);

/// `hyperfix::Error` → `InputError` (a `ValueError`); internal errors → `RuntimeError`.
pub fn to_pyerr(e: hyperfix::Error) -> PyErr {
    match e {
        hyperfix::Error::Internal(_) => PyRuntimeError::new_err(e.to_string()),
        other => InputError::new_err(other.to_string()),
    }
}

/// An `InputError` with a message.
pub fn input_error(msg: impl Into<String>) -> PyErr {
    InputError::new_err(msg.into())
}
