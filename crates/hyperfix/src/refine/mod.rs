//! Refinement: Levenberg-Marquardt ([`lm`]), robust losses ([`loss`]) and the problems it solves
//! ([`problems`]).

pub mod lm;
pub mod loss;
pub mod problems;

pub use lm::{lm, Accumulator, DenseAccumulator, LeastSquaresProblem, LmOptions, LmReport};
pub use loss::Loss;
