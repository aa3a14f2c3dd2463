//! Constitutive models behind one trait: energy density, first Piola–Kirchhoff
//! stress `P(F)`, its differential `dP(F; dF)`, and a definiteness-fixed
//! stress derivative for implicit solves.

mod corotated;
pub mod invertible;
mod lame;
mod linear_anisotropic;
mod linear_isotropic;
mod muscle;
mod neo_hookean;
mod st_venant_kirchhoff;
mod stable_neo_hookean;

pub use crate::dim::EigenFilter;
pub use corotated::Corotated;
pub use lame::{Lame, PlaneMode};
pub use linear_anisotropic::{LinearAnisotropic, Voigt};
pub use linear_isotropic::LinearIsotropic;
pub use muscle::Muscle;
pub use neo_hookean::NeoHookean;
pub use st_venant_kirchhoff::StVenantKirchhoff;
pub use stable_neo_hookean::StableNeoHookean;

use crate::deformable::RestGroup;
use crate::dim::{inverse, Dim, Matrix, Spatial, Tangent, Vector};
use crate::linalg::lanes::{MatrixLanes, LANES};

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

    /// [`Material::first_piola`] of [`LANES`] elements at once (lane l at
    /// `points[l]`), bitwise equal to it lane by lane: the explicit force
    /// loop's call. Models whose stress is closed form override it with
    /// lane-wise arithmetic that compiles to SIMD; the default evaluates the
    /// lanes one after the other.
    #[inline(always)]
    fn first_piola_lanes(
        &self,
        f: &MatrixLanes<D>,
        points: &[MaterialPoint<D>; LANES],
    ) -> MatrixLanes<D> {
        let mut p = MatrixLanes::ZERO;
        for (l, point) in points.iter().enumerate() {
            p.set_lane(l, &self.first_piola(&f.lane(l), point));
        }
        p
    }

    /// Node forces `G = P(F) B` (columns: the forces on nodes 1..D) of
    /// [`LANES`] elements from their edge matrices `Ds`: the explicit force
    /// loop's call. The default forms `F = Ds Dm^-1`,
    /// [`Material::first_piola_lanes`] and `G = -V P Dm^-T`; models whose
    /// stress is `a F + b cof(F)` override it with the cheaper, equal form of
    /// [`crate::deformable::MetricLanes`].
    #[inline(always)]
    fn node_forces_lanes(
        &self,
        ds: &MatrixLanes<D>,
        rest: RestGroup<'_, D>,
        points: &[MaterialPoint<D>; LANES],
    ) -> MatrixLanes<D> {
        let p = self.first_piola_lanes(&rest.edges.deformation_gradient(ds), points);
        rest.edges.node_forces(&p)
    }

    /// Differential `dP = (dP/dF) : dF`.
    fn first_piola_differential(
        &self,
        f: &Matrix<D>,
        df: &Matrix<D>,
        point: &MaterialPoint<D>,
    ) -> Matrix<D>;

    /// `dP/dF` made positive semi-definite for Newton's method, its
    /// negative curvatures changed by `filter`; the exact `dP/dF` where
    /// that is positive semi-definite.
    fn stress_derivative_definite(
        &self,
        f: &Matrix<D>,
        point: &MaterialPoint<D>,
        filter: EigenFilter,
    ) -> Tangent<D>;

    /// Cauchy stress `sigma = P F^T / J` (zero for a collapsed element,
    /// J = 0). The small-strain models override it with the stress they
    /// define, `P` itself (Hooke's law exactly, not its push-forward).
    fn cauchy_stress(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        let j = Dim::<D>::determinant(f);
        if j.abs() > f64::MIN_POSITIVE {
            self.first_piola(f, point) * f.transpose() / j
        } else {
            Matrix::<D>::zeros()
        }
    }

    /// Second Piola–Kirchhoff stress `S = F^-1 P` (zero for a singular F).
    /// Models defined through S (St. Venant–Kirchhoff) give it directly,
    /// which holds for a singular F too.
    fn second_piola_stress(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        inverse(f).map_or(Matrix::<D>::zeros(), |f_inv| {
            f_inv * self.first_piola(f, point)
        })
    }

    /// 2D only: the out-of-plane Cauchy stress `sigma_zz` of a plane-strain
    /// element, from the 3D model whose restriction to `F_zz = 1` the 2D
    /// model is; `None` for models whose 2D energy is a two-dimensional one
    /// of its own (stable Neo-Hookean, muscle) and for 3D.
    fn plane_strain_stress_zz(&self, _f: &Matrix<D>, _point: &MaterialPoint<D>) -> Option<f64> {
        None
    }

    /// Whether the model reads `MaterialPoint` (fiber, activation). Hot loops
    /// skip loading the per-element point data for models that do not.
    fn uses_material_point(&self) -> bool {
        false
    }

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
    tangent_of(|df| material.first_piola_differential(f, df, point))
}

/// The tangent `T[i][j] = differential(E_ij)` of a linear map `dF -> dP`.
pub(crate) fn tangent_of<const D: usize>(
    differential: impl Fn(&Matrix<D>) -> Matrix<D>,
) -> Tangent<D> {
    std::array::from_fn(|i| {
        std::array::from_fn(|j| {
            let mut e = Matrix::<D>::zeros();
            e[(i, j)] = 1.0;
            differential(&e)
        })
    })
}

