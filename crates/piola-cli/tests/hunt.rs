//! Tests that hunt (issue 19): property-based mutations of valid scenes,
//! meshes and checkpoints (a number swapped for 0, -1, 1e308, a huge count
//! or a string; a flipped byte; a truncation; 8 bytes overwritten), each
//! fed to the `piola` binary under a memory bound and a time limit. Every
//! case must end in success or exit code 2 with one `error:` line, never a
//! panic, a signal (an allocation abort) or a hang. Seeds are fixed and the
//! case counts bounded (docs/verification.md, "Tests that hunt").

use crate::common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{fresh_dir, piola_ok, scene};
use piola::io::write_obj;
use piola::mesh_gen::icosphere;
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngAlgorithm, TestRng, TestRunner};
use serde_json::Value;

/// Virtual memory a case may reserve (KiB for `ulimit -v`): 4 GiB, far
/// above what the valid inputs need and far below a runaway allocation.
const MEMORY_KIB: u64 = 4 << 20;
/// Wall time a case may take: valid inputs take well under a second.
const TIME_LIMIT: Duration = Duration::from_secs(60);

/// The numbers a mutation swaps in.
const SPECIAL: [&str; 8] = [
    "0",
    "-1",
    "1e308",
    "-1e308",
    "4294967296",
    "18446744073709551615",
    "1e-300",
    "\"NaN\"",
];

/// Runs `piola ARGS` under the memory bound and the time limit; returns
/// (exit code, stderr), failing the test on a signal or a timeout.
fn bounded(args: &[&str]) -> (i32, String) {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_KIB}; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_piola"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            panic!("piola {args:?} still running after {TIME_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let code = status
        .code()
        .unwrap_or_else(|| panic!("piola {args:?} killed by a signal: {stderr}"));
    (code, stderr)
}

/// Checks the outcome of one case: success, or exit 2 with one error line.
fn assert_handled(what: &str, (code, stderr): (i32, String)) -> Result<(), TestCaseError> {
    prop_assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    prop_assert!(code == 0 || code == 2, "{what}: exit {code}: {stderr}");
    if code == 2 {
        let lines: Vec<&str> = stderr
            .lines()
            .filter(|l| l.starts_with("error: "))
            .collect();
        prop_assert_eq!(lines.len(), 1, "{}: {}", what, stderr);
    }
    Ok(())
}

fn runner(cases: u32, seed: u8) -> TestRunner {
    let config = Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    };
    TestRunner::new_with_rng(
        config,
        TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]),
    )
}

/// Every number of a JSON value, as a path of keys and indices.
fn number_paths(value: &Value, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    match value {
        Value::Number(_) => out.push(path.clone()),
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                path.push(Value::from(i));
                number_paths(item, path, out);
                path.pop();
            }
        }
        Value::Object(map) => {
            for (key, item) in map {
                path.push(Value::from(key.as_str()));
                number_paths(item, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn at_path<'a>(value: &'a mut Value, path: &[Value]) -> &'a mut Value {
    path.iter().fold(value, |v, key| match key {
        Value::String(k) => &mut v[k.as_str()],
        Value::Number(i) => &mut v[i.as_u64().unwrap() as usize],
        _ => unreachable!(),
    })
}

/// The small example scenes (the heavy demo and soft pile aside) with
/// their mesh files copied next to them.
fn scene_corpus(dir: &Path) -> Vec<(PathBuf, String)> {
    let names = [
        "box-stack.json",
        "cantilever-2d.json",
        "cantilever-3d.json",
        "feature-tour-2d.json",
        "jelly-drop.json",
        "muscle-contraction.json",
        "newtons-cradle.json",
        "pressure-block.json",
        "rigid-2d.json",
        "soft-cube-incline.json",
        "twisting-bar.json",
    ];
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    for entry in std::fs::read_dir(scene("meshes")).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, dir.join("meshes").join(path.file_name().unwrap())).unwrap();
    }
    names
        .iter()
        .map(|n| (dir.join(n), std::fs::read_to_string(scene(n)).unwrap()))
        .collect()
}

