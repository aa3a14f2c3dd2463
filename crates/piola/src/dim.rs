//! Dimension genericity: one code path for triangles in 2D and tetrahedra in 3D.
//!
//! Engine code is generic over `const D: usize` and bounded by
//! `Dim<D>: Spatial<D>`; the few operations whose closed form depends on the
//! dimension (determinant, cofactor, rotation-variant SVD, the measure of a
//! simplex) live in the [`Spatial`] implementations for `Dim<2>` and `Dim<3>`.

use crate::linalg::lanes::{Lanes, MatrixLanes};
use nalgebra::{SMatrix, SVector, SymmetricEigen};

/// A point or vector in D-dimensional space.
pub type Vector<const D: usize> = SVector<f64, D>;
/// A D x D matrix (deformation gradients, stresses, rotations).
pub type Matrix<const D: usize> = SMatrix<f64, D, D>;

/// Derivative of a matrix-valued function of a matrix, `T[i][j] = d(.)/dF_ij`.
/// Applying it to a differential: `dP = sum_ij T[i][j] dF_ij`.
pub type Tangent<const D: usize> = [[Matrix<D>; D]; D];

/// Marker type that carries the spatial dimension.
#[derive(Debug, Clone, Copy, Default)]
pub struct Dim<const D: usize>;

/// Operations whose closed form depends on the dimension. Rigid-body
/// operations ([`crate::rigid::RigidSpace`]) are a supertrait, so one bound
/// `Dim<D>: Spatial<D>` gives generic code the whole dimension-specific API.
pub trait Spatial<const D: usize>: crate::rigid::RigidSpace<D> + Send + Sync + 'static {
    /// Number of nodes of a simplex element (3 for a triangle, 4 for a tetrahedron).
    const NODES: usize = D + 1;
    /// 1/D!: the measure of a simplex is `det(Dm) / D!`.
    const SIMPLEX_FACTOR: f64;

    fn determinant(m: &Matrix<D>) -> f64;

    /// Cofactor matrix `cof(F) = det(F) F^-T`, a polynomial in F, so it is
    /// defined (and smooth) for singular and inverted F as well.
    fn cofactor(m: &Matrix<D>) -> Matrix<D>;

    /// [`Spatial::cofactor`] of every lane, bitwise equal to it lane by lane.
    fn cofactor_lanes(m: &MatrixLanes<D>) -> MatrixLanes<D>;

    /// Nearest point to `x` of the surface face (segment in 2D, triangle in
    /// 3D) with corners `c`, and the feature it lies on.
    fn nearest_on_face(x: &Vector<D>, c: &[Vector<D>]) -> (Vector<D>, crate::geometry::Feature);

    /// Whether two surface faces (D corners each) intersect anywhere except
    /// at the corners they share (`shared` lists pairs of equal corner
    /// indices `(k_a, k_b)`).
    fn faces_intersect(a: &[Vector<D>], b: &[Vector<D>], shared: &[(usize, usize)]) -> bool;

    /// Derivative of the cofactor in direction `dm` (Jacobi's formula, polynomial).
    fn cofactor_differential(m: &Matrix<D>, dm: &Matrix<D>) -> Matrix<D>;

    /// Rotation-variant SVD (Irving, Teran & Fedkiw 2004): `m = U diag(s) V^T`
    /// with U and V proper rotations; when det m < 0 the smallest singular
    /// value carries the sign. Singular values are sorted by decreasing
    /// magnitude.
    fn svd_rotation_variant(m: &Matrix<D>) -> (Matrix<D>, Vector<D>, Matrix<D>);

    /// Unit outward normal times measure of the facet opposite each node is
    /// computed from these: in 3D the cross product of two edges, in 2D the
    /// perpendicular of one edge. `edges` holds D-1 edge vectors of the facet;
    /// returns the facet's area-weighted normal (measure times unit normal,
    /// orientation given by the right-hand rule of the edges).
    fn facet_area_normal(edges: &[Vector<D>]) -> Vector<D>;

    /// Voigt order of the independent components of a symmetric D x D tensor:
    /// `xx, yy, zz, yz, xz, xy` in 3D and `xx, yy, xy` in 2D (normal
    /// components first, then shears).
    const VOIGT: &'static [(usize, usize)];

    /// The symmetric part of `m` made positive semi-definite by `filter`
    /// on its eigenvalues, eigenvectors kept (with [`EigenFilter::Clamp`]
    /// the nearest PSD matrix in the Frobenius norm).
    fn project_psd(m: &Matrix<D>, filter: EigenFilter) -> Matrix<D>;

    /// A tangent flattened to a D² x D² matrix (row `k D + l` holds `dP_kl`,
    /// column `i D + j` is `dF_ij`), symmetrised and projected onto the PSD
    /// cone like [`Spatial::project_psd`].
    fn project_tangent_psd(t: &Tangent<D>) -> Tangent<D>;

    /// The symmetric part of a tangent when a Cholesky factorisation
    /// certifies it positive definite (then it is its own PSD projection).
    fn certified_definite_tangent(t: &Tangent<D>) -> Option<Tangent<D>>;
}

