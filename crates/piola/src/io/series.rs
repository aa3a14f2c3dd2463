//! A run's outputs on disk: `scene.pvd` + `frames/NNNNN.vtu` (every body of
//! the frame in one unstructured grid: the deformables' elements, then each
//! rigid body's surface triangles ([`crate::rigid::tessellate`]); point data
//! displacement and velocity, cell data J, von Mises stress, activation and
//! the body index), `stats.csv` (energies, momenta and the deepest contact
//! penetration per frame, as the caller measured it over the frame's steps)
//! and `rigid.csv` (pose and velocities of every rigid body per frame).

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::vtk::{pad3, write_cells, write_pvd, Field, TETRAHEDRON, TRIANGLE};
use crate::deformable::element_outputs;
use crate::dim::{Dim, Spatial};
use crate::rigid::{tessellate, RigidSpace};
use crate::world::{Model, State};

/// Columns of `stats.csv`. Times are written in Rust's shortest
/// round-trip form, so they read back exactly.
pub const STATS_HEADER: &str = "time,kinetic_energy,elastic_energy,gravitational_energy,momentum_x,momentum_y,momentum_z,angular_momentum_x,angular_momentum_y,angular_momentum_z,max_penetration,intersections,steps";

/// Columns of `rigid.csv`, one row per frame and rigid body: the centre of
/// mass, the orientation as a unit quaternion (2D: the rotation about z),
/// the velocity and the angular velocity (world axes; z = 0 in 2D except
/// the angular velocity, which is about z).
pub const RIGID_HEADER: &str = "time,id,name,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz";

/// Writes frames as a simulation runs. `scene.pvd` is rewritten after every
/// frame, so the outputs on disk are complete whenever a run stops.
pub struct FrameSeries {
    dir: PathBuf,
    frames: Vec<(f64, String)>,
    stats: BufWriter<File>,
    rigid: BufWriter<File>,
}

/// A CSV field: quoted (quotes doubled) when it holds a comma, quote or newline.
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

impl FrameSeries {
    pub fn create(dir: &Path) -> io::Result<Self> {
        fs::create_dir_all(dir.join("frames"))?;
        let mut stats = BufWriter::new(File::create(dir.join("stats.csv"))?);
        writeln!(stats, "{STATS_HEADER}")?;
        let mut rigid = BufWriter::new(File::create(dir.join("rigid.csv"))?);
        writeln!(rigid, "{RIGID_HEADER}")?;
        Ok(Self {
            dir: dir.to_path_buf(),
            frames: Vec::new(),
            stats,
            rigid,
        })
    }

