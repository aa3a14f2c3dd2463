//! Closed surface meshes — triangles in 3D, segments of closed polygons in
//! 2D — checked to bound a solid, with an exact signed distance query.
//!
//! The nearest face comes from a bounding volume hierarchy; the sign from
//! the angle-weighted pseudo-normal of the nearest feature (Bærentzen &
//! Aanæs 2005): for a closed, manifold, consistently oriented surface,
//! `(x - p) . n_feature` has the sign of the signed distance at x, where p
//! is the nearest surface point and n the pseudo-normal of the face, edge
//! or vertex p lies on.

use std::collections::HashMap;

use super::bvh::{Aabb, Bvh};
use super::face::{Feature, SurfaceSpatial};
use super::sdf::SignedDistance;
use crate::dim::{Dim, Spatial, Vector};
use crate::error::{PiolaError, Result};

/// A validated closed surface: closed, manifold, consistently and outward
/// oriented, without degenerate faces and without self-intersections.
#[derive(Debug, Clone)]
pub struct SurfaceMesh<const D: usize> {
    vertices: Vec<Vector<D>>,
    /// D corner indices per face, counter-clockwise seen from outside.
    faces: Vec<u32>,
    face_normals: Vec<Vector<D>>,
    /// 3D only: per face and local edge k, the sum of the unit normals of
    /// the two faces that share the edge.
    edge_normals: Vec<Vector<D>>,
    vertex_normals: Vec<Vector<D>>,
    bvh: Bvh<D>,
    bounds: Aabb<D>,
}

// Normals, bounds and the BVH are functions of the vertices and faces.
impl<const D: usize> PartialEq for SurfaceMesh<D> {
    fn eq(&self, other: &Self) -> bool {
        self.vertices == other.vertices && self.faces == other.faces
    }
}

/// The nearest surface point to a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearestPoint<const D: usize> {
    pub face: usize,
    pub point: Vector<D>,
    pub feature: Feature,
}

/// Faces of area (length in 2D) below this fraction of the bounding-box
/// diagonal to the power D - 1 are degenerate: their normal is rounding.
const DEGENERATE_MEASURE: f64 = 1e-12;

impl<const D: usize> SurfaceMesh<D> {
    pub fn vertices(&self) -> &[Vector<D>] {
        &self.vertices
    }

    /// Flat corner indices, D per face.
    pub fn faces(&self) -> &[u32] {
        &self.faces
    }
}

