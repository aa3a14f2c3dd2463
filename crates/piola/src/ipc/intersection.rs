//! The independent check of deformable contact: whether any two faces of
//! the collision mesh intersect (away from the corners they share), with
//! the same face–face test and BVH that validate surface meshes
//! (`geometry/face.rs`, `geometry/surface_mesh.rs`), not with the distances
//! or CCD the contact solve relies on.

use super::collision_mesh::CollisionMesh;
use crate::dim::Spatial;
use crate::dim::{Dim, Vector};
use crate::geometry::surface_mesh::intersecting_faces;
use crate::geometry::{Aabb, Bvh};

/// Pairs of faces `(a, b)`, `a < b`, that intersect at positions `x`, at
/// most `limit` of them, in order of `a` then `b`.
pub fn face_intersections<const D: usize>(
    mesh: &CollisionMesh<D>,
    x: &[Vector<D>],
    limit: usize,
) -> Vec<(usize, usize)>
where
    Dim<D>: Spatial<D>,
{
    let corners =
        |f: usize| -> Vec<Vector<D>> { mesh.face(f).iter().map(|&v| x[v as usize]).collect() };
    let boxes: Vec<Aabb<D>> = (0..mesh.face_count())
        .map(|f| Aabb::around(mesh.face(f).iter().map(|&v| &x[v as usize])))
        .collect();
    let bvh = Bvh::new(&boxes);
    let mut found = intersecting_faces(&mesh.faces, &boxes, &bvh, &corners, usize::MAX);
    // A rigid surface does not meet itself, and obstacles may touch each other.
    found.retain(|&(a, b)| !mesh.same_rigid(mesh.face(a)[0], mesh.face(b)[0]));
    found.truncate(limit);
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::distance::tests::Rng;

    #[test]
    fn bvh_check_equals_brute_force_on_random_triangle_soups() {
        // Random small triangles in a unit box (some sharing vertices):
        // every intersecting pair the BVH finds, and only those, is found by
        // testing all pairs with the same face test.
        let mut rng = Rng(77);
        for round in 0..5 {
            let n = 60 + 20 * round;
            let mut x: Vec<Vector<3>> = Vec::new();
            let mut faces = Vec::new();
            for f in 0..n {
                let c = rng.point::<3>();
                let base = x.len() as u32;
                for _ in 0..3 {
                    x.push(c + rng.point::<3>() * 0.3);
                }
                // Every fifth face reuses a corner of the one before it.
                let first = if f % 5 == 4 { base - 1 } else { base };
                faces.extend([first, base + 1, base + 2]);
            }
            let mesh = CollisionMesh::<3> {
                vertices: (0..x.len() as u32).map(|v| (0, v)).collect(),
                rigid_start: x.len(),
                fixed_start: x.len(),
                rigid_points: Vec::new(),
                fixed: Vec::new(),
                rigid: Vec::new(),
                obstacles: Vec::new(),
                faces: faces.clone(),
                edges: Vec::new(),
                edge_rest_squared: Vec::new(),
                face_patch: vec![crate::ipc::NO_PATCH; n],
                face_body: vec![0; n],
                face_element: (0..n as u32).collect(),
            };
            let found = face_intersections(&mesh, &x, usize::MAX);
            let mut brute = Vec::new();
            for a in 0..n {
                for b in a + 1..n {
                    let (fa, fb) = (&faces[a * 3..a * 3 + 3], &faces[b * 3..b * 3 + 3]);
                    let shared: Vec<(usize, usize)> = (0..3)
                        .filter_map(|ka| fb.iter().position(|&v| v == fa[ka]).map(|kb| (ka, kb)))
                        .collect();
                    let corners = |f: &[u32]| f.iter().map(|&v| x[v as usize]).collect::<Vec<_>>();
                    if Dim::<3>::faces_intersect(&corners(fa), &corners(fb), &shared) {
                        brute.push((a, b));
                    }
                }
            }
            assert!(
                !brute.is_empty(),
                "round {round}: the soup should self-intersect"
            );
            assert_eq!(found, brute, "round {round}");
        }
    }
}
