//! Probes: one output field of a deformable body read at a point (inside
//! the rest element that holds it: nodal fields interpolated with the
//! point's barycentric weights, cell fields the element's value) or
//! reduced over a region of it, written per frame to `probes.csv`.

use super::point_field::{NodalTensors, PointField};
use super::series::CellField;
use crate::deformable::{DeformableModel, DeformableState, ElementOutput};
use crate::dim::{Dim, Spatial, Vector};
use crate::world::{Model, State};

/// Columns of `probes.csv`: one row per frame, probe and component.
pub const PROBES_HEADER: &str = "time,probe,component,value";

/// What a probe reads (deserialised from its name, [`ProbeField::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ProbeField {
    /// Node displacement from the rest position (m).
    Displacement,
    /// Node velocity (m/s).
    Velocity,
    /// Node position (m).
    Position,
    /// Von Mises stress of the element (Pa).
    VonMises,
    /// `J = det F` of the element.
    VolumeRatio,
    /// Any of the `.vtu` frames' extra cell arrays, by its name there.
    #[serde(untagged)]
    Cell(CellField),
    /// A nodal field ([`PointField`]), by its name in the frames.
    #[serde(untagged)]
    Point(PointField),
}

/// How a probe over a region combines its nodes' or elements' values,
/// component by component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Reduction {
    /// Nodes: the plain mean; elements: weighted by rest volume (area in 2D).
    Mean,
    Min,
    Max,
    /// Elements only: the sum of value times rest volume (area in 2D).
    Integral,
}

const VECTOR: [&str; 3] = ["x", "y", "z"];
const TENSOR: [&str; 9] = ["xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"];

impl<'de> serde::Deserialize<'de> for ProbeField {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        let name = String::deserialize(d)?;
        ProbeField::all().find(|f| f.name() == name).ok_or_else(|| {
            let names: Vec<String> = ProbeField::all()
                .map(|f| format!("`{}`", f.name()))
                .collect();
            serde::de::Error::custom(format!(
                "unknown field `{name}`, expected one of {}",
                names.join(", ")
            ))
        })
    }
}

impl ProbeField {
    /// Every field, in the order of the docs.
    fn all() -> impl Iterator<Item = ProbeField> {
        [
            ProbeField::Displacement,
            ProbeField::Velocity,
            ProbeField::Position,
            ProbeField::VonMises,
            ProbeField::VolumeRatio,
        ]
        .into_iter()
        .chain(CellField::ALL.map(ProbeField::Cell))
        .chain(PointField::all().map(ProbeField::Point))
    }

    /// Its spelling in scene files.
    pub fn name(self) -> &'static str {
        match self {
            ProbeField::Displacement => "displacement",
            ProbeField::Velocity => "velocity",
            ProbeField::Position => "position",
            ProbeField::VonMises => "von_mises",
            ProbeField::VolumeRatio => "volume_ratio",
            ProbeField::Cell(field) => field.name(),
            ProbeField::Point(field) => field.name(),
        }
    }

    /// Read at nodes (and interpolated) rather than per element.
    pub fn is_nodal(self) -> bool {
        matches!(
            self,
            ProbeField::Displacement
                | ProbeField::Velocity
                | ProbeField::Position
                | ProbeField::Point(_)
        )
    }

    /// The component names of its `probes.csv` rows (vectors and tensors in
    /// 3D, z padded with 0 in 2D as in the `.vtu` frames).
    pub fn components(self) -> &'static [&'static str] {
        match self {
            ProbeField::Displacement | ProbeField::Velocity | ProbeField::Position => &VECTOR,
            ProbeField::VonMises | ProbeField::VolumeRatio => &["value"],
            ProbeField::Cell(CellField::PrincipalStresses) => &["1", "2", "3"],
            ProbeField::Cell(_) => &TENSOR,
            ProbeField::Point(field) => match field.quantity.components() {
                1 => &["value"],
                3 => &["1", "2", "3"],
                _ => &TENSOR,
            },
        }
    }

    /// The values at every node (nodal fields), padded to 9.
    fn at_nodes<const D: usize>(
        self,
        body: &DeformableModel<D>,
        s: &DeformableState<D>,
        nodal: &mut NodalTensors<'_, D>,
    ) -> Vec<[f64; 9]>
    where
        Dim<D>: Spatial<D>,
    {
        let pad = |v: Vector<D>| std::array::from_fn(|k| if k < D { v[k] } else { 0.0 });
        match self {
            ProbeField::Displacement => s
                .positions
                .iter()
                .zip(&body.mesh.positions)
                .map(|(x, r)| pad(x - r))
                .collect(),
            ProbeField::Velocity => s.velocities.iter().map(|v| pad(*v)).collect(),
            ProbeField::Position => s.positions.iter().map(|x| pad(*x)).collect(),
            ProbeField::Point(field) => nodal.values(field),
            _ => unreachable!("cell fields are read per element"),
        }
    }

    /// The value of element output `out` (cell fields), padded to 9.
    fn of_element<const D: usize>(self, out: &ElementOutput<D>) -> [f64; 9] {
        let scalar = |v: f64| std::array::from_fn(|k| if k == 0 { v } else { 0.0 });
        match self {
            ProbeField::VonMises => scalar(out.von_mises),
            ProbeField::VolumeRatio => scalar(out.volume_ratio),
            ProbeField::Cell(field) => field.value(out),
            _ => unreachable!("nodal fields are read at nodes"),
        }
    }
}

