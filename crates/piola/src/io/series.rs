//! A run's outputs on disk: `scene.pvd` + `frames/NNNNN.vtu` (every body of
//! the frame in one unstructured grid: the deformables' elements, then each
//! rigid body's surface triangles ([`crate::rigid::tessellate`]); point data
//! displacement and velocity, cell data J, von Mises stress, activation and
//! the body index), `stats.csv` (energies, momenta and the deepest contact
//! penetration per frame, as the caller measured it over the frame's steps)
//! and `rigid.csv` (pose and velocities of every rigid body per frame).

use std::fmt::Write as _;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use super::output_file::{write_atomically, AppendFile};

use super::point_field::{NodalQuantity, NodalTensors, PointField};
use super::probe::PROBES_HEADER;
use super::vtk::{
    pad3, write_cells, write_pvd, CellList, Field, VtuEncoding, TETRAHEDRON, TRIANGLE,
};
use crate::deformable::{element_outputs, ElementOutput, Reaction};
use crate::dim::{Dim, Matrix, Spatial, Vector};
use crate::error::{PiolaError, Result};
use crate::rigid::{tessellate, RigidBodyState, RigidSpace};
use crate::world::{Model, State};

/// The static rigid bodies' surfaces, written once beside `scene.pvd`
/// (not listed in it, so that ParaView frames the moving bodies).
pub const STATICS: &str = "static.vtu";

/// Columns of `stats.csv`. Times are written in Rust's shortest
/// round-trip form, so they read back exactly.
pub const STATS_HEADER: &str = "time,kinetic_energy,elastic_energy,active_energy,gravitational_energy,momentum_x,momentum_y,momentum_z,angular_momentum_x,angular_momentum_y,angular_momentum_z,max_penetration,intersections,steps";

/// Columns of `rigid.csv`, one row per frame and rigid body: the centre of
/// mass, the orientation as a unit quaternion (2D: the rotation about z),
/// the velocity and the angular velocity (world axes; z = 0 in 2D except
/// the angular velocity, which is about z).
pub const RIGID_HEADER: &str = "time,id,name,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz";

/// Columns of `reactions.csv`, one row per frame (from frame 1 on) and
/// constraint of a deformable body: the force the constraint exerts on the
/// body and its moment about the constraint's `moment_about` point (default
/// the origin) (N and N m; per unit thickness in
/// 2D, where z of the force and x, y of the moment are 0), from the last
/// step of the frame.
pub const REACTIONS_HEADER: &str = "time,body,constraint,fx,fy,fz,mx,my,mz";

/// A per-element array that frames write besides `J`, `von_mises`,
/// `activation` and `body` (which they always write); also the scene's
/// `outputs.cell_fields` entries (docs/scene-format.md, "Outputs").
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CellField {
    /// Cauchy stress, 3 x 3 (2D: with the out-of-plane sigma_zz; see
    /// [`crate::deformable::ElementOutput`]).
    CauchyStress,
    /// The eigenvalues of the Cauchy stress, largest first.
    PrincipalStresses,
    /// Second Piola–Kirchhoff stress `S = F^-1 P`.
    SecondPiolaStress,
    /// Green–Lagrange strain `(F^T F - I) / 2`.
    GreenStrain,
    /// Small strain `(F + F^T) / 2 - I` (the linear models' strain).
    SmallStrain,
    /// The deformation gradient F.
    DeformationGradient,
}

