//! A run's outputs on disk: `scene.pvd` + `frames/NNNNN.vtu` (every body of
//! the frame in one unstructured grid: the deformables' elements, then each
//! rigid body's surface triangles ([`crate::rigid::tessellate`]); point data
//! displacement and velocity, cell data J, von Mises stress, activation and
//! the body index: [`super::frame`]), `stats.csv` (energies, momenta and the deepest contact
//! penetration per frame, as the caller measured it over the frame's steps)
//! and `rigid.csv` (pose and velocities of every rigid body per frame).

use std::fmt::Write as _;
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::frame::{Frame, Topology};
use super::output_file::{write_atomically, AppendFile};
use super::probe::PROBES_HEADER;
use super::vtk::write_pvd;
use crate::deformable::{ElementOutput, Reaction};
use crate::dim::{Dim, Matrix, Spatial};
use crate::world::Model;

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
                let p = out.principal_stresses();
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
    /// The cells of every frame, encoded once.
    topology: Topology,
    names: RowNames,
    frames: Vec<(f64, String)>,
    stats: AppendFile,
    rigid: AppendFile,
    reactions: AppendFile,
    probes: AppendFile,
}

/// The names in the rows of the tables: rigid bodies, deformable bodies,
/// and probes with their components.
struct RowNames {
    rigid: Vec<String>,
    deformables: Vec<String>,
    probes: Vec<(String, &'static [&'static str])>,
}

impl RowNames {
    fn of<const D: usize>(model: &Model<D>) -> Self
    where
        Dim<D>: Spatial<D>,
    {
        Self {
            rigid: model
                .rigid_bodies
                .iter()
                .map(|b| csv_field(&b.name))
                .collect(),
            deformables: model
                .deformables
                .iter()
                .map(|b| csv_field(&b.name))
                .collect(),
            probes: model
                .probes
                .iter()
                .map(|p| (csv_field(&p.name), p.field.components()))
                .collect(),
        }
    }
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

/// An error of building the frames' cells, as an I/O error of the series.
fn cells_error(error: crate::error::PiolaError) -> io::Error {
    io::Error::other(error.to_string())
}

impl FrameSeries {
    pub fn create<const D: usize>(dir: &Path, model: &Model<D>) -> io::Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
        fs::create_dir_all(dir.join("frames"))?;
        let open = |name: &str, header: &str| {
            let path = dir.join(name);
            AppendFile::create(&path, format!("{header}\n").as_bytes()).map_err(|e| about(&path, e))
        };
        Ok(Self {
            dir: dir.to_path_buf(),
            topology: Topology::frames(model).map_err(cells_error)?,
            names: RowNames::of(model),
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
    pub fn resume<const D: usize>(dir: &Path, model: &Model<D>, frames: usize) -> io::Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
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
            topology: Topology::frames(model).map_err(cells_error)?,
            names: RowNames::of(model),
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
    pub fn write_frame(&mut self, frame: &Frame, time: f64, steps: usize) -> io::Result<()> {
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

    fn append(&mut self, frame: &Frame, name: &str, time: f64, steps: usize) -> io::Result<()> {
        let topology = &self.topology;
        write_atomically(&self.dir.join(name), false, |w| {
            frame.write_vtu(w, topology)
        })?;
        let mut row = String::new();
        // Writing into a String cannot fail.
        let _ = write!(row, "{time}");
        for value in frame.totals {
            let _ = write!(row, ",{value:e}");
        }
        let _ = writeln!(row, ",{},{steps}", frame.intersections);
        self.stats.append(row.as_bytes())?;
        row.clear();
        for (r, (name, values)) in self.names.rigid.iter().zip(&frame.rigid).enumerate() {
            let _ = write!(row, "{time},{r},{name}");
            for value in values {
                let _ = write!(row, ",{value:e}");
            }
            row.push('\n');
        }
        self.rigid.append(row.as_bytes())?;
        row.clear();
        for (b, k, r) in &frame.reactions {
            let _ = write!(row, "{time},{},{k}", self.names.deformables[*b]);
            for value in r.force.iter().chain(&r.moment) {
                let _ = write!(row, ",{value:e}");
            }
            row.push('\n');
        }
        self.reactions.append(row.as_bytes())?;
        row.clear();
        for ((name, components), values) in self.names.probes.iter().zip(&frame.probes) {
            for (component, value) in components.iter().zip(values) {
                let _ = writeln!(row, "{time},{name},{component},{value:e}");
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

    /// Writes `static.vtu` ([`Topology::statics`]) if the model has static
    /// rigid surfaces.
    pub fn write_statics<const D: usize>(&self, model: &Model<D>) -> std::result::Result<(), String>
    where
        Dim<D>: Spatial<D>,
    {
        let path = self.dir.join(STATICS);
        let fail = |e: String| format!("{}: {e}", path.display());
        if let Some(topology) = Topology::statics(model).map_err(|e| fail(e.to_string()))? {
            let frame = Frame::statics(model).map_err(|e| fail(e.to_string()))?;
            write_atomically(&path, false, |w| frame.write_vtu(w, &topology))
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
