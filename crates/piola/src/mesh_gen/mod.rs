//! Mesh generators: structured simplicial grids of boxes, closed surfaces
//! of primitives, and the body-centred-cubic tetrahedral mesher of closed
//! surfaces with its quality report.

mod bcc;
mod features;
mod grid;
mod quality;
mod surfaces;

pub use bcc::{bcc_mesh, tetrahedron_quality, BccOptions};
pub use grid::{structured_grid, GridSpec};
pub use quality::{mesh_quality, MeshQuality};
pub use surfaces::{box_surface, cylinder_surface, icosphere, polygon, torus};
