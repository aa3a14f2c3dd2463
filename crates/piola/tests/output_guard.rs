//! The non-finite guard and the outputs it protects: every state component
//! is checked after a step, every reported quantity before it is written,
//! and a frame that fails leaves the outputs as they were after the
//! previous frame; a frame record that is padded or holds NaN is refused.

use std::path::{Path, PathBuf};

use piola::io::series::FrameMeasures;
use piola::io::vtk::VtuEncoding;
use piola::recorder::{self, Recorder};
use piola::scene::{Run, SceneFile};

/// A scene with a deformable body (nodes, activations) and rigid bodies.
fn run() -> Run<3> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/rigid-box-on-soft-block.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let scene = SceneFile::parse(&text, &path).unwrap();
    Run::new(scene.build::<3>().unwrap()).unwrap()
}

fn fresh_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("piola-output-guard-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn every_non_finite_state_component_is_named_with_its_body() {
    let run = run();
    let box_index = run
        .model
        .rigid_bodies
        .iter()
        .position(|b| b.model.is_dynamic())
        .unwrap();
    let box_name = run.model.rigid_bodies[box_index].name.clone();
    let soft_name = run.model.deformables[0].name.clone();
    type Spoil = fn(&mut piola::world::State<3>, usize);
    let cases: [(&str, Spoil, &str); 8] = [
        ("time", |s, _| s.time = f64::NAN, "the state"),
        (
            "position",
            |s, _| s.deformables[0].positions[3][1] = f64::INFINITY,
            "node 3",
        ),
        (
            "velocity",
            |s, _| s.deformables[0].velocities[5][0] = f64::NAN,
            "node 5",
        ),
        (
            "activation",
            |s, _| s.deformables[0].activations[2] = f64::NAN,
            "element 2",
        ),
        (
            "position",
            |s, r| s.rigid[r].position[2] = f64::NAN,
            "rigid body",
        ),
        (
            "orientation",
            |s, r| {
                let mut q = *s.rigid[r].orientation.quaternion();
                q.i = f64::NAN;
                s.rigid[r].orientation = nalgebra::Unit::new_unchecked(q);
            },
            "rigid body",
        ),
        (
            "velocity",
            |s, r| s.rigid[r].velocity[0] = f64::NEG_INFINITY,
            "rigid body",
        ),
        (
            "angular momentum",
            |s, r| s.rigid[r].angular_momentum[1] = f64::NAN,
            "rigid body",
        ),
    ];
    for (quantity, spoil, place) in cases {
        let mut state = run.state.clone();
        spoil(&mut state, box_index);
        let message = run.model.check_finite(&state).unwrap_err().to_string();
        assert!(
            message.starts_with(&format!("non-finite {quantity} of ")) && message.contains(place),
            "{quantity}: {message}"
        );
        let body = if place == "rigid body" {
            &box_name
        } else {
            &soft_name
        };
        assert!(
            quantity == "time" || message.contains(&format!("'{body}'")),
            "{quantity}: {message}"
        );
    }
    // Finite angular momentum whose angular velocity overflows.
    let mut state = run.state.clone();
    state.rigid[box_index].angular_momentum[0] = 1e308;
    let message = run.model.check_finite(&state).unwrap_err().to_string();
    assert!(
        message.starts_with("non-finite angular velocity of rigid body"),
        "{message}"
    );
}

fn lines(path: &Path) -> usize {
    std::fs::read_to_string(path).unwrap().lines().count()
}

