//! The surfaces that take part in deformable contact, as one indexed
//! surface over all bodies: its vertices are (body, node) pairs, its faces
//! the bodies' boundary facets (triangles in 3D, segments in 2D) and, in
//! 3D, its edges those of the faces, each once.

use std::collections::BTreeSet;

use crate::deformable::DeformableModel;
use crate::dim::{Dim, Spatial, Vector};

#[derive(Debug, Clone, PartialEq)]
pub struct CollisionMesh<const D: usize> {
    /// `(body, node)` of each vertex, grouped by body in body order.
    pub vertices: Vec<(u32, u32)>,
    /// D vertex indices per face, flat: face f is `faces[f * D..(f + 1) * D]`.
    pub faces: Vec<u32>,
    /// Two vertex indices per edge, lower first, sorted (3D; empty in 2D).
    pub edges: Vec<[u32; 2]>,
    /// Squared rest length of each edge: the edge–edge mollifier's scale.
    pub edge_rest_squared: Vec<f64>,
    /// The body of each face.
    pub face_body: Vec<u32>,
    /// The element each face is a facet of, for naming it in errors.
    pub face_element: Vec<u32>,
}

impl<const D: usize> CollisionMesh<D>
where
    Dim<D>: Spatial<D>,
{
    /// The boundary surfaces of `bodies` (`(body index, model)` pairs).
    pub fn new<'a>(bodies: impl IntoIterator<Item = (usize, &'a DeformableModel<D>)>) -> Self {
        let mut mesh = Self {
            vertices: Vec::new(),
            faces: Vec::new(),
            edges: Vec::new(),
            edge_rest_squared: Vec::new(),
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
            mesh.edges = edges.into_iter().collect();
            mesh.edge_rest_squared = mesh
                .edges
                .iter()
                .map(|e| (rest[e[1] as usize] - rest[e[0] as usize]).norm_squared())
                .collect();
        }
        mesh
    }

    /// Positions of the vertices gathered from per-body node positions.
    pub fn gather(&self, positions: &[&[Vector<D>]], out: &mut [Vector<D>]) {
        for (o, &(b, n)) in out.iter_mut().zip(&self.vertices) {
            *o = positions[b as usize][n as usize];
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