/// The symmetric part of `m`, and whether a Cholesky factorisation
/// certifies it positive definite: then it is its own PSD projection (the
/// common case near rest), at a fraction of an eigendecomposition's cost.
fn symmetric_part<const N: usize>(m: &SMatrix<f64, N, N>) -> (SMatrix<f64, N, N>, bool) {
    let sym = 0.5 * (m + m.transpose());
    let definite = sym.cholesky().is_some();
    (sym, definite)
}

/// How Newton's method makes a negative curvature non-negative.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EigenFilter {
    /// To zero: the nearest PSD matrix (Teran et al. 2005).
    Clamp,
    /// To its absolute value: a curvature of the right size along the
    /// direction, for steps after a poor quadratic model (Chen et al.
    /// 2024, "Trust-region eigenvalue filtering for projected Newton").
    Abs,
    /// Unchanged: the exact tangent, for a solve that checks the
    /// definiteness of the whole matrix itself.
    Keep,
}

impl EigenFilter {
    /// The filtered eigenvalue.
    #[inline]
    pub fn apply(self, eigenvalue: f64) -> f64 {
        match self {
            Self::Clamp => eigenvalue.max(0.0),
            Self::Abs => eigenvalue.abs(),
            Self::Keep => eigenvalue,
        }
    }
}

/// Rebuild `Q diag(filter(l)) Q^T` from a symmetric eigendecomposition.
fn filtered_recompose<const N: usize>(
    eigen: SymmetricEigen<f64, nalgebra::Const<N>>,
    filter: EigenFilter,
) -> SMatrix<f64, N, N> {
    let q = eigen.eigenvectors;
    let l = eigen.eigenvalues.map(|x| filter.apply(x));
    q * SMatrix::<f64, N, N>::from_diagonal(&l) * q.transpose()
}

/// Flatten a tangent to the N x N matrix (N = D²) of the map `dF -> dP`.
fn flatten_tangent<const D: usize, const N: usize>(t: &Tangent<D>) -> SMatrix<f64, N, N> {
    debug_assert_eq!(N, D * D);
    SMatrix::<f64, N, N>::from_fn(|row, col| t[col / D][col % D][(row / D, row % D)])
}

fn certified_definite<const D: usize, const N: usize>(t: &Tangent<D>) -> Option<Tangent<D>> {
    let (m, definite) = symmetric_part(&flatten_tangent::<D, N>(t));
    definite.then(|| unflatten_tangent::<D, N>(&m))
}

fn unflatten_tangent<const D: usize, const N: usize>(m: &SMatrix<f64, N, N>) -> Tangent<D> {
    debug_assert_eq!(N, D * D);
    std::array::from_fn(|i| {
        std::array::from_fn(|j| Matrix::<D>::from_fn(|k, l| m[(k * D + l, i * D + j)]))
    })
}

impl Spatial<2> for Dim<2> {
    fn nearest_on_face(x: &Vector<2>, c: &[Vector<2>]) -> (Vector<2>, crate::geometry::Feature) {
        crate::geometry::face::nearest_on_segment(x, c)
    }

    fn faces_intersect(a: &[Vector<2>], b: &[Vector<2>], shared: &[(usize, usize)]) -> bool {
        crate::geometry::face::segments_meet(a, b, shared)
    }

    const SIMPLEX_FACTOR: f64 = 0.5;

