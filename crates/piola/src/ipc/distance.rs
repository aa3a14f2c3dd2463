//! Squared distances between contact primitives, with closed-form gradients
//! and Hessians (Li et al. 2020, IPC, section 4 and supplement A).
//!
//! A pair is four points: point–triangle `[p, t0, t1, t2]` and edge–edge
//! `[a0, a1, b0, b1]` in 3D, point–edge `[p, e0, e1, -]` in 2D (the fourth
//! point unused). Which closed form gives the distance depends on where the
//! closest points lie (a [`DistanceForm`]); every form is a function of two
//! or three difference vectors, differentiated here and lifted to the four
//! points by [`Local::lift`]. All distances are squared, as in IPC.

use super::local::Local;
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::geometry::Feature;

/// The closed form of a pair's squared distance; each index pair `(a, b)`
/// names the difference vector `x_a - x_b` of the pair's points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DistanceForm {
    /// `|w|^2`.
    PointPoint([(usize, usize); 1]),
    /// `|w|^2 - (w.u)^2 / |u|^2` over `[w, u]`: a point `w` from a line along `u`.
    PointLine([(usize, usize); 2]),
    /// `(w.(u x v))^2 / |u x v|^2` over `[u, v, w]` (3D): a point from the
    /// plane spanned by `u` and `v`, or the line–line distance.
    Plane([(usize, usize); 3]),
}

/// What a contact pair is: a point against a face (triangle in 3D, segment
/// in 2D; points `[p, f0, .., f_{D-1}]`) or two edges (3D, `[a0, a1, b0, b1]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PairKind {
    PointFace,
    EdgeEdge,
}

impl PairKind {
    /// How many of the four points the pair uses in dimension D.
    pub fn point_count(self, d: usize) -> usize {
        match self {
            PairKind::PointFace => d + 1,
            PairKind::EdgeEdge => 4,
        }
    }

    /// How many of the used points belong to the first primitive.
    pub fn first_side(self) -> usize {
        match self {
            PairKind::PointFace => 1,
            PairKind::EdgeEdge => 2,
        }
    }

    /// The closed form of the pair's squared distance at `x`.
    pub fn form<const D: usize>(self, x: &[Vector<D>; 4]) -> DistanceForm
    where
        Dim<D>: Spatial<D>,
    {
        match self {
            PairKind::PointFace => point_face_form(x),
            PairKind::EdgeEdge => edge_edge_form(&x.map(|p| to3(&p))),
        }
    }

    /// The pair's squared distance at `x`.
    pub fn distance_squared<const D: usize>(self, x: &[Vector<D>; 4]) -> f64
    where
        Dim<D>: Spatial<D>,
    {
        distance_squared(&self.form(x), x)
    }
}

/// Edges whose `|u x v|^2` is below this fraction of `|u|^2 |v|^2` are
/// parallel: the line–line form is undefined and the point–edge forms apply.
const PARALLEL: f64 = 1e-20;

/// `|w|^2`.
pub fn point_point<const D: usize>(w: &Vector<D>) -> Local<D, 1> {
    Local {
        value: w.norm_squared(),
        gradient: [w * 2.0],
        hessian: [[Matrix::<D>::identity() * 2.0]],
    }
}

/// `f = |w|^2 - s^2/q`, `s = w.u`, `q = u.u`: the squared distance from
/// `w` to the line through the origin along `u` (any dimension), evaluated
/// as `|w - (s/q) u|^2`: the difference form loses `|w|^2/f` of its
/// precision (1e-6 relative for a point 1.6 um from a 0.3 m segment, where
/// the barrier's derivatives at that distance stalled Newton at a relative
/// residual of 3.5e-6), the rejection only `|w|/sqrt(f)`.
pub fn point_line<const D: usize>(w: &Vector<D>, u: &Vector<D>) -> Local<D, 2> {
    let (s, q) = (w.dot(u), u.norm_squared());
    let (r, r2) = (s / q, s * s / (q * q));
    let i = Matrix::<D>::identity();
    let (wu, uw) = (w * u.transpose(), u * w.transpose());
    // d/du of -2 s u / q = -2/q (u w^T + s I) + 4 s / q^2 u u^T.
    let h_wu = (uw + i * s) * (-2.0 / q) + u * u.transpose() * (4.0 * s / (q * q));
    Local {
        value: (w - u * r).norm_squared(),
        gradient: [w * 2.0 - u * (2.0 * r), w * (-2.0 * r) + u * (2.0 * r2)],
        hessian: [
            [i * 2.0 - u * u.transpose() * (2.0 / q), h_wu],
            [
                h_wu.transpose(),
                w * w.transpose() * (-2.0 / q) + (wu + uw) * (4.0 * r / q) + i * (2.0 * r2)
                    - u * u.transpose() * (8.0 * r2 / q),
            ],
        ],
    }
}

