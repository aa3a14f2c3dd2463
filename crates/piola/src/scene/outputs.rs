//! The `outputs` section: which per-element arrays the frames write.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::io::series::CellField;
use crate::io::vtk::VtuEncoding;

/// What the `.vtu` frames hold besides the displacement, the velocity and
/// the cell arrays `J`, `von_mises`, `activation` and `body`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OutputsSpec {
    /// Extra cell arrays (default `["cauchy_stress", "principal_stresses"]`;
    /// `[]` for none).
    #[serde(default = "default_cell_fields")]
    pub cell_fields: Vec<CellField>,
    /// How the frames store their arrays: `"compressed"` (default; zlib
    /// binary, exact, about 40% of the text's size) or `"ascii"`.
    #[serde(default)]
    pub vtu_encoding: VtuEncoding,
}

fn default_cell_fields() -> Vec<CellField> {
    CellField::DEFAULT.to_vec()
}

impl OutputsSpec {
    /// The fields, each once, in the order given.
    pub(crate) fn cell_fields(&self) -> Vec<CellField> {
        let mut out: Vec<CellField> = Vec::new();
        for &field in &self.cell_fields {
            if !out.contains(&field) {
                out.push(field);
            }
        }
        out
    }
}
