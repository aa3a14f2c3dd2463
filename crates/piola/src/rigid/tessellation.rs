//! Triangles of a rigid body's collision geometry in object space, for the
//! outputs (`.vtu` frames) and pictures: primitives tessellated, mesh
//! colliders as the surface their grid was sampled from.
//!
//! 3D: spheres are level-2 icospheres, boxes their 12 triangles, capsules and
//! cylinders surfaces of revolution about z; 2D: filled polygons (a fan about
//! the centre for primitives, ear clipping for mesh colliders), so ParaView
//! and the renderer show them like the deformable triangles. A half-space is a finite square (3D) or band (2D) of half size
//! [`HALF_SPACE_EXTENT`] about the point of its boundary nearest the origin,
//! flagged `unbounded` so views can leave it out of their framing.

use std::any::Any;
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::sync::Arc;

use crate::contact::{Collider, ColliderGeometry};
use crate::dim::Vector;
use crate::error::Result;
use crate::geometry::{Shape, SurfaceMesh};
use crate::mesh_gen::{box_surface, icosphere};

/// Half size (m) of the patch that stands for a half-space.
pub const HALF_SPACE_EXTENT: f64 = 5.0;
/// Icosphere subdivisions of a sphere: 320 faces, whose flat facets are
/// within 1.2% of the radius of the true sphere.
const SPHERE_SUBDIVISIONS: u32 = 2;
/// Segments around a circle (disks, capsule caps, cylinders): the chord
/// misses the circle by `1 - cos(pi / 32) = 0.5%` of the radius.
const CIRCLE_SEGMENTS: usize = 32;
/// Latitude steps of a capsule's hemispherical cap.
const CAP_RINGS: usize = 6;

/// Counter-clockwise (seen from outside) triangles over object-space vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct Tessellation<const D: usize> {
    pub vertices: Vec<Vector<D>>,
    pub triangles: Vec<[u32; 3]>,
    /// A stand-in patch for an unbounded shape.
    pub unbounded: bool,
}

/// The triangles of `collider`. A 2D mesh collider's polygons are filled
/// by ear clipping; one with a hole (a clockwise loop) has no triangles,
/// which ear clipping alone cannot give it.
pub fn tessellate<const D: usize>(collider: &Collider<D>) -> Result<Tessellation<D>> {
    let lift = |v: &[f64]| Vector::<D>::from_fn(|i, _| v[i]);
    let mut unbounded = false;
    let (vertices, triangles): (Vec<Vector<D>>, Vec<[u32; 3]>) = match &collider.geometry {
        // The surface's accessors need the face geometry of a concrete
        // dimension; seen as the type of its dimension (which it is when D
        // is that dimension) they are available here.
        ColliderGeometry::Grid(_) => {
            let surface = collider.surface.as_ref().map(|s| s as &dyn Any);
            let (points, triangles): (Vec<&[f64]>, Vec<[u32; 3]>) = if let Some(s) =
                surface.and_then(|s| s.downcast_ref::<Arc<SurfaceMesh<3>>>())
            {
                (
                    s.vertices().iter().map(|v| v.as_slice()).collect(),
                    s.faces().chunks(3).map(|f| [f[0], f[1], f[2]]).collect(),
                )
            } else if let Some(s) = surface.and_then(|s| s.downcast_ref::<Arc<SurfaceMesh<2>>>()) {
                (
                    s.vertices().iter().map(|v| v.as_slice()).collect(),
                    fill_polygons(s),
                )
            } else {
                (Vec::new(), Vec::new())
            };
            (points.iter().map(|p| lift(p)).collect(), triangles)
        }
        ColliderGeometry::Primitive(shape) => {
            let (points, triangles) = if D == 3 {
                primitive_3d(shape)?
            } else {
                primitive_2d(shape)
            };
            unbounded = matches!(shape, Shape::HalfSpace { .. });
            (points.iter().map(|p| lift(p)).collect(), triangles)
        }
    };
    Ok(Tessellation {
        vertices,
        triangles,
        unbounded,
    })
}

type Triangles = (Vec<Vec<f64>>, Vec<[u32; 3]>);

