//! Closed surface meshes of primitives, outward oriented: a subdivided
//! icosahedron (sphere), a torus, a box, a cylinder, and in 2D regular
//! polygons. Test geometry for the signed distance and the mesher, and the
//! surfaces of the scene format's generated solids.

use std::collections::HashMap;

use crate::dim::Vector;
use crate::error::{PiolaError, Result};
use crate::geometry::SurfaceMesh;

/// A sphere of `radius`: the icosahedron with each triangle split into four
/// `subdivisions` times, vertices pushed onto the sphere (20 * 4^s faces).
pub fn icosphere(radius: f64, subdivisions: u32) -> Result<SurfaceMesh<3>> {
    if subdivisions > 7 {
        return Err(PiolaError::InvalidInput(format!(
            "icosphere: {subdivisions} subdivisions would give {} faces; at most 7",
            20u64 << (2 * subdivisions)
        )));
    }
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut vertices: Vec<Vector<3>> = [
        [-1.0, g, 0.0],
        [1.0, g, 0.0],
        [-1.0, -g, 0.0],
        [1.0, -g, 0.0],
        [0.0, -1.0, g],
        [0.0, 1.0, g],
        [0.0, -1.0, -g],
        [0.0, 1.0, -g],
        [g, 0.0, -1.0],
        [g, 0.0, 1.0],
        [-g, 0.0, -1.0],
        [-g, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vector::<3>::from(*p).normalize())
    .collect();
    let mut faces: Vec<u32> = vec![
        0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7,
        1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9,
        8, 1,
    ];
    for _ in 0..subdivisions {
        let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<Vector<3>>| {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                vertices.push((vertices[a as usize] + vertices[b as usize]).normalize());
                vertices.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(faces.len() * 4);
        for t in faces.chunks_exact(3) {
            let ab = midpoint(t[0], t[1], &mut vertices);
            let bc = midpoint(t[1], t[2], &mut vertices);
            let ca = midpoint(t[2], t[0], &mut vertices);
            next.extend_from_slice(&[t[0], ab, ca, t[1], bc, ab, t[2], ca, bc, ab, bc, ca]);
        }
        faces = next;
    }
    SurfaceMesh::new(vertices.iter().map(|v| v * radius).collect(), faces)
}

/// A torus about the z axis: tube of radius `minor` around the circle of
/// radius `major`, `around` segments along the circle and `tube` around it.
pub fn torus(major: f64, minor: f64, around: usize, tube: usize) -> Result<SurfaceMesh<3>> {
    if !(minor > 0.0 && major > minor) || around < 3 || tube < 3 {
        return Err(PiolaError::InvalidInput(format!(
            "torus: need 0 < minor {minor} < major {major} and at least 3 segments ({around}, {tube})"
        )));
    }
    let mut vertices = Vec::with_capacity(around * tube);
    for i in 0..around {
        let u = std::f64::consts::TAU * i as f64 / around as f64;
        for j in 0..tube {
            let v = std::f64::consts::TAU * j as f64 / tube as f64;
            let r = major + minor * v.cos();
            vertices.push(Vector::<3>::new(r * u.cos(), r * u.sin(), minor * v.sin()));
        }
    }
    let index = |i: usize, j: usize| ((i % around) * tube + j % tube) as u32;
    let mut faces = Vec::with_capacity(around * tube * 6);
    for i in 0..around {
        for j in 0..tube {
            // Counter-clockwise seen from outside: +u then +v is outward.
            let (a, b, c, d) = (
                index(i, j),
                index(i + 1, j),
                index(i + 1, j + 1),
                index(i, j + 1),
            );
            faces.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    SurfaceMesh::new(vertices, faces)
}

/// The box `[-half, half]` as 12 triangles.
pub fn box_surface(half_extents: Vector<3>) -> Result<SurfaceMesh<3>> {
    let vertices: Vec<Vector<3>> = (0..8)
        .map(|i| {
            Vector::<3>::from_fn(|k, _| {
                if i >> k & 1 == 1 {
                    half_extents[k]
                } else {
                    -half_extents[k]
                }
            })
        })
        .collect();
    // Corner i has bit k set when it is on the + side of axis k.
    let quads = [
        [0, 2, 3, 1], // z-
        [4, 5, 7, 6], // z+
        [0, 1, 5, 4], // y-
        [2, 6, 7, 3], // y+
        [0, 4, 6, 2], // x-
        [1, 3, 7, 5], // x+
    ];
    let faces = quads
        .iter()
        .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
        .collect();
    SurfaceMesh::new(vertices, faces)
}

/// The solid cylinder of `radius` about the y axis, its base disc centred
/// at the origin and its top at y = `height`. The cross-section is the
/// regular polygon of `segments` sides inscribed in the circle; each side
/// is a quad of two triangles, each cap a fan around its centre.
pub fn cylinder_surface(radius: f64, height: f64, segments: usize) -> Result<SurfaceMesh<3>> {
    if !(radius > 0.0 && height > 0.0) || segments < 3 {
        return Err(PiolaError::InvalidInput(format!(
            "cylinder: need radius {radius} > 0, height {height} > 0 and at least 3 segments ({segments})"
        )));
    }
    let ring = |y: f64| {
        (0..segments).map(move |i| {
            let t = std::f64::consts::TAU * i as f64 / segments as f64;
            Vector::<3>::new(radius * t.cos(), y, radius * t.sin())
        })
    };
    // Vertices: the base ring, the top ring, then the two cap centres.
    let mut vertices: Vec<Vector<3>> = ring(0.0).chain(ring(height)).collect();
    vertices.push(Vector::<3>::zeros());
    vertices.push(Vector::<3>::new(0.0, height, 0.0));
    let n = segments as u32;
    let (base, top) = (2 * n, 2 * n + 1);
    let mut faces = Vec::with_capacity(segments * 12);
    for i in 0..n {
        let j = (i + 1) % n;
        // The ring's direction (-sin t, 0, cos t) after the axis y makes an
        // outward pair: y x (-sin t, 0, cos t) = (cos t, 0, sin t). Across
        // the base, ring i then i + 1 turns about -y, outward there.
        faces.extend_from_slice(&[i, n + i, n + j, i, n + j, j]);
        faces.extend_from_slice(&[base, i, j, top, n + j, n + i]);
    }
    SurfaceMesh::new(vertices, faces)
}

/// A regular polygon of `sides` vertices on the circle of `radius` about
/// `centre`; counter-clockwise (a solid) or clockwise (a hole).
pub fn polygon(
    centre: Vector<2>,
    radius: f64,
    sides: usize,
    clockwise: bool,
) -> (Vec<Vector<2>>, Vec<u32>) {
    let vertices = (0..sides)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / sides as f64;
            centre + radius * Vector::<2>::new(t.cos(), t.sin())
        })
        .collect();
    let faces = (0..sides)
        .flat_map(|i| {
            let (a, b) = (i as u32, ((i + 1) % sides) as u32);
            if clockwise {
                [b, a]
            } else {
                [a, b]
            }
        })
        .collect();
    (vertices, faces)
}