impl<const D: usize> SurfaceMesh<D>
where
    Dim<D>: SurfaceSpatial<D>,
{
    /// Validates and builds a surface; errors name faces `face {i}`.
    pub fn new(vertices: Vec<Vector<D>>, faces: Vec<u32>) -> Result<Self> {
        Self::with_face_names(vertices, faces, &|f| format!("face {f}"))
    }

    /// As [`SurfaceMesh::new`], with `face_name(i)` naming face i in error
    /// messages (a file reader adds the line the face was read from).
    pub fn with_face_names(
        vertices: Vec<Vector<D>>,
        faces: Vec<u32>,
        face_name: &dyn Fn(usize) -> String,
    ) -> Result<Self> {
        let invalid = |m: String| Err(PiolaError::InvalidInput(m));
        if vertices.is_empty() || faces.is_empty() {
            return invalid(format!(
                "surface is empty ({} vertices, {} faces)",
                vertices.len(),
                faces.len() / D
            ));
        }
        if !faces.len().is_multiple_of(D) {
            return invalid(format!(
                "face list has {} indices, not a multiple of {D}",
                faces.len()
            ));
        }
        if let Some((i, p)) = vertices
            .iter()
            .enumerate()
            .find(|(_, p)| !p.iter().all(|c| c.is_finite()))
        {
            return invalid(format!(
                "vertex {i}: coordinates {:?} are not finite",
                p.as_slice()
            ));
        }
        for (f, face) in faces.chunks_exact(D).enumerate() {
            for (a, &n) in face.iter().enumerate() {
                if n as usize >= vertices.len() {
                    return invalid(format!(
                        "{}: vertex index {n} out of range (surface has {} vertices)",
                        face_name(f),
                        vertices.len()
                    ));
                }
                if face[..a].contains(&n) {
                    return invalid(format!("{}: vertex {n} appears twice", face_name(f)));
                }
            }
        }
        let bounds = Aabb::around(vertices.iter());
        let scale = bounds.diagonal().powi(D as i32 - 1);
        let corners = |f: usize| -> Vec<Vector<D>> {
            faces[f * D..(f + 1) * D]
                .iter()
                .map(|&n| vertices[n as usize])
                .collect()
        };
        let face_count = faces.len() / D;
        let mut face_normals = Vec::with_capacity(face_count);
        for f in 0..face_count {
            let n = Dim::<D>::face_area_normal(&corners(f));
            let measure = n.norm();
            if measure <= DEGENERATE_MEASURE * scale {
                return invalid(format!(
                    "{}: degenerate ({} {measure:.3e})",
                    face_name(f),
                    if D == 3 { "area" } else { "length" }
                ));
            }
            face_normals.push(n / measure);
        }
        let neighbours = check_topology::<D>(&faces, vertices.len(), face_name)?;
        let volume: f64 = (0..face_count)
            .map(|f| enclosed_part::<D>(&corners(f)))
            .sum();
        if volume <= 0.0 {
            // In 2D the faces are the edges of polygons, and a polygon's
            // orientation is the order of its vertices.
            return invalid(if D == 3 {
                format!(
                    "faces are oriented inward (enclosed volume {volume:.3e} is not positive): reverse the corner order of every face"
                )
            } else {
                format!(
                    "segments are oriented inward (enclosed area {volume:.3e} is not positive): a polygon's vertices must run counter-clockwise around a nonzero area"
                )
            });
        }
        let boxes: Vec<Aabb<D>> = (0..face_count)
            .map(|f| Aabb::around(corners(f).iter()))
            .collect();
        let bvh = Bvh::new(&boxes);
        if let Some(&(a, b)) = intersecting_faces::<D>(&faces, &boxes, &bvh, &corners, 1).first() {
            return invalid(format!(
                "self-intersecting surface: {} and {} intersect",
                face_name(a),
                face_name(b)
            ));
        }
        let edge_normals = if D == 3 {
            (0..face_count * 3)
                .map(|fk| face_normals[fk / 3] + face_normals[neighbours[fk]])
                .collect()
        } else {
            Vec::new()
        };
        let mut vertex_normals = vec![Vector::<D>::zeros(); vertices.len()];
        for f in 0..face_count {
            let c = corners(f);
            for k in 0..D {
                vertex_normals[faces[f * D + k] as usize] +=
                    Dim::<D>::corner_weight(&c, k) * face_normals[f];
            }
        }
        Ok(Self {
            vertices,
            faces,
            face_normals,
            edge_normals,
            vertex_normals,
            bvh,
            bounds,
        })
    }

    pub fn face_count(&self) -> usize {
        self.faces.len() / D
    }

    pub fn face(&self, f: usize) -> &[u32] {
        &self.faces[f * D..(f + 1) * D]
    }

    /// Unit outward normal of face f.
    pub fn face_normal(&self, f: usize) -> Vector<D> {
        self.face_normals[f]
    }

    pub fn bounds(&self) -> Aabb<D> {
        self.bounds
    }

    fn corners(&self, f: usize) -> [Vector<D>; D] {
        std::array::from_fn(|k| self.vertices[self.faces[f * D + k] as usize])
    }

    /// Enclosed volume (area in 2D), by the divergence theorem.
    pub fn enclosed_measure(&self) -> f64 {
        (0..self.face_count())
            .map(|f| enclosed_part::<D>(&self.corners(f)))
            .sum()
    }

    /// The nearest point of the surface to `x`.
    pub fn nearest_point(&self, x: &Vector<D>) -> NearestPoint<D> {
        let (face, _) = self
            .bvh
            .nearest(x, |f| {
                let (p, _) = Dim::<D>::nearest_on_face(x, &self.corners(f));
                (x - p).norm_squared()
            })
            .expect("a validated surface has faces");
        let (point, feature) = Dim::<D>::nearest_on_face(x, &self.corners(face));
        NearestPoint {
            face,
            point,
            feature,
        }
    }

    /// The angle-weighted pseudo-normal of a feature of face f (not unit).
    fn pseudo_normal(&self, face: usize, feature: Feature) -> Vector<D> {
        match feature {
            Feature::Face => self.face_normals[face],
            Feature::Edge(k) => self.edge_normals[face * 3 + k],
            Feature::Vertex(k) => self.vertex_normals[self.faces[face * D + k] as usize],
        }
    }

    /// Exact signed distance (negative inside) and the outward unit normal:
    /// the direction from the nearest surface point to x (away from it
    /// inside), or the feature's pseudo-normal on the surface itself.
    pub fn signed_distance(&self, x: &Vector<D>) -> SignedDistance<D> {
        let near = self.nearest_point(x);
        let offset = x - near.point;
        let pseudo = self.pseudo_normal(near.face, near.feature);
        let sign = if offset.dot(&pseudo) < 0.0 { -1.0 } else { 1.0 };
        let d = offset.norm();
        let normal = if d > 0.0 {
            offset * (sign / d)
        } else {
            pseudo.normalize()
        };
        SignedDistance {
            distance: sign * d,
            normal,
        }
    }
}

