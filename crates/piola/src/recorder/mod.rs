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
mod preview;

use std::path::Path;

use crate::dim::{Dim, Spatial};
use crate::io::series::FrameSeries;
use crate::world::{Model, State};
use frame_record::FrameRecord;

pub use frame_record::FILE_NAME as FRAME_RECORD;
pub use preview::write as write_pictures;

/// The manifest `piola run` writes next to its outputs: the scene file
/// that `piola render DIR` rebuilds the Model from.
pub const MANIFEST: &str = "run.json";
const PREVIEW_PNG: &str = "preview.png";
const PREVIEW_GIF: &str = "preview.gif";

/// Records the frames of one run into its directory.
pub struct Recorder {
    series: FrameSeries,
    record: FrameRecord,
}

impl Recorder {
    /// A fresh recording in `dir` (created if missing), with no frame yet.
    /// First removes what an earlier run there left that this one might not
    /// overwrite (frames past its own count, pictures) or that would
    /// mislead (its checkpoint, its manifest).
    pub fn create<const D: usize>(dir: &Path, model: &Model<D>) -> Result<Self, String>
    where
        Dim<D>: Spatial<D>,
    {
        let fail = |e: std::io::Error| format!("{}: {e}", dir.display());
        clear_stale_outputs(dir).map_err(fail)?;
        let series = FrameSeries::create(dir).map_err(fail)?;
        let record = FrameRecord::create(dir, model).map_err(fail)?;
        Ok(Self { series, record })
    }

    /// The recording of a stopped run in `dir`, continued after its first
    /// `frames` frames (later frames are dropped).
    pub fn resume<const D: usize>(
        dir: &Path,
        model: &Model<D>,
        frames: usize,
    ) -> Result<Self, String>
    where
        Dim<D>: Spatial<D>,
    {
        let fail = |e: std::io::Error| format!("{}: {e}", dir.display());
        let series = FrameSeries::resume(dir, frames).map_err(fail)?;
        let record = FrameRecord::resume(dir, model, frames).map_err(fail)?;
        Ok(Self { series, record })
    }

    /// Appends the frame of `state`: `steps` is the number of time steps
    /// taken since the run began, `max_penetration` the deepest contact
    /// penetration found during the frame's steps.
    pub fn record<const D: usize>(
        &mut self,
        model: &Model<D>,
        state: &State<D>,
        steps: usize,
        max_penetration: f64,
    ) -> Result<(), String>
    where
        Dim<D>: Spatial<D>,
    {
        let written = self
            .series
            .write_frame(model, state, steps, max_penetration)
            .and_then(|()| self.record.append(state));
        written.map_err(|e| format!("{}: {e}", self.series.dir().display()))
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

/// See [`Recorder::create`].
fn clear_stale_outputs(dir: &Path) -> std::io::Result<()> {
    for name in [checkpoint::FILE_NAME, MANIFEST, PREVIEW_PNG, PREVIEW_GIF] {
        match std::fs::remove_file(dir.join(name)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    let Ok(entries) = std::fs::read_dir(dir.join("frames")) else {
        return Ok(());
    };
    for entry in entries {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        // Only files named like our frames, `NNNNN.vtu`.
        let is_frame = name.len() == 9
            && name.ends_with(".vtu")
            && name[..5].bytes().all(|b| b.is_ascii_digit());
        if is_frame {
            std::fs::remove_file(path)?;
        }
    }
    Ok(())
}
