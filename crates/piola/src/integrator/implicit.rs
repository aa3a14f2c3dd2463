//! Backward Euler as incremental-potential minimisation: `x_{n+1}` minimises
//! `1/(2 dt^2) |x - x_hat|_M^2 + Psi(x) + Phi_d(x) - f_ext . x` with
//! `x_hat = x_n + dt v_n`, then `v_{n+1} = (x_{n+1} - x_n) / dt`.
//! Gravity, traction and body forces are dead loads; pressure is evaluated
//! at `x_n` (a follower load lagged by one step).

use super::explicit::apply_constraints;
use super::newton::{ContactPlane, NewtonReport, NewtonSettings, NewtonSolver, Potential};
use crate::deformable::{DeformableModel, DeformableState};
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::world::{Model, State};

/// Implicit integrator with per-body Newton solvers (pattern and symbolic
/// factorisation computed once).
pub struct ImplicitIntegrator<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub settings: NewtonSettings,
    solvers: Vec<NewtonSolver<D>>,
    scratch: Vec<StepScratch<D>>,
    /// The state at the start of the current step, restored if it fails.
    backup: State<D>,
}

struct StepScratch<const D: usize> {
    x_n: Vec<Vector<D>>,
    x_hat: Vec<Vector<D>>,
    external: Vec<Vector<D>>,
    f_n: Vec<Matrix<D>>,
}

impl<const D: usize> ImplicitIntegrator<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(model: &Model<D>, settings: NewtonSettings) -> Result<Self> {
        Ok(Self {
            backup: model.initial_state(),
            settings,
            solvers: model
                .deformables
                .iter()
                .map(NewtonSolver::new)
                .collect::<Result<_>>()?,
            scratch: model
                .deformables
                .iter()
                .map(|b| StepScratch {
                    x_n: vec![Vector::<D>::zeros(); b.node_count()],
                    x_hat: vec![Vector::<D>::zeros(); b.node_count()],
                    external: vec![Vector::<D>::zeros(); b.node_count()],
                    f_n: if b.damping.is_viscous() {
                        vec![Matrix::<D>::zeros(); b.element_count()]
                    } else {
                        Vec::new()
                    },
                })
                .collect(),
        })
    }

    /// One backward Euler step; returns the Newton report of each body.
    /// A step whose Newton iteration does not reach the tolerance is an error.
    /// A failed step (Newton not converged, non-finite values) leaves the
    /// state as it was before the step.
    pub fn step(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
    ) -> Result<Vec<NewtonReport>> {
        self.step_in_contact(model, state, dt, &[])
    }

    /// [`Self::step`] with contact penalties: `planes[i]` on the nodes of
    /// deformable body `i` (missing entries: none).
    pub(crate) fn step_in_contact(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
        planes: &[Vec<ContactPlane<D>>],
    ) -> Result<Vec<NewtonReport>> {
        super::check_time_step(dt)?;
        self.backup.clone_from(state);
        let result = self.try_step(model, state, dt, planes);
        if result.is_err() {
            state.clone_from(&self.backup);
        }
        result
    }

    fn try_step(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
        planes: &[Vec<ContactPlane<D>>],
    ) -> Result<Vec<NewtonReport>> {
        let t0 = state.time;
        let mut reports = Vec::with_capacity(model.deformables.len());
        for (i, (body, s)) in model
            .deformables
            .iter()
            .zip(state.deformables.iter_mut())
            .enumerate()
        {
            let report = step_body(
                body,
                s,
                model.gravity,
                t0,
                dt,
                &mut self.solvers[i],
                &mut self.scratch[i],
                &self.settings,
                planes.get(i).map_or(&[], Vec::as_slice),
            )?;
            if !report.converged {
                return Err(PiolaError::NotConverged {
                    solver: "backward Euler Newton",
                    detail: format!(
                        "body '{}' at t = {t0}: relative residual {:.3e} after {} iterations (tolerance {:.1e}); the state is left at t = {t0}, retry with a smaller dt",
                        body.name, report.relative_residual, report.iterations, self.settings.tolerance
                    ),
                });
            }
            reports.push(report);
        }
        state.time = t0 + dt;
        model.check_finite(state)?;
        Ok(reports)
    }
}

#[allow(clippy::too_many_arguments)]
fn step_body<const D: usize>(
    body: &DeformableModel<D>,
    s: &mut DeformableState<D>,
    gravity: Vector<D>,
    t0: f64,
    dt: f64,
    solver: &mut NewtonSolver<D>,
    scratch: &mut StepScratch<D>,
    settings: &NewtonSettings,
    planes: &[ContactPlane<D>],
) -> Result<NewtonReport>
where
    Dim<D>: Spatial<D>,
{
    let t1 = t0 + dt;
    if !body.activation.is_empty() {
        s.activations.fill(body.activation_at(t1));
    }
    scratch.x_n.copy_from_slice(&s.positions);
    for (n, xh) in scratch.x_hat.iter_mut().enumerate() {
        *xh = s.positions[n] + s.velocities[n] * dt;
    }
    for (n, f) in scratch.external.iter_mut().enumerate() {
        *f = gravity * body.mass[n];
    }
    for load in &body.loads {
        load.accumulate(
            &body.mesh.positions,
            &s.positions,
            &body.mass,
            &mut scratch.external,
        );
    }
    if body.damping.is_viscous() {
        for (e, f) in scratch.f_n.iter_mut().enumerate() {
            *f = body.deformation_gradient(e, &s.positions);
        }
    }
    // Initial guess: the inertial prediction, prescribed axes at their t1 values.
    s.positions.copy_from_slice(&scratch.x_hat);
    apply_constraints(body, s, t0, dt);
    let potential = Potential {
        body,
        activations: &s.activations,
        inertia: Some((&scratch.x_hat, 1.0 / (dt * dt))),
        mass_damping: (body.damping.mass > 0.0)
            .then_some((scratch.x_n.as_slice(), body.damping.mass / dt)),
        viscous: body
            .damping
            .is_viscous()
            .then_some((scratch.f_n.as_slice(), 1.0 / dt)),
        external: &scratch.external,
        planes,
    };
    let mut x = std::mem::take(&mut s.positions);
    let report = solver.minimise(&potential, &mut x, settings);
    s.positions = x;
    let report = report?;
    for (n, v) in s.velocities.iter_mut().enumerate() {
        *v = (s.positions[n] - scratch.x_n[n]) / dt;
    }
    // Prescribed axes: exact scripted positions and velocities.
    apply_constraints(body, s, t0, dt);
    Ok(report)
}