    #[inline(always)]
    fn determinant(m: &Matrix<2>) -> f64 {
        m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)]
    }

    #[inline(always)]
    fn cofactor(m: &Matrix<2>) -> Matrix<2> {
        Matrix::<2>::new(m[(1, 1)], -m[(1, 0)], -m[(0, 1)], m[(0, 0)])
    }

    #[inline(always)]
    fn cofactor_lanes(m: &MatrixLanes<2>) -> MatrixLanes<2> {
        let [[a, b], [c, d]] = m.0;
        let neg = |x: Lanes| x.map(|v| -v);
        MatrixLanes([[d, neg(c)], [neg(b), a]])
    }

    #[inline(always)]
    fn cofactor_differential(_m: &Matrix<2>, dm: &Matrix<2>) -> Matrix<2> {
        Self::cofactor(dm)
    }

    fn svd_rotation_variant(m: &Matrix<2>) -> (Matrix<2>, Vector<2>, Matrix<2>) {
        crate::linalg::svd::svd2(m)
    }

    fn facet_area_normal(edges: &[Vector<2>]) -> Vector<2> {
        // A 2D facet is one edge e; its normal (e_y, -e_x) has length |e|.
        let e = edges[0];
        Vector::<2>::new(e.y, -e.x)
    }

    const VOIGT: &'static [(usize, usize)] = &[(0, 0), (1, 1), (0, 1)];

    fn project_psd(m: &Matrix<2>, filter: EigenFilter) -> Matrix<2> {
        let sym = 0.5 * (m + m.transpose());
        if filter == EigenFilter::Keep {
            return sym;
        }
        filtered_recompose(SymmetricEigen::new(sym), filter)
    }

    fn project_tangent_psd(t: &Tangent<2>) -> Tangent<2> {
        let (m, definite) = symmetric_part(&flatten_tangent::<2, 4>(t));
        let psd = if definite {
            m
        } else {
            filtered_recompose(SymmetricEigen::new(m), EigenFilter::Clamp)
        };
        unflatten_tangent::<2, 4>(&psd)
    }

    fn certified_definite_tangent(t: &Tangent<2>) -> Option<Tangent<2>> {
        certified_definite::<2, 4>(t)
    }
}

impl Spatial<3> for Dim<3> {
    fn nearest_on_face(x: &Vector<3>, c: &[Vector<3>]) -> (Vector<3>, crate::geometry::Feature) {
        crate::geometry::face::nearest_on_triangle(x, c)
    }

    fn faces_intersect(a: &[Vector<3>], b: &[Vector<3>], shared: &[(usize, usize)]) -> bool {
        crate::geometry::face::triangles_meet(a, b, shared)
    }

    const SIMPLEX_FACTOR: f64 = 1.0 / 6.0;

    #[inline(always)]
    fn determinant(m: &Matrix<3>) -> f64 {
        m[(0, 0)] * (m[(1, 1)] * m[(2, 2)] - m[(1, 2)] * m[(2, 1)])
            - m[(0, 1)] * (m[(1, 0)] * m[(2, 2)] - m[(1, 2)] * m[(2, 0)])
            + m[(0, 2)] * (m[(1, 0)] * m[(2, 1)] - m[(1, 1)] * m[(2, 0)])
    }

    #[inline(always)]
    fn cofactor(m: &Matrix<3>) -> Matrix<3> {
        // Columns of cof(F) are cross products of the columns of F, written
        // out on the column-major array: this is on the explicit force path.
        let [a, b, c] = m.data.0;
        let cross = |u: [f64; 3], v: [f64; 3]| {
            [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ]
        };
        Matrix::<3>::from_data(nalgebra::ArrayStorage([
            cross(b, c),
            cross(c, a),
            cross(a, b),
        ]))
    }

    #[inline(always)]
    fn cofactor_lanes(m: &MatrixLanes<3>) -> MatrixLanes<3> {
        let [a, b, c] = m.0;
        let cross = |u: [Lanes; 3], v: [Lanes; 3]| {
            let component = |p: usize, q: usize| -> Lanes {
                std::array::from_fn(|l| u[p][l] * v[q][l] - u[q][l] * v[p][l])
            };
            [component(1, 2), component(2, 0), component(0, 1)]
        };
        MatrixLanes([cross(b, c), cross(c, a), cross(a, b)])
    }

    #[inline(always)]
    fn cofactor_differential(m: &Matrix<3>, dm: &Matrix<3>) -> Matrix<3> {
        let (a, b, c) = (m.column(0), m.column(1), m.column(2));
        let (da, db, dc) = (dm.column(0), dm.column(1), dm.column(2));
        Matrix::<3>::from_columns(&[
            db.cross(&c) + b.cross(&dc),
            dc.cross(&a) + c.cross(&da),
            da.cross(&b) + a.cross(&db),
        ])
    }

