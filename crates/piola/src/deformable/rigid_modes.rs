//! The rigid motions a body's constraints leave free: a static solve has
//! no unique solution (its stiffness is singular) while any is.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::body::DeformableModel;
use crate::dim::{Dim, Spatial, Vector};

/// Eigenvalues of the constrained-mode Gram matrix below this fraction of
/// its trace are rounding: the mode vanishes on every constrained axis.
const FREE_MODE: f64 = 1e-12;

/// The infinitesimal rigid motions of `body` (translations, then rotations
/// about the rest centroid) that move no constrained axis of any node, one
/// description each (an empty list: the constraints hold the body).
pub fn free_rigid_modes<const D: usize>(body: &DeformableModel<D>) -> Vec<String>
where
    Dim<D>: Spatial<D>,
{
    let rest = &body.mesh.positions;
    let n = rest.len().max(1) as f64;
    let centroid = rest.iter().fold(Vector::<D>::zeros(), |a, x| a + x) / n;
    let size = rest
        .iter()
        .map(|x| (x - centroid).amax())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let pairs = rotation_planes::<D>();
    let modes = D + pairs.len();
    // Rotations about the centroid, in units of the body's size.
    let value = |x: &Vector<D>, k: usize, mode: usize| -> f64 {
        rigid_mode(&pairs, &((x - centroid) / size), k, mode)
    };
    let mut gram = DMatrix::<f64>::zeros(modes, modes);
    let mut row = DVector::<f64>::zeros(modes);
    for (x, &axes) in rest.iter().zip(&body.constrained_axes) {
        for k in (0..D).filter(|k| axes & (1 << k) != 0) {
            for m in 0..modes {
                row[m] = value(x, k, m);
            }
            gram += &row * row.transpose();
        }
    }
    let threshold = FREE_MODE * gram.trace();
    let eigen = SymmetricEigen::new(gram);
    let null: Vec<DVector<f64>> = (0..modes)
        .filter(|&i| eigen.eigenvalues[i] <= threshold)
        .map(|i| eigen.eigenvectors.column(i).into_owned())
        .collect();
    // Name the free modes that are a coordinate translation or rotation
    // about the centroid; describe what is left of the null space as screws.
    let in_null = |e: &DVector<f64>| -> f64 { null.iter().map(|v| v.dot(e).powi(2)).sum() };
    let mut named = Vec::new();
    let mut basis: Vec<DVector<f64>> = Vec::new();
    for m in 0..modes {
        let e = DVector::<f64>::from_fn(modes, |i, _| f64::from(u8::from(i == m)));
        if in_null(&e) > 1.0 - 1e-9 {
            named.push(describe_mode::<D>(&e, &pairs, &centroid, size));
            basis.push(e);
        }
    }
    for v in &null {
        let mut rest_of = v.clone();
        for b in &basis {
            rest_of -= b * b.dot(&rest_of);
        }
        let norm = rest_of.norm();
        if norm > 1e-6 {
            rest_of /= norm;
            named.push(describe_mode::<D>(&rest_of, &pairs, &centroid, size));
            basis.push(rest_of);
        }
    }
    named
}

/// The coordinate planes `(a, b)`, a < b, of the rotations among the
/// rigid modes, in order: (0, 1) in 2D; (0, 1), (0, 2), (1, 2) in 3D.
pub(crate) fn rotation_planes<const D: usize>() -> Vec<(usize, usize)> {
    (0..D)
        .flat_map(|a| (a + 1..D).map(move |b| (a, b)))
        .collect()
}

/// Rigid mode `mode` on axis `axis` at the point `r` (relative to the
/// rotations' centre): translation `mode < D` is `delta(mode, axis)`; the
/// rotation in plane `planes[mode - D] = (a, b)` moves axis a by `-r_b`
/// and axis b by `r_a`.
pub(crate) fn rigid_mode<const D: usize>(
    planes: &[(usize, usize)],
    r: &Vector<D>,
    axis: usize,
    mode: usize,
) -> f64 {
    if mode < D {
        return f64::from(u8::from(mode == axis));
    }
    let (a, b) = planes[mode - D];
    if axis == a {
        -r[b]
    } else if axis == b {
        r[a]
    } else {
        0.0
    }
}

