//! Polynomial tools: univariate real roots (companion matrix + Newton polishing).

pub mod univariate;