impl CellField {
    /// The array's name in the `.vtu` files.
    pub fn name(self) -> &'static str {
        match self {
            CellField::CauchyStress => "cauchy_stress",
            CellField::PrincipalStresses => "principal_stresses",
            CellField::SecondPiolaStress => "second_piola_stress",
            CellField::GreenStrain => "green_strain",
            CellField::SmallStrain => "small_strain",
            CellField::DeformationGradient => "deformation_gradient",
        }
    }

    /// Components per cell in the `.vtu`: 9 for a tensor, 3 for a vector.
    pub fn components(self) -> usize {
        match self {
            CellField::PrincipalStresses => 3,
            _ => 9,
        }
    }

    /// Every field, in the order of the docs.
    pub const ALL: [CellField; 6] = [
        CellField::CauchyStress,
        CellField::PrincipalStresses,
        CellField::SecondPiolaStress,
        CellField::GreenStrain,
        CellField::SmallStrain,
        CellField::DeformationGradient,
    ];

    /// The field whose `.vtu` name is `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// What frames write unless a scene says otherwise.
    pub const DEFAULT: [CellField; 2] = [CellField::CauchyStress, CellField::PrincipalStresses];

    /// The field of element output `out`, 3 x 3 row by row (2D padded), or
    /// a vector in the first 3 of the 9.
    pub fn value<const D: usize>(self, out: &ElementOutput<D>) -> [f64; 9] {
        let pad = |m: &Matrix<D>| -> [f64; 9] {
            std::array::from_fn(|k| {
                let (i, j) = (k / 3, k % 3);
                if i < D && j < D {
                    m[(i, j)]
                } else {
                    0.0
                }
            })
        };
        match self {
            CellField::CauchyStress => {
                std::array::from_fn(|k| out.cauchy_stress_3d[(k / 3, k % 3)])
            }
            CellField::PrincipalStresses => {
                let p = out.principal_stresses;
                [p[0], p[1], p[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            }
            CellField::SecondPiolaStress => pad(&out.second_piola_stress),
            CellField::GreenStrain => pad(&out.green_strain),
            CellField::SmallStrain => pad(&out.small_strain),
            CellField::DeformationGradient => {
                let mut f = pad(&out.deformation_gradient);
                if D == 2 {
                    // Plane deformation: F_zz = 1.
                    f[8] = 1.0;
                }
                f
            }
        }
    }
}

/// What the stepping measured for a frame, besides the state.
#[derive(Debug, Clone, Default)]
pub struct FrameMeasures<'a> {
    /// Time steps taken since the run began.
    pub steps: usize,
    /// The deepest contact penetration found during the frame's steps.
    pub max_penetration: f64,
    /// The reaction of each constraint of each deformable body at the end
    /// of the frame's last step (see [`crate::Simulation::reactions`]).
    pub reactions: Option<Vec<&'a [Reaction]>>,
}

/// Writes frames as a simulation runs. `scene.pvd` is rewritten after every
/// frame, so the outputs on disk are complete whenever a run stops.
pub struct FrameSeries {
    dir: PathBuf,
    frames: Vec<(f64, String)>,
    stats: AppendFile,
    rigid: AppendFile,
    reactions: AppendFile,
    probes: AppendFile,
}

/// A CSV field: quoted (quotes doubled) when it holds a comma, quote or newline.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Reopens the per-frame rows file `name` (rows starting with their
/// frame's time) of a stopped run, keeping the rows up to time `last`
/// (times increase and read back exactly).
fn reopen_rows(dir: &Path, name: &str, header: &str, last: f64) -> io::Result<AppendFile> {
    let path = dir.join(name);
    let text = fs::read_to_string(&path).map_err(|e| about(&path, e))?;
    let mut lines = text.split_inclusive('\n');
    if lines.next().map(str::trim_end) != Some(header) {
        return Err(invalid(&path, format!("not the {name} of a piola run")));
    }
    let kept: usize = lines
        .take_while(|row| {
            row.ends_with('\n')
                && row
                    .split(',')
                    .next()
                    .and_then(|t| t.parse::<f64>().ok())
                    .is_some_and(|t| t <= last)
        })
        .map(str::len)
        .sum();
    AppendFile::reopen(&path, (header.len() + 1 + kept) as u64).map_err(|e| about(&path, e))
}

/// `error` with the file it is about.
fn about(path: &Path, error: io::Error) -> io::Error {
    io::Error::new(error.kind(), format!("{}: {error}", path.display()))
}

fn invalid(path: &Path, what: String) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!("{}: {what}", path.display()),
    )
}

