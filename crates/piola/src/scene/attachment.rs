//! Attachments in scene files: the nodes of a deformable body inside a
//! region (scene coordinates at t = 0) held to a named rigid body, as a
//! muscle's tendon is held to a bone (`crate::attachment`).

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::Deserialize;

use super::boundary::RegionSpec;
use super::error::{at, engine_at, LocatedResult};
use crate::dim::{Dim, Spatial};
use crate::world::Model;

#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct AttachmentSpec {
    /// Name of a deformable body.
    pub body: String,
    /// Name of a rigid body (dynamic, kinematic or static).
    pub rigid_body: String,
    /// The nodes of `body` that are held, chosen at their rest positions;
    /// none of them may also be constrained.
    pub region: RegionSpec,
}

impl AttachmentSpec {
    /// Adds attachment `index` (JSON path `attachments[index]`) to `model`.
    pub(crate) fn add_to<const D: usize>(
        &self,
        index: usize,
        bodies: &BTreeMap<String, usize>,
        rigid_bodies: &BTreeMap<String, usize>,
        model: &mut Model<D>,
    ) -> LocatedResult<usize>
    where
        Dim<D>: Spatial<D>,
    {
        let path = format!("attachments[{index}]");
        let body = *bodies.get(&self.body).ok_or_else(|| {
            at(
                format!("{path}.body"),
                format!("no deformable body named '{}'", self.body),
            )
        })?;
        let rigid = *rigid_bodies.get(&self.rigid_body).ok_or_else(|| {
            at(
                format!("{path}.rigid_body"),
                format!("no rigid body named '{}'", self.rigid_body),
            )
        })?;
        let region_path = format!("{path}.region");
        let mesh = &model.deformables[body].mesh;
        let nodes = self
            .region
            .build::<D>(mesh, &region_path)?
            .select_nodes(mesh);
        if nodes.is_empty() {
            return Err(at(
                region_path,
                format!("selects no node of body '{}'", self.body),
            ));
        }
        model
            .attach(body, nodes, rigid)
            .map_err(|e| engine_at(path, e))
    }
}
