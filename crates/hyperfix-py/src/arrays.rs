//! The only place that checks numpy shapes and values and builds core types.

use crate::errors::{input_error, to_pyerr};
use hyperfix::{Frames, Point, Sensors, Tdoa};
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::PyResult;

/// Dimension of a `(N, D)` sensor array, 2 or 3.
pub fn dimension(sensors: &PyReadonlyArray2<'_, f64>) -> PyResult<usize> {
    let shape = sensors.shape();
    match shape[1] {
        2 | 3 => Ok(shape[1]),
        d => Err(input_error(format!(
            "sensors: expected shape (N, 2) or (N, 3), got (N, {d})"
        ))),
    }
}

/// Row-major copy of a 2-D array.
pub fn rows(a: &PyReadonlyArray2<'_, f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

/// Copy of a 1-D array.
pub fn vec1<T: numpy::Element + Copy>(a: &PyReadonlyArray1<'_, T>) -> Vec<T> {
    a.as_array().iter().copied().collect()
}

/// Sensors of dimension `D` from a `(N, D)` array.
pub fn sensors<const D: usize>(a: &PyReadonlyArray2<'_, f64>) -> PyResult<Sensors<D>> {
    Sensors::<D>::from_rows(&rows(a)).map_err(to_pyerr)
}

/// Points of dimension `D` from a `(K, D)` array.
pub fn points<const D: usize>(
    name: &str,
    a: &PyReadonlyArray2<'_, f64>,
) -> PyResult<Vec<Point<D>>> {
    if a.shape()[1] != D {
        return Err(input_error(format!(
            "{name}: expected shape (K, {D}), got {:?}",
            a.shape()
        )));
    }
    let flat = rows(a);
    if let Some(k) = flat.iter().position(|v| !v.is_finite()) {
        return Err(input_error(format!(
            "{name}[{}, {}] is not finite ({})",
            k / D,
            k % D,
            flat[k]
        )));
    }
    Ok(flat
        .chunks_exact(D)
        .map(Point::<D>::from_column_slice)
        .collect())
}

/// Measurements from parallel `i`, `j`, `z` arrays; indices must be non-negative.
pub fn tdoas(
    i: &PyReadonlyArray1<'_, i64>,
    j: &PyReadonlyArray1<'_, i64>,
    z: &PyReadonlyArray1<'_, f64>,
) -> PyResult<Vec<Tdoa>> {
    let (i, j, z) = (vec1(i), vec1(j), vec1(z));
    if i.len() != j.len() || i.len() != z.len() {
        return Err(input_error(format!(
            "i, j, z: lengths differ ({}, {}, {})",
            i.len(),
            j.len(),
            z.len()
        )));
    }
    i.iter()
        .zip(&j)
        .zip(&z)
        .enumerate()
        .map(|(k, ((&a, &b), &zz))| {
            if a < 0 || b < 0 {
                Err(input_error(format!(
                    "measurement {k}: negative sensor index (i = {a}, j = {b})"
                )))
            } else {
                Ok(Tdoa::new(a as usize, b as usize, zz))
            }
        })
        .collect()
}

/// Frames from CSR offsets and flat measurements.
pub fn frames(
    offsets: &PyReadonlyArray1<'_, i64>,
    tdoas: Vec<Tdoa>,
    scores: Option<Vec<f64>>,
) -> PyResult<Frames> {
    let off = vec1(offsets);
    if let Some(k) = off.iter().position(|&o| o < 0) {
        return Err(input_error(format!(
            "offsets[{k}] is negative ({})",
            off[k]
        )));
    }
    Frames::new(off.into_iter().map(|o| o as usize).collect(), tdoas, scores).map_err(to_pyerr)
}

/// Runs `f` on a rayon pool of `threads` threads (the global pool when `None`).
pub fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> R + Send) -> PyResult<R> {
    match threads {
        None => Ok(f()),
        Some(0) => Err(input_error("threads: must be >= 1")),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| {
                    pyo3::exceptions::PyRuntimeError::new_err(format!(
                        "cannot start {n} threads: {e}"
                    ))
                })?;
            Ok(pool.install(f))
        }
    }
}
