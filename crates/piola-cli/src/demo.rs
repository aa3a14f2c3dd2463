//! `piola demo`: the built-in showcase scene, `scenes/demo.json` and the
//! bowl mesh it uses, embedded in the binary so the demo needs no file.
//!
//! A soft ball, tetrahedralised from a sphere surface by the BCC mesher and
//! made of muscle, falls onto a stack of rigid boxes standing in a static
//! non-convex bowl (a triangle mesh colliding through its signed distance
//! grid), knocks the stack over, and then contracts and relaxes along its
//! fibres. The demo writes the scene into `OUT/scene/`, where it can be
//! edited and run again with `piola run`, and runs it exactly as
//! `piola run OUT/scene/demo.json --out OUT --render` does. It replaces the
//! outputs of an earlier demo in OUT, never another run's unless told to.

use std::path::Path;

use crate::run::{self, RunArgs, RunOutcome};

/// The scene and the files it names, relative to the scene's directory.
const SCENE: (&str, &str) = ("demo.json", include_str!("../../../scenes/demo.json"));
const MESHES: [(&str, &str); 1] = [(
    "meshes/bowl.obj",
    include_str!("../../../scenes/meshes/bowl.obj"),
)];

pub fn run(out: &Path, overwrite: bool) -> Result<RunOutcome, String> {
    let scene_dir = out.join("scene");
    let scene = scene_dir.join(SCENE.0);
    let earlier_demo = holds_a_demo(out, &scene);
    for (name, text) in std::iter::once(SCENE).chain(MESHES) {
        let path = scene_dir.join(name);
        let parent = path.parent().unwrap_or(&scene_dir);
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let mut outcome = run::run(&RunArgs {
        scene: scene.clone(),
        out: Some(out.to_path_buf()),
        duration: None,
        frames: None,
        render: true,
        checkpoint_every: None,
        resume: None,
        no_limits: false,
        overwrite: overwrite || earlier_demo,
    })?;
    outcome.text = format!(
        "piola demo: a soft muscle ball falls onto rigid boxes in a static bowl\n{}\nscene: {} (edit it and run it again with: piola run {} --out DIR --render)",
        outcome.text,
        scene.display(),
        scene.display()
    );
    Ok(outcome)
}

/// Whether `out` holds the outputs of a demo run of `scene`.
fn holds_a_demo(out: &Path, scene: &Path) -> bool {
    match (run::manifest_scene(out), std::fs::canonicalize(scene)) {
        (Ok(earlier), Ok(this)) => earlier == this,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_earlier_demo_of_the_same_directory_counts_as_a_demo() {
        let out = std::env::temp_dir().join(format!("piola-demo-manifest-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let scene = out.join("scene").join(SCENE.0);
        std::fs::create_dir_all(scene.parent().unwrap()).unwrap();
        std::fs::write(&scene, SCENE.1).unwrap();
        assert!(!holds_a_demo(&out, &scene), "no manifest: no earlier run");
        let manifest = |path: &Path| {
            let text = serde_json::json!({ "scene": path, "dimension": 3 }).to_string();
            std::fs::write(out.join(piola::recorder::MANIFEST), text).unwrap();
        };
        manifest(&std::fs::canonicalize(&scene).unwrap());
        assert!(holds_a_demo(&out, &scene));
        manifest(&out.join("another.json"));
        assert!(!holds_a_demo(&out, &scene), "another scene's run");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