/// Where a probe reads.
#[derive(Debug, Clone, PartialEq)]
pub enum ProbeSite {
    /// Inside rest element `element`, with the barycentric weights of its
    /// D + 1 nodes.
    Point { element: usize, weights: Vec<f64> },
    /// Over nodes (nodal fields; ascending, not empty).
    Nodes { nodes: Vec<u32>, reduce: Reduction },
    /// Over elements (cell fields; ascending, not empty).
    Elements {
        elements: Vec<u32>,
        reduce: Reduction,
    },
}

/// A probe of deformable body `body`.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub name: String,
    pub body: usize,
    pub field: ProbeField,
    pub site: ProbeSite,
}

/// The rest element of `body` that holds `p` with the barycentric weights
/// of its nodes: of the elements whose weights are all at least -1e-9 (a
/// point on a shared facet is in both), the one whose smallest weight is
/// largest; `None` outside the mesh.
pub fn locate<const D: usize>(body: &DeformableModel<D>, p: &Vector<D>) -> Option<(usize, Vec<f64>)>
where
    Dim<D>: Spatial<D>,
{
    let mut best: Option<(usize, Vec<f64>, f64)> = None;
    for e in 0..body.element_count() {
        let nodes = body.mesh.element(e);
        let local = body.dm_inv[e] * (p - body.mesh.positions[nodes[0] as usize]);
        let mut weights = Vec::with_capacity(D + 1);
        weights.push(1.0 - local.sum());
        weights.extend(local.iter());
        let min = weights.iter().copied().fold(f64::INFINITY, f64::min);
        if min >= -1e-9 && best.as_ref().is_none_or(|b| min > b.2) {
            best = Some((e, weights, min));
        }
    }
    best.map(|(e, w, _)| (e, w))
}

impl Probe {
    /// The probe's value, one number per [`ProbeField::components`], from
    /// the body's state `s` and its element outputs and nodal tensors (`nodal`).
    pub fn read<const D: usize>(
        &self,
        body: &DeformableModel<D>,
        s: &DeformableState<D>,
        nodal: &mut NodalTensors<'_, D>,
    ) -> Vec<f64>
    where
        Dim<D>: Spatial<D>,
    {
        let count = self.field.components().len();
        let value = match &self.site {
            ProbeSite::Point { element, weights } if self.field.is_nodal() => {
                let values = self.field.at_nodes(body, s, nodal);
                let mut sum = [0.0; 9];
                for (&n, w) in body.mesh.element(*element).iter().zip(weights) {
                    for k in 0..count {
                        sum[k] += w * values[n as usize][k];
                    }
                }
                sum
            }
            ProbeSite::Point { element, .. } => self.field.of_element(&nodal.output(*element)),
            ProbeSite::Nodes { nodes, reduce } => {
                let values = self.field.at_nodes(body, s, nodal);
                reduced(
                    nodes.iter().map(|&n| (1.0, values[n as usize])),
                    *reduce,
                    count,
                )
            }
            ProbeSite::Elements { elements, reduce } => reduced(
                elements.iter().map(|&e| {
                    let e = e as usize;
                    (
                        body.rest_measure[e],
                        self.field.of_element(&nodal.output(e)),
                    )
                }),
                *reduce,
                count,
            ),
        };
        value[..count].to_vec()
    }
}

/// The value of every probe of `model` at `state`, in order ([`Probe::read`];
/// each probed body's nodal tensors computed once).
pub fn probe_values<const D: usize>(model: &Model<D>, state: &State<D>) -> Vec<Vec<f64>>
where
    Dim<D>: Spatial<D>,
{
    let mut values = vec![Vec::new(); model.probes.len()];
    for (b, (body, s)) in model.deformables.iter().zip(&state.deformables).enumerate() {
        if model.probes.iter().any(|p| p.body == b) {
            let mut nodal = NodalTensors::new(body, s);
            for (probe, value) in model.probes.iter().zip(&mut values) {
                if probe.body == b {
                    *value = probe.read(body, s, &mut nodal);
                }
            }
        }
    }
    values
}

/// `reduce` over weighted values, component by component.
fn reduced(
    values: impl Iterator<Item = (f64, [f64; 9])>,
    reduce: Reduction,
    count: usize,
) -> [f64; 9] {
    let mut out = match reduce {
        Reduction::Min => [f64::INFINITY; 9],
        Reduction::Max => [f64::NEG_INFINITY; 9],
        Reduction::Mean | Reduction::Integral => [0.0; 9],
    };
    let mut weight = 0.0;
    for (w, v) in values {
        weight += w;
        for k in 0..count {
            out[k] = match reduce {
                Reduction::Min => out[k].min(v[k]),
                Reduction::Max => out[k].max(v[k]),
                Reduction::Mean | Reduction::Integral => out[k] + w * v[k],
            };
        }
    }
    if reduce == Reduction::Mean {
        for o in &mut out[..count] {
            *o /= weight;
        }
    }
    out
}
