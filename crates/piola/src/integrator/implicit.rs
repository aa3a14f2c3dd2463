//! Backward Euler as incremental-potential minimisation: `x_{n+1}` minimises
//! `1/(2 dt^2) |x - x_hat|_M^2 + Psi(x) + Phi_d(x) - f_ext . x` with
//! `x_hat = x_n + dt v_n`, then `v_{n+1} = (x_{n+1} - x_n) / dt`.
//! Gravity, traction and body forces are dead loads; pressure is evaluated
//! at `x_n` (a follower load lagged by one step).
//!
//! With barrier contact ([`crate::ipc::SoftContact`]) the deformable bodies
//! that have a contact material are minimised together, the barrier of
//! their surfaces added to the sum of their potentials (Li et al. 2020);
//! every other body is minimised on its own. The dynamic rigid bodies in
//! barrier contact are affine bodies of that minimisation
//! (`affine_body.rs`): their step is this solve's, from the velocities in
//! the state (applied loads already kicked in, gravity added here).

use super::affine_body::{skew_times, AffinePotential, ORTHOGONALITY_STIFFNESS};
use super::contact_term::ContactTerm;
use super::explicit::apply_constraints;
use super::newton::{NewtonReport, NewtonSettings, NewtonSolver, Potential};
use crate::contact::ColliderGeometry;
use crate::deformable::{reactions, DeformableModel, Reaction};
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::geometry::Shape;
use crate::ipc::CollisionMesh;
use crate::rigid::{RigidBodyState, RigidSpace};
use crate::world::{Model, State};
use rustc_hash::FxHasher;
use std::hash::Hasher;

/// Implicit integrator with one Newton solver per group of bodies
/// minimised together (pattern and symbolic factorisation computed once).
pub struct ImplicitIntegrator<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub settings: NewtonSettings,
    groups: Vec<Group<D>>,
    scratch: Vec<StepScratch<D>>,
    /// The state at the start of the current step, restored if it fails.
    backup: State<D>,
    /// Per body, the reaction of each constraint at the end of the last
    /// step (empty before the first).
    reactions: Vec<Vec<Reaction>>,
    /// With barrier contact, the [`fingerprint`] of the last state known to
    /// be free of intersections (a step's end, which CCD keeps so): a step
    /// that starts anywhere else (the first, or positions set from outside)
    /// checks its start first.
    separated: Option<u64>,
}

/// Bodies minimised together: one body, or the bodies in barrier contact.
struct Group<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    /// Indices of the group's deformable bodies in the model.
    bodies: Vec<usize>,
    solver: NewtonSolver<D>,
    /// The surfaces of the bodies (body indices within the group), with barrier contact.
    mesh: Option<CollisionMesh<D>>,
    /// The group's node positions, concatenated: the Newton iterate.
    x: Vec<Vector<D>>,
    /// The positions the step starts from (prescribed axes at their new
    /// values), concatenated: where the collision-free path begins.
    start: Vec<Vector<D>>,
    /// Where friction is frozen (the start, then the last solution).
    lag_at: Vec<Vector<D>>,
    /// With barrier contact: the static half-spaces `(n, offset, mu)` in
    /// world space, and the friction coefficient of each body.
    obstacles: Vec<(Vector<D>, f64, f64)>,
    friction: Vec<f64>,
    /// The dynamic rigid bodies minimised with the bodies, as affine bodies.
    rigid: Vec<AffineRigid<D>>,
}

/// A rigid body of a group: its model index, the constant terms of its
/// affine potential, and its pose at the step's start.
struct AffineRigid<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    body: usize,
    /// The body's mass and second moment; for a kinematic body the metric
    /// of its pull: the group's deformable mass spread over its surface
    /// vertices.
    mass: f64,
    second_moment: Matrix<D>,
    /// `kappa V`.
    orthogonality: f64,
    start: (Vector<D>, Matrix<D>),
    /// A kinematic body's scripted state at the step's end.
    target: Option<RigidBodyState<D>>,
    /// The largest `|p|` of its surface: a change `dA` moves a vertex by at
    /// most `|dA| reach`.
    reach: f64,
}

