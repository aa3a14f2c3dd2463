//! What the viewer page draws, from the Model once and from each State:
//! the scene description (`/api/scene`), a frame's positions
//! (`/api/frame/K`) and a cell field (`/api/field/K/NAME`).
//!
//! A frame is little-endian f64: its time; per deformable body the drawn
//! nodes' positions (x, y, z; z = 0 in 2D), exactly as the State (and
//! `frames.bin`) holds them; per rigid body its pose, the centre of mass
//! (3) and the rotation row by row (9; 2D padded with z = z). A field is
//! little-endian f32, one value per element, the bodies one after another.

use piola::contact::ContactPoint;
use piola::deformable::element_output;
use piola::dim::{Dim, Spatial, Vector};
use piola::io::series::CellField;
use piola::rigid::{tessellate, Tessellation};
use piola::world::{Model, State};
use rayon::prelude::*;
use serde_json::{json, Value};

/// Symmetric tensor components, by their (row, column) in 3 x 3.
const SYMMETRIC: [(&str, usize, usize); 6] = [
    ("xx", 0, 0),
    ("yy", 1, 1),
    ("zz", 2, 2),
    ("xy", 0, 1),
    ("yz", 1, 2),
    ("xz", 0, 2),
];
const AXES: [&str; 3] = ["x", "y", "z"];
/// Frames a colour range is taken over, at most ([`range_sample`]).
const RANGE_SAMPLES: usize = 64;

/// A deformable body's drawn part: its boundary facets (3D) or its elements
/// (2D) as triangles over the nodes they use.
struct DrawnBody {
    /// Drawn nodes, ascending (body node indices).
    nodes: Vec<u32>,
    /// Three indices into `nodes` per triangle, counter-clockwise seen from outside.
    triangles: Vec<u32>,
    /// The element each triangle belongs to.
    triangle_elements: Vec<u32>,
    /// The elements with a triangle, ascending, ...
    elements: Vec<u32>,
    /// ... and each triangle's index among them.
    triangle_slots: Vec<u32>,
}

/// A field the page can colour deformables by: a scalar of each element's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    VonMises,
    VolumeRatio,
    Activation,
    /// Component k (row-major 3 x 3, or a vector's first three) of a cell field.
    Component(CellField, usize),
}

pub struct Drawing<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    bodies: Vec<DrawnBody>,
    rigid: Vec<Option<Tessellation<D>>>,
    fields: Vec<(String, Scalar)>,
}

