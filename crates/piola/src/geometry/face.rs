//! The faces of a closed surface, per dimension: a face is a triangle in 3D
//! and a segment in 2D. What depends on the dimension — whether two faces
//! intersect, the corner angle that weights a vertex's pseudo-normal —
//! lives in the two [`SurfaceSpatial`] implementations; the nearest point
//! on a face and its feature (corner, edge, interior), which contact
//! detection needs too, in `Spatial::nearest_on_face`.

use crate::dim::{Dim, Spatial, Vector};

/// Where on a face its nearest point to a query lies. The feature decides
/// which pseudo-normal signs the distance (Bærentzen & Aanæs 2005).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// Corner `k` of the face.
    Vertex(usize),
    /// Edge `k` of a triangle, from corner `k` to corner `(k + 1) % 3`.
    Edge(usize),
    /// The open interior of the face.
    Face,
}

/// Dimension-specific geometry of surface faces (D corners per face);
/// whether two faces intersect is `Spatial::faces_intersect`.
pub trait SurfaceSpatial<const D: usize>: Spatial<D> {
    /// Weight of a face's normal in the pseudo-normal of its corner `k`:
    /// the corner angle in 3D (what makes the pseudo-normal sign exact),
    /// one in 2D (each vertex joins exactly two segments).
    fn corner_weight(c: &[Vector<D>], k: usize) -> f64;

    /// Area-weighted outward normal of a face (length = face measure).
    fn face_area_normal(c: &[Vector<D>]) -> Vector<D> {
        let mut edges = [Vector::<D>::zeros(); 2];
        for (e, p) in edges.iter_mut().zip(&c[1..]) {
            *e = p - c[0];
        }
        Self::facet_area_normal(&edges[..D - 1])
    }
}

/// `(b - a) x (c - a)` with the exact sign (Shewchuk's adaptive predicate):
/// nearly collinear points are not misjudged by rounding.
fn orient2(a: &Vector<2>, b: &Vector<2>, c: &Vector<2>) -> f64 {
    let p = |v: &Vector<2>| robust::Coord { x: v.x, y: v.y };
    robust::orient2d(p(a), p(b), p(c))
}

/// Whether closed segments `pq` and `rs` share a point (touching counts).
fn segments_intersect(p: &Vector<2>, q: &Vector<2>, r: &Vector<2>, s: &Vector<2>) -> bool {
    let (d1, d2) = (orient2(r, s, p), orient2(r, s, q));
    let (d3, d4) = (orient2(p, q, r), orient2(p, q, s));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    // Collinear cases: an endpoint on the other segment.
    let on = |a: &Vector<2>, b: &Vector<2>, x: &Vector<2>, d: f64| {
        d == 0.0
            && x.x >= a.x.min(b.x)
            && x.x <= a.x.max(b.x)
            && x.y >= a.y.min(b.y)
            && x.y <= a.y.max(b.y)
    };
    on(r, s, p, d1) || on(r, s, q, d2) || on(p, q, r, d3) || on(p, q, s, d4)
}

/// Nearest point of the segment `c[0] c[1]` to `x`, and its feature
/// (`Spatial::nearest_on_face` in 2D).
pub(crate) fn nearest_on_segment(x: &Vector<2>, c: &[Vector<2>]) -> (Vector<2>, Feature) {
    let e = c[1] - c[0];
    let t = (x - c[0]).dot(&e) / e.norm_squared();
    if t <= 0.0 {
        (c[0], Feature::Vertex(0))
    } else if t >= 1.0 {
        (c[1], Feature::Vertex(1))
    } else {
        (c[0] + t * e, Feature::Face)
    }
}

/// Whether two segments intersect anywhere except at the corners they share
/// (`Spatial::faces_intersect` in 2D).
pub(crate) fn segments_meet(a: &[Vector<2>], b: &[Vector<2>], shared: &[(usize, usize)]) -> bool {
    match shared {
        [] => segments_intersect(&a[0], &a[1], &b[0], &b[1]),
        // Neighbours along the polygon meet at their shared vertex; they
        // overlap only when they fold back onto each other.
        [(ka, kb)] => {
            let v = a[*ka];
            let (pa, pb) = (a[1 - ka] - v, b[1 - kb] - v);
            pa.perp(&pb) == 0.0 && pa.dot(&pb) > 0.0
        }
        _ => true,
    }
}

impl SurfaceSpatial<2> for Dim<2> {
    fn corner_weight(_c: &[Vector<2>], _k: usize) -> f64 {
        1.0
    }
}

