//! What a rigid body collides with: its shape's signed distance field in
//! object space and the sample points on its surface that are tested
//! against the other bodies' fields (Guendelman, Bridson & Fedkiw 2003).
//!
//! A sample is an *inflated* point: a centre and a radius. The distance
//! from a ball of radius `r` centred at `c` to any set is `phi(c) - r`
//! exactly, so a ball needs one sample and collides exactly; a capsule is a
//! row of such balls along its segment. Box and cylinder samples sit on the
//! shape shrunk by a small rounding radius `eta` and carry radius `eta`: the
//! body collides as the same shape with its edges rounded by `eta`. Without
//! the rounding, two equal boxes stacked exactly on top of each other put
//! every corner of the upper box on an edge of the lower one, where the
//! nearest face (and so the normal) is ambiguous; with it the normal is the
//! face normal for any lateral misalignment below `eta`.

use std::sync::Arc;

use crate::dim::{Dim, Vector};
use crate::error::{PiolaError, Result};
use crate::geometry::{Aabb, SdfGrid, Shape, SignedDistance, SurfaceMesh, SurfaceSpatial};

use super::material::ContactMaterial;

/// Rounding radius of boxes and cylinders as a fraction of their smallest
/// half extent (2% rounds the edges of a 0.5 m cube by 5 mm).
pub const EDGE_ROUNDING: f64 = 0.02;

/// An inflated sample point in object space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionSample<const D: usize> {
    pub point: Vector<D>,
    pub radius: f64,
}

/// A sample on the straight segment between two other samples of the same
/// body, at `point = (1 - t) ends[0] + t ends[1]` (a lattice point of a box
/// between the two ends of its lattice line). Against a flat face the gap
/// is linear along the segment, so when both ends are in contact the
/// sample's contact is implied by theirs and adds only solver work.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleSpan {
    pub ends: [u32; 2],
    pub t: f64,
}

/// The spans of every sample, flat: those of sample `i` are
/// `spans[offsets[i]..offsets[i + 1]]`; no offsets when the collider has
/// no spans (balls, capsules, cylinders, meshes).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampleSpans {
    offsets: Vec<u32>,
    spans: Vec<SampleSpan>,
}

impl SampleSpans {
    /// The spans sample `i` lies on (empty for a corner).
    #[inline]
    pub fn of(&self, i: usize) -> &[SampleSpan] {
        match self.offsets.get(i..i + 2) {
            Some(&[start, end]) => &self.spans[start as usize..end as usize],
            _ => &[],
        }
    }
}

/// The signed distance field of a collider: analytic for a primitive, a
/// grid sampled from a closed surface mesh otherwise (shared, since a scene
/// may hold many copies of one mesh).
#[derive(Debug, Clone, PartialEq)]
pub enum ColliderGeometry<const D: usize> {
    Primitive(Shape<D>),
    Grid(Arc<SdfGrid<D>>),
}

/// Collision geometry of one rigid body, in its object space (centre of
/// mass at the origin).
#[derive(Debug, Clone, PartialEq)]
pub struct Collider<const D: usize> {
    pub geometry: ColliderGeometry<D>,
    pub samples: Vec<CollisionSample<D>>,
    /// Which samples lie between which others (see [`SampleSpan`]).
    pub spans: SampleSpans,
    /// Radius about the object origin of a ball that holds every sample
    /// with its inflation (infinite for a half-space).
    pub bounding_radius: f64,
    /// Object-space box around every sample with its inflation (the broad
    /// phase turns it into a world box; tighter than the ball for long or
    /// flat bodies). Unused for a half-space.
    pub local_bounds: Aabb<D>,
    /// True when the samples are the shape itself (a ball's centre), so the
    /// pair test against another body needs only these samples.
    pub exact_samples: bool,
    pub material: ContactMaterial,
    /// The closed surface a grid collider was sampled from (object space),
    /// kept for the outputs and pictures, which draw it; `None` for a primitive.
    pub surface: Option<Arc<SurfaceMesh<D>>>,
}

