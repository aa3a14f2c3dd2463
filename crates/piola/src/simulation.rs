//! The coupled world step: rigid bodies, joints, deformables and contact
//! advanced together by one [`Simulation::step`] (DESIGN.md section 4).
//!
//! One step of length dt, every loop in index order (so a step is a
//! deterministic function of its inputs):
//! 1. detection at the start-of-step positions ([`ContactSolver::detect`]);
//! 2. collision pass: restitution impulses on the rigid-rigid contacts with
//!    the velocities of the start of the step;
//! 3. the warm start of the node contacts with dynamic rigid bodies,
//!    applied to both sides now so the deformable solve carries a resting
//!    body's weight ([`ContactSolver::node_warm_start`]);
//! 4. velocity update: the rigid kick (gravity, applied forces and
//!    torques), the joint velocity solve, the held nodes' velocities onto
//!    their rigid bodies' predicted poses, the deformable integrator
//!    (explicit with CFL sub-steps, or one backward Euler solve, with the
//!    barrier contact of the bodies that have a contact material), which
//!    also moves the nodes, and the attachment reactions on the rigid bodies
//!    (`attachment.rs`);
//! 5. contact pass with the restitution ramp, then shock propagation, on
//!    every contact (rigid-rigid and node-rigid); nodes whose velocity the
//!    contacts changed move by `dt` times the change;
//! 6. joint drift correction, then the rigid position update (plus the
//!    impact correction of bodies that bounced). A dynamic body with no
//!    contact and no joint is in free flight under a constant force over the
//!    step, and moves by the exact `dt v_n + dt^2 a / 2` instead of
//!    symplectic Euler's `dt v_{n+1} = dt v_n + dt^2 a`: the first-order
//!    energy error of symplectic Euler under gravity (a ball dropped from
//!    1 m at dt = 1/240 s loses 2.8% of its first rebound height to it) is
//!    then confined to the steps with contacts, where the position update
//!    must use the contact-corrected velocity.

use crate::attachment::{AttachmentCoupling, ForceForm};
use crate::contact::{ContactCarry, ContactPoint, ContactSolver};
use crate::deformable::Reaction;
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::integrator::{
    ExplicitIntegrator, ImplicitIntegrator, NewtonReport, NewtonSettings, StaticIntegrator,
};
use crate::rigid::{correct_drift, solve_velocities, ForceAccumulator, RigidBodyModel, RigidSpace};
use crate::world::{Model, State};

/// How the deformable bodies are integrated.
pub enum DeformableIntegrator<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    Explicit(ExplicitIntegrator<D>),
    Implicit(ImplicitIntegrator<D>),
    /// Each step one load increment of a static solve (no rigid bodies).
    Static(StaticIntegrator<D>),
}

/// The mutable companion of a [`Model`] during a run: integrator scratch,
/// the contact solver with the contacts of the last step, and the forces
/// and torques to apply to rigid bodies in the next step.
pub struct Simulation<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub integrator: DeformableIntegrator<D>,
    /// Forces and torques on rigid bodies for the next step (cleared by it).
    pub loads: ForceAccumulator<D>,
    /// Forces on each deformable body's nodes for the next step (cleared
    /// by it; empty: none): [`Self::apply_node_forces`].
    node_loads: Vec<Vec<Vector<D>>>,
    contact: ContactSolver<D>,
    attachments: AttachmentCoupling<D>,
    rigid_models: Vec<RigidBodyModel<D>>,
    /// Rigid bodies that some joint or attachment connects: their
    /// acceleration is not the free-flight one, so the position update
    /// leaves out its ballistic `-a dt^2 / 2` correction for them.
    jointed: Vec<bool>,
    /// Rigid bodies the implicit solve moves (affine bodies of barrier
    /// contact): kicked by their loads only, not drifted here.
    in_solve: Vec<bool>,
    backup: State<D>,
    /// The Newton report of each implicit group in the last step.
    newton_reports: Vec<NewtonReport>,
}

