//! Detection for the contact solver: solver bodies from the state, the
//! broad phase over their bounding boxes (grown by how far they can move in
//! the step), and the narrow phase that tests sample points against signed
//! distance fields.

use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::rigid::RigidSpace;
use crate::world::{Model, State};

use super::body::SolverBody;
use super::collider::{Collider, CollisionSample, SampleSpans};
use super::material::ContactMaterial;
use super::solver::ContactSolver;
use crate::geometry::{Aabb, SignedDistance};

/// Absolute speculative distance (m) added to the reach of every body, so
/// resting contacts are found even when nothing moves.
const SLOP: f64 = 1e-4;

/// How much deeper than its span's ends interpolated (as a fraction of its
/// inflation radius) a sample may be and still be dropped: against a flat
/// face the gap is linear along the span, so this only absorbs rounding
/// and a slightly curved face (1% of a 0.5 m cube's 5 mm rounding is 0.05 mm).
pub(super) const SPAN_TOLERANCE: f64 = 0.01;

/// A contact found by the narrow phase, before its solver rows are built:
/// small, so sorting the candidates deepest first moves little memory and
/// each full [`super::row::Contact`] is built once, in its final place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate<const D: usize> {
    /// The bodies (solver body indices: rigid bodies first, then nodes).
    pub a: u32,
    pub b: u32,
    /// The contact point on a, and b's outward normal there.
    pub point: Vector<D>,
    pub normal: Vector<D>,
    pub gap: f64,
    pub material: ContactMaterial,
    /// a's sample.
    pub feature: u32,
}