/// Any of the constitutive models, for bodies that choose one at run time.
///
/// It implements [`Material`] itself by dispatching (one `match` per call);
/// hot loops should instead call [`MaterialModel::visit`] once, outside the
/// loop, so the loop body is monomorphised for the concrete model.
// The anisotropic variant carries its 6x6 and reduced 3x3 stiffness inline
// (~380 bytes). A body stores one model, not one per element, so the size is
// immaterial, and keeping it inline keeps the enum `Copy` and free of a
// pointer chase in the force loop.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MaterialModel {
    LinearIsotropic(LinearIsotropic),
    LinearAnisotropic(LinearAnisotropic),
    StVenantKirchhoff(StVenantKirchhoff),
    Corotated(Corotated),
    NeoHookean(NeoHookean),
    StableNeoHookean(StableNeoHookean),
    Muscle(Muscle),
}

/// A computation generic over the model, run by [`MaterialModel::visit`].
pub trait MaterialVisitor<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    type Output;
    fn visit<M: Material<D>>(self, material: &M) -> Self::Output;
}

impl MaterialModel {
    /// Run `visitor` with the concrete model (static dispatch inside).
    pub fn visit<const D: usize, V: MaterialVisitor<D>>(&self, visitor: V) -> V::Output
    where
        Dim<D>: Spatial<D>,
    {
        match self {
            Self::LinearIsotropic(m) => visitor.visit(m),
            Self::LinearAnisotropic(m) => visitor.visit(m),
            Self::StVenantKirchhoff(m) => visitor.visit(m),
            Self::Corotated(m) => visitor.visit(m),
            Self::NeoHookean(m) => visitor.visit(m),
            Self::StableNeoHookean(m) => visitor.visit(m),
            Self::Muscle(m) => visitor.visit(m),
        }
    }

    /// The model as a trait object (for code that is not performance critical).
    pub fn as_material<const D: usize>(&self) -> &dyn Material<D>
    where
        Dim<D>: Spatial<D>,
    {
        match self {
            Self::LinearIsotropic(m) => m,
            Self::LinearAnisotropic(m) => m,
            Self::StVenantKirchhoff(m) => m,
            Self::Corotated(m) => m,
            Self::NeoHookean(m) => m,
            Self::StableNeoHookean(m) => m,
            Self::Muscle(m) => m,
        }
    }
}

impl<const D: usize> Material<D> for MaterialModel
where
    Dim<D>: Spatial<D>,
{
    fn uses_material_point(&self) -> bool {
        true
    }

    fn energy_density(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> f64 {
        self.as_material::<D>().energy_density(f, point)
    }

    fn first_piola(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        self.as_material::<D>().first_piola(f, point)
    }

    fn first_piola_lanes(
        &self,
        f: &MatrixLanes<D>,
        points: &[MaterialPoint<D>; LANES],
    ) -> MatrixLanes<D> {
        self.as_material::<D>().first_piola_lanes(f, points)
    }

    fn node_forces_lanes(
        &self,
        ds: &MatrixLanes<D>,
        rest: RestGroup<'_, D>,
        points: &[MaterialPoint<D>; LANES],
    ) -> MatrixLanes<D> {
        self.as_material::<D>().node_forces_lanes(ds, rest, points)
    }

    fn first_piola_differential(
        &self,
        f: &Matrix<D>,
        df: &Matrix<D>,
        point: &MaterialPoint<D>,
    ) -> Matrix<D> {
        self.as_material::<D>()
            .first_piola_differential(f, df, point)
    }

    fn stress_derivative_definite(
        &self,
        f: &Matrix<D>,
        point: &MaterialPoint<D>,
        filter: EigenFilter,
    ) -> Tangent<D> {
        self.as_material::<D>()
            .stress_derivative_definite(f, point, filter)
    }

    fn cauchy_stress(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        self.as_material::<D>().cauchy_stress(f, point)
    }

    fn second_piola_stress(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Matrix<D> {
        self.as_material::<D>().second_piola_stress(f, point)
    }

    fn plane_strain_stress_zz(&self, f: &Matrix<D>, point: &MaterialPoint<D>) -> Option<f64> {
        self.as_material::<D>().plane_strain_stress_zz(f, point)
    }

    fn wave_modulus(&self) -> f64 {
        self.as_material::<D>().wave_modulus()
    }
}

/// [`Material::plane_strain_stress_zz`] of a model whose 2D form is its 3D
/// form at `F = diag(F_2D, 1)`: `sigma_zz` of the 3D model there.
pub(crate) fn restricted_stress_zz<const D: usize, M: Material<3>>(
    model: &M,
    f: &Matrix<D>,
) -> Option<f64> {
    (D == 2).then(|| {
        let f3 = Matrix::<3>::from_fn(|i, j| match (i < 2 && j < 2, i == j) {
            (true, _) => f[(i, j)],
            (false, diagonal) => f64::from(u8::from(diagonal)),
        });
        model.cauchy_stress(&f3, &MaterialPoint::default())[(2, 2)]
    })
}

macro_rules! impl_from_model {
    ($($model:ident),*) => {
        $(impl From<$model> for MaterialModel {
            fn from(m: $model) -> Self {
                Self::$model(m)
            }
        })*
    };
}

impl_from_model!(
    LinearIsotropic,
    LinearAnisotropic,
    StVenantKirchhoff,
    Corotated,
    NeoHookean,
    StableNeoHookean,
    Muscle
);
