//! The `probes` section: output fields read at points or over regions of
//! deformable bodies, per frame into `probes.csv`.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::Deserialize;

use super::boundary::RegionSpec;
use super::error::{at, LocatedResult};
use super::vector::VectorSpec;
use crate::dim::{Dim, Spatial};
use crate::io::probe::{locate, Probe, ProbeField, ProbeSite, Reduction};
use crate::world::Model;

/// A probe: `field` of deformable body `body`, either `at` a point or over
/// a `region` combined by `reduce`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    /// Names the probe's rows in `probes.csv`.
    pub name: String,
    /// The deformable body it reads.
    pub body: String,
    pub field: ProbeField,
    /// A point of the body at rest (scene coordinates): nodal fields are
    /// interpolated there, cell fields read in the element that holds it.
    #[serde(default)]
    pub at: Option<VectorSpec>,
    /// Nodes (nodal fields) or elements (cell fields: those of a set of
    /// elements, else those whose nodes all lie in the region) to reduce.
    #[serde(default)]
    pub region: Option<RegionSpec>,
    /// How a region's values combine (required with `region`).
    #[serde(default)]
    pub reduce: Option<Reduction>,
}

impl ProbeSpec {
    /// Probe `index` (JSON path `probes[index]`) on `model`.
    pub(crate) fn build<const D: usize>(
        &self,
        index: usize,
        bodies: &BTreeMap<String, usize>,
        model: &Model<D>,
    ) -> LocatedResult<Probe>
    where
        Dim<D>: Spatial<D>,
    {
        let path = format!("probes[{index}]");
        if self.name.is_empty() {
            return Err(at(format!("{path}.name"), "name is empty"));
        }
        let b = *bodies.get(&self.body).ok_or_else(|| {
            at(
                format!("{path}.body"),
                format!("no deformable body named '{}'", self.body),
            )
        })?;
        let body = &model.deformables[b];
        let site = match (&self.at, &self.region, self.reduce) {
            (Some(point), None, None) => {
                let p = point.to::<D>(&format!("{path}.at"))?;
                let (element, weights) = locate(body, &p).ok_or_else(|| {
                    at(
                        format!("{path}.at"),
                        format!(
                            "the point {:?} is not inside body '{}' at rest",
                            p.as_slice(),
                            self.body
                        ),
                    )
                })?;
                ProbeSite::Point { element, weights }
            }
            (None, Some(region), Some(reduce)) => {
                let region_path = format!("{path}.region");
                let mesh = &body.mesh;
                let built = region.build::<D>(mesh, &region_path)?;
                let site = if self.field.is_nodal() {
                    if reduce == Reduction::Integral {
                        return Err(at(
                            format!("{path}.reduce"),
                            "an integral is of a cell field (a stress or strain); reduce a nodal field by mean, min or max",
                        ));
                    }
                    ProbeSite::Nodes {
                        nodes: built.select_nodes(mesh),
                        reduce,
                    }
                } else {
                    let elements = match region {
                        RegionSpec::Set(name) => mesh
                            .set(name)
                            .filter(|s| s.dimension == D)
                            .map(|s| s.elements.clone()),
                        _ => None,
                    };
                    let elements = elements.unwrap_or_else(|| {
                        let nodes = built.select_nodes(mesh);
                        (0..mesh.element_count() as u32)
                            .filter(|&e| {
                                mesh.element(e as usize)
                                    .iter()
                                    .all(|n| nodes.binary_search(n).is_ok())
                            })
                            .collect()
                    });
                    ProbeSite::Elements { elements, reduce }
                };
                if matches!(&site, ProbeSite::Nodes { nodes: v, .. } | ProbeSite::Elements { elements: v, .. } if v.is_empty())
                {
                    return Err(at(
                        region_path,
                        format!(
                            "the region holds no {} of body '{}'",
                            if self.field.is_nodal() {
                                "node"
                            } else {
                                "whole element"
                            },
                            self.body
                        ),
                    ));
                }
                site
            }
            (None, Some(_), None) => {
                return Err(at(
                    format!("{path}.reduce"),
                    "a probe over a region needs `reduce`: mean, min, max or integral",
                ))
            }
            (Some(_), _, _) if self.region.is_some() || self.reduce.is_some() => {
                return Err(at(
                    path,
                    "a probe reads either `at` a point or over a `region` with `reduce`, not both",
                ))
            }
            _ => {
                return Err(at(
                    path,
                    "a probe needs `at` (a point) or `region` with `reduce`",
                ))
            }
        };
        Ok(Probe {
            name: self.name.clone(),
            body: b,
            field: self.field,
            site,
        })
    }
}
