//! Per-element quantities engineers read: F, J, the stress measures
//! (Cauchy, second Piola–Kirchhoff), the strains (Green, small), principal
//! stresses and von Mises stress.

use nalgebra::Matrix3;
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

/// The eigenvalues of a symmetric 3D stress, largest first, by cyclic
/// Jacobi rotations: each zeroes one off-diagonal entry, and the sweeps
/// stop once the off-diagonal part is below half an ulp of the stress's
/// norm, so each diagonal entry is an eigenvalue to within that (Weyl),
/// also at double eigenvalues, where closed forms lose half the digits.
pub fn principal_stresses(sigma: &Matrix3<f64>) -> [f64; 3] {
    /// Jacobi converges quadratically: 3x3 stresses take 3 to 5 sweeps.
    const MAX_SWEEPS: usize = 16;
    let mut diagonal = [sigma[(0, 0)], sigma[(1, 1)], sigma[(2, 2)]];
    // The off-diagonal entries (0, 1), (0, 2), (1, 2), indexed by the
    // third axis: off[r] couples the two axes other than r.
    let mut off = [sigma[(1, 2)], sigma[(0, 2)], sigma[(0, 1)]];
    let tolerance = (0.5 * f64::EPSILON * sigma.norm()).powi(2);
    for _ in 0..MAX_SWEEPS {
        if off.iter().map(|v| v * v).sum::<f64>() <= tolerance {
            break;
        }
        for (p, q, r) in [(0, 1, 2), (0, 2, 1), (1, 2, 0)] {
            let apq = off[r];
            if apq == 0.0 {
                continue;
            }
            // The rotation's tangent, the smaller root of t^2 + 2 theta t
            // - 1 = 0, and its effect on rows p, q (Golub & Van Loan 8.5.2).
            let theta = (diagonal[q] - diagonal[p]) / (2.0 * apq);
            // (theta^2 overflows only where apq is below an ulp of the
            // diagonal's difference: then t = 0, and dropping apq is exact
            // to rounding.)
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            diagonal[p] -= t * apq;
            diagonal[q] += t * apq;
            let (rp, rq) = (off[q], off[p]);
            off[q] = c * rp - s * rq;
            off[p] = s * rp + c * rq;
            off[r] = 0.0;
        }
    }
    diagonal.sort_by(|a, b| b.total_cmp(a));
    diagonal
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
