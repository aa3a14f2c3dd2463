//! Rigid samples against the deformed surface faces of a soft body: a
//! rigid corner smaller than the soft mesh's spacing pokes a face between
//! its nodes, where no node is inside the rigid body and node contacts alone
//! let it through.
//!
//! Each boundary facet of a colliding deformable body is a broad-phase item
//! (its box over the current node positions, grown by the nodes' reach).
//! For a (rigid body, face) pair, every sample of the rigid body whose
//! nearest point on the face lies in the face's interior, in front of it
//! within the margin or behind it by less than the face's size, makes one
//! contact per face node: rigid body `a` at the sample, node `b`, the face's
//! outward normal, the sample's gap to the face (unless the face's corners
//! all touch the rigid body and the sample is no deeper than they are).
//! Solved like every contact,
//! the face nodes are kept from moving into the sample along the normal, so
//! the point of the face under the sample is too. The impulses on the nodes
//! are not in proportion to the sample's barycentric weights, so the pair's
//! torques about the sample do not cancel exactly: a small internal torque,
//! the price of reusing the two-body contact rows.

use crate::deformable::facet_area_normal_at;
use crate::dim::{Dim, Spatial, Vector};
use crate::geometry::{Aabb, Feature};
use crate::world::Model;

use super::detection::{Candidate, SPAN_TOLERANCE};
use super::solver::ContactSolver;

/// A boundary facet of a colliding deformable body, oriented outward.
#[derive(Debug, Clone, Copy)]
pub(super) struct SoftFace<const D: usize> {
    /// Index among the node solver bodies (the solver body is
    /// `rigid_count + slot`) of each corner.
    pub slots: [u32; D],
}

/// The faces of every colliding deformable body, given the sorted surface
/// nodes of each body (the order of the node solver bodies).
pub(super) fn soft_faces<const D: usize>(
    model: &Model<D>,
    surface_nodes: &[Vec<u32>],
) -> Vec<SoftFace<D>>
where
    Dim<D>: Spatial<D>,
{
    let mut faces = Vec::new();
    let mut offset = 0u32;
    for (body, nodes) in model.deformables.iter().zip(surface_nodes) {
        if !nodes.is_empty() {
            for facet in body.mesh.boundary_facets() {
                let slot =
                    |n: u32| offset + nodes.binary_search(&n).expect("a surface node") as u32;
                faces.push(SoftFace {
                    slots: std::array::from_fn(|d| slot(facet.nodes[d])),
                });
            }
        }
        offset += nodes.len() as u32;
    }
    faces
}

impl<const D: usize> ContactSolver<D>
where
    Dim<D>: Spatial<D>,
{
    /// Solver-body index of corner `d` of face `f`.
    fn face_node(&self, f: usize, d: usize) -> usize {
        self.rigid_count + self.faces[f].slots[d] as usize
    }

    /// The box of face `f` at the start-of-step node positions, grown by
    /// the largest reach of its nodes.
    pub(super) fn face_box(&self, f: usize) -> Aabb<D> {
        let nodes = (0..D).map(|d| &self.bodies[self.face_node(f, d)]);
        let reach = nodes.clone().map(|b| b.reach).fold(0.0, f64::max);
        Aabb::around(nodes.map(|b| &b.position)).inflated(reach)
    }

    /// The contacts of the samples of rigid body `rigid` with face `f` (see
    /// the module documentation).
    pub(super) fn face_contacts(&mut self, model: &Model<D>, rigid: u32, f: usize) {
        let Some(collider) = model.rigid_bodies[rigid as usize].collider.as_ref() else {
            return;
        };
        let corners: [Vector<D>; D] =
            std::array::from_fn(|d| self.bodies[self.face_node(f, d)].position);
        let local: [u32; 3] = [0, 1, 2];
        let area_normal = facet_area_normal_at::<D>(&corners, &local[..D]);
        let measure = area_normal.norm();
        let size = (0..D)
            .map(|d| (corners[(d + 1) % D] - corners[d]).norm())
            .fold(0.0, f64::max);
        if !measure.is_finite() || measure <= 1e-12 * size.powi(D as i32 - 1) {
            // A collapsed face has no normal; its neighbours and nodes answer.
            return;
        }
        let normal = area_normal / measure;
        let face_box = self.face_box(f);
        let rigid_body = &self.bodies[rigid as usize];
        let (position, rotation) = (rigid_body.position, self.rotations[rigid as usize]);
        let reach = rigid_body.reach;
        let node_reach = (0..D)
            .map(|d| self.bodies[self.face_node(f, d)].reach)
            .fold(0.0, f64::max);
        let margin = reach + node_reach;
        let slot0 = self.faces[f].slots[0] as usize;
        let (body, _) = self.node_refs[slot0];
        let material = model.deformable_contact[body as usize]
            .unwrap_or_default()
            .combine(&collider.material);
        // When every corner of the face touches the rigid body already (its
        // node contacts), a sample no deeper than the deepest corner adds
        // nothing: a flat rigid face over a flat soft one keeps only the
        // node contacts, as a box on a face keeps only its corners. A corner
        // of the rigid body poking into the face is deeper and stays.
        let mut deepest_corner = f64::INFINITY;
        for corner in &corners {
            let q = rotation.tr_mul(&(corner - position));
            let distance = collider.signed_distance(&q).distance;
            if distance >= margin {
                // Not all corners touch: no sample is implied.
                deepest_corner = f64::INFINITY;
                break;
            }
            deepest_corner = deepest_corner.min(distance);
        }
        for (feature, s) in collider.samples.iter().enumerate() {
            let centre = position + rotation * s.point;
            if face_box.distance_squared(&centre) > (s.radius + reach).powi(2) {
                continue;
            }
            let (nearest, on) = Dim::<D>::nearest_on_face(&centre, &corners);
            if on != Feature::Face {
                continue;
            }
            let gap = normal.dot(&(centre - nearest)) - s.radius;
            if gap >= margin || gap < -size || gap >= deepest_corner - SPAN_TOLERANCE * s.radius {
                continue;
            }
            self.bodies[rigid as usize].in_contact = true;
            for d in 0..D {
                let node = self.face_node(f, d);
                self.bodies[node].in_contact = true;
                self.candidates.push(Candidate {
                    a: rigid,
                    b: node as u32,
                    point: centre - normal * s.radius,
                    normal,
                    gap,
                    material,
                    feature: feature as u32,
                });
            }
        }
    }
}
