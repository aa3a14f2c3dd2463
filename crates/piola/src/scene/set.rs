//! Named sets defined in a scene (a body's `sets`), added to the sets of
//! its mesh file so that constraints, loads and probes name them alike.

use schemars::JsonSchema;
use serde::Deserialize;

use super::boundary::RegionSpec;
use super::error::{at, LocatedResult};
use crate::deformable::{MeshSet, SimplexMesh};
use crate::dim::{Dim, Spatial};

/// A named set of one kind: exactly one of `nodes`, `elements`, `facets`
/// and `boundary`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SetSpec {
    /// Unique among the body's sets, those of its mesh file included.
    pub name: String,
    /// The nodes of a region (a set of dimension 0).
    #[serde(default)]
    pub nodes: Option<RegionSpec>,
    /// The elements whose nodes all lie in a region (dimension D).
    #[serde(default)]
    pub elements: Option<RegionSpec>,
    /// The boundary facets of the body whose nodes all lie in a region
    /// (dimension D - 1).
    #[serde(default)]
    pub facets: Option<RegionSpec>,
    /// The surface of a named set of elements: the facets of its elements
    /// that no other element of the set shares (dimension D - 1).
    #[serde(default)]
    pub boundary: Option<String>,
}

impl SetSpec {
    /// Adds the set to `mesh.sets` (JSON path `path`).
    pub(crate) fn add_to<const D: usize>(
        &self,
        mesh: &mut SimplexMesh<D>,
        path: &str,
    ) -> LocatedResult<()>
    where
        Dim<D>: Spatial<D>,
    {
        if self.name.is_empty() {
            return Err(at(format!("{path}.name"), "name is empty"));
        }
        if mesh.set(&self.name).is_some() {
            return Err(at(
                format!("{path}.name"),
                format!(
                    "set '{}' already exists (from the mesh file or an earlier entry)",
                    self.name
                ),
            ));
        }
        let given = [
            self.nodes.is_some(),
            self.elements.is_some(),
            self.facets.is_some(),
            self.boundary.is_some(),
        ];
        if given.iter().filter(|&&g| g).count() != 1 {
            return Err(at(
                path,
                "a set is exactly one of `nodes`, `elements`, `facets` (each a region) or `boundary` (the name of a set of elements)",
            ));
        }
        let mut set = MeshSet {
            name: self.name.clone(),
            dimension: 0,
            nodes: Vec::new(),
            facets: Vec::new(),
            elements: Vec::new(),
        };
        if let Some(region) = &self.nodes {
            set.nodes = region
                .build::<D>(mesh, &format!("{path}.nodes"))?
                .select_nodes(mesh);
        } else if let Some(region) = &self.elements {
            let nodes = region
                .build::<D>(mesh, &format!("{path}.elements"))?
                .select_nodes(mesh);
            set.dimension = D;
            set.elements = (0..mesh.element_count() as u32)
                .filter(|&e| {
                    mesh.element(e as usize)
                        .iter()
                        .all(|n| nodes.binary_search(n).is_ok())
                })
                .collect();
        } else if let Some(region) = &self.facets {
            set.dimension = D - 1;
            for facet in region
                .build::<D>(mesh, &format!("{path}.facets"))?
                .select_facets(mesh)
            {
                let mut nodes = facet.nodes;
                nodes.sort_unstable();
                set.facets.extend(nodes);
            }
        } else if let Some(name) = &self.boundary {
            let boundary_path = format!("{path}.boundary");
            let of = mesh.set(name).ok_or_else(|| {
                at(
                    &boundary_path,
                    format!("no set '{name}' (a set must be defined before its boundary)"),
                )
            })?;
            if of.dimension != D {
                return Err(at(
                    &boundary_path,
                    format!(
                        "set '{name}' is of dimension {}: a boundary is that of a set of elements (dimension {D})",
                        of.dimension
                    ),
                ));
            }
            set.dimension = D - 1;
            set.facets = mesh.surface_of(&of.elements);
        }
        if set.dimension > 0 {
            let mut nodes: Vec<u32> = match set.dimension == D {
                true => set
                    .elements
                    .iter()
                    .flat_map(|&e| mesh.element(e as usize).to_vec())
                    .collect(),
                false => set.facets.clone(),
            };
            nodes.sort_unstable();
            nodes.dedup();
            set.nodes = nodes;
        }
        if set.nodes.is_empty() {
            return Err(at(
                path,
                format!(
                    "set '{}' is empty: it holds no {} of the body",
                    self.name,
                    match set.dimension {
                        0 => "node",
                        d if d == D => "whole element",
                        _ => "facet",
                    }
                ),
            ));
        }
        mesh.sets.push(set);
        Ok(())
    }
}
