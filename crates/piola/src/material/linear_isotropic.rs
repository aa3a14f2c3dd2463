//! Linear isotropic elasticity (small strain): `sigma = 2 mu eps + lambda tr(eps) I`
//! with the Cauchy strain `eps = (F + F^T)/2 - I` (lecture notes, section 1.1).
//! Not rotation invariant, by design: it is the small-strain reference.

use super::{Lame, Material, MaterialPoint};
use crate::dim::{Dim, EigenFilter, Matrix, Spatial, Tangent};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearIsotropic {
    pub lame: Lame,
}

impl LinearIsotropic {
    pub fn new(lame: Lame) -> Self {
        Self { lame }
    }

    fn stress<const D: usize>(&self, eps: &Matrix<D>) -> Matrix<D> {
        2.0 * self.lame.mu * eps + Matrix::<D>::identity() * (self.lame.lambda * eps.trace())
    }
}

fn small_strain<const D: usize>(f: &Matrix<D>) -> Matrix<D> {
    0.5 * (f + f.transpose()) - Matrix::<D>::identity()
}

impl<const D: usize> Material<D> for LinearIsotropic
where
    Dim<D>: Spatial<D>,
{
    fn energy_density(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> f64 {
        let eps = small_strain(f);
        self.lame.mu * eps.norm_squared() + 0.5 * self.lame.lambda * eps.trace().powi(2)
    }

    fn first_piola(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Matrix<D> {
        self.stress(&small_strain(f))
    }

    fn first_piola_differential(
        &self,
        _: &Matrix<D>,
        df: &Matrix<D>,
        _: &MaterialPoint<D>,
    ) -> Matrix<D> {
        self.stress(&(0.5 * (df + df.transpose())))
    }

    fn stress_derivative_definite(
        &self,
        f: &Matrix<D>,
        point: &MaterialPoint<D>,
        _: EigenFilter,
    ) -> Tangent<D> {
        // Constant and positive semi-definite for an admissible (mu, lambda).
        super::tangent_from_differential(self, f, point)
    }

    fn cauchy_stress(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        self.first_piola(f, point)
    }

    fn plane_strain_stress_zz(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Option<f64> {
        super::restricted_stress_zz(self, f)
    }

    fn wave_modulus(&self) -> f64 {
        self.lame.p_wave_modulus()
    }
}
