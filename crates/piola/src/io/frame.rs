//! One output frame: the `.vtu` arrays of every body (the deformables'
//! elements, then each moving rigid body's surface triangles), the
//! `stats.csv` totals and the values of the `rigid.csv`, `reactions.csv`
//! and `probes.csv` rows, gathered from a state and checked finite before
//! anything is written ([`Frame`]). The cells of the frames never change
//! over a run: [`Topology`] encodes them once.

use std::io::{self, Write};

use rayon::prelude::*;

use super::field_values::{FieldSlice, FieldValues};
use super::point_field::{NodalQuantity, NodalTensors, PointField};
use super::series::CellField;
use super::vtk::{
    encode_field, pad3, write_cells, CellList, EncodedCells, Field, VtuEncoding, TETRAHEDRON,
    TRIANGLE,
};
use crate::deformable::{element_output, DeformableModel, DeformableState, Reaction};
use crate::dim::{Dim, Spatial};
use crate::error::{PiolaError, Result};
use crate::rigid::{tessellate, RigidBodyState, RigidSpace};
use crate::world::{Model, RigidBody, State};

/// Whether rigid body `body` is drawn in the frames (moving bodies) or
/// once in `static.vtu` (static ones).
fn in_frames<const D: usize>(body: &RigidBody<D>) -> bool
where
    Dim<D>: Spatial<D>,
{
    !body.model.is_static()
}

/// The cells of a series of frames, encoded once: the `<Cells>` arrays and
/// the `body` cell array (the index of each cell's body: deformables
/// first, then rigid bodies).
pub struct Topology {
    points: usize,
    cells: EncodedCells,
    body: Vec<u8>,
}

impl Topology {
    /// The cells of the frames of `model`: every deformable's elements,
    /// then the surface triangles of each moving rigid body with a collider.
    pub fn frames<const D: usize>(model: &Model<D>) -> Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
        Self::build(model, true, in_frames)
    }

    /// The cells of `static.vtu`: the static rigid bodies' surfaces; `None`
    /// if there is none.
    pub fn statics<const D: usize>(model: &Model<D>) -> Result<Option<Self>>
    where
        Dim<D>: Spatial<D>,
    {
        let topology = Self::build(model, false, |b| !in_frames(b))?;
        Ok((topology.cells.count() > 0).then_some(topology))
    }

    fn build<const D: usize>(
        model: &Model<D>,
        deformables: bool,
        rigid: impl Fn(&RigidBody<D>) -> bool,
    ) -> Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
        let (mut connectivity, mut offsets, mut types, mut body_index) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut points = 0u32;
        let mut push = |nodes: &[u32], kind: u8, body: usize, first: u32| {
            connectivity.extend(nodes.iter().map(|n| n + first));
            offsets.push(connectivity.len());
            types.push(kind);
            body_index.push(body as u32);
        };
        if deformables {
            for (b, body) in model.deformables.iter().enumerate() {
                let kind = if D == 2 { TRIANGLE } else { TETRAHEDRON };
                for element in body.mesh.elements.chunks(D + 1) {
                    push(element, kind, b, points);
                }
                points += body.node_count() as u32;
            }
        }
        for (r, body) in model.rigid_bodies.iter().enumerate() {
            let Some(collider) = body.collider.as_ref().filter(|_| rigid(body)) else {
                continue;
            };
            let surface = tessellate(collider)?;
            for t in &surface.triangles {
                push(t, TRIANGLE, model.deformables.len() + r, points);
            }
            points += surface.vertices.len() as u32;
        }
        let encoding = model.vtu_encoding;
        let list = CellList {
            connectivity: &connectivity,
            offsets: &offsets,
            types: &types,
        };
        // Encoding into memory cannot fail.
        let in_memory = "a Vec<u8> is written without error";
        Ok(Self {
            points: points as usize,
            cells: EncodedCells::new(encoding, &list).expect(in_memory),
            body: encode_field(&Field::Index("body", &body_index), encoding).expect(in_memory),
        })
    }
}