impl<const D: usize> Simulation<D>
where
    Dim<D>: Spatial<D>,
{
    /// Deformables integrated explicitly (symplectic Euler, CFL sub-steps).
    pub fn explicit(model: &Model<D>) -> Self {
        Self::with(
            model,
            DeformableIntegrator::Explicit(ExplicitIntegrator::new(model)),
        )
    }

    /// Deformables integrated by backward Euler.
    pub fn implicit(model: &Model<D>, settings: NewtonSettings) -> Result<Self> {
        Ok(Self::with(
            model,
            DeformableIntegrator::Implicit(ImplicitIntegrator::new(model, settings)?),
        ))
    }

    /// Deformables solved for static equilibrium, each step a load
    /// increment, the loads ramping to their full value over `ramp` seconds
    /// ([`StaticIntegrator`]).
    pub fn statics(model: &Model<D>, settings: NewtonSettings, ramp: f64) -> Result<Self> {
        Ok(Self::with(
            model,
            DeformableIntegrator::Static(StaticIntegrator::new(model, settings, ramp)?),
        ))
    }

    fn with(model: &Model<D>, integrator: DeformableIntegrator<D>) -> Self {
        let form = match integrator {
            DeformableIntegrator::Explicit(_) => ForceForm::Current,
            DeformableIntegrator::Implicit(_) | DeformableIntegrator::Static(_) => {
                ForceForm::FrozenViscous
            }
        };
        let mut contact = ContactSolver::new(model);
        let mut in_solve = vec![false; model.rigid_bodies.len()];
        if matches!(integrator, DeformableIntegrator::Implicit(_)) && model.soft_contact.is_some() {
            contact.leave_to_barrier(model.barrier_bodies());
            for s in model.barrier_rigid_surfaces() {
                in_solve[s.rigid_body] = true;
            }
        }
        Self {
            integrator,
            loads: ForceAccumulator::new(model.rigid_bodies.len()),
            node_loads: vec![Vec::new(); model.deformables.len()],
            contact,
            attachments: AttachmentCoupling::new(model, form),
            rigid_models: model.rigid_bodies.iter().map(|b| b.model).collect(),
            jointed: (0..model.rigid_bodies.len())
                .map(|i| model.is_jointed(i))
                .collect(),
            in_solve,
            backup: model.initial_state(),
            newton_reports: Vec::new(),
        }
    }

    /// Adds `forces` (N; N/m in 2D), one per node of deformable body
    /// `body`, to the forces of the coming step, which applies them (held
    /// constant over its explicit sub-steps; a term of the incremental
    /// potential in an implicit step) and clears them. Prescribed axes
    /// ignore them.
    pub fn apply_node_forces(
        &mut self,
        model: &Model<D>,
        body: usize,
        forces: &[Vector<D>],
    ) -> Result<()> {
        let Some(target) = model.deformables.get(body) else {
            return Err(PiolaError::InvalidInput(format!(
                "node forces: no deformable body {body} (the model has {})",
                model.deformables.len()
            )));
        };
        if forces.len() != target.node_count() {
            return Err(PiolaError::InvalidInput(format!(
                "node forces: {} forces for body '{}' of {} nodes",
                forces.len(),
                target.name,
                target.node_count()
            )));
        }
        if let Some(n) = forces.iter().position(|f| !f.iter().all(|c| c.is_finite())) {
            return Err(PiolaError::InvalidInput(format!(
                "node forces: the force on node {n} of body '{}' is not finite",
                target.name
            )));
        }
        let loads = &mut self.node_loads[body];
        loads.resize(forces.len(), Vector::<D>::zeros());
        for (l, f) in loads.iter_mut().zip(forces) {
            *l += f;
        }
        Ok(())
    }

    /// The contacts of the last step, with their impulses.
    pub fn contacts(&self) -> impl Iterator<Item = ContactPoint<D>> + '_ {
        self.contact.contacts()
    }

    /// The contacts that detection finds at `state` for a step of `dt`
    /// (zero impulses), as a step from `state` would start with them. The
    /// contact memory is replaced: for looking at a recorded state, not
    /// between the steps of a run.
    pub fn detect_contacts(
        &mut self,
        model: &Model<D>,
        state: &State<D>,
        dt: f64,
    ) -> Vec<ContactPoint<D>> {
        self.contact.detect(model, state, dt);
        self.contact.contacts().collect()
    }

    pub fn contact_count(&self) -> usize {
        self.contact.contact_count()
    }

    /// Rigid pairs whose contacts the last step carried over from an
    /// earlier narrow phase (see [`ContactSolver::reused_pairs`]).
    pub fn reused_contact_pairs(&self) -> usize {
        self.contact.reused_pairs()
    }

    /// What the next step carries over from the last one (the contact
    /// warm start and narrow-phase memory, [`ContactCarry`]); with the
    /// State, all a resumed run needs to continue bitwise identically.
    pub fn contact_carry(&self) -> ContactCarry<D> {
        self.contact.carry()
    }

    /// Restores a saved [`Self::contact_carry`] before the next step.
    pub fn set_contact_carry(&mut self, carry: ContactCarry<D>) {
        self.contact.set_carry(carry);
    }

    /// Largest penetration depth found at the start of the last step.
    /// The Newton report of each group of the implicit integrator in the
    /// last step (iterations, contact pairs, friction updates); empty for
    /// the explicit one.
    pub fn newton_reports(&self) -> &[NewtonReport] {
        &self.newton_reports
    }

    /// The reaction of each constraint of each deformable body at the end
    /// of the last step (model order): each integrator's momentum balance
    /// at the constrained axes. `None` before the first step.
    pub fn reactions(&self) -> Option<Vec<&[Reaction]>> {
        match &self.integrator {
            DeformableIntegrator::Explicit(integrator) => integrator.reactions(),
            DeformableIntegrator::Implicit(integrator) => integrator.reactions(),
            DeformableIntegrator::Static(integrator) => integrator.reactions(),
        }
    }

    pub fn max_penetration(&self) -> f64 {
        self.contact.max_penetration()
    }

    /// Advances the world by `dt` (see the module documentation). A failed
    /// step (a solver that does not converge, a non-finite value) leaves the
    /// state as it was.
    pub fn step(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) -> Result<()> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PiolaError::InvalidInput(format!(
                "time step {dt} must be a positive finite number of seconds"
            )));
        }
        self.check_shapes(model, state)?;
        self.backup.clone_from(state);
        let result = self.try_step(model, state, dt);
        if result.is_err() {
            state.clone_from(&self.backup);
        }
        result
    }

    fn check_shapes(&self, model: &Model<D>, state: &State<D>) -> Result<()> {
        model.solver.validate()?;
        model.validate_joints()?;
        model.check_attachment_indices()?;
        let consistent = state.rigid.len() == model.rigid_bodies.len()
            && self.rigid_models.len() == model.rigid_bodies.len()
            && self.jointed.len() == model.rigid_bodies.len()
            && self.in_solve.len() == model.rigid_bodies.len()
            && self.loads.len() == model.rigid_bodies.len()
            && state.deformables.len() == model.deformables.len()
            && model.deformable_contact.len() == model.deformables.len();
        if !consistent {
            return Err(PiolaError::InvalidInput(format!(
                "simulation: model has {} rigid and {} deformable bodies, state {} and {}; \
                 build the Simulation from the same Model as the State",
                model.rigid_bodies.len(),
                model.deformables.len(),
                state.rigid.len(),
                state.deformables.len()
            )));
        }
        Ok(())
    }

    fn try_step(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) -> Result<()> {
        let t0 = state.time;
        self.contact.detect(model, state, dt);
        self.contact.collision_pass(model, state, dt);
        self.contact.node_warm_start(model, state, dt);
        for (i, (body, s)) in model
            .rigid_bodies
            .iter()
            .zip(state.rigid.iter_mut())
            .enumerate()
        {
            // The implicit solve adds gravity to the bodies it moves.
            let gravity = if self.in_solve[i] {
                Vector::<D>::zeros()
            } else {
                model.gravity
            };
            s.kick(
                &body.model,
                &gravity,
                &self.loads.force(i),
                &self.loads.torque(i),
                dt,
            );
        }
        solve_velocities(
            &self.rigid_models,
            &mut state.rigid,
            &model.joints,
            model.solver.joint_velocity_iterations,
        )?;
        self.attachments.hold(model, state, dt)?;
        if !model.deformables.is_empty() {
            match &mut self.integrator {
                DeformableIntegrator::Explicit(integrator) => {
                    integrator.advance_applied(model, state, dt, &self.node_loads)?;
                }
                DeformableIntegrator::Implicit(integrator) => {
                    self.newton_reports =
                        integrator.step_applied(model, state, dt, &self.node_loads)?;
                }
                DeformableIntegrator::Static(integrator) => {
                    self.newton_reports = integrator.step(model, state, dt, &self.node_loads)?;
                }
            }
        }
        self.attachments.react(model, state, dt);
        self.contact.contact_pass(model, state, dt);
        correct_drift(
            &self.rigid_models,
            &mut state.rigid,
            &model.joints,
            dt,
            model.solver.joint_drift_iterations,
        )?;
        for (i, (body, s)) in model
            .rigid_bodies
            .iter()
            .zip(state.rigid.iter_mut())
            .enumerate()
            .filter(|(i, _)| !self.in_solve[*i])
        {
            s.drift(&body.model, dt)?;
            s.position += self.contact.displacement(i);
            if body.model.is_dynamic() {
                let (pseudo_v, pseudo_w) = self.contact.pseudo_velocity(i);
                s.position += pseudo_v * dt;
                s.orientation = Dim::<D>::rotate_world(&s.orientation, &(pseudo_w * dt));
            }
            if body.model.is_dynamic() && !self.jointed[i] && !self.contact.in_contact(i) {
                let a = model.gravity + self.loads.force(i) * body.model.inverse_mass;
                s.position -= a * (0.5 * dt * dt);
            }
            s.orientation = Dim::<D>::renormalize(&s.orientation);
        }
        self.loads.clear();
        for loads in &mut self.node_loads {
            loads.clear();
        }
        state.time = t0 + dt;
        model.check_finite(state)
    }
}
