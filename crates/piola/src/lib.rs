//! Piola: deformable solids (finite elements on triangles and tetrahedra with
//! forces computed the finite-volume way of Teran et al. 2003) and rigid
//! bodies, in 2D and 3D.
//!
//! See `docs/ARCHITECTURE.md` for the module layout and the data flow of one
//! time step.

pub mod dim;
pub mod error;
pub mod linalg;
pub mod material;
pub mod rigid;

pub use dim::{Dim, Matrix, Spatial, Vector};
pub use error::{PiolaError, Result};
