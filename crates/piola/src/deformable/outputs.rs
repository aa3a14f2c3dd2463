//! Per-element quantities engineers read: F, J, the stress measures
//! (Cauchy, second Piola–Kirchhoff), the strains (Green, small), principal
//! stresses and von Mises stress.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::body::DeformableModel;
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::material::{Material, MaterialPoint, PlaneMode};

/// Stress and strain measures of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementOutput<const D: usize> {
    pub deformation_gradient: Matrix<D>,
    /// `J = det F` (volume ratio; negative for an inverted element).
    pub volume_ratio: f64,
    /// Cauchy stress (elastic part): `P F^T / J`, or the small-strain
    /// stress of the linear models ([`Material::cauchy_stress`]).
    pub cauchy_stress: Matrix<D>,
    /// The Cauchy stress as a 3D tensor: in 2D the in-plane block and
    /// `sigma_zz` (0 in plane stress; in plane strain the 3D model's, see
    /// [`Material::plane_strain_stress_zz`], 0 where the model has none).
    pub cauchy_stress_3d: Matrix3<f64>,
    /// Second Piola–Kirchhoff stress `S = F^-1 P` (zero for a singular F).
    pub second_piola_stress: Matrix<D>,
    /// Green–Lagrange strain `E = (F^T F - I) / 2`.
    pub green_strain: Matrix<D>,
    /// Small (Cauchy) strain `eps = (F + F^T) / 2 - I`, the strain of the
    /// linear models.
    pub small_strain: Matrix<D>,
    /// Von Mises stress of `cauchy_stress_3d`.
    pub von_mises: f64,
}

impl<const D: usize> ElementOutput<D> {
    /// Eigenvalues of `cauchy_stress_3d`, largest first.
    pub fn principal_stresses(&self) -> [f64; 3] {
        principal_stresses(&self.cauchy_stress_3d)
    }
}

/// Von Mises equivalent stress `sqrt(3/2 s:s)` with s the deviator of a
/// 3D stress (give 2D states their out-of-plane component).
pub fn von_mises(sigma: &Matrix3<f64>) -> f64 {
    let dev = sigma - Matrix3::identity() * (sigma.trace() / 3.0);
    (1.5 * dev.norm_squared()).sqrt()
}

/// The eigenvalues of a symmetric 3D stress, largest first, to a few ulps
/// of |sigma| also at double eigenvalues, with no iteration: the deviator's
/// eigenvalue of largest magnitude (a simple one, apart from the others by
/// at least its own size) by the trigonometric formula, its eigenvector from
/// a cross product of two rows of `D - lambda I`, and the other two as the
/// eigenvalues of the 2 x 2 block of D on the plane normal to it, which a
/// symmetric 2 x 2 formula gives stably however close they are.
pub fn principal_stresses(sigma: &Matrix3<f64>) -> [f64; 3] {
    let mean = sigma.trace() / 3.0;
    let deviator = sigma - Matrix3::identity() * mean;
    let scale = deviator.amax();
    if scale == 0.0 {
        return [mean; 3];
    }
    // Scaled to entries of at most 1 (no overflow or underflow below), and
    // made traceless again: the rounding of `mean` may leave a trace.
    let d = deviator * scale.recip();
    let shift = d.trace() / 3.0;
    let d = d - Matrix3::identity() * shift;
    let j2 = 0.5 * d.norm_squared();
    let inverse = 3.0 / j2;
    let r = (0.5 * d.determinant() * inverse * inverse.sqrt()).clamp(-1.0, 1.0);
    // The root of largest magnitude of l^3 - j2 l - det = 0; well conditioned
    // at |r| = 1, where the other two meet.
    let largest = r.signum() * 2.0 * (j2 / 3.0).sqrt() * (r.abs().acos() / 3.0).cos();
    let m = d - Matrix3::identity() * largest;
    let (r0, r1, r2) = (
        m.row(0).transpose(),
        m.row(1).transpose(),
        m.row(2).transpose(),
    );
    let [mut v, c02, c12] = [r0.cross(&r1), r0.cross(&r2), r1.cross(&r2)];
    for c in [c02, c12] {
        if c.norm_squared() > v.norm_squared() {
            v = c;
        }
    }
    let v = v.normalize();
    // An orthonormal basis (u, w) of the plane normal to v.
    let axis = v.iamin();
    let u = v.cross(&Vector3::ith(axis, 1.0)).normalize();
    let w = v.cross(&u);
    let (du, dw) = (d * u, d * w);
    let (a, b, c) = (u.dot(&du), u.dot(&dw), w.dot(&dw));
    let half_sum = 0.5 * (a + c);
    let radius = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    // The Rayleigh quotient of v: its error is second order in v's.
    let first = v.dot(&(d * v));
    let [low, high] = [half_sum - radius, half_sum + radius].map(|l| mean + scale * (l + shift));
    let first = mean + scale * (first + shift);
    if first >= high {
        [first, high, low]
    } else if first >= low {
        [high, first, low]
    } else {
        [high, low, first]
    }
}

