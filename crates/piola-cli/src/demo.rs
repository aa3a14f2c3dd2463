//! `piola demo`: the built-in showcase scene, `scenes/demo.json` and the
//! bowl mesh it uses, embedded in the binary so the demo needs no file.
//!
//! A soft ball, tetrahedralised from a sphere surface by the BCC mesher and
//! made of muscle, falls onto a stack of rigid boxes standing in a static
//! non-convex bowl (a triangle mesh colliding through its signed distance
//! grid), knocks the stack over, and then contracts and relaxes along its
//! fibres. The demo writes the scene into `OUT/scene/`, where it can be
//! edited and run again with `piola run`, and runs it exactly as
//! `piola run OUT/scene/demo.json --out OUT --render` does.

use std::path::Path;

use crate::run::{self, RunArgs, RunOutcome};

/// The scene and the files it names, relative to the scene's directory.
const SCENE: (&str, &str) = ("demo.json", include_str!("../../../scenes/demo.json"));
const MESHES: [(&str, &str); 1] = [(
    "meshes/bowl.obj",
    include_str!("../../../scenes/meshes/bowl.obj"),
)];

pub fn run(out: &Path) -> Result<RunOutcome, String> {
    let scene_dir = out.join("scene");
    for (name, text) in std::iter::once(SCENE).chain(MESHES) {
        let path = scene_dir.join(name);
        let parent = path.parent().unwrap_or(&scene_dir);
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let scene = scene_dir.join(SCENE.0);
    let mut outcome = run::run(&RunArgs {
        scene: scene.clone(),
        out: Some(out.to_path_buf()),
        duration: None,
        frames: None,
        render: true,
        checkpoint_every: None,
        resume: None,
    })?;
    outcome.text = format!(
        "piola demo: a soft muscle ball falls onto rigid boxes in a static bowl\n{}\nscene: {} (edit it and run it again with: piola run {} --out DIR --render)",
        outcome.text,
        scene.display(),
        scene.display()
    );
    Ok(outcome)
}
