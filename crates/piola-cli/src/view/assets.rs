//! The page and its scripts, compiled into the binary: three.js from the
//! npm package `build.rs` fetched (version pinned in viewer/package-lock.json),
//! and the viewer's own files from `viewer/`.

macro_rules! npm {
    ($path:literal) => {
        include_bytes!(concat!(env!("OUT_DIR"), "/npm/node_modules/three/", $path))
    };
}

const JS: &str = "text/javascript; charset=utf-8";

/// URL path, content type, bytes.
const ASSETS: &[(&str, &str, &[u8])] = &[
    (
        "/",
        "text/html; charset=utf-8",
        include_bytes!("../../viewer/index.html"),
    ),
    (
        "/viewer.css",
        "text/css; charset=utf-8",
        include_bytes!("../../viewer/viewer.css"),
    ),
    (
        "/src/main.js",
        JS,
        include_bytes!("../../viewer/src/main.js"),
    ),
    (
        "/src/colour.js",
        JS,
        include_bytes!("../../viewer/src/colour.js"),
    ),
    (
        "/src/plot.js",
        JS,
        include_bytes!("../../viewer/src/plot.js"),
    ),
    ("/vendor/three.module.js", JS, npm!("build/three.module.js")),
    ("/vendor/three.core.js", JS, npm!("build/three.core.js")),
    (
        "/vendor/OrbitControls.js",
        JS,
        npm!("examples/jsm/controls/OrbitControls.js"),
    ),
    (
        "/vendor/LICENSE",
        "text/plain; charset=utf-8",
        npm!("LICENSE"),
    ),
];

/// The content type and bytes served at `path`.
pub fn find(path: &str) -> Option<(&'static str, &'static [u8])> {
    let path = if path == "/index.html" { "/" } else { path };
    ASSETS
        .iter()
        .find(|(p, _, _)| *p == path)
        .map(|&(_, t, b)| (t, b))
}