/// Outputs for every element at positions x (in parallel, each element on
/// its own: the same values for any thread count).
pub fn element_outputs<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    activations: &[f64],
) -> Vec<ElementOutput<D>>
where
    Dim<D>: Spatial<D>,
{
    (0..model.element_count())
        .into_par_iter()
        .map(|e| element_output(model, x, activations, e))
        .collect()
}

/// The outputs of element `e` at positions x.
pub fn element_output<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    activations: &[f64],
    e: usize,
) -> ElementOutput<D>
where
    Dim<D>: Spatial<D>,
{
    let f = model.deformation_gradient(e, x);
    let point = MaterialPoint {
        fiber: model.fibers[e],
        activation: activations[e],
    };
    let cauchy = model.material.cauchy_stress(&f, &point);
    let zz = match (D, model.plane_mode) {
        (2, PlaneMode::PlaneStrain) => model
            .material
            .plane_strain_stress_zz(&f, &point)
            .unwrap_or(0.0),
        _ => 0.0,
    };
    let cauchy_3d = Matrix3::from_fn(|i, j| match (i < D && j < D, i == 2 && j == 2) {
        (true, _) => cauchy[(i, j)],
        (false, true) => zz,
        (false, false) => 0.0,
    });
    let j = Dim::<D>::determinant(&f);
    let second_piola = model.material.second_piola_stress(&f, &point);
    let identity = Matrix::<D>::identity();
    ElementOutput {
        deformation_gradient: f,
        volume_ratio: j,
        cauchy_stress: cauchy,
        cauchy_stress_3d: cauchy_3d,
        second_piola_stress: second_piola,
        green_strain: 0.5 * (f.transpose() * f - identity),
        small_strain: 0.5 * (f + f.transpose()) - identity,
        von_mises: von_mises(&cauchy_3d),
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix3, SymmetricEigen};

    use super::principal_stresses;

    /// Random symmetric stresses, and the cases that strain a closed form:
    /// diagonal, two or three equal eigenvalues, a large hydrostatic part.
    fn stresses() -> Vec<Matrix3<f64>> {
        let mut seed = 7u64;
        let mut uniform = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut out: Vec<Matrix3<f64>> = (0..2000)
            .map(|_| {
                let a = Matrix3::from_fn(|_, _| uniform()) * 1e5;
                a + a.transpose()
            })
            .collect();
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 0.7).into_inner();
        let cases = [
            [1.0, 2.0, 3.0],
            [2.0, 2.0, -1.0],
            [1000.0, 0.0, 0.0],
            [5.0, 5.0, 5.0],
            [0.0; 3],
            [1e6, 1e6 + 1.0, 1e6 - 3.0],
            // A beam's stress at rest: equal to an ulp, so the rounded mean
            // leaves the deviator a trace.
            [
                -5.0931703299284e-11,
                -5.0931703299283994e-11,
                -5.0931703299283994e-11,
            ],
        ];
        for d in cases {
            let diagonal = Matrix3::from_diagonal(&d.into());
            out.push(diagonal);
            out.push(rotation * diagonal * rotation.transpose());
            // Rounding-sized perturbations: near, not at, a double eigenvalue.
            for _ in 0..50 {
                let noise = Matrix3::from_fn(|_, _| uniform()) * 1e-13 * (1.0 + d[0].abs());
                out.push(rotation * diagonal * rotation.transpose() + noise + noise.transpose());
            }
        }
        out
    }

    #[test]
    fn principal_stresses_match_a_symmetric_eigensolver() {
        for sigma in stresses() {
            let mut expected: Vec<f64> = SymmetricEigen::new(sigma)
                .eigenvalues
                .iter()
                .copied()
                .collect();
            expected.sort_by(|a, b| b.total_cmp(a));
            let got = principal_stresses(&sigma);
            // Both to a few ulps of |sigma|: 1e-13 is ~500 ulps.
            let scale = sigma.norm().max(f64::MIN_POSITIVE);
            for (g, e) in got.iter().zip(&expected) {
                assert!(
                    (g - e).abs() <= 1e-13 * scale,
                    "{sigma}: {got:?} against {expected:?}"
                );
            }
        }
    }
}
