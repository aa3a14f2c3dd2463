//! General linear anisotropic elasticity (small strain), the most general
//! linear stress–strain law of the lecture notes (section 1.1):
//! `sigma_ij = C_ijkl eps_kl` with `eps = (F + F^T)/2 - I`, stored as a 6 x 6
//! Voigt matrix.
//!
//! Voigt convention: components in the order `xx, yy, zz, yz, xz, xy`;
//! the strain vector uses engineering shear strains,
//! `e = (eps_xx, eps_yy, eps_zz, 2 eps_yz, 2 eps_xz, 2 eps_xy)`, and the stress
//! vector the plain components, `s = (sigma_xx, ..., sigma_xy) = C e`, so the
//! energy density is `psi = e . C e / 2` and an isotropic material has
//! `C_44 = C_55 = C_66 = mu`.
//!
//! In 2D the stiffness acts on `(xx, yy, xy)`:
//! * plane strain (`eps_zz = eps_yz = eps_xz = 0`): the `(xx, yy, xy)`
//!   sub-block of C;
//! * plane stress (`sigma_zz = sigma_yz = sigma_xz = 0`): the static
//!   condensation `C_aa - C_ab C_bb^-1 C_ba` with `a = (xx, yy, xy)` and
//!   `b = (zz, yz, xz)`, which eliminates the out-of-plane strains.

use nalgebra::{SMatrix, SymmetricEigen};

use super::{Material, MaterialPoint, PlaneMode};
use crate::dim::{Dim, EigenFilter, Matrix, Spatial, Tangent};
use crate::error::{PiolaError, Result};
use crate::material::Lame;

/// A 6 x 6 stiffness matrix in the Voigt convention of this module.
pub type Voigt = SMatrix<f64, 6, 6>;

/// Relative tolerance of the symmetry check, `|C_ab - C_ba| <= tol max|C|`:
/// loose enough for constants typed with ten significant digits.
const SYMMETRY_TOLERANCE: f64 = 1e-10;

/// Voigt indices of the in-plane components `(xx, yy, xy)` and of the
/// out-of-plane ones `(zz, yz, xz)`.
const IN_PLANE: [usize; 3] = [0, 1, 5];
const OUT_OF_PLANE: [usize; 3] = [2, 3, 4];

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearAnisotropic {
    /// The full stiffness, used in 3D.
    voigt: Voigt,
    /// The 2D reduction on `(xx, yy, xy)` for the chosen plane mode.
    plane: SMatrix<f64, 3, 3>,
    plane_mode: PlaneMode,
    wave_modulus_3d: f64,
    wave_modulus_2d: f64,
}

