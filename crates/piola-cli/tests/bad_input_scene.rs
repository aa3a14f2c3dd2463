//! Malformed scene files: `piola info` and `piola run` must refuse each with
//! exit code 2 and exactly one stderr line, `error: FILE: JSON-PATH: ...`
//! with the line of the value, never a panic.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{piola_ok, piola_refused};

/// Every file of the corpus and the JSON path its error must name.
const CASES: &[(&str, &str)] = &[
    ("activation-out-of-range.json", "bodies[0].activation[1]"),
    ("activation-without-muscle.json", "bodies[0].activation"),
    ("attachment-of-pinned-nodes.json", "attachments[0]"),
    (
        "attachment-unknown-rigid-body.json",
        "attachments[0].rigid_body",
    ),
    ("bad-integrator.json", "settings.integrator"),
    ("box-beyond-memory.json", "bodies[0].mesh.box.cells"),
    ("box-cells-overflow.json", "bodies[0].mesh.box.cells"),
    ("box-in-2d.json", "bodies[0].mesh.box"),
    ("cfl-above-one.json", "settings.integrator.explicit.cfl"),
    ("duplicate-body-name.json", "bodies[1].name"),
    ("dynamic-plane.json", "rigid_bodies[0].shape"),
    ("empty-bodies.json", "bodies"),
    ("explicit-dt-too-large.json", "settings.dt"),
    ("frames-beyond-limit.json", "settings.duration"),
    ("gravity-wrong-length.json", "settings.gravity"),
    ("huge-exponent.json", "settings.duration"),
    ("implicit-without-dt.json", "settings.dt"),
    ("invalid-json.json", "bodies"),
    ("inverted-inline-element.json", "bodies[0].mesh"),
    ("inverted-transform.json", "bodies[0].transform.scale"),
    (
        "joint-iterations-huge.json",
        "settings.solver.joint_velocity_iterations",
    ),
    ("joint-missing-body.json", "joints[0].body_b"),
    ("missing-mesh-file.json", "bodies[0].mesh.file"),
    ("missing-surface-file.json", "bodies[0].mesh.surface.file"),
    ("negative-density.json", "materials.rubber.density"),
    ("negative-duration.json", "settings.duration"),
    (
        "newton-iterations-huge.json",
        "settings.integrator.implicit.max_iterations",
    ),
    (
        "non-unit-quaternion.json",
        "rigid_bodies[0].orientation.quaternion",
    ),
    ("poisson-half.json", "bodies[0].material.model"),
    (
        "polygon-clockwise.json",
        "rigid_bodies[1].shape.polygon.vertices",
    ),
    (
        "polygon-self-intersecting.json",
        "rigid_bodies[1].shape.polygon.vertices",
    ),
    (
        "polygon-too-few-vertices.json",
        "rigid_bodies[1].shape.polygon.vertices",
    ),
    (
        "region-selects-nothing.json",
        "bodies[0].constraints[0].region",
    ),
    (
        "restitution-above-one.json",
        "contact_materials.flubber.restitution",
    ),
    ("rigid-box-too-elongated.json", "rigid_bodies[0].shape"),
    ("rigid-negative-density.json", "rigid_bodies[0].density"),
    ("rigid-unknown-shape.json", "rigid_bodies[0].shape"),
    ("rigid-without-dt.json", "settings.dt"),
    (
        "rotation-too-many-turns.json",
        "bodies[0].constraints[0].motion.rotation.degrees",
    ),
    ("sphere-in-2d.json", "bodies[0].mesh.sphere"),
    ("steps-beyond-limit.json", "settings.dt"),
    ("surface-as-volume-file.json", "bodies[0].mesh.file"),
    ("unknown-contact-material.json", "bodies[0].contact"),
    ("unknown-key-body.json", "bodies[0].colour"),
    (
        "unknown-key-integrator.json",
        "settings.integrator.implicit.max_iter",
    ),
    ("unknown-material-name.json", "bodies[0].material"),
    ("unsupported-mesh-format.json", "bodies[0].mesh.file"),
    ("wrong-dimension.json", "settings.dimension"),
    ("wrong-type.json", "settings.duration"),
    ("zero-resolution.json", "bodies[0].mesh.box.cells[0]"),
    ("zero-spacing.json", "bodies[0].mesh.sphere.spacing"),
];

