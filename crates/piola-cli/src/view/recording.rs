//! `piola view DIR`: the frames of a finished or running output directory,
//! read from its `frames.bin` on each request (so a running one's new
//! frames appear), with the Model rebuilt from the scene `run.json` names.
//! Contacts are not recorded: a frame's are found again by the scene's
//! contact detection at its positions (velocities are not recorded either,
//! so the speculative margin of moving bodies is missing).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use piola::dim::{Dim, Spatial};
use piola::recorder::FrameReader;
use piola::scene::{BuiltScene, Run};
use piola::world::{Model, State};
use serde_json::{json, Value};

use super::drawing::{contact_rows, range_sample, Drawing};
use super::{lock, Source};

pub struct Recording<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    dir: PathBuf,
    model: Model<D>,
    /// The scene's world stepper, for its contact detection.
    run: Mutex<Run<D>>,
    reader: Mutex<FrameReader>,
    /// The frame read last (a frame's positions and field come in two requests).
    last: Mutex<Option<(usize, Arc<State<D>>)>>,
    initial: State<D>,
    drawing: Drawing<D>,
    frame_rate: f64,
}

impl<const D: usize> Recording<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(dir: &Path, scene: BuiltScene<D>) -> Result<Self, String> {
        let drawing = Drawing::new(&scene.model)?;
        let model = scene.model.clone();
        let initial = scene.state.clone();
        let frame_rate = scene.schedule.frame_rate;
        let recording = Self {
            dir: dir.to_path_buf(),
            model,
            reader: Mutex::new(FrameReader::open(dir, &scene.model)?),
            last: Mutex::new(None),
            run: Mutex::new(Run::new(scene).map_err(|e| e.to_string())?),
            initial,
            drawing,
            frame_rate,
        };
        // The record must belong to this scene before the page asks for it.
        recording.frame_count()?;
        Ok(recording)
    }

    fn frame_count(&self) -> Result<usize, String> {
        lock(&self.reader).frame_count()
    }

    fn state(&self, k: usize) -> Result<Arc<State<D>>, String> {
        if let Some((j, state)) = &*lock(&self.last) {
            if *j == k {
                return Ok(state.clone());
            }
        }
        let state = Arc::new(lock(&self.reader).read(&self.model, k)?);
        *lock(&self.last) = Some((k, state.clone()));
        Ok(state)
    }
}

impl<const D: usize> Source for Recording<D>
where
    Dim<D>: Spatial<D>,
{
    fn scene(&self) -> Value {
        self.drawing
            .scene(&self.model, &self.initial, self.frame_rate, false)
    }

    fn status(&self) -> Result<Value, String> {
        Ok(json!({ "frames": self.frame_count()?, "running": false }))
    }

    fn frame(&self, k: usize) -> Result<Vec<u8>, String> {
        Ok(self.drawing.frame(&*self.state(k)?))
    }

    fn field(&self, k: usize, name: &str) -> Result<Option<Vec<u8>>, String> {
        Ok(self.drawing.field(&self.model, &*self.state(k)?, name))
    }

    fn range(&self, name: &str) -> Result<Option<[f64; 2]>, String> {
        let states = {
            let mut reader = lock(&self.reader);
            let frames = reader.frame_count()?;
            range_sample(frames)
                .into_iter()
                .map(|k| reader.read(&self.model, k))
                .collect::<Result<Vec<_>, _>>()?
        };
        Ok(self.drawing.range(&self.model, &states, name))
    }

    fn contacts(&self, k: usize) -> Result<Value, String> {
        let state = self.state(k)?;
        let mut run = lock(&self.run);
        let impulse = run.detect_contacts(&state);
        Ok(json!(contact_rows(
            &self.model,
            &state,
            impulse.into_iter()
        )))
    }

    fn stats(&self) -> Result<String, String> {
        let path = self.dir.join("stats.csv");
        std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))
    }

    fn files(&self) -> Option<&Path> {
        Some(&self.dir)
    }

    fn control(&self, command: &str, _body: &[u8]) -> Result<Value, String> {
        Err(format!(
            "'{command}': a recorded run cannot be controlled (view a scene file for live mode)"
        ))
    }
}