    /// Reopens the outputs of a stopped run to continue after its first
    /// `frames` frames: `stats.csv` keeps its header and those frames' rows
    /// (their times name the frames in `scene.pvd`), later rows are dropped
    /// and later `.vtu` files will be overwritten.
    pub fn resume(dir: &Path, frames: usize) -> io::Result<Self> {
        let path = dir.join("stats.csv");
        let text = fs::read_to_string(&path)?;
        let mut lines = text.lines();
        if lines.next() != Some(STATS_HEADER) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: not the stats of a piola run", path.display()),
            ));
        }
        let rows: Vec<&str> = lines.take(frames).collect();
        if rows.len() < frames {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                format!("{}: fewer than {frames} frames", path.display()),
            ));
        }
        let mut kept = Vec::with_capacity(frames);
        for (i, row) in rows.iter().enumerate() {
            let time = row
                .split(',')
                .next()
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or_else(|| {
                    io::Error::new(
                        io::ErrorKind::InvalidData,
                        format!("{}: row {} has no time", path.display(), i + 1),
                    )
                })?;
            kept.push((time, format!("frames/{i:05}.vtu")));
        }
        let mut stats = BufWriter::new(File::create(&path)?);
        writeln!(stats, "{STATS_HEADER}")?;
        for row in &rows {
            writeln!(stats, "{row}")?;
        }
        // Rigid rows of the kept frames: those up to the last kept time
        // (times increase and read back exactly).
        let last = kept.last().map_or(f64::NEG_INFINITY, |k| k.0);
        let rigid_path = dir.join("rigid.csv");
        let rigid_text = fs::read_to_string(&rigid_path)?;
        let mut rigid_lines = rigid_text.lines();
        if rigid_lines.next() != Some(RIGID_HEADER) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "{}: not the rigid bodies of a piola run",
                    rigid_path.display()
                ),
            ));
        }
        let mut rigid = BufWriter::new(File::create(&rigid_path)?);
        writeln!(rigid, "{RIGID_HEADER}")?;
        for row in rigid_lines {
            match row.split(',').next().and_then(|t| t.parse::<f64>().ok()) {
                Some(t) if t <= last => writeln!(rigid, "{row}")?,
                _ => break,
            }
        }
        let mut series = Self {
            dir: dir.to_path_buf(),
            frames: kept,
            stats,
            rigid,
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

    /// Appends a frame; `steps` is the number of time steps taken so far.
    pub fn write_frame<const D: usize>(
        &mut self,
        model: &Model<D>,
        state: &State<D>,
        steps: usize,
        max_penetration: f64,
    ) -> io::Result<()>
    where
        Dim<D>: Spatial<D>,
    {
        let name = format!("frames/{:05}.vtu", self.frames.len());
        let mut positions = Vec::new();
        let mut elements = Vec::new();
        let mut displacement = Vec::new();
        let mut velocity = Vec::new();
        let (mut j, mut von_mises, mut activation) = (Vec::new(), Vec::new(), Vec::new());
        let (mut offsets, mut types, mut body_index) = (Vec::new(), Vec::new(), Vec::new());
        for (b, (body, s)) in model.deformables.iter().zip(&state.deformables).enumerate() {
            let offset = positions.len() as u32;
            elements.extend(body.mesh.elements.iter().map(|n| n + offset));
            for _ in 0..body.element_count() {
                offsets.push(offsets.last().copied().unwrap_or(0) + D + 1);
                types.push(if D == 2 { TRIANGLE } else { TETRAHEDRON });
                body_index.push(b as f64);
            }
            positions.extend_from_slice(&s.positions);
            displacement.extend(
                s.positions
                    .iter()
                    .zip(&body.mesh.positions)
                    .map(|(x, r)| pad3(&(x - r))),
            );
            velocity.extend(s.velocities.iter().map(pad3));
            for out in element_outputs(body, &s.positions, &s.activations) {
                j.push(out.volume_ratio);
                von_mises.push(out.von_mises);
            }
            activation.extend_from_slice(&s.activations);
        }
        for (r, (body, s)) in model.rigid_bodies.iter().zip(&state.rigid).enumerate() {
            let Some(collider) = &body.collider else {
                continue;
            };
            let surface = tessellate(collider).map_err(io::Error::other)?;
            let offset = positions.len() as u32;
            for v in &surface.vertices {
                let x = s.world_point(v);
                positions.push(x);
                displacement.push(pad3(&(x - body.initial.world_point(v))));
                velocity.push(pad3(&s.point_velocity(&body.model, &x)));
            }
            for t in &surface.triangles {
                elements.extend(t.iter().map(|n| n + offset));
                offsets.push(offsets.last().copied().unwrap_or(0) + 3);
                types.push(TRIANGLE);
                body_index.push((model.deformables.len() + r) as f64);
                // A rigid body does not deform: volume ratio 1, no stress.
                j.push(1.0);
                von_mises.push(0.0);
                activation.push(0.0);
            }
        }
        let mut w = BufWriter::new(File::create(self.dir.join(&name))?);
        let points = [
            Field::Vector("displacement", &displacement),
            Field::Vector("velocity", &velocity),
        ];
        let cells = [
            Field::Scalar("J", &j),
            Field::Scalar("von_mises", &von_mises),
            Field::Scalar("activation", &activation),
            Field::Scalar("body", &body_index),
        ];
        write_cells(
            &mut w, &positions, &elements, &offsets, &types, &points, &cells,
        )?;
        w.flush()?;
        self.frames.push((state.time, name));
        let p = model.linear_momentum(state);
        let l = model.angular_momentum(state);
        let p3 = pad3(&p);
        let l3 = if D == 3 {
            [l[0], l[1], l[2]]
        } else {
            [0.0, 0.0, l[0]]
        };
        writeln!(
            self.stats,
            "{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{steps}",
            state.time,
            model.kinetic_energy(state),
            model.elastic_energy(state),
            model.gravitational_energy(state),
            p3[0],
            p3[1],
            p3[2],
            l3[0],
            l3[1],
            l3[2],
            max_penetration,
            model.surface_intersections(state)
        )?;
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
            writeln!(
                self.rigid,
                "{},{r},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                state.time,
                csv_field(&body.name),
                x[0],
                x[1],
                x[2],
                q[0],
                q[1],
                q[2],
                q[3],
                v[0],
                v[1],
                v[2],
                w[0],
                w[1],
                w[2]
            )?;
        }
        self.write_collection()
    }

    fn write_collection(&mut self) -> io::Result<()> {
        self.stats.flush()?;
        self.rigid.flush()?;
        let mut w = BufWriter::new(File::create(self.dir.join("scene.pvd"))?);
        write_pvd(&mut w, &self.frames)?;
        w.flush()
    }
}
