//! `piola bench` refuses settings whose numbers would mean nothing.

use crate::common;

use common::{piola_ok, piola_refused, scene};

#[test]
fn an_explicit_beam_step_beyond_the_stable_step_is_refused() {
    let stderr = piola_refused(&["bench", "fem-beam", "--dt", "1"]);
    assert!(
        stderr.contains("--dt 1 exceeds the explicit stable step"),
        "{stderr}"
    );
}

#[test]
fn a_beam_with_zero_cells_is_refused() {
    let stderr = piola_refused(&["bench", "fem-beam", "--cells", "4", "0", "1"]);
    assert!(
        stderr.contains("--cells [4, 0, 1]: expected three positive cell counts"),
        "{stderr}"
    );
}

#[test]
fn a_duration_that_is_not_positive_is_refused_by_bench_and_run() {
    for duration in ["0", "-1", "nan", "inf"] {
        let option = format!("--duration={duration}");
        for args in [
            vec!["bench", "fem-beam", &option],
            vec!["run", "scene.json", &option],
        ] {
            let stderr = piola_refused(&args);
            let expected = format!("{duration} is not a positive number of seconds");
            assert!(stderr.contains(&expected), "{args:?}: {stderr}");
        }
    }
}

#[test]
fn bench_needs_a_name_or_a_scene_but_not_both() {
    let stderr = piola_refused(&["bench"]);
    assert!(stderr.contains("or give --scene FILE"), "{stderr}");
    let stderr = piola_refused(&["bench", "fem-beam", "--scene", "scene.json"]);
    assert!(stderr.contains("cannot be used with"), "{stderr}");
}

/// The number after `"key":` in a JSON line of `piola bench --json`.
fn field(json: &str, key: &str) -> f64 {
    let start = json
        .find(&format!("\"{key}\":"))
        .unwrap_or_else(|| panic!("{key} in {json}"));
    let rest = &json[start + key.len() + 3..];
    rest[..rest.find([',', '}']).unwrap()].parse().unwrap()
}

#[test]
fn bench_scene_steps_whole_frames_as_piola_run_does() {
    // soft-cube-on-ground: 20 frames/s at dt = 1/60 s, 3 steps a frame, so
    // 5 steps asked for are rounded up to 2 frames, 6 steps, t = 0.1 s.
    let path = scene("soft-cube-on-ground.json");
    let out = piola_ok(&[
        "bench",
        "--scene",
        path.to_str().unwrap(),
        "--steps",
        "5",
        "--threads",
        "1",
        "--json",
    ]);
    let json = String::from_utf8(out.stdout).unwrap();
    assert_eq!(field(&json, "frames"), 2.0, "{json}");
    assert_eq!(field(&json, "steps"), 6.0, "{json}");
    // Six steps of 1/60 s summed: 0.1 to within the rounding of six additions.
    assert!((field(&json, "time") - 0.1).abs() < 1e-15, "{json}");
    assert_eq!(field(&json, "intersections"), 0.0, "{json}");
    assert_eq!(field(&json, "dimension"), 3.0, "{json}");
    assert!(field(&json, "peak_rss_bytes") > 0.0, "{json}");
}

#[test]
fn the_rigid_pile_takes_its_box_count_and_reports_its_memory() {
    // 30 cubes: a grid of side 4 (4^3 >= 30), filled from the bottom: one
    // layer of 16, then 14. They fall freely for 0.05 s (12 steps): none
    // reaches the ground (1 m below), so no contact yet.
    let out = piola_ok(&[
        "bench",
        "rigid-pile",
        "--boxes",
        "30",
        "--duration",
        "0.05",
        "--json",
    ]);
    let json = String::from_utf8(out.stdout).unwrap();
    assert_eq!(field(&json, "bodies"), 30.0, "{json}");
    assert_eq!(field(&json, "steps"), 12.0, "{json}");
    assert_eq!(field(&json, "contacts"), 0.0, "{json}");
    assert!(field(&json, "peak_rss_bytes") > 0.0, "{json}");
    let stderr = piola_refused(&["bench", "rigid-pile", "--boxes", "0"]);
    assert!(stderr.contains("--boxes"), "{stderr}");
}