fn primitive_3d<const D: usize>(shape: &Shape<D>) -> Result<Triangles> {
    let from_surface = |s: SurfaceMesh<3>| {
        (
            s.vertices()
                .iter()
                .map(|v| v.iter().copied().collect())
                .collect(),
            s.faces().chunks(3).map(|f| [f[0], f[1], f[2]]).collect(),
        )
    };
    Ok(match *shape {
        Shape::Ball { radius } => from_surface(icosphere(radius, SPHERE_SUBDIVISIONS)?),
        Shape::Box { half_extents } => {
            from_surface(box_surface(Vector::<3>::from_fn(|i, _| half_extents[i]))?)
        }
        Shape::Capsule {
            radius,
            half_length,
        } => {
            // Bottom pole, the two caps' latitude rings, top pole.
            let mut profile = Vec::new();
            for k in 0..=CAP_RINGS {
                let phi = -FRAC_PI_2 + FRAC_PI_2 * k as f64 / CAP_RINGS as f64;
                profile.push((radius * phi.cos(), -half_length + radius * phi.sin()));
            }
            for k in 0..=CAP_RINGS {
                let phi = FRAC_PI_2 * k as f64 / CAP_RINGS as f64;
                profile.push((radius * phi.cos(), half_length + radius * phi.sin()));
            }
            revolve(&profile)
        }
        Shape::Cylinder {
            radius,
            half_length,
        } => revolve(&[
            (0.0, -half_length),
            (radius, -half_length),
            (radius, half_length),
            (0.0, half_length),
        ]),
        Shape::HalfSpace { normal, offset } => {
            let n = Vector::<3>::from_fn(|i, _| normal[i]);
            // Any unit vector not parallel to n spans the plane with n.
            let helper = if n.x.abs() < 0.9 {
                Vector::<3>::x()
            } else {
                Vector::<3>::y()
            };
            let u = n.cross(&helper).normalize() * HALF_SPACE_EXTENT;
            let v = n.cross(&u);
            let c = n * offset;
            let corners = [c - u - v, c + u - v, c + u + v, c - u + v];
            // (u x v) . n > 0: the order faces along the outward normal.
            (
                corners
                    .iter()
                    .map(|p| p.iter().copied().collect())
                    .collect(),
                vec![[0, 1, 2], [0, 2, 3]],
            )
        }
    })
}

/// A closed surface of revolution about z from a profile `(rho, z)` that
/// starts and ends on the axis (`rho = 0`).
fn revolve(profile: &[(f64, f64)]) -> Triangles {
    let n = CIRCLE_SEGMENTS;
    let rings = profile.len() - 2;
    let mut vertices = vec![vec![0.0, 0.0, profile[0].1]];
    for &(rho, z) in &profile[1..=rings] {
        for j in 0..n {
            let t = TAU * j as f64 / n as f64;
            vertices.push(vec![rho * t.cos(), rho * t.sin(), z]);
        }
    }
    vertices.push(vec![0.0, 0.0, profile[rings + 1].1]);
    let ring = |i: usize, j: usize| (1 + i * n + j % n) as u32;
    let top = (1 + rings * n) as u32;
    let mut triangles = Vec::new();
    // Around z counter-clockwise then up the profile: the outward order.
    for j in 0..n {
        triangles.push([0, ring(0, j + 1), ring(0, j)]);
        for i in 0..rings - 1 {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j + 1),
                ring(i + 1, j),
            );
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
        triangles.push([ring(rings - 1, j), ring(rings - 1, j + 1), top]);
    }
    (vertices, triangles)
}

fn primitive_2d<const D: usize>(shape: &Shape<D>) -> Triangles {
    // Outline counter-clockwise, then a fan about the centre (all 2D
    // primitives are convex and contain the origin).
    let outline: Vec<[f64; 2]> = match *shape {
        Shape::Ball { radius } => (0..CIRCLE_SEGMENTS)
            .map(|j| {
                let t = TAU * j as f64 / CIRCLE_SEGMENTS as f64;
                [radius * t.cos(), radius * t.sin()]
            })
            .collect(),
        Shape::Box { half_extents } => {
            let (x, y) = (half_extents[0], half_extents[1]);
            vec![[-x, -y], [x, -y], [x, y], [-x, y]]
        }
        Shape::Capsule {
            radius,
            half_length,
        } => {
            let half = CIRCLE_SEGMENTS / 2;
            let cap = |centre: f64, from: f64| {
                (0..=half).map(move |j| {
                    let t = from + PI * j as f64 / half as f64;
                    [radius * t.cos(), centre + radius * t.sin()]
                })
            };
            cap(half_length, 0.0).chain(cap(-half_length, PI)).collect()
        }
        Shape::HalfSpace { normal, offset } => {
            let n = [normal[0], normal[1]];
            let t = [-n[1] * HALF_SPACE_EXTENT, n[0] * HALF_SPACE_EXTENT];
            let c = [n[0] * offset, n[1] * offset];
            let deep = [
                c[0] - 2.0 * HALF_SPACE_EXTENT * n[0],
                c[1] - 2.0 * HALF_SPACE_EXTENT * n[1],
            ];
            // t is n turned counter-clockwise, so c - t, c + t, deep + t,
            // deep - t runs counter-clockwise around the band.
            vec![
                [c[0] - t[0], c[1] - t[1]],
                [c[0] + t[0], c[1] + t[1]],
                [deep[0] + t[0], deep[1] + t[1]],
                [deep[0] - t[0], deep[1] - t[1]],
            ]
        }
        // Validation refuses a 2D cylinder.
        Shape::Cylinder { .. } => Vec::new(),
    };
    let centre = outline
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
    let count = outline.len().max(1) as f64;
    let mut vertices = vec![vec![centre[0] / count, centre[1] / count]];
    vertices.extend(outline.iter().map(|p| p.to_vec()));
    let m = outline.len() as u32;
    let triangles = (0..m).map(|j| [0, 1 + j, 1 + (j + 1) % m]).collect();
    (vertices, triangles)
}

