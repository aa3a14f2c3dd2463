//! Every example scene in `scenes/` runs a few frames through `piola run`
//! with finite results and sane energies, and a row per frame and rigid
//! body in `rigid.csv`.

use crate::common;

use common::{fresh_dir, piola_ok, stats};

const FRAMES: usize = 3;

/// Whether the scene only pins (no scripted motion, loads or activation):
/// then nothing does work on it and its energy must not grow.
fn is_passive(scene: &serde_json::Value) -> bool {
    // Contact (a bounce, penetration recovery) exchanges energy with the
    // rigid bodies in ways this bound does not cover.
    scene.get("rigid_bodies").is_none()
        && bodies(scene).iter().all(|b| {
            b.get("loads").is_none()
                && b.get("activation").is_none()
                && b["constraints"]
                    .as_array()
                    .is_none_or(|cs| cs.iter().all(|c| c.get("motion").is_none()))
        })
}

/// The deformable bodies of a scene (none if the key is left out).
/// The bytes of a `format="binary"` array of a frame: base64 of a UInt64
/// block header `[blocks, block size, last size, sizes...]`, then base64
/// of the zlib blocks (VTK's layout, decoded independently of the reader).
fn inflate_vtu_array(text: &str) -> Vec<u8> {
    use base64::Engine;
    use std::io::Read;
    let b64 = base64::engine::general_purpose::STANDARD;
    let word = |b: &[u8], k: usize| u64::from_le_bytes(b[8 * k..8 * k + 8].try_into().unwrap());
    let head = b64.decode(&text[..16]).unwrap();
    let blocks = word(&head, 0) as usize;
    // The header is 8 * (3 + blocks) bytes: its base64 length, padded.
    let head_len = (8 * (3 + blocks)).div_ceil(3) * 4;
    let head = b64.decode(&text[..head_len]).unwrap();
    let data = b64.decode(&text[head_len..]).unwrap();
    let (mut out, mut at) = (Vec::new(), 0);
    for k in 0..blocks {
        let size = word(&head, 3 + k) as usize;
        flate2::read::ZlibDecoder::new(&data[at..at + size])
            .read_to_end(&mut out)
            .unwrap();
        at += size;
    }
    out
}

fn bodies(scene: &serde_json::Value) -> Vec<serde_json::Value> {
    scene["bodies"].as_array().cloned().unwrap_or_default()
}

