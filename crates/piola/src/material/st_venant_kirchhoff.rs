//! St. Venant–Kirchhoff: Hooke's law on the Green strain (lecture notes,
//! section 1.1, "a different strain measure"):
//! `E = (F^T F - I)/2`, `S = 2 mu E + lambda tr(E) I`, `P = F S`,
//! `psi = mu |E|² + lambda/2 tr(E)²`.
//!
//! Rotation invariant, so large rotations are handled correctly, but it
//! softens under strong compression and has no resistance to inversion
//! (`psi` depends on F only through `F^T F`, which cannot tell an inverted
//! element from its reflection).

use super::invertible::{definite_tangent, PrincipalEnergy};
use super::{Lame, Material, MaterialPoint};
use crate::dim::{Dim, EigenFilter, Matrix, Spatial, Tangent, Vector};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StVenantKirchhoff {
    pub lame: Lame,
}

impl StVenantKirchhoff {
    /// `lame` as given; for a 2D model pass `lame.for_plane(mode)`.
    pub fn new(lame: Lame) -> Self {
        Self { lame }
    }

    fn second_piola<const D: usize>(&self, green: &Matrix<D>) -> Matrix<D> {
        2.0 * self.lame.mu * green + Matrix::<D>::identity() * (self.lame.lambda * green.trace())
    }
}

fn green_strain<const D: usize>(f: &Matrix<D>) -> Matrix<D> {
    0.5 * (f.transpose() * f - Matrix::<D>::identity())
}

impl<const D: usize> Material<D> for StVenantKirchhoff
where
    Dim<D>: Spatial<D>,
{
    fn energy_density(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> f64 {
        let e = green_strain(f);
        self.lame.mu * e.norm_squared() + 0.5 * self.lame.lambda * e.trace().powi(2)
    }

    fn first_piola(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Matrix<D> {
        f * self.second_piola(&green_strain(f))
    }

    fn second_piola_stress(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Matrix<D> {
        self.second_piola(&green_strain(f))
    }

    fn first_piola_differential(
        &self,
        f: &Matrix<D>,
        df: &Matrix<D>,
        _: &MaterialPoint<D>,
    ) -> Matrix<D> {
        // dP = dF S + F dS with dE = sym(F^T dF).
        let s = self.second_piola(&green_strain(f));
        let fdf = f.transpose() * df;
        let de = 0.5 * (fdf + fdf.transpose());
        df * s + f * self.second_piola(&de)
    }

    fn stress_derivative_definite(
        &self,
        f: &Matrix<D>,
        _: &MaterialPoint<D>,
        filter: EigenFilter,
    ) -> Tangent<D> {
        definite_tangent(self, f, filter)
    }

    fn plane_strain_stress_zz(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Option<f64> {
        super::restricted_stress_zz(self, f)
    }

    fn wave_modulus(&self) -> f64 {
        self.lame.p_wave_modulus()
    }
}

impl<const D: usize> PrincipalEnergy<D> for StVenantKirchhoff {
    fn principal_stress(&self, s: &Vector<D>) -> Vector<D> {
        // Principal Green strains e_i = (s_i² - 1)/2, P^_i = s_i S^_i.
        let (mu, lambda) = (self.lame.mu, self.lame.lambda);
        let e = s.map(|x| 0.5 * (x * x - 1.0));
        let tr = e.sum();
        Vector::<D>::from_fn(|i, _| s[i] * (2.0 * mu * e[i] + lambda * tr))
    }

    fn principal_hessian(&self, s: &Vector<D>) -> Matrix<D> {
        let (mu, lambda) = (self.lame.mu, self.lame.lambda);
        let e = s.map(|x| 0.5 * (x * x - 1.0));
        let tr = e.sum();
        Matrix::<D>::from_fn(|i, j| {
            let kron = if i == j { 1.0 } else { 0.0 };
            kron * (2.0 * mu * e[i] + lambda * tr) + (2.0 * mu * kron + lambda) * s[i] * s[j]
        })
    }
}