#[test]
fn a_frame_whose_energy_overflows_is_not_written_and_the_earlier_frames_stay_complete() {
    let mut run = run();
    let dir = fresh_dir("overflow");
    let mut recorder = Recorder::create(&dir, &run.model, false).unwrap();
    recorder
        .record(
            &run.model,
            &run.state,
            &FrameMeasures {
                steps: 0,
                ..Default::default()
            },
        )
        .unwrap();
    recorder.flush().unwrap();
    let record_len = std::fs::metadata(dir.join(recorder::FRAME_RECORD))
        .unwrap()
        .len();
    let rigid_rows = lines(&dir.join("rigid.csv"));
    let pvd = std::fs::read_to_string(dir.join("scene.pvd")).unwrap();

    // Finite velocities whose kinetic energy, sum of m v^2 / 2, overflows.
    let good = run.state.clone();
    run.state.time = 0.01;
    for v in &mut run.state.deformables[0].velocities {
        v[0] = 1e160;
    }
    let message = recorder
        .record(
            &run.model,
            &run.state,
            &FrameMeasures {
                steps: 1,
                ..Default::default()
            },
        )
        .unwrap_err();
    assert_eq!(
        message,
        "frame 1 not written: non-finite kinetic energy of the whole scene (time 0.01)"
    );
    assert_eq!(recorder.frame_count(), 1);
    assert_eq!(lines(&dir.join("stats.csv")), 2, "header and frame 0");
    assert_eq!(lines(&dir.join("rigid.csv")), rigid_rows);
    assert_eq!(std::fs::read_to_string(dir.join("scene.pvd")).unwrap(), pvd);
    assert_eq!(
        std::fs::metadata(dir.join(recorder::FRAME_RECORD))
            .unwrap()
            .len(),
        record_len
    );
    assert!(!dir.join("frames/00001.vtu").exists());

    // The next good frame continues the series as frame 1.
    let mut next = good;
    next.time = 0.01;
    recorder
        .record(
            &run.model,
            &next,
            &FrameMeasures {
                steps: 1,
                ..Default::default()
            },
        )
        .unwrap();
    recorder.flush().unwrap();
    assert_eq!(recorder.frame_count(), 2);
    assert_eq!(lines(&dir.join("stats.csv")), 3);
    assert_eq!(
        std::fs::metadata(dir.join(recorder::FRAME_RECORD))
            .unwrap()
            .len(),
        2 * record_len - header_len(&run)
    );
    assert!(dir.join("frames/00001.vtu").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_frame_the_writer_cannot_write_is_reported_by_the_next_flush_and_leaves_no_trace() {
    let run = run();
    let dir = fresh_dir("unwritable");
    let mut recorder = Recorder::create(&dir, &run.model, false).unwrap();
    let measures = |steps| FrameMeasures {
        steps,
        ..Default::default()
    };
    recorder
        .record(&run.model, &run.state, &measures(0))
        .unwrap();
    recorder.flush().unwrap();
    let record_len = std::fs::metadata(dir.join(recorder::FRAME_RECORD))
        .unwrap()
        .len();
    let rigid_rows = lines(&dir.join("rigid.csv"));

    // Without its frames directory the writer cannot write frame 1: the
    // frame is accepted, and its failure comes with the flush.
    std::fs::remove_dir_all(dir.join("frames")).unwrap();
    let mut state = run.state.clone();
    state.time = 0.01;
    recorder.record(&run.model, &state, &measures(1)).unwrap();
    assert_eq!(recorder.frame_count(), 2, "frame 1 is in flight");
    let message = recorder.flush().unwrap_err();
    assert!(message.contains("frame 1 not written"), "{message}");
    assert_eq!(recorder.frame_count(), 1);
    assert_eq!(lines(&dir.join("stats.csv")), 2, "header and frame 0");
    assert_eq!(lines(&dir.join("rigid.csv")), rigid_rows);
    assert_eq!(
        std::fs::metadata(dir.join(recorder::FRAME_RECORD))
            .unwrap()
            .len(),
        record_len
    );

    // With the directory back, frame 1 is written as frame 1.
    std::fs::create_dir(dir.join("frames")).unwrap();
    recorder.record(&run.model, &state, &measures(1)).unwrap();
    recorder.finish().unwrap();
    assert_eq!(recorder.frame_count(), 2);
    assert_eq!(lines(&dir.join("stats.csv")), 3);
    assert!(dir.join("frames/00001.vtu").exists());
    drop(recorder);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bytes of the frame record's header: tag, D, body count, node and
/// element count per body, rigid body count (see `frame_record.rs`).
fn header_len(run: &Run<3>) -> u64 {
    8 * (4 + 2 * run.model.deformables.len() as u64)
}

#[test]
fn a_frame_record_with_padding_or_a_nan_time_is_refused_naming_the_frame() {
    let run = run();
    let dir = fresh_dir("record");
    let mut recorder = Recorder::create(&dir, &run.model, false).unwrap();
    let mut state = run.state.clone();
    for k in 0..3 {
        state.time = 0.1 * k as f64;
        recorder
            .record(
                &run.model,
                &state,
                &FrameMeasures {
                    steps: k,
                    ..Default::default()
                },
            )
            .unwrap();
    }
    recorder.flush().unwrap();
    let path = dir.join(recorder::FRAME_RECORD);
    let clean = std::fs::read(&path).unwrap();
    let frame_len = (clean.len() as u64 - header_len(&run)) / 3;
    let render = || {
        recorder::write_pictures(
            &dir,
            &run.model,
            &piola::scene::RenderOptions::default(),
            30.0,
        )
    };

    // Zero padding the size of two frames: frame 3 has time 0, before frame 2's.
    let mut padded = clean.clone();
    padded.resize(clean.len() + 2 * frame_len as usize, 0);
    std::fs::write(&path, &padded).unwrap();
    let message = render().unwrap_err();
    assert!(message.contains("frame 3 has time 0,"), "{message}");

    // A NaN time in frame 1.
    let mut nan_time = clean.clone();
    let at = (header_len(&run) + frame_len) as usize;
    nan_time[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    std::fs::write(&path, &nan_time).unwrap();
    let message = render().unwrap_err();
    assert!(message.contains("frame 1 has time NaN"), "{message}");

    // A NaN node position in frame 2 (its first value after the time).
    let mut nan_position = clean.clone();
    let at = (header_len(&run) + 2 * frame_len + 8) as usize;
    nan_position[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    std::fs::write(&path, &nan_position).unwrap();
    let message = render().unwrap_err();
    assert!(
        message.contains("frame 2: non-finite position of body"),
        "{message}"
    );

    std::fs::write(&path, &clean).unwrap();
    render().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The estimated bytes of one frame of `file` with `point_fields`, and the
/// bytes its second recorded frame (after a frame of motion, so every
/// value has its full digits) added to `dir`.
fn frame_bytes<const D: usize>(
    file: &SceneFile,
    encoding: VtuEncoding,
    point_fields: &[&str],
    dir: &Path,
) -> (f64, f64)
where
    piola::Dim<D>: piola::Spatial<D>,
{
    let written = || -> u64 {
        walk(dir)
            .iter()
            .map(|f| std::fs::metadata(f).unwrap().len())
            .sum()
    };
    let mut scene: serde_json::Value = serde_json::from_str(&file.text).unwrap();
    scene["outputs"]["vtu_encoding"] = match encoding {
        VtuEncoding::Ascii => "ascii",
        VtuEncoding::Compressed => "compressed",
    }
    .into();
    scene["outputs"]["point_fields"] = point_fields.into();
    let file = SceneFile::parse(&scene.to_string(), &file.path).unwrap();
    let model = file.build::<D>().unwrap();
    let mut run = Run::new(model).unwrap();
    let mut recorder = Recorder::create(dir, &run.model, false).unwrap();
    run.advance_frame().unwrap();
    recorder
        .record(&run.model, &run.state, &run.measures())
        .unwrap();
    recorder.flush().unwrap();
    let before = written();
    run.advance_frame().unwrap();
    recorder
        .record(&run.model, &run.state, &run.measures())
        .unwrap();
    recorder.flush().unwrap();
    (run.work.frame_bytes, (written() - before) as f64)
}

#[test]
fn the_output_estimate_of_a_frame_is_within_a_quarter_of_what_it_writes() {
    // Tetrahedra, triangles and rigid bodies: the per cell, per point and
    // per rigid body terms of the estimate (`scene/work.rs`) against the
    // bytes a recorded frame adds to the directory, in either encoding,
    // without and with point arrays (a scalar and a tensor).
    let nodal = ["von_mises_l2_projection", "cauchy_stress_volume_average"];
    for (name, points) in [
        ("cantilever-3d.json", &[][..]),
        ("box-stack.json", &[]),
        ("feature-tour-2d.json", &[]),
        ("cantilever-3d.json", &nodal),
        ("feature-tour-2d.json", &nodal),
    ] {
        for encoding in [VtuEncoding::Ascii, VtuEncoding::Compressed] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../scenes")
                .join(name);
            let file = SceneFile::load(&path).unwrap();
            let dir = fresh_dir(&format!("estimate-{name}-{encoding:?}-{}", points.len()));
            let (estimate, frame) = match file.dimension() {
                2 => frame_bytes::<2>(&file, encoding, points, &dir),
                _ => frame_bytes::<3>(&file, encoding, points, &dir),
            };
            assert!(
                (estimate / frame - 1.0).abs() < 0.25,
                "{name} {encoding:?} {points:?}: estimated {estimate} B per frame, wrote {frame} B"
            );
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
}

/// Every file under `dir`.
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files.extend(walk(&path));
        } else {
            files.push(path);
        }
    }
    files
}