#[test]
fn mutated_scenes_are_refused_or_described_never_a_panic() {
    let dir = fresh_dir("hunt-scenes");
    let corpus = scene_corpus(&dir);
    let case = (
        0..corpus.len(),
        any::<prop::sample::Index>(),
        0..SPECIAL.len(),
        0..3usize,
        any::<prop::sample::Index>(),
    );
    runner(64, 19)
        .run(&case, |(file, number, special, kind, byte)| {
            let (path, text) = &corpus[file];
            let mutated = match kind {
                // A number swapped for a special value.
                0 | 1 => {
                    let mut value: Value = serde_json::from_str(text).unwrap();
                    let mut paths = Vec::new();
                    number_paths(&value, &mut Vec::new(), &mut paths);
                    let target = number.get(&paths);
                    *at_path(&mut value, target) = serde_json::from_str(SPECIAL[special]).unwrap();
                    value.to_string().into_bytes()
                }
                // The text cut short.
                _ => text.as_bytes()[..byte.index(text.len())].to_vec(),
            };
            std::fs::write(path, &mutated).unwrap();
            assert_handled(
                &format!("{} mutated", path.display()),
                bounded(&["info", &path.to_string_lossy()]),
            )
        })
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Byte offsets of the numbers in a text file.
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        if text[i].is_ascii_digit() {
            let start = i;
            while i < text.len() && (text[i].is_ascii_alphanumeric() || b".+-".contains(&text[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

#[test]
fn mutated_meshes_are_refused_or_read_never_a_panic() {
    // Valid files of every format, written by `piola mesh` from one mesh.
    let dir = fresh_dir("hunt-meshes");
    std::fs::create_dir_all(&dir).unwrap();
    let base = dir.join("base.msh");
    let ball = dir.join("ball.obj");
    let mut obj = Vec::new();
    write_obj(&mut obj, &icosphere(1.0, 2).unwrap()).unwrap();
    std::fs::write(&ball, obj).unwrap();
    let (b, d) = (
        base.to_string_lossy().into_owned(),
        dir.to_string_lossy().into_owned(),
    );
    piola_ok(&[
        "mesh",
        &ball.to_string_lossy(),
        "--out",
        &b,
        "--resolution",
        "0.25",
    ]);
    let mut files = vec![base.clone()];
    for ext in ["vtu", "vtk", "mesh", "node"] {
        let out = format!("{d}/base.{ext}");
        piola_ok(&["mesh", &b, "--out", &out]);
        files.push(PathBuf::from(out));
    }
    files.push(dir.join("base.ele"));
    files.push(ball.clone());
    let originals: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let case = (
        0..files.len(),
        any::<prop::sample::Index>(),
        0..SPECIAL.len(),
        0..3usize,
        any::<u8>(),
    );
    runner(96, 23)
        .run(&case, |(file, at, special, kind, byte)| {
            let original = &originals[file];
            let mut bytes = original.clone();
            match kind {
                0 => {
                    let spans = number_spans(original);
                    let (start, end) = *at.get(&spans);
                    bytes.splice(start..end, SPECIAL[special].trim_matches('"').bytes());
                }
                1 => {
                    let i = at.index(bytes.len());
                    bytes[i] ^= byte.max(1);
                }
                _ => bytes.truncate(at.index(bytes.len())),
            }
            let target = dir.join(format!(
                "case.{}",
                files[file].extension().unwrap().to_string_lossy()
            ));
            std::fs::write(&target, &bytes).unwrap();
            // TetGen reads the pair: the other half stays valid.
            if files[file]
                .extension()
                .is_some_and(|e| e == "node" || e == "ele")
            {
                let other = if target.extension().unwrap() == "node" {
                    "ele"
                } else {
                    "node"
                };
                std::fs::copy(
                    dir.join(format!("base.{other}")),
                    dir.join(format!("case.{other}")),
                )
                .unwrap();
            }
            let outcome = bounded(&["mesh", &target.to_string_lossy()]);
            assert_handled(&format!("{} mutated", files[file].display()), outcome)
        })
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mutated_checkpoints_are_refused_or_resumed_never_a_panic() {
    // A run of two frames with its checkpoint; each case resumes a copy of
    // it to frame 3 from a mutated checkpoint.
    let dir = fresh_dir("hunt-checkpoints");
    let base = dir.join("base");
    let scene_arg = scene("box-stack.json").to_string_lossy().into_owned();
    let b = base.to_string_lossy().into_owned();
    piola_ok(&[
        "run",
        &scene_arg,
        "--out",
        &b,
        "--frames",
        "2",
        "--checkpoint-every",
        "1",
    ]);
    let original = std::fs::read(base.join("checkpoint.bin")).unwrap();
    let case = (
        any::<prop::sample::Index>(),
        0..4usize,
        any::<u8>(),
        0..3usize,
    );
    runner(48, 29)
        .run(&case, |(at, kind, byte, value)| {
            let run = dir.join("case");
            let _ = std::fs::remove_dir_all(&run);
            copy_dir(&base, &run);
            let mut bytes = original.clone();
            let i = at.index(bytes.len());
            match kind {
                0 => bytes[i] ^= byte.max(1),
                1 => bytes.truncate(i),
                // 8 bytes (a count or a value) overwritten, checksum kept stale.
                _ => {
                    let word = [u64::MAX, f64::NAN.to_bits(), 1 << 40][value].to_le_bytes();
                    let end = (i + 8).min(bytes.len());
                    bytes[i..end].copy_from_slice(&word[..end - i]);
                }
            }
            std::fs::write(run.join("checkpoint.bin"), &bytes).unwrap();
            let r = run.to_string_lossy().into_owned();
            let outcome = bounded(&["run", &scene_arg, "--resume", &r, "--frames", "3"]);
            prop_assert!(
                outcome.0 == 2,
                "a mutated checkpoint was accepted: {}",
                outcome.1
            );
            assert_handled("checkpoint mutated", outcome)
        })
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}
