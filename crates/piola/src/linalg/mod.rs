//! Small dense linear algebra the physics needs beyond nalgebra.

pub mod svd;
