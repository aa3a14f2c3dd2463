//! Named materials: a constitutive model, its constants and the density.

use std::fmt;

use schemars::JsonSchema;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};

use super::error::{at, engine_at, LocatedResult};
use crate::material::{
    Corotated, Lame, LinearAnisotropic, LinearIsotropic, MaterialModel, Muscle, NeoHookean,
    PlaneMode, StVenantKirchhoff, StableNeoHookean, Voigt,
};

/// A material: density plus one constitutive model.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Mass density: kg/m^3 in 3D, kg/m^2 (per unit thickness) in 2D.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub density: f64,
    pub model: ModelSpec,
    /// 2D only: how the 2D model stands for a 3D solid (default plane strain).
    #[serde(default)]
    pub plane_mode: Option<PlaneModeSpec>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlaneModeSpec {
    PlaneStrain,
    PlaneStress,
}

/// The constitutive models of `docs/materials.md`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ModelSpec {
    /// Linear isotropic (small strain).
    Linear(Isotropic),
    StVenantKirchhoff(Isotropic),
    Corotated(Isotropic),
    NeoHookean(NeoHookeanSpec),
    StableNeoHookean(Isotropic),
    /// General linear anisotropic elasticity, a 6x6 Voigt stiffness.
    LinearAnisotropic(AnisotropicSpec),
    /// Transversely isotropic muscle with activation (the body's `activation` keys).
    Muscle(MuscleSpec),
}

/// Young's modulus (Pa) and Poisson's ratio.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Isotropic {
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub youngs_modulus: f64,
    #[schemars(extend("exclusiveMinimum" = -1.0, "exclusiveMaximum" = 0.5))]
    pub poisson_ratio: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NeoHookeanSpec {
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub youngs_modulus: f64,
    #[schemars(extend("exclusiveMinimum" = -1.0, "exclusiveMaximum" = 0.5))]
    pub poisson_ratio: f64,
    /// `J0` below which the volumetric term is extended by its Taylor polynomial.
    #[serde(default)]
    #[schemars(extend("exclusiveMinimum" = 0.0, "exclusiveMaximum" = 1.0))]
    pub inversion_threshold: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AnisotropicSpec {
    /// 6x6 symmetric positive definite stiffness (Pa), Voigt order
    /// xx, yy, zz, yz, xz, xy with engineering shear strains.
    #[schemars(length(equal = 6), inner(length(equal = 6)))]
    pub stiffness: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Small-strain constants of the Mooney–Rivlin matrix.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub youngs_modulus: f64,
    #[schemars(extend("exclusiveMinimum" = -1.0, "exclusiveMaximum" = 0.5))]
    pub poisson_ratio: f64,
    /// Share of the shear modulus carried by the `I2` term, in [0, 1) (default 0).
    #[serde(default)]
    #[schemars(range(min = 0.0), extend("exclusiveMaximum" = 1.0))]
    pub c2_fraction: f64,
    /// Maximum isometric fiber stress (Pa); Blemker et al. 2005 use 3e5.
    #[schemars(range(min = 0.0))]
    pub max_isometric_stress: f64,
}

/// A body's material: the name of an entry of `materials`, or a material inline.
#[derive(Debug, Clone, PartialEq, JsonSchema)]
#[serde(untagged)]
pub enum MaterialRef {
    Named(String),
    Inline(MaterialSpec),
}

// Hand-written so that errors inside an inline material keep their JSON path
// (serde's untagged enums buffer the input and report only "no variant matched").
impl<'de> Deserialize<'de> for MaterialRef {
    fn deserialize<De: Deserializer<'de>>(deserializer: De) -> Result<Self, De::Error> {
        struct RefVisitor;
        impl<'de> Visitor<'de> for RefVisitor {
            type Value = MaterialRef;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("the name of a material or a material object")
            }
            fn visit_str<E: de::Error>(self, name: &str) -> Result<MaterialRef, E> {
                Ok(MaterialRef::Named(name.to_owned()))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<MaterialRef, A::Error> {
                MaterialSpec::deserialize(de::value::MapAccessDeserializer::new(map))
                    .map(MaterialRef::Inline)
            }
        }
        deserializer.deserialize_any(RefVisitor)
    }
}

