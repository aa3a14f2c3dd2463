//! Fixed corotated elasticity (Stomakhin, Howes, Schroeder & Teran 2012,
//! "Energetically consistent invertible elasticity", SCA 2012):
//! `psi = mu |F - R|² + lambda/2 (J - 1)²`, with `R = U V^T` the rotation of
//! the rotation-variant polar decomposition (Irving et al. 2004), so
//! `P = 2 mu (F - R) + lambda (J - 1) cof(F)`.
//!
//! Inversion-safe in closed form: R is a proper rotation for every F
//! (inverted ones included, since the sign of an inverted element sits on
//! the smallest singular value), and `(J - 1)²` keeps pushing an inverted
//! element back through `J = 0`. The only SVD is the one that yields R.

use super::invertible::{definite_tangent, determinant_derivatives, PrincipalEnergy};
use super::{Lame, Material, MaterialPoint};
use crate::dim::{ddot, Dim, EigenFilter, Matrix, Spatial, Tangent, Vector};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corotated {
    pub lame: Lame,
}

/// Smallest magnitude used for `s_i + s_j` in the rotation differential.
/// The polar rotation is not differentiable where two signed singular values
/// cancel (an inverted element whose two smallest stretches have equal
/// magnitude); there the rate is capped instead of dividing by zero.
const MIN_PAIR_SUM: f64 = 1e-12;

impl Corotated {
    /// `lame` as given; for a 2D model pass `lame.for_plane(mode)`.
    pub fn new(lame: Lame) -> Self {
        Self { lame }
    }
}

impl<const D: usize> Material<D> for Corotated
where
    Dim<D>: Spatial<D>,
{
    fn energy_density(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> f64 {
        // |F - R|² = sum (s_i - 1)² in the diagonal space.
        let (_, s, _) = Dim::<D>::svd_rotation_variant(f);
        let j = Dim::<D>::determinant(f);
        self.lame.mu * s.map(|x| (x - 1.0) * (x - 1.0)).sum()
            + 0.5 * self.lame.lambda * (j - 1.0).powi(2)
    }

    fn first_piola(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Matrix<D> {
        let (u, _, v) = Dim::<D>::svd_rotation_variant(f);
        let r = u * v.transpose();
        let j = Dim::<D>::determinant(f);
        2.0 * self.lame.mu * (f - r) + Dim::<D>::cofactor(f) * (self.lame.lambda * (j - 1.0))
    }

    fn first_piola_differential(
        &self,
        f: &Matrix<D>,
        df: &Matrix<D>,
        _: &MaterialPoint<D>,
    ) -> Matrix<D> {
        let (u, s, v) = Dim::<D>::svd_rotation_variant(f);
        // dR = U W V^T with W skew, W_ij = (dF^_ij - dF^_ji)/(s_i + s_j) and
        // dF^ = U^T dF V (differentiate F = R S with S symmetric).
        let df_hat = u.transpose() * df * v;
        let w = Matrix::<D>::from_fn(|i, j| {
            if i == j {
                return 0.0;
            }
            let sum = s[i] + s[j];
            let sum = if sum.abs() < MIN_PAIR_SUM {
                MIN_PAIR_SUM.copysign(sum)
            } else {
                sum
            };
            (df_hat[(i, j)] - df_hat[(j, i)]) / sum
        });
        let dr = u * w * v.transpose();
        let j = Dim::<D>::determinant(f);
        let cof = Dim::<D>::cofactor(f);
        let lambda = self.lame.lambda;
        2.0 * self.lame.mu * (df - dr)
            + cof * (lambda * ddot(&cof, df))
            + Dim::<D>::cofactor_differential(f, df) * (lambda * (j - 1.0))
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

impl<const D: usize> PrincipalEnergy<D> for Corotated {
    fn principal_stress(&self, s: &Vector<D>) -> Vector<D> {
        let (j, dj, _) = determinant_derivatives(s);
        2.0 * self.lame.mu * s.map(|x| x - 1.0) + dj * (self.lame.lambda * (j - 1.0))
    }

    fn principal_hessian(&self, s: &Vector<D>) -> Matrix<D> {
        let (j, dj, ddj) = determinant_derivatives(s);
        let lambda = self.lame.lambda;
        Matrix::<D>::identity() * (2.0 * self.lame.mu)
            + dj * dj.transpose() * lambda
            + ddj * (lambda * (j - 1.0))
    }
}
