//! Static equilibrium: minimise `Psi(x) - lambda f_ext . x` (no inertia)
//! for a load factor `lambda` in [0, 1]. The loads (gravity, traction,
//! pressure, body forces) are dead loads on the reference configuration,
//! evaluated once at the rest positions; prescribed axes take their scripted
//! values at the time of the solve. A scene's static run is a sequence of
//! such solves in pseudo-time, the loads ramping linearly to their full
//! value at the end of the run (each world step one load increment).
//! For the linear materials the potential is quadratic: one Newton step,
//! one sparse solve, is the exact solution.

use super::newton::{NewtonReport, NewtonSettings, NewtonSolver, Potential};
use crate::deformable::{free_rigid_modes, reactions, Reaction};
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::world::{Model, State};

/// Static solves of every deformable body of a model, one Newton solver
/// each (pattern and symbolic factorisation computed once).
pub struct StaticIntegrator<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub settings: NewtonSettings,
    /// The pseudo-time over which the loads ramp to their full value: the
    /// load factor at time t is `min(t / ramp, 1)`.
    pub ramp: f64,
    bodies: Vec<StaticBody<D>>,
}

struct StaticBody<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    solver: NewtonSolver<D>,
    /// The full dead load per node.
    full: Vec<Vector<D>>,
    /// The load of the current solve.
    external: Vec<Vector<D>>,
    /// The reaction of each constraint at the last solution (empty before it).
    reactions: Vec<Reaction>,
    /// The body's number of constraints.
    constraints: usize,
}

impl<const D: usize> StaticIntegrator<D>
where
    Dim<D>: Spatial<D>,
{
    /// Fails, naming the body and the motion, when the constraints of a
    /// body leave a rigid motion free (the problem then has no unique
    /// solution), or when the model has rigid bodies, attachments or
    /// barrier contact (a static solve covers deformable bodies alone).
    pub fn new(model: &Model<D>, settings: NewtonSettings, ramp: f64) -> Result<Self> {
        if !(ramp.is_finite() && ramp > 0.0) {
            return Err(PiolaError::InvalidInput(format!(
                "static solve: the load ramp {ramp} must be a positive number of seconds"
            )));
        }
        if let Some(body) = model.rigid_bodies.first() {
            return Err(PiolaError::InvalidInput(format!(
                "static solve: rigid body '{}': a static solve covers deformable bodies alone; simulate rigid bodies with the implicit or explicit integrator",
                body.name
            )));
        }
        if model.soft_contact.is_some() {
            return Err(PiolaError::InvalidInput(
                "static solve: barrier contact is not part of static solves; use the implicit integrator".into(),
            ));
        }
        let bodies = model
            .deformables
            .iter()
            .map(|body| {
                let free = free_rigid_modes(body);
                if !free.is_empty() {
                    return Err(PiolaError::InvalidInput(format!(
                        "body '{}': a static solve needs constraints that hold every rigid motion, and these are free: {}; constrain more nodes or axes",
                        body.name,
                        free.join("; ")
                    )));
                }
                let mut full: Vec<Vector<D>> = body.mass.iter().map(|&m| model.gravity * m).collect();
                let rest = &body.mesh.positions;
                for load in &body.loads {
                    load.accumulate(rest, rest, &body.mass, &mut full);
                }
                Ok(StaticBody {
                    solver: NewtonSolver::new(&[body], None, settings.linear_solver)?,
                    external: full.clone(),
                    full,
                    reactions: Vec::new(),
                    constraints: body.constraints.len(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            settings,
            ramp,
            bodies,
        })
    }

    /// The load factor at pseudo-time `t`.
    pub fn load_factor(&self, t: f64) -> f64 {
        (t / self.ramp).clamp(0.0, 1.0)
    }

    /// The reaction of each constraint of each body at the last solution
    /// (`None` before the first).
    pub fn reactions(&self) -> Option<Vec<&[Reaction]>> {
        let solved = self
            .bodies
            .iter()
            .all(|b| b.reactions.len() == b.constraints);
        solved.then(|| self.bodies.iter().map(|b| b.reactions.as_slice()).collect())
    }

    /// Moves every body to equilibrium under `lambda` times its loads plus
    /// `applied[i]` on the nodes of body i (missing or empty: none), its
    /// prescribed axes at their values at `time`; velocities are set to
    /// zero. Returns the Newton report of each body. A solve that does not
    /// converge is an error naming the body, the load factor and the
    /// residual reached (the state is then partly solved: callers restore it).
    pub fn solve(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        (lambda, time): (f64, f64),
        applied: &[Vec<Vector<D>>],
    ) -> Result<Vec<NewtonReport>> {
        let mut reports = Vec::with_capacity(self.bodies.len());
        for (i, (body, s)) in model
            .deformables
            .iter()
            .zip(state.deformables.iter_mut())
            .enumerate()
        {
            let b = &mut self.bodies[i];
            for (f, full) in b.external.iter_mut().zip(&b.full) {
                *f = full * lambda;
            }
            if let Some(forces) = applied.get(i) {
                for (f, a) in b.external.iter_mut().zip(forces) {
                    *f += a;
                }
            }
            super::explicit::prescribe_positions(body, s, time);
            let potential = Potential {
                body,
                activations: &s.activations,
                inertia: None,
                mass_damping: None,
                viscous: None,
                external: &b.external,
            };
            let report = b.solver.minimise(
                std::slice::from_ref(&potential),
                &[],
                None,
                &mut s.positions,
                &self.settings,
            )?;
            if !report.converged {
                return Err(PiolaError::NotConverged {
                    solver: "static Newton",
                    detail: format!(
                        "body '{}' at load factor {lambda} (t = {time}): relative residual {:.3e} after {} iterations (tolerance {:.1e}); take smaller load increments (a smaller dt or more frames) or allow more max_iterations",
                        body.name, report.relative_residual, report.iterations, self.settings.tolerance
                    ),
                });
            }
            reactions(body, &s.positions, b.solver.gradient(), &mut b.reactions);
            s.velocities.fill(Vector::<D>::zeros());
            reports.push(report);
        }
        Ok(reports)
    }

    /// One load increment from `state.time` to `state.time + dt`: the
    /// activations and prescribed axes at the new time, the load factor
    /// [`Self::load_factor`] of it.
    pub(crate) fn step(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
        applied: &[Vec<Vector<D>>],
    ) -> Result<Vec<NewtonReport>> {
        let t1 = state.time + dt;
        for (body, s) in model.deformables.iter().zip(state.deformables.iter_mut()) {
            if !body.activation.is_empty() {
                s.activations.fill(body.activation_at(t1));
            }
        }
        let reports = self.solve(model, state, (self.load_factor(t1), t1), applied)?;
        state.time = t1;
        Ok(reports)
    }
}

/// Moves every body of `state` to static equilibrium under gravity and its
/// loads, ramping the load over `load_steps` increments (one is enough for
/// linear materials). Prescribed axes are held at their values at
/// `state.time`; activations are left as they are. The bodies' constraints
/// must hold every rigid motion. Returns the report of the last increment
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
    let mut integrator = StaticIntegrator::new(model, *settings, 1.0)?;
    let steps = load_steps.max(1);
    let mut reports = Vec::new();
    for step in 1..=steps {
        reports = integrator.solve(model, state, (step as f64 / steps as f64, state.time), &[])?;
    }
    Ok(reports)
}
