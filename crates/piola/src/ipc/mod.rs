//! Incremental Potential Contact (Li et al. 2020) for deformable bodies:
//! primitive distances with their derivatives, the barrier, continuous
//! collision detection (see `docs/contact.md`, "Deformable contact (IPC)").

pub mod active_pairs;
pub mod barrier;
pub mod candidates;
pub mod ccd;
pub mod collision_mesh;
pub mod distance;
pub mod friction;
pub mod intersection;
pub mod local;
pub mod potential;

pub use active_pairs::{barrier_contacts, BarrierContact};
pub use candidates::{count_nearest_in_patches, find_candidates, Candidate, ObstacleTrees};
pub use collision_mesh::{CollisionMesh, RigidSurface, SurfaceOwner, NO_PATCH};
pub use distance::{DistanceForm, PairKind};
pub use local::Local;
pub use potential::BarrierPotential;

use crate::error::{PiolaError, Result};

/// Barrier contact between and within deformable bodies (those with a
/// contact material), part of the implicit solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftContact {
    /// The barrier's reach (m): surfaces closer than this repel.
    pub dhat: f64,
    /// A fixed barrier stiffness; `None` chooses it adaptively each step
    /// (Li et al. 2020, section 4.3).
    pub stiffness: Option<f64>,
    /// Friction's smoothing speed `eps_v` (m/s): tangential motion slower
    /// than this is static friction's creep, faster slides (section 5).
    pub friction_velocity: f64,
    /// The most times a step freezes friction (normal forces, tangent
    /// planes) and solves: first at the step's start, then at each solution
    /// until the solution no longer moves (IPC's lagged iterations).
    pub friction_iterations: usize,
}

impl SoftContact {
    /// The default reach: this fraction of the diagonal of the bounding
    /// box of the contacting bodies (IPC's default).
    pub const DHAT_FRACTION: f64 = 1e-3;
    /// The default friction smoothing speed (m/s), IPC's.
    pub const FRICTION_VELOCITY: f64 = 1e-3;
    /// The default number of friction lagging iterations (IPC's).
    pub const FRICTION_ITERATIONS: usize = 1;
    /// Bounds the work of one step: at most this many lagging iterations.
    pub const MAX_FRICTION_ITERATIONS: usize = 100;

    pub fn validate(&self) -> Result<()> {
        if !(self.dhat.is_finite() && self.dhat > 0.0) {
            return Err(PiolaError::InvalidInput(format!(
                "soft contact: dhat {} must be a positive finite distance",
                self.dhat
            )));
        }
        if !(self.friction_velocity.is_finite() && self.friction_velocity > 0.0) {
            return Err(PiolaError::InvalidInput(format!(
                "soft contact: friction_velocity {} must be a positive finite speed",
                self.friction_velocity
            )));
        }
        if !(1..=Self::MAX_FRICTION_ITERATIONS).contains(&self.friction_iterations) {
            return Err(PiolaError::InvalidInput(format!(
                "soft contact: friction_iterations {} must be between 1 and {}",
                self.friction_iterations,
                Self::MAX_FRICTION_ITERATIONS
            )));
        }
        if let Some(k) = self.stiffness {
            if !(k.is_finite() && k > 0.0) {
                return Err(PiolaError::InvalidInput(format!(
                    "soft contact: stiffness {k} must be positive and finite"
                )));
            }
        }
        Ok(())
    }
}
