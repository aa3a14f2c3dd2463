//! Piola: deformable solids (finite elements on triangles and tetrahedra with
//! forces computed the finite-volume way of Teran et al. 2003) and rigid
//! bodies, in 2D and 3D.
//!
//! See `docs/ARCHITECTURE.md` for the module layout and the data flow of one
//! time step.

pub mod attachment;
pub mod contact;
pub mod deformable;
pub mod dim;
pub mod error;
pub mod geometry;
pub mod integrator;
pub mod io;
pub mod ipc;
pub mod linalg;
pub mod material;
pub mod mesh_gen;
pub mod recorder;
pub mod render;
pub mod rigid;
pub mod scenarios;
pub mod scene;
pub mod simulation;
pub mod world;

pub use dim::{Dim, Matrix, Spatial, Vector};
pub use error::{PiolaError, Result};
pub use simulation::Simulation;
