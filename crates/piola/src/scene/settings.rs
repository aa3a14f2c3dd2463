//! The `settings` section: dimension, timing, gravity and the integrator.

use schemars::JsonSchema;
use serde::Deserialize;

use super::contact::SolverSpec;
use super::vector::VectorSpec;

/// How long to simulate, how often to write a frame, and how to step.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// 2 (triangles, plane strain or stress) or 3 (tetrahedra).
    #[schemars(range(min = 2, max = 3))]
    pub dimension: u8,
    /// Simulated time in seconds.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub duration: f64,
    /// Output frames per simulated second (frame 0 is the initial state).
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub frame_rate: f64,
    /// Time step in seconds. Required by the implicit integrator; for the
    /// explicit one an upper bound on the CFL sub-step (it must not exceed
    /// the stable step).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub dt: Option<f64>,
    /// Gravitational acceleration (m/s^2); default 9.81 down the y axis.
    #[serde(default)]
    pub gravity: Option<VectorSpec>,
    pub integrator: IntegratorSpec,
    /// Collision, contact and joint solver settings (all optional).
    #[serde(default)]
    pub solver: Option<SolverSpec>,
}

/// The time integrator and its options.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum IntegratorSpec {
    /// Symplectic Euler with CFL sub-stepping.
    Explicit(ExplicitSpec),
    /// Backward Euler (Newton on the incremental potential).
    Implicit(ImplicitSpec),
    /// Static equilibrium of the deformable bodies in pseudo-time: the
    /// loads (gravity included) ramp linearly from 0 at t = 0 to their full
    /// value at `duration`, each frame a load step solved by Newton (in
    /// increments of at most `dt` when given); scripted motions follow the
    /// same clock. Linear materials need one solve. No rigid bodies.
    Static(StaticSpec),
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StaticSpec {
    /// Newton tolerance relative to the reference force (default 1e-6);
    /// a tolerance below round-off stops at round-off, reported as such.
    #[serde(default = "default_tolerance")]
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub tolerance: f64,
    /// Newton iterations before a load step fails, 1 to 10000 (default 50).
    #[serde(default = "default_max_iterations")]
    #[schemars(range(min = 1, max = 10000))]
    pub max_iterations: usize,
    /// The solver of the Newton systems: "direct" (sparse Cholesky),
    /// "iterative" (conjugate gradients preconditioned by algebraic
    /// multigrid: memory and time linear in the mesh), or "auto" (the
    /// default: direct below 60,000 free degrees of freedom).
    #[serde(default)]
    pub linear_solver: crate::integrator::LinearSolver,
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExplicitSpec {
    /// Fraction of the CFL limit used per sub-step, in (0, 1] (default 0.5).
    #[serde(default = "default_cfl")]
    #[schemars(range(max = 1.0), extend("exclusiveMinimum" = 0.0))]
    pub cfl: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImplicitSpec {
    /// Newton tolerance relative to the reference force (default 1e-6).
    #[serde(default = "default_tolerance")]
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub tolerance: f64,
    /// Newton iterations before a step fails, 1 to 10000 (default 50).
    #[serde(default = "default_max_iterations")]
    #[schemars(range(min = 1, max = 10000))]
    pub max_iterations: usize,
    /// The solver of the Newton systems: "direct" (sparse Cholesky),
    /// "iterative" (conjugate gradients preconditioned by algebraic
    /// multigrid: memory and time linear in the mesh), or "auto" (the
    /// default: direct below 60,000 free degrees of freedom).
    #[serde(default)]
    pub linear_solver: crate::integrator::LinearSolver,
    /// Barrier contact (IPC) between and within the deformable bodies that
    /// have a `contact` material, and with the rigid bodies they touch: on
    /// whenever a body has one (the implicit integrator's only soft
    /// contact); give it to change its settings.
    #[serde(default)]
    pub soft_contact: Option<SoftContactSpec>,
}

/// Options of barrier contact between deformable surfaces.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoftContactSpec {
    /// The barrier's reach in metres: surfaces closer than this repel
    /// (default 1e-3 of the diagonal of the contacting bodies' bounding box).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub dhat: Option<f64>,
    /// A fixed barrier stiffness; chosen adaptively each step when left out.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub stiffness: Option<f64>,
    /// Friction's smoothing speed `eps_v` in m/s: below it a contact sticks
    /// (creeps), above it slides with the full Coulomb force (default 1e-3).
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub friction_velocity: Option<f64>,
    /// How many times a step may freeze friction and solve again (1 to
    /// 100, default 1): first at the step's start, then at each solution
    /// until it no longer changes.
    #[serde(default)]
    #[schemars(range(min = 1, max = 100))]
    pub friction_iterations: Option<usize>,
}

fn default_cfl() -> f64 {
    0.5
}

fn default_tolerance() -> f64 {
    crate::integrator::NewtonSettings::default().tolerance
}

fn default_max_iterations() -> usize {
    crate::integrator::NewtonSettings::default().max_iterations
}