impl LinearAnisotropic {
    /// Validates that `voigt` is symmetric (relative tolerance 1e-10, then
    /// symmetrised) and positive definite (Cholesky); `plane_mode` selects
    /// the 2D reduction and is ignored in 3D.
    pub fn new(voigt: Voigt, plane_mode: PlaneMode) -> Result<Self> {
        if let Some(bad) = voigt.iter().find(|x| !x.is_finite()) {
            return Err(PiolaError::InvalidMaterial(format!(
                "anisotropic stiffness entry {bad} is not a finite number"
            )));
        }
        let scale = voigt.amax();
        for a in 0..6 {
            for b in a + 1..6 {
                let (x, y) = (voigt[(a, b)], voigt[(b, a)]);
                if (x - y).abs() > SYMMETRY_TOLERANCE * scale {
                    return Err(PiolaError::InvalidMaterial(format!(
                        "anisotropic stiffness is not symmetric: C[{a}][{b}] = {x} but C[{b}][{a}] = {y}"
                    )));
                }
            }
        }
        let voigt = 0.5 * (voigt + voigt.transpose());
        if voigt.cholesky().is_none() {
            let smallest = SymmetricEigen::new(voigt).eigenvalues.min();
            return Err(PiolaError::InvalidMaterial(format!(
                "anisotropic stiffness is not positive definite (smallest eigenvalue {smallest:.6e})"
            )));
        }
        let aa = SMatrix::<f64, 3, 3>::from_fn(|i, j| voigt[(IN_PLANE[i], IN_PLANE[j])]);
        let plane = match plane_mode {
            PlaneMode::PlaneStrain => aa,
            PlaneMode::PlaneStress => {
                let ab =
                    SMatrix::<f64, 3, 3>::from_fn(|i, j| voigt[(IN_PLANE[i], OUT_OF_PLANE[j])]);
                let bb =
                    SMatrix::<f64, 3, 3>::from_fn(|i, j| voigt[(OUT_OF_PLANE[i], OUT_OF_PLANE[j])]);
                // C_bb is a principal block of an SPD matrix, hence SPD.
                let bb = bb
                    .cholesky()
                    .expect("principal block of an SPD matrix is SPD");
                let schur = aa - ab * bb.solve(&ab.transpose());
                0.5 * (schur + schur.transpose())
            }
        };
        Ok(Self {
            voigt,
            plane,
            plane_mode,
            // Largest eigenvalue of the stiffness: an upper bound of the
            // P-wave modulus in every direction, so a safe CFL estimate.
            wave_modulus_3d: SymmetricEigen::new(voigt).eigenvalues.max(),
            wave_modulus_2d: SymmetricEigen::new(plane).eigenvalues.max(),
        })
    }

    /// The Voigt stiffness of an isotropic material:
    /// `lambda + 2 mu` on the normal diagonal, `lambda` off it, `mu` for shear.
    pub fn isotropic_voigt(lame: Lame) -> Voigt {
        let (mu, lambda) = (lame.mu, lame.lambda);
        Voigt::from_fn(|a, b| match (a < 3, b < 3) {
            (true, true) if a == b => lambda + 2.0 * mu,
            (true, true) => lambda,
            (false, false) if a == b => mu,
            _ => 0.0,
        })
    }

    /// The (symmetrised) 3D stiffness.
    pub fn voigt(&self) -> &Voigt {
        &self.voigt
    }

    /// The 2D stiffness on `(xx, yy, xy)` for [`Self::plane_mode`].
    pub fn plane_stiffness(&self) -> &SMatrix<f64, 3, 3> {
        &self.plane
    }

    pub fn plane_mode(&self) -> PlaneMode {
        self.plane_mode
    }

    /// Stiffness entry in the Voigt basis of dimension D (`Spatial::VOIGT`).
    fn stiffness<const D: usize>(&self, a: usize, b: usize) -> f64 {
        if D == 3 {
            self.voigt[(a, b)]
        } else {
            self.plane[(a, b)]
        }
    }

    /// Stress of a symmetric strain, and the energy density `e . C e / 2`.
    fn stress_and_energy<const D: usize>(&self, eps: &Matrix<D>) -> (Matrix<D>, f64)
    where
        Dim<D>: Spatial<D>,
    {
        let pairs = Dim::<D>::VOIGT;
        // Engineering strain: shear components counted twice.
        let strain: [f64; 6] = std::array::from_fn(|b| match pairs.get(b) {
            Some(&(i, j)) if i == j => eps[(i, j)],
            Some(&(i, j)) => 2.0 * eps[(i, j)],
            None => 0.0,
        });
        let mut sigma = Matrix::<D>::zeros();
        let mut energy = 0.0;
        for (a, &(i, j)) in pairs.iter().enumerate() {
            let s: f64 = (0..pairs.len())
                .map(|b| self.stiffness::<D>(a, b) * strain[b])
                .sum();
            sigma[(i, j)] = s;
            sigma[(j, i)] = s;
            energy += 0.5 * s * strain[a];
        }
        (sigma, energy)
    }
}

fn small_strain<const D: usize>(f: &Matrix<D>) -> Matrix<D> {
    0.5 * (f + f.transpose()) - Matrix::<D>::identity()
}