impl SurfaceMesh<3> {
    /// Edges whose two faces' normals differ by more than `angle` radians,
    /// each once, as (lower, higher) vertex index.
    pub fn creases(&self, angle: f64) -> Vec<[u32; 2]> {
        // |n1 + n2| = 2 cos(theta / 2) for unit normals theta apart.
        let limit = 2.0 * (angle / 2.0).cos();
        let mut creases = Vec::new();
        for f in 0..self.face_count() {
            for k in 0..3 {
                let (a, b) = (self.faces[f * 3 + k], self.faces[f * 3 + (k + 1) % 3]);
                if a < b && self.edge_normals[f * 3 + k].norm() < limit {
                    creases.push([a, b]);
                }
            }
        }
        creases
    }
}

/// A face's share of the enclosed measure: the signed measure of the
/// simplex it spans with the origin.
fn enclosed_part<const D: usize>(c: &[Vector<D>]) -> f64 {
    if D == 3 {
        let (a, b, cc) = (c[0], c[1], c[2]);
        (a[0] * (b[1] * cc[2] - b[2] * cc[1]) - a[1] * (b[0] * cc[2] - b[2] * cc[0])
            + a[2] * (b[0] * cc[1] - b[1] * cc[0]))
            / 6.0
    } else {
        0.5 * (c[0][0] * c[1][1] - c[0][1] * c[1][0])
    }
}

