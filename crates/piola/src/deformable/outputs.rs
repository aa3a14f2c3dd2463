//! Per-element quantities engineers read: F, J, Cauchy stress, von Mises stress.

use super::body::DeformableModel;
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::material::{Material, MaterialPoint};

/// Stress and strain measures of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementOutput<const D: usize> {
    pub deformation_gradient: Matrix<D>,
    /// `J = det F` (volume ratio; negative for an inverted element).
    pub volume_ratio: f64,
    /// Cauchy stress (elastic part): `P F^T / J`, or the small-strain
    /// stress of the linear models ([`Material::cauchy_stress`]).
    pub cauchy_stress: Matrix<D>,
    pub von_mises: f64,
}

/// Von Mises equivalent stress `sqrt(3/2 s:s)` with s the deviator of sigma.
/// In 2D sigma is treated as the in-plane block of a plane stress state
/// (sigma_zz = 0), so a uniaxial stress s gives von Mises s in 2D and 3D.
pub fn von_mises<const D: usize>(sigma: &Matrix<D>) -> f64 {
    let trace = sigma.trace();
    let dev = sigma - Matrix::<D>::identity() * (trace / 3.0);
    let mut ss = dev.norm_squared();
    if D == 2 {
        // The out-of-plane deviatoric component is -trace/3.
        ss += (trace / 3.0).powi(2);
    }
    (1.5 * ss).sqrt()
}

/// Outputs for every element at positions x.
pub fn element_outputs<const D: usize>(
    model: &DeformableModel<D>,
    x: &[Vector<D>],
    activations: &[f64],
) -> Vec<ElementOutput<D>>
where
    Dim<D>: Spatial<D>,
{
    (0..model.element_count())
        .map(|e| {
            let f = model.deformation_gradient(e, x);
            let point = MaterialPoint {
                fiber: model.fibers[e],
                activation: activations[e],
            };
            let cauchy = model.material.cauchy_stress(&f, &point);
            let j = Dim::<D>::determinant(&f);
            ElementOutput {
                deformation_gradient: f,
                volume_ratio: j,
                cauchy_stress: cauchy,
                von_mises: von_mises(&cauchy),
            }
        })
        .collect()
}
