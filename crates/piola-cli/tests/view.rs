//! `piola view`: the server binds loopback only, refuses paths outside the
//! served directory and foreign Host headers, and serves frames of the
//! documented size. (The page itself is tested in headless Chromium by
//! `viewer/test/view.test.mjs`, run by `.ci/run`.)

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};

use crate::common::{fresh_dir, piola_ok, piola_refused, scene};

/// A running `piola view` and its port; killed when dropped.
struct Viewer {
    child: Child,
    port: u16,
}

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn view(target: &Path) -> Viewer {
    let mut child = Command::new(env!("CARGO_BIN_EXE_piola"))
        .args(["view", target.to_str().unwrap(), "--port", "0", "--paused"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let port = line
        .strip_prefix("viewer: http://127.0.0.1:")
        .and_then(|rest| rest.split('/').next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no address in {line:?}"));
    Viewer { child, port }
}

/// Sends `method target` with `host` as the Host header, exactly as
/// written (no normalisation of `..`); returns the status and the body.
fn request(port: u16, method: &str, target: &str, host: &str) -> (u16, Vec<u8>) {
    let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    write!(
        stream,
        "{method} {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Length: 0\r\n\r\n"
    )
    .unwrap();
    let mut reply = Vec::new();
    stream.read_to_end(&mut reply).unwrap();
    let end = reply.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&reply[..end]);
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    (status, reply[end + 4..].to_vec())
}

fn get(port: u16, target: &str) -> (u16, Vec<u8>) {
    request(port, "GET", target, &format!("127.0.0.1:{port}"))
}

/// The local addresses of the listening TCP sockets on `port`, from the
/// kernel's table (`/proc/net/tcp` and `tcp6`: hex address:port, state 0A).
#[cfg(target_os = "linux")]
fn listening_addresses(port: u16) -> Vec<String> {
    let mut found = Vec::new();
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let fields: Vec<&str> = line.split_whitespace().collect();
            let (address, hex_port) = fields[1].rsplit_once(':').unwrap();
            if u16::from_str_radix(hex_port, 16).unwrap() == port && fields[3] == "0A" {
                found.push(address.to_string());
            }
        }
    }
    found
}

#[test]
fn view_binds_loopback_only_and_refuses_paths_outside_the_directory() {
    let root = fresh_dir("view-paths");
    let dir = root.join("run");
    piola_ok(&[
        "run",
        scene("jelly-drop.json").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--duration",
        "0.1",
    ]);
    std::fs::write(root.join("secret.txt"), "secret content").unwrap();
    std::os::unix::fs::symlink(root.join("secret.txt"), dir.join("link.txt")).unwrap();
    std::os::unix::fs::symlink(&root, dir.join("up")).unwrap();
    let viewer = view(&dir);
    let port = viewer.port;

    // Bound to 127.0.0.1 (0100007F in the kernel's little-endian hex) and nothing else.
    #[cfg(target_os = "linux")]
    assert_eq!(listening_addresses(port), ["0100007F"]);

    let (status, body) = get(port, "/files/stats.csv");
    assert_eq!(status, 200);
    assert_eq!(body, std::fs::read(dir.join("stats.csv")).unwrap());
    for outside in [
        "/files/../secret.txt",
        "/files/%2e%2e/secret.txt",
        "/files/%2E%2E%2Fsecret.txt",
        "/files/frames/../../secret.txt",
        "/files/./stats.csv",
        "/files//etc/passwd",
        "/files/%2Fetc%2Fpasswd",
        "/files/link.txt",
        "/files/up/secret.txt",
        "/files/..%5Csecret.txt",
    ] {
        let (status, body) = get(port, outside);
        assert_eq!(status, 403, "{outside}: {}", String::from_utf8_lossy(&body));
        assert!(
            !String::from_utf8_lossy(&body).contains("secret content"),
            "{outside}"
        );
    }
    assert_eq!(get(port, "/files/missing.csv").0, 404);

    // A page of another origin (DNS rebinding) is refused; localhost is not.
    assert_eq!(request(port, "GET", "/api/scene", "evil.example:80").0, 403);
    assert_eq!(
        request(port, "GET", "/api/scene", &format!("localhost:{port}")).0,
        200
    );

    // A frame: time, 3 f64 per drawn node, 12 per rigid body.
    let (_, scene_json) = get(port, "/api/scene");
    let scene: serde_json::Value = serde_json::from_slice(&scene_json).unwrap();
    let drawn = scene["bodies"][0]["nodes"].as_array().unwrap().len();
    let rigid = scene["rigid"].as_array().unwrap().len();
    let (status, frame) = get(port, "/api/frame/3");
    assert_eq!(status, 200);
    assert_eq!(frame.len(), 8 * (1 + 3 * drawn + 12 * rigid));
    let (status, field) = get(port, "/api/field/3/von_mises");
    assert_eq!(status, 200);
    // One f32 per drawn triangle.
    let triangles = scene["bodies"][0]["triangles"].as_array().unwrap().len() / 3;
    assert_eq!(field.len(), 4 * triangles);
    let (status, body) = get(port, "/api/frame/1000");
    assert_eq!(status, 400, "{}", String::from_utf8_lossy(&body));
    assert_eq!(get(port, "/api/field/0/no_such_field").0, 404);
    let (status, body) = request(
        port,
        "POST",
        "/api/live/pause",
        &format!("127.0.0.1:{port}"),
    );
    assert_eq!(status, 400);
    assert!(String::from_utf8_lossy(&body).contains("cannot be controlled"));
    drop(viewer);
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn view_live_steps_once_and_refuses_bad_drags() {
    let viewer = view(&scene("rigid-box-on-soft-block.json"));
    let port = viewer.port;
    let host = format!("127.0.0.1:{port}");
    let status = |body: &[u8]| serde_json::from_slice::<serde_json::Value>(body).unwrap();
    let (code, body) = get(port, "/api/status");
    assert_eq!(code, 200);
    assert_eq!(status(&body)["frames"], 1);
    let (code, body) = request(port, "POST", "/api/live/step", &host);
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&body));
    let s = status(&body);
    assert_eq!(s["frames"], 2);
    assert_eq!(s["running"], false);
    // One frame of the scene's 20 per second: three implicit steps of 1/60 s.
    assert!((s["time"].as_f64().unwrap() - 0.05).abs() < 1e-12, "{s}");
    // The ground is static: it cannot be grabbed.
    let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let drag = r#"{"rigid": 0, "point": [0, 0, 0], "target": [0, 0, 1]}"#;
    write!(
        stream,
        "POST /api/live/drag HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n{drag}",
        drag.len()
    )
    .unwrap();
    let mut reply = String::new();
    stream.read_to_string(&mut reply).unwrap();
    assert!(reply.starts_with("HTTP/1.1 400"), "{reply}");
    assert!(reply.contains("'ground' is not dynamic"), "{reply}");
    assert_eq!(request(port, "POST", "/api/live/fly", &host).0, 400);
}