/// Closed, manifold and consistently oriented, checked on the ridges (edges
/// of triangles, vertices of segments): each must be used by exactly two
/// faces, once in each direction. In 3D the faces around each vertex must
/// also form a single fan. Returns, in 3D, the face across each local edge
/// (`face * 3 + k`).
fn check_topology<const D: usize>(
    faces: &[u32],
    vertex_count: usize,
    face_name: &dyn Fn(usize) -> String,
) -> Result<Vec<usize>> {
    let invalid = |m: String| Err(PiolaError::InvalidInput(m));
    let face_count = faces.len() / D;
    if D == 2 {
        // A vertex is the end of one segment and the start of the next.
        let mut uses: Vec<Vec<(usize, bool)>> = vec![Vec::new(); vertex_count];
        for f in 0..face_count {
            uses[faces[2 * f] as usize].push((f, false));
            uses[faces[2 * f + 1] as usize].push((f, true));
        }
        for (v, u) in uses.iter().enumerate() {
            match u.as_slice() {
                [] => {}
                [(f, _)] => {
                    return invalid(format!(
                        "open surface: vertex {v} of {} belongs to no other segment",
                        face_name(*f)
                    ))
                }
                [(f, a), (g, b)] => {
                    if a == b {
                        return invalid(format!(
                            "inconsistent orientation: {} and {} both {} at vertex {v}",
                            face_name(*f),
                            face_name(*g),
                            if *a { "end" } else { "start" }
                        ));
                    }
                }
                more => {
                    return invalid(format!(
                        "non-manifold surface: vertex {v} is shared by {} segments ({})",
                        more.len(),
                        names(more.iter().map(|m| m.0), face_name)
                    ))
                }
            }
        }
        return Ok(Vec::new());
    }
    let mut edges: HashMap<(u32, u32), Vec<(usize, usize)>> = HashMap::new();
    for f in 0..face_count {
        for k in 0..3 {
            let (a, b) = (faces[3 * f + k], faces[3 * f + (k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push((f, k));
        }
    }
    let mut across = vec![usize::MAX; face_count * 3];
    // Report the defect of the lowest-numbered face first, so the message
    // does not depend on hash order.
    let mut keys: Vec<&(u32, u32)> = edges.keys().collect();
    keys.sort_unstable_by_key(|key| (edges[*key][0], **key));
    for key in keys {
        let uses = &edges[key];
        match uses.as_slice() {
            [(f, _)] => {
                return invalid(format!(
                    "open surface: edge ({}, {}) of {} belongs to no other face",
                    key.0,
                    key.1,
                    face_name(*f)
                ))
            }
            [(f, k), (g, l)] => {
                if faces[3 * f + k] == faces[3 * g + l] {
                    return invalid(format!(
                        "inconsistent orientation: {} and {} traverse edge ({}, {}) in the same direction",
                        face_name(*f),
                        face_name(*g),
                        key.0,
                        key.1
                    ));
                }
                across[3 * f + k] = *g;
                across[3 * g + l] = *f;
            }
            more => {
                return invalid(format!(
                    "non-manifold surface: edge ({}, {}) is shared by {} faces ({})",
                    key.0,
                    key.1,
                    more.len(),
                    names(more.iter().map(|m| m.0), face_name)
                ))
            }
        }
    }
    // Around vertex v each face (v, a, b) leads from a to b; with every edge
    // shared twice this is a permutation of v's neighbours, and v is a
    // manifold point when it is one cycle.
    let mut next: Vec<HashMap<u32, u32>> = vec![HashMap::new(); vertex_count];
    for f in 0..face_count {
        for k in 0..3 {
            let v = faces[3 * f + k] as usize;
            next[v].insert(faces[3 * f + (k + 1) % 3], faces[3 * f + (k + 2) % 3]);
        }
    }
    for (v, link) in next.iter().enumerate() {
        let Some((&start, _)) = link.iter().min() else {
            continue;
        };
        let (mut at, mut steps) = (link[&start], 1);
        while at != start && steps <= link.len() {
            at = link[&at];
            steps += 1;
        }
        if steps != link.len() {
            return invalid(format!(
                "non-manifold surface: the {} faces around vertex {v} do not form a single fan",
                link.len()
            ));
        }
    }
    Ok(across)
}

fn names(faces: impl Iterator<Item = usize>, face_name: &dyn Fn(usize) -> String) -> String {
    faces.map(face_name).collect::<Vec<_>>().join(", ")
}

/// Up to `limit` pairs of faces (a < b, by a then b) that intersect away
/// from their shared corners; `faces` holds D vertex indices per face,
/// `boxes` their boxes in a BVH, `corners(f)` the corner positions.
pub(crate) fn intersecting_faces<const D: usize>(
    faces: &[u32],
    boxes: &[Aabb<D>],
    bvh: &Bvh<D>,
    corners: &dyn Fn(usize) -> Vec<Vector<D>>,
    limit: usize,
) -> Vec<(usize, usize)>
where
    Dim<D>: Spatial<D>,
{
    let mut found = Vec::new();
    let mut candidates = Vec::new();
    for a in 0..boxes.len() {
        candidates.clear();
        bvh.for_each_overlap(&boxes[a], |b| {
            if b > a {
                candidates.push(b)
            }
        });
        candidates.sort_unstable();
        let (fa, ca) = (&faces[a * D..(a + 1) * D], corners(a));
        for &b in &candidates {
            let fb = &faces[b * D..(b + 1) * D];
            let shared: Vec<(usize, usize)> = (0..D)
                .filter_map(|ka| fb.iter().position(|&n| n == fa[ka]).map(|kb| (ka, kb)))
                .collect();
            if Dim::<D>::faces_intersect(&ca, &corners(b), &shared) {
                found.push((a, b));
                if found.len() >= limit {
                    return found;
                }
            }
        }
    }
    found
}
