//! Schmidt's plane intersection (conic LS) with row normalisation (Schmidt 1972; Kitić §3.3
//! eq. 10-11; algorithms.md §2.6).
//!
//! Every triple of sensors `p, q, w` gives one plane through the source,
//! `(d_qw r_p + d_wp r_q + d_pq r_w)ᵀ s = ½ (d_pq d_qw d_wp + d_qw |r_p|² + d_wp |r_q|² + d_pq |r_w|²)`
//! with `d_ij = D_j - D_i`. All `C(k, 3)` planes are stacked, each row scaled to a unit normal
//! (Schmidt's correction), and solved by QR.
//!
//! Note (checked numerically, contrary to algorithms.md §2.6): four sensors in 3D give planes of
//! rank 2 only — the minimal TDOA problem there has two solutions, which no linear system can
//! express — so the method needs `D + 2` sensors (5 in 3D, 4 in 2D).

use crate::estimate::Status;
use crate::linalg::lstsq;
use crate::model::Point;
use nalgebra::{DMatrix, DVector};

/// Rows with a normal shorter than this (relative to the scene scale) are dropped.
const MIN_NORMAL: f64 = 1e-12;

/// Plane intersection from sensor positions and a consistent TDOA vector `v` (`v_k = D_k + o`).
pub(crate) fn solve<const D: usize>(pos: &[Point<D>], v: &[f64]) -> Result<Point<D>, Status> {
    let k = pos.len();
    if k < D + 2 {
        return Err(Status::Underdetermined);
    }
    let rows = k * (k - 1) * (k - 2) / 6;
    let mut a = DMatrix::zeros(rows, D);
    let mut b = DVector::zeros(rows);
    let norms: Vec<f64> = pos.iter().map(|p| p.norm_squared()).collect();
    let mut n = 0;
    for p in 0..k {
        for q in (p + 1)..k {
            for w in (q + 1)..k {
                let (dpq, dqw, dwp) = (v[q] - v[p], v[w] - v[q], v[p] - v[w]);
                let coef = pos[p] * dqw + pos[q] * dwp + pos[w] * dpq;
                let len = coef.norm();
                if len < MIN_NORMAL {
                    continue;
                }
                let rhs =
                    0.5 * (dpq * dqw * dwp + dqw * norms[p] + dwp * norms[q] + dpq * norms[w]);
                for c in 0..D {
                    a[(n, c)] = coef[c] / len;
                }
                b[n] = rhs / len;
                n += 1;
            }
        }
    }
    if n < D {
        return Err(Status::Degenerate);
    }
    let a = a.rows(0, n).into_owned();
    let b = b.rows(0, n).into_owned();
    let x = lstsq(&a, &b).ok_or(Status::Degenerate)?;
    Ok(Point::<D>::from_iterator(x.iter().copied()))
}
