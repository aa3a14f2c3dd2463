//! The output directory of a run, written as the run goes: per frame a VTU
//! frame listed in `scene.pvd`, a `stats.csv` row and the `rigid.csv` rows
//! ([`FrameSeries`]) and an entry of the frame record `frames.bin`; at the
//! end `energy.svg` and, when asked for, `preview.png` and `preview.gif`
//! (drawn from the frame record). `piola run` and Python's
//! `World.run(out=...)` both record through [`Recorder`], so the two write
//! the same bytes for the same states. Checkpoints (`checkpoint.bin`, for
//! `piola run --resume`) live in the same directory.

pub mod checkpoint;
mod energy_plot;
mod frame_record;
mod output_lock;
mod preview;

use std::path::Path;

use crate::dim::{Dim, Spatial};
use crate::io::series::{Frame, FrameMeasures, FrameSeries, STATICS};
use crate::world::{Model, State};
use frame_record::FrameRecord;

pub use frame_record::{read_frames, FrameReader, FILE_NAME as FRAME_RECORD};
pub use output_lock::OutputLock;
pub use preview::write as write_pictures;

/// The manifest `piola run` writes next to its outputs: the scene file
/// that `piola render DIR` rebuilds the Model from.
pub const MANIFEST: &str = "run.json";
const PREVIEW_PNG: &str = "preview.png";
const PREVIEW_GIF: &str = "preview.gif";
/// What a run writes besides its frames.
const OUTPUTS: [&str; 12] = [
    MANIFEST,
    "scene.pvd",
    "stats.csv",
    "rigid.csv",
    "reactions.csv",
    "probes.csv",
    frame_record::FILE_NAME,
    checkpoint::FILE_NAME,
    "energy.svg",
    PREVIEW_PNG,
    PREVIEW_GIF,
    STATICS,
];

/// Records the frames of one run into its directory.
pub struct Recorder {
    series: FrameSeries,
    record: FrameRecord,
    _lock: OutputLock,
}

impl Recorder {
    /// A fresh recording in `dir` (created if missing), with no frame yet,
    /// holding the directory's [`OutputLock`] while it lives. A directory
    /// that holds another run's outputs is refused unless `overwrite`;
    /// then what that run left that this one might not overwrite (frames
    /// past its own count, pictures) or that would mislead (its
    /// checkpoint, its manifest) is removed first.
    pub fn create<const D: usize>(
        dir: &Path,
        model: &Model<D>,
        overwrite: bool,
    ) -> Result<Self, String>
    where
        Dim<D>: Spatial<D>,
    {
        let lock = OutputLock::acquire(dir)?;
        let fail = |e: std::io::Error| format!("{}: {e}", dir.display());
        let earlier = earlier_outputs(dir).map_err(fail)?;
        if !earlier.is_empty() && !overwrite {
            return Err(format!(
                "{} holds the outputs of an earlier run ({}); replace them with --overwrite \
                 (Python: overwrite=True), continue that run with --resume, or choose another directory",
                dir.display(),
                earlier.join(", ")
            ));
        }
        for path in earlier.iter().map(|name| dir.join(name)) {
            std::fs::remove_file(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        let series = FrameSeries::create(dir).map_err(fail)?;
        series.write_statics(model)?;
        let record = FrameRecord::create(dir, model).map_err(fail)?;
        Ok(Self {
            series,
            record,
            _lock: lock,
        })
    }

    /// The recording of a stopped run in `dir`, continued after its first
    /// `frames` frames (later frames are dropped), holding the directory's
    /// [`OutputLock`].
    pub fn resume<const D: usize>(
        dir: &Path,
        model: &Model<D>,
        frames: usize,
    ) -> Result<Self, String>
    where
        Dim<D>: Spatial<D>,
    {
        let lock = OutputLock::acquire(dir)?;
        let series = FrameSeries::resume(dir, frames).map_err(|e| e.to_string())?;
        let record = FrameRecord::resume(dir, model, frames).map_err(|e| e.to_string())?;
        Ok(Self {
            series,
            record,
            _lock: lock,
        })
    }

    /// Appends the frame of `state` with what the stepping measured
    /// (`measures`: see [`crate::scene::Run::measures`]). Every output of the
    /// frame is checked finite first; a frame that fails (a non-finite
    /// output, a full disk) leaves the outputs as they were after the
    /// previous frame.
    pub fn record<const D: usize>(
        &mut self,
        model: &Model<D>,
        state: &State<D>,
        measures: &FrameMeasures<'_>,
    ) -> Result<(), String>
    where
        Dim<D>: Spatial<D>,
    {
        let index = self.frame_count();
        let frame = Frame::gather(model, state, measures)
            .map_err(|e| format!("frame {index} not written: {e}"))?;
        let mark = self.record.end();
        let written = self
            .record
            .append(state)
            .and_then(|()| self.series.write_frame(&frame, state.time, measures.steps));
        if let Err(e) = written {
            let cut = self.record.cut(mark);
            let dir = self.series.dir().display();
            return Err(match cut {
                Ok(()) => format!("{dir}: frame {index} not written: {e}"),
                Err(c) => {
                    format!("{dir}: frame {index} not written: {e}; then {c} while undoing it")
                }
            });
        }
        Ok(())
    }

    /// Frames recorded so far (frame 0, the initial state, included).
    pub fn frame_count(&self) -> usize {
        self.series.frame_count()
    }

    /// Writes `energy.svg` from the frames recorded so far; the other
    /// outputs are complete after every frame.
    pub fn finish(&self) -> Result<(), String> {
        energy_plot::write(self.series.dir())
    }
}

/// The files of an earlier run in `dir` (relative names), frames included.
fn earlier_outputs(dir: &Path) -> std::io::Result<Vec<String>> {
    let mut found = Vec::new();
    for name in OUTPUTS {
        if dir.join(name).try_exists()? {
            found.push(name.to_string());
        }
    }
    let Ok(entries) = std::fs::read_dir(dir.join("frames")) else {
        return Ok(found);
    };
    let mut frames = Vec::new();
    for entry in entries {
        let name = entry?.file_name();
        let name = name.to_str().unwrap_or("");
        // Only files named like our frames, `NNNNN.vtu`.
        let is_frame = name.len() == 9
            && name.ends_with(".vtu")
            && name[..5].bytes().all(|b| b.is_ascii_digit());
        if is_frame {
            frames.push(format!("frames/{name}"));
        }
    }
    frames.sort();
    found.extend(frames);
    Ok(found)
}
