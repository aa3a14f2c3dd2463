//! Helpers for the CLI tests: running `piola` and reading its outputs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The example scene `name` from the repository's `scenes/`.
pub fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
}

/// A fresh, empty directory under the system temp dir, unique to this process.
pub fn fresh_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("piola-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs `piola ARGS`, asserting that it succeeds.
pub fn piola_ok(args: &[&str]) -> Output {
    let output = Command::new(env!("CARGO_BIN_EXE_piola"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "piola {args:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// `stats.csv` as (header, rows of numbers).
pub fn stats(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("stats.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// Runs `piola ARGS`, asserting that it fails with exit code 2; returns stderr.
pub fn piola_refused(args: &[&str]) -> String {
    let output = Command::new(env!("CARGO_BIN_EXE_piola"))
        .args(args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(output.status.code(), Some(2), "piola {args:?}: {stderr}");
    stderr
}
