//! Soft-to-rigid attachments: nodes of a deformable body held to points
//! fixed in a rigid body (a muscle's tendon nodes on a bone), so the rigid
//! body carries the soft one and the soft one pulls the rigid one.
//!
//! The coupling is partitioned, Dirichlet on the soft side and Neumann on
//! the rigid side:
//! - before the deformable integrator, every held node gets the velocity
//!   `v_i = (p_i(t+dt) - x_i) / dt` that carries it onto its body point
//!   `p_i = x_b + R_b a_i` at the body's predicted end-of-step pose (the
//!   body after its kick, drifted over dt); the integrators move held nodes
//!   with that velocity and solve the free nodes around them (a held node
//!   is a prescribed degree of freedom for Newton, flag [`HELD`]);
//! - after the integrator, the force the attachment exerted on each held
//!   node follows from the node's momentum balance,
//!   `c_i = m_i (v_i^{n+1} - v_i^n) / dt - f_int,i(x^{n+1}, v^{n+1}) - m_i g`,
//!   and the body receives the impulse `-c_i dt` at the node (notes 2.2.1).
//!
//! With backward Euler the internal forces in the balance are the ones the
//! solve used, so node and body exchange equal and opposite impulses and
//! total momentum is conserved to rounding. The body's velocity changes
//! after its nodes were placed, so at rest the nodes sit `g dt^2` below
//! their body points (the body's kick by gravity, undone by the reaction),
//! a constant offset that the next step's target velocity keeps from
//! growing; the force the body feels is the elastic force plus the held
//! nodes' weight exactly. The reaction is explicit in the coupling: stable
//! while the body is not much lighter than the soft mass it holds (the
//! added-mass limit of partitioned coupling). Surface loads (traction,
//! pressure) on held nodes are not passed on to the body.

use crate::deformable::forces::{internal_forces, ForceScratch};
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::integrator::newton::Potential;
use crate::rigid::{apply_impulse, RigidSpace};
use crate::world::{Model, State};

/// Bit of `DeformableModel::constrained_axes` marking a node held by an
/// attachment (its axis bits are set too, so solvers treat it as
/// prescribed).
pub const HELD: u8 = 0x80;

/// Nodes of deformable body `deformable` held to rigid body `rigid`.
#[derive(Debug, Clone, PartialEq)]
pub struct Attachment<const D: usize> {
    pub deformable: usize,
    pub rigid: usize,
    pub nodes: Vec<u32>,
    /// Per node, the point of the rigid body it is held to, in the body's
    /// object space.
    pub anchors: Vec<Vector<D>>,
}

impl<const D: usize> Attachment<D>
where
    Dim<D>: Spatial<D>,
{
    /// Checks the attachment against the model before it is added: the
    /// bodies exist, every node exists, is free (no boundary condition, no
    /// other attachment) and appears once, every anchor is finite.
    pub fn validate(&self, model: &Model<D>) -> Result<()> {
        let invalid = |m: String| Err(PiolaError::InvalidInput(m));
        let Some(body) = model.deformables.get(self.deformable) else {
            return invalid(format!(
                "attachment: deformable body {} does not exist ({} bodies)",
                self.deformable,
                model.deformables.len()
            ));
        };
        if self.rigid >= model.rigid_bodies.len() {
            return invalid(format!(
                "attachment of '{}': rigid body {} does not exist ({} rigid bodies)",
                body.name,
                self.rigid,
                model.rigid_bodies.len()
            ));
        }
        if self.nodes.is_empty() {
            return invalid(format!("attachment of '{}': no nodes", body.name));
        }
        if self.anchors.len() != self.nodes.len() {
            return invalid(format!(
                "attachment of '{}': {} anchors for {} nodes",
                body.name,
                self.anchors.len(),
                self.nodes.len()
            ));
        }
        let mut seen = vec![false; body.mesh.node_count()];
        for &n in &self.nodes {
            let Some(slot) = seen.get_mut(n as usize) else {
                return invalid(format!(
                    "attachment of '{}': node {n} does not exist ({} nodes)",
                    body.name,
                    body.mesh.node_count()
                ));
            };
            if std::mem::replace(slot, true) {
                return invalid(format!(
                    "attachment of '{}': node {n} appears twice",
                    body.name
                ));
            }
            if body.constrained_axes[n as usize] != 0 {
                return invalid(format!(
                    "attachment of '{}': node {n} is already prescribed (a boundary condition or another attachment)",
                    body.name
                ));
            }
        }
        if self
            .anchors
            .iter()
            .any(|a| !a.iter().all(|c| c.is_finite()))
        {
            return invalid(format!(
                "attachment of '{}': an anchor is not finite",
                body.name
            ));
        }
        Ok(())
    }
}

/// How the deformable integrator of the run computes internal forces, so
/// the reaction uses the forces the step used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ForceForm {
    /// At the end-of-step positions and velocities (the explicit update
    /// uses the same forms at each sub-step's start, an O(dt) difference).
    Current,
    /// Backward Euler's: elastic at the end-of-step positions, viscous with
    /// the deformation gradient frozen at the step start.
    FrozenViscous,
}

