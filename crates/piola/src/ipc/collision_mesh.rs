//! The surfaces that take part in deformable contact, as one indexed
//! surface over all bodies: its vertices are (body, node) pairs, its faces
//! the bodies' boundary facets (triangles in 3D, segments in 2D) and, in
//! 3D, its edges those of the faces, each once. The surfaces of the dynamic
//! rigid bodies in the solve follow (vertices at object-space points that
//! move with the body's affine degrees of freedom), then the static
//! obstacle surfaces (the surfaces of immovable rigid bodies), with
//! vertices at fixed positions.

use std::collections::{BTreeMap, BTreeSet};

use crate::deformable::DeformableModel;
use crate::dim::{Dim, Matrix, Spatial, Vector};

/// The surface of a rigid body: faces of D vertex indices, flat; vertices
/// in world space for a static obstacle, in object space (centre of mass
/// at the origin) for a dynamic body.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidSurface<const D: usize> {
    /// The rigid body it is the surface of.
    pub rigid_body: usize,
    pub vertices: Vec<Vector<D>>,
    pub faces: Vec<u32>,
    /// The friction coefficient of the body's contact material.
    pub friction: f64,
}

impl<const D: usize> RigidSurface<D>
where
    Dim<D>: Spatial<D>,
{
    /// The volume (area in 2D) the closed surface encloses (divergence theorem).
    pub fn enclosed_measure(&self) -> f64 {
        let v = |k: u32| self.vertices[k as usize];
        let signed: f64 = self
            .faces
            .chunks_exact(D)
            .map(|f| {
                let m = Matrix::<D>::from_fn(|i, k| v(f[k])[i]);
                Dim::<D>::determinant(&m) * Dim::<D>::SIMPLEX_FACTOR
            })
            .sum();
        signed.abs()
    }
}

/// What a face or vertex of a collision mesh belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SurfaceOwner {
    /// A deformable body (its index among the mesh's bodies).
    Body(usize),
    /// A dynamic rigid body (its index in the model).
    Rigid(usize),
    /// A static obstacle (its rigid body's index in the model).
    Obstacle(usize),
}

#[derive(Debug, Clone, PartialEq)]
pub struct CollisionMesh<const D: usize> {
    /// `(body, node)` of each body vertex, grouped by body in body order,
    /// then `(rigid, vertex)` of each dynamic rigid body's vertex from
    /// `rigid_start` on, then `(obstacle, vertex)` of each obstacle vertex
    /// from `fixed_start` on.
    pub vertices: Vec<(u32, u32)>,
    /// The first vertex of a dynamic rigid body.
    pub rigid_start: usize,
    /// The first obstacle vertex: vertices from here on never move.
    pub fixed_start: usize,
    /// Object-space points of the rigid bodies' vertices (vertex
    /// `rigid_start + j` at `rigid_points[j]`).
    pub rigid_points: Vec<Vector<D>>,
    /// Positions of the obstacle vertices (vertex `fixed_start + j` at `fixed[j]`).
    pub fixed: Vec<Vector<D>>,
    /// The model index and friction coefficient of each dynamic rigid body.
    pub rigid: Vec<(usize, f64)>,
    /// The rigid body and friction coefficient of each obstacle.
    pub obstacles: Vec<(usize, f64)>,
    /// D vertex indices per face, flat: face f is `faces[f * D..(f + 1) * D]`.
    pub faces: Vec<u32>,
    /// Two vertex indices per edge, lower first, sorted (3D; empty in 2D),
    /// without the rigid edges between coplanar faces: points and the
    /// flat region's boundary edges already keep any edge from crossing
    /// it, and the distance between the lines of a tilted edge and a flat
    /// interior edge is not its distance to the plane, so such pairs
    /// would push a resting edge sideways.
    pub edges: Vec<[u32; 2]>,
    /// Squared rest length of each edge: the edge–edge mollifier's scale.
    pub edge_rest_squared: Vec<f64>,
    /// The flat patch of each rigid (dynamic or obstacle) face
    /// (`NO_PATCH` for the deformable bodies' faces): the connected sets of
    /// coplanar faces of one surface and orientation, joined across shared
    /// edges (3D) or vertices (2D).
    pub face_patch: Vec<u32>,
    /// The body, rigid body or obstacle (by its index in `vertices`) of each face.
    pub face_body: Vec<u32>,
    /// The element each face is a facet of (for rigid faces, the face's
    /// index in its surface), for naming it in errors.
    pub face_element: Vec<u32>,
}

