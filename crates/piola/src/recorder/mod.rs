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

use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::dim::{Dim, Spatial};
use crate::io::frame::Frame;
use crate::io::series::{FrameMeasures, FrameSeries, STATICS};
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

/// Records the frames of one run into its directory. A frame is gathered
/// (and checked finite) on the caller's thread, then written by the
/// recorder's writer thread while the caller steps on: at most one frame is
/// in flight, and a checkpoint, [`Recorder::flush`] or
/// [`Recorder::finish`] waits for it.
pub struct Recorder {
    dir: PathBuf,
    writer: Option<Writer>,
    /// Frames handed to the writer and not failed (frame 0 included).
    frames: usize,
    /// Whether a frame is in flight.
    pending: bool,
    timing: OutputTiming,
    _lock: OutputLock,
}

/// Where a run's time went on its frames.
#[derive(Debug, Clone, Copy, Default)]
pub struct OutputTiming {
    /// Time the caller's thread spent in the recorder: gathering frames
    /// and waiting for the writer.
    pub caller: Duration,
    /// The part of `caller` spent waiting for the writer.
    pub waiting: Duration,
    /// Time the writer thread spent writing frames (beside the stepping).
    pub writing: Duration,
    /// Frames written.
    pub frames: usize,
}

/// One frame for the writer thread: its outputs and its frame record bytes.
struct Job {
    index: usize,
    frame: Frame,
    record: Vec<u8>,
    time: f64,
    steps: usize,
}

/// The writer thread and its channels.
struct Writer {
    jobs: Sender<Job>,
    done: Receiver<Result<Duration, String>>,
    thread: JoinHandle<()>,
}

impl Writer {
    fn spawn(mut series: FrameSeries, mut record: FrameRecord) -> Result<Self, String> {
        let (jobs, inbox) = channel::<Job>();
        let (outbox, done) = channel();
        let thread = std::thread::Builder::new()
            .name("piola-writer".into())
            .spawn(move || {
                for job in inbox {
                    let start = Instant::now();
                    let written = write_job(&mut series, &mut record, &job);
                    if outbox.send(written.map(|()| start.elapsed())).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| format!("cannot start the frame writer: {e}"))?;
        Ok(Self { jobs, done, thread })
    }
}

/// Writes `job` whole: its entry of `frames.bin`, its `.vtu` and its rows;
/// on failure nothing of it stays.
fn write_job(series: &mut FrameSeries, record: &mut FrameRecord, job: &Job) -> Result<(), String> {
    let mark = record.end();
    let written = record
        .append_bytes(&job.record)
        .and_then(|()| series.write_frame(&job.frame, job.time, job.steps));
    let Err(e) = written else {
        return Ok(());
    };
    let (dir, index) = (series.dir().display(), job.index);
    Err(match record.cut(mark) {
        Ok(()) => format!("{dir}: frame {index} not written: {e}"),
        Err(c) => format!("{dir}: frame {index} not written: {e}; then {c} while undoing it"),
    })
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
        let series = FrameSeries::create(dir, model).map_err(fail)?;
        series.write_statics(model)?;
        let record = FrameRecord::create(dir, model).map_err(fail)?;
        Self::start(dir, series, record, 0, lock)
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
        let series = FrameSeries::resume(dir, model, frames).map_err(|e| e.to_string())?;
        let record = FrameRecord::resume(dir, model, frames).map_err(|e| e.to_string())?;
        Self::start(dir, series, record, frames, lock)
    }

    fn start(
        dir: &Path,
        series: FrameSeries,
        record: FrameRecord,
        frames: usize,
        lock: OutputLock,
    ) -> Result<Self, String> {
        Ok(Self {
            dir: dir.to_path_buf(),
            writer: Some(Writer::spawn(series, record)?),
            frames,
            pending: false,
            timing: OutputTiming::default(),
            _lock: lock,
        })
    }

    /// Appends the frame of `state` with what the stepping measured
    /// (`measures`: see [`crate::scene::Run::measures`]). Every output of the
    /// frame is checked finite first, then the frame is handed to the
    /// writer; an error of writing the previous frame is returned here (or
    /// by the next [`Recorder::flush`]). A frame that fails (a non-finite
    /// output, a full disk) leaves the outputs as they were after the
    /// frame before it.
    pub fn record<const D: usize>(
        &mut self,
        model: &Model<D>,
        state: &State<D>,
        measures: &FrameMeasures<'_>,
    ) -> Result<(), String>
    where
        Dim<D>: Spatial<D>,
    {
        self.flush()?;
        let start = Instant::now();
        let index = self.frames;
        let gathered = Frame::gather(model, state, measures)
            .map_err(|e| format!("frame {index} not written: {e}"))
            .map(|frame| Job {
                index,
                frame,
                record: FrameRecord::frame_bytes(state),
                time: state.time,
                steps: measures.steps,
            });
        self.timing.caller += start.elapsed();
        self.send(gathered?)
    }

    fn send(&mut self, job: Job) -> Result<(), String> {
        let stopped = || "the frame writer stopped".to_string();
        let writer = self.writer.as_ref().ok_or_else(stopped)?;
        writer.jobs.send(job).map_err(|_| stopped())?;
        self.pending = true;
        self.frames += 1;
        Ok(())
    }

    /// Waits for the frame in flight, if any, and returns how its writing
    /// went: after `Ok`, every frame recorded is on disk.
    pub fn flush(&mut self) -> Result<(), String> {
        if !std::mem::take(&mut self.pending) {
            return Ok(());
        }
        let start = Instant::now();
        let done = self
            .writer
            .as_ref()
            .map(|w| w.done.recv().map_err(|_| ()))
            .unwrap_or(Err(()));
        let waited = start.elapsed();
        self.timing.caller += waited;
        self.timing.waiting += waited;
        match done {
            Ok(Ok(spent)) => {
                self.timing.writing += spent;
                self.timing.frames += 1;
                Ok(())
            }
            Ok(Err(e)) => {
                self.frames -= 1;
                Err(e)
            }
            Err(()) => {
                self.frames -= 1;
                Err(format!("{}: the frame writer stopped", self.dir.display()))
            }
        }
    }

    /// Frames recorded so far (frame 0, the initial state, included),
    /// the one in flight counted.
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// Where the time on frames went so far.
    pub fn timing(&self) -> OutputTiming {
        self.timing
    }

    /// Waits for the frame in flight, then writes `energy.svg` from the
    /// frames written (also after a frame failed); the other outputs are
    /// complete after every frame.
    pub fn finish(&mut self) -> Result<(), String> {
        let flushed = self.flush();
        let plotted = energy_plot::write(&self.dir);
        flushed.and(plotted)
    }
}

impl Drop for Recorder {
    /// Lets the writer finish the frame in flight before the lock goes.
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            drop(writer.jobs);
            let _ = writer.thread.join();
        }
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