/// `((b - a) x (c - a)) . (d - a)` with the exact sign (Shewchuk's
/// adaptive predicate, whose sign convention is the opposite): nearly
/// coplanar faces are not misjudged by rounding.
fn orient3(a: &Vector<3>, b: &Vector<3>, c: &Vector<3>, d: &Vector<3>) -> f64 {
    let p = |v: &Vector<3>| robust::Coord3D {
        x: v.x,
        y: v.y,
        z: v.z,
    };
    -robust::orient3d(p(a), p(b), p(c), p(d))
}

/// Drops the coordinate along which `n` is largest: the projection onto
/// the other two keeps a planar configuration non-degenerate.
fn project(n: &Vector<3>, p: &Vector<3>) -> Vector<2> {
    match n.abs().imax() {
        0 => Vector::<2>::new(p.y, p.z),
        1 => Vector::<2>::new(p.z, p.x),
        _ => Vector::<2>::new(p.x, p.y),
    }
}

/// Closed segment `pq` against closed triangle `t`, both in one plane.
fn segment_triangle_coplanar(p: &Vector<3>, q: &Vector<3>, t: &[Vector<3>]) -> bool {
    let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
    let (p, q) = (project(&n, p), project(&n, q));
    let t2: Vec<Vector<2>> = t.iter().map(|c| project(&n, c)).collect();
    let inside = |x: &Vector<2>| {
        let s: Vec<f64> = (0..3)
            .map(|k| orient2(&t2[k], &t2[(k + 1) % 3], x))
            .collect();
        s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0)
    };
    inside(&p) || inside(&q) || (0..3).any(|k| segments_intersect(&p, &q, &t2[k], &t2[(k + 1) % 3]))
}

/// Closed segment `pq` against closed triangle `t` (touching counts).
fn segment_triangle(p: &Vector<3>, q: &Vector<3>, t: &[Vector<3>]) -> bool {
    let (dp, dq) = (
        orient3(&t[0], &t[1], &t[2], p),
        orient3(&t[0], &t[1], &t[2], q),
    );
    if (dp > 0.0 && dq > 0.0) || (dp < 0.0 && dq < 0.0) {
        return false;
    }
    if dp == 0.0 && dq == 0.0 {
        return segment_triangle_coplanar(p, q, t);
    }
    // The segment crosses the plane: inside the triangle when the segment
    // passes on the same side of all three edges.
    let s: Vec<f64> = (0..3)
        .map(|k| orient3(p, q, &t[k], &t[(k + 1) % 3]))
        .collect();
    s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0)
}

