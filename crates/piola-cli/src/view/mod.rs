//! `piola view DIR | SCENE.json`: a page in the browser that draws a run
//! with WebGL (three.js), plays and scrubs its frames, colours deformables
//! by a cell field, plots `stats.csv`, and in live mode controls and drags
//! the simulation. See `docs/viewer.md`.

mod assets;
mod drawing;
mod http;
mod live;
mod recording;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use clap::Args;
use piola::dim::{Dim, Spatial};
use piola::scene::SceneFile;
use serde_json::Value;

use crate::run;

#[derive(Args)]
pub struct ViewArgs {
    /// An output directory of `piola run` (finished or running), or a
    /// scene file (.json) to simulate live.
    target: PathBuf,
    /// Port on 127.0.0.1 (0: a free one, printed).
    #[arg(long, default_value_t = 0)]
    port: u16,
    /// Live mode: start paused at frame 0 instead of running.
    #[arg(long)]
    paused: bool,
}

/// What the server shows: a recording or a live simulation. Frame
/// indices count from 0 (the initial state).
pub trait Source: Send + Sync {
    /// The scene description (`drawing.rs`).
    fn scene(&self) -> Value;
    /// Frames available, whether live mode is running, its last error.
    fn status(&self) -> Result<Value, String>;
    fn frame(&self, k: usize) -> Result<Vec<u8>, String>;
    /// `None`: no field of that name.
    fn field(&self, k: usize, name: &str) -> Result<Option<Vec<u8>>, String>;
    /// The smallest and largest value of field `name` over a sample of the
    /// frames (`drawing::range_sample`): the page's fixed colour range.
    fn range(&self, name: &str) -> Result<Option<[f64; 2]>, String>;
    /// The contact points and normals of frame k, `[x, y, z, nx, ny, nz]` each.
    fn contacts(&self, k: usize) -> Result<Value, String>;
    /// The `stats.csv` series: the run's file, or live, its frames' energies.
    fn stats(&self) -> Result<String, String>;
    /// The directory `/files/` serves, if any.
    fn files(&self) -> Option<&Path>;
    /// A live command (pause, resume, step, reset, drag, release).
    fn control(&self, command: &str, body: &[u8]) -> Result<Value, String>;
}

/// A mutex's data even if a thread panicked holding it (a failed live
/// step, say): the viewer's shared data is only read or replaced whole.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

pub fn run(args: &ViewArgs) -> Result<String, String> {
    let dir = args.target.is_dir().then_some(args.target.as_path());
    let scene = match dir {
        Some(dir) => run::manifest_scene(dir)?,
        None => args.target.clone(),
    };
    let file = SceneFile::load(&scene).map_err(|e| e.to_string())?;
    let source = match file.dimension() {
        2 => source::<2>(&file, dir, !args.paused)?,
        3 => source::<3>(&file, dir, !args.paused)?,
        d => return Err(format!("{}: dimension {d} must be 2 or 3", scene.display())),
    };
    http::serve(source, args.port, &mut std::io::stdout())?;
    Ok(String::new())
}

/// The recording in `dir`, or without one the scene simulated live.
fn source<const D: usize>(
    file: &SceneFile,
    dir: Option<&Path>,
    running: bool,
) -> Result<Arc<dyn Source>, String>
where
    Dim<D>: Spatial<D>,
{
    let built = file.build::<D>().map_err(|e| e.to_string())?;
    Ok(match dir {
        Some(dir) => Arc::new(recording::Recording::new(dir, built)?),
        None => Arc::new(live::Live::start(built, running)?),
    })
}
