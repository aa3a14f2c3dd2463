//! The `outputs` section: which per-element arrays the frames write.

use schemars::JsonSchema;
use serde::Deserialize;

use crate::io::point_field::PointField;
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
    /// Nodal arrays: von Mises or a cell field by volume averaging or L2
    /// projection, e.g. `"von_mises_l2_projection"` (default none).
    #[serde(default)]
    pub point_fields: Vec<PointField>,
}

fn default_cell_fields() -> Vec<CellField> {
    CellField::DEFAULT.to_vec()
}

impl OutputsSpec {
    /// The cell fields, each once, in the order given.
    pub(crate) fn cell_fields(&self) -> Vec<CellField> {
        once_each(&self.cell_fields)
    }

    /// The point fields, each once, in the order given.
    pub(crate) fn point_fields(&self) -> Vec<PointField> {
        once_each(&self.point_fields)
    }
}

fn once_each<T: Copy + PartialEq>(items: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for &item in items {
        if !out.contains(&item) {
            out.push(item);
        }
    }
    out
}