impl FrameSeries {
    pub fn create(dir: &Path) -> io::Result<Self> {
        fs::create_dir_all(dir.join("frames"))?;
        let open = |name: &str, header: &str| {
            let path = dir.join(name);
            AppendFile::create(&path, format!("{header}\n").as_bytes()).map_err(|e| about(&path, e))
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            frames: Vec::new(),
            stats: open("stats.csv", STATS_HEADER)?,
            rigid: open("rigid.csv", RIGID_HEADER)?,
            reactions: open("reactions.csv", REACTIONS_HEADER)?,
            probes: open("probes.csv", PROBES_HEADER)?,
        })
    }

    /// Reopens the outputs of a stopped run to continue after its first
    /// `frames` frames: `stats.csv` keeps its header and those frames' rows
    /// (their times name the frames in `scene.pvd`), `rigid.csv` the rows
    /// up to the last kept time; later rows are dropped and later `.vtu`
    /// files will be overwritten.
    pub fn resume(dir: &Path, frames: usize) -> io::Result<Self> {
        let path = dir.join("stats.csv");
        let text = fs::read_to_string(&path).map_err(|e| about(&path, e))?;
        let mut lines = text.split_inclusive('\n');
        if lines.next().map(str::trim_end) != Some(STATS_HEADER) {
            return Err(invalid(&path, "not the stats of a piola run".into()));
        }
        let mut kept = Vec::with_capacity(frames);
        let mut stats_len = STATS_HEADER.len() + 1;
        for (i, row) in lines.take(frames).enumerate() {
            let time = row
                .strip_suffix('\n')
                .and_then(|r| r.split(',').next())
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or_else(|| invalid(&path, format!("row {} has no time", i + 1)))?;
            kept.push((time, format!("frames/{i:05}.vtu")));
            stats_len += row.len();
        }
        if kept.len() < frames {
            return Err(invalid(&path, format!("fewer than {frames} frames")));
        }
        let last = kept.last().map_or(f64::NEG_INFINITY, |k| k.0);
        let mut series = Self {
            dir: dir.to_path_buf(),
            frames: kept,
            stats: AppendFile::reopen(&path, stats_len as u64).map_err(|e| about(&path, e))?,
            rigid: reopen_rows(dir, "rigid.csv", RIGID_HEADER, last)?,
            reactions: reopen_rows(dir, "reactions.csv", REACTIONS_HEADER, last)?,
            probes: reopen_rows(dir, "probes.csv", PROBES_HEADER, last)?,
        };
        series.write_collection()?;
        Ok(series)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Appends `frame`, the outputs of `state`; `steps` is the number of
    /// time steps taken so far. The `.vtu` is written whole before
    /// `scene.pvd` lists it; on failure `stats.csv` and `rigid.csv` are cut
    /// back to the previous frame.
    pub fn write_frame<const D: usize>(
        &mut self,
        frame: &Frame<D>,
        time: f64,
        steps: usize,
    ) -> io::Result<()>
    where
        Dim<D>: Spatial<D>,
    {
        let name = format!("frames/{:05}.vtu", self.frames.len());
        let marks = (
            self.stats.len(),
            self.rigid.len(),
            self.reactions.len(),
            self.probes.len(),
        );
        let written = self.append(frame, &name, time, steps);
        if written.is_err() {
            self.stats.cut(marks.0)?;
            self.rigid.cut(marks.1)?;
            self.reactions.cut(marks.2)?;
            self.probes.cut(marks.3)?;
            let _ = fs::remove_file(self.dir.join(&name));
        }
        written
    }

    fn append<const D: usize>(
        &mut self,
        frame: &Frame<D>,
        name: &str,
        time: f64,
        steps: usize,
    ) -> io::Result<()>
    where
        Dim<D>: Spatial<D>,
    {
        write_atomically(&self.dir.join(name), false, |w| frame.write_vtu(w))?;
        let mut row = String::new();
        // Writing into a String cannot fail.
        let _ = write!(row, "{time}");
        for value in frame.totals {
            let _ = write!(row, ",{value:e}");
        }
        let _ = writeln!(row, ",{},{steps}", frame.intersections);
        self.stats.append(row.as_bytes())?;
        row.clear();
        for (r, (name, values)) in frame.rigid.iter().enumerate() {
            let _ = write!(row, "{time},{r},{}", csv_field(name));
            for value in values {
                let _ = write!(row, ",{value:e}");
            }
            row.push('\n');
        }
        self.rigid.append(row.as_bytes())?;
        row.clear();
        for (body, k, r) in &frame.reactions {
            let _ = write!(row, "{time},{},{k}", csv_field(body));
            for value in r.force.iter().chain(&r.moment) {
                let _ = write!(row, ",{value:e}");
            }
            row.push('\n');
        }
        self.reactions.append(row.as_bytes())?;
        row.clear();
        for (name, components, values) in &frame.probes {
            for (component, value) in components.iter().zip(values) {
                let _ = writeln!(row, "{time},{},{component},{value:e}", csv_field(name));
            }
        }
        self.probes.append(row.as_bytes())?;
        self.frames.push((time, name.to_string()));
        if let Err(e) = self.write_collection() {
            self.frames.pop();
            return Err(e);
        }
        Ok(())
    }

    /// Writes `static.vtu` ([`Frame::statics`]) if the model has static
    /// rigid surfaces.
    pub fn write_statics<const D: usize>(&self, model: &Model<D>) -> std::result::Result<(), String>
    where
        Dim<D>: Spatial<D>,
    {
        let path = self.dir.join(STATICS);
        let fail = |e: String| format!("{}: {e}", path.display());
        if let Some(frame) = Frame::statics(model).map_err(|e| fail(e.to_string()))? {
            write_atomically(&path, false, |w| frame.write_vtu(w))
                .map_err(|e| fail(e.to_string()))?;
        }
        Ok(())
    }

    fn write_collection(&mut self) -> io::Result<()> {
        write_atomically(&self.dir.join("scene.pvd"), false, |w| {
            write_pvd(w, &self.frames)
        })
    }
}

