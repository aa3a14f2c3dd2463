//! Constitutive models by their CLI names.

use piola::material::{
    Corotated, Lame, LinearIsotropic, MaterialModel, NeoHookean, StVenantKirchhoff,
    StableNeoHookean,
};
use piola::Result;

/// Names accepted by `--material`.
pub const MATERIAL_NAMES: &str = "linear, stvk, corotated, neo-hookean, stable-neo-hookean";

/// An isotropic model from its name and (E, nu).
pub fn material_by_name(name: &str, youngs: f64, poisson: f64) -> Result<MaterialModel> {
    let lame = Lame::from_young_poisson(youngs, poisson)?;
    Ok(match name {
        "linear" => MaterialModel::LinearIsotropic(LinearIsotropic::new(lame)),
        "stvk" => MaterialModel::StVenantKirchhoff(StVenantKirchhoff::new(lame)),
        "corotated" => MaterialModel::Corotated(Corotated::new(lame)),
        "neo-hookean" => MaterialModel::NeoHookean(NeoHookean::new(lame)),
        "stable-neo-hookean" => MaterialModel::StableNeoHookean(StableNeoHookean::new(lame)?),
        other => {
            return Err(piola::PiolaError::InvalidInput(format!(
                "unknown material '{other}' (available: {MATERIAL_NAMES})"
            )))
        }
    })
}
