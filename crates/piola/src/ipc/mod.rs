//! Incremental Potential Contact (Li et al. 2020) for deformable bodies:
//! primitive distances with their derivatives, the barrier, continuous
//! collision detection (see `docs/contact.md`, "Deformable contact (IPC)").

pub mod barrier;
pub mod candidates;
pub mod ccd;
pub mod collision_mesh;
pub mod distance;
pub mod intersection;
pub mod local;
pub mod potential;

pub use candidates::{find_candidates, Candidate};
pub use collision_mesh::CollisionMesh;
pub use distance::{DistanceForm, PairKind};
pub use local::Local;
pub use potential::BarrierPotential;
