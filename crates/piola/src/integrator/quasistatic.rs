//! Quasistatic equilibrium: minimise `Psi(x) - f_ext . x` (no inertia),
//! with the external load applied in equal increments. All loads, pressure
//! included, are evaluated once at the starting positions (dead loads), and
//! prescribed offsets are applied in full from the first increment.

use super::newton::{NewtonReport, NewtonSettings, NewtonSolver, Potential};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::world::{Model, State};

/// Moves every body of `state` to static equilibrium under gravity and its
/// loads, ramping the load over `load_steps` increments (one is enough for
/// linear materials). Prescribed axes are held at their values at
/// `state.time`. The body must be constrained against rigid motion, or the
/// problem has no unique solution. Returns the report of the last increment
/// of each body.
pub fn solve_static<const D: usize>(
    model: &Model<D>,
    state: &mut State<D>,
    settings: &NewtonSettings,
    load_steps: usize,
) -> Result<Vec<NewtonReport>>
where
    Dim<D>: Spatial<D>,
{
    let mut reports = Vec::new();
    for (body, s) in model.deformables.iter().zip(state.deformables.iter_mut()) {
        if body.constraints.is_empty() {
            return Err(PiolaError::InvalidInput(format!(
                "body '{}': a static solve needs constraints that prevent rigid motion",
                body.name
            )));
        }
        let mut solver = NewtonSolver::new(&[body], None)?;
        let mut full = vec![Vector::<D>::zeros(); body.node_count()];
        for (n, f) in full.iter_mut().enumerate() {
            *f = model.gravity * body.mass[n];
        }
        for load in &body.loads {
            load.accumulate(&body.mesh.positions, &s.positions, &body.mass, &mut full);
        }
        super::explicit::prescribe_positions(body, s, state.time);
        let steps = load_steps.max(1);
        let mut report = None;
        for step in 1..=steps {
            let scale = step as f64 / steps as f64;
            let external: Vec<Vector<D>> = full.iter().map(|f| f * scale).collect();
            let potential = Potential {
                body,
                activations: &s.activations,
                inertia: None,
                mass_damping: None,
                viscous: None,
                external: &external,
                planes: &[],
            };
            let r = solver.minimise(
                std::slice::from_ref(&potential),
                &[],
                None,
                &mut s.positions,
                settings,
            )?;
            if !r.converged {
                return Err(PiolaError::NotConverged {
                    solver: "quasistatic Newton",
                    detail: format!(
                        "body '{}' load increment {step}/{steps}: relative residual {:.3e} after {} iterations",
                        body.name, r.relative_residual, r.iterations
                    ),
                });
            }
            report = Some(r);
        }
        s.velocities.fill(Vector::<D>::zeros());
        reports.push(report.expect("at least one load increment"));
    }
    Ok(reports)
}