impl<const D: usize> Material<D> for LinearAnisotropic
where
    Dim<D>: Spatial<D>,
{
    fn energy_density(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> f64 {
        self.stress_and_energy(&small_strain(f)).1
    }

    fn first_piola(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Matrix<D> {
        // eps is linear in F and sigma symmetric, so dpsi/dF = sigma.
        self.stress_and_energy(&small_strain(f)).0
    }

    fn first_piola_differential(
        &self,
        _: &Matrix<D>,
        df: &Matrix<D>,
        _: &MaterialPoint<D>,
    ) -> Matrix<D> {
        self.stress_and_energy(&(0.5 * (df + df.transpose()))).0
    }

    fn stress_derivative_definite(
        &self,
        f: &Matrix<D>,
        point: &MaterialPoint<D>,
        _: EigenFilter,
    ) -> Tangent<D> {
        // The tangent dF -> C : sym(dF) is constant, and positive
        // semi-definite because C is positive definite (checked at
        // construction): dF : C : sym(dF) = sym(dF) : C : sym(dF) >= 0.
        // A PSD projection would return it unchanged.
        super::tangent_from_differential(self, f, point)
    }

    fn cauchy_stress(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        self.first_piola(f, point)
    }

    fn plane_strain_stress_zz(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Option<f64> {
        // sigma_zz = C_zz,b e_b over the in-plane engineering strains (xx, yy, 2 xy).
        (D == 2 && self.plane_mode == PlaneMode::PlaneStrain).then(|| {
            let eps = small_strain(f);
            self.voigt[(2, 0)] * eps[(0, 0)]
                + self.voigt[(2, 1)] * eps[(1, 1)]
                + self.voigt[(2, 5)] * 2.0 * eps[(0, 1)]
        })
    }

    fn wave_modulus(&self) -> f64 {
        if D == 3 {
            self.wave_modulus_3d
        } else {
            self.wave_modulus_2d
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;

    /// A fully coupled SPD stiffness (fixed numbers, diagonally dominant).
    fn coupled() -> Voigt {
        Voigt::from_fn(|a, b| {
            if a == b {
                10.0 + a as f64
            } else {
                1.0 / (1.0 + (a + b) as f64)
            }
        })
    }

    #[test]
    fn plane_stress_condensation_zeroes_the_out_of_plane_stress() {
        let m = LinearAnisotropic::new(coupled(), PlaneMode::PlaneStress).unwrap();
        let c = m.voigt();
        let e_a = SVector::<f64, 3>::new(0.3, -0.2, 0.5);
        // Out-of-plane strains that make sigma_b = 0: e_b = -C_bb^-1 C_ba e_a.
        let bb = SMatrix::<f64, 3, 3>::from_fn(|i, j| c[(OUT_OF_PLANE[i], OUT_OF_PLANE[j])]);
        let ba = SMatrix::<f64, 3, 3>::from_fn(|i, j| c[(OUT_OF_PLANE[i], IN_PLANE[j])]);
        let e_b = -bb.lu().solve(&(ba * e_a)).unwrap();
        let mut e = SVector::<f64, 6>::zeros();
        for k in 0..3 {
            e[IN_PLANE[k]] = e_a[k];
            e[OUT_OF_PLANE[k]] = e_b[k];
        }
        let s = c * e;
        for k in 0..3 {
            // Two 3x3 solves of a well-conditioned matrix: rounding only.
            assert!(s[OUT_OF_PLANE[k]].abs() < 1e-14 * s.norm());
            assert!((s[IN_PLANE[k]] - (m.plane_stiffness() * e_a)[k]).abs() < 1e-14 * s.norm());
        }
    }

    #[test]
    fn plane_strain_uses_the_in_plane_block() {
        let m = LinearAnisotropic::new(coupled(), PlaneMode::PlaneStrain).unwrap();
        assert_eq!(m.plane_stiffness()[(2, 0)], coupled()[(5, 0)]);
        assert_eq!(m.plane_stiffness()[(1, 1)], coupled()[(1, 1)]);
    }
}