/// A kinematic body's pull to its scripted pose, over the inertia `1/dt^2`:
/// contact forces hold it back by about `f dt^2 / (PULL m)`, which the
/// passes of [`KINEMATIC_PASSES`] then remove.
const KINEMATIC_PULL: f64 = 1e4;
/// Solves per step at most, each with a kinematic body's target moved by
/// the lag of the last (an augmented Lagrangian), until every lag is below
/// `KINEMATIC_LAG` of the barrier's reach.
const KINEMATIC_PASSES: usize = 8;
const KINEMATIC_LAG: f64 = 1e-3;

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
        if model.soft_contact.is_none() {
            if let Some(i) = model.deformable_contact.iter().position(Option::is_some) {
                return Err(PiolaError::InvalidInput(format!(
                    "deformable body '{}' has a contact material: its contact under the implicit integrator is barrier contact, which needs `Model::soft_contact` (`Model::default_soft_contact()`; scenes turn it on themselves)",
                    model.deformables[i].name
                )));
            }
        }
        let in_contact =
            |i: usize| model.soft_contact.is_some() && model.deformable_contact[i].is_some();
        let contact_group: Vec<usize> = (0..model.deformables.len())
            .filter(|&i| in_contact(i))
            .collect();
        let mut members: Vec<(Vec<usize>, bool)> = Vec::new();
        for i in 0..model.deformables.len() {
            if !in_contact(i) {
                members.push((vec![i], false));
            } else if contact_group.first() == Some(&i) {
                members.push((contact_group.clone(), true));
            }
        }
        let groups = members
            .into_iter()
            .map(|(bodies, contact)| {
                let models: Vec<&DeformableModel<D>> =
                    bodies.iter().map(|&i| &model.deformables[i]).collect();
                let rigid_surfaces = if contact {
                    model.barrier_rigid_surfaces()
                } else {
                    Vec::new()
                };
                let mesh = contact.then(|| {
                    CollisionMesh::new(
                        models.iter().copied().enumerate(),
                        &rigid_surfaces,
                        &model.obstacle_surfaces(),
                    )
                });
                let total_mass = models
                    .iter()
                    .map(|b| b.mass.iter().sum::<f64>())
                    .sum::<f64>();
                let rigid = rigid_surfaces
                    .iter()
                    .map(|surface| {
                        let body = &model.rigid_bodies[surface.rigid_body].model;
                        let (mass, second_moment) = if body.is_dynamic() {
                            (
                                body.mass,
                                Dim::<D>::second_moment(&body.inertia_object_space),
                            )
                        } else {
                            let share = total_mass / surface.vertices.len() as f64;
                            let s = surface
                                .vertices
                                .iter()
                                .map(|p| p * p.transpose())
                                .sum::<Matrix<D>>();
                            (total_mass, s * share)
                        };
                        AffineRigid {
                            body: surface.rigid_body,
                            mass,
                            second_moment,
                            // A kinematic body's pull keeps A at its scripted rotation.
                            orthogonality: if body.is_dynamic() {
                                ORTHOGONALITY_STIFFNESS * surface.enclosed_measure()
                            } else {
                                0.0
                            },
                            start: (Vector::<D>::zeros(), Matrix::<D>::identity()),
                            target: None,
                            reach: surface
                                .vertices
                                .iter()
                                .map(|p| p.norm())
                                .fold(0.0, f64::max),
                        }
                    })
                    .collect();
                let nodes: usize = models.iter().map(|b| b.node_count()).sum::<usize>()
                    + rigid_surfaces.len() * (D + 1);
                let obstacles = if contact {
                    barrier_obstacles(model)
                } else {
                    Vec::new()
                };
                Ok(Group {
                    rigid,
                    obstacles,
                    friction: bodies
                        .iter()
                        .map(|&i| model.deformable_contact[i].map_or(0.0, |m| m.friction))
                        .collect(),
                    solver: NewtonSolver::new(&models, mesh.as_ref(), settings.linear_solver)?,
                    bodies,
                    mesh,
                    x: vec![Vector::<D>::zeros(); nodes],
                    start: vec![Vector::<D>::zeros(); nodes],
                    lag_at: vec![Vector::<D>::zeros(); nodes],
                })
            })
            .collect::<Result<Vec<Group<D>>>>()?;
        if groups.iter().any(|g| !g.rigid.is_empty()) {
            check_movable_colliders(model)?;
        }
        Ok(Self {
            backup: model.initial_state(),
            reactions: Vec::new(),
            separated: None,
            settings,
            groups,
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

    /// One backward Euler step; returns the Newton report of each group
    /// (each body, or the bodies in barrier contact together), in the
    /// order of their first bodies.
    /// A step whose Newton iteration does not reach the tolerance is an error.
    /// A failed step (Newton not converged, non-finite values) leaves the
    /// state as it was before the step.
    pub fn step(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
    ) -> Result<Vec<NewtonReport>> {
        self.step_applied(model, state, dt, &[])
    }

    /// The reaction of each constraint of each body at the end of the last
    /// step: the momentum balance `m a - f_int - f_ext` of the prescribed
    /// axes (contact forces on them included). `None` before the first step.
    pub fn reactions(&self) -> Option<Vec<&[Reaction]>> {
        (!self.reactions.is_empty()).then(|| self.reactions.iter().map(Vec::as_slice).collect())
    }

    /// [`Self::step`] with `applied[i]` the forces applied to the nodes of
    /// deformable body `i` (missing or empty entries: none).
    pub(crate) fn step_applied(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
        applied: &[Vec<Vector<D>>],
    ) -> Result<Vec<NewtonReport>> {
        super::check_time_step(dt)?;
        let contact = model.soft_contact.is_some();
        if contact && self.separated != Some(fingerprint(state)) {
            if let Some((_, message)) = model.separation_error(state) {
                return Err(PiolaError::InvalidInput(format!(
                    "at t = {}: {message}",
                    state.time
                )));
            }
        }
        self.backup.clone_from(state);
        let result = self.try_step(model, state, dt, applied);
        if result.is_err() {
            state.clone_from(&self.backup);
        }
        self.separated = match (&result, contact) {
            (Ok(_), true) => Some(fingerprint(state)),
            _ => None,
        };
        result
    }

    fn try_step(
        &mut self,
        model: &Model<D>,
        state: &mut State<D>,
        dt: f64,
        applied: &[Vec<Vector<D>>],
    ) -> Result<Vec<NewtonReport>> {
        let t0 = state.time;
        let mut reports = Vec::with_capacity(self.groups.len());
        for group in &mut self.groups {
            let report = step_group(
                model,
                state,
                t0,
                dt,
                group,
                &mut self.scratch,
                &self.settings,
                applied,
            )?;
            self.reactions
                .resize_with(model.deformables.len(), Vec::new);
            for (b, &i) in group.bodies.iter().enumerate() {
                let nodes = group.solver.nodes_of(b);
                reactions(
                    &model.deformables[i],
                    &group.x[nodes.clone()],
                    &group.solver.gradient()[nodes],
                    &mut self.reactions[i],
                );
            }
            if !report.converged {
                let names: Vec<&str> = group
                    .bodies
                    .iter()
                    .map(|&i| model.deformables[i].name.as_str())
                    .collect();
                return Err(PiolaError::NotConverged {
                    solver: "backward Euler Newton",
                    detail: format!(
                        "body '{}' at t = {t0}: relative residual {:.3e} after {} iterations (tolerance {:.1e}); the state is left at t = {t0}, retry with a smaller dt",
                        names.join("', '"), report.relative_residual, report.iterations, self.settings.tolerance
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

/// The static half-space colliders of the model in world space, as
/// `(n, offset, mu)` with the solid `n.x <= offset` and the friction of the
/// collider's contact material: the obstacles of barrier contact
/// (`ContactSolver` leaves their contacts with the bodies in barrier
/// contact to it).
pub(crate) fn barrier_obstacles<const D: usize>(model: &Model<D>) -> Vec<(Vector<D>, f64, f64)>
where
    Dim<D>: Spatial<D>,
{
    model
        .rigid_bodies
        .iter()
        .filter(|b| b.model.is_static())
        .filter_map(|b| {
            let collider = b.collider.as_ref()?;
            match &collider.geometry {
                ColliderGeometry::Primitive(Shape::HalfSpace { normal, offset }) => {
                    let n = Dim::<D>::rotation_matrix(&b.initial.orientation) * normal;
                    Some((
                        n,
                        offset + n.dot(&b.initial.position),
                        collider.material.friction,
                    ))
                }
                _ => None,
            }
        })
        .collect()
}

/// With rigid bodies in the barrier, every other moving rigid body with a
/// collider (held by a joint or an attachment) would meet them outside the
/// solve: refused.
fn check_movable_colliders<const D: usize>(model: &Model<D>) -> Result<()>
where
    Dim<D>: Spatial<D>,
{
    for (i, b) in model.rigid_bodies.iter().enumerate() {
        if b.collider.is_some() && !b.model.is_static() && model.is_jointed(i) {
            return Err(PiolaError::InvalidInput(format!(
                "rigid body '{}' (rigid_bodies[{i}]) has a collider and is held by a joint or an attachment: with barrier contact, the free rigid bodies are part of the implicit solve and a jointed collider cannot meet them yet; remove its collider or turn barrier contact off",
                b.name,
            )));
        }
    }
    Ok(())
}

/// The affine body of `rigid` for the step: its pose at the start and
/// `(t_hat, A_hat) = (x + dt v + dt^2 g, R + dt w* R)`; for a kinematic
/// body its scripted pose at the step's end, pulled to by `PULL / dt^2`.
fn affine_potential<const D: usize>(
    model: &Model<D>,
    state: &State<D>,
    rigid: &mut AffineRigid<D>,
    offset: usize,
    dt: f64,
) -> Result<AffinePotential<D>>
where
    Dim<D>: Spatial<D>,
{
    let body = &model.rigid_bodies[rigid.body].model;
    let s = &state.rigid[rigid.body];
    let r = s.rotation_matrix();
    rigid.start = (s.position, r);
    let (predicted, inertia) = if body.is_dynamic() {
        let omega = s.angular_velocity(body);
        let rate = skew_times(&omega, &r);
        let t_hat = s.position + s.velocity * dt + model.gravity * (dt * dt);
        ((t_hat, r + rate * dt), 1.0 / (dt * dt))
    } else {
        let mut target = *s;
        target.drift(body, dt)?;
        rigid.target = Some(target);
        (
            (target.position, target.rotation_matrix()),
            KINEMATIC_PULL / (dt * dt),
        )
    };
    Ok(AffinePotential {
        offset,
        mass: rigid.mass,
        second_moment: rigid.second_moment,
        orthogonality: rigid.orthogonality,
        predicted,
        inertia,
    })
}

/// Checks by CCD that the kinematic bodies' last move, from the solved
/// poses (within `KINEMATIC_LAG` dhat) to their scripted ones, where
/// [`finish_rigid`] puts them, brings no surface pair into contact.
fn kinematic_move_is_free<const D: usize>(
    model: &Model<D>,
    group: &mut Group<D>,
    affine: &[AffinePotential<D>],
    t0: f64,
    dt: f64,
) -> Result<()>
where
    Dim<D>: Spatial<D>,
{
    let (Some(mesh), Some(contact)) = (&group.mesh, &model.soft_contact) else {
        return Ok(());
    };
    if group.rigid.iter().all(|r| r.target.is_none()) {
        return Ok(());
    }
    let scripted = &mut group.lag_at;
    scripted.clone_from(&group.x);
    for (a, r) in affine.iter().zip(&group.rigid) {
        if let Some(target) = r.target {
            put_pose(
                scripted,
                a.offset,
                &target.position,
                &target.rotation_matrix(),
            );
        }
    }
    let term = ContactTerm::frictionless(mesh, contact, &group.obstacles, &group.friction);
    let kept = group
        .solver
        .limit_to_collision_free(&term, &group.x, scripted);
    if kept < 1.0 {
        let names: Vec<String> = group
            .rigid
            .iter()
            .filter(|r| r.target.is_some())
            .map(|r| format!("'{}'", model.rigid_bodies[r.body].name))
            .collect();
        return Err(PiolaError::NotConverged {
            solver: "backward Euler Newton",
            detail: format!(
                "kinematic rigid body {} at t = {t0}: the last move from the solved pose to the scripted one would bring surfaces into contact (only {kept:.3} of it is free); use a smaller dt than {dt} or slower scripted motion",
                names.join(", ")
            ),
        });
    }
    Ok(())
}

/// A hash of every node position and rigid pose of `state`: each FxHash
/// step is a bijection of the word for a fixed hash and of the hash for a
/// fixed word, so changing any one coordinate changes it.
fn fingerprint<const D: usize>(state: &State<D>) -> u64
where
    Dim<D>: Spatial<D>,
{
    let mut hash = FxHasher::default();
    for body in &state.deformables {
        for p in &body.positions {
            p.iter().for_each(|c| hash.write_u64(c.to_bits()));
        }
    }
    for body in &state.rigid {
        body.position
            .iter()
            .for_each(|c| hash.write_u64(c.to_bits()));
        body.rotation_matrix()
            .iter()
            .for_each(|c| hash.write_u64(c.to_bits()));
    }
    hash.finish()
}

/// How far a kinematic body's solution `pose` lies from its scripted one:
/// a bound on the distance of any of its surface vertices.
fn kinematic_lag<const D: usize>(rigid: &AffineRigid<D>, pose: (Vector<D>, Matrix<D>)) -> f64
where
    Dim<D>: Spatial<D>,
{
    rigid.target.map_or(0.0, |target| {
        (pose.0 - target.position).norm() + (pose.1 - target.rotation_matrix()).norm() * rigid.reach
    })
}

/// `report` after `total`: its outcome, with the work of both.
fn sum_reports(total: Option<NewtonReport>, report: NewtonReport) -> NewtonReport {
    total.map_or(report, |t| NewtonReport {
        iterations: t.iterations + report.iterations,
        factorisations: t.factorisations + report.factorisations,
        cg_iterations: t.cg_iterations + report.cg_iterations,
        friction_updates: t.friction_updates + report.friction_updates,
        times: t.times.plus(&report.times),
        ..report
    })
}

/// Writes the affine nodes `q = (t, A)` into `x` from `offset` on.
fn put_pose<const D: usize>(x: &mut [Vector<D>], offset: usize, t: &Vector<D>, a: &Matrix<D>) {
    x[offset] = *t;
    for k in 0..D {
        x[offset + 1 + k] = a.column(k).into_owned();
    }
}

/// The rigid state after the step from its affine solution `(t, A)`: the
/// pose `(t, R)`, R the rotation nearest to A, the velocity `(t - t_n)/dt`
/// and the angular momentum of the affine rate `W = (A - R_n)/dt`,
/// `L* = W S R^T - R S W^T` (for `W = w* R` it is `(I w)*`).
fn finish_rigid<const D: usize>(
    state: &mut State<D>,
    rigid: &AffineRigid<D>,
    pose: (Vector<D>, Matrix<D>),
    dt: f64,
) where
    Dim<D>: Spatial<D>,
{
    if let Some(target) = rigid.target {
        state.rigid[rigid.body] = target;
        return;
    }
    let (t, a) = pose;
    let (t_n, r_n) = rigid.start;
    let s = &mut state.rigid[rigid.body];
    s.orientation = Dim::<D>::orientation_from_matrix(&a);
    let r = s.rotation_matrix();
    s.velocity = (t - t_n) / dt;
    s.position = t;
    let rate = (a - r_n) / dt;
    s.angular_momentum =
        Dim::<D>::angular_of_skew(&(rate * rigid.second_moment * r.transpose())) * 2.0;
}

/// Prepares body `i` for the step: activation at `t1`, `x_n`, `x_hat`,
/// external forces (gravity, loads, the `applied` node forces) and the
/// frozen `F_n`; leaves its positions at `x_n`.
fn prepare_body<const D: usize>(
    model: &Model<D>,
    state: &mut State<D>,
    (i, applied): (usize, &[Vector<D>]),
    t1: f64,
    dt: f64,
    scratch: &mut StepScratch<D>,
) where
    Dim<D>: Spatial<D>,
{
    let body = &model.deformables[i];
    let s = &mut state.deformables[i];
    if !body.activation.is_empty() {
        s.activations.fill(body.activation_at(t1));
    }
    scratch.x_n.copy_from_slice(&s.positions);
    for (n, xh) in scratch.x_hat.iter_mut().enumerate() {
        *xh = s.positions[n] + s.velocities[n] * dt;
    }
    for (n, f) in scratch.external.iter_mut().enumerate() {
        *f = model.gravity * body.mass[n];
    }
    for load in &body.loads {
        load.accumulate(
            &body.mesh.positions,
            &s.positions,
            &body.mass,
            &mut scratch.external,
        );
    }
    for (f, a) in scratch.external.iter_mut().zip(applied) {
        *f += a;
    }
    if body.damping.is_viscous() {
        for (e, f) in scratch.f_n.iter_mut().enumerate() {
            *f = body.deformation_gradient(e, &s.positions);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn step_group<const D: usize>(
    model: &Model<D>,
    state: &mut State<D>,
    t0: f64,
    dt: f64,
    group: &mut Group<D>,
    scratch: &mut [StepScratch<D>],
    settings: &NewtonSettings,
    applied: &[Vec<Vector<D>>],
) -> Result<NewtonReport>
where
    Dim<D>: Spatial<D>,
{
    let t1 = t0 + dt;
    for (b, &i) in group.bodies.iter().enumerate() {
        let forces = applied.get(i).map_or(&[][..], Vec::as_slice);
        prepare_body(model, state, (i, forces), t1, dt, &mut scratch[i]);
        let range = group.solver.nodes_of(b);
        let s = &mut state.deformables[i];
        // The start: x_n with the prescribed axes at their t1 values; the
        // initial guess: the inertial prediction, prescribed axes likewise.
        apply_constraints(&model.deformables[i], s, t0, dt);
        group.start[range.clone()].copy_from_slice(&s.positions);
        s.positions.copy_from_slice(&scratch[i].x_hat);
        apply_constraints(&model.deformables[i], s, t0, dt);
        group.x[range].copy_from_slice(&s.positions);
    }
    let mut affine: Vec<AffinePotential<D>> = group
        .rigid
        .iter_mut()
        .enumerate()
        .map(|(k, r)| {
            let potential = affine_potential(model, state, r, group.solver.affine_offset(k), dt)?;
            put_pose(&mut group.start, potential.offset, &r.start.0, &r.start.1);
            Ok(potential)
        })
        .collect::<Result<_>>()?;
    if let (Some(mesh), Some(settings)) = (&group.mesh, &model.soft_contact) {
        let term = ContactTerm::frictionless(mesh, settings, &group.obstacles, &group.friction);
        // The prescribed motion alone must not make surfaces cross; the
        // initial guess is pulled back along the way from the start until
        // no pair crosses.
        let (path, start) = (&mut group.x, &mut group.start);
        for (b, &i) in group.bodies.iter().enumerate() {
            path[group.solver.nodes_of(b)].copy_from_slice(&scratch[i].x_n);
        }
        for (a, r) in affine.iter().zip(&group.rigid) {
            put_pose(path, a.offset, &r.start.0, &r.start.1);
        }
        let kept = group.solver.limit_to_collision_free(&term, path, start);
        if kept < 1.0 {
            return Err(PiolaError::InvalidInput(format!(
                "at t = {t0}: the prescribed motion of the bodies in barrier contact would make their surfaces cross within one step of {dt} s (only {kept:.3} of it is free of contact); use a smaller dt or slower scripted motion"
            )));
        }
        // The initial guess, from the state; bodies whose guess collides
        // start where they are.
        for (b, &i) in group.bodies.iter().enumerate() {
            path[group.solver.nodes_of(b)].copy_from_slice(&state.deformables[i].positions);
        }
        // The rigid bodies' guess: the rotation nearest to `A_hat` (which is
        // off the rotations by (dt |w|)^2 / 2, a large orthogonality energy).
        for a in &affine {
            let rotation =
                Dim::<D>::rotation_matrix(&Dim::<D>::orientation_from_matrix(&a.predicted.1));
            put_pose(path, a.offset, &a.predicted.0, &rotation);
        }
        group.solver.hold_back_colliding(&term, start, path);
    }
    let potentials: Vec<Potential<'_, D>> = group
        .bodies
        .iter()
        .map(|&i| {
            let body = &model.deformables[i];
            let sc = &scratch[i];
            Potential {
                body,
                activations: &state.deformables[i].activations,
                inertia: Some((sc.x_hat.as_slice(), 1.0 / (dt * dt))),
                mass_damping: (body.damping.mass > 0.0)
                    .then_some((sc.x_n.as_slice(), body.damping.mass / dt)),
                viscous: body
                    .damping
                    .is_viscous()
                    .then_some((sc.f_n.as_slice(), 1.0 / dt)),
                external: &sc.external,
            }
        })
        .collect();
    let report = match (&group.mesh, &model.soft_contact) {
        (Some(mesh), Some(contact)) => {
            let mut total: Option<NewtonReport> = None;
            let mut passes = 0;
            loop {
                // Friction frozen at the step's start, then at each solution
                // while that moves the solution (IPC's lagged iterations).
                group.lag_at.clone_from(&group.start);
                let mut pass: Option<NewtonReport> = None;
                let report = loop {
                    let term = ContactTerm {
                        mesh,
                        dhat: contact.dhat,
                        stiffness: contact.stiffness,
                        obstacles: &group.obstacles,
                        friction: &group.friction,
                        step_start: &group.start,
                        lag_at: &group.lag_at,
                        friction_eps: contact.friction_velocity * dt,
                    };
                    let report = group.solver.minimise(
                        &potentials,
                        &affine,
                        Some(&term),
                        &mut group.x,
                        settings,
                    );
                    let Ok(report) = report else { break report };
                    let sum = sum_reports(pass, report);
                    pass = Some(sum);
                    // Settled: the last solve moved the nodes by at most the
                    // Newton tolerance times the step's own displacement.
                    let largest = |from: &[Vector<D>]| {
                        group
                            .x
                            .iter()
                            .zip(from)
                            .map(|(a, b)| (a - b).amax())
                            .fold(0.0, f64::max)
                    };
                    let settled = sum.friction_updates > 1
                        && largest(&group.lag_at) <= settings.tolerance * largest(&group.start);
                    if !report.converged
                        || report.friction_updates == 0
                        || settled
                        || sum.friction_updates >= contact.friction_iterations
                    {
                        break Ok(sum);
                    }
                    group.lag_at.clone_from(&group.x);
                };
                let Ok(sum) = report else { break report };
                let sum = sum_reports(total, sum);
                total = Some(sum);
                // Kinematic bodies lag their script by the contact forces
                // over the pull: move each target by its lag and solve again
                // (an augmented Lagrangian) until the lags vanish.
                passes += 1;
                let (lag, worst) = group
                    .rigid
                    .iter()
                    .zip(&affine)
                    .map(|(r, a)| (kinematic_lag(r, a.pose(&group.x)), r.body))
                    .fold((0.0, 0), |m, l| if l.0 > m.0 { l } else { m });
                if !sum.converged || lag <= KINEMATIC_LAG * contact.dhat {
                    break Ok(sum);
                }
                if passes == KINEMATIC_PASSES {
                    break Err(PiolaError::NotConverged {
                        solver: "backward Euler Newton",
                        detail: format!(
                            "kinematic rigid body '{}' at t = {t0}: the bodies it pushes hold it {lag:.3e} m from its scripted pose after {passes} solves (at most {:.1e} m); something holds them in its way, or it moves too fast for dt = {dt}",
                            model.rigid_bodies[worst].name,
                            KINEMATIC_LAG * contact.dhat
                        ),
                    });
                }
                for (a, r) in affine.iter_mut().zip(&group.rigid) {
                    if let Some(target) = r.target {
                        let (t, m) = a.pose(&group.x);
                        a.predicted.0 += target.position - t;
                        a.predicted.1 += target.rotation_matrix() - m;
                    }
                }
            }
        }
        _ => group
            .solver
            .minimise(&potentials, &affine, None, &mut group.x, settings),
    };
    let report = report.and_then(|report| {
        kinematic_move_is_free(model, group, &affine, t0, dt)?;
        Ok(report)
    });
    drop(potentials);
    for (b, &i) in group.bodies.iter().enumerate() {
        state.deformables[i]
            .positions
            .copy_from_slice(&group.x[group.solver.nodes_of(b)]);
    }
    for (a, r) in affine.iter().zip(&group.rigid) {
        let pose = a.pose(&group.x);
        finish_rigid(state, r, pose, dt);
    }
    let report = report?;
    for &i in &group.bodies {
        let s = &mut state.deformables[i];
        let x_n = &scratch[i].x_n;
        for (n, v) in s.velocities.iter_mut().enumerate() {
            *v = (s.positions[n] - x_n[n]) / dt;
        }
        // Prescribed axes: exact scripted positions and velocities.
        apply_constraints(&model.deformables[i], s, t0, dt);
    }
    Ok(report)
}
