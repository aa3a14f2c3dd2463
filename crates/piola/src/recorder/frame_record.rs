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
use std::io::{self, BufReader, Read, Seek, SeekFrom};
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

    /// The bytes of `state`'s frame.
    pub fn frame_bytes<const D: usize>(state: &State<D>) -> Vec<u8>
    where
        Dim<D>: Spatial<D>,
    {
        let mut frame = Vec::new();
        // Writing into memory cannot fail.
        let in_memory = "a Vec<u8> is written without error";
        write_f64(&mut frame, state.time).expect(in_memory);
        for s in &state.deformables {
            write_vectors(&mut frame, &s.positions).expect(in_memory);
            write_f64s(&mut frame, &s.activations).expect(in_memory);
        }
        for s in &state.rigid {
            write_rigid_state(&mut frame, s).expect(in_memory);
        }
        frame
    }

    /// Appends one frame's bytes ([`FrameRecord::frame_bytes`]) whole, or
    /// on failure nothing.
    pub fn append_bytes(&mut self, frame: &[u8]) -> io::Result<()> {
        self.file.append(frame)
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
    let mut reader = FrameReader::open(dir, model)?;
    let frames = reader.frame_count()?;
    pick(frames)
        .into_iter()
        .filter(|&i| i < frames)
        .map(|i| reader.read(model, i))
        .collect()
}

/// A frame record opened for reading frames one at a time, as the viewer
/// asks for them while a run may still be appending: the header is checked
/// once, each frame's time when the frame first counts.
pub struct FrameReader {
    path: std::path::PathBuf,
    file: File,
    /// Bytes of the header and of one frame.
    header: u64,
    frame: u64,
    /// Frames whose times were checked, and the last of those times.
    checked: u64,
    last_time: f64,
    /// One frame's bytes.
    buffer: Vec<u8>,
}

impl FrameReader {
    /// Opens `dir/frames.bin`, refusing a record of another scene than `model`'s.
    pub fn open<const D: usize>(dir: &Path, model: &Model<D>) -> Result<Self, String>
    where
        Dim<D>: Spatial<D>,
    {
        let path = dir.join(FILE_NAME);
        let fail = |e: io::Error| format!("{}: {e}", path.display());
        let file = File::open(&path).map_err(fail)?;
        let mut r = BufReader::new(&file);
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
        drop(r);
        Ok(Self {
            path,
            file,
            header: header_len(model),
            frame: frame_len(model),
            checked: 0,
            last_time: f64::NEG_INFINITY,
            buffer: vec![0; frame_len(model) as usize],
        })
    }

    /// The whole frames recorded now; each new one's time is checked to
    /// follow the previous frame's (zero padding or a foreign tail fails).
    pub fn frame_count(&mut self) -> Result<usize, String> {
        let path = self.path.display().to_string();
        let fail = |e: io::Error| format!("{path}: {e}");
        let len = self.file.metadata().map_err(fail)?.len();
        // A frame cut short by a crash while appending is left out.
        let frames = len.saturating_sub(self.header) / self.frame;
        if frames < self.checked {
            // Cut back (a resumed run): check again from the start.
            (self.checked, self.last_time) = (0, f64::NEG_INFINITY);
        }
        let mut time = [0u8; 8];
        for i in self.checked..frames {
            self.read_at(i, &mut time).map_err(fail)?;
            let t = f64::from_le_bytes(time);
            if !(t.is_finite() && t >= 0.0 && t > self.last_time) {
                return Err(format!(
                    "{path}: frame {i} has time {t}, not a finite time after the previous frame's {}",
                    self.last_time
                ));
            }
            (self.checked, self.last_time) = (i + 1, t);
        }
        Ok(frames as usize)
    }

    /// Frame `i` (of [`Self::frame_count`]'s) as a State of `model` (the
    /// one the reader was opened for), velocities zero.
    pub fn read<const D: usize>(&mut self, model: &Model<D>, i: usize) -> Result<State<D>, String>
    where
        Dim<D>: Spatial<D>,
    {
        if i as u64 >= self.checked {
            self.frame_count()?;
        }
        if i as u64 >= self.checked {
            return Err(format!("{}: no frame {i} recorded", self.path.display()));
        }
        let path = self.path.display().to_string();
        let fail = |e: io::Error| format!("{path}: {e}");
        let mut buffer = std::mem::take(&mut self.buffer);
        let read = self.read_at(i as u64, &mut buffer);
        let mut r = &buffer[..];
        let state = read.and_then(|()| {
            let time = read_f64(&mut r)?;
            let mut deformables = Vec::with_capacity(model.deformables.len());
            for b in &model.deformables {
                let (nodes, elements) = (b.node_count(), b.element_count());
                let positions = read_vectors::<D>(&mut r, nodes)?;
                deformables.push(DeformableState {
                    velocities: vec![Vector::<D>::zeros(); nodes],
                    positions,
                    activations: read_f64s(&mut r, elements)?,
                });
            }
            let rigid = (0..model.rigid_bodies.len())
                .map(|_| read_rigid_state::<D>(&mut r))
                .collect::<io::Result<Vec<_>>>()?;
            Ok(State {
                time,
                deformables,
                rigid,
            })
        });
        self.buffer = buffer;
        let state = state.map_err(fail)?;
        model
            .check_finite(&state)
            .map_err(|e| format!("{path}: frame {i}: {e}"))?;
        Ok(state)
    }

    /// Fills `out` from the start of frame `i`.
    fn read_at(&mut self, i: u64, out: &mut [u8]) -> io::Result<()> {
        let at = self.header + i * self.frame;
        self.file.seek(SeekFrom::Start(at))?;
        self.file.read_exact(out)
    }
}
