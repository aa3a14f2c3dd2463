//! Meshes as deformable bodies (Teran et al. 2003 finite-volume forces).

mod body;
mod boundary;
pub mod forces;
mod loads;
mod mesh;
mod nodal_values;
mod outputs;
mod reaction;
mod rest_lanes;
mod rigid_modes;

pub use body::{
    edge_matrix, Damping, DeformableDesc, DeformableModel, DeformableState, ElementBlock,
    BLOCK_ELEMENTS,
};
pub use boundary::{Constraint, Motion, Region};
pub use loads::Load;
pub use mesh::{facet_area_normal_at, BoundaryFacet, MeshSet, SimplexMesh};
pub use nodal_values::{nodal_values, NodalMethod};
pub use outputs::{element_output, element_outputs, principal_stresses, von_mises, ElementOutput};
pub use reaction::{reactions, Reaction};
pub use rest_lanes::{group_rest_lanes, MetricLanes, RestGroup, RestLanes};
pub use rigid_modes::free_rigid_modes;
pub(crate) use rigid_modes::{rigid_mode, rotation_planes};
