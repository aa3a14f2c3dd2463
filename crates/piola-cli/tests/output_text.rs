//! What `piola` writes to standard output: times a reader can read, and a
//! quiet end when the reader goes away.

use crate::common;

use std::process::{Command, Stdio};

use common::{fresh_dir, piola_ok, scene};

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    // `piola schema | head -c 0`: the reader is gone before piola writes.
    let mut child = Command::new(env!("CARGO_BIN_EXE_piola"))
        .arg("schema")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{:?}: {stderr}", output.status);
    assert!(stderr.is_empty(), "{stderr}");
}

#[test]
fn the_run_summary_gives_the_time_at_the_frame_precision() {
    // 24 frames at 30 frames/s: the summed steps end within rounding of
    // 0.8 s, which the summary prints as 0.8.
    let out = fresh_dir("summary-time");
    let path = scene("jelly-drop.json").to_string_lossy().into_owned();
    let output = piola_ok(&[
        "run",
        &path,
        "--out",
        &out.to_string_lossy(),
        "--frames",
        "24",
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("steps, t = 0.8 s)"), "{stdout}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn info_lists_the_named_sets_of_a_mesh_file_and_the_static_integrator() {
    let output = piola_ok(&["info", &scene("cook-membrane.json").to_string_lossy()]);
    let out = String::from_utf8_lossy(&output.stdout);
    for line in [
        "    set 'clamp' (dimension 1): 17 nodes, 16 facets",
        "    set 'load' (dimension 1): 17 nodes, 16 facets",
        "    set 'C' (dimension 0): 1 node\n",
        "    set 'membrane' (dimension 2): 289 nodes, 512 elements",
        "integrator: static (loads ramped over 1 s in increments of at most 0.25 s",
    ] {
        assert!(out.contains(line), "{line}\n{out}");
    }
}

#[test]
fn the_run_summary_prints_each_probe_at_the_last_frame_as_probes_csv_holds_it() {
    // scenes/cook-membrane.json probes u at C = (48, 52): 23.412 on the
    // N = 16 mesh (docs/verification.md, to the table's 5 digits).
    let out = fresh_dir("summary-probe");
    let output = piola_ok(&[
        "run",
        &scene("cook-membrane.json").to_string_lossy(),
        "--out",
        &out.to_string_lossy(),
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("probe 'C' (displacement) at t = 1 s: x = "))
        .unwrap_or_else(|| panic!("{stdout}"));
    let y: f64 = line
        .split("y = ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!((y - 23.412).abs() < 5e-4, "{line}");
    // probes.csv holds the full value the summary rounds to 7 digits.
    let csv = std::fs::read_to_string(out.join("probes.csv")).unwrap();
    let last_y = csv.lines().rfind(|l| l.starts_with("1,C,y,")).unwrap();
    let full: f64 = last_y["1,C,y,".len()..].parse().unwrap();
    assert!(
        line.contains(&format!("y = {full:.6e},")),
        "{line} {last_y}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_run_summary_gives_the_share_of_the_run_spent_on_frames() {
    let out = fresh_dir("summary-output");
    let path = scene("jelly-drop.json").to_string_lossy().into_owned();
    let output = piola_ok(&[
        "run",
        &path,
        "--out",
        &out.to_string_lossy(),
        "--frames",
        "6",
    ]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let number = |text: &str, before: &str| -> f64 {
        let end = text
            .find(before)
            .unwrap_or_else(|| panic!("{before}: {stdout}"));
        let start = text[..end].trim_end().rfind([' ', '(']).unwrap() + 1;
        text[start..end].trim().parse().unwrap()
    };
    let wall = number(&stdout, " s wall time");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("frame output: "))
        .unwrap_or_else(|| panic!("{stdout}"));
    let caller = number(line, " s of the run's");
    let share = number(line, "%, ");
    let waiting = number(line, " s of it waiting");
    let writing = number(line, " s of writing beside it");
    let per_frame = number(line, " s per frame)");
    // Printed to 2 decimals (seconds) and 1 (percent): agreement to rounding.
    assert!(caller <= wall + 0.005 && waiting <= caller + 0.01, "{line}");
    assert!(
        (share - 100.0 * caller / wall).abs() <= 0.05 + 100.0 * 0.005 / wall,
        "{line}"
    );
    // Frames 0 to 6 were written.
    assert!(
        (per_frame * 7.0 - writing).abs() <= 0.005 + 7.0 * 0.0005,
        "{line}"
    );
    assert!(writing > 0.0, "{line}");
    let _ = std::fs::remove_dir_all(&out);
}
