//! Tetrahedral meshes of closed surfaces from the body-centred-cubic
//! lattice, after Molino, Bridson, Teran & Fedkiw 2003, simplified.
//!
//! 1. The BCC lattice at spacing h: the corners of a cubic grid plus the
//!    cube centres. Each pair of neighbouring centres and the four corners
//!    of the square face between them give four tetrahedra; every lattice
//!    tetrahedron is congruent (dihedral angles 60 and 90 degrees).
//! 2. A tetrahedron is kept when its centroid is inside the surface by more
//!    than a rounding margin, so that a face lying on a lattice plane (a box
//!    at the lattice's spacing) is decided the same way whatever the
//!    rounding of its coordinates (ASCII or float32 STL).
//! 3. Kept tetrahedra whose four nodes all lie on the boundary of the kept
//!    set are peeled off (a few passes): projected to the surface they
//!    would be flat.
//! 4. Boundary nodes move onto the surface: to their nearest surface point,
//!    except that sharp features are kept. Where a boundary edge of the mesh
//!    straddles a crease (its ends' nearest faces are more than
//!    `FEATURE_ANGLE` apart), the end nearer the crease moves onto it; each
//!    corner of the surface takes the boundary node nearest to it; a facet
//!    left with three nodes on one crease would be flat, and gives one of
//!    them back. A tetrahedron that would end up inverted or of poor
//!    quality sends the one of its nodes that moved furthest back half way
//!    towards its lattice position, repeatedly, and after `MAX_HALVINGS`
//!    passes all of its nodes; the lattice itself is valid, so this ends
//!    with every element positively oriented.
//! 5. A few passes of Laplacian smoothing of interior nodes, each move
//!    accepted only if no incident element gets worse than the worst it had.
//!
//! Molino et al. compress the mesh with a physics-based relaxation instead
//! of steps 3–5; this version is simpler and keeps the quality guarantee
//! by rejection.

use std::collections::{HashMap, HashSet};

use crate::deformable::SimplexMesh;
use crate::dim::Vector;
use crate::error::{PiolaError, Result};
use crate::geometry::SurfaceMesh;

use super::features::SharpFeatures;

/// Lattice nodes beyond this are refused (a few GB of distance queries).
const MAX_LATTICE_NODES: f64 = 2e7;

/// Elements below this mean-ratio quality after projection are repaired:
/// the lattice tetrahedron has 0.8, a sliver tends to 0.
const MIN_QUALITY: f64 = 0.3;

/// Surface edges whose faces' normals are further apart than this (radians,
/// 30 degrees) are creases the mesh keeps: a box's edges, not the sides of
/// a 16-sided cylinder (22.5 degrees) or a subdivided sphere's faces.
const FEATURE_ANGLE: f64 = std::f64::consts::PI / 6.0;

/// Lengths within this fraction of h are equal to the mesher: a centroid
/// that close to the surface is outside, and ties in its choices go to the
/// lowest node index. Far above the rounding of float32 coordinates (1e-7
/// relative), far below anything the projection of step 4 would not undo.
const ROUNDING_MARGIN: f64 = 1e-4;

/// A boundary facet of area below this fraction of h^2 is flat (the
/// lattice's facets have h^2 / (2 sqrt 2) = 0.35 h^2).
const FLAT_FACET: f64 = 0.05;

/// Passes of halving one node per poor element before a poor element's
/// nodes are sent all the way back to the lattice.
const MAX_HALVINGS: usize = 40;

/// Options of the mesher.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BccOptions {
    /// Lattice spacing h (cube edge).
    pub spacing: f64,
    /// Passes of guarded Laplacian smoothing of interior nodes.
    pub smoothing_passes: usize,
}

impl BccOptions {
    pub fn new(spacing: f64) -> Self {
        Self {
            spacing,
            smoothing_passes: 3,
        }
    }
}

/// Mean ratio quality `6 sqrt(2) V / l_rms^3`: 1 for the regular
/// tetrahedron, negative when inverted.
pub fn tetrahedron_quality(p: &[Vector<3>; 4]) -> f64 {
    let volume = (p[1] - p[0]).cross(&(p[2] - p[0])).dot(&(p[3] - p[0])) / 6.0;
    let mut sum = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            sum += (p[i] - p[j]).norm_squared();
        }
    }
    let l_rms = (sum / 6.0).sqrt();
    6.0 * 2f64.sqrt() * volume / (l_rms * l_rms * l_rms)
}

