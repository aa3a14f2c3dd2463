//! Broad phase: the primitive pairs of a collision mesh whose boxes overlap,
//! found with a BVH over the faces (and, in 3D, one over the edges). Boxes
//! span a primitive's positions at the start and, for CCD, the end of a
//! motion, grown by a margin (the barrier's reach `dhat`). Queries run in
//! parallel, one per vertex or edge, and their results are concatenated in
//! query order, so the list is the same for any thread count.

use rayon::prelude::*;

use super::barrier::mollifier_threshold;
use super::collision_mesh::CollisionMesh;
use super::distance::PairKind;
use crate::dim::{Dim, Spatial, Vector};
use crate::geometry::{Aabb, Bvh};

/// A pair of primitives that may interact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    pub kind: PairKind,
    /// Collision-mesh vertices `[p, f0, f1, f2]` or `[a0, a1, b0, b1]`; in
    /// 2D the fourth repeats the third.
    pub vertices: [u32; 4],
    /// The edge–edge mollifier threshold `eps_x` (zero for point–face).
    pub mollifier: f64,
}

impl Candidate {
    /// The pair's four points among the collision-mesh positions `x`.
    pub fn points<const D: usize>(&self, x: &[Vector<D>]) -> [Vector<D>; 4] {
        self.vertices.map(|v| x[v as usize])
    }
}

/// Box around the points `ids` at `x0` and at `x1` (when given), grown by `margin`.
fn swept_box<const D: usize>(
    ids: &[u32],
    x0: &[Vector<D>],
    x1: Option<&[Vector<D>]>,
    margin: f64,
) -> Aabb<D> {
    let mut b = Aabb::around(ids.iter().map(|&i| &x0[i as usize]));
    if let Some(x1) = x1 {
        b = b.union(&Aabb::around(ids.iter().map(|&i| &x1[i as usize])));
    }
    b.inflated(margin)
}

/// Every point–face pair (the point not a corner of the face) and, in 3D,
/// every edge–edge pair without a shared vertex, whose swept boxes grown by
/// `margin` overlap, except pairs of two obstacles' primitives. Sorted by kind, then first primitive, then second.
pub fn find_candidates<const D: usize>(
    mesh: &CollisionMesh<D>,
    x0: &[Vector<D>],
    x1: Option<&[Vector<D>]>,
    margin: f64,
) -> Vec<Candidate>
where
    Dim<D>: Spatial<D>,
{
    let face_boxes: Vec<Aabb<D>> = (0..mesh.face_count())
        .map(|f| swept_box(mesh.face(f), x0, x1, margin))
        .collect();
    let faces = Bvh::new(&face_boxes);
    let mut out: Vec<Candidate> = (0..mesh.vertices.len() as u32)
        .into_par_iter()
        .map(|v| {
            let query = swept_box(&[v], x0, x1, 0.0);
            let mut hits = Vec::new();
            let fixed = mesh.is_fixed(v);
            faces.for_each_overlap(&query, |f| {
                let own_face = mesh.face(f).contains(&v);
                let both_fixed = fixed && mesh.is_obstacle_face(f);
                if !own_face && !both_fixed {
                    hits.push(f);
                }
            });
            hits.sort_unstable();
            hits.into_iter()
                .map(|f| {
                    let c = mesh.face(f);
                    Candidate {
                        kind: PairKind::PointFace,
                        vertices: [v, c[0], c[1], c[D - 1]],
                        mollifier: 0.0,
                    }
                })
                .collect::<Vec<_>>()
        })
        .flatten()
        .collect();
    if D == 3 {
        let edge_boxes: Vec<Aabb<D>> = mesh
            .edges
            .iter()
            .map(|e| swept_box(e, x0, x1, margin))
            .collect();
        let edges = Bvh::new(&edge_boxes);
        let pairs: Vec<Candidate> = (0..mesh.edges.len())
            .into_par_iter()
            .map(|a| {
                let ea = mesh.edges[a];
                let mut hits = Vec::new();
                // Each box was grown by the margin: a query grown by none
                // against them finds pairs within `margin` once.
                let query = swept_box(&ea, x0, x1, 0.0);
                edges.for_each_overlap(&query, |b| {
                    let eb = mesh.edges[b];
                    let both_fixed = mesh.is_fixed(ea[0]) && mesh.is_fixed(eb[0]);
                    if b > a && !eb.contains(&ea[0]) && !eb.contains(&ea[1]) && !both_fixed {
                        hits.push(b);
                    }
                });
                hits.sort_unstable();
                hits.into_iter()
                    .map(|b| {
                        let eb = mesh.edges[b];
                        Candidate {
                            kind: PairKind::EdgeEdge,
                            vertices: [ea[0], ea[1], eb[0], eb[1]],
                            mollifier: mollifier_threshold(
                                mesh.edge_rest_squared[a],
                                mesh.edge_rest_squared[b],
                            ),
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .flatten()
            .collect();
        out.extend(pairs);
    }
    out
}
