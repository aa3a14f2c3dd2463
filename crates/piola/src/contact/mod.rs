//! Collision and contact (DESIGN.md section 4, after Guendelman, Bridson &
//! Fedkiw 2003): colliders (signed distance fields and surface samples),
//! contact materials, the broad phase, and the impulse solvers that the
//! world step ([`crate::Simulation`]) runs between its force and position
//! updates. See `docs/contact.md`.

mod body;
mod broad_phase;
mod collider;
mod detection;
mod graph;
mod material;
mod memory;
mod row;
mod settings;
mod soft_surface;
mod solver;

pub use broad_phase::SweepAndPrune;
pub use collider::{
    Collider, ColliderGeometry, CollisionSample, SampleSpan, SampleSpans, EDGE_ROUNDING,
};
pub use detection::Candidate;
pub use material::ContactMaterial;
pub use memory::{ContactCarry, PairMemory};
pub use settings::{SolverSettings, MAX_ITERATIONS};
pub use solver::{ContactBody, ContactPoint, ContactSolver};