/// Valid scenes whose run would exceed the steps or frames limit: `run`
/// refuses them, `info` reports them.
const WORK_BEYOND_LIMITS: &[&str] = &["frames-beyond-limit.json", "steps-beyond-limit.json"];

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_input/scene")
}

#[test]
fn every_corpus_file_is_listed() {
    let mut files: Vec<String> = std::fs::read_dir(corpus())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let listed: Vec<String> = CASES.iter().map(|(f, _)| f.to_string()).collect();
    assert_eq!(files, listed);
    assert!(files.len() >= 30);
}

#[test]
fn each_bad_scene_is_one_located_error_with_exit_code_2() {
    let out = std::env::temp_dir().join(format!("piola-bad-scene-{}", std::process::id()));
    for (file, json_path) in CASES {
        let scene = corpus().join(file);
        let out_arg = out.to_string_lossy().into_owned();
        let scene_arg = scene.to_string_lossy().into_owned();
        let mut commands = vec![vec!["run", scene_arg.as_str(), "--out", out_arg.as_str()]];
        if WORK_BEYOND_LIMITS.contains(file) {
            // `info` describes the work and names the limit it exceeds.
            let output = Command::new(env!("CARGO_BIN_EXE_piola"))
                .args(["info", &scene_arg])
                .output()
                .unwrap();
            let stdout = String::from_utf8_lossy(&output.stdout);
            assert!(output.status.success(), "info {file}");
            assert!(
                stdout.contains(&format!("over the limits ({json_path}): ")),
                "{stdout}"
            );
        } else {
            commands.push(vec!["info", scene_arg.as_str()]);
        }
        for args in commands {
            let output = Command::new(env!("CARGO_BIN_EXE_piola"))
                .args(&args)
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
            let lines: Vec<&str> = stderr.lines().collect();
            assert_eq!(lines.len(), 1, "{args:?}: {stderr}");
            let expected = format!("error: {}: {json_path}: ", scene.display());
            assert!(
                lines[0].starts_with(&expected),
                "{args:?}: expected {expected:?}, got {:?}",
                lines[0]
            );
            // Syntax errors say "at line L column C", validation errors "(line L)".
            assert!(
                lines[0].contains("line "),
                "{args:?}: no line in {:?}",
                lines[0]
            );
            assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn no_limits_runs_a_scene_whose_work_exceeds_them() {
    let dir = std::env::temp_dir().join(format!("piola-no-limits-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // 1e6 frames of an explicit body: ten times the frame limit.
    let scene = dir.join("many-frames.json");
    let text = std::fs::read_to_string(corpus().join("frames-beyond-limit.json"))
        .unwrap()
        .replace(
            r#""frame_rate": 1e11, "dt": 0.01, "integrator": { "implicit": {} }"#,
            r#""frame_rate": 1e6, "integrator": { "explicit": {} }"#,
        );
    assert!(text.contains("1e6"), "{text}");
    std::fs::write(&scene, text).unwrap();
    let (scene_arg, out) = (scene.to_string_lossy().into_owned(), dir.join("run"));
    let out_arg = out.to_string_lossy().into_owned();
    let refused = piola_refused(&["run", &scene_arg, "--out", &out_arg, "--frames", "2"]);
    assert!(refused.contains("more than the limit of 1e5"), "{refused}");
    piola_ok(&[
        "run",
        &scene_arg,
        "--out",
        &out_arg,
        "--no-limits",
        "--frames",
        "2",
    ]);
    let rows = std::fs::read_to_string(out.join("stats.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 4, "header and frames 0, 1, 2");
    let _ = std::fs::remove_dir_all(&dir);
}