impl<const D: usize> Collider<D> {
    /// Collision geometry of a primitive with surface samples no farther
    /// apart than half the shape's smallest dimension (a cube gets its
    /// corners, edge midpoints and face centres; a long box or capsule gets
    /// more along its length).
    pub fn new(shape: Shape<D>, material: ContactMaterial) -> Result<Self> {
        shape.validate()?;
        material.validate()?;
        let lattice = sample_lattice_size(&shape);
        if !(0.0..=MAX_SAMPLE_LATTICE).contains(&lattice) {
            return Err(PiolaError::InvalidInput(format!(
                "{shape:?}: too elongated for contact: its surface samples, spaced by its smallest dimension, would number {lattice:.3e} (at most {MAX_SAMPLE_LATTICE:.0e}); use a mesh collider or split it"
            )));
        }
        let (samples, spans) = primitive_samples(&shape);
        let bounding_radius = match shape {
            Shape::HalfSpace { .. } => f64::INFINITY,
            _ => samples
                .iter()
                .map(|s| s.point.norm() + s.radius)
                .fold(0.0, f64::max),
        };
        if samples.is_empty() && !matches!(shape, Shape::HalfSpace { .. }) {
            return Err(PiolaError::InvalidInput(format!(
                "collider {shape:?} has no surface samples"
            )));
        }
        Ok(Self {
            exact_samples: matches!(shape, Shape::Ball { .. }),
            geometry: ColliderGeometry::Primitive(shape),
            local_bounds: sample_bounds(&samples),
            samples,
            spans,
            bounding_radius,
            material,
            surface: None,
        })
    }

    /// Collision geometry of a closed surface mesh given in object space
    /// (for a dynamic body: centred on its centre of mass), so non-convex
    /// bodies collide with no convex decomposition. The signed distance is
    /// sampled on a grid of spacing `resolution` around the surface (exact
    /// query by the mesh, trilinear read-back); the samples are the mesh
    /// vertices plus points along every edge no farther apart than
    /// `2 resolution`, so a long edge cannot pass through a small body.
    pub fn from_surface(
        surface: &SurfaceMesh<D>,
        resolution: f64,
        material: ContactMaterial,
    ) -> Result<Self>
    where
        Dim<D>: SurfaceSpatial<D>,
    {
        material.validate()?;
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(PiolaError::InvalidInput(format!(
                "mesh collider: resolution {resolution} must be a positive finite length"
            )));
        }
        let grid = SdfGrid::from_surface(surface, resolution, 3.0 * resolution)?;
        let samples = surface_samples(surface, 2.0 * resolution);
        let bounding_radius = samples.iter().map(|s| s.point.norm()).fold(0.0, f64::max);
        Ok(Self {
            geometry: ColliderGeometry::Grid(Arc::new(grid)),
            local_bounds: sample_bounds(&samples),
            samples,
            spans: SampleSpans::default(),
            bounding_radius,
            exact_samples: false,
            material,
            surface: Some(Arc::new(surface.clone())),
        })
    }

    /// Signed distance and outward normal at an object-space point.
    #[inline]
    pub fn signed_distance(&self, x: &Vector<D>) -> SignedDistance<D> {
        match &self.geometry {
            ColliderGeometry::Primitive(shape) => shape.signed_distance(x),
            ColliderGeometry::Grid(grid) => grid.signed_distance(x),
        }
    }

    /// World box of the collider at position `x` and rotation `r`:
    /// `R c + x +- |R| h` for the local box with centre c and half size h.
    pub fn world_bounds(&self, x: &Vector<D>, r: &crate::dim::Matrix<D>) -> Aabb<D> {
        let centre = r * (self.local_bounds.min + self.local_bounds.max) * 0.5 + x;
        let half = r.abs() * (self.local_bounds.max - self.local_bounds.min) * 0.5;
        Aabb {
            min: centre - half,
            max: centre + half,
        }
    }

    /// True for an unbounded shape (a half-space): it has no samples and no
    /// bounding box, and only other bodies' samples are tested against it.
    pub fn is_unbounded(&self) -> bool {
        !self.bounding_radius.is_finite()
    }
}

