//! Point (nodal) arrays of the frames and probes: von Mises and the cell
//! fields made nodal by volume averaging or L2 projection
//! ([`crate::deformable::nodal_values`]). Tensors are made nodal component
//! by component; von Mises and the principal stresses are then those of
//! the nodal Cauchy stress, as finite-element post-processors do.

use std::borrow::Cow;

use nalgebra::Matrix3;
use rayon::prelude::*;
use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};

use super::series::CellField;
use crate::deformable::{
    element_output, nodal_values, principal_stresses, von_mises, DeformableModel, DeformableState,
    ElementOutput, NodalMethod,
};
use crate::dim::{Dim, Spatial};

/// A per-element quantity that has nodal values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodalQuantity {
    VonMises,
    Cell(CellField),
}

/// A nodal field: `quantity` made nodal by `method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PointField {
    pub quantity: NodalQuantity,
    pub method: NodalMethod,
}

/// Names `{quantity}_{method}`, by quantity ([`NodalQuantity::index`]) and
/// method ([`NodalMethod::ALL`]).
const NAMES: [[&str; 2]; 7] = [
    ["von_mises_volume_average", "von_mises_l2_projection"],
    [
        "cauchy_stress_volume_average",
        "cauchy_stress_l2_projection",
    ],
    [
        "principal_stresses_volume_average",
        "principal_stresses_l2_projection",
    ],
    [
        "second_piola_stress_volume_average",
        "second_piola_stress_l2_projection",
    ],
    ["green_strain_volume_average", "green_strain_l2_projection"],
    ["small_strain_volume_average", "small_strain_l2_projection"],
    [
        "deformation_gradient_volume_average",
        "deformation_gradient_l2_projection",
    ],
];

impl NodalQuantity {
    /// Every quantity, in the order of the docs.
    pub fn all() -> impl Iterator<Item = NodalQuantity> {
        std::iter::once(NodalQuantity::VonMises).chain(CellField::ALL.map(NodalQuantity::Cell))
    }

    fn index(self) -> usize {
        match self {
            NodalQuantity::VonMises => 0,
            NodalQuantity::Cell(f) => 1 + CellField::ALL.iter().position(|&g| g == f).unwrap(),
        }
    }

    /// Values per node in the `.vtu`: 1, 3 (a vector) or 9 (a tensor).
    pub fn components(self) -> usize {
        match self {
            NodalQuantity::VonMises => 1,
            NodalQuantity::Cell(f) => f.components(),
        }
    }

    /// The tensor whose nodal values it is computed from.
    fn tensor(self) -> CellField {
        match self {
            NodalQuantity::VonMises | NodalQuantity::Cell(CellField::PrincipalStresses) => {
                CellField::CauchyStress
            }
            NodalQuantity::Cell(f) => f,
        }
    }
}

impl PointField {
    /// Every nodal field, in the order of the docs.
    pub fn all() -> impl Iterator<Item = PointField> {
        NodalQuantity::all()
            .flat_map(|quantity| NodalMethod::ALL.map(|method| PointField { quantity, method }))
    }

    /// Its name in the `.vtu` frames and in scene files.
    pub fn name(self) -> &'static str {
        let m = NodalMethod::ALL
            .iter()
            .position(|&m| m == self.method)
            .unwrap();
        NAMES[self.quantity.index()][m]
    }

    /// The field named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::all().find(|f| f.name() == name)
    }
}

impl<'de> serde::Deserialize<'de> for PointField {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        let name = String::deserialize(d)?;
        PointField::from_name(&name).ok_or_else(|| {
            let names: Vec<String> = PointField::all()
                .map(|f| format!("`{}`", f.name()))
                .collect();
            serde::de::Error::custom(format!(
                "unknown point field `{name}`, expected one of {}",
                names.join(", ")
            ))
        })
    }
}

impl JsonSchema for PointField {
    fn schema_name() -> Cow<'static, str> {
        "PointField".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        let names: Vec<&str> = PointField::all().map(PointField::name).collect();
        json_schema!({
            "description": "A nodal field: von Mises or a cell field, by volume-weighted averaging or L2 projection onto the nodes (`{field}_volume_average`, `{field}_l2_projection`).",
            "type": "string",
            "enum": names
        })
    }
}

/// The element outputs of one body at its state, and their nodal tensors,
/// each computed once.
pub struct NodalTensors<'a, const D: usize> {
    body: &'a DeformableModel<D>,
    state: &'a DeformableState<D>,
    tensors: Vec<(CellField, NodalMethod, Vec<[f64; 9]>)>,
}

impl<'a, const D: usize> NodalTensors<'a, D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(body: &'a DeformableModel<D>, state: &'a DeformableState<D>) -> Self {
        Self {
            body,
            state,
            tensors: Vec::new(),
        }
    }

    /// The outputs of element `e`.
    pub fn output(&self, e: usize) -> ElementOutput<D> {
        element_output(self.body, &self.state.positions, &self.state.activations, e)
    }

    /// The values of `field` per node, padded to 9 as cell values are.
    pub fn values(&mut self, field: PointField) -> Vec<[f64; 9]> {
        let source = field.quantity.tensor();
        let index = match self
            .tensors
            .iter()
            .position(|(f, m, _)| *f == source && *m == field.method)
        {
            Some(i) => i,
            None => {
                // Each element on its own: the same values for any thread count.
                let cells: Vec<[f64; 9]> = (0..self.body.element_count())
                    .into_par_iter()
                    .map(|e| source.value(&self.output(e)))
                    .collect();
                let nodal = nodal_values(self.body, field.method, &cells, 9);
                self.tensors.push((source, field.method, nodal));
                self.tensors.len() - 1
            }
        };
        let tensors = &self.tensors[index].2;
        let stress = |t: &[f64; 9]| Matrix3::from_fn(|i, j| t[3 * i + j]);
        match field.quantity {
            NodalQuantity::VonMises => tensors
                .iter()
                .map(|t| {
                    let mut v = [0.0; 9];
                    v[0] = von_mises(&stress(t));
                    v
                })
                .collect(),
            NodalQuantity::Cell(CellField::PrincipalStresses) => tensors
                .iter()
                .map(|t| {
                    let p = principal_stresses(&stress(t));
                    let mut v = [0.0; 9];
                    v[..3].copy_from_slice(&p);
                    v
                })
                .collect(),
            NodalQuantity::Cell(_) => tensors.clone(),
        }
    }
}