    fn svd_rotation_variant(m: &Matrix<3>) -> (Matrix<3>, Vector<3>, Matrix<3>) {
        crate::linalg::svd::svd3(m)
    }

    fn facet_area_normal(edges: &[Vector<3>]) -> Vector<3> {
        // Area-weighted normal of a triangle: half the cross product of two edges.
        0.5 * edges[0].cross(&edges[1])
    }

    const VOIGT: &'static [(usize, usize)] = &[(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];

    fn project_psd(m: &Matrix<3>, filter: EigenFilter) -> Matrix<3> {
        let sym = 0.5 * (m + m.transpose());
        if filter == EigenFilter::Keep {
            return sym;
        }
        filtered_recompose(SymmetricEigen::new(sym), filter)
    }

    fn project_tangent_psd(t: &Tangent<3>) -> Tangent<3> {
        let (m, definite) = symmetric_part(&flatten_tangent::<3, 9>(t));
        let psd = if definite {
            m
        } else {
            filtered_recompose(SymmetricEigen::new(m), EigenFilter::Clamp)
        };
        unflatten_tangent::<3, 9>(&psd)
    }

    fn certified_definite_tangent(t: &Tangent<3>) -> Option<Tangent<3>> {
        certified_definite::<3, 9>(t)
    }
}

/// Inverse through the cofactor; `None` when the determinant is not a usable
/// nonzero number.
pub fn inverse<const D: usize>(m: &Matrix<D>) -> Option<Matrix<D>>
where
    Dim<D>: Spatial<D>,
{
    let det = Dim::<D>::determinant(m);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some(Dim::<D>::cofactor(m).transpose() / det)
}

/// Double contraction `A : B = sum_ij A_ij B_ij`.
#[inline(always)]
pub fn ddot<const D: usize>(a: &Matrix<D>, b: &Matrix<D>) -> f64 {
    a.component_mul(b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample3() -> Matrix<3> {
        Matrix::<3>::new(1.2, -0.3, 0.4, 0.1, 0.9, -0.2, 0.5, 0.7, 1.1)
    }

    #[test]
    fn determinant_and_cofactor_match_nalgebra() {
        let m = sample3();
        assert!((Dim::<3>::determinant(&m) - m.determinant()).abs() < 1e-14);
        let inv = inverse::<3>(&m).unwrap();
        assert!((inv * m - Matrix::<3>::identity()).norm() < 1e-14);
        let m2 = Matrix::<2>::new(1.3, 0.2, -0.4, 0.8);
        let inv2 = inverse::<2>(&m2).unwrap();
        assert!((inv2 * m2 - Matrix::<2>::identity()).norm() < 1e-14);
    }

    #[test]
    fn cofactor_differential_matches_finite_difference() {
        let m = sample3();
        let dm = Matrix::<3>::new(0.3, 0.1, -0.2, 0.5, -0.4, 0.2, 0.1, 0.6, -0.3);
        let h = 1e-6;
        let fd =
            (Dim::<3>::cofactor(&(m + h * dm)) - Dim::<3>::cofactor(&(m - h * dm))) / (2.0 * h);
        let an = Dim::<3>::cofactor_differential(&m, &dm);
        // Central differences of a quadratic are exact up to rounding (~1e-10 here).
        assert!((fd - an).norm() < 1e-8 * an.norm());
    }

    #[test]
    fn psd_projection_clamps_negative_eigenvalues_only() {
        let m = Matrix::<3>::new(2.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.5);
        let p = Dim::<3>::project_psd(&m, EigenFilter::Clamp);
        // Eigen-solver rounding only.
        assert!((p - Matrix::<3>::from_diagonal(&Vector::<3>::new(2.0, 0.0, 0.5))).norm() < 1e-14);
        let p = Dim::<3>::project_psd(&m, EigenFilter::Abs);
        assert!((p - Matrix::<3>::from_diagonal(&Vector::<3>::new(2.0, 1.0, 0.5))).norm() < 1e-14);
        // A PSD tangent (dP = sym(dF)) is left unchanged.
        let t: Tangent<2> = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let mut e = Matrix::<2>::zeros();
                e[(i, j)] = 1.0;
                0.5 * (e + e.transpose())
            })
        });
        let p = Dim::<2>::project_tangent_psd(&t);
        for i in 0..2 {
            for j in 0..2 {
                assert!((p[i][j] - t[i][j]).norm() < 1e-14);
            }
        }
    }
}