/// The object-space box around the samples and their inflation (empty
/// for no samples).
fn sample_bounds<const D: usize>(samples: &[CollisionSample<D>]) -> Aabb<D> {
    samples.iter().fold(
        Aabb {
            min: Vector::<D>::repeat(f64::INFINITY),
            max: Vector::<D>::repeat(f64::NEG_INFINITY),
        },
        |b, s| Aabb {
            min: b.min.inf(&s.point.add_scalar(-s.radius)),
            max: b.max.sup(&s.point.add_scalar(s.radius)),
        },
    )
}

/// The vertices of a surface and points along its edges (every pair of
/// vertices of a face; deduplicated) at most `spacing` apart.
fn surface_samples<const D: usize>(
    surface: &SurfaceMesh<D>,
    spacing: f64,
) -> Vec<CollisionSample<D>>
where
    Dim<D>: SurfaceSpatial<D>,
{
    let vertices = surface.vertices();
    let mut samples: Vec<CollisionSample<D>> = vertices
        .iter()
        .map(|&point| CollisionSample { point, radius: 0.0 })
        .collect();
    let mut edges = Vec::new();
    for f in 0..surface.face_count() {
        let face = surface.face(f);
        for i in 0..face.len() {
            for j in i + 1..face.len() {
                edges.push((face[i].min(face[j]), face[i].max(face[j])));
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    for (i, j) in edges {
        let (a, b) = (vertices[i as usize], vertices[j as usize]);
        let n = count((b - a).norm(), spacing);
        for k in 1..n - 1 {
            let t = k as f64 / (n - 1) as f64;
            samples.push(CollisionSample {
                point: a + (b - a) * t,
                radius: 0.0,
            });
        }
    }
    samples
}

/// Points `lo + (hi - lo) k / (n - 1)`, `k = 0..n`.
fn lattice(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
}

/// Number of lattice points that keeps neighbours within `spacing` over `length`.
/// Most lattice points a primitive's samples are chosen from.
const MAX_SAMPLE_LATTICE: f64 = 1e6;

/// The lattice points [`primitive_samples`] walks (as a float: it may not
/// fit a count), from the same spacings.
fn sample_lattice_size<const D: usize>(shape: &Shape<D>) -> f64 {
    let points = |length: f64, spacing: f64| (length / spacing).ceil() + 1.0;
    match *shape {
        Shape::Box { half_extents } => {
            let inner = half_extents.map(|h| h - EDGE_ROUNDING * half_extents.min());
            inner
                .iter()
                .map(|&h| points(2.0 * h, inner.min()))
                .product()
        }
        Shape::Capsule {
            radius,
            half_length,
        } => points(2.0 * half_length, radius),
        Shape::Cylinder {
            radius,
            half_length,
        } => points(2.0 * half_length, 2.0 * radius) * 13.0,
        _ => 1.0,
    }
}

fn count(length: f64, spacing: f64) -> usize {
    ((length / spacing).ceil() as usize + 1).max(2)
}

fn primitive_samples<const D: usize>(shape: &Shape<D>) -> (Vec<CollisionSample<D>>, SampleSpans) {
    let samples = match *shape {
        Shape::HalfSpace { .. } => Vec::new(),
        Shape::Ball { radius } => vec![CollisionSample {
            point: Vector::<D>::zeros(),
            radius,
        }],
        Shape::Box { half_extents } => return box_boundary_samples(&half_extents),
        Shape::Capsule {
            radius,
            half_length,
        } => {
            let n = count(2.0 * half_length, radius);
            lattice(-half_length, half_length, n)
                .map(|z| {
                    let mut point = Vector::<D>::zeros();
                    point[D - 1] = z;
                    CollisionSample { point, radius }
                })
                .collect()
        }
        Shape::Cylinder {
            radius,
            half_length,
        } => cylinder_samples(radius, half_length),
    };
    (samples, SampleSpans::default())
}

/// The lattice points on the boundary of the box shrunk by the rounding
/// radius, each inflated by that radius, at most half the smallest edge
/// apart: a cube gets its corners, edge midpoints and face centres. The
/// edge midpoints matter: a cube turned about the vertical on an equal cube
/// (45 degrees, say) has every corner overhanging the face below and is
/// carried only where the edges cross, and a point at distance `h` from
/// the centre of a square of half size `h` is inside it at any turn. The
/// face centres carry a box standing on a post narrower than its face.
/// Every sample that is not a corner lies on the lattice lines through it
/// along the axes where it is not at an extreme; their end points are its
/// [`SampleSpan`]s. Generic over the dimension: a multi-index walks the
/// `n_0 x ... x n_{D-1}` lattice and keeps the points with at least one
/// coordinate at an extreme.
fn box_boundary_samples<const D: usize>(
    half_extents: &Vector<D>,
) -> (Vec<CollisionSample<D>>, SampleSpans) {
    let eta = EDGE_ROUNDING * half_extents.min();
    let inner = half_extents.map(|h| h - eta);
    let spacing = inner.min();
    let counts: [usize; D] = std::array::from_fn(|k| count(2.0 * inner[k], spacing));
    let total: usize = counts.iter().product();
    let multi_index = |flat: usize| -> [usize; D] {
        let mut rest = flat;
        std::array::from_fn(|k| {
            let index = rest % counts[k];
            rest /= counts[k];
            index
        })
    };
    let flat_index = |index: &[usize; D]| -> usize {
        (0..D).rev().fold(0, |flat, k| flat * counts[k] + index[k])
    };
    let is_extreme = |index: &[usize; D], k: usize| index[k] == 0 || index[k] == counts[k] - 1;
    // Lattice point -> sample number, for the boundary points.
    let mut sample_of = vec![u32::MAX; total];
    let mut samples = Vec::new();
    for (flat, slot) in sample_of.iter_mut().enumerate() {
        let index = multi_index(flat);
        if (0..D).any(|k| is_extreme(&index, k)) {
            let point = Vector::<D>::from_fn(|k, _| {
                -inner[k] + 2.0 * inner[k] * index[k] as f64 / (counts[k] - 1) as f64
            });
            *slot = samples.len() as u32;
            samples.push(CollisionSample { point, radius: eta });
        }
    }
    let mut spans = SampleSpans {
        offsets: vec![0],
        spans: Vec::new(),
    };
    for flat in (0..total).filter(|&f| sample_of[f] != u32::MAX) {
        let index = multi_index(flat);
        for k in (0..D).filter(|&k| !is_extreme(&index, k)) {
            let end = |at: usize| {
                let mut e = index;
                e[k] = at;
                sample_of[flat_index(&e)]
            };
            spans.spans.push(SampleSpan {
                ends: [end(0), end(counts[k] - 1)],
                t: index[k] as f64 / (counts[k] - 1) as f64,
            });
        }
        spans.offsets.push(spans.spans.len() as u32);
    }
    (samples, spans)
}

/// Rings on the rims of the rounded cylinder (axis along z), and
/// intermediate rings when it is longer than its diameter.
fn cylinder_samples<const D: usize>(radius: f64, half_length: f64) -> Vec<CollisionSample<D>> {
    let eta = EDGE_ROUNDING * radius.min(half_length);
    let (r, h) = (radius - eta, half_length - eta);
    let around = ((std::f64::consts::TAU * r / (0.5 * r)).ceil() as usize).max(8);
    let rings = count(2.0 * h, 2.0 * r);
    let mut samples = Vec::new();
    for z in lattice(-h, h, rings) {
        for k in 0..around {
            let angle = std::f64::consts::TAU * k as f64 / around as f64;
            let mut point = Vector::<D>::zeros();
            point[0] = r * angle.cos();
            point[1] = r * angle.sin();
            point[D - 1] = z;
            samples.push(CollisionSample { point, radius: eta });
        }
    }
    // The centres of the end faces, so a cylinder standing on a post or an
    // edge narrower than its radius still touches it.
    for z in [-h, h] {
        let mut point = Vector::<D>::zeros();
        point[D - 1] = z;
        samples.push(CollisionSample { point, radius: eta });
    }
    samples
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sample's inflated ball touches the shape's surface from
    /// inside: `phi(centre) + radius` is zero (to rounding) for the
    /// outermost samples and never positive.
    fn samples_lie_on_surface<const D: usize>(shape: Shape<D>) {
        let c = Collider::new(shape, ContactMaterial::default()).unwrap();
        assert!(!c.samples.is_empty());
        for s in &c.samples {
            let phi = c.signed_distance(&s.point).distance + s.radius;
            // The rounding makes edge samples sit exactly eta inside the
            // faces they are next to: phi + radius = 0 up to rounding.
            assert!(phi <= 1e-12, "{shape:?}: sample {s:?} outside by {phi}");
        }
        let on_surface = c
            .samples
            .iter()
            .filter(|s| (c.signed_distance(&s.point).distance + s.radius).abs() < 1e-12)
            .count();
        assert!(on_surface > 0);
    }

    #[test]
    fn primitive_samples_are_on_the_surface() {
        samples_lie_on_surface(Shape::<3>::Box {
            half_extents: Vector::<3>::new(0.25, 0.25, 0.25),
        });
        samples_lie_on_surface(Shape::<3>::Box {
            half_extents: Vector::<3>::new(2.0, 0.25, 0.5),
        });
        samples_lie_on_surface(Shape::<2>::Box {
            half_extents: Vector::<2>::new(1.0, 0.2),
        });
        samples_lie_on_surface(Shape::<3>::Ball { radius: 0.3 });
        samples_lie_on_surface(Shape::<3>::Capsule {
            radius: 0.1,
            half_length: 0.5,
        });
        samples_lie_on_surface(Shape::<3>::Cylinder {
            radius: 0.3,
            half_length: 0.6,
        });
    }

    #[test]
    fn a_cube_is_sampled_at_corners_edge_midpoints_and_face_centres() {
        let h = 0.25;
        let c = Collider::new(
            Shape::<3>::Box {
                half_extents: Vector::<3>::repeat(h),
            },
            ContactMaterial::default(),
        )
        .unwrap();
        // 3 x 3 x 3 lattice minus its centre: 8 + 12 + 6.
        assert_eq!(c.samples.len(), 26);
        // Rounded corners: bounding radius sqrt(3) (h - eta) + eta.
        let eta = EDGE_ROUNDING * h;
        let expected = 3f64.sqrt() * (h - eta) + eta;
        assert!((c.bounding_radius - expected).abs() < 1e-15);
        // A 2D rectangle 10 x 1 gets corners plus points along its long
        // sides no farther apart than half its short side.
        let r = Collider::new(
            Shape::<2>::Box {
                half_extents: Vector::<2>::new(5.0, 0.5),
            },
            ContactMaterial::default(),
        )
        .unwrap();
        let mut top: Vec<f64> = r
            .samples
            .iter()
            .filter(|s| s.point.y > 0.0)
            .map(|s| s.point.x)
            .collect();
        top.sort_by(f64::total_cmp);
        let widest = top.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        assert!(widest <= 0.5, "gap {widest}");
    }

    /// Every span's sample is the stated interpolation of its ends, both
    /// ends are samples, and only corners have no span.
    #[test]
    fn box_spans_interpolate_their_ends() {
        for half_extents in [
            Vector::<3>::new(0.25, 0.25, 0.25),
            Vector::<3>::new(2.0, 0.25, 0.5),
        ] {
            let c = Collider::new(Shape::<3>::Box { half_extents }, ContactMaterial::default())
                .unwrap();
            let inner_corner = |p: &Vector<3>| {
                (0..3).all(|k| (p[k].abs() - (half_extents[k] - c.samples[0].radius)).abs() < 1e-12)
            };
            for (i, s) in c.samples.iter().enumerate() {
                let spans = c.spans.of(i);
                assert_eq!(spans.is_empty(), inner_corner(&s.point), "sample {s:?}");
                for span in spans {
                    let [a, b] = span.ends.map(|e| c.samples[e as usize].point);
                    let between = a * (1.0 - span.t) + b * span.t;
                    assert!((between - s.point).norm() < 1e-12, "{s:?} {span:?}");
                    assert!(span.t > 0.0 && span.t < 1.0);
                }
            }
        }
    }

    #[test]
    fn half_space_is_unbounded_and_sampleless() {
        let c = Collider::new(
            Shape::<3>::HalfSpace {
                normal: Vector::<3>::z(),
                offset: 0.0,
            },
            ContactMaterial::default(),
        )
        .unwrap();
        assert!(c.is_unbounded());
        assert!(c.samples.is_empty());
    }
}
