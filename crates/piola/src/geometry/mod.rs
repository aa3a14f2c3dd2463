//! Geometry for collision: signed distance fields of shapes in object space.
//!
//! First piece of the contact pipeline of DESIGN.md section 4 (Guendelman,
//! Bridson & Fedkiw 2003): every body will carry a signed distance field
//! `phi` (negative inside) whose gradient is the outward normal, queried at
//! the sample points of the other body. Analytic primitives ([`Shape`]),
//! closed surface meshes with an exact query ([`SurfaceMesh`]) and grids
//! sampling either ([`SdfGrid`]) answer the same `signed_distance(x)`.

mod bvh;
pub(crate) mod face;
mod sdf;
mod sdf_grid;
pub(crate) mod surface_mesh;

pub use bvh::{Aabb, Bvh};
pub use face::{Feature, SurfaceSpatial};
pub use sdf::{Shape, SignedDistance};
pub use sdf_grid::SdfGrid;
pub use surface_mesh::{NearestPoint, SurfaceMesh};