#[test]
fn every_example_scene_runs_with_finite_state_and_sane_energies() {
    let dir = common::scene("");
    let mut scenes: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 11, "{} scenes", scenes.len());
    for scene in &scenes {
        let name = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let out = fresh_dir(&format!("scene-{name}"));
        piola_ok(&[
            "run",
            &scene.to_string_lossy(),
            "--out",
            &out.to_string_lossy(),
            "--frames",
            &FRAMES.to_string(),
        ]);
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(scene).unwrap()).unwrap();
        let frame_rate = json["settings"]["frame_rate"].as_f64().unwrap();
        // `--frames` caps the run; a static scene may have fewer load steps.
        let duration = json["settings"]["duration"].as_f64().unwrap();
        let frames = FRAMES.min((duration * frame_rate).round() as usize);
        let json_has_activation = bodies(&json).iter().any(|b| b.get("activation").is_some());
        let (header, rows) = stats(&out);
        let col = |n: &str| header.iter().position(|h| h == n).unwrap();
        let (t, ke, ee, ge, pen, steps) = (
            col("time"),
            col("kinetic_energy"),
            col("elastic_energy"),
            col("gravitational_energy"),
            col("max_penetration"),
            col("steps"),
        );
        assert_eq!(rows.len(), frames + 1, "{name}");
        // Barrier contact keeps every surface apart at every frame.
        let barrier = json["settings"]["integrator"]["implicit"]
            .get("soft_contact")
            .is_some();
        if barrier {
            let crossings = col("intersections");
            assert!(
                rows.iter().all(|r| r[crossings] == 0.0),
                "{name}: surfaces intersect"
            );
        }
        let total = |r: &Vec<f64>| r[ke] + r[ee] + r[ge];
        // Energy scale of the run: the largest energy change or level seen.
        let scale = rows
            .iter()
            .map(|r| {
                r[ke]
                    .abs()
                    .max(r[ee].abs())
                    .max((r[ge] - rows[0][ge]).abs())
            })
            .fold(0.0, f64::max);
        for (k, r) in rows.iter().enumerate() {
            assert!(r.iter().all(|v| v.is_finite()), "{name}: frame {k}: {r:?}");
            // Frame k ends at k / frame_rate; the step sizes sum to it up to
            // rounding of a few hundred additions (1e-9 s is far above that).
            assert!((r[t] - k as f64 / frame_rate).abs() < 1e-9, "{name}: {r:?}");
            assert!(r[ke] >= 0.0, "{name}: frame {k}: kinetic {}", r[ke]);
            // Elastic energy is non-negative up to the rounding of its
            // element sum (~1e-16 of each term); 1e-9 of the scale covers it.
            // An active muscle's potential includes the work of its active
            // fiber force, negative while the fiber shortens, so it has no
            // sign (its behaviour is verified in crates/piola/tests/fem_muscle.rs).
            if !json_has_activation {
                assert!(r[ee] >= -1e-9 * scale.max(1.0), "{name}: elastic {}", r[ee]);
            }
            // The frame-0 row is written before any step (no contacts yet).
            assert!(r[pen] >= 0.0 && (k > 0 || r[pen] == 0.0), "{name}: {r:?}");
            if k > 0 {
                assert!(r[steps] > rows[k - 1][steps], "{name}: steps must grow");
            }
        }
        if is_passive(&json) {
            // Damped, with fixed pins: energy can only leave. Symplectic
            // Euler's energy error oscillates at O(dt) of the exchanged
            // energy; 2% of the scale bounds it at these CFL steps.
            for r in &rows {
                assert!(
                    total(r) <= total(&rows[0]) + 0.02 * scale,
                    "{name}: total energy grew from {} to {}",
                    total(&rows[0]),
                    total(r)
                );
            }
        }
        let rigid_count = json["rigid_bodies"].as_array().map_or(0, |r| r.len());
        let rigid = std::fs::read_to_string(out.join("rigid.csv")).unwrap();
        let rigid_rows: Vec<&str> = rigid.lines().skip(1).collect();
        assert_eq!(rigid_rows.len(), (frames + 1) * rigid_count, "{name}");
        for row in &rigid_rows {
            // 16 columns; a unit quaternion to rounding (1e-12 is far above
            // the renormalisation's few ulps).
            let cols: Vec<&str> = row.split(',').collect();
            assert_eq!(cols.len(), 16, "{name}: {row}");
            let q: Vec<f64> = cols[6..10].iter().map(|c| c.parse().unwrap()).collect();
            let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            assert!((norm - 1.0).abs() < 1e-12, "{name}: {row}");
        }
        // Reactions: from frame 1 on, one row per scene constraint of each
        // body, whatever the integrator.
        let reactions = std::fs::read_to_string(out.join("reactions.csv")).unwrap();
        let constraints: usize = bodies(&json)
            .iter()
            .map(|b| b["constraints"].as_array().map_or(0, |c| c.len()))
            .sum();
        let expected = frames * constraints;
        assert_eq!(
            reactions.lines().count(),
            1 + expected,
            "{name}: {reactions}"
        );
        // Every frame numbers its cells by body (rigid surfaces included),
        // as integers; static bodies are in static.vtu instead, once.
        let first = std::fs::read_to_string(out.join("frames/00000.vtu")).unwrap();
        assert!(first.contains(r#"type="Int32" Name="body""#), "{name}");
        // Static rigid bodies' indices: after the deformables.
        let deformables = bodies(&json).len();
        let statics: Vec<usize> = json["rigid_bodies"].as_array().map_or(Vec::new(), |r| {
            (0..r.len())
                .filter(|&k| r[k]["kind"] == "static")
                .map(|k| deformables + k)
                .collect()
        });
        let body_indices = |text: &str| -> Vec<usize> {
            let at = text.find(r#"Name="body""#).unwrap();
            let values = &text[at..];
            let values =
                &values[values.find('>').unwrap() + 1..values.find("</DataArray>").unwrap()];
            inflate_vtu_array(values.trim())
                .chunks_exact(4)
                .map(|b| i32::from_le_bytes(b.try_into().unwrap()) as usize)
                .collect()
        };
        assert!(
            body_indices(&first).iter().all(|b| !statics.contains(b)),
            "{name}"
        );
        let static_file = std::fs::read_to_string(out.join("static.vtu"));
        assert_eq!(static_file.is_ok(), !statics.is_empty(), "{name}");
        if let Ok(text) = static_file {
            let indices = body_indices(&text);
            assert!(
                !indices.is_empty() && indices.iter().all(|b| statics.contains(b)),
                "{name}"
            );
        }
        let vtus = std::fs::read_dir(out.join("frames")).unwrap().count();
        assert_eq!(vtus, frames + 1, "{name}");
        let _ = std::fs::remove_dir_all(&out);
    }
}
