//! `frames.bin`: the node positions and element activations and the rigid
//! body states of every output frame, exact f64 bits, which the pictures
//! are drawn from (at the end of a run, or later by `piola render`).
//! Rendering from it instead of re-reading the `.vtu` frames needs no VTK
//! parser, keeps positions exact, is about a quarter of the size of the
//! ASCII frames, and pairs with the Model (materials and connectivity),
//! which the renderer needs anyway for the von Mises stress.
//!
//! Layout (little-endian): tag `PIOLAFR2`, D, body count, per body node and
//! element counts, rigid body count; then per frame its time, per body its
//! positions and activations, and per rigid body its state (position,
//! orientation, velocity, angular momentum). Every frame has the same
//! size, so a resumed run truncates the record to the frames it keeps.

use std::fs::{self, File};
use std::io::{self, BufReader, Seek, SeekFrom};
use std::path::Path;

use crate::deformable::DeformableState;
use crate::dim::{Dim, Spatial, Vector};
use crate::io::binary::*;
use crate::io::output_file::AppendFile;
use crate::world::{Model, State};

const TAG: &[u8; 8] = b"PIOLAFR2";
pub const FILE_NAME: &str = "frames.bin";

fn header_len<const D: usize>(model: &Model<D>) -> u64
where
    Dim<D>: Spatial<D>,
{
    8 * (4 + 2 * model.deformables.len() as u64)
}

fn frame_len<const D: usize>(model: &Model<D>) -> u64
where
    Dim<D>: Spatial<D>,
{
    let values: usize = model
        .deformables
        .iter()
        .map(|b| b.node_count() * D + b.element_count())
        .sum::<usize>()
        + model.rigid_bodies.len() * rigid_state_len::<D>();
    8 * (1 + values as u64)
}

/// Appends frames as a run writes them.
pub struct FrameRecord {
    file: AppendFile,
    /// One frame's bytes, appended in one write.
    frame: Vec<u8>,
}

impl FrameRecord {
    /// A new record in `dir` (replacing any old one).
    pub fn create<const D: usize>(dir: &Path, model: &Model<D>) -> io::Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
        let mut head = TAG.to_vec();
        write_u64(&mut head, D as u64)?;
        write_u64(&mut head, model.deformables.len() as u64)?;
        for b in &model.deformables {
            write_u64(&mut head, b.node_count() as u64)?;
            write_u64(&mut head, b.element_count() as u64)?;
        }
        write_u64(&mut head, model.rigid_bodies.len() as u64)?;
        Ok(Self {
            file: AppendFile::create(&dir.join(FILE_NAME), &head)?,
            frame: Vec::new(),
        })
    }

    /// The record of a run being resumed, cut to its first `frames` frames.
    pub fn resume<const D: usize>(dir: &Path, model: &Model<D>, frames: usize) -> io::Result<Self>
    where
        Dim<D>: Spatial<D>,
    {
        let path = dir.join(FILE_NAME);
        let keep = header_len(model) + frames as u64 * frame_len(model);
        let len = fs::metadata(&path)
            .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?
            .len();
        if len < keep {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                format!("{} holds fewer than {frames} frames", path.display()),
            ));
        }
        Ok(Self {
            file: AppendFile::reopen(&path, keep)?,
            frame: Vec::new(),
        })
    }

    /// Bytes recorded: what [`FrameRecord::cut`] returns to.
    pub fn end(&self) -> u64 {
        self.file.len()
    }

    /// Drops the frames after the first `len` bytes.
    pub fn cut(&mut self, len: u64) -> io::Result<()> {
        self.file.cut(len)
    }

    /// Appends `state` whole, or on failure nothing.
    pub fn append<const D: usize>(&mut self, state: &State<D>) -> io::Result<()>
    where
        Dim<D>: Spatial<D>,
    {
        self.frame.clear();
        write_f64(&mut self.frame, state.time)?;
        for s in &state.deformables {
            write_vectors(&mut self.frame, &s.positions)?;
            write_f64s(&mut self.frame, &s.activations)?;
        }
        for s in &state.rigid {
            write_rigid_state(&mut self.frame, s)?;
        }
        self.file.append(&self.frame)
    }
}