impl<const D: usize> Drawing<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(model: &Model<D>) -> Result<Self, String> {
        let bodies = model
            .deformables
            .iter()
            .map(|body| {
                let (corners, triangle_elements): (Vec<u32>, Vec<u32>) = if D == 3 {
                    body.mesh
                        .boundary_facets()
                        .into_iter()
                        .flat_map(|f| f.nodes.into_iter().map(move |n| (n, f.element)))
                        .unzip()
                } else {
                    (0..body.element_count() as u32)
                        .flat_map(|e| body.mesh.element(e as usize).iter().map(move |&n| (n, e)))
                        .unzip()
                };
                let mut nodes = corners.clone();
                nodes.sort_unstable();
                nodes.dedup();
                let mut index = vec![u32::MAX; body.node_count()];
                for (k, &n) in nodes.iter().enumerate() {
                    index[n as usize] = k as u32;
                }
                let triangle_elements: Vec<u32> =
                    triangle_elements.into_iter().step_by(3).collect();
                let mut elements = triangle_elements.clone();
                elements.sort_unstable();
                elements.dedup();
                DrawnBody {
                    triangles: corners.iter().map(|&n| index[n as usize]).collect(),
                    triangle_slots: triangle_elements
                        .iter()
                        .map(|e| elements.binary_search(e).expect("an element of the list") as u32)
                        .collect(),
                    triangle_elements,
                    elements,
                    nodes,
                }
            })
            .collect();
        let rigid = model
            .rigid_bodies
            .iter()
            .map(|b| b.collider.as_ref().map(tessellate).transpose())
            .collect::<piola::error::Result<Vec<_>>>()
            .map_err(|e| e.to_string())?;
        Ok(Self {
            bodies,
            rigid,
            fields: field_list(),
        })
    }

    /// The scene description the page builds its meshes from.
    pub fn scene(&self, model: &Model<D>, state: &State<D>, frame_rate: f64, live: bool) -> Value {
        let pad =
            |v: &Vector<D>| -> [f64; 3] { std::array::from_fn(|i| if i < D { v[i] } else { 0.0 }) };
        let bodies: Vec<Value> = model
            .deformables
            .iter()
            .zip(&self.bodies)
            .map(|(body, drawn)| {
                json!({
                    "name": body.name,
                    "nodes": drawn.nodes,
                    "triangles": drawn.triangles,
                    "triangle_elements": drawn.triangle_elements,
                    "elements": body.element_count(),
                })
            })
            .collect();
        let rigid: Vec<Value> = model
            .rigid_bodies
            .iter()
            .zip(&self.rigid)
            .map(|(body, surface)| {
                let motion = if body.model.is_static() {
                    "static"
                } else if body.model.is_dynamic() {
                    "dynamic"
                } else {
                    "kinematic"
                };
                let (vertices, triangles, unbounded) = match surface {
                    Some(s) => (
                        s.vertices.iter().flat_map(pad).collect::<Vec<f64>>(),
                        s.triangles.iter().flatten().copied().collect::<Vec<u32>>(),
                        s.unbounded,
                    ),
                    None => (Vec::new(), Vec::new(), false),
                };
                json!({
                    "name": body.name,
                    "motion": motion,
                    "vertices": vertices,
                    "triangles": triangles,
                    "unbounded": unbounded,
                })
            })
            .collect();
        let joints: Vec<Value> = model
            .joints
            .iter()
            .map(|j| {
                json!({
                    "a": j.body_a,
                    "b": j.body_b,
                    "anchor_a": pad(&j.anchor_a),
                    "anchor_b": pad(&j.anchor_b),
                })
            })
            .collect();
        let (low, high) = piola::render::scene_bounds(model, state);
        let up = if model.gravity.norm() > 0.0 {
            pad(&(-model.gravity.normalize()))
        } else if D == 3 {
            [0.0, 0.0, 1.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        json!({
            "dimension": D,
            "live": live,
            "frame_rate": frame_rate,
            "up": up,
            "bounds": [low.as_slice(), high.as_slice()],
            "bodies": bodies,
            "rigid": rigid,
            "joints": joints,
            "colour_map": piola::render::VIRIDIS,
            "fields": self.fields.iter().map(|(n, _)| n).collect::<Vec<_>>(),
        })
    }

    /// The bytes of frame `state` (module doc).
    pub fn frame(&self, state: &State<D>) -> Vec<u8> {
        let drawn: usize = self.bodies.iter().map(|b| 3 * b.nodes.len()).sum();
        let mut out = Vec::with_capacity(8 * (1 + drawn + 12 * state.rigid.len()));
        let mut put = |x: f64| out.extend_from_slice(&x.to_le_bytes());
        put(state.time);
        for (drawn, s) in self.bodies.iter().zip(&state.deformables) {
            for &n in &drawn.nodes {
                let p = &s.positions[n as usize];
                (0..3).for_each(|i| put(if i < D { p[i] } else { 0.0 }));
            }
        }
        for s in &state.rigid {
            (0..3).for_each(|i| put(if i < D { s.position[i] } else { 0.0 }));
            let r = s.rotation_matrix();
            for i in 0..3 {
                for j in 0..3 {
                    put(if i < D && j < D {
                        r[(i, j)]
                    } else if i == j {
                        1.0
                    } else {
                        0.0
                    });
                }
            }
        }
        out
    }

    /// The bytes of cell field `name` at `state` (one f32 per drawn
    /// triangle, its element's value), or `None` for an unknown name.
    pub fn field(&self, model: &Model<D>, state: &State<D>, name: &str) -> Option<Vec<u8>> {
        let values = self.values(model, state, name)?;
        let mut out = Vec::new();
        for (drawn, v) in self.bodies.iter().zip(&values) {
            for &slot in &drawn.triangle_slots {
                out.extend_from_slice(&(v[slot as usize] as f32).to_le_bytes());
            }
        }
        Some(out)
    }

    /// The smallest and largest finite value of field `name` over the drawn
    /// elements of `states` (`[0, 0]` if none is finite), or `None` for an
    /// unknown name.
    pub fn range(&self, model: &Model<D>, states: &[State<D>], name: &str) -> Option<[f64; 2]> {
        let mut range = [f64::INFINITY, f64::NEG_INFINITY];
        for state in states {
            for v in self.values(model, state, name)?.into_iter().flatten() {
                if v.is_finite() {
                    range = [range[0].min(v), range[1].max(v)];
                }
            }
        }
        Some(if range[0] <= range[1] {
            range
        } else {
            [0.0, 0.0]
        })
    }

    /// Field `name` at each body's drawn elements (only those are seen), in parallel.
    fn values(&self, model: &Model<D>, state: &State<D>, name: &str) -> Option<Vec<Vec<f64>>> {
        let scalar = self.fields.iter().find(|(n, _)| n == name)?.1;
        let bodies = model
            .deformables
            .iter()
            .zip(&state.deformables)
            .zip(&self.bodies);
        Some(
            bodies
                .map(|((body, s), drawn)| {
                    drawn
                        .elements
                        .par_iter()
                        .map(|&e| {
                            let e = e as usize;
                            let o = element_output(body, &s.positions, &s.activations, e);
                            match scalar {
                                Scalar::VonMises => o.von_mises,
                                Scalar::VolumeRatio => o.volume_ratio,
                                Scalar::Activation => s.activations[e],
                                Scalar::Component(field, k) => field.value(&o)[k],
                            }
                        })
                        .collect()
                })
                .collect(),
        )
    }
}

/// Contacts as the page draws them, `[x, y, z, nx, ny, nz]`: the points and
/// normals of the impulse contacts given, then of the barrier's active pairs
/// at `state` ([`Model::barrier_contacts`]).
pub fn contact_rows<const D: usize>(
    model: &Model<D>,
    state: &State<D>,
    impulse_contacts: impl Iterator<Item = ContactPoint<D>>,
) -> Vec<[f64; 6]>
where
    Dim<D>: Spatial<D>,
{
    let row = |point: &Vector<D>, normal: &Vector<D>| {
        let mut row = [0.0; 6];
        for i in 0..D {
            (row[i], row[3 + i]) = (point[i], normal[i]);
        }
        row
    };
    let barrier = model.barrier_contacts(state);
    impulse_contacts
        .map(|c| row(&c.point, &c.normal))
        .chain(barrier.iter().map(|c| row(&c.point, &c.normal)))
        .collect()
}

/// At most `RANGE_SAMPLES` frames of `count`, evenly spread, the first and
/// the last among them: the frames a field's colour range is taken over.
pub fn range_sample(count: usize) -> Vec<usize> {
    if count <= RANGE_SAMPLES {
        return (0..count).collect();
    }
    (0..RANGE_SAMPLES)
        .map(|i| i * (count - 1) / (RANGE_SAMPLES - 1))
        .collect()
}

/// Every scalar the page offers: von Mises, J, activation, then each
/// cell field's components (`cauchy_stress_xy`, `principal_stresses_1`, ...).
fn field_list() -> Vec<(String, Scalar)> {
    let mut fields = vec![
        ("von_mises".to_string(), Scalar::VonMises),
        ("J".to_string(), Scalar::VolumeRatio),
        ("activation".to_string(), Scalar::Activation),
    ];
    for field in CellField::ALL {
        let name = field.name();
        match field {
            CellField::PrincipalStresses => {
                for k in 0..3 {
                    fields.push((format!("{name}_{}", k + 1), Scalar::Component(field, k)));
                }
            }
            CellField::DeformationGradient => {
                for (i, a) in AXES.iter().enumerate() {
                    for (j, b) in AXES.iter().enumerate() {
                        fields.push((
                            format!("{name}_{a}{b}"),
                            Scalar::Component(field, 3 * i + j),
                        ));
                    }
                }
            }
            _ => {
                for (c, i, j) in SYMMETRIC {
                    fields.push((format!("{name}_{c}"), Scalar::Component(field, 3 * i + j)));
                }
            }
        }
    }
    fields
}