/// The outputs of one frame, gathered and checked finite before any of
/// them is written: the `.vtu` arrays, the `stats.csv` totals and the
/// `rigid.csv` values.
pub struct Frame<'a, const D: usize>
where
    Dim<D>: Spatial<D>,
{
    positions: Vec<Vector<D>>,
    elements: Vec<u32>,
    offsets: Vec<usize>,
    types: Vec<u8>,
    displacement: Vec<[f64; 3]>,
    velocity: Vec<[f64; 3]>,
    j: Vec<f64>,
    von_mises: Vec<f64>,
    activation: Vec<f64>,
    body_index: Vec<u32>,
    /// The chosen extra cell fields with their values (9 per cell; the
    /// first 3 of a vector field).
    extra: Vec<(CellField, Vec<[f64; 9]>)>,
    /// The chosen point fields with their values (9 per point, as `extra`).
    point_extra: Vec<(PointField, Vec<[f64; 9]>)>,
    encoding: VtuEncoding,
    /// Kinetic, elastic, active and gravitational energy, momentum (3), angular
    /// momentum (3), the deepest penetration: `stats.csv` in its order.
    totals: [f64; 11],
    intersections: usize,
    /// Per rigid body its name and position (3), orientation (4),
    /// velocity (3), angular velocity (3).
    rigid: Vec<(&'a str, [f64; 13])>,
    /// Per constraint of a deformable body: the body's name, the
    /// constraint's index, its reaction.
    reactions: Vec<(&'a str, usize, Reaction)>,
    /// Per probe of the model: its name, component names and values.
    probes: Vec<(&'a str, &'static [&'static str], Vec<f64>)>,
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

/// A field stored 9 values per point or cell, as the `.vtu` array of its
/// component count: a scalar or a vector copied out of the 9, a tensor as is.
enum Padded<'a> {
    Scalar(&'static str, Vec<f64>),
    Vector(&'static str, Vec<[f64; 3]>),
    Tensor(&'static str, &'a [[f64; 9]]),
}

impl<'a> Padded<'a> {
    fn of(name: &'static str, components: usize, values: &'a [[f64; 9]]) -> Self {
        match components {
            1 => Padded::Scalar(name, values.iter().map(|v| v[0]).collect()),
            3 => Padded::Vector(name, values.iter().map(|v| [v[0], v[1], v[2]]).collect()),
            _ => Padded::Tensor(name, values),
        }
    }

    fn field(&self) -> Field<'_> {
        match self {
            Padded::Scalar(name, v) => Field::Scalar(name, v),
            Padded::Vector(name, v) => Field::Vector(name, v),
            Padded::Tensor(name, v) => Field::Tensor(name, v),
        }
    }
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

impl<'a, const D: usize> Frame<'a, D>
where
    Dim<D>: Spatial<D>,
{
    /// The outputs of `state` with what the stepping measured. Fails,
    /// naming the body and the quantity, when any of them is not finite.
    pub fn gather(
        model: &'a Model<D>,
        state: &State<D>,
        measures: &FrameMeasures<'_>,
    ) -> Result<Self> {
        let max_penetration = measures.max_penetration;
        let time = state.time;
        model.check_finite(state)?;
        let mut frame = Self::empty(model);
        for (b, (body, s)) in model.deformables.iter().zip(&state.deformables).enumerate() {
            let offset = frame.positions.len() as u32;
            let (first_point, first_cell) = (frame.displacement.len(), frame.j.len());
            frame
                .elements
                .extend(body.mesh.elements.iter().map(|n| n + offset));
            for _ in 0..body.element_count() {
                frame.push_cell(D + 1, if D == 2 { TRIANGLE } else { TETRAHEDRON }, b);
            }
            frame.positions.extend_from_slice(&s.positions);
            frame.displacement.extend(
                s.positions
                    .iter()
                    .zip(&body.mesh.positions)
                    .map(|(x, r)| pad3(&(x - r))),
            );
            frame.velocity.extend(s.velocities.iter().map(pad3));
            let outputs = element_outputs(body, &s.positions, &s.activations);
            for out in &outputs {
                frame.j.push(out.volume_ratio);
                frame.von_mises.push(out.von_mises);
                for (field, values) in &mut frame.extra {
                    values.push(field.value(out));
                }
            }
            let node = |n| format!("body '{}' node {n}", body.name);
            let element = |e| format!("body '{}' element {e}", body.name);
            for (field, values) in &frame.extra {
                check(&values[first_cell..], field.name(), element, time)?;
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
            let mut nodal = NodalTensors::new(body, &outputs);
            for (field, values) in &mut frame.point_extra {
                values.extend(nodal.values(*field));
                check(&values[first_point..], field.name(), node, time)?;
            }
            for (probe, slot) in model.probes.iter().zip(&mut frame.probes) {
                if probe.body == b {
                    slot.2 = probe.read(body, s, &mut nodal);
                    if slot.2.iter().any(|v| !v.is_finite()) {
                        return Err(PiolaError::NonFinite {
                            quantity: "probe value",
                            location: format!("probe '{}'", probe.name),
                            time,
                        });
                    }
                }
            }
        }
        for (r, (body, s)) in model.rigid_bodies.iter().zip(&state.rigid).enumerate() {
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
            frame.rigid.push((&body.name, values));
            // Static bodies never move: `static.vtu` holds them, once.
            if !body.model.is_static() {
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
            max_penetration,
        ];
        if let Some(k) = frame.totals.iter().position(|v| !v.is_finite()) {
            return Err(PiolaError::NonFinite {
                quantity: TOTALS[k],
                location: "the whole scene".into(),
                time,
            });
        }
        for (body, reactions) in model
            .deformables
            .iter()
            .zip(measures.reactions.iter().flatten())
        {
            for (k, r) in reactions.iter().enumerate() {
                if !r.force.iter().chain(&r.moment).all(|v| v.is_finite()) {
                    return Err(PiolaError::NonFinite {
                        quantity: "reaction",
                        location: format!("body '{}' constraint {k}", body.name),
                        time,
                    });
                }
                frame.reactions.push((&body.name, k, *r));
            }
        }
        frame.intersections = model.surface_intersections(state);
        Ok(frame)
    }

    /// A frame with no body in it yet.
    fn empty(model: &'a Model<D>) -> Self {
        Self {
            positions: Vec::new(),
            elements: Vec::new(),
            offsets: Vec::new(),
            types: Vec::new(),
            displacement: Vec::new(),
            velocity: Vec::new(),
            j: Vec::new(),
            von_mises: Vec::new(),
            activation: Vec::new(),
            body_index: Vec::new(),
            extra: model.cell_fields.iter().map(|&f| (f, Vec::new())).collect(),
            point_extra: model
                .point_fields
                .iter()
                .map(|&f| (f, Vec::new()))
                .collect(),
            encoding: model.vtu_encoding,
            totals: [0.0; 11],
            intersections: 0,
            rigid: Vec::new(),
            reactions: Vec::new(),
            probes: model
                .probes
                .iter()
                .map(|p| (p.name.as_str(), p.field.components(), Vec::new()))
                .collect(),
        }
    }

    /// Adds rigid body r's collider surface (if it has one) at state `s`.
    fn push_rigid_surface(
        &mut self,
        model: &Model<D>,
        r: usize,
        s: &RigidBodyState<D>,
        time: f64,
    ) -> Result<()> {
        let body = &model.rigid_bodies[r];
        let Some(collider) = &body.collider else {
            return Ok(());
        };
        let surface = tessellate(collider)?;
        let offset = self.positions.len() as u32;
        let first_point = self.displacement.len();
        for (field, values) in &mut self.point_extra {
            let value =
                rigid_value(field.quantity == NodalQuantity::Cell(CellField::DeformationGradient));
            values.extend(std::iter::repeat_n(value, surface.vertices.len()));
        }
        for v in &surface.vertices {
            let x = s.world_point(v);
            self.positions.push(x);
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
        for t in &surface.triangles {
            self.elements.extend(t.iter().map(|n| n + offset));
            self.push_cell(3, TRIANGLE, model.deformables.len() + r);
            // A rigid body does not deform: volume ratio 1, no stress.
            self.j.push(1.0);
            self.von_mises.push(0.0);
            self.activation.push(0.0);
            for (field, values) in &mut self.extra {
                values.push(rigid_value(*field == CellField::DeformationGradient));
            }
        }
        Ok(())
    }

    /// `static.vtu`: the surfaces of the static rigid bodies (the ground,
    /// fixed obstacles), which frames leave out, at their only pose; cells
    /// numbered by body as in the frames. `None` if there is none.
    pub fn statics(model: &'a Model<D>) -> Result<Option<Self>> {
        let mut frame = Self::empty(model);
        for (r, body) in model.rigid_bodies.iter().enumerate() {
            if body.model.is_static() {
                frame.push_rigid_surface(model, r, &body.initial, 0.0)?;
            }
        }
        Ok((!frame.types.is_empty()).then_some(frame))
    }

    fn push_cell(&mut self, corners: usize, kind: u8, body: usize) {
        self.offsets
            .push(self.offsets.last().copied().unwrap_or(0) + corners);
        self.types.push(kind);
        self.body_index.push(body as u32);
    }

    fn write_vtu(&self, w: &mut impl Write) -> io::Result<()> {
        let point_fields: Vec<Padded<'_>> = self
            .point_extra
            .iter()
            .map(|(f, v)| Padded::of(f.name(), f.quantity.components(), v))
            .collect();
        let cell_fields: Vec<Padded<'_>> = self
            .extra
            .iter()
            .map(|(f, v)| Padded::of(f.name(), f.components(), v))
            .collect();
        let mut points = vec![
            Field::Vector("displacement", &self.displacement),
            Field::Vector("velocity", &self.velocity),
        ];
        points.extend(point_fields.iter().map(Padded::field));
        let mut cells = vec![
            Field::Scalar("J", &self.j),
            Field::Scalar("von_mises", &self.von_mises),
            Field::Scalar("activation", &self.activation),
            Field::Index("body", &self.body_index),
        ];
        cells.extend(cell_fields.iter().map(Padded::field));
        let cell_list = CellList {
            connectivity: &self.elements,
            offsets: &self.offsets,
            types: &self.types,
        };
        write_cells(
            w,
            self.encoding,
            &self.positions,
            &cell_list,
            &points,
            &cells,
        )
    }
}
