//! Time integration: explicit symplectic Euler, implicit backward Euler as
//! incremental-potential minimisation, and quasistatic equilibrium.

pub mod explicit;
pub mod implicit;
mod newton;
pub mod quasistatic;
mod sparse;

pub use explicit::{stable_time_step, ExplicitIntegrator};
pub use implicit::ImplicitIntegrator;
pub use newton::{NewtonReport, NewtonSettings};
pub use quasistatic::solve_static;
