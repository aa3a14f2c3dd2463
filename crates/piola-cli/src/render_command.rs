//! `piola render DIR`: pictures of a finished (or stopped) run, from its
//! frame record and the scene named in its manifest.

use std::path::Path;

use piola::recorder::write_pictures;
use piola::scene::SceneFile;

use crate::run;

pub fn run(dir: &Path) -> Result<String, String> {
    let scene = run::manifest_scene(dir)?;
    let file = SceneFile::load(&scene).map_err(|e| e.to_string())?;
    let rate = file.scene.settings.frame_rate;
    match file.dimension() {
        2 => {
            let built = file.build::<2>().map_err(|e| e.to_string())?;
            write_pictures(dir, &built.model, &built.render, rate)
        }
        3 => {
            let built = file.build::<3>().map_err(|e| e.to_string())?;
            write_pictures(dir, &built.model, &built.render, rate)
        }
        d => Err(format!("{}: dimension {d} must be 2 or 3", scene.display())),
    }
}
