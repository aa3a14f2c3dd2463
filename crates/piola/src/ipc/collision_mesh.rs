//! The surfaces that take part in deformable contact, as one indexed
//! surface over all bodies: its vertices are (body, node) pairs, its faces
//! the bodies' boundary facets (triangles in 3D, segments in 2D) and, in
//! 3D, its edges those of the faces, each once. Static obstacle surfaces
//! (the surfaces of immovable rigid bodies) follow, with vertices at fixed
//! positions.

use std::collections::{BTreeMap, BTreeSet};

use crate::deformable::DeformableModel;
use crate::dim::{Dim, Spatial, Vector};

/// A static surface in world space that the bodies' surfaces are kept
/// apart from: faces of D vertex indices, flat.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleSurface<const D: usize> {
    /// The immovable rigid body it is the surface of.
    pub rigid_body: usize,
    pub vertices: Vec<Vector<D>>,
    pub faces: Vec<u32>,
    /// The friction coefficient of the body's contact material.
    pub friction: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct CollisionMesh<const D: usize> {
    /// `(body, node)` of each body vertex, grouped by body in body order,
    /// then `(obstacle, vertex)` of each obstacle vertex from `fixed_start` on.
    pub vertices: Vec<(u32, u32)>,
    /// The first obstacle vertex: vertices from here on never move.
    pub fixed_start: usize,
    /// Positions of the obstacle vertices (vertex `fixed_start + j` at `fixed[j]`).
    pub fixed: Vec<Vector<D>>,
    /// The rigid body and friction coefficient of each obstacle.
    pub obstacles: Vec<(usize, f64)>,
    /// D vertex indices per face, flat: face f is `faces[f * D..(f + 1) * D]`.
    pub faces: Vec<u32>,
    /// Two vertex indices per edge, lower first, sorted (3D; empty in 2D),
    /// without the obstacle edges between coplanar faces: points and the
    /// flat region's boundary edges already keep any edge from crossing
    /// it, and the distance between the lines of a tilted edge and a flat
    /// interior edge is not its distance to the plane, so such pairs
    /// would push a resting edge sideways.
    pub edges: Vec<[u32; 2]>,
    /// Squared rest length of each edge: the edge–edge mollifier's scale.
    pub edge_rest_squared: Vec<f64>,
    /// The flat patch of each obstacle face (`NO_PATCH` for the bodies'
    /// faces): the connected sets of coplanar obstacle faces of one
    /// orientation, joined across shared edges (3D) or vertices (2D).
    pub face_patch: Vec<u32>,
    /// The body (or, for obstacle faces, the obstacle) of each face.
    pub face_body: Vec<u32>,
    /// The element each face is a facet of (for obstacle faces, the face's
    /// index in its surface), for naming it in errors.
    pub face_element: Vec<u32>,
}

impl<const D: usize> CollisionMesh<D>
where
    Dim<D>: Spatial<D>,
{
    /// The boundary surfaces of `bodies` (`(body index, model)` pairs) and
    /// the static `obstacles`.
    pub fn new<'a>(
        bodies: impl IntoIterator<Item = (usize, &'a DeformableModel<D>)>,
        obstacles: &[ObstacleSurface<D>],
    ) -> Self {
        let mut mesh = Self {
            vertices: Vec::new(),
            fixed_start: 0,
            fixed: Vec::new(),
            obstacles: Vec::new(),
            faces: Vec::new(),
            edges: Vec::new(),
            edge_rest_squared: Vec::new(),
            face_patch: Vec::new(),
            face_body: Vec::new(),
            face_element: Vec::new(),
        };
        let mut rest = Vec::new();
        for (b, body) in bodies {
            let facets = body.mesh.boundary_facets();
            let mut index = vec![u32::MAX; body.node_count()];
            for f in &facets {
                for &n in &f.nodes {
                    if index[n as usize] == u32::MAX {
                        index[n as usize] = 0;
                    }
                }
            }
            for (n, slot) in index.iter_mut().enumerate() {
                if *slot == 0 {
                    *slot = mesh.vertices.len() as u32;
                    mesh.vertices.push((b as u32, n as u32));
                    rest.push(body.mesh.positions[n]);
                }
            }
            for f in &facets {
                mesh.faces
                    .extend(f.nodes.iter().map(|&n| index[n as usize]));
                mesh.face_body.push(b as u32);
                mesh.face_element.push(f.element);
            }
        }
        mesh.fixed_start = mesh.vertices.len();
        for (k, o) in obstacles.iter().enumerate() {
            let base = mesh.vertices.len() as u32;
            mesh.vertices
                .extend((0..o.vertices.len() as u32).map(|j| (k as u32, j)));
            mesh.fixed.extend_from_slice(&o.vertices);
            rest.extend_from_slice(&o.vertices);
            mesh.faces.extend(o.faces.iter().map(|&v| base + v));
            mesh.face_body
                .extend(std::iter::repeat_n(k as u32, o.faces.len() / D));
            mesh.face_element.extend(0..(o.faces.len() / D) as u32);
            mesh.obstacles.push((o.rigid_body, o.friction));
        }
        let (face_patch, flat) = flat_patches::<D>(&mesh.faces, mesh.fixed_start, &rest);
        mesh.face_patch = face_patch;
        if D == 3 {
            let edges: BTreeSet<[u32; 2]> = mesh
                .faces
                .chunks_exact(3)
                .flat_map(|f| {
                    (0..3).map(move |k| {
                        let (a, b) = (f[k], f[(k + 1) % 3]);
                        [a.min(b), a.max(b)]
                    })
                })
                .collect();
            mesh.edges = edges.difference(&flat).copied().collect();
            mesh.edge_rest_squared = mesh
                .edges
                .iter()
                .map(|e| (rest[e[1] as usize] - rest[e[0] as usize]).norm_squared())
                .collect();
        }
        mesh
    }

    /// Positions of the vertices gathered from per-body node positions
    /// (the obstacles' from their fixed positions).
    pub fn gather(&self, positions: &[&[Vector<D>]], out: &mut [Vector<D>]) {
        let (moving, fixed) = out.split_at_mut(self.fixed_start);
        for (o, &(b, n)) in moving.iter_mut().zip(&self.vertices) {
            *o = positions[b as usize][n as usize];
        }
        fixed.copy_from_slice(&self.fixed);
    }

    /// Whether vertex `v` belongs to an obstacle (it never moves).
    pub fn is_fixed(&self, v: u32) -> bool {
        v as usize >= self.fixed_start
    }

    /// Whether face `f` belongs to an obstacle.
    pub fn is_obstacle_face(&self, f: usize) -> bool {
        self.is_fixed(self.faces[f * D])
    }

    /// The friction coefficient of the material at vertex `v`, given each
    /// body's (`body_friction`, indexed like the mesh's bodies).
    pub fn friction_at(&self, v: u32, body_friction: &[f64]) -> f64 {
        let (b, _) = self.vertices[v as usize];
        if self.is_fixed(v) {
            self.obstacles[b as usize].1
        } else {
            body_friction[b as usize]
        }
    }

    pub fn face_count(&self) -> usize {
        self.faces.len() / D
    }

    /// The D vertices of face `f`.
    pub fn face(&self, f: usize) -> &[u32] {
        &self.faces[f * D..(f + 1) * D]
    }
}

