//! Constitutive models by their CLI names.

use piola::material::{Lame, LinearIsotropic, MaterialModel};
use piola::Result;

/// Names accepted by `--material`.
pub const MATERIAL_NAMES: &str = "linear";

pub fn material_by_name(name: &str, youngs: f64, poisson: f64) -> Result<MaterialModel> {
    let lame = Lame::from_young_poisson(youngs, poisson)?;
    match name {
        "linear" => Ok(MaterialModel::LinearIsotropic(LinearIsotropic::new(lame))),
        other => Err(piola::PiolaError::InvalidInput(format!(
            "unknown material '{other}' (available: {MATERIAL_NAMES})"
        ))),
    }
}
