//! Iteration counts and switches of the world step's impulse solvers.

use crate::error::{PiolaError, Result};

/// Settings of the collision, contact and joint solvers of one world step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Sweeps of the collision pass (restitution impulses on the velocities
    /// of the start of the step, deepest contact first).
    pub collision_iterations: usize,
    /// Sweeps of the contact pass; the restitution ramps from -1 to 0 over
    /// them (Guendelman et al. 2003, section 7).
    pub contact_iterations: usize,
    /// Shock propagation: after the contact pass, one sweep up the levels of
    /// the contact graph, each finished level treated as infinitely massive.
    pub shock_propagation: bool,
    /// Contact sweeps per level during shock propagation.
    pub shock_iterations: usize,
    /// Move a body that bounced (restitution > 0) to where the bounce at the
    /// moment of impact would have put it by the end of the step, instead of
    /// leaving it at the gap where the collision was detected.
    pub impact_correction: bool,
    /// Sweeps of the penetration recovery (0 disables it).
    pub recovery_iterations: usize,
    /// Fraction of the penetration beyond the slop removed per step.
    pub recovery_rate: f64,
    /// Penetration (m) left alone, so resting contacts stay in contact.
    pub recovery_slop: f64,
    /// Gauss-Seidel sweeps of the joint velocity solve.
    pub joint_velocity_iterations: usize,
    /// Rounds of joint drift correction.
    pub joint_drift_iterations: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            collision_iterations: 5,
            contact_iterations: 4,
            shock_propagation: true,
            shock_iterations: 4,
            impact_correction: true,
            recovery_iterations: 4,
            recovery_rate: 0.5,
            recovery_slop: 1e-5,
            joint_velocity_iterations: 8,
            joint_drift_iterations: 4,
        }
    }
}

/// Most sweeps or rounds any iteration count may ask for per step.
pub const MAX_ITERATIONS: usize = 10_000;

impl SolverSettings {
    /// The contact pass needs at least one sweep (its last sweep is the
    /// one with restitution 0); everything else may be zero; no count
    /// above [`MAX_ITERATIONS`].
    pub fn validate(&self) -> Result<()> {
        match self.invalid_field() {
            None => Ok(()),
            Some((_, message)) => Err(PiolaError::InvalidInput(format!(
                "solver settings: {message}"
            ))),
        }
    }

    /// The first setting out of its range: its name and why.
    pub fn invalid_field(&self) -> Option<(&'static str, String)> {
        if self.contact_iterations == 0 {
            return Some((
                "contact_iterations",
                "contact_iterations must be at least 1".into(),
            ));
        }
        let counts = [
            ("collision_iterations", self.collision_iterations),
            ("contact_iterations", self.contact_iterations),
            ("shock_iterations", self.shock_iterations),
            ("recovery_iterations", self.recovery_iterations),
            ("joint_velocity_iterations", self.joint_velocity_iterations),
            ("joint_drift_iterations", self.joint_drift_iterations),
        ];
        if let Some((name, n)) = counts.into_iter().find(|&(_, n)| n > MAX_ITERATIONS) {
            return Some((name, format!("{name} {n} must be at most {MAX_ITERATIONS}")));
        }
        if !(0.0..=1.0).contains(&self.recovery_rate) {
            return Some((
                "recovery_rate",
                format!("recovery_rate {} must lie in [0, 1]", self.recovery_rate),
            ));
        }
        if !(self.recovery_slop >= 0.0 && self.recovery_slop.is_finite()) {
            return Some((
                "recovery_slop",
                format!(
                    "recovery_slop {} must be a finite length >= 0",
                    self.recovery_slop
                ),
            ));
        }
        None
    }
}
