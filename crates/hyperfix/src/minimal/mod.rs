//! Minimal solvers: the fewest measurements that fix a source, all real solutions returned.
//!
//! Every solver implements [`MinimalSolver`] (RansacLib's "solver concept", PoseLib's
//! `solver(..., out)` contract): geometry in, only real, sign-consistent, finite solutions out,
//! written into a caller buffer that is never reallocated once it has `MAX_SOLUTIONS` capacity.

pub(crate) mod pair_quadric;
pub mod pairs2_2d;
pub mod pairs3_3d;
pub mod reference;

pub use pairs3_3d::PairsSolver;
pub use reference::ReferenceSolver;

use crate::model::Point;

/// One pair measurement with its sensor positions: `z = ||ri - s|| - ||rj - s||` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairObs<const D: usize> {
    /// Position of sensor `i` (m).
    pub ri: Point<D>,
    /// Position of sensor `j` (m).
    pub rj: Point<D>,
    /// Range difference (m).
    pub z: f64,
}

impl<const D: usize> PairObs<D> {
    /// Residual `z - (||ri - s|| - ||rj - s||)` (m).
    pub fn residual(&self, s: &Point<D>) -> f64 {
        self.z - ((self.ri - s).norm() - (self.rj - s).norm())
    }
}

/// A minimal solver for `D`-dimensional TDOA problems.
pub trait MinimalSolver<const D: usize> {
    /// Measurements per sample.
    const SAMPLE_SIZE: usize;
    /// Most solutions one sample can have.
    const MAX_SOLUTIONS: usize;
    /// Clears `out` and pushes every real, sign-consistent, finite solution of `sample`.
    /// A degenerate or wrongly sized sample leaves `out` empty.
    fn solve_into(&self, sample: &[PairObs<D>], out: &mut Vec<Point<D>>);
}