/// Counter-clockwise triangles filling the polygons a 2D surface is made
/// of, each loop ear-clipped on its own; none when a loop runs clockwise
/// (a hole, which clipping each loop cannot cut out of the one around it).
fn fill_polygons(surface: &SurfaceMesh<2>) -> Vec<[u32; 3]> {
    let vertices = surface.vertices();
    // On a validated surface every vertex starts one segment (or none, if
    // no segment uses it), so following `next` walks a loop.
    let mut next = vec![None; vertices.len()];
    for f in 0..surface.face_count() {
        let s = surface.face(f);
        next[s[0] as usize] = Some(s[1] as usize);
    }
    let mut seen = vec![false; vertices.len()];
    let mut triangles = Vec::new();
    for start in 0..vertices.len() {
        let mut ring = Vec::new();
        let mut at = start;
        while let (false, Some(n)) = (seen[at], next[at]) {
            seen[at] = true;
            ring.push(at as u32);
            at = n;
        }
        if ring.is_empty() {
            continue;
        }
        let area: f64 = (0..ring.len())
            .map(|k| {
                let (a, b) = (ring[k] as usize, ring[(k + 1) % ring.len()] as usize);
                vertices[a].perp(&vertices[b])
            })
            .sum();
        if area <= 0.0 {
            return Vec::new();
        }
        ear_clip(vertices, ring, &mut triangles);
    }
    triangles
}

/// Twice the signed area of the triangle (a, b, c): positive when it turns
/// counter-clockwise.
fn turn(a: &Vector<2>, b: &Vector<2>, c: &Vector<2>) -> f64 {
    (b - a).perp(&(c - a))
}

