//! Fast CSV text for the TDOA pool format (`frame,i,j,z,score,time`).
//!
//! A GCC-PHAT pool has 264 rows per frame (66 pairs x 4 peaks): pandas' `to_csv` formats about
//! 0.15 million rows/s, slower than the GCC itself. Here the rows are formatted in parallel chunks
//! with the GIL released. Numbers are written with 9 decimals, trailing zeros trimmed: exact to a
//! nanometre (z) and a nanosecond (time), far below what a TDOA resolves.

use crate::arrays;
use crate::errors::input_error;
use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rayon::prelude::*;
use std::io::Write;

const CHUNK_ROWS: usize = 8192;

/// `x` with 9 decimals and no trailing zeros (`0.5`, `-1.25`, `3`); `nan`/`inf` never reach here.
fn push_decimal(out: &mut Vec<u8>, x: f64) {
    let start = out.len();
    // Writing to a Vec cannot fail.
    let _ = write!(out, "{x:.9}");
    let mut end = out.len();
    while end > start && out[end - 1] == b'0' {
        end -= 1;
    }
    if end > start && out[end - 1] == b'.' {
        end -= 1;
    }
    out.truncate(end);
    if &out[start..] == b"-0" {
        out.truncate(start);
        out.push(b'0');
    }
}

struct Columns<'a> {
    frame: &'a [i64],
    i: &'a [i64],
    j: &'a [i64],
    z: &'a [f64],
    score: Option<&'a [f64]>,
    time: Option<&'a [f64]>,
    ids: &'a [String],
}

impl Columns<'_> {
    fn format_rows(&self, lo: usize, hi: usize) -> Vec<u8> {
        let mut out = Vec::with_capacity((hi - lo) * 48);
        for k in lo..hi {
            let _ = write!(out, "{},", self.frame[k]);
            out.extend_from_slice(self.ids[self.i[k] as usize].as_bytes());
            out.push(b',');
            out.extend_from_slice(self.ids[self.j[k] as usize].as_bytes());
            out.push(b',');
            push_decimal(&mut out, self.z[k]);
            for col in [self.score, self.time].into_iter().flatten() {
                out.push(b',');
                push_decimal(&mut out, col[k]);
            }
            out.push(b'\n');
        }
        out
    }
}

fn check_finite(name: &str, v: &[f64]) -> PyResult<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(k) => Err(input_error(format!("{name}[{k}] is not finite ({})", v[k]))),
        None => Ok(()),
    }
}

/// The rows of a TDOA pool as CSV text (no header): `frame,i,j,z[,score][,time]`, with `i` and
/// `j` written as `ids[i]` and `ids[j]`. See `hyperfix.audio.write_pool_stream`.
#[pyfunction]
#[pyo3(signature = (frame, i, j, z, ids, *, score=None, time=None))]
#[allow(clippy::too_many_arguments)]
pub fn pool_csv<'py>(
    py: Python<'py>,
    frame: PyReadonlyArray1<'py, i64>,
    i: PyReadonlyArray1<'py, i64>,
    j: PyReadonlyArray1<'py, i64>,
    z: PyReadonlyArray1<'py, f64>,
    ids: Vec<String>,
    score: Option<PyReadonlyArray1<'py, f64>>,
    time: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let (frame, i, j, z) = (
        arrays::vec1(&frame),
        arrays::vec1(&i),
        arrays::vec1(&j),
        arrays::vec1(&z),
    );
    let score = score.as_ref().map(arrays::vec1);
    let time = time.as_ref().map(arrays::vec1);
    let n = z.len();
    for (name, len) in [
        ("frame", frame.len()),
        ("i", i.len()),
        ("j", j.len()),
        ("score", score.as_ref().map_or(n, Vec::len)),
        ("time", time.as_ref().map_or(n, Vec::len)),
    ] {
        if len != n {
            return Err(input_error(format!(
                "{name}: expected {n} values (one per row of z), got {len}"
            )));
        }
    }
    for (name, idx) in [("i", &i), ("j", &j)] {
        if let Some(k) = idx.iter().position(|&v| v < 0 || v as usize >= ids.len()) {
            return Err(input_error(format!(
                "{name}[{k}] = {} is not a sensor index (0..{})",
                idx[k],
                ids.len()
            )));
        }
    }
    check_finite("z", &z)?;
    if let Some(s) = &score {
        check_finite("score", s)?;
    }
    if let Some(t) = &time {
        check_finite("time", t)?;
    }
    // As pandas and the csv module write them: quoted, with inner quotes doubled, when needed.
    let ids: Vec<String> = ids
        .into_iter()
        .map(|s| {
            if s.contains([',', '\n', '"', '\r']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s
            }
        })
        .collect();
    let cols = Columns {
        frame: &frame,
        i: &i,
        j: &j,
        z: &z,
        score: score.as_deref(),
        time: time.as_deref(),
        ids: &ids,
    };
    let text = py.detach(|| {
        let parts: Vec<Vec<u8>> = (0..n.div_ceil(CHUNK_ROWS))
            .into_par_iter()
            .map(|c| cols.format_rows(c * CHUNK_ROWS, ((c + 1) * CHUNK_ROWS).min(n)))
            .collect();
        parts.concat()
    });
    Ok(PyBytes::new(py, &text))
}