impl<const D: usize> CollisionMesh<D>
where
    Dim<D>: Spatial<D>,
{
    /// The boundary surfaces of `bodies` (`(body index, model)` pairs), the
    /// dynamic rigid bodies' `rigid` (object space) and the static
    /// `obstacles` (world space).
    pub fn new<'a>(
        bodies: impl IntoIterator<Item = (usize, &'a DeformableModel<D>)>,
        rigid: &[RigidSurface<D>],
        obstacles: &[RigidSurface<D>],
    ) -> Self {
        let mut mesh = Self {
            vertices: Vec::new(),
            rigid_start: 0,
            fixed_start: 0,
            rigid_points: Vec::new(),
            fixed: Vec::new(),
            rigid: Vec::new(),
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
        mesh.rigid_start = mesh.vertices.len();
        for (k, r) in rigid.iter().enumerate() {
            mesh.push_surface(k, r, &mut rest);
            mesh.rigid_points.extend_from_slice(&r.vertices);
            mesh.rigid.push((r.rigid_body, r.friction));
        }
        mesh.fixed_start = mesh.vertices.len();
        for (k, o) in obstacles.iter().enumerate() {
            mesh.push_surface(k, o, &mut rest);
            mesh.fixed.extend_from_slice(&o.vertices);
            mesh.obstacles.push((o.rigid_body, o.friction));
        }
        let (face_patch, flat) = flat_patches::<D>(&mesh.faces, mesh.rigid_start, &rest);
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

    /// Appends the vertices and faces of rigid surface `k` of its kind.
    fn push_surface(&mut self, k: usize, surface: &RigidSurface<D>, rest: &mut Vec<Vector<D>>) {
        let base = self.vertices.len() as u32;
        self.vertices
            .extend((0..surface.vertices.len() as u32).map(|j| (k as u32, j)));
        rest.extend_from_slice(&surface.vertices);
        self.faces.extend(surface.faces.iter().map(|&v| base + v));
        self.face_body
            .extend(std::iter::repeat_n(k as u32, surface.faces.len() / D));
        self.face_element
            .extend(0..(surface.faces.len() / D) as u32);
    }

    /// Positions of the vertices gathered from per-body node positions, the
    /// rigid bodies' poses `(x, R)` (indexed like the model's rigid bodies)
    /// and the obstacles' fixed positions.
    pub fn gather(
        &self,
        positions: &[&[Vector<D>]],
        poses: &[(Vector<D>, Matrix<D>)],
        out: &mut [Vector<D>],
    ) {
        let (moving, fixed) = out.split_at_mut(self.fixed_start);
        for (v, (o, &(b, n))) in moving.iter_mut().zip(&self.vertices).enumerate() {
            *o = if v < self.rigid_start {
                positions[b as usize][n as usize]
            } else {
                let (x, r) = &poses[self.rigid[b as usize].0];
                x + r * self.rigid_points[v - self.rigid_start]
            };
        }
        fixed.copy_from_slice(&self.fixed);
    }

    /// What vertex `v` belongs to.
    pub fn vertex_owner(&self, v: u32) -> SurfaceOwner {
        let k = self.vertices[v as usize].0 as usize;
        if (v as usize) < self.rigid_start {
            SurfaceOwner::Body(k)
        } else if !self.is_fixed(v) {
            SurfaceOwner::Rigid(self.rigid[k].0)
        } else {
            SurfaceOwner::Obstacle(self.obstacles[k].0)
        }
    }

    /// What face `f` belongs to.
    pub fn face_owner(&self, f: usize) -> SurfaceOwner {
        self.vertex_owner(self.faces[f * D])
    }

    /// Whether `v` and `w` are vertices of one rigid surface (dynamic or
    /// obstacle), which never meet each other.
    pub fn same_rigid(&self, v: u32, w: u32) -> bool {
        let rigid = |u: u32| u as usize >= self.rigid_start;
        rigid(v) && rigid(w) && {
            let (a, b) = (self.vertex_owner(v), self.vertex_owner(w));
            a == b
                || matches!(
                    (a, b),
                    (SurfaceOwner::Obstacle(_), SurfaceOwner::Obstacle(_))
                )
        }
    }

    /// Whether vertex `v` belongs to an obstacle (it never moves).
    pub fn is_fixed(&self, v: u32) -> bool {
        v as usize >= self.fixed_start
    }

    /// The friction coefficient of the material at vertex `v`, given each
    /// body's (`body_friction`, indexed like the mesh's bodies).
    pub fn friction_at(&self, v: u32, body_friction: &[f64]) -> f64 {
        let (b, _) = self.vertices[v as usize];
        if self.is_fixed(v) {
            self.obstacles[b as usize].1
        } else if v as usize >= self.rigid_start {
            self.rigid[b as usize].1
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

/// The flat patch of each face (`NO_PATCH` below `rigid_start`) and the
/// facets (edges in 3D, lower vertex first; vertices `[v, v]` in 2D) shared
/// by two faces of one patch.
fn flat_patches<const D: usize>(
    faces: &[u32],
    rigid_start: usize,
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
        if (face[0] as usize) < rigid_start {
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
            if (faces[f * D] as usize) < rigid_start {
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
        let obstacle = RigidSurface {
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
            &[],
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
