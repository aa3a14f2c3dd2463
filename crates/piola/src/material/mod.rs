//! Constitutive models behind one trait: energy density, first Piola–Kirchhoff
//! stress `P(F)`, its differential `dP(F; dF)`, and a definiteness-fixed
//! stress derivative for implicit solves.

mod lame;
mod linear_isotropic;

pub use lame::{Lame, PlaneMode};
pub use linear_isotropic::LinearIsotropic;

use crate::dim::{Dim, Matrix, Spatial, Tangent, Vector};

/// Per-element data a model may read besides F.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialPoint<const D: usize> {
    /// Unit fiber direction in material (rest) coordinates; used by muscle.
    pub fiber: Vector<D>,
    /// Muscle activation in [0, 1]; ignored by passive models.
    pub activation: f64,
}

impl<const D: usize> Default for MaterialPoint<D> {
    fn default() -> Self {
        let mut fiber = Vector::<D>::zeros();
        fiber[0] = 1.0;
        Self {
            fiber,
            activation: 0.0,
        }
    }
}

/// A hyperelastic constitutive model in D dimensions.
///
/// Contract (checked for every model by finite differences in the tests):
/// `first_piola = d energy_density / dF`, `first_piola_differential(F, dF)`
/// is the directional derivative of `first_piola`, and `stress_derivative_definite`
/// is a positive semi-definite approximation of `dP/dF` that equals it
/// wherever `dP/dF` is already positive semi-definite.
pub trait Material<const D: usize>: Send + Sync + std::fmt::Debug
where
    Dim<D>: Spatial<D>,
{
    /// Strain energy per unit rest volume.
    fn energy_density(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> f64;

    /// First Piola–Kirchhoff stress `P = dPsi/dF`.
    fn first_piola(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D>;

    /// Differential `dP = (dP/dF) : dF`.
    fn first_piola_differential(
        &self,
        f: &Matrix<D>,
        df: &Matrix<D>,
        point: &MaterialPoint<D>,
    ) -> Matrix<D>;

    /// `dP/dF` made positive semi-definite, for Newton's method.
    fn stress_derivative_definite(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Tangent<D>;

    /// The P-wave modulus (lambda + 2 mu for isotropic models, the largest
    /// stiffness for anisotropic ones) at rest, for the CFL time step
    /// estimate `c = sqrt(modulus / density)`.
    fn wave_modulus(&self) -> f64;
}

/// Full `dP/dF` assembled column by column from the differential.
pub fn tangent_from_differential<const D: usize, M: Material<D> + ?Sized>(
    material: &M,
    f: &Matrix<D>,
    point: &MaterialPoint<D>,
) -> Tangent<D>
where
    Dim<D>: Spatial<D>,
{
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let mut e = Matrix::<D>::zeros();
            e[(i, j)] = 1.0;
            material.first_piola_differential(f, &e, point)
        })
    })
}

/// Any of the constitutive models, as stored by a body.
#[derive(Debug, Clone, PartialEq)]
pub enum MaterialModel {
    LinearIsotropic(LinearIsotropic),
}

/// A computation that is monomorphised per material model: a hot loop is
/// written once as `visit<M: Material<D>>` and [`MaterialModel::visit`]
/// dispatches with one `match` outside the loop.
pub trait MaterialVisitor<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    type Output;
    fn visit<M: Material<D>>(self, material: &M) -> Self::Output;
}

impl MaterialModel {
    pub fn visit<const D: usize, V: MaterialVisitor<D>>(&self, visitor: V) -> V::Output
    where
        Dim<D>: Spatial<D>,
    {
        match self {
            MaterialModel::LinearIsotropic(m) => visitor.visit(m),
        }
    }
}

impl<const D: usize> Material<D> for MaterialModel
where
    Dim<D>: Spatial<D>,
{
    fn energy_density(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> f64 {
        match self {
            MaterialModel::LinearIsotropic(m) => m.energy_density(f, point),
        }
    }

    fn first_piola(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        match self {
            MaterialModel::LinearIsotropic(m) => m.first_piola(f, point),
        }
    }

    fn first_piola_differential(
        &self,
        f: &Matrix<D>,
        df: &Matrix<D>,
        point: &MaterialPoint<D>,
    ) -> Matrix<D> {
        match self {
            MaterialModel::LinearIsotropic(m) => m.first_piola_differential(f, df, point),
        }
    }

    fn stress_derivative_definite(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Tangent<D> {
        match self {
            MaterialModel::LinearIsotropic(m) => m.stress_derivative_definite(f, point),
        }
    }

    fn wave_modulus(&self) -> f64 {
        match self {
            MaterialModel::LinearIsotropic(m) => <LinearIsotropic as Material<D>>::wave_modulus(m),
        }
    }
}