/// No flat patch: the face belongs to a body.
pub const NO_PATCH: u32 = u32::MAX;

/// The flat patch of each face (`NO_PATCH` below `fixed_start`) and the
/// facets (edges in 3D, lower vertex first; vertices `[v, v]` in 2D) shared
/// by two faces of one patch.
fn flat_patches<const D: usize>(
    faces: &[u32],
    fixed_start: usize,
    rest: &[Vector<D>],
) -> (Vec<u32>, BTreeSet<[u32; 2]>)
where
    Dim<D>: Spatial<D>,
{
    let point = |v: u32| {
        let p = &rest[v as usize];
        nalgebra::Vector3::new(p[0], p[1], if D == 3 { p[2] } else { 0.0 })
    };
    let count = faces.len() / D;
    let mut sides: BTreeMap<[u32; 2], Vec<usize>> = BTreeMap::new();
    let mut normals = vec![nalgebra::Vector3::zeros(); count];
    for (f, face) in faces.chunks_exact(D).enumerate() {
        if (face[0] as usize) < fixed_start {
            continue;
        }
        let u = point(face[1]) - point(face[0]);
        normals[f] = if D == 3 {
            u.cross(&(point(face[2]) - point(face[0])))
        } else {
            nalgebra::Vector3::new(-u.y, u.x, 0.0)
        };
        for k in 0..D {
            let (a, b) = if D == 3 {
                (face[k], face[(k + 1) % 3])
            } else {
                (face[k], face[k])
            };
            sides.entry([a.min(b), a.max(b)]).or_default().push(f);
        }
    }
    // Union-find over the faces, joined across flat shared facets.
    let mut parent: Vec<usize> = (0..count).collect();
    fn root(parent: &mut [usize], mut f: usize) -> usize {
        while parent[f] != f {
            parent[f] = parent[parent[f]];
            f = parent[f];
        }
        f
    }
    let mut flat = BTreeSet::new();
    for (side, f) in &sides {
        let (n0, n1) = (normals[f[0]], normals[*f.last().unwrap()]);
        // Parallel to rounding: |n0 x n1| = |n0| |n1| sin(angle).
        if f.len() == 2
            && n0.dot(&n1) > 0.0
            && n0.cross(&n1).norm() <= 1e-12 * n0.norm() * n1.norm()
        {
            flat.insert(*side);
            let (a, b) = (root(&mut parent, f[0]), root(&mut parent, f[1]));
            parent[a.max(b)] = a.min(b);
        }
    }
    let patch = (0..count)
        .map(|f| {
            if (faces[f * D] as usize) < fixed_start {
                NO_PATCH
            } else {
                root(&mut parent, f) as u32
            }
        })
        .collect();
    (patch, flat)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A unit square in the plane y = 0 split along its diagonal 0-2, and a
    /// vertical triangle on its edge 1-2, as one obstacle.
    pub(crate) fn square_and_wall() -> CollisionMesh<3> {
        let v = |x: f64, y: f64, z: f64| Vector::<3>::new(x, y, z);
        let obstacle = ObstacleSurface {
            rigid_body: 0,
            vertices: vec![
                v(0.0, 0.0, 0.0),
                v(1.0, 0.0, 0.0),
                v(1.0, 0.0, 1.0),
                v(0.0, 0.0, 1.0),
                v(1.0, 1.0, 0.5),
            ],
            faces: vec![0, 2, 1, 0, 3, 2, 1, 2, 4],
            friction: 0.0,
        };
        CollisionMesh::new(
            std::iter::empty::<(usize, &DeformableModel<3>)>(),
            &[obstacle],
        )
    }

    #[test]
    fn coplanar_obstacle_faces_form_one_patch_without_their_shared_edge() {
        let mesh = square_and_wall();
        assert_eq!(
            mesh.edges,
            vec![[0, 1], [0, 3], [1, 2], [1, 4], [2, 3], [2, 4]],
            "all but the flat diagonal"
        );
        assert_eq!(mesh.face_patch[0], mesh.face_patch[1]);
        assert_ne!(mesh.face_patch[0], mesh.face_patch[2]);
    }
}