/// A built material: the engine model and what the scene needs besides it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BuiltMaterial {
    pub model: MaterialModel,
    pub density: f64,
    /// The isotropic constants (after the plane reduction), for
    /// stiffness-proportional damping; `None` for anisotropic stiffness.
    pub lame: Option<Lame>,
    pub plane_mode: PlaneMode,
}

impl MaterialSpec {
    /// The engine model for a `dimension`-D scene; errors are reported at `path`.
    pub(crate) fn build(&self, dimension: usize, path: &str) -> LocatedResult<BuiltMaterial> {
        if !(self.density.is_finite() && self.density > 0.0) {
            return Err(at(
                format!("{path}.density"),
                format!("density {} must be positive", self.density),
            ));
        }
        if dimension == 3 && self.plane_mode.is_some() {
            return Err(at(
                format!("{path}.plane_mode"),
                "plane_mode applies to 2D scenes only",
            ));
        }
        let mode = match self.plane_mode {
            Some(PlaneModeSpec::PlaneStress) => PlaneMode::PlaneStress,
            _ => PlaneMode::PlaneStrain,
        };
        let model_path = format!("{path}.model");
        let lame_of = |youngs: f64, poisson: f64| -> LocatedResult<Lame> {
            let lame = Lame::from_young_poisson(youngs, poisson)
                .map_err(|e| engine_at(model_path.clone(), e))?;
            Ok(if dimension == 2 {
                lame.for_plane(mode)
            } else {
                lame
            })
        };
        let engine = |r: crate::Result<MaterialModel>| r.map_err(|e| engine_at(&model_path, e));
        let (model, lame) = match &self.model {
            ModelSpec::Linear(c) => {
                let lame = lame_of(c.youngs_modulus, c.poisson_ratio)?;
                (LinearIsotropic::new(lame).into(), Some(lame))
            }
            ModelSpec::StVenantKirchhoff(c) => {
                let lame = lame_of(c.youngs_modulus, c.poisson_ratio)?;
                (StVenantKirchhoff::new(lame).into(), Some(lame))
            }
            ModelSpec::Corotated(c) => {
                let lame = lame_of(c.youngs_modulus, c.poisson_ratio)?;
                (Corotated::new(lame).into(), Some(lame))
            }
            ModelSpec::NeoHookean(c) => {
                let lame = lame_of(c.youngs_modulus, c.poisson_ratio)?;
                let model = match c.inversion_threshold {
                    None => NeoHookean::new(lame).into(),
                    Some(j0) => {
                        engine(NeoHookean::with_inversion_threshold(lame, j0).map(Into::into))?
                    }
                };
                (model, Some(lame))
            }
            ModelSpec::StableNeoHookean(c) => {
                let lame = lame_of(c.youngs_modulus, c.poisson_ratio)?;
                (
                    engine(StableNeoHookean::new(lame).map(Into::into))?,
                    Some(lame),
                )
            }
            ModelSpec::LinearAnisotropic(c) => {
                let rows = &c.stiffness;
                let shape_ok = rows.len() == 6 && rows.iter().all(|r| r.len() == 6);
                if !shape_ok {
                    return Err(at(
                        format!("{model_path}.linear_anisotropic.stiffness"),
                        "must be 6 rows of 6 numbers",
                    ));
                }
                let voigt = Voigt::from_fn(|i, j| rows[i][j]);
                (
                    engine(LinearAnisotropic::new(voigt, mode).map(Into::into))?,
                    None,
                )
            }
            ModelSpec::Muscle(c) => {
                if self.plane_mode == Some(PlaneModeSpec::PlaneStress) {
                    return Err(at(
                        format!("{path}.plane_mode"),
                        "the muscle model has no plane-stress reduction",
                    ));
                }
                // The muscle matrix takes 3D constants as given (its volumetric
                // penalty is its own quasi-incompressibility, not a plane reduction).
                let lame = Lame::from_young_poisson(c.youngs_modulus, c.poisson_ratio)
                    .map_err(|e| engine_at(&model_path, e))?;
                let muscle = Muscle::new(lame, c.c2_fraction, c.max_isometric_stress);
                (engine(muscle.map(Into::into))?, Some(lame))
            }
        };
        Ok(BuiltMaterial {
            model,
            density: self.density,
            lame,
            plane_mode: mode,
        })
    }
}