impl<const D: usize> ContactSolver<D>
where
    Dim<D>: Spatial<D>,
{
    pub(super) fn load_bodies(&mut self, model: &Model<D>, state: &State<D>, dt: f64) {
        let g = model.gravity.norm();
        self.rigid_count = model.rigid_bodies.len();
        self.bodies.clear();
        self.rotations.clear();
        let at_rest = |position: Vector<D>, velocity: Vector<D>| SolverBody {
            inv_mass: 0.0,
            inv_inertia: Dim::<D>::inertia_zero(),
            position,
            velocity,
            omega: Dim::<D>::angular_zero(),
            angular_impulse: Dim::<D>::angular_zero(),
            group: 0,
            frozen: false,
            reach: 0.0,
            in_contact: false,
            pseudo_velocity: Vector::<D>::zeros(),
            pseudo_omega: Dim::<D>::angular_zero(),
        };
        for (i, (body, s)) in model.rigid_bodies.iter().zip(&state.rigid).enumerate() {
            let dynamic = body.model.is_dynamic();
            let omega = s.angular_velocity(&body.model);
            let radius = body.collider.as_ref().map_or(0.0, |c| c.bounding_radius);
            // An unbounded shape (a half-space) gets no rotational reach: a
            // turning half-space is not supported as a collider.
            let turning = if radius.is_finite() {
                Dim::<D>::angular_dot(&omega, &omega).sqrt() * radius
            } else {
                0.0
            };
            let speed = s.velocity.norm() + turning + if dynamic { dt * g } else { 0.0 };
            self.bodies.push(SolverBody {
                inv_mass: body.model.inverse_mass,
                inv_inertia: s.inverse_inertia_world(&body.model),
                omega,
                group: if dynamic { 1 + i as u32 } else { 0 },
                reach: dt * speed + SLOP,
                ..at_rest(s.position, s.velocity)
            });
            self.rotations.push(s.rotation_matrix());
        }
        self.node_refs.clear();
        let group_base = 1 + self.rigid_count as u32;
        for (k, nodes) in self.surface_nodes.iter().enumerate() {
            let body = &model.deformables[k];
            let s = &state.deformables[k];
            for &n in nodes {
                let n_us = n as usize;
                let pinned = body.constrained_axes[n_us] != 0;
                let v = s.velocities[n_us];
                self.bodies.push(SolverBody {
                    inv_mass: if pinned { 0.0 } else { 1.0 / body.mass[n_us] },
                    group: group_base + k as u32,
                    reach: dt * (v.norm() + dt * g) + SLOP,
                    ..at_rest(s.positions[n_us], v)
                });
                self.node_refs.push((k as u32, n));
            }
        }
    }

    pub(super) fn find_pairs(&mut self, model: &Model<D>) {
        self.boxes.clear();
        self.box_owner.clear();
        self.unbounded.clear();
        for (i, body) in model.rigid_bodies.iter().enumerate() {
            let Some(collider) = &body.collider else {
                continue;
            };
            if collider.is_unbounded() {
                self.unbounded.push(i as u32);
            } else {
                let b = &self.bodies[i];
                let bounds = collider.world_bounds(&b.position, &self.rotations[i]);
                self.boxes.push(bounds.inflated(b.reach));
                self.box_owner.push(i as u32);
            }
        }
        for i in self.rigid_count..self.bodies.len() {
            let b = &self.bodies[i];
            self.boxes.push(Aabb::around_ball(&b.position, b.reach));
            self.box_owner.push(i as u32);
        }
        // Soft surface faces after the bodies: owner `face_base + face`.
        let face_base = self.bodies.len() as u32;
        for f in 0..self.faces.len() {
            let face_box = self.face_box(f);
            self.boxes.push(face_box);
            self.box_owner.push(face_base + f as u32);
        }
        self.pairs.clear();
        let rigid_count = self.rigid_count as u32;
        let owner = &self.box_owner;
        let bodies = &self.bodies;
        let movable = |k: u32| bodies[k as usize].inv_mass > 0.0;
        let (node_refs, held_by, jointed) = (&self.node_refs, &self.held_by, &self.jointed_pairs);
        let joined = |i: u32, j: u32| jointed.binary_search(&(i.min(j), i.max(j))).is_ok();
        let held = |node: u32, rigid: u32| {
            let (body, n) = node_refs[(node - rigid_count) as usize];
            held_by[body as usize][n as usize] == rigid
        };
        // A face is tested against dynamic rigid bodies with a collider
        // that hold none of its nodes. Immovable bodies (the ground, a
        // static bowl) meet soft bodies through the node contacts only: their
        // large boxes overlap every face near them, and testing each face
        // against all of their samples made the demo's ball in its bowl
        // several times slower.
        let faces = &self.faces;
        let barrier_flags = &self.in_barrier;
        let in_barrier = |r: u32| barrier_flags.get(r as usize).copied().unwrap_or(false);
        // A moving body in the barrier is a degree of freedom of the
        // implicit solve: it meets everything there (or not at all).
        let solved = |r: u32| in_barrier(r) && movable(r);
        let face_excluded = |face: u32, rigid: u32| {
            if rigid >= rigid_count
                || !movable(rigid)
                || solved(rigid)
                || model.rigid_bodies[rigid as usize].collider.is_none()
            {
                return true;
            }
            faces[(face - face_base) as usize]
                .slots
                .iter()
                .any(|&slot| {
                    let (body, n) = node_refs[slot as usize];
                    held_by[body as usize][n as usize] == rigid
                })
        };
        self.sweep.overlapping_pairs(
            &self.boxes,
            |p, q| {
                let (i, j) = (owner[p as usize], owner[q as usize]);
                // A face pairs with rigid bodies only (faces and nodes of
                // soft bodies against each other would be self-contact).
                match (i >= face_base, j >= face_base) {
                    (true, true) => return false,
                    (true, false) => return !face_excluded(i, j),
                    (false, true) => return !face_excluded(j, i),
                    (false, false) => {}
                }
                // Node-node pairs would be self-contact (not yet handled);
                // pairs of immovable bodies exchange no impulse; a node held
                // to a rigid body does not collide with it, nor do two rigid
                // bodies a joint connects.
                // Nodes meet barrier obstacles in the implicit solve.
                match (i >= rigid_count, j >= rigid_count) {
                    (true, true) => false,
                    (true, false) => !held(i, j) && (movable(i) || movable(j)) && !in_barrier(j),
                    (false, true) => !held(j, i) && (movable(i) || movable(j)) && !in_barrier(i),
                    (false, false) => {
                        !joined(i, j) && (movable(i) || movable(j)) && !solved(i) && !solved(j)
                    }
                }
            },
            &mut self.pairs,
        );
        for pair in self.pairs.iter_mut() {
            *pair = (owner[pair.0 as usize], owner[pair.1 as usize]);
        }
        let rotations = &self.rotations;
        for &u in &self.unbounded {
            let Some(half_space) = &model.rigid_bodies[u as usize].collider else {
                continue;
            };
            let barrier = in_barrier(u);
            let (position_u, rotation_u) = (bodies[u as usize].position, rotations[u as usize]);
            for &o in owner.iter().filter(|&&o| o < face_base) {
                let excluded = if o >= rigid_count {
                    held(o, u)
                } else {
                    joined(o, u)
                };
                // Deformable nodes meet a static half-space in the barrier.
                if !movable(o) || excluded || (barrier && (o >= rigid_count || solved(o))) {
                    continue;
                }
                // Every sample of `o` lies within its bounding radius of its
                // centre and the half-space's distance is exact (1-Lipschitz):
                // a centre farther than that radius plus the margin has no
                // sample within the margin (most of a pile, high above the
                // ground).
                let body = &bodies[o as usize];
                let radius = Self::collider_of(model, o).map_or(0.0, |c| c.bounding_radius);
                let q = rotation_u.tr_mul(&(body.position - position_u));
                let margin = body.reach + bodies[u as usize].reach;
                if half_space.signed_distance(&q).distance - radius < margin {
                    self.pairs.push((o, u));
                }
            }
        }
    }

    pub(super) fn collider_of(model: &Model<D>, i: u32) -> Option<&Collider<D>> {
        model
            .rigid_bodies
            .get(i as usize)
            .and_then(|b| b.collider.as_ref())
    }

    /// The contacts of bodies `i` and `j`, sought within the margin of the
    /// step plus `slack`.
    pub(super) fn narrow_phase(&mut self, model: &Model<D>, i: u32, j: u32, slack: f64) {
        let node = [CollisionSample {
            point: Vector::<D>::zeros(),
            radius: 0.0,
        }];
        match (Self::collider_of(model, i), Self::collider_of(model, j)) {
            (Some(ci), Some(cj)) => {
                let material = ci.material.combine(&cj.material);
                // A half-space has no samples; a ball's single sample is
                // exact, so its pairs need no samples of the other body.
                let (i_in_j, j_in_i) = if ci.is_unbounded() {
                    (false, true)
                } else if cj.is_unbounded() || ci.exact_samples {
                    (true, false)
                } else if cj.exact_samples {
                    (false, true)
                } else {
                    (true, true)
                };
                let start = self.candidates.len();
                if i_in_j {
                    self.sample_contacts(i, &ci.samples, &ci.spans, j, cj, material, slack);
                }
                let middle = self.candidates.len();
                if j_in_i {
                    self.sample_contacts(j, &cj.samples, &cj.spans, i, ci, material, slack);
                }
                if i_in_j && j_in_i {
                    self.drop_coincident(start, middle, cj);
                }
            }
            // A surface node (no collider) against a rigid body.
            (None, Some(c)) => {
                let material = self.node_material(model, i).combine(&c.material);
                self.sample_contacts(i, &node, &SampleSpans::default(), j, c, material, slack);
            }
            (Some(c), None) => {
                let material = self.node_material(model, j).combine(&c.material);
                self.sample_contacts(j, &node, &SampleSpans::default(), i, c, material, slack);
            }
            (None, None) => {}
        }
    }

    /// Drops the contacts of `j`'s samples (candidates `middle..`) that
    /// coincide with a contact of `i`'s samples (`start..middle`): opposite
    /// normals (`1 + n_i.n_j` at most [`SPAN_TOLERANCE`] squared, an angle
    /// of 0.8 degrees), the same gap
    /// (within [`SPAN_TOLERANCE`] of the sample's radius) and, across the
    /// normal, closer than the sample's radius, the rounding below which
    /// the collider resolves no shape. They constrain the same relative
    /// velocity at the same place, so the second adds a row to every sweep
    /// and nothing to the solution: two equal boxes stacked face to face
    /// have each corner of one on a corner of the other, 8 contacts for 4
    /// points. (Samples without rounding drop only exact coincidences.)
    fn drop_coincident(&mut self, start: usize, middle: usize, collider_j: &Collider<D>) {
        let mut kept = middle;
        for k in middle..self.candidates.len() {
            let c = self.candidates[k];
            let radius = collider_j.samples[c.feature as usize].radius;
            let coincident = self.candidates[start..middle].iter().any(|o| {
                // The two points sit on the two surfaces, `gap` apart along
                // the normal: compare them across it.
                let d = o.point - c.point;
                (d - c.normal * c.normal.dot(&d)).norm_squared() <= radius * radius
                    && (o.gap - c.gap).abs() <= SPAN_TOLERANCE * radius
                    && o.normal.dot(&c.normal) <= -(1.0 - SPAN_TOLERANCE * SPAN_TOLERANCE)
            });
            if !coincident {
                self.candidates[kept] = c;
                kept += 1;
            }
        }
        self.candidates.truncate(kept);
    }

    fn node_material(&self, model: &Model<D>, index: u32) -> ContactMaterial {
        let (body, _) = self.node_refs[index as usize - self.rigid_count];
        model.deformable_contact[body as usize].unwrap_or_default()
    }

    /// Tests the samples of body `a` (object space; for a node, its
    /// position) against the signed distance field of rigid body `b`. A
    /// sample between two others that are both in contact (see
    /// [`SampleSpan`](super::collider::SampleSpan)) makes no contact when
    /// its gap is no smaller than theirs interpolated, less
    /// [`SPAN_TOLERANCE`] of its radius: against a flat face it is then
    /// implied by them, so a box resting on a face keeps only its corners,
    /// while an edge crossing a turned box, or a ridge under a face, keeps
    /// the samples in between.
    #[allow(clippy::too_many_arguments)]
    fn sample_contacts(
        &mut self,
        a: u32,
        samples: &[CollisionSample<D>],
        spans: &SampleSpans,
        b: u32,
        collider_b: &Collider<D>,
        material: ContactMaterial,
        slack: f64,
    ) {
        let (ai, bi) = (a as usize, b as usize);
        let (position_a, position_b) = (self.bodies[ai].position, self.bodies[bi].position);
        let margin = self.bodies[ai].reach + self.bodies[bi].reach + slack;
        let rotation_a = if ai < self.rigid_count {
            self.rotations[ai]
        } else {
            Matrix::<D>::identity()
        };
        let rotation_b = self.rotations[bi];
        let cull = collider_b.bounding_radius;
        // A sample's point in b's frame: R_b^T (x_a + R_a s - x_b).
        let a_in_b = rotation_b.tr_mul(&rotation_a);
        let offset = rotation_b.tr_mul(&(position_a - position_b));
        self.sample_hits.clear();
        for s in samples {
            let q = offset + a_in_b * s.point;
            let hit = if q.norm_squared() > (cull + s.radius + margin).powi(2) {
                None
            } else {
                let sd = collider_b.signed_distance(&q);
                (sd.distance - s.radius < margin).then(|| (position_a + rotation_a * s.point, sd))
            };
            self.sample_hits.push(hit);
        }
        let gap_of = |hit: &Option<(Vector<D>, SignedDistance<D>)>, radius: f64| {
            hit.map(|(_, sd)| sd.distance - radius)
        };
        for (feature, s) in samples.iter().enumerate() {
            let Some((centre, sd)) = self.sample_hits[feature] else {
                continue;
            };
            let gap = sd.distance - s.radius;
            let implied = spans.of(feature).iter().any(|span| {
                let [e0, e1] = span.ends.map(|e| e as usize);
                match (
                    gap_of(&self.sample_hits[e0], samples[e0].radius),
                    gap_of(&self.sample_hits[e1], samples[e1].radius),
                ) {
                    (Some(g0), Some(g1)) => {
                        gap >= g0 + (g1 - g0) * span.t - SPAN_TOLERANCE * s.radius
                    }
                    _ => false,
                }
            });
            if implied {
                continue;
            }
            let normal = rotation_b * sd.normal;
            self.bodies[ai].in_contact = true;
            self.bodies[bi].in_contact = true;
            self.candidates.push(Candidate {
                a,
                b,
                point: centre - normal * s.radius,
                normal,
                gap,
                material,
                feature: feature as u32,
            });
        }
    }
}