/// The outputs of one frame, gathered and checked finite before any of
/// them is written: the `.vtu` point and cell values, the `stats.csv`
/// totals and the values of the other tables' rows. It holds no
/// reference to the model, so another thread can write it.
pub struct Frame {
    positions: Vec<[f64; 3]>,
    displacement: Vec<[f64; 3]>,
    velocity: Vec<[f64; 3]>,
    j: Vec<f64>,
    von_mises: Vec<f64>,
    activation: Vec<f64>,
    /// The chosen extra cell fields with their values.
    extra: Vec<(CellField, FieldValues)>,
    /// The chosen point fields with their values.
    point_extra: Vec<(PointField, FieldValues)>,
    encoding: VtuEncoding,
    /// Kinetic, elastic, active and gravitational energy, momentum (3), angular
    /// momentum (3), the deepest penetration: `stats.csv` in its order.
    pub(super) totals: [f64; 11],
    pub(super) intersections: usize,
    /// Per rigid body its position (3), orientation (4), velocity (3),
    /// angular velocity (3).
    pub(super) rigid: Vec<[f64; 13]>,
    /// Per constraint of a deformable body: the body's index, the
    /// constraint's index, its reaction.
    pub(super) reactions: Vec<(usize, usize, Reaction)>,
    /// Per probe of the model its values.
    pub(super) probes: Vec<Vec<f64>>,
}

/// One chunk of a body's cells in the arrays of a [`Frame`].
struct CellChunk<'a> {
    /// The body's element of the chunk's first cell.
    first: usize,
    j: &'a mut [f64],
    von_mises: &'a mut [f64],
    extra: Vec<(CellField, FieldSlice<'a>)>,
}

const TOTALS: [&str; 11] = [
    "kinetic energy",
    "elastic energy",
    "active energy",
    "gravitational energy",
    "momentum",
    "momentum",
    "momentum",
    "angular momentum",
    "angular momentum",
    "angular momentum",
    "max penetration",
];

/// The value of a cell or point field on a rigid surface, which does not
/// deform: the identity for the deformation gradient, else zero.
fn rigid_value(deformation_gradient: bool) -> [f64; 9] {
    let mut v = [0.0; 9];
    if deformation_gradient {
        (v[0], v[4], v[8]) = (1.0, 1.0, 1.0);
    }
    v
}

/// A written value: a number, or an array of them (a vector, a padded tensor).
trait Written {
    fn is_finite(&self) -> bool;
}

impl Written for f64 {
    fn is_finite(&self) -> bool {
        f64::is_finite(*self)
    }
}

impl<const N: usize> Written for [f64; N] {
    fn is_finite(&self) -> bool {
        self.iter().all(|c| c.is_finite())
    }
}

/// The first entry of `values` that is not finite, as an error naming `quantity` at `location`.
fn check<T: Written>(
    values: &[T],
    quantity: &'static str,
    location: impl Fn(usize) -> String,
    time: f64,
) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(PiolaError::NonFinite {
            quantity,
            location: location(i),
            time,
        }),
    }
}

/// [`check`] on the values of `values` from `from` on.
fn check_field(
    values: &FieldValues,
    from: usize,
    quantity: &'static str,
    location: impl Fn(usize) -> String,
    time: f64,
) -> Result<()> {
    match values {
        FieldValues::Scalar(v) => check(&v[from..], quantity, location, time),
        FieldValues::Vector(v) => check(&v[from..], quantity, location, time),
        FieldValues::Tensor(v) => check(&v[from..], quantity, location, time),
    }
}

/// The rigid bodies' values of a frame, per body: position (3),
/// orientation as a unit quaternion (4; 2D: about z), velocity (3),
/// angular velocity (3), with 2D padded as `rigid.csv` says.
fn rigid_values<const D: usize>(model: &Model<D>, state: &State<D>) -> Vec<[f64; 13]>
where
    Dim<D>: Spatial<D>,
{
    let mut rows = Vec::with_capacity(state.rigid.len());
    for (body, s) in model.rigid_bodies.iter().zip(&state.rigid) {
        let x = pad3(&s.position);
        let q = Dim::<D>::quaternion_wxyz(&s.orientation);
        let v = pad3(&s.velocity);
        let w = s.angular_velocity(&body.model);
        let w = if D == 3 {
            [0, 1, 2].map(|k| Dim::<D>::angular_component(&w, k))
        } else {
            [0.0, 0.0, Dim::<D>::angular_component(&w, 0)]
        };
        let mut values = [0.0; 13];
        for (slot, value) in values
            .iter_mut()
            .zip(x.iter().chain(&q).chain(&v).chain(&w))
        {
            *slot = *value;
        }
        rows.push(values);
    }
    rows
}

