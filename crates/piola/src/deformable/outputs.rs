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

/// The eigenvalues of a symmetric 3D stress, largest first.
pub fn principal_stresses(sigma: &Matrix3<f64>) -> [f64; 3] {
    let values = sigma.symmetric_eigenvalues();
    let mut principal = [values[0], values[1], values[2]];
    principal.sort_by(|a, b| b.total_cmp(a));
    principal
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