/// Tetrahedralises the solid bounded by `surface`.
pub fn bcc_mesh(surface: &SurfaceMesh<3>, options: &BccOptions) -> Result<SimplexMesh<3>> {
    let h = options.spacing;
    let bounds = surface.bounds();
    if !(h.is_finite() && h > 0.0) {
        return Err(PiolaError::InvalidInput(format!(
            "mesher: resolution {h} must be a positive length"
        )));
    }
    // One cell of padding keeps the surface inside the region the lattice
    // tetrahedra cover (between the outermost cube centres).
    let origin = bounds.min.add_scalar(-h);
    let cells: [usize; 3] =
        std::array::from_fn(|k| ((bounds.max[k] - bounds.min[k] + 2.0 * h) / h).ceil() as usize);
    let lattice_nodes: f64 = cells.iter().map(|&c| (c + 1) as f64).product::<f64>()
        + cells.iter().map(|&c| c as f64).product::<f64>();
    if lattice_nodes > MAX_LATTICE_NODES {
        return Err(PiolaError::InvalidInput(format!(
            "mesher: resolution {h} gives {lattice_nodes:.3e} lattice nodes for a surface of size {:?}; use a coarser resolution",
            (bounds.max - bounds.min).as_slice()
        )));
    }
    let corner_count = (cells[0] + 1) * (cells[1] + 1) * (cells[2] + 1);
    let corner =
        |i: usize, j: usize, k: usize| (i + (cells[0] + 1) * (j + (cells[1] + 1) * k)) as u32;
    let centre =
        |i: usize, j: usize, k: usize| (corner_count + i + cells[0] * (j + cells[1] * k)) as u32;
    let position = |n: u32| -> Vector<3> {
        let n = n as usize;
        if n < corner_count {
            let (i, r) = (n % (cells[0] + 1), n / (cells[0] + 1));
            let (j, k) = (r % (cells[1] + 1), r / (cells[1] + 1));
            origin + h * Vector::<3>::new(i as f64, j as f64, k as f64)
        } else {
            let m = n - corner_count;
            let (i, r) = (m % cells[0], m / cells[0]);
            let (j, k) = (r % cells[1], r / cells[1]);
            origin + h * Vector::<3>::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5)
        }
    };
    // Steps 1-2: lattice tetrahedra whose centroid is inside.
    let mut tets: Vec<[u32; 4]> = Vec::new();
    for k in 0..cells[2] {
        for j in 0..cells[1] {
            for i in 0..cells[0] {
                let c = [i, j, k];
                for axis in 0..3 {
                    let mut n = c;
                    n[axis] += 1;
                    if n[axis] >= cells[axis] {
                        continue;
                    }
                    // The square face between the two cubes, in cyclic order.
                    let (b, d) = ((axis + 1) % 3, (axis + 2) % 3);
                    let square: Vec<u32> = [(0, 0), (1, 0), (1, 1), (0, 1)]
                        .iter()
                        .map(|&(u, v)| {
                            let mut q = n;
                            q[b] += u;
                            q[d] += v;
                            corner(q[0], q[1], q[2])
                        })
                        .collect();
                    let (c1, c2) = (centre(c[0], c[1], c[2]), centre(n[0], n[1], n[2]));
                    for s in 0..4 {
                        let mut t = [c1, c2, square[s], square[(s + 1) % 4]];
                        let p = t.map(position);
                        if tetrahedron_quality(&p) < 0.0 {
                            t.swap(2, 3);
                        }
                        let centroid = (p[0] + p[1] + p[2] + p[3]) / 4.0;
                        if surface.signed_distance(&centroid).distance < -ROUNDING_MARGIN * h {
                            tets.push(t);
                        }
                    }
                }
            }
        }
    }
    // Step 3: peel elements that lie entirely on the boundary.
    for _ in 0..4 {
        let on_boundary = boundary_nodes(&tets);
        let before = tets.len();
        tets.retain(|t| !t.iter().all(|n| on_boundary.contains(n)));
        if tets.len() == before {
            break;
        }
    }
    if tets.is_empty() {
        return Err(PiolaError::InvalidInput(format!(
            "mesher: no tetrahedra at resolution {h}: the solid is thinner than the lattice; use a finer resolution"
        )));
    }
    // Compact the used lattice nodes.
    let mut renumber: HashMap<u32, u32> = HashMap::new();
    let mut lattice: Vec<Vector<3>> = Vec::new();
    for t in tets.iter_mut() {
        for n in t.iter_mut() {
            *n = *renumber.entry(*n).or_insert_with(|| {
                lattice.push(position(*n));
                lattice.len() as u32 - 1
            });
        }
    }
    // Step 4: project boundary nodes, repairing what the projection breaks.
    let facets = boundary_facets(&tets);
    let on_boundary: HashSet<u32> = facets.iter().flatten().copied().collect();
    let mut boundary: Vec<u32> = on_boundary.iter().copied().collect();
    boundary.sort_unstable();
    let target = surface_targets(surface, &lattice, &boundary, &facets, h);
    let mut fraction = vec![0.0; lattice.len()];
    for &n in &boundary {
        fraction[n as usize] = 1.0;
    }
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); lattice.len()];
    for (e, t) in tets.iter().enumerate() {
        for &n in t {
            incident[n as usize].push(e);
        }
    }
    let quality = |t: &[u32; 4], positions: &[Vector<3>]| {
        tetrahedron_quality(&t.map(|n| positions[n as usize]))
    };
    let mut positions = lattice.clone();
    for pass in 0..=MAX_HALVINGS {
        for &n in &boundary {
            let n = n as usize;
            positions[n] = lattice[n] + fraction[n] * (target[n] - lattice[n]);
        }
        let mut changed = false;
        for t in &tets {
            if quality(t, &positions) >= MIN_QUALITY {
                continue;
            }
            if pass == MAX_HALVINGS {
                for &n in t {
                    fraction[n as usize] = 0.0;
                }
                changed = true;
                continue;
            }
            // The node that moved furthest from its lattice position goes
            // back half way.
            let moved = |n: usize| fraction[n] * (target[n] - lattice[n]).norm();
            let n = largest(t.iter().map(|&n| n as usize), moved, h).expect("four nodes");
            if moved(n) > 0.0 {
                fraction[n] *= 0.5;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        if pass == MAX_HALVINGS {
            for &n in &boundary {
                let n = n as usize;
                positions[n] = lattice[n] + fraction[n] * (target[n] - lattice[n]);
            }
        }
    }
    // Step 5: guarded smoothing of interior nodes.
    for _ in 0..options.smoothing_passes {
        for n in 0..positions.len() {
            if !on_boundary.contains(&(n as u32)) {
                smooth_interior_node(n, &mut positions, &tets, &incident);
            }
        }
    }
    if let Some(e) = tets.iter().position(|t| quality(t, &positions) <= 0.0) {
        return Err(PiolaError::InvalidInput(format!(
            "mesher: element {e} ended inverted; this is a bug in the mesher"
        )));
    }
    SimplexMesh::new(positions, tets.iter().flatten().copied().collect())
}

/// Moves node `n` to the centroid of its neighbours unless that makes the
/// worst of its elements worse.
fn smooth_interior_node(
    n: usize,
    positions: &mut [Vector<3>],
    tets: &[[u32; 4]],
    incident: &[Vec<usize>],
) {
    let mut sum = Vector::<3>::zeros();
    let mut count = 0.0;
    for &e in &incident[n] {
        for &m in &tets[e] {
            if m as usize != n {
                sum += positions[m as usize];
                count += 1.0;
            }
        }
    }
    let worst = |positions: &[Vector<3>]| {
        incident[n]
            .iter()
            .map(|&e| tetrahedron_quality(&tets[e].map(|m| positions[m as usize])))
            .fold(f64::INFINITY, f64::min)
    };
    let before = worst(positions);
    let old = positions[n];
    positions[n] = sum / count;
    if worst(positions) < before {
        positions[n] = old;
    }
}

/// The item with the largest `key`; keys within `ROUNDING_MARGIN * h` of
/// it count as equal and go to the lowest index, so that the rounding of
/// the input (ASCII or float32 STL) does not change the choice.
fn largest(
    items: impl Iterator<Item = usize> + Clone,
    key: impl Fn(usize) -> f64,
    h: f64,
) -> Option<usize> {
    let best = items.clone().map(&key).fold(f64::NEG_INFINITY, f64::max);
    items
        .filter(|&i| key(i) >= best - ROUNDING_MARGIN * h)
        .min()
}

/// Where each boundary node goes on the surface (step 4): its nearest
/// surface point, or a crease or corner point; interior nodes stay.
fn surface_targets(
    surface: &SurfaceMesh<3>,
    lattice: &[Vector<3>],
    boundary: &[u32],
    facets: &[[u32; 3]],
    h: f64,
) -> Vec<Vector<3>> {
    let mut nearest = lattice.to_vec();
    let mut face = vec![usize::MAX; lattice.len()];
    for &n in boundary {
        let near = surface.nearest_point(&lattice[n as usize]);
        nearest[n as usize] = near.point;
        face[n as usize] = near.face;
    }
    let features = SharpFeatures::of(surface, FEATURE_ANGLE);
    let mut target = nearest.clone();
    if features.crease_count() == 0 {
        return target;
    }
    let mut on_crease = vec![false; lattice.len()];
    let straddle = FEATURE_ANGLE.cos();
    for f in facets {
        for k in 0..3 {
            let (u, v) = (f[k] as usize, f[(k + 1) % 3] as usize);
            if surface
                .face_normal(face[u])
                .dot(&surface.face_normal(face[v]))
                >= straddle
            {
                continue;
            }
            let (Some((pu, du)), Some((pv, dv))) = (
                features.nearest_crease_point(&lattice[u]),
                features.nearest_crease_point(&lattice[v]),
            ) else {
                continue;
            };
            let (n, p, d) =
                if largest([u, v].into_iter(), |n| if n == u { -du } else { -dv }, h) == Some(u) {
                    (u, pu, du)
                } else {
                    (v, pv, dv)
                };
            // One end on the crease is enough for this edge.
            if d <= h && !on_crease[u] && !on_crease[v] {
                target[n] = p;
                on_crease[n] = true;
            }
        }
    }
    for corner in features.corners() {
        let distance = |n: usize| (lattice[n] - corner).norm();
        if let Some(n) = largest(boundary.iter().map(|&n| n as usize), |n| -distance(n), h) {
            if distance(n) <= h {
                target[n] = *corner;
                on_crease[n] = true;
            }
        }
    }
    // A boundary facet with all three nodes on creases is flat unless they
    // are on different creases: the node furthest from its crease point goes
    // back to its nearest surface point, until no facet is flat.
    let area = |f: &[u32; 3], target: &[Vector<3>]| {
        let p = f.map(|n| target[n as usize]);
        (p[1] - p[0]).cross(&(p[2] - p[0])).norm() / 2.0
    };
    let mut changed = true;
    while changed {
        changed = false;
        for f in facets {
            if f.iter().all(|&n| on_crease[n as usize]) && area(f, &target) < FLAT_FACET * h * h {
                let n = largest(
                    f.iter().map(|&n| n as usize),
                    |n| (lattice[n] - target[n]).norm(),
                    h,
                )
                .expect("a facet has three nodes");
                target[n] = nearest[n];
                on_crease[n] = false;
                changed = true;
            }
        }
    }
    target
}

/// Facets that belong to exactly one element, each with its nodes sorted,
/// in sorted order.
fn boundary_facets(tets: &[[u32; 4]]) -> Vec<[u32; 3]> {
    let mut count: HashMap<[u32; 3], u32> = HashMap::new();
    for t in tets {
        for skip in 0..4 {
            let mut f = [0u32; 3];
            let mut m = 0;
            for (a, &n) in t.iter().enumerate() {
                if a != skip {
                    f[m] = n;
                    m += 1;
                }
            }
            f.sort_unstable();
            *count.entry(f).or_insert(0) += 1;
        }
    }
    let mut facets: Vec<[u32; 3]> = count
        .into_iter()
        .filter(|&(_, c)| c == 1)
        .map(|(f, _)| f)
        .collect();
    facets.sort_unstable();
    facets
}

/// Nodes on facets that belong to exactly one element.
fn boundary_nodes(tets: &[[u32; 4]]) -> HashSet<u32> {
    boundary_facets(tets).into_iter().flatten().collect()
}