#[test]
fn view_refuses_a_directory_without_a_run() {
    let dir = fresh_dir("view-empty");
    std::fs::create_dir_all(&dir).unwrap();
    let stderr = piola_refused(&["view", dir.to_str().unwrap()]);
    assert!(stderr.contains("run.json"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The world point of object-space `p` at rigid body r's pose in a frame
/// (12 f64 each after the time and the 3 per drawn node: centre, then the
/// rotation row by row).
fn world_point(frame: &[f64], drawn: usize, r: usize, p: &[f64]) -> [f64; 3] {
    let pose = &frame[1 + 3 * drawn + 12 * r..][..12];
    std::array::from_fn(|i| pose[i] + (0..3).map(|j| pose[3 + 3 * i + j] * p[j]).sum::<f64>())
}

#[test]
fn view_serves_joint_anchors_that_meet_at_the_hinge() {
    let scene_path = scene("muscle-lifts-bone.json");
    let viewer = view(&scene_path);
    let port = viewer.port;
    let host = format!("127.0.0.1:{port}");
    let (_, body) = get(port, "/api/scene");
    let scene: serde_json::Value = serde_json::from_slice(&body).unwrap();
    let joint = &scene["joints"][0];
    let anchor = |k: &str| -> Vec<f64> {
        joint[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let (a, b) = (
        joint["a"].as_u64().unwrap() as usize,
        joint["b"].as_u64().unwrap() as usize,
    );
    assert_eq!(scene["rigid"].as_array().unwrap().len(), 2);
    for _ in 0..3 {
        assert_eq!(request(port, "POST", "/api/live/step", &host).0, 200);
    }
    let (_, bytes) = get(port, "/api/frame/3");
    let frame: Vec<f64> = bytes
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let drawn = scene["bodies"][0]["nodes"].as_array().unwrap().len();
    let pa = world_point(&frame, drawn, a, &anchor("anchor_a"));
    let pb = world_point(&frame, drawn, b, &anchor("anchor_b"));
    let gap: f64 = (0..3).map(|i| (pa[i] - pb[i]).powi(2)).sum::<f64>().sqrt();
    // The joint solver corrects the hinge's drift every step, to rounding
    // (measured 3.6e-17 m, poses of 0.1 m): 1e-12 m leaves rounding room.
    assert!(gap < 1e-12, "anchors {pa:?} and {pb:?} are {gap} m apart");
}
