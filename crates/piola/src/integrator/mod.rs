//! Time integration: explicit symplectic Euler, implicit backward Euler as
//! incremental-potential minimisation, and quasistatic equilibrium.

mod affine_body;
mod aggregation;
mod contact_term;
mod csr;
pub mod explicit;
pub mod implicit;
mod multigrid;
pub(crate) mod newton;
pub mod quasistatic;
mod sparse;

pub use explicit::{stable_time_step, ExplicitIntegrator};
pub use implicit::ImplicitIntegrator;
pub use newton::{NewtonReport, NewtonSettings, NewtonTimes};
pub use quasistatic::{solve_static, StaticIntegrator};
pub use sparse::{LinearSolver, ITERATIVE_FROM_DOFS};

/// A time step must be a positive finite number of seconds.
fn check_time_step(dt: f64) -> crate::Result<()> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(crate::PiolaError::InvalidInput(format!(
            "time step {dt} must be a positive finite number of seconds"
        )))
    }
}
