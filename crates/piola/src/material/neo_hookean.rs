//! Compressible Neo-Hookean elasticity (Bonet & Wood, "Nonlinear continuum
//! mechanics for finite element analysis", hyperelastic chapter):
//! `psi = mu/2 (I1 - D) - mu ln J + lambda/2 (ln J)²`,
//! `P = mu (F - F^-T) + lambda ln J F^-T`, with `I1 = |F|²`, `J = det F`.
//!
//! Written as `psi = mu/2 (I1 - D) + h(J)`, `P = mu F + h'(J) cof(F)` (using
//! `F^-T = cof(F)/J`), the only term that is undefined for collapsed or
//! inverted elements is `h`. Below the inversion threshold `J < J0` the
//! model uses the C² extension of `h` by its second-order Taylor polynomial
//! at `J0` (see [`super::invertible`]; Irving, Teran & Fedkiw 2004, section
//! 5): energy, stress and stress derivative are then defined and finite for
//! every F, continuous across `J0`, `P = dpsi/dF` holds on both sides, and
//! since `h'(J) < 0` and `h'' > 0` for `J < 1` the extension pushes any
//! compressed, collapsed or inverted element back towards `J > 0`. Both
//! branches are closed form: no SVD on the force path.

use super::invertible::{
    definite_tangent, determinant_derivatives, extend_below, Jet, PrincipalEnergy,
};
use super::{Lame, Material, MaterialPoint};
use crate::deformable::RestGroup;
use crate::dim::{ddot, Dim, EigenFilter, Matrix, Spatial, Tangent, Vector};
use crate::error::{PiolaError, Result};
use crate::linalg::lanes::{dot_lanes, MatrixLanes, LANES};
use crate::linalg::log::ln_normal;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeoHookean {
    pub lame: Lame,
    /// `J0`: below this volume ratio the volumetric energy is extrapolated.
    pub inversion_threshold: f64,
}

impl NeoHookean {
    /// Default `J0`. Elements of physical solids rarely lose more than 80% of
    /// their volume, so the exact model is kept where it matters, while the
    /// extension's restoring stiffness `h''(J0)` stays moderate.
    pub const DEFAULT_INVERSION_THRESHOLD: f64 = 0.2;

    /// `lame` as given (for a 2D model pass `lame.for_plane(mode)`), with the
    /// default inversion threshold.
    pub fn new(lame: Lame) -> Self {
        Self {
            lame,
            inversion_threshold: Self::DEFAULT_INVERSION_THRESHOLD,
        }
    }

    /// The same with threshold `J0`, which must lie in (0, 1).
    pub fn with_inversion_threshold(lame: Lame, inversion_threshold: f64) -> Result<Self> {
        if !(inversion_threshold > 0.0 && inversion_threshold < 1.0) {
            return Err(PiolaError::InvalidMaterial(format!(
                "neo-Hookean inversion_threshold {inversion_threshold} must lie in the open interval (0, 1)"
            )));
        }
        Ok(Self {
            lame,
            inversion_threshold,
        })
    }

    /// Whether `J` takes the exact branch through [`ln_normal`]: at or above
    /// the threshold and finite (NaN fails the comparison and so takes
    /// [`Self::volumetric`], which propagates it).
    #[inline(always)]
    fn exact_volumetric(&self, j: f64) -> bool {
        (j >= self.inversion_threshold) & (j <= f64::MAX)
    }

    /// `h'(J) = (lambda ln J - mu) / J` on the exact branch, as a product
    /// with `1/J`: that division runs alongside the logarithm instead of
    /// after it, off the stress's dependency chain (together with the vector
    /// lane check of `first_piola_lanes`, +5% on the beam).
    #[inline(always)]
    fn volumetric_slope(&self, j: f64) -> f64 {
        (self.lame.lambda * ln_normal(j) - self.lame.mu) * (1.0 / j)
    }

    /// `h'(J)` on either branch, each lane of the force loops' fallback
    /// exactly as a lone element.
    #[inline(always)]
    fn volumetric_slope_extended(&self, j: f64) -> f64 {
        if self.exact_volumetric(j) {
            self.volumetric_slope(j)
        } else {
            self.volumetric(j).d1
        }
    }

