//! Small dense linear algebra the physics needs beyond nalgebra.

pub mod lanes;
pub mod log;
pub mod svd;