impl Frame {
    /// The outputs of `state` with what the stepping measured. Fails,
    /// naming the body and the quantity, when any of them is not finite.
    pub fn gather<const D: usize>(
        model: &Model<D>,
        state: &State<D>,
        measures: &super::series::FrameMeasures<'_>,
    ) -> Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
        let time = state.time;
        model.check_finite(state)?;
        let mut frame = Self::empty(model);
        for (b, (body, s)) in model.deformables.iter().zip(&state.deformables).enumerate() {
            let (first_point, first_cell) = (frame.displacement.len(), frame.j.len());
            frame.positions.extend(s.positions.iter().map(pad3));
            frame.displacement.extend(
                s.positions
                    .iter()
                    .zip(&body.mesh.positions)
                    .map(|(x, r)| pad3(&(x - r))),
            );
            frame.velocity.extend(s.velocities.iter().map(pad3));
            frame.push_element_outputs(body, s);
            let node = |n| format!("body '{}' node {n}", body.name);
            let element = |e| format!("body '{}' element {e}", body.name);
            for (field, values) in &frame.extra {
                check_field(values, first_cell, field.name(), element, time)?;
            }
            frame.activation.extend_from_slice(&s.activations);
            check(
                &frame.displacement[first_point..],
                "displacement",
                node,
                time,
            )?;
            check(&frame.j[first_cell..], "volume ratio J", element, time)?;
            check(
                &frame.von_mises[first_cell..],
                "von Mises stress",
                element,
                time,
            )?;
            let mut nodal = NodalTensors::new(body, s);
            for (field, values) in &mut frame.point_extra {
                values.extend(nodal.values(*field));
                check_field(values, first_point, field.name(), node, time)?;
            }
            for (probe, slot) in model.probes.iter().zip(&mut frame.probes) {
                if probe.body == b {
                    *slot = probe.read(body, s, &mut nodal);
                    if slot.iter().any(|v| !v.is_finite()) {
                        return Err(PiolaError::NonFinite {
                            quantity: "probe value",
                            location: format!("probe '{}'", probe.name),
                            time,
                        });
                    }
                }
            }
        }
        frame.rigid = rigid_values(model, state);
        for (r, (body, s)) in model.rigid_bodies.iter().zip(&state.rigid).enumerate() {
            if in_frames(body) {
                frame.push_rigid_surface(model, r, s, time)?;
            }
        }
        let p = pad3(&model.linear_momentum(state));
        let l = model.angular_momentum(state);
        let l = if D == 3 {
            [l[0], l[1], l[2]]
        } else {
            [0.0, 0.0, l[0]]
        };
        frame.totals = [
            model.kinetic_energy(state),
            model.elastic_energy(state),
            model.active_energy(state),
            model.gravitational_energy(state),
            p[0],
            p[1],
            p[2],
            l[0],
            l[1],
            l[2],
            measures.max_penetration,
        ];
        if let Some(k) = frame.totals.iter().position(|v| !v.is_finite()) {
            return Err(PiolaError::NonFinite {
                quantity: TOTALS[k],
                location: "the whole scene".into(),
                time,
            });
        }
        for (b, (body, reactions)) in model
            .deformables
            .iter()
            .zip(measures.reactions.iter().flatten())
            .enumerate()
        {
            for (k, r) in reactions.iter().enumerate() {
                if !r.force.iter().chain(&r.moment).all(|v| v.is_finite()) {
                    return Err(PiolaError::NonFinite {
                        quantity: "reaction",
                        location: format!("body '{}' constraint {k}", body.name),
                        time,
                    });
                }
                frame.reactions.push((b, k, *r));
            }
        }
        frame.intersections = model.surface_intersections(state);
        Ok(frame)
    }

    /// `static.vtu`'s values: the surfaces of the static rigid bodies (the
    /// ground, fixed obstacles), which frames leave out, at their only
    /// pose ([`Topology::statics`] is its cells).
    pub fn statics<const D: usize>(model: &Model<D>) -> Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
        let mut frame = Self::empty(model);
        for (r, body) in model.rigid_bodies.iter().enumerate() {
            if !in_frames(body) {
                frame.push_rigid_surface(model, r, &body.initial, 0.0)?;
            }
        }
        Ok(frame)
    }

    /// A frame with no body in it yet.
    fn empty<const D: usize>(model: &Model<D>) -> Self
    where
        Dim<D>: Spatial<D>,
    {
        Self {
            positions: Vec::new(),
            displacement: Vec::new(),
            velocity: Vec::new(),
            j: Vec::new(),
            von_mises: Vec::new(),
            activation: Vec::new(),
            extra: model
                .cell_fields
                .iter()
                .map(|&f| (f, FieldValues::new(f.components())))
                .collect(),
            point_extra: model
                .point_fields
                .iter()
                .map(|&f| (f, FieldValues::new(f.quantity.components())))
                .collect(),
            encoding: model.vtu_encoding,
            totals: [0.0; 11],
            intersections: 0,
            rigid: Vec::new(),
            reactions: Vec::new(),
            probes: vec![Vec::new(); model.probes.len()],
        }
    }

    /// Appends the per-cell outputs of deformable `body` at state `s` (J, von
    /// Mises and the chosen cell fields), computed in parallel chunks with
    /// each element on its own: the same values for any thread count.
    fn push_element_outputs<const D: usize>(
        &mut self,
        body: &DeformableModel<D>,
        s: &DeformableState<D>,
    ) where
        Dim<D>: Spatial<D>,
    {
        const CHUNK: usize = 4096;
        let (first, m) = (self.j.len(), body.element_count());
        self.j.resize(first + m, 0.0);
        self.von_mises.resize(first + m, 0.0);
        let mut chunks: Vec<CellChunk<'_>> = self.j[first..]
            .chunks_mut(CHUNK)
            .zip(self.von_mises[first..].chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (j, von_mises))| CellChunk {
                first: c * CHUNK,
                j,
                von_mises,
                extra: Vec::new(),
            })
            .collect();
        for (field, values) in &mut self.extra {
            for (chunk, part) in chunks.iter_mut().zip(values.grow(m, CHUNK)) {
                chunk.extra.push((*field, part));
            }
        }
        chunks.into_par_iter().for_each(|mut chunk| {
            for k in 0..chunk.j.len() {
                let out = element_output(body, &s.positions, &s.activations, chunk.first + k);
                chunk.j[k] = out.volume_ratio;
                chunk.von_mises[k] = out.von_mises;
                for (field, values) in &mut chunk.extra {
                    values.set(k, field.value(&out));
                }
            }
        });
    }

    /// Adds the points and cell values of rigid body r's collider surface
    /// (if it has one) at state `s`.
    fn push_rigid_surface<const D: usize>(
        &mut self,
        model: &Model<D>,
        r: usize,
        s: &RigidBodyState<D>,
        time: f64,
    ) -> Result<()>
    where
        Dim<D>: Spatial<D>,
    {
        let body = &model.rigid_bodies[r];
        let Some(collider) = &body.collider else {
            return Ok(());
        };
        let surface = tessellate(collider)?;
        let first_point = self.displacement.len();
        for (field, values) in &mut self.point_extra {
            let value =
                rigid_value(field.quantity == NodalQuantity::Cell(CellField::DeformationGradient));
            values.extend(std::iter::repeat_n(value, surface.vertices.len()));
        }
        for v in &surface.vertices {
            let x = s.world_point(v);
            self.positions.push(pad3(&x));
            self.displacement
                .push(pad3(&(x - body.initial.world_point(v))));
            self.velocity.push(pad3(&s.point_velocity(&body.model, &x)));
        }
        let vertex = |v| format!("rigid body '{}' surface vertex {v}", body.name);
        check(
            &self.displacement[first_point..],
            "displacement",
            vertex,
            time,
        )?;
        check(&self.velocity[first_point..], "velocity", vertex, time)?;
        let cells = surface.triangles.len();
        // A rigid body does not deform: volume ratio 1, no stress.
        self.j.extend(std::iter::repeat_n(1.0, cells));
        self.von_mises.extend(std::iter::repeat_n(0.0, cells));
        self.activation.extend(std::iter::repeat_n(0.0, cells));
        for (field, values) in &mut self.extra {
            let value = rigid_value(*field == CellField::DeformationGradient);
            values.extend(std::iter::repeat_n(value, cells));
        }
        Ok(())
    }

    /// Writes the frame as a `.vtu` over `topology`, the cells it was
    /// gathered for.
    pub fn write_vtu(&self, w: &mut impl Write, topology: &Topology) -> io::Result<()> {
        assert!(
            topology.points == self.positions.len() && topology.cells.count() == self.j.len(),
            "a frame is written over the cells of its own model"
        );
        let mut points = vec![
            Field::Vector("displacement", &self.displacement),
            Field::Vector("velocity", &self.velocity),
        ];
        points.extend(self.point_extra.iter().map(|(f, v)| v.field(f.name())));
        let mut cells = vec![
            Field::Scalar("J", &self.j),
            Field::Scalar("von_mises", &self.von_mises),
            Field::Scalar("activation", &self.activation),
            Field::Encoded(&topology.body),
        ];
        cells.extend(self.extra.iter().map(|(f, v)| v.field(f.name())));
        write_cells(
            w,
            self.encoding,
            &self.positions,
            &topology.cells,
            &points,
            &cells,
        )
    }
}
