//! Robust estimation: a generic RANSAC loop ([`ransac()`]) over any [`RobustProblem`], its samplers
//! ([`sampling`]), and the problems hyperfix solves with it ([`problems`]).
//!
//! Why the split (RansacLib's solver concept): a problem owns its data and answers questions by
//! index — fit a minimal sample, give residuals, refine on inliers; the loop owns sampling,
//! scoring, local optimisation and stopping, and never sees a measurement. Scoring is truncated
//! MSAC over *groups* (`group(i)`): at most one datum per group counts, the best one — for TDOA
//! pools a group is a sensor pair, so two GCC peaks of one pair can never both be inliers.

pub mod problems;
pub mod ransac;
pub mod sampling;

pub use ransac::{ransac, RansacOptions, RansacReport, Sampling};

/// A robust estimation problem as the RANSAC loop sees it.
pub trait RobustProblem: Sync {
    /// The hypothesis type (e.g. a source position).
    type Model: Clone + Send;
    /// Number of data (pool candidates).
    fn num_data(&self) -> usize;
    /// Data per minimal sample.
    fn sample_size(&self) -> usize;
    /// Group of datum `i`; at most one datum per group is an inlier. Data must be sorted by group.
    fn group(&self, i: usize) -> usize {
        i
    }
    /// Rejects samples that cannot give a hypothesis (e.g. repeated pairs, cycles).
    fn sample_ok(&self, _sample: &[usize]) -> bool {
        true
    }
    /// Clears `out` and pushes every hypothesis of the minimal sample.
    fn fit_minimal(&self, sample: &[usize], out: &mut Vec<Self::Model>);
    /// Writes `|residual|` of every datum under `m` (measurement units, not squared).
    fn residuals_into(&self, m: &Self::Model, out: &mut [f64]);
    /// Improves `m` from its inliers (one datum per group, in data indices); used for local
    /// optimisation. The default does nothing.
    fn refine(&self, _inliers: &[usize], _m: &mut Self::Model) {}
}