/// The frames of `dir/frames.bin` that `pick` chooses from the frame count
/// (ascending indices), as States (velocities zero: not recorded). Only the
/// chosen frames are read, so a long run's record need not fit in memory.
pub fn read_frames<const D: usize>(
    dir: &Path,
    model: &Model<D>,
    pick: impl FnOnce(usize) -> Vec<usize>,
) -> Result<Vec<State<D>>, String>
where
    Dim<D>: Spatial<D>,
{
    let path = dir.join(FILE_NAME);
    let fail = |e: io::Error| format!("{}: {e}", path.display());
    let file = File::open(&path).map_err(fail)?;
    let len = file.metadata().map_err(fail)?.len();
    let mut r = BufReader::new(file);
    expect_tag(&mut r, TAG, "piola frame record").map_err(fail)?;
    let dimension = read_u64(&mut r).map_err(fail)?;
    let bodies = read_u64(&mut r).map_err(fail)? as usize;
    let mut counts = Vec::new();
    for _ in 0..bodies.min(model.deformables.len() + 1) {
        counts.push((
            read_u64(&mut r).map_err(fail)? as usize,
            read_u64(&mut r).map_err(fail)? as usize,
        ));
    }
    let rigid_count = if counts.len() == bodies {
        read_u64(&mut r).map_err(fail)? as usize
    } else {
        usize::MAX
    };
    let expected: Vec<(usize, usize)> = model
        .deformables
        .iter()
        .map(|b| (b.node_count(), b.element_count()))
        .collect();
    if dimension != D as u64 || counts != expected || rigid_count != model.rigid_bodies.len() {
        return Err(format!(
            "{}: recorded for another scene (dimension {dimension}, {bodies} bodies); rerun the scene",
            path.display()
        ));
    }
    // A frame cut short by a crash while appending is left out.
    let frames = len.saturating_sub(header_len(model)) / frame_len(model);
    // Frame times increase from 0 (zero padding or a foreign tail fails here).
    let mut previous = f64::NEG_INFINITY;
    for i in 0..frames {
        r.seek(SeekFrom::Start(header_len(model) + i * frame_len(model)))
            .map_err(fail)?;
        let time = read_f64(&mut r).map_err(fail)?;
        if !(time.is_finite() && time >= 0.0 && time > previous) {
            return Err(format!(
                "{}: frame {i} has time {time}, not a finite time after the previous frame's {previous}",
                path.display()
            ));
        }
        previous = time;
    }
    let picked = pick(frames as usize);
    let mut states = Vec::with_capacity(picked.len());
    for i in picked.into_iter().filter(|&i| (i as u64) < frames) {
        r.seek(SeekFrom::Start(
            header_len(model) + i as u64 * frame_len(model),
        ))
        .map_err(fail)?;
        let time = read_f64(&mut r).map_err(fail)?;
        let mut deformables = Vec::with_capacity(bodies);
        for &(nodes, elements) in &counts {
            let positions = read_vectors::<D>(&mut r, nodes).map_err(fail)?;
            deformables.push(DeformableState {
                velocities: vec![Vector::<D>::zeros(); nodes],
                positions,
                activations: read_f64s(&mut r, elements).map_err(fail)?,
            });
        }
        let rigid = (0..rigid_count)
            .map(|_| read_rigid_state::<D>(&mut r))
            .collect::<io::Result<Vec<_>>>()
            .map_err(fail)?;
        let state = State {
            time,
            deformables,
            rigid,
        };
        model
            .check_finite(&state)
            .map_err(|e| format!("{}: frame {i}: {e}", path.display()))?;
        states.push(state);
    }
    Ok(states)
}