fn skew(a: &Vector<3>) -> Matrix<3> {
    Matrix::<3>::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `h = |u x v|^2 = |u|^2 |v|^2 - (u.v)^2` over `[u, v]` (3D): the edge–edge
/// mollifier's argument and the denominator of the plane form.
pub fn cross_squared(u: &Vector<3>, v: &Vector<3>) -> Local<3, 2> {
    let (uu, vv, uv) = (u.norm_squared(), v.norm_squared(), u.dot(v));
    let i = Matrix::<3>::identity();
    let h_uv = (u * v.transpose() * 2.0 - v * u.transpose() - i * uv) * 2.0;
    Local {
        value: u.cross(v).norm_squared(),
        gradient: [(u * vv - v * uv) * 2.0, (v * uu - u * uv) * 2.0],
        hessian: [
            [(i * vv - v * v.transpose()) * 2.0, h_uv],
            [h_uv.transpose(), (i * uu - u * u.transpose()) * 2.0],
        ],
    }
}

/// `f = g^2 / h` over `[u, v, w]` with `g = w.(u x v)`, `h = |u x v|^2`:
/// the squared distance from `w` to the plane spanned by `u` and `v` (3D).
pub fn plane(u: &Vector<3>, v: &Vector<3>, w: &Vector<3>) -> Local<3, 3> {
    // The triple product g is trilinear: its Hessian blocks are skew matrices.
    let g = Local::<3, 3> {
        value: w.dot(&u.cross(v)),
        gradient: [v.cross(w), w.cross(u), u.cross(v)],
        hessian: [
            [Matrix::<3>::zeros(), -skew(w), skew(v)],
            [skew(w), Matrix::<3>::zeros(), -skew(u)],
            [-skew(v), skew(u), Matrix::<3>::zeros()],
        ],
    };
    let h2 = cross_squared(u, v);
    let mut h = Local::<3, 3>::zero();
    h.value = h2.value;
    for a in 0..2 {
        h.gradient[a] = h2.gradient[a];
        for b in 0..2 {
            h.hessian[a][b] = h2.hessian[a][b];
        }
    }
    // g^2 / h = g^2 * (1/h): compose each factor, then the product rule.
    let hv = h.value;
    let inv_h = h.compose(1.0 / hv, -1.0 / (hv * hv), 2.0 / (hv * hv * hv));
    let g_squared = g.compose(g.value * g.value, 2.0 * g.value, 2.0);
    g_squared.product(&inv_h)
}

/// The distance form of the closest points of point `x[0]` and face
/// `x[1..=D]` (a triangle in 3D, a segment in 2D).
pub fn point_face_form<const D: usize>(x: &[Vector<D>; 4]) -> DistanceForm
where
    Dim<D>: Spatial<D>,
{
    match <Dim<D> as crate::dim::Spatial<D>>::nearest_on_face(&x[0], &x[1..=D]).1 {
        Feature::Vertex(k) => DistanceForm::PointPoint([(0, k + 1)]),
        Feature::Edge(k) => {
            let (a, b) = (k + 1, (k + 1) % D + 1);
            DistanceForm::PointLine([(0, a), (b, a)])
        }
        Feature::Face if D == 2 => DistanceForm::PointLine([(0, 1), (2, 1)]),
        Feature::Face => DistanceForm::Plane([(2, 1), (3, 1), (0, 1)]),
    }
}

/// The distance form of the closest points of segments `x[0]x[1]` and
/// `x[2]x[3]` (3D). When the closest points of the two lines lie inside
/// both segments, the line–line form; otherwise the distance is attained
/// with an end point of one segment, and it is the nearest of the four
/// point–segment distances. Parallel edges, whose line–line form is
/// undefined, take the nearest point–segment distance too.
pub fn edge_edge_form(x: &[Vector<3>; 4]) -> DistanceForm {
    let (u, v, r) = (x[1] - x[0], x[3] - x[2], x[0] - x[2]);
    let (a, e, b) = (u.norm_squared(), v.norm_squared(), u.dot(&v));
    let (c, f) = (u.dot(&r), v.dot(&r));
    let denom = a * e - b * b;
    if u.cross(&v).norm_squared() >= PARALLEL * a * e {
        // Closest points of the lines: x0 + s u and x2 + t v.
        let s = (b * f - c * e) / denom;
        let t = (a * f - b * c) / denom;
        if s > 0.0 && s < 1.0 && t > 0.0 && t < 1.0 {
            return DistanceForm::Plane([(1, 0), (3, 2), (2, 0)]);
        }
    }
    [(0, 2, 3), (1, 2, 3), (2, 0, 1), (3, 0, 1)]
        .map(|(p, e0, e1)| point_segment_form(x, p, e0, e1))
        .into_iter()
        .map(|form| (distance_squared(&form, x), form))
        .fold(
            (f64::INFINITY, DistanceForm::PointPoint([(0, 2)])),
            |best, c| {
                if c.0 < best.0 {
                    c
                } else {
                    best
                }
            },
        )
        .1
}

/// The form of point `x[p]` against segment `x[e0] x[e1]`.
fn point_segment_form<const D: usize>(
    x: &[Vector<D>; 4],
    p: usize,
    e0: usize,
    e1: usize,
) -> DistanceForm {
    let u = x[e1] - x[e0];
    let t = (x[p] - x[e0]).dot(&u);
    if t <= 0.0 {
        DistanceForm::PointPoint([(p, e0)])
    } else if t >= u.norm_squared() {
        DistanceForm::PointPoint([(p, e1)])
    } else {
        DistanceForm::PointLine([(p, e0), (e1, e0)])
    }
}

fn to3<const D: usize>(v: &Vector<D>) -> Vector<3> {
    Vector::<3>::from_fn(|i, _| v[i])
}

/// The squared distance of form `form` over the pair's points.
pub fn distance_squared<const D: usize>(form: &DistanceForm, x: &[Vector<D>; 4]) -> f64 {
    let d = |(a, b): (usize, usize)| x[a] - x[b];
    match *form {
        DistanceForm::PointPoint([w]) => d(w).norm_squared(),
        DistanceForm::PointLine([w, u]) => {
            // The rejection of w from u, as in `point_line`.
            let (w, u) = (d(w), d(u));
            (w - u * (w.dot(&u) / u.norm_squared())).norm_squared()
        }
        DistanceForm::Plane([u, v, w]) => {
            let n = to3(&d(u)).cross(&to3(&d(v)));
            n.dot(&to3(&d(w))).powi(2) / n.norm_squared()
        }
    }
}

/// The squared distance of form `form` with its gradient and Hessian with
/// respect to the pair's four points.
pub fn distance_squared_derivatives<const D: usize>(
    form: &DistanceForm,
    x: &[Vector<D>; 4],
) -> Local<D, 4> {
    let d = |(a, b): (usize, usize)| x[a] - x[b];
    match form {
        DistanceForm::PointPoint(diffs) => point_point(&d(diffs[0])).lift(diffs),
        DistanceForm::PointLine(diffs) => point_line(&d(diffs[0]), &d(diffs[1])).lift(diffs),
        DistanceForm::Plane(diffs) => {
            let f = plane(&to3(&d(diffs[0])), &to3(&d(diffs[1])), &to3(&d(diffs[2])));
            from3(&f).lift(diffs)
        }
    }
}

/// The weights `w` with `sum_a w_a x_a` the vector between the closest
/// points of the pair at `x` (length the distance of `form`): the point
/// minus its nearest point on the line or plane of the form. Friction
/// measures the pair's relative sliding with them.
pub fn closest_vector_weights<const D: usize>(form: &DistanceForm, x: &[Vector<D>; 4]) -> [f64; 4] {
    let mut w = [0.0; 4];
    let mut add = |(a, b): (usize, usize), c: f64| {
        w[a] += c;
        w[b] -= c;
    };
    let d = |(a, b): (usize, usize)| x[a] - x[b];
    match *form {
        DistanceForm::PointPoint([p]) => add(p, 1.0),
        DistanceForm::PointLine([p, u]) => {
            let (wv, uv) = (d(p), d(u));
            add(p, 1.0);
            add(u, -wv.dot(&uv) / uv.norm_squared());
        }
        DistanceForm::Plane([u, v, p]) => {
            // The projection of w onto span(u, v) is alpha u + beta v (Gram system).
            let (uv, vv, wv) = (d(u), d(v), d(p));
            let (a, b, c) = (uv.norm_squared(), uv.dot(&vv), vv.norm_squared());
            let (r, s) = (wv.dot(&uv), wv.dot(&vv));
            let det = a * c - b * b;
            add(p, 1.0);
            add(u, -(c * r - b * s) / det);
            add(v, -(a * s - b * r) / det);
        }
    }
    w
}

/// A 3D local function as one of dimension D (only called with D = 3).
pub(crate) fn from3<const D: usize, const N: usize>(f: &Local<3, N>) -> Local<D, N> {
    debug_assert_eq!(D, 3);
    let mut out = Local::<D, N>::zero();
    out.value = f.value;
    for a in 0..N {
        out.gradient[a] = Vector::<D>::from_fn(|i, _| f.gradient[a][i]);
        for b in 0..N {
            out.hessian[a][b] = Matrix::<D>::from_fn(|i, j| f.hessian[a][b][(i, j)]);
        }
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small deterministic generator (xorshift) for random pairs.
    pub(crate) struct Rng(pub u64);
    impl Rng {
        pub fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        pub fn point<const D: usize>(&mut self) -> Vector<D> {
            Vector::<D>::from_fn(|_, _| 2.0 * self.uniform() - 1.0)
        }
    }

    /// Checks the gradient and Hessian of `form` at `x` by central
    /// differences of the value and of the gradient.
    fn check_derivatives<const D: usize>(form: &DistanceForm, x: &[Vector<D>; 4]) {
        let f = distance_squared_derivatives(form, x);
        assert!((f.value - distance_squared(form, x)).abs() <= 1e-14 * (1.0 + f.value));
        let h = 1e-6;
        for a in 0..4 {
            for i in 0..D {
                let (mut xp, mut xm) = (*x, *x);
                xp[a][i] += h;
                xm[a][i] -= h;
                let (fp, fm) = (
                    distance_squared_derivatives(form, &xp),
                    distance_squared_derivatives(form, &xm),
                );
                // Coordinates are O(1): central differences with h = 1e-6 are
                // accurate to ~1e-12 (truncation) + 1e-10 (rounding) of the
                // scale of the derivatives, which is O(1) away from parallel.
                let fd = (fp.value - fm.value) / (2.0 * h);
                assert!(
                    (fd - f.gradient[a][i]).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{form:?} grad ({a},{i}): fd {fd} vs {}",
                    f.gradient[a][i]
                );
                for b in 0..4 {
                    for k in 0..D {
                        let fd = (fp.gradient[b][k] - fm.gradient[b][k]) / (2.0 * h);
                        let exact = f.hessian[b][a][(k, i)];
                        assert!(
                            (fd - exact).abs() < 1e-5 * (1.0 + fd.abs()),
                            "{form:?} hessian ({b},{k})x({a},{i}): fd {fd} vs {exact}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn every_form_matches_finite_differences() {
        let mut rng = Rng(0x9e3779b97f4a7c15);
        let forms3 = [
            DistanceForm::PointPoint([(0, 2)]),
            DistanceForm::PointLine([(0, 1), (2, 1)]),
            DistanceForm::PointLine([(3, 0), (1, 0)]),
            DistanceForm::Plane([(2, 1), (3, 1), (0, 1)]),
            DistanceForm::Plane([(1, 0), (3, 2), (2, 0)]),
        ];
        for _ in 0..50 {
            let x: [Vector<3>; 4] = std::array::from_fn(|_| rng.point());
            for form in &forms3 {
                check_derivatives(form, &x);
            }
            let y: [Vector<2>; 4] = std::array::from_fn(|_| rng.point());
            check_derivatives(&DistanceForm::PointPoint([(0, 1)]), &y);
            check_derivatives(&DistanceForm::PointLine([(0, 1), (2, 1)]), &y);
        }
    }

    #[test]
    fn closest_vector_weights_give_the_distance_vector() {
        // sum_a w_a x_a is the difference of a convex combination of each
        // primitive's points (weights of one sign summing to +-1 per side)
        // with the pair's squared distance as its squared length: the
        // difference of the closest points.
        let mut rng = Rng(777);
        for _ in 0..200 {
            let x: [Vector<3>; 4] = std::array::from_fn(|_| rng.point());
            for (form, first) in [(point_face_form(&x), 1), (edge_edge_form(&x), 2)] {
                let w = closest_vector_weights(&form, &x);
                let r: Vector<3> = (0..4).map(|a| x[a] * w[a]).sum();
                let d = distance_squared(&form, &x);
                // Sums of O(1) products: rounding ~1e-15 of the coordinates.
                assert!((r.norm_squared() - d).abs() < 1e-12, "{form:?}");
                for side in [&w[..first], &w[first..]] {
                    let sign = side.iter().sum::<f64>();
                    assert!((sign.abs() - 1.0).abs() < 1e-12, "{form:?} {w:?}");
                    assert!(side.iter().all(|&c| c * sign >= -1e-12), "{form:?} {w:?}");
                }
            }
            let y: [Vector<2>; 4] = std::array::from_fn(|_| rng.point());
            let form = point_face_form(&y);
            let w = closest_vector_weights(&form, &y);
            let r: Vector<2> = (0..4).map(|a| y[a] * w[a]).sum();
            assert!((r.norm_squared() - distance_squared(&form, &y)).abs() < 1e-12);
        }
    }

    #[test]
    fn chosen_forms_give_the_true_distance() {
        // The distance of the chosen form equals the distance between the
        // closest points found by dense sampling of the two primitives (to
        // the sampling's resolution, 1/400 of a unit edge: squared-distance
        // error below 2 * 2 / 400 + (2/400)^2 < 0.011 for unit coordinates).
        let mut rng = Rng(12345);
        let n = 400;
        for _ in 0..20 {
            let x: [Vector<3>; 4] = std::array::from_fn(|_| rng.point());
            let d = distance_squared(&edge_edge_form(&x), &x);
            let mut best = f64::INFINITY;
            for i in 0..=n {
                let s = i as f64 / n as f64;
                let pa = x[0] + (x[1] - x[0]) * s;
                for j in 0..=n {
                    let t = j as f64 / n as f64;
                    best = best.min((pa - x[2] - (x[3] - x[2]) * t).norm_squared());
                }
            }
            assert!(
                d <= best + 1e-12 && best - d < 0.011,
                "edge-edge {d} vs {best}"
            );
            let face = point_face_form(&x);
            let nearest = <Dim<3> as crate::dim::Spatial<3>>::nearest_on_face(&x[0], &x[1..]).0;
            let exact = (x[0] - nearest).norm_squared();
            assert!((distance_squared(&face, &x) - exact).abs() < 1e-12 * (1.0 + exact));
        }
        // Parallel edges at unit distance, overlapping by half: distance 1.
        let x = [
            Vector::<3>::new(0.0, 0.0, 0.0),
            Vector::<3>::new(1.0, 0.0, 0.0),
            Vector::<3>::new(0.5, 1.0, 0.0),
            Vector::<3>::new(1.5, 1.0, 0.0),
        ];
        let form = edge_edge_form(&x);
        assert!(!matches!(form, DistanceForm::Plane(_)));
        assert!((distance_squared(&form, &x) - 1.0).abs() < 1e-15);
    }
}