/// Triangulates the simple counter-clockwise polygon `ring` (indices into
/// `vertices`) by cutting off ears: a corner turning counter-clockwise
/// whose triangle with its two neighbours holds no other corner, not even
/// on its sides. A simple polygon with more than three corners has two
/// (Meister 1975), so every cut succeeds; a corner in line with its
/// neighbours is dropped with no triangle, which removes no area.
fn ear_clip(vertices: &[Vector<2>], mut ring: Vec<u32>, out: &mut Vec<[u32; 3]>) {
    let p = |i: u32| &vertices[i as usize];
    // Start each search next to the last cut, whose neighbours changed:
    // that keeps a typical polygon at O(n^2) tests instead of O(n^3).
    let (mut k, mut misses) = (0, 0);
    while ring.len() >= 3 {
        let n = ring.len();
        let (a, b, c) = (ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]);
        let t = turn(p(a), p(b), p(c));
        let ear = t > 0.0
            && ring.iter().all(|&j| {
                [a, b, c].contains(&j)
                    || turn(p(a), p(b), p(j)) < 0.0
                    || turn(p(b), p(c), p(j)) < 0.0
                    || turn(p(c), p(a), p(j)) < 0.0
            });
        if ear || t == 0.0 {
            if ear {
                out.push([a, b, c]);
            }
            ring.remove(k);
            k = k.saturating_sub(1);
            misses = 0;
        } else {
            k = (k + 1) % n;
            misses += 1;
            // A full turn without an ear happens only when rounding makes
            // a corner look reflex; the rest is left unfilled.
            if misses > n {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactMaterial;
    use crate::mesh_gen::polygon;

    /// Enclosed volume of a closed, outward-oriented triangle surface.
    fn volume(t: &Tessellation<3>) -> f64 {
        t.triangles
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| t.vertices[i as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Signed area of 2D triangles (positive: counter-clockwise).
    fn area(t: &Tessellation<2>) -> f64 {
        t.triangles
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| t.vertices[i as usize]);
                0.5 * ((b - a).x * (c - a).y - (b - a).y * (c - a).x)
            })
            .sum()
    }

    #[test]
    fn revolved_shapes_are_closed_and_outward() {
        let m = ContactMaterial::default();
        let cylinder = Collider::new(
            Shape::<3>::Cylinder {
                radius: 0.5,
                half_length: 1.0,
            },
            m,
        )
        .unwrap();
        // A 32-gon prism: area (n/2) r^2 sin(2 pi/n) times the height 2,
        // exactly up to rounding (1e-12 relative is far above it).
        let n = CIRCLE_SEGMENTS as f64;
        let expected = 0.5 * n * 0.25 * (TAU / n).sin() * 2.0;
        let v = volume(&tessellate(&cylinder).unwrap());
        assert!((v - expected).abs() < 1e-12 * expected, "{v} vs {expected}");
        let capsule = Collider::new(
            Shape::<3>::Capsule {
                radius: 0.5,
                half_length: 1.0,
            },
            m,
        )
        .unwrap();
        // The true capsule holds pi r^2 (2h) + 4/3 pi r^3 = 2.094; the
        // inscribed faceted one is smaller by the chord errors (0.5% per
        // direction of the 32 segments, 3.4% across the 6 cap rings), so
        // within 6% below it.
        let exact = PI * 0.25 * 2.0 + 4.0 / 3.0 * PI * 0.125;
        let v = volume(&tessellate(&capsule).unwrap());
        assert!(v < exact && v > 0.94 * exact, "{v} vs {exact}");
    }

    #[test]
    fn disks_and_boxes_in_2d_are_counter_clockwise_fans() {
        let m = ContactMaterial::default();
        let disk = Collider::new(Shape::<2>::Ball { radius: 1.0 }, m).unwrap();
        // Area of the 32-gon, (n/2) sin(2 pi/n), up to rounding.
        let n = CIRCLE_SEGMENTS as f64;
        let a = area(&tessellate(&disk).unwrap());
        assert!((a - 0.5 * n * (TAU / n).sin()).abs() < 1e-12, "{a}");
        let rect = Collider::new(
            Shape::<2>::Box {
                half_extents: Vector::<2>::new(1.0, 0.5),
            },
            m,
        )
        .unwrap();
        // 2 x 1 exactly (the corners are exact binary numbers).
        assert_eq!(area(&tessellate(&rect).unwrap()), 2.0);
    }

    #[test]
    fn non_convex_2d_surfaces_are_ear_clipped_and_holes_left_unfilled() {
        let m = ContactMaterial::default();
        // A U (a 4 x 3 block less a 2 x 2 notch from the top), with a
        // vertex in line with its neighbours on the bottom edge.
        let outline = [
            [0.0, 0.0],
            [2.0, 0.0],
            [4.0, 0.0],
            [4.0, 3.0],
            [3.0, 3.0],
            [3.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
        ];
        let vertices: Vec<Vector<2>> = outline
            .iter()
            .map(|&[x, y]| Vector::<2>::new(x, y))
            .collect();
        let n = vertices.len() as u32;
        let faces: Vec<u32> = (0..n).flat_map(|i| [i, (i + 1) % n]).collect();
        let u = SurfaceMesh::new(vertices, faces).unwrap();
        let t = tessellate(&Collider::from_surface(&u, 0.25, m).unwrap()).unwrap();
        // The in-line vertex is dropped; the 8 corners that turn give
        // 8 - 2 = 6 triangles, each counter-clockwise, covering 12 - 4 = 8
        // exactly (the corners are exact binary numbers).
        assert_eq!(t.triangles.len(), 6);
        assert_eq!(area(&t), 8.0);
        for tri in &t.triangles {
            let [a, b, c] = tri.map(|i| t.vertices[i as usize]);
            assert!(turn(&a, &b, &c) > 0.0, "{tri:?}");
        }
        // A ring: a counter-clockwise square around a clockwise one.
        let (mut ring_v, mut ring_f) = polygon(Vector::<2>::zeros(), 2.0, 4, false);
        let (hole_v, hole_f) = polygon(Vector::<2>::zeros(), 1.0, 4, true);
        ring_v.extend(hole_v);
        ring_f.extend(hole_f.iter().map(|i| i + 4));
        let ring = SurfaceMesh::new(ring_v, ring_f).unwrap();
        let t = tessellate(&Collider::from_surface(&ring, 0.25, m).unwrap()).unwrap();
        assert!(t.triangles.is_empty());
    }
}
