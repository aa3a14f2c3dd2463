//! One world in D dimensions as Python drives it: the scene's [`Run`]
//! (Model, State, world stepper, frame schedule, step policy), as `piola
//! run` steps it, and the scene's render options for the pictures.

use piola::dim::{Dim, Spatial};
use piola::scene::{BuiltScene, RenderOptions, Run};

pub struct Engine<const D: usize>
where
    Dim<D>: Spatial<D>,
{
    pub run: Run<D>,
    pub render: RenderOptions,
}

impl<const D: usize> Engine<D>
where
    Dim<D>: Spatial<D>,
{
    pub fn new(scene: BuiltScene<D>) -> Result<Self, String> {
        let render = scene.render.clone();
        let run = Run::new(scene).map_err(|e| e.to_string())?;
        Ok(Self { run, render })
    }

    /// The step the scene asks for: implicit, its `dt`; explicit, the CFL
    /// step (never above `dt`) — the explicit integrator sub-steps a longer
    /// step itself.
    pub fn default_dt(&self) -> f64 {
        self.run.max_step()
    }

    pub fn step(&mut self, dt: f64) -> Result<(), String> {
        self.run.step(dt).map_err(|e| e.to_string())
    }

    pub fn max_penetration(&self) -> f64 {
        self.run.world().max_penetration()
    }
}
