//! Lamé parameters from engineering constants, and the 2D reductions.

use crate::error::{PiolaError, Result};

/// How a 2D model stands for a 3D solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlaneMode {
    /// A slice of an infinitely thick body (out-of-plane strain is zero):
    /// the 3D Lamé parameters are used unchanged.
    #[default]
    PlaneStrain,
    /// A thin sheet (out-of-plane stress is zero): lambda becomes
    /// `2 lambda mu / (lambda + 2 mu)`.
    PlaneStress,
}

/// Lamé's constants `mu` (shear modulus) and `lambda`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lame {
    pub mu: f64,
    pub lambda: f64,
}

impl Lame {
    /// From Young's modulus E > 0 and Poisson's ratio nu in (-1, 1/2):
    /// `mu = E / (2 (1 + nu))`, `lambda = E nu / ((1 + nu)(1 - 2 nu))`.
    pub fn from_young_poisson(youngs_modulus: f64, poisson_ratio: f64) -> Result<Self> {
        if !(youngs_modulus.is_finite() && youngs_modulus > 0.0) {
            return Err(PiolaError::InvalidMaterial(format!(
                "youngs_modulus {youngs_modulus} must be a positive finite number"
            )));
        }
        if !(poisson_ratio.is_finite() && poisson_ratio > -1.0 && poisson_ratio < 0.5) {
            return Err(PiolaError::InvalidMaterial(format!(
                "poisson_ratio {poisson_ratio} must lie in the open interval (-1, 0.5)"
            )));
        }
        let (e, nu) = (youngs_modulus, poisson_ratio);
        Ok(Self {
            mu: e / (2.0 * (1.0 + nu)),
            lambda: e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
        })
    }

    /// Given directly; requires mu > 0 and a positive bulk modulus
    /// (`lambda + 2 mu / 3 > 0`), the same admissible set as nu in (-1, 1/2).
    pub fn new(mu: f64, lambda: f64) -> Result<Self> {
        if !(mu.is_finite() && mu > 0.0 && lambda.is_finite()) {
            return Err(PiolaError::InvalidMaterial(format!(
                "lame mu {mu} must be positive and lambda {lambda} finite"
            )));
        }
        if lambda + 2.0 * mu / 3.0 <= 0.0 {
            return Err(PiolaError::InvalidMaterial(format!(
                "lame lambda {lambda} with mu {mu} gives a non-positive bulk modulus"
            )));
        }
        Ok(Self { mu, lambda })
    }

    /// The P-wave modulus `lambda + 2 mu` (uniaxial-strain stiffness), which
    /// sets the dilatational wave speed `sqrt((lambda + 2 mu) / rho)`.
    pub fn p_wave_modulus(&self) -> f64 {
        self.lambda + 2.0 * self.mu
    }

    /// Young's modulus and Poisson's ratio of these constants.
    pub fn young_poisson(&self) -> (f64, f64) {
        let (mu, l) = (self.mu, self.lambda);
        (mu * (3.0 * l + 2.0 * mu) / (l + mu), l / (2.0 * (l + mu)))
    }

    /// The constants a 2D element uses for the given plane mode.
    pub fn for_plane(&self, mode: PlaneMode) -> Self {
        match mode {
            PlaneMode::PlaneStrain => *self,
            PlaneMode::PlaneStress => Self {
                mu: self.mu,
                lambda: 2.0 * self.lambda * self.mu / (self.lambda + 2.0 * self.mu),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_range() {
        let l = Lame::from_young_poisson(2.0e5, 0.3).unwrap();
        let (e, nu) = l.young_poisson();
        assert!((e - 2.0e5).abs() < 1e-9 && (nu - 0.3).abs() < 1e-14);
        assert!(Lame::from_young_poisson(1.0, 0.5).is_err());
        assert!(Lame::from_young_poisson(1.0, -1.0).is_err());
        assert!(Lame::from_young_poisson(-1.0, 0.2).is_err());
        assert!(Lame::from_young_poisson(1.0, f64::NAN).is_err());
        assert!(Lame::new(1.0, -0.7).is_err());
    }

    #[test]
    fn plane_stress_lambda() {
        // Plane stress: sigma_xx = E/(1-nu^2) (eps_xx + nu eps_yy), so
        // lambda* + 2 mu = E/(1-nu^2).
        let (e, nu) = (3.0, 0.25);
        let l = Lame::from_young_poisson(e, nu)
            .unwrap()
            .for_plane(PlaneMode::PlaneStress);
        assert!((l.lambda + 2.0 * l.mu - e / (1.0 - nu * nu)).abs() < 1e-14);
    }
}
