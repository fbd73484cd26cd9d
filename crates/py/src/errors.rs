//! Rust errors as the Python exceptions a user expects.

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;

/// A missing file is a `FileNotFoundError`; anything else the user gave wrong a `ValueError`.
/// The message is the whole chain, which names the file, the field and what is accepted.
pub fn to_py(error: anyhow::Error) -> PyErr {
    let message = format!("{error:#}");
    let missing = error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::NotFound)
    });
    if missing {
        PyFileNotFoundError::new_err(message)
    } else {
        PyValueError::new_err(message)
    }
}

/// Gymnasium's `ResetNeeded`, for a step the episode does not allow.
pub fn reset_needed(py: Python<'_>, message: String) -> PyErr {
    match py
        .import("gymnasium.error")
        .and_then(|m| m.getattr("ResetNeeded"))
    {
        Ok(class) => PyErr::from_type(class.cast_into().expect("ResetNeeded is a class"), message),
        Err(e) => e,
    }
}