    /// `h'(J)` of a group of lanes, each exactly as a lone element: the
    /// exact branch for all at once when every lane takes it, lane by lane
    /// otherwise (rare: collapsed, inverted or non-finite elements).
    #[inline(always)]
    fn volumetric_slope_lanes(&self, j: &[f64; LANES]) -> [f64; LANES] {
        // `&`, not `&&` or `all`: one vector compare instead of a branch per lane.
        if j.iter()
            .fold(true, |exact, &j| exact & self.exact_volumetric(j))
        {
            j.map(|j| self.volumetric_slope(j))
        } else {
            j.map(|j| self.volumetric_slope_extended(j))
        }
    }

    /// `h(J) = -mu ln J + lambda/2 (ln J)²` and its derivatives, extended below `J0`.
    fn volumetric(&self, j: f64) -> Jet {
        let (mu, lambda) = (self.lame.mu, self.lame.lambda);
        extend_below(j, self.inversion_threshold, |j| {
            let l = j.ln();
            Jet {
                value: -mu * l + 0.5 * lambda * l * l,
                d1: (lambda * l - mu) / j,
                d2: (mu + lambda - lambda * l) / (j * j),
            }
        })
    }
}

impl<const D: usize> Material<D> for NeoHookean
where
    Dim<D>: Spatial<D>,
{
    fn energy_density(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> f64 {
        let h = self.volumetric(Dim::<D>::determinant(f));
        0.5 * self.lame.mu * (f.norm_squared() - D as f64) + h.value
    }

    #[inline(always)]
    fn first_piola(&self, f: &Matrix<D>, _: &MaterialPoint<D>) -> Matrix<D> {
        // The explicit hot path: one cofactor, J by Laplace expansion along
        // its first column, one log and one division above the threshold.
        let cof = Dim::<D>::cofactor(f);
        // Summed in the order of `dot_lanes`, so both paths agree bitwise.
        let mut j = 0.0;
        for i in 0..D {
            j += cof[(i, 0)] * f[(i, 0)];
        }
        self.lame.mu * f + cof * self.volumetric_slope_extended(j)
    }

    #[inline(always)]
    fn first_piola_lanes(
        &self,
        f: &MatrixLanes<D>,
        _: &[MaterialPoint<D>; LANES],
    ) -> MatrixLanes<D> {
        let cof = Dim::<D>::cofactor_lanes(f);
        let j = dot_lanes(&cof.0[0], &f.0[0]);
        let d1 = self.volumetric_slope_lanes(&j);
        MatrixLanes::scaled_sum(self.lame.mu, f, &d1, &cof)
    }

    #[inline(always)]
    fn node_forces_lanes(
        &self,
        ds: &MatrixLanes<D>,
        rest: RestGroup<'_, D>,
        _: &[MaterialPoint<D>; LANES],
    ) -> MatrixLanes<D> {
        // P = mu F + h'(J) cof(F), in the form of `MetricLanes`: no F, P or
        // product with Dm^-T; each lane exactly as a lone element.
        let cof = Dim::<D>::cofactor_lanes(ds);
        let j = rest.metric.volume_ratio(ds, &cof);
        let d1 = self.volumetric_slope_lanes(&j);
        let mu = [self.lame.mu; LANES];
        rest.metric
            .node_forces(&rest.metric.stretch(ds), &cof, &mu, &d1)
    }

    fn first_piola_differential(
        &self,
        f: &Matrix<D>,
        df: &Matrix<D>,
        _: &MaterialPoint<D>,
    ) -> Matrix<D> {
        // dJ = cof(F) : dF.
        let h = self.volumetric(Dim::<D>::determinant(f));
        let cof = Dim::<D>::cofactor(f);
        self.lame.mu * df
            + cof * (h.d2 * ddot(&cof, df))
            + Dim::<D>::cofactor_differential(f, df) * h.d1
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

impl<const D: usize> PrincipalEnergy<D> for NeoHookean {
    fn principal_stress(&self, s: &Vector<D>) -> Vector<D> {
        let (j, dj, _) = determinant_derivatives(s);
        self.lame.mu * s + dj * self.volumetric(j).d1
    }

    fn principal_hessian(&self, s: &Vector<D>) -> Matrix<D> {
        let (j, dj, ddj) = determinant_derivatives(s);
        let h = self.volumetric(j);
        Matrix::<D>::identity() * self.lame.mu + dj * dj.transpose() * h.d2 + ddj * h.d1
    }
}