/// Words for the rigid motion with mode coefficients `v`.
fn describe_mode<const D: usize>(
    v: &DVector<f64>,
    pairs: &[(usize, usize)],
    centroid: &Vector<D>,
    size: f64,
) -> String {
    let t: Vec<f64> = (0..D).map(|k| v[k]).collect();
    let spin: Vec<f64> = (0..pairs.len()).map(|p| v[D + p] / size).collect();
    let spin_norm = spin.iter().map(|w| w * w).sum::<f64>().sqrt();
    if spin_norm * size <= 1e-9 {
        return format!("translation along {}", tuple(&t, 4));
    }
    let c: Vec<f64> = centroid.iter().copied().collect();
    if D == 2 {
        let w = spin[0];
        let centre = [c[0] - t[1] / w, c[1] + t[0] / w];
        return format!("rotation about the point {}", tuple(&centre, 6));
    }
    // Pairs (0,1), (0,2), (1,2) are rotations about z, -y and x.
    let w = [spin[2], -spin[1], spin[0]];
    let w2 = spin_norm * spin_norm;
    let cross = [
        w[1] * t[2] - w[2] * t[1],
        w[2] * t[0] - w[0] * t[2],
        w[0] * t[1] - w[1] * t[0],
    ];
    let point: Vec<f64> = (0..3).map(|k| c[k] + cross[k] / w2).collect();
    let axis: Vec<f64> = w.iter().map(|x| x / spin_norm).collect();
    format!(
        "rotation about the axis {} through {}",
        tuple(&axis, 4),
        tuple(&point, 6)
    )
}

/// `(a, b, c)` with at most `decimals` decimals, trailing zeros dropped.
fn tuple(values: &[f64], decimals: usize) -> String {
    let parts: Vec<String> = values
        .iter()
        .map(|x| {
            let s = format!("{x:.decimals$}");
            let s = if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            };
            if s == "-0" {
                "0".into()
            } else {
                s
            }
        })
        .collect();
    format!("({})", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::deformable::{Constraint, DeformableDesc};
    use crate::material::{Lame, LinearIsotropic, MaterialModel};
    use crate::mesh_gen::{structured_grid, GridSpec};

    fn cube(constraints: impl Fn(&[Vector<3>]) -> Vec<Constraint<3>>) -> DeformableModel<3> {
        let mesh = structured_grid(&GridSpec {
            origin: Vector::<3>::zeros(),
            size: Vector::<3>::repeat(1.0),
            cells: [2, 2, 2],
        })
        .unwrap();
        let constraints = constraints(&mesh.positions);
        let material = MaterialModel::LinearIsotropic(LinearIsotropic::new(
            Lame::from_young_poisson(1e5, 0.3).unwrap(),
        ));
        let mut desc = DeformableDesc::new("cube", mesh, material, 1000.0);
        desc.constraints = constraints;
        DeformableModel::new(desc).unwrap()
    }

    fn nodes_where(x: &[Vector<3>], f: impl Fn(&Vector<3>) -> bool) -> Vec<u32> {
        (0..x.len() as u32).filter(|&n| f(&x[n as usize])).collect()
    }

    #[test]
    fn a_clamped_face_leaves_nothing_free() {
        let body = cube(|x| vec![Constraint::pin(nodes_where(x, |p| p[0] == 0.0))]);
        assert!(free_rigid_modes(&body).is_empty());
    }

    #[test]
    fn an_unconstrained_body_has_every_coordinate_mode_free() {
        let body = cube(|_| Vec::new());
        let modes = free_rigid_modes(&body);
        assert_eq!(modes.len(), 6, "{modes:?}");
        assert_eq!(modes[0], "translation along (1, 0, 0)");
        assert_eq!(
            modes[5],
            "rotation about the axis (1, 0, 0) through (0.5, 0.5, 0.5)"
        );
    }

    #[test]
    fn pins_on_one_line_leave_the_rotation_about_it() {
        // Two pinned corners on the line x = y = 0: the spin about z through them.
        let body = cube(|x| {
            vec![Constraint::pin(nodes_where(x, |p| {
                p[0] == 0.0 && p[1] == 0.0
            }))]
        });
        assert_eq!(
            free_rigid_modes(&body),
            ["rotation about the axis (0, 0, 1) through (0, 0, 0.5)"]
        );
    }

    #[test]
    fn rollers_on_one_axis_leave_the_other_translations() {
        let body = cube(|x| {
            vec![Constraint {
                nodes: nodes_where(x, |p| p[2] == 0.0),
                axes: [false, false, true],
                motion: crate::deformable::Motion::Fixed,
            }]
        });
        let modes = free_rigid_modes(&body);
        assert_eq!(
            modes,
            [
                "translation along (1, 0, 0)",
                "translation along (0, 1, 0)",
                "rotation about the axis (0, 0, 1) through (0.5, 0.5, 0.5)"
            ]
        );
    }
}
