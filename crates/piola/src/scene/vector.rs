//! Vectors in scene files: JSON arrays with one number per axis.

use std::borrow::Cow;

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::Deserialize;

use super::error::{at, LocatedResult};
use crate::dim::Vector;

/// A point or direction: `[x, y]` in 2D scenes, `[x, y, z]` in 3D ones. The
/// length is checked against `settings.dimension` when the scene is built
/// (the schema can only say "2 or 3").
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(transparent)]
pub struct VectorSpec(pub Vec<f64>);

impl JsonSchema for VectorSpec {
    fn schema_name() -> Cow<'static, str> {
        "Vector".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "One number per axis: [x, y] in 2D scenes, [x, y, z] in 3D scenes.",
            "type": "array",
            "items": { "type": "number" },
            "minItems": 2,
            "maxItems": 3
        })
    }
}

impl VectorSpec {
    /// The vector in D dimensions, or an error at `path` naming the length mismatch.
    pub(crate) fn to<const D: usize>(&self, path: &str) -> LocatedResult<Vector<D>> {
        if self.0.len() != D {
            return Err(at(
                path,
                format!("has {} components, a {D}D scene needs {D}", self.0.len()),
            ));
        }
        // serde_json already refuses non-finite numbers; kept for scenes built in code.
        if let Some(bad) = self.0.iter().find(|c| !c.is_finite()) {
            return Err(at(path, format!("component {bad} is not finite")));
        }
        Ok(Vector::<D>::from_column_slice(&self.0))
    }
}

/// The axis of a rotation given in a scene at `path`: none in 2D (the
/// out-of-plane axis, z), a nonzero 3-vector `axis` in 3D.
pub(super) fn rotation_axis<const D: usize>(
    axis: Option<&VectorSpec>,
    path: &str,
) -> LocatedResult<Vector<3>> {
    match (D, axis) {
        (2, None) => Ok(Vector::<3>::z()),
        (2, Some(_)) => Err(at(
            format!("{path}.axis"),
            "a 2D rotation is about the out-of-plane axis; leave axis out",
        )),
        (_, None) => Err(at(path, "a 3D rotation needs an axis")),
        (_, Some(a)) => {
            let a = a.to::<3>(&format!("{path}.axis"))?;
            if a.norm() == 0.0 {
                return Err(at(format!("{path}.axis"), "axis is zero"));
            }
            Ok(a)
        }
    }
}