/// Nearest point of the triangle `c` to `x`, and its feature
/// (`Spatial::nearest_on_face` in 3D).
pub(crate) fn nearest_on_triangle(x: &Vector<3>, c: &[Vector<3>]) -> (Vector<3>, Feature) {
    // Voronoi regions of the triangle's features, decided from the
    // projections of x onto the two edges at each corner.
    let (a, b, cc) = (c[0], c[1], c[2]);
    let (ab, ac) = (b - a, cc - a);
    let ap = x - a;
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = x - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = x - cc;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (cc, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (cc - b) * w, Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

/// Whether two triangles intersect anywhere except at the corners they
/// share (`Spatial::faces_intersect` in 3D).
pub(crate) fn triangles_meet(a: &[Vector<3>], b: &[Vector<3>], shared: &[(usize, usize)]) -> bool {
    let edge_hits = |s: &[Vector<3>], t: &[Vector<3>]| {
        (0..3).any(|k| segment_triangle(&s[k], &s[(k + 1) % 3], t))
    };
    match shared {
        [] => edge_hits(a, b) || edge_hits(b, a),
        // Two triangles meeting at one corner v meet along a segment
        // from v whose far end lies on the edge opposite v of one of them.
        [(ka, kb)] => {
            let (a1, a2) = (a[(ka + 1) % 3], a[(ka + 2) % 3]);
            let (b1, b2) = (b[(kb + 1) % 3], b[(kb + 2) % 3]);
            segment_triangle(&a1, &a2, b) || segment_triangle(&b1, &b2, a)
        }
        // Neighbours across an edge meet only along it, unless they are
        // folded flat onto each other (opposite unit normals).
        [_, _] => {
            let na = (a[1] - a[0]).cross(&(a[2] - a[0])).normalize();
            let nb = (b[1] - b[0]).cross(&(b[2] - b[0])).normalize();
            na.dot(&nb) <= -1.0 + 1e-12
        }
        _ => true,
    }
}

impl SurfaceSpatial<3> for Dim<3> {
    fn corner_weight(c: &[Vector<3>], k: usize) -> f64 {
        let (u, v) = (c[(k + 1) % 3] - c[k], c[(k + 2) % 3] - c[k]);
        u.cross(&v).norm().atan2(u.dot(&v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_point_features_of_a_triangle() {
        let t = [Vector::<3>::zeros(), Vector::<3>::x(), Vector::<3>::y()];
        let (p, f) = Dim::<3>::nearest_on_face(&Vector::<3>::new(0.2, 0.3, 1.0), &t);
        // Interior: the orthogonal projection (exact in binary for these values).
        assert_eq!(f, Feature::Face);
        assert!((p - Vector::<3>::new(0.2, 0.3, 0.0)).norm() < 1e-15);
        let (p, f) = Dim::<3>::nearest_on_face(&Vector::<3>::new(1.0, 1.0, 0.0), &t);
        assert_eq!(f, Feature::Edge(1));
        assert!((p - Vector::<3>::new(0.5, 0.5, 0.0)).norm() < 1e-15);
        let (_, f) = Dim::<3>::nearest_on_face(&Vector::<3>::new(-1.0, -1.0, 0.5), &t);
        assert_eq!(f, Feature::Vertex(0));
        let (p, f) = Dim::<3>::nearest_on_face(&Vector::<3>::new(0.5, -2.0, 0.0), &t);
        assert_eq!(f, Feature::Edge(0));
        assert!((p - Vector::<3>::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn triangle_intersections() {
        let t = [Vector::<3>::zeros(), Vector::<3>::x(), Vector::<3>::y()];
        let piercing = [
            Vector::<3>::new(0.2, 0.2, -1.0),
            Vector::<3>::new(0.2, 0.2, 1.0),
            Vector::<3>::new(2.0, 2.0, 0.5),
        ];
        assert!(Dim::<3>::faces_intersect(&t, &piercing, &[]));
        let above = piercing.map(|p| p + Vector::<3>::new(0.0, 0.0, 1.5));
        assert!(!Dim::<3>::faces_intersect(&t, &above, &[]));
        let coplanar = [
            Vector::<3>::new(0.1, 0.1, 0.0),
            Vector::<3>::new(0.3, 0.1, 0.0),
            Vector::<3>::new(0.1, 0.3, 0.0),
        ];
        assert!(Dim::<3>::faces_intersect(&t, &coplanar, &[]));
        // Sharing corner 0 and folding through the other triangle.
        let through = [
            Vector::<3>::zeros(),
            Vector::<3>::new(0.5, 0.3, -1.0),
            Vector::<3>::new(0.3, 0.5, 1.0),
        ];
        assert!(Dim::<3>::faces_intersect(&t, &through, &[(0, 0)]));
        let apart = [
            Vector::<3>::zeros(),
            Vector::<3>::new(-0.5, 0.3, -1.0),
            Vector::<3>::new(-0.3, 0.5, 1.0),
        ];
        assert!(!Dim::<3>::faces_intersect(&t, &apart, &[(0, 0)]));
    }

    #[test]
    fn nearly_coplanar_neighbours_do_not_intersect() {
        // Two faces of one flat side of a compressed box (coordinates off
        // the plane x = -0.05 by rounding only), sharing corner 0 of a and
        // corner 1 of b: with floating-point orientations their noise made
        // the pair intersect; the exact predicates see that it does not.
        let a = [
            Vector::<3>::new(-0.050000000000000024, 0.03227500000000004, -0.05),
            Vector::<3>::new(-0.05000000000000006, 0.007275000000000035, -0.05),
            Vector::<3>::new(-0.05000000000000003, 0.03227500000000004, -0.025),
        ];
        let b = [
            Vector::<3>::new(
                -0.04999999999999999,
                0.05727500000000004,
                -0.049999999999999996,
            ),
            a[0],
            Vector::<3>::new(
                -0.049999999999999996,
                0.05727500000000004,
                -0.024999999999999998,
            ),
        ];
        assert!(!Dim::<3>::faces_intersect(&a, &b, &[(0, 1)]));
    }

    #[test]
    fn segment_intersections() {
        let a = [Vector::<2>::zeros(), Vector::<2>::new(1.0, 1.0)];
        let b = [Vector::<2>::new(0.0, 1.0), Vector::<2>::new(1.0, 0.0)];
        assert!(Dim::<2>::faces_intersect(&a, &b, &[]));
        let c = [Vector::<2>::new(2.0, 0.0), Vector::<2>::new(3.0, 1.0)];
        assert!(!Dim::<2>::faces_intersect(&a, &c, &[]));
        // Folded back along itself from the shared vertex.
        let fold = [Vector::<2>::new(1.0, 1.0), Vector::<2>::new(0.5, 0.5)];
        assert!(Dim::<2>::faces_intersect(&a, &fold, &[(1, 0)]));
        let turn = [Vector::<2>::new(1.0, 1.0), Vector::<2>::new(2.0, 0.5)];
        assert!(!Dim::<2>::faces_intersect(&a, &turn, &[(1, 0)]));
    }
}
