//! Rotation-variant singular value decomposition (Irving, Teran & Fedkiw 2004).

use crate::dim::{Matrix, Vector};

/// Rotation-variant SVD of a 2x2 matrix; see [`crate::dim::Spatial::svd_rotation_variant`].
pub fn svd2(m: &Matrix<2>) -> (Matrix<2>, Vector<2>, Matrix<2>) {
    let svd = nalgebra::linalg::SVD::new(*m, true, true);
    make_proper(svd.u, svd.singular_values, svd.v_t, |r| r.determinant())
}

/// Rotation-variant SVD of a 3x3 matrix; see [`crate::dim::Spatial::svd_rotation_variant`].
pub fn svd3(m: &Matrix<3>) -> (Matrix<3>, Vector<3>, Matrix<3>) {
    let svd = nalgebra::linalg::SVD::new(*m, true, true);
    make_proper(svd.u, svd.singular_values, svd.v_t, |r| r.determinant())
}

/// Sort by decreasing singular value, then turn U and V into proper rotations
/// by negating their last column, moving the sign onto the smallest singular value.
fn make_proper<const D: usize>(
    u: Option<Matrix<D>>,
    s: Vector<D>,
    v_t: Option<Matrix<D>>,
    det: impl Fn(&Matrix<D>) -> f64,
) -> (Matrix<D>, Vector<D>, Matrix<D>) {
    let u0 = u.expect("SVD was asked for U");
    let v0 = v_t.expect("SVD was asked for V^T").transpose();
    let mut order: [usize; D] = std::array::from_fn(|i| i);
    order.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
    let (mut u, mut v, mut sorted) = (u0, v0, s);
    for (k, &o) in order.iter().enumerate() {
        u.set_column(k, &u0.column(o));
        v.set_column(k, &v0.column(o));
        sorted[k] = s[o];
    }
    let last = D - 1;
    if det(&u) < 0.0 {
        u.column_mut(last).neg_mut();
        sorted[last] = -sorted[last];
    }
    if det(&v) < 0.0 {
        v.column_mut(last).neg_mut();
        sorted[last] = -sorted[last];
    }
    (u, sorted, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dim::{Dim, Spatial};

    fn check<const D: usize>(m: Matrix<D>)
    where
        Dim<D>: Spatial<D>,
    {
        let (u, s, v) = Dim::<D>::svd_rotation_variant(&m);
        let det = |r: &Matrix<D>| Dim::<D>::determinant(r);
        let rebuilt = u * Matrix::<D>::from_diagonal(&s) * v.transpose();
        // Backward-stable SVD: reconstruction to a few ulps of |m|.
        assert!((rebuilt - m).norm() <= 1e-13 * (1.0 + m.norm()), "{m}");
        assert!((det(&u) - 1.0).abs() < 1e-12);
        assert!((det(&v) - 1.0).abs() < 1e-12);
        for k in 1..D {
            assert!(s[k - 1].abs() >= s[k].abs() - 1e-15);
        }
        let prod: f64 = s.iter().product();
        assert!((prod - det(&m)).abs() <= 1e-12 * (1.0 + m.norm().powi(D as i32)));
    }

    #[test]
    fn proper_rotations_and_signed_smallest_value() {
        check(Matrix::<3>::new(
            1.2, -0.3, 0.4, 0.1, 0.9, -0.2, 0.5, 0.7, 1.1,
        ));
        // Inverted: a reflection through the x-y plane.
        let inverted = Matrix::<3>::from_diagonal(&Vector::<3>::new(1.0, 2.0, -0.5));
        check(inverted);
        let (_, s, _) = svd3(&inverted);
        assert!((s[2] + 0.5).abs() < 1e-14);
        check(Matrix::<3>::zeros());
        check(Matrix::<3>::identity());
        check(Matrix::<2>::new(0.3, 1.0, 2.0, -0.1));
        check(Matrix::<2>::new(-1.0, 0.0, 0.0, 1.0));
    }
}
