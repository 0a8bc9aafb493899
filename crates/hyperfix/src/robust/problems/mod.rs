//! Problems solved by [`crate::robust::ransac`].

pub mod tdoa_pool;
