//! Checkpoints: a run stopped and resumed writes exactly the outputs of an
//! uninterrupted run (bit for bit), and Ctrl-C leaves complete outputs.

use crate::common;

use std::path::Path;
use std::process::{Child, Command, Stdio};

use common::{fresh_dir, piola_ok, piola_refused, scene, stats};

/// Every output file that a run writes deterministically.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = results(dir);
    files.push((
        "checkpoint.bin".to_string(),
        std::fs::read(dir.join("checkpoint.bin")).unwrap(),
    ));
    files
}

/// Every output file that a run writes deterministically, checkpoints aside.
fn results(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![];
    for name in ["stats.csv", "rigid.csv", "scene.pvd", "frames.bin"] {
        files.push((name.to_string(), std::fs::read(dir.join(name)).unwrap()));
    }
    let mut frames: Vec<_> = std::fs::read_dir(dir.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    frames.sort();
    for f in frames {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        files.push((name, std::fs::read(f).unwrap()));
    }
    files
}

#[test]
fn resumed_runs_are_bitwise_identical_to_uninterrupted_ones() {
    // One explicit and one implicit deformable scene, and a stack of rigid
    // boxes (and a mesh body) in contact from the first step on.
    for name in [
        "inverted-recovery-2d.json",
        "cantilever-2d.json",
        "box-stack.json",
    ] {
        let scene = scene(name).to_string_lossy().into_owned();
        let whole = fresh_dir(&format!("whole-{name}"));
        let split = fresh_dir(&format!("split-{name}"));
        let (w, s) = (
            whole.to_string_lossy().into_owned(),
            split.to_string_lossy().into_owned(),
        );
        let every = ["--checkpoint-every", "2"];
        piola_ok(&[&["run", &scene, "--out", &w, "--frames", "4"], &every[..]].concat());
        piola_ok(&[&["run", &scene, "--out", &s, "--frames", "2"], &every[..]].concat());
        // Continue the 2-frame run from its checkpoint to frame 4.
        piola_ok(
            &[
                &["run", &scene, "--resume", &s, "--frames", "4"],
                &every[..],
            ]
            .concat(),
        );
        same_files(name, "after resuming", &outputs(&whole), &outputs(&split));
        // A fresh, shorter run replacing the outputs in the same directory
        // leaves no stale frames or checkpoint of the longer one.
        piola_ok(&["run", &scene, "--out", &w, "--frames", "1", "--overwrite"]);
        assert_eq!(std::fs::read_dir(whole.join("frames")).unwrap().count(), 2);
        assert!(!whole.join("checkpoint.bin").exists());
        let _ = std::fs::remove_dir_all(&whole);
        let _ = std::fs::remove_dir_all(&split);
    }
}

/// Asserts that two runs wrote the same files, bit for bit.
fn same_files(name: &str, what: &str, a: &[(String, Vec<u8>)], b: &[(String, Vec<u8>)]) {
    assert_eq!(a.len(), b.len(), "{name}: {what}");
    for ((fa, da), (fb, db)) in a.iter().zip(b) {
        assert_eq!(fa, fb);
        assert!(da == db, "{name}: {fa} differs {what}");
    }
}

#[test]
fn every_example_scene_checkpoints_without_changing_its_result() {
    // Saving a checkpoint after every frame changes no output of any
    // scene of `scenes/`, and a run stopped after its first frame and
    // resumed writes the outputs of the uninterrupted one. Three frames:
    // the rigid stacks and piles rest on each other from the first step,
    // so their contact warm starts and narrow-phase memory are in use.
    let mut names: Vec<String> = std::fs::read_dir(scene(""))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    names.sort();
    assert!(names.len() >= 20, "{names:?}");
    for name in &names {
        let path = scene(name).to_string_lossy().into_owned();
        let dirs = ["plain", "saving", "split"].map(|t| fresh_dir(&format!("every-{t}-{name}")));
        let [plain, saving, split] = dirs.each_ref().map(|d| d.to_string_lossy().into_owned());
        let every = ["--checkpoint-every", "1"];
        piola_ok(&["run", &path, "--out", &plain, "--frames", "3"]);
        piola_ok(
            &[
                &["run", &path, "--out", &saving, "--frames", "3"],
                &every[..],
            ]
            .concat(),
        );
        piola_ok(
            &[
                &["run", &path, "--out", &split, "--frames", "1"],
                &every[..],
            ]
            .concat(),
        );
        piola_ok(
            &[
                &["run", &path, "--resume", &split, "--frames", "3"],
                &every[..],
            ]
            .concat(),
        );
        same_files(
            name,
            "when checkpoints are saved",
            &results(&dirs[0]),
            &results(&dirs[1]),
        );
        same_files(
            name,
            "after resuming",
            &outputs(&dirs[1]),
            &outputs(&dirs[2]),
        );
        for d in &dirs {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}

/// Starts a run of a scene into `out` that is long enough not to finish
/// before a signal arrives, and waits (bounded) until it wrote 3 frames.
/// `--no-limits`: its 30,000 frames would ask for 700 MB of free disk, and
/// the signal stops it after a few.
fn start_long_run(out: &Path) -> Child {
    let mut child = Command::new(env!("CARGO_BIN_EXE_piola"))
        .args(["run", &scene("inverted-recovery-2d.json").to_string_lossy()])
        .args(["--out", &out.to_string_lossy(), "--duration", "1000"])
        .arg("--no-limits")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut rows = 0;
    for _ in 0..100_000 {
        rows = std::fs::read_to_string(out.join("stats.csv"))
            .map(|t| t.lines().count().saturating_sub(1))
            .unwrap_or(0);
        if rows >= 3 || child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    if rows < 3 {
        let output = child.wait_with_output().unwrap();
        panic!(
            "the run wrote {rows} frames: {}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    child
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Waits for a run stopped by a signal and checks that it stopped cleanly:
/// exit 130, every output listing the same frames, the energy plot and a
/// checkpoint from which one more frame resumes.
fn assert_stopped_cleanly(child: Child, out: &Path) {
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("stopped by a signal (Ctrl-C or SIGTERM)"),
        "{stdout}"
    );
    let out_arg = out.to_string_lossy().into_owned();
    let hint = format!(
        "continue with: piola run {} --resume {out_arg} --duration 1000 --no-limits",
        scene("inverted-recovery-2d.json").display()
    );
    assert!(stdout.contains(&hint), "{stdout}");

    let (_, stat_rows) = stats(out);
    let frames = stat_rows.len();
    let pvd = std::fs::read_to_string(out.join("scene.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), frames);
    assert_eq!(
        std::fs::read_dir(out.join("frames")).unwrap().count(),
        frames,
        "frames on disk, no partial file"
    );
    assert!(pvd.trim_end().ends_with("</VTKFile>"));
    assert!(out.join("energy.svg").exists() && out.join("checkpoint.bin").exists());
    // The checkpoint continues from the last frame: one more frame resumes.
    let next = (frames).to_string();
    piola_ok(&[
        "run",
        &scene("inverted-recovery-2d.json").to_string_lossy(),
        "--resume",
        &out_arg,
        "--duration",
        "1000",
        "--frames",
        &next,
    ]);
    assert_eq!(stats(out).1.len(), frames + 1);
}

#[test]
fn ctrl_c_stops_after_a_frame_with_complete_outputs() {
    let out = fresh_dir("ctrl-c");
    let child = start_long_run(&out);
    signal(&child, "INT");
    assert_stopped_cleanly(child, &out);
    let _ = std::fs::remove_dir_all(&out);
}

/// `timeout` sends SIGTERM to the child and to its group: one signal
/// delivered twice, which must not take the "second signal, exit at once"
/// path. While the run lives, a second run into its directory is refused.
#[test]
fn sigterm_delivered_twice_stops_once_and_a_running_directory_is_locked() {
    let out = fresh_dir("sigterm");
    let out_arg = out.to_string_lossy().into_owned();
    let child = start_long_run(&out);
    let scene_arg = scene("inverted-recovery-2d.json")
        .to_string_lossy()
        .into_owned();
    let stderr = piola_refused(&[
        "run",
        &scene_arg,
        "--out",
        &out_arg,
        "--overwrite",
        "--frames",
        "1",
    ]);
    assert!(
        stderr.contains(&format!(
            "another run is writing here (process {})",
            child.id()
        )),
        "{stderr}"
    );
    signal(&child, "TERM");
    signal(&child, "TERM");
    assert_stopped_cleanly(child, &out);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_earlier_runs_outputs_are_replaced_only_with_overwrite() {
    let out = fresh_dir("overwrite");
    let out_arg = out.to_string_lossy().into_owned();
    let scene_arg = scene("rigid-2d.json").to_string_lossy().into_owned();
    piola_ok(&["run", &scene_arg, "--out", &out_arg, "--frames", "4"]);
    let before = results(&out);
    let stderr = piola_refused(&["run", &scene_arg, "--out", &out_arg, "--frames", "2"]);
    assert!(
        stderr.contains("holds the outputs of an earlier run (run.json, scene.pvd, stats.csv, rigid.csv, reactions.csv, probes.csv, frames.bin, energy.svg, static.vtu, frames/00000.vtu,"),
        "{stderr}"
    );
    assert!(results(&out) == before, "the refused run changed nothing");
    piola_ok(&[
        "run",
        &scene_arg,
        "--out",
        &out_arg,
        "--frames",
        "2",
        "--overwrite",
    ]);
    assert_eq!(stats(&out).1.len(), 3);
    assert_eq!(std::fs::read_dir(out.join("frames")).unwrap().count(), 3);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn resuming_from_a_directory_with_a_missing_output_names_the_file() {
    let out = fresh_dir("missing-output");
    let out_arg = out.to_string_lossy().into_owned();
    let scene_arg = scene("rigid-2d.json").to_string_lossy().into_owned();
    for name in ["checkpoint.bin", "stats.csv", "rigid.csv", "frames.bin"] {
        let _ = std::fs::remove_dir_all(&out);
        piola_ok(&[
            "run",
            &scene_arg,
            "--out",
            &out_arg,
            "--frames",
            "2",
            "--checkpoint-every",
            "1",
        ]);
        std::fs::remove_file(out.join(name)).unwrap();
        let stderr = piola_refused(&["run", &scene_arg, "--resume", &out_arg, "--frames", "3"]);
        let path = out.join(name);
        assert!(
            stderr.contains(&format!("{}: No such file or directory", path.display())),
            "{name}: {stderr}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// A run that fails inside a frame keeps the checkpoint of its last whole
/// frame: the failing step leaves the state a few steps into the next
/// frame, which a checkpoint labelled with the last frame would misplace.
#[test]
fn a_failed_frame_keeps_the_last_whole_frame_checkpoint() {
    // Frames of 0.1 s in steps of 0.01 s, no gravity: the bar rests until
    // its pinned end jumps 5 m between t = 0.15 and 0.16, which two Newton
    // iterations cannot follow, so frame 2 fails at its sixth step.
    let scene_text = r#"{
      "settings": { "dimension": 2, "duration": 0.5, "frame_rate": 10, "dt": 0.01,
                    "gravity": [0, 0],
                    "integrator": { "implicit": { "tolerance": 1e-6, "max_iterations": 2 } } },
      "materials": { "sheet": { "density": 100, "plane_mode": "plane_stress",
          "model": { "neo_hookean": { "youngs_modulus": 1e5, "poisson_ratio": 0.3 } } } },
      "bodies": [ { "name": "bar", "material": "sheet",
          "mesh": { "rectangle": { "size": [1.0, 0.1], "cells": [20, 2] } },
          "constraints": [ { "region": { "box": { "min": [0, 0], "max": [0, 0.1] } },
              "motion": { "keyframes": [[0, [0, 0]], [0.15, [0, 0]], [0.16, [0, 5]]] } } ] } ]
    }"#;
    let dir = fresh_dir("failed-frame");
    std::fs::create_dir_all(&dir).unwrap();
    let scene_path = dir.join("jump.json");
    std::fs::write(&scene_path, scene_text).unwrap();
    let scene_arg = scene_path.to_string_lossy().into_owned();
    let (failed, whole) = (dir.join("failed"), dir.join("whole"));
    let output = Command::new(env!("CARGO_BIN_EXE_piola"))
        .args(["run", &scene_arg, "--out", &failed.to_string_lossy()])
        .args(["--checkpoint-every", "1"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(stderr.contains("frame 2:"), "{stderr}");
    // The same run stopped after frame 1 writes the checkpoint to expect.
    piola_ok(&[
        "run",
        &scene_arg,
        "--out",
        &whole.to_string_lossy(),
        "--frames",
        "1",
        "--checkpoint-every",
        "1",
    ]);
    let read = |d: &Path| std::fs::read(d.join("checkpoint.bin")).unwrap();
    assert!(
        read(&failed) == read(&whole),
        "checkpoint of a failed frame"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_checkpoint_whose_frame_does_not_match_its_time_is_refused() {
    // box-stack saved after frame 2, then rewritten (valid, with a fresh
    // checksum) as if it were frame 1: resuming names the mismatch.
    let path = scene("box-stack.json");
    let dir = fresh_dir("mismatched-frame");
    let d = dir.to_string_lossy().into_owned();
    let p = path.to_string_lossy().into_owned();
    piola_ok(&[
        "run",
        &p,
        "--out",
        &d,
        "--frames",
        "2",
        "--checkpoint-every",
        "1",
    ]);
    let model = piola::scene::SceneFile::load(&path)
        .unwrap()
        .build::<3>()
        .unwrap()
        .model;
    let mut saved = piola::recorder::checkpoint::load::<3>(&dir, &model).unwrap();
    saved.frame = 1;
    piola::recorder::checkpoint::save(&dir, &saved, &model).unwrap();
    let stderr = piola_refused(&["run", &p, "--resume", &d, "--frames", "3"]);
    assert!(stderr.contains("frame 1 of this scene ends at"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