/// Per deformable body that holds attached nodes: force scratch, the
/// internal forces, the start-of-step deformation gradients (for
/// [`ForceForm::FrozenViscous`]), and zero external forces and a gradient
/// buffer for the potential's force routine.
struct BodyScratch<const D: usize> {
    scratch: ForceScratch<D>,
    forces: Vec<Vector<D>>,
    start_gradients: Vec<Matrix<D>>,
    zeros: Vec<Vector<D>>,
    gradient: Vec<Vector<D>>,
}

/// The per-step scratch of the attachments: each held node's velocity at
/// the start of the step, and the force buffers of the bodies they hold.
pub(crate) struct AttachmentCoupling<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    form: ForceForm,
    start_velocity: Vec<Vec<Vector<D>>>,
    bodies: Vec<Option<BodyScratch<D>>>,
}

impl<const D: usize> AttachmentCoupling<D>
where
    Dim<D>: Spatial<D>,
{
    pub(crate) fn new(model: &Model<D>, form: ForceForm) -> Self {
        Self {
            form,
            start_velocity: model
                .attachments
                .iter()
                .map(|a| vec![Vector::<D>::zeros(); a.nodes.len()])
                .collect(),
            bodies: model
                .deformables
                .iter()
                .enumerate()
                .map(|(k, body)| {
                    let nodes = body.node_count();
                    model
                        .attachments
                        .iter()
                        .any(|a| a.deformable == k)
                        .then(|| BodyScratch {
                            scratch: ForceScratch::new(body),
                            forces: vec![Vector::<D>::zeros(); nodes],
                            start_gradients: vec![Matrix::<D>::zeros(); body.element_count()],
                            zeros: vec![Vector::<D>::zeros(); nodes],
                            gradient: vec![Vector::<D>::zeros(); nodes],
                        })
                })
                .collect(),
        }
    }

    /// Before the deformable integrator: the held nodes' velocities that
    /// carry them onto their body points at the end of the step (and the
    /// start-of-step deformation gradients the implicit forces freeze).
    pub(crate) fn hold(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) -> Result<()> {
        if self.form == ForceForm::FrozenViscous {
            for (k, slot) in self.bodies.iter_mut().enumerate() {
                if let Some(b) = slot {
                    let body = &model.deformables[k];
                    for (e, f) in b.start_gradients.iter_mut().enumerate() {
                        *f = body.deformation_gradient(e, &state.deformables[k].positions);
                    }
                }
            }
        }
        for (attachment, start) in model.attachments.iter().zip(&mut self.start_velocity) {
            let mut predicted = state.rigid[attachment.rigid];
            predicted.drift(&model.rigid_bodies[attachment.rigid].model, dt)?;
            let node = &mut state.deformables[attachment.deformable];
            for ((&n, anchor), v0) in attachment.nodes.iter().zip(&attachment.anchors).zip(start) {
                let n = n as usize;
                *v0 = node.velocities[n];
                node.velocities[n] = (predicted.world_point(anchor) - node.positions[n]) / dt;
            }
        }
        Ok(())
    }

    /// After the deformable integrator: each held node's attachment force
    /// from its momentum balance, and its opposite impulse on the rigid body.
    pub(crate) fn react(&mut self, model: &Model<D>, state: &mut State<D>, dt: f64) {
        for (k, slot) in self.bodies.iter_mut().enumerate() {
            let Some(b) = slot else {
                continue;
            };
            let (body, s) = (&model.deformables[k], &state.deformables[k]);
            match self.form {
                ForceForm::Current => internal_forces(
                    body,
                    &s.positions,
                    &s.velocities,
                    &s.activations,
                    &mut b.scratch,
                    &mut b.forces,
                ),
                ForceForm::FrozenViscous => Potential {
                    body,
                    activations: &s.activations,
                    inertia: None,
                    mass_damping: None,
                    viscous: body
                        .damping
                        .is_viscous()
                        .then_some((b.start_gradients.as_slice(), 1.0 / dt)),
                    external: &b.zeros,
                }
                .gradient(
                    &s.positions,
                    &mut b.scratch,
                    &mut b.forces,
                    &mut b.gradient,
                ),
            }
        }
        for (attachment, start) in model.attachments.iter().zip(&self.start_velocity) {
            let body = &model.deformables[attachment.deformable];
            let s = &state.deformables[attachment.deformable];
            let Some(b) = &self.bodies[attachment.deformable] else {
                continue;
            };
            for (&n, v0) in attachment.nodes.iter().zip(start) {
                let n = n as usize;
                let m = body.mass[n];
                let c = (s.velocities[n] - v0) * (m / dt) - b.forces[n] - model.gravity * m;
                apply_impulse(
                    &model.rigid_bodies[attachment.rigid].model,
                    &mut state.rigid[attachment.rigid],
                    &s.positions[n],
                    &(c * -dt),
                    &Dim::<D>::angular_zero(),
                );
            }
        }
    }
}

/// Marks the nodes of `attachment` as held in their deformable body.
pub(crate) fn mark_held<const D: usize>(model: &mut Model<D>, attachment: &Attachment<D>)
where
    Dim<D>: Spatial<D>,
{
    let axes = (1u8 << D) - 1;
    let body = &mut model.deformables[attachment.deformable];
    for &n in &attachment.nodes {
        body.constrained_axes[n as usize] |= HELD | axes;
    }
}

/// True for the `constrained_axes` mask of a node held by an attachment.
#[inline]
pub(crate) fn is_held(mask: u8) -> bool {
    mask & HELD != 0
}
